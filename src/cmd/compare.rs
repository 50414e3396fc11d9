//! `trihelper compare A B [C ...]`: paired differences of finished runs (eval or ablate method
//! folders) against the first, on the episodes they share: ΔSR, ΔSPL, Δ failure shares with 95 %
//! intervals (bootstrap over houses) and McNemar's exact p, as `ablate` prints against l3mvn.
//! For runs that differ in config rather than method (a verifier, fusion, a threshold).

use crate::eval::ablation::{paired_table, resolved_note};
use crate::eval::harness::EPISODES_FILE;
use crate::eval::line::{read_lines, EpisodeLine};
use crate::eval::stats::paired;
use anyhow::Context;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Run folders (each holding episodes.jsonl); the first is the reference. Name one
    /// `LABEL=FOLDER` to label it in the table (default: the folder name).
    #[arg(required = true, num_args = 2..)]
    runs: Vec<String>,
    /// Bootstrap resamples.
    #[arg(long, default_value_t = 2000)]
    resamples: usize,
    /// Bootstrap seed ([eval] bootstrap_seed's default).
    #[arg(long, default_value_t = 0x7e5a)]
    seed: u64,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let runs = load_runs(&a.runs)?;
    let (ref_label, ref_lines) = &runs[0];
    let pairs: Vec<_> = runs[1..]
        .iter()
        .map(|(l, lines)| paired((l, lines), (ref_label, ref_lines), a.resamples.max(100), a.seed))
        .collect();
    println!("{}", paired_table(&pairs));
    println!("{}", resolved_note(&pairs));
    println!("{}", serde_json::to_string(&pairs)?);
    Ok(())
}

/// Reads each `[LABEL=]FOLDER`'s finished episodes.
pub fn load_runs(specs: &[String]) -> anyhow::Result<Vec<(String, Vec<EpisodeLine>)>> {
    let mut runs = Vec::new();
    for r in specs {
        let (label, dir) = match r.split_once('=') {
            Some((l, d)) => (l.to_string(), PathBuf::from(d)),
            None => {
                let d = PathBuf::from(r);
                let l = d
                    .file_name()
                    .map_or(r.clone(), |n| n.to_string_lossy().into_owned());
                (l, d)
            }
        };
        let path = dir.join(EPISODES_FILE);
        anyhow::ensure!(
            path.is_file(),
            "{} has no {EPISODES_FILE}: give finished eval or ablate method folders",
            dir.display()
        );
        let (lines, _) = read_lines(&path).with_context(|| format!("read {}", path.display()))?;
        anyhow::ensure!(!lines.is_empty(), "{} holds no finished episode", path.display());
        runs.push((label, lines));
    }
    Ok(runs)
}
