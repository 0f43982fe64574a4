//! L_cur: L1 distance between mean curvature and a target (paper: C_target = 0.02 straight,
//! 0.05 normal, 0.1 wavy, 0.2 curly).
//!
//! Curvature c_j = ‖o_j − o_{j−1}‖ with o_j = normalize(p_{j+1} − p_j), j = 1..P−2, as in
//! `strandhead_geom::stats::curvatures`. ∂c_j/∂o_j = u_j, ∂c_j/∂o_{j−1} = −u_j with
//! u_j = (o_j − o_{j−1}) / c_j (zero when c_j = 0: the subgradient that keeps straight
//! strands finite).

use crate::util::{add_into, orientation, scatter_orientation_grads, split_by_offsets};
use glam::{DVec3, Vec3};
use rayon::prelude::*;
use strandhead_geom::StrandSet;

/// Σ_j c_j over one strand and the number of curvature values (`len − 2`).
pub fn strand_curvature_sum(s: &[Vec3]) -> (f64, usize) {
    if s.len() < 3 {
        return (0.0, 0);
    }
    let mut prev = orientation(s[0], s[1]).0;
    let mut sum = 0.0;
    for w in s[1..].windows(2) {
        let o = orientation(w[0], w[1]).0;
        sum += (o - prev).length();
        prev = o;
    }
    (sum, s.len() - 2)
}

/// Adds `coef · ∂(Σ_j c_j)/∂p` for one strand into `out` (f64, one entry per point).
fn strand_curvature_backward(s: &[Vec3], coef: f64, out: &mut [DVec3]) {
    if s.len() < 3 || coef == 0.0 {
        return;
    }
    let m = s.len() - 1;
    let (o, len): (Vec<DVec3>, Vec<f64>) = s.windows(2).map(|w| orientation(w[0], w[1])).unzip();
    let mut g_o = vec![DVec3::ZERO; m];
    for j in 1..m {
        let diff = o[j] - o[j - 1];
        let c = diff.length();
        if c > 0.0 {
            let u = diff * (coef / c);
            g_o[j] += u;
            g_o[j - 1] -= u;
        }
    }
    scatter_orientation_grads(&o, &len, &g_o, out);
}

/// Curvature loss `weight · |C_mean − c_target|` with C_mean the mean of every curvature
/// value of every strand (paper's L_cur; the same C_mean as `strandhead_geom::stats::c_mean`).
///
/// Adds `weight · ∂L/∂p` into `grad` (`grad.len() == strands.num_points()`; panics
/// otherwise). Strands with fewer than three points contribute nothing; 0 when no strand
/// has three points. At C_mean = c_target exactly the subgradient 0 is used.
pub fn l_cur(strands: &StrandSet, c_target: f64, weight: f64, grad: &mut [Vec3]) -> f64 {
    assert_eq!(
        grad.len(),
        strands.num_points(),
        "l_cur: grad has {} entries for {} points",
        grad.len(),
        strands.num_points()
    );
    let sums: Vec<(f64, usize)> =
        (0..strands.num_strands()).into_par_iter().map(|i| strand_curvature_sum(strands.strand(i))).collect();
    let (total, count) = sums.iter().fold((0.0, 0usize), |(a, c), &(s, n)| (a + s, c + n));
    if count == 0 {
        return 0.0;
    }
    let mean = total / count as f64;
    let diff = mean - c_target;
    let coef = weight * sign(diff) / count as f64;
    let offsets = strands.offsets();
    split_by_offsets(grad, offsets).into_par_iter().enumerate().for_each(|(i, gi)| {
        let s = strands.strand(i);
        let mut gp = vec![DVec3::ZERO; s.len()];
        strand_curvature_backward(s, coef, &mut gp);
        add_into(gi, &gp);
    });
    weight * diff.abs()
}

/// Per-strand variant: `weight · mean_i |C_mean(i) − c_target|` over the strands with at
/// least three points, C_mean(i) the strand's own mean curvature.
///
/// Unlike [`l_cur`], a groom cannot satisfy it by making some strands very curly and others
/// straight, which is what an edit ("curl this hair to 0.2") wants. Same gradient rules as
/// [`l_cur`].
pub fn l_cur_per_strand(strands: &StrandSet, c_target: f64, weight: f64, grad: &mut [Vec3]) -> f64 {
    per_strand(strands, &|_| c_target, weight, grad, "l_cur_per_strand")
}

/// Like [`l_cur_per_strand`] with one target per strand (`targets.len() ==
/// strands.num_strands()`; panics otherwise): `weight · mean_i |C_mean(i) − targets[i]|`.
/// With each strand's own current C_mean as its target it keeps every strand's curliness
/// while other losses move the points (e.g. fitting a groom to a new head).
pub fn l_cur_targets(strands: &StrandSet, targets: &[f64], weight: f64, grad: &mut [Vec3]) -> f64 {
    assert_eq!(
        targets.len(),
        strands.num_strands(),
        "l_cur_targets: {} targets for {} strands",
        targets.len(),
        strands.num_strands()
    );
    per_strand(strands, &|i| targets[i], weight, grad, "l_cur_targets")
}

/// Mean curvature of every strand (0 for strands with fewer than three points).
pub fn strand_c_means(strands: &StrandSet) -> Vec<f64> {
    strands
        .iter()
        .map(|s| {
            let (sum, n) = strand_curvature_sum(s);
            if n == 0 {
                0.0
            } else {
                sum / n as f64
            }
        })
        .collect()
}

fn per_strand(
    strands: &StrandSet,
    target: &(dyn Fn(usize) -> f64 + Sync),
    weight: f64,
    grad: &mut [Vec3],
    name: &str,
) -> f64 {
    assert_eq!(
        grad.len(),
        strands.num_points(),
        "{name}: grad has {} entries for {} points",
        grad.len(),
        strands.num_points()
    );
    let counted = strands.iter().filter(|s| s.len() >= 3).count();
    if counted == 0 {
        return 0.0;
    }
    let offsets = strands.offsets();
    let per_strand: Vec<f64> = split_by_offsets(grad, offsets)
        .into_par_iter()
        .enumerate()
        .map(|(i, gi)| {
            let s = strands.strand(i);
            let (sum, n) = strand_curvature_sum(s);
            if n == 0 {
                return 0.0;
            }
            let diff = sum / n as f64 - target(i);
            let mut gp = vec![DVec3::ZERO; s.len()];
            strand_curvature_backward(s, weight * sign(diff) / (counted as f64 * n as f64), &mut gp);
            add_into(gi, &gp);
            diff.abs()
        })
        .collect();
    weight * per_strand.iter().sum::<f64>() / counted as f64
}

fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}
