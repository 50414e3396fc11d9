//! `summary.json`: SR / SPL / DTG / SoftSPL, failure shares, per-category SR and the per-stage
//! deadline report, computed from episode lines (so a merge of shards gives the same summary).

use super::analysis::FailureAnalysis;
use super::failure::FailureClass;
use super::line::EpisodeLine;
use super::stats::{bootstrap, rows, Ci95, Interval};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use trihelper_runtime::config::EvalConfig;
use trihelper_runtime::latency::LatencyHistogram;

/// Per-category results.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CategorySummary {
    pub episodes: usize,
    pub sr: f64,
    pub spl: f64,
}

/// Failure shares, fractions of all episodes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FailureShares {
    pub collision: f64,
    pub exploration: f64,
    pub detection: f64,
    /// Runtime failures (a stage failed), not a navigation failure class.
    pub error: f64,
}

/// Latency and misses of one stage over the whole run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageDeadlines {
    pub p50_ms: f64,
    pub p99_ms: f64,
    pub p999_ms: f64,
    pub max_ms: f64,
    pub misses: u64,
    pub samples: u64,
}

/// A file a run was built from (`run.json`, `summary.json`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SceneRef {
    /// `scene`, `mapping` or `dataset`.
    pub role: String,
    pub path: String,
    /// SHA-256 of the file, hex.
    pub sha256: String,
}

/// The whole `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub method: String,
    /// The scene files of a run on real buildings, with their hashes (from `run.json`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub scenes: Vec<SceneRef>,
    pub episodes: usize,
    /// Distinct houses (scene seeds) the episodes come from: the bootstrap's unit.
    #[serde(default)]
    pub houses: usize,
    /// Success rate, fraction (paper Table I "SR").
    pub sr: f64,
    pub spl: f64,
    /// Mean distance to goal at the end, metres (unreachable ends excluded).
    pub dtg: f64,
    pub soft_spl: f64,
    pub failures: FailureShares,
    /// 95 % intervals of SR, SPL, SoftSPL, DTG and the failure shares (bootstrap over houses;
    /// absent for an empty run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ci95: Option<Ci95>,
    /// What the failures ended at (ground truth; docs/eval.md "Failure analysis").
    #[serde(default)]
    pub failure_analysis: FailureAnalysis,
    pub per_category: BTreeMap<String, CategorySummary>,
    /// Mean helper activations per episode.
    pub helpers: BTreeMap<String, f64>,
    pub deadlines: BTreeMap<String, StageDeadlines>,
    /// Helper counter totals over the episodes (not written; input to `endpoints`).
    #[serde(skip)]
    pub helper_totals: BTreeMap<String, u64>,
    /// Per remote endpoint (`llm`, `vlm`) when the run used one: totals of the episodes'
    /// counters and the query latency from the call log.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub endpoints: BTreeMap<String, EndpointSummary>,
}

/// What a run asked a remote endpoint, in total (`docs/endpoints.md`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct EndpointSummary {
    /// Counter totals over the episodes: requests, cache_hits, retries, timeouts, http_errors,
    /// bad_answers, failures, tokens.
    pub counters: BTreeMap<String, u64>,
    /// Queries in the call log, and those answered by the endpoint (not the cache).
    pub logged_queries: u64,
    pub endpoint_queries: u64,
    /// Latency of the queries answered by the endpoint (all attempts included), ms.
    pub latency_p50_ms: f64,
    pub latency_p99_ms: f64,
}

impl Summary {
    /// Adds the endpoint totals: counters from the episode helpers (`llm_*`, `vlm_*`), latency
    /// from the call log.
    pub fn add_endpoint_calls(&mut self, calls: &[th_policy::CallRecord]) {
        for prefix in ["llm", "vlm"] {
            let with = format!("{prefix}_");
            let counters: BTreeMap<String, u64> = self
                .helper_totals
                .iter()
                .filter_map(|(k, v)| k.strip_prefix(&with).map(|s| (s.to_string(), *v)))
                .filter(|(k, _)| k != "queries")
                .collect();
            let mine: Vec<&th_policy::CallRecord> = calls.iter().filter(|c| c.endpoint == prefix).collect();
            if counters.is_empty() && mine.is_empty() {
                continue;
            }
            let mut lat: Vec<f64> = mine
                .iter()
                .filter(|c| c.outcome != "cache_hit")
                .map(|c| c.latency_ms)
                .collect();
            lat.sort_by(f64::total_cmp);
            let q = |p: f64| th_types::stats::quantile(&lat, p).unwrap_or(0.0);
            self.endpoints.insert(
                prefix.to_string(),
                EndpointSummary {
                    counters,
                    logged_queries: mine.len() as u64,
                    endpoint_queries: lat.len() as u64,
                    latency_p50_ms: q(0.5),
                    latency_p99_ms: q(0.99),
                },
            );
        }
    }
}

fn mean(it: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = it.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    if n == 0 {
        0.0
    } else {
        s / n as f64
    }
}

impl Summary {
    /// Summarises the episode lines (order does not matter: they are taken in index order).
    pub fn from_lines(method: &str, lines: &[EpisodeLine], cfg: &EvalConfig) -> Summary {
        let mut sorted: Vec<EpisodeLine> = lines.to_vec();
        sorted.sort_by_key(|l| l.index);
        let lines = &sorted[..];
        let n = lines.len();
        let boot = bootstrap(&rows(lines), cfg.bootstrap_resamples, cfg.bootstrap_seed);
        let houses = lines
            .iter()
            .map(|l| l.scene_seed)
            .collect::<std::collections::BTreeSet<_>>()
            .len();
        let share = |c: FailureClass| {
            if n == 0 {
                0.0
            } else {
                lines.iter().filter(|l| l.failure == c).count() as f64 / n as f64
            }
        };
        let mut cats: BTreeMap<String, Vec<&EpisodeLine>> = BTreeMap::new();
        for l in lines {
            cats.entry(l.category.clone()).or_default().push(l);
        }
        let per_category = cats
            .into_iter()
            .map(|(k, v)| {
                let s = CategorySummary {
                    episodes: v.len(),
                    sr: mean(v.iter().map(|l| l.success as u8 as f64)),
                    spl: mean(v.iter().map(|l| l.spl as f64)),
                };
                (k, s)
            })
            .collect();
        let mut helper_sums: BTreeMap<String, f64> = BTreeMap::new();
        let mut hist: BTreeMap<String, LatencyHistogram> = BTreeMap::new();
        for l in lines {
            for (k, v) in &l.helpers {
                *helper_sums.entry(k.clone()).or_default() += *v as f64;
            }
            for (k, h) in &l.latency {
                hist.entry(k.clone()).or_default().merge(h);
            }
        }
        let helper_totals = helper_sums.iter().map(|(k, v)| (k.clone(), *v as u64)).collect();
        let helpers = helper_sums
            .into_iter()
            .map(|(k, s)| (k, if n == 0 { 0.0 } else { s / n as f64 }))
            .collect();
        let deadlines = hist
            .into_iter()
            .map(|(k, h)| {
                let d = StageDeadlines {
                    p50_ms: h.quantile_us(0.5) / 1000.0,
                    p99_ms: h.quantile_us(0.99) / 1000.0,
                    p999_ms: h.quantile_us(0.999) / 1000.0,
                    max_ms: h.max_us / 1000.0,
                    misses: h.misses,
                    samples: h.total,
                };
                (k, d)
            })
            .collect();
        Summary {
            scenes: Vec::new(),
            method: method.to_string(),
            episodes: n,
            houses,
            ci95: (n > 0).then(|| Ci95::from_bootstrap(&boot, cfg.bootstrap_resamples)),
            failure_analysis: FailureAnalysis::from_lines(lines),
            sr: mean(lines.iter().map(|l| l.success as u8 as f64)),
            spl: mean(lines.iter().map(|l| l.spl as f64)),
            dtg: mean(lines.iter().filter_map(|l| l.dtg).map(f64::from)),
            soft_spl: mean(lines.iter().map(|l| l.soft_spl as f64)),
            failures: FailureShares {
                collision: share(FailureClass::Collision),
                exploration: share(FailureClass::Exploration),
                detection: share(FailureClass::Detection),
                error: share(FailureClass::Error),
            },
            per_category,
            helpers,
            deadlines,
            endpoints: BTreeMap::new(),
            helper_totals,
        }
    }

    /// Paper Table I row: SR, SPL (percent) and DTG (m), each with its 95 % interval.
    pub fn table1_row(&self) -> String {
        let ci = self.ci95.as_ref();
        format!(
            "| {:<12} | {} | {} | {} | {:>7} / {:<7} |",
            self.method,
            pct(self.sr, ci.map(|c| c.sr)),
            pct(self.spl, ci.map(|c| c.spl)),
            metres(self.dtg, ci.map(|c| c.dtg)),
            self.houses,
            self.episodes
        )
    }

    /// Paper Table II row: failure shares and SR (percent), each with its 95 % interval.
    pub fn table2_row(&self) -> String {
        let ci = self.ci95.as_ref();
        format!(
            "| {:<12} | {} | {} | {} | {} |",
            self.method,
            pct(self.failures.collision, ci.map(|c| c.collision)),
            pct(self.failures.exploration, ci.map(|c| c.exploration)),
            pct(self.failures.detection, ci.map(|c| c.detection)),
            pct(self.sr, ci.map(|c| c.sr)),
        )
    }
}

/// `85.0 [78.2, 90.9]`: a fraction and its interval in percent, 18 characters wide.
pub fn pct(x: f64, ci: Option<Interval>) -> String {
    match ci {
        Some(Interval(lo, hi)) => format!("{:>5.1} [{:>5.1}, {:>5.1}]", x * 100.0, lo * 100.0, hi * 100.0),
        None => format!("{:>5.1} {:>13}", x * 100.0, ""),
    }
}

/// `0.60 [0.41, 0.82]`: metres and the interval.
pub fn metres(x: f64, ci: Option<Interval>) -> String {
    match ci {
        Some(Interval(lo, hi)) => format!("{x:>5.2} [{lo:>5.2}, {hi:>5.2}]"),
        None => format!("{x:>5.2} {:>13}", ""),
    }
}

pub const TABLE1_HEADER: &str = "| Method       | SR % [95% CI]       | SPL % [95% CI]      | DTG m [95% CI]      | houses / episodes |\n\
                                 |--------------|---------------------|---------------------|---------------------|-------------------|";
pub const TABLE2_HEADER: &str = "| Method       | Collision % [CI]    | Exploration % [CI]  | Detection % [CI]    | SR % [95% CI]       |\n\
                                 |--------------|---------------------|---------------------|---------------------|---------------------|";

/// The line under the tables that says where the intervals come from.
pub fn interval_note(rows: &[&Summary]) -> String {
    let Some(c) = rows.iter().find_map(|r| r.ci95.as_ref()) else {
        return String::new();
    };
    let unit = match c.unit {
        super::stats::Unit::House => "houses (the episodes of one house are resampled together)",
        super::stats::Unit::Episode => "episodes (all episodes come from one house)",
    };
    format!(
        "95 % intervals: percentile bootstrap over {unit}, {} resamples (docs/eval.md)\n",
        c.resamples
    )
}

/// Both tables for one or more summaries, as printed by `eval`, `merge` and `ablate`.
pub fn render_tables(rows: &[&Summary]) -> String {
    render_tables_paired(rows, &[])
}

/// [`render_tables`] with Table II's paired columns (`ablate`): each method's SR difference to
/// the reference with its 95 % interval and McNemar's p (the reference's own row shows `ref.`).
pub fn render_tables_paired(rows: &[&Summary], pairs: &[super::stats::Paired]) -> String {
    let mut s = format!("Table I (success and efficiency)\n{TABLE1_HEADER}\n");
    for r in rows {
        s.push_str(&r.table1_row());
        s.push('\n');
    }
    let reference = pairs.first().map(|p| p.reference.as_str());
    s.push_str("\nTable II (failure shares, % of all episodes)\n");
    match reference {
        None => s.push_str(&format!("{TABLE2_HEADER}\n")),
        Some(r) => {
            let (head, rule) = TABLE2_HEADER.split_once('\n').unwrap_or((TABLE2_HEADER, ""));
            s.push_str(&format!(
                "{head} ΔSR to {r} pp [95% CI] | McNemar p |\n{rule}---------------------------|-----------|\n"
            ));
        }
    }
    for r in rows {
        s.push_str(&r.table2_row());
        if reference.is_some() {
            match pairs.iter().find(|p| p.method == r.method) {
                Some(p) => {
                    let d = p.diff("sr");
                    s.push_str(&format!(
                        " {:>+5.1} [{:>+5.1}, {:>+5.1}]{}     | {:>9} |",
                        d.delta * 100.0,
                        d.ci95.0 * 100.0,
                        d.ci95.1 * 100.0,
                        if d.resolved { "*" } else { " " },
                        if p.mcnemar_sr.p < 0.001 {
                            "< 0.001".to_string()
                        } else {
                            format!("{:.3}", p.mcnemar_sr.p)
                        }
                    ));
                }
                None => s.push_str(&format!(" {:<26} | {:>9} |", "ref.", "")),
            }
        }
        s.push('\n');
    }
    s.push_str(&interval_note(rows));
    s
}
