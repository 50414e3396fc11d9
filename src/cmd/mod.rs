//! One file per subcommand: argument parsing and printing only; the work is in the crates.

pub mod bench_fmm;
pub mod bench_map;
pub mod bench_render;
pub mod eval;
pub mod prior;
pub mod scene;
