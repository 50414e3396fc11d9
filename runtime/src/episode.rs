//! What every runner (sequential, crossbeam, iceoryx2) offers the evaluation harness, and how a
//! finished episode becomes an [`EpisodeRecord`].

use crate::latency::DeadlineTracker;
use crate::messages::EpisodeEnd;
use crate::record::{EpisodeRecord, StopReason};
use crate::stages::StageError;
use std::collections::BTreeMap;
use th_types::{Category, EpisodeMetrics};

/// Why a run of episodes stopped early.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Stage(#[from] StageError),
    #[error("episode sink failed: {0}")]
    Sink(String),
    #[error("runtime failure: {0}")]
    Runtime(String),
}

/// Runs episodes of one world and reports each finished one through a callback.
pub trait EpisodeRunner {
    /// Episodes in the world's list.
    fn num_episodes(&self) -> usize;
    /// Runs the given episodes in order; `on_done` gets each finished episode's record. An
    /// error of `on_done` stops the run.
    fn run(
        &mut self,
        indices: &[usize],
        on_done: &mut dyn FnMut(EpisodeRecord) -> Result<(), RunError>,
    ) -> Result<(), RunError>;
}

/// [`EpisodeRunner::run`] for runners that run one episode at a time: each record goes to
/// `on_done` as soon as its episode ends.
pub fn run_each(
    indices: &[usize],
    on_done: &mut dyn FnMut(EpisodeRecord) -> Result<(), RunError>,
    mut run_episode: impl FnMut(usize) -> Result<EpisodeRecord, RunError>,
) -> Result<(), RunError> {
    for &i in indices {
        on_done(run_episode(i)?)?;
    }
    Ok(())
}

/// Number of trailing steps during which the agent stayed within `radius_m` of its final
/// position (input to the "collision" failure class).
pub fn steps_without_progress(trajectory: &[[f32; 2]], radius_m: f32) -> u32 {
    let Some(last) = trajectory.last() else { return 0 };
    let r2 = radius_m * radius_m;
    let within = trajectory
        .iter()
        .rev()
        .take_while(|p| {
            let (dx, dy) = (p[0] - last[0], p[1] - last[1]);
            dx * dx + dy * dy <= r2
        })
        .count();
    // `within` positions span `within - 1` steps.
    within.saturating_sub(1) as u32
}

/// The parts of a record that do not come from the [`EpisodeEnd`] message.
#[derive(Debug, Clone, Default)]
pub struct RecordExtras {
    pub episode_id: String,
    pub helpers: BTreeMap<String, u64>,
    pub tracker: DeadlineTracker,
    pub actions: Vec<u8>,
    pub no_progress_radius_m: f32,
}

/// Builds the record of a finished episode.
pub fn build_record(end: &EpisodeEnd, extras: RecordExtras) -> EpisodeRecord {
    let trajectory = end.trajectory().to_vec();
    let category = Category::from_id(end.category)
        .map(|c| c.name().to_string())
        .unwrap_or_else(|| "unknown".into());
    let metrics: EpisodeMetrics = end.metrics.into();
    EpisodeRecord {
        index: end.index as usize,
        episode_id: extras.episode_id,
        scene_seed: end.scene_seed,
        category,
        metrics,
        stop_reason: StopReason::from_u8(end.stop_reason),
        steps_without_progress: steps_without_progress(&trajectory, extras.no_progress_radius_m),
        helpers: extras.helpers,
        deadline_misses: extras.tracker.miss_counts(),
        latency: extras.tracker.histograms,
        trajectory,
        actions: extras.actions,
        analysis: end.analysis(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn progress_window() {
        assert_eq!(steps_without_progress(&[], 0.25), 0);
        let t = [[0.0, 0.0], [1.0, 0.0], [1.1, 0.0], [1.0, 0.1], [1.0, 0.0]];
        assert_eq!(steps_without_progress(&t, 0.25), 3);
        assert_eq!(steps_without_progress(&t[..2], 0.25), 0);
    }
}
