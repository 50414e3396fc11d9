//! [`MultiProcessRunner`]: the multi-process runtime behind the evaluation harness's
//! [`EpisodeRunner`] interface (the same one the in-process runners implement).

use super::options::{KillAt, RunOptions, Schedule, StageSet};
use super::report::DeadlineReport;
use super::run_multi_process;
use crate::config::AppConfig;
use crate::episode::{EpisodeRunner, RunError};
use crate::ipc::domain::unique_prefix;
use crate::record::EpisodeRecord;
use std::path::PathBuf;

/// Runs episodes with every stage in its own process (`trihelper stage ...` children of the
/// current executable, which must be the `trihelper` binary).
pub struct MultiProcessRunner {
    cfg_text: String,
    /// The same config with `render_rgb = "always"`, for recorded runs (the log has the camera).
    cfg_text_rgb: String,
    schedule: Schedule,
    exe: PathBuf,
    num_episodes: usize,
    /// Deadline report of the last `run`.
    pub last_report: Option<DeadlineReport>,
    /// Record each `run` to this file (the n-th later run to `STEM-n.mcap`).
    pub record: Option<crate::recording::RecordOptions>,
    /// What each recorded `run` wrote.
    pub recorded: Vec<crate::recording::LogSummary>,
    /// Keep each step's latency (`step_times_ms`, accumulated over runs).
    pub keep_step_times: bool,
    pub step_times_ms: Vec<f32>,
    /// Stages to SIGKILL during each `run` (fault-injection tests; empty otherwise).
    pub kills: Vec<KillAt>,
    runs: usize,
}

impl MultiProcessRunner {
    /// Uses the current executable as the stage binary.
    pub fn new(cfg: &AppConfig) -> Result<MultiProcessRunner, RunError> {
        let exe = std::env::current_exe().map_err(|e| RunError::Runtime(format!("current_exe: {e}")))?;
        Self::with_exe(cfg, exe)
    }

    /// Uses `exe` (a `trihelper` binary) for the stage processes.
    pub fn with_exe(cfg: &AppConfig, exe: PathBuf) -> Result<MultiProcessRunner, RunError> {
        let schedule = Schedule::from_config(cfg).map_err(RunError::Runtime)?;
        let num_episodes = crate::stages::build_world(cfg)?.num_episodes();
        let mut with_rgb = cfg.clone();
        with_rgb.runtime.render_rgb = crate::config::RenderRgb::Always;
        Ok(MultiProcessRunner {
            cfg_text: cfg.to_toml_string(),
            cfg_text_rgb: with_rgb.to_toml_string(),
            schedule,
            exe,
            num_episodes,
            last_report: None,
            record: None,
            recorded: Vec::new(),
            keep_step_times: false,
            step_times_ms: Vec::new(),
            kills: Vec::new(),
            runs: 0,
        })
    }
}

impl EpisodeRunner for MultiProcessRunner {
    fn num_episodes(&self) -> usize {
        self.num_episodes
    }

    fn run(
        &mut self,
        indices: &[usize],
        on_done: &mut dyn FnMut(EpisodeRecord) -> Result<(), RunError>,
    ) -> Result<(), RunError> {
        let prefix = unique_prefix();
        let path = std::env::temp_dir().join(format!("{prefix}config.toml"));
        let text = if self.record.is_some() {
            &self.cfg_text_rgb
        } else {
            &self.cfg_text
        };
        std::fs::write(&path, text)
            .map_err(|e| RunError::Runtime(format!("write {}: {e}", path.display())))?;
        let opts = RunOptions {
            prefix: Some(prefix),
            exe: self.exe.clone(),
            stages: StageSet::Real { config: path.clone() },
            schedule: self.schedule.clone(),
            episodes: indices.to_vec(),
            faults: Vec::new(),
            kills: self.kills.clone(),
            chaos: Default::default(),
            report_path: None,
            record: self.record.clone().map(|mut r| {
                if self.runs > 0 {
                    let stem = r
                        .path
                        .file_stem()
                        .unwrap_or_default()
                        .to_string_lossy()
                        .into_owned();
                    r.path.set_file_name(format!("{stem}-{}.mcap", self.runs));
                }
                r
            }),
            env_replay: None,
            keep_step_times: self.keep_step_times,
        };
        self.runs += 1;
        let mut sink_err = None;
        // A sink error (e.g. the results file cannot be written) stops the run at once: the
        // episodes after it would be lost anyway.
        let r = run_multi_process(&opts, &mut |rec| match on_done(rec) {
            Ok(()) => std::ops::ControlFlow::Continue(()),
            Err(e) => {
                sink_err = Some(e);
                std::ops::ControlFlow::Break(())
            }
        });
        let _ = std::fs::remove_file(&path);
        if let Some(e) = sink_err {
            return Err(e);
        }
        let report = r.map_err(|e| RunError::Runtime(e.to_string()))?;
        self.recorded.extend(report.recording.clone());
        self.step_times_ms.extend_from_slice(&report.step_times_ms);
        self.last_report = Some(report);
        Ok(())
    }
}
