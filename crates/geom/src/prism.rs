//! Differentiable prismatization (DP): every strand becomes a thin K-sided prism whose
//! vertices are smooth functions of the strand points and radius, with a hand-written
//! backward pass.
//!
//! The construction follows the authors' implementation (see DESIGN.md). For strand points
//! `p_j` (j = 0..P−1), reference centre `c` (the centre of the bald head's bounding box)
//! and radius `w`:
//! - `d_j = p_{j+1} − p_j` (the last point copies the previous direction), `u_j = d_j/‖d_j‖`;
//! - `n_j = normalize((p_j − c) × d_j)`;
//! - `v[j,e] = p_j + w · rot_{u_j}(θ_e) n_j` with `θ_e = 2πe/K + π/2 + π/K` (Rodrigues;
//!   `n_j ⟂ u_j`, so `rot(n) = n cos θ + (u × n) sin θ`);
//! - sides `(v[j,e], v[j,e+1], v[j+1,e])`, `(v[j,e+1], v[j+1,e+1], v[j+1,e])`, e wrapping
//!   at K−1; caps: root `C0 = p_0`, tip `C1 = p_{P−1}`, fans `(C0, v[0,e+1], v[0,e])` and
//!   `(C1, v[last,e], v[last,e+1])`.
//!
//! Winding: `(n, u × n, u)` is right-handed, so increasing θ turns counter-clockwise about
//! `u`, and the side triangle `(v[j,e], v[j,e+1], v[j+1,e])` has normal
//! `tangent × u = cos θ n + sin θ (u × n)`, the outward radial direction. The literal
//! formulas are therefore outward-facing as written (positive signed volume; checked in
//! the tests), and the caps face −u at the root and +u at the tip.
//!
//! Vertex layout per strand: `P·K` side vertices point-major (`v[j,e]` at `j·K + e`), then
//! the root cap, then the tip cap: `P·K + 2` vertices, `2(P−1)K + 2K` faces. `K = 2` is a
//! flat ribbon (vertices `p ∓ w n`, lying in the plane tangent to the sphere about `c`),
//! with no caps and one quad per segment (the `e = 1` quad, which faces away from `c`):
//! `2P` vertices, `2(P−1)` faces.
//!
//! Non-smooth points (see [`Frames`](crate::prism_math::Frames)): a zero-length
//! segment borrows its neighbour's direction and passes no gradient into its own
//! endpoints; where `p − c` is parallel to `d` (or `p = c`) the reference falls back to one
//! that continues the previous point's frame, held constant in the backward pass. Away
//! from those sets the kernel is smooth and its gradient exact.
//!
//! ```
//! use glam::Vec3;
//! use strandhead_geom::{prism, StrandSet};
//! let mut hair = StrandSet::new();
//! hair.push_strand(&[Vec3::new(0.0, 1.7, 0.1), Vec3::new(0.0, 1.6, 0.12), Vec3::new(0.0, 1.5, 0.13)]);
//! let cfg = prism::PrismConfig { sides: 4, center: Vec3::new(0.0, 1.7, 0.0) };
//! let mesh = prism::prismatize(&hair, prism::Radius::Uniform(0.001), &cfg).unwrap();
//! assert_eq!(mesh.positions().len(), 3 * 4 + 2);
//! assert_eq!(mesh.faces().len(), 2 * 2 * 4 + 2 * 4);
//! assert!(mesh.to_trimesh().is_closed_consistent());
//! // Backward: dL/dvertices in, dL/dpoints and dL/dradius out.
//! let g = vec![Vec3::X; mesh.positions().len()];
//! let grad = prism::prism_backward(hair.points(), 3, prism::Radius::Uniform(0.001), &cfg, &g).unwrap();
//! assert_eq!(grad.points.len(), 3);
//! ```

use crate::prism_kernel::{backward_block, backward_block_f32, forward_block, forward_block_f32, Kernel};
use crate::prism_math::{as_v3, as_v3_mut, Real, V3};
use crate::prism_mesh::{check_index_range, check_points, check_vector};
pub use crate::prism_mesh::{Radius, RadiusOf, StrandMesh, StrandMeshError, StrandMeshKind};
use crate::StrandSet;
use glam::Vec3;
use rayon::prelude::*;

/// Strands per rayon task: enough work (~0.5 MB written) to hide scheduling costs while
/// keeping both cores busy on a few thousand strands.
const STRANDS_PER_TASK: usize = 64;

/// Parameters of the prismatization.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PrismConfig {
    /// Number of sides K (≥ 3 closed prism, 2 flat ribbon).
    pub sides: usize,
    /// Reference centre c (the centre of the bald head's bounding box).
    pub center: Vec3,
}

/// Gradients returned by [`prism_backward`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PrismGrad {
    /// dL/d(strand points), same layout as the input points.
    pub points: Vec<Vec3>,
    /// dL/d(radius of strand s), one value per strand whether the radius was uniform or not.
    pub radius: Vec<f32>,
}

impl PrismGrad {
    /// dL/dw for a uniform radius `w` shared by every strand: the sum of the per-strand values.
    pub fn radius_total(&self) -> f64 {
        self.radius.iter().map(|&g| g as f64).sum()
    }
}

/// Vertices per strand for `points` points and `sides` sides.
pub fn vertices_per_strand(points: usize, sides: usize) -> usize {
    if sides >= 3 {
        points * sides + 2
    } else {
        points * sides
    }
}

/// Faces per strand for `points` points and `sides` sides.
pub fn faces_per_strand(points: usize, sides: usize) -> usize {
    let side = 2 * points.saturating_sub(1);
    if sides >= 3 {
        side * sides + 2 * sides
    } else {
        side
    }
}

/// One strand's faces in local vertex indices, in the order described in the module docs.
pub fn strand_faces(points: usize, sides: usize) -> Vec<[u32; 3]> {
    let k = sides as u32;
    let v = |j: usize, e: u32| j as u32 * k + (e % k);
    let mut faces = Vec::with_capacity(faces_per_strand(points, sides));
    // K = 2: only the e = 1 quad, which faces away from the centre (see module docs).
    let edges: std::ops::Range<u32> = if sides >= 3 { 0..k } else { 1..2 };
    for j in 0..points.saturating_sub(1) {
        for e in edges.clone() {
            faces.push([v(j, e), v(j, e + 1), v(j + 1, e)]);
            faces.push([v(j, e + 1), v(j + 1, e + 1), v(j + 1, e)]);
        }
    }
    if sides >= 3 {
        let (c0, c1) = ((points * sides) as u32, (points * sides + 1) as u32);
        let last = points - 1;
        for e in 0..k {
            faces.push([c0, v(0, e + 1), v(0, e)]);
        }
        for e in 0..k {
            faces.push([c1, v(last, e), v(last, e + 1)]);
        }
    }
    faces
}

fn check_config(cfg: &PrismConfig) -> Result<(), StrandMeshError> {
    if cfg.sides < 2 {
        return Err(StrandMeshError::TooFewSides(cfg.sides));
    }
    check_vector(cfg.center, "prism centre", false)
}

/// Prismatizes every strand of a uniform strand set (all strands with the same P ≥ 2
/// points; resample first otherwise). Checks that every coordinate is finite.
pub fn prismatize(strands: &StrandSet, radius: Radius, cfg: &PrismConfig) -> Result<StrandMesh, StrandMeshError> {
    if strands.is_empty() {
        return Ok(StrandMesh::new());
    }
    let p = strands.strand_len(0);
    strands.require_uniform(p)?;
    strands.check_finite()?;
    let mut mesh = StrandMesh::new();
    prismatize_into(strands.points(), p, radius, cfg, &mut mesh)?;
    Ok(mesh)
}

/// Prismatizes `points` (strand after strand, `points_per_strand` each) into `out`, reusing
/// its buffers. The topology (faces, strand ids, point indices) is rebuilt only when the
/// layout changed since the last call, so in an optimisation loop each call writes just
/// positions and normals. Coordinates are not checked for finiteness (NaN in, NaN out).
pub fn prismatize_into(
    points: &[Vec3],
    points_per_strand: usize,
    radius: Radius,
    cfg: &PrismConfig,
    out: &mut StrandMesh,
) -> Result<(), StrandMeshError> {
    check_config(cfg)?;
    let strands = check_points(points, points_per_strand)?;
    radius.check(strands)?;
    let (p, k) = (points_per_strand, cfg.sides);
    let vps = vertices_per_strand(p, k);
    check_index_range(strands, vps)?;
    let local_faces = strand_faces(p, k);
    let point_of = move |v: usize| {
        if v < p * k {
            (v / k) as u32
        } else if v == p * k {
            0
        } else {
            (p - 1) as u32
        }
    };
    out.ensure_topology(StrandMeshKind::Prism { sides: k }, strands, p, vps, &local_faces, point_of);
    let kern = Kernel::new(p, k, V3::new(cfg.center.x, cfg.center.y, cfg.center.z));
    let pts = as_v3(points);
    let (pos, nrm) = (as_v3_mut(&mut out.positions), as_v3_mut(&mut out.normals));
    let block = STRANDS_PER_TASK;
    pos.par_chunks_mut(vps * block).zip(nrm.par_chunks_mut(vps * block)).enumerate().for_each(|(b, (pos, nrm))| {
        let first = b * block;
        let n = pos.len() / vps;
        forward_block_f32(&kern, radius, first, &pts[first * p..(first + n) * p], pos, Some(nrm));
    });
    Ok(())
}

/// Prism vertex positions only, in any float precision (the f64 form serves gradient
/// checks). `out` must hold `strands × vertices_per_strand(P, K)` vertices.
pub fn prism_vertices_generic<T: Real>(
    points: &[V3<T>],
    points_per_strand: usize,
    radius: RadiusOf<T>,
    sides: usize,
    center: V3<T>,
    out: &mut [V3<T>],
) -> Result<(), StrandMeshError> {
    if sides < 2 {
        return Err(StrandMeshError::TooFewSides(sides));
    }
    let strands = check_points(points, points_per_strand)?;
    radius.check(strands)?;
    let (p, vps) = (points_per_strand, vertices_per_strand(points_per_strand, sides));
    if out.len() != strands * vps {
        return Err(StrandMeshError::Length { what: "vertex buffer", expected: strands * vps, found: out.len() });
    }
    let kern = Kernel::new(p, sides, center);
    let block = STRANDS_PER_TASK;
    out.par_chunks_mut(vps * block).enumerate().for_each(|(b, out)| {
        let first = b * block;
        let n = out.len() / vps;
        forward_block(&kern, radius, first, &points[first * p..(first + n) * p], out, None);
    });
    Ok(())
}

/// Backward pass of [`prismatize`]: from dL/d(vertices) (layout of
/// [`StrandMesh::positions`]) to dL/d(points) and dL/d(radius) per strand.
pub fn prism_backward(
    points: &[Vec3],
    points_per_strand: usize,
    radius: Radius,
    cfg: &PrismConfig,
    grad_vertices: &[Vec3],
) -> Result<PrismGrad, StrandMeshError> {
    let strands = check_points(points, points_per_strand)?;
    let mut grad = PrismGrad { points: vec![Vec3::ZERO; points.len()], radius: vec![0.0; strands] };
    prism_backward_into(points, points_per_strand, radius, cfg, grad_vertices, &mut grad.points, &mut grad.radius)?;
    Ok(grad)
}

/// [`prism_backward`] into preallocated buffers (`grad_points`: one per point, overwritten;
/// `grad_radius`: one per strand, overwritten).
pub fn prism_backward_into(
    points: &[Vec3],
    points_per_strand: usize,
    radius: Radius,
    cfg: &PrismConfig,
    grad_vertices: &[Vec3],
    grad_points: &mut [Vec3],
    grad_radius: &mut [f32],
) -> Result<(), StrandMeshError> {
    check_config(cfg)?;
    let c = V3::new(cfg.center.x, cfg.center.y, cfg.center.z);
    backward_impl(
        as_v3(points),
        points_per_strand,
        radius,
        cfg.sides,
        c,
        as_v3(grad_vertices),
        as_v3_mut(grad_points),
        grad_radius,
        backward_block_f32,
    )
}

/// The backward pass in any float precision; see [`prism_backward_into`].
#[allow(clippy::too_many_arguments)]
pub fn prism_backward_generic<T: Real>(
    points: &[V3<T>],
    points_per_strand: usize,
    radius: RadiusOf<T>,
    sides: usize,
    center: V3<T>,
    grad_vertices: &[V3<T>],
    grad_points: &mut [V3<T>],
    grad_radius: &mut [T],
) -> Result<(), StrandMeshError> {
    backward_impl(
        points,
        points_per_strand,
        radius,
        sides,
        center,
        grad_vertices,
        grad_points,
        grad_radius,
        backward_block::<T>,
    )
}

type BackwardBlock<T> = fn(&Kernel<T>, RadiusOf<T>, usize, &[V3<T>], &[V3<T>], &mut [V3<T>], &mut [T]);

#[allow(clippy::too_many_arguments)]
fn backward_impl<T: Real>(
    points: &[V3<T>],
    points_per_strand: usize,
    radius: RadiusOf<T>,
    sides: usize,
    center: V3<T>,
    grad_vertices: &[V3<T>],
    grad_points: &mut [V3<T>],
    grad_radius: &mut [T],
    block_fn: BackwardBlock<T>,
) -> Result<(), StrandMeshError> {
    if sides < 2 {
        return Err(StrandMeshError::TooFewSides(sides));
    }
    let strands = check_points(points, points_per_strand)?;
    radius.check(strands)?;
    let (p, vps) = (points_per_strand, vertices_per_strand(points_per_strand, sides));
    let lengths = [
        ("vertex gradient", strands * vps, grad_vertices.len()),
        ("point gradient", points.len(), grad_points.len()),
        ("radius gradient", strands, grad_radius.len()),
    ];
    for (what, expected, found) in lengths {
        if expected != found {
            return Err(StrandMeshError::Length { what, expected, found });
        }
    }
    let kern = Kernel::new(p, sides, center);
    let block = STRANDS_PER_TASK;
    grad_points.par_chunks_mut(p * block).zip(grad_radius.par_chunks_mut(block)).enumerate().for_each(
        |(b, (gp, gw))| {
            let first = b * block;
            let n = gw.len();
            let pts = &points[first * p..(first + n) * p];
            block_fn(&kern, radius, first, pts, &grad_vertices[first * vps..(first + n) * vps], gp, gw);
        },
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_match_design() {
        assert_eq!(vertices_per_strand(100, 4), 402);
        assert_eq!(faces_per_strand(100, 4), 800);
        assert_eq!(strand_faces(100, 4).len(), 800);
        assert_eq!(strand_faces(5, 2).len(), 8);
        assert_eq!(vertices_per_strand(5, 2), 10);
    }

    #[test]
    fn bad_input_is_an_error() {
        let pts = vec![Vec3::ZERO, Vec3::Y, Vec3::X];
        let cfg = PrismConfig { sides: 4, center: Vec3::ZERO };
        let mut m = StrandMesh::new();
        assert_eq!(
            prismatize_into(&pts, 2, Radius::Uniform(0.1), &cfg, &mut m).unwrap_err().to_string(),
            "point buffer (not a whole number of strands) has length 3, expected 4"
        );
        assert!(matches!(
            prismatize_into(&pts, 1, Radius::Uniform(0.1), &cfg, &mut m),
            Err(StrandMeshError::TooFewPoints(1))
        ));
        assert!(matches!(
            prismatize_into(&pts, 3, Radius::Uniform(-1.0), &cfg, &mut m),
            Err(StrandMeshError::BadRadius { .. })
        ));
        assert!(matches!(
            prismatize_into(&pts, 3, Radius::PerStrand(&[0.1, 0.2]), &cfg, &mut m),
            Err(StrandMeshError::Length { .. })
        ));
        let one_side = PrismConfig { sides: 1, ..cfg };
        assert!(matches!(
            prismatize_into(&pts, 3, Radius::Uniform(0.1), &one_side, &mut m),
            Err(StrandMeshError::TooFewSides(1))
        ));
        let nan_c = PrismConfig { center: Vec3::NAN, ..cfg };
        assert!(matches!(
            prismatize_into(&pts, 3, Radius::Uniform(0.1), &nan_c, &mut m),
            Err(StrandMeshError::BadVector { .. })
        ));
        assert!(prism_backward(&pts, 3, Radius::Uniform(0.1), &cfg, &[Vec3::ZERO; 3]).is_err());
        let mut ragged = StrandSet::new();
        ragged.push_strand(&pts);
        ragged.push_strand(&pts[..2]);
        assert!(matches!(prismatize(&ragged, Radius::Uniform(0.1), &cfg), Err(StrandMeshError::NotUniform(_))));
    }
}
