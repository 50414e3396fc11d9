//! The scheduler's side of recording: a passive subscriber on every stream, read right after the
//! producing stage reported its step, and the scheduler's own events (commands, reports,
//! deadline misses, episode start and end), all handed to the [`LogWriter`] thread.

use super::error::LogError;
use super::layout::{Logged, MsgHeader, Topic};
use super::writer::{Job, LogSummary, LogWriter, RecordOptions, RunInfo};
use crate::ipc::control::{names, qos, Command, EnvStatus};
use crate::ipc::error::IpcResult;
use crate::ipc::topic::Tap;
use crate::messages::{EpisodeEnd, FalseTargetMarks, PlannerOverride, PolicyStats};
use iceoryx2::prelude::*;
use th_types::clock::now_ns;
use th_types::{ActionMsg, GtFrame, LongTermGoal, MapView, Observation, Segmentation, StageId, StageReport};

struct Taps {
    obs: Tap<Observation>,
    gt: Tap<GtFrame>,
    status: Tap<EnvStatus>,
    end: Tap<EpisodeEnd>,
    seg: Tap<Segmentation>,
    map: Tap<MapView>,
    goal: Tap<LongTermGoal>,
    marks: Tap<FalseTargetMarks>,
    ovr: Tap<PlannerOverride>,
    stats: Tap<PolicyStats>,
    action: Tap<ActionMsg>,
}

/// Records one multi-process run.
pub struct Recorder {
    w: LogWriter,
    taps: Taps,
    opts: RecordOptions,
    /// Time the scheduler spent reading and copying stage outputs, per call.
    capture: crate::latency::LatencyHistogram,
}

impl Recorder {
    /// Opens the taps (before the stages start, so no first sample is missed) and the file.
    pub fn create(
        node: &Node<ipc::Service>,
        opts: &RecordOptions,
        info: &RunInfo,
        blocking: bool,
    ) -> IpcResult<Recorder> {
        let taps = Taps {
            obs: Tap::create(node, names::OBS, qos::OBS)?,
            gt: Tap::create(node, names::GT, qos::GT)?,
            status: Tap::create(node, names::ENV_STATUS, qos::ENV_STATUS)?,
            end: Tap::create(node, names::END, qos::END)?,
            seg: Tap::create(node, names::SEG, qos::SEG)?,
            map: Tap::create(node, names::MAP, qos::MAP)?,
            goal: Tap::create(node, names::GOAL, qos::GOAL)?,
            marks: Tap::create(node, names::MARKS, qos::MARKS)?,
            ovr: Tap::create(node, names::OVERRIDE, qos::OVERRIDE)?,
            stats: Tap::create(node, names::STATS, qos::STATS)?,
            action: Tap::create(node, names::ACTION, qos::ACTION)?,
        };
        let w = LogWriter::start(opts, info, blocking).map_err(log_err)?;
        Ok(Recorder {
            w,
            taps,
            opts: opts.clone(),
            capture: Default::default(),
        })
    }

    fn wants(&self, t: Topic) -> bool {
        self.opts.topics.contains(&t)
            || (t == Topic::Obs
                && (self.opts.topics.contains(&Topic::Camera) || self.opts.topics.contains(&Topic::Depth)))
            || (t == Topic::Map && self.opts.topics.contains(&Topic::MapImage))
            || (t == Topic::Goal && self.opts.topics.contains(&Topic::MapImage))
    }

    fn raw<T: Logged>(w: &mut LogWriter, topic: Topic, h: MsgHeader, v: &T, publish_time: u64) {
        let mut data = w.buffer();
        h.write(&mut data);
        v.encode(&mut data);
        let t = now_ns();
        w.submit(Job {
            topic,
            log_time: t,
            publish_time: if publish_time == 0 { t } else { publish_time },
            data,
        });
    }

    fn json(&mut self, topic: Topic, v: &serde_json::Value) {
        if !self.opts.topics.contains(&topic) {
            return;
        }
        let t = now_ns();
        let data = serde_json::to_vec(v).unwrap_or_default();
        self.w.submit(Job {
            topic,
            log_time: t,
            publish_time: t,
            data,
        });
    }

    /// A command the scheduler sent to `stage`.
    pub fn command(&mut self, stage: StageId, cmd: &Command) {
        if self.wants(Topic::Command) {
            let h = MsgHeader {
                episode: cmd.cmd.episode,
                step: cmd.cmd.step,
                stage: stage as u8,
                flags: cmd.cmd.kind,
            };
            Self::raw(&mut self.w, Topic::Command, h, cmd, cmd.cmd.t_release_ns);
        }
    }

    /// A report the scheduler received.
    pub fn report(&mut self, r: &StageReport) {
        if self.wants(Topic::Report) {
            let h = MsgHeader {
                episode: r.episode,
                step: r.step,
                stage: r.stage,
                flags: r.status,
            };
            Self::raw(&mut self.w, Topic::Report, h, r, r.t_done_ns);
        }
    }

    /// Logs what `stage` published for its command `(episode, step)` (called on its report).
    pub fn outputs(&mut self, stage: StageId, episode: u64, step: u32) -> IpcResult<()> {
        let t0 = std::time::Instant::now();
        let r = self.outputs_inner(stage, episode, step);
        self.capture.record_us(t0.elapsed().as_secs_f64() * 1e6);
        r
    }

    fn outputs_inner(&mut self, stage: StageId, episode: u64, step: u32) -> IpcResult<()> {
        let h = MsgHeader {
            episode,
            step,
            stage: stage as u8,
            flags: 0,
        };
        let thin = !step.is_multiple_of(self.opts.subsample.max(1));
        macro_rules! tap {
            ($field:ident, $topic:expr, $time:expr) => {
                if self.wants($topic) && !(thin && $topic.is_large()) {
                    let w = &mut self.w;
                    self.taps
                        .$field
                        .with_new(|v| Self::raw(w, $topic, h, v, $time(v)))?;
                }
            };
        }
        match stage {
            StageId::Environment => {
                // The status last: a replay reads an environment step as "everything up to its status".
                tap!(obs, Topic::Obs, |o: &Observation| o.t_capture_ns);
                tap!(gt, Topic::Gt, no_time);
                tap!(end, Topic::End, no_time);
                tap!(status, Topic::Status, no_time);
            }
            StageId::Perception => tap!(seg, Topic::Seg, no_time),
            StageId::Mapping => tap!(map, Topic::Map, no_time),
            StageId::Policy => {
                tap!(goal, Topic::Goal, no_time);
                tap!(marks, Topic::Marks, no_time);
                tap!(ovr, Topic::Override, no_time);
                tap!(stats, Topic::Stats, no_time);
            }
            StageId::Planner => tap!(action, Topic::Action, no_time),
        }
        Ok(())
    }

    /// A deadline miss as the scheduler counted it.
    pub fn miss(&mut self, ev: &crate::supervisor::MissEvent) {
        let v = serde_json::to_value(ev).unwrap_or_default();
        self.json(Topic::Deadline, &v);
    }

    /// Episode start or end (`event` = "start" / "end").
    pub fn episode(&mut self, v: serde_json::Value) {
        let end = v.get("event").and_then(|e| e.as_str()) == Some("end");
        self.json(Topic::Episode, &v);
        if end {
            self.w.flush();
        }
    }

    /// The writer's error, if it stopped.
    pub fn failure(&self) -> Option<String> {
        self.w
            .failure()
            .map(|e| format!("recording to {} failed: {e}", self.opts.path.display()))
    }

    pub fn finish(self) -> Result<LogSummary, LogError> {
        let mut s = self.w.finish()?;
        s.capture_p50_us = self.capture.quantile_us(0.5);
        s.capture_p99_us = self.capture.quantile_us(0.99);
        s.capture_max_us = self.capture.max_us;
        Ok(s)
    }
}

fn log_err(e: LogError) -> crate::ipc::IpcError {
    crate::ipc::IpcError::Protocol(e.to_string())
}

fn no_time<T>(_: &T) -> u64 {
    0
}
