//! Median time of one `GlobalPolicy::step` on a full 480x480 window with a target blob and four
//! frontiers (TriHelper method, table scorer, simulated VLM without latency):
//! `cargo run --release -p th-policy --example step_timing`.

use th_policy::config::Method;
use th_policy::{GlobalPolicy, PolicyConfig, SensorFrame, StepInput};
use th_types::map_view::{category_bit, MAP_BIT_EXPLORED};
use th_types::{Action, Category, Frontier, LongTermGoal, MapGeometry, MapView, PlannerStatus, WINDOW_SIZE};

fn main() {
    let mut cfg = PolicyConfig::for_method(Method::Trihelper);
    cfg.sim_vlm_latency_ms = 0;
    let mut p = match GlobalPolicy::new(cfg) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {e} (run from the repository root)");
            std::process::exit(2);
        }
    };
    p.reset(Category::Toilet, 0);
    let mut m = MapView::new_boxed();
    m.size = WINDOW_SIZE as u32;
    m.geometry = MapGeometry::default();
    m.agent_row = 240;
    m.agent_col = 240;
    for r in 60..420 {
        for c in 60..420 {
            m.cells[r * WINDOW_SIZE + c] = MAP_BIT_EXPLORED;
        }
    }
    for r in 100..110 {
        for c in 300..320 {
            m.cells[r * WINDOW_SIZE + c] |= category_bit(Category::Sink.id());
        }
    }
    for (i, mask) in [0u32, 1 << 8 | 1 << 9, 1 << 6, 1 << 10].into_iter().enumerate() {
        let f = Frontier {
            row: 60 + 90 * i as i32,
            col: 60,
            size_cells: 30,
            cost_m: 5.0,
            score: 10.0,
            objects_mask: mask,
        };
        let _ = m.push_frontier(f);
    }
    let mut g = LongTermGoal::new_boxed();
    let mut times = Vec::new();
    for s in 0..400u32 {
        let inp = StepInput {
            step: s,
            map: &m,
            last_action: Some(Action::TurnLeft),
            planner: PlannerStatus::default(),
            seg: None,
            frame: SensorFrame::default(),
        };
        let t = std::time::Instant::now();
        let _ = p.step(&inp, &mut g);
        times.push(th_types::clock::ms_since(t));
    }
    times.sort_by(f64::total_cmp);
    let q = |f: f64| th_types::stats::quantile(&times, f).unwrap_or(f64::NAN);
    println!(
        "{{\"median_ms\": {:.3}, \"p99_ms\": {:.3}, \"max_ms\": {:.3}}}",
        q(0.5),
        q(0.99),
        q(1.0)
    );
}
