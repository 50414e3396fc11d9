//! Hand-made map views and stub parts for the policy tests.
#![allow(dead_code)]

use th_policy::error::{ScorerError, VerifierError};
use th_policy::scorer::FrontierScorer;
use th_policy::{GlobalPolicy, PolicyConfig, PriorTableScorer, Verdict, Verifier, VerifyRequest};
use th_types::map_view::{category_bit, MAP_BIT_EXPLORED, MAP_BIT_OBSTACLE};
use th_types::{Category, Detection, Frontier, MapGeometry, MapView, Pose, Segmentation};

/// Global cell of the window's (0, 0) in these tests.
pub const OR: i32 = 300;
pub const OC: i32 = 400;

/// An empty `size` x `size` window at (OR, OC), agent at window cell (ar, ac), 5 cm cells.
pub fn map(size: u32, ar: i32, ac: i32) -> Box<MapView> {
    let mut m = MapView::new_boxed();
    m.size = size;
    m.origin_row = OR;
    m.origin_col = OC;
    m.geometry = MapGeometry::default();
    place_agent(&mut m, ar, ac);
    m
}

/// Puts the agent at window cell (ar, ac); the pose follows the cell.
pub fn place_agent(m: &mut MapView, ar: i32, ac: i32) {
    m.agent_row = OR + ar;
    m.agent_col = OC + ac;
    let (x, y) = m.geometry.cell_centre((OR + ar) as usize, (OC + ac) as usize);
    m.agent = Pose::new(x, y, 0.0);
}

pub fn or_bits(m: &mut MapView, r: usize, c: usize, bits: u32) {
    let s = m.size as usize;
    m.cells[r * s + c] |= bits;
}

/// Marks rows r0..r1, cols c0..c1 explored and free.
pub fn free_rect(m: &mut MapView, r0: usize, r1: usize, c0: usize, c1: usize) {
    for r in r0..r1 {
        for c in c0..c1 {
            or_bits(m, r, c, MAP_BIT_EXPLORED);
        }
    }
}

/// Marks rows r0..r1, cols c0..c1 explored obstacles.
pub fn wall_rect(m: &mut MapView, r0: usize, r1: usize, c0: usize, c1: usize) {
    for r in r0..r1 {
        for c in c0..c1 {
            or_bits(m, r, c, MAP_BIT_EXPLORED | MAP_BIT_OBSTACLE);
        }
    }
}

/// Paints category `cat` on rows r0..r1, cols c0..c1.
pub fn paint(m: &mut MapView, cat: Category, r0: usize, r1: usize, c0: usize, c1: usize) {
    for r in r0..r1 {
        for c in c0..c1 {
            or_bits(m, r, c, category_bit(cat.id()) | MAP_BIT_EXPLORED);
        }
    }
}

/// A frontier at window cell (r, c).
pub fn frontier(r: i32, c: i32, score: f32, cost_m: f32, objects: &[Category]) -> Frontier {
    Frontier {
        row: OR + r,
        col: OC + c,
        size_cells: 20,
        cost_m,
        score,
        objects_mask: objects.iter().fold(0, |m, c| m | 1 << c.id()),
    }
}

/// A 20x10 segmentation with one detection of `cat` covering (0..10, 0..10).
pub fn seg_with(cat: Category) -> Box<Segmentation> {
    let mut seg = Segmentation::new_boxed();
    seg.clear(20, 10);
    for v in 0..10 {
        for u in 0..10 {
            seg.category[v * 20 + u] = cat.id();
        }
    }
    seg.push(Detection {
        category: cat.id(),
        score: 0.9,
        bbox: [0, 0, 10, 10],
        pixels: 100,
        ..Default::default()
    })
    .expect("one detection fits");
    seg
}

/// A scorer that returns `p_objects` for any non-empty object set and counts its calls.
pub struct CountingScorer {
    pub p_objects: f32,
    pub calls: std::sync::Arc<std::sync::atomic::AtomicU64>,
}

impl FrontierScorer for CountingScorer {
    fn score(&mut self, _objects: &[Category], _target: Category) -> Result<f32, ScorerError> {
        self.calls.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        Ok(self.p_objects)
    }
    fn name(&self) -> &'static str {
        "counting"
    }
}

/// A verifier with a fixed answer.
pub struct FixedVerifier(pub Verdict);

impl Verifier for FixedVerifier {
    fn verify(&mut self, _req: &VerifyRequest<'_>) -> Result<Verdict, VerifierError> {
        Ok(self.0)
    }
    fn name(&self) -> &'static str {
        "fixed"
    }
}

pub fn table_path() -> String {
    concat!(env!("CARGO_MANIFEST_DIR"), "/../../config/prior_table.toml").to_string()
}

pub fn table() -> PriorTableScorer {
    PriorTableScorer::load(&table_path()).expect("config/prior_table.toml")
}

/// A policy for `cfg` with the shipped table scorer and a fixed verifier.
pub fn policy(cfg: PolicyConfig, verdict: Verdict) -> GlobalPolicy {
    GlobalPolicy::with_parts(cfg, Box::new(table()), None, Box::new(FixedVerifier(verdict)))
        .expect("valid config")
}
