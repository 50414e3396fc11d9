//! `trihelper prior build`: distil the live all-MiniLM-L6-v2 scorer into config/prior_table.toml.
//!
//! Needs the model (scripts/fetch_models.sh) and a build with the scorer feature:
//! `cargo run --release --features th-policy/minilm -- prior build`.

use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct BuildArgs {
    /// Model folder holding model.safetensors, config.json and tokenizer.json [default:
    /// models/all-minilm-l6-v2 in the data folders, docs/install.md].
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Output table file.
    #[arg(long, default_value = "config/prior_table.toml")]
    pub out: PathBuf,
    /// Softmax temperature over the six goal labels (the [policy] minilm_temperature).
    #[arg(long, default_value_t = 0.05)]
    pub temperature: f32,
}

pub fn build(args: BuildArgs) -> anyhow::Result<()> {
    let explicit = args.model.as_deref().map(|p| p.display().to_string());
    let model = th_policy::scorer::locate_minilm(explicit.as_deref().unwrap_or(""))?;
    let t = th_policy::write_prior_table(&model, args.temperature, &args.out)?;
    println!(
        "wrote {} ({} categories x {} goals)",
        args.out.display(),
        t.single.len(),
        t.goals.len()
    );
    for (name, row) in &t.single {
        let best = row
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map(|(i, _)| i)
            .unwrap_or(0);
        println!("  {name:<17} -> {} ({:.3})", t.goals[best], row[best]);
    }
    Ok(())
}
