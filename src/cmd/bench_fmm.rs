//! `trihelper bench fmm`: Fast Marching solve speed on a grid (work in `th_planner::bench`).

use std::path::PathBuf;

use th_planner::bench::{parse_cell, BenchOptions};
use th_planner::FmmOrder;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Binary P5 PGM grid, nonzero = traversible (default: a seeded generated grid with obstacles).
    #[arg(long)]
    grid: Option<PathBuf>,
    /// Source cell ROW,COL (default: the traversible cell nearest the centre).
    #[arg(long)]
    goal: Option<String>,
    /// Write raw little-endian f32 distances (cells, row-major, unreachable = +inf) here.
    #[arg(long)]
    dump: Option<PathBuf>,
    /// Timed solves after one warm-up.
    #[arg(long, default_value_t = 50)]
    repeat: usize,
    /// Eikonal scheme order: 1 or 2.
    #[arg(long, default_value_t = 1)]
    order: u8,
    /// Side of the generated grid (without --grid).
    #[arg(long, default_value_t = 480)]
    size: usize,
    /// Seed of the generated grid (without --grid).
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let opts = BenchOptions {
        grid: args.grid,
        goal: args.goal.as_deref().map(parse_cell).transpose()?,
        dump: args.dump,
        repeat: args.repeat,
        order: FmmOrder::from_number(args.order)?,
        size: args.size,
        seed: args.seed,
    };
    let report = th_planner::bench::run(&opts, &mut std::io::stderr())?;
    println!("{}", report.to_json());
    Ok(())
}
