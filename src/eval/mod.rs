//! The evaluation harness behind `trihelper eval`, `ablate` and `merge` (issue 7): failure
//! classes, the crash-safe results file, summaries in the paper's table layout, the per-category
//! chart and trajectory pictures. See `docs/eval.md`.

pub mod ablation;
pub mod analysis;
pub mod breakdown_chart;
pub mod chart;
pub mod failure;
pub mod font;
pub mod harness;
pub mod line;
pub mod pictures;
pub mod stats;
pub mod summary;
#[cfg(test)]
mod tests;
pub mod workers;

pub use harness::merge_dirs;
pub use summary::Summary;
