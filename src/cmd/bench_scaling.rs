//! `trihelper bench scaling`: how the cost grows with the work. Render at three image sizes,
//! map update and frontier extraction at three map sizes, FMM at four grid sizes, and the
//! multi-process pipeline (per-stage step time, resident memory per stage process, shared
//! memory in total) at each image size the messages hold. Markdown table on stderr, last
//! stdout line JSON.

use serde_json::json;
use std::time::{Duration, Instant};
use th_types::CameraIntrinsics;
use trihelper_runtime::config::Mode;
use trihelper_runtime::supervisor::MultiProcessRunner;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scene preset of the render and pipeline runs.
    #[arg(long, default_value = "hm3d-v2")]
    preset: String,
    /// Frames per image size (render) and per map size (map update).
    #[arg(long, default_value_t = 100)]
    frames: usize,
    /// FMM solves per grid size.
    #[arg(long, default_value_t = 5)]
    repeat: usize,
    /// Pipeline episodes per image size, and their step limit.
    #[arg(long, default_value_t = 2)]
    episodes: usize,
    #[arg(long, default_value_t = 100)]
    max_steps: u32,
    /// Skip the multi-process pipeline runs.
    #[arg(long)]
    no_pipeline: bool,
}

const IMAGE_SIZES: [(u32, u32); 3] = [(320, 240), (640, 480), (1280, 960)];
const MAP_SIZES: [u32; 3] = [480, 960, 1920];
const FMM_SIZES: [usize; 4] = [240, 480, 960, 1920];

pub fn run(a: Args) -> anyhow::Result<()> {
    let mut out = serde_json::Map::new();
    let mut table = vec![
        "| work | size | median ms | p99 ms | per 1k units µs |".to_string(),
        "|---|---|---|---|---|".to_string(),
    ];
    // Render: the full frame and depth + labels only (what the default pipeline reads).
    let preset = th_world::Preset::from_name(&a.preset)?;
    let scene = th_world::generate_scene(preset, 0)?;
    let mut render = Vec::new();
    for (w, h) in IMAGE_SIZES {
        let intr = CameraIntrinsics {
            width: w,
            height: h,
            ..CameraIntrinsics::default()
        };
        eprintln!("bench scaling: render {w}x{h}");
        let r = th_world::render::bench::run_bench(&scene, a.frames, &intr, 0xbe7c)?;
        let kpx = (w * h) as f64 / 1e3;
        table.push(format!(
            "| render, rgb + depth + labels | {w}x{h} | {:.2} | {:.2} | {:.2} per kpx |",
            r.median_ms,
            r.p99_ms,
            r.median_ms * 1e3 / kpx
        ));
        table.push(format!(
            "| render, depth + labels | {w}x{h} | {:.2} | {:.2} | {:.2} per kpx |",
            r.depth_labels_median_ms,
            r.depth_labels_p99_ms,
            r.depth_labels_median_ms * 1e3 / kpx
        ));
        render.push(json!({"width": w, "height": h, "median_ms": r.median_ms, "p99_ms": r.p99_ms,
            "depth_labels_median_ms": r.depth_labels_median_ms, "depth_labels_p99_ms": r.depth_labels_p99_ms}));
    }
    out.insert("render".into(), json!(render));
    // Map update (640x480 frames) and frontier extraction at three map sizes.
    let mut map = Vec::new();
    for n in MAP_SIZES {
        let cfg = th_mapping::MappingConfig {
            map_rows: n,
            map_cols: n,
            ..th_mapping::MappingConfig::default()
        };
        cfg.validate()?;
        let opts = th_mapping::bench::BenchOptions {
            frames: a.frames,
            config: cfg,
            ..th_mapping::bench::BenchOptions::default()
        };
        eprintln!("bench scaling: map {n}x{n}");
        let r = th_mapping::bench::run(&opts, &mut |_| {})?;
        let kcells = (n * n) as f64 / 1e3;
        table.push(format!(
            "| map update (640x480 frame) | {n}² | {:.2} | {:.2} | {:.3} per kcell |",
            r.update_median_ms,
            r.update_p99_ms,
            r.update_median_ms * 1e3 / kcells
        ));
        table.push(format!(
            "| frontiers, agent window / whole map | {n}² | {:.2} / {:.2} | {:.2} | {:.3} per kcell |",
            r.frontier_median_ms,
            r.frontier_full_map_median_ms,
            r.frontier_p99_ms,
            r.frontier_full_map_median_ms * 1e3 / kcells
        ));
        map.push(json!({"side": n, "update_median_ms": r.update_median_ms, "update_p99_ms": r.update_p99_ms,
            "frontier_median_ms": r.frontier_median_ms, "frontier_full_map_median_ms": r.frontier_full_map_median_ms}));
    }
    out.insert("map".into(), json!(map));
    // FMM on generated grids.
    let mut fmm = Vec::new();
    for n in FMM_SIZES {
        let opts = th_planner::bench::BenchOptions {
            size: n,
            repeat: a.repeat.max(1),
            ..th_planner::bench::BenchOptions::default()
        };
        eprintln!("bench scaling: fmm {n}x{n}");
        let r = th_planner::bench::run(&opts, &mut std::io::sink())?;
        let kcells = (n * n) as f64 / 1e3;
        table.push(format!(
            "| FMM solve | {n}² | {:.2} | {:.2} | {:.3} per kcell |",
            r.median_ms,
            r.p99_ms,
            r.median_ms * 1e3 / kcells
        ));
        fmm.push(json!({"side": n, "median_ms": r.median_ms, "p99_ms": r.p99_ms, "reachable": r.reachable}));
    }
    out.insert("fmm".into(), json!(fmm));
    if !a.no_pipeline {
        out.insert("pipeline".into(), json!(pipeline(&a, &mut table)?));
    }
    for line in &table {
        eprintln!("{line}");
    }
    println!("{}", serde_json::Value::Object(out));
    Ok(())
}

/// The multi-process pipeline in lockstep at each image size the observation message holds.
fn pipeline(a: &Args, table: &mut Vec<String>) -> anyhow::Result<Vec<serde_json::Value>> {
    let mut rows = Vec::new();
    let max_px = th_types::observation::MAX_PIXELS as u32;
    for (w, h) in IMAGE_SIZES {
        if w * h > max_px {
            eprintln!(
                "bench scaling: pipeline {w}x{h} skipped: the observation message holds at most {max_px} pixels"
            );
            table.push(format!(
                "| pipeline | {w}x{h} | – | – | beyond the message capacity ({max_px} px) |"
            ));
            continue;
        }
        let mut src = trihelper_runtime::config::ConfigSources {
            method: trihelper_runtime::config::parse_method("trihelper"),
            ..Default::default()
        };
        src.set("world.preset", a.preset.clone());
        src.set("world.width", w as i64);
        src.set("world.height", h as i64);
        src.set("world.max_steps", a.max_steps as i64);
        src.set("world.episodes", a.episodes as i64);
        let mut cfg = trihelper_runtime::config::AppConfig::load(&src)?;
        cfg.runtime.mode = Mode::Lockstep;
        let mut mp = MultiProcessRunner::new(&cfg)?;
        eprintln!("bench scaling: pipeline {w}x{h}");
        let shm = ShmSampler::start();
        let r = super::bench_step::run_mode(&mut mp, a.episodes, None, "scaling")?;
        let (shm_size, shm_touched) = shm.stop();
        let rss = mp
            .last_report
            .as_ref()
            .map(|r| r.stage_rss_kib.clone())
            .unwrap_or_default();
        let mut stages = serde_json::Map::new();
        for (k, hst) in &r.hists {
            let p50 = hst.quantile_us(0.5) / 1e3;
            let rss_k = rss.get(k).map(|v| v[1]);
            stages.insert(
                k.clone(),
                json!({"p50_ms": p50, "p99_ms": hst.quantile_us(0.99) / 1e3, "rss_kib": rss_k}),
            );
            table.push(format!(
                "| pipeline stage {k} | {w}x{h} | {p50:.2} | {:.2} | RSS {} |",
                hst.quantile_us(0.99) / 1e3,
                rss_k.map_or("–".to_string(), |v| format!("{:.1} MiB", v as f64 / 1024.0))
            ));
        }
        table.push(format!(
            "| shared memory, all services | {w}x{h} | – | – | {:.1} MiB reserved, {:.1} MiB touched |",
            shm_size as f64 / (1 << 20) as f64,
            shm_touched as f64 / (1 << 20) as f64
        ));
        rows.push(
            json!({"width": w, "height": h, "steps": r.steps, "stages": stages,
            "shm_reserved_bytes": shm_size, "shm_touched_bytes": shm_touched}),
        );
    }
    Ok(rows)
}

/// Polls `/dev/shm` while a run goes on: the largest total file size (what the services
/// reserve) and allocated blocks (what was touched), above what was there before.
struct ShmSampler {
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    handle: std::thread::JoinHandle<(u64, u64)>,
}

impl ShmSampler {
    fn start() -> ShmSampler {
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let flag = stop.clone();
        let handle = std::thread::spawn(move || {
            let base = shm_usage();
            let (mut size, mut touched) = (0u64, 0u64);
            let t0 = Instant::now();
            while !flag.load(std::sync::atomic::Ordering::Relaxed) {
                let (s, t) = shm_usage();
                size = size.max(s.saturating_sub(base.0));
                touched = touched.max(t.saturating_sub(base.1));
                std::thread::sleep(Duration::from_millis(if t0.elapsed().as_secs() < 5 {
                    50
                } else {
                    250
                }));
            }
            (size, touched)
        });
        ShmSampler { stop, handle }
    }

    fn stop(self) -> (u64, u64) {
        self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
        self.handle.join().unwrap_or((0, 0))
    }
}

fn shm_usage() -> (u64, u64) {
    use std::os::unix::fs::MetadataExt;
    let Ok(dir) = std::fs::read_dir("/dev/shm") else {
        return (0, 0);
    };
    dir.flatten()
        .filter_map(|e| e.metadata().ok())
        .filter(|m| m.is_file())
        .fold((0, 0), |(s, t), m| (s + m.len(), t + m.blocks() * 512))
}
