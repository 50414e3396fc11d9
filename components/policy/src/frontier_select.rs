//! Frontier choice when no helper is active: F_LLM (paper Eq. 2) with the released code's
//! thresholds (released L3MVN `main_llm_zeroshot.py`), and the baselines' rules (nearest: FBE; best S^CU).

use crate::config::PolicyConfig;
use crate::scorer::{objects_from_mask, FrontierScorer, PriorTableScorer};
use crate::stats::HelperStats;
use th_types::{Category, Frontier};

/// P(F_i) for every frontier. Frontiers with no objects nearby get the released code's
/// cost-based score `base + span * S^CU_i / max S^CU` (S^CU clamped at 0), which lies in
/// [base, base + span]. A scorer error falls back to `fallback` (the table scorer), or to that
/// cost-based score when there is no fallback.
pub fn language_scores(
    frontiers: &[Frontier],
    target: Category,
    scorer: &mut dyn FrontierScorer,
    mut fallback: Option<&mut PriorTableScorer>,
    cfg: &PolicyConfig,
    stats: &mut HelperStats,
) -> Vec<f32> {
    let max_u = frontiers
        .iter()
        .map(|f| finite_pos(f.score))
        .fold(0.0f32, f32::max);
    let cost_score = |f: &Frontier| {
        let u = if max_u > 0.0 {
            finite_pos(f.score) / max_u
        } else {
            0.0
        };
        cfg.no_object_score_base + cfg.no_object_score_span * u
    };
    frontiers
        .iter()
        .map(|f| {
            let objects = objects_from_mask(f.objects_mask);
            if objects.is_empty() {
                return cost_score(f);
            }
            stats.llm_queries += 1;
            match scorer.score(&objects, target) {
                Ok(p) if p.is_finite() => p.clamp(0.0, 1.0),
                other => {
                    if let Err(e) = other {
                        tracing::warn!("scorer {} failed ({e}); using the table", scorer.name());
                    }
                    stats.scorer_fallbacks += 1;
                    match fallback.as_deref_mut().map(|t| t.score(&objects, target)) {
                        Some(Ok(p)) if p.is_finite() => p.clamp(0.0, 1.0),
                        _ => cost_score(f),
                    }
                }
            }
        })
        .collect()
}

fn finite_pos(v: f32) -> f32 {
    if v.is_finite() {
        v.max(0.0)
    } else {
        0.0
    }
}

/// The released code's selection (released L3MVN `main_llm_zeroshot.py`): argmax if max P > select threshold;
/// else the best-S^CU frontier whose P exceeds the floor; else the best-S^CU frontier.
pub fn select_language(frontiers: &[Frontier], scores: &[f32], cfg: &PolicyConfig) -> Option<usize> {
    let n = frontiers.len().min(scores.len());
    if n == 0 {
        return None;
    }
    let best = (0..n).max_by(|&a, &b| scores[a].total_cmp(&scores[b]).then(b.cmp(&a)))?;
    if scores[best] > cfg.llm_select_threshold {
        return Some(best);
    }
    let above: Vec<usize> = (0..n).filter(|&i| scores[i] > cfg.llm_floor_threshold).collect();
    if !above.is_empty() {
        return best_cost_utility(frontiers, &above);
    }
    best_cost_utility(frontiers, &(0..n).collect::<Vec<_>>())
}

/// Among `candidates`, the frontier with the largest S^CU (paper Eq. 1); ties: the first.
pub fn best_cost_utility(frontiers: &[Frontier], candidates: &[usize]) -> Option<usize> {
    candidates
        .iter()
        .copied()
        .filter(|&i| i < frontiers.len())
        .max_by(|&a, &b| {
            key(frontiers[a].score)
                .total_cmp(&key(frontiers[b].score))
                .then(b.cmp(&a))
        })
}

/// The nearest frontier by path cost (FBE, Yamauchi 1997); ties: the first.
pub fn nearest(frontiers: &[Frontier]) -> Option<usize> {
    (0..frontiers.len()).min_by(|&a, &b| {
        cost_key(frontiers[a].cost_m)
            .total_cmp(&cost_key(frontiers[b].cost_m))
            .then(a.cmp(&b))
    })
}

fn key(v: f32) -> f32 {
    if v.is_finite() {
        v
    } else {
        f32::NEG_INFINITY
    }
}

fn cost_key(v: f32) -> f32 {
    if v.is_finite() && v >= 0.0 {
        v
    } else {
        f32::INFINITY
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn f(score: f32, cost: f32, mask: u32) -> Frontier {
        Frontier {
            row: 0,
            col: 0,
            size_cells: 10,
            cost_m: cost,
            score,
            objects_mask: mask,
        }
    }

    #[test]
    fn thresholds_of_the_released_code() {
        let cfg = PolicyConfig::default();
        let fr = [f(5.0, 1.0, 0), f(9.0, 2.0, 0), f(1.0, 3.0, 0)];
        assert_eq!(
            select_language(&fr, &[0.2, 0.15, 0.5], &cfg),
            Some(2),
            "argmax above 0.3"
        );
        assert_eq!(
            select_language(&fr, &[0.2, 0.05, 0.25], &cfg),
            Some(0),
            "best S^CU above 0.1"
        );
        assert_eq!(
            select_language(&fr, &[0.05, 0.05, 0.05], &cfg),
            Some(1),
            "best S^CU overall"
        );
        assert_eq!(select_language(&[], &[], &cfg), None);
    }

    #[test]
    fn nearest_ignores_bad_costs() {
        let fr = [f(1.0, f32::NAN, 0), f(1.0, 4.0, 0), f(1.0, 2.5, 0)];
        assert_eq!(nearest(&fr), Some(2));
    }
}
