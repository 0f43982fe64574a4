//! Per-root frames and the conversion between world strands and root-local displacements.
//!
//! A strand of [`POINTS`] points is stored as its root plus [`SEGMENTS`] displacements
//! `d_j = p_{j+1} − p_j` expressed in the root's frame `[T B N]` (DESIGN.md: N = scalp
//! normal, T = direction of +u on the scalp UV, B = N × T). Local coordinates are
//! `(x, y, z)` along `(T, B, N)`, so `p = root + x·T + y·B + z·N`.

use crate::CodecError;
use glam::Vec3;
use strandhead_geom::StrandSet;

/// Points per strand the codec works with (root included).
pub const POINTS: usize = 100;
/// Displacements per strand (`POINTS − 1`).
pub const SEGMENTS: usize = POINTS - 1;
/// Floats per strand in the local displacement layout (`SEGMENTS × 3`).
pub const STRAND_DIM: usize = SEGMENTS * 3;

/// An orthonormal frame at a strand root: tangent T, bitangent B, normal N.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RootFrame {
    /// T: direction of +u on the scalp.
    pub t: Vec3,
    /// B = N × T.
    pub b: Vec3,
    /// N: outward scalp normal.
    pub n: Vec3,
}

impl RootFrame {
    /// The identity frame (T = x, B = y, N = z).
    pub const IDENTITY: RootFrame = RootFrame { t: Vec3::X, b: Vec3::Y, n: Vec3::Z };

    /// A frame from a normal and an approximate tangent: N is normalised, T is made
    /// orthogonal to N (Gram–Schmidt), B = N × T. Falls back to any tangent when the
    /// given one is parallel to N. Errors when `normal` is zero or not finite.
    pub fn from_normal_tangent(normal: Vec3, tangent: Vec3) -> Result<RootFrame, CodecError> {
        let n =
            normal.try_normalize().ok_or(CodecError::BadFrame { index: 0, what: "normal is zero or not finite" })?;
        let t0 = tangent - n * n.dot(tangent);
        let t = t0.try_normalize().unwrap_or_else(|| n.any_orthonormal_vector());
        Ok(RootFrame { t, b: n.cross(t), n })
    }

    /// Local coordinates of a world vector.
    #[inline]
    pub fn to_local(&self, v: Vec3) -> Vec3 {
        Vec3::new(v.dot(self.t), v.dot(self.b), v.dot(self.n))
    }

    /// World vector of local coordinates.
    #[inline]
    pub fn to_world(&self, l: Vec3) -> Vec3 {
        self.t * l.x + self.b * l.y + self.n * l.z
    }

    /// True when the frame is orthonormal and right-handed within `tol`.
    pub fn is_orthonormal(&self, tol: f32) -> bool {
        let ok_len = |v: Vec3| (v.length() - 1.0).abs() < tol;
        ok_len(self.t)
            && ok_len(self.b)
            && ok_len(self.n)
            && self.t.dot(self.b).abs() < tol
            && self.t.dot(self.n).abs() < tol
            && self.b.dot(self.n).abs() < tol
            && (self.n.cross(self.t) - self.b).length() < tol
    }
}

/// Checks a frame list against a strand count; every frame must be orthonormal.
pub fn check_frames(frames: &[RootFrame], strands: usize) -> Result<(), CodecError> {
    if frames.len() != strands {
        return Err(CodecError::Mismatch { what: "frames", expected: strands, got: frames.len() });
    }
    for (i, f) in frames.iter().enumerate() {
        if !f.is_orthonormal(1e-3) {
            return Err(CodecError::BadFrame { index: i, what: "frame is not orthonormal and right-handed" });
        }
    }
    Ok(())
}

/// Roots and root-local displacements of a strand set whose strands all have [`POINTS`]
/// points: `disp[i * STRAND_DIM + 3 * j + k]` is component k of segment j of strand i.
pub fn to_local(strands: &StrandSet, frames: &[RootFrame]) -> Result<(Vec<Vec3>, Vec<f32>), CodecError> {
    strands.require_uniform(POINTS).map_err(|e| CodecError::Strands(e.to_string()))?;
    strands.check_finite().map_err(|e| CodecError::Strands(e.to_string()))?;
    check_frames(frames, strands.num_strands())?;
    let mut roots = Vec::with_capacity(strands.num_strands());
    let mut disp = Vec::with_capacity(strands.num_strands() * STRAND_DIM);
    for (s, f) in strands.iter().zip(frames) {
        roots.push(s[0]);
        for w in s.windows(2) {
            let l = f.to_local(w[1] - w[0]);
            disp.extend_from_slice(&[l.x, l.y, l.z]);
        }
    }
    Ok((roots, disp))
}

/// World strands from roots, frames and root-local displacements (inverse of [`to_local`]).
pub fn from_local(roots: &[Vec3], frames: &[RootFrame], disp: &[f32]) -> Result<StrandSet, CodecError> {
    check_frames(frames, roots.len())?;
    if disp.len() != roots.len() * STRAND_DIM {
        return Err(CodecError::Mismatch {
            what: "displacement floats",
            expected: roots.len() * STRAND_DIM,
            got: disp.len(),
        });
    }
    let mut out = StrandSet::with_capacity(roots.len(), roots.len() * POINTS);
    for (i, (&r, f)) in roots.iter().zip(frames).enumerate() {
        let d = &disp[i * STRAND_DIM..(i + 1) * STRAND_DIM];
        let mut p = r;
        out.push_strand_iter(std::iter::once(r).chain(d.chunks_exact(3).map(|c| {
            p += f.to_world(Vec3::new(c[0], c[1], c[2]));
            p
        })));
    }
    Ok(out)
}

/// Root-local point positions (cumulative sums of displacements, root excluded) of
/// strand `i` of a displacement buffer.
pub fn local_points(disp: &[f32], i: usize) -> Vec<Vec3> {
    let d = &disp[i * STRAND_DIM..(i + 1) * STRAND_DIM];
    let mut p = Vec3::ZERO;
    std::iter::once(Vec3::ZERO)
        .chain(d.chunks_exact(3).map(|c| {
            p += Vec3::new(c[0], c[1], c[2]);
            p
        }))
        .collect()
}

/// Root frames for strands without a scalp (e.g. a USC-HairSalon file read on its own):
/// a least-squares sphere is fitted to the roots and N is the outward radial direction,
/// T is +x (the avatar's right-to-left, the scalp chart's +u) made orthogonal to N. Falls
/// back to N = +y about the roots' centroid when the sphere fit is degenerate (fewer than 4
/// roots or coplanar ones).
pub fn frames_from_root_sphere(roots: &[Vec3]) -> Vec<RootFrame> {
    let centre = fit_sphere(roots);
    roots
        .iter()
        .map(|&r| {
            let n = centre.and_then(|c| (r - c).try_normalize()).unwrap_or(Vec3::Y);
            RootFrame::from_normal_tangent(n, Vec3::X).unwrap_or(RootFrame { t: Vec3::X, b: -Vec3::Z, n: Vec3::Y })
        })
        .collect()
}

/// Least-squares sphere centre through points: solves |p|² = 2 c·p + k (4×4 normal
/// equations, f64). `None` when degenerate.
#[allow(clippy::needless_range_loop)] // index form mirrors the elimination formulas
fn fit_sphere(p: &[Vec3]) -> Option<Vec3> {
    if p.len() < 4 {
        return None;
    }
    let mut a = [[0f64; 4]; 4];
    let mut rhs = [0f64; 4];
    for q in p {
        let row = [2.0 * q.x as f64, 2.0 * q.y as f64, 2.0 * q.z as f64, 1.0];
        let y = q.length_squared() as f64;
        for i in 0..4 {
            for j in 0..4 {
                a[i][j] += row[i] * row[j];
            }
            rhs[i] += row[i] * y;
        }
    }
    // Gaussian elimination with partial pivoting.
    for col in 0..4 {
        let piv = (col..4).max_by(|&x, &y| a[x][col].abs().total_cmp(&a[y][col].abs()))?;
        if a[piv][col].abs() < 1e-12 * (1.0 + a[0][0].abs()) {
            return None;
        }
        a.swap(col, piv);
        rhs.swap(col, piv);
        for row in col + 1..4 {
            let f = a[row][col] / a[col][col];
            for k in col..4 {
                a[row][k] -= f * a[col][k];
            }
            rhs[row] -= f * rhs[col];
        }
    }
    let mut x = [0f64; 4];
    for i in (0..4).rev() {
        let s: f64 = (i + 1..4).map(|k| a[i][k] * x[k]).sum();
        x[i] = (rhs[i] - s) / a[i][i];
    }
    let c = Vec3::new(x[0] as f32, x[1] as f32, x[2] as f32);
    c.is_finite().then_some(c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn local_round_trip_is_exact_up_to_rounding() {
        let f = RootFrame::from_normal_tangent(Vec3::new(0.3, 0.9, 0.1), Vec3::new(1.0, 0.0, 0.2)).unwrap();
        assert!(f.is_orthonormal(1e-5));
        let mut s = StrandSet::new();
        s.push_strand_iter(
            (0..POINTS).map(|j| Vec3::new(0.1 + 0.001 * j as f32, 1.6 - 0.003 * j as f32, (j as f32).sin() * 0.01)),
        );
        let (roots, disp) = to_local(&s, &[f]).unwrap();
        let back = from_local(&roots, &[f], &disp).unwrap();
        for (a, b) in s.points().iter().zip(back.points()) {
            assert!((*a - *b).length() < 1e-5);
        }
    }

    #[test]
    fn wrong_counts_and_bad_frames_are_errors() {
        let mut s = StrandSet::new();
        s.push_strand(&[Vec3::ZERO, Vec3::X]);
        assert!(to_local(&s, &[RootFrame::IDENTITY]).is_err());
        let bad = RootFrame { t: Vec3::X, b: Vec3::X, n: Vec3::Z };
        assert!(check_frames(&[bad], 1).is_err());
        assert!(check_frames(&[RootFrame::IDENTITY], 2).is_err());
        assert!(RootFrame::from_normal_tangent(Vec3::ZERO, Vec3::X).is_err());
    }

    #[test]
    fn sphere_frames_point_outward() {
        let c = Vec3::new(0.0, 1.6, 0.0);
        let roots: Vec<Vec3> = (0..50)
            .map(|i| {
                let (a, b) = (i as f32 * 0.37, 0.2 + (i % 7) as f32 * 0.15);
                c + 0.1 * Vec3::new(b.sin() * a.cos(), b.cos(), b.sin() * a.sin())
            })
            .collect();
        let f = frames_from_root_sphere(&roots);
        for (r, f) in roots.iter().zip(&f) {
            assert!(f.is_orthonormal(1e-4));
            assert!((*r - c).normalize().dot(f.n) > 0.999);
        }
    }
}
