//! Tests of the world as a whole: determinism, the environment loop, the oracle, the viewpoint
//! rule and bad input.

use crate::config::{SuccessMode, WorldConfig};
use crate::env::EmbeddedWorld;
use crate::episodes::{box_distance, instance_viewpoints};
use crate::error::WorldError;
use crate::navgrid::{NavGrid, NavGridConfig};
use crate::render::{Frame, Renderer};
use crate::scene::Instance;
use th_types::{Action, Environment, GtFrame, ObjectClass, Observation, Oracle};

fn small(preset: &str, episodes: usize) -> WorldConfig {
    WorldConfig {
        preset: preset.into(),
        seed: 11,
        episodes,
        episodes_per_scene: 3,
        width: 80,
        height: 60,
        viewpoint_stride_cells: 4,
        ..WorldConfig::default()
    }
}

#[test]
fn same_config_same_episodes_byte_for_byte() {
    let a = EmbeddedWorld::new(&small("gibson", 4)).expect("world");
    let b = EmbeddedWorld::new(&small("gibson", 4)).expect("world");
    let ja = serde_json::to_string(a.episode_specs()).expect("json");
    let jb = serde_json::to_string(b.episode_specs()).expect("json");
    assert_eq!(ja, jb);
    assert_eq!(a.num_episodes(), 4);
    assert_eq!(a.scenes().len(), 2, "3 episodes per scene");
    for (sa, sb) in a.scenes().iter().zip(b.scenes()) {
        assert_eq!(sa.scene, sb.scene);
    }
    for e in a.episode_specs() {
        assert!(e.d0 >= 1.5 && e.d0 <= 16.5 && e.d0 >= e.euclidean - 1e-3, "{e:?}");
        assert!(!e.viewpoints.is_empty());
    }
}

#[test]
fn reset_step_observation_oracle_and_success_at_a_viewpoint() {
    let mut w = EmbeddedWorld::new(&small("hm3d-v2", 2)).expect("world");
    let mut obs = Observation::new_boxed();
    assert!(matches!(
        w.step(Action::Stop, &mut obs),
        Err(th_types::EnvError::NotStarted)
    ));
    let info = w.reset(0, &mut obs).expect("reset");
    let spec = w.episode_spec(0).expect("spec").clone();
    assert_eq!(info.goal, spec.category);
    assert_eq!(info.max_steps, 500);
    assert_eq!((obs.width(), obs.height()), (80, 60));
    assert_eq!(obs.pose, th_types::Pose::new(0.0, 0.0, 0.0));
    assert_eq!(obs.goal, spec.category.id());
    assert!(obs.t_capture_ns > 0);
    assert!(
        obs.depth_slice().iter().any(|&d| d > 0.0),
        "the start view sees something in range"
    );
    assert!((w.metrics().start_dtg - spec.d0).abs() < 1e-5);
    let mut gt = GtFrame::new_boxed();
    w.gt_frame(&mut gt);
    assert_eq!(gt.pixels(), 80 * 60);
    assert!(gt.class[..gt.pixels()].iter().any(|&c| c != 0));
    // Turn, tilt, move: the pose follows in the episode frame.
    w.step(Action::TurnLeft, &mut obs).expect("step");
    assert!((obs.pose.yaw - 30f32.to_radians()).abs() < 1e-5);
    w.step(Action::LookDown, &mut obs).expect("step");
    assert_eq!(obs.tilt_deg, -30.0);
    let before = w.agent_world_position().expect("running");
    let s = w.step(Action::MoveForward, &mut obs).expect("step");
    let after = w.agent_world_position().expect("running");
    let moved = ((after[0] - before[0]).powi(2) + (after[1] - before[1]).powi(2)).sqrt();
    assert!(s.collided || (moved - 0.25).abs() < 1e-4);
    assert!((w.metrics().path_length - moved).abs() < 1e-5);
    assert_eq!(s.steps, 3);
    // Put the agent on a viewpoint and stop: success, SPL = d0 / max(d0, path).
    if let Some(r) = w.running.as_mut() {
        r.agent.position = spec.viewpoints[spec.viewpoints.len() / 2];
    }
    let s = w.step(Action::Stop, &mut obs).expect("stop");
    assert!(s.done);
    let m = w.metrics();
    assert!(m.success && m.dtg < 1e-4 && m.stop_called, "{m:?}");
    let want = spec.d0 / spec.d0.max(m.path_length);
    assert!((m.spl - want).abs() < 1e-5);
    assert!(matches!(
        w.step(Action::Stop, &mut obs),
        Err(th_types::EnvError::EpisodeOver)
    ));
    assert!(w.reset(99, &mut obs).is_err());
}

#[test]
fn gibson_mode_succeeds_near_the_object_without_a_viewpoint() {
    let cfg = WorldConfig {
        success_mode: SuccessMode::GibsonRegion,
        ..small("gibson", 1)
    };
    let mut w = EmbeddedWorld::new(&cfg).expect("world");
    let mut obs = Observation::new_boxed();
    w.reset(0, &mut obs).expect("reset");
    let spec = w.episode_spec(0).expect("spec").clone();
    let m0 = w.metrics();
    assert!(m0.start_dtg > m0.dtg + 0.99, "SemExp d0 = geodesic + 1 m");
    let b = w.bundle_for(0).expect("bundle");
    let g = b.goal(spec.category).expect("goal");
    let p = b.grid.cell_centre(g.region[g.region.len() / 2]);
    if let Some(r) = w.running.as_mut() {
        r.agent.position = p;
    }
    w.step(Action::Stop, &mut obs).expect("stop");
    assert!(w.metrics().success);
}

#[test]
fn viewpoints_need_visibility_and_lie_within_one_metre() {
    // Room 6 x 4 m; a partition at x = 3 (y 0..3); an object just right of it.
    let mut mesh = crate::navgrid::tests::room(&[([2.95, 0.0, 0.0], [3.05, 3.0, 2.5])]);
    let mat = 0;
    mesh.add_box([3.3, 1.0, 0.0], [3.6, 1.4, 0.8], 7, ObjectClass::Vase, mat);
    let inst = Instance {
        id: 7,
        class: ObjectClass::Vase,
        min: [3.3, 1.0, 0.0],
        max: [3.6, 1.4, 0.8],
        room: None,
    };
    let grid = NavGrid::build(&mesh, NavGridConfig::default());
    let mut r = Renderer::new(&mesh);
    let cfg = WorldConfig {
        viewpoint_stride_cells: 2,
        ..WorldConfig::default()
    };
    let mut frame = Frame::new(&cfg.viewpoint_intrinsics());
    let vps = instance_viewpoints(&grid, &mut r, &mut frame, &cfg, &inst);
    assert!(!vps.is_empty());
    for &v in &vps {
        let p = grid.cell_centre(v);
        assert!(p[0] > 3.05, "viewpoint {p:?} behind the partition");
        assert!(box_distance(&inst, p) <= 1.0 + 1e-4);
    }
    // There were navigable candidates behind the partition within 1 m: visibility removed them.
    let hidden = (0..grid.navigable.len())
        .filter(|&i| {
            grid.navigable[i]
                && grid.cell_centre(i)[0] < 3.0
                && box_distance(&inst, grid.cell_centre(i)) <= 1.0
        })
        .count();
    assert!(hidden > 20, "{hidden}");
}

#[test]
fn bad_input_gives_typed_errors() {
    let e = EmbeddedWorld::new(&small("matterport", 1)).err().expect("error");
    assert!(matches!(e, WorldError::UnknownPreset { .. }));
    let cfg = WorldConfig {
        island_radius_min_m: 1000.0,
        ..small("gibson", 1)
    };
    let e = EmbeddedWorld::new(&cfg).err().expect("error");
    assert!(matches!(e, WorldError::NoValidEpisode { .. }), "{e}");
    assert!(e.to_string().contains("another seed"));
    let cfg = WorldConfig {
        width: 0,
        ..small("gibson", 1)
    };
    assert!(EmbeddedWorld::new(&cfg).is_err());
}

#[test]
fn every_class_has_a_picture_colour() {
    for id in 0..=255u8 {
        let _ = crate::topdown::class_colour(id);
    }
}

#[test]
fn end_analysis_grows_with_what_the_camera_saw() {
    let mut w = EmbeddedWorld::new(&small("hm3d-v2", 1)).expect("world");
    let mut obs = Observation::new_boxed();
    assert_eq!(
        w.end_analysis(),
        th_types::EndAnalysis::default(),
        "no episode: nothing known"
    );
    w.reset(0, &mut obs).expect("reset");
    let first = w.end_analysis();
    let seen0 = first.seen_area_m2.expect("seen area");
    let floor = first.floor_area_m2.expect("floor area");
    assert!(seen0 > 0.0 && seen0 < floor, "{seen0} of {floor} m²");
    // Turning around shows more of the house, never more than all of it.
    for _ in 0..12 {
        w.step(Action::TurnLeft, &mut obs).expect("step");
    }
    let a = w.end_analysis();
    let seen = a.seen_area_m2.unwrap();
    assert!(seen > seen0 && seen <= floor, "{seen0} -> {seen} of {floor}");
    // The start is navigable: at least the agent's radius from every obstacle.
    let c = a.clearance_m.expect("clearance");
    assert!((0.15..=crate::coverage::CLEARANCE_SEARCH_M).contains(&c), "{c}");
    let class = ObjectClass::from_id(a.nearest_class.expect("an object"));
    assert!(
        !matches!(class, ObjectClass::Wall | ObjectClass::Floor),
        "{class:?}"
    );
    let p = w.agent_world_position().unwrap();
    let nearest = w
        .scene_for(0)
        .unwrap()
        .instances
        .iter()
        .filter(|i| i.class == class)
        .map(|i| box_distance(i, p))
        .fold(f32::INFINITY, f32::min);
    assert!((a.nearest_m.unwrap() - nearest).abs() < 1e-5);
}
