//! The environment stage of a replay: instead of rendering a world it serves the recorded
//! observations, ground-truth frames, statuses and episode summaries, step by step, to the
//! other stages (in their own processes, as in a live run).

use super::error::LogError;
use super::layout::{Logged, Topic};
use super::reader::LogReader;
use crate::ipc::control::{Command, EnvStatus};
use crate::ipc::stage_io::{slot, StageLogic, StepInputs, StepOutputs};
use crate::messages::EpisodeEnd;
use std::path::Path;
use th_types::{GtFrame, Observation, StageId};

/// What the environment published for one reset or step.
struct EnvStep {
    obs: Box<Observation>,
    gt: Option<Box<GtFrame>>,
    end: Option<Box<EpisodeEnd>>,
    status: Box<EnvStatus>,
}

/// Steps decoded ahead of the one being served (the decoding runs on its own thread, so a
/// step costs the stage a copy, not a decompression).
const PREFETCH: usize = 4;

/// Serves a log's environment outputs.
pub struct ReplayEnv {
    path: std::path::PathBuf,
    steps: crossbeam_channel::Receiver<Result<EnvStep, String>>,
    /// Why the log ended (truncated file, or its end).
    end_note: std::sync::Arc<std::sync::Mutex<String>>,
}

impl ReplayEnv {
    pub fn open(path: &Path) -> Result<ReplayEnv, LogError> {
        check_replayable(&LogReader::open(path)?.info, path)?;
        let (tx, rx) = crossbeam_channel::bounded(PREFETCH);
        let end_note = std::sync::Arc::new(std::sync::Mutex::new("the log ends".to_string()));
        let note = end_note.clone();
        let p = path.to_path_buf();
        std::thread::Builder::new()
            .name("th-replay-reader".into())
            .spawn(move || {
                let mut reader = match LogReader::open(&p) {
                    Ok(r) => r,
                    Err(e) => {
                        let _ = tx.send(Err(e.to_string()));
                        return;
                    }
                };
                loop {
                    match next_step(&mut reader) {
                        Ok(Some(s)) => {
                            if tx.send(Ok(s)).is_err() {
                                return;
                            }
                        }
                        Ok(None) => {
                            if let (Some(t), Ok(mut n)) = (reader.truncated.clone(), note.lock()) {
                                *n = t;
                            }
                            return;
                        }
                        Err(e) => {
                            let _ = tx.send(Err(e.to_string()));
                            return;
                        }
                    }
                }
            })
            .map_err(|source| LogError::Io {
                what: "start the replay reader for",
                path: path.to_path_buf(),
                source,
            })?;
        Ok(ReplayEnv {
            path: path.to_path_buf(),
            steps: rx,
            end_note,
        })
    }
}

/// Reads up to the next environment status; `None` at the end of the log.
fn next_step(reader: &mut LogReader) -> Result<Option<EnvStep>, LogError> {
    let mut obs: Option<Box<Observation>> = None;
    let mut gt = None;
    let mut end = None;
    while let Some(m) = reader.next_msg()? {
        match m.topic {
            Topic::Obs => {
                if !m.complete {
                    return Err(LogError::Missing {
                        path: reader.path().to_path_buf(),
                        what: format!(
                            "camera images for episode {} step {}",
                            m.header.episode, m.header.step
                        ),
                        need: "obs, camera and depth",
                    });
                }
                let mut o = obs.take().unwrap_or_else(Observation::new_boxed);
                o.decode(&m.body)?;
                obs = Some(o);
            }
            Topic::Gt => {
                let mut g = GtFrame::new_boxed();
                g.decode(&m.body)?;
                gt = Some(g);
            }
            Topic::End => {
                let mut e = Box::<EpisodeEnd>::default();
                e.decode(&m.body)?;
                end = Some(e);
            }
            Topic::Status => {
                let mut status = Box::<EnvStatus>::default();
                status.decode(&m.body)?;
                let obs = obs.ok_or_else(|| {
                    LogError::Corrupt(format!(
                        "{}: an environment status (episode {}, step {}) without its observation",
                        reader.path().display(),
                        status.episode,
                        status.step
                    ))
                })?;
                return Ok(Some(EnvStep { obs, gt, end, status }));
            }
            _ => {}
        }
    }
    Ok(None)
}

impl ReplayEnv {
    /// The recorded step `step` of the episode at world index `index`.
    fn seek(&mut self, index: u32, step: u32) -> Result<EnvStep, String> {
        loop {
            match self.steps.recv() {
                Ok(Ok(s)) if s.status.episode_index == index && s.status.step == step => return Ok(s),
                Ok(Ok(_)) => continue,
                Ok(Err(e)) => return Err(e),
                Err(_) => {
                    let why = self.end_note.lock().map(|n| n.clone()).unwrap_or_default();
                    return Err(format!(
                        "{}: no recorded step {step} of episode index {index} ({why})",
                        self.path.display()
                    ));
                }
            }
        }
    }

    fn publish(&self, s: &EnvStep, out: &mut StepOutputs<'_>) -> Result<(), String> {
        let obs = slot(&mut out.obs, "observation")?;
        obs.copy_from(&s.obs);
        // The frame is "captured" now: downstream latencies are measured from the replay.
        obs.t_capture_ns = th_types::clock::now_ns();
        if let (Some(g), Some(dst)) = (&s.gt, out.gt.as_deref_mut()) {
            dst.episode = g.episode;
            dst.step = g.step;
            dst.width = g.width;
            dst.height = g.height;
            let p = g.pixels().min(th_types::MAX_PIXELS);
            dst.instance[..p].copy_from_slice(&g.instance[..p]);
            dst.class[..p].copy_from_slice(&g.class[..p]);
        }
        if let (Some(e), Some(dst)) = (&s.end, out.end.as_deref_mut()) {
            *dst = **e;
        }
        *slot(&mut out.status, "env status")? = *s.status;
        Ok(())
    }
}

/// Whether a log holds what a replay needs (every environment stream, on every step).
pub fn check_replayable(info: &super::writer::RunInfo, path: &Path) -> Result<(), LogError> {
    let need = "obs, camera, depth, gt, status and end";
    if info.subsample > 1 {
        return Err(LogError::Missing {
            path: path.to_path_buf(),
            what: format!(
                "frame for most steps (recorded every {}th step, --record-subsample)",
                info.subsample
            ),
            need: "every step (--record-subsample 1)",
        });
    }
    for t in Topic::ALL.into_iter().filter(|t| t.is_env_output()) {
        if !info.streams.iter().any(|s| s == t.key()) {
            return Err(LogError::Missing {
                path: path.to_path_buf(),
                what: format!("`{}` stream", t.key()),
                need,
            });
        }
    }
    Ok(())
}

impl StageLogic for ReplayEnv {
    fn stage(&self) -> StageId {
        StageId::Environment
    }

    fn reset(&mut self, cmd: &Command, out: &mut StepOutputs<'_>) -> Result<(), String> {
        let s = self.seek(cmd.episode_index, 0)?;
        self.publish(&s, out)
    }

    fn step(
        &mut self,
        cmd: &Command,
        _inp: &StepInputs<'_>,
        out: &mut StepOutputs<'_>,
    ) -> Result<(), String> {
        if cmd.replay != 0 {
            return Ok(());
        }
        let s = self.seek(cmd.episode_index, cmd.cmd.step + 1)?;
        self.publish(&s, out)
    }
}
