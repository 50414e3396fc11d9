//! Real furniture in procedural houses (issue 2 item 7): a post-pass over a generated [`Scene`]
//! that replaces each instance's box-assembled triangles with a catalog mesh
//! ([`FurnitureCatalog`]) fitted into the instance's existing AABB. Instance ids, classes and
//! boxes stay as generated, so episodes and metrics keep their footprint semantics.
//!
//! The procedural primitives remain the zero-install default (`furniture_dir = ""`).

use crate::assets::{FurnitureCatalog, FurnitureMesh};
use crate::config::{FurnitureChoice, FurnitureSource, WorldConfig};
use crate::error::WorldError;
use crate::scene::Scene;
use std::path::PathBuf;

/// Default texture-noise amplitude when an instance had no triangles to inherit it from.
const DEFAULT_NOISE: f32 = 0.04;

/// Loads the catalog named by `cfg.furniture_dir` / `cfg.furniture_source`; `None` when the
/// directory is empty (procedural boxes). The error names the folder and the loader's reason.
pub fn load_catalog(cfg: &WorldConfig) -> Result<Option<FurnitureCatalog>, WorldError> {
    let (dir, source) = match cfg.furniture {
        FurnitureChoice::Procedural => return Ok(None),
        FurnitureChoice::Auto if cfg.furniture_dir.is_empty() => return Ok(None),
        FurnitureChoice::Auto => (PathBuf::from(&cfg.furniture_dir), cfg.furniture_source),
        FurnitureChoice::Sweethome3d if cfg.furniture_dir.is_empty() => (
            crate::assets::locate_sh3d_catalog("")?,
            FurnitureSource::Sweethome3d,
        ),
        FurnitureChoice::Sweethome3d => (PathBuf::from(&cfg.furniture_dir), FurnitureSource::Sweethome3d),
    };
    let dir = dir.as_path();
    let loaded = match source {
        FurnitureSource::ObjDir => FurnitureCatalog::load_dir(dir),
        FurnitureSource::Sweethome3d => FurnitureCatalog::load_sweethome3d(dir),
    };
    let bad = |reason: String| WorldError::BadConfig {
        field: "furniture_dir",
        value: format!("{} ({reason})", dir.display()),
        why: "cannot load a furniture catalog there; install it (apt-get install sweethome3d-furniture), \
              set furniture_source to match the folder (obj_dir or sweethome3d), or set \
              furniture = \"procedural\" for procedural boxes",
    };
    match loaded {
        Ok(cat) if cat.is_empty() => Err(bad("no mesh of a known class".into())),
        Ok(cat) => Ok(Some(cat)),
        Err(e) => Err(bad(e.to_string())),
    }
}

/// SplitMix64 finaliser: the deterministic pick of a mesh from (scene seed, instance id).
fn mix(seed: u64, id: u16) -> u64 {
    let mut z = seed ^ (u64::from(id).wrapping_add(1)).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The mesh turned 90° about z (unit box `(x, y)` → `(1 - y, x)`), width and depth swapped.
fn rotated_quarter(m: &FurnitureMesh) -> FurnitureMesh {
    FurnitureMesh {
        vertices: m.vertices.iter().map(|v| [1.0 - v[1], v[0], v[2]]).collect(),
        size_m: [m.size_m[1], m.size_m[0], m.size_m[2]],
        ..m.clone()
    }
}

/// Replaces every instance whose class has catalog meshes; returns how many were swapped.
///
/// Deterministic: the same scene and catalog give the same mesh, byte for byte. A mesh whose
/// long side lies across the box's long side is turned 90° so it is not stretched.
pub fn swap_furniture(scene: &mut Scene, catalog: &FurnitureCatalog) -> usize {
    let mut swapped = 0;
    for inst in &scene.instances {
        let list = catalog.get(inst.class);
        if list.is_empty() || inst.id == 0 {
            continue;
        }
        let ext = [0, 1, 2].map(|a| inst.max[a] - inst.min[a]);
        if !ext.iter().all(|e| e.is_finite() && *e > 0.0) {
            continue;
        }
        let pick = &list[(mix(scene.seed, inst.id) % list.len() as u64) as usize];
        let mesh = &mut scene.mesh;
        let noise = mesh
            .triangles
            .iter()
            .find(|t| t.instance == inst.id)
            .and_then(|t| mesh.materials.get(t.material as usize))
            .map_or(DEFAULT_NOISE, |m| m.noise);
        // Orphaned vertices are left in place: triangles index them, nothing else does.
        mesh.triangles.retain(|t| t.instance != inst.id);
        let across = (pick.size_m[0] > pick.size_m[1]) != (ext[0] > ext[1]);
        if across && (pick.size_m[0] - pick.size_m[1]).abs() > 0.05 {
            rotated_quarter(pick).place(mesh, inst.min, inst.max, inst.id, noise);
        } else {
            pick.place(mesh, inst.min, inst.max, inst.id, noise);
        }
        swapped += 1;
    }
    swapped
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assets::DEFAULT_SH3D_DIR;
    use crate::procgen::{generate_scene, Preset};
    use crate::render::{CameraPose, Frame, Renderer};
    use std::path::Path;
    use th_types::CameraIntrinsics;

    #[test]
    fn empty_dir_means_procedural_and_bad_dir_is_named() {
        let cfg = WorldConfig::default();
        assert!(load_catalog(&cfg).expect("default").is_none());
        let cfg = WorldConfig {
            furniture_dir: "/nonexistent/furniture-x".into(),
            furniture_source: FurnitureSource::ObjDir,
            ..WorldConfig::default()
        };
        let e = load_catalog(&cfg).expect_err("missing folder");
        assert!(e.to_string().contains("/nonexistent/furniture-x"), "{e}");
        let e = crate::EmbeddedWorld::new(&cfg).err().expect("world fails");
        assert!(e.to_string().contains("furniture_dir"), "{e}");
    }

    #[test]
    fn sweethome3d_furniture_keeps_instances_and_renders() {
        let Some(cfg) = sh3d_config(th_extras::test_name!()) else {
            return;
        };
        let cat = load_catalog(&cfg).expect("catalog").expect("some");
        let plain = generate_scene(Preset::Hm3dV2, 11).expect("scene");
        let mut real = plain.clone();
        let n = swap_furniture(&mut real, &cat);
        assert!(n > 0, "no instance swapped");
        assert_eq!(real.instances, plain.instances, "ids, classes, AABBs unchanged");
        assert!(real.mesh.triangles.len() > plain.mesh.triangles.len());
        let mut again = plain.clone();
        swap_furniture(&mut again, &cat);
        assert_eq!(again.mesh, real.mesh, "deterministic");
        // Every swapped instance's triangles are catalog triangles inside its box.
        let swapped: Vec<_> = real
            .instances
            .iter()
            .filter(|i| !cat.get(i.class).is_empty())
            .collect();
        for inst in &swapped {
            for t in real.mesh.triangles.iter().filter(|t| t.instance == inst.id) {
                assert_eq!(t.class, inst.class as u8);
                for v in t.idx.map(|i| real.mesh.vertices[i as usize]) {
                    assert!((0..3).all(|a| v[a] >= inst.min[a] - 1e-4 && v[a] <= inst.max[a] + 1e-4));
                }
            }
        }
        // Render from in front of a swapped instance: it is seen.
        let intr = CameraIntrinsics {
            width: 64,
            height: 48,
            ..CameraIntrinsics::default()
        };
        let mut r = Renderer::new(&real.mesh);
        let mut f = Frame::new(&intr);
        let mut seen = 0;
        for inst in swapped.iter().take(6) {
            let c = [0, 1, 2].map(|a| 0.5 * (inst.min[a] + inst.max[a]));
            let half = 0.5 * (inst.max[0] - inst.min[0]).max(inst.max[1] - inst.min[1]);
            for k in 0..4 {
                let yaw = k as f32 * std::f32::consts::FRAC_PI_2;
                let d = half + 0.8;
                let cam = CameraPose {
                    position: [c[0] - d * yaw.cos(), c[1] - d * yaw.sin(), 1.2],
                    yaw,
                    tilt_deg: -30.0,
                };
                r.render(&cam, &intr, f.output()).expect("render");
                if f.instance.contains(&inst.id) {
                    seen += 1;
                    break;
                }
            }
        }
        eprintln!(
            "swapped {n} of {} instances; triangles {} -> {}; {seen} of {} probed visible",
            real.instances.len(),
            plain.mesh.triangles.len(),
            real.mesh.triangles.len(),
            swapped.len().min(6)
        );
        assert!(seen > 0, "no swapped instance visible in any render");
    }

    fn sh3d_config(test: &str) -> Option<WorldConfig> {
        let ok = Path::new(DEFAULT_SH3D_DIR).is_dir();
        if !th_extras::need(th_extras::FURNITURE, ok, test) {
            return None;
        }
        Some(WorldConfig {
            furniture_dir: DEFAULT_SH3D_DIR.into(),
            furniture_source: FurnitureSource::Sweethome3d,
            ..WorldConfig::default()
        })
    }

    #[test]
    fn embedded_world_uses_the_catalog() {
        let Some(cfg) = sh3d_config(th_extras::test_name!()) else {
            return;
        };
        let cat = load_catalog(&cfg).expect("catalog").expect("some");
        // The world builds an episode with the catalog on, in a swapped scene.
        let small = WorldConfig {
            episodes: 1,
            episodes_per_scene: 1,
            width: 160,
            height: 120,
            viewpoint_render_width: 40,
            viewpoint_render_height: 30,
            viewpoint_stride_cells: 5,
            ..cfg
        };
        let w = crate::EmbeddedWorld::new(&small).expect("world with real furniture");
        let s = &w.scenes()[0].scene;
        let mut procedural = generate_scene(Preset::Hm3dV2, s.seed).expect("scene");
        assert_eq!(s.instances, procedural.instances);
        swap_furniture(&mut procedural, &cat);
        assert_eq!(
            s.mesh, procedural.mesh,
            "world applies the same deterministic swap"
        );
    }
}
