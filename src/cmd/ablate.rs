//! `trihelper ablate`: every method on the same episodes into OUT/<method>/ (OUT/<preset>/<method>/
//! with several presets), then Table I and II with 95 % intervals, the paired differences to the
//! no-helper method (l3mvn) with McNemar's test, `OUT/summary.json` and the failure breakdown
//! figure.

use crate::eval::ablation::{paired_table, presets_table1, resolved_note, AblationSummary, PresetAblation};
use crate::eval::breakdown_chart::write_breakdown_chart;
use crate::eval::harness::{BREAKDOWN_FILE, EPISODES_FILE, SUMMARY_FILE};
use crate::eval::line::{read_lines, write_atomic};
use crate::eval::stats::paired;
use crate::eval::Summary;
use anyhow::Context;
use std::collections::BTreeSet;
use std::path::Path;
use trihelper_runtime::config::parse_method;

/// Methods in the order of the paper's ablation table, then the baselines.
pub const METHODS: [&str; 7] = [
    "l3mvn",
    "collision",
    "exploration",
    "detection",
    "trihelper",
    "random",
    "fbe",
];

/// The method every other one is compared with (no helper).
pub const REFERENCE: &str = "l3mvn";

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    #[command(flatten)]
    pub eval: super::eval::Args,
    /// Presets to ablate, comma-separated, e.g. `gibson,hm3d-v1,hm3d-v2`: one column group per
    /// preset in Table I (the paper's layout), results in OUT/<preset>/<method>/. Default: --preset.
    #[arg(long, value_delimiter = ',')]
    pub presets: Vec<String>,
    /// Methods to run, comma-separated (default: all seven). The paired table needs l3mvn.
    #[arg(long, value_delimiter = ',')]
    pub methods: Vec<String>,
}

/// `ablate`'s default size: 200 episodes from 20 houses, the smallest measured size whose
/// paired SR interval against no-helper (±3.8 points for TriHelper) resolves a 6-point
/// difference (docs/eval.md, "The size of an ablation").
pub const DEFAULT_ABLATE_EPISODES: u64 = 200;

pub fn run(mut a: Args) -> anyhow::Result<()> {
    a.eval.episodes.get_or_insert(DEFAULT_ABLATE_EPISODES);
    let presets: Vec<String> = if a.presets.is_empty() {
        vec![a.eval.preset.clone()]
    } else {
        a.presets.clone()
    };
    let methods: Vec<String> = if a.methods.is_empty() {
        METHODS.iter().map(|m| m.to_string()).collect()
    } else {
        for m in &a.methods {
            anyhow::ensure!(
                parse_method(m).is_some(),
                "unknown method `{m}` in --methods; use some of {}",
                METHODS.join(", ")
            );
        }
        a.methods.clone()
    };
    let mut all = AblationSummary::default();
    for preset in &presets {
        let root = if presets.len() > 1 {
            a.eval.out.join(preset)
        } else {
            a.eval.out.clone()
        };
        let mut rows: Vec<Summary> = Vec::new();
        let mut lines = Vec::new();
        for m in &methods {
            let mut args = a.eval.clone();
            args.preset = preset.clone();
            args.method = m.to_string();
            args.out = root.join(m);
            // One recording per method: FILE-<method>.mcap.
            args.rec.record = a.eval.rec.record.as_ref().map(|p| {
                let stem = p.file_stem().unwrap_or_default().to_string_lossy().into_owned();
                p.with_file_name(format!("{stem}-{preset}-{m}.mcap"))
            });
            eprintln!("== {preset} / {m} -> {}", args.out.display());
            let (s, _) = super::eval::evaluate(&args)?;
            rows.push(s);
            lines.push(method_lines(&args)?);
        }
        let eval_cfg = super::eval::load_config(&a.eval)?.eval;
        let reference = methods.iter().position(|m| m == REFERENCE);
        let pairs = match reference {
            Some(r) => methods
                .iter()
                .enumerate()
                .filter(|(i, _)| *i != r)
                .map(|(i, m)| {
                    paired(
                        (m, &lines[i]),
                        (REFERENCE, &lines[r]),
                        eval_cfg.bootstrap_resamples,
                        eval_cfg.bootstrap_seed,
                    )
                })
                .collect(),
            None => Vec::new(),
        };
        println!("== {preset}");
        println!(
            "{}",
            crate::eval::summary::render_tables_paired(&rows.iter().collect::<Vec<_>>(), &pairs)
        );
        if reference.is_some() {
            println!("{}", paired_table(&pairs));
            println!("{}", resolved_note(&pairs));
        } else {
            println!("(no paired differences: --methods leaves out {REFERENCE})\n");
        }
        let fig = root.join(BREAKDOWN_FILE);
        write_breakdown_chart(&rows.iter().collect::<Vec<_>>(), &fig)
            .with_context(|| format!("write {}", fig.display()))?;
        let pa = PresetAblation {
            methods: rows,
            paired: pairs,
        };
        write_json(&root.join(SUMMARY_FILE), &pa)?;
        all.presets.insert(preset.clone(), pa);
    }
    if presets.len() > 1 {
        println!("{}", presets_table1(&all, &presets));
        write_json(&a.eval.out.join(SUMMARY_FILE), &all)?;
    }
    Ok(())
}

/// The finished lines of one method's run that belong to the requested episodes (and shard).
fn method_lines(args: &super::eval::Args) -> anyhow::Result<Vec<crate::eval::line::EpisodeLine>> {
    let wanted: BTreeSet<usize> = args
        .shard
        .unwrap_or_default()
        .indices(args.episodes() as usize)
        .into_iter()
        .collect();
    let (lines, _) = read_lines(&args.out.join(EPISODES_FILE))?;
    Ok(lines.into_iter().filter(|l| wanted.contains(&l.index)).collect())
}

fn write_json<T: serde::Serialize>(path: &Path, v: &T) -> anyhow::Result<()> {
    let text = serde_json::to_string_pretty(v)?;
    write_atomic(path, text.as_bytes()).with_context(|| format!("write {}", path.display()))
}
