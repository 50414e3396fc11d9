//! Render speed of one generated house without the rest of the workspace:
//! `cargo run --release -p th-world --example render_bench -- [preset] [frames] [seed]`
//! (defaults `hm3d-v2 300 0`). Prints the bench report as one JSON line, as
//! `trihelper bench render` does.
use th_types::CameraIntrinsics;
use th_world::render::bench;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let preset = th_world::Preset::from_name(args.first().map_or("hm3d-v2", String::as_str))?;
    let frames: usize = args.get(1).map_or(Ok(300), |s| s.parse())?;
    let seed: u64 = args.get(2).map_or(Ok(0), |s| s.parse())?;
    let scene = th_world::generate_scene(preset, seed)?;
    let report = bench::run_bench(&scene, frames, &CameraIntrinsics::default(), 1)?;
    println!("{}", serde_json::to_string(&report)?);
    Ok(())
}
