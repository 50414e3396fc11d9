//! The interface between the stage-process runner and a stage's computation: its input views
//! and output slots (which streams a stage has is the graph's, `crate::schedule::graph`), and the
//! [`StageLogic`] trait its adapter implements.

use super::control::{Command, EnvStatus};
use crate::messages::{EpisodeEnd, FalseTargetMarks, PlannerOverride, PolicyStats};
use th_types::{ActionMsg, GtFrame, LongTermGoal, MapView, Observation, Segmentation, StageId};

pub use crate::schedule::Stream;

/// Latest input samples (zero-copy views into shared memory); `None` until a first one arrived.
#[derive(Default)]
pub struct StepInputs<'a> {
    pub obs: Option<&'a Observation>,
    pub gt: Option<&'a GtFrame>,
    pub seg: Option<&'a Segmentation>,
    pub map: Option<&'a MapView>,
    pub goal: Option<&'a LongTermGoal>,
    pub marks: Option<&'a FalseTargetMarks>,
    pub ovr: Option<&'a PlannerOverride>,
}

/// Output slots, loaned shared-memory chunks to write in place (only the stage's outputs are
/// `Some`). Every slot is sent after a successful step; on an error nothing is sent.
#[derive(Default)]
pub struct StepOutputs<'a> {
    pub obs: Option<&'a mut Observation>,
    pub gt: Option<&'a mut GtFrame>,
    pub status: Option<&'a mut EnvStatus>,
    pub end: Option<&'a mut EpisodeEnd>,
    pub seg: Option<&'a mut Segmentation>,
    pub map: Option<&'a mut MapView>,
    pub goal: Option<&'a mut LongTermGoal>,
    pub marks: Option<&'a mut FalseTargetMarks>,
    pub ovr: Option<&'a mut PlannerOverride>,
    pub stats: Option<&'a mut PolicyStats>,
    pub action: Option<&'a mut ActionMsg>,
}

/// A stage's computation inside a stage process. Implementations wrap the pure stage adapters;
/// they never touch IPC.
pub trait StageLogic {
    /// Which stage this is.
    fn stage(&self) -> StageId;
    /// Starts an episode. The environment resets episode `cmd.episode_index` and writes its
    /// first observation, status (with the episode start) and summary into `out`; the other
    /// stages get the episode start in `cmd` ([`Command::episode_start`]), clear per-episode
    /// state, and get no output slots.
    fn reset(&mut self, cmd: &Command, out: &mut StepOutputs<'_>) -> Result<(), String>;
    /// Runs one step. The environment applies `cmd.action`.
    fn step(&mut self, cmd: &Command, inp: &StepInputs<'_>, out: &mut StepOutputs<'_>) -> Result<(), String>;
}

/// Helper for adapters: the input or a clear error naming what is missing.
pub fn need<'a, T>(x: Option<&'a T>, what: &str) -> Result<&'a T, String> {
    x.ok_or_else(|| format!("no {what} received yet (upstream stage not run for this episode?)"))
}

/// Helper for adapters: the output slot or a clear error.
pub fn slot<'a, T>(x: &'a mut Option<&mut T>, what: &str) -> Result<&'a mut T, String> {
    x.as_deref_mut()
        .ok_or_else(|| format!("no {what} output slot (stage/stream table mismatch)"))
}
