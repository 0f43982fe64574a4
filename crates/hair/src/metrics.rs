//! Hair quality metrics: the checks `metrics.json` reports and the tests assert.
//!
//! | metric | pass when |
//! |---|---|
//! | points inside the head | none with head SDF < −0.5 mm ([`INSIDE_HEAD_M`]) |
//! | points in the face volume | < 1 % of points, unless a fringe was asked for |
//! | roots on the scalp | every root within 1 mm of its place [`ROOT_STANDOFF`] out from the scalp |
//! | mean strand length | inside the length class's range ([`LengthClass::range_m`]) |
//! | C_mean | within ±30 % of the class's C_target (not for bald) |
//! | CS_ori | ≥ 0.9, neighbours = 1-ring of the Delaunay triangulation of the roots in scalp UV |

use crate::roots::ROOT_STANDOFF;
use crate::surface::HeadSurface;
use glam::{Vec2, Vec3};
use serde::Serialize;
use spade::{DelaunayTriangulation, Point2, Triangulation};
use strandhead_geom::StrandSet;
use strandhead_spec::hair_words::{HairSpec, LengthClass};

/// A point counts as inside the head below this signed distance (metres, negative).
pub const INSIDE_HEAD_M: f32 = -0.0005;
/// Largest allowed difference between a root's distance from the scalp surface and
/// [`ROOT_STANDOFF`], the height roots are placed at (metres).
pub const ROOT_TOLERANCE_M: f32 = 0.001;
/// Largest allowed fraction of points inside the face volume without a fringe.
pub const MAX_FACE_FRACTION: f32 = 0.01;
/// Allowed relative deviation of C_mean from C_target.
pub const C_TOLERANCE: f32 = 0.3;
/// Smallest allowed CS_ori.
pub const MIN_CS_ORI: f32 = 0.9;

/// Pass / fail of each check.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Checks {
    pub no_points_in_head: bool,
    pub face_clear: bool,
    pub roots_on_scalp: bool,
    pub length_in_range: bool,
    pub curvature_on_target: bool,
    pub orientation_coherent: bool,
}

impl Checks {
    pub fn all(&self) -> bool {
        self.no_points_in_head
            && self.face_clear
            && self.roots_on_scalp
            && self.length_in_range
            && self.curvature_on_target
            && self.orientation_coherent
    }

    /// Names of the failed checks.
    pub fn failed(&self) -> Vec<&'static str> {
        let mut f = Vec::new();
        for (ok, name) in [
            (self.no_points_in_head, "no_points_in_head"),
            (self.face_clear, "face_clear"),
            (self.roots_on_scalp, "roots_on_scalp"),
            (self.length_in_range, "length_in_range"),
            (self.curvature_on_target, "curvature_on_target"),
            (self.orientation_coherent, "orientation_coherent"),
        ] {
            if !ok {
                f.push(name);
            }
        }
        f
    }
}

/// Everything `metrics.json` holds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct HairMetrics {
    pub strands: usize,
    pub points: usize,
    /// Points with head SDF < −0.5 mm.
    pub points_inside_head: usize,
    /// Most negative head SDF over all points (metres).
    pub min_head_sdf_m: f32,
    /// Smallest head SDF over the points after each root (metres): what a collision loss
    /// with a margin sees ([`clearance`]); above 1 mm means the pipeline's L_colli is 0.
    pub min_clearance_m: f32,
    /// Fraction of points inside the face volume.
    pub face_fraction: f32,
    pub fringe: bool,
    /// Roots more than 1 mm off their place [`ROOT_STANDOFF`] out from the scalp.
    pub roots_off_scalp: usize,
    pub max_root_distance_m: f32,
    pub mean_length_m: f32,
    pub length_class: LengthClass,
    pub length_range_m: (f32, f32),
    pub c_mean: f32,
    pub c_target: f32,
    pub cs_ori: f32,
    /// Number of Delaunay neighbour pairs CS_ori used.
    pub neighbour_pairs: usize,
    pub checks: Checks,
}

/// Undirected neighbour pairs: the edges of the Delaunay triangulation of `uv`. Duplicate
/// points share the first one's neighbours.
pub fn delaunay_pairs(uv: &[Vec2]) -> Vec<(usize, usize)> {
    let mut tri: DelaunayTriangulation<Point2<f64>> = DelaunayTriangulation::new();
    let mut owner: Vec<usize> = Vec::new();
    for (i, p) in uv.iter().enumerate() {
        if !p.is_finite() {
            continue;
        }
        if let Ok(h) = tri.insert(Point2::new(p.x as f64, p.y as f64)) {
            if h.index() == owner.len() {
                owner.push(i);
            }
        }
    }
    let mut pairs: Vec<(usize, usize)> = tri
        .undirected_edges()
        .map(|e| {
            let [a, b] = e.vertices();
            let (a, b) = (owner[a.fix().index()], owner[b.fix().index()]);
            (a.min(b), a.max(b))
        })
        .collect();
    pairs.sort_unstable();
    pairs.dedup();
    pairs
}

/// The pairs whose roots (`positions`) lie within 3× the median pair distance: the UV
/// chart's Delaunay triangulation also joins roots across gaps in the scalp (around the
/// ears, along the hairline), which are not neighbours on the head.
pub fn local_pairs(positions: &[Vec3], pairs: &[(usize, usize)]) -> Vec<(usize, usize)> {
    let d = |&(a, b): &(usize, usize)| positions[a].distance(positions[b]);
    let mut lengths: Vec<f32> =
        pairs.iter().filter(|(a, b)| *a < positions.len() && *b < positions.len()).map(d).collect();
    if lengths.is_empty() {
        return Vec::new();
    }
    lengths.sort_unstable_by(f32::total_cmp);
    let limit = 3.0 * lengths[lengths.len() / 2];
    pairs.iter().copied().filter(|p| p.0 < positions.len() && p.1 < positions.len() && d(p) <= limit).collect()
}

/// How far each strand stands out from the head: the largest head SDF value over its points.
pub fn standoff(head: &dyn HeadSurface, strands: &StrandSet) -> Vec<f32> {
    (0..strands.num_strands())
        .map(|i| strands.strand(i).iter().map(|p| head.head_sdf(*p).0).fold(0.0f32, f32::max))
        .collect()
}

/// How close each strand comes to the head: the smallest head SDF value over its points
/// after the root (metres). This is what a collision loss with a margin sees (the
/// pipeline's L_colli = Σ relu(margin − sdf) leaves the pinned roots out): a groom whose
/// clearances all exceed the margin starts with L_colli = 0.
pub fn clearance(head: &dyn HeadSurface, strands: &StrandSet) -> Vec<f32> {
    (0..strands.num_strands())
        .map(|i| strands.strand(i).iter().skip(1).map(|p| head.head_sdf(*p).0).fold(f32::INFINITY, f32::min))
        .collect()
}

/// Like [`clearance`] for the face volume: the smallest face SDF over each strand's points
/// after the root (metres).
pub fn face_clearance(head: &dyn HeadSurface, strands: &StrandSet) -> Vec<f32> {
    (0..strands.num_strands())
        .map(|i| strands.strand(i).iter().skip(1).map(|p| head.face_sdf(*p).0).fold(f32::INFINITY, f32::min))
        .collect()
}

/// Stray tufts: strands that stand out from the head (see [`standoff`]) more than `margin`
/// metres beyond the median of their neighbours (`pairs`, e.g. [`delaunay_pairs`] of the
/// roots). A tuft is hair that leaves the surface its neighbours make, which is what the eye
/// catches as a strand poking out. Returns the indices, ascending.
pub fn stray_strands(standoff: &[f32], pairs: &[(usize, usize)], margin: f32) -> Vec<usize> {
    let mut nbrs: Vec<Vec<f32>> = vec![Vec::new(); standoff.len()];
    for &(a, b) in pairs {
        if a < standoff.len() && b < standoff.len() {
            nbrs[a].push(standoff[b]);
            nbrs[b].push(standoff[a]);
        }
    }
    let mut out = Vec::new();
    for (i, v) in nbrs.iter_mut().enumerate() {
        if v.is_empty() {
            continue;
        }
        v.sort_unstable_by(f32::total_cmp);
        let median = v[v.len() / 2];
        if standoff[i] > median + margin {
            out.push(i);
        }
    }
    out
}

/// Measures `strands` (roots at `root_uv`) against `spec` on `head`.
pub fn measure(head: &dyn HeadSurface, strands: &StrandSet, root_uv: &[Vec2], spec: &HairSpec) -> HairMetrics {
    let mut inside = 0usize;
    let mut min_sdf = f32::INFINITY;
    let mut in_face = 0usize;
    for p in strands.points() {
        let v = head.head_sdf(*p).0;
        min_sdf = min_sdf.min(v);
        if v < INSIDE_HEAD_M {
            inside += 1;
        }
        if head.face_sdf(*p).0 < 0.0 {
            in_face += 1;
        }
    }
    let points = strands.num_points();
    let face_fraction = if points == 0 { 0.0 } else { in_face as f32 / points as f32 };
    let mut off = 0usize;
    let mut max_root = 0.0f32;
    for i in 0..strands.num_strands() {
        if let Some(r) = strands.root(i) {
            let d = head.scalp_distance(r);
            max_root = max_root.max(d);
            if (d - ROOT_STANDOFF).abs() > ROOT_TOLERANCE_M {
                off += 1;
            }
        }
    }
    let lengths = strands.lengths();
    let mean_length = if lengths.is_empty() { 0.0 } else { lengths.iter().sum::<f32>() / lengths.len() as f32 };
    let c_mean = strandhead_geom::c_mean(strands);
    let pairs = if root_uv.len() == strands.num_strands() { delaunay_pairs(root_uv) } else { Vec::new() };
    let cs = strandhead_geom::cs_ori(strands, &pairs);
    let range = spec.length.range_m();
    let bald = spec.is_bald();
    let checks = Checks {
        no_points_in_head: inside == 0,
        face_clear: spec.fringe || face_fraction < MAX_FACE_FRACTION,
        roots_on_scalp: off == 0,
        length_in_range: if bald { strands.is_empty() } else { mean_length >= range.0 && mean_length <= range.1 },
        curvature_on_target: bald || (c_mean - spec.c_target).abs() <= C_TOLERANCE * spec.c_target,
        orientation_coherent: cs >= MIN_CS_ORI,
    };
    HairMetrics {
        strands: strands.num_strands(),
        points,
        points_inside_head: inside,
        min_head_sdf_m: if points == 0 { 0.0 } else { min_sdf },
        min_clearance_m: if points == 0 {
            0.0
        } else {
            clearance(head, strands).into_iter().filter(|c| c.is_finite()).fold(f32::INFINITY, f32::min)
        },
        face_fraction,
        fringe: spec.fringe,
        roots_off_scalp: off,
        max_root_distance_m: max_root,
        mean_length_m: mean_length,
        length_class: spec.length,
        length_range_m: range,
        c_mean,
        c_target: spec.c_target,
        cs_ori: cs,
        neighbour_pairs: pairs.len(),
        checks,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delaunay_of_a_square_grid_has_grid_and_diagonal_edges() {
        let uv: Vec<Vec2> = (0..9).map(|i| Vec2::new((i % 3) as f32, (i / 3) as f32 + 0.01 * (i % 3) as f32)).collect();
        let pairs = delaunay_pairs(&uv);
        // 12 grid edges + 4 diagonals for 9 points in a 3×3 grid (2n − 2 − h + n... Euler).
        assert_eq!(pairs.len(), 16, "{pairs:?}");
        assert!(pairs.contains(&(0, 1)) && pairs.contains(&(0, 3)));
        assert!(!pairs.contains(&(0, 8)));
    }

    #[test]
    fn duplicate_points_do_not_panic() {
        let uv = vec![Vec2::ZERO, Vec2::ZERO, Vec2::X, Vec2::Y, Vec2::new(f32::NAN, 0.0)];
        let pairs = delaunay_pairs(&uv);
        assert_eq!(pairs.len(), 3);
    }
}
