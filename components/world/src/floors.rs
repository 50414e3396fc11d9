//! Storeys of a loaded building, found from its geometry: heights where upward-facing surfaces
//! the agent can stand on add up to a floor.
//!
//! Rule: the area of upward-facing triangles (normal z > 0.9) is summed per 5 cm height bin;
//! every bin with at least `floor_min_area_m2` of such area (after adding its two neighbours, so
//! a floor that straddles a bin edge counts whole) is a candidate. Candidates are visited from
//! the lowest up; one is a storey when its navigation grid (with the roof rule of
//! [`NavGridConfig::require_cover`]) has at least `floor_min_area_m2` of navigable floor and it
//! lies at least `min_storey_height_m` above the storey below. Tables, beds, stair steps and
//! landings fail one of the two; terrain and the top of a flat roof fail the roof rule.

use crate::mesh::SceneMesh;
use crate::navgrid::{NavGrid, NavGridConfig};

/// Height bin of the surface histogram, metres.
const BIN_M: f32 = 0.05;

/// One storey.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Floor {
    /// Floor height, metres (world z).
    pub z: f32,
    /// Navigable area of its grid, m².
    pub navigable_m2: f32,
}

/// Settings of [`find_floors`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FloorRule {
    /// Least upward-facing area at one height, and least navigable area, of a storey, m².
    pub min_area_m2: f32,
    /// Least height between two storeys, metres.
    pub min_storey_height_m: f32,
}

/// Upward-facing triangle area per height bin: `(lowest bin's z, areas)`.
fn surface_histogram(mesh: &SceneMesh) -> (f32, Vec<f32>) {
    let mut items = Vec::new();
    for t in &mesh.triangles {
        let v = t.idx.map(|i| mesh.vertices.get(i as usize).copied());
        let [Some(a), Some(b), Some(c)] = v else { continue };
        if [a, b, c].iter().flatten().any(|x| !x.is_finite()) {
            continue;
        }
        let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let w = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let n = [
            u[1] * w[2] - u[2] * w[1],
            u[2] * w[0] - u[0] * w[2],
            u[0] * w[1] - u[1] * w[0],
        ];
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        if len > 0.0 && n[2] / len > 0.9 {
            items.push(((a[2] + b[2] + c[2]) / 3.0, 0.5 * len));
        }
    }
    let lo = items.iter().map(|i| i.0).fold(f32::INFINITY, f32::min);
    if !lo.is_finite() {
        return (0.0, Vec::new());
    }
    let lo = (lo / BIN_M).floor() * BIN_M;
    let mut bins: Vec<f32> = Vec::new();
    for (z, a) in items {
        // At most 2 km of height (the loader refuses larger scenes).
        let k = (((z - lo) / BIN_M) as usize).min(40_000);
        if bins.len() <= k {
            bins.resize(k + 1, 0.0);
        }
        bins[k] += a;
    }
    (lo, bins)
}

/// The storeys of `mesh`, lowest first; `nav` gives the agent geometry (its `floor_z` is ignored).
pub fn find_floors(mesh: &SceneMesh, nav: NavGridConfig, rule: FloorRule) -> Vec<Floor> {
    let (lo, bins) = surface_histogram(mesh);
    let near = |k: usize| {
        let before = if k > 0 { bins[k - 1] } else { 0.0 };
        before + bins[k] + bins.get(k + 1).copied().unwrap_or(0.0)
    };
    let mut out: Vec<Floor> = Vec::new();
    let mut k = 0;
    while k < bins.len() {
        // The candidate's height: the bin with the most area among it and its neighbours.
        if bins[k] <= 0.0 || near(k) < rule.min_area_m2 {
            k += 1;
            continue;
        }
        let best = (k..(k + 3).min(bins.len()))
            .max_by(|&a, &b| bins[a].total_cmp(&bins[b]).then(b.cmp(&a)))
            .unwrap_or(k);
        let z = lo + best as f32 * BIN_M;
        let too_close = out.last().is_some_and(|f| z - f.z < rule.min_storey_height_m);
        if !too_close {
            let grid = NavGrid::build(mesh, NavGridConfig { floor_z: z, ..nav });
            let cell_area = grid.cfg.cell_m * grid.cfg.cell_m;
            let navigable = grid.navigable.iter().filter(|&&n| n).count() as f32 * cell_area;
            if navigable >= rule.min_area_m2 {
                out.push(Floor {
                    z,
                    navigable_m2: navigable,
                });
            }
        }
        // Past this candidate's neighbourhood.
        k = best + 2;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Material;
    use th_types::ObjectClass;

    /// Two storeys 3 m apart with a flat roof, furniture tops, and a garden slab at ground level.
    fn two_storeys() -> SceneMesh {
        let mut m = SceneMesh::default();
        let mat = m.add_material(Material {
            albedo: [128; 3],
            noise: 0.0,
        });
        let w = ObjectClass::Wall;
        // Garden terrain around the house, at the ground floor's height.
        m.add_box(
            [-10.0, -10.0, -0.1],
            [20.0, 20.0, 0.0],
            0,
            ObjectClass::Floor,
            mat,
        );
        // Ground floor slab raised 0.05 m (the threshold), first floor slab, roof slab.
        m.add_box([0.0, 0.0, 0.0], [8.0, 6.0, 0.05], 0, ObjectClass::Floor, mat);
        m.add_box([0.0, 0.0, 3.0], [8.0, 6.0, 3.2], 0, ObjectClass::Floor, mat);
        m.add_box([0.0, 0.0, 6.0], [8.0, 6.0, 6.2], 0, ObjectClass::Ceiling, mat);
        // Outer walls of both storeys (leaving the slabs' edges enclosed).
        for (z0, z1) in [(0.05, 3.0), (3.2, 6.0)] {
            m.add_box([0.0, 0.0, z0], [0.1, 6.0, z1], 0, w, mat);
            m.add_box([7.9, 0.0, z0], [8.0, 6.0, z1], 0, w, mat);
            m.add_box([0.0, 0.0, z0], [8.0, 0.1, z1], 0, w, mat);
            m.add_box([0.0, 5.9, z0], [8.0, 6.0, z1], 0, w, mat);
        }
        // Two beds and a table on the ground floor: upward area at 0.5 m and 0.75 m.
        m.add_box([1.0, 1.0, 0.05], [3.0, 2.6, 0.5], 1, ObjectClass::Bed, mat);
        m.add_box([4.0, 1.0, 0.05], [6.0, 2.6, 0.5], 2, ObjectClass::Bed, mat);
        m.add_box([1.0, 4.0, 0.05], [3.0, 5.0, 0.75], 3, ObjectClass::Table, mat);
        m
    }

    #[test]
    fn storeys_are_found_and_furniture_terrain_and_roof_are_not() {
        let nav = NavGridConfig {
            require_cover: true,
            ..NavGridConfig::default()
        };
        let rule = FloorRule {
            min_area_m2: 4.0,
            min_storey_height_m: 2.0,
        };
        let floors = find_floors(&two_storeys(), nav, rule);
        let z: Vec<f32> = floors.iter().map(|f| f.z).collect();
        assert_eq!(floors.len(), 2, "{floors:?}");
        assert!((z[0] - 0.05).abs() < 0.051 && (z[1] - 3.2).abs() < 0.051, "{z:?}");
        assert!(floors.iter().all(|f| f.navigable_m2 > 10.0), "{floors:?}");
        // Without the roof rule the roof top and the garden become floors too.
        let open = find_floors(&two_storeys(), NavGridConfig::default(), rule);
        assert!(open.len() > 2, "{open:?}");
    }

    #[test]
    fn empty_or_broken_meshes_have_no_floor() {
        let rule = FloorRule {
            min_area_m2: 1.0,
            min_storey_height_m: 2.0,
        };
        assert!(find_floors(&SceneMesh::default(), NavGridConfig::default(), rule).is_empty());
        let m = SceneMesh {
            vertices: vec![[f32::NAN, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            triangles: vec![crate::mesh::Tri {
                idx: [0, 1, 7],
                instance: 0,
                class: 0,
                material: 0,
            }],
            materials: Vec::new(),
        };
        assert!(find_floors(&m, NavGridConfig::default(), rule).is_empty());
    }
}
