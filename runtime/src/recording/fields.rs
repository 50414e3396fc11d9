//! Field names of the canonical bodies, to say *where* two recordings diverge, and the fields a
//! comparison ignores (clock readings).

use super::layout::{Topic, OBS_HEADER};
use crate::ipc::control::{Command, EnvStatus};
use crate::messages::{EpisodeEnd, FalseTargetMarks, PlannerOverride, PolicyStats};
use std::mem::{offset_of, size_of};
use th_types::{
    ActionMsg, Detection, GtFrame, LongTermGoal, MapView, Observation, Segmentation, StageReport, StepCommand,
};

/// Field offsets of a type, in declaration order (a field runs to the next one's offset).
macro_rules! offsets {
    ($t:ty: $($f:ident),* $(,)?) => {
        (size_of::<$t>(), vec![$((stringify!($f), offset_of!($t, $f))),*])
    };
}

fn table(topic: Topic) -> Option<(usize, Vec<(&'static str, usize)>)> {
    Some(match topic {
        Topic::Obs => {
            offsets!(Observation: episode, step, goal, _pad, t_capture_ns, camera, pose, tilt_deg, rgb, depth)
        }
        Topic::Gt => offsets!(GtFrame: episode, step, width, height, _pad, instance, class),
        Topic::Seg => {
            offsets!(Segmentation: episode, step, width, height, num_detections, detections, category)
        }
        Topic::Map => {
            offsets!(MapView: episode, step, size, origin_row, origin_col, geometry, agent, agent_row,
            agent_col, tilt_deg, num_frontiers, frontiers, cells)
        }
        Topic::Command => offsets!(Command: cmd, episode_index, replay, has_action, goal, _pad, max_steps,
            _pad2, scene_seed, action),
        Topic::Report => {
            offsets!(StageReport: episode, step, stage, status, _pad, pid, code, t_start_ns, t_done_ns)
        }
        Topic::Status => {
            offsets!(EnvStatus: episode, step, episode_index, done, collided, goal, _pad, max_steps,
            metrics, position, _pad2, scene_seed, episode_id)
        }
        Topic::End => offsets!(EpisodeEnd: episode, scene_seed, index, category, stop_reason, _pad, metrics,
            num_points, _pad2, nearest_class, _pad3, nearest_m, clearance_m, seen_area_m2, floor_area_m2,
            trajectory),
        Topic::Goal => offsets!(LongTermGoal: episode, step, kind, has_mask, _pad, row, col, mask_origin_row,
            mask_origin_col, mask_size, _pad2, mask),
        Topic::Marks => {
            offsets!(FalseTargetMarks: episode, step, valid, category, _pad, num_cells, _pad2, cells)
        }
        Topic::Override => offsets!(PlannerOverride: episode, step, active, action, new_goal, _pad),
        Topic::Stats => offsets!(PolicyStats: episode, num_counters, _pad, names, values),
        Topic::Action => offsets!(ActionMsg: episode, step, action, fallback, _pad, status),
        _ => return None,
    })
}

/// Byte ranges of the canonical body a comparison ignores: clock readings, and the explicit
/// padding fields (`_pad*`, which a stage writing field by field leaves as they were).
pub fn ignored_ranges(topic: Topic) -> Vec<(usize, usize)> {
    const OBS_T: usize = offset_of!(Observation, t_capture_ns);
    const CMD_T: usize = offset_of!(Command, cmd) + offset_of!(StepCommand, t_release_ns);
    let mut r = match topic {
        Topic::Obs => vec![(OBS_T, OBS_T + 8)],
        Topic::Command => vec![(CMD_T, CMD_T + 16)],
        _ => Vec::new(),
    };
    if let Some((size, fields)) = table(topic) {
        for (k, (name, off)) in fields.iter().enumerate() {
            if name.starts_with("_pad") {
                r.push((*off, fields.get(k + 1).map_or(size, |f| f.1)));
            }
        }
    }
    r
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    b.get(at..at + 4)
        .and_then(|s| s.try_into().ok())
        .map(u32::from_le_bytes)
        .unwrap_or(0)
}

/// Names the field that holds byte `at` of a canonical body of `topic` (`body` gives image
/// widths for pixel coordinates).
pub fn describe(topic: Topic, body: &[u8], at: usize) -> String {
    let Some((size, fields)) = table(topic) else {
        return format!("byte {at}");
    };
    // Canonical bodies of the large types: header, then only the used part of each array.
    let pixel = |i: usize, w: u32| {
        let w = w.max(1) as usize;
        format!("pixel (x {}, y {})", i % w, i / w)
    };
    match topic {
        Topic::Obs if at >= OBS_HEADER => {
            let w = u32_at(body, offset_of!(Observation, camera));
            let h = u32_at(body, offset_of!(Observation, camera) + 4);
            let p = w as usize * h as usize;
            let off = at - OBS_HEADER;
            return if off < p * 3 {
                format!("rgb {} channel {}", pixel(off / 3, w), off % 3)
            } else {
                format!("depth {}", pixel((off - p * 3) / 4, w))
            };
        }
        Topic::Gt if at >= offset_of!(GtFrame, instance) => {
            let w = u32_at(body, offset_of!(GtFrame, width));
            let h = u32_at(body, offset_of!(GtFrame, height));
            let p = w as usize * h as usize;
            let off = at - offset_of!(GtFrame, instance);
            return if off < p * 2 {
                format!("instance {}", pixel(off / 2, w))
            } else {
                format!("class {}", pixel(off - p * 2, w))
            };
        }
        Topic::Seg if at >= offset_of!(Segmentation, detections) => {
            let w = u32_at(body, offset_of!(Segmentation, width));
            let n = u32_at(body, offset_of!(Segmentation, num_detections)) as usize;
            let off = at - offset_of!(Segmentation, detections);
            let d = size_of::<Detection>();
            return if off < n * d {
                format!("detections[{}]", off / d)
            } else {
                format!("category {}", pixel(off - n * d, w))
            };
        }
        Topic::Map if at >= offset_of!(MapView, cells) => {
            let s = u32_at(body, offset_of!(MapView, size));
            let i = (at - offset_of!(MapView, cells)) / 4;
            let s = s.max(1) as usize;
            return format!("cells (row {}, col {})", i / s, i % s);
        }
        _ => {}
    }
    for (k, (name, off)) in fields.iter().enumerate() {
        let end = fields.get(k + 1).map_or(size, |f| f.1);
        if at >= *off && at < end {
            return format!("{name} (byte {} of the field)", at - off);
        }
    }
    format!("byte {at}")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Fields laid out back to back: no implicit padding, whose bytes would be undefined.
    macro_rules! packed {
        ($v:expr, $t:ty, $whole:expr; $($f:ident),*) => {{
            let v: &$t = $v;
            let mut at = 0usize;
            $(
                assert_eq!(offset_of!($t, $f), at, concat!(stringify!($t), ".", stringify!($f), ": implicit padding before it"));
                at += std::mem::size_of_val(&v.$f);
            )*
            if $whole {
                assert_eq!(at, size_of::<$t>(), concat!(stringify!($t), ": implicit tail padding"));
            }
        }};
    }

    #[test]
    fn fields_cover_every_byte() {
        packed!(&Command::default(), Command, true; cmd, episode_index, replay, has_action, goal, _pad, max_steps, _pad2, scene_seed, action);
        packed!(&StepCommand::default(), StepCommand, true; episode, step, kind, global_step, _pad, t_release_ns, t_deadline_ns);
        packed!(&StageReport::default(), StageReport, true; episode, step, stage, status, _pad, pid, code, t_start_ns, t_done_ns);
        packed!(&EnvStatus::default(), EnvStatus, true; episode, step, episode_index, done, collided, goal, _pad, max_steps, metrics, position, _pad2, scene_seed, episode_id);
        packed!(&crate::messages::MetricsMsg::default(), crate::messages::MetricsMsg, true; success, stop_called, _pad, steps, spl, soft_spl, dtg, start_dtg, path_length);
        packed!(&EpisodeEnd::default(), EpisodeEnd, true; episode, scene_seed, index, category, stop_reason, _pad, metrics, num_points, _pad2, nearest_class, _pad3, nearest_m, clearance_m, seen_area_m2, floor_area_m2, trajectory);
        packed!(&*LongTermGoal::new_boxed(), LongTermGoal, true; episode, step, kind, has_mask, _pad, row, col, mask_origin_row, mask_origin_col, mask_size, _pad2, mask);
        packed!(&*FalseTargetMarks::new_boxed(), FalseTargetMarks, true; episode, step, valid, category, _pad, num_cells, _pad2, cells);
        packed!(&PlannerOverride::default(), PlannerOverride, true; episode, step, active, action, new_goal, _pad);
        packed!(&PolicyStats::default(), PolicyStats, true; episode, num_counters, _pad, names, values);
        packed!(&ActionMsg::default(), ActionMsg, true; episode, step, action, fallback, _pad, status);
        packed!(&th_types::PlannerStatus::default(), th_types::PlannerStatus, true; no_path, reached, _pad, replan_count, collisions, goal_distance_m);
        packed!(&Detection::default(), Detection, true; category, _pad, score, bbox, pixels);
        // The large types: their canonical header (everything before the first image array).
        packed!(&*Observation::new_boxed(), Observation, false; episode, step, goal, _pad, t_capture_ns, camera, pose, tilt_deg, rgb, depth);
        packed!(&*GtFrame::new_boxed(), GtFrame, false; episode, step, width, height, _pad, instance, class);
        packed!(&*Segmentation::new_boxed(), Segmentation, false; episode, step, width, height, num_detections, detections, category);
        packed!(&*MapView::new_boxed(), MapView, false; episode, step, size, origin_row, origin_col, geometry, agent, agent_row, agent_col, tilt_deg, num_frontiers, frontiers, cells);
    }

    #[test]
    fn every_raw_topic_has_a_table_that_starts_at_zero() {
        for t in Topic::ALL {
            if t.is_json() || t.is_image() {
                continue;
            }
            let (size, f) = table(t).unwrap_or_else(|| panic!("no field table for {t:?}"));
            assert_eq!(f[0].1, 0, "{t:?}");
            assert!(f.windows(2).all(|w| w[0].1 < w[1].1), "{t:?} fields out of order");
            assert!(f.last().is_some_and(|l| l.1 < size));
        }
    }

    #[test]
    fn describe_names_fields_and_pixels() {
        let mut obs = Observation::new_boxed();
        obs.set_size(4, 2).unwrap();
        let mut body = Vec::new();
        super::super::layout::Logged::encode(&*obs, &mut body);
        assert!(describe(Topic::Obs, &body, offset_of!(Observation, pose)).starts_with("pose"));
        assert_eq!(
            describe(Topic::Obs, &body, OBS_HEADER + 3 * 5 + 1),
            "rgb pixel (x 1, y 1) channel 1"
        );
        assert_eq!(
            describe(Topic::Obs, &body, OBS_HEADER + 24 + 4 * 2),
            "depth pixel (x 2, y 0)"
        );
        assert!(describe(Topic::Action, &[0; 32], 12).starts_with("action"));
    }
}
