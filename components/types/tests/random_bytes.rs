//! Every payload's readers on random bytes: a message another process wrote may hold anything,
//! and no accessor may panic or slice past its arrays on it. 1,000,000 patterns per payload type
//! (fewer where one read copies megabytes): the header (every field before the large arrays)
//! fully random, plus a few random bytes inside the arrays. A random `u32` size or count nearly
//! always exceeds its capacity, so every other pattern then gets plausible sizes and counts
//! (within capacity, small ones often): each test counts the patterns within and past capacity
//! and requires many of both, so the slicing of used parts is tested as well as the clamps.

use th_types::{
    ActionMsg, GoalKind, GtFrame, LongTermGoal, MapView, Observation, Segmentation, StageReport, StepCommand,
    MAX_DETECTIONS, MAX_FRONTIERS, MAX_HEIGHT, MAX_PIXELS, MAX_WIDTH, WINDOW_CELLS, WINDOW_SIZE,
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

    /// A count within `0..=cap`: 0, the capacity itself, a small one or any.
    fn up_to(&mut self, cap: usize) -> usize {
        match self.below(8) {
            0 => 0,
            1 => cap,
            2..=4 => self.below(cap.min(16) + 1),
            _ => self.below(cap + 1),
        }
    }

    /// An image size within the pixel capacity: small, the largest frame or any frame.
    fn image_size(&mut self) -> (u32, u32) {
        let (w, h) = match self.below(3) {
            0 => (self.below(65), self.below(49)),
            1 => (MAX_WIDTH, MAX_HEIGHT),
            _ => (self.below(MAX_WIDTH + 1), self.below(MAX_HEIGHT + 1)),
        };
        (w as u32, h as u32)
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

    /// A coordinate that is sometimes inside a window of side `side`, sometimes far outside.
    fn coord(&mut self, side: usize) -> usize {
        match self.next() % 5 {
            0 | 1 => self.below(side + 2),
            2 => self.below(4 * WINDOW_SIZE),
            3 => usize::MAX - self.below(4),
            _ => self.next() as u32 as usize,
        }
    }
}

/// Counts of patterns within a capacity (or naming a valid value) and past it (or naming none).
#[derive(Debug, Default)]
struct Tally {
    within: usize,
    past: usize,
}

impl Tally {
    fn count(&mut self, within: bool) {
        match within {
            true => self.within += 1,
            false => self.past += 1,
        }
    }

    /// Both ran at least `min` times.
    fn assert_both(&self, min: usize, what: &str) {
        assert!(
            self.within >= min && self.past >= min,
            "{what}: {} read as they are, {} clamped or refused; each must be at least {min}",
            self.within,
            self.past
        );
    }
}

/// `w × h` within the pixel capacity?
fn fits(w: u32, h: u32) -> bool {
    u64::from(w) * u64::from(h) <= MAX_PIXELS as u64
}

/// Runs `read` on `n` scrambles of a zeroed `T` (reused); every other one then goes through
/// `plausible`.
fn fuzz_n<T: bytemuck::Pod>(
    n: usize,
    seed: u64,
    head: usize,
    mut plausible: impl FnMut(&mut T, &mut Rng),
    mut read: impl FnMut(&T, &mut Rng),
) {
    let mut v: Box<T> = bytemuck::zeroed_box();
    let mut rng = Rng(seed);
    for k in 0..n {
        rng.scramble(bytemuck::bytes_of_mut(&mut *v), head.min(size_of::<T>()), 4);
        if k % 2 == 1 {
            plausible(&mut v, &mut rng);
        }
        read(&v, &mut rng);
    }
}

fn fuzz<T: bytemuck::Pod>(
    seed: u64,
    head: usize,
    plausible: impl FnMut(&mut T, &mut Rng),
    read: impl FnMut(&T, &mut Rng),
) {
    fuzz_n(PATTERNS, seed, head, plausible, read)
}

fn plausible_frame(o: &mut Observation, r: &mut Rng) {
    (o.camera.width, o.camera.height) = r.image_size();
}

#[test]
fn observation_readers_never_panic() {
    let head = std::mem::offset_of!(Observation, rgb);
    let mut t = Tally::default();
    fuzz::<Observation>(1, head, plausible_frame, |o, _| {
        let (w, h) = (o.camera.width, o.camera.height);
        t.count(fits(w, h));
        let want = if fits(w, h) { (w * h) as usize } else { MAX_PIXELS };
        assert_eq!(o.pixels(), want);
        assert_eq!(o.rgb_slice().len(), want * 3);
        assert_eq!(o.depth_slice().len(), want);
        let _ = format!("{o:?}");
    });
    t.assert_both(PATTERNS / 4, "observation sizes");
}

#[test]
fn observation_copy_from_never_panics() {
    // A copy moves up to 2 MB: fewer patterns than the readers get.
    let mut dst = Observation::new_boxed();
    let head = std::mem::offset_of!(Observation, rgb);
    let mut t = Tally::default();
    fuzz_n::<Observation>(20_000, 2, head, plausible_frame, |o, _| {
        t.count(fits(o.camera.width, o.camera.height));
        dst.copy_from(o);
        assert_eq!(dst.pixels(), o.pixels());
        assert_eq!(dst.rgb_slice(), o.rgb_slice());
        assert!(
            bytemuck::cast_slice::<f32, u8>(dst.depth_slice())
                == bytemuck::cast_slice::<f32, u8>(o.depth_slice())
        );
    });
    t.assert_both(4_000, "copied observation sizes");
}

#[test]
fn segmentation_readers_never_panic() {
    let head = std::mem::offset_of!(Segmentation, detections) + 3 * size_of::<th_types::Detection>();
    let (mut sizes, mut counts) = (Tally::default(), Tally::default());
    fuzz::<Segmentation>(
        3,
        head,
        |s, r| {
            (s.width, s.height) = r.image_size();
            s.num_detections = r.up_to(MAX_DETECTIONS) as u32;
        },
        |s, rng| {
            let n = s.num_detections as usize;
            counts.count(n <= MAX_DETECTIONS);
            assert_eq!(s.detections().len(), n.min(MAX_DETECTIONS));
            sizes.count(fits(s.width, s.height));
            let p = if fits(s.width, s.height) {
                (s.width * s.height) as usize
            } else {
                MAX_PIXELS
            };
            assert_eq!(s.category_slice().len(), p);
            // Its Debug lists every detection: on one pattern in 256.
            if rng.below(256) == 0 {
                let _ = format!("{s:?}");
            }
        },
    );
    sizes.assert_both(PATTERNS / 4, "segmentation sizes");
    counts.assert_both(PATTERNS / 4, "detection counts");
}

#[test]
fn map_view_readers_never_panic() {
    let head = std::mem::offset_of!(MapView, frontiers) + 3 * size_of::<th_types::Frontier>();
    let (mut sides, mut counts, mut cells) = (Tally::default(), Tally::default(), Tally::default());
    fuzz::<MapView>(
        4,
        head,
        |m, r| {
            m.size = r.up_to(WINDOW_SIZE) as u32;
            m.num_frontiers = r.up_to(MAX_FRONTIERS) as u32;
            m.origin_row = r.below(2000) as i32 - 1000;
            m.origin_col = r.below(2000) as i32 - 1000;
        },
        |m, rng| {
            let n = m.num_frontiers as usize;
            counts.count(n <= MAX_FRONTIERS);
            assert_eq!(m.frontiers().len(), n.min(MAX_FRONTIERS));
            let side = (m.size as usize).min(WINDOW_SIZE);
            sides.count(m.size as usize <= WINDOW_SIZE);
            assert_eq!(m.side(), side);
            assert_eq!(m.cells_slice().len(), side * side);
            assert!(side * side <= WINDOW_CELLS);
            let (r, c) = (rng.coord(side), rng.coord(side));
            let inside = r < side && c < side;
            cells.count(inside);
            let want = if inside { m.cells[r * side + c] } else { 0 };
            assert_eq!(m.at(r, c), want);
            if let (Ok(gr), Ok(gc)) = (i32::try_from(r), i32::try_from(c)) {
                let (gr, gc) = (gr.wrapping_add(m.origin_row), gc.wrapping_add(m.origin_col));
                let _ = m.at_global(gr, gc);
            }
            let _ = m.at_global(rng.next() as i32, rng.next() as i32);
            // Its Debug lists every frontier: on one pattern in 16.
            if rng.below(16) == 0 {
                let _ = format!("{m:?}");
            }
        },
    );
    sides.assert_both(PATTERNS / 4, "window sides");
    counts.assert_both(PATTERNS / 4, "frontier counts");
    cells.assert_both(PATTERNS / 20, "cells inside and outside the window");
}

#[test]
fn long_term_goal_readers_never_panic_and_bad_kinds_are_errors() {
    let head = std::mem::offset_of!(LongTermGoal, mask) + 16;
    let mut kinds = Tally::default();
    fuzz::<LongTermGoal>(
        5,
        head,
        |g, r| {
            g.kind = r.below(9) as u8;
            g.mask_size = r.up_to(WINDOW_SIZE) as u32;
        },
        |g, rng| {
            match g.kind() {
                Ok(k) => assert_eq!(GoalKind::from_u8(g.kind), Some(k)),
                Err(e) => {
                    assert_eq!(e.value, g.kind);
                    assert!(e.to_string().contains("LongTermGoal.kind"), "{e}");
                }
            }
            kinds.count(g.kind().is_ok());
            let side = (g.mask_size as usize).min(WINDOW_SIZE);
            let (r, c) = (rng.coord(side), rng.coord(side));
            if r >= side || c >= side {
                assert!(!g.mask_get(r, c));
            }
            let _ = format!("{g:?}");
        },
    );
    kinds.assert_both(PATTERNS / 4, "goal kinds");
}

#[test]
fn long_term_goal_copy_and_mask_writes_never_panic() {
    let mut dst = LongTermGoal::new_boxed();
    let head = std::mem::offset_of!(LongTermGoal, mask) + 16;
    let mut cells = Tally::default();
    fuzz::<LongTermGoal>(
        6,
        head,
        |g, r| g.mask_size = r.up_to(WINDOW_SIZE) as u32,
        |g, rng| {
            dst.copy_from(g);
            assert_eq!((dst.kind, dst.mask_size, dst.row), (g.kind, g.mask_size, g.row));
            let side = (g.mask_size as usize).min(WINDOW_SIZE);
            let (r, c) = (rng.coord(side), rng.coord(side));
            dst.mask_set(r, c);
            let inside = r < side && c < side;
            cells.count(inside);
            assert_eq!(
                dst.mask_get(r, c),
                inside,
                "a set cell reads back, one outside is ignored"
            );
        },
    );
    cells.assert_both(PATTERNS / 20, "mask cells inside and outside");
}

#[test]
fn gt_frame_readers_never_panic() {
    let head = std::mem::offset_of!(GtFrame, instance);
    let mut t = Tally::default();
    fuzz::<GtFrame>(
        7,
        head,
        |g, r| (g.width, g.height) = r.image_size(),
        |g, _| {
            t.count(fits(g.width, g.height));
            let want = if fits(g.width, g.height) {
                (g.width * g.height) as usize
            } else {
                MAX_PIXELS
            };
            assert_eq!(g.pixels(), want);
            let _ = &g.instance[..g.pixels()];
            let _ = format!("{g:?}");
        },
    );
    t.assert_both(PATTERNS / 4, "gt frame sizes");
}

#[test]
fn small_messages_read_or_refuse_every_byte_pattern() {
    let mut actions = Tally::default();
    fuzz::<ActionMsg>(
        8,
        usize::MAX,
        |a, r| a.action = r.below(8) as u8,
        |a, _| {
            match a.action() {
                Ok(x) => assert_eq!(x as u8, a.action),
                Err(e) => assert_eq!(e.value, a.action),
            }
            actions.count(a.action().is_ok());
        },
    );
    actions.assert_both(PATTERNS / 4, "actions");
    let mut kinds = Tally::default();
    fuzz::<StepCommand>(
        9,
        usize::MAX,
        |c, r| c.kind = r.below(4) as u8,
        |c, _| {
            kinds.count(th_types::StepKind::from_u8(c.kind).is_some());
            let _ = format!("{c:?}");
        },
    );
    kinds.assert_both(PATTERNS / 4, "step kinds");
    let mut stages = Tally::default();
    fuzz::<StageReport>(
        10,
        usize::MAX,
        |s, r| s.stage = r.below(7) as u8,
        |s, _| {
            stages.count(th_types::StageId::from_u8(s.stage).is_some());
            let _ = format!("{s:?}");
        },
    );
    stages.assert_both(PATTERNS / 4, "stage ids");
}
