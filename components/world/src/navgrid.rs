//! The navigation grid, computed from the scene geometry (so it works for procedural and loaded
//! scenes alike), and its islands.
//!
//! Rule (documented choice, close to habitat's navmesh with `max_climb 0.2`, agent height 0.88,
//! radius 0.18): a 5 cm cell has **floor** when an upward-facing triangle (normal z > 0.7, i.e.
//! slope < 45°) covers its centre at a height in `[floor_z - 0.1, floor_z + max_climb]`. Every
//! part of a triangle inside the agent's height band `(floor_z + max_climb, floor_z + height)` is
//! an **obstacle** (clipped to the band, then every cell its outline or interior touches).
//! Geometry below the band (rugs, steps under 0.2 m) is climbable; geometry above it (a
//! wall-hung tv, door lintels, the ceiling) is passed under. A cell is **navigable** when it has
//! floor and no obstacle or floorless cell lies within the agent radius of its centre.

use crate::mesh::SceneMesh;

/// Geometry of the agent and the grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavGridConfig {
    /// Cell size, metres (SemExp / L3MVN map resolution: 0.05).
    pub cell_m: f32,
    /// Agent cylinder radius, metres (habitat ObjectNav: 0.18).
    pub agent_radius_m: f32,
    /// Agent height, metres (habitat ObjectNav: 0.88).
    pub agent_height_m: f32,
    /// Highest climbable step, metres (habitat AgentConfig `max_climb`: 0.2).
    pub max_climb_m: f32,
    /// Floor height of the storey, metres.
    pub floor_z: f32,
    /// Keep only floor cells under a roof: some geometry above the agent's head (terrain and
    /// gardens around a loaded building, the top of a flat roof). Off for procedural houses,
    /// which have a ceiling over every room.
    pub require_cover: bool,
}

impl Default for NavGridConfig {
    fn default() -> Self {
        NavGridConfig {
            cell_m: 0.05,
            agent_radius_m: 0.18,
            agent_height_m: 0.88,
            max_climb_m: 0.2,
            floor_z: 0.0,
            require_cover: false,
        }
    }
}

/// Navigable cells of one storey. Cell `(row, col)` covers world `x` in
/// `[origin.x + col*cell, +cell)` and `y` in `[origin.y + row*cell, +cell)`; index `row*cols + col`.
#[derive(Debug, Clone, PartialEq)]
pub struct NavGrid {
    pub cfg: NavGridConfig,
    pub origin: [f32; 2],
    pub rows: usize,
    pub cols: usize,
    pub floor: Vec<bool>,
    /// Obstacle cells before inflation.
    pub obstacle: Vec<bool>,
    pub navigable: Vec<bool>,
    /// Island id per cell (0 = not navigable), 8-connected components numbered from 1.
    pub island: Vec<u32>,
    /// Cell count per island id (index 0 unused).
    pub island_sizes: Vec<usize>,
    /// Id of the largest island (0 when nothing is navigable).
    pub largest_island: u32,
}

/// Clips a polygon to `z >= lo` (`keep_above`) or `z <= lo`.
fn clip_z(poly: &[[f32; 3]], lo: f32, keep_above: bool) -> Vec<[f32; 3]> {
    let inside = |p: &[f32; 3]| if keep_above { p[2] >= lo } else { p[2] <= lo };
    let mut out = Vec::with_capacity(poly.len() + 2);
    for i in 0..poly.len() {
        let a = poly[i];
        let b = poly[(i + 1) % poly.len()];
        let (ia, ib) = (inside(&a), inside(&b));
        if ia {
            out.push(a);
        }
        if ia != ib {
            let t = (lo - a[2]) / (b[2] - a[2]);
            out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), lo]);
        }
    }
    out
}

/// The in-grid 8-neighbours of cell `i` of a `rows x cols` grid: (row, col, index).
pub(crate) fn neighbours8(rows: usize, cols: usize, i: usize) -> impl Iterator<Item = (i64, i64, usize)> {
    let (r, c) = ((i / cols) as i64, (i % cols) as i64);
    let (rows, cols) = (rows as i64, cols as i64);
    (-1..=1i64)
        .flat_map(move |dr| (-1..=1i64).map(move |dc| (r + dr, c + dc, (dr, dc))))
        .filter(move |&(rr, cc, d)| d != (0, 0) && rr >= 0 && cc >= 0 && rr < rows && cc < cols)
        .map(move |(rr, cc, _)| (rr, cc, (rr * cols + cc) as usize))
}

fn cross2(o: [f32; 2], a: [f32; 2], b: [f32; 2]) -> f32 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// Whether `p` lies in the convex polygon `poly` (either winding).
fn in_convex(poly: &[[f32; 2]], p: [f32; 2]) -> bool {
    let mut sign = 0.0f32;
    for i in 0..poly.len() {
        let c = cross2(poly[i], poly[(i + 1) % poly.len()], p);
        if c.abs() < 1e-9 {
            continue;
        }
        if sign == 0.0 {
            sign = c.signum();
        } else if c.signum() != sign {
            return false;
        }
    }
    true
}

impl NavGrid {
    /// Builds the grid of `mesh` (see the module doc for the rule).
    pub fn build(mesh: &SceneMesh, cfg: NavGridConfig) -> NavGrid {
        let (mut lo, mut hi) = ([f32::MAX; 2], [f32::MIN; 2]);
        for v in &mesh.vertices {
            if v.iter().all(|c| c.is_finite()) {
                lo = [lo[0].min(v[0]), lo[1].min(v[1])];
                hi = [hi[0].max(v[0]), hi[1].max(v[1])];
            }
        }
        if lo[0] > hi[0] {
            lo = [0.0; 2];
            hi = [0.0; 2];
        }
        let cell = cfg.cell_m.max(1e-3);
        let origin = [lo[0] - 2.0 * cell, lo[1] - 2.0 * cell];
        let cols = (((hi[0] - origin[0]) / cell).ceil() as usize + 2).min(20_000);
        let rows = (((hi[1] - origin[1]) / cell).ceil() as usize + 2).min(20_000);
        let mut g = NavGrid {
            cfg,
            origin,
            rows,
            cols,
            floor: vec![false; rows * cols],
            obstacle: vec![false; rows * cols],
            navigable: vec![false; rows * cols],
            island: vec![0; rows * cols],
            island_sizes: vec![0],
            largest_island: 0,
        };
        let band_lo = cfg.floor_z + cfg.max_climb_m;
        let band_hi = cfg.floor_z + cfg.agent_height_m;
        let mut cover = cfg.require_cover.then(|| vec![false; rows * cols]);
        for t in &mesh.triangles {
            let v = t
                .idx
                .map(|i| mesh.vertices.get(i as usize).copied().unwrap_or([f32::NAN; 3]));
            if v.iter().flatten().any(|c| !c.is_finite()) {
                continue;
            }
            let u = [v[1][0] - v[0][0], v[1][1] - v[0][1], v[1][2] - v[0][2]];
            let w = [v[2][0] - v[0][0], v[2][1] - v[0][1], v[2][2] - v[0][2]];
            let n = [
                u[1] * w[2] - u[2] * w[1],
                u[2] * w[0] - u[0] * w[2],
                u[0] * w[1] - u[1] * w[0],
            ];
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            let zmin = v.iter().map(|p| p[2]).fold(f32::MAX, f32::min);
            let zmax = v.iter().map(|p| p[2]).fold(f32::MIN, f32::max);
            if len > 0.0 && n[2] / len > 0.7 && zmin >= cfg.floor_z - 0.1 && zmax <= band_lo {
                let poly: Vec<[f32; 2]> = v.iter().map(|p| [p[0], p[1]]).collect();
                g.fill_polygon(&poly, true, false);
            }
            if zmax > band_lo && zmin < band_hi {
                let clipped = clip_z(&clip_z(&v, band_lo + 1e-4, true), band_hi, false);
                if !clipped.is_empty() {
                    let poly: Vec<[f32; 2]> = clipped.iter().map(|p| [p[0], p[1]]).collect();
                    g.fill_polygon(&poly, false, true);
                }
            }
            if let Some(cover) = cover.as_mut() {
                if zmin >= band_hi && len > 0.0 && n[2].abs() / len > 0.1 {
                    let poly: Vec<[f32; 2]> = v.iter().map(|p| [p[0], p[1]]).collect();
                    g.for_cells_in(&poly, |i| cover[i] = true);
                }
            }
        }
        if let Some(cover) = cover {
            for (f, c) in g.floor.iter_mut().zip(cover) {
                *f &= c;
            }
        }
        g.inflate();
        g.label_islands();
        g
    }

    /// Calls `f` with every cell whose centre lies in the convex polygon `poly`.
    fn for_cells_in(&self, poly: &[[f32; 2]], mut f: impl FnMut(usize)) {
        let cell = self.cfg.cell_m;
        let (mut lo, mut hi) = ([f32::MAX; 2], [f32::MIN; 2]);
        for p in poly {
            lo = [lo[0].min(p[0]), lo[1].min(p[1])];
            hi = [hi[0].max(p[0]), hi[1].max(p[1])];
        }
        let c0 = (((lo[0] - self.origin[0]) / cell).floor().max(0.0)) as usize;
        let r0 = (((lo[1] - self.origin[1]) / cell).floor().max(0.0)) as usize;
        let c1 =
            ((((hi[0] - self.origin[0]) / cell).floor().max(0.0)) as usize).min(self.cols.saturating_sub(1));
        let r1 =
            ((((hi[1] - self.origin[1]) / cell).floor().max(0.0)) as usize).min(self.rows.saturating_sub(1));
        for r in r0..=r1 {
            for c in c0..=c1 {
                let i = r * self.cols + c;
                if in_convex(poly, self.cell_centre(i)) {
                    f(i);
                }
            }
        }
    }

    /// Marks the cells of a convex polygon: centres inside it, plus (`conservative`) every cell
    /// its outline passes through, so that vertical faces (zero area seen from above) count.
    fn fill_polygon(&mut self, poly: &[[f32; 2]], as_floor: bool, conservative: bool) {
        let cell = self.cfg.cell_m;
        let (mut lo, mut hi) = ([f32::MAX; 2], [f32::MIN; 2]);
        for p in poly {
            lo = [lo[0].min(p[0]), lo[1].min(p[1])];
            hi = [hi[0].max(p[0]), hi[1].max(p[1])];
        }
        let c0 = (((lo[0] - self.origin[0]) / cell).floor().max(0.0)) as usize;
        let r0 = (((lo[1] - self.origin[1]) / cell).floor().max(0.0)) as usize;
        let c1 = ((((hi[0] - self.origin[0]) / cell).floor()) as usize).min(self.cols.saturating_sub(1));
        let r1 = ((((hi[1] - self.origin[1]) / cell).floor()) as usize).min(self.rows.saturating_sub(1));
        for r in r0..=r1 {
            for c in c0..=c1 {
                let p = self.cell_centre(r * self.cols + c);
                if in_convex(poly, p) {
                    self.mark(r, c, as_floor);
                }
            }
        }
        if conservative {
            for i in 0..poly.len() {
                let a = poly[i];
                let b = poly[(i + 1) % poly.len()];
                let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
                let n = (len / (cell * 0.5)).ceil() as usize + 1;
                for k in 0..=n {
                    let t = k as f32 / n as f32;
                    let p = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
                    if let Some((r, c)) = self.cell_of(p) {
                        self.mark(r, c, as_floor);
                    }
                }
            }
        }
    }

    fn mark(&mut self, r: usize, c: usize, as_floor: bool) {
        let i = r * self.cols + c;
        if as_floor {
            self.floor[i] = true;
        } else {
            self.obstacle[i] = true;
        }
    }

    /// Navigable = floor and no obstacle / floorless cell within the agent radius.
    fn inflate(&mut self) {
        let cell = self.cfg.cell_m;
        let rad = self.cfg.agent_radius_m / cell;
        let k = rad.ceil() as i64;
        let mut offsets = Vec::new();
        for dy in -k..=k {
            for dx in -k..=k {
                if ((dx * dx + dy * dy) as f32) <= rad * rad {
                    offsets.push((dy, dx));
                }
            }
        }
        let mut blocked = vec![false; self.rows * self.cols];
        let (rows, cols) = (self.rows as i64, self.cols as i64);
        for r in 0..rows {
            for c in 0..cols {
                let i = (r * cols + c) as usize;
                if !self.obstacle[i] && self.floor[i] {
                    continue;
                }
                // Only cells next to a free floor cell can block anything new.
                let edge = [(0, 1), (1, 0), (0, -1), (-1, 0)].iter().any(|(dr, dc)| {
                    let (rr, cc) = (r + dr, c + dc);
                    rr >= 0 && cc >= 0 && rr < rows && cc < cols && {
                        let j = (rr * cols + cc) as usize;
                        self.floor[j] && !self.obstacle[j]
                    }
                });
                if !edge {
                    blocked[i] = true;
                    continue;
                }
                for &(dy, dx) in &offsets {
                    let (rr, cc) = (r + dy, c + dx);
                    if rr >= 0 && cc >= 0 && rr < rows && cc < cols {
                        blocked[(rr * cols + cc) as usize] = true;
                    }
                }
            }
        }
        for (i, nav) in self.navigable.iter_mut().enumerate() {
            *nav = self.floor[i] && !self.obstacle[i] && !blocked[i];
        }
    }

    fn label_islands(&mut self) {
        let mut next = 0u32;
        let mut stack = Vec::new();
        for start in 0..self.navigable.len() {
            if !self.navigable[start] || self.island[start] != 0 {
                continue;
            }
            next += 1;
            let mut size = 0;
            self.island[start] = next;
            stack.push(start);
            while let Some(i) = stack.pop() {
                size += 1;
                for (_, _, j) in neighbours8(self.rows, self.cols, i) {
                    if self.navigable[j] && self.island[j] == 0 {
                        self.island[j] = next;
                        stack.push(j);
                    }
                }
            }
            self.island_sizes.push(size);
        }
        self.largest_island = (1..self.island_sizes.len())
            .max_by_key(|&k| (self.island_sizes[k], std::cmp::Reverse(k)))
            .unwrap_or(0) as u32;
    }

    /// World centre of cell index `i`.
    pub fn cell_centre(&self, i: usize) -> [f32; 2] {
        let (r, c) = (i / self.cols, i % self.cols);
        [
            self.origin[0] + (c as f32 + 0.5) * self.cfg.cell_m,
            self.origin[1] + (r as f32 + 0.5) * self.cfg.cell_m,
        ]
    }

    /// The cell holding world point `p`, or `None` outside the grid (or for a non-finite point).
    pub fn cell_of(&self, p: [f32; 2]) -> Option<(usize, usize)> {
        if !(p[0].is_finite() && p[1].is_finite()) {
            return None;
        }
        let c = ((p[0] - self.origin[0]) / self.cfg.cell_m).floor();
        let r = ((p[1] - self.origin[1]) / self.cfg.cell_m).floor();
        (c >= 0.0 && r >= 0.0 && (c as usize) < self.cols && (r as usize) < self.rows)
            .then_some((r as usize, c as usize))
    }

    /// Cell index of `p`.
    pub fn index_of(&self, p: [f32; 2]) -> Option<usize> {
        self.cell_of(p).map(|(r, c)| r * self.cols + c)
    }

    /// Whether the agent may stand with its centre at `p`.
    pub fn is_navigable(&self, p: [f32; 2]) -> bool {
        self.index_of(p).is_some_and(|i| self.navigable[i])
    }

    /// Whether `p` is on the largest island.
    pub fn on_largest_island(&self, p: [f32; 2]) -> bool {
        self.index_of(p)
            .is_some_and(|i| self.largest_island != 0 && self.island[i] == self.largest_island)
    }

    /// Cells of an island.
    pub fn island_cells(&self, id: u32) -> Vec<usize> {
        (0..self.island.len())
            .filter(|&i| id != 0 && self.island[i] == id)
            .collect()
    }

    /// Navigable area of an island, m².
    pub fn island_area_m2(&self, id: u32) -> f32 {
        self.island_sizes.get(id as usize).copied().unwrap_or(0) as f32 * self.cfg.cell_m * self.cfg.cell_m
    }

    /// Island radius: the largest distance from the island's centroid to one of its cells
    /// (habitat filters starts by `island_radius >= 1.5 m`).
    pub fn island_radius_m(&self, id: u32) -> f32 {
        let cells = self.island_cells(id);
        if cells.is_empty() {
            return 0.0;
        }
        let mut s = [0.0f64; 2];
        for &i in &cells {
            let p = self.cell_centre(i);
            s[0] += p[0] as f64;
            s[1] += p[1] as f64;
        }
        let cx = (s[0] / cells.len() as f64) as f32;
        let cy = (s[1] / cells.len() as f64) as f32;
        cells
            .iter()
            .map(|&i| {
                let p = self.cell_centre(i);
                ((p[0] - cx).powi(2) + (p[1] - cy).powi(2)).sqrt()
            })
            .fold(0.0, f32::max)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::mesh::Material;
    use th_types::ObjectClass;

    /// An open 6 x 4 m room with 0.1 m walls, plus optional boxes.
    pub(crate) fn room(boxes: &[([f32; 3], [f32; 3])]) -> SceneMesh {
        let mut m = SceneMesh::default();
        let mat = m.add_material(Material {
            albedo: [200; 3],
            noise: 0.0,
        });
        m.add_box([0.0, 0.0, -0.05], [6.0, 4.0, 0.0], 0, ObjectClass::Floor, mat);
        m.add_box([-0.1, -0.1, 0.0], [6.1, 0.0, 2.5], 0, ObjectClass::Wall, mat);
        m.add_box([-0.1, 4.0, 0.0], [6.1, 4.1, 2.5], 0, ObjectClass::Wall, mat);
        m.add_box([-0.1, 0.0, 0.0], [0.0, 4.0, 2.5], 0, ObjectClass::Wall, mat);
        m.add_box([6.0, 0.0, 0.0], [6.1, 4.0, 2.5], 0, ObjectClass::Wall, mat);
        for (i, (a, b)) in boxes.iter().enumerate() {
            m.add_box(*a, *b, i as u16 + 1, ObjectClass::Table, mat);
        }
        m
    }

    #[test]
    fn walls_are_inflated_low_objects_are_not_obstacles() {
        let m = room(&[
            ([2.0, 2.0, 0.0], [2.5, 2.5, 0.15]), // a step: climbable
            ([4.0, 1.0, 0.0], [4.5, 1.5, 0.24]), // a low table: above max_climb, blocks
            ([1.0, 3.0, 1.2], [1.5, 3.05, 1.6]), // a wall-hung frame: passed under
        ]);
        let g = NavGrid::build(&m, NavGridConfig::default());
        assert!(g.is_navigable([3.0, 2.0]));
        assert!(g.is_navigable([2.25, 2.25]), "a 15 cm step is climbable");
        assert!(!g.is_navigable([4.25, 1.25]), "a 24 cm table blocks");
        assert!(!g.is_navigable([4.25, 1.65]), "inflated by the radius");
        assert!(g.is_navigable([1.25, 2.9]), "wall-hung things do not block");
        assert!(
            g.is_navigable([0.25, 2.0]) && !g.is_navigable([0.1, 2.0]),
            "0.18 m from the wall"
        );
        assert!(!g.is_navigable([-1.0, 2.0]) && !g.is_navigable([f32::NAN, 0.0]));
        assert_eq!(g.largest_island, 1);
        assert!(g.island_radius_m(1) > 1.5);
        let area = g.island_area_m2(1);
        assert!(
            area > (5.64 * 3.64 - 1.2) && area < 5.64 * 3.64 + 0.5,
            "area {area}"
        );
    }
}
