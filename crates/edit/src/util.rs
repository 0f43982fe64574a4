use glam::Vec3;
use strandhead_geom::StrandSet;

/// The strands `idx` of `s`, in that order.
pub fn subset(s: &StrandSet, idx: &[usize]) -> StrandSet {
    let mut out = StrandSet::with_capacity(idx.len(), idx.iter().map(|&i| s.strand_len(i)).sum());
    for &i in idx {
        out.push_strand(s.strand(i));
    }
    out
}

/// The polyline `p` cut at arc length `len` (the cut point interpolated); at least the root.
pub fn truncate(p: &[Vec3], len: f32) -> Vec<Vec3> {
    let mut out = Vec::with_capacity(p.len());
    let Some(&first) = p.first() else { return out };
    out.push(first);
    let mut acc = 0.0f32;
    for w in p.windows(2) {
        let d = w[0].distance(w[1]);
        if acc + d >= len {
            let t = if d > 0.0 { ((len - acc) / d).clamp(0.0, 1.0) } else { 0.0 };
            out.push(w[0].lerp(w[1], t));
            return out;
        }
        acc += d;
        out.push(w[1]);
    }
    out
}

/// Resamples `p` to `n` points, or repeats its root when it has no length.
pub fn resample(p: &[Vec3], n: usize) -> Vec<Vec3> {
    let mut out = Vec::with_capacity(n);
    if !p.is_empty() {
        strandhead_geom::strands::resample_polyline_into(p, n, &mut out);
    }
    out
}
