//! One file per subcommand: argument parsing and printing only; the work is in the crates.

pub mod ablate;
pub mod bench_fmm;
pub mod bench_ipc;
pub mod bench_map;
pub mod bench_record;
pub mod bench_render;
pub mod bench_scaling;
pub mod bench_step;
pub mod eval;
pub mod merge;
pub mod prior;
pub mod record_args;
pub mod replay;
pub mod run;
pub mod scene;
pub mod soak;
pub mod stage;
