//! The checks on a peer's answer on random bytes (see `crate::random_bytes_tests` for the
//! scheme): a random header fails a check nearly always, so every other pattern is a plausible
//! answer (the size of the command's camera, a goal id, a finite pose, flags of 0 or 1) with
//! at most one field broken. An answer with nothing broken must pass and be copied pixel for
//! pixel; one with a broken field must be refused with an error naming that field.

use super::checks::check_into;
use super::contract::{PeerCommand, PeerObservation};
use crate::random_bytes_tests::{fuzz, Rng, Tally};
use std::collections::BTreeMap;
use th_types::{Observation, MAX_HEIGHT, MAX_WIDTH, NUM_GOAL_CATEGORIES};

const PATTERNS: usize = 20_000;

/// What a plausible answer was checked against, and the words of the error its broken field
/// must give (`None`: nothing broken).
struct Plausible {
    cmd: PeerCommand,
    broken: Option<&'static str>,
}

/// A valid answer, then one field broken in half of the patterns.
fn plausible_answer(p: &mut PeerObservation, r: &mut Rng) -> Plausible {
    // Mostly small frames (every pixel is checked and copied), the largest one in 50.
    let (w, h) = match r.below(50) {
        0 => (MAX_WIDTH, MAX_HEIGHT),
        _ => (1 + r.below(64), 1 + r.below(48)),
    };
    p.episode_index = r.next() % 1000;
    p.width = w as u32;
    p.height = h as u32;
    p.goal = r.below(NUM_GOAL_CATEGORIES) as u32;
    p.x = r.float(-50.0, 50.0);
    p.y = r.float(-50.0, 50.0);
    p.yaw = r.float(-3.2, 3.2);
    p.tilt_deg = r.float(-90.0, 90.0);
    p.done = r.below(2) as u8;
    p.collided = r.below(2) as u8;
    p.has_metrics = r.below(2) as u8;
    for v in [&mut p.success, &mut p.spl, &mut p.soft_spl, &mut p.dtg] {
        *v = r.float(0.0, 10.0);
    }
    // Readings a peer may send that are read as "none".
    for bad in [f32::NAN, -1.0, f32::INFINITY] {
        p.depth[r.below(w * h)] = bad;
    }
    p.depth[r.below(w * h)] = r.float(0.0, 5.0);
    let mut cmd = PeerCommand {
        episode_index: p.episode_index,
        width: p.width,
        height: p.height,
        hfov_deg: 79.0,
        camera_height_m: 0.88,
        min_depth_m: 0.5,
        max_depth_m: 5.0,
        ..Default::default()
    };
    let broken = match r.below(20) {
        0 => {
            p.episode_index += 1 + r.below(5) as u64;
            Some("`episode_index`")
        }
        1 => {
            match r.below(3) {
                0 => p.width = 0,
                1 => p.height = (MAX_HEIGHT + 1 + r.below(10_000)) as u32,
                _ => p.width = (MAX_WIDTH + 1) as u32,
            }
            cmd.width = p.width;
            cmd.height = p.height;
            Some("is outside 1x1")
        }
        2 => {
            cmd.height = if p.height > 1 { p.height - 1 } else { 2 };
            Some("differs from the camera")
        }
        3 => {
            p.goal = (NUM_GOAL_CATEGORIES + r.below(1000)) as u32;
            Some("`goal`")
        }
        4 => {
            *[&mut p.x, &mut p.y, &mut p.yaw][r.below(3)] = [f32::NAN, f32::INFINITY][r.below(2)];
            Some("pose field")
        }
        5 => {
            p.tilt_deg = if r.below(2) == 0 {
                90.5
            } else {
                -91.0 - r.float(0.0, 100.0)
            };
            Some("`tilt_deg`")
        }
        6 => {
            p.done = 2 + r.below(254) as u8;
            Some("`done`")
        }
        7 => {
            p.collided = 2 + r.below(254) as u8;
            Some("`collided`")
        }
        8 => {
            p.has_metrics = 2 + r.below(254) as u8;
            Some("`has_metrics`")
        }
        9 => {
            p.has_metrics = 1;
            p.spl = f32::NAN;
            Some("metric `spl`")
        }
        _ => None,
    };
    Plausible { cmd, broken }
}

#[test]
fn peer_observations_are_checked_or_refused_never_a_panic() {
    let head = std::mem::offset_of!(PeerObservation, rgb) + 16;
    let mut t = Tally::default();
    let mut refusals: BTreeMap<&str, usize> = BTreeMap::new();
    let mut obs = Observation::new_boxed();
    fuzz(PATTERNS, 18, head, plausible_answer, |p, set| {
        // A random answer is checked against a command of its own size and episode.
        let cmd = set.as_ref().map_or(
            PeerCommand {
                episode_index: p.episode_index,
                width: p.width,
                height: p.height,
                ..Default::default()
            },
            |s| s.cmd,
        );
        let broken = set.as_ref().and_then(|s| s.broken);
        match check_into(p, &cmd, &mut obs) {
            Ok(a) => {
                t.accepted += 1;
                assert!(set.is_none() || broken.is_none(), "{broken:?} passed the checks");
                let n = (p.width * p.height) as usize;
                assert_eq!((obs.camera.width, obs.camera.height), (p.width, p.height));
                assert_eq!(obs.camera.max_depth_m, cmd.max_depth_m);
                assert_eq!((obs.pose.x, obs.tilt_deg, obs.step), (p.x, p.tilt_deg, p.step));
                assert_eq!(a.goal.id() as u32, p.goal);
                assert_eq!((a.done, a.collided), (p.done == 1, p.collided == 1));
                assert_eq!(a.metrics.is_some(), p.has_metrics == 1);
                assert_eq!(obs.rgb[..3 * n], p.rgb[..3 * n]);
                let mut bad = 0;
                for (&got, &sent) in obs.depth[..n].iter().zip(&p.depth[..n]) {
                    if sent.is_finite() && sent >= 0.0 {
                        assert_eq!(got, sent);
                    } else {
                        assert_eq!(got, 0.0, "a reading of {sent} is read as none");
                        bad += 1;
                    }
                }
                assert_eq!(a.bad_depth, bad);
            }
            Err(what) => {
                t.refused += 1;
                assert!(!what.is_empty());
                if let Some(field) = broken {
                    assert!(what.contains(field), "broke {field}, refused for: {what}");
                    *refusals.entry(field).or_default() += 1;
                }
            }
        }
    });
    t.assert_both(PATTERNS / 10, "peer answers");
    // Each check refused its broken field many times (10 fields, each broken in 1/20 of the
    // plausible patterns).
    assert_eq!(refusals.len(), 10, "{refusals:?}");
    assert!(refusals.values().all(|&k| k > PATTERNS / 100), "{refusals:?}");
}
