//! What a recorded message holds: the channels of a log, the 16-byte message header, and the
//! canonical body of each payload type (its fixed header plus only the used part of its arrays,
//! so a 320×240 frame does not carry 640×480 bytes).

use super::error::LogError;
use crate::ipc::control::{Command, EnvStatus};
use crate::ipc::topic::Pod;
use crate::messages::{EpisodeEnd, FalseTargetMarks, PlannerOverride, PolicyStats};
use std::mem::{offset_of, size_of};
use th_types::{
    ActionMsg, Detection, GtFrame, LongTermGoal, MapView, Observation, Segmentation, StageReport,
    MAX_DETECTIONS, MAX_PIXELS, WINDOW_SIZE,
};

/// Version of the log layout (header and canonical bodies); a reader refuses other versions.
pub const FORMAT_VERSION: u32 = 1;
/// MCAP profile of the project's logs.
pub const PROFILE: &str = "trihelper";
/// Message encoding of the raw channels: [`MsgHeader`] then the canonical body, little-endian.
pub const RAW_ENCODING: &str = "x-trihelper-raw";

/// The channels of a log.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Topic {
    /// JSON: what was recorded, by which build, in which mode, with which config.
    Run,
    /// JSON: episode start and end (with the finished episode's record).
    Episode,
    /// Scheduler → stage commands.
    Command,
    /// Stage → scheduler reports.
    Report,
    /// JSON: deadline misses as the scheduler counted them.
    Deadline,
    /// Observation without its images (pose, tilt, goal, intrinsics).
    Obs,
    /// The observation's RGB image (foxglove.RawImage, rgb8).
    Camera,
    /// The observation's depth image (foxglove.RawImage, 32FC1, metres, 0 = no reading).
    Depth,
    Gt,
    Status,
    End,
    Seg,
    Map,
    /// The map view as a picture (foxglove.RawImage, rgb8): obstacles, explored area,
    /// categories, the agent's path and the long-term goal.
    MapImage,
    Goal,
    Marks,
    Override,
    Stats,
    Action,
}

impl Topic {
    pub const ALL: [Topic; 19] = [
        Topic::Run,
        Topic::Episode,
        Topic::Command,
        Topic::Report,
        Topic::Deadline,
        Topic::Obs,
        Topic::Camera,
        Topic::Depth,
        Topic::Gt,
        Topic::Status,
        Topic::End,
        Topic::Seg,
        Topic::Map,
        Topic::MapImage,
        Topic::Goal,
        Topic::Marks,
        Topic::Override,
        Topic::Stats,
        Topic::Action,
    ];

    /// MCAP topic name.
    pub fn topic(self) -> &'static str {
        match self {
            Topic::Run => "/th/run",
            Topic::Episode => "/th/episode",
            Topic::Command => "/th/command",
            Topic::Report => "/th/report",
            Topic::Deadline => "/th/deadline",
            Topic::Obs => "/th/obs",
            Topic::Camera => "/camera/rgb",
            Topic::Depth => "/camera/depth",
            Topic::Gt => "/th/gt",
            Topic::Status => "/th/env_status",
            Topic::End => "/th/episode_end",
            Topic::Seg => "/th/seg",
            Topic::Map => "/th/map",
            Topic::MapImage => "/map/semantic",
            Topic::Goal => "/th/goal",
            Topic::Marks => "/th/false_target_marks",
            Topic::Override => "/th/planner_override",
            Topic::Stats => "/th/policy_stats",
            Topic::Action => "/th/action",
        }
    }

    /// Short name for `--record-streams`.
    pub fn key(self) -> &'static str {
        match self {
            Topic::Run => "run",
            Topic::Episode => "episode",
            Topic::Command => "command",
            Topic::Report => "report",
            Topic::Deadline => "deadline",
            Topic::Obs => "obs",
            Topic::Camera => "camera",
            Topic::Depth => "depth",
            Topic::Gt => "gt",
            Topic::Status => "status",
            Topic::End => "end",
            Topic::Seg => "seg",
            Topic::Map => "map",
            Topic::MapImage => "map_image",
            Topic::Goal => "goal",
            Topic::Marks => "marks",
            Topic::Override => "override",
            Topic::Stats => "stats",
            Topic::Action => "action",
        }
    }

    pub fn from_topic(t: &str) -> Option<Topic> {
        Topic::ALL.into_iter().find(|x| x.topic() == t)
    }

    pub fn from_key(k: &str) -> Option<Topic> {
        Topic::ALL.into_iter().find(|x| x.key() == k)
    }

    /// Schema name: the payload's versioned type name, or the Foxglove / JSON schema.
    pub fn schema_name(self) -> &'static str {
        match self {
            Topic::Run => "th.RunInfo.v1",
            Topic::Episode => "th.EpisodeEvent.v1",
            Topic::Deadline => "th.MissEvent.v1",
            Topic::Camera | Topic::Depth | Topic::MapImage => "foxglove.RawImage",
            Topic::Command => type_name::<Command>(),
            Topic::Report => type_name::<StageReport>(),
            Topic::Obs => type_name::<Observation>(),
            Topic::Gt => type_name::<GtFrame>(),
            Topic::Status => type_name::<EnvStatus>(),
            Topic::End => type_name::<EpisodeEnd>(),
            Topic::Seg => type_name::<Segmentation>(),
            Topic::Map => type_name::<MapView>(),
            Topic::Goal => type_name::<LongTermGoal>(),
            Topic::Marks => type_name::<FalseTargetMarks>(),
            Topic::Override => type_name::<PlannerOverride>(),
            Topic::Stats => type_name::<PolicyStats>(),
            Topic::Action => type_name::<ActionMsg>(),
        }
    }

    pub fn is_json(self) -> bool {
        matches!(self, Topic::Run | Topic::Episode | Topic::Deadline)
    }

    pub fn is_image(self) -> bool {
        matches!(self, Topic::Camera | Topic::Depth | Topic::MapImage)
    }

    /// The streams `--record-subsample` thins out.
    pub fn is_large(self) -> bool {
        matches!(
            self,
            Topic::Obs | Topic::Camera | Topic::Depth | Topic::Gt | Topic::Seg | Topic::Map | Topic::MapImage
        )
    }

    /// Streams the environment publishes: what a replay serves instead of a world.
    pub fn is_env_output(self) -> bool {
        matches!(
            self,
            Topic::Obs | Topic::Camera | Topic::Depth | Topic::Gt | Topic::Status | Topic::End
        )
    }
}

fn type_name<T: Pod>() -> &'static str {
    // SAFETY: only reads the name given by the type's `#[type_name]` attribute.
    unsafe { <T as iceoryx2::prelude::ZeroCopySend>::type_name() }
}

/// Prefix of every raw message: which episode and step it belongs to and which stage sent it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct MsgHeader {
    pub episode: u64,
    pub step: u32,
    /// Producing stage (`StageId as u8`), or for commands the stage they were sent to.
    pub stage: u8,
    pub flags: u8,
}

pub const HEADER_LEN: usize = 16;

impl MsgHeader {
    pub fn write(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.episode.to_le_bytes());
        out.extend_from_slice(&self.step.to_le_bytes());
        out.push(self.stage);
        out.push(self.flags);
        out.extend_from_slice(&[0, 0]);
    }

    pub fn read(b: &[u8]) -> Result<(MsgHeader, &[u8]), LogError> {
        if b.len() < HEADER_LEN {
            return Err(LogError::Corrupt(format!(
                "message of {} bytes is shorter than its {HEADER_LEN}-byte header",
                b.len()
            )));
        }
        let h = MsgHeader {
            episode: u64::from_le_bytes(b[0..8].try_into().unwrap_or_default()),
            step: u32::from_le_bytes(b[8..12].try_into().unwrap_or_default()),
            stage: b[12],
            flags: b[13],
        };
        Ok((h, &b[HEADER_LEN..]))
    }
}

/// The bytes of a payload.
pub fn bytes_of<T: Pod>(v: &T) -> &[u8] {
    bytemuck::bytes_of(v)
}

/// The bytes of a payload, writable.
pub fn bytes_of_mut<T: Pod>(v: &mut T) -> &mut [u8] {
    bytemuck::bytes_of_mut(v)
}

fn slice_bytes<T: bytemuck::Pod>(s: &[T]) -> &[u8] {
    bytemuck::cast_slice(s)
}

fn slice_bytes_mut<T: bytemuck::Pod>(s: &mut [T]) -> &mut [u8] {
    bytemuck::cast_slice_mut(s)
}

/// A payload type that a log holds as a canonical body.
pub trait Logged: Pod {
    /// Appends the canonical body.
    fn encode(&self, out: &mut Vec<u8>);
    /// Fills `self` from a canonical body; a body that does not fit is an error, never a panic.
    fn decode(&mut self, body: &[u8]) -> Result<(), LogError>;
}

/// Reads `parts` consecutive slices out of `body`, checking the total length.
fn split_exact<'a, const N: usize>(
    body: &'a [u8],
    lens: [usize; N],
    what: &str,
) -> Result<[&'a [u8]; N], LogError> {
    let total: usize = lens.iter().sum();
    if body.len() != total {
        return Err(LogError::Corrupt(format!(
            "{what}: body of {} bytes, its header says {total}",
            body.len()
        )));
    }
    let mut out = [&body[..0]; N];
    let mut at = 0;
    for (i, l) in lens.iter().enumerate() {
        out[i] = &body[at..at + l];
        at += l;
    }
    Ok(out)
}

fn header_only<T: Pod>(v: &mut T, body: &[u8], hdr: usize, what: &str) -> Result<(), LogError> {
    if body.len() < hdr {
        return Err(LogError::Corrupt(format!(
            "{what}: body of {} bytes is shorter than its {hdr}-byte header",
            body.len()
        )));
    }
    bytes_of_mut(v)[..hdr].copy_from_slice(&body[..hdr]);
    Ok(())
}

fn pixels(w: u32, h: u32, what: &str) -> Result<usize, LogError> {
    let p = w as u64 * h as u64;
    if p > MAX_PIXELS as u64 {
        return Err(LogError::Corrupt(format!(
            "{what}: image {w}x{h} exceeds the {MAX_PIXELS}-pixel capacity"
        )));
    }
    Ok(p as usize)
}

pub const OBS_HEADER: usize = offset_of!(Observation, rgb);

impl Logged for Observation {
    fn encode(&self, out: &mut Vec<u8>) {
        let p = self.pixels().min(MAX_PIXELS);
        out.extend_from_slice(&bytes_of(self)[..OBS_HEADER]);
        out.extend_from_slice(&self.rgb[..p * 3]);
        out.extend_from_slice(slice_bytes(&self.depth[..p]));
    }
    fn decode(&mut self, body: &[u8]) -> Result<(), LogError> {
        header_only(self, body, OBS_HEADER, "observation")?;
        let p = pixels(self.camera.width, self.camera.height, "observation")?;
        let [_, rgb, depth] = split_exact(body, [OBS_HEADER, p * 3, p * 4], "observation")?;
        self.rgb[..p * 3].copy_from_slice(rgb);
        slice_bytes_mut(&mut self.depth[..p]).copy_from_slice(depth);
        Ok(())
    }
}

const GT_HEADER: usize = offset_of!(GtFrame, instance);

impl Logged for GtFrame {
    fn encode(&self, out: &mut Vec<u8>) {
        let p = self.pixels().min(MAX_PIXELS);
        out.extend_from_slice(&bytes_of(self)[..GT_HEADER]);
        out.extend_from_slice(slice_bytes(&self.instance[..p]));
        out.extend_from_slice(&self.class[..p]);
    }
    fn decode(&mut self, body: &[u8]) -> Result<(), LogError> {
        header_only(self, body, GT_HEADER, "gt frame")?;
        let p = pixels(self.width, self.height, "gt frame")?;
        let [_, inst, class] = split_exact(body, [GT_HEADER, p * 2, p], "gt frame")?;
        slice_bytes_mut(&mut self.instance[..p]).copy_from_slice(inst);
        self.class[..p].copy_from_slice(class);
        Ok(())
    }
}

const SEG_HEADER: usize = offset_of!(Segmentation, detections);

impl Logged for Segmentation {
    fn encode(&self, out: &mut Vec<u8>) {
        let p = (self.width as usize * self.height as usize).min(MAX_PIXELS);
        let n = (self.num_detections as usize).min(MAX_DETECTIONS);
        out.extend_from_slice(&bytes_of(self)[..SEG_HEADER]);
        out.extend_from_slice(slice_bytes(&self.detections[..n]));
        out.extend_from_slice(&self.category[..p]);
    }
    fn decode(&mut self, body: &[u8]) -> Result<(), LogError> {
        header_only(self, body, SEG_HEADER, "segmentation")?;
        let p = pixels(self.width, self.height, "segmentation")?;
        let n = self.num_detections as usize;
        if n > MAX_DETECTIONS {
            return Err(LogError::Corrupt(format!(
                "segmentation: {n} detections exceed the capacity {MAX_DETECTIONS}"
            )));
        }
        let d = size_of::<Detection>();
        let [_, dets, cat] = split_exact(body, [SEG_HEADER, n * d, p], "segmentation")?;
        slice_bytes_mut(&mut self.detections[..n]).copy_from_slice(dets);
        self.category[..p].copy_from_slice(cat);
        Ok(())
    }
}

const MAP_HEADER: usize = offset_of!(MapView, cells);

impl Logged for MapView {
    fn encode(&self, out: &mut Vec<u8>) {
        let s = (self.size as usize).min(WINDOW_SIZE);
        out.extend_from_slice(&bytes_of(self)[..MAP_HEADER]);
        out.extend_from_slice(slice_bytes(&self.cells[..s * s]));
    }
    fn decode(&mut self, body: &[u8]) -> Result<(), LogError> {
        header_only(self, body, MAP_HEADER, "map view")?;
        let s = self.size as usize;
        if s > WINDOW_SIZE {
            return Err(LogError::Corrupt(format!(
                "map view: window side {s} exceeds the capacity {WINDOW_SIZE}"
            )));
        }
        let [_, cells] = split_exact(body, [MAP_HEADER, s * s * 4], "map view")?;
        slice_bytes_mut(&mut self.cells[..s * s]).copy_from_slice(cells);
        Ok(())
    }
}

/// Small payloads are logged whole.
macro_rules! whole {
    ($($t:ty),*) => {$(
        impl Logged for $t {
            fn encode(&self, out: &mut Vec<u8>) {
                out.extend_from_slice(bytes_of(self));
            }
            fn decode(&mut self, body: &[u8]) -> Result<(), LogError> {
                if body.len() != size_of::<$t>() {
                    return Err(LogError::Corrupt(format!(
                        "{}: body of {} bytes, the type has {}",
                        type_name::<$t>(),
                        body.len(),
                        size_of::<$t>()
                    )));
                }
                bytes_of_mut(self).copy_from_slice(body);
                Ok(())
            }
        }
    )*};
}
whole!(
    Command,
    StageReport,
    EnvStatus,
    EpisodeEnd,
    LongTermGoal,
    FalseTargetMarks,
    PlannerOverride,
    PolicyStats,
    ActionMsg
);
