//! Synthetic stages: deterministic stand-ins with the real data flow and message sizes, for
//! testing the transport, scheduler and supervisor without the real algorithms, and for
//! benchmarking the runtime's own overhead.

use super::control::{Command, EnvStatus, MetricsMsg};
use super::stage_io::{need, slot, StageLogic, StepInputs, StepOutputs};
use crate::record::StopReason;
use serde::{Deserialize, Serialize};
use std::time::{Duration, Instant};
use th_types::{Action, GoalKind, StageId};

/// Shape of a synthetic run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SyntheticSpec {
    /// Image width and height written by the environment.
    pub width: u32,
    pub height: u32,
    /// Map window side written by the mapping stage.
    pub map_size: u32,
    /// The environment ends an episode after this many steps.
    pub max_steps: u32,
    /// The planner calls STOP at this step of each episode (0: never).
    pub stop_at: u32,
    /// Busy work per stage and step, microseconds (order: environment .. planner).
    pub work_us: [u64; 5],
}

impl Default for SyntheticSpec {
    fn default() -> Self {
        SyntheticSpec {
            width: 160,
            height: 120,
            map_size: 120,
            max_steps: 40,
            stop_at: 0,
            work_us: [0; 5],
        }
    }
}

/// One synthetic stage.
pub struct SyntheticStage {
    stage: StageId,
    spec: SyntheticSpec,
    /// Environment state: position and steps of the current episode.
    pos: [f32; 2],
    path: f32,
    steps: u32,
    trajectory: Vec<[f32; 2]>,
}

impl SyntheticStage {
    pub fn new(stage: StageId, spec: SyntheticSpec) -> SyntheticStage {
        SyntheticStage {
            stage,
            spec,
            pos: [0.0; 2],
            path: 0.0,
            steps: 0,
            trajectory: Vec::with_capacity(crate::messages::MAX_TRAJECTORY),
        }
    }

    fn work(&self) {
        let us = self.spec.work_us[self.stage as usize];
        if us > 0 {
            let t = Instant::now();
            while t.elapsed() < Duration::from_micros(us) {
                std::hint::spin_loop();
            }
        }
    }

    fn render(
        &mut self,
        cmd: &Command,
        step: u32,
        out: &mut StepOutputs<'_>,
        done: bool,
    ) -> Result<(), String> {
        let (w, h) = (self.spec.width as usize, self.spec.height as usize);
        let obs = slot(&mut out.obs, "observation")?;
        obs.set_size(w, h).map_err(|e| e.to_string())?;
        obs.episode = cmd.cmd.episode;
        obs.step = step;
        obs.goal = (cmd.episode_index % 6) as u8;
        obs.t_capture_ns = th_types::clock::now_ns();
        obs.pose = th_types::Pose::new(self.pos[0], self.pos[1], 0.0);
        obs.tilt_deg = 0.0;
        let seed = (cmd.cmd.episode as u32).wrapping_mul(31).wrapping_add(step);
        for (i, px) in obs.rgb[..w * h * 3].iter_mut().enumerate() {
            *px = (i as u32).wrapping_add(seed) as u8;
        }
        for (i, d) in obs.depth[..w * h].iter_mut().enumerate() {
            *d = 0.5 + ((i as u32 ^ seed) % 400) as f32 * 0.01;
        }
        let gt = slot(&mut out.gt, "gt frame")?;
        gt.episode = cmd.cmd.episode;
        gt.step = step;
        gt.width = w as u32;
        gt.height = h as u32;
        gt.class[..w * h].fill((seed % 24) as u8);
        let stopped = done && self.spec.stop_at != 0 && step >= self.spec.stop_at;
        let metrics = MetricsMsg {
            success: stopped as u8,
            stop_called: stopped as u8,
            steps: step,
            path_length: self.path,
            ..Default::default()
        };
        self.trajectory.push(self.pos);
        let st = slot(&mut out.status, "env status")?;
        *st = EnvStatus {
            episode: cmd.cmd.episode,
            step,
            episode_index: cmd.episode_index,
            done: done as u8,
            goal: (cmd.episode_index % 6) as u8,
            max_steps: self.spec.max_steps,
            metrics,
            position: self.pos,
            scene_seed: cmd.episode_index as u64,
            ..Default::default()
        };
        st.set_episode_id(&format!("synthetic/e{}", cmd.episode_index))
            .map_err(|e| e.to_string())?;
        let end = slot(&mut out.end, "episode end")?;
        end.episode = cmd.cmd.episode;
        end.scene_seed = cmd.episode_index as u64;
        end.index = cmd.episode_index;
        end.category = (cmd.episode_index % 6) as u8;
        end.stop_reason = if stopped {
            StopReason::AgentStop
        } else {
            StopReason::StepLimit
        } as u8;
        end.metrics = crate::messages::MetricsMsg {
            success: metrics.success,
            stop_called: metrics.stop_called,
            _pad: [0; 2],
            steps: step,
            spl: 0.0,
            soft_spl: 0.0,
            dtg: 0.0,
            start_dtg: 0.0,
            path_length: self.path,
        };
        end.set_trajectory(&self.trajectory).map_err(|e| e.to_string())?;
        Ok(())
    }
}

impl StageLogic for SyntheticStage {
    fn stage(&self) -> StageId {
        self.stage
    }

    fn reset(&mut self, cmd: &Command, out: &mut StepOutputs<'_>) -> Result<(), String> {
        self.pos = [0.0; 2];
        self.path = 0.0;
        self.steps = 0;
        self.trajectory.clear();
        if self.stage == StageId::Environment {
            self.work();
            self.render(cmd, 0, out, false)?;
        }
        Ok(())
    }

    fn step(&mut self, cmd: &Command, inp: &StepInputs<'_>, out: &mut StepOutputs<'_>) -> Result<(), String> {
        self.work();
        let step = cmd.cmd.step;
        match self.stage {
            StageId::Environment => {
                let action = Action::from_u8(cmd.action.action).ok_or("bad action id")?;
                self.steps += 1;
                match action {
                    Action::MoveForward => {
                        self.pos[0] += 0.25;
                        self.path += 0.25;
                    }
                    Action::TurnLeft => self.pos[1] += 0.01,
                    Action::TurnRight => self.pos[1] -= 0.01,
                    _ => {}
                }
                let done = action == Action::Stop || self.steps >= self.spec.max_steps;
                if self.trajectory.len() >= crate::messages::MAX_TRAJECTORY {
                    self.trajectory.clear();
                }
                self.render(cmd, step + 1, out, done)
            }
            StageId::Perception => {
                let obs = need(inp.obs, "observation")?;
                let gt = need(inp.gt, "gt frame")?;
                let seg = slot(&mut out.seg, "segmentation")?;
                seg.clear(obs.width(), obs.height());
                seg.episode = obs.episode;
                seg.step = obs.step;
                let n = obs.pixels();
                for (c, (p, g)) in seg.category[..n]
                    .iter_mut()
                    .zip(obs.rgb.iter().step_by(3).zip(&gt.class))
                {
                    *c = if *p < 16 { *g % 12 } else { th_types::NO_CATEGORY };
                }
                Ok(())
            }
            StageId::Mapping => {
                let obs = need(inp.obs, "observation")?;
                let seg = need(inp.seg, "segmentation")?;
                let map = slot(&mut out.map, "map view")?;
                let s = self.spec.map_size.min(th_types::WINDOW_SIZE as u32);
                map.episode = obs.episode;
                map.step = seg.step;
                map.size = s;
                map.agent = obs.pose;
                map.num_frontiers = 0;
                let salt = obs.depth[0].to_bits() ^ seg.step;
                for (i, c) in map.cells[..(s * s) as usize].iter_mut().enumerate() {
                    *c = (i as u32).wrapping_mul(2_654_435_761) ^ salt;
                }
                Ok(())
            }
            StageId::Policy => {
                let map = need(inp.map, "map view")?;
                let goal = slot(&mut out.goal, "long-term goal")?;
                goal.episode = map.episode;
                goal.step = step;
                let c = map.cells[(step as usize * 7) % (map.size.max(1) * map.size.max(1)) as usize];
                goal.set_point(GoalKind::Frontier, (c % 97) as i32, (c % 89) as i32);
                slot(&mut out.marks, "false-target marks")?.clear();
                *slot(&mut out.ovr, "planner override")? = crate::messages::PlannerOverride {
                    episode: map.episode,
                    step,
                    ..Default::default()
                };
                let stats = slot(&mut out.stats, "policy stats")?;
                stats
                    .set(map.episode, [("global_steps", step as u64 / 10 + 1)])
                    .map_err(|e| e.to_string())?;
                Ok(())
            }
            StageId::Planner => {
                let map = need(inp.map, "map view")?;
                let act = slot(&mut out.action, "action")?;
                let g = inp.goal.filter(|g| g.episode == map.episode);
                let action = if self.spec.stop_at != 0 && step + 1 >= self.spec.stop_at {
                    Action::Stop
                } else {
                    let h = g.map(|g| g.row + g.col).unwrap_or(0) as u32 ^ map.cells[0] ^ step;
                    [Action::MoveForward, Action::TurnLeft, Action::TurnRight][(h % 3) as usize]
                };
                *act = th_types::ActionMsg {
                    episode: map.episode,
                    step,
                    action: action as u8,
                    ..Default::default()
                };
                Ok(())
            }
        }
    }
}
