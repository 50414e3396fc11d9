//! The checks on every answer of a peer (`docs/contract.md`, "Checks on every answer"): nothing
//! read from the peer's shared memory reaches the agent before it passed them.

use super::contract::{PeerCommand, PeerObservation, EPISODE_ID_BYTES};
use th_types::{Category, Observation, Pose, MAX_HEIGHT, MAX_WIDTH};

/// What the checked answer says beyond the observation.
pub(super) struct PeerAnswer {
    pub(super) goal: Category,
    pub(super) done: bool,
    pub(super) collided: bool,
    pub(super) metrics: Option<(bool, f32, f32, f32)>,
    pub(super) episode_id: Option<String>,
    pub(super) bad_depth: u64,
}

fn flag(v: u8, name: &str) -> Result<bool, String> {
    match v {
        0 => Ok(false),
        1 => Ok(true),
        _ => Err(format!("`{name}` is {v}; it must be 0 or 1")),
    }
}

/// Checks a peer's answer and copies it into `obs`; the error names the field.
pub(super) fn check_into(
    p: &PeerObservation,
    cmd: &PeerCommand,
    obs: &mut Observation,
) -> Result<PeerAnswer, String> {
    if p.episode_index != cmd.episode_index {
        return Err(format!(
            "`episode_index` is {} but the command was for episode {}",
            p.episode_index, cmd.episode_index
        ));
    }
    let (w, h) = (p.width as usize, p.height as usize);
    if w == 0 || h == 0 || w > MAX_WIDTH || h > MAX_HEIGHT {
        return Err(format!(
            "image size {w}x{h} is outside 1x1..={MAX_WIDTH}x{MAX_HEIGHT}"
        ));
    }
    if p.width != cmd.width || p.height != cmd.height {
        return Err(format!(
            "image size {w}x{h} differs from the camera the command asked for ({}x{})",
            cmd.width, cmd.height
        ));
    }
    let goal = Category::from_id(u8::try_from(p.goal).unwrap_or(u8::MAX))
        .filter(|c| c.is_goal())
        .ok_or_else(|| format!("`goal` {} is not a goal category id", p.goal))?;
    for (name, v) in [("x", p.x), ("y", p.y), ("yaw", p.yaw), ("tilt_deg", p.tilt_deg)] {
        if !v.is_finite() {
            return Err(format!("pose field `{name}` is {v}"));
        }
    }
    if p.tilt_deg.abs() > 90.0 {
        return Err(format!("`tilt_deg` {} is outside [-90, 90]", p.tilt_deg));
    }
    let done = flag(p.done, "done")?;
    let collided = flag(p.collided, "collided")?;
    let has_metrics = flag(p.has_metrics, "has_metrics")?;
    let metrics = if has_metrics {
        for (name, v) in [
            ("success", p.success),
            ("spl", p.spl),
            ("soft_spl", p.soft_spl),
            ("dtg", p.dtg),
        ] {
            if !v.is_finite() {
                return Err(format!("metric `{name}` is {v}"));
            }
        }
        Some((p.success >= 0.5, p.spl, p.soft_spl, p.dtg))
    } else {
        None
    };
    let n = w * h;
    obs.set_size(w, h).map_err(|e| e.to_string())?;
    obs.rgb[..n * 3].copy_from_slice(&p.rgb[..n * 3]);
    let mut bad_depth = 0u64;
    for (d, &s) in obs.depth[..n].iter_mut().zip(&p.depth[..n]) {
        *d = if s.is_finite() && s >= 0.0 {
            s
        } else {
            bad_depth += 1;
            0.0
        };
    }
    obs.camera = th_types::CameraIntrinsics {
        width: p.width,
        height: p.height,
        hfov_deg: cmd.hfov_deg,
        camera_height_m: cmd.camera_height_m,
        min_depth_m: cmd.min_depth_m,
        max_depth_m: cmd.max_depth_m,
    };
    obs.pose = Pose::new(p.x, p.y, p.yaw);
    obs.tilt_deg = p.tilt_deg;
    obs.goal = goal.id();
    obs.step = p.step;
    obs.t_capture_ns = th_types::clock::now_ns();
    let id_len = p
        .episode_id
        .iter()
        .position(|&b| b == 0)
        .unwrap_or(EPISODE_ID_BYTES);
    let episode_id = (id_len > 0).then(|| String::from_utf8_lossy(&p.episode_id[..id_len]).into_owned());
    Ok(PeerAnswer {
        goal,
        done,
        collided,
        metrics,
        episode_id,
        bad_depth,
    })
}
