//! The metrics `report.json` holds, measured on guide strands: the same function runs in
//! the pipeline and in `strandhead eval` (which has only the files), so both give the same
//! numbers. Root UVs are the projections of the strands' roots onto the head's scalp (not
//! the UVs the groom was grown at), so a reader with only `hair_guides.data` and the head
//! gets the same neighbour triangulation.

use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};
use strandhead_geom::StrandSet;
use strandhead_hair::metrics::{delaunay_pairs, measure};
use strandhead_hair::HairSpec;
use strandhead_head::Head;

/// `report.json`'s `metrics` / `init_metrics`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Orientation consistency over the Delaunay neighbours of the roots in scalp UV.
    pub cs_ori: f32,
    /// Mean curvature over every point.
    pub c_mean: f32,
    /// The style's curvature target.
    pub c_target: f32,
    /// Fraction of points inside the head (head SDF below −0.5 mm).
    pub collision_fraction: f32,
    /// Fraction of points inside the face volume.
    pub face_fraction: f32,
    /// Fraction of points outside the bounding box (initial hair bounds + 11 %).
    pub bbox_fraction: f32,
    /// Mean strand length (m).
    pub mean_length_m: f32,
    pub strands: usize,
    pub points_per_strand: usize,
}

/// The bounding box of L_bbox, as stored in `report.json` so that `eval` can measure
/// `bbox_fraction` from the files.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BoxBounds {
    pub min: [f32; 3],
    pub max: [f32; 3],
}

impl BoxBounds {
    pub fn contains(&self, p: Vec3) -> bool {
        (0..3).all(|k| p[k] >= self.min[k] && p[k] <= self.max[k])
    }
}

/// Scalp UVs of the strands' roots (projected onto the scalp, clamped to the unit square).
pub fn root_uvs(head: &Head, strands: &StrandSet) -> Vec<Vec2> {
    (0..strands.num_strands())
        .map(|i| strands.root(i).map_or(Vec2::splat(0.5), |r| head.scalp.project(r).uv.clamp(Vec2::ZERO, Vec2::ONE)))
        .collect()
}

/// Measures guide strands. `bbox`: `None` gives `bbox_fraction` 0.
pub fn measure_guides(head: &Head, strands: &StrandSet, spec: &HairSpec, bbox: Option<&BoxBounds>) -> Metrics {
    let uv = root_uvs(head, strands);
    let m = measure(head, strands, &uv, spec);
    let points = strands.num_points();
    let frac = |k: usize| if points == 0 { 0.0 } else { k as f32 / points as f32 };
    let outside = bbox.map_or(0, |b| strands.points().iter().filter(|p| !b.contains(**p)).count());
    Metrics {
        cs_ori: m.cs_ori,
        c_mean: m.c_mean,
        c_target: m.c_target,
        collision_fraction: frac(m.points_inside_head),
        face_fraction: m.face_fraction,
        bbox_fraction: frac(outside),
        mean_length_m: m.mean_length_m,
        strands: strands.num_strands(),
        points_per_strand: strands.uniform_points().unwrap_or(0),
    }
}

/// The neighbour pairs of L_ori and CS_ori for these strands.
pub fn neighbour_pairs(head: &Head, strands: &StrandSet) -> Vec<(usize, usize)> {
    delaunay_pairs(&root_uvs(head, strands))
}

/// The acceptance thresholds, checked on final metrics.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Acceptance {
    pub collision_zero: bool,
    pub face_under_1pct: bool,
    pub cs_ori_at_least_0_9: bool,
    pub c_mean_within_30pct: bool,
    /// Every prior loss term is lower on the final guides than at the start of the
    /// optimisation (terms that are zero at both ends count as lower).
    pub every_loss_lower: bool,
}

impl Acceptance {
    pub fn new(m: &Metrics, fringe: bool, every_loss_lower: bool) -> Acceptance {
        let hairless = m.strands == 0;
        Acceptance {
            collision_zero: m.collision_fraction == 0.0,
            face_under_1pct: fringe || m.face_fraction < 0.01,
            cs_ori_at_least_0_9: hairless || m.cs_ori >= 0.9,
            c_mean_within_30pct: hairless || (m.c_target > 0.0 && (m.c_mean - m.c_target).abs() / m.c_target < 0.3),
            every_loss_lower,
        }
    }

    pub fn all(&self) -> bool {
        self.collision_zero
            && self.face_under_1pct
            && self.cs_ori_at_least_0_9
            && self.c_mean_within_30pct
            && self.every_loss_lower
    }
}
