//! [`StrandSet`]: many polylines in one flat point buffer plus per-strand offsets.
//!
//! A million-point groom is one allocation, so loops over points stay cache-friendly and
//! the buffer can be handed to kernels (prismatization, rendering, file writers) as a
//! plain `&[f32]` without copying.

use glam::Vec3;
use serde::{Deserialize, Serialize};

/// Errors raised by strand-set constructors and checks.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum StrandError {
    /// Offsets must start at 0, never decrease, and end at the number of points.
    #[error("invalid strand offsets: {0}")]
    BadOffsets(String),
    /// A coordinate is NaN or infinite.
    #[error("strand {strand}, point {point}: coordinate is not finite ({value:?})")]
    NotFinite { strand: usize, point: usize, value: [f32; 3] },
    /// An operation needs every strand to have the same number of points.
    #[error("strands do not all have {expected} points (strand {strand} has {found})")]
    NotUniform { expected: usize, strand: usize, found: usize },
}

/// A set of polyline strands, root first, stored as one flat buffer.
///
/// Strand `i` owns `points[offsets[i]..offsets[i + 1]]`. `offsets` always has
/// `num_strands() + 1` entries and starts at 0. Strands with zero or one point are allowed
/// (USC-HairSalon uses them for empty roots) so that strand indices survive round trips.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StrandSet {
    points: Vec<Vec3>,
    offsets: Vec<usize>,
}

impl StrandSet {
    /// An empty set.
    pub fn new() -> Self {
        Self { points: Vec::new(), offsets: vec![0] }
    }

    /// An empty set with room for `strands` strands and `points` points in total.
    pub fn with_capacity(strands: usize, points: usize) -> Self {
        let mut offsets = Vec::with_capacity(strands + 1);
        offsets.push(0);
        Self { points: Vec::with_capacity(points), offsets }
    }

    /// Builds a set from a flat point buffer and offsets (`len = strands + 1`, starting at 0,
    /// non-decreasing, ending at `points.len()`).
    pub fn from_parts(points: Vec<Vec3>, offsets: Vec<usize>) -> Result<Self, StrandError> {
        if offsets.first() != Some(&0) {
            return Err(StrandError::BadOffsets("first offset must be 0".into()));
        }
        if offsets.windows(2).any(|w| w[1] < w[0]) {
            return Err(StrandError::BadOffsets("offsets decrease".into()));
        }
        if *offsets.last().unwrap() != points.len() {
            return Err(StrandError::BadOffsets(format!(
                "last offset {} != number of points {}",
                offsets.last().unwrap(),
                points.len()
            )));
        }
        Ok(Self { points, offsets })
    }

    /// Builds a set where every strand has exactly `points_per_strand` points.
    pub fn from_uniform(points: Vec<Vec3>, points_per_strand: usize) -> Result<Self, StrandError> {
        if points_per_strand == 0 || !points.len().is_multiple_of(points_per_strand) {
            return Err(StrandError::BadOffsets(format!(
                "{} points cannot be split into strands of {points_per_strand}",
                points.len()
            )));
        }
        let n = points.len() / points_per_strand;
        let offsets = (0..=n).map(|i| i * points_per_strand).collect();
        Ok(Self { points, offsets })
    }

    /// Appends one strand (root first).
    pub fn push_strand(&mut self, strand: &[Vec3]) {
        self.points.extend_from_slice(strand);
        self.offsets.push(self.points.len());
    }

    /// Appends one strand from an iterator of points.
    pub fn push_strand_iter(&mut self, strand: impl IntoIterator<Item = Vec3>) {
        self.points.extend(strand);
        self.offsets.push(self.points.len());
    }

    /// Number of strands (including empty ones).
    pub fn num_strands(&self) -> usize {
        self.offsets.len() - 1
    }

    /// Total number of points.
    pub fn num_points(&self) -> usize {
        self.points.len()
    }

    /// True when there are no strands.
    pub fn is_empty(&self) -> bool {
        self.num_strands() == 0
    }

    /// All points, strand after strand.
    pub fn points(&self) -> &[Vec3] {
        &self.points
    }

    /// All points, mutable (the strand structure cannot change through this).
    pub fn points_mut(&mut self) -> &mut [Vec3] {
        &mut self.points
    }

    /// The points as a flat `x, y, z, x, y, z, ...` slice.
    pub fn flat(&self) -> &[f32] {
        // Vec3 is #[repr(C)] { x, y, z: f32 } with no padding, so a slice of n Vec3 is a
        // slice of 3n f32.
        unsafe { std::slice::from_raw_parts(self.points.as_ptr() as *const f32, self.points.len() * 3) }
    }

    /// Per-strand offsets into [`points`](Self::points); `num_strands() + 1` entries.
    pub fn offsets(&self) -> &[usize] {
        &self.offsets
    }

    /// Index range of strand `i` in the point buffer.
    pub fn range(&self, i: usize) -> std::ops::Range<usize> {
        self.offsets[i]..self.offsets[i + 1]
    }

    /// Points of strand `i`.
    pub fn strand(&self, i: usize) -> &[Vec3] {
        &self.points[self.range(i)]
    }

    /// Points of strand `i`, mutable.
    pub fn strand_mut(&mut self, i: usize) -> &mut [Vec3] {
        let r = self.range(i);
        &mut self.points[r]
    }

    /// Iterator over strands as slices.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = &[Vec3]> + '_ {
        self.offsets.windows(2).map(move |w| &self.points[w[0]..w[1]])
    }

    /// Number of points in strand `i`.
    pub fn strand_len(&self, i: usize) -> usize {
        self.offsets[i + 1] - self.offsets[i]
    }

    /// `Some(P)` when every strand has exactly `P` points (and there is at least one strand).
    pub fn uniform_points(&self) -> Option<usize> {
        if self.is_empty() {
            return None;
        }
        let p = self.strand_len(0);
        self.offsets.windows(2).all(|w| w[1] - w[0] == p).then_some(p)
    }

    /// Like [`uniform_points`](Self::uniform_points) but explains which strand breaks it.
    pub fn require_uniform(&self, expected: usize) -> Result<(), StrandError> {
        for (i, w) in self.offsets.windows(2).enumerate() {
            if w[1] - w[0] != expected {
                return Err(StrandError::NotUniform { expected, strand: i, found: w[1] - w[0] });
            }
        }
        Ok(())
    }

    /// Root (first point) of each strand; `None` for empty strands.
    pub fn root(&self, i: usize) -> Option<Vec3> {
        self.strand(i).first().copied()
    }

    /// Polyline length of strand `i` in metres.
    pub fn strand_length(&self, i: usize) -> f32 {
        polyline_length(self.strand(i))
    }

    /// Polyline length of every strand.
    pub fn lengths(&self) -> Vec<f32> {
        self.iter().map(polyline_length).collect()
    }

    /// Axis-aligned bounds `(min, max)` of all points; `None` when there are no points.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let first = *self.points.first()?;
        Some(self.points.iter().fold((first, first), |(lo, hi), p| (lo.min(*p), hi.max(*p))))
    }

    /// Checks every coordinate is finite.
    pub fn check_finite(&self) -> Result<(), StrandError> {
        for (s, w) in self.offsets.windows(2).enumerate() {
            for (j, p) in self.points[w[0]..w[1]].iter().enumerate() {
                if !p.is_finite() {
                    return Err(StrandError::NotFinite { strand: s, point: j, value: p.to_array() });
                }
            }
        }
        Ok(())
    }

    /// Resamples every strand to `count` points spaced evenly along its arc length
    /// (root and tip kept). Strands with fewer than two points, or of zero length, become
    /// `count` copies of their first point (or stay empty when they have none), so strand
    /// indices are preserved.
    pub fn resample(&self, count: usize) -> StrandSet {
        let mut out = StrandSet::with_capacity(self.num_strands(), self.num_strands() * count);
        for s in self.iter() {
            if s.is_empty() {
                out.offsets.push(out.points.len());
                continue;
            }
            resample_polyline_into(s, count, &mut out.points);
            out.offsets.push(out.points.len());
        }
        out
    }

    /// Keeps the strands for which `keep(i)` is true, in order.
    pub fn filter(&self, mut keep: impl FnMut(usize, &[Vec3]) -> bool) -> StrandSet {
        let mut out = StrandSet::new();
        for (i, s) in self.iter().enumerate() {
            if keep(i, s) {
                out.push_strand(s);
            }
        }
        out
    }

    /// Appends every strand of `other`.
    pub fn extend(&mut self, other: &StrandSet) {
        for s in other.iter() {
            self.push_strand(s);
        }
    }
}

/// Length of a polyline.
pub fn polyline_length(p: &[Vec3]) -> f32 {
    p.windows(2).map(|w| w[0].distance(w[1])).sum()
}

/// Appends `count` points evenly spaced by arc length along `src` to `out`.
/// `src` must not be empty.
pub fn resample_polyline_into(src: &[Vec3], count: usize, out: &mut Vec<Vec3>) {
    if count == 0 {
        return;
    }
    let total = polyline_length(src);
    if src.len() < 2 || total <= 0.0 || count == 1 {
        out.extend(std::iter::repeat_n(src[0], count));
        return;
    }
    let step = total / (count - 1) as f32;
    out.push(src[0]);
    let mut seg = 0usize;
    let mut seg_start = 0.0f32; // arc length at src[seg]
    let mut seg_len = src[0].distance(src[1]);
    for k in 1..count - 1 {
        let target = step * k as f32;
        while seg + 2 < src.len() && seg_start + seg_len < target {
            seg_start += seg_len;
            seg += 1;
            seg_len = src[seg].distance(src[seg + 1]);
        }
        let t = if seg_len > 0.0 { ((target - seg_start) / seg_len).clamp(0.0, 1.0) } else { 0.0 };
        out.push(src[seg].lerp(src[seg + 1], t));
    }
    out.push(*src.last().unwrap());
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(n: usize, len: f32) -> Vec<Vec3> {
        (0..n).map(|i| Vec3::new(0.0, -len * i as f32 / (n - 1) as f32, 0.0)).collect()
    }

    #[test]
    fn offsets_and_access() {
        let mut s = StrandSet::new();
        s.push_strand(&line(3, 1.0));
        s.push_strand(&[]);
        s.push_strand(&line(5, 2.0));
        assert_eq!(s.num_strands(), 3);
        assert_eq!(s.num_points(), 8);
        assert_eq!(s.strand_len(1), 0);
        assert_eq!(s.offsets(), &[0, 3, 3, 8]);
        assert!((s.strand_length(2) - 2.0).abs() < 1e-6);
        assert_eq!(s.flat().len(), 24);
        assert_eq!(s.flat()[4], -0.5);
        assert_eq!(s.uniform_points(), None);
    }

    #[test]
    fn from_parts_rejects_bad_offsets() {
        assert!(StrandSet::from_parts(vec![Vec3::ZERO; 3], vec![0, 2]).is_err());
        assert!(StrandSet::from_parts(vec![Vec3::ZERO; 3], vec![1, 3]).is_err());
        assert!(StrandSet::from_parts(vec![Vec3::ZERO; 3], vec![0, 2, 1, 3]).is_err());
        assert!(StrandSet::from_parts(vec![Vec3::ZERO; 3], vec![0, 1, 3]).is_ok());
    }

    #[test]
    fn resample_keeps_ends_and_spacing() {
        // An L-shaped polyline with uneven segments.
        let src = vec![Vec3::ZERO, Vec3::new(0.1, 0.0, 0.0), Vec3::new(0.1, 0.0, 0.3), Vec3::new(0.1, 0.0, 0.4)];
        let mut s = StrandSet::new();
        s.push_strand(&src);
        let r = s.resample(100);
        assert_eq!(r.uniform_points(), Some(100));
        let p = r.strand(0);
        assert_eq!(p[0], src[0]);
        assert_eq!(p[99], src[3]);
        let want = 0.5 / 99.0;
        for w in p.windows(2) {
            // Chords across the corner are shorter than the arc; everything else is exact.
            let d = w[0].distance(w[1]);
            assert!(d <= want + 1e-5 && d > want * 0.7, "{d} vs {want}");
        }
        assert!((r.strand_length(0) - 0.5).abs() < 1e-3);
    }

    #[test]
    fn resample_degenerate_strands() {
        let mut s = StrandSet::new();
        s.push_strand(&[]);
        s.push_strand(&[Vec3::ONE]);
        s.push_strand(&[Vec3::ONE, Vec3::ONE]);
        let r = s.resample(4);
        assert_eq!(r.offsets(), &[0, 0, 4, 8]);
        assert!(r.points().iter().all(|p| *p == Vec3::ONE));
    }

    #[test]
    fn check_finite_names_point() {
        let mut s = StrandSet::new();
        s.push_strand(&line(3, 1.0));
        s.push_strand(&[Vec3::ZERO, Vec3::new(f32::NAN, 0.0, 0.0)]);
        assert!(matches!(s.check_finite(), Err(StrandError::NotFinite { strand: 1, point: 1, .. })));
    }
}
