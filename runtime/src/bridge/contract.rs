//! The two payloads an external environment peer exchanges with the runtime (`docs/contract.md`):
//! the runtime's [`PeerCommand`] (start an episode, apply an action, end the run) and the peer's
//! [`PeerObservation`] answer. `#[repr(C)]`, fixed size, every bit pattern valid; the type names
//! carry the contract version, so a peer built for another version cannot open the services.

use iceoryx2::prelude::*;
use th_types::MAX_PIXELS;

/// Version of the contract (the `.vN` of the type names).
pub const CONTRACT_VERSION: u32 = 1;
/// Service the runtime publishes [`PeerCommand`]s on (under the peer prefix).
pub const COMMAND_SERVICE: &str = "peer/command";
/// Service the peer publishes [`PeerObservation`]s on.
pub const OBSERVATION_SERVICE: &str = "peer/observation";
/// Bytes of [`PeerObservation::episode_id`].
pub const EPISODE_ID_BYTES: usize = 64;

/// [`PeerCommand::kind`]: start episode `episode_index`; answer with its first observation.
pub const KIND_RESET: u8 = 1;
/// [`PeerCommand::kind`]: apply `action`; answer with the next observation.
pub const KIND_ACTION: u8 = 2;
/// [`PeerCommand::kind`]: the run is over; no answer.
pub const KIND_END: u8 = 3;

/// Runtime → peer.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
#[type_name("th::PeerCommand.v1")]
pub struct PeerCommand {
    /// Increases by one per command; the answer echoes it.
    pub seq: u64,
    /// Episode the command belongs to (0-based index into the run's episode list).
    pub episode_index: u64,
    /// [`KIND_RESET`], [`KIND_ACTION`] or [`KIND_END`].
    pub kind: u8,
    /// With [`KIND_ACTION`]: 0 stop, 1 move_forward, 2 turn_left, 3 turn_right, 4 look_up,
    /// 5 look_down (habitat's order).
    pub action: u8,
    pub _pad: [u8; 2],
    /// The episode's step limit (habitat `max_episode_steps`).
    pub max_steps: u32,
    /// The camera the agent expects: image size in pixels, horizontal field of view in degrees,
    /// height above the floor and depth range in metres.
    pub width: u32,
    pub height: u32,
    pub hfov_deg: f32,
    pub camera_height_m: f32,
    pub min_depth_m: f32,
    pub max_depth_m: f32,
}

/// Peer → runtime: one observation, the answer to one command.
#[derive(Clone, Copy, ZeroCopySend, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
#[type_name("th::PeerObservation.v1")]
pub struct PeerObservation {
    /// The [`PeerCommand::seq`] answered.
    pub seq: u64,
    /// The [`PeerCommand::episode_index`] answered.
    pub episode_index: u64,
    /// Steps taken in the episode (0 after a reset).
    pub step: u32,
    /// Goal category id (habitat's HM3D task ids: 0 chair, 1 bed, 2 plant, 3 toilet, 4 tv_monitor,
    /// 5 sofa; the runtime's further goal ids per `th_types::Category`).
    pub goal: u32,
    /// 1 when the episode ended with this observation (stop called or step limit), else 0.
    pub done: u8,
    /// 1 when the last action was blocked, else 0.
    pub collided: u8,
    /// 1 when `success`, `spl`, `soft_spl` and `dtg` hold the peer's metrics, else 0.
    pub has_metrics: u8,
    pub _pad: u8,
    /// Image size, pixels (at most 640 x 480; must equal the command's).
    pub width: u32,
    pub height: u32,
    /// Pose relative to the episode start: metres forward (x) and left (y) of the start, yaw in
    /// radians counter-clockwise from the start heading (habitat's `gps` and `compass`).
    pub x: f32,
    pub y: f32,
    pub yaw: f32,
    /// Camera tilt, degrees; 0 level, negative looking down.
    pub tilt_deg: f32,
    /// habitat's `success` (0/1), `spl`, `soft_spl` and `distance_to_goal` (metres) so far.
    pub success: f32,
    pub spl: f32,
    pub soft_spl: f32,
    pub dtg: f32,
    pub _pad2: u32,
    /// The episode's id, UTF-8, zero-padded (optional: all zero = the runtime names it).
    pub episode_id: [u8; EPISODE_ID_BYTES],
    /// RGB, row-major, `width * height * 3` bytes used.
    pub rgb: [u8; MAX_PIXELS * 3],
    /// Depth in metres, row-major, `width * height` used; 0 = no reading. NaN, infinities and
    /// negative values are read as 0.
    pub depth: [f32; MAX_PIXELS],
}

impl std::fmt::Debug for PeerObservation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PeerObservation")
            .field("seq", &self.seq)
            .field("episode_index", &self.episode_index)
            .field("step", &self.step)
            .field("width", &self.width)
            .field("height", &self.height)
            .finish_non_exhaustive()
    }
}

const _: () = assert!(std::mem::size_of::<PeerCommand>() == 48);
const _: () = assert!(std::mem::align_of::<PeerCommand>() == 8);
const _: () = assert!(std::mem::size_of::<PeerObservation>() == 136 + MAX_PIXELS * 7);
const _: () = assert!(std::mem::align_of::<PeerObservation>() == 8);

/// One field of a payload as the binary lays it out.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FieldLayout {
    pub name: &'static str,
    /// `u8`, `u32`, `u64`, `f32`, or `T[N]` for arrays.
    pub ty: String,
    pub offset: usize,
    pub size: usize,
}

/// One payload type.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TypeLayout {
    pub type_name: &'static str,
    pub service: &'static str,
    pub publisher: &'static str,
    pub size: usize,
    pub align: usize,
    pub fields: Vec<FieldLayout>,
}

/// `(name, type, offset, size)` of each field, in declaration order.
macro_rules! fields {
    ($t:ty; $($f:ident : $ty:expr),* $(,)?) => {{
        let probe = <$t as Default>::default();
        let _ = &probe;
        vec![$(FieldLayout {
            name: stringify!($f),
            ty: $ty.to_string(),
            offset: std::mem::offset_of!($t, $f),
            size: size_of_val(&probe.$f),
        }),*]
    }};
}

fn size_of_val<T>(_: &T) -> usize {
    std::mem::size_of::<T>()
}

impl Default for PeerObservation {
    fn default() -> Self {
        PeerObservation {
            seq: 0,
            episode_index: 0,
            step: 0,
            goal: 0,
            done: 0,
            collided: 0,
            has_metrics: 0,
            _pad: 0,
            width: 0,
            height: 0,
            x: 0.0,
            y: 0.0,
            yaw: 0.0,
            tilt_deg: 0.0,
            success: 0.0,
            spl: 0.0,
            soft_spl: 0.0,
            dtg: 0.0,
            _pad2: 0,
            episode_id: [0; EPISODE_ID_BYTES],
            rgb: [0; MAX_PIXELS * 3],
            depth: [0.0; MAX_PIXELS],
        }
    }
}

/// The contract as the binary sees it: every payload's type name, service, size, alignment and
/// field offsets, taken from the Rust types (`trihelper contract --json`).
pub fn layouts() -> Vec<TypeLayout> {
    let cmd = fields!(PeerCommand; seq: "u64", episode_index: "u64", kind: "u8", action: "u8",
        _pad: "u8[2]", max_steps: "u32", width: "u32", height: "u32", hfov_deg: "f32",
        camera_height_m: "f32", min_depth_m: "f32", max_depth_m: "f32");
    // The observation is 2 MB: probe its layout on the heap.
    let obs = {
        let probe = Box::<PeerObservation>::default();
        let p = &*probe;
        let f = |name: &'static str, ty: String, offset: usize, size: usize| FieldLayout {
            name,
            ty,
            offset,
            size,
        };
        use std::mem::{offset_of, size_of_val as sz};
        vec![
            f("seq", "u64".into(), offset_of!(PeerObservation, seq), sz(&p.seq)),
            f(
                "episode_index",
                "u64".into(),
                offset_of!(PeerObservation, episode_index),
                sz(&p.episode_index),
            ),
            f(
                "step",
                "u32".into(),
                offset_of!(PeerObservation, step),
                sz(&p.step),
            ),
            f(
                "goal",
                "u32".into(),
                offset_of!(PeerObservation, goal),
                sz(&p.goal),
            ),
            f(
                "done",
                "u8".into(),
                offset_of!(PeerObservation, done),
                sz(&p.done),
            ),
            f(
                "collided",
                "u8".into(),
                offset_of!(PeerObservation, collided),
                sz(&p.collided),
            ),
            f(
                "has_metrics",
                "u8".into(),
                offset_of!(PeerObservation, has_metrics),
                sz(&p.has_metrics),
            ),
            f(
                "_pad",
                "u8".into(),
                offset_of!(PeerObservation, _pad),
                sz(&p._pad),
            ),
            f(
                "width",
                "u32".into(),
                offset_of!(PeerObservation, width),
                sz(&p.width),
            ),
            f(
                "height",
                "u32".into(),
                offset_of!(PeerObservation, height),
                sz(&p.height),
            ),
            f("x", "f32".into(), offset_of!(PeerObservation, x), sz(&p.x)),
            f("y", "f32".into(), offset_of!(PeerObservation, y), sz(&p.y)),
            f("yaw", "f32".into(), offset_of!(PeerObservation, yaw), sz(&p.yaw)),
            f(
                "tilt_deg",
                "f32".into(),
                offset_of!(PeerObservation, tilt_deg),
                sz(&p.tilt_deg),
            ),
            f(
                "success",
                "f32".into(),
                offset_of!(PeerObservation, success),
                sz(&p.success),
            ),
            f("spl", "f32".into(), offset_of!(PeerObservation, spl), sz(&p.spl)),
            f(
                "soft_spl",
                "f32".into(),
                offset_of!(PeerObservation, soft_spl),
                sz(&p.soft_spl),
            ),
            f("dtg", "f32".into(), offset_of!(PeerObservation, dtg), sz(&p.dtg)),
            f(
                "_pad2",
                "u32".into(),
                offset_of!(PeerObservation, _pad2),
                sz(&p._pad2),
            ),
            f(
                "episode_id",
                format!("u8[{EPISODE_ID_BYTES}]"),
                offset_of!(PeerObservation, episode_id),
                sz(&p.episode_id),
            ),
            f(
                "rgb",
                format!("u8[{}]", MAX_PIXELS * 3),
                offset_of!(PeerObservation, rgb),
                sz(&p.rgb),
            ),
            f(
                "depth",
                format!("f32[{MAX_PIXELS}]"),
                offset_of!(PeerObservation, depth),
                sz(&p.depth),
            ),
        ]
    };
    vec![
        TypeLayout {
            type_name: "th::PeerCommand.v1",
            service: COMMAND_SERVICE,
            publisher: "runtime",
            size: std::mem::size_of::<PeerCommand>(),
            align: std::mem::align_of::<PeerCommand>(),
            fields: cmd,
        },
        TypeLayout {
            type_name: "th::PeerObservation.v1",
            service: OBSERVATION_SERVICE,
            publisher: "peer",
            size: std::mem::size_of::<PeerObservation>(),
            align: std::mem::align_of::<PeerObservation>(),
            fields: obs,
        },
    ]
}

/// [`layouts`] as the JSON document `trihelper contract --json` prints.
pub fn contract_json() -> serde_json::Value {
    serde_json::json!({
        "contract_version": CONTRACT_VERSION,
        "max_width": th_types::MAX_WIDTH,
        "max_height": th_types::MAX_HEIGHT,
        "kinds": {"reset": KIND_RESET, "action": KIND_ACTION, "end": KIND_END},
        "actions": th_types::Action::ALL.iter().map(|a| a.name()).collect::<Vec<_>>(),
        "types": layouts(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `| name | offset | size | type | ... |` rows of the layout table under `### \`TYPE\``.
    fn doc_rows(doc: &str, type_name: &str) -> Vec<(String, usize, usize, String)> {
        let head = format!("### `{type_name}`");
        let Some(start) = doc.find(&head) else {
            return Vec::new();
        };
        doc[start..]
            .lines()
            .skip(1)
            .skip_while(|l| !l.starts_with('|'))
            .take_while(|l| l.starts_with('|'))
            .filter_map(|l| {
                let c: Vec<&str> = l.split('|').map(str::trim).collect();
                Some((
                    c.get(1)?.to_string(),
                    c.get(2)?.parse().ok()?,
                    c.get(3)?.parse().ok()?,
                    c.get(4)?.to_string(),
                ))
            })
            .collect()
    }

    #[test]
    fn docs_contract_md_matches_the_types() {
        let doc = include_str!("../../../docs/contract.md");
        for t in layouts() {
            let rows = doc_rows(doc, t.type_name);
            let ours: Vec<(String, usize, usize, String)> = t
                .fields
                .iter()
                .map(|f| (f.name.to_string(), f.offset, f.size, f.ty.clone()))
                .collect();
            assert_eq!(
                rows, ours,
                "docs/contract.md's table of {} drifted from the type",
                t.type_name
            );
            assert!(
                doc.contains(&format!(
                    "### `{}` ({} bytes, align {})",
                    t.type_name, t.size, t.align
                )),
                "docs/contract.md: the size line of {}",
                t.type_name
            );
        }
    }

    /// The Python package's copy; regenerate with `TRIHELPER_WRITE_CONTRACT=1 cargo test -p
    /// trihelper-runtime contract` (or `trihelper contract --json > …/contract.json`).
    #[test]
    fn the_python_package_s_contract_json_matches_the_types() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../bridges/python/trihelper_bridge/contract.json"
        );
        let ours = contract_json();
        if std::env::var_os("TRIHELPER_WRITE_CONTRACT").is_some() {
            let text = serde_json::to_string_pretty(&ours).expect("json");
            std::fs::write(path, text + "\n").expect("write contract.json");
        }
        let theirs: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(path).expect("read contract.json")).expect("parse");
        assert_eq!(
            theirs, ours,
            "{path} drifted: regenerate it (see this test's doc)"
        );
    }

    #[test]
    fn layouts_are_contiguous_and_match_the_types() {
        for t in layouts() {
            let mut end = 0;
            for f in &t.fields {
                assert_eq!(f.offset, end, "{}: gap before {}", t.type_name, f.name);
                end = f.offset + f.size;
            }
            assert_eq!(end, t.size, "{}: trailing padding", t.type_name);
        }
    }
}
