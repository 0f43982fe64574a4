//! NeuralHaircut's camera-facing quad strip, the baseline the paper compares
//! prismatization with: every strand becomes a ribbon of half-width `w` lying in the image
//! plane of a given view direction, with a hand-written backward pass.
//!
//! For strand points `p_j`, unit segment directions `u_j` (as in [`crate::prism`]: `d_j =
//! p_{j+1} − p_j`, the last point copying the previous) and the camera's viewing direction
//! `view` (from the camera into the scene):
//! - `b_j = normalize(u_j × view)`, perpendicular to the strand and to the view ray;
//! - vertices `v[j,0] = p_j + w b_j`, `v[j,1] = p_j − w b_j` (`2P` per strand, point-major);
//! - faces `(v[j,0], v[j,1], v[j+1,0])`, `(v[j,1], v[j+1,1], v[j+1,0])` (`2(P−1)` per
//!   strand), whose normals point back towards the camera (against `view`).
//!
//! Where a strand points along the view ray (`u ∥ view`) the ribbon has no defined width
//! direction; the frame then continues the previous point's `b` (or uses the axis least
//! aligned with `u`), held constant in the backward pass. Zero-length segments borrow
//! their neighbour's direction. Elsewhere the kernel is smooth.
//!
//! ```
//! use glam::Vec3;
//! use strandhead_geom::{quad_strip, prism::Radius};
//! let pts = [Vec3::new(0.0, 1.7, 0.1), Vec3::new(0.0, 1.6, 0.12), Vec3::new(0.0, 1.5, 0.13)];
//! let mesh = quad_strip::quad_strip(&pts, 3, Radius::Uniform(0.001), Vec3::NEG_Z).unwrap();
//! assert_eq!((mesh.positions().len(), mesh.faces().len()), (6, 4));
//! // Seen from +z looking down −z, the faces point towards +z.
//! assert!(mesh.normals()[0].z > 0.9);
//! ```

use crate::prism_math::{as_v3, as_v3_mut, frame_backward, segment_index, Frames, Real, Reference, V3};
use crate::prism_mesh::{check_index_range, check_points, check_vector, strand_normals};
use crate::prism_mesh::{Radius, RadiusOf, StrandMesh, StrandMeshError, StrandMeshKind};
use glam::Vec3;
use rayon::prelude::*;

const STRANDS_PER_TASK: usize = 64;

/// One strand's faces in local vertex indices.
pub fn strand_faces(points: usize) -> Vec<[u32; 3]> {
    let mut faces = Vec::with_capacity(2 * points.saturating_sub(1));
    for j in 0..points.saturating_sub(1) as u32 {
        let (a0, a1, b0, b1) = (2 * j, 2 * j + 1, 2 * j + 2, 2 * j + 3);
        faces.push([a0, a1, b0]);
        faces.push([a1, b1, b0]);
    }
    faces
}

/// Camera-facing quad strips for `points` (strand after strand, `points_per_strand` ≥ 2
/// each) seen along `view_dir`.
pub fn quad_strip(
    points: &[Vec3],
    points_per_strand: usize,
    radius: Radius,
    view_dir: Vec3,
) -> Result<StrandMesh, StrandMeshError> {
    let mut mesh = StrandMesh::new();
    quad_strip_into(points, points_per_strand, radius, view_dir, &mut mesh)?;
    Ok(mesh)
}

/// [`quad_strip`] into a reused mesh; topology is rebuilt only when the layout changed.
pub fn quad_strip_into(
    points: &[Vec3],
    points_per_strand: usize,
    radius: Radius,
    view_dir: Vec3,
    out: &mut StrandMesh,
) -> Result<(), StrandMeshError> {
    check_vector(view_dir, "view direction", true)?;
    let strands = check_points(points, points_per_strand)?;
    radius.check(strands)?;
    let p = points_per_strand;
    check_index_range(strands, 2 * p)?;
    let local_faces = strand_faces(p);
    out.ensure_topology(StrandMeshKind::QuadStrip, strands, p, 2 * p, &local_faces, |v| (v / 2) as u32);
    let view = V3::new(view_dir.x, view_dir.y, view_dir.z);
    let pts = as_v3(points);
    let (pos, nrm) = (as_v3_mut(&mut out.positions), as_v3_mut(&mut out.normals));
    let vps = 2 * p;
    pos.par_chunks_mut(vps).zip(nrm.par_chunks_mut(vps)).enumerate().with_min_len(STRANDS_PER_TASK).for_each_init(
        || Frames::new(p),
        |frames, (s, (v, n))| {
            strand_vertices(&pts[s * p..(s + 1) * p], view, radius.of(s), frames, v);
            strand_normals(v, &local_faces, n);
        },
    );
    Ok(())
}

/// Quad-strip vertex positions only, in any float precision.
pub fn quad_strip_vertices_generic<T: Real>(
    points: &[V3<T>],
    points_per_strand: usize,
    radius: RadiusOf<T>,
    view_dir: V3<T>,
    out: &mut [V3<T>],
) -> Result<(), StrandMeshError> {
    let strands = check_points(points, points_per_strand)?;
    radius.check(strands)?;
    let p = points_per_strand;
    if out.len() != strands * 2 * p {
        return Err(StrandMeshError::Length { what: "vertex buffer", expected: strands * 2 * p, found: out.len() });
    }
    out.par_chunks_mut(2 * p).enumerate().with_min_len(STRANDS_PER_TASK).for_each_init(
        || Frames::new(p),
        |frames, (s, v)| strand_vertices(&points[s * p..(s + 1) * p], view_dir, radius.of(s), frames, v),
    );
    Ok(())
}

/// Gradients of [`quad_strip`]: dL/d(points) (one per point) and dL/d(radius) per strand.
pub fn quad_strip_backward(
    points: &[Vec3],
    points_per_strand: usize,
    radius: Radius,
    view_dir: Vec3,
    grad_vertices: &[Vec3],
) -> Result<crate::prism::PrismGrad, StrandMeshError> {
    check_vector(view_dir, "view direction", true)?;
    let strands = check_points(points, points_per_strand)?;
    let mut gp = vec![Vec3::ZERO; points.len()];
    let mut gw = vec![0.0; strands];
    quad_strip_backward_generic(
        as_v3(points),
        points_per_strand,
        radius,
        V3::new(view_dir.x, view_dir.y, view_dir.z),
        as_v3(grad_vertices),
        as_v3_mut(&mut gp),
        &mut gw,
    )?;
    Ok(crate::prism::PrismGrad { points: gp, radius: gw })
}

/// The backward pass in any float precision (outputs overwritten).
pub fn quad_strip_backward_generic<T: Real>(
    points: &[V3<T>],
    points_per_strand: usize,
    radius: RadiusOf<T>,
    view_dir: V3<T>,
    grad_vertices: &[V3<T>],
    grad_points: &mut [V3<T>],
    grad_radius: &mut [T],
) -> Result<(), StrandMeshError> {
    let strands = check_points(points, points_per_strand)?;
    radius.check(strands)?;
    let p = points_per_strand;
    let lengths = [
        ("vertex gradient", strands * 2 * p, grad_vertices.len()),
        ("point gradient", points.len(), grad_points.len()),
        ("radius gradient", strands, grad_radius.len()),
    ];
    for (what, expected, found) in lengths {
        if expected != found {
            return Err(StrandMeshError::Length { what, expected, found });
        }
    }
    grad_points
        .par_chunks_mut(p)
        .zip(grad_radius.par_iter_mut())
        .enumerate()
        .with_min_len(STRANDS_PER_TASK)
        .for_each_init(
            || Frames::new(p),
            |frames, (s, (gp, gw))| {
                let (pts, g) = (&points[s * p..(s + 1) * p], &grad_vertices[s * 2 * p..(s + 1) * 2 * p]);
                *gw = strand_backward(pts, view_dir, radius.of(s), g, frames, gp);
            },
        );
    Ok(())
}

#[inline(always)]
fn strand_vertices<T: Real>(pts: &[V3<T>], view: V3<T>, w: T, frames: &mut Frames<T>, out: &mut [V3<T>]) {
    // b = normalize(u × view) = normalize(r × u) with r = −view.
    frames.compute(pts, Reference::Fixed(-view));
    for (j, pair) in out.chunks_exact_mut(2).enumerate() {
        let n = frames.get(j).n;
        pair[0] = pts[j] + n * w;
        pair[1] = pts[j] - n * w;
    }
}

#[inline(always)]
fn strand_backward<T: Real>(
    pts: &[V3<T>],
    view: V3<T>,
    w: T,
    g: &[V3<T>],
    frames: &mut Frames<T>,
    gp: &mut [V3<T>],
) -> T {
    let p = pts.len();
    gp.fill(V3::zero());
    frames.compute(pts, Reference::Fixed(-view));
    let mut gw = T::ZERO;
    for j in 0..p {
        let f = frames.get(j);
        let (g0, g1) = (g[2 * j], g[2 * j + 1]);
        let diff = g0 - g1;
        gw += f.n.dot(diff);
        // The reference (the view direction) is a constant: its gradient is dropped.
        let (g_d, _) = frame_backward(&f, diff * w, V3::zero());
        gp[j] += g0 + g1;
        let s = segment_index(j, p);
        gp[s + 1] += g_d;
        gp[s] -= g_d;
    }
    gw
}
