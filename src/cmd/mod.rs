//! One file per subcommand: argument parsing and printing only; the work is in the crates.

pub mod ablate;
pub mod bench_bridge;
pub mod bench_detector;
pub mod bench_fmm;
pub mod bench_ipc;
pub mod bench_map;
pub mod bench_record;
pub mod bench_render;
pub mod bench_scaling;
pub mod bench_step;
pub mod bench_verifier;
pub mod calibrate;
pub mod compare;
pub mod contract;
pub mod eval;
pub mod fit_miss;
pub mod graph;
pub mod merge;
pub mod prior;
pub mod record_args;
pub mod replay;
pub mod run;
pub mod scene;
pub mod scene_args;
pub mod soak;
pub mod stage;

/// The furniture folder of a `--furniture` choice: "sweethome3d" is the Sweet Home 3D catalog as
/// the data search finds it (an error listing the places looked in and naming the package when
/// there is none), "procedural" the box furniture ("").
pub fn furniture_dir(choice: &str) -> anyhow::Result<String> {
    match choice {
        "procedural" => Ok(String::new()),
        "sweethome3d" => {
            let dir = th_world::assets::locate_sh3d_catalog("")
                .map_err(|e| anyhow::anyhow!("--furniture sweethome3d: {e}"))?;
            Ok(dir.display().to_string())
        }
        other => anyhow::bail!("unknown --furniture {other}: use sweethome3d or procedural"),
    }
}
