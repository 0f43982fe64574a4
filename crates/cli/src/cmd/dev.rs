//! `strandhead dev …`: developer tools that are not part of making avatars.
//! `dev tiny-weights DIR` writes tiny, randomly initialised stand-ins for the four HumanNorm
//! models in the real diffusers layout, so the `--guidance humannorm --weights DIR` path can
//! be checked end to end without the real weights (the results are noise, not guidance).

use anyhow::{Context, Result};

#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    pub command: DevCommand,
}

#[derive(clap::Subcommand)]
pub enum DevCommand {
    /// Write tiny random stand-ins for the diffusion models (checks the --weights wiring only).
    TinyWeights(TinyArgs),
}

#[derive(clap::Args)]
pub struct TinyArgs {
    /// Folder to create (must not exist or be empty).
    pub dir: std::path::PathBuf,
    /// Seed of the random weights.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Store the tensors as fp16.
    #[arg(long)]
    pub fp16: bool,
}

pub fn run(a: Args) -> Result<()> {
    match a.command {
        DevCommand::TinyWeights(t) => {
            let opts = strandhead_guide::tiny::TinyOptions { seed: t.seed, fp16: t.fp16, zero_controlnet: false };
            strandhead_guide::tiny::write_tiny_weights(&t.dir, &opts)
                .with_context(|| format!("writing {}", t.dir.display()))?;
            eprintln!("dev tiny-weights: wrote stand-in models (random, for wiring checks only) → {}", t.dir.display());
            Ok(())
        }
    }
}
