//! strandhead-hair: hair from a [`HairSpec`]. It owns the groom model at run time
//! ([`groom`]: a [`Groom`] composition — scalp zones, hairline field, flows — grown on the
//! scalp, then an ordered stack of operators: cut, fringe, clump, curl, frizz, and what
//! further operators add), the growth of centrelines ([`grow`]), blue-noise root sampling
//! ([`roots`]), guide → dense interpolation ([`dense`]), the hair quality metrics that
//! `metrics.json` reports ([`metrics`]), and the braid, twist, loc and tie geometry
//! ([`braid_styles`] over [`braid`], [`twist`], [`loc`], [`tie`], [`scalp_braid`], [`parted`];
//! not yet an operator of the stack). Its pictures are drawn by strandhead-render.
//!
//! It reads a head through the [`HeadSurface`] trait (implemented for
//! [`strandhead_head::Head`]): a scalp mesh with UVs and normals, the head and face-volume
//! SDFs and a few landmarks. It must not know about prompts as text (it reads the parsed
//! [`HairSpec`] and the composition the spec crate built), file formats, the CLI or the
//! differentiable renderer.
//!
//! ```no_run
//! use strandhead_hair::{grow_guides, GrowOptions, metrics};
//! let spec = strandhead_spec::parse_prompt("long wavy chestnut brown hair").unwrap();
//! let assets = strandhead_head::Assets::locate_or_fetch(None)?;
//! let head = strandhead_head::Head::build(&spec.head, &assets)?;
//! let guides = grow_guides(&head, &spec.hair, &GrowOptions::default())?;
//! let uv: Vec<_> = guides.roots.iter().map(|r| r.uv).collect();
//! let m = metrics::measure(&head, &guides.strands, &uv, &spec.hair);
//! assert!(m.checks.all(), "{:?}", m.checks.failed());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod braid;
pub mod braid_styles;
pub mod dense;
pub mod groom;
pub mod grow;
pub mod loc;
pub mod metrics;
pub mod parted;
pub mod roots;
pub mod scalp_braid;
#[cfg(test)]
mod sphere_head;
pub mod style;
pub mod surface;
pub mod tie;
pub mod twist;

pub use dense::{densify, Dense};
pub use groom::{GroomOp, GroomState};
pub use grow::{grow_groom, grow_guides, GrowOptions, Guides, HairError};
pub use roots::Root;
pub use strandhead_spec::groom::Groom;
pub use strandhead_spec::hair_words::HairSpec;
pub use style::StyleParams;
pub use surface::{HeadLandmarks, HeadSurface};
