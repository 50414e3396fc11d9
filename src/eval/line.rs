//! One line of `episodes.jsonl`, and the crash-safe append-only file that holds them.

use super::analysis::{LineAnalysis, LookAlikes};
use super::failure::{classify, FailureClass};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use trihelper_runtime::config::EvalConfig;
use trihelper_runtime::latency::LatencyHistogram;
use trihelper_runtime::record::{EpisodeRecord, StopReason};

/// One finished episode as stored in `episodes.jsonl`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeLine {
    /// Index in the episode list (the shard rule uses it).
    pub index: usize,
    pub id: String,
    pub scene_seed: u64,
    pub category: String,
    pub success: bool,
    pub spl: f32,
    pub soft_spl: f32,
    /// Distance to the nearest goal viewpoint at the end, metres (`null` if unreachable).
    pub dtg: Option<f32>,
    pub steps: u32,
    pub path_length: f32,
    pub failure: FailureClass,
    pub stop_reason: StopReason,
    pub steps_without_progress: u32,
    /// Helper activations (counter name → count).
    pub helpers: BTreeMap<String, u64>,
    /// Deadline misses per stage.
    pub deadline_misses: BTreeMap<String, u32>,
    /// Per-stage latency histograms of this episode.
    pub latency: BTreeMap<String, LatencyHistogram>,
    /// Failure analysis: ground truth at the end (docs/eval.md "Failure analysis").
    #[serde(default)]
    pub analysis: LineAnalysis,
    /// Ground-truth positions (world frame), for the pictures.
    pub trajectory: Vec<[f32; 2]>,
    /// The agent's actions, one letter per step (`actions_text`), so that two runs that differ
    /// only in their turns give different lines. Empty in lines written before it existed.
    #[serde(default)]
    pub actions: String,
}

/// One letter per habitat action id: `S`top, `F`orward, `L`eft, `R`ight, look `U`p, look
/// `D`own; `?` for an id outside habitat's six.
pub fn actions_text(ids: &[u8]) -> String {
    ids.iter()
        .map(|&a| match th_types::Action::from_u8(a) {
            Some(th_types::Action::Stop) => 'S',
            Some(th_types::Action::MoveForward) => 'F',
            Some(th_types::Action::TurnLeft) => 'L',
            Some(th_types::Action::TurnRight) => 'R',
            Some(th_types::Action::LookUp) => 'U',
            Some(th_types::Action::LookDown) => 'D',
            None => '?',
        })
        .collect()
}

fn finite(x: f32) -> f32 {
    if x.is_finite() {
        x
    } else {
        0.0
    }
}

impl EpisodeLine {
    pub fn from_record(rec: &EpisodeRecord, cfg: &EvalConfig, looks: &LookAlikes) -> EpisodeLine {
        let m = &rec.metrics;
        let goal = th_types::Category::from_name(&rec.category);
        let analysis = LineAnalysis::new(&rec.analysis, goal, m.stop_called, looks, cfg);
        EpisodeLine {
            index: rec.index,
            id: rec.episode_id.clone(),
            scene_seed: rec.scene_seed,
            category: rec.category.clone(),
            success: m.success,
            spl: finite(m.spl),
            soft_spl: finite(m.soft_spl),
            dtg: m.dtg.is_finite().then_some(m.dtg),
            steps: m.steps,
            path_length: finite(m.path_length),
            failure: classify(rec, cfg),
            stop_reason: rec.stop_reason,
            steps_without_progress: rec.steps_without_progress,
            helpers: rec.helpers.clone(),
            deadline_misses: rec.deadline_misses.clone(),
            latency: rec.latency.clone(),
            analysis,
            trajectory: rec.trajectory.clone(),
            actions: actions_text(&rec.actions),
        }
    }
}

/// What to do about an I/O error on `path` in an output folder (empty when nothing specific).
pub fn storage_hint(e: &std::io::Error, path: &Path) -> String {
    let dir = if path.is_dir() {
        path
    } else {
        path.parent().unwrap_or(path)
    };
    let dir = dir.display();
    match e.kind() {
        std::io::ErrorKind::StorageFull | std::io::ErrorKind::QuotaExceeded => format!(
            "; the disk holding {dir} is full: free space (or use another --out) and rerun the same \
             command to resume; the episodes already in {EPISODES} are kept"
        ),
        std::io::ErrorKind::ReadOnlyFilesystem => {
            format!("; {dir} is on a read-only file system: use another --out")
        }
        std::io::ErrorKind::PermissionDenied => {
            format!("; {dir} is not writable by this user: fix its permissions or use another --out")
        }
        _ => String::new(),
    }
}

const EPISODES: &str = "episodes.jsonl";

/// Writes `text` to `path` through a temporary file in the same folder and a rename, so that a
/// crash (or SIGKILL) leaves either the old file or the new one, never a torn one.
pub fn write_atomic(path: &Path, text: &[u8]) -> std::io::Result<()> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
    let r = (|| {
        let mut f = File::create(&tmp)?;
        f.write_all(text)?;
        f.sync_data()?;
        std::fs::rename(&tmp, path)
    })();
    if r.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    r
}

/// Why the results file could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum ResultsError {
    #[error("cannot {what} {}: {source}{}", path.display(), storage_hint(source, path))]
    Io {
        what: &'static str,
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path} line {line} is not an episode record ({message}); fix or delete that line")]
    Corrupt {
        path: PathBuf,
        line: usize,
        message: String,
    },
}

fn io_err<'a>(what: &'static str, path: &'a Path) -> impl FnOnce(std::io::Error) -> ResultsError + 'a {
    move |source| ResultsError::Io {
        what,
        path: path.to_path_buf(),
        source,
    }
}

/// Reads finished episodes. A torn last line (a run killed mid-write) is tolerated and cut off;
/// a bad line anywhere else is an error. Returns the lines and the byte length of the good part.
pub fn read_lines(path: &Path) -> Result<(Vec<EpisodeLine>, u64), ResultsError> {
    let f = match File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok((Vec::new(), 0)),
        Err(e) => return Err(io_err("open", path)(e)),
    };
    let mut lines = Vec::new();
    let mut good: u64 = 0;
    let mut reader = BufReader::new(f);
    let mut buf = String::new();
    let mut n = 0;
    loop {
        buf.clear();
        let read = reader.read_line(&mut buf).map_err(io_err("read", path))?;
        if read == 0 {
            break;
        }
        n += 1;
        let complete = buf.ends_with('\n');
        let text = buf.trim();
        if text.is_empty() {
            good += read as u64;
            continue;
        }
        match serde_json::from_str::<EpisodeLine>(text) {
            Ok(l) if complete => {
                lines.push(l);
                good += read as u64;
            }
            Ok(_) => {
                tracing::warn!(
                    line = n,
                    "last line of {} has no newline: dropped",
                    path.display()
                );
                break;
            }
            Err(e) => {
                // Only the very last line may be torn.
                let mut rest = String::new();
                reader.read_line(&mut rest).map_err(io_err("read", path))?;
                if rest.is_empty() {
                    tracing::warn!(line = n, "torn last line in {}: dropped", path.display());
                    break;
                }
                return Err(ResultsError::Corrupt {
                    path: path.to_path_buf(),
                    line: n,
                    message: e.to_string(),
                });
            }
        }
    }
    Ok((lines, good))
}

/// Append-only results file; each line is flushed and fsync'ed before `append` returns.
pub struct ResultsFile {
    path: PathBuf,
    file: File,
}

impl ResultsFile {
    /// Opens (creating) `path`, first cutting off a torn last line at `good_len`.
    pub fn open(path: &Path, good_len: u64) -> Result<ResultsFile, ResultsError> {
        let file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .map_err(io_err("open", path))?;
        let len = file.metadata().map_err(io_err("stat", path))?.len();
        if len > good_len {
            file.set_len(good_len).map_err(io_err("truncate", path))?;
        }
        Ok(ResultsFile {
            path: path.to_path_buf(),
            file,
        })
    }

    /// Appends one line and syncs it. On a failed write (a full disk) the partial line is cut
    /// off again, so the file keeps exactly the episodes written before.
    pub fn append(&mut self, line: &EpisodeLine) -> Result<(), ResultsError> {
        let mut text = serde_json::to_string(line).map_err(|e| ResultsError::Io {
            what: "encode a line for",
            path: self.path.clone(),
            source: std::io::Error::other(e),
        })?;
        text.push('\n');
        let before = self.file.metadata().map_err(io_err("stat", &self.path))?.len();
        let r = self
            .file
            .write_all(text.as_bytes())
            .map_err(io_err("write", &self.path))
            .and_then(|()| self.file.sync_data().map_err(io_err("sync", &self.path)));
        if r.is_err() {
            let _ = self.file.set_len(before);
            let _ = self.file.sync_data();
        }
        r
    }
}
