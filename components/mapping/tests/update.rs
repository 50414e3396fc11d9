//! Map update: geometry of the depth projection, bad input, monotonic explored area, subsampling.

mod common;

use common::*;
use th_mapping::synth::{apartment_trajectory, SynthBox, SynthScene};
use th_mapping::{Channel, MappingConfig, MappingError};
use th_types::{Category, Pose};

/// Every obstacle cell of a wall at `dist` ahead lies on the wall line within one cell, and the
/// cell straight ahead is marked, for 12 yaws and tilts 0, -30, -60.
#[test]
fn wall_lands_in_the_right_cells_at_every_yaw_and_tilt() {
    let cam = cam(640, 480);
    let scene = SynthScene::empty();
    for tilt in [0.0f32, -30.0, -60.0] {
        let dist = if tilt <= -60.0 { 1.0 } else { 2.0 };
        for k in 0..12 {
            let yaw = (k as f32 * 30.0).to_radians();
            let pose = Pose::new(1.3, -0.7, yaw);
            let (cs, sn) = (pose.yaw.cos(), pose.yaw.sin());
            let plane = [pose.x + dist * cs, pose.y + dist * sn, cs, sn];
            let (obs, seg) = render(&scene, &cam, pose, tilt, Some(plane));
            let mut m = map(MappingConfig::default());
            let st = m.update(&obs, &seg).expect("update");
            assert!(
                st.obstacle_cells > 10,
                "tilt {tilt} yaw {k}: only {} obstacle cells",
                st.obstacle_cells
            );
            let g = m.geometry();
            let res = g.resolution_m;
            let tol = res * (0.5 * (cs.abs() + sn.abs()) + 1.0);
            let obst = m.channel(Channel::Obstacle).unwrap();
            for ((r, c), &v) in obst.indexed_iter() {
                if v == 0 {
                    continue;
                }
                let (x, y) = g.cell_centre(r, c);
                let fwd = (x - pose.x) * cs + (y - pose.y) * sn;
                assert!(
                    (fwd - dist).abs() <= tol,
                    "tilt {tilt} yaw {k}: obstacle cell ({r},{c}) is {fwd:.3} m ahead, wall at {dist}"
                );
            }
            let (ar, ac) = g.to_cell(pose.x + dist * cs, pose.y + dist * sn).unwrap();
            let near = (ar - 1..=ar + 1).any(|r| (ac - 1..=ac + 1).any(|c| obst[(r, c)] != 0));
            assert!(
                near,
                "tilt {tilt} yaw {k}: the wall cell straight ahead is not an obstacle"
            );
        }
    }
}

#[test]
fn bad_depth_is_skipped_and_counted() {
    let cam = cam(64, 48);
    let (mut obs, seg) = frame();
    obs.set_size(64, 48).unwrap();
    obs.camera = cam;
    obs.depth[..64 * 48].fill(2.0);
    let bad = [
        f32::NAN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        -1.0,
        0.0,
        0.0,
        0.1,
        100.0,
        5.0,
    ];
    for (i, d) in bad.iter().enumerate() {
        obs.depth[i * 7] = *d;
    }
    let mut seg = seg;
    seg.clear(0, 0);
    let mut m = map(MappingConfig::default());
    let st = m.update(&obs, &seg).expect("bad depth is not an error");
    assert_eq!(st.pixels, 64 * 48);
    assert_eq!(st.non_finite, 3);
    assert_eq!(st.negative, 1);
    assert_eq!(st.zero, 2);
    assert_eq!(st.out_of_range, 3, "0.1 (< min), 100 and 5.0 (saturated)");
    assert_eq!(st.skipped(), bad.len());
    assert_eq!(st.valid, 64 * 48 - bad.len());
    assert!(st.explored_cells > 0);
}

#[test]
fn bad_pose_tilt_and_sizes_are_typed_errors_and_leave_the_map_unchanged() {
    let cam = cam(32, 24);
    let (mut obs, seg) = render(&SynthScene::empty(), &cam, Pose::new(0.0, 0.0, 0.0), -30.0, None);
    let mut m = map(MappingConfig::default());
    obs.pose.x = f32::NAN;
    assert!(matches!(m.update(&obs, &seg), Err(MappingError::BadPose { .. })));
    obs.pose.x = 0.0;
    obs.tilt_deg = f32::INFINITY;
    assert!(matches!(m.update(&obs, &seg), Err(MappingError::BadTilt(_))));
    obs.tilt_deg = 0.0;
    obs.camera.hfov_deg = f32::NAN;
    assert!(matches!(m.update(&obs, &seg), Err(MappingError::BadCamera(_))));
    obs.camera = cam;
    let mut seg2 = th_types::Segmentation::new_boxed();
    seg2.clear(16, 12);
    assert!(matches!(
        m.update(&obs, &seg2),
        Err(MappingError::SegmentationSize { .. })
    ));
    assert_eq!(m.count(Channel::Explored).unwrap(), 0);
    assert!(m.update(&obs, &seg).is_ok());
    assert!(m.count(Channel::Explored).unwrap() > 0);
}

#[test]
fn explored_area_never_shrinks() {
    let cam = cam(160, 120);
    let scene = SynthScene::apartment();
    let mut m = map(MappingConfig::default());
    let mut prev = m.channel(Channel::Explored).unwrap();
    let mut prev_count = 0;
    for (pose, tilt) in apartment_trajectory(60) {
        let (obs, seg) = render(&scene, &cam, pose, tilt, None);
        m.update(&obs, &seg).unwrap();
        let now = m.channel(Channel::Explored).unwrap();
        assert!(
            prev.iter().zip(now.iter()).all(|(p, n)| *n >= *p),
            "an explored cell was lost"
        );
        let count = now.iter().filter(|&&v| v != 0).count();
        assert!(count >= prev_count);
        prev_count = count;
        prev = now;
    }
    assert!(prev_count > 2000, "explored only {prev_count} cells");
    assert!(m.count(Channel::Obstacle).unwrap() > 100);
}

#[test]
fn subsampling_maps_the_same_wall_with_fewer_pixels() {
    let cam = cam(640, 480);
    let pose = Pose::new(0.0, 0.0, 0.4);
    let (cs, sn) = (pose.yaw.cos(), pose.yaw.sin());
    let plane = [2.0 * cs, 2.0 * sn, cs, sn];
    let (obs, seg) = render(&SynthScene::empty(), &cam, pose, 0.0, Some(plane));
    let mut full = map(MappingConfig::default());
    let sf = full.update(&obs, &seg).unwrap();
    let mut sub = map(MappingConfig {
        subsample: 4,
        ..MappingConfig::default()
    });
    let ss = sub.update(&obs, &seg).unwrap();
    assert_eq!(sf.pixels, 640 * 480);
    assert_eq!(ss.pixels, 160 * 120);
    assert_eq!(ss.cat_threshold, 5, "released threshold at 160x120");
    assert_eq!(sf.cat_threshold, 80);
    // Every subsampled obstacle cell is also a full-resolution obstacle cell.
    let a = full.channel(Channel::Obstacle).unwrap();
    let b = sub.channel(Channel::Obstacle).unwrap();
    assert!(b.iter().zip(a.iter()).all(|(s, f)| *s <= *f));
    let nb = b.iter().filter(|&&v| v != 0).count();
    assert!(nb > 40, "subsampled wall has {nb} cells");
}

#[test]
fn labelled_box_enters_its_category_channel_only_at_its_footprint() {
    let cam = cam(320, 240);
    let chair = SynthBox::new([1.75, -0.25, 0.0], [2.25, 0.25, 0.9], Category::Chair.id());
    let scene = SynthScene {
        boxes: vec![chair],
        ceiling_m: None,
    };
    let (obs, seg) = render(&scene, &cam, Pose::new(0.0, 0.0, 0.0), 0.0, None);
    let mut m = map(MappingConfig::default());
    let st = m.update(&obs, &seg).unwrap();
    assert!(st.category_cells > 5, "{st:?}");
    let g = m.geometry();
    let ch = m.channel(Channel::Category(Category::Chair.id())).unwrap();
    for ((r, c), &v) in ch.indexed_iter() {
        if v != 0 {
            let (x, y) = g.cell_centre(r, c);
            assert!(
                (1.7..=2.3).contains(&x) && (-0.3..=0.3).contains(&y),
                "chair at ({x}, {y})"
            );
        }
    }
    assert_eq!(m.count(Channel::Category(Category::Sofa.id())).unwrap(), 0);
}

#[test]
fn false_target_cells_never_count_as_targets() {
    let cam = cam(320, 240);
    let chair = SynthBox::new([1.75, -0.25, 0.0], [2.25, 0.25, 0.9], Category::Chair.id());
    let scene = SynthScene {
        boxes: vec![chair],
        ceiling_m: None,
    };
    let (obs, seg) = render(&scene, &cam, Pose::new(0.0, 0.0, 0.0), 0.0, None);
    let mut m = map(MappingConfig::default());
    m.update(&obs, &seg).unwrap();
    let cid = Category::Chair.id();
    let n = m.target_cells(cid);
    assert!(n > 0);
    let (r, c) = m.geometry().to_cell(2.0, 0.0).unwrap();
    let moved = m.mark_false_target_near(cid, r as i64, c as i64, 20).unwrap();
    assert_eq!(moved, n);
    assert_eq!(m.target_cells(cid), 0);
    assert_eq!(m.count(Channel::FalseTarget).unwrap(), n);
    assert_eq!(
        m.objects_near(r as i64, c as i64) & 1,
        0,
        "false targets are no objects"
    );
    // Seeing the same object again does not bring it back.
    m.update(&obs, &seg).unwrap();
    assert_eq!(m.target_cells(cid), 0);
    for ((r, c), _) in m.bits().indexed_iter() {
        assert!(!m.is_target(cid, r, c));
    }
    assert!(matches!(
        m.mark_false_target(200, &[(0, 0)]),
        Err(MappingError::Category(200))
    ));
    assert!(m.mark_false_target(cid, &[(5000, 0)]).is_err());
}

#[test]
fn location_channels_current_resets_past_accumulates() {
    let cam = cam(32, 24);
    let scene = SynthScene::empty();
    let mut m = map(MappingConfig::default());
    for i in 0..5 {
        let (obs, seg) = render(&scene, &cam, Pose::new(0.25 * i as f32, 0.0, 0.0), 0.0, None);
        m.update(&obs, &seg).unwrap();
    }
    assert_eq!(m.count(Channel::CurrentLocation).unwrap(), 25);
    let (ar, ac) = m.agent_cell();
    assert!(m.is_set(Channel::CurrentLocation, ar as i64, ac as i64));
    // Past: a 5-cell-wide band from x = 0 to x = 1 m (20 cells + stamp).
    assert_eq!(m.count(Channel::PastLocations).unwrap(), 5 * (20 + 5));
    m.reset();
    assert_eq!(m.count(Channel::PastLocations).unwrap(), 0);
    assert!(m.explored_box().is_none());
}

#[test]
fn obstacle_clearing_removes_phantoms_where_floor_is_seen() {
    let cam = cam(160, 120);
    let mut m = map(MappingConfig::default());
    let g = m.geometry();
    let (r, c) = g.to_cell(1.5, 0.0).unwrap();
    m.set(Channel::Obstacle, r, c, true).unwrap();
    let (obs, seg) = render(&SynthScene::empty(), &cam, Pose::new(0.0, 0.0, 0.0), 0.0, None);
    let st = m.update(&obs, &seg).unwrap();
    assert!(st.cleared_cells >= 1);
    assert!(!m.is_set(Channel::Obstacle, r as i64, c as i64));
    // Looking down does not clear (released code clears at level tilt only).
    m.set(Channel::Obstacle, r, c, true).unwrap();
    let (obs, seg) = render(&SynthScene::empty(), &cam, Pose::new(0.0, 0.0, 0.0), -30.0, None);
    m.update(&obs, &seg).unwrap();
    assert!(m.is_set(Channel::Obstacle, r as i64, c as i64));
}
