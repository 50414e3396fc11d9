//! Every payload's readers on random bytes: a message another process wrote may hold anything,
//! and no accessor may panic or slice past its arrays on it. 1,000,000 patterns per payload type:
//! the header (every field before the large arrays) fully random, plus a few random bytes
//! inside the arrays.

use th_types::{
    ActionMsg, GoalKind, GtFrame, LongTermGoal, MapView, Observation, Segmentation, StageReport, StepCommand,
    MAX_DETECTIONS, MAX_FRONTIERS, MAX_PIXELS, WINDOW_CELLS, WINDOW_SIZE,
};

const PATTERNS: usize = 1_000_000;

/// splitmix64: a small, seeded, well-mixed generator (the test needs speed and repeatability,
/// not a crate).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }

    /// Random bytes over `head`, and `extra` random bytes at random places of the rest.
    fn scramble(&mut self, bytes: &mut [u8], head: usize, extra: usize) {
        for chunk in bytes[..head].chunks_mut(8) {
            let r = self.next().to_le_bytes();
            chunk.copy_from_slice(&r[..chunk.len()]);
        }
        for _ in 0..extra {
            let i = self.below(bytes.len());
            bytes[i] = self.next() as u8;
        }
    }

    /// A coordinate that is sometimes inside the window, sometimes far outside.
    fn coord(&mut self) -> usize {
        match self.next() % 4 {
            0 => self.below(WINDOW_SIZE),
            1 => self.below(4 * WINDOW_SIZE),
            2 => usize::MAX - self.below(4),
            _ => self.next() as u32 as usize,
        }
    }
}

/// Runs `read` on `PATTERNS` scrambles of a zeroed `T`.
fn fuzz<T: bytemuck::Pod>(seed: u64, head: usize, read: impl FnMut(&T, &mut Rng)) {
    fuzz_n(PATTERNS, seed, head, read)
}

fn fuzz_n<T: bytemuck::Pod>(n: usize, seed: u64, head: usize, mut read: impl FnMut(&T, &mut Rng)) {
    let mut v: Box<T> = bytemuck::zeroed_box();
    let mut rng = Rng(seed);
    for _ in 0..n {
        rng.scramble(bytemuck::bytes_of_mut(&mut *v), head.min(size_of::<T>()), 4);
        read(&v, &mut rng);
    }
}

#[test]
fn observation_readers_never_panic() {
    let head = std::mem::offset_of!(Observation, rgb);
    fuzz::<Observation>(1, head, |o, _| {
        assert!(o.pixels() <= MAX_PIXELS);
        assert_eq!(o.rgb_slice().len(), o.pixels() * 3);
        assert_eq!(o.depth_slice().len(), o.pixels());
        let _ = format!("{o:?}");
    });
}

#[test]
fn observation_copy_from_never_panics() {
    // A copy moves up to 2 MB: fewer patterns than the readers get.
    let mut dst = Observation::new_boxed();
    let head = std::mem::offset_of!(Observation, rgb);
    fuzz_n::<Observation>(20_000, 2, head, |o, _| {
        dst.copy_from(o);
        assert_eq!(dst.pixels(), o.pixels());
    });
}

#[test]
fn segmentation_readers_never_panic() {
    let head = std::mem::offset_of!(Segmentation, detections) + 3 * size_of::<th_types::Detection>();
    fuzz::<Segmentation>(3, head, |s, rng| {
        assert!(s.detections().len() <= MAX_DETECTIONS);
        assert!(s.category_slice().len() <= MAX_PIXELS);
        // Its Debug lists every detection: on one pattern in 256.
        if rng.below(256) == 0 {
            let _ = format!("{s:?}");
        }
    });
}

#[test]
fn map_view_readers_never_panic() {
    let head = std::mem::offset_of!(MapView, frontiers) + 3 * size_of::<th_types::Frontier>();
    fuzz::<MapView>(4, head, |m, rng| {
        assert!(m.frontiers().len() <= MAX_FRONTIERS);
        assert!(m.cells_slice().len() <= WINDOW_CELLS);
        let _ = m.at(rng.coord(), rng.coord());
        let _ = m.at_global(rng.next() as i32, rng.next() as i32);
        let _ = format!("{m:?}");
    });
}

#[test]
fn long_term_goal_readers_never_panic_and_bad_kinds_are_errors() {
    let head = std::mem::offset_of!(LongTermGoal, mask) + 16;
    let mut errors = 0usize;
    fuzz::<LongTermGoal>(5, head, |g, rng| {
        match g.kind() {
            Ok(k) => assert_eq!(GoalKind::from_u8(g.kind), Some(k)),
            Err(e) => {
                errors += 1;
                assert_eq!(e.value, g.kind);
                assert!(e.to_string().contains("LongTermGoal.kind"), "{e}");
            }
        }
        let _ = g.mask_get(rng.coord(), rng.coord());
        let _ = format!("{g:?}");
    });
    // 249 of 256 byte values name no kind.
    assert!(errors > PATTERNS * 9 / 10, "{errors}");
}

#[test]
fn long_term_goal_copy_and_mask_writes_never_panic() {
    let mut dst = LongTermGoal::new_boxed();
    let head = std::mem::offset_of!(LongTermGoal, mask) + 16;
    fuzz::<LongTermGoal>(6, head, |g, rng| {
        dst.copy_from(g);
        dst.mask_size = g.mask_size;
        dst.mask_set(rng.coord(), rng.coord());
    });
}

#[test]
fn gt_frame_readers_never_panic() {
    let head = std::mem::offset_of!(GtFrame, instance);
    fuzz::<GtFrame>(7, head, |g, _| {
        assert!(g.pixels() <= MAX_PIXELS);
        let _ = &g.instance[..g.pixels()];
        let _ = format!("{g:?}");
    });
}

#[test]
fn small_messages_read_or_refuse_every_byte_pattern() {
    let mut bad = 0usize;
    fuzz::<ActionMsg>(8, usize::MAX, |a, _| match a.action() {
        Ok(x) => assert_eq!(x as u8, a.action),
        Err(e) => {
            bad += 1;
            assert_eq!(e.value, a.action);
        }
    });
    assert!(bad > 0);
    fuzz::<StepCommand>(9, usize::MAX, |c, _| {
        let _ = th_types::StepKind::from_u8(c.kind);
        let _ = format!("{c:?}");
    });
    fuzz::<StageReport>(10, usize::MAX, |r, _| {
        let _ = th_types::StageId::from_u8(r.stage);
        let _ = format!("{r:?}");
    });
}
