//! Dense hair from guides (HAAR-style interpolation).
//!
//! Dense roots are blue-noise samples of the same scalp with the same density as the
//! guides. Each dense strand looks up its nearest guides by root position in scalp UV
//! (k-d tree) and blends their root-relative shapes with inverse-square-distance weights,
//! but only the guides that *agree* with the nearest one (mean point distance below
//! [`AGREEMENT`] × its length): across a parting, or between clumps that went different
//! ways, it copies the nearest guide instead of averaging into a strand that belongs to
//! neither side. A little smooth noise and a length jitter keep copies from looking cloned,
//! and a final pass keeps the strand out of the head and the face volume.

use crate::grow::{push_out, strand_rng, Guides, HairError, Layout};
use crate::roots::{sample_roots, Root};
use crate::surface::HeadSurface;
use glam::Vec3;
use rand::Rng;
use rayon::prelude::*;
use std::num::NonZero;
use strandhead_geom::StrandSet;

/// Neighbouring guides blended per dense strand.
pub const NEIGHBOURS: usize = 4;
/// Guides whose mean point distance from the nearest guide is above this fraction of its
/// length do not take part in the blend.
pub const AGREEMENT: f32 = 0.12;

/// Dense strands and their roots.
#[derive(Clone, Debug)]
pub struct Dense {
    pub strands: StrandSet,
    pub roots: Vec<Root>,
    /// Index of the nearest guide of every dense strand.
    pub nearest_guide: Vec<u32>,
    /// Fraction of dense strands that blended more than one guide.
    pub blended_fraction: f32,
}

/// Interpolates `count` dense strands from `guides` (all with the guides' point count).
pub fn densify(head: &dyn HeadSurface, guides: &Guides, count: usize, seed: u64) -> Result<Dense, HairError> {
    if count == 0 || count > 2_000_000 {
        return Err(HairError::DenseCount(count));
    }
    let ng = guides.strands.num_strands();
    if ng == 0 {
        return Ok(Dense {
            strands: StrandSet::new(),
            roots: Vec::new(),
            nearest_guide: Vec::new(),
            blended_fraction: 0.0,
        });
    }
    let points = guides.strands.strand_len(0);
    let lay = Layout::new(head, guides.params.parting);
    let params = &guides.params;
    let density = |p: Vec3, hl: f32| crate::grow::root_density(params, &lay, p, hl);
    let roots = sample_roots(head, count, &density, seed ^ 0xde05e);
    let uv: Vec<[f32; 2]> = guides.roots.iter().map(|r| r.uv.to_array()).collect();
    let tree = kiddo::ImmutableKdTree::<f32, 2>::new_from_slice(&uv);
    let k = NonZero::new(NEIGHBOURS.min(ng)).expect("at least one guide");
    let lengths = guides.strands.lengths();
    let avoid_face = !params.fringe;
    let bounds = head.head_bounds();

    let results: Vec<(Vec<Vec3>, u32, bool)> = roots
        .par_iter()
        .enumerate()
        .map(|(i, root)| {
            let near = tree.nearest_n::<kiddo::SquaredEuclidean>(&root.uv.to_array(), k);
            let g0 = near[0].item as usize;
            let base = guides.strands.strand(g0);
            let r0 = base[0];
            let tol = AGREEMENT * lengths[g0].max(1e-4);
            let mut acc = vec![Vec3::ZERO; points];
            let mut wsum = 0.0f32;
            let mut used = 0;
            for nb in &near {
                let g = nb.item as usize;
                let s = guides.strands.strand(g);
                let rg = s[0];
                if g != g0 {
                    let dev =
                        s.iter().zip(base).map(|(a, b)| ((*a - rg) - (*b - r0)).length()).sum::<f32>() / points as f32;
                    if dev > tol {
                        continue;
                    }
                }
                let w = 1.0 / (nb.distance + 1e-7);
                for (a, p) in acc.iter_mut().zip(s) {
                    *a += (*p - rg) * w;
                }
                wsum += w;
                used += 1;
            }
            let mut rng = strand_rng(seed, i, 0xd3);
            let scale = rng.gen_range(0.93f32..1.0);
            let n1 = root.normal.any_orthonormal_vector();
            let n2 = root.normal.cross(n1);
            // The wobble is a few per cent of the strand's length, at most 1.5 mm: on a 1 cm
            // buzz cut 1.5 mm turned copies 10° off their guide, and crossing strands showed
            // the skin between them as speckles.
            let amp = (0.0015f32).min(0.06 * lengths[g0]) * rng.gen_range(0.3f32..1.0);
            let (a, b) = (rng.gen_range(-1.0f32..1.0), rng.gen_range(-1.0f32..1.0));
            let ph = rng.gen_range(0.0f32..6.3);
            let mut pts: Vec<Vec3> = acc
                .iter()
                .enumerate()
                .map(|(j, rel)| {
                    let t = j as f32 / (points - 1).max(1) as f32;
                    let wob = (n1 * a + n2 * b) * (t * amp) + n1 * (amp * 0.5 * t * (t * 9.0 + ph).sin());
                    root.position + *rel / wsum * scale + wob
                })
                .collect();
            push_out(head, &mut pts, root.normal, avoid_face, lay.c.x, bounds);
            pts[0] = root.position;
            (pts, g0 as u32, used > 1)
        })
        .collect();
    let mut strands = StrandSet::with_capacity(results.len(), results.len() * points);
    let mut nearest_guide = Vec::with_capacity(results.len());
    let mut blended = 0usize;
    for (pts, g, b) in &results {
        strands.push_strand(pts);
        nearest_guide.push(*g);
        blended += *b as usize;
    }
    let blended_fraction = blended as f32 / results.len().max(1) as f32;
    Ok(Dense { strands, roots, nearest_guide, blended_fraction })
}
