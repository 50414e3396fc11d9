//! `trihelper bench render`: rasterizer frame time over random agent poses in a generated house.

use anyhow::Context;
use th_types::CameraIntrinsics;
use th_world::render::bench;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scene preset (gibson, hm3d-v2, hm3d-v1), or `synthetic` for the renderer's own
    /// box-assembled benchmark house.
    #[arg(long, default_value = "hm3d-v2")]
    preset: String,
    /// Scene seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Frames to time (after a short warm-up).
    #[arg(long, default_value_t = 500)]
    frames: usize,
    /// Image width, pixels.
    #[arg(long, default_value_t = 640)]
    width: u32,
    /// Image height, pixels.
    #[arg(long, default_value_t = 480)]
    height: u32,
    #[command(flatten)]
    scenes: super::scene_args::SceneArgs,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let scene = if args.scenes.is_set() {
        // The first storey of the first building: the frames the agent would see there.
        let mut w = th_world::WorldConfig::default();
        args.scenes.apply_world(&mut w)?;
        anyhow::ensure!(
            !w.scene.is_empty(),
            "bench render times a scene file: pass --scene FILE (a dataset names several)"
        );
        let b = th_world::scene_files::load_buildings(&w)?;
        b.into_iter()
            .flat_map(|b| b.scenes)
            .next()
            .context("the scene gave no storey")?
    } else if args.preset == "synthetic" {
        bench::synthetic_house(args.seed)
    } else {
        let preset = th_world::Preset::from_name(&args.preset)?;
        th_world::generate_scene(preset, args.seed)
            .with_context(|| format!("generating preset {} seed {}", args.preset, args.seed))?
    };
    let intr = CameraIntrinsics {
        width: args.width,
        height: args.height,
        ..CameraIntrinsics::default()
    };
    eprintln!(
        "bench render: scene {} ({} triangles), {} frames at {}x{}",
        scene.name,
        scene.mesh.triangles.len(),
        args.frames,
        args.width,
        args.height
    );
    let report = bench::run_bench(&scene, args.frames, &intr, args.seed ^ 0xbe7c)?;
    println!("{}", serde_json::to_string(&report)?);
    Ok(())
}
