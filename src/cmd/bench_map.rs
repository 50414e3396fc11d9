//! `trihelper bench map`: semantic-map update and frontier extraction speed (th_mapping::bench).

use anyhow::Context;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Frames (map updates) to time.
    #[arg(long, default_value_t = 200)]
    frames: usize,
    /// Frame width in pixels.
    #[arg(long, default_value_t = 640)]
    width: u32,
    /// Frame height in pixels.
    #[arg(long, default_value_t = 480)]
    height: u32,
    /// Mapping config TOML with a [mapping] table (default: built-in defaults).
    #[arg(long)]
    config: Option<std::path::PathBuf>,
    /// Override the config's pixel stride (1 = full resolution, 4 = the released 160x120).
    #[arg(long)]
    subsample: Option<u32>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let mut cfg = match &args.config {
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            th_mapping::MappingConfig::from_toml_str(&text)?
        }
        None => th_mapping::MappingConfig::default(),
    };
    if let Some(s) = args.subsample {
        cfg.subsample = s;
    }
    cfg.validate()?;
    let opts = th_mapping::bench::BenchOptions {
        frames: args.frames.max(1),
        width: args.width,
        height: args.height,
        config: cfg,
    };
    eprintln!(
        "bench map: {} frames of {}x{}, subsample {}",
        opts.frames, opts.width, opts.height, opts.config.subsample
    );
    let report = th_mapping::bench::run(&opts, &mut |line| eprintln!("{line}"))?;
    println!("{}", serde_json::to_string(&report)?);
    Ok(())
}
