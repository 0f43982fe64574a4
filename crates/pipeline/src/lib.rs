//! strandhead-pipeline: the StrandHead generation pipeline (paper Fig. 2) as a library.
//! It owns the staged run — prompt → spec → parametric head → library groom → neural
//! scalp texture fit → optimisation of the texture under the paper's losses (L_ori, L_cur,
//! L_bbox, L_face, L_colli, from `strandhead-loss`) plus an optional [`GuidanceHook`] →
//! decoded guides (plus the library's strand detail the codec cannot represent) → a
//! point-space refine when C_mean misses its target (`strandhead_edit::relax`) → final
//! projection → dense hair → strand colour ([`colour`]) — its TOML [`Config`], the
//! [`Report`] with metrics and loss curve, and [`Checkpoint`]s for resuming.
//!
//! It must not know about files other than its own checkpoint bytes, the command line,
//! terminals, rendering or diffusion models: callers write the outputs, show progress
//! ([`Progress`]) and plug guidance in through the hook.
//!
//! ```no_run
//! use strandhead_pipeline::{generate, Config, Hooks, Request};
//! let assets = strandhead_head::Assets::locate_or_fetch(None)?;
//! let req = Request { prompt: "A man with short curly black hair", seed: 0, config: Config::default(), assets: &assets, codec: None };
//! let out = generate(req, Hooks::default())?;
//! println!("CS_ori {:.3}", out.report.metrics.cs_ori);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod checkpoint;
pub mod colour;
pub mod config;
mod curvature;
mod error;
mod guidance;
pub mod metrics;
mod progress;
mod regroom;
mod run;

pub use checkpoint::Checkpoint;
pub use colour::{ColourModel, StrandColour};
pub use config::Config;
pub use curvature::{line_search_cur, LineSearch};
pub use error::PipelineError;
pub use guidance::GuidanceHook;
pub use metrics::{Acceptance, Metrics};
pub use progress::{Progress, Silent};
pub use regroom::{regroom, Regroom};
pub use run::{
    generate, FitSummary, Generated, HairGroupReport, Hooks, LossRecord, Report, Request, StageLosses, POINTS,
};
