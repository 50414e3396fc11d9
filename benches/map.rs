//! Criterion benches of th-mapping: one 640x480 map update and frontier extraction on the
//! 960x960 map after an apartment walk (procedural frames from `th_mapping::synth`).
use criterion::{criterion_group, criterion_main, Criterion};
use th_mapping::synth::{apartment_trajectory, SynthScene};
use th_mapping::{EuclideanCost, MappingConfig, SemanticMap};
use th_types::{CameraIntrinsics, Observation, Segmentation};

fn bench(c: &mut Criterion) {
    let cam = CameraIntrinsics::default();
    let scene = SynthScene::apartment();
    let mut map = SemanticMap::new(MappingConfig::default()).expect("default config is valid");
    let mut obs = Observation::new_boxed();
    let mut seg = Segmentation::new_boxed();
    let traj = apartment_trajectory(120);
    for (pose, tilt) in &traj {
        scene
            .render(&cam, *pose, *tilt, &mut obs, &mut seg)
            .expect("render");
        map.update(&obs, &seg).expect("update");
    }
    c.bench_function("map_update_640x480", |b| {
        b.iter(|| map.update(&obs, &seg).expect("update"));
    });
    let cost = EuclideanCost { resolution_m: 0.05 };
    c.bench_function("frontiers_960_window", |b| b.iter(|| map.frontiers(&cost)));
    let full = MappingConfig {
        frontier_window_only: false,
        ..MappingConfig::default()
    };
    map.set_config(full).expect("same grid");
    c.bench_function("frontiers_960_full_map", |b| b.iter(|| map.frontiers(&cost)));
}

criterion_group!(benches, bench);
criterion_main!(benches);
