//! strandhead-codec: the strand prior. It owns the strand codec (a VAE over 100-point
//! strands in their root's `[T B N]` frame, latent 64, written with candle), its training
//! ([`train::train`], on a corpus of root-local strands: [`corpus`]), the paper's strand
//! losses as differentiable candle ops ([`loss`]), codec weight files ([`weights`]) and the
//! neural scalp texture: a latent map over the scalp UV, sampled bilinearly at root UVs,
//! and its fitting to a groom ([`nst::fit_nst`]).
//!
//! It takes strands, root UVs and root frames as plain values and knows nothing about
//! heads, scalps, hairstyles, prompts, file formats or rendering; callers (the CLI) build
//! the frames from the head crate's scalp.
//!
//! ```
//! use strandhead_codec::{corpus, CodecConfig, StrandCodec};
//! let codec = StrandCodec::init(CodecConfig::default(), 7).unwrap();
//! let data = corpus::synthetic(8, 1);
//! let z = codec.encode_local(&data.disp).unwrap();
//! assert_eq!(z.len(), 8 * 64);
//! let back = codec.decode_local_slice(&z).unwrap();
//! assert_eq!(back.len(), data.disp.len());
//! ```

pub mod corpus;
mod error;
pub mod fast;
pub mod frame;
pub mod loss;
pub mod model;
pub mod nst;
pub mod pca;
pub mod train;
pub mod weights;

pub use error::CodecError;
pub use frame::{RootFrame, POINTS, SEGMENTS, STRAND_DIM};
pub use model::{CodecConfig, StrandCodec};
pub use nst::{fit_nst, solve_map, DecodedMap, FitConfig, FitReport, Nst, NstDecoder, NstKind};
pub use train::{train, TrainConfig, TrainReport};
