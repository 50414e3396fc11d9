//! Per-frame map update (paper §III-B-1): depth -> point cloud -> height bands -> cells, then
//! max-aggregation into the [`SemanticMap`], obstacle clearing and location stamps.
//!
//! Geometry (released L3MVN `model.py` lines 63-133 and `envs/utils/depth_utils.py` lines
//! 175-298, without the voxel grid): pixel (u, v) with z-depth `d`
//! is, in the agent frame (forward, left, up), `forward = d (cos t - a sin t)`,
//! `up = d (sin t + a cos t)`, `left = -d (u - cx) / f` with `a = (cy - v) / f`, `t` the tilt
//! (negative = looking down) and `f = (W/2) / tan(HFOV/2)`. Height above the floor is
//! `camera_height + up`. The agent pose then rotates (yaw CCW) and translates the point into the
//! episode frame (both rotations are nalgebra `Rotation2`s, applied to the per-row and per-column
//! factors, not per pixel), and the cell is `(origin_row + y / res, origin_col + x / res)` (floor).
//! Points are binned to their nearest cell (the released code splats trilinearly).

use crate::map::SemanticMap;
use crate::projection::{classify_bad, Bands, BAND_OBSTACLE, BAND_SEMANTIC, MAX_SCRATCH_SIDE, NO_CELL};
use crate::MappingError;
use nalgebra::{Rotation2, Vector2};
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
        // Camera ray (forward, up) -> agent frame: pitched by the tilt.
        let pitch = Rotation2::new(tilt);
        // Agent (forward, left) -> episode (x, y): turned by the yaw; a cell's (row, col) is (y, x).
        let yaw = Rotation2::new(pose.yaw);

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
            let xy = yaw * Vector2::new(0.0, kl);
            sc.row_l.push(xy.y * inv_res);
            sc.col_l.push(xy.x * inv_res);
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
            let fu = pitch * Vector2::new(1.0, a);
            let (kf, ku) = (fu.x, fu.y);
            let xy = yaw * Vector2::new(kf, 0.0);
            let (rf, cf) = (xy.y * inv_res, xy.x * inv_res);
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
