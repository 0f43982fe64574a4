//! The scalp: the disc-shaped patch of the head where hair grows, its UV chart and the
//! per-root frame.
//!
//! **The chart.** The scalp is mapped to the disc of radius 0.5 centred at (0.5, 0.5),
//! inside [0, 1]², by a Tutte embedding with symmetrised mean-value weights (Floater):
//! the boundary (the hairline) is pinned to the circle, every interior vertex is a
//! positive-weight average of its neighbours, and the linear system is solved with
//! Jacobi-preconditioned conjugate gradients. Positive weights and a convex boundary make
//! the map bijective (Tutte/Floater), and mean-value weights keep angles close to the
//! surface's. Where the hairline point sits on the circle follows its direction from the
//! scalp's centre seen from above, so:
//! - **+u points from the avatar's right ear to its left ear** (u grows with x);
//! - **+v points from the nape to the forehead** (v grows with z); (0.5, 1) is the front
//!   hairline's middle, (0.5, 0) the nape's, u = 0 / u = 1 the hairline above the right /
//!   left ear.
//!
//! **The frame** at a point: N = interpolated outward vertex normal; T = the direction of
//! +u on the surface (the surface gradient of u, averaged to vertices, interpolated,
//! projected orthogonal to N); B = N × T, which points toward −v (the nape) on top of the
//! head.

use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};
use strandhead_geom::sdf::MeshSdf;
use strandhead_geom::TriMesh;

/// A point on the scalp with its chart coordinates and frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScalpPoint {
    pub position: Vec3,
    pub uv: Vec2,
    /// N, outward.
    pub normal: Vec3,
    /// T, direction of +u on the surface, orthogonal to N.
    pub tangent: Vec3,
    /// B = N × T.
    pub bitangent: Vec3,
}

/// The scalp surface with its chart.
#[derive(Clone)]
pub struct Scalp {
    /// The scalp surface (where hair grows), outward-facing.
    pub mesh: TriMesh,
    /// Per scalp-mesh vertex, inside [0,1]² (the disc of radius 0.5 about (0.5, 0.5)).
    pub uv: Vec<Vec2>,
    /// Surface area, m².
    pub area: f32,
    /// For each scalp vertex, its index in the head mesh.
    pub head_vertex: Vec<u32>,
    /// Unit outward normal per scalp vertex (from the whole head, so the hairline has no
    /// one-sided normals).
    pub normals: Vec<Vec3>,
    /// Unit direction of +u per scalp vertex, orthogonal to its normal.
    pub tangents: Vec<Vec3>,
    /// The hairline: scalp vertex indices in order around the boundary.
    pub boundary: Vec<u32>,
    bins: UvBins,
    closest: MeshSdf,
}

impl std::fmt::Debug for Scalp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Scalp")
            .field("vertices", &self.mesh.positions.len())
            .field("triangles", &self.mesh.faces.len())
            .field("area", &self.area)
            .finish()
    }
}

/// Why a scalp chart could not be made.
#[derive(Debug)]
pub struct ChartError(pub String);

impl Scalp {
    /// Builds the chart for a disc-shaped patch. `normals` are per patch vertex.
    pub fn new(mesh: TriMesh, head_vertex: Vec<u32>, normals: Vec<Vec3>) -> Result<Scalp, ChartError> {
        let loops = crate::topo::boundary_loops(&mesh.faces).ok_or_else(|| ChartError("pinched boundary".into()))?;
        if loops.len() != 1 {
            return Err(ChartError(format!("scalp has {} boundary loops, expected 1", loops.len())));
        }
        let mut boundary = loops.into_iter().next().unwrap_or_default();
        if boundary.len() < 3 {
            return Err(ChartError("scalp boundary has fewer than 3 vertices".into()));
        }
        let uv = tutte_chart(&mesh, &mut boundary)?;
        let tangents = vertex_tangents(&mesh, &uv, &normals);
        let area = mesh.area();
        let bins = UvBins::new(&mesh, &uv);
        let closest = MeshSdf::try_new(&mesh).map_err(|e| ChartError(e.to_string()))?;
        Ok(Scalp { mesh, uv, area, head_vertex, normals, tangents, boundary, bins, closest })
    }

    /// uv → point on the scalp; `None` when uv is outside the scalp's chart.
    pub fn locate(&self, uv: Vec2) -> Option<ScalpPoint> {
        let (t, b) = self.bins.find(&self.mesh, &self.uv, uv)?;
        Some(self.point_at(t, b))
    }

    /// Closest point on the scalp to `p` (with its uv and frame).
    pub fn project(&self, p: Vec3) -> ScalpPoint {
        let c = self.closest.closest(p);
        self.point_at(c.triangle as usize, c.barycentric)
    }

    /// The point with barycentric coordinates `b` in scalp triangle `t`.
    pub fn point_at(&self, t: usize, b: [f32; 3]) -> ScalpPoint {
        let f = self.mesh.faces[t].map(|i| i as usize);
        let position = f.iter().zip(b).map(|(&i, w)| self.mesh.positions[i] * w).sum::<Vec3>();
        let uv = f.iter().zip(b).map(|(&i, w)| self.uv[i] * w).sum::<Vec2>();
        let mut normal = f.iter().zip(b).map(|(&i, w)| self.normals[i] * w).sum::<Vec3>().normalize_or_zero();
        if normal == Vec3::ZERO {
            let [a, bb, c] = f.map(|i| self.mesh.positions[i]);
            normal = (bb - a).cross(c - a).normalize_or(Vec3::Y);
        }
        let t_raw = f.iter().zip(b).map(|(&i, w)| self.tangents[i] * w).sum::<Vec3>();
        let mut tangent = (t_raw - normal * t_raw.dot(normal)).normalize_or_zero();
        if tangent == Vec3::ZERO {
            tangent = normal.any_orthonormal_vector();
        }
        ScalpPoint { position, uv, normal, tangent, bitangent: normal.cross(tangent) }
    }

    /// Signed uv area of every scalp triangle (all negative for a valid chart: see the
    /// module notes on handedness).
    pub fn uv_signed_areas(&self) -> Vec<f32> {
        self.mesh
            .faces
            .iter()
            .map(|f| {
                let [a, b, c] = f.map(|i| self.uv[i as usize]);
                0.5 * (b - a).perp_dot(c - a)
            })
            .collect()
    }

    /// Per-triangle distortion of the chart: (conformal distortion σ₁/σ₂ ≥ 1, area ratio
    /// (uv area / surface area) divided by the whole chart's ratio).
    pub fn distortion(&self) -> Vec<(f32, f32)> {
        let total_uv: f32 = self.uv_signed_areas().iter().map(|a| a.abs()).sum();
        let global = total_uv / self.area.max(1e-12);
        self.mesh
            .faces
            .iter()
            .map(|f| {
                let [p0, p1, p2] = f.map(|i| self.mesh.positions[i as usize]);
                let [q0, q1, q2] = f.map(|i| self.uv[i as usize]);
                // Local 2D frame of the 3D triangle.
                let e1 = p1 - p0;
                let e2 = p2 - p0;
                let x = e1.normalize_or_zero();
                let n = e1.cross(e2);
                let y = n.cross(x).normalize_or_zero();
                let (a, b) = (Vec2::new(e1.dot(x), 0.0), Vec2::new(e2.dot(x), e2.dot(y)));
                let (c, d) = (q1 - q0, q2 - q0);
                // J maps (a, b) to (c, d): J = [c d] [a b]^-1.
                let det = a.x * b.y - a.y * b.x;
                if det.abs() < 1e-20 {
                    return (f32::INFINITY, 0.0);
                }
                let inv = [[b.y / det, -b.x / det], [-a.y / det, a.x / det]];
                let j = [
                    [c.x * inv[0][0] + d.x * inv[1][0], c.x * inv[0][1] + d.x * inv[1][1]],
                    [c.y * inv[0][0] + d.y * inv[1][0], c.y * inv[0][1] + d.y * inv[1][1]],
                ];
                // Singular values of a 2x2 matrix.
                let e = (j[0][0] + j[1][1]) * 0.5;
                let ff = (j[0][0] - j[1][1]) * 0.5;
                let g = (j[1][0] + j[0][1]) * 0.5;
                let h = (j[1][0] - j[0][1]) * 0.5;
                let qq = (e * e + h * h).sqrt();
                let rr = (ff * ff + g * g).sqrt();
                let s1 = qq + rr;
                let s2 = (qq - rr).abs();
                let conformal = if s2 > 0.0 { s1 / s2 } else { f32::INFINITY };
                (conformal, (s1 * s2) / global)
            })
            .collect()
    }
}

/// Tutte embedding with symmetrised mean-value weights; orients `boundary` so that the
/// chart's +u follows +x and +v follows +z.
fn tutte_chart(mesh: &TriMesh, boundary: &mut [u32]) -> Result<Vec<Vec2>, ChartError> {
    let n = mesh.positions.len();
    let p = &mesh.positions;
    // Orientation in the (x, z) plane seen from above: make the loop counter-clockwise
    // with x as the first coordinate and z as the second.
    let signed: f32 = (0..boundary.len())
        .map(|k| {
            let a = p[boundary[k] as usize];
            let b = p[boundary[(k + 1) % boundary.len()] as usize];
            a.x * b.z - b.x * a.z
        })
        .sum();
    if signed < 0.0 {
        boundary.reverse();
    }
    // Start at the front-most hairline vertex, which goes to the top of the circle.
    let start = (0..boundary.len())
        .max_by(|&a, &b| p[boundary[a] as usize].z.total_cmp(&p[boundary[b] as usize].z))
        .unwrap_or(0);
    boundary.rotate_left(start);
    let centre = boundary.iter().map(|&i| p[i as usize]).sum::<Vec3>() / boundary.len() as f32;
    // Angles from the centre seen from above, made strictly increasing along the loop and
    // blended with arc length so that no boundary stretch collapses.
    let m = boundary.len();
    let mut ang = vec![0f64; m];
    let a0 = {
        let d = p[boundary[0] as usize] - centre;
        (d.z as f64).atan2(d.x as f64)
    };
    let mut prev = 0f64;
    for k in 0..m {
        let d = p[boundary[k] as usize] - centre;
        let mut a = (d.z as f64).atan2(d.x as f64) - a0;
        while a < prev - std::f64::consts::PI {
            a += std::f64::consts::TAU;
        }
        while a > prev + std::f64::consts::PI {
            a -= std::f64::consts::TAU;
        }
        ang[k] = a;
        prev = a;
    }
    let total_ang = {
        let d = p[boundary[0] as usize] - centre;
        let mut a = (d.z as f64).atan2(d.x as f64) - a0;
        while a < prev - std::f64::consts::PI {
            a += std::f64::consts::TAU;
        }
        a
    };
    if (total_ang - std::f64::consts::TAU).abs() > 0.5 {
        // The hairline does not wind once around the centre seen from above; fall back to
        // arc length alone.
        ang.iter_mut().for_each(|a| *a = f64::NAN);
    }
    let mut arc = vec![0f64; m + 1];
    for k in 0..m {
        let a = p[boundary[k] as usize];
        let b = p[boundary[(k + 1) % m] as usize];
        arc[k + 1] = arc[k] + (b - a).length() as f64;
    }
    let mut theta = vec![0f64; m];
    for k in 0..m {
        let s = std::f64::consts::TAU * arc[k] / arc[m];
        theta[k] = if ang[k].is_nan() { s } else { 0.5 * s + 0.5 * ang[k] * std::f64::consts::TAU / total_ang };
    }
    for k in 1..m {
        let min = theta[k - 1] + 1e-4;
        if theta[k] < min {
            theta[k] = min;
        }
    }
    let scale = std::f64::consts::TAU / (theta[m - 1] + (std::f64::consts::TAU - theta[m - 1]).max(1e-4));
    let mut uv = vec![Vec2::splat(0.5); n];
    let mut fixed = vec![false; n];
    for k in 0..m {
        // Angle 0 is the front (+v); increasing angle turns toward −u (the right ear).
        let t = theta[k] * scale + std::f64::consts::FRAC_PI_2;
        uv[boundary[k] as usize] = Vec2::new(0.5 + 0.5 * t.cos() as f32, 0.5 + 0.5 * t.sin() as f32);
        fixed[boundary[k] as usize] = true;
    }

    // Symmetrised mean-value weights per edge.
    let mut w: std::collections::BTreeMap<(u32, u32), f64> = std::collections::BTreeMap::new();
    for f in &mesh.faces {
        for k in 0..3 {
            let i = f[k];
            let j = f[(k + 1) % 3];
            let l = f[(k + 2) % 3];
            let (pi, pj, pl) = (p[i as usize].as_dvec3(), p[j as usize].as_dvec3(), p[l as usize].as_dvec3());
            // The angle at i in this triangle contributes tan(α/2)/|pi - pj| to w_ij and
            // tan(α/2)/|pi - pl| to w_il.
            let (dj, dl) = (pj - pi, pl - pi);
            let alpha = dj.angle_between(dl);
            let t = (alpha * 0.5).tan();
            let lj = dj.length().max(1e-12);
            let ll = dl.length().max(1e-12);
            *w.entry((i.min(j), i.max(j))).or_default() += 0.5 * t / lj;
            *w.entry((i.min(l), i.max(l))).or_default() += 0.5 * t / ll;
        }
    }
    // Interior unknowns.
    let mut slot = vec![usize::MAX; n];
    let mut interior = Vec::new();
    for v in 0..n {
        if !fixed[v] {
            slot[v] = interior.len();
            interior.push(v);
        }
    }
    let ni = interior.len();
    let mut diag = vec![0f64; ni];
    let mut off: Vec<Vec<(usize, f64)>> = vec![Vec::new(); ni];
    let mut rhs = vec![[0f64; 2]; ni];
    for (&(a, b), &wij) in &w {
        let (a, b) = (a as usize, b as usize);
        for (x, y) in [(a, b), (b, a)] {
            if fixed[x] {
                continue;
            }
            let sx = slot[x];
            diag[sx] += wij;
            if fixed[y] {
                rhs[sx][0] += wij * uv[y].x as f64;
                rhs[sx][1] += wij * uv[y].y as f64;
            } else {
                off[sx].push((slot[y], wij));
            }
        }
    }
    if diag.iter().any(|&d| d <= 0.0) {
        return Err(ChartError("an interior scalp vertex has no neighbours".into()));
    }
    for c in 0..2 {
        let b: Vec<f64> = rhs.iter().map(|r| r[c]).collect();
        let x = pcg(&diag, &off, &b, 1e-10, 4 * ni + 100);
        for (k, &v) in interior.iter().enumerate() {
            uv[v][c] = x[k] as f32;
        }
    }
    Ok(uv)
}

/// Jacobi-preconditioned conjugate gradients for (D − W) x = b.
fn pcg(diag: &[f64], off: &[Vec<(usize, f64)>], b: &[f64], tol: f64, max_iter: usize) -> Vec<f64> {
    let n = b.len();
    let apply = |x: &[f64], out: &mut [f64]| {
        for i in 0..n {
            let mut s = diag[i] * x[i];
            for &(j, w) in &off[i] {
                s -= w * x[j];
            }
            out[i] = s;
        }
    };
    let mut x: Vec<f64> = (0..n).map(|i| b[i] / diag[i]).collect();
    let mut ax = vec![0.0; n];
    apply(&x, &mut ax);
    let mut r: Vec<f64> = (0..n).map(|i| b[i] - ax[i]).collect();
    let mut z: Vec<f64> = (0..n).map(|i| r[i] / diag[i]).collect();
    let mut pdir = z.clone();
    let mut rz: f64 = r.iter().zip(&z).map(|(a, b)| a * b).sum();
    let bnorm = b.iter().map(|v| v * v).sum::<f64>().sqrt().max(1e-30);
    let mut ap = vec![0.0; n];
    for _ in 0..max_iter {
        let rn = r.iter().map(|v| v * v).sum::<f64>().sqrt();
        if rn <= tol * bnorm {
            break;
        }
        apply(&pdir, &mut ap);
        let pap: f64 = pdir.iter().zip(&ap).map(|(a, b)| a * b).sum();
        if pap <= 0.0 {
            break;
        }
        let alpha = rz / pap;
        for i in 0..n {
            x[i] += alpha * pdir[i];
            r[i] -= alpha * ap[i];
            z[i] = r[i] / diag[i];
        }
        let rz_new: f64 = r.iter().zip(&z).map(|(a, b)| a * b).sum();
        let beta = rz_new / rz;
        rz = rz_new;
        for i in 0..n {
            pdir[i] = z[i] + beta * pdir[i];
        }
    }
    x
}

/// Surface gradient of u per triangle, area-weighted onto vertices, orthogonal to the
/// vertex normal.
fn vertex_tangents(mesh: &TriMesh, uv: &[Vec2], normals: &[Vec3]) -> Vec<Vec3> {
    let mut acc = vec![Vec3::ZERO; mesh.positions.len()];
    for f in &mesh.faces {
        let [a, b, c] = f.map(|i| mesh.positions[i as usize]);
        let [ua, ub, uc] = f.map(|i| uv[i as usize].x);
        let n2 = (b - a).cross(c - a); // twice the area times the unit normal
        let a2 = n2.length_squared();
        if a2 <= 0.0 {
            continue;
        }
        // ∇u = Σ u_i (n × e_i) / (2A), e_i the edge opposite vertex i, counter-clockwise.
        let grad = (n2.cross(c - b) * ua + n2.cross(a - c) * ub + n2.cross(b - a) * uc) / a2;
        let w = a2.sqrt();
        for &i in f {
            acc[i as usize] += grad * w;
        }
    }
    acc.iter()
        .zip(normals)
        .map(|(g, n)| {
            let t = *g - *n * g.dot(*n);
            t.normalize_or(n.any_orthonormal_vector())
        })
        .collect()
}

/// A uniform grid over [0,1]² listing the triangles whose uv box touches each bin.
#[derive(Clone)]
struct UvBins {
    res: usize,
    start: Vec<u32>,
    tris: Vec<u32>,
}

impl UvBins {
    fn new(mesh: &TriMesh, uv: &[Vec2]) -> UvBins {
        let res = ((mesh.faces.len() as f32).sqrt() as usize).clamp(8, 256);
        let mut lists: Vec<Vec<u32>> = vec![Vec::new(); res * res];
        let cell = |x: f32| ((x * res as f32).floor() as isize).clamp(0, res as isize - 1) as usize;
        for (t, f) in mesh.faces.iter().enumerate() {
            let q = f.map(|i| uv[i as usize]);
            let lo = q[0].min(q[1]).min(q[2]);
            let hi = q[0].max(q[1]).max(q[2]);
            for j in cell(lo.y)..=cell(hi.y) {
                for i in cell(lo.x)..=cell(hi.x) {
                    lists[i + res * j].push(t as u32);
                }
            }
        }
        let mut start = Vec::with_capacity(res * res + 1);
        let mut tris = Vec::new();
        for l in &lists {
            start.push(tris.len() as u32);
            tris.extend_from_slice(l);
        }
        start.push(tris.len() as u32);
        UvBins { res, start, tris }
    }

    fn find(&self, mesh: &TriMesh, uv: &[Vec2], q: Vec2) -> Option<(usize, [f32; 3])> {
        if !(0.0..=1.0).contains(&q.x) || !(0.0..=1.0).contains(&q.y) {
            return None;
        }
        let i = ((q.x * self.res as f32) as usize).min(self.res - 1);
        let j = ((q.y * self.res as f32) as usize).min(self.res - 1);
        let b = i + self.res * j;
        let mut best: Option<(usize, [f32; 3], f32)> = None;
        for &t in &self.tris[self.start[b] as usize..self.start[b + 1] as usize] {
            let f = mesh.faces[t as usize];
            let [a, bb, c] = f.map(|k| uv[k as usize]);
            let d = (bb - a).perp_dot(c - a);
            if d.abs() < 1e-20 {
                continue;
            }
            let l1 = (q - a).perp_dot(c - a) / d;
            let l2 = (bb - a).perp_dot(q - a) / d;
            let bc = [1.0 - l1 - l2, l1, l2];
            let worst = bc.iter().copied().fold(f32::INFINITY, f32::min);
            // Accept points on shared edges; keep the most interior triangle.
            if worst >= -1e-5 && best.as_ref().is_none_or(|x| worst > x.2) {
                best = Some((t as usize, bc.map(|v| v.max(0.0)), worst));
            }
        }
        best.map(|(t, mut bc, _)| {
            let s: f32 = bc.iter().sum();
            bc.iter_mut().for_each(|v| *v /= s);
            (t, bc)
        })
    }
}
