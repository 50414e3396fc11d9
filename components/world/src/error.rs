//! Typed errors of the embedded world. Every message names the input and what to do next.

use th_types::CapacityError;

/// Why a world, a scene or an episode could not be built.
#[derive(Debug, thiserror::Error)]
pub enum WorldError {
    #[error("unknown preset `{name}`; use one of: gibson, hm3d-v2, hm3d-v1")]
    UnknownPreset { name: String },
    #[error("bad world config: `{field}` = {value} ({why}); fix it in config/world.toml")]
    BadConfig {
        field: &'static str,
        value: String,
        why: &'static str,
    },
    #[error(
        "scene `{scene}` has no navigable floor (no upward-facing floor triangles at the floor height \
         that are free of obstacles in the agent's height band); check the floor height and the geometry"
    )]
    NoNavigableFloor { scene: String },
    #[error(
        "no valid episode for preset `{preset}` seed {seed} after {tried} scene(s): {why}; try another seed \
         or fewer episodes"
    )]
    NoValidEpisode {
        preset: String,
        seed: u64,
        tried: usize,
        why: String,
    },
    #[error("could not lay out a house for seed {seed} after {tries} tries; try another seed")]
    Layout { seed: u64, tries: usize },
    #[error(transparent)]
    Capacity(#[from] CapacityError),
    #[error("could not write `{path}`: {why}; check that the folder exists and is writable")]
    Io { path: String, why: String },
    #[error("scene {path}: {why}")]
    Scene { path: String, why: String },
    #[error(
        "scene {scene} has none of the goal categories ({categories}): check the mapping (`trihelper scene \
         --scene FILE --list-nodes` shows what each node matched)"
    )]
    NoGoalCategory { scene: String, categories: String },
    #[error("dataset {path}: {why}")]
    Dataset { path: String, why: String },
    #[error("rendering failed: {0}")]
    Render(String),
    /// Data the config asks for is in none of the data folders (the message lists them).
    #[error(transparent)]
    DataMissing(#[from] th_types::data_files::NotFound),
}
