//! Builds the world named by `[runtime] world_backend`: th-world's [`EmbeddedWorld`] (default),
//! an external peer, or the runtime's box test room (`box_world::BoxWorld`, which reads seed,
//! episodes, size and step limit from `[world]` too; only with the feature `dev`, otherwise
//! [`StageError::FeatureOff`]).

use super::{StageError, WorldBackend};
use crate::config::{AppConfig, WorldBackendKind};
use th_world::EmbeddedWorld;

impl WorldBackend for EmbeddedWorld {
    fn scene_seed(&self, index: usize) -> u64 {
        self.episode_spec(index).map(|e| e.scene_seed).unwrap_or(0)
    }

    fn episode_id(&self, index: usize) -> String {
        self.episode_spec(index)
            .map(|e| e.id.clone())
            .unwrap_or_else(|| format!("{}/e{index}", self.config().preset))
    }

    fn agent_position(&self) -> [f32; 2] {
        self.agent_world_position().unwrap_or([f32::NAN; 2])
    }
}

pub(crate) fn build(cfg: &AppConfig) -> Result<Box<dyn WorldBackend>, StageError> {
    let w = &cfg.world;
    match cfg.runtime.world_backend {
        WorldBackendKind::Box => box_world(w),
        WorldBackendKind::External => Ok(Box::new(crate::bridge::ExternalWorld::new(cfg)?)),
        WorldBackendKind::Embedded => {
            let mut e = EmbeddedWorld::new(w).map_err(|e| StageError::World(e.to_string()))?;
            e.set_render_rgb(cfg.needs_rgb());
            Ok(Box::new(e))
        }
    }
}

/// The box test world of `[world]`'s seed, episodes, image size and step limit.
#[cfg(any(test, feature = "dev"))]
fn box_world(w: &th_world::WorldConfig) -> Result<Box<dyn WorldBackend>, StageError> {
    use crate::box_world::{BoxWorld, BoxWorldConfig};
    let b = BoxWorld::new(BoxWorldConfig {
        seed: w.seed,
        episodes: w.episodes,
        width: w.width as usize,
        height: w.height as usize,
        max_steps: w.max_steps,
        ..BoxWorldConfig::default()
    })?;
    Ok(Box::new(b))
}

/// The box test world is scaffolding (feature `dev`); this build leaves it out.
#[cfg(not(any(test, feature = "dev")))]
fn box_world(_: &th_world::WorldConfig) -> Result<Box<dyn WorldBackend>, StageError> {
    Err(StageError::FeatureOff {
        what: "world_backend = \"box\"",
        feature: "dev",
        gives: "the test world",
    })
}
