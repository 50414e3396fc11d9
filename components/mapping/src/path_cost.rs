//! The path cost C(F_i) of paper Eq. 1, behind one trait: geodesic from a distance field where
//! the planner provides one, Euclidean otherwise.

use ndarray::ArrayView2;

/// Path cost from the agent's cell to a target cell, metres; `None` = unreachable.
pub trait PathCost {
    fn cost_m(&self, from: (i32, i32), to: (i32, i32)) -> Option<f32>;
}

/// Straight-line distance between cell centres, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EuclideanCost {
    pub resolution_m: f32,
}

impl PathCost for EuclideanCost {
    fn cost_m(&self, from: (i32, i32), to: (i32, i32)) -> Option<f32> {
        let dr = (to.0 - from.0) as f32;
        let dc = (to.1 - from.1) as f32;
        Some((dr * dr + dc * dc).sqrt() * self.resolution_m)
    }
}

/// Geodesic cost read from a distance field computed from the agent (e.g. the planner's Fast
/// Marching solve). `field[(r, c)]` is the distance of global cell
/// `(origin_row + r, origin_col + c)` in units of `metres_per_unit` (0.05 for a field in cells,
/// 1.0 for metres). Non-finite or negative values and cells outside the field are unreachable.
/// `from` is ignored: the field already starts at the agent.
#[derive(Debug, Clone, Copy)]
pub struct DistanceFieldCost<'a> {
    pub field: ArrayView2<'a, f32>,
    pub origin_row: i32,
    pub origin_col: i32,
    pub metres_per_unit: f32,
}

impl PathCost for DistanceFieldCost<'_> {
    fn cost_m(&self, _from: (i32, i32), to: (i32, i32)) -> Option<f32> {
        let (r, c) = (to.0 - self.origin_row, to.1 - self.origin_col);
        if r < 0 || c < 0 {
            return None;
        }
        let v = *self.field.get((r as usize, c as usize))?;
        (v.is_finite() && v >= 0.0).then_some(v * self.metres_per_unit)
    }
}

/// Either cost model, chosen at run time: geodesic when a field is available, else Euclidean.
#[derive(Debug, Clone, Copy)]
pub enum PathCostModel<'a> {
    Euclidean(EuclideanCost),
    Geodesic(DistanceFieldCost<'a>),
}

impl<'a> PathCostModel<'a> {
    /// Geodesic over `field` if given, Euclidean at `resolution_m` otherwise.
    pub fn new(field: Option<DistanceFieldCost<'a>>, resolution_m: f32) -> PathCostModel<'a> {
        match field {
            Some(f) => PathCostModel::Geodesic(f),
            None => PathCostModel::Euclidean(EuclideanCost { resolution_m }),
        }
    }
}

impl PathCost for PathCostModel<'_> {
    fn cost_m(&self, from: (i32, i32), to: (i32, i32)) -> Option<f32> {
        match self {
            PathCostModel::Euclidean(e) => e.cost_m(from, to),
            PathCostModel::Geodesic(g) => g.cost_m(from, to),
        }
    }
}
