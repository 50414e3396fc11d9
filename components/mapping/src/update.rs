//! Per-frame map update (paper §III-B-1): depth -> point cloud -> height bands -> cells, then
//! max-aggregation into the [`SemanticMap`], obstacle clearing and location stamps.
//!
//! Geometry (released L3MVN `model.py` lines 63-133 and `envs/utils/depth_utils.py` lines
//! 175-298, without the voxel grid): pixel (u, v) with z-depth `d`
//! is, in the agent frame (forward, left, up), `forward = d (cos t - a sin t)`,
//! `up = d (sin t + a cos t)`, `left = -d (u - cx) / f` with `a = (cy - v) / f`, `t` the tilt
//! (negative = looking down) and `f = (W/2) / tan(HFOV/2)`. Height above the floor is
//! `camera_height + up`. The agent pose then rotates (yaw CCW) and translates the point into the
//! episode frame, and the cell is `(origin_row + y / res, origin_col + x / res)` (floor).
//! Points are binned to their nearest cell (the released code splats trilinearly).

use crate::map::SemanticMap;
use crate::MappingError;
use th_types::map_view::{category_bit, MAP_BIT_EXPLORED, MAP_BIT_OBSTACLE};
use th_types::{Observation, Segmentation, NUM_CATEGORIES};

/// What one update did with the frame's pixels (counts are pixels unless named cells).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct UpdateStats {
    /// Pixels looked at after subsampling.
    pub pixels: usize,
    /// Pixels with a usable depth reading.
    pub valid: usize,
    /// Depth exactly 0 ("no reading").
    pub zero: usize,
    /// Depth NaN or +-inf.
    pub non_finite: usize,
    /// Depth below 0.
    pub negative: usize,
    /// Depth positive but below the sensor minimum or saturated at its maximum.
    pub out_of_range: usize,
    /// Valid points outside the explored height band (e.g. ceiling).
    pub out_of_band: usize,
    /// Cells hit by this frame that lie outside the map.
    pub out_of_map_cells: usize,
    /// Cells marked obstacle / explored / with a category by this frame.
    pub obstacle_cells: usize,
    pub explored_cells: usize,
    pub category_cells: usize,
    /// Obstacle cells removed because this frame saw free floor there.
    pub cleared_cells: usize,
    /// Labelled points per cell this frame needed for a category mark.
    pub cat_threshold: u32,
}

impl UpdateStats {
    /// Pixels skipped for a bad depth value (zero, NaN/inf, negative, out of range).
    pub fn skipped(&self) -> usize {
        self.zero + self.non_finite + self.negative + self.out_of_range
    }
}

/// Reused per-frame buffers: an agent-centred square of cells that holds this frame's counts.
#[derive(Debug, Clone, Default)]
pub(crate) struct Scratch {
    side: usize,
    explored: Vec<u8>,
    obstacle: Vec<u16>,
    dilated: Vec<u8>,
    tmp: Vec<u8>,
    cat_count: Vec<u16>,
    touched: Vec<u32>,
    row_l: Vec<f32>,
    col_l: Vec<f32>,
    /// One row's depths (strided copy when subsampling), cells and height bands.
    dbuf: Vec<f32>,
    cell: Vec<u32>,
    band: Vec<u8>,
    /// Box (rows, cols inclusive) of the cells the last frame wrote into `explored` and
    /// `obstacle`: only it needs clearing (a frame covers a ~90° wedge of the square).
    dirty: Option<[usize; 4]>,
}

impl Scratch {
    fn prepare(&mut self, side: usize) {
        let n = side * side;
        if self.side != side {
            self.side = side;
            self.explored = vec![0; n];
            self.obstacle = vec![0; n];
            self.dilated = vec![0; n];
            self.tmp = vec![0; n];
            self.cat_count = vec![0; n * NUM_CATEGORIES];
            self.touched.clear();
            self.dirty = None;
        }
    }

    /// Zeroes the per-frame counts the last frame left.
    fn clear_dirty(&mut self) {
        if let Some([r0, r1, c0, c1]) = self.dirty.take() {
            for r in r0..=r1 {
                self.explored[r * self.side + c0..=r * self.side + c1].fill(0);
                self.obstacle[r * self.side + c0..=r * self.side + c1].fill(0);
            }
        }
    }
}

/// Checked, derived per-frame camera quantities.
struct Frame {
    w: usize,
    h: usize,
    f: f32,
    cx: f32,
    cy: f32,
    dmin: f32,
    dmax: f32,
    cam_h: f32,
}

fn check_frame(obs: &Observation, seg: &Segmentation, cfg_sat: f32) -> Result<(Frame, bool), MappingError> {
    let p = obs.pose;
    if !p.is_finite() {
        return Err(MappingError::BadPose {
            x: p.x,
            y: p.y,
            yaw: p.yaw,
        });
    }
    if !(obs.tilt_deg.is_finite() && obs.tilt_deg.abs() <= 90.0) {
        return Err(MappingError::BadTilt(obs.tilt_deg));
    }
    let cam = obs.camera;
    th_types::observation::check_image_size(cam.width as usize, cam.height as usize)?;
    if !(cam.hfov_deg.is_finite() && cam.hfov_deg > 1.0 && cam.hfov_deg < 179.0) {
        return Err(MappingError::BadCamera(format!(
            "hfov_deg {} must be in (1, 179)",
            cam.hfov_deg
        )));
    }
    if !(cam.camera_height_m.is_finite() && cam.camera_height_m.abs() < 100.0) {
        return Err(MappingError::BadCamera(format!(
            "camera_height_m {} must be finite",
            cam.camera_height_m
        )));
    }
    if !(cam.min_depth_m.is_finite()
        && cam.max_depth_m.is_finite()
        && cam.min_depth_m >= 0.0
        && cam.max_depth_m > cam.min_depth_m
        && cam.max_depth_m < 1000.0)
    {
        return Err(MappingError::BadCamera(format!(
            "depth range {}..{} m must satisfy 0 <= min < max < 1000",
            cam.min_depth_m, cam.max_depth_m
        )));
    }
    let (w, h) = (obs.width(), obs.height());
    let use_seg = if seg.width == 0 && seg.height == 0 {
        false
    } else if seg.width as usize == w && seg.height as usize == h {
        true
    } else {
        return Err(MappingError::SegmentationSize {
            seg_w: seg.width,
            seg_h: seg.height,
            obs_w: w,
            obs_h: h,
        });
    };
    let (cx, cy) = cam.centre_px();
    let dmax = cam.min_depth_m + cfg_sat * (cam.max_depth_m - cam.min_depth_m);
    Ok((
        Frame {
            w,
            h,
            f: cam.focal_px(),
            cx,
            cy,
            dmin: cam.min_depth_m,
            dmax,
            cam_h: cam.camera_height_m,
        },
        use_seg,
    ))
}

impl SemanticMap {
    /// Integrates one RGB-D frame and its segmentation into the map (paper §III-B-1).
    ///
    /// Bad depth values are skipped and counted; a non-finite pose or tilt, an invalid camera or
    /// a segmentation of another size is an error and leaves the map unchanged. An empty (0x0)
    /// segmentation maps geometry only.
    pub fn update(&mut self, obs: &Observation, seg: &Segmentation) -> Result<UpdateStats, MappingError> {
        let (fr, use_seg) = check_frame(obs, seg, self.cfg.depth_saturation_fraction)?;
        let cfg = self.cfg.clone();
        let res = self.geom.resolution_m;
        let inv_res = 1.0 / res;
        let pose = obs.pose;
        self.episode = obs.episode;
        self.step = obs.step;
        self.agent = pose;
        self.tilt_deg = obs.tilt_deg;
        let (arf, acf) = self.geom.to_cell_f(pose.x, pose.y);
        self.agent_cell = (arf.floor() as i32, acf.floor() as i32);
        self.stamp_locations();

        let stride = cfg.subsample as usize;
        let off = if stride / 2 < fr.w.min(fr.h) {
            stride / 2
        } else {
            0
        };
        let tilt = obs.tilt_deg.to_radians();
        let (st, ct) = tilt.sin_cos();
        let (sy, cy_) = pose.yaw.sin_cos();

        // Scratch square: large enough for the farthest valid point of any pixel.
        let kr_max = ((fr.w as f32 - 1.0 - fr.cx).abs().max(fr.cx)) / fr.f;
        let a_max = ((fr.h as f32 - 1.0 - fr.cy).abs().max(fr.cy)) / fr.f;
        let kf_max = ct.abs() + a_max * st.abs();
        let radius = (fr.dmax * (kf_max * kf_max + kr_max * kr_max).sqrt() * inv_res).ceil() as usize + 3;
        let side = 2 * radius + 1;
        if side > MAX_SCRATCH_SIDE {
            return Err(MappingError::BadCamera(format!(
                "the depth range reaches {side} cells across at this map resolution (at most \
                 {MAX_SCRATCH_SIDE}); lower max_depth_m or depth_saturation_fraction"
            )));
        }
        let sc = &mut self.scratch;
        sc.prepare(side);
        sc.clear_dirty();
        let r0 = arf.floor() as i64 - radius as i64;
        let c0 = acf.floor() as i64 - radius as i64;
        let (ar, ac) = ((arf - r0 as f32), (acf - c0 as f32));
        let side_f = side as f32;

        // Per-column factors: left per metre of depth, rotated into row/col cell offsets.
        sc.row_l.clear();
        sc.col_l.clear();
        for u in (off..fr.w).step_by(stride) {
            let kl = -(u as f32 - fr.cx) / fr.f;
            sc.row_l.push(kl * cy_ * inv_res);
            sc.col_l.push(-kl * sy * inv_res);
        }

        let obst_lo = cfg.obstacle_min_height_m;
        let obst_hi = fr.cam_h + cfg.obstacle_max_above_camera_m;
        let exp_lo = cfg.explored_min_height_m;
        let exp_hi = cfg.explored_max_height_m;
        let sem_lo = cfg.semantic_min_height_m;
        let sem_hi = fr.cam_h + cfg.semantic_max_above_camera_m;
        let depth = obs.depth_slice();
        let labels = seg.category_slice();
        let mut st_ = UpdateStats::default();
        // Box of the cells this frame hits (rows, cols inclusive); empty while min > max.
        let mut hit = [u32::MAX, 0, u32::MAX, 0];
        let bands = Bands {
            dmin: fr.dmin,
            dmax: fr.dmax,
            cam_h: fr.cam_h,
            exp: (exp_lo, exp_hi),
            obst: (obst_lo, obst_hi),
            sem: (sem_lo, sem_hi),
            side: side as u32,
            side_f,
            agent: (ar, ac),
        };
        for v in (off..fr.h).step_by(stride) {
            let a = (fr.cy - v as f32) / fr.f;
            let kf = ct - a * st;
            let ku = st + a * ct;
            let rf = kf * sy * inv_res;
            let cf = kf * cy_ * inv_res;
            let row = &depth[v * fr.w + off..(v + 1) * fr.w];
            let row: &[f32] = if stride == 1 {
                row
            } else {
                sc.dbuf.clear();
                sc.dbuf.extend(row.iter().step_by(stride));
                &sc.dbuf
            };
            let n = row.len().min(sc.row_l.len());
            st_.pixels += n;
            // Pass 1, branch-free so it vectorises: each pixel's cell (or none) and bands.
            sc.cell.resize(n, 0);
            sc.band.resize(n, 0);
            let (valid, in_band) = bands.project(
                &row[..n],
                (&sc.row_l[..n], &sc.col_l[..n]),
                (rf, cf, ku),
                (&mut sc.cell[..n], &mut sc.band[..n]),
                &mut hit,
            );
            st_.valid += valid;
            st_.out_of_band += valid - in_band;
            if valid < n {
                for &d in &row[..n] {
                    if !(d >= fr.dmin && d < fr.dmax) {
                        classify_bad(d, &mut st_);
                    }
                }
            }
            // Pass 2: scatter into this frame's counts.
            let lab_row = if use_seg {
                &labels[v * fr.w + off..(v + 1) * fr.w]
            } else {
                &[][..]
            };
            for (k, (&idx, &b)) in sc.cell[..n].iter().zip(&sc.band[..n]).enumerate() {
                if idx == NO_CELL {
                    continue;
                }
                let idx = idx as usize;
                sc.explored[idx] = 1;
                if b & BAND_OBSTACLE != 0 {
                    sc.obstacle[idx] = sc.obstacle[idx].saturating_add(1);
                }
                if use_seg && b & BAND_SEMANTIC != 0 {
                    let lab = lab_row.get(k * stride).map_or(NUM_CATEGORIES, |&l| l as usize);
                    if lab < NUM_CATEGORIES {
                        let ci2 = idx * NUM_CATEGORIES + lab;
                        if sc.cat_count[ci2] == 0 {
                            sc.touched.push(ci2 as u32);
                        }
                        sc.cat_count[ci2] = sc.cat_count[ci2].saturating_add(1);
                    }
                }
            }
        }
        let hit = hit.map(|v| v as usize);
        st_.cat_threshold = cfg.effective_cat_threshold(st_.pixels);
        if hit[0] <= hit[1] {
            self.scratch.dirty = Some(hit);
            self.write_back(r0, c0, hit, obs.tilt_deg, &mut st_);
        }
        self.write_categories(r0, c0, &mut st_);
        Ok(st_)
    }

    /// Max-aggregates this frame's explored/obstacle cells and clears seen free floor
    /// (released L3MVN `model.py` lines 174-185: `free = explored_new - maxpool(obstacle_new)`).
    fn write_back(&mut self, r0: i64, c0: i64, b: [usize; 4], tilt_deg: f32, st: &mut UpdateStats) {
        let cfg = &self.cfg;
        let sc = &mut self.scratch;
        let side = sc.side;
        let thr = cfg.obstacle_threshold.min(u16::MAX as u32) as u16;
        let clearing = cfg.clear_obstacles && (!cfg.clear_obstacles_level_only || tilt_deg.abs() < 0.5);
        let k = cfg.clear_dilation_cells as usize;
        // Dilate this frame's obstacles (square, radius k) over the touched box.
        let (lr0, lr1) = (b[0].saturating_sub(k), (b[1] + k).min(side - 1));
        let (lc0, lc1) = (b[2].saturating_sub(k), (b[3] + k).min(side - 1));
        if clearing {
            for r in lr0..=lr1 {
                for c in lc0..=lc1 {
                    let (a, z) = (c.saturating_sub(k).max(lc0), (c + k).min(lc1));
                    let any = sc.obstacle[r * side + a..=r * side + z].iter().any(|&n| n >= thr);
                    sc.tmp[r * side + c] = u8::from(any);
                }
            }
            for r in lr0..=lr1 {
                let (a, z) = (r.saturating_sub(k).max(lr0), (r + k).min(lr1));
                for c in lc0..=lc1 {
                    sc.dilated[r * side + c] = u8::from((a..=z).any(|rr| sc.tmp[rr * side + c] != 0));
                }
            }
        }
        let (rows, cols) = (self.bits.nrows() as i64, self.bits.ncols() as i64);
        let mut ebox = [usize::MAX, 0, usize::MAX, 0];
        for r in b[0]..=b[1] {
            let gr = r0 + r as i64;
            for c in b[2]..=b[3] {
                let idx = r * side + c;
                if sc.explored[idx] == 0 {
                    continue;
                }
                let gc = c0 + c as i64;
                if gr < 0 || gc < 0 || gr >= rows || gc >= cols {
                    st.out_of_map_cells += 1;
                    continue;
                }
                let (gr, gc) = (gr as usize, gc as usize);
                let cell = &mut self.bits[(gr, gc)];
                st.explored_cells += 1;
                *cell |= MAP_BIT_EXPLORED;
                if sc.obstacle[idx] >= thr {
                    *cell |= MAP_BIT_OBSTACLE;
                    st.obstacle_cells += 1;
                } else if clearing && sc.dilated[idx] == 0 && *cell & MAP_BIT_OBSTACLE != 0 {
                    *cell &= !MAP_BIT_OBSTACLE;
                    st.cleared_cells += 1;
                }
                ebox = [ebox[0].min(gr), ebox[1].max(gr), ebox[2].min(gc), ebox[3].max(gc)];
            }
        }
        if ebox[0] <= ebox[1] {
            self.grow_explored_box(ebox);
        }
    }

    /// Category marks: cells with at least the frame's threshold of labelled points, never on a
    /// cell where that category was rejected as a false target.
    fn write_categories(&mut self, r0: i64, c0: i64, st: &mut UpdateStats) {
        let thr = st.cat_threshold.min(u16::MAX as u32) as u16;
        let side = self.scratch.side;
        let (rows, cols) = (self.bits.nrows() as i64, self.bits.ncols() as i64);
        for &t in &self.scratch.touched {
            let t = t as usize;
            let n = std::mem::replace(&mut self.scratch.cat_count[t], 0);
            if n < thr {
                continue;
            }
            let (cell, cat) = (t / NUM_CATEGORIES, t % NUM_CATEGORIES);
            let (gr, gc) = (r0 + (cell / side) as i64, c0 + (cell % side) as i64);
            if gr < 0 || gc < 0 || gr >= rows || gc >= cols {
                continue;
            }
            let (gr, gc) = (gr as usize, gc as usize);
            if self.false_cats[(gr, gc)] & (1 << cat) != 0 {
                continue;
            }
            let v = &mut self.bits[(gr, gc)];
            if *v & category_bit(cat as u8) == 0 {
                st.category_cells += 1;
            }
            *v |= category_bit(cat as u8);
        }
        self.scratch.touched.clear();
    }
}

/// Largest per-frame scratch square side, cells (its cell indices fit a u32 below [`NO_CELL`]).
const MAX_SCRATCH_SIDE: usize = 32_768;
/// No cell: bad depth, out of the explored band or outside the scratch square.
const NO_CELL: u32 = u32::MAX;
/// Height-band bits of a projected point.
const BAND_OBSTACLE: u8 = 1;
const BAND_SEMANTIC: u8 = 2;

/// Per-frame constants of the projection.
struct Bands {
    dmin: f32,
    dmax: f32,
    cam_h: f32,
    exp: (f32, f32),
    obst: (f32, f32),
    sem: (f32, f32),
    side: u32,
    side_f: f32,
    /// Agent position in scratch cells (row, col).
    agent: (f32, f32),
}

impl Bands {
    /// Projects one image row: writes each pixel's scratch cell (or [`NO_CELL`]) and band bits,
    /// grows `hit`, and returns (valid depths, of them inside the explored band). `rf`, `cf`
    /// are the row's forward factors in cells per metre, `ku` its up factor. On x86_64 CPUs with
    /// AVX2 a build of the same loop for AVX2 runs (same values; 1.19 ms against 1.35 ms per
    /// 640x480 frame for the baseline build, `projection_time_per_build`).
    fn project(
        &self,
        depth: &[f32],
        l: (&[f32], &[f32]),
        k: (f32, f32, f32),
        out: (&mut [u32], &mut [u8]),
        hit: &mut [u32; 4],
    ) -> (usize, usize) {
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above; std caches the detection).
            return unsafe { self.project_avx2(depth, l, k, out, hit) };
        }
        self.project_body(depth, l, k, out, hit)
    }

    /// [`Bands::project`] built for AVX2. The CPU must have AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn project_avx2(
        &self,
        depth: &[f32],
        l: (&[f32], &[f32]),
        k: (f32, f32, f32),
        out: (&mut [u32], &mut [u8]),
        hit: &mut [u32; 4],
    ) -> (usize, usize) {
        self.project_body(depth, l, k, out, hit)
    }

    /// The loop of [`Bands::project`], branch-free so that it vectorises; inlined into each build.
    #[inline(always)]
    fn project_body(
        &self,
        depth: &[f32],
        (row_l, col_l): (&[f32], &[f32]),
        (rf, cf, ku): (f32, f32, f32),
        (cell, band): (&mut [u32], &mut [u8]),
        hit: &mut [u32; 4],
    ) -> (usize, usize) {
        let (mut valid, mut in_band) = (0u32, 0u32);
        // Integer minima/maxima vectorise (AVX2 and SSE4.1 have them); float ones do not.
        let (mut r0, mut r1, mut c0, mut c1) = (i32::MAX, -1i32, i32::MAX, -1i32);
        let side = self.side as i32;
        let iter = depth
            .iter()
            .zip(row_l)
            .zip(col_l)
            .zip(cell.iter_mut().zip(band.iter_mut()));
        for (((&d, &rl), &cl), (cell, band)) in iter {
            let ok = d >= self.dmin && d < self.dmax;
            let hgt = self.cam_h + d * ku;
            let inb = ok && hgt >= self.exp.0 && hgt < self.exp.1;
            let rr = self.agent.0 + d * (rf + rl);
            let cc = self.agent.1 + d * (cf + cl);
            let inside = inb && rr >= 0.0 && cc >= 0.0 && rr < self.side_f && cc < self.side_f;
            // In range whenever `inside` (side <= 32768, so the index fits an i32); the
            // saturating casts keep the other lanes harmless.
            let (ri, ci) = (rr as i32, cc as i32);
            let idx = ri.wrapping_mul(side).wrapping_add(ci);
            *cell = if inside { idx as u32 } else { NO_CELL };
            let ob = hgt >= self.obst.0 && hgt < self.obst.1;
            let se = hgt >= self.sem.0 && hgt < self.sem.1;
            *band = ((ob as u8) * BAND_OBSTACLE) | ((se as u8) * BAND_SEMANTIC);
            valid += ok as u32;
            in_band += inb as u32;
            r0 = r0.min(if inside { ri } else { i32::MAX });
            r1 = r1.max(if inside { ri } else { -1 });
            c0 = c0.min(if inside { ci } else { i32::MAX });
            c1 = c1.max(if inside { ci } else { -1 });
        }
        if r1 >= 0 {
            let b = [r0 as u32, r1 as u32, c0 as u32, c1 as u32];
            *hit = [
                hit[0].min(b[0]),
                hit[1].max(b[1]),
                hit[2].min(b[2]),
                hit[3].max(b[3]),
            ];
        }
        (valid as usize, in_band as usize)
    }
}

#[inline(never)]
fn classify_bad(d: f32, st: &mut UpdateStats) {
    if !d.is_finite() {
        st.non_finite += 1;
    } else if d == 0.0 {
        st.zero += 1;
    } else if d < 0.0 {
        st.negative += 1;
    } else {
        st.out_of_range += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Per-pixel reference of [`Bands::project`]: the branchy loop it replaced.
    fn reference(
        b: &Bands,
        depth: &[f32],
        l: (&[f32], &[f32]),
        k: (f32, f32, f32),
    ) -> (Vec<u32>, Vec<u8>, [u32; 4], usize, usize) {
        let (mut cell, mut band) = (vec![NO_CELL; depth.len()], vec![0u8; depth.len()]);
        let (mut valid, mut in_band, mut hit) = (0, 0, [u32::MAX, 0, u32::MAX, 0]);
        for (i, &d) in depth.iter().enumerate() {
            let hgt = b.cam_h + d * k.2;
            let ob = hgt >= b.obst.0 && hgt < b.obst.1;
            let se = hgt >= b.sem.0 && hgt < b.sem.1;
            band[i] = ((ob as u8) * BAND_OBSTACLE) | ((se as u8) * BAND_SEMANTIC);
            if !(d >= b.dmin && d < b.dmax) {
                continue;
            }
            valid += 1;
            if !(hgt >= b.exp.0 && hgt < b.exp.1) {
                continue;
            }
            in_band += 1;
            let rr = b.agent.0 + d * (k.0 + l.0[i]);
            let cc = b.agent.1 + d * (k.1 + l.1[i]);
            if !(rr >= 0.0 && cc >= 0.0 && rr < b.side_f && cc < b.side_f) {
                continue;
            }
            let (ri, ci) = (rr as u32, cc as u32);
            cell[i] = ri * b.side + ci;
            hit = [hit[0].min(ri), hit[1].max(ri), hit[2].min(ci), hit[3].max(ci)];
        }
        (cell, band, hit, valid, in_band)
    }

    #[test]
    fn projection_builds_match_the_per_pixel_reference() {
        let b = Bands {
            dmin: 0.5,
            dmax: 5.0,
            cam_h: 0.88,
            exp: (0.0, 1.5),
            obst: (0.25, 1.13),
            sem: (0.0, 1.38),
            side: 287,
            side_f: 287.0,
            agent: (143.4, 143.6),
        };
        let mut seed = 0x1234_5678u32;
        let mut rnd = move || {
            seed ^= seed << 13;
            seed ^= seed >> 17;
            seed ^= seed << 5;
            seed as f32 / u32::MAX as f32
        };
        for row in 0..200 {
            let n = 1 + (rnd() * 700.0) as usize;
            // Depths across and beyond the range, with zeros, NaN, inf and negatives mixed in.
            let depth: Vec<f32> = (0..n)
                .map(|i| match i % 37 {
                    0 => 0.0,
                    1 => f32::NAN,
                    2 => f32::INFINITY,
                    3 => -1.0,
                    _ => rnd() * 7.0,
                })
                .collect();
            let rl: Vec<f32> = (0..n).map(|_| (rnd() - 0.5) * 40.0).collect();
            let cl: Vec<f32> = (0..n).map(|_| (rnd() - 0.5) * 40.0).collect();
            let k = ((rnd() - 0.5) * 40.0, (rnd() - 0.5) * 40.0, rnd() - 0.5);
            let want = reference(&b, &depth, (&rl, &cl), k);
            let (mut cell, mut band, mut hit) = (vec![0u32; n], vec![0u8; n], [u32::MAX, 0, u32::MAX, 0]);
            let counts = b.project(&depth, (&rl, &cl), k, (&mut cell, &mut band), &mut hit);
            let (mut cell2, mut band2, mut hit2) = (vec![0u32; n], vec![0u8; n], [u32::MAX, 0, u32::MAX, 0]);
            let counts2 = b.project_body(&depth, (&rl, &cl), k, (&mut cell2, &mut band2), &mut hit2);
            assert_eq!(
                (&cell, &hit, counts),
                (&want.0, &want.2, (want.3, want.4)),
                "row {row}"
            );
            assert_eq!(
                (&cell2, &hit2, counts2),
                (&want.0, &want.2, (want.3, want.4)),
                "row {row} (baseline build)"
            );
            // Band bits matter only where the pixel has a cell.
            for i in 0..n {
                if want.0[i] != NO_CELL {
                    assert_eq!((band[i], band2[i]), (want.1[i], want.1[i]), "row {row} pixel {i}");
                }
            }
        }
    }

    /// Projection time per build (run in release:
    /// `cargo test --release -p th-mapping --lib projection_time -- --ignored --nocapture`).
    #[test]
    #[ignore = "timing; run by hand in release"]
    fn projection_time_per_build() {
        let b = Bands {
            dmin: 0.5,
            dmax: 5.0,
            cam_h: 0.88,
            exp: (0.0, 1.5),
            obst: (0.25, 1.13),
            sem: (0.0, 1.38),
            side: 287,
            side_f: 287.0,
            agent: (143.4, 143.6),
        };
        let n = 640;
        let depth: Vec<f32> = (0..n).map(|i| 0.3 + (i % 97) as f32 * 0.05).collect();
        let rl: Vec<f32> = (0..n).map(|i| (i as f32 - 320.0) / 320.0 * 20.0).collect();
        let cl: Vec<f32> = rl.iter().map(|v| -v * 0.5).collect();
        let (mut cell, mut band, mut hit) = (vec![0u32; n], vec![0u8; n], [u32::MAX, 0, u32::MAX, 0]);
        // One 640x480 frame = 480 rows; 50 frames per build, builds alternating.
        let (mut t_dispatch, mut t_base) = (Vec::new(), Vec::new());
        for _ in 0..50 {
            let t = std::time::Instant::now();
            for r in 0..480 {
                let k = (r as f32 * 0.01, -(r as f32) * 0.01, (r as f32 - 240.0) / 500.0);
                std::hint::black_box(b.project(&depth, (&rl, &cl), k, (&mut cell, &mut band), &mut hit));
            }
            t_dispatch.push(t.elapsed().as_secs_f64() * 1e3);
            let t = std::time::Instant::now();
            for r in 0..480 {
                let k = (r as f32 * 0.01, -(r as f32) * 0.01, (r as f32 - 240.0) / 500.0);
                std::hint::black_box(b.project_body(&depth, (&rl, &cl), k, (&mut cell, &mut band), &mut hit));
            }
            t_base.push(t.elapsed().as_secs_f64() * 1e3);
        }
        t_dispatch.sort_by(f64::total_cmp);
        t_base.sort_by(f64::total_cmp);
        println!(
            "projection of a 640x480 frame: dispatched build {:.3} ms, baseline build {:.3} ms (medians of 50)",
            t_dispatch[25], t_base[25]
        );
    }
}
