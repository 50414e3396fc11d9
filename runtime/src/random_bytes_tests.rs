//! The runtime's own payloads on random bytes: whatever another process wrote into shared memory,
//! no reader panics, slices past an array or reads a byte as another value.
//!
//! Every other pattern is fully random over the header (plus 4 random bytes anywhere): a random
//! `u32` count or size then nearly always exceeds its capacity, so those patterns test the
//! refusals and clamps. The other half are plausible: the same random bytes, then the sizes,
//! counts and ids set to values within range by the test, so the paths past the checks (slicing,
//! copying, decoding names) run as often. Each test counts both outcomes and requires many of
//! each ([`Tally`]). The bridge's checks on a peer's answer are in `bridge::random_bytes_tests`,
//! the recorder's canonical bodies in `recording::logged_tests`.

use crate::episode::{build_record, RecordExtras};
use crate::ipc::control::{Command, EnvStatus, MAX_EPISODE_ID};
use crate::messages::{
    EpisodeEnd, FalseTargetMarks, PlannerOverride, PolicyStats, MAX_COUNTER_NAME, MAX_FALSE_TARGET_CELLS,
    MAX_HELPER_COUNTERS, MAX_TRAJECTORY, NO_OBJECT,
};
use crate::record::StopReason;
use std::mem::offset_of;
use th_types::{Action, Category, EpisodeMetrics, NUM_CATEGORIES};

const PATTERNS: usize = 200_000;

/// splitmix64, seeded: fast and repeatable.
pub(crate) struct Rng(pub(crate) u64);

impl Rng {
    pub(crate) fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (`n` > 0).
    pub(crate) fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }

    /// A count within `0..=cap`: 0, the capacity itself, a small one or any.
    pub(crate) fn up_to(&mut self, cap: usize) -> usize {
        match self.below(8) {
            0 => 0,
            1 => cap,
            2..=4 => self.below(cap.min(16) + 1),
            _ => self.below(cap + 1),
        }
    }

    /// Uniform in `lo..hi`, finite.
    pub(crate) fn float(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * (self.next() >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// Runs `read` on `n` patterns of a `T`, reused: bytes `..head` random and 4 more anywhere; every
/// other pattern then goes through `plausible`, whose answer (what it set) `read` gets; random
/// patterns give `read` `None`.
pub(crate) fn fuzz<T: bytemuck::Pod, P>(
    n: usize,
    seed: u64,
    head: usize,
    mut plausible: impl FnMut(&mut T, &mut Rng) -> P,
    mut read: impl FnMut(&T, Option<P>),
) {
    let mut v: Box<T> = bytemuck::zeroed_box();
    let mut rng = Rng(seed);
    let size = size_of::<T>();
    for k in 0..n {
        let bytes = bytemuck::bytes_of_mut(&mut *v);
        for chunk in bytes[..head.min(size)].chunks_mut(8) {
            let r = rng.next().to_le_bytes();
            chunk.copy_from_slice(&r[..chunk.len()]);
        }
        for _ in 0..4 {
            let i = rng.below(size);
            bytes[i] = rng.next() as u8;
        }
        let set = (k % 2 == 1).then(|| plausible(&mut v, &mut rng));
        read(&v, set);
    }
}

/// How often a reader took each of its two ways (accepted or within capacity / refused or
/// clamped).
#[derive(Debug, Default)]
pub(crate) struct Tally {
    pub(crate) accepted: usize,
    pub(crate) refused: usize,
}

impl Tally {
    pub(crate) fn count(&mut self, accepted: bool) {
        match accepted {
            true => self.accepted += 1,
            false => self.refused += 1,
        }
    }

    /// Both ways ran at least `min` times: a reader whose accepting path is never reached is
    /// not tested by random bytes.
    pub(crate) fn assert_both(&self, min: usize, what: &str) {
        assert!(
            self.accepted >= min && self.refused >= min,
            "{what}: {} accepted, {} refused; each must be at least {min}",
            self.accepted,
            self.refused
        );
    }
}

#[test]
fn false_target_marks_readers_never_panic() {
    let mut dst = FalseTargetMarks::new_boxed();
    let head = offset_of!(FalseTargetMarks, cells) + 16;
    let mut t = Tally::default();
    fuzz::<FalseTargetMarks, ()>(
        PATTERNS,
        11,
        head,
        |m, r| m.num_cells = r.up_to(MAX_FALSE_TARGET_CELLS) as u32,
        |m, _| {
            let within = m.num_cells as usize <= MAX_FALSE_TARGET_CELLS;
            t.count(within);
            let want = if within {
                m.num_cells as usize
            } else {
                MAX_FALSE_TARGET_CELLS
            };
            assert_eq!(m.cells().len(), want, "{m:?}");
            dst.copy_from(m);
            assert_eq!(dst.cells(), m.cells());
            assert_eq!((dst.valid, dst.category, dst.step), (m.valid, m.category, m.step));
            let _ = format!("{m:?}");
        },
    );
    t.assert_both(PATTERNS / 4, "false-target cell counts");
}

#[test]
fn planner_override_reads_or_refuses_every_byte_pattern() {
    let (mut none, mut some, mut bad) = (0, 0, 0);
    fuzz::<PlannerOverride, ()>(
        PATTERNS,
        12,
        usize::MAX,
        |o, r| {
            o.active = r.below(3) as u8;
            o.action = r.below(8) as u8;
        },
        |o, _| match o.action() {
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
        },
    );
    let min = PATTERNS / 20;
    assert!(none > min && some > min && bad > min, "{none} {some} {bad}");
}

/// Plausible counters: `k` within capacity, each name either valid UTF-8 (1 to 32 bytes,
/// NUL-padded) or starting with a byte no UTF-8 text has; the counters a reader must give.
fn plausible_counters(s: &mut PolicyStats, r: &mut Rng) -> Vec<(String, u64)> {
    let k = r.up_to(MAX_HELPER_COUNTERS);
    s.num_counters = k as u32;
    let mut want = Vec::new();
    for i in 0..k {
        s.values[i] = r.next();
        if r.below(4) == 0 {
            s.names[i][0] = 0xff;
            continue;
        }
        let len = 1 + r.below(MAX_COUNTER_NAME);
        let name: String = (0..len).map(|_| (b'a' + r.below(26) as u8) as char).collect();
        s.names[i] = [0; MAX_COUNTER_NAME];
        s.names[i][..len].copy_from_slice(name.as_bytes());
        want.push((name, s.values[i]));
    }
    want
}

#[test]
fn policy_stats_counters_never_panic() {
    let head = offset_of!(PolicyStats, names) + 64;
    let (mut names, mut counts) = (Tally::default(), Tally::default());
    fuzz(PATTERNS, 13, head, plausible_counters, |s, want| {
        let got: Vec<(&str, u64)> = s.counters().collect();
        assert!(got.len() <= MAX_HELPER_COUNTERS);
        assert!(got
            .iter()
            .all(|(n, _)| n.len() <= MAX_COUNTER_NAME && !n.contains('\0')));
        counts.count(s.num_counters as usize <= MAX_HELPER_COUNTERS);
        if let Some(want) = want {
            let skipped = s.num_counters as usize - want.len();
            names.accepted += want.len();
            names.refused += skipped;
            let want: Vec<(&str, u64)> = want.iter().map(|(n, v)| (n.as_str(), *v)).collect();
            assert_eq!(got, want, "a valid name is read, an invalid one skipped");
        }
        let _ = format!("{s:?}");
    });
    counts.assert_both(PATTERNS / 4, "helper counter counts");
    names.assert_both(PATTERNS, "helper counter names");
}

#[test]
fn env_status_and_command_readers_never_panic() {
    let mut ids = Tally::default();
    fuzz(
        PATTERNS,
        14,
        usize::MAX,
        |s: &mut EnvStatus, r| {
            let len = r.up_to(MAX_EPISODE_ID);
            let id: String = (0..len).map(|_| (b'0' + r.below(75) as u8) as char).collect();
            s.set_episode_id(&id).expect("within capacity");
            id
        },
        |s, want| {
            let id = s.episode_id();
            // Each byte reads as at most one replacement character (3 bytes).
            assert!(id.len() <= 3 * MAX_EPISODE_ID);
            if let Some(want) = want {
                ids.count(want.len() < MAX_EPISODE_ID);
                assert_eq!(id, want);
            }
            let m: EpisodeMetrics = s.metrics.into();
            assert_eq!((m.success, m.steps), (s.metrics.success != 0, s.metrics.steps));
        },
    );
    // Ids shorter than the field (NUL-terminated) and filling it (no NUL).
    ids.assert_both(PATTERNS / 40, "episode ids");
    let mut starts = Tally::default();
    fuzz::<Command, ()>(
        PATTERNS,
        15,
        usize::MAX,
        |c, r| c.goal = r.below(NUM_CATEGORIES + 2) as u8,
        |c, _| {
            match c.episode_start() {
                Ok(start) => {
                    assert_eq!(start.goal.id(), c.goal);
                    assert_eq!(start.index, c.episode_index as usize);
                    assert_eq!((start.max_steps, start.scene_seed), (c.max_steps, c.scene_seed));
                }
                Err(e) => {
                    assert!(Category::from_id(c.goal).is_none());
                    assert!(e.contains(&c.goal.to_string()), "{e}");
                }
            }
            starts.count(c.episode_start().is_ok());
            let _ = c.action.action();
        },
    );
    starts.assert_both(PATTERNS / 4, "episode starts");
}

/// Plausible ends: a trajectory within capacity, a stop reason near the known ones, analysis
/// fields known or not.
fn plausible_end(e: &mut EpisodeEnd, r: &mut Rng) {
    e.num_points = r.up_to(MAX_TRAJECTORY) as u32;
    e.stop_reason = r.below(5) as u8;
    e.nearest_class = if r.below(2) == 0 {
        NO_OBJECT
    } else {
        r.below(30) as u8
    };
    e.nearest_m = if r.below(2) == 0 {
        f32::NAN
    } else {
        r.float(0.0, 20.0)
    };
}

#[test]
fn episode_end_builds_a_record_from_any_bytes() {
    let head = offset_of!(EpisodeEnd, trajectory) + 64;
    let mut t = Tally::default();
    fuzz(PATTERNS, 16, head, plausible_end, |e, _| {
        let within = e.num_points as usize <= MAX_TRAJECTORY;
        t.count(within);
        let want = if within {
            e.num_points as usize
        } else {
            MAX_TRAJECTORY
        };
        assert_eq!(e.trajectory().len(), want);
        let a = e.analysis();
        assert_eq!(a.nearest_class.is_none(), e.nearest_class == NO_OBJECT);
        assert_eq!(a.nearest_m.is_some(), e.nearest_m.is_finite());
    });
    t.assert_both(PATTERNS / 4, "trajectory lengths");
    // The whole record (its scan of the trajectory is longer): fewer patterns.
    let mut reasons = Tally::default();
    fuzz(20_000, 17, head, plausible_end, |e, _| {
        let r = build_record(e, RecordExtras::default());
        let known = e.stop_reason <= 2 || e.stop_reason == 4;
        reasons.count(known);
        if !known {
            assert_eq!(
                r.stop_reason,
                StopReason::Failed,
                "an unknown stop reason reads as failed"
            );
        } else {
            assert_eq!(r.stop_reason as u8, e.stop_reason);
        }
        let bits = |t: &[[f32; 2]]| t.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&r.trajectory), bits(e.trajectory()));
        assert_eq!(r.index, e.index as usize);
    });
    reasons.assert_both(2_000, "stop reasons");
}
