//! Geometry-aware penalties: points inside an SDF (head collision, face volume) and points
//! outside a bounding box (paper supplement: L_colli = Σ relu(−s_head(p)),
//! L_face = Σ relu(−s_face(p)), L_bbox = Σ relu(s_bbox(p))).
//!
//! These are sums over points, not means (see the crate notes on normalisation). Each
//! strand's root (first point) is left out: roots sit on the scalp by construction (SDF ≈ 0)
//! and are pinned by [`crate::PointAdam`], so including them would only add a constant.

use crate::util::split_by_offsets;
use glam::Vec3;
use rayon::prelude::*;
use strandhead_geom::sdf::SdfGrid;
use strandhead_geom::StrandSet;

/// Relative enlargement of the hair's initial bounds that the paper's L_bbox uses (~11 %).
pub const BBOX_ENLARGE: f32 = 0.11;

/// Smallest half extent a [`BBox`] gets from [`BBox::around`] (metres), so a flat or
/// single-point groom does not yield a zero-thickness box that pins it to a plane.
pub const BBOX_MIN_HALF_EXTENT: f32 = 1e-3;

/// `weight · Σ relu(margin − sdf(p))` over every non-root point; adds `weight · ∂/∂p` into
/// `grad` (`grad.len() == strands.num_points()`; panics otherwise).
///
/// With `margin = 0` and the head SDF this is L_colli; with the face-volume SDF it is
/// L_face; a small positive margin (e.g. 2 mm) keeps hair a little off the skin. Non-finite
/// points are skipped. The gradient is `−weight · ∇sdf(p)` wherever the penalty is active,
/// with ∇sdf the exact gradient of the trilinear grid (`SdfGrid::value_grad`).
pub fn l_sdf_inside(strands: &StrandSet, sdf: &SdfGrid, margin: f32, weight: f64, grad: &mut [Vec3]) -> f64 {
    assert_eq!(
        grad.len(),
        strands.num_points(),
        "l_sdf_inside: grad has {} entries for {} points",
        grad.len(),
        strands.num_points()
    );
    let w32 = weight as f32;
    weight
        * sum_over_points(strands, grad, |p, g| {
            let (v, gs) = sdf.value_grad(p);
            let pen = margin - v;
            if pen > 0.0 {
                *g -= gs * w32;
                pen as f64
            } else {
                0.0
            }
        })
}

/// Σ `term(p, grad_p)` over every finite non-root point, strands in parallel (each strand's
/// partial sum in point order, then the strands' sums in strand order: deterministic).
/// `term` returns the point's penalty and adds its weighted gradient into `grad_p`.
fn sum_over_points(strands: &StrandSet, grad: &mut [Vec3], term: impl Fn(Vec3, &mut Vec3) -> f64 + Sync) -> f64 {
    let per_strand: Vec<f64> = split_by_offsets(grad, strands.offsets())
        .into_par_iter()
        .enumerate()
        .map(|(i, gi)| {
            let mut sum = 0.0f64;
            for (p, g) in strands.strand(i).iter().zip(gi.iter_mut()).skip(1) {
                if p.is_finite() {
                    sum += term(*p, g);
                }
            }
            sum
        })
        .collect();
    per_strand.iter().sum::<f64>()
}

/// Fraction of non-root points with `sdf(p) < -tolerance` (diagnostic for reports and tests).
pub fn fraction_inside(strands: &StrandSet, sdf: &SdfGrid, tolerance: f32) -> f64 {
    let per_strand: Vec<(usize, usize)> = (0..strands.num_strands())
        .into_par_iter()
        .map(|i| {
            let s = strands.strand(i);
            let inside = s.iter().skip(1).filter(|p| p.is_finite() && sdf.value(**p) < -tolerance).count();
            (inside, s.len().saturating_sub(1))
        })
        .collect();
    let (inside, total) = per_strand.iter().fold((0, 0), |(a, b), &(x, y)| (a + x, b + y));
    if total == 0 {
        0.0
    } else {
        inside as f64 / total as f64
    }
}

/// An axis-aligned box, the region L_bbox keeps hair in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BBox {
    pub min: Vec3,
    pub max: Vec3,
}

impl BBox {
    /// The bounds of every finite point of `strands`, grown about their centre so each half
    /// extent is `(1 + enlarge)` times larger (paper: `enlarge` ≈ [`BBOX_ENLARGE`]) and at
    /// least [`BBOX_MIN_HALF_EXTENT`]. `None` when there is no finite point or `enlarge` is
    /// negative or not finite.
    pub fn around(strands: &StrandSet, enlarge: f32) -> Option<BBox> {
        if !(enlarge.is_finite() && enlarge >= 0.0) {
            return None;
        }
        let mut it = strands.points().iter().filter(|p| p.is_finite());
        let first = *it.next()?;
        let (lo, hi) = it.fold((first, first), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
        let c = (lo + hi) * 0.5;
        let h = ((hi - lo) * 0.5 * (1.0 + enlarge)).max(Vec3::splat(BBOX_MIN_HALF_EXTENT));
        Some(BBox { min: c - h, max: c + h })
    }

    /// Signed distance to the box surface (negative inside).
    pub fn sdf(&self, p: Vec3) -> f32 {
        let c = (self.min + self.max) * 0.5;
        let h = (self.max - self.min) * 0.5;
        let q = (p - c).abs() - h;
        q.max(Vec3::ZERO).length() + q.max_element().min(0.0)
    }

    /// True when `p` is inside or on the box.
    pub fn contains(&self, p: Vec3) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }
}

/// `weight · Σ relu(sdf_box(p))` over every non-root point: the Euclidean distance of each
/// outside point to the box. Adds `weight · ∂/∂p` into `grad` (`grad.len() ==
/// strands.num_points()`; panics otherwise). Inside the box the loss and gradient are 0.
pub fn l_bbox(strands: &StrandSet, bbox: &BBox, weight: f64, grad: &mut [Vec3]) -> f64 {
    assert_eq!(
        grad.len(),
        strands.num_points(),
        "l_bbox: grad has {} entries for {} points",
        grad.len(),
        strands.num_points()
    );
    let c = ((bbox.min + bbox.max) * 0.5).as_dvec3();
    let h = ((bbox.max - bbox.min) * 0.5).as_dvec3();
    weight
        * sum_over_points(strands, grad, |p, g| {
            let d = p.as_dvec3() - c;
            let out = (d.abs() - h).max(glam::DVec3::ZERO);
            let dist = out.length();
            if dist > 0.0 {
                // ∂‖out‖/∂p = (out/‖out‖) ⊙ sign(p − c) on the axes that are outside.
                let dir = out / dist * d.signum();
                *g += (dir * weight).as_vec3();
            }
            dist
        })
}
