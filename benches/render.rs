//! Criterion bench of the rasterizer: one 640x480 frame (RGB + depth + instance + class) of a
//! generated `hm3d-v2` house from a fixed set of agent-like poses.
use criterion::{criterion_group, criterion_main, Criterion};
use th_types::CameraIntrinsics;
use th_world::render::{bench, Frame, Renderer};

fn render(c: &mut Criterion) {
    let scene = th_world::Preset::from_name("hm3d-v2")
        .ok()
        .and_then(|p| th_world::generate_scene(p, 0).ok())
        .unwrap_or_else(|| bench::synthetic_house(0));
    let intr = CameraIntrinsics::default();
    let poses = bench::random_poses(&scene, 64, intr.camera_height_m, 1);
    let mut renderer = Renderer::new(&scene.mesh);
    let mut frame = Frame::new(&intr);
    let mut i = 0;
    c.bench_function("render_640x480_hm3d_v2", |b| {
        b.iter(|| {
            i = (i + 1) % poses.len();
            renderer.render(&poses[i], &intr, frame.output()).expect("render");
        })
    });
}

criterion_group!(benches, render);
criterion_main!(benches);
