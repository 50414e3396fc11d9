//! Small configs for tests and smoke runs of the runtime (box world, tiny images, few steps).

use crate::config::{AppConfig, WorldBackendKind};
use std::path::Path;
use th_types::Category;

/// Writes a uniform language prior table (every P(g | ·) = 1/6) to `path`, for runs that must
/// not depend on `trihelper prior build` having been run.
pub fn write_uniform_prior_table(path: &Path) -> std::io::Result<()> {
    let goals: Vec<String> = Category::GOALS
        .iter()
        .map(|c| format!("\"{}\"", c.name()))
        .collect();
    let row = format!("[{}]", ["0.16666667"; 6].join(", "));
    let mut s = format!(
        "[prior]\nmodel = \"uniform\"\ntemperature = 1.0\ngoals = [{}]\ncontext_example = \"\"\n\
         label_example = \"\"\nempty = {row}\n\n[prior.single]\n",
        goals.join(", ")
    );
    for c in Category::ALL {
        s.push_str(&format!("{} = {row}\n", c.name()));
    }
    std::fs::write(path, s)
}

/// The box world with `episodes` episodes of at most `max_steps` steps at 160x120, a uniform
/// prior table in `dir`, and no simulated VLM latency.
pub fn tiny_config(dir: &Path, episodes: usize, max_steps: u32) -> std::io::Result<AppConfig> {
    std::fs::create_dir_all(dir)?;
    let table = dir.join("prior_table.toml");
    write_uniform_prior_table(&table)?;
    let mut cfg = AppConfig::default();
    cfg.runtime.world_backend = WorldBackendKind::Box;
    cfg.world.episodes = episodes;
    cfg.world.width = 160;
    cfg.world.height = 120;
    cfg.world.max_steps = max_steps;
    cfg.policy.prior_table_path = table.display().to_string();
    cfg.policy.sim_vlm_latency_ms = 0;
    cfg.resolve_derived();
    Ok(cfg)
}
