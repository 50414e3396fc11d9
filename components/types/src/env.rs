//! The environment interface: the embedded world implements it, and so does any bridge to a real
//! robot or another simulator. Ground truth is reachable only through [`Oracle`].

use crate::action::Action;
use crate::category::Category;
use crate::observation::Observation;
use crate::oracle::GtFrame;
use serde::{Deserialize, Serialize};

/// Why the environment could not do what was asked.
#[derive(Debug, thiserror::Error)]
pub enum EnvError {
    #[error("episode {index} does not exist (there are {count}); pick an index below {count}")]
    NoSuchEpisode { index: usize, count: usize },
    #[error("step called before reset; call reset(episode) first")]
    NotStarted,
    #[error("episode is over (stop called or step limit); call reset for the next episode")]
    EpisodeOver,
    #[error("environment failure: {0}")]
    Other(String),
}

/// What the agent is told at reset (nothing beyond habitat's `objectgoal` sensor).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EpisodeInfo {
    pub episode: u64,
    pub goal: Category,
    pub max_steps: u32,
}

/// What a step returns besides the observation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StepInfo {
    /// The episode ended (stop called or step limit reached).
    pub done: bool,
    /// The last move_forward was blocked (moved less than asked).
    pub collided: bool,
    pub steps: u32,
}

/// Habitat-lab ObjectNav metrics of the current episode (ground truth: evaluation only).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct EpisodeMetrics {
    pub success: bool,
    pub spl: f32,
    pub soft_spl: f32,
    /// Geodesic distance to the nearest goal viewpoint, metres (habitat DistanceToGoal).
    pub dtg: f32,
    /// Geodesic distance at the start (d0).
    pub start_dtg: f32,
    /// Sum of Euclidean displacements, metres.
    pub path_length: f32,
    pub steps: u32,
    pub stop_called: bool,
}

/// Ground truth about where an episode ended, for the evaluation's failure analysis; never
/// shown to the agent. `None` = not known (a world that cannot tell).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct EndAnalysis {
    /// [`crate::ObjectClass`] id of the object whose box is nearest the final position.
    pub nearest_class: Option<u8>,
    /// Horizontal distance from the final position to that object's box, metres.
    pub nearest_m: Option<f32>,
    /// Distance from the final position to the nearest obstacle or off-floor cell, metres.
    pub clearance_m: Option<f32>,
    /// Floor area the camera saw during the episode (cells a depth pixel landed in), m².
    pub seen_area_m2: Option<f32>,
    /// The house's floor area on the agent's storey, m².
    pub floor_area_m2: Option<f32>,
}

/// An ObjectNav environment. The agent side uses only this trait.
pub trait Environment {
    fn num_episodes(&self) -> usize;
    /// Starts episode `index` and writes its first observation into `obs` in place.
    fn reset(&mut self, index: usize, obs: &mut Observation) -> Result<EpisodeInfo, EnvError>;
    /// Applies `action` and writes the next observation into `obs` in place.
    fn step(&mut self, action: Action, obs: &mut Observation) -> Result<StepInfo, EnvError>;
}

/// Ground-truth access, for metrics and for named sensor models (the simulated detector, the
/// simulated VLM). Never handed to the agent's own decision code.
pub trait Oracle {
    /// Per-pixel ground truth of the last observation.
    fn gt_frame(&self, out: &mut GtFrame);
    /// Metrics of the current episode so far.
    fn metrics(&self) -> EpisodeMetrics;
    /// Where the current episode stands for the failure analysis (default: nothing known).
    fn end_analysis(&self) -> EndAnalysis {
        EndAnalysis::default()
    }
}
