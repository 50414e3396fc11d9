#[derive(clap::Args, Debug)]
pub struct BuildArgs {}

pub fn build(_args: BuildArgs) -> anyhow::Result<()> {
    anyhow::bail!("this subcommand is being built; it is not available in this build yet")
}
