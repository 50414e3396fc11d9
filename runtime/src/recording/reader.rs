//! Reading a log back: streaming (memory bounded by one chunk), tolerant of a file cut short by
//! a crash (it ends at the last complete chunk and says so), strict about foreign files and
//! message versions.

use super::error::LogError;
use super::foxglove::RawImage;
use super::layout::{MsgHeader, Topic, FORMAT_VERSION, RAW_ENCODING};
use super::writer::RunInfo;
use prost::Message as _;
use std::collections::{BTreeMap, BTreeSet};
use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};

const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// One logical message of a log.
#[derive(Debug, Clone)]
pub struct LogMsg {
    pub topic: Topic,
    /// Zero for JSON topics.
    pub header: MsgHeader,
    pub log_time: u64,
    /// Canonical body (an observation with its images appended when the log has them), or the
    /// JSON text, or the encoded RawImage of `/map/semantic`.
    pub body: Vec<u8>,
    /// For observations: whether the images were recorded (a replay needs them).
    pub complete: bool,
}

impl LogMsg {
    pub fn json(&self) -> Option<serde_json::Value> {
        if !self.topic.is_json() {
            return None;
        }
        serde_json::from_slice(&self.body).ok()
    }
}

/// A streaming reader of one log.
pub struct LogReader {
    path: PathBuf,
    inner: mcap::io::MessageReader<BufReader<std::fs::File>>,
    pub info: RunInfo,
    peeked: Option<mcap::Message<'static>>,
    checked: BTreeSet<u16>,
    /// Set when the file ended before its summary (a crashed or killed recorder): what was read.
    pub truncated: Option<String>,
    pub messages: u64,
    /// Whether the file ends with the MCAP magic (a recording that was closed properly).
    finished: bool,
}

fn open_file(path: &Path) -> Result<std::fs::File, LogError> {
    std::fs::File::open(path).map_err(|source| LogError::Io {
        what: "open",
        path: path.to_path_buf(),
        source,
    })
}

impl LogReader {
    /// Opens a log and reads its run information.
    pub fn open(path: &Path) -> Result<LogReader, LogError> {
        let mut f = open_file(path)?;
        let mut magic = [0u8; 8];
        let n = f.read(&mut magic).unwrap_or(0);
        if n < 8 || &magic != MAGIC {
            return Err(LogError::Foreign {
                path: path.to_path_buf(),
                why: "it does not start with the MCAP magic bytes".into(),
            });
        }
        use std::io::{Seek, SeekFrom};
        let mut tail = [0u8; 8];
        let finished = f.seek(SeekFrom::End(-8)).is_ok() && f.read_exact(&mut tail).is_ok() && &tail == MAGIC;
        f.seek(SeekFrom::Start(0)).map_err(|source| LogError::Io {
            what: "read",
            path: path.to_path_buf(),
            source,
        })?;
        let inner = mcap::io::MessageReader::new(BufReader::with_capacity(1 << 20, f));
        let mut r = LogReader {
            path: path.to_path_buf(),
            inner,
            info: RunInfo {
                format: 0,
                build: String::new(),
                mode: String::new(),
                step_period_ms: 0.0,
                config: String::new(),
                episodes: Vec::new(),
                streams: Vec::new(),
                compression: super::writer::LogCompression::None,
                map_image_every: 0,
                subsample: 1,
            },
            peeked: None,
            checked: BTreeSet::new(),
            truncated: None,
            messages: 0,
            finished,
        };
        let first = r.next_raw()?.ok_or_else(|| LogError::Foreign {
            path: path.to_path_buf(),
            why: "it holds no message".into(),
        })?;
        if first.channel.topic != Topic::Run.topic() {
            return Err(LogError::Foreign {
                path: path.to_path_buf(),
                why: format!(
                    "its first channel is {}, not {}",
                    first.channel.topic,
                    Topic::Run.topic()
                ),
            });
        }
        r.info = serde_json::from_slice(&first.data).map_err(|e| LogError::Foreign {
            path: path.to_path_buf(),
            why: format!("its run information does not parse: {e}"),
        })?;
        if r.info.format != FORMAT_VERSION {
            return Err(LogError::Version {
                path: path.to_path_buf(),
                topic: Topic::Run.topic().into(),
                theirs: format!("log format {}", r.info.format),
                ours: format!("log format {FORMAT_VERSION}"),
                build: r.info.build.clone(),
            });
        }
        Ok(r)
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    fn next_raw(&mut self) -> Result<Option<mcap::Message<'static>>, LogError> {
        if let Some(m) = self.peeked.take() {
            return Ok(Some(m));
        }
        if self.truncated.is_some() {
            return Ok(None);
        }
        match self.inner.next() {
            None => Ok(None),
            Some(Ok(m)) => {
                self.messages += 1;
                Ok(Some(m))
            }
            // A file without its closing magic was cut short (a killed recorder): its last
            // chunk may be half written. Everything before it is read.
            Some(Err(e)) if !self.finished || matches!(e, mcap::McapError::UnexpectedEof) => {
                self.truncated = Some(format!(
                    "{} was not closed (the recording was cut short, e.g. killed; {e}): read {} \
                     messages up to the last complete chunk",
                    self.path.display(),
                    self.messages
                ));
                Ok(None)
            }
            Some(Err(source)) => Err(LogError::Mcap {
                path: self.path.clone(),
                source,
            }),
        }
    }

    fn check(&mut self, m: &mcap::Message<'static>, topic: Topic) -> Result<(), LogError> {
        if !self.checked.insert(m.channel.id) {
            return Ok(());
        }
        let theirs = m
            .channel
            .schema
            .as_ref()
            .map(|s| s.name.clone())
            .unwrap_or_default();
        let ours = topic.schema_name();
        if theirs != ours {
            return Err(LogError::Version {
                path: self.path.clone(),
                topic: m.channel.topic.clone(),
                theirs,
                ours: ours.into(),
                build: self.info.build.clone(),
            });
        }
        if !topic.is_json() && !topic.is_image() && m.channel.message_encoding != RAW_ENCODING {
            return Err(LogError::Corrupt(format!(
                "{}: channel {} has message encoding {}, expected {RAW_ENCODING}",
                self.path.display(),
                m.channel.topic,
                m.channel.message_encoding
            )));
        }
        Ok(())
    }

    fn image_data(&self, m: &mcap::Message<'static>) -> Result<Vec<u8>, LogError> {
        RawImage::decode(&*m.data).map(|i| i.data).map_err(|e| {
            LogError::Corrupt(format!(
                "{}: bad image on {}: {e}",
                self.path.display(),
                m.channel.topic
            ))
        })
    }

    /// The next logical message, `None` at the end (see [`LogReader::truncated`]).
    pub fn next_msg(&mut self) -> Result<Option<LogMsg>, LogError> {
        loop {
            let Some(m) = self.next_raw()? else {
                return Ok(None);
            };
            let Some(topic) = Topic::from_topic(&m.channel.topic) else {
                continue;
            };
            self.check(&m, topic)?;
            if topic.is_json() || topic == Topic::MapImage {
                let episode = if topic == Topic::Episode {
                    serde_json::from_slice::<serde_json::Value>(&m.data)
                        .ok()
                        .and_then(|v| v.get("episode").and_then(|e| e.as_u64()))
                        .unwrap_or(0)
                } else {
                    0
                };
                return Ok(Some(LogMsg {
                    topic,
                    header: MsgHeader {
                        episode,
                        ..Default::default()
                    },
                    log_time: m.log_time,
                    body: m.data.into_owned(),
                    complete: true,
                }));
            }
            if matches!(topic, Topic::Camera | Topic::Depth) {
                // Images belong to the observation before them; one on its own is skipped.
                continue;
            }
            let (header, body) = MsgHeader::read(&m.data).map_err(|e| {
                LogError::Corrupt(format!("{}: {} : {e}", self.path.display(), m.channel.topic))
            })?;
            let mut body = body.to_vec();
            let mut complete = true;
            if topic == Topic::Obs {
                let mut got = 0;
                for want in [Topic::Camera, Topic::Depth] {
                    match self.next_raw()? {
                        Some(n) if n.channel.topic == want.topic() && n.sequence == m.sequence => {
                            self.check(&n, want)?;
                            body.extend_from_slice(&self.image_data(&n)?);
                            got += 1;
                        }
                        other => {
                            self.peeked = other;
                            break;
                        }
                    }
                }
                complete = got == 2;
            }
            return Ok(Some(LogMsg {
                topic,
                header,
                log_time: m.log_time,
                body,
                complete,
            }));
        }
    }
}

/// One episode of a log.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct LoggedEpisode {
    /// Index in the world's episode list.
    pub index: usize,
    /// The episode number the messages carry.
    pub episode: u64,
    pub id: String,
    /// Whether it ended in the log (a killed run's last episode did not).
    pub complete: bool,
}

/// What a log holds, from one pass over it.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct LogIndex {
    /// Episodes that started, in order.
    pub episodes: Vec<LoggedEpisode>,
    pub messages: BTreeMap<String, u64>,
    pub truncated: Option<String>,
    /// Observations recorded without their images.
    pub incomplete_obs: u64,
}

/// Reads a whole log once and says what it holds.
pub fn scan(path: &Path) -> Result<(RunInfo, LogIndex), LogError> {
    let mut r = LogReader::open(path)?;
    let mut ix = LogIndex::default();
    while let Some(m) = r.next_msg()? {
        *ix.messages.entry(m.topic.topic().to_string()).or_insert(0) += 1;
        if m.topic == Topic::Obs && !m.complete {
            ix.incomplete_obs += 1;
        }
        if m.topic == Topic::Episode {
            let Some(v) = m.json() else { continue };
            let index = v.get("index").and_then(|i| i.as_u64()).unwrap_or(0) as usize;
            match v.get("event").and_then(|e| e.as_str()) {
                Some("start") => ix.episodes.push(LoggedEpisode {
                    index,
                    episode: m.header.episode,
                    id: v
                        .get("episode_id")
                        .and_then(|i| i.as_str())
                        .unwrap_or("")
                        .to_string(),
                    complete: false,
                }),
                Some("end") => {
                    if let Some(e) = ix.episodes.iter_mut().rev().find(|e| e.index == index) {
                        e.complete = true;
                    }
                }
                _ => {}
            }
        }
    }
    ix.truncated = r.truncated.clone();
    Ok((r.info.clone(), ix))
}
