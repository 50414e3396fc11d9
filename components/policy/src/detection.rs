//! The Detection Helper (paper §IV-B-3) and the plain L3MVN target rule.
//!
//! Each step, the target's map channel is read ("live" cells = target cells not recorded as a
//! false target). With the helper:
//! * once a detection was verified, the largest 8-connected blob of live cells is the final goal
//!   (released L3MVN `agents/sem_exp.py`);
//! * otherwise, when there are live cells and this frame's segmentation reports the target, the
//!   [`Verifier`] double-checks the frame: yes → verified; no → the live cells become a false
//!   target (a [`FalseTargetMark`] for the mapping stage; ignored here at once); unknown → as
//!   configured. Live cells without a detection in the current frame wait for one (the verifier
//!   needs the frame that shows the object);
//! * after `detection_threshold` steps with no verified target and a false target recorded, the
//!   largest false-target blob becomes the goal ([`th_types::GoalKind::FalseTarget`]).
//!
//! Without the helper (L3MVN), any target cell in the map is the goal at once.

use crate::config::UnknownVerdict;
use crate::fusion::{FusionConfig, TargetFusion};
use crate::regions::{largest_region, Region};
use crate::stats::HelperStats;
use crate::verifier::{SensorFrame, Verdict, Verifier, VerifyRequest};
use std::collections::HashSet;
use th_types::map_view::category_bit;
use th_types::{Category, Detection, MapView, Segmentation, MAP_BITS_FALSE_TARGET};

/// A request to move cells of the target channel to the false-target channel.
///
/// The policy cannot write the map; the runtime forwards this to the mapping stage, which should
/// clear `category`'s bit and set the false-target bit (bit 16) on every cell of `cells`. The
/// frame part (`frame_bbox`, `frame_pixels`) identifies the rejected detection in the image of
/// `step`. [`FalseTargetMark::write_into`] encodes it as a fixed-size `LongTermGoal` mask for IPC.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FalseTargetMark {
    pub episode: u64,
    pub step: u32,
    pub category: Category,
    /// Global-map cells (row, col) judged false.
    pub cells: Vec<(i32, i32)>,
    /// The rejected detection's box in the frame: x0, y0, x1, y1 (pixels).
    pub frame_bbox: [u16; 4],
    /// Mask pixels of the rejected detection.
    pub frame_pixels: u32,
}

impl FalseTargetMark {
    /// Encodes the cells as a `LongTermGoal` region (kind FalseTarget) on the given window, for a
    /// zero-copy channel; cells outside the window are dropped.
    pub fn write_into(&self, out: &mut th_types::LongTermGoal, origin_row: i32, origin_col: i32, size: u32) {
        out.episode = self.episode;
        out.step = self.step;
        out.begin_mask(th_types::GoalKind::FalseTarget, origin_row, origin_col, size);
        for &(r, c) in &self.cells {
            let (wr, wc) = (r - origin_row, c - origin_col);
            if wr >= 0 && wc >= 0 && (wr as u32) < size && (wc as u32) < size {
                out.mask_set(wr as usize, wc as usize);
            }
        }
        if let Some(&(r, c)) = self.cells.first() {
            out.row = r;
            out.col = c;
        }
    }
}

/// What the detection logic asks of the goal this step.
#[derive(Debug, Clone, PartialEq)]
pub enum TargetGoal {
    /// The target blob (verified, or unverified without the helper); window cells.
    Target(Region),
    /// The recorded false target after detection_threshold; window cells.
    FalseTarget(Region),
}

/// The largest blob of the target channel (L3MVN rule, no verification).
pub fn plain_target(map: &MapView, target: Category) -> Option<TargetGoal> {
    let bit = category_bit(target.id());
    let g = largest_region(map, |_, b| b & bit != 0);
    (!g.is_empty()).then_some(TargetGoal::Target(g))
}

/// The largest detection of `target` in this frame with at least `min_pixels` pixels.
pub fn frame_detection(seg: &Segmentation, target: Category, min_pixels: u32) -> Option<Detection> {
    seg.detections()
        .iter()
        .filter(|d| d.category == target.id() && d.pixels >= min_pixels.max(1))
        .max_by_key(|d| d.pixels)
        .copied()
}

/// State of the Detection Helper over one episode.
#[derive(Debug, Clone, Default)]
pub struct DetectionHelper {
    verified: bool,
    false_cells: HashSet<(i32, i32)>,
    fusion: TargetFusion,
}

/// Inputs of one Detection Helper step.
pub struct DetectionInput<'a> {
    pub step: u32,
    pub episode: u64,
    pub map: &'a MapView,
    pub seg: Option<&'a Segmentation>,
    pub frame: SensorFrame<'a>,
    pub target: Category,
    pub detection_threshold: u32,
    pub min_pixels: u32,
    pub unknown: UnknownVerdict,
    /// Target-centric fusion settings when it is on (`None` = the per-frame rule).
    pub fusion: Option<&'a FusionConfig>,
}

/// Asks the verifier once: counts the answer and resolves "unknown" by `rule` (an error is an
/// unknown). Its time is not counted here (counters must not depend on the machine): `trihelper
/// bench verifier` measures a query, the policy stage's latency histogram the steps that ask.
pub(crate) fn ask(
    verifier: &mut dyn Verifier,
    req: &VerifyRequest<'_>,
    rule: UnknownVerdict,
    stats: &mut HelperStats,
) -> Verdict {
    let verdict = match verifier.verify(req) {
        Ok(v) => v,
        Err(e) => {
            tracing::warn!("verifier {} failed: {e}", verifier.name());
            stats.verifier_errors += 1;
            Verdict::Unknown
        }
    };
    match verdict {
        Verdict::Yes => stats.verifications_yes += 1,
        Verdict::No => stats.verifications_no += 1,
        Verdict::Unknown => stats.verifications_unknown += 1,
    }
    match verdict {
        Verdict::Unknown => crate::fusion::resolve_unknown(rule),
        v => v,
    }
}

impl DetectionHelper {
    pub fn reset(&mut self) {
        self.verified = false;
        self.false_cells.clear();
        self.fusion.reset();
    }

    pub fn verified(&self) -> bool {
        self.verified || self.fusion.committed()
    }

    /// Whether a false target has been recorded this episode.
    pub fn has_false_target(&self) -> bool {
        !self.false_cells.is_empty() || self.fusion.has_false_target()
    }

    /// The target-centric fusion's objects (empty when it is off).
    pub fn fusion(&self) -> &TargetFusion {
        &self.fusion
    }

    /// One step; returns the goal it asks for and a false-target mark to forward, if any.
    pub fn step(
        &mut self,
        inp: &DetectionInput<'_>,
        verifier: &mut dyn Verifier,
        stats: &mut HelperStats,
    ) -> (Option<TargetGoal>, Option<FalseTargetMark>) {
        if let Some(cfg) = inp.fusion {
            return self.fusion.step(inp, cfg, verifier, stats);
        }
        let map = inp.map;
        let bit = category_bit(inp.target.id());
        let (or, oc, s) = (map.origin_row, map.origin_col, map.size as usize);
        let live = largest_region(map, |i, b| {
            b & bit != 0 && !is_false_cell(&self.false_cells, or, oc, s, i, b)
        });
        let mut mark = None;
        if !live.is_empty() && !self.verified {
            let det = inp
                .seg
                .and_then(|seg| frame_detection(seg, inp.target, inp.min_pixels).map(|d| (seg, d)));
            if let Some((seg, det)) = det {
                let req = VerifyRequest {
                    target: inp.target,
                    detection: &det,
                    seg,
                    frame: inp.frame,
                };
                let verdict = ask(verifier, &req, inp.unknown, stats);
                match verdict {
                    Verdict::Yes => self.verified = true,
                    Verdict::No => {
                        // Every live target cell of this step is judged false (the frame shows
                        // the detection; the map holds its projection).
                        let cells = self.mark_all_live(map, bit);
                        stats.false_target_marks += 1;
                        mark = Some(FalseTargetMark {
                            episode: inp.episode,
                            step: inp.step,
                            category: inp.target,
                            cells,
                            frame_bbox: det.bbox,
                            frame_pixels: det.pixels,
                        });
                    }
                    Verdict::Unknown => {}
                }
            }
        }
        if self.verified {
            let live = largest_region(map, |i, b| {
                b & bit != 0 && !is_false_cell(&self.false_cells, or, oc, s, i, b)
            });
            if !live.is_empty() {
                return (Some(TargetGoal::Target(live)), mark);
            }
        }
        if !self.verified && self.has_false_target() && inp.step >= inp.detection_threshold {
            let fc = largest_region(map, |i, b| is_false_cell(&self.false_cells, or, oc, s, i, b));
            if !fc.is_empty() {
                return (Some(TargetGoal::FalseTarget(fc)), mark);
            }
        }
        (None, mark)
    }

    fn mark_all_live(&mut self, map: &MapView, bit: u32) -> Vec<(i32, i32)> {
        let s = map.size as usize;
        let mut cells = Vec::new();
        for (i, &b) in map.cells_slice().iter().enumerate() {
            let cell = (map.origin_row + (i / s) as i32, map.origin_col + (i % s) as i32);
            if b & bit != 0 && b & MAP_BITS_FALSE_TARGET == 0 && !self.false_cells.contains(&cell) {
                cells.push(cell);
            }
        }
        self.false_cells.extend(cells.iter().copied());
        cells
    }
}

fn is_false_cell(set: &HashSet<(i32, i32)>, or: i32, oc: i32, s: usize, i: usize, b: u32) -> bool {
    b & MAP_BITS_FALSE_TARGET != 0 || set.contains(&(or + (i / s) as i32, oc + (i % s) as i32))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mark_encodes_as_a_goal_mask() {
        let mark = FalseTargetMark {
            episode: 3,
            step: 17,
            category: Category::Toilet,
            cells: vec![(105, 207), (106, 208), (900, 900)],
            frame_bbox: [1, 2, 3, 4],
            frame_pixels: 9,
        };
        let mut g = th_types::LongTermGoal::new_boxed();
        mark.write_into(&mut g, 100, 200, 50);
        assert_eq!(g.kind(), Ok(th_types::GoalKind::FalseTarget));
        assert_eq!((g.episode, g.step, g.row, g.col), (3, 17, 105, 207));
        assert!(g.mask_get(5, 7) && g.mask_get(6, 8) && !g.mask_get(7, 9));
    }
}
