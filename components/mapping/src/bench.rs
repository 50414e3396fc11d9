//! The `trihelper bench map` measurement: map updates from procedural 640x480 frames along an
//! apartment walk, and frontier extraction on the resulting 960x960 map.

use crate::synth::{apartment_trajectory, SynthScene};
use crate::{EuclideanCost, MappingConfig, MappingError, SemanticMap};
use serde::Serialize;
use std::time::Instant;
use th_types::clock::{ms_since, thread_cpu_ms};
use th_types::stats::quantile;
use th_types::{CameraIntrinsics, Observation, Segmentation};

/// What to measure.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchOptions {
    /// Frames (map updates) to time.
    pub frames: usize,
    pub width: u32,
    pub height: u32,
    /// Map config (subsample, map size, frontier options).
    pub config: MappingConfig,
}

impl Default for BenchOptions {
    fn default() -> Self {
        BenchOptions {
            frames: 200,
            width: 640,
            height: 480,
            config: MappingConfig::default(),
        }
    }
}

/// Timings in milliseconds (single thread) and what the map looked like at the end.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BenchReport {
    pub frames: usize,
    pub width: u32,
    pub height: u32,
    pub subsample: u32,
    pub map_rows: u32,
    pub map_cols: u32,
    pub update_median_ms: f64,
    pub update_p99_ms: f64,
    pub update_mean_ms: f64,
    /// Thread CPU time per update (excludes time the thread was preempted on a busy machine).
    pub update_cpu_median_ms: f64,
    pub update_cpu_p99_ms: f64,
    /// Frontier extraction after every update, default config (agent window).
    pub frontier_median_ms: f64,
    pub frontier_p99_ms: f64,
    pub frontier_cpu_median_ms: f64,
    /// Frontier extraction over the whole explored part of the map (`frontier_window_only` off).
    pub frontier_full_map_median_ms: f64,
    pub frontier_full_map_cpu_median_ms: f64,
    /// Stress case: a 960x960 map explored almost everywhere (walls every 2 m, unexplored
    /// pockets), thread CPU ms: agent window (default) and whole map.
    pub frontier_stress_window_cpu_ms: f64,
    pub frontier_stress_full_map_cpu_ms: f64,
    pub explored_cells: usize,
    pub explored_box: [usize; 4],
    pub frontiers_last: usize,
    pub skipped_pixels_total: usize,
    /// The update's point projection alone, thread CPU ms per full-resolution frame: the
    /// factorized form it uses and a per-pixel nalgebra isometry ([`crate::bench_projection`]).
    pub projection_factorized_cpu_median_ms: f64,
    pub projection_isometry_cpu_median_ms: f64,
    /// Share of projected pixels both forms put in the same cell.
    pub projection_agreement: f64,
}

/// Median and p99 of samples in milliseconds (sorted in place; [`quantile`]'s nearest rank),
/// `(0, 0)` for no samples.
pub fn median_p99(v: &mut [f64]) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    let q = |p: f64| quantile(v, p).unwrap_or(0.0);
    (q(0.5), q(0.99))
}

/// Runs the measurement; `progress` receives a line now and then (the CLI prints it to stderr).
pub fn run(opts: &BenchOptions, progress: &mut dyn FnMut(&str)) -> Result<BenchReport, MappingError> {
    let cam = CameraIntrinsics {
        width: opts.width,
        height: opts.height,
        ..CameraIntrinsics::default()
    };
    th_types::observation::check_image_size(opts.width as usize, opts.height as usize)?;
    let scene = SynthScene::apartment();
    let mut map = SemanticMap::new(opts.config.clone())?;
    let cost = EuclideanCost {
        resolution_m: opts.config.resolution_m,
    };
    let mut obs = Observation::new_boxed();
    let mut seg = Segmentation::new_boxed();
    let (mut upd, mut fro) = (Vec::new(), Vec::new());
    let (mut upd_cpu, mut fro_cpu) = (Vec::new(), Vec::new());
    let mut skipped = 0;
    let mut frontiers_last = 0;
    let (mut proj_f, mut proj_i, mut agree, mut inside) = (Vec::new(), Vec::new(), 0, 0);
    for (i, (pose, tilt)) in apartment_trajectory(opts.frames).into_iter().enumerate() {
        obs.step = i as u32;
        scene.render(&cam, pose, tilt, &mut obs, &mut seg)?;
        let (t, c) = (Instant::now(), thread_cpu_ms());
        let st = map.update(&obs, &seg)?;
        upd.push(ms_since(t));
        upd_cpu.push(thread_cpu_ms() - c);
        skipped += st.skipped();
        let (t, c) = (Instant::now(), thread_cpu_ms());
        let set = map.frontiers(&cost);
        fro.push(ms_since(t));
        fro_cpu.push(thread_cpu_ms() - c);
        frontiers_last = set.frontiers.len();
        // After the timed map work, so that its buffers do not evict the map from the cache.
        let ab = crate::bench_projection::compare(&obs, &opts.config, i % 2 == 1);
        proj_f.push(ab.factorized_ms);
        proj_i.push(ab.isometry_ms);
        (agree, inside) = (agree + ab.agree, inside + ab.inside);
        if (i + 1) % 50 == 0 {
            progress(&format!(
                "frame {}/{}: update {:.3} ms, frontiers {:.3} ms ({} found)",
                i + 1,
                opts.frames,
                upd[i],
                fro[i],
                frontiers_last
            ));
        }
    }
    let (mut full, mut full_cpu) = (Vec::new(), Vec::new());
    let mut fcfg = opts.config.clone();
    fcfg.frontier_window_only = false;
    map.set_config(fcfg)?;
    for _ in 0..20 {
        let (t, c) = (Instant::now(), thread_cpu_ms());
        let _ = map.frontiers(&cost);
        full.push(ms_since(t));
        full_cpu.push(thread_cpu_ms() - c);
    }
    let (sw, sf) = stress(&opts.config)?;
    progress(&format!(
        "stress map: window {sw:.3} ms, whole map {sf:.3} ms (thread CPU)"
    ));
    let update_mean_ms = upd.iter().sum::<f64>() / upd.len().max(1) as f64;
    let (um, up) = median_p99(&mut upd);
    let (fm, fp) = median_p99(&mut fro);
    let (ffm, _) = median_p99(&mut full);
    let (ffc, _) = median_p99(&mut full_cpu);
    let (ucm, ucp) = median_p99(&mut upd_cpu);
    let (fcm, _) = median_p99(&mut fro_cpu);
    let (pfm, _) = median_p99(&mut proj_f);
    let (pim, _) = median_p99(&mut proj_i);
    Ok(BenchReport {
        frames: opts.frames,
        width: opts.width,
        height: opts.height,
        subsample: opts.config.subsample,
        map_rows: opts.config.map_rows,
        map_cols: opts.config.map_cols,
        update_median_ms: um,
        update_p99_ms: up,
        update_mean_ms,
        update_cpu_median_ms: ucm,
        update_cpu_p99_ms: ucp,
        frontier_cpu_median_ms: fcm,
        frontier_median_ms: fm,
        frontier_p99_ms: fp,
        frontier_full_map_median_ms: ffm,
        frontier_full_map_cpu_median_ms: ffc,
        frontier_stress_window_cpu_ms: sw,
        frontier_stress_full_map_cpu_ms: sf,
        explored_cells: map.count(crate::Channel::Explored)?,
        explored_box: map.explored_box().unwrap_or([0; 4]),
        frontiers_last,
        skipped_pixels_total: skipped,
        projection_factorized_cpu_median_ms: pfm,
        projection_isometry_cpu_median_ms: pim,
        projection_agreement: agree as f64 / inside.max(1) as f64,
    })
}

/// Frontier extraction on an almost fully explored map: median thread CPU ms over 7 runs in
/// window mode and in whole-map mode.
fn stress(cfg: &MappingConfig) -> Result<(f64, f64), MappingError> {
    use crate::Channel;
    let mut map = SemanticMap::new(cfg.clone())?;
    let (rows, cols) = (map.rows(), map.cols());
    map.fill_rect(Channel::Explored, 10, 10, rows - 11, cols - 11)?;
    for r in (10..rows - 10).step_by(40) {
        for c in (10..cols - 10).step_by(40) {
            // Wall segments with doorways, and an unexplored pocket per 2 m block.
            for k in 0..30 {
                map.set(Channel::Obstacle, r, (c + k).min(cols - 1), true)?;
                map.set(Channel::Obstacle, (r + k).min(rows - 1), c, true)?;
            }
            for rr in r + 15..(r + 22).min(rows - 11) {
                for cc in c + 15..(c + 22).min(cols - 11) {
                    map.set(Channel::Explored, rr, cc, false)?;
                }
            }
        }
    }
    let cost = EuclideanCost {
        resolution_m: cfg.resolution_m,
    };
    let mut out = [0.0; 2];
    for (i, window_only) in [true, false].into_iter().enumerate() {
        let mut c2 = cfg.clone();
        c2.frontier_window_only = window_only;
        c2.frontier_boundary = crate::FrontierBoundary::ExploredUnknown;
        map.set_config(c2)?;
        let mut t = Vec::new();
        for _ in 0..7 {
            let c = thread_cpu_ms();
            let _ = map.frontiers(&cost);
            t.push(thread_cpu_ms() - c);
        }
        out[i] = median_p99(&mut t).0;
    }
    Ok((out[0], out[1]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bench_runs_on_a_few_small_frames() {
        let opts = BenchOptions {
            frames: 6,
            width: 160,
            height: 120,
            config: MappingConfig::default(),
        };
        let mut lines = 0;
        let r = run(&opts, &mut |_| lines += 1).unwrap();
        assert_eq!(r.frames, 6);
        assert!(r.update_median_ms > 0.0 && r.update_p99_ms >= r.update_median_ms);
        assert!(r.frontier_median_ms > 0.0 && r.explored_cells > 0);
        let mut v = vec![5.0, 1.0, 3.0, 2.0, 4.0];
        assert_eq!(median_p99(&mut v), (3.0, 5.0));
        assert_eq!(median_p99(&mut []), (0.0, 0.0));
    }
}
