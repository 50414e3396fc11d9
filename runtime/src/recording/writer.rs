//! The log writer: a thread that owns the MCAP file, so that compression and disk writes never
//! run on the scheduler's step path. The scheduler hands it copies of the messages; completed
//! chunks are flushed to the file as they fill and at least every [`FLUSH_EVERY`], so a run
//! killed with SIGKILL leaves a file readable up to its last complete chunk.

use super::error::LogError;
use super::foxglove::{draw_map, raw_image_descriptor, RawImage};
use super::layout::{Logged, Topic, HEADER_LEN, OBS_HEADER, PROFILE, RAW_ENCODING};
use crossbeam_channel::{bounded, Receiver, Sender};
use prost::Message as _;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use th_types::{LongTermGoal, MapView, Observation};

/// Longest time a finished message waits in memory before its chunk goes to the file.
pub const FLUSH_EVERY: Duration = Duration::from_secs(2);
/// Messages the scheduler may have queued for the writer before it blocks (lockstep) or drops
/// and counts (realtime).
const QUEUE: usize = 96;

/// Chunk compression of a log.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LogCompression {
    Zstd,
    Lz4,
    None,
}

impl std::str::FromStr for LogCompression {
    type Err = LogError;
    fn from_str(s: &str) -> Result<Self, LogError> {
        match s {
            "zstd" => Ok(LogCompression::Zstd),
            "lz4" => Ok(LogCompression::Lz4),
            "none" => Ok(LogCompression::None),
            _ => Err(LogError::Options(format!(
                "compression `{s}`: use zstd, lz4 or none"
            ))),
        }
    }
}

/// What `--record` writes.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordOptions {
    pub path: PathBuf,
    pub topics: BTreeSet<Topic>,
    /// Draw the map picture (`/map/semantic`) every this many map views; 0 = never.
    pub map_image_every: u32,
    /// Record the large streams (observation, images, ground truth, segmentation, map) only on
    /// steps divisible by this (1 = every step). A subsampled log can be viewed, not replayed.
    pub subsample: u32,
    pub compression: LogCompression,
    /// Uncompressed chunk size, MiB.
    pub chunk_mib: u32,
    /// Replace an existing file (otherwise an existing file is an error).
    pub overwrite: bool,
}

impl RecordOptions {
    /// Every stream, the map picture on every step, zstd chunks of 4 MiB.
    pub fn new(path: impl Into<PathBuf>) -> Self {
        RecordOptions {
            path: path.into(),
            topics: Topic::ALL.into_iter().collect(),
            map_image_every: 1,
            subsample: 1,
            compression: LogCompression::Zstd,
            chunk_mib: 4,
            overwrite: false,
        }
    }

    /// `--record-streams`: a comma-separated list of stream keys (`all` for every stream).
    pub fn set_streams(&mut self, list: &str) -> Result<(), LogError> {
        if list.trim() == "all" {
            self.topics = Topic::ALL.into_iter().collect();
            return Ok(());
        }
        let mut t = BTreeSet::from([Topic::Run, Topic::Episode]);
        for k in list.split(',').map(str::trim).filter(|k| !k.is_empty()) {
            let topic = Topic::from_key(k).ok_or_else(|| {
                let keys: Vec<_> = Topic::ALL.iter().map(|t| t.key()).collect();
                LogError::Options(format!("unknown stream `{k}`; streams: all, {}", keys.join(", ")))
            })?;
            t.insert(topic);
        }
        self.topics = t;
        Ok(())
    }
}

/// The first message of every log (`/th/run`, JSON).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunInfo {
    pub format: u32,
    /// The trihelper build that recorded it.
    pub build: String,
    /// `lockstep` or `realtime`.
    pub mode: String,
    pub step_period_ms: f64,
    /// The run's config (TOML) for real stages; empty for synthetic ones.
    pub config: String,
    /// Episode indices the run was asked for, in order.
    pub episodes: Vec<usize>,
    pub streams: Vec<String>,
    pub compression: LogCompression,
    pub map_image_every: u32,
    /// See [`RecordOptions::subsample`].
    #[serde(default = "one")]
    pub subsample: u32,
}

fn one() -> u32 {
    1
}

/// A message for the writer thread (its buffer goes back to the pool once written).
pub struct Job {
    pub topic: Topic,
    pub log_time: u64,
    pub publish_time: u64,
    /// [`MsgHeader`] + canonical body (raw topics) or the JSON text.
    pub data: Vec<u8>,
}

/// What the scheduler sends the writer thread.
enum ToWriter {
    Job(Job),
    /// Put everything queued so far into the file.
    Flush,
}

/// What the writer thread did.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct LogSummary {
    pub path: PathBuf,
    pub bytes: u64,
    pub messages: BTreeMap<String, u64>,
    /// Messages dropped because the writer fell behind (realtime only; lockstep waits).
    pub dropped: u64,
    /// Scheduler time per stage report spent reading and copying that stage's outputs, µs.
    #[serde(default)]
    pub capture_p50_us: f64,
    #[serde(default)]
    pub capture_p99_us: f64,
    #[serde(default)]
    pub capture_max_us: f64,
}

/// The scheduler's handle on the writer thread.
pub struct LogWriter {
    tx: Option<Sender<ToWriter>>,
    pool: Receiver<Vec<u8>>,
    handle: Option<std::thread::JoinHandle<Result<LogSummary, LogError>>>,
    /// Lockstep: wait for the writer when its queue is full; realtime: drop and count.
    blocking: bool,
    dropped: u64,
    failed: Arc<Mutex<Option<String>>>,
}

impl LogWriter {
    /// Creates the file and starts the writer thread; the first message is `info`.
    pub fn start(opts: &RecordOptions, info: &RunInfo, blocking: bool) -> Result<LogWriter, LogError> {
        let path = opts.path.clone();
        if path.exists() && !opts.overwrite {
            return Err(LogError::Options(format!(
                "{} exists; choose another path or remove it (a log is never appended to)",
                path.display()
            )));
        }
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|source| LogError::Io {
                what: "create folder",
                path: dir.to_path_buf(),
                source,
            })?;
        }
        let file = std::fs::File::create(&path).map_err(|source| LogError::Io {
            what: "create",
            path: path.clone(),
            source,
        })?;
        let compression = match opts.compression {
            LogCompression::Zstd => Some(mcap::Compression::Zstd),
            LogCompression::Lz4 => Some(mcap::Compression::Lz4),
            LogCompression::None => None,
        };
        let mcap_err = |p: &Path| {
            let p = p.to_path_buf();
            move |source| LogError::Mcap { path: p, source }
        };
        let w = mcap::WriteOptions::new()
            .profile(PROFILE)
            .library(format!("trihelper {}", env!("CARGO_PKG_VERSION")))
            .compression(compression)
            .compression_level(1)
            .chunk_size(Some(opts.chunk_mib.max(1) as u64 * (1 << 20)))
            .create(BufWriter::with_capacity(1 << 20, file))
            .map_err(mcap_err(&path))?;
        let (tx, rx) = bounded::<ToWriter>(QUEUE);
        let (pool_tx, pool) = bounded::<Vec<u8>>(QUEUE);
        let failed = Arc::new(Mutex::new(None));
        let thread = WriterThread {
            w,
            path: path.clone(),
            topics: opts.topics.clone(),
            channels: BTreeMap::new(),
            image_schema: None,
            counts: BTreeMap::new(),
            map_every: opts.map_image_every,
            maps_seen: 0,
            goal: LongTermGoal::new_boxed(),
            map: MapView::new_boxed(),
            obs: Observation::new_boxed(),
            scratch: Vec::new(),
            sequence: 0,
        };
        let info_json = serde_json::to_vec(info).unwrap_or_default();
        let f2 = failed.clone();
        let handle = std::thread::Builder::new()
            .name("th-log-writer".into())
            .spawn(move || {
                lower_priority();
                let r = thread.run(info_json, rx, pool_tx);
                if let Err(e) = &r {
                    if let Ok(mut f) = f2.lock() {
                        *f = Some(e.to_string());
                    }
                }
                r
            })
            .map_err(|source| LogError::Io {
                what: "start the log writer for",
                path: path.clone(),
                source,
            })?;
        Ok(LogWriter {
            tx: Some(tx),
            pool,
            handle: Some(handle),
            blocking,
            dropped: 0,
            failed,
        })
    }

    /// An empty buffer (recycled when possible).
    pub fn buffer(&self) -> Vec<u8> {
        let mut b = self.pool.try_recv().unwrap_or_default();
        b.clear();
        b
    }

    fn send(&mut self, m: ToWriter) {
        let Some(tx) = &self.tx else { return };
        let sent = if self.blocking {
            tx.send(m).is_ok()
        } else {
            tx.try_send(m).is_ok()
        };
        if !sent {
            self.dropped += 1;
        }
    }

    /// Queues a message.
    pub fn submit(&mut self, job: Job) {
        self.send(ToWriter::Job(job));
    }

    /// Asks the writer to put everything queued so far into the file.
    pub fn flush(&mut self) {
        self.send(ToWriter::Flush);
    }

    /// The writer's error, if it stopped.
    pub fn failure(&self) -> Option<String> {
        self.failed.lock().ok().and_then(|f| f.clone())
    }

    /// Writes the summary and closes the file.
    pub fn finish(mut self) -> Result<LogSummary, LogError> {
        drop(self.tx.take());
        let h = self.handle.take();
        let mut s = match h.map(|h| h.join()) {
            Some(Ok(r)) => r?,
            _ => return Err(LogError::Corrupt("the log writer thread panicked".into())),
        };
        s.dropped = self.dropped;
        Ok(s)
    }
}

impl Drop for LogWriter {
    fn drop(&mut self) {
        drop(self.tx.take());
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// Runs the writer at a lower priority than the stages (nice +10 for this thread only).
fn lower_priority() {
    // SAFETY: plain syscalls on the calling thread's id.
    unsafe {
        let tid = libc::syscall(libc::SYS_gettid) as libc::id_t;
        libc::setpriority(libc::PRIO_PROCESS, tid, 10);
    }
}

struct WriterThread {
    w: mcap::Writer<BufWriter<std::fs::File>>,
    path: PathBuf,
    topics: BTreeSet<Topic>,
    channels: BTreeMap<Topic, u16>,
    image_schema: Option<u16>,
    counts: BTreeMap<String, u64>,
    map_every: u32,
    maps_seen: u64,
    goal: Box<LongTermGoal>,
    map: Box<MapView>,
    /// Scratch for splitting an observation into its header and images (not reallocated).
    obs: Box<Observation>,
    scratch: Vec<u8>,
    sequence: u32,
}

impl WriterThread {
    fn err(&self) -> impl FnOnce(mcap::McapError) -> LogError + '_ {
        move |source| LogError::Mcap {
            path: self.path.clone(),
            source,
        }
    }

    fn channel(&mut self, topic: Topic) -> Result<u16, LogError> {
        if let Some(&id) = self.channels.get(&topic) {
            return Ok(id);
        }
        let (schema, encoding) = if topic.is_image() {
            let id = match self.image_schema {
                Some(id) => id,
                None => {
                    let id = self
                        .w
                        .add_schema("foxglove.RawImage", "protobuf", &raw_image_descriptor())
                        .map_err(|source| LogError::Mcap {
                            path: self.path.clone(),
                            source,
                        })?;
                    self.image_schema = Some(id);
                    id
                }
            };
            (id, "protobuf")
        } else if topic.is_json() {
            let id = self
                .w
                .add_schema(topic.schema_name(), "jsonschema", br#"{"type":"object"}"#)
                .map_err(|source| LogError::Mcap {
                    path: self.path.clone(),
                    source,
                })?;
            (id, "json")
        } else {
            let text = format!(
                "{} canonical body after a {HEADER_LEN}-byte header (episode u64, step u32, stage u8, \
                 flags u8, 2 pad), little-endian; see docs/recording.md",
                topic.schema_name()
            );
            let id = self
                .w
                .add_schema(topic.schema_name(), RAW_ENCODING, text.as_bytes())
                .map_err(|source| LogError::Mcap {
                    path: self.path.clone(),
                    source,
                })?;
            (id, RAW_ENCODING)
        };
        let id = self
            .w
            .add_channel(schema, topic.topic(), encoding, &BTreeMap::new())
            .map_err(|source| LogError::Mcap {
                path: self.path.clone(),
                source,
            })?;
        self.channels.insert(topic, id);
        Ok(id)
    }

    fn put(&mut self, topic: Topic, log_time: u64, publish_time: u64, data: &[u8]) -> Result<(), LogError> {
        if !self.topics.contains(&topic) {
            return Ok(());
        }
        let channel_id = self.channel(topic)?;
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: self.sequence,
            log_time,
            publish_time,
        };
        self.w.write_to_known_channel(&header, data).map_err(self.err())?;
        *self.counts.entry(topic.topic().to_string()).or_insert(0) += 1;
        Ok(())
    }

    /// Writes `px` (`w x h`, `bpp` bytes per pixel) as a RawImage of `encoding` on `topic`.
    fn image(
        &mut self,
        topic: Topic,
        t: u64,
        (w, h, bpp): (u32, u32, u32),
        encoding: &str,
        px: &[u8],
    ) -> Result<(), LogError> {
        if !self.topics.contains(&topic) {
            return Ok(());
        }
        let frame = if topic == Topic::MapImage { "map" } else { "camera" };
        let img = RawImage::new(t, frame, w, h, encoding, bpp, px.to_vec());
        self.scratch.clear();
        img.encode(&mut self.scratch)
            .map_err(|e| LogError::Corrupt(format!("encode image: {e}")))?;
        let data = std::mem::take(&mut self.scratch);
        let r = self.put(topic, t, t, &data);
        self.scratch = data;
        r
    }

    fn write(&mut self, job: &Job) -> Result<(), LogError> {
        self.sequence = self.sequence.wrapping_add(1);
        let t = job.log_time;
        match job.topic {
            Topic::Obs => {
                // The observation's header goes to /th/obs, its images to the camera channels.
                let body = job.data.get(HEADER_LEN..).unwrap_or_default();
                let obs = &mut self.obs;
                obs.decode(body)?;
                let (w, h) = (obs.camera.width, obs.camera.height);
                let p = obs.pixels();
                let meta = &job.data[..HEADER_LEN + OBS_HEADER];
                self.put(Topic::Obs, t, job.publish_time, meta)?;
                let rgb = &body[OBS_HEADER..OBS_HEADER + p * 3];
                self.image(Topic::Camera, job.publish_time, (w, h, 3), "rgb8", rgb)?;
                let depth = &body[OBS_HEADER + p * 3..];
                self.image(Topic::Depth, job.publish_time, (w, h, 4), "32FC1", depth)?;
            }
            Topic::Goal => {
                self.put(Topic::Goal, t, job.publish_time, &job.data)?;
                let body = job.data.get(HEADER_LEN..).unwrap_or_default();
                // A goal that does not decode is still logged; only the picture lacks it.
                let _ = self.goal.decode(body);
            }
            Topic::Map => {
                self.put(Topic::Map, t, job.publish_time, &job.data)?;
                let every = self.map_every as u64;
                self.maps_seen += 1;
                if every > 0
                    && (self.maps_seen - 1).is_multiple_of(every)
                    && self.topics.contains(&Topic::MapImage)
                {
                    let body = job.data.get(HEADER_LEN..).unwrap_or_default();
                    self.map.decode(body)?;
                    let mut px = std::mem::take(&mut self.scratch);
                    let s = draw_map(&self.map, Some(&self.goal), &mut px);
                    let r = self.image(Topic::MapImage, t, (s, s, 3), "rgb8", &px);
                    self.scratch = px;
                    r?;
                }
            }
            other => self.put(other, t, job.publish_time, &job.data)?,
        }
        Ok(())
    }

    fn run(
        mut self,
        info: Vec<u8>,
        rx: Receiver<ToWriter>,
        pool: Sender<Vec<u8>>,
    ) -> Result<LogSummary, LogError> {
        let now = th_types::clock::now_ns();
        self.put(Topic::Run, now, now, &info)?;
        self.w.flush().map_err(self.err())?;
        let mut last_flush = Instant::now();
        loop {
            let mut flush = false;
            match rx.recv_timeout(FLUSH_EVERY) {
                Ok(ToWriter::Job(job)) => {
                    self.write(&job)?;
                    let _ = pool.try_send(job.data);
                }
                Ok(ToWriter::Flush) => flush = true,
                Err(crossbeam_channel::RecvTimeoutError::Timeout) => {}
                Err(crossbeam_channel::RecvTimeoutError::Disconnected) => break,
            }
            flush |= last_flush.elapsed() >= FLUSH_EVERY;
            if flush {
                self.w.flush().map_err(self.err())?;
                last_flush = Instant::now();
            }
        }
        self.w.finish().map_err(self.err())?;
        let mut inner = self.w.into_inner();
        inner.flush().map_err(|source| LogError::Io {
            what: "write",
            path: self.path.clone(),
            source,
        })?;
        let bytes = std::fs::metadata(&self.path).map(|m| m.len()).unwrap_or(0);
        Ok(LogSummary {
            path: self.path.clone(),
            bytes,
            messages: self.counts.clone(),
            ..Default::default()
        })
    }
}
