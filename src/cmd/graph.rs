//! `trihelper graph`: the stage graph a run would use, validated, in the order the scheduler core
//! calls its stages, with each stage's budget and overrun policy (docs/architecture.md).

use std::path::PathBuf;
use trihelper_runtime::config::{AppConfig, ConfigSources};
use trihelper_runtime::schedule::Graph;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// A graph file to check instead of the config's `[runtime] graph` (config/graph.toml layout).
    #[arg(long)]
    pub file: Option<PathBuf>,
    /// Config file whose `[runtime]` budgets, overrun policies and graph apply.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override a config key (`section.key=value`); repeatable.
    #[arg(long = "set")]
    pub set: Vec<String>,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let mut src = ConfigSources {
        file: a.config.clone(),
        ..ConfigSources::default()
    };
    for s in &a.set {
        src.push_override_str(s)?;
    }
    if let Some(f) = &a.file {
        src.set("runtime.graph", f.display().to_string());
    }
    // Loading validates the graph against the adapters and the runtime tables.
    let cfg = AppConfig::load(&src)?;
    let g = Graph::load(&cfg.runtime.graph)?;
    let rt = &cfg.runtime;
    println!(
        "graph {} ({} mode, step deadline {} ms): valid",
        if rt.graph.is_empty() {
            "config/graph.toml (built in)"
        } else {
            &rt.graph
        },
        format!("{:?}", rt.mode).to_lowercase(),
        rt.step_deadline_ms
    );
    for line in g.describe().lines() {
        println!("  {line}");
    }
    for id in g.order() {
        println!(
            "  {:<12} budget {:>6.1} ms, overrun {}",
            id.name(),
            rt.budget_ms(*id),
            serde_json::to_value(rt.overrun.get(*id))?.as_str().unwrap_or("?")
        );
    }
    Ok(())
}
