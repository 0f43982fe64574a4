//! Dense hair following its guides.
//!
//! Every dense strand is bound, once, to up to [`INFLUENCES`] guides whose roots are
//! nearest to its root (head rest frame, k-d tree). Each dense point stores its offset
//! from the matching guide point (same arc-length fraction) in that guide's rest frame at
//! that point (the parallel-transported segment frame the solver uses). Posing blends
//! `guide point + current guide frame · offset` over the bound guides. Weights are inverse
//! squared root distance, multiplied by how much the guide's rest shape resembles the
//! dense strand's (so a dense strand at a parting follows the side it was combed to rather
//! than an average of both). At the rest pose the blend reproduces the dense rest strand
//! exactly, and the root stays pinned to the head because the root frames move rigidly.

use crate::motion::Pose;
use crate::rod::{root_frame_of, transported_frames};
use crate::SimError;
use glam::{Quat, Vec3};
use rayon::prelude::*;
use std::num::NonZero;
use strandhead_geom::sdf::SdfGrid;
use strandhead_geom::StrandSet;

/// One dense strand's binding: weights, then per point the guide points and offsets.
type StrandBinding = ([(u32, f32); INFLUENCES], Vec<[u32; INFLUENCES]>, Vec<[Vec3; INFLUENCES]>);

/// Guides blended per dense strand.
pub const INFLUENCES: usize = 4;

/// Binding of dense strands to guides (see the module docs).
#[derive(Clone, Debug)]
pub struct Skinning {
    guide_offsets: Vec<usize>,
    guide_root_frames: Vec<Quat>,
    dense_offsets: Vec<usize>,
    /// Per dense strand: guide indices and normalised weights (unused slots have weight 0).
    bind: Vec<[(u32, f32); INFLUENCES]>,
    /// Per dense point and influence: guide point index (global) and local offset.
    guide_point: Vec<[u32; INFLUENCES]>,
    local: Vec<[Vec3; INFLUENCES]>,
}

/// Index of the guide point at the same arc-length fraction (by point index).
fn matching_point(j: usize, dense_len: usize, guide_len: usize) -> usize {
    if dense_len <= 1 || guide_len <= 1 {
        0
    } else {
        ((j as f64 * (guide_len - 1) as f64 / (dense_len - 1) as f64).round() as usize).min(guide_len - 1)
    }
}

impl Skinning {
    /// Binds `dense_rest` to `guides_rest` (both in the head rest frame).
    pub fn new(guides_rest: &StrandSet, dense_rest: &StrandSet) -> Result<Skinning, SimError> {
        let ng = guides_rest.num_strands();
        let usable: Vec<usize> = (0..ng).filter(|&g| guides_rest.strand_len(g) >= 1).collect();
        if usable.is_empty() && dense_rest.num_points() > 0 {
            return Err(SimError::Input("dense hair given but there are no guide strands to follow".into()));
        }
        dense_rest.check_finite().map_err(|e| SimError::Input(format!("dense hair: {e}")))?;
        let guide_root_frames: Vec<Quat> = guides_rest.iter().map(root_frame_of).collect();
        let guide_frames: Vec<Vec<Quat>> =
            guides_rest.iter().zip(&guide_root_frames).map(|(s, &r)| transported_frames(s, r)).collect();
        let roots: Vec<[f32; 3]> = usable.iter().map(|&g| guides_rest.strand(g)[0].to_array()).collect();
        let tree = kiddo::ImmutableKdTree::<f32, 3>::new_from_slice(&roots);
        let k = INFLUENCES.min(usable.len()).max(1);
        let nd = dense_rest.num_strands();
        let per_strand: Vec<StrandBinding> = (0..nd)
            .into_par_iter()
            .map(|i| {
                let d = dense_rest.strand(i);
                let mut bind = [(0u32, 0f32); INFLUENCES];
                if d.is_empty() || usable.is_empty() {
                    return (bind, vec![[0; INFLUENCES]; d.len()], vec![[Vec3::ZERO; INFLUENCES]; d.len()]);
                }
                let near = tree.nearest_n::<kiddo::SquaredEuclidean>(&d[0].to_array(), NonZero::new(k).expect("k ≥ 1"));
                let dense_len: f32 = d.windows(2).map(|w| w[0].distance(w[1])).sum::<f32>().max(1e-4);
                let mut wsum = 0.0f32;
                for (slot, nb) in near.iter().enumerate() {
                    let g = usable[nb.item as usize];
                    let gs = guides_rest.strand(g);
                    // Mean difference of root-relative shape, as a fraction of the dense length.
                    let dev = d
                        .iter()
                        .enumerate()
                        .map(|(j, p)| {
                            let q = gs[matching_point(j, d.len(), gs.len())];
                            ((*p - d[0]) - (q - gs[0])).length()
                        })
                        .sum::<f32>()
                        / (d.len() as f32 * dense_len);
                    let w = (-(dev / 0.1).powi(2)).exp() / (nb.distance + 1e-8);
                    bind[slot] = (g as u32, w);
                    wsum += w;
                }
                if wsum > 0.0 && wsum.is_finite() {
                    for b in bind.iter_mut() {
                        b.1 /= wsum;
                    }
                } else {
                    // Every candidate disagrees completely: follow the nearest alone.
                    bind = [(bind[0].0, 0.0); INFLUENCES];
                    bind[0].1 = 1.0;
                }
                let mut gp = vec![[0u32; INFLUENCES]; d.len()];
                let mut loc = vec![[Vec3::ZERO; INFLUENCES]; d.len()];
                for (j, p) in d.iter().enumerate() {
                    for (slot, &(g, w)) in bind.iter().enumerate() {
                        if w == 0.0 {
                            continue;
                        }
                        let g = g as usize;
                        let jg = matching_point(j, d.len(), guides_rest.strand_len(g));
                        gp[j][slot] = (guides_rest.offsets()[g] + jg) as u32;
                        loc[j][slot] = guide_frames[g][jg].conjugate() * (*p - guides_rest.strand(g)[jg]);
                    }
                }
                (bind, gp, loc)
            })
            .collect();
        let mut bind = Vec::with_capacity(nd);
        let mut guide_point = Vec::with_capacity(dense_rest.num_points());
        let mut local = Vec::with_capacity(dense_rest.num_points());
        for (b, gp, loc) in per_strand {
            bind.push(b);
            guide_point.extend(gp);
            local.extend(loc);
        }
        Ok(Skinning {
            guide_offsets: guides_rest.offsets().to_vec(),
            guide_root_frames,
            dense_offsets: dense_rest.offsets().to_vec(),
            bind,
            guide_point,
            local,
        })
    }

    /// Number of dense strands bound.
    pub fn num_strands(&self) -> usize {
        self.dense_offsets.len() - 1
    }

    /// Dense strands for guides at `guides` (world frame, same layout as the rest guides)
    /// with the head at `pose`. With `sdf` (head rest frame), dense points that the blend
    /// put inside the head are pushed back to its surface.
    pub fn pose(&self, guides: &[Vec3], pose: Pose, sdf: Option<&SdfGrid>) -> Result<StrandSet, SimError> {
        if guides.len() != *self.guide_offsets.last().unwrap_or(&0) {
            return Err(SimError::Input(format!(
                "{} guide points given, the binding has {}",
                guides.len(),
                self.guide_offsets.last().unwrap_or(&0)
            )));
        }
        let ng = self.guide_offsets.len() - 1;
        let frames: Vec<Quat> = (0..ng)
            .into_par_iter()
            .flat_map_iter(|g| {
                let s = &guides[self.guide_offsets[g]..self.guide_offsets[g + 1]];
                transported_frames(s, pose.rotation * self.guide_root_frames[g])
            })
            .collect();
        let mut out = vec![Vec3::ZERO; self.local.len()];
        let mut chunks: Vec<(usize, &mut [Vec3])> = Vec::with_capacity(self.num_strands());
        let mut rest = out.as_mut_slice();
        for i in 0..self.num_strands() {
            let (a, b) = std::mem::take(&mut rest).split_at_mut(self.dense_offsets[i + 1] - self.dense_offsets[i]);
            chunks.push((i, a));
            rest = b;
        }
        chunks.par_iter_mut().with_min_len(64).for_each(|(i, pts)| {
            let base = self.dense_offsets[*i];
            let bind = &self.bind[*i];
            for (j, p) in pts.iter_mut().enumerate() {
                let mut acc = Vec3::ZERO;
                for (slot, &(_, w)) in bind.iter().enumerate() {
                    if w > 0.0 {
                        let gp = self.guide_point[base + j][slot] as usize;
                        acc += (guides[gp] + frames[gp] * self.local[base + j][slot]) * w;
                    }
                }
                if let Some(sdf) = sdf {
                    if j > 0 {
                        // Pushed along the gradient, repeated for the field's curvature
                        // (one push left points up to 2 mm inside after a shake).
                        let mut q = pose.inverse_apply(acc);
                        let mut moved = false;
                        for _ in 0..8 {
                            let (d, g) = sdf.value_grad(q);
                            if d >= 0.0 || g.length_squared() <= 1e-12 {
                                break;
                            }
                            q += g.normalize() * (-d + 1e-4);
                            moved = true;
                        }
                        if moved {
                            acc = pose.apply(q);
                        }
                    }
                }
                *p = acc;
            }
        });
        StrandSet::from_parts(out, self.dense_offsets.clone()).map_err(|e| SimError::Input(e.to_string()))
    }
}
