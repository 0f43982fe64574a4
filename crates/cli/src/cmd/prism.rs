//! Placeholder until the foundation work lands this command.
#[derive(clap::Args)]
pub struct Args {}
pub fn run(_a: Args) -> anyhow::Result<()> {
    anyhow::bail!("this command is not built yet")
}
