//! `trihelper merge`: combine shard folders of one run into one summary.

use std::path::PathBuf;
use trihelper_runtime::config::AppConfig;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Shard output folders (each with run.json and episodes.jsonl).
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Folder for the merged episodes.jsonl, summary.json and pictures.
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    // Pictures and failure rules follow the config the first shard ran with.
    let cfg = a
        .dirs
        .first()
        .and_then(|d| std::fs::read_to_string(d.join("config.toml")).ok())
        .and_then(|t| AppConfig::from_toml_str(&t, "shard config.toml").ok());
    let eval_cfg = cfg.as_ref().map(|c| c.eval.clone()).unwrap_or_default();
    let mut top: Box<dyn crate::eval::pictures::TopDown> = match &cfg {
        Some(c) => super::eval::top_down_for(c),
        None => Box::new(crate::eval::pictures::PlainTopDown),
    };
    let (s, tables) = crate::eval::merge_dirs(&a.dirs, &a.out, &eval_cfg, top.as_mut())?;
    println!("{tables}");
    println!("merged {} episodes into {}", s.episodes, a.out.display());
    Ok(())
}
