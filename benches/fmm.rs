//! Criterion bench of the local policy: one FMM solve on a seeded 480x480 grid with obstacles
//! (first and second order), and one full `LocalPlanner::plan` step on a map view.
use criterion::{criterion_group, criterion_main, Criterion};
use th_planner::gridgen::{generate, nearest_free};
use th_planner::{FmmOrder, FmmSolver, LocalPlanner, PlannerConfig};
use th_types::map_view::{MAP_BIT_EXPLORED, MAP_BIT_OBSTACLE};
use th_types::{ActionMsg, GoalKind, LongTermGoal, MapGeometry, MapView, Pose, WINDOW_SIZE};

fn bench(c: &mut Criterion) {
    let grid = generate(480, 1);
    let Some(goal) = nearest_free(&grid, 240, 240) else {
        return;
    };
    for order in [FmmOrder::First, FmmOrder::Second] {
        let mut solver = FmmSolver::new(order);
        c.bench_function(&format!("fmm_solve_480_order{}", order.number()), |b| {
            b.iter(|| {
                solver
                    .solve(grid.rows, grid.cols, &grid.cells, [goal])
                    .map(|s| s.reachable)
            })
        });
    }

    // A full plan step: the generated grid as the obstacle map of a view centred on the agent.
    let mut view = MapView::new_boxed();
    view.episode = 1;
    view.size = WINDOW_SIZE as u32;
    view.origin_row = 240;
    view.origin_col = 240;
    view.geometry = MapGeometry::default();
    for (cell, &free) in view.cells.iter_mut().zip(&grid.cells) {
        *cell = MAP_BIT_EXPLORED | if free == 0 { MAP_BIT_OBSTACLE } else { 0 };
    }
    let (x, y) = view.geometry.cell_centre(240 + goal.0, 240 + goal.1);
    view.agent = Pose::new(x, y, 0.0);
    let mut ltg = LongTermGoal::new_boxed();
    ltg.set_point(GoalKind::Frontier, 250, 250);
    let Ok(mut planner) = LocalPlanner::new(PlannerConfig::default()) else {
        return;
    };
    let mut out = ActionMsg::default();
    c.bench_function("plan_step_480", |b| {
        b.iter(|| {
            planner.reset();
            planner.plan(&view, &ltg, &mut out).map(|_| out.action)
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
