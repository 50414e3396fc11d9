//! The runtime's own payloads and the bridge's answer on random bytes: whatever another process
//! wrote into shared memory, no reader panics, slices past an array or reads a byte as another
//! value. 1,000,000 patterns per payload type (fewer where one read moves megabytes), the header
//! fully random plus a few random bytes inside the arrays.

use crate::bridge::PeerObservation;
use crate::episode::{build_record, RecordExtras};
use crate::ipc::control::{Command, EnvStatus};
use crate::messages::{
    EpisodeEnd, FalseTargetMarks, PlannerOverride, PolicyStats, MAX_FALSE_TARGET_CELLS, MAX_HELPER_COUNTERS,
    MAX_TRAJECTORY,
};
use crate::record::StopReason;
use th_types::{Action, EpisodeMetrics};

const PATTERNS: usize = 1_000_000;

/// splitmix64, seeded: fast and repeatable.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
}

/// Runs `read` on `n` scrambles of a zeroed `T`: bytes `..head` random, and 4 more anywhere.
fn fuzz<T: bytemuck::Pod>(n: usize, seed: u64, head: usize, mut read: impl FnMut(&T)) {
    let mut v: Box<T> = bytemuck::zeroed_box();
    let mut rng = Rng(seed);
    let size = size_of::<T>();
    for _ in 0..n {
        let bytes = bytemuck::bytes_of_mut(&mut *v);
        for chunk in bytes[..head.min(size)].chunks_mut(8) {
            let r = rng.next().to_le_bytes();
            chunk.copy_from_slice(&r[..chunk.len()]);
        }
        for _ in 0..4 {
            let i = (rng.next() % size as u64) as usize;
            bytes[i] = rng.next() as u8;
        }
        read(&v);
    }
}

#[test]
fn false_target_marks_readers_never_panic() {
    let mut dst = FalseTargetMarks::new_boxed();
    let head = std::mem::offset_of!(FalseTargetMarks, cells) + 16;
    fuzz::<FalseTargetMarks>(PATTERNS, 11, head, |m| {
        assert!(m.cells().len() <= MAX_FALSE_TARGET_CELLS);
        dst.copy_from(m);
        let _ = format!("{m:?}");
    });
}

#[test]
fn planner_override_reads_or_refuses_every_byte_pattern() {
    let (mut none, mut some, mut bad) = (0, 0, 0);
    fuzz::<PlannerOverride>(PATTERNS, 12, usize::MAX, |o| match o.action() {
        Ok(None) => {
            assert_eq!(o.active, 0);
            none += 1;
        }
        Ok(Some(a)) => {
            assert_eq!((o.active, a as u8), (1, o.action));
            some += 1;
        }
        Err(e) => {
            assert!(o.active > 1 || Action::from_u8(o.action).is_none(), "{e}");
            bad += 1;
        }
    });
    assert!(none > 0 && some > 0 && bad > 0, "{none} {some} {bad}");
}

#[test]
fn policy_stats_counters_never_panic() {
    let head = std::mem::offset_of!(PolicyStats, names) + 64;
    fuzz::<PolicyStats>(PATTERNS, 13, head, |s| {
        assert!(s.counters().count() <= MAX_HELPER_COUNTERS);
    });
}

#[test]
fn env_status_and_command_readers_never_panic() {
    fuzz::<EnvStatus>(PATTERNS, 14, usize::MAX, |s| {
        assert!(s.episode_id().len() <= 4 * crate::ipc::control::MAX_EPISODE_ID);
        let m: EpisodeMetrics = s.metrics.into();
        let _ = m.success;
    });
    fuzz::<Command>(PATTERNS, 15, usize::MAX, |c| {
        if let Ok(start) = c.episode_start() {
            assert_eq!(start.goal.id(), c.goal);
        }
        let _ = c.action.action();
    });
}

#[test]
fn episode_end_builds_a_record_from_any_bytes() {
    let head = std::mem::offset_of!(EpisodeEnd, trajectory) + 64;
    fuzz::<EpisodeEnd>(PATTERNS, 16, head, |e| {
        assert!(e.trajectory().len() <= MAX_TRAJECTORY);
        let _ = e.analysis();
    });
    // The whole record (its scan of the trajectory is longer): fewer patterns.
    fuzz::<EpisodeEnd>(50_000, 17, head, |e| {
        let r = build_record(e, RecordExtras::default());
        if e.stop_reason == 3 || e.stop_reason > 4 {
            assert_eq!(
                r.stop_reason,
                StopReason::Failed,
                "an unknown stop reason reads as failed"
            );
        }
        assert!(r.trajectory.len() <= MAX_TRAJECTORY);
    });
}

#[test]
fn peer_observations_are_checked_or_refused_never_a_panic() {
    // The bridge's checks copy up to 2 MB per answer: 20,000 patterns, the header random.
    let head = std::mem::offset_of!(PeerObservation, rgb) + 16;
    let (mut ok, mut refused) = (0, 0);
    let mut obs = th_types::Observation::new_boxed();
    fuzz::<PeerObservation>(20_000, 18, head, |p| {
        let cmd = crate::bridge::PeerCommand {
            episode_index: p.episode_index,
            width: p.width,
            height: p.height,
            ..Default::default()
        };
        match crate::bridge::check_answer(p, &cmd, &mut obs) {
            Ok(()) => {
                assert!(obs.pose.x.is_finite() && obs.tilt_deg.abs() <= 90.0);
                ok += 1;
            }
            Err(what) => {
                assert!(!what.is_empty());
                refused += 1;
            }
        }
    });
    // Random headers nearly always fail a check (a width past 640, a goal past 5, ...).
    assert!(refused > 19_000, "{ok} {refused}");
}
