//! How sure the evaluation's numbers are: 95 % percentile-bootstrap intervals that resample
//! houses (the episodes of one house share its layout and are correlated, so the house is the
//! unit), paired differences between two methods on the same episodes, and McNemar's exact test
//! for SR. `docs/eval.md` describes the method.

use super::failure::FailureClass;
use super::line::EpisodeLine;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use th_types::stats::quantile;

/// A closed interval `[lo, hi]`, written as a two-element array.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Interval(pub f64, pub f64);

impl Interval {
    /// Whether the interval lies entirely on one side of zero.
    pub fn excludes_zero(&self) -> bool {
        self.0 > 0.0 || self.1 < 0.0
    }
}

/// The metrics every interval covers, in this order.
pub const METRICS: [&str; 8] = [
    "sr",
    "spl",
    "soft_spl",
    "dtg",
    "collision",
    "exploration",
    "detection",
    "error",
];
const M: usize = METRICS.len();

/// One episode's values (`None` where the metric is undefined, e.g. DTG of an unreachable end).
pub fn values(l: &EpisodeLine) -> [Option<f64>; M] {
    let is = |c: FailureClass| Some((l.failure == c) as u8 as f64);
    [
        Some(l.success as u8 as f64),
        Some(l.spl as f64),
        Some(l.soft_spl as f64),
        l.dtg.filter(|d| d.is_finite()).map(f64::from),
        is(FailureClass::Collision),
        is(FailureClass::Exploration),
        is(FailureClass::Detection),
        is(FailureClass::Error),
    ]
}

/// What a bootstrap resamples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Unit {
    /// Whole houses (scene seeds), the default.
    House,
    /// Single episodes: used only when all episodes come from one house, where resampling
    /// houses would give a zero-width interval.
    Episode,
}

/// Sums and counts of one resampling unit.
#[derive(Debug, Clone, Copy, Default)]
struct Cluster {
    sum: [f64; M],
    n: [f64; M],
}

/// Groups per-episode value rows by house (`scene_seed`); one house gives episode clusters.
fn clusters(rows: &[(u64, [Option<f64>; M])]) -> (Vec<Cluster>, Unit) {
    let mut by: BTreeMap<u64, Cluster> = BTreeMap::new();
    for (house, v) in rows {
        let c = by.entry(*house).or_default();
        add(c, v);
    }
    if by.len() >= 2 {
        return (by.into_values().collect(), Unit::House);
    }
    let per = rows
        .iter()
        .map(|(_, v)| {
            let mut c = Cluster::default();
            add(&mut c, v);
            c
        })
        .collect();
    (per, Unit::Episode)
}

fn add(c: &mut Cluster, v: &[Option<f64>; M]) {
    for (k, x) in v.iter().enumerate() {
        if let Some(x) = x {
            c.sum[k] += x;
            c.n[k] += 1.0;
        }
    }
}

/// Point estimates (ratio of sums) and 95 % percentile intervals of every metric.
#[derive(Debug, Clone)]
pub struct Bootstrap {
    pub unit: Unit,
    pub estimate: [f64; M],
    pub ci: [Interval; M],
}

/// Percentile bootstrap over houses of the rows `(house, values)`.
pub fn bootstrap(rows: &[(u64, [Option<f64>; M])], resamples: usize, seed: u64) -> Bootstrap {
    let (cl, unit) = clusters(rows);
    let mut total = Cluster::default();
    for c in &cl {
        for k in 0..M {
            total.sum[k] += c.sum[k];
            total.n[k] += c.n[k];
        }
    }
    let ratio = |c: &Cluster, k: usize| if c.n[k] > 0.0 { c.sum[k] / c.n[k] } else { 0.0 };
    let estimate = std::array::from_fn(|k| ratio(&total, k));
    let mut draws: Vec<Vec<f64>> = (0..M).map(|_| Vec::with_capacity(resamples)).collect();
    if !cl.is_empty() {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for _ in 0..resamples {
            let mut s = Cluster::default();
            for _ in 0..cl.len() {
                let c = &cl[rng.gen_range(0..cl.len())];
                for k in 0..M {
                    s.sum[k] += c.sum[k];
                    s.n[k] += c.n[k];
                }
            }
            for (k, d) in draws.iter_mut().enumerate() {
                if s.n[k] > 0.0 {
                    d.push(s.sum[k] / s.n[k]);
                }
            }
        }
    }
    let ci = std::array::from_fn(|k| {
        let d = &mut draws[k];
        d.sort_by(f64::total_cmp);
        match (quantile(d, 0.025), quantile(d, 0.975)) {
            (Some(lo), Some(hi)) => Interval(lo, hi),
            _ => Interval(estimate[k], estimate[k]),
        }
    });
    Bootstrap { unit, estimate, ci }
}

/// The rows of one method's lines.
pub fn rows(lines: &[EpisodeLine]) -> Vec<(u64, [Option<f64>; M])> {
    let mut sorted: Vec<&EpisodeLine> = lines.iter().collect();
    sorted.sort_by_key(|l| l.index);
    sorted.iter().map(|l| (l.scene_seed, values(l))).collect()
}

/// `summary.json`'s `ci95`: the 95 % interval of each metric.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Ci95 {
    /// What was resampled (`house`, or `episode` when all episodes share one house).
    pub unit: Unit,
    pub resamples: usize,
    pub sr: Interval,
    pub spl: Interval,
    pub soft_spl: Interval,
    pub dtg: Interval,
    /// Failure shares (fractions of all episodes), as in `failures`.
    pub collision: Interval,
    pub exploration: Interval,
    pub detection: Interval,
    pub error: Interval,
}

impl Ci95 {
    pub fn from_bootstrap(b: &Bootstrap, resamples: usize) -> Ci95 {
        let c = b.ci;
        Ci95 {
            unit: b.unit,
            resamples,
            sr: c[0],
            spl: c[1],
            soft_spl: c[2],
            dtg: c[3],
            collision: c[4],
            exploration: c[5],
            detection: c[6],
            error: c[7],
        }
    }
}

/// One metric's paired difference (method minus reference), in the metric's own unit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Diff {
    pub delta: f64,
    pub ci95: Interval,
    /// The interval excludes zero: this run resolves the difference.
    pub resolved: bool,
}

/// McNemar's exact test on the discordant SR pairs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct McNemar {
    /// Episodes the method solved and the reference did not.
    pub only_method: u64,
    /// Episodes the reference solved and the method did not.
    pub only_reference: u64,
    /// Two-sided exact p-value.
    pub p: f64,
}

/// A method against a reference on the episodes both ran.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Paired {
    pub method: String,
    pub reference: String,
    pub episodes: usize,
    pub houses: usize,
    pub unit: Unit,
    /// Differences per metric (keys of [`METRICS`]).
    pub diffs: BTreeMap<String, Diff>,
    pub mcnemar_sr: McNemar,
}

impl Paired {
    pub fn diff(&self, metric: &str) -> Diff {
        self.diffs.get(metric).copied().unwrap_or(Diff {
            delta: 0.0,
            ci95: Interval(0.0, 0.0),
            resolved: false,
        })
    }
}

/// Paired comparison of `method` against `reference`, matched by episode index: a bootstrap of
/// the per-episode differences that resamples houses, and McNemar's exact test for SR.
pub fn paired(
    method: (&str, &[EpisodeLine]),
    reference: (&str, &[EpisodeLine]),
    resamples: usize,
    seed: u64,
) -> Paired {
    let refs: BTreeMap<usize, &EpisodeLine> = reference.1.iter().map(|l| (l.index, l)).collect();
    let mut mine: Vec<&EpisodeLine> = method.1.iter().filter(|l| refs.contains_key(&l.index)).collect();
    mine.sort_by_key(|l| l.index);
    let (mut b, mut c) = (0u64, 0u64);
    let rows: Vec<(u64, [Option<f64>; M])> = mine
        .iter()
        .map(|a| {
            let r = refs[&a.index];
            match (a.success, r.success) {
                (true, false) => b += 1,
                (false, true) => c += 1,
                _ => {}
            }
            let (va, vr) = (values(a), values(r));
            (
                a.scene_seed,
                std::array::from_fn(|k| match (va[k], vr[k]) {
                    (Some(x), Some(y)) => Some(x - y),
                    _ => None,
                }),
            )
        })
        .collect();
    let houses = rows
        .iter()
        .map(|r| r.0)
        .collect::<std::collections::BTreeSet<_>>()
        .len();
    let boot = bootstrap(&rows, resamples, seed);
    let diffs = METRICS
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let ci = boot.ci[k];
            (
                name.to_string(),
                Diff {
                    delta: boot.estimate[k],
                    ci95: ci,
                    resolved: ci.excludes_zero(),
                },
            )
        })
        .collect();
    Paired {
        method: method.0.to_string(),
        reference: reference.0.to_string(),
        episodes: rows.len(),
        houses,
        unit: boot.unit,
        diffs,
        mcnemar_sr: McNemar {
            only_method: b,
            only_reference: c,
            p: mcnemar_exact(b, c),
        },
    }
}

/// Two-sided exact McNemar p-value: `2 P(X <= min(b, c))` for `X ~ Binomial(b + c, 1/2)`,
/// capped at 1 (computed in log space, exact for any count).
pub fn mcnemar_exact(b: u64, c: u64) -> f64 {
    let n = b + c;
    if n == 0 {
        return 1.0;
    }
    let k = b.min(c);
    let ln_half_n = -(n as f64) * std::f64::consts::LN_2;
    let mut ln_choose = 0.0f64;
    let mut terms = Vec::with_capacity(k as usize + 1);
    for i in 0..=k {
        if i > 0 {
            ln_choose += ((n - i + 1) as f64).ln() - (i as f64).ln();
        }
        terms.push(ln_choose + ln_half_n);
    }
    let top = terms.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let sum: f64 = terms.iter().map(|t| (t - top).exp()).sum();
    (2.0 * (top + sum.ln()).exp()).min(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(house: u64, success: bool) -> (u64, [Option<f64>; M]) {
        let mut v = [Some(0.0); M];
        v[0] = Some(success as u8 as f64);
        v[3] = None;
        (house, v)
    }

    #[test]
    fn mcnemar_matches_the_binomial_tail() {
        assert_eq!(mcnemar_exact(0, 0), 1.0);
        // b = 0, c = 5: 2 * 0.5^5.
        assert!((mcnemar_exact(0, 5) - 0.0625).abs() < 1e-12);
        // b = 2, c = 8: 2 * (1 + 10 + 45) / 1024.
        assert!((mcnemar_exact(2, 8) - 112.0 / 1024.0).abs() < 1e-12);
        assert!((mcnemar_exact(8, 2) - 112.0 / 1024.0).abs() < 1e-12);
        assert_eq!(mcnemar_exact(5, 5), 1.0);
        // Large counts stay finite and small.
        let p = mcnemar_exact(400, 600);
        assert!(p > 0.0 && p < 1e-8, "{p}");
    }

    #[test]
    fn interval_covers_the_estimate_and_widens_with_house_spread() {
        // Ten houses of ten episodes: houses alternate 2/10 and 8/10 successes.
        let mut spread = Vec::new();
        let mut even = Vec::new();
        for h in 0..10u64 {
            for e in 0..10 {
                let s = if h % 2 == 0 { e < 2 } else { e < 8 };
                spread.push(row(h, s));
                even.push(row(h, e < 5));
            }
        }
        let a = bootstrap(&spread, 2000, 1);
        let b = bootstrap(&even, 2000, 1);
        assert_eq!(a.unit, Unit::House);
        assert!((a.estimate[0] - 0.5).abs() < 1e-12);
        assert!(a.ci[0].0 < 0.5 && a.ci[0].1 > 0.5);
        // Identical houses: no spread between houses, a zero-width interval.
        assert!((b.ci[0].1 - b.ci[0].0).abs() < 1e-12);
        assert!(a.ci[0].1 - a.ci[0].0 > 0.2, "{:?}", a.ci[0]);
        // Same seed, same interval.
        assert_eq!(bootstrap(&spread, 2000, 1).ci[0], a.ci[0]);
    }

    #[test]
    fn one_house_falls_back_to_episodes() {
        let rows: Vec<_> = (0..20).map(|e| row(3, e % 2 == 0)).collect();
        let b = bootstrap(&rows, 1000, 2);
        assert_eq!(b.unit, Unit::Episode);
        assert!(b.ci[0].0 < 0.5 && b.ci[0].1 > 0.5);
        // Undefined metric (DTG None everywhere): a point interval at 0.
        assert_eq!(b.ci[3], Interval(0.0, 0.0));
    }

    #[test]
    fn interval_ends_are_bootstrap_draws() {
        // Nearest rank: both ends are success rates some resample actually had (k / 20).
        let rows: Vec<_> = (0..20).map(|h| row(h, h % 3 == 0)).collect();
        let b = bootstrap(&rows, 999, 5);
        for end in [b.ci[0].0, b.ci[0].1] {
            let k = end * 20.0;
            assert!((k - k.round()).abs() < 1e-9, "{end}");
        }
    }
}
