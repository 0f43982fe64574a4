//! Per-point orientation and curvature, and the paper's hairstyle statistics.
//!
//! Definitions (paper eq. 4–5, cs_ori, c_mean), for a strand with points p_0..p_{P-1}:
//! - orientation o_j = normalize(p_{j+1} − p_j), j = 0..P−2 (P−1 values);
//! - curvature c_j = ‖o_j − o_{j−1}‖, j = 1..P−2 (P−2 values);
//! - C_mean = mean of every curvature value of every strand;
//! - CS_ori = mean over strands i with at least one neighbour of
//!   (1/(P−1)) Σ_j (1/|A(i)|) Σ_{k∈A(i)} o^i_j · o^k_j, with j running over the point indices
//!   both strands have.
//!
//! Zero-length segments get a zero orientation (and so contribute nothing), which keeps the
//! statistics finite on degenerate input.

use crate::StrandSet;
use glam::Vec3;

/// Unit orientations of strand `i`: `len − 1` vectors (empty for strands of < 2 points).
pub fn orientations(strand: &[Vec3]) -> Vec<Vec3> {
    strand.windows(2).map(|w| (w[1] - w[0]).normalize_or_zero()).collect()
}

/// Curvatures of one strand: `len − 2` values.
pub fn curvatures(strand: &[Vec3]) -> Vec<f32> {
    let o = orientations(strand);
    o.windows(2).map(|w| (w[1] - w[0]).length()).collect()
}

/// C_mean: the mean curvature over all points of all strands. 0 when no strand has three
/// points.
pub fn c_mean(strands: &StrandSet) -> f32 {
    let (sum, count) = strands.iter().fold((0.0f64, 0usize), |(s, c), st| {
        let cur = curvatures(st);
        (s + cur.iter().map(|&x| x as f64).sum::<f64>(), c + cur.len())
    });
    if count == 0 {
        0.0
    } else {
        (sum / count as f64) as f32
    }
}

/// Sorted, deduplicated, symmetric neighbour lists of `n` strands from undirected index
/// `pairs`; pairs naming a strand out of range, or a strand with itself, are dropped.
/// CS_ori and the L_ori loss both read neighbours through this, so they agree on A(i).
pub fn neighbour_lists(n: usize, pairs: &[(usize, usize)]) -> Vec<Vec<usize>> {
    let mut adj: Vec<Vec<usize>> = vec![Vec::new(); n];
    for &(a, b) in pairs {
        if a < n && b < n && a != b {
            adj[a].push(b);
            adj[b].push(a);
        }
    }
    for a in adj.iter_mut() {
        a.sort_unstable();
        a.dedup();
    }
    adj
}

/// CS_ori with neighbour relations given as undirected index pairs `(i, k)`.
///
/// Pairs naming a strand out of range, or a strand with itself, are ignored. Returns 1.0
/// when no strand has a neighbour (nothing disagrees).
pub fn cs_ori(strands: &StrandSet, pairs: &[(usize, usize)]) -> f32 {
    let n = strands.num_strands();
    let adj = neighbour_lists(n, pairs);
    let ori: Vec<Vec<Vec3>> = strands.iter().map(orientations).collect();
    let mut total = 0.0f64;
    let mut counted = 0usize;
    for i in 0..n {
        if adj[i].is_empty() || ori[i].is_empty() {
            continue;
        }
        let mut s = 0.0f64;
        for j in 0..ori[i].len() {
            let mut acc = 0.0f64;
            let mut cnt = 0usize;
            for &k in &adj[i] {
                if let Some(ok) = ori[k].get(j) {
                    acc += ori[i][j].dot(*ok) as f64;
                    cnt += 1;
                }
            }
            if cnt > 0 {
                s += acc / cnt as f64;
            }
        }
        total += s / ori[i].len() as f64;
        counted += 1;
    }
    if counted == 0 {
        1.0
    } else {
        (total / counted as f64) as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn helix(n: usize, radius: f32, pitch: f32, turns: f32) -> Vec<Vec3> {
        (0..n)
            .map(|i| {
                let t = turns * std::f32::consts::TAU * i as f32 / (n - 1) as f32;
                Vec3::new(radius * t.cos(), -pitch * t / std::f32::consts::TAU, radius * t.sin())
            })
            .collect()
    }

    #[test]
    fn straight_strands_have_zero_curvature_and_full_similarity() {
        let mut s = StrandSet::new();
        for i in 0..4 {
            s.push_strand_iter((0..10).map(|j| Vec3::new(i as f32 * 0.01, -0.01 * j as f32, 0.0)));
        }
        assert!(c_mean(&s).abs() < 1e-6);
        assert!((cs_ori(&s, &[(0, 1), (1, 2), (2, 3)]) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn helix_curvature_matches_turning_angle() {
        // For a uniformly sampled helix the turning angle between consecutive chords is
        // constant; c = 2 sin(angle / 2).
        let p = helix(200, 0.01, 0.02, 5.0);
        let c = curvatures(&p);
        let o = orientations(&p);
        let angle = o[0].angle_between(o[1]);
        let want = 2.0 * (angle / 2.0).sin();
        assert!(c.iter().all(|&x| (x - want).abs() < 1e-4));
    }

    #[test]
    fn opposite_neighbours_give_minus_one() {
        let mut s = StrandSet::new();
        s.push_strand(&[Vec3::ZERO, Vec3::X, Vec3::X * 2.0]);
        s.push_strand(&[Vec3::ZERO, -Vec3::X, -Vec3::X * 2.0]);
        assert!((cs_ori(&s, &[(0, 1)]) + 1.0).abs() < 1e-6);
        // Out-of-range and self pairs are ignored.
        assert_eq!(cs_ori(&s, &[(0, 0), (0, 7)]), 1.0);
    }
}
