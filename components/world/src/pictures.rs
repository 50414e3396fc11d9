//! Pictures of a world: the top-down map of the first episode's scene and the RGB, depth and
//! semantic frames from its start pose (`trihelper scene`).

use crate::config::WorldConfig;
use crate::env::EmbeddedWorld;
use crate::error::WorldError;
use crate::topdown::{class_colour, render_topdown};
use image::{GrayImage, Luma, RgbImage};
use std::path::{Path, PathBuf};
use th_types::{Environment, GtFrame, Observation, Oracle};

/// What [`write_scene_pictures`] wrote, plus a summary of the scene and episode.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenePictures {
    pub files: Vec<PathBuf>,
    pub episode_id: String,
    pub category: String,
    pub d0: f32,
    pub rooms: usize,
    pub instances: usize,
    pub triangles: usize,
    pub navigable_m2: f32,
    /// Distinct object instances in the start frame.
    pub visible_instances: usize,
    /// Storeys pictured.
    pub floors: usize,
}

fn save(img_res: image::ImageResult<()>, path: &Path) -> Result<(), WorldError> {
    img_res.map_err(|e| WorldError::Io {
        path: path.display().to_string(),
        why: e.to_string(),
    })
}

/// Builds the first episode of `cfg` and writes `topdown.png`, `rgb.png`, `depth.png` (grey,
/// black = no reading, white = max depth) and `semantic.png` (class colours) into `dir`. A loaded
/// building with several storeys gets one set per storey, named `*_floorK.png`.
pub fn write_scene_pictures(cfg: &WorldConfig, dir: &Path) -> Result<ScenePictures, WorldError> {
    // Loaded buildings: one episode per storey and round, so every storey gets its pictures.
    let cfg = if cfg.loads_scenes() {
        WorldConfig {
            episodes: cfg.episodes.clamp(1, 16),
            episodes_per_scene: 1,
            ..cfg.clone()
        }
    } else {
        WorldConfig {
            episodes: 1,
            ..cfg.clone()
        }
    };
    let mut world = EmbeddedWorld::new(&cfg)?;
    std::fs::create_dir_all(dir).map_err(|e| WorldError::Io {
        path: dir.display().to_string(),
        why: e.to_string(),
    })?;
    // The first episode of every scene (storey).
    let mut firsts: Vec<usize> = Vec::new();
    for k in 0..world.scenes().len() {
        if let Some(i) = world.episode_specs().iter().position(|e| e.scene_index == k) {
            firsts.push(i);
        }
    }
    let several = firsts.len() > 1;
    let mut files = Vec::new();
    let mut first: Option<ScenePictures> = None;
    for (k, &i) in firsts.iter().enumerate() {
        let suffix = if several {
            format!("_floor{k}")
        } else {
            String::new()
        };
        let pics = episode_pictures(&mut world, &cfg, i, dir, &suffix, &mut files)?;
        first.get_or_insert(pics);
    }
    let mut out = first.ok_or(WorldError::NoValidEpisode {
        preset: cfg.preset.clone(),
        seed: cfg.seed,
        tried: 1,
        why: "the world has no episode".into(),
    })?;
    out.files = files;
    out.floors = firsts.len();
    Ok(out)
}

/// The top-down map (start, goal instances, viewpoints) and the start frames of episode `i`.
fn episode_pictures(
    world: &mut EmbeddedWorld,
    cfg: &WorldConfig,
    i: usize,
    dir: &Path,
    suffix: &str,
    files: &mut Vec<PathBuf>,
) -> Result<ScenePictures, WorldError> {
    let mut obs = Observation::new_boxed();
    world
        .reset(i, &mut obs)
        .map_err(|e| WorldError::Render(e.to_string()))?;
    let mut gt = GtFrame::new_boxed();
    world.gt_frame(&mut gt);
    let (w, h) = (obs.width() as u32, obs.height() as u32);
    let spec = world.episode_spec(i).cloned().ok_or(WorldError::NoValidEpisode {
        preset: cfg.preset.clone(),
        seed: cfg.seed,
        tried: 1,
        why: format!("the world has no episode {i}"),
    })?;
    let bundle = world
        .bundle_for(i)
        .ok_or(WorldError::Render(format!("episode {i} has no scene")))?;
    let top = render_topdown(&bundle.scene, &bundle.grid, Some(&spec), &[]);
    let p = dir.join(format!("topdown{suffix}.png"));
    save(top.save(&p), &p)?;
    files.push(p);
    let rgb =
        RgbImage::from_raw(w, h, obs.rgb_slice().to_vec()).ok_or(WorldError::Render("rgb size".into()))?;
    let p = dir.join(format!("rgb{suffix}.png"));
    save(rgb.save(&p), &p)?;
    files.push(p);
    let maxd = cfg.max_depth_m;
    let depth = GrayImage::from_fn(w, h, |x, y| {
        let d = obs.depth_slice()[(y * w + x) as usize];
        Luma([if d > 0.0 {
            (40.0 + 215.0 * (d / maxd).clamp(0.0, 1.0)) as u8
        } else {
            0
        }])
    });
    let p = dir.join(format!("depth{suffix}.png"));
    save(depth.save(&p), &p)?;
    files.push(p);
    let sem = RgbImage::from_fn(w, h, |x, y| {
        image::Rgb(class_colour(gt.class[(y * w + x) as usize]))
    });
    let p = dir.join(format!("semantic{suffix}.png"));
    save(sem.save(&p), &p)?;
    files.push(p);
    Ok(ScenePictures {
        files: Vec::new(),
        episode_id: spec.id.clone(),
        category: spec.category.name().into(),
        d0: spec.d0,
        rooms: bundle.scene.rooms.len(),
        instances: bundle.scene.instances.len(),
        triangles: bundle.scene.mesh.triangles.len(),
        navigable_m2: bundle.grid.island_area_m2(bundle.grid.largest_island),
        floors: 1,
        visible_instances: {
            let mut ids: Vec<u16> = gt.instance[..gt.pixels()]
                .iter()
                .copied()
                .filter(|&i| i != 0)
                .collect();
            ids.sort_unstable();
            ids.dedup();
            ids.len()
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pictures_are_written_and_bad_input_is_an_error() {
        let dir = std::env::temp_dir().join(format!("th-world-pictures-{}", std::process::id()));
        let cfg = WorldConfig {
            preset: "gibson".into(),
            width: 80,
            height: 60,
            viewpoint_stride_cells: 4,
            ..WorldConfig::default()
        };
        let out = write_scene_pictures(&cfg, &dir).expect("pictures");
        assert_eq!(out.files.len(), 4);
        for f in &out.files {
            assert!(
                std::fs::metadata(f).map(|m| m.len() > 100).unwrap_or(false),
                "{f:?}"
            );
        }
        let _ = std::fs::remove_dir_all(&dir);
        let bad = WorldConfig {
            preset: "nope".into(),
            ..cfg
        };
        assert!(write_scene_pictures(&bad, &dir).is_err());
    }

    /// Writes full-size pictures for the docs: `TH_SCENE_PNG_DIR=docs/img cargo test -p th-world
    /// --lib docs_pictures -- --ignored` (the `trihelper scene` command does the same).
    #[test]
    #[ignore]
    fn docs_pictures() {
        let Ok(dir) = std::env::var("TH_SCENE_PNG_DIR") else {
            return;
        };
        let preset = std::env::var("TH_SCENE_PRESET").unwrap_or_else(|_| "hm3d-v2".into());
        let seed = std::env::var("TH_SCENE_SEED")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(0);
        let cfg = WorldConfig {
            preset,
            seed,
            ..WorldConfig::default()
        };
        let out = write_scene_pictures(&cfg, Path::new(&dir)).expect("pictures");
        eprintln!("{out:?}");
    }
}
