//! [`StrandMesh`]: the triangle mesh that the strand-mesh kernels ([`crate::prism`],
//! [`crate::quad_strip`]) write into, with its per-vertex strand id and point index, and
//! the validation and error type those kernels share.
//!
//! Every strand contributes the same number of vertices and faces, so the mesh is one set
//! of flat buffers and strand `s` owns a fixed block of each. The topology (faces, strand
//! ids, point indices) depends only on the strand count, point count and kind, so
//! `*_into` calls build it once and later calls only rewrite positions and normals.

use crate::prism_math::{Real, V3};
use crate::{StrandError, TriMesh};
use glam::Vec3;
use rayon::prelude::*;

/// Errors from the strand-mesh kernels.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum StrandMeshError {
    /// Prisms need at least two sides (2 is a flat ribbon, ≥ 3 a closed prism).
    #[error("prism sides must be at least 2 (got {0})")]
    TooFewSides(usize),
    /// Every strand needs at least two points to have a direction.
    #[error("strands must have at least 2 points each (got {0})")]
    TooFewPoints(usize),
    /// The kernels need the same number of points in every strand.
    #[error("kernel needs uniform strands: {0} (resample with StrandSet::resample first)")]
    NotUniform(#[from] StrandError),
    /// A flat buffer's length does not fit the layout.
    #[error("{what} has length {found}, expected {expected}")]
    Length { what: &'static str, expected: usize, found: usize },
    /// A radius is negative, NaN or infinite.
    #[error("radius of strand {strand} is {value} (must be finite and ≥ 0)")]
    BadRadius { strand: usize, value: f64 },
    /// A reference point or direction is NaN, infinite or (for directions) zero.
    #[error("{what} must be finite{}", if *.nonzero { " and non-zero" } else { "" })]
    BadVector { what: &'static str, nonzero: bool },
    /// The mesh would need more than `u32::MAX` vertices.
    #[error("{strands} strands × {per_strand} vertices exceeds the u32 index range")]
    TooLarge { strands: usize, per_strand: usize },
}

/// Strand radius: one value for all strands, or one per strand.
#[derive(Clone, Copy, Debug)]
pub enum RadiusOf<'a, T> {
    Uniform(T),
    PerStrand(&'a [T]),
}

/// [`RadiusOf`] in `f32`, as the public kernels take it.
pub type Radius<'a> = RadiusOf<'a, f32>;

impl<T: Real> RadiusOf<'_, T> {
    #[inline(always)]
    pub(crate) fn of(&self, strand: usize) -> T {
        match self {
            RadiusOf::Uniform(w) => *w,
            RadiusOf::PerStrand(w) => w[strand],
        }
    }

    pub(crate) fn check(&self, strands: usize) -> Result<(), StrandMeshError> {
        let bad = |strand: usize, w: T| {
            let v = w.to_f64();
            (!(v.is_finite() && v >= 0.0)).then_some(StrandMeshError::BadRadius { strand, value: v })
        };
        match self {
            RadiusOf::Uniform(w) => bad(0, *w).map_or(Ok(()), Err),
            RadiusOf::PerStrand(w) => {
                if w.len() != strands {
                    return Err(StrandMeshError::Length {
                        what: "per-strand radius",
                        expected: strands,
                        found: w.len(),
                    });
                }
                w.iter().enumerate().find_map(|(i, &x)| bad(i, x)).map_or(Ok(()), Err)
            }
        }
    }
}

/// Checks a uniform flat point buffer and returns the number of strands.
pub(crate) fn check_points<P>(points: &[P], points_per_strand: usize) -> Result<usize, StrandMeshError> {
    if points_per_strand < 2 {
        return Err(StrandMeshError::TooFewPoints(points_per_strand));
    }
    if !points.len().is_multiple_of(points_per_strand) {
        return Err(StrandMeshError::Length {
            what: "point buffer (not a whole number of strands)",
            expected: points.len().div_ceil(points_per_strand) * points_per_strand,
            found: points.len(),
        });
    }
    Ok(points.len() / points_per_strand)
}

pub(crate) fn check_vector(v: Vec3, what: &'static str, nonzero: bool) -> Result<(), StrandMeshError> {
    if !v.is_finite() || (nonzero && v.length_squared() == 0.0) {
        return Err(StrandMeshError::BadVector { what, nonzero });
    }
    Ok(())
}

pub(crate) fn check_index_range(strands: usize, per_strand: usize) -> Result<(), StrandMeshError> {
    let fits = matches!(strands.checked_mul(per_strand), Some(n) if n <= u32::MAX as usize);
    if !fits {
        return Err(StrandMeshError::TooLarge { strands, per_strand });
    }
    Ok(())
}

/// Which construction produced a [`StrandMesh`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StrandMeshKind {
    /// Differentiable prismatization with this many sides (2 = flat ribbon).
    Prism { sides: usize },
    /// NeuralHaircut's camera-facing quad strip.
    QuadStrip,
}

/// A triangle mesh built from uniform strands, strand-major: strand `s` owns vertices
/// `s·V .. (s+1)·V` and faces `s·F .. (s+1)·F` (`V`, `F` from
/// [`vertices_per_strand`](Self::vertices_per_strand), [`faces_per_strand`](Self::faces_per_strand)).
///
/// Faces are counter-clockwise seen from outside (outward normals). Normals are
/// area-weighted vertex normals, unit length (zero where a vertex has no area around it).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StrandMesh {
    pub(crate) layout: Option<(StrandMeshKind, usize, usize)>,
    pub(crate) vertices_per_strand: usize,
    pub(crate) faces_per_strand: usize,
    pub(crate) positions: Vec<Vec3>,
    pub(crate) normals: Vec<Vec3>,
    pub(crate) faces: Vec<[u32; 3]>,
    pub(crate) strand_ids: Vec<u32>,
    pub(crate) point_indices: Vec<u32>,
}

impl StrandMesh {
    /// An empty mesh to pass to a kernel's `*_into` function.
    pub fn new() -> Self {
        Self::default()
    }
    /// The construction, `None` before the first kernel call.
    pub fn kind(&self) -> Option<StrandMeshKind> {
        self.layout.map(|l| l.0)
    }
    /// Number of strands.
    pub fn num_strands(&self) -> usize {
        self.layout.map_or(0, |l| l.1)
    }
    /// Points per input strand.
    pub fn points_per_strand(&self) -> usize {
        self.layout.map_or(0, |l| l.2)
    }
    /// Vertices each strand contributes.
    pub fn vertices_per_strand(&self) -> usize {
        self.vertices_per_strand
    }
    /// Faces each strand contributes.
    pub fn faces_per_strand(&self) -> usize {
        self.faces_per_strand
    }
    /// Vertex positions.
    pub fn positions(&self) -> &[Vec3] {
        &self.positions
    }
    /// Area-weighted unit vertex normals.
    pub fn normals(&self) -> &[Vec3] {
        &self.normals
    }
    /// Triangles (vertex indices, counter-clockwise from outside).
    pub fn faces(&self) -> &[[u32; 3]] {
        &self.faces
    }
    /// Strand index of every vertex.
    pub fn strand_ids(&self) -> &[u32] {
        &self.strand_ids
    }
    /// Index of the strand point every vertex was built from (cap vertices: the root, 0, and
    /// the tip, P − 1).
    pub fn point_indices(&self) -> &[u32] {
        &self.point_indices
    }
    /// Vertices of strand `s`.
    pub fn strand_positions(&self, s: usize) -> &[Vec3] {
        &self.positions[s * self.vertices_per_strand..(s + 1) * self.vertices_per_strand]
    }
    /// Faces of strand `s` (global vertex indices).
    pub fn strand_faces(&self, s: usize) -> &[[u32; 3]] {
        &self.faces[s * self.faces_per_strand..(s + 1) * self.faces_per_strand]
    }
    /// A copy as a plain [`TriMesh`] (positions and faces).
    pub fn to_trimesh(&self) -> TriMesh {
        TriMesh::new(self.positions.clone(), self.faces.clone())
    }
    /// Converts into a plain [`TriMesh`] without copying positions or faces.
    pub fn into_trimesh(self) -> TriMesh {
        TriMesh::new(self.positions, self.faces)
    }

    /// Resizes the buffers for a layout and (re)builds the topology when the layout changed.
    /// `local_faces` are one strand's faces in local indices; `point_of(v)` is the point
    /// index of local vertex `v`.
    pub(crate) fn ensure_topology(
        &mut self,
        kind: StrandMeshKind,
        strands: usize,
        points: usize,
        vertices_per_strand: usize,
        local_faces: &[[u32; 3]],
        point_of: impl Fn(usize) -> u32 + Sync,
    ) {
        let key = (kind, strands, points);
        let nv = strands * vertices_per_strand;
        self.positions.resize(nv, Vec3::ZERO);
        self.normals.resize(nv, Vec3::ZERO);
        if self.layout == Some(key) {
            return;
        }
        self.layout = Some(key);
        self.vertices_per_strand = vertices_per_strand;
        self.faces_per_strand = local_faces.len();
        self.faces.resize(strands * local_faces.len(), [0; 3]);
        self.strand_ids.resize(nv, 0);
        self.point_indices.resize(nv, 0);
        if strands == 0 {
            return;
        }
        self.faces.par_chunks_mut(local_faces.len()).enumerate().for_each(|(s, out)| {
            let base = (s * vertices_per_strand) as u32;
            for (o, f) in out.iter_mut().zip(local_faces) {
                *o = f.map(|i| i + base);
            }
        });
        self.strand_ids
            .par_chunks_mut(vertices_per_strand)
            .zip(self.point_indices.par_chunks_mut(vertices_per_strand))
            .enumerate()
            .for_each(|(s, (ids, pts))| {
                ids.fill(s as u32);
                pts.iter_mut().enumerate().for_each(|(v, p)| *p = point_of(v));
            });
    }
}

/// Area-weighted unit normals of one strand's vertices from its local faces.
#[inline]
pub(crate) fn strand_normals<T: Real>(verts: &[V3<T>], local_faces: &[[u32; 3]], out: &mut [V3<T>]) {
    out.fill(V3::zero());
    for f in local_faces {
        let (a, b, c) = (f[0] as usize, f[1] as usize, f[2] as usize);
        let (pa, pb, pc) = (verts[a], verts[b], verts[c]);
        // The cross product's length is twice the triangle area: that is the weighting.
        let n = (pb - pa).cross(pc - pa);
        out[a] += n;
        out[b] += n;
        out[c] += n;
    }
    for n in out {
        *n = n.normalize_or_zero();
    }
}
