//! The environment stage: wraps a world (the embedded world, or any [`WorldBackend`]) and adds
//! what the runtime needs on top of `th_types::Environment`: ground truth for the named sensor
//! models, the trajectory, and why the episode ended.

use super::{EpisodeStart, StageError};
use crate::config::AppConfig;
use crate::messages::{EpisodeEnd, MAX_TRAJECTORY};
use crate::record::StopReason;
use th_types::{
    Action, ActionMsg, Category, Environment, EpisodeMetrics, GtFrame, Observation, Oracle, StepInfo,
};

/// A world the environment stage can drive: an ObjectNav [`Environment`] with ground truth.
pub trait WorldBackend: Environment + Oracle + Send {
    /// Seed of the scene episode `index` takes place in.
    fn scene_seed(&self, index: usize) -> u64;
    /// Stable human-readable id of episode `index`, e.g. `hm3d-v2/s7/e12`.
    fn episode_id(&self, index: usize) -> String;
    /// Ground-truth agent position in the world frame, metres (pictures only).
    fn agent_position(&self) -> [f32; 2];
}

/// Builds the configured world: the embedded world of th-world from `[world]`.
pub fn build_world(cfg: &AppConfig) -> Result<Box<dyn WorldBackend>, StageError> {
    crate::stages::world::build(cfg)
}

/// The environment stage.
pub struct EnvStage {
    world: Box<dyn WorldBackend>,
    /// Planner's forced-STOP threshold, to tell a replan-limit stop from the agent's own.
    replan_limit: u32,
    current: Option<EpisodeStart>,
    trajectory: Vec<[f32; 2]>,
    last_action: Option<ActionMsg>,
    /// Steps the world reported last.
    steps: u32,
    done: bool,
    failed: bool,
}

impl EnvStage {
    /// The configured world.
    pub fn new(cfg: &AppConfig) -> Result<EnvStage, StageError> {
        Ok(Self::with_world(build_world(cfg)?, cfg))
    }

    /// A given world (tests, bridges).
    pub fn with_world(world: Box<dyn WorldBackend>, cfg: &AppConfig) -> EnvStage {
        EnvStage {
            world,
            replan_limit: cfg.planner.replan_limit,
            current: None,
            trajectory: Vec::with_capacity(MAX_TRAJECTORY),
            last_action: None,
            steps: 0,
            done: false,
            failed: false,
        }
    }

    pub fn num_episodes(&self) -> usize {
        self.world.num_episodes()
    }

    pub fn episode_id(&self, index: usize) -> String {
        self.world.episode_id(index)
    }

    pub fn world(&self) -> &dyn WorldBackend {
        self.world.as_ref()
    }

    /// Starts episode `index`; writes its first observation and ground truth in place.
    pub fn reset(
        &mut self,
        index: usize,
        obs: &mut Observation,
        gt: &mut GtFrame,
    ) -> Result<EpisodeStart, StageError> {
        let info = self.world.reset(index, obs)?;
        self.world.gt_frame(gt);
        let start = EpisodeStart {
            index,
            episode: info.episode,
            goal: info.goal,
            max_steps: info.max_steps,
            scene_seed: self.world.scene_seed(index),
        };
        self.current = Some(start);
        self.trajectory.clear();
        self.trajectory.push(self.world.agent_position());
        self.last_action = None;
        self.steps = 0;
        self.done = false;
        self.failed = false;
        Ok(start)
    }

    /// Applies the planner's action; writes the next observation and ground truth in place.
    pub fn step(
        &mut self,
        action: &ActionMsg,
        obs: &mut Observation,
        gt: &mut GtFrame,
    ) -> Result<StepInfo, StageError> {
        if self.current.is_none() {
            return Err(StageError::NotReset {
                stage: th_types::StageId::Environment,
            });
        }
        let info = self.world.step(action.action()?, obs)?;
        self.world.gt_frame(gt);
        if self.trajectory.len() < MAX_TRAJECTORY {
            self.trajectory.push(self.world.agent_position());
        }
        self.last_action = Some(*action);
        self.steps = info.steps;
        self.done = info.done;
        Ok(info)
    }

    /// Marks the running episode as failed (fail-stop overrun policy or a stage error).
    pub fn mark_failed(&mut self) {
        self.failed = true;
    }

    /// Why the current episode ended (or would end now): the agent's STOP (or the planner's
    /// forced one), the world's own end (`done` before the step limit), else the step limit.
    pub fn stop_reason(&self) -> StopReason {
        if self.failed {
            return StopReason::Failed;
        }
        let max_steps = self.current.map_or(u32::MAX, |c| c.max_steps);
        match self.last_action {
            Some(a) if a.action() == Ok(Action::Stop) && self.done => {
                if a.status.replan_count > self.replan_limit {
                    StopReason::ReplanLimit
                } else {
                    StopReason::AgentStop
                }
            }
            Some(_) if self.done && self.steps < max_steps => StopReason::EnvEnded,
            _ => StopReason::StepLimit,
        }
    }

    /// Metrics of the current episode so far.
    pub fn metrics(&self) -> EpisodeMetrics {
        self.world.metrics()
    }

    /// Ground-truth positions so far (start first).
    pub fn trajectory(&self) -> &[[f32; 2]] {
        &self.trajectory
    }

    /// Fills the episode-end summary of the current episode.
    pub fn episode_end(&self, out: &mut EpisodeEnd) -> Result<(), StageError> {
        let cur = self.current.ok_or(StageError::NotReset {
            stage: th_types::StageId::Environment,
        })?;
        out.episode = cur.episode;
        out.scene_seed = cur.scene_seed;
        out.index = cur.index as u32;
        out.category = cur.goal.id();
        out.stop_reason = self.stop_reason() as u8;
        out.metrics = self.world.metrics().into();
        out.set_analysis(&self.world.end_analysis());
        out.set_trajectory(&self.trajectory)?;
        Ok(())
    }

    /// The goal of the current episode.
    pub fn goal(&self) -> Option<Category> {
        self.current.map(|c| c.goal)
    }
}
