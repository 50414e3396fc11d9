//! Comparing two logs stream by stream: Copper's determinism check, record A == record B ==
//! replay(A). Clock readings are not compared; reports, deadline events and the map picture
//! (timing, or derived from other streams) are not either.

use super::error::LogError;
use super::fields::{describe, ignored_ranges};
use super::layout::{MsgHeader, Topic};
use super::reader::{LogMsg, LogReader};
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet, HashMap, VecDeque};
use std::path::Path;
use th_types::StepKind;

/// Streams a comparison looks at.
pub const COMPARED: [Topic; 13] = [
    Topic::Command,
    Topic::Obs,
    Topic::Gt,
    Topic::Status,
    Topic::End,
    Topic::Seg,
    Topic::Map,
    Topic::Goal,
    Topic::Marks,
    Topic::Override,
    Topic::Stats,
    Topic::Action,
    Topic::Episode,
];

/// Where two logs first differ.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Divergence {
    pub episode: u64,
    pub step: u32,
    pub stream: String,
    pub field: String,
    pub detail: String,
}

impl std::fmt::Display for Divergence {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "episode {}, step {}, stream {}, field {}: {}",
            self.episode, self.step, self.stream, self.field, self.detail
        )
    }
}

/// Result of a comparison.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Comparison {
    /// Per stream: messages compared and how many were equal.
    pub compared: BTreeMap<String, (u64, u64)>,
    /// First divergence (exact mode: the comparison stops there).
    pub first: Option<Divergence>,
    /// Whether the comparison was exact (message by message) or by (episode, step) only.
    pub exact: bool,
    pub truncated: Vec<String>,
}

impl Comparison {
    pub fn identical(&self) -> bool {
        self.first.is_none()
    }
}

/// The body with its clock readings zeroed (and, for episode events, only the fields that do
/// not hold timings).
fn masked(m: &LogMsg) -> Vec<u8> {
    if m.topic == Topic::Episode {
        let v = m.json().unwrap_or_default();
        let keep = |v: &serde_json::Value, k: &str| v.get(k).cloned().unwrap_or_default();
        let rec = keep(&v, "record");
        let slim = serde_json::json!({
            "event": keep(&v, "event"), "index": keep(&v, "index"), "episode_id": keep(&v, "episode_id"),
            "metrics": keep(&rec, "metrics"), "stop_reason": keep(&rec, "stop_reason"),
            "actions": keep(&rec, "actions"),
        });
        return serde_json::to_vec(&slim).unwrap_or_default();
    }
    let mut b = m.body.clone();
    for (s, e) in ignored_ranges(m.topic) {
        if e <= b.len() {
            b[s..e].fill(0);
        }
    }
    b
}

fn diverge(a: &LogMsg, b: &LogMsg) -> Divergence {
    let (ma, mb) = (masked(a), masked(b));
    let at = ma
        .iter()
        .zip(&mb)
        .position(|(x, y)| x != y)
        .unwrap_or(ma.len().min(mb.len()));
    let field = if a.topic == Topic::Episode {
        "episode record".to_string()
    } else {
        describe(a.topic, &a.body, at)
    };
    let detail = if ma.len() != mb.len() {
        format!("bodies of {} and {} bytes", ma.len(), mb.len())
    } else if a.topic == Topic::Episode {
        format!(
            "{} vs {}",
            String::from_utf8_lossy(&ma),
            String::from_utf8_lossy(&mb)
        )
    } else {
        format!("byte {at}: {:#04x} vs {:#04x}", ma[at], mb[at])
    };
    Divergence {
        episode: a.header.episode,
        step: a.header.step,
        stream: a.topic.topic().into(),
        field,
        detail,
    }
}

fn next_compared(r: &mut LogReader, only: Option<&BTreeSet<u64>>) -> Result<Option<LogMsg>, LogError> {
    while let Some(m) = r.next_msg()? {
        // Shutdown commands follow whichever episode ran last, which a replay of part of a log
        // does not share.
        let shutdown = m.topic == Topic::Command && m.header.flags == StepKind::Shutdown as u8;
        let wanted = only.is_none_or(|s| s.contains(&m.header.episode));
        if COMPARED.contains(&m.topic) && !shutdown && wanted {
            return Ok(Some(m));
        }
    }
    Ok(None)
}

/// Compares log `a` (the reference) with log `b`. `exact`: message by message in order, stopping
/// at the first difference; otherwise messages are matched by (stream, episode, step) and only
/// counted (for a realtime recording, whose steps a lockstep run cannot reproduce). `only`
/// restricts the comparison to these episode numbers.
pub fn compare_logs(
    a: &Path,
    b: &Path,
    exact: bool,
    only: Option<&BTreeSet<u64>>,
) -> Result<Comparison, LogError> {
    let mut ra = LogReader::open(a)?;
    let mut rb = LogReader::open(b)?;
    let mut out = Comparison {
        exact,
        ..Default::default()
    };
    if exact {
        let mut qa: HashMap<Topic, VecDeque<LogMsg>> = HashMap::new();
        let mut qb: HashMap<Topic, VecDeque<LogMsg>> = HashMap::new();
        let (mut done_a, mut done_b) = (false, false);
        while !(done_a && done_b) {
            for (r, q, done) in [(&mut ra, &mut qa, &mut done_a), (&mut rb, &mut qb, &mut done_b)] {
                if *done {
                    continue;
                }
                match next_compared(r, only)? {
                    None => *done = true,
                    Some(m) => q.entry(m.topic).or_default().push_back(m),
                }
            }
            for t in COMPARED {
                while let (Some(x), Some(y)) = (
                    qa.get(&t).and_then(|q| q.front()),
                    qb.get(&t).and_then(|q| q.front()),
                ) {
                    let c = out.compared.entry(t.topic().to_string()).or_insert((0, 0));
                    c.0 += 1;
                    if masked(x) == masked(y) {
                        c.1 += 1;
                    } else {
                        out.first = Some(diverge(x, y));
                        out.truncated = [ra.truncated.clone(), rb.truncated.clone()]
                            .into_iter()
                            .flatten()
                            .collect();
                        return Ok(out);
                    }
                    for q in [&mut qa, &mut qb] {
                        if let Some(q) = q.get_mut(&t) {
                            q.pop_front();
                        }
                    }
                }
            }
        }
        // Whatever is left on one side only: the logs have different lengths.
        for t in COMPARED {
            let (na, nb) = (
                qa.get(&t).map_or(0, |q| q.len()),
                qb.get(&t).map_or(0, |q| q.len()),
            );
            if na != nb {
                let m = qa
                    .get(&t)
                    .and_then(|q| q.front())
                    .or_else(|| qb.get(&t).and_then(|q| q.front()));
                let h = m.map(|m| m.header).unwrap_or_default();
                out.first = Some(Divergence {
                    episode: h.episode,
                    step: h.step,
                    stream: t.topic().into(),
                    field: "message count".into(),
                    detail: format!(
                        "{na} more message(s) in {}, {nb} more in {}",
                        a.display(),
                        b.display()
                    ),
                });
                break;
            }
        }
    } else {
        let key = |m: &LogMsg| (m.topic, m.header.episode, m.header.step, m.header.stage);
        let mut want: HashMap<(Topic, u64, u32, u8), (u32, MsgHeader)> = HashMap::new();
        while let Some(m) = next_compared(&mut ra, only)? {
            want.insert(key(&m), (crc32fast::hash(&masked(&m)), m.header));
        }
        while let Some(m) = next_compared(&mut rb, only)? {
            if let Some((crc, _)) = want.remove(&key(&m)) {
                let c = out.compared.entry(m.topic.topic().to_string()).or_insert((0, 0));
                c.0 += 1;
                if crc == crc32fast::hash(&masked(&m)) {
                    c.1 += 1;
                }
            }
        }
    }
    out.truncated = [ra.truncated.clone(), rb.truncated.clone()]
        .into_iter()
        .flatten()
        .collect();
    Ok(out)
}
