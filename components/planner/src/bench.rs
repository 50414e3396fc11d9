//! `trihelper bench fmm`: FMM solve time on a grid from a PGM file or a seeded generated one.
//! The CLI (the one front end, clap, in the trihelper binary) builds [`BenchOptions`] and calls
//! [`run`]; the last stdout line is [`BenchReport::to_json`]. Behind the crate's `bench` feature.

use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use serde::Serialize;
use th_types::clock::{ms_since, thread_cpu_ms};
use th_types::stats::quantile;

use crate::config::FmmOrder;
use crate::error::PlannerError;
use crate::fmm::FmmSolver;
use crate::gridgen::{generate, nearest_free};
use crate::pgm::{read_pgm, Grid};

/// Benchmark inputs.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchOptions {
    /// Binary P5 PGM, nonzero = traversible; `None` = a generated grid.
    pub grid: Option<PathBuf>,
    /// Source cell (row, col); `None` = the traversible cell nearest the centre.
    pub goal: Option<(usize, usize)>,
    /// Raw little-endian f32 distances (cells, row-major, +inf = unreachable) are written here.
    pub dump: Option<PathBuf>,
    /// Timed solves (after one warm-up).
    pub repeat: usize,
    pub order: FmmOrder,
    /// Side and seed of the generated grid.
    pub size: usize,
    pub seed: u64,
}

impl Default for BenchOptions {
    fn default() -> Self {
        BenchOptions {
            grid: None,
            goal: None,
            dump: None,
            repeat: 50,
            order: FmmOrder::First,
            size: 480,
            seed: 1,
        }
    }
}

/// Parses "ROW,COL" (the value of `--goal`).
pub fn parse_cell(s: &str) -> Result<(usize, usize), PlannerError> {
    let bad = || {
        PlannerError::BenchArgs(format!(
            "--goal wants ROW,COL (two non-negative integers), got {s:?}"
        ))
    };
    let (r, c) = s.split_once(',').ok_or_else(bad)?;
    Ok((
        r.trim().parse().map_err(|_| bad())?,
        c.trim().parse().map_err(|_| bad())?,
    ))
}

/// Benchmark result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BenchReport {
    pub median_ms: f64,
    pub p99_ms: f64,
    pub mean_ms: f64,
    pub min_ms: f64,
    /// Median thread CPU time per solve (less sensitive to a loaded machine than wall time).
    pub cpu_median_ms: f64,
    pub rows: usize,
    pub cols: usize,
    pub reachable: usize,
    /// Narrow-band insertions of the last solve.
    pub pushes: usize,
    pub goal_row: usize,
    pub goal_col: usize,
    pub order: u8,
    pub repeat: usize,
    pub grid: String,
}

impl BenchReport {
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"))
    }
}

/// Runs the benchmark; progress lines go to `progress`.
pub fn run(opts: &BenchOptions, progress: &mut dyn Write) -> Result<BenchReport, PlannerError> {
    if opts.repeat == 0 || opts.repeat > 100_000 {
        return Err(PlannerError::BenchArgs(format!(
            "--repeat must be in 1..=100000, got {}",
            opts.repeat
        )));
    }
    let (grid, name): (Grid, String) = match &opts.grid {
        Some(p) => (read_pgm(p)?, p.display().to_string()),
        None => {
            if !(32..=4096).contains(&opts.size) {
                return Err(PlannerError::BenchArgs(format!(
                    "--size must be in 32..=4096, got {}",
                    opts.size
                )));
            }
            (
                generate(opts.size, opts.seed),
                format!("generated:{}x{}:seed{}", opts.size, opts.size, opts.seed),
            )
        }
    };
    let goal = match opts.goal {
        Some((r, c)) => {
            if r >= grid.rows || c >= grid.cols {
                return Err(PlannerError::BenchArgs(format!(
                    "--goal {r},{c} is outside the {}x{} grid",
                    grid.rows, grid.cols
                )));
            }
            (r, c)
        }
        None => nearest_free(&grid, grid.rows / 2, grid.cols / 2)
            .ok_or_else(|| PlannerError::BenchArgs("the grid has no traversible cell".to_string()))?,
    };
    let _ = writeln!(
        progress,
        "bench fmm: {name} {}x{}, goal {},{}, order {}, {} repeats",
        grid.rows,
        grid.cols,
        goal.0,
        goal.1,
        opts.order.number(),
        opts.repeat
    );
    let mut solver = FmmSolver::new(opts.order);
    let mut stats = solver.solve(grid.rows, grid.cols, &grid.cells, [goal])?; // warm-up
    let mut times = Vec::with_capacity(opts.repeat);
    let mut cpu = Vec::with_capacity(opts.repeat);
    for _ in 0..opts.repeat {
        let c0 = thread_cpu_ms();
        let t0 = Instant::now();
        stats = solver.solve(grid.rows, grid.cols, &grid.cells, [goal])?;
        times.push(ms_since(t0));
        cpu.push(thread_cpu_ms() - c0);
    }
    cpu.sort_by(f64::total_cmp);
    let mean = times.iter().sum::<f64>() / times.len() as f64;
    times.sort_by(f64::total_cmp);
    let q = |v: &[f64], p: f64| quantile(v, p).unwrap_or(f64::NAN);
    let report = BenchReport {
        median_ms: q(&times, 0.5),
        p99_ms: q(&times, 0.99),
        mean_ms: mean,
        min_ms: times[0],
        cpu_median_ms: q(&cpu, 0.5),
        rows: grid.rows,
        cols: grid.cols,
        reachable: stats.reachable,
        pushes: stats.pushes,
        goal_row: goal.0,
        goal_col: goal.1,
        order: opts.order.number(),
        repeat: opts.repeat,
        grid: name,
    };
    if let Some(path) = &opts.dump {
        let mut bytes = Vec::with_capacity(solver.distances().len() * 4);
        for d in solver.distances() {
            bytes.extend_from_slice(&d.to_le_bytes());
        }
        std::fs::write(path, bytes).map_err(|e| PlannerError::Output {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
        let _ = writeln!(progress, "bench fmm: distances written to {}", path.display());
    }
    let _ = writeln!(
        progress,
        "bench fmm: median {:.3} ms, p99 {:.3} ms, cpu median {:.3} ms",
        report.median_ms, report.p99_ms, report.cpu_median_ms
    );
    Ok(report)
}
