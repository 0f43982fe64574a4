//! Shared pieces: f64 orientation with its backward pass, and splitting the gradient buffer
//! into one disjoint slice per strand so strands can be processed in parallel without
//! order-dependent reductions.

use glam::{DVec3, Vec3};

/// Segments shorter than this (metres) have no defined direction: their orientation is the
/// zero vector and they pass no gradient (matches `normalize_or_zero` in `strandhead_geom::stats`
/// up to this sub-nanometre band).
pub const MIN_SEGMENT: f64 = 1e-9;

/// `normalize(b − a)` in f64, or zero for a degenerate segment. Also returns the length.
#[inline]
pub fn orientation(a: Vec3, b: Vec3) -> (DVec3, f64) {
    let d = b.as_dvec3() - a.as_dvec3();
    let len = d.length();
    if len.is_finite() && len > MIN_SEGMENT {
        (d / len, len)
    } else {
        (DVec3::ZERO, 0.0)
    }
}

/// Backward of `o = d / ‖d‖`: the gradient w.r.t. `d` given the gradient `g` w.r.t. `o`.
/// Zero for degenerate segments (`len == 0`).
#[inline]
pub fn orientation_backward(o: DVec3, len: f64, g: DVec3) -> DVec3 {
    if len == 0.0 {
        DVec3::ZERO
    } else {
        (g - o * o.dot(g)) / len
    }
}

/// Orientations of every strand in one flat buffer laid out like the points:
/// entry `offsets[i] + j` is `o_j` of strand `i` (the last point of each strand has none and
/// holds zero). The second buffer holds the segment lengths (0 for degenerate segments).
pub fn all_orientations(points: &[Vec3], offsets: &[usize]) -> (Vec<DVec3>, Vec<f64>) {
    use rayon::prelude::*;
    let mut ori = vec![DVec3::ZERO; points.len()];
    let mut len = vec![0.0f64; points.len()];
    let mut o_parts = split_by_offsets(&mut ori, offsets);
    let mut l_parts = split_by_offsets(&mut len, offsets);
    o_parts.par_iter_mut().zip(l_parts.par_iter_mut()).enumerate().for_each(|(i, (o, l))| {
        let s = &points[offsets[i]..offsets[i + 1]];
        for j in 0..s.len().saturating_sub(1) {
            let (oj, lj) = orientation(s[j], s[j + 1]);
            o[j] = oj;
            l[j] = lj;
        }
    });
    (ori, len)
}

/// Splits `buf` (one entry per point) into one mutable slice per strand.
pub fn split_by_offsets<'a, T>(mut buf: &'a mut [T], offsets: &[usize]) -> Vec<&'a mut [T]> {
    let mut out = Vec::with_capacity(offsets.len().saturating_sub(1));
    for w in offsets.windows(2) {
        let (head, tail) = std::mem::take(&mut buf).split_at_mut(w[1] - w[0]);
        out.push(head);
        buf = tail;
    }
    out
}

/// Adds the per-point f64 gradient `src` into the f32 gradient `dst`.
#[inline]
pub fn add_into(dst: &mut [Vec3], src: &[DVec3]) {
    for (d, s) in dst.iter_mut().zip(src) {
        *d += s.as_vec3();
    }
}

/// Gradient w.r.t. the points of one strand from gradients w.r.t. its orientations:
/// `o_j = normalize(p_{j+1} − p_j)`, so `dL/dp_{j+1} += g_d` and `dL/dp_j −= g_d`.
pub fn scatter_orientation_grads(o: &[DVec3], len: &[f64], g_o: &[DVec3], out: &mut [DVec3]) {
    for j in 0..g_o.len() {
        let gd = orientation_backward(o[j], len[j], g_o[j]);
        out[j] -= gd;
        out[j + 1] += gd;
    }
}
