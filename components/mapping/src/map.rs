//! The semantic map `M` of paper §III-B-1: C = n + 5 channels over a W x H grid of 5 cm cells.
//!
//! Storage is one `u32` bit set per cell (an `Array2<u32>`, row-major, `rows x cols`) with the
//! same bit layout as [`th_types::MapView`]: bit 0 obstacle, 1 explored, 2 current location,
//! 3 past locations, 4 + c category c, 16 false target. A channel is a bit plane; this makes the
//! window export a row copy and the per-frame update a handful of OR operations.

use crate::{MappingConfig, MappingError};
use ndarray::{Array2, Array3, ArrayView2};
use th_types::map_view::{
    category_bit, MAP_BITS_FALSE_TARGET, MAP_BIT_CURRENT, MAP_BIT_EXPLORED, MAP_BIT_OBSTACLE, MAP_BIT_PAST,
};
use th_types::{MapGeometry, Pose, NUM_CATEGORIES};

/// Number of channels C = n + 5 (paper §III-B-1).
pub const NUM_CHANNELS: usize = NUM_CATEGORIES + 5;

/// All category bits of a cell.
pub const CATEGORY_BITS: u32 = ((1u32 << NUM_CATEGORIES) - 1) << th_types::map_view::MAP_CATEGORY_SHIFT;

/// One channel of the semantic map.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Channel {
    Obstacle,
    Explored,
    CurrentLocation,
    PastLocations,
    /// Object category `c` (a [`th_types::Category`] id).
    Category(u8),
    /// Targets the Detection Helper rejected (paper §III-B-1, last channel).
    FalseTarget,
}

impl Channel {
    /// Bit of this channel in a cell's bit set; `None` for a category id out of range.
    pub fn bit(self) -> Option<u32> {
        Some(match self {
            Channel::Obstacle => MAP_BIT_OBSTACLE,
            Channel::Explored => MAP_BIT_EXPLORED,
            Channel::CurrentLocation => MAP_BIT_CURRENT,
            Channel::PastLocations => MAP_BIT_PAST,
            Channel::Category(c) if (c as usize) < NUM_CATEGORIES => category_bit(c),
            Channel::Category(_) => return None,
            Channel::FalseTarget => MAP_BITS_FALSE_TARGET,
        })
    }

    /// Channel index in the C x H x W tensor (0 obstacle .. 4 + n false target).
    pub fn index(self) -> usize {
        match self {
            Channel::Obstacle => 0,
            Channel::Explored => 1,
            Channel::CurrentLocation => 2,
            Channel::PastLocations => 3,
            Channel::Category(c) => 4 + c as usize,
            Channel::FalseTarget => 4 + NUM_CATEGORIES,
        }
    }
}

/// Inclusive bounding box of cells, `[row_min, row_max, col_min, col_max]`.
pub type CellBox = [usize; 4];

/// The paper's semantic map plus the agent state needed to stamp locations.
#[derive(Debug, Clone)]
pub struct SemanticMap {
    pub(crate) cfg: MappingConfig,
    pub(crate) geom: MapGeometry,
    pub(crate) bits: Array2<u32>,
    /// Per cell, the categories rejected there (bit c = category c), so a false target never
    /// becomes a target again; the FalseTarget bit is set wherever this is non-zero.
    pub(crate) false_cats: Array2<u16>,
    pub(crate) explored_box: Option<CellBox>,
    pub(crate) agent: Pose,
    pub(crate) agent_cell: (i32, i32),
    pub(crate) tilt_deg: f32,
    pub(crate) last_stamp: Option<CellBox>,
    pub(crate) last_cell: Option<(i32, i32)>,
    pub(crate) episode: u64,
    pub(crate) step: u32,
    pub(crate) scratch: crate::update::Scratch,
}

impl SemanticMap {
    /// An empty map (validates the config).
    pub fn new(cfg: MappingConfig) -> Result<SemanticMap, MappingError> {
        cfg.validate()?;
        let geom = cfg.geometry();
        let (r, c) = (geom.rows as usize, geom.cols as usize);
        Ok(SemanticMap {
            bits: Array2::zeros((r, c)),
            false_cats: Array2::zeros((r, c)),
            explored_box: None,
            agent: Pose::default(),
            agent_cell: (geom.origin_row as i32, geom.origin_col as i32),
            tilt_deg: 0.0,
            last_stamp: None,
            last_cell: None,
            episode: 0,
            step: 0,
            scratch: crate::update::Scratch::default(),
            cfg,
            geom,
        })
    }

    /// Clears every channel for a new episode; the agent is back at the map centre (paper §III-B-1).
    pub fn reset(&mut self) {
        self.bits.fill(0);
        self.false_cats.fill(0);
        self.explored_box = None;
        self.agent = Pose::default();
        self.agent_cell = (self.geom.origin_row as i32, self.geom.origin_col as i32);
        self.tilt_deg = 0.0;
        self.last_stamp = None;
        self.last_cell = None;
        self.step = 0;
    }

    pub fn config(&self) -> &MappingConfig {
        &self.cfg
    }

    pub fn geometry(&self) -> MapGeometry {
        self.geom
    }

    pub fn rows(&self) -> usize {
        self.bits.nrows()
    }

    pub fn cols(&self) -> usize {
        self.bits.ncols()
    }

    /// Agent pose of the last update (episode frame).
    pub fn agent(&self) -> Pose {
        self.agent
    }

    /// Map cell of the agent (row, col), possibly outside the map if the agent left it.
    pub fn agent_cell(&self) -> (i32, i32) {
        self.agent_cell
    }

    pub fn tilt_deg(&self) -> f32 {
        self.tilt_deg
    }

    pub fn episode(&self) -> u64 {
        self.episode
    }

    pub fn step(&self) -> u32 {
        self.step
    }

    /// Bounding box of explored cells, `None` before the first valid point.
    pub fn explored_box(&self) -> Option<CellBox> {
        self.explored_box
    }

    /// All channels as bit sets, `rows x cols` (bit layout of [`th_types::MapView`]).
    pub fn bits(&self) -> ArrayView2<'_, u32> {
        self.bits.view()
    }

    /// Bit set of one cell; 0 outside the map.
    pub fn cell(&self, row: i64, col: i64) -> u32 {
        if row < 0 || col < 0 {
            return 0;
        }
        self.bits.get((row as usize, col as usize)).copied().unwrap_or(0)
    }

    /// Whether a channel is set in a cell (false outside the map or for a bad category).
    pub fn is_set(&self, ch: Channel, row: i64, col: i64) -> bool {
        ch.bit().is_some_and(|b| self.cell(row, col) & b != 0)
    }

    /// One channel as a 0/1 plane, `rows x cols` (for pictures and tests).
    pub fn channel(&self, ch: Channel) -> Result<Array2<u8>, MappingError> {
        let bit = channel_bit(ch)?;
        Ok(self.bits.mapv(|v| u8::from(v & bit != 0)))
    }

    /// Number of cells where a channel is set.
    pub fn count(&self, ch: Channel) -> Result<usize, MappingError> {
        let bit = channel_bit(ch)?;
        Ok(self.bits.iter().filter(|&&v| v & bit != 0).count())
    }

    /// The whole map as the paper's C x H x W 0/1 tensor (channel order of [`Channel::index`]).
    pub fn to_array3(&self) -> Array3<u8> {
        let (r, c) = self.bits.dim();
        let mut out = Array3::zeros((NUM_CHANNELS, r, c));
        for ((row, col), &v) in self.bits.indexed_iter() {
            for ch in 0..NUM_CHANNELS {
                out[(ch, row, col)] = ((v >> ch) & 1) as u8;
            }
        }
        out
    }

    /// Categories rejected at a cell (bit c = category c).
    pub fn false_categories(&self, row: usize, col: usize) -> u16 {
        self.false_cats.get((row, col)).copied().unwrap_or(0)
    }

    /// Whether the cell holds category `c` as a target (never true on a false-target cell of `c`).
    pub fn is_target(&self, category: u8, row: usize, col: usize) -> bool {
        if category as usize >= NUM_CATEGORIES {
            return false;
        }
        let v = self.bits.get((row, col)).copied().unwrap_or(0);
        v & category_bit(category) != 0 && self.false_categories(row, col) & (1 << category) == 0
    }

    /// Number of target cells of a category (false targets excluded).
    pub fn target_cells(&self, category: u8) -> usize {
        if category as usize >= NUM_CATEGORIES {
            return 0;
        }
        let b = category_bit(category);
        self.bits.iter().filter(|&&v| v & b != 0).count()
    }

    /// Sets or clears one channel at one cell (for hand-made maps, tests and the policy's own
    /// marks, e.g. collision obstacles). Setting Explored grows the explored bounding box.
    pub fn set(&mut self, ch: Channel, row: usize, col: usize, on: bool) -> Result<(), MappingError> {
        let bit = channel_bit(ch)?;
        let (rows, cols) = self.bits.dim();
        let v = self.bits.get_mut((row, col)).ok_or(MappingError::CellOutOfMap {
            row: row as i64,
            col: col as i64,
            rows,
            cols,
        })?;
        if on {
            *v |= bit;
            if bit & MAP_BIT_EXPLORED != 0 {
                self.grow_explored_box([row, row, col, col]);
            }
        } else {
            *v &= !bit;
        }
        Ok(())
    }

    /// Sets a channel on the inclusive rectangle rows r0..=r1, cols c0..=c1 (clamped to the map).
    pub fn fill_rect(
        &mut self,
        ch: Channel,
        r0: usize,
        c0: usize,
        r1: usize,
        c1: usize,
    ) -> Result<(), MappingError> {
        let (rows, cols) = self.bits.dim();
        for r in r0..=r1.min(rows - 1) {
            for c in c0..=c1.min(cols - 1) {
                self.set(ch, r, c, true)?;
            }
        }
        Ok(())
    }

    /// Moves the given cells of `category` to the false-target channel (paper §IV-B-3: "mask it
    /// out, record it"): the category bit is cleared and stays cleared in later updates, so these
    /// cells never count as targets. Cells without the category are recorded too (the detector
    /// may see the same false object again). Returns how many cells held the category.
    pub fn mark_false_target(
        &mut self,
        category: u8,
        cells: &[(usize, usize)],
    ) -> Result<usize, MappingError> {
        if category as usize >= NUM_CATEGORIES {
            return Err(MappingError::Category(category));
        }
        let (rows, cols) = self.bits.dim();
        let cb = category_bit(category);
        let mut moved = 0;
        for &(r, c) in cells {
            if r >= rows || c >= cols {
                return Err(MappingError::CellOutOfMap {
                    row: r as i64,
                    col: c as i64,
                    rows,
                    cols,
                });
            }
            let v = &mut self.bits[(r, c)];
            moved += usize::from(*v & cb != 0);
            *v = (*v & !cb) | MAP_BITS_FALSE_TARGET;
            self.false_cats[(r, c)] |= 1 << category;
        }
        Ok(moved)
    }

    /// [`Self::mark_false_target`] for every cell where `mask` is true (mask of the map's shape).
    pub fn mark_false_target_mask(
        &mut self,
        category: u8,
        mask: ArrayView2<'_, bool>,
    ) -> Result<usize, MappingError> {
        let (rows, cols) = self.bits.dim();
        if mask.dim() != (rows, cols) {
            return Err(MappingError::MaskShape {
                got_rows: mask.nrows(),
                got_cols: mask.ncols(),
                rows,
                cols,
            });
        }
        let cells: Vec<(usize, usize)> = mask.indexed_iter().filter(|(_, &m)| m).map(|(i, _)| i).collect();
        self.mark_false_target(category, &cells)
    }

    /// Marks every cell of `category` within `radius` cells (square) of (row, col) as a false
    /// target: the usual call after the Detection Helper rejects the object at a goal cell.
    pub fn mark_false_target_near(
        &mut self,
        category: u8,
        row: i64,
        col: i64,
        radius: usize,
    ) -> Result<usize, MappingError> {
        if category as usize >= NUM_CATEGORIES {
            return Err(MappingError::Category(category));
        }
        let cb = category_bit(category);
        let (rows, cols) = self.bits.dim();
        let r = radius as i64;
        let mut cells = Vec::new();
        for rr in (row - r).max(0)..=(row + r).min(rows as i64 - 1) {
            for cc in (col - r).max(0)..=(col + r).min(cols as i64 - 1) {
                if self.bits[(rr as usize, cc as usize)] & cb != 0 {
                    cells.push((rr as usize, cc as usize));
                }
            }
        }
        self.mark_false_target(category, &cells)
    }

    /// Places the agent without integrating a frame (hand-made maps, tests, replays): sets
    /// the pose and cell used by the window, the frontier costs and the location stamps.
    pub fn set_agent(&mut self, pose: Pose) -> Result<(), MappingError> {
        if !pose.is_finite() {
            return Err(MappingError::BadPose {
                x: pose.x,
                y: pose.y,
                yaw: pose.yaw,
            });
        }
        self.agent = pose;
        let (r, c) = self.geom.to_cell_f(pose.x, pose.y);
        self.agent_cell = (r.floor() as i32, c.floor() as i32);
        Ok(())
    }

    /// Replaces the config; the map grid (rows, cols, resolution) must stay the same.
    pub fn set_config(&mut self, cfg: MappingConfig) -> Result<(), MappingError> {
        cfg.validate()?;
        if cfg.geometry() != self.geom {
            return Err(MappingError::Config(
                "set_config cannot change map_rows, map_cols or resolution_m; build a new SemanticMap".into(),
            ));
        }
        self.cfg = cfg;
        Ok(())
    }

    pub(crate) fn grow_explored_box(&mut self, b: CellBox) {
        self.explored_box = Some(match self.explored_box {
            None => b,
            Some(o) => [o[0].min(b[0]), o[1].max(b[1]), o[2].min(b[2]), o[3].max(b[3])],
        });
    }
}

fn channel_bit(ch: Channel) -> Result<u32, MappingError> {
    match ch {
        Channel::Category(c) => ch.bit().ok_or(MappingError::Category(c)),
        _ => ch.bit().ok_or(MappingError::Category(u8::MAX)),
    }
}
