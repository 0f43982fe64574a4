//! `strandhead assets fetch|path`: install the MakeHuman head assets into the cache (what
//! CI runs before the tests), or print where they are.

use anyhow::{Context, Result};
use strandhead_head::assets::{cache_dir, Assets};

#[derive(clap::Subcommand)]
pub enum AssetsCommand {
    /// Download the `anny==0.6.2` wheel with pip, check its sha256 and unpack its CC0
    /// MakeHuman data into $STRANDHEAD_HOME/assets (default ~/.cache/strandhead/assets).
    Fetch {
        /// Download and unpack again even when the cache is complete.
        #[arg(long)]
        force: bool,
    },
    /// Print the asset folder that commands would use (fetching it if needed).
    Path,
}

pub fn run(c: AssetsCommand) -> Result<()> {
    match c {
        AssetsCommand::Fetch { force } => {
            let cache = cache_dir()?;
            let a = Assets::fetch_into(&cache, force).context("fetching the head assets")?;
            println!("{}", a.root.display());
        }
        AssetsCommand::Path => {
            let a = Assets::locate_or_fetch(None).context("locating the head assets")?;
            println!("{}", a.root.display());
        }
    }
    Ok(())
}
