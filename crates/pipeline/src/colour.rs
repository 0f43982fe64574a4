//! Strand colour: a melanin model per strand.
//!
//! Hair colour comes from two pigments, eumelanin (brown–black) and pheomelanin
//! (red–yellow). Following the physically based hair model used by production renderers
//! (Chiang et al. 2016, Blender's Principled Hair "melanin" mode), a melanin amount
//! `m ∈ [0, 1)` maps to a pigment quantity `q = −ln(1 − m)`, split by the redness `r` into
//! eumelanin `q(1 − r)` and pheomelanin `q·r`, each with a fixed absorption spectrum
//! ([`EUMELANIN_SIGMA`], [`PHEOMELANIN_SIGMA`]); a dye adds the absorption whose colour is
//! the tint. Colour is `exp(−k·√σ_a)` per channel (Chiang's colour ↔ absorption mapping).
//! The scale `k` is calibrated per channel so that the spec's melanin gives exactly the
//! spec's colour: the colour table stays the reference, and the model supplies physically
//! plausible *variation* around it:
//!
//! - per strand: a seeded Gaussian offset of melanin and redness (and dye uptake);
//! - along the strand: roots carry more melanin than tips (sun bleaching), a linear ramp;
//! - greys: grey hair is a mix of pigmented and unpigmented strands, so for grey / silver /
//!   white / salt-and-pepper a share of the strands (from the colour's lightness) is white
//!   and the rest keep some pigment.
//!
//! Colours are linear RGB.

use crate::config::ColourConfig;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use strandhead_spec::hair_words::{srgb_to_linear, HairColor};

/// Absorption of eumelanin per unit quantity (linear RGB), Chiang et al. 2016.
pub const EUMELANIN_SIGMA: [f32; 3] = [0.419, 0.697, 1.37];
/// Absorption of pheomelanin per unit quantity (linear RGB), Chiang et al. 2016.
pub const PHEOMELANIN_SIGMA: [f32; 3] = [0.187, 0.4, 1.05];
/// Keratin's own slight yellow absorption, so that unpigmented hair is not pure white.
pub const KERATIN_SIGMA: [f32; 3] = [0.004, 0.006, 0.012];
/// Chiang's colour ↔ absorption factor for a roughness of 0.3.
pub const DEFAULT_K: f32 = 5.888;

/// One strand's colour at its root and tip (linear RGB); colour along it interpolates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StrandColour {
    pub root: [f32; 3],
    pub tip: [f32; 3],
}

impl StrandColour {
    /// Colour at `t ∈ [0, 1]` along the strand (0 = root).
    pub fn at(&self, t: f32) -> [f32; 3] {
        let t = t.clamp(0.0, 1.0);
        [0, 1, 2].map(|c| self.root[c] + (self.tip[c] - self.root[c]) * t)
    }

    /// The strand's mean colour (what a per-curve colour shows).
    pub fn mean(&self) -> [f32; 3] {
        self.at(0.5)
    }
}

/// Absorption (per channel) of melanin `m`, redness `r` and a dye absorption scaled by `dye`.
pub fn absorption(m: f32, r: f32, dye: [f32; 3], dye_amount: f32) -> [f32; 3] {
    let q = -(1.0 - m.clamp(0.0, 0.999)).ln();
    let r = r.clamp(0.0, 1.0);
    [0, 1, 2].map(|c| {
        q * (1.0 - r) * EUMELANIN_SIGMA[c] + q * r * PHEOMELANIN_SIGMA[c] + KERATIN_SIGMA[c] + dye_amount * dye[c]
    })
}

/// Absorption whose colour is `lin` (Chiang's inverse mapping with the default factor).
pub fn absorption_of_colour(lin: [f32; 3]) -> [f32; 3] {
    lin.map(|c| {
        let l = c.clamp(1e-4, 1.0).ln() / DEFAULT_K;
        l * l
    })
}

/// The calibrated melanin model of one hair colour.
#[derive(Clone, Debug, PartialEq)]
pub struct ColourModel {
    pub melanin: f32,
    pub redness: f32,
    /// Dye absorption (zero for natural colours).
    pub dye_sigma: [f32; 3],
    /// Per-channel `k` such that the spec's melanin reproduces the spec's colour.
    pub k: [f32; 3],
    /// Share of unpigmented strands (greys), 0 for other colours.
    pub white_share: f32,
    cfg: ColourConfig,
}

impl ColourModel {
    /// The model for `color` (a parsed hair colour) with the variation settings of `cfg`.
    pub fn new(color: &HairColor, cfg: &ColourConfig) -> ColourModel {
        let base = color.srgb.map(srgb_to_linear);
        let dye_sigma = match color.tint_srgb {
            Some(t) => absorption_of_colour(t.map(srgb_to_linear)),
            None => [0.0; 3],
        };
        let sigma = absorption(color.melanin, color.melanin_redness, dye_sigma, 1.0);
        let k = [0, 1, 2].map(|c| {
            let s = sigma[c].max(1e-6).sqrt();
            let k = -base[c].clamp(1e-4, 0.9999).ln() / s;
            if k.is_finite() && k > 0.0 {
                k
            } else {
                DEFAULT_K
            }
        });
        let name = color.name.to_lowercase();
        let grey = ["grey", "gray", "silver", "white", "salt and pepper"].iter().any(|g| name.contains(g));
        // The lighter the grey, the larger the white share: white ≈ all, silver most,
        // grey about half, salt and pepper a third.
        let lum = 0.2126 * base[0] + 0.7152 * base[1] + 0.0722 * base[2];
        let white_share = if grey && cfg.grey_mix { (0.25 + 0.75 * lum.sqrt()).clamp(0.0, 0.97) } else { 0.0 };
        ColourModel {
            melanin: color.melanin,
            redness: color.melanin_redness,
            dye_sigma,
            k,
            white_share,
            cfg: cfg.clone(),
        }
    }

    fn colour(&self, m: f32, r: f32, dye: f32) -> [f32; 3] {
        let s = absorption(m, r, self.dye_sigma, dye);
        [0, 1, 2].map(|c| (-self.k[c] * s[c].sqrt()).exp())
    }

    /// Colours of `n` strands, deterministic for `seed`.
    pub fn strands(&self, n: usize, seed: u64) -> Vec<StrandColour> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xc0_10_u64);
        (0..n)
            .map(|_| {
                let g1 = gaussian(&mut rng);
                let g2 = gaussian(&mut rng);
                let g3 = gaussian(&mut rng);
                let white: bool = self.white_share > 0.0 && rng.gen::<f32>() < self.white_share;
                let (m, r) = if white {
                    // Unpigmented: keratin only, a trace of melanin.
                    (0.01 * (1.0 + g1).abs(), 0.0)
                } else if self.white_share > 0.0 {
                    // The pigmented strands of a grey head keep their darker melanin.
                    ((self.melanin + 0.35 + self.cfg.melanin_sigma * g1).clamp(0.0, 0.98), self.redness)
                } else {
                    (
                        (self.melanin + self.cfg.melanin_sigma * g1).clamp(0.0, 0.995),
                        (self.redness + self.cfg.redness_sigma * g2).clamp(0.0, 1.0),
                    )
                };
                let dye = (1.0 + 0.1 * g3).max(0.0);
                if white {
                    // No pigment to darken the root or to bleach at the tip.
                    let c = self.colour(m, r, dye);
                    return StrandColour { root: c, tip: c };
                }
                let half = 0.5 * self.cfg.root_to_tip_melanin;
                StrandColour {
                    root: self.colour((m + half).min(0.995), r, dye),
                    tip: self.colour((m - half).max(0.0), r, dye * 0.9),
                }
            })
            .collect()
    }
}

/// A standard normal sample (Box–Muller), deterministic in the generator.
fn gaussian(rng: &mut ChaCha8Rng) -> f32 {
    let u1: f32 = rng.gen_range(1e-7..1.0);
    let u2: f32 = rng.gen();
    (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
}
