//! Frontier extraction on hand-made maps: exact components, centres, costs and Eq. 1 scores.

mod common;

use common::map;
use ndarray::Array2;
use th_mapping::{
    rerank_frontiers, Channel, DistanceFieldCost, EuclideanCost, FrontierBoundary, MappingConfig,
    PathCostModel, SemanticMap,
};
use th_types::{Category, Pose};

const RES: f32 = 0.05;

fn cfg() -> MappingConfig {
    MappingConfig {
        map_rows: 100,
        map_cols: 100,
        frontier_lambda_cu: 10.0,
        frontier_min_cells: 5,
        frontier_close_radius_cells: 0,
        frontier_obstacle_dilation_cells: 1,
        frontier_boundary: FrontierBoundary::ExploredUnknown,
        frontier_max: 8,
        ..MappingConfig::default()
    }
}

/// Geodesic costs from a whole-map field in cells (window origin 0, 0).
fn field_cost(field: &Array2<f32>) -> DistanceFieldCost<'_> {
    DistanceFieldCost {
        field: field.view(),
        origin_row: 0,
        origin_col: 0,
        metres_per_unit: RES,
    }
}

/// Puts the agent at the centre of cell (r, c) of a 100x100 map (origin cell 50, 50).
fn place(m: &mut SemanticMap, r: usize, c: usize) {
    let (x, y) = m.geometry().cell_centre(r, c);
    m.set_agent(Pose::new(x, y, 0.0)).unwrap();
    assert_eq!(m.agent_cell(), (r as i32, c as i32));
}

/// A 20x20 explored room (rows/cols 40..=59) with obstacle walls on its top row and left
/// column and an obstacle cell in the bottom-right corner: dilated by 1 cell, the boundary
/// splits into the bottom row cols 42..=57 and the right column rows 42..=57 (16 cells each).
fn room() -> SemanticMap {
    let mut m = map(cfg());
    m.fill_rect(Channel::Explored, 40, 40, 59, 59).unwrap();
    m.fill_rect(Channel::Obstacle, 40, 40, 40, 59).unwrap();
    m.fill_rect(Channel::Obstacle, 40, 40, 59, 40).unwrap();
    m.set(Channel::Obstacle, 59, 59, true).unwrap();
    // A tiny explored blob elsewhere: its 4-cell ring is below the minimum size.
    m.fill_rect(Channel::Explored, 10, 10, 11, 11).unwrap();
    place(&mut m, 55, 45);
    m
}

#[test]
fn two_frontiers_with_exact_sizes_centres_costs_and_scores() {
    let m = room();
    let set = m.frontiers(&EuclideanCost { resolution_m: RES });
    assert_eq!(set.components, 3, "bottom row, right column, tiny blob");
    assert_eq!(set.frontiers.len(), 2);
    let (a, b) = (set.frontiers[0], set.frontiers[1]);
    // Bottom row: centroid (59, 49.5) -> first nearest cell (59, 49); agent (55, 45).
    assert_eq!((a.row, a.col, a.size_cells), (59, 49, 16));
    let ca = (16.0f32 + 16.0).sqrt() * RES;
    assert!((a.cost_m - ca).abs() < 1e-5);
    assert!((a.score - (16.0 - 10.0 * ca)).abs() < 1e-4, "S^CU = U - lambda C");
    // Right column: centroid (49.5, 59) -> (49, 59).
    assert_eq!((b.row, b.col, b.size_cells), (49, 59, 16));
    let cb = (36.0f32 + 196.0).sqrt() * RES;
    assert!((b.cost_m - cb).abs() < 1e-5);
    assert!((b.score - (16.0 - 10.0 * cb)).abs() < 1e-4);
    assert_eq!(set.cells.len(), 32);
}

#[test]
fn geodesic_field_changes_the_ranking_and_drops_unreachable() {
    let m = room();
    // Field in cells over the whole map: right column near (2 cells), bottom row far (30).
    let mut field = Array2::<f32>::from_elem((100, 100), f32::INFINITY);
    field[(59, 49)] = 30.0;
    field[(49, 59)] = 2.0;
    let cost = PathCostModel::new(Some(field_cost(&field)), RES);
    let set = m.frontiers(&cost);
    assert_eq!(set.frontiers.len(), 2);
    assert_eq!((set.frontiers[0].row, set.frontiers[0].col), (49, 59));
    assert!((set.frontiers[0].cost_m - 0.1).abs() < 1e-6);
    assert!((set.frontiers[0].score - (16.0 - 10.0 * 0.1)).abs() < 1e-4);
    assert!((set.frontiers[1].score - (16.0 - 10.0 * 1.5)).abs() < 1e-4);
    // The bottom row becomes unreachable: it is dropped.
    field[(59, 49)] = f32::INFINITY;
    let cost = field_cost(&field);
    let set = m.frontiers(&cost);
    assert_eq!(set.frontiers.len(), 1);
    assert_eq!((set.frontiers[0].row, set.frontiers[0].col), (49, 59));
}

/// Euclidean candidates re-costed by a geodesic field later (the policy stage's path) give the
/// same frontiers as extracting with the field directly, cut to `frontier_max`.
#[test]
fn reranking_candidates_equals_extracting_with_the_field() {
    let m = room();
    let mut field = Array2::<f32>::from_elem((100, 100), f32::INFINITY);
    field[(59, 49)] = 30.0;
    field[(49, 59)] = 2.0;
    let geo = field_cost(&field);
    let direct = m.frontiers(&geo);
    let candidates = m.frontier_candidates(&EuclideanCost { resolution_m: RES }, th_types::MAX_FRONTIERS);
    assert_eq!(candidates.frontiers.len(), 2);
    let re = rerank_frontiers(&candidates.frontiers, m.agent_cell(), &geo, &cfg());
    assert_eq!(re, direct.frontiers[..]);
    // frontier_max = 1 keeps only the geodesically best; an unreachable one is dropped.
    let one = MappingConfig {
        frontier_max: 1,
        ..cfg()
    };
    let re = rerank_frontiers(&candidates.frontiers, m.agent_cell(), &geo, &one);
    assert_eq!(re.len(), 1);
    assert_eq!((re[0].row, re[0].col), (49, 59));
    field[(49, 59)] = f32::INFINITY;
    let geo = field_cost(&field);
    let re = rerank_frontiers(&candidates.frontiers, m.agent_cell(), &geo, &cfg());
    assert_eq!(re.len(), 1);
    assert_eq!((re[0].row, re[0].col), (59, 49));
}

#[test]
fn distance_window_max_count_and_min_size() {
    let mut m = room();
    let e = EuclideanCost { resolution_m: RES };
    m.set_config(MappingConfig {
        frontier_use_distance_window: true,
        frontier_min_distance_m: 0.5,
        ..cfg()
    })
    .unwrap();
    let set = m.frontiers(&e);
    assert_eq!(
        set.frontiers.len(),
        1,
        "the 0.28 m frontier is inside the 0.5 m dead zone"
    );
    assert_eq!(set.frontiers[0].col, 59);
    m.set_config(MappingConfig {
        frontier_max: 1,
        ..cfg()
    })
    .unwrap();
    assert_eq!(m.frontiers(&e).frontiers.len(), 1);
    m.set_config(MappingConfig {
        frontier_min_cells: 17,
        ..cfg()
    })
    .unwrap();
    assert!(m.frontiers(&e).frontiers.is_empty());
    m.set_config(MappingConfig {
        frontier_min_cells: 4,
        ..cfg()
    })
    .unwrap();
    let set = m.frontiers(&e);
    assert_eq!(
        set.frontiers.len(),
        3,
        "the tiny blob's ring (4 cells) passes a threshold of 4"
    );
    assert!(set.frontiers.iter().any(|f| f.size_cells == 4));
}

#[test]
fn largest_contour_ignores_holes_and_other_blobs() {
    let mut c = cfg();
    c.frontier_obstacle_dilation_cells = 0;
    let mut m = map(c.clone());
    m.fill_rect(Channel::Explored, 40, 40, 59, 59).unwrap();
    // Unexplored 4x4 hole in the middle.
    for r in 48..52 {
        for cc in 48..52 {
            m.set(Channel::Explored, r, cc, false).unwrap();
        }
    }
    m.fill_rect(Channel::Explored, 10, 10, 19, 19).unwrap();
    place(&mut m, 50, 45);
    let e = EuclideanCost { resolution_m: RES };
    // Explored/unknown boundary: outer ring (76), hole ring (16), other blob's ring (36).
    let set = m.frontiers(&e);
    let mut sizes: Vec<u32> = set.frontiers.iter().map(|f| f.size_cells).collect();
    sizes.sort();
    assert_eq!(sizes, vec![16, 36, 76]);
    c.frontier_boundary = FrontierBoundary::LargestContour;
    m.set_config(c).unwrap();
    let set = m.frontiers(&e);
    assert_eq!(set.frontiers.len(), 1);
    assert_eq!(set.frontiers[0].size_cells, 76);
}

#[test]
fn objects_mask_lists_categories_near_each_frontier() {
    let mut m = room();
    let e = EuclideanCost { resolution_m: RES };
    // A chair 1 m below the bottom frontier (inside its 4 m window), a bed 3 m away (outside).
    m.set(Channel::Category(Category::Chair.id()), 79, 49, true)
        .unwrap();
    m.set(Channel::Category(Category::Bed.id()), 99, 49, true)
        .unwrap();
    let set = m.frontiers(&e);
    let bottom = set.frontiers.iter().find(|f| f.row == 59).unwrap();
    assert_eq!(bottom.objects_mask, 1 << Category::Chair.id());
    m.mark_false_target(Category::Chair.id(), &[(79, 49)]).unwrap();
    let set = m.frontiers(&e);
    assert_eq!(
        set.frontiers.iter().find(|f| f.row == 59).unwrap().objects_mask,
        0
    );
}

#[test]
fn empty_map_has_no_frontiers_and_view_export_matches_the_map() {
    let m = map(MappingConfig::default());
    assert!(m
        .frontiers(&EuclideanCost { resolution_m: RES })
        .frontiers
        .is_empty());
    let mut big = map(MappingConfig::default());
    big.fill_rect(Channel::Explored, 300, 300, 320, 330).unwrap();
    big.set(Channel::Obstacle, 310, 310, true).unwrap();
    let (x, y) = big.geometry().cell_centre(310, 315);
    big.set_agent(Pose::new(x, y, 0.3)).unwrap();
    let set = big.frontiers(&EuclideanCost { resolution_m: RES });
    let mut view = th_types::MapView::new_boxed();
    big.write_view(&mut view, &set.frontiers).unwrap();
    assert_eq!(view.size, 480);
    assert_eq!((view.origin_row, view.origin_col), (310 - 240, 315 - 240));
    assert_eq!((view.agent_row, view.agent_col), (310, 315));
    assert_eq!(view.at_global(310, 310), big.cell(310, 310));
    assert_ne!(view.at_global(310, 310) & th_types::map_view::MAP_BIT_OBSTACLE, 0);
    assert_eq!(view.frontiers(), &set.frontiers[..]);
    let mut n = 0;
    for r in 0..480 {
        for c in 0..480 {
            assert_eq!(view.at(r, c), big.cell(70 + r as i64, 75 + c as i64));
            n += usize::from(view.at(r, c) & th_types::map_view::MAP_BIT_EXPLORED != 0);
        }
    }
    assert_eq!(n, 21 * 31);
}
