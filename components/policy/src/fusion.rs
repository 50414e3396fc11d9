//! Target-centric fusion (`[policy.target_fusion]`): the Detection Helper's evidence is kept per
//! map object instead of per frame.
//!
//! Each 8-connected region of live target cells in the map is an object; regions are tied to
//! the objects of earlier steps by the cells they share (regions that grow together merge). A
//! frame's target detection is tied to the object its mask pixels land on (back-projected with
//! the frame's depth, [`crate::view_geometry`]). Per object the fusion counts frames that
//! detected it (hits), frames where it should have been visible (in the field of view, in range,
//! nothing in front of it in the depth image) and was not detected (misses), and the verifier's
//! answers. Its confidence is a log-odds sum:
//!
//! `L = min(hits · hit, max_hit) + misses · miss + yes · yes_w + no · no_w + unsure · unsure_w`
//!
//! The agent commits to the object with the highest `L >= commit` (it becomes the target goal)
//! and releases it below `commit - hysteresis`; an object with `L <= reject` is a false target:
//! only its cells are marked (a `FalseTargetMark`), and cells that later grow next to them join
//! it. Idea after ApexNav (RA-L 2025): fuse a target's detections over views, do not trust one
//! frame. The verifier is asked about an undecided object when a frame detects it, at most once
//! every `requery_steps` steps per object, so later, closer views get asked again.

use crate::config::UnknownVerdict;
use crate::detection::{DetectionInput, FalseTargetMark, TargetGoal};
pub use crate::fusion_config::{FusionConfig, MissModelKind};
use crate::regions::{label_regions, largest_region, Region, NEIGHBOURS_8};
use crate::stats::HelperStats;
use crate::verifier::{Verdict, Verifier, VerifyRequest};
use crate::view_geometry::{cell_point, window_cell, CameraView};
use std::collections::{BTreeMap, HashMap, HashSet};
use th_types::map_view::category_bit;
use th_types::{Detection, MAP_BITS_FALSE_TARGET};

/// Where an object stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObjectState {
    Open,
    Committed,
    Rejected,
}

/// One map object of the target category and its evidence.
#[derive(Debug, Clone)]
pub struct TargetObject {
    pub id: u32,
    pub hits: u32,
    pub misses: u32,
    pub yes: u32,
    pub no: u32,
    pub unsure: u32,
    pub best_score: f32,
    pub state: ObjectState,
    /// The misses' summed log-odds under the detector miss model.
    pub miss_weight: f64,
    /// Verifier answers about it so far, and the step of the last.
    pub answers: u32,
    pub last_answer: Option<u32>,
    last_query: Option<u32>,
    cells: HashSet<(i32, i32)>,
}

impl TargetObject {
    fn new(id: u32) -> TargetObject {
        TargetObject {
            id,
            hits: 0,
            misses: 0,
            yes: 0,
            no: 0,
            unsure: 0,
            best_score: 0.0,
            state: ObjectState::Open,
            miss_weight: 0.0,
            answers: 0,
            last_answer: None,
            last_query: None,
            cells: HashSet::new(),
        }
    }

    /// The fused log-odds (module docs).
    pub fn confidence(&self, c: &FusionConfig) -> f64 {
        let misses = match c.detector_miss_model() {
            Some(_) => self.miss_weight,
            None => self.misses as f64 * c.miss_logodds,
        };
        (self.hits as f64 * c.hit_logodds).min(c.max_hit_logodds)
            + misses
            + self.yes as f64 * c.yes_logodds
            + self.no as f64 * c.no_logodds
            + self.unsure as f64 * c.unsure_logodds
    }

    fn absorb(&mut self, o: TargetObject) {
        self.hits += o.hits;
        self.misses += o.misses;
        self.yes += o.yes;
        self.no += o.no;
        self.unsure += o.unsure;
        self.miss_weight += o.miss_weight;
        self.answers += o.answers;
        self.last_answer = self.last_answer.max(o.last_answer);
        self.best_score = self.best_score.max(o.best_score);
        self.last_query = self.last_query.max(o.last_query);
        if o.state == ObjectState::Committed {
            self.state = ObjectState::Committed;
        }
        self.cells.extend(o.cells);
    }
}

/// The fusion's state over one episode.
#[derive(Debug, Clone, Default)]
pub struct TargetFusion {
    objects: BTreeMap<u32, TargetObject>,
    owner: HashMap<(i32, i32), u32>,
    false_cells: HashSet<(i32, i32)>,
    next_id: u32,
}

/// A detection tied to an object this step.
struct Hit {
    det: Detection,
    votes: u32,
}

impl TargetFusion {
    pub fn reset(&mut self) {
        *self = TargetFusion::default();
    }

    pub fn objects(&self) -> impl Iterator<Item = &TargetObject> {
        self.objects.values()
    }

    pub fn committed(&self) -> bool {
        self.objects.values().any(|o| o.state == ObjectState::Committed)
    }

    pub fn has_false_target(&self) -> bool {
        !self.false_cells.is_empty()
    }

    /// The object `id`, if it still exists (objects that merge keep the smaller id).
    pub fn object(&self, id: u32) -> Option<&TargetObject> {
        self.objects.get(&id)
    }

    /// Whether object `id` is still undecided: open, above the rejection and below the commit.
    pub fn undecided(&self, id: u32, cfg: &FusionConfig) -> bool {
        self.objects.get(&id).is_some_and(|o| {
            let l = o.confidence(cfg);
            o.state == ObjectState::Open && l > cfg.reject_logodds && l < cfg.commit_logodds
        })
    }

    /// The global cell at the centroid of object `id`'s cells.
    pub fn centroid(&self, id: u32) -> Option<(i32, i32)> {
        let o = self.objects.get(&id).filter(|o| !o.cells.is_empty())?;
        let n = o.cells.len() as i64;
        let (sr, sc) = o
            .cells
            .iter()
            .fold((0i64, 0i64), |(a, b), &(r, c)| (a + r as i64, b + c as i64));
        Some(((sr / n) as i32, (sc / n) as i32))
    }

    /// Undecided objects worth a closer look, most confident first, with the global cell at
    /// their centroid: the verifier was unsure about them, or their confidence lies between
    /// release (`commit - hysteresis`) and commit.
    pub fn look_candidates(&self, cfg: &FusionConfig) -> Vec<(u32, (i32, i32))> {
        let release = cfg.commit_logodds - cfg.hysteresis_logodds;
        let mut v: Vec<(f64, u32, (i32, i32))> = self
            .objects
            .values()
            .filter(|o| self.undecided(o.id, cfg))
            .filter(|o| o.unsure > 0 || o.confidence(cfg) >= release)
            .filter_map(|o| Some((o.confidence(cfg), o.id, self.centroid(o.id)?)))
            .collect();
        v.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        v.into_iter().map(|(_, id, c)| (id, c)).collect()
    }

    /// One step: ties regions and detections to objects, asks the verifier, updates states.
    pub fn step(
        &mut self,
        inp: &DetectionInput<'_>,
        cfg: &FusionConfig,
        verifier: &mut dyn Verifier,
        stats: &mut HelperStats,
    ) -> (Option<TargetGoal>, Option<FalseTargetMark>) {
        let map = inp.map;
        let bit = category_bit(inp.target.id());
        let (or, oc, s) = (
            map.origin_row,
            map.origin_col,
            (map.size as usize).min(th_types::WINDOW_SIZE),
        );
        let global = |i: usize| (or + (i / s) as i32, oc + (i % s) as i32);
        let (labels, regions) = label_regions(map, |i, b| {
            b & bit != 0 && b & MAP_BITS_FALSE_TARGET == 0 && !self.false_cells.contains(&global(i))
        });
        let mut to_mark: Vec<(i32, i32)> = Vec::new();
        let region_object = self.associate(&regions, &global, &mut to_mark, stats);

        // Frame evidence: hits and misses.
        let mut hits: BTreeMap<u32, Hit> = BTreeMap::new();
        let cam = inp.frame.obs.and_then(CameraView::new);
        if let (Some(cam), Some(obs), Some(seg)) = (cam, inp.frame.obs, inp.seg) {
            let depth = &obs.depth[..(obs.camera.width * obs.camera.height) as usize];
            for det in seg.detections() {
                if det.category != inp.target.id() || det.pixels < inp.min_pixels.max(1) {
                    continue;
                }
                let Some((k, votes)) = vote(&cam, seg, depth, det, map, &labels, cfg.min_votes) else {
                    continue;
                };
                let id = region_object[k];
                let better = hits.get(&id).is_none_or(|h| votes > h.votes);
                if better {
                    hits.insert(id, Hit { det: *det, votes });
                }
            }
            for (k, region) in regions.iter().enumerate() {
                let id = region_object[k];
                let Some(o) = self.objects.get_mut(&id) else {
                    continue;
                };
                if o.state == ObjectState::Rejected {
                    continue;
                }
                if let Some(h) = hits.get(&id) {
                    o.hits += 1;
                    o.best_score = o.best_score.max(h.det.score);
                    stats.fusion_hits += 1;
                } else {
                    let (sr, sc) = region.iter().fold((0i64, 0i64), |(a, b), &i| {
                        (a + (i / s) as i64, b + (i % s) as i64)
                    });
                    let n = region.len().max(1) as i64;
                    let (x, y) = cell_point(map, or + (sr / n) as i32, oc + (sc / n) as i32);
                    if cam.sees(depth, x, y, (cfg.miss_min_range_m, cfg.miss_max_range_m), 0.3) {
                        o.misses += 1;
                        stats.fusion_misses += 1;
                        if let Some(m) = cfg.detector_miss_model() {
                            let cells = region
                                .iter()
                                .map(|&i| cell_point(map, or + (i / s) as i32, oc + (i % s) as i32));
                            let (range, width) = cam.extent(cells, (x, y), map.geometry.resolution_m);
                            o.miss_weight += m
                                .miss_logodds(inp.target, range, width, cfg.miss_floor_logodds)
                                .unwrap_or(cfg.miss_logodds);
                        }
                    }
                }
            }
        }

        // One verifier query per step: the undecided object with the most votes, not asked lately.
        let ask = hits
            .iter()
            .filter(|(id, _)| {
                self.objects.get(id).is_some_and(|o| {
                    o.state == ObjectState::Open
                        && o.last_query
                            .is_none_or(|q| inp.step >= q.saturating_add(cfg.requery_steps))
                })
            })
            .max_by_key(|(id, h)| (h.votes, std::cmp::Reverse(**id)))
            .map(|(id, h)| (*id, h.det));
        if let (Some((id, det)), Some(seg)) = (ask, inp.seg) {
            let req = VerifyRequest {
                target: inp.target,
                detection: &det,
                seg,
                frame: inp.frame,
            };
            let verdict = crate::detection::ask(verifier, &req, inp.unknown, stats);
            if let Some(o) = self.objects.get_mut(&id) {
                o.last_query = Some(inp.step);
                o.answers += 1;
                o.last_answer = Some(inp.step);
                match verdict {
                    Verdict::Yes => o.yes += 1,
                    Verdict::No => o.no += 1,
                    Verdict::Unknown => o.unsure += 1,
                }
            }
        }

        // States.
        for o in self.objects.values_mut() {
            let l = o.confidence(cfg);
            match o.state {
                ObjectState::Rejected => {}
                _ if l <= cfg.reject_logodds => {
                    o.state = ObjectState::Rejected;
                    stats.fusion_rejects += 1;
                    to_mark.extend(o.cells.iter().copied());
                }
                ObjectState::Open if l >= cfg.commit_logodds => {
                    o.state = ObjectState::Committed;
                    stats.fusion_commits += 1;
                }
                ObjectState::Committed if l < cfg.commit_logodds - cfg.hysteresis_logodds => {
                    o.state = ObjectState::Open;
                }
                _ => {}
            }
        }
        let mark = (!to_mark.is_empty()).then(|| {
            to_mark.sort_unstable();
            to_mark.dedup();
            self.false_cells.extend(to_mark.iter().copied());
            stats.false_target_marks += 1;
            let det = ask.map(|(_, d)| d).unwrap_or_default();
            FalseTargetMark {
                episode: inp.episode,
                step: inp.step,
                category: inp.target,
                cells: to_mark,
                frame_bbox: det.bbox,
                frame_pixels: det.pixels,
            }
        });

        // The goal: the most confident committed object that is in the window.
        let best = regions
            .iter()
            .enumerate()
            .filter_map(|(k, r)| {
                let o = self.objects.get(&region_object[k])?;
                (o.state == ObjectState::Committed).then(|| (o.confidence(cfg), r))
            })
            .max_by(|a, b| a.0.total_cmp(&b.0));
        if let Some((_, r)) = best {
            let mut cells: Vec<(u32, u32)> = r.iter().map(|&i| ((i / s) as u32, (i % s) as u32)).collect();
            cells.sort_unstable();
            return (Some(TargetGoal::Target(Region { cells })), mark);
        }
        if !self.committed() && self.has_false_target() && inp.step >= inp.detection_threshold {
            let fc = largest_region(map, |i, b| {
                b & MAP_BITS_FALSE_TARGET != 0 || self.false_cells.contains(&global(i))
            });
            if !fc.is_empty() {
                return (Some(TargetGoal::FalseTarget(fc)), mark);
            }
        }
        (None, mark)
    }

    /// Ties this step's regions to objects (new, the same, or merged); region cells next to a
    /// rejected object join it and are marked. Returns each region's object id.
    fn associate(
        &mut self,
        regions: &[Vec<usize>],
        global: &dyn Fn(usize) -> (i32, i32),
        to_mark: &mut Vec<(i32, i32)>,
        stats: &mut HelperStats,
    ) -> Vec<u32> {
        let mut out = Vec::with_capacity(regions.len());
        for region in regions {
            let mut owners: Vec<u32> = region
                .iter()
                .filter_map(|&i| self.owner.get(&global(i)).copied())
                .collect();
            owners.sort_unstable();
            owners.dedup();
            owners.retain(|id| {
                self.objects
                    .get(id)
                    .is_some_and(|o| o.state != ObjectState::Rejected)
            });
            let rejected_next = || {
                region.iter().find_map(|&i| {
                    let (r, c) = global(i);
                    NEIGHBOURS_8.iter().find_map(|&(dr, dc)| {
                        let n = (r + dr as i32, c + dc as i32);
                        self.false_cells
                            .contains(&n)
                            .then(|| self.owner.get(&n).copied())
                            .flatten()
                    })
                })
            };
            let id = match owners.first() {
                Some(&keep) => {
                    for &other in &owners[1..] {
                        if let Some(o) = self.objects.remove(&other) {
                            for c in &o.cells {
                                self.owner.insert(*c, keep);
                            }
                            if let Some(k) = self.objects.get_mut(&keep) {
                                k.absorb(o);
                            }
                        }
                    }
                    keep
                }
                None => match owners.is_empty().then(rejected_next).flatten() {
                    Some(rej) => {
                        to_mark.extend(region.iter().map(|&i| global(i)));
                        rej
                    }
                    None => {
                        self.next_id += 1;
                        self.objects.insert(self.next_id, TargetObject::new(self.next_id));
                        stats.fusion_objects += 1;
                        self.next_id
                    }
                },
            };
            if let Some(o) = self.objects.get_mut(&id) {
                for &i in region {
                    let g = global(i);
                    o.cells.insert(g);
                    self.owner.insert(g, id);
                }
            }
            out.push(id);
        }
        out
    }
}

/// The region (and its vote count) that most of the detection's back-projected mask pixels land
/// on, if at least `min_votes` do.
fn vote(
    cam: &CameraView,
    seg: &th_types::Segmentation,
    depth: &[f32],
    det: &Detection,
    map: &th_types::MapView,
    labels: &[u32],
    min_votes: u32,
) -> Option<(usize, u32)> {
    let (w, h) = (seg.width as usize, seg.height as usize);
    let s = (map.size as usize).min(th_types::WINDOW_SIZE);
    let cats = seg.category_slice();
    let [x0, y0, x1, y1] = det.bbox.map(|v| v as usize);
    let mut votes: HashMap<u32, u32> = HashMap::new();
    for v in (y0.min(h)..y1.min(h)).step_by(2) {
        for u in (x0.min(w)..x1.min(w)).step_by(2) {
            let i = v * w + u;
            if cats.get(i) != Some(&det.category) {
                continue;
            }
            let Some(d) = depth.get(i).copied() else { continue };
            let Some((x, y)) = cam.pixel_to_point(u, v, d) else {
                continue;
            };
            let Some((r, c)) = window_cell(map, x, y) else {
                continue;
            };
            let here = std::iter::once((0i64, 0i64)).chain(NEIGHBOURS_8);
            let label = here
                .map(|(dr, dc)| (r as i64 + dr, c as i64 + dc))
                .filter(|&(rr, cc)| rr >= 0 && cc >= 0 && (rr as usize) < s && (cc as usize) < s)
                .map(|(rr, cc)| labels[rr as usize * s + cc as usize])
                .find(|&l| l != 0);
            if let Some(l) = label {
                *votes.entry(l).or_default() += 1;
            }
        }
    }
    votes
        .into_iter()
        .max_by_key(|&(l, n)| (n, std::cmp::Reverse(l)))
        .filter(|&(_, n)| n >= min_votes.max(1))
        .map(|(l, n)| (l as usize - 1, n))
}

/// How an unknown verdict counts under `rule` (shared with the per-frame rule).
pub(crate) fn resolve_unknown(rule: UnknownVerdict) -> Verdict {
    match rule {
        UnknownVerdict::Accept => Verdict::Yes,
        UnknownVerdict::Reject => Verdict::No,
        UnknownVerdict::Retry => Verdict::Unknown,
    }
}

#[cfg(test)]
#[path = "fusion_tests.rs"]
mod tests;
