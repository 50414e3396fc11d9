//! The ablation's outputs: `OUT/summary.json` (every method's summary and its paired comparison
//! with the no-helper method), the paired-difference table, the plain-words note on what the run
//! resolves, and Table I with one column group per preset (the paper's Table I layout).

use super::stats::{Diff, Paired};
use super::summary::{metres, pct, Summary};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One preset's ablation.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PresetAblation {
    pub methods: Vec<Summary>,
    /// Every method against the no-helper method on the same episodes.
    pub paired: Vec<Paired>,
}

/// `ablate --presets a,b,c`: one [`PresetAblation`] per preset.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct AblationSummary {
    pub presets: BTreeMap<String, PresetAblation>,
}

/// `+7.0 [+2.1, +11.9]` in percentage points (a fraction difference).
fn pp(d: &Diff) -> String {
    format!(
        "{:>+5.1} [{:>+5.1}, {:>+5.1}]",
        d.delta * 100.0,
        d.ci95.0 * 100.0,
        d.ci95.1 * 100.0
    )
}

/// The p-value in a short form.
fn p_value(p: f64) -> String {
    if p < 0.001 {
        "< 0.001".into()
    } else {
        format!("{p:.3}")
    }
}

/// The metrics of the paired table: key, label, whether it is a fraction (pp) or metres.
const PAIRED_COLUMNS: [(&str, &str); 6] = [
    ("sr", "SR"),
    ("spl", "SPL"),
    ("collision", "Collision"),
    ("exploration", "Exploration"),
    ("detection", "Detection"),
    ("dtg", "DTG m"),
];

/// The paired-difference table: every method minus the reference on the same episodes.
pub fn paired_table(pairs: &[Paired]) -> String {
    let Some(first) = pairs.first() else {
        return String::new();
    };
    let unit = match first.unit {
        super::stats::Unit::House => "houses",
        super::stats::Unit::Episode => "episodes (one house only)",
    };
    let mut s = format!(
        "Paired differences to {} on the same episodes ({} episodes, {} {}): \
         percentage points (DTG: metres), 95 % interval from a paired bootstrap over {unit}; \
         McNemar exact p for SR, (+/-) = episodes only the method / only {0} solved; \
         * = the interval excludes 0\n\
         | Method       | ΔSR pp [95% CI]      | McNemar p (+/-) | ΔSPL pp [95% CI]     | ΔCollision pp        | ΔExploration pp      | ΔDetection pp        | ΔDTG m [95% CI]      |\n\
         |--------------|----------------------|-----------------|----------------------|----------------------|----------------------|----------------------|----------------------|\n",
        first.reference,
        first.episodes,
        first.houses,
        if first.houses == 1 { "house" } else { "houses" }
    );
    for p in pairs {
        let mut row = format!("| {:<12} |", p.method);
        for (k, (key, _)) in PAIRED_COLUMNS.iter().enumerate() {
            let d = p.diff(key);
            let star = if d.resolved { "*" } else { " " };
            let cell = if *key == "dtg" {
                format!("{:>+5.2} [{:>+5.2}, {:>+5.2}]", d.delta, d.ci95.0, d.ci95.1)
            } else {
                pp(&d)
            };
            row.push_str(&format!(" {cell}{star}|"));
            if k == 0 {
                let m = &p.mcnemar_sr;
                row.push_str(&format!(
                    " {:>7} ({}/{}) |",
                    p_value(m.p),
                    m.only_method,
                    m.only_reference
                ));
            }
        }
        s.push_str(&row);
        s.push('\n');
    }
    s
}

/// Which differences this run resolves, in words.
pub fn resolved_note(pairs: &[Paired]) -> String {
    let Some(first) = pairs.first() else {
        return String::new();
    };
    let mut yes = Vec::new();
    let mut no = Vec::new();
    for p in pairs {
        for (key, label) in PAIRED_COLUMNS {
            let d = p.diff(key);
            let unit = if key == "dtg" { " m" } else { " pp" };
            let scale = if key == "dtg" { 1.0 } else { 100.0 };
            let text = format!("{} {label} {:+.1}{unit}", p.method, d.delta * scale);
            if d.resolved {
                yes.push(text);
            } else if key == "sr" {
                no.push(format!(
                    "{} SR {:+.1} pp (interval {:+.1} … {:+.1})",
                    p.method,
                    d.delta * 100.0,
                    d.ci95.0 * 100.0,
                    d.ci95.1 * 100.0
                ));
            }
        }
    }
    let mut s = format!(
        "At this size ({} episodes in {} {}):\n  resolved (95 % interval excludes 0): {}\n",
        first.episodes,
        first.houses,
        if first.houses == 1 { "house" } else { "houses" },
        if yes.is_empty() {
            "none".into()
        } else {
            yes.join("; ")
        }
    );
    s.push_str(&format!(
        "  SR differences not resolved: {}\n",
        if no.is_empty() {
            "none".into()
        } else {
            no.join("; ")
        }
    ));
    s
}

/// Table I with one column group (SR, SPL, DTG) per preset, as the paper's Table I.
pub fn presets_table1(all: &AblationSummary, presets: &[String]) -> String {
    let mut s =
        String::from("Table I across presets (SR % and SPL % with 95 % intervals, DTG m)\n| Method       |");
    let mut rule = String::from("|--------------|");
    for p in presets {
        s.push_str(&format!(" {p} SR | {p} SPL | {p} DTG |"));
        rule.push_str("---|---|---|");
    }
    s.push('\n');
    s.push_str(&rule);
    s.push('\n');
    let methods: Vec<String> = presets
        .iter()
        .filter_map(|p| all.presets.get(p))
        .flat_map(|pa| pa.methods.iter().map(|m| m.method.clone()))
        .fold(Vec::new(), |mut v, m| {
            if !v.contains(&m) {
                v.push(m);
            }
            v
        });
    for m in methods {
        s.push_str(&format!("| {m:<12} |"));
        for p in presets {
            let row = all
                .presets
                .get(p)
                .and_then(|pa| pa.methods.iter().find(|r| r.method == m));
            match row {
                Some(r) => {
                    let ci = r.ci95.as_ref();
                    s.push_str(&format!(
                        " {} | {} | {} |",
                        pct(r.sr, ci.map(|c| c.sr)),
                        pct(r.spl, ci.map(|c| c.spl)),
                        metres(r.dtg, None).trim_end()
                    ));
                }
                None => s.push_str(" – | – | – |"),
            }
        }
        s.push('\n');
    }
    s
}
