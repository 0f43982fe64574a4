//! L_ori = 1 − CS_ori (paper eq. for the orientation-consistency loss).
//!
//! CS_ori follows `strandhead_geom::stats::cs_ori` term for term, so `l_ori` with weight 1
//! equals `1 − cs_ori` (up to f32 vs f64 rounding):
//!
//! CS = (1/|I|) Σ_{i∈I} (1/J_i) Σ_{j<J_i} (1/n_ij) Σ_{k∈A(i), j<J_k} o^i_j · o^k_j
//!
//! with J_i = number of orientations of strand i, A(i) its deduplicated neighbours,
//! n_ij = |{k ∈ A(i) : j < J_k}| and I the strands with a neighbour and at least one
//! orientation. Writing w_ij = 1 / (|I| J_i n_ij), the gradient w.r.t. one orientation is a
//! gather over the same neighbour list (A is symmetric):
//!
//! ∂CS/∂o^i_j = Σ_{k∈A(i), j<J_k} (w_ij + w_kj) o^k_j
//!
//! so every strand computes its own gradient from read-only data: parallel and
//! deterministic.

use crate::util::{all_orientations, scatter_orientation_grads, split_by_offsets};
use glam::{DVec3, Vec3};
use rayon::prelude::*;
use strandhead_geom::StrandSet;

/// Orientation-consistency loss `weight · (1 − CS_ori)` over the neighbour `pairs`
/// (undirected strand index pairs, e.g. from `strandhead_hair::metrics::delaunay_pairs`).
///
/// Adds `weight · ∂L/∂p` into `grad` (`grad.len() == strands.num_points()`; panics
/// otherwise). Returns 0 and adds nothing when no strand has a neighbour. Zero-length
/// segments have a zero orientation and pass no gradient.
///
/// ```
/// use glam::Vec3;
/// use strandhead_geom::StrandSet;
/// let mut s = StrandSet::new();
/// s.push_strand(&[Vec3::ZERO, Vec3::new(0.0, -0.1, 0.0), Vec3::new(0.0, -0.2, 0.0)]);
/// s.push_strand(&[Vec3::X * 0.01, Vec3::new(0.01, -0.1, 0.0), Vec3::new(0.02, -0.2, 0.0)]);
/// let mut grad = vec![Vec3::ZERO; s.num_points()];
/// let l = strandhead_loss::l_ori(&s, &[(0, 1)], 1e4, &mut grad);
/// assert!(l > 0.0);
/// ```
pub fn l_ori(strands: &StrandSet, pairs: &[(usize, usize)], weight: f64, grad: &mut [Vec3]) -> f64 {
    assert_eq!(
        grad.len(),
        strands.num_points(),
        "l_ori: grad has {} entries for {} points",
        grad.len(),
        strands.num_points()
    );
    let n = strands.num_strands();
    let offsets = strands.offsets();
    // The same neighbour lists CS_ori uses, so l_ori(weight 1) = 1 − cs_ori.
    let adj = strandhead_geom::stats::neighbour_lists(n, pairs);
    let (ori, len) = all_orientations(strands.points(), offsets);
    let n_ori = |i: usize| strands.strand_len(i).saturating_sub(1);
    let counted = (0..n).filter(|&i| !adj[i].is_empty() && n_ori(i) > 0).count();
    if counted == 0 {
        return 0.0;
    }
    // w_ij, laid out like the orientations.
    let mut w = vec![0.0f64; strands.num_points()];
    {
        let mut parts = split_by_offsets(&mut w, offsets);
        parts.par_iter_mut().enumerate().for_each(|(i, wi)| {
            let ji = n_ori(i);
            if adj[i].is_empty() || ji == 0 {
                return;
            }
            for (j, wij) in wi.iter_mut().enumerate().take(ji) {
                let nij = adj[i].iter().filter(|&&k| j < n_ori(k)).count();
                if nij > 0 {
                    *wij = 1.0 / (counted as f64 * ji as f64 * nij as f64);
                }
            }
        });
    }
    let mut parts = split_by_offsets(grad, offsets);
    let per_strand: Vec<f64> = parts
        .par_iter_mut()
        .enumerate()
        .map(|(i, gi)| {
            let ji = n_ori(i);
            if adj[i].is_empty() || ji == 0 {
                return 0.0;
            }
            let oi = offsets[i];
            let mut cs = 0.0f64;
            let mut g_o = vec![DVec3::ZERO; ji];
            for (j, go) in g_o.iter_mut().enumerate() {
                let wij = w[oi + j];
                for &k in &adj[i] {
                    if j < n_ori(k) {
                        let ok = ori[offsets[k] + j];
                        cs += wij * ori[oi + j].dot(ok);
                        *go += (wij + w[offsets[k] + j]) * ok;
                    }
                }
                // L = weight (1 − CS): the gradient is −weight ∂CS.
                *go *= -weight;
            }
            let mut gp = vec![DVec3::ZERO; ji + 1];
            scatter_orientation_grads(&ori[oi..oi + ji], &len[oi..oi + ji], &g_o, &mut gp);
            crate::util::add_into(gi, &gp);
            cs
        })
        .collect();
    let cs: f64 = per_strand.iter().sum();
    weight * (1.0 - cs)
}
