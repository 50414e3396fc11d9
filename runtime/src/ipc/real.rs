//! The real stage adapters (crate::stages) behind [`StageLogic`]: the same `reset`/`step` calls
//! as the in-process runners, so a lockstep multi-process run computes the same actions.

use super::control::Command;
use super::error::{IpcError, IpcResult};
use super::stage_io::{need, slot, StageLogic, StepInputs, StepOutputs};
use crate::config::AppConfig;
use crate::inproc::sequential::clear_goal;
use crate::messages::PlannerOverride;
use crate::stages::{EnvStage, EpisodeStart, MappingStage, PerceptionStage, PlannerStage, PolicyStage};
use std::path::Path;
use th_types::{ActionMsg, LongTermGoal, StageId};

/// Loads the run's config file (written by the supervisor).
pub fn load_config(path: &Path) -> IpcResult<AppConfig> {
    let text = std::fs::read_to_string(path).map_err(|e| IpcError::Os {
        what: format!("read config {}", path.display()),
        source: e,
    })?;
    AppConfig::from_toml_str(&text, &path.display().to_string())
        .map_err(|e| IpcError::Protocol(e.to_string()))
}

/// Builds the real adapter of `stage` from the run's config file.
pub fn build(stage: StageId, config: &Path) -> IpcResult<Box<dyn StageLogic>> {
    let cfg = load_config(config)?;
    let err = |e: crate::stages::StageError| IpcError::Stage {
        stage: stage.name(),
        detail: e.to_string(),
    };
    Ok(match stage {
        StageId::Environment => Box::new(RealEnv {
            env: EnvStage::new(&cfg).map_err(err)?,
        }),
        StageId::Perception => Box::new(RealPerception {
            stage: PerceptionStage::new(&cfg).map_err(err)?,
        }),
        StageId::Mapping => Box::new(RealMapping {
            stage: MappingStage::new(&cfg).map_err(err)?,
        }),
        StageId::Policy => Box::new(RealPolicy {
            stage: PolicyStage::new(&cfg).map_err(err)?,
            goal: LongTermGoal::new_boxed(),
            start: None,
        }),
        StageId::Planner => Box::new(RealPlanner {
            stage: PlannerStage::new(&cfg).map_err(err)?,
            no_goal: LongTermGoal::new_boxed(),
            action: ActionMsg::default(),
            start: None,
        }),
    })
}

fn s<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

struct RealEnv {
    env: EnvStage,
}

impl RealEnv {
    fn summary(
        &self,
        start: &EpisodeStart,
        step: u32,
        done: bool,
        out: &mut StepOutputs<'_>,
    ) -> Result<(), String> {
        let st = slot(&mut out.status, "env status")?;
        st.episode = start.episode;
        st.step = step;
        st.episode_index = start.index as u32;
        st.done = done as u8;
        st.collided = 0;
        st.goal = start.goal.id();
        st.max_steps = start.max_steps;
        st.metrics = self.env.metrics().into();
        st.position = self.env.trajectory().last().copied().unwrap_or([0.0; 2]);
        st.scene_seed = start.scene_seed;
        st.set_episode_id(&self.env.episode_id(start.index)).map_err(s)?;
        self.env
            .episode_end(slot(&mut out.end, "episode end")?)
            .map_err(s)
    }
}

impl StageLogic for RealEnv {
    fn stage(&self) -> StageId {
        StageId::Environment
    }

    fn reset(&mut self, cmd: &Command, out: &mut StepOutputs<'_>) -> Result<(), String> {
        let obs = slot(&mut out.obs, "observation")?;
        let gt = out.gt.as_deref_mut().ok_or("no gt output slot")?;
        let start = self.env.reset(cmd.episode_index as usize, obs, gt).map_err(s)?;
        self.summary(&start, 0, false, out)
    }

    fn step(
        &mut self,
        cmd: &Command,
        _inp: &StepInputs<'_>,
        out: &mut StepOutputs<'_>,
    ) -> Result<(), String> {
        let obs = slot(&mut out.obs, "observation")?;
        let gt = out.gt.as_deref_mut().ok_or("no gt output slot")?;
        let info = self.env.step(&cmd.action, obs, gt).map_err(s)?;
        let step = obs.step;
        let start = EpisodeStart {
            index: cmd.episode_index as usize,
            episode: cmd.cmd.episode,
            goal: self.env.goal().ok_or("environment not reset")?,
            max_steps: cmd.max_steps,
            scene_seed: cmd.scene_seed,
        };
        self.summary(&start, step, info.done, out)
    }
}

/// A stage whose reset needs only the episode start and whose step turns its inputs into one
/// output: the perception and mapping adapters.
macro_rules! plain_stage {
    ($name:ident, $inner:ty, $id:expr, |$st:ident, $inp:ident, $out:ident| $body:expr) => {
        struct $name {
            stage: $inner,
        }

        impl StageLogic for $name {
            fn stage(&self) -> StageId {
                $id
            }
            fn reset(&mut self, cmd: &Command, _out: &mut StepOutputs<'_>) -> Result<(), String> {
                self.stage.reset(&cmd.episode_start()?);
                Ok(())
            }
            fn step(
                &mut self,
                _cmd: &Command,
                $inp: &StepInputs<'_>,
                $out: &mut StepOutputs<'_>,
            ) -> Result<(), String> {
                let $st = &mut self.stage;
                $body
            }
        }
    };
}

plain_stage!(
    RealPerception,
    PerceptionStage,
    StageId::Perception,
    |st, inp, out| {
        let obs = need(inp.obs, "observation")?;
        let gt = need(inp.gt, "gt frame")?;
        st.step(obs, gt, slot(&mut out.seg, "segmentation")?).map_err(s)
    }
);

plain_stage!(RealMapping, MappingStage, StageId::Mapping, |st, inp, out| {
    let obs = need(inp.obs, "observation")?;
    let seg = need(inp.seg, "segmentation")?;
    st.step(obs, seg, inp.marks, slot(&mut out.map, "map view")?)
        .map_err(s)
});

struct RealPolicy {
    stage: PolicyStage,
    /// The current long-term goal, updated in place by the policy (as in-process) and copied
    /// into the outgoing sample every step.
    goal: Box<LongTermGoal>,
    start: Option<EpisodeStart>,
}

impl StageLogic for RealPolicy {
    fn stage(&self) -> StageId {
        StageId::Policy
    }
    fn reset(&mut self, cmd: &Command, _out: &mut StepOutputs<'_>) -> Result<(), String> {
        let start = cmd.episode_start()?;
        self.stage.reset(&start);
        clear_goal(&mut self.goal, start.episode);
        self.start = Some(start);
        Ok(())
    }
    fn step(&mut self, cmd: &Command, inp: &StepInputs<'_>, out: &mut StepOutputs<'_>) -> Result<(), String> {
        let map = need(inp.map, "map view")?;
        let seg = need(inp.seg, "segmentation")?;
        let obs = need(inp.obs, "observation")?;
        let gt = need(inp.gt, "gt frame")?;
        let last = (cmd.has_action != 0).then_some(&cmd.action);
        let marks = out.marks.as_deref_mut().ok_or("no marks output slot")?;
        let ovr = out.ovr.as_deref_mut().ok_or("no override output slot")?;
        self.stage
            .step(map, seg, obs, gt, last, &mut self.goal, marks, ovr)
            .map_err(s)?;
        slot(&mut out.goal, "long-term goal")?.copy_from(&self.goal);
        self.stage.stats(slot(&mut out.stats, "policy stats")?).map_err(s)
    }
}

struct RealPlanner {
    stage: PlannerStage,
    /// "No goal yet" of the current episode (until the policy's first goal arrives).
    no_goal: Box<LongTermGoal>,
    /// The planner writes into a persistent message, as in-process, then it is copied out.
    action: ActionMsg,
    start: Option<EpisodeStart>,
}

impl StageLogic for RealPlanner {
    fn stage(&self) -> StageId {
        StageId::Planner
    }
    fn reset(&mut self, cmd: &Command, _out: &mut StepOutputs<'_>) -> Result<(), String> {
        let start = cmd.episode_start()?;
        self.stage.reset(&start);
        clear_goal(&mut self.no_goal, start.episode);
        self.action = ActionMsg::default();
        self.start = Some(start);
        Ok(())
    }
    fn step(&mut self, cmd: &Command, inp: &StepInputs<'_>, out: &mut StepOutputs<'_>) -> Result<(), String> {
        let episode = self.start.map(|s| s.episode).ok_or("planner not reset")?;
        let map = need(inp.map, "map view")?;
        let goal = inp.goal.filter(|g| g.episode == episode).unwrap_or(&self.no_goal);
        let none = PlannerOverride::default();
        let ovr = inp.ovr.filter(|o| o.episode == episode).unwrap_or(&none);
        self.stage.step(map, goal, ovr, &mut self.action).map_err(s)?;
        self.action.episode = episode;
        self.action.step = cmd.cmd.step;
        *slot(&mut out.action, "action")? = self.action;
        Ok(())
    }
}
