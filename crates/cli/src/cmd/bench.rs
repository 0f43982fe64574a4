//! `strandhead bench ...`: micro-benchmarks printing one JSON line each.
#[derive(clap::Subcommand)]
pub enum BenchCommand {}
pub fn run(c: BenchCommand) -> anyhow::Result<()> {
    match c {}
}
