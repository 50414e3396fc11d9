//! Speed of the simulated detector on a 640x480 frame (not a unit test: run with
//! `cargo test --release -p th-perception --test timing -- --ignored --nocapture`).

mod common;

use common::{Fixture, Rect};
use std::time::Instant;
use th_perception::{Segmenter, SimulatedDetector, SimulatedDetectorConfig};
use th_types::ObjectClass;

#[test]
#[ignore = "timing; run in release with --ignored --nocapture"]
fn simulated_detector_640x480_median() {
    let (w, h) = (640, 480);
    let classes = [
        ObjectClass::Chair,
        ObjectClass::Sofa,
        ObjectClass::Cabinet,
        ObjectClass::Sink,
        ObjectClass::Picture,
        ObjectClass::Bed,
        ObjectClass::Vase,
        ObjectClass::Table,
    ];
    // 32 instances of varied size and depth over a wall/floor background.
    let rects: Vec<Rect> = (0..32)
        .map(|k| {
            let (c, r) = (k % 8, k / 8);
            Rect::new(
                k as u16 + 1,
                classes[k % 8],
                c * 80 + 5,
                r * 120 + 5,
                40 + (k * 7) % 35,
                60 + (k * 11) % 50,
                1.0 + (k % 5) as f32,
            )
        })
        .collect();
    let cfg = SimulatedDetectorConfig {
        spurious_rate: 1.0,
        ..SimulatedDetectorConfig::default()
    };
    let mut det = SimulatedDetector::new(cfg).unwrap();
    let mut f = Fixture::new(w, h);
    let mut times = Vec::new();
    for step in 0..300 {
        f.draw(1, step, ObjectClass::Wall, 3.0, &rects);
        let t = Instant::now();
        det.segment(&f.obs, Some(&f.gt), &mut f.seg).unwrap();
        times.push(th_types::clock::ms_since(t));
    }
    let slowest = times
        .iter()
        .enumerate()
        .fold((0, 0.0), |a, (i, &t)| if t > a.1 { (i, t) } else { a });
    println!("slowest frame: #{} at {:.3} ms", slowest.0, slowest.1);
    times.sort_by(f64::total_cmp);
    let q = |p: f64| th_types::stats::quantile(&times, p).unwrap_or(f64::NAN);
    let (med, p99) = (q(0.5), q(0.99));
    println!("simulated detector 640x480, 32 instances: median {med:.3} ms, p99 {p99:.3} ms");
}

/// Share of synthetic episodes in which the default detector shows the goal category on something
/// that is not the goal (a false target): a room of look-alikes seen for 100 frames at 1.5–4 m.
/// An estimate for calibration, not a specification; run with `--ignored --nocapture`.
#[test]
#[ignore = "calibration estimate; run with --ignored --nocapture"]
fn false_target_share_of_synthetic_episodes() {
    let (w, h) = (160, 120);
    let room = [
        ObjectClass::Sink,
        ObjectClass::Cabinet,
        ObjectClass::Cabinet,
        ObjectClass::Picture,
        ObjectClass::Armchair,
        ObjectClass::Vase,
        ObjectClass::ChestOfDrawers,
        ObjectClass::Bathtub,
        ObjectClass::Table,
        ObjectClass::Shelf,
    ];
    let mut det = SimulatedDetector::new(SimulatedDetectorConfig::default()).unwrap();
    let mut f = Fixture::new(w, h);
    let episodes = 300u64;
    let mut per_goal = [0usize; 6];
    for ep in 0..episodes {
        let mut seen = [false; 6];
        for step in 0..100u32 {
            let rects: Vec<Rect> = room
                .iter()
                .enumerate()
                .map(|(k, &c)| {
                    let d = 1.5 + 2.5 * ((step as f32 * 0.05 + k as f32).sin()).abs();
                    Rect::new(k as u16 + 1, c, (k % 5) * 32 + 2, (k / 5) * 60 + 4, 26, 50, d)
                })
                .collect();
            f.draw(ep, step, ObjectClass::Wall, 3.0, &rects);
            det.segment(&f.obs, Some(&f.gt), &mut f.seg).unwrap();
            for i in 0..w * h {
                let label = f.seg.category[i];
                let truth = ObjectClass::from_id(f.gt.class[i]).category().map(|c| c.id());
                if (label as usize) < 6 && (f.gt.instance[i] == 0 || truth != Some(label)) {
                    seen[label as usize] = true;
                }
            }
        }
        for g in 0..6 {
            per_goal[g] += seen[g] as usize;
        }
    }
    let share: Vec<f64> = per_goal.iter().map(|&n| n as f64 / episodes as f64).collect();
    println!(
        "share of episodes with a false target, per goal (chair, bed, plant, toilet, tv, sofa): {share:.3?}"
    );
    println!("mean over goals: {:.3}", share.iter().sum::<f64>() / 6.0);
}
