//! The endpoints' answer cache and call log.
//!
//! The cache keeps one small JSON file per request, named by the SHA-256 of the exact request
//! body (model, temperature, prompt and, for the VLM, the image's data URL). A rerun, a resumed
//! run or a replay that sends the same request gets the same answer without calling the
//! endpoint. Files are written to a temporary name and renamed into place, so concurrent runs
//! (several `eval` jobs sharing one cache folder) never see a torn entry: the last writer of a
//! key wins, and both wrote the answer to the same request.

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::io::Write;
use std::path::{Path, PathBuf};

/// How a run uses the answer cache (`--llm-cache`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CacheMode {
    /// Always ask the endpoint; store nothing.
    Off,
    /// Answer from the cache when it has the request; ask the endpoint otherwise, store nothing.
    Read,
    /// As `read`, and store every new usable answer.
    Readwrite,
}

/// One cached answer.
#[derive(Debug, Serialize, Deserialize)]
struct Entry {
    request: String,
    answer: String,
}

/// The cache folder.
#[derive(Debug, Clone)]
pub struct AnswerCache {
    dir: PathBuf,
    mode: CacheMode,
}

impl AnswerCache {
    /// Opens (creating, in `readwrite` mode) the cache folder.
    pub fn open(dir: &str, mode: CacheMode) -> Result<AnswerCache, String> {
        let dir = PathBuf::from(dir);
        if mode == CacheMode::Readwrite {
            std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
        }
        Ok(AnswerCache { dir, mode })
    }

    pub fn mode(&self) -> CacheMode {
        self.mode
    }

    /// The cache key of a request body: its SHA-256, hex.
    pub fn key(request: &str) -> String {
        format!("{:x}", Sha256::digest(request.as_bytes()))
    }

    fn path(&self, key: &str) -> PathBuf {
        self.dir
            .join(&key[..2.min(key.len())])
            .join(format!("{key}.json"))
    }

    /// The cached answer of `key`, if there is a readable entry for exactly this request.
    pub fn get(&self, key: &str) -> Option<String> {
        if self.mode == CacheMode::Off {
            return None;
        }
        let text = std::fs::read_to_string(self.path(key)).ok()?;
        let e: Entry = serde_json::from_str(&text).ok()?;
        (Self::key(&e.request) == key).then_some(e.answer)
    }

    /// Stores an answer (`readwrite` only); a failure to write is logged, not fatal: the run
    /// goes on, it only loses the reuse.
    pub fn put(&self, key: &str, request: &str, answer: &str) {
        if self.mode != CacheMode::Readwrite {
            return;
        }
        let path = self.path(key);
        let entry = Entry {
            request: request.to_string(),
            answer: answer.to_string(),
        };
        if let Err(e) = write_atomic(&path, &serde_json::to_vec(&entry).unwrap_or_default()) {
            tracing::warn!(path = %path.display(), error = %e, "could not store an endpoint answer");
        }
    }
}

fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent)?;
    }
    let tmp = path.with_extension(format!(
        "{}.{:?}.tmp",
        std::process::id(),
        std::thread::current().id()
    ));
    let r = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_data()?;
        std::fs::rename(&tmp, path)
    })();
    if r.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    r
}

/// One query, as the call log keeps it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CallRecord {
    /// `llm` or `vlm`.
    pub endpoint: String,
    /// First 16 hex digits of the request's cache key.
    pub key: String,
    /// `ok`, `cache_hit`, `timeout`, `http_error`, `connection`, `bad_answer`.
    pub outcome: String,
    /// HTTP requests sent for this query (0 for a cache hit).
    pub attempts: u32,
    /// Wall time of the whole query, retries included, ms.
    pub latency_ms: f64,
    /// Tokens the endpoint reported.
    pub tokens: u64,
}

/// Append-only JSON-lines log of every query (`OUT/endpoint_calls.jsonl` in an eval). Each line
/// is one `write` to a file opened with `O_APPEND`, so the processes and threads of a run can
/// share it.
#[derive(Debug, Clone)]
pub struct CallLog {
    path: PathBuf,
}

impl CallLog {
    pub fn new(path: &str) -> CallLog {
        CallLog {
            path: PathBuf::from(path),
        }
    }

    pub fn append(&self, r: &CallRecord) {
        let mut line = serde_json::to_string(r).unwrap_or_default();
        line.push('\n');
        let res = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&self.path)
            .and_then(|mut f| f.write_all(line.as_bytes()));
        if let Err(e) = res {
            tracing::warn!(path = %self.path.display(), error = %e, "could not log an endpoint call");
        }
    }

    /// Reads a call log; unreadable lines (a torn last line) are skipped.
    pub fn read(path: &Path) -> Vec<CallRecord> {
        std::fs::read_to_string(path)
            .unwrap_or_default()
            .lines()
            .filter_map(|l| serde_json::from_str(l).ok())
            .collect()
    }
}
