//! House and episode presets named after the datasets they imitate, calibrated to the statistics in
//! habitat-lab's ObjectNav definitions and the HM3D/Gibson episode statistics4.

use crate::error::WorldError;
use th_types::Category;

/// A dataset look-alike.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Preset {
    /// Gibson ObjectNav val (SemExp v1.1): small single-floor flats.
    Gibson,
    /// HM3D ObjectNav v2 (challenge 2023): same-floor episodes, the default.
    Hm3dV2,
    /// HM3D ObjectNav v1 (challenge 2022) imitated on one large floor (no stairs).
    Hm3dV1,
}

/// The numbers a preset fixes.
#[derive(Debug, Clone, PartialEq)]
pub struct PresetParams {
    /// Gross footprint area range, m².
    pub area_m2: (f32, f32),
    /// Footprint aspect ratio (long / short side) range.
    pub aspect: (f32, f32),
    /// Room count range (inclusive), hallway included.
    pub rooms: (usize, usize),
    /// Episode category weights in [`Category::GOALS`] order.
    pub category_weights: [f32; 6],
    /// Geodesic start→nearest-viewpoint distribution: (mean, median) in metres; episodes are drawn
    /// from the log-normal with these moments.
    pub geodesic_mean_median: (f32, f32),
    /// Stretch of the sampler's target log-normal over the dataset's (mean, median): a drawn target
    /// that a scene cannot give falls back to the longest it can, so with 1.0 the accepted
    /// episodes come out shorter than the dataset; set per preset so that the calibration
    /// report's mean matches habitat-lab's ObjectNav definitions and the HM3D/Gibson episode statistics.
    pub geodesic_sampler_scale: f32,
    /// Accepted geodesic range, metres.
    pub geodesic_range: (f32, f32),
    /// Multiplier on the per-room furniture counts.
    pub furniture_density: f32,
    /// Openness of the plan: probability of an extra door on an edge already joined by the
    /// spanning tree, for edges touching a hallway, a living room, or neither.
    pub extra_door_p: [f32; 3],
    /// Probability that a door between two social rooms (living, kitchen, dining, hallway) is a
    /// wide open-plan passage.
    pub open_passage_p: f32,
    /// Goal instances per scene, (min, max) per category in [`Category::GOALS`] order; furnishing
    /// tops up or trims to this range ([`crate::procgen::quota`]).
    pub goal_quota: [(u8, u8); 6],
}

impl Preset {
    pub const ALL: [Preset; 3] = [Preset::Gibson, Preset::Hm3dV2, Preset::Hm3dV1];

    /// Parses `gibson`, `hm3d-v2`, `hm3d-v1` (also `hm3d` = v2, `_` for `-`).
    pub fn from_name(name: &str) -> Result<Preset, WorldError> {
        match name.trim().to_ascii_lowercase().replace('_', "-").as_str() {
            "gibson" | "gibson-val" => Ok(Preset::Gibson),
            "hm3d-v2" | "hm3d" | "hm3d-v2-val" => Ok(Preset::Hm3dV2),
            "hm3d-v1" | "hm3d-v1-val" => Ok(Preset::Hm3dV1),
            _ => Err(WorldError::UnknownPreset {
                name: name.to_string(),
            }),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Preset::Gibson => "gibson",
            Preset::Hm3dV2 => "hm3d-v2",
            Preset::Hm3dV1 => "hm3d-v1",
        }
    }

    /// The calibrated parameters.
    pub fn params(self) -> PresetParams {
        match self {
            // habitat-lab's ObjectNav definitions and the HM3D/Gibson episode statistics: navigable area of the episode floors 19–81 m²; geodesic mean 4.91,
            // median 4.1, range 1.54–16.36 m; categories couch .229, toilet .208, plant .193,
            // chair .177, bed .123, tv .070. Rooms: the 12–28 of data.json are whole multi-floor
            // buildings; one floor of 20–80 m² holds 5–9 rooms.
            Preset::Gibson => PresetParams {
                area_m2: (40.0, 95.0),
                aspect: (1.0, 1.7),
                rooms: (5, 9),
                category_weights: [0.177, 0.123, 0.193, 0.208, 0.070, 0.229],
                geodesic_mean_median: (4.91, 4.1),
                geodesic_sampler_scale: 1.03,
                geodesic_range: (1.5, 16.5),
                furniture_density: 1.0,
                extra_door_p: [1.0, 1.0, 0.8],
                open_passage_p: 1.0,
                // habitat-lab's ObjectNav definitions and the HM3D/Gibson episode statistics goal instances per scene: chair 1–9, bed 0–1, plant 4–7,
                // toilet 1–2, tv 0–2, couch 1–3.
                goal_quota: [(1, 9), (0, 1), (4, 7), (1, 2), (0, 2), (1, 3)],
            },
            // habitat-lab's ObjectNav definitions and the HM3D/Gibson episode statistics: ~60–120 m², ~10–14 rooms (HM3DSem 14.4 rooms/scene);
            // geodesic mean 4.73, median 4.15, range 1.05–10.14 m; categories over both val_mini
            // versions chair .23, bed .20, plant .17, tv .17, sofa .13, toilet .10.
            Preset::Hm3dV2 => PresetParams {
                area_m2: (70.0, 120.0),
                aspect: (1.2, 1.8),
                rooms: (10, 14),
                category_weights: [0.23, 0.20, 0.17, 0.10, 0.17, 0.13],
                geodesic_mean_median: (4.73, 4.15),
                geodesic_sampler_scale: 1.25,
                geodesic_range: (1.0, 10.5),
                furniture_density: 1.0,
                extra_door_p: [1.0, 1.0, 0.8],
                open_passage_p: 1.0,
                // habitat-lab's ObjectNav definitions and the HM3D/Gibson episode statistics (v2 files) and §6: chair 12/9, bed 2/4, plant 11/8, toilet 2/3,
                // tv 1/1, sofa 3/2 per scene.
                goal_quota: [(9, 12), (2, 4), (8, 11), (2, 3), (1, 1), (2, 3)],
            },
            // habitat-lab's ObjectNav definitions and the HM3D/Gibson episode statistics (v1 val_mini): geodesic mean 8.85, median 6.53, range 3.02–26.25 m;
            // v1 episodes are a third cross-floor, imitated here by one long floor (the two storeys
            // side by side, hence the 2.8–3.6 aspect).
            // Categories (v1 val_mini): chair 7, bed 7, toilet 5, plant 5, sofa 3, tv 3 of 30.
            Preset::Hm3dV1 => PresetParams {
                area_m2: (240.0, 340.0),
                aspect: (2.8, 3.6),
                rooms: (14, 18),
                category_weights: [
                    7.0 / 30.0,
                    7.0 / 30.0,
                    5.0 / 30.0,
                    5.0 / 30.0,
                    3.0 / 30.0,
                    3.0 / 30.0,
                ],
                geodesic_mean_median: (8.85, 6.53),
                geodesic_sampler_scale: 1.35,
                geodesic_range: (3.0, 26.5),
                furniture_density: 1.0,
                extra_door_p: [1.0, 0.9, 0.6],
                open_passage_p: 0.9,
                // The same houses as v2 (§3.5), whole, on one floor.
                goal_quota: [(9, 11), (2, 4), (8, 10), (2, 3), (1, 1), (2, 3)],
            },
        }
    }
}

impl PresetParams {
    /// Weight of a goal category (0 for non-goals).
    pub fn weight(&self, c: Category) -> f32 {
        if c.is_goal() {
            self.category_weights[c.id() as usize]
        } else {
            0.0
        }
    }

    /// Log-normal (mu, sigma) of the sampler's target distance: the preset's geodesic mean and
    /// median times [`PresetParams::geodesic_sampler_scale`]; median = e^mu,
    /// mean = e^(mu + sigma²/2).
    pub fn geodesic_lognormal(&self) -> (f32, f32) {
        let (mean, median) = self.geodesic_mean_median;
        let mu = (median * self.geodesic_sampler_scale.max(0.1)).ln();
        let s2 = (2.0 * (mean / median).ln()).max(1e-4);
        (mu, s2.sqrt())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_is_an_error() {
        for p in Preset::ALL {
            assert_eq!(Preset::from_name(p.name()).ok(), Some(p));
            let w: f32 = p.params().category_weights.iter().sum();
            assert!((w - 1.0).abs() < 1e-3, "{p:?} weights sum {w}");
        }
        let e = Preset::from_name("mp3d").unwrap_err();
        assert!(e.to_string().contains("mp3d"));
    }
}
