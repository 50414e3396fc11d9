//! Failure analysis, the breakdown the paper does by hand (§V-F): what a detection failure
//! stopped at, how much room a collision failure had where it got stuck, and how much of the
//! house an exploration failure saw. Ground truth from the world at the episode's end.

use super::failure::FailureClass;
use super::line::EpisodeLine;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use th_types::stats::quantile;
use th_types::{Category, EndAnalysis, ObjectClass};
use trihelper_runtime::config::EvalConfig;

/// What an episode that ended with STOP stopped at.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopTarget {
    /// An object of the goal category (too far from its viewpoints to count).
    GoalObject,
    /// An object the detector confuses with the goal (its confusion table names the pair).
    LookAlike,
    /// Another object.
    OtherObject,
    /// No object within `stop_object_radius_m`.
    Nothing,
}

impl StopTarget {
    pub fn name(self) -> &'static str {
        match self {
            StopTarget::GoalObject => "goal_object",
            StopTarget::LookAlike => "look_alike",
            StopTarget::OtherObject => "other_object",
            StopTarget::Nothing => "nothing",
        }
    }
}

/// The (object class, goal category) pairs the detector confuses: a class is a look-alike of a
/// goal when the sensor model's confusion table gives it a non-zero probability.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LookAlikes(BTreeSet<(ObjectClass, Category)>);

impl LookAlikes {
    pub fn from_confusions(table: &BTreeMap<ObjectClass, BTreeMap<Category, f64>>) -> LookAlikes {
        LookAlikes(
            table
                .iter()
                .flat_map(|(c, row)| row.iter().filter(|(_, &p)| p > 0.0).map(move |(g, _)| (*c, *g)))
                .collect(),
        )
    }

    pub fn contains(&self, class: ObjectClass, goal: Category) -> bool {
        self.0.contains(&(class, goal))
    }
}

/// One episode's analysis, as stored in `episodes.jsonl` (`null` fields: the world could not
/// tell, e.g. the box test world).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct LineAnalysis {
    /// The class of the object nearest the final position (any distance).
    pub nearest_object: Option<String>,
    pub nearest_object_m: Option<f32>,
    /// For an episode that called STOP: what it stopped at.
    pub stop_target: Option<StopTarget>,
    /// Distance from the final position to the nearest obstacle, metres.
    pub clearance_m: Option<f32>,
    /// Floor area the camera saw, m², and its share of the house's floor area.
    pub seen_area_m2: Option<f32>,
    pub seen_fraction: Option<f32>,
}

impl LineAnalysis {
    pub fn new(
        a: &EndAnalysis,
        goal: Option<Category>,
        stop_called: bool,
        looks: &LookAlikes,
        cfg: &EvalConfig,
    ) -> LineAnalysis {
        let class = a.nearest_class.map(ObjectClass::from_id);
        let stop_target = match (stop_called, class, a.nearest_m) {
            (false, _, _) => None,
            (true, Some(c), Some(d)) if d <= cfg.stop_object_radius_m => Some(match goal {
                Some(g) if c.category() == Some(g) => StopTarget::GoalObject,
                Some(g) if looks.contains(c, g) => StopTarget::LookAlike,
                _ => StopTarget::OtherObject,
            }),
            (true, _, Some(_)) => Some(StopTarget::Nothing),
            (true, _, None) => None,
        };
        let seen_fraction = match (a.seen_area_m2, a.floor_area_m2) {
            (Some(s), Some(f)) if f > 0.0 => Some((s / f).min(1.0)),
            _ => None,
        };
        LineAnalysis {
            nearest_object: class.map(|c| c.name().to_string()),
            nearest_object_m: a.nearest_m,
            stop_target,
            clearance_m: a.clearance_m,
            seen_area_m2: a.seen_area_m2,
            seen_fraction,
        }
    }
}

/// Detection failures by what they stopped at.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DetectionBreakdown {
    pub episodes: usize,
    /// Counts per [`StopTarget`] name (`unknown` when the world could not tell).
    pub stopped_at: BTreeMap<String, usize>,
    /// Counts per class of the nearest object (within the radius).
    pub by_class: BTreeMap<String, usize>,
}

/// Collision failures by the clearance where they got stuck.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CollisionBreakdown {
    pub episodes: usize,
    pub clearance_m_median: Option<f64>,
    pub clearance_m_mean: Option<f64>,
    /// Stuck within 0.3 m of an obstacle (the agent's radius is 0.18 m): a tight spot.
    pub tight: usize,
}

/// Exploration failures by how much of the house they saw.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ExplorationBreakdown {
    pub episodes: usize,
    pub seen_area_m2_mean: Option<f64>,
    pub seen_fraction_mean: Option<f64>,
    pub seen_fraction_median: Option<f64>,
}

/// `summary.json`'s `failure_analysis`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FailureAnalysis {
    pub detection: DetectionBreakdown,
    pub collision: CollisionBreakdown,
    pub exploration: ExplorationBreakdown,
    /// Mean share of the house seen over all episodes (successes included), for reference.
    pub seen_fraction_mean_all: Option<f64>,
}

fn mean(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// The median by [`quantile`]'s nearest rank (for an even count, the lower middle value).
fn median(v: &mut [f64]) -> Option<f64> {
    v.sort_by(f64::total_cmp);
    quantile(v, 0.5)
}

/// The clearance under which a stuck position counts as tight, metres.
pub const TIGHT_CLEARANCE_M: f32 = 0.3;

impl FailureAnalysis {
    pub fn from_lines(lines: &[EpisodeLine]) -> FailureAnalysis {
        let mut fa = FailureAnalysis::default();
        let of = |c: FailureClass| lines.iter().filter(move |l| l.failure == c);
        for l in of(FailureClass::Detection) {
            fa.detection.episodes += 1;
            let key = l.analysis.stop_target.map_or("unknown", StopTarget::name);
            *fa.detection.stopped_at.entry(key.to_string()).or_default() += 1;
            if l.analysis.stop_target.is_some_and(|t| t != StopTarget::Nothing) {
                if let Some(c) = &l.analysis.nearest_object {
                    *fa.detection.by_class.entry(c.clone()).or_default() += 1;
                }
            }
        }
        let mut clear: Vec<f64> = Vec::new();
        for l in of(FailureClass::Collision) {
            fa.collision.episodes += 1;
            if let Some(c) = l.analysis.clearance_m {
                clear.push(c as f64);
                fa.collision.tight += (c < TIGHT_CLEARANCE_M) as usize;
            }
        }
        fa.collision.clearance_m_mean = mean(&clear);
        fa.collision.clearance_m_median = median(&mut clear);
        let (mut area, mut frac) = (Vec::new(), Vec::new());
        for l in of(FailureClass::Exploration) {
            fa.exploration.episodes += 1;
            if let Some(a) = l.analysis.seen_area_m2 {
                area.push(a as f64);
            }
            if let Some(f) = l.analysis.seen_fraction {
                frac.push(f as f64);
            }
        }
        fa.exploration.seen_area_m2_mean = mean(&area);
        fa.exploration.seen_fraction_mean = mean(&frac);
        fa.exploration.seen_fraction_median = median(&mut frac);
        let all: Vec<f64> = lines
            .iter()
            .filter_map(|l| l.analysis.seen_fraction.map(f64::from))
            .collect();
        fa.seen_fraction_mean_all = mean(&all);
        fa
    }

    /// Detection failures that stopped at `t`.
    pub fn stopped_at(&self, t: StopTarget) -> usize {
        self.detection.stopped_at.get(t.name()).copied().unwrap_or(0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn analysis(class: ObjectClass, d: f32) -> EndAnalysis {
        EndAnalysis {
            nearest_class: Some(class as u8),
            nearest_m: Some(d),
            clearance_m: Some(0.2),
            seen_area_m2: Some(30.0),
            floor_area_m2: Some(120.0),
        }
    }

    #[test]
    fn stop_targets_follow_the_confusion_table() {
        let cfg = EvalConfig::default();
        let looks = LookAlikes::from_confusions(&th_perception::default_confusions());
        let goal = Some(Category::Toilet);
        let t = |c, d| LineAnalysis::new(&analysis(c, d), goal, true, &looks, &cfg).stop_target;
        assert_eq!(t(ObjectClass::Toilet, 0.3), Some(StopTarget::GoalObject));
        assert!(
            looks.contains(ObjectClass::Sink, Category::Toilet),
            "a sink is a toilet look-alike"
        );
        assert!(!looks.contains(ObjectClass::Sink, Category::Bed));
        assert_eq!(t(ObjectClass::Sink, 0.3), Some(StopTarget::LookAlike));
        assert_eq!(t(ObjectClass::Chair, 0.3), Some(StopTarget::OtherObject));
        assert_eq!(t(ObjectClass::Sink, 3.0), Some(StopTarget::Nothing));
        // No STOP, no stop target; unknown world, unknown target.
        let a = LineAnalysis::new(&analysis(ObjectClass::Chair, 0.3), goal, false, &looks, &cfg);
        assert_eq!(a.stop_target, None);
        assert_eq!(a.seen_fraction, Some(0.25));
        let u = LineAnalysis::new(&EndAnalysis::default(), goal, true, &looks, &cfg);
        assert_eq!(u, LineAnalysis::default());
    }

    #[test]
    fn median_and_mean() {
        assert_eq!(median(&mut []), None);
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&mut [4.0, 1.0, 2.0, 3.0]), Some(2.0));
        assert_eq!(mean(&[1.0, 2.0]), Some(1.5));
    }
}
