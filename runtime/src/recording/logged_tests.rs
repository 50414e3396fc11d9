//! The recorder's canonical bodies on random bytes (the scheme of `crate::random_bytes_tests`):
//! the recorder encodes whatever a stage wrote into shared memory, so [`Logged::encode`] must
//! never panic and must write the fixed header plus only the used part of each array, clamped to
//! its capacity. A body encoded from a header within capacity decodes to a value that encodes to
//! the same bytes; a body from a header past a capacity, and any body one byte short or long, is
//! refused.

use super::layout::Logged;
use crate::ipc::control::{Command, EnvStatus};
use crate::messages::{EpisodeEnd, FalseTargetMarks, PlannerOverride, PolicyStats};
use crate::random_bytes_tests::{fuzz, Rng, Tally};
use std::mem::offset_of;
use th_types::{
    ActionMsg, Detection, GtFrame, LongTermGoal, MapView, Observation, Segmentation, StageReport,
    MAX_DETECTIONS, MAX_HEIGHT, MAX_PIXELS, MAX_WIDTH, WINDOW_SIZE,
};

/// Patterns per large type: a random header encodes a full 2 MB frame.
const PATTERNS: usize = 2_000;

/// Encode and decode buffers, and the tally of headers within / past capacity.
#[derive(Default)]
struct Bodies {
    body: Vec<u8>,
    again: Vec<u8>,
    t: Tally,
}

impl Bodies {
    /// Encodes `v` (its body must be `want_len` bytes), decodes it into `back` and checks the
    /// outcome against `within`.
    fn round_trip<T: Logged>(&mut self, v: &T, want_len: usize, within: bool, back: &mut T) {
        self.body.clear();
        v.encode(&mut self.body);
        assert_eq!(self.body.len(), want_len, "the canonical body of {v:?}");
        self.t.count(within);
        match back.decode(&self.body) {
            Ok(()) => {
                assert!(within, "a body past a capacity was read: {v:?}");
                self.again.clear();
                back.encode(&mut self.again);
                assert!(
                    self.again == self.body,
                    "decoding and encoding again changed {v:?}"
                );
                assert!(back.decode(&self.body[..want_len - 1]).is_err(), "one byte short");
                self.body.push(0);
                assert!(back.decode(&self.body).is_err(), "one byte long");
            }
            Err(e) => assert!(!within, "a body within capacity was refused: {e}"),
        }
    }
}

/// An image size: small (0 included), the largest, wider than a frame but within the pixel
/// capacity, or any within the frame.
fn image_size(r: &mut Rng) -> (u32, u32) {
    let (w, h) = match r.below(4) {
        0 => (r.below(65), r.below(49)),
        1 => (MAX_WIDTH, MAX_HEIGHT),
        2 => {
            let w = MAX_WIDTH + 1 + r.below(1000);
            (w, r.below(MAX_PIXELS / w + 1))
        }
        _ => (r.below(MAX_WIDTH + 1), r.below(MAX_HEIGHT + 1)),
    };
    (w as u32, h as u32)
}

/// `w × h` and whether it fits the pixel capacity.
fn pixels(w: u32, h: u32) -> (usize, bool) {
    let p = u64::from(w) * u64::from(h);
    (p.min(MAX_PIXELS as u64) as usize, p <= MAX_PIXELS as u64)
}

#[test]
fn observation_bodies_round_trip_or_are_refused() {
    let (mut b, mut back) = (Bodies::default(), Observation::new_boxed());
    let head = offset_of!(Observation, rgb) + 16;
    fuzz::<Observation, ()>(
        PATTERNS,
        21,
        head,
        |o, r| (o.camera.width, o.camera.height) = image_size(r),
        |o, _| {
            let (p, within) = pixels(o.camera.width, o.camera.height);
            b.round_trip(o, offset_of!(Observation, rgb) + 7 * p, within, &mut back);
        },
    );
    b.t.assert_both(PATTERNS / 4, "observation bodies");
}

#[test]
fn gt_frame_bodies_round_trip_or_are_refused() {
    let (mut b, mut back) = (Bodies::default(), GtFrame::new_boxed());
    let head = offset_of!(GtFrame, instance) + 16;
    fuzz::<GtFrame, ()>(
        PATTERNS,
        22,
        head,
        |g, r| (g.width, g.height) = image_size(r),
        |g, _| {
            let (p, within) = pixels(g.width, g.height);
            b.round_trip(g, offset_of!(GtFrame, instance) + 3 * p, within, &mut back);
        },
    );
    b.t.assert_both(PATTERNS / 4, "gt frame bodies");
}

#[test]
fn segmentation_bodies_round_trip_or_are_refused() {
    let (mut b, mut back) = (Bodies::default(), Segmentation::new_boxed());
    let head = offset_of!(Segmentation, detections) + 3 * size_of::<Detection>();
    fuzz::<Segmentation, ()>(
        PATTERNS,
        23,
        head,
        |s, r| {
            (s.width, s.height) = image_size(r);
            s.num_detections = r.up_to(MAX_DETECTIONS) as u32;
        },
        |s, _| {
            let (p, fits) = pixels(s.width, s.height);
            let n = s.num_detections as usize;
            let len =
                offset_of!(Segmentation, detections) + n.min(MAX_DETECTIONS) * size_of::<Detection>() + p;
            b.round_trip(s, len, fits && n <= MAX_DETECTIONS, &mut back);
        },
    );
    b.t.assert_both(PATTERNS / 4, "segmentation bodies");
}

#[test]
fn map_view_bodies_round_trip_or_are_refused() {
    let (mut b, mut back) = (Bodies::default(), MapView::new_boxed());
    let head = offset_of!(MapView, frontiers) + 16;
    fuzz::<MapView, ()>(
        PATTERNS,
        24,
        head,
        |m, r| m.size = r.up_to(WINDOW_SIZE) as u32,
        |m, _| {
            let s = (m.size as usize).min(WINDOW_SIZE);
            let len = offset_of!(MapView, cells) + 4 * s * s;
            b.round_trip(m, len, m.size as usize <= WINDOW_SIZE, &mut back);
        },
    );
    b.t.assert_both(PATTERNS / 4, "map view bodies");
}

/// A payload logged whole: its body is its bytes, whatever they are, and only that length reads.
fn whole<T: Logged>(seed: u64) {
    let mut back: Box<T> = bytemuck::zeroed_box();
    let mut body = Vec::new();
    fuzz::<T, ()>(
        200,
        seed,
        usize::MAX,
        |_, _| (),
        |v, _| {
            body.clear();
            v.encode(&mut body);
            assert_eq!(body, bytemuck::bytes_of(v));
            back.decode(&body).expect("a body of the type's size");
            assert_eq!(bytemuck::bytes_of(&*back), body.as_slice());
            assert!(back.decode(&body[..body.len() - 1]).is_err());
            body.push(0);
            assert!(back.decode(&body).is_err());
        },
    );
}

#[test]
fn whole_bodies_round_trip_and_other_lengths_are_refused() {
    whole::<Command>(31);
    whole::<StageReport>(32);
    whole::<EnvStatus>(33);
    whole::<EpisodeEnd>(34);
    whole::<LongTermGoal>(35);
    whole::<FalseTargetMarks>(36);
    whole::<PlannerOverride>(37);
    whole::<PolicyStats>(38);
    whole::<ActionMsg>(39);
}
