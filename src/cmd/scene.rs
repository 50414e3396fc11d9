//! `trihelper scene`: writes a top-down map and the start frames of a generated scene's first
//! episode.

use std::path::PathBuf;
use th_world::config::WorldConfig;
use th_world::pictures::write_scene_pictures;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// House/episode preset: gibson, hm3d-v2, hm3d-v1.
    #[arg(long, default_value = "hm3d-v2")]
    pub preset: String,
    /// Run seed (the scene seed derives from it).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output folder for topdown.png, rgb.png, depth.png, semantic.png.
    #[arg(long)]
    pub png: PathBuf,
    /// Frame width, pixels.
    #[arg(long, default_value_t = 640)]
    pub width: u32,
    /// Frame height, pixels.
    #[arg(long, default_value_t = 480)]
    pub height: u32,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let cfg = WorldConfig {
        preset: args.preset,
        seed: args.seed,
        width: args.width,
        height: args.height,
        ..WorldConfig::default()
    };
    let out = write_scene_pictures(&cfg, &args.png)?;
    for f in &out.files {
        println!("wrote {}", f.display());
    }
    println!(
        "{{\"episode\":\"{}\",\"category\":\"{}\",\"d0_m\":{:.3},\"rooms\":{},\"instances\":{},\"triangles\":{},\"navigable_m2\":{:.1}}}",
        out.episode_id, out.category, out.d0, out.rooms, out.instances, out.triangles, out.navigable_m2
    );
    Ok(())
}
