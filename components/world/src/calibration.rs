//! Calibration statistics of a preset over several seeds: house area, rooms, objects, and the
//! episodes' geodesic distances and category mix — to compare with habitat-lab's ObjectNav definitions and the HM3D/Gibson episode statistics4.

use crate::config::WorldConfig;
use crate::env::{scene_seed, SceneBundle};
use crate::episodes::{closest_object_distance, sample_episodes};
use crate::error::WorldError;
use crate::procgen::{generate_scene, Preset};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use th_types::stats::quantile;
use th_types::Category;

/// Measured statistics.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationStats {
    pub scenes: usize,
    pub episodes: usize,
    /// Mean gross footprint area, m².
    pub mean_area_m2: f32,
    /// Mean navigable area of the largest island, m².
    pub mean_navigable_m2: f32,
    pub rooms_min: usize,
    pub rooms_max: usize,
    pub mean_rooms: f32,
    /// Mean instances per scene per goal category ([`Category::GOALS`] order).
    pub goal_instances: [f32; 6],
    pub geodesic_mean: f32,
    pub geodesic_median: f32,
    pub geodesic_min: f32,
    pub geodesic_max: f32,
    /// Mean geodesic / Euclidean to the nearest viewpoint (the ratio the episode filter uses here):
    /// how much longer the path is than the straight line to where the goal can be seen.
    pub ratio_mean: f32,
    /// Mean geodesic / habitat's stored `euclidean_distance` (start → centre of the geodesically
    /// closest goal object, 3-D; pirlnav/habitat-lab `object_nav_generator.py`). Smaller than
    /// `ratio_mean` because the object centre lies beyond its viewpoints.
    pub habitat_ratio_mean: f32,
    /// Median and 90 % quantile of `ratio`.
    pub ratio_median_p90: (f32, f32),
    /// Episode share per goal category.
    pub category_share: [f32; 6],
}

/// Builds `seeds` scenes of `preset` and `per_scene` episodes in each.
pub fn measure(
    preset: Preset,
    seeds: u64,
    per_scene: usize,
    cfg: &WorldConfig,
) -> Result<CalibrationStats, WorldError> {
    let params = preset.params();
    let mut areas = Vec::new();
    let mut nav = Vec::new();
    let mut rooms = Vec::new();
    let mut inst = [0.0f32; 6];
    let mut geo = Vec::new();
    let mut ratio = Vec::new();
    let mut habitat_ratio = Vec::new();
    let mut cats = [0usize; 6];
    for k in 0..seeds {
        let seed = scene_seed(cfg.seed, k);
        let scene = generate_scene(preset, seed)?;
        let w = scene.bounds_max[0] - scene.bounds_min[0] - 0.1;
        let h = scene.bounds_max[1] - scene.bounds_min[1] - 0.1;
        areas.push(w * h);
        rooms.push(scene.rooms.len());
        for i in &scene.instances {
            if let Some(c) = i.class.category().filter(|c| c.is_goal()) {
                inst[c.id() as usize] += 1.0;
            }
        }
        let b = SceneBundle::new(scene, cfg)?;
        nav.push(b.grid.island_area_m2(b.grid.largest_island));
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xe915_0de5);
        let eps = sample_episodes(
            0,
            &b.scene,
            &b.grid,
            &b.goals,
            &params,
            cfg,
            preset.name(),
            per_scene,
            &mut rng,
        );
        for e in eps {
            geo.push(e.d0);
            ratio.push(e.d0 / e.euclidean);
            let goal = b.goals.iter().find(|g| g.category == e.category);
            if let (Some(g), Some(cell)) = (goal, b.grid.index_of(e.start)) {
                let d = closest_object_distance(&b.scene, &b.grid, g, cell, e.start);
                if d.is_finite() && d > 0.0 {
                    habitat_ratio.push(e.d0 / d);
                }
            }
            cats[e.category.id() as usize] += 1;
        }
    }
    let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len().max(1) as f32;
    let mut sorted = geo.clone();
    sorted.sort_by(f32::total_cmp);
    let n = geo.len().max(1) as f32;
    let mut rs = ratio.clone();
    rs.sort_by(f32::total_cmp);
    let q = |f: f64| quantile(&rs, f).unwrap_or(0.0);
    Ok(CalibrationStats {
        scenes: seeds as usize,
        episodes: geo.len(),
        mean_area_m2: mean(&areas),
        mean_navigable_m2: mean(&nav),
        rooms_min: rooms.iter().copied().min().unwrap_or(0),
        rooms_max: rooms.iter().copied().max().unwrap_or(0),
        mean_rooms: rooms.iter().sum::<usize>() as f32 / rooms.len().max(1) as f32,
        goal_instances: inst.map(|v| v / seeds.max(1) as f32),
        geodesic_mean: mean(&geo),
        geodesic_median: quantile(&sorted, 0.5).unwrap_or(0.0),
        geodesic_min: sorted.first().copied().unwrap_or(0.0),
        geodesic_max: sorted.last().copied().unwrap_or(0.0),
        ratio_mean: mean(&ratio),
        habitat_ratio_mean: mean(&habitat_ratio),
        ratio_median_p90: (q(0.5), q(0.9)),
        category_share: cats.map(|c| c as f32 / n),
    })
}

/// A one-line summary per category.
pub fn describe(s: &CalibrationStats) -> String {
    let cats: Vec<String> = Category::GOALS
        .iter()
        .map(|c| {
            format!(
                "{} {:.2}/{:.1}",
                c.name(),
                s.category_share[c.id() as usize],
                s.goal_instances[c.id() as usize]
            )
        })
        .collect();
    format!(
        "scenes {} episodes {} area {:.0} m² (navigable {:.0}) rooms {}..{} (mean {:.1}) geodesic mean {:.2} median {:.2} \
         range {:.2}..{:.2} ratio {:.2} (median {:.2}, p90 {:.2}; habitat def. {:.2}) | share/instances: {}",
        s.scenes,
        s.episodes,
        s.mean_area_m2,
        s.mean_navigable_m2,
        s.rooms_min,
        s.rooms_max,
        s.mean_rooms,
        s.geodesic_mean,
        s.geodesic_median,
        s.geodesic_min,
        s.geodesic_max,
        s.ratio_mean,
        s.ratio_median_p90.0,
        s.ratio_median_p90.1,
        s.habitat_ratio_mean,
        cats.join(", ")
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Instant;

    #[test]
    fn presets_hit_their_calibration_targets() {
        let cfg = WorldConfig {
            viewpoint_stride_cells: 5,
            ..WorldConfig::default()
        };
        for preset in Preset::ALL {
            let t = Instant::now();
            let s = measure(preset, 4, 10, &cfg).expect("stats");
            eprintln!(
                "{} ({:.1} s): {}",
                preset.name(),
                t.elapsed().as_secs_f32(),
                describe(&s)
            );
            let p = preset.params();
            let target = p.geodesic_mean_median.0;
            assert!(s.episodes >= 30, "{preset:?}: only {} episodes", s.episodes);
            assert!(
                (s.geodesic_mean - target).abs() < 0.25 * target,
                "{preset:?}: geodesic mean {}",
                s.geodesic_mean
            );
            assert!(s.geodesic_min >= p.geodesic_range.0 && s.geodesic_max <= p.geodesic_range.1);
            assert!(s.mean_area_m2 >= p.area_m2.0 && s.mean_area_m2 <= p.area_m2.1);
            assert!(s.rooms_min >= p.rooms.0.min(4) && s.rooms_max <= p.rooms.1);
            assert!(s.ratio_mean >= 1.0);
        }
    }

    /// The full calibration report (20 scenes per preset, default viewpoint stride):
    /// `cargo test -p th-world --release --lib calibration_report -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn calibration_report() {
        let cfg = WorldConfig::default();
        for preset in Preset::ALL {
            let t = Instant::now();
            let s = measure(preset, 20, 10, &cfg).expect("stats");
            eprintln!(
                "{} ({:.1} s): {}",
                preset.name(),
                t.elapsed().as_secs_f32(),
                describe(&s)
            );
        }
    }
}
