//! The map picture and the config file.

mod common;

use common::*;
use th_mapping::render::{render_map, save_map_png, RenderOptions, CATEGORY_COLOURS};
use th_mapping::synth::{apartment_trajectory, SynthScene};
use th_mapping::{Channel, EuclideanCost, MappingConfig, MappingError};
use th_types::Category;

#[test]
fn picture_shows_channels_frontiers_and_false_targets() {
    let cam = cam(160, 120);
    let scene = SynthScene::apartment();
    let mut m = map(MappingConfig::default());
    let traj = apartment_trajectory(30);
    for (pose, tilt) in &traj {
        let (obs, seg) = render(&scene, &cam, *pose, *tilt, None);
        m.update(&obs, &seg).unwrap();
    }
    let set = m.frontiers(&EuclideanCost { resolution_m: 0.05 });
    assert!(!set.frontiers.is_empty());
    let poses: Vec<_> = traj.iter().map(|p| p.0).collect();
    let opts = RenderOptions {
        crop: Some([0, 0, m.rows(), m.cols()]),
        margin_cells: 0,
        scale: 1,
        north_up: false,
    };
    let goal = (set.frontiers[0].row, set.frontiers[0].col);
    let img = render_map(&m, Some(&set), &poses, Some(goal), &opts);
    assert_eq!(img.dimensions(), (960, 960));
    let obst = m.channel(Channel::Obstacle).unwrap();
    let bits = m.bits();
    let ((r, c), _) = obst
        .indexed_iter()
        .find(|((r, c), &v)| {
            v != 0 && bits[(*r, *c)] & th_mapping::map::CATEGORY_BITS == 0 && {
                let (gr, gc) = (goal.0 as usize, goal.1 as usize);
                r.abs_diff(gr) > 10 || c.abs_diff(gc) > 10
            }
        })
        .unwrap();
    assert_eq!(img.get_pixel(c as u32, r as u32).0, [153, 153, 153]);
    assert_eq!(img.get_pixel(0, 0).0, [255, 255, 255], "unknown is white");
    let sofa = m.channel(Channel::Category(Category::Sofa.id())).unwrap();
    if let Some(((r, c), _)) = sofa.indexed_iter().find(|(_, &v)| v != 0) {
        assert_eq!(
            img.get_pixel(c as u32, r as u32).0,
            CATEGORY_COLOURS[Category::Sofa.id() as usize]
        );
        m.mark_false_target_near(Category::Sofa.id(), r as i64, c as i64, 40)
            .unwrap();
        let img = render_map(&m, None, &[], None, &opts);
        let hatched = (0..m.rows())
            .flat_map(|r| (0..m.cols()).map(move |c| (r, c)))
            .filter(|&(r, c)| img.get_pixel(c as u32, r as u32).0 == [255, 0, 255])
            .count();
        assert!(hatched > 0);
    }
    // North-up flips rows: map row r is picture row rows - 1 - r.
    let up = render_map(
        &m,
        None,
        &[],
        None,
        &RenderOptions {
            north_up: true,
            ..opts.clone()
        },
    );
    assert_eq!(
        up.get_pixel(c as u32, (m.rows() - 1 - r) as u32).0,
        [153, 153, 153]
    );
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("mapping_picture.png");
    save_map_png(
        &path,
        &m,
        Some(&set),
        &poses,
        Some(goal),
        &RenderOptions::default(),
    )
    .unwrap();
    assert!(std::fs::metadata(&path).unwrap().len() > 1000);
    let bad = std::path::Path::new("/nonexistent-dir/x.png");
    assert!(matches!(
        save_map_png(bad, &m, None, &[], None, &RenderOptions::default()),
        Err(MappingError::Image { .. })
    ));
}

#[test]
fn config_file_matches_defaults_and_bad_values_are_rejected() {
    let text = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/../../config/mapping.toml"));
    let cfg = MappingConfig::from_toml_str(text).unwrap();
    assert_eq!(cfg, MappingConfig::default());
    assert!(MappingConfig::from_toml_str("[mapping]\nsubsample = 0\n").is_err());
    assert!(MappingConfig::from_toml_str("[mapping]\nno_such_key = 1\n").is_err());
    assert!(MappingConfig::from_toml_str("[mapping]\nresolution_m = nan\n").is_err());
    let c = MappingConfig::from_toml_str("[mapping]\nfrontier_boundary = \"explored_unknown\"\n").unwrap();
    assert_eq!(c.frontier_boundary, th_mapping::FrontierBoundary::ExploredUnknown);
    assert!(th_mapping::SemanticMap::new(MappingConfig {
        frontier_max: 99,
        ..MappingConfig::default()
    })
    .is_err());
}
