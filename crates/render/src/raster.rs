//! `rasterize`: clip-space triangles → per-pixel triangle id, perspective-correct
//! barycentrics and depth; and its backward (barycentric gradients → clip-space vertex
//! gradients).
//!
//! How it is fast on a CPU with millions of tiny triangles (a 3000-strand prism groom is
//! 2.4M triangles at 512², about ten per pixel, most covering zero to three pixel centres):
//!
//! - vertices are projected once to 24.8 fixed-point pixel coordinates (8 sub-pixel bits);
//!   edge functions are exact 64-bit integers with the top-left fill rule, so neighbouring
//!   triangles never both cover, nor both miss, a pixel centre on a shared edge (watertight);
//! - each triangle's pixel-centre bounding box is computed first; an empty box (the common
//!   case for sub-pixel hair triangles) costs a dozen integer operations and no memory writes;
//! - there is no binning pass for small triangles: every covered pixel does one atomic
//!   64-bit `fetch_min` on `(depth bits << 32) | triangle id` (positive floats order like
//!   their bit patterns). The minimum is independent of the order threads run in, so the
//!   result is deterministic, and ties in depth resolve to the lower triangle id;
//! - triangles whose box exceeds [`LARGE_TRIANGLE_PIXELS`] pixels are split into
//!   [`TILE`]×[`TILE`] tiles that run as separate parallel jobs (so one big triangle does not
//!   serialise a thread);
//! - barycentrics are computed once per pixel afterwards ("resolve"), not per fragment.
//!
//! Contract (nvdiffrast's `rasterize`): input: clip-space positions (V × 4), faces (F × 3),
//! an image size, culling. Output per pixel: triangle id + 1 (0 = empty), perspective-correct
//! barycentrics (b0, b1) of the pixel centre, NDC depth; per triangle its screen orientation.
//! Differentiable: the barycentrics in the clip positions ([`rasterize_backward`], which
//! takes dL/d(b0, b1) and returns dL/dclip); the triangle ids and coverage are piecewise
//! constant (silhouette gradients come from antialias); the depth output is not
//! differentiated (interpolate clip w or z as an attribute instead, as the depth pass does).
//!
//! Clipping: triangles with every vertex inside the near plane (z ≥ −w) and the guard band
//! (|x|, |y| ≤ G·w, about 2²⁰ pixels off-screen) take the fast path above. The rest are
//! clipped in homogeneous clip space (Sutherland–Hodgman against the near plane and the four
//! guard-band planes; the crossing point of an edge is always computed from its inside end,
//! so two triangles sharing a clipped edge clip it to the same point and stay watertight),
//! and the clipped polygon is drawn as a fan under the original triangle's id. Triangles
//! entirely outside one plane are rejected. Fragments beyond the far plane are discarded per
//! pixel. The barycentrics of every pixel are those of the original triangle (solved in
//! homogeneous coordinates, valid even when a vertex is behind the eye), so interpolate and
//! [`rasterize_backward`] need no knowledge of the clipping: the gradient through a clipped
//! triangle's barycentrics is exact; only the coverage boundary along the near plane has no
//! gradient (it is not a mesh edge; antialias skips clipped triangles).

use crate::RenderError;
use glam::{DVec3, Vec4};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};

/// Side of a screen tile for the large-triangle path.
pub const TILE: usize = 32;
/// Triangles whose pixel bounding box holds more pixels than this take the tiled path.
pub const LARGE_TRIANGLE_PIXELS: i64 = 64 * 64;
/// Largest accepted image side.
pub const MAX_SIDE: usize = 16384;

const SUB_BITS: u32 = 8;
const SUB: i64 = 1 << SUB_BITS;
const HALF: i64 = SUB / 2;
const GUARD_PX: f32 = (1 << 20) as f32;

/// Which triangles to skip by orientation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Cull {
    /// Draw both sides (nvdiffrast's behaviour).
    #[default]
    None,
    /// Skip triangles that are clockwise on screen (counter-clockwise = front face). Safe
    /// for closed meshes, and halves the work.
    Back,
}

/// Options of [`rasterize`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RasterOptions {
    pub cull: Cull,
}

/// Result of [`rasterize`]: per pixel, row-major, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Raster {
    pub width: usize,
    pub height: usize,
    /// Triangle index + 1, 0 where no triangle covers the pixel centre (nvdiffrast's layout).
    pub tri: Vec<u32>,
    /// Perspective-correct barycentrics (b0, b1) of the pixel centre; b2 = 1 − b0 − b1.
    pub bary: Vec<[f32; 2]>,
    /// NDC depth z/w in [−1, 1] (0 where empty).
    pub depth: Vec<f32>,
    /// Per triangle: +1 counter-clockwise on screen (front-facing), −1 clockwise, 0 when
    /// rejected (near plane, guard band, or zero area). The antialias pass uses it to find
    /// silhouette edges without re-projecting neighbours.
    pub facing: Vec<i8>,
}

impl Raster {
    /// The triangle covering pixel `i`, if any.
    #[inline]
    pub fn triangle(&self, i: usize) -> Option<usize> {
        let t = self.tri[i];
        (t != 0).then(|| t as usize - 1)
    }

    /// Coverage mask (1 where a triangle covers the pixel centre).
    pub fn mask(&self) -> Vec<f32> {
        self.tri.iter().map(|&t| if t != 0 { 1.0 } else { 0.0 }).collect()
    }

    /// NDC x, y of the centre of pixel (`col`, `row`).
    #[inline]
    pub fn pixel_ndc(&self, col: usize, row: usize) -> (f32, f32) {
        pixel_ndc(col, row, self.width, self.height)
    }
}

/// NDC x, y of the centre of pixel (`col`, `row`) in a `w × h` image.
#[inline]
pub fn pixel_ndc(col: usize, row: usize, w: usize, h: usize) -> (f32, f32) {
    ((col as f32 + 0.5) / w as f32 * 2.0 - 1.0, 1.0 - (row as f32 + 0.5) / h as f32 * 2.0)
}

/// Checks image size and face indices (shared by every operation).
pub(crate) fn validate(clip_len: usize, faces: &[[u32; 3]], width: usize, height: usize) -> Result<(), RenderError> {
    if width == 0 || height == 0 || width > MAX_SIDE || height > MAX_SIDE {
        return Err(RenderError::BadSize { width, height });
    }
    if faces.len() >= u32::MAX as usize {
        return Err(RenderError::TooManyTriangles(faces.len()));
    }
    // A max-reduction (vectorises, reads the faces once); the slow search for the first
    // offending face runs only on the error path.
    let max = faces.par_chunks(1 << 16).map(|c| c.iter().flatten().copied().max().unwrap_or(0)).max();
    if max.is_some_and(|m| m as usize >= clip_len) {
        let (face, f) = faces.iter().enumerate().find(|(_, f)| f.iter().any(|&i| i as usize >= clip_len)).unwrap();
        let index = *f.iter().find(|&&i| i as usize >= clip_len).unwrap();
        return Err(RenderError::FaceIndex { face, index, vertices: clip_len });
    }
    Ok(())
}

/// Checks a raster against the faces and vertex count an operation is given: sizes, and
/// the faces of every covered pixel (the only ones the per-pixel operations touch), so the
/// check costs O(pixels), not O(faces).
pub(crate) fn validate_raster(raster: &Raster, vertices: usize, faces: &[[u32; 3]]) -> Result<(), RenderError> {
    let (width, height) = (raster.width, raster.height);
    if width == 0 || height == 0 || width > MAX_SIDE || height > MAX_SIDE {
        return Err(RenderError::BadSize { width, height });
    }
    check_len("raster", width * height, raster.tri.len())?;
    check_len("raster barycentrics", width * height, raster.bary.len())?;
    check_len("raster depth", width * height, raster.depth.len())?;
    let bad =
        raster.tri.par_iter().with_min_len(4096).find_any(|&&t| {
            t != 0 && faces.get(t as usize - 1).is_none_or(|f| f.iter().any(|&i| i as usize >= vertices))
        });
    if let Some(&t) = bad {
        let face = t as usize - 1;
        return match faces.get(face) {
            None => Err(RenderError::Length {
                what: "faces (the raster refers to more)",
                expected: face + 1,
                found: faces.len(),
            }),
            Some(f) => {
                let index = *f.iter().find(|&&i| i as usize >= vertices).unwrap();
                Err(RenderError::FaceIndex { face, index, vertices })
            }
        };
    }
    Ok(())
}

pub(crate) fn check_len(what: &'static str, expected: usize, found: usize) -> Result<(), RenderError> {
    if expected != found {
        return Err(RenderError::Length { what, expected, found });
    }
    Ok(())
}

/// A vertex projected to fixed-point pixel coordinates (y up) plus NDC depth.
#[derive(Clone, Copy)]
struct ScreenVertex {
    x: i32,
    y: i32,
    z: f32,
}

/// Outcode bit of a vertex with a non-finite coordinate (its triangles are rejected).
const OUT_NAN: u8 = 1 << 7;
/// Number of clipping planes (near, then ±x and ±y guard band).
const PLANES: usize = 5;

/// NDC half-width of the guard band for a `w × h` image: |x/w| ≤ G keeps the pixel
/// coordinate under [`GUARD_PX`] (so fixed-point coordinates and edge products fit).
fn guard_ndc(w: usize, h: usize) -> f32 {
    GUARD_PX / w.max(h) as f32
}

/// Signed distance of clip point `c` to clipping plane `k` (inside ≥ 0).
#[inline]
fn plane_distance(c: Vec4, k: usize, g: f32) -> f32 {
    match k {
        0 => c.z + c.w,
        1 => g * c.w - c.x,
        2 => g * c.w + c.x,
        3 => g * c.w - c.y,
        _ => g * c.w + c.y,
    }
}

/// Bit k set when the vertex is outside plane k; [`OUT_NAN`] when it is not finite.
#[inline]
fn outcode(c: Vec4, g: f32) -> u8 {
    if !c.is_finite() {
        return OUT_NAN;
    }
    let mut code = 0;
    for k in 0..PLANES {
        if plane_distance(c, k, g) < 0.0 {
            code |= 1 << k;
        }
    }
    // Inside every plane with w ≤ 0 is only possible at x = y = 0, w = 0 and z ≥ 0, a point
    // no perspective camera produces (its z + w < 0 behind the eye): reject, never divide.
    if code == 0 && c.w <= 0.0 {
        return OUT_NAN;
    }
    code
}

/// Projects an inside vertex (outcode 0, so w > 0) to fixed point.
#[inline]
fn project_vertex(c: Vec4, w: f32, h: f32) -> ScreenVertex {
    let inv = 1.0 / c.w;
    let sx = (c.x * inv * 0.5 + 0.5) * w;
    let sy = (c.y * inv * 0.5 + 0.5) * h;
    ScreenVertex { x: (sx * SUB as f32).round() as i32, y: (sy * SUB as f32).round() as i32, z: c.z * inv }
}

/// Most vertices a triangle clipped by [`PLANES`] planes can have.
const MAX_CLIPPED: usize = 3 + PLANES;

/// Clips triangle `c` against the planes set in `planes` (bit mask), Sutherland–Hodgman in
/// homogeneous coordinates. Writes the polygon into `out` and returns its vertex count
/// (0 when nothing is left). An edge's crossing point is computed from its inside end
/// toward its outside end whichever way the edge is walked, so neighbours agree exactly.
fn clip_triangle(c: [Vec4; 3], planes: u8, g: f32, out: &mut [Vec4; MAX_CLIPPED]) -> usize {
    let mut a = [Vec4::ZERO; MAX_CLIPPED];
    a[..3].copy_from_slice(&c);
    let mut n = 3;
    let mut b = [Vec4::ZERO; MAX_CLIPPED];
    for k in 0..PLANES {
        if planes & (1 << k) == 0 {
            continue;
        }
        let mut m = 0;
        for i in 0..n {
            let (p, q) = (a[i], a[(i + 1) % n]);
            let (dp, dq) = (plane_distance(p, k, g), plane_distance(q, k, g));
            if dp >= 0.0 {
                b[m] = p;
                m += 1;
            }
            if (dp >= 0.0) != (dq >= 0.0) {
                let (inside, outside, di, dout) = if dp >= 0.0 { (p, q, dp, dq) } else { (q, p, dq, dp) };
                let t = di / (di - dout);
                b[m] = inside + (outside - inside) * t;
                m += 1;
            }
        }
        if m < 3 {
            return 0;
        }
        a[..m].copy_from_slice(&b[..m]);
        n = m;
    }
    out[..n].copy_from_slice(&a[..n]);
    n
}

/// Pixel-centre index range [lo, hi] covered by fixed-point interval [a, b].
#[inline]
fn center_range(a: i64, b: i64) -> (i64, i64) {
    // Centre of pixel k is k·SUB + HALF; we need a ≤ centre ≤ b.
    ((a - HALF + SUB - 1).div_euclid(SUB), (b - HALF).div_euclid(SUB))
}

struct Target<'a> {
    zbuf: &'a [AtomicU64],
    width: usize,
    height: usize,
}

enum Outcome {
    /// Drawn (or nothing to draw), with the triangle's screen orientation.
    Done(i8),
    Large(i8),
}

/// Rasterises triangle `t` into `target`, restricted to the pixel box `clip_box`
/// (col0, col1, row0, row1 in y-up rows, inclusive) when given. Without a box, large
/// triangles are reported instead of drawn.
fn raster_triangle(
    t: usize,
    v: [ScreenVertex; 3],
    cull: Cull,
    target: &Target,
    clip_box: Option<(i64, i64, i64, i64)>,
) -> Outcome {
    let (mut x, mut y) = ([v[0].x as i64, v[1].x as i64, v[2].x as i64], [v[0].y as i64, v[1].y as i64, v[2].y as i64]);
    let mut z = [v[0].z, v[1].z, v[2].z];
    let mut area = (x[1] - x[0]) * (y[2] - y[0]) - (y[1] - y[0]) * (x[2] - x[0]);
    if area == 0 {
        return Outcome::Done(0);
    }
    let facing: i8 = if area > 0 { 1 } else { -1 };
    if z.iter().all(|&d| d > 1.0) {
        return Outcome::Done(facing);
    }
    if area < 0 {
        if cull == Cull::Back {
            return Outcome::Done(facing);
        }
        // Make it counter-clockwise for coverage; barycentrics are computed later from the
        // original vertex order, so this does not change them.
        x.swap(1, 2);
        y.swap(1, 2);
        z.swap(1, 2);
        area = -area;
    }
    let (c0, c1) = center_range(x[0].min(x[1]).min(x[2]), x[0].max(x[1]).max(x[2]));
    let (r0, r1) = center_range(y[0].min(y[1]).min(y[2]), y[0].max(y[1]).max(y[2]));
    let (w, h) = (target.width as i64, target.height as i64);
    let (mut c0, mut c1, mut r0, mut r1) = (c0.max(0), c1.min(w - 1), r0.max(0), r1.min(h - 1));
    if c0 > c1 || r0 > r1 {
        return Outcome::Done(facing);
    }
    match clip_box {
        Some((bc0, bc1, br0, br1)) => {
            c0 = c0.max(bc0);
            c1 = c1.min(bc1);
            r0 = r0.max(br0);
            r1 = r1.min(br1);
            if c0 > c1 || r0 > r1 {
                return Outcome::Done(facing);
            }
        }
        None => {
            if (c1 - c0 + 1) * (r1 - r0 + 1) > LARGE_TRIANGLE_PIXELS {
                return Outcome::Large(facing);
            }
        }
    }
    // Edge e goes from vertex e+1 to vertex e+2 (opposite vertex e), so E_e / area = λ_e.
    let mut step_x = [0i64; 3];
    let mut step_y = [0i64; 3];
    let mut row_start = [0i64; 3];
    let px0 = c0 * SUB + HALF;
    let py0 = r0 * SUB + HALF;
    for e in 0..3 {
        let (a, b) = ((e + 1) % 3, (e + 2) % 3);
        let (dx, dy) = (x[b] - x[a], y[b] - y[a]);
        // Top-left rule for counter-clockwise triangles in y-up coordinates.
        let top_left = dy < 0 || (dy == 0 && dx < 0);
        let bias = if top_left { 0 } else { 1 };
        row_start[e] = dx * (py0 - y[a]) - dy * (px0 - x[a]) - bias;
        step_x[e] = -dy * SUB;
        step_y[e] = dx * SUB;
    }
    // Depth plane in pixel units: z(px, py) = z0 + zx (px − x0) + zy (py − y0).
    let inv_af = (SUB * SUB) as f32 / area as f32;
    let (d1x, d1y) = ((x[1] - x[0]) as f32 / SUB as f32, (y[1] - y[0]) as f32 / SUB as f32);
    let (d2x, d2y) = ((x[2] - x[0]) as f32 / SUB as f32, (y[2] - y[0]) as f32 / SUB as f32);
    let (dz1, dz2) = (z[1] - z[0], z[2] - z[0]);
    let zx = (d2y * dz1 - d1y * dz2) * inv_af;
    let zy = (d1x * dz2 - d2x * dz1) * inv_af;
    let fx0 = (px0 - x[0]) as f32 / SUB as f32;
    let fy0 = (py0 - y[0]) as f32 / SUB as f32;
    let tid = t as u64;
    for r in r0..=r1 {
        let dr = (r - r0) as f32;
        let mut e = row_start;
        let row_img = (h - 1 - r) as usize;
        let base = row_img * target.width;
        for c in c0..=c1 {
            if (e[0] | e[1] | e[2]) >= 0 {
                let zc = z[0] + zx * (fx0 + (c - c0) as f32) + zy * (fy0 + dr);
                let d = zc * 0.5 + 0.5;
                if (0.0..=1.0).contains(&d) {
                    let key = (((d + 0.0).to_bits() as u64) << 32) | tid;
                    let cell = &target.zbuf[base + c as usize];
                    if key < cell.load(Ordering::Relaxed) {
                        cell.fetch_min(key, Ordering::Relaxed);
                    }
                }
            }
            e[0] += step_x[0];
            e[1] += step_x[1];
            e[2] += step_x[2];
        }
        row_start[0] += step_y[0];
        row_start[1] += step_y[1];
        row_start[2] += step_y[2];
    }
    Outcome::Done(facing)
}

/// Rasterises `faces` over clip-space vertices `clip` into a `width × height` image.
///
/// ```
/// use glam::Vec4;
/// use strandhead_render::raster::{rasterize, RasterOptions};
/// // One triangle covering the lower-left half of the screen (w = 1, z = 0).
/// let clip = [Vec4::new(-1.0, -1.0, 0.0, 1.0), Vec4::new(1.0, -1.0, 0.0, 1.0), Vec4::new(-1.0, 1.0, 0.0, 1.0)];
/// let r = rasterize(&clip, &[[0, 1, 2]], 8, 8, RasterOptions::default()).unwrap();
/// assert_eq!(r.triangle(7 * 8), Some(0)); // bottom-left pixel
/// assert_eq!(r.triangle(7), None); // top-right pixel
/// ```
pub fn rasterize(
    clip: &[Vec4],
    faces: &[[u32; 3]],
    width: usize,
    height: usize,
    opts: RasterOptions,
) -> Result<Raster, RenderError> {
    validate(clip.len(), faces, width, height)?;
    let (wf, hf) = (width as f32, height as f32);
    let g = guard_ndc(width, height);
    // One pass: outcode, and the fixed-point projection of the vertices inside every plane.
    let screen: Vec<(ScreenVertex, u8)> = clip
        .par_iter()
        .with_min_len(4096)
        .map(|&c| match outcode(c, g) {
            0 => (project_vertex(c, wf, hf), 0),
            code => (ScreenVertex { x: 0, y: 0, z: 0.0 }, code),
        })
        .collect();
    let zbuf: Vec<AtomicU64> = (0..width * height).map(|_| AtomicU64::new(u64::MAX)).collect();
    let target = Target { zbuf: &zbuf, width, height };
    const CHUNK: usize = 8192;
    let mut facing = vec![0i8; faces.len()];
    let large: Vec<(u32, [ScreenVertex; 3])> = faces
        .par_chunks(CHUNK)
        .zip(facing.par_chunks_mut(CHUNK))
        .enumerate()
        .map(|(ci, (chunk, fc))| {
            let mut large = Vec::new();
            for (k, f) in chunk.iter().enumerate() {
                let t = ci * CHUNK + k;
                let ((v0, c0), (v1, c1), (v2, c2)) =
                    (screen[f[0] as usize], screen[f[1] as usize], screen[f[2] as usize]);
                if c0 | c1 | c2 == 0 {
                    let v = [v0, v1, v2];
                    fc[k] = match raster_triangle(t, v, opts.cull, &target, None) {
                        Outcome::Done(s) => s,
                        Outcome::Large(s) => {
                            large.push((t as u32, v));
                            s
                        }
                    };
                } else if (c0 | c1 | c2) & OUT_NAN == 0 && c0 & c1 & c2 == 0 {
                    let c = [clip[f[0] as usize], clip[f[1] as usize], clip[f[2] as usize]];
                    fc[k] = raster_clipped(t, c, c0 | c1 | c2, g, opts.cull, &target, &mut large);
                }
            }
            large
        })
        .flatten_iter()
        .collect();
    if !large.is_empty() {
        let (tw, th) = (width.div_ceil(TILE), height.div_ceil(TILE));
        let jobs: Vec<(usize, usize)> = (0..large.len()).flat_map(|j| (0..tw * th).map(move |k| (j, k))).collect();
        jobs.par_iter().for_each(|&(j, k)| {
            let (t, v) = large[j];
            let (tx, ty) = ((k % tw) as i64, (k / tw) as i64);
            let t0 = TILE as i64;
            let b = (tx * t0, (tx * t0 + t0 - 1), ty * t0, (ty * t0 + t0 - 1));
            raster_triangle(t as usize, v, opts.cull, &target, Some(b));
        });
    }
    drop(screen);
    let mut r = resolve(clip, faces, width, height, &zbuf);
    r.facing = facing;
    Ok(r)
}

/// Clips triangle `t` (clip vertices `c`, union of outcodes `planes`) and draws the clipped
/// polygon as a fan under id `t`; large pieces go to `large`. Returns the orientation.
fn raster_clipped(
    t: usize,
    c: [Vec4; 3],
    planes: u8,
    g: f32,
    cull: Cull,
    target: &Target,
    large: &mut Vec<(u32, [ScreenVertex; 3])>,
) -> i8 {
    let mut poly = [Vec4::ZERO; MAX_CLIPPED];
    let n = clip_triangle(c, planes, g, &mut poly);
    // w = 0 can survive only at the corner x = y = 0 of the guard planes: nothing to draw.
    if n < 3 || poly[..n].iter().any(|v| v.w <= 0.0 || v.w.is_nan()) {
        return 0;
    }
    let (wf, hf) = (target.width as f32, target.height as f32);
    let mut sv = [ScreenVertex { x: 0, y: 0, z: 0.0 }; MAX_CLIPPED];
    for (s, v) in sv.iter_mut().zip(&poly[..n]) {
        *s = project_vertex(*v, wf, hf);
    }
    let mut facing = 0;
    for i in 1..n - 1 {
        let v = [sv[0], sv[i], sv[i + 1]];
        let s = match raster_triangle(t, v, cull, target, None) {
            Outcome::Done(s) => s,
            Outcome::Large(s) => {
                large.push((t as u32, v));
                s
            }
        };
        if facing == 0 {
            facing = s;
        }
    }
    facing
}

/// Per pixel: decodes the winning triangle and computes its perspective-correct
/// barycentrics and NDC depth at the pixel centre.
fn resolve(clip: &[Vec4], faces: &[[u32; 3]], width: usize, height: usize, zbuf: &[AtomicU64]) -> Raster {
    let n = width * height;
    let mut tri = vec![0u32; n];
    let mut bary = vec![[0.0f32; 2]; n];
    let mut depth = vec![0.0f32; n];
    tri.par_chunks_mut(width).zip(bary.par_chunks_mut(width)).zip(depth.par_chunks_mut(width)).enumerate().for_each(
        |(row, ((tr, br), dr))| {
            for col in 0..width {
                let key = zbuf[row * width + col].load(Ordering::Relaxed);
                if key == u64::MAX {
                    continue;
                }
                let t = (key & 0xffff_ffff) as usize;
                let (px, py) = pixel_ndc(col, row, width, height);
                let f = faces[t];
                let c = [clip[f[0] as usize], clip[f[1] as usize], clip[f[2] as usize]];
                let (b, z) = perspective_barycentrics(c, px, py);
                tr[col] = t as u32 + 1;
                br[col] = [b[0], b[1]];
                dr[col] = z;
            }
        },
    );
    Raster { width, height, tri, bary, depth, facing: Vec::new() }
}

/// Perspective-correct barycentrics of NDC point (px, py) in the clip-space triangle `c`,
/// and the NDC depth there.
///
/// They solve M b = (0, 0, 1) with rows (x_j − px w_j), (y_j − py w_j), (1, 1, 1): the
/// homogeneous point Σ b_j c_j projects onto the pixel and the weights sum to one. So
/// b ∝ r0 × r1, which needs no division by any w_j and is valid for triangles with a vertex
/// behind the eye (clipped by the rasteriser). A degenerate system gives (⅓, ⅓, ⅓).
pub fn perspective_barycentrics(c: [Vec4; 3], px: f32, py: f32) -> ([f32; 3], f32) {
    let (r0, r1) = system_rows(c, px, py);
    let q = r0.cross(r1);
    let sum = q.x + q.y + q.z;
    let b = q / sum;
    let w = b.dot(DVec3::new(c[0].w as f64, c[1].w as f64, c[2].w as f64));
    if sum == 0.0 || !b.is_finite() || w == 0.0 {
        return ([1.0 / 3.0; 3], c[0].z / c[0].w);
    }
    let z = b.dot(DVec3::new(c[0].z as f64, c[1].z as f64, c[2].z as f64)) / w;
    ([b.x as f32, b.y as f32, b.z as f32], z as f32)
}

/// The first two rows of the barycentric system M b = (0, 0, 1) for NDC point (px, py):
/// (x_j − px w_j) and (y_j − py w_j), in f64.
fn system_rows(c: [Vec4; 3], px: f32, py: f32) -> (DVec3, DVec3) {
    let row = |s: f64, k: fn(&Vec4) -> f32| {
        DVec3::new(
            k(&c[0]) as f64 - s * c[0].w as f64,
            k(&c[1]) as f64 - s * c[1].w as f64,
            k(&c[2]) as f64 - s * c[2].w as f64,
        )
    };
    (row(px as f64, |v| v.x), row(py as f64, |v| v.y))
}

/// Backward of [`rasterize`]: given dL/d(b0, b1) per pixel, returns dL/dclip per vertex.
///
/// The barycentrics b of pixel (px, py) solve the linear system M b = (0, 0, 1) with rows
/// (x_j − px w_j), (y_j − py w_j), (1, 1, 1) (the interpolated homogeneous point projects
/// onto the pixel and the weights sum to one). Differentiating, dL/dM = −(M⁻ᵀ g) bᵀ with
/// g = (g_b0, g_b1, 0), which gives the clip-coordinate gradients directly. The triangle
/// ids are held fixed (coverage changes are the antialias operation's job).
pub fn rasterize_backward(
    clip: &[Vec4],
    faces: &[[u32; 3]],
    raster: &Raster,
    grad_bary: &[[f32; 2]],
) -> Result<Vec<Vec4>, RenderError> {
    validate_raster(raster, clip.len(), faces)?;
    check_len("grad_bary", raster.tri.len(), grad_bary.len())?;
    let (w, h) = (raster.width, raster.height);
    let contrib: Vec<(u32, [Vec4; 3])> = (0..w * h)
        .into_par_iter()
        .with_min_len(1024)
        .filter_map(|i| {
            let t = raster.triangle(i)?;
            let g = grad_bary[i];
            if g[0] == 0.0 && g[1] == 0.0 {
                return None;
            }
            let (px, py) = pixel_ndc(i % w, i / w, w, h);
            let f = faces[t];
            let c = [clip[f[0] as usize], clip[f[1] as usize], clip[f[2] as usize]];
            bary_backward(c, px, py, g).map(|gc| (t as u32, gc))
        })
        .collect();
    let mut out = vec![Vec4::ZERO; clip.len()];
    for (t, gc) in contrib {
        let f = faces[t as usize];
        for k in 0..3 {
            out[f[k] as usize] += gc[k];
        }
    }
    Ok(out)
}

/// dL/dclip of the three vertices for one pixel (see [`rasterize_backward`]).
pub(crate) fn bary_backward(c: [Vec4; 3], px: f32, py: f32, g: [f32; 2]) -> Option<[Vec4; 3]> {
    let (r0, r1) = system_rows(c, px, py);
    let (px, py) = (px as f64, py as f64);
    let r2 = DVec3::ONE;
    // M has rows r0, r1, r2. M⁻¹ = adj(M) / det, whose columns are the cross products of rows.
    let c0 = r1.cross(r2);
    let c1 = r2.cross(r0);
    let c2 = r0.cross(r1);
    let det = r0.dot(c0);
    if det.abs() < 1e-30 || !det.is_finite() {
        return None;
    }
    // M⁻¹ = [c0 c1 c2] / det (as columns); b = M⁻¹ e3 = c2 / det.
    let b = c2 / det;
    // r = M⁻ᵀ g: (M⁻ᵀ)_{k,i} = (M⁻¹)_{i,k}, so r_k = Σ_i (M⁻¹)_{i,k} g_i = col_k · g / det.
    let gv = DVec3::new(g[0] as f64, g[1] as f64, 0.0);
    let (rx, ry) = (c0.dot(gv) / det, c1.dot(gv) / det);
    let bj = [b.x, b.y, b.z];
    Some(bj.map(|bj| Vec4::new((-rx * bj) as f32, (-ry * bj) as f32, 0.0, ((rx * px + ry * py) * bj) as f32)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad_clip() -> (Vec<Vec4>, Vec<[u32; 3]>) {
        // Two triangles sharing a diagonal, covering NDC [−0.5, 0.5]², w varying.
        let clip = vec![
            Vec4::new(-0.5, -0.5, 0.0, 1.0),
            Vec4::new(1.0, -1.0, 0.2, 2.0),
            Vec4::new(0.75, 0.75, 0.3, 1.5),
            Vec4::new(-0.5, 0.5, 0.0, 1.0),
        ];
        (clip, vec![[0, 1, 2], [0, 2, 3]])
    }

    #[test]
    fn shared_edges_are_watertight() {
        // A fan of thin triangles around a centre: every pixel centre inside the hull is
        // covered exactly once (no gaps, no double coverage).
        let n = 37;
        let mut clip = vec![Vec4::new(0.013, -0.021, 0.0, 1.0)];
        for k in 0..n {
            let a = k as f32 / n as f32 * std::f32::consts::TAU;
            clip.push(Vec4::new(0.8 * a.cos(), 0.8 * a.sin(), 0.0, 1.0));
        }
        let faces: Vec<[u32; 3]> = (0..n).map(|k| [0, 1 + k as u32, 1 + ((k + 1) % n) as u32]).collect();
        let (w, h) = (96, 96);
        // Count coverage per pixel by rasterising each triangle alone.
        let mut count = vec![0u32; w * h];
        for f in &faces {
            let r = rasterize(&clip, &[*f], w, h, RasterOptions::default()).unwrap();
            for (c, &t) in count.iter_mut().zip(&r.tri) {
                *c += (t != 0) as u32;
            }
        }
        let all = rasterize(&clip, &faces, w, h, RasterOptions::default()).unwrap();
        let mut interior = 0;
        #[allow(clippy::needless_range_loop)]
        for i in 0..w * h {
            let (x, y) = all.pixel_ndc(i % w, i / w);
            let r = (x * x + y * y).sqrt();
            assert!(count[i] <= 1, "pixel {i} covered {} times", count[i]);
            if r < 0.75 {
                assert_eq!(count[i], 1, "gap at pixel {i}");
                interior += 1;
            }
        }
        assert!(interior > 3000);
    }

    #[test]
    fn barycentrics_reproduce_the_pixel_and_depth_test_picks_the_nearest() {
        let (clip, faces) = quad_clip();
        let r = rasterize(&clip, &faces, 40, 40, RasterOptions::default()).unwrap();
        let mut hits = 0;
        for i in 0..40 * 40 {
            if let Some(t) = r.triangle(i) {
                hits += 1;
                let f = faces[t];
                let [b0, b1] = r.bary[i];
                let b = [b0, b1, 1.0 - b0 - b1];
                let p: Vec4 = (0..3).map(|k| clip[f[k] as usize] * b[k]).sum();
                let (px, py) = r.pixel_ndc(i % 40, i / 40);
                assert!((p.x / p.w - px).abs() < 1e-5 && (p.y / p.w - py).abs() < 1e-5);
                assert!((p.z / p.w - r.depth[i]).abs() < 1e-5);
            }
        }
        assert!(hits > 300);
        // A nearer copy of triangle 0 (smaller z) wins wherever both cover.
        let mut clip2 = clip.clone();
        clip2.extend(clip.iter().map(|c| Vec4::new(c.x, c.y, c.z - 0.1 * c.w, c.w)));
        let faces2 = vec![faces[0], faces[1], [4, 5, 6]];
        let r2 = rasterize(&clip2, &faces2, 40, 40, RasterOptions::default()).unwrap();
        for i in 0..1600 {
            if r.triangle(i) == Some(0) {
                assert_eq!(r2.triangle(i), Some(2));
            }
        }
    }

    #[test]
    fn culling_and_near_plane() {
        let (clip, faces) = quad_clip();
        let flipped: Vec<[u32; 3]> = faces.iter().map(|f| [f[0], f[2], f[1]]).collect();
        let cull = RasterOptions { cull: Cull::Back };
        let front = rasterize(&clip, &faces, 32, 32, cull).unwrap();
        let back = rasterize(&clip, &flipped, 32, 32, cull).unwrap();
        assert!(front.tri.iter().any(|&t| t != 0));
        assert!(back.tri.iter().all(|&t| t == 0));
        // A vertex in front of the near plane clips the triangle: it still covers pixels,
        // but fewer than the unclipped one whose near vertex was pulled back.
        let mut near = clip.clone();
        near[1].z = -3.0;
        let r = rasterize(&near, &faces, 32, 32, RasterOptions::default()).unwrap();
        let full = rasterize(&clip, &faces, 32, 32, RasterOptions::default()).unwrap();
        let count = |r: &Raster, t: u32| r.tri.iter().filter(|&&x| x == t).count();
        assert!(count(&r, 1) > 0 && count(&r, 1) < count(&full, 1), "{} {}", count(&r, 1), count(&full, 1));
        assert_eq!(r.facing[0], full.facing[0]);
        // Entirely in front of the near plane: rejected.
        let mut all = clip.clone();
        all.iter_mut().for_each(|c| c.z = -2.0 * c.w);
        let r = rasterize(&all, &faces, 32, 32, RasterOptions::default()).unwrap();
        assert!(r.tri.iter().all(|&t| t == 0));
    }

    /// A camera at the origin looking down −z over a floor that runs from behind the eye to
    /// far ahead: both floor triangles cross the near plane (and have vertices behind the
    /// eye, w < 0).
    fn floor_scene() -> (crate::camera::Camera, Vec<glam::Vec3>, Vec<[u32; 3]>) {
        use glam::Vec3;
        let cam = crate::camera::Camera::look_at(Vec3::ZERO, Vec3::new(0.0, -0.3, -1.0), 60.0, 0.1, 50.0);
        let y = -0.5;
        let pos =
            vec![Vec3::new(-3.0, y, 2.0), Vec3::new(3.0, y, 2.5), Vec3::new(2.5, y, -12.0), Vec3::new(-2.0, y, -11.0)];
        (cam, pos, vec![[0, 1, 2], [0, 2, 3]])
    }

    #[test]
    fn near_plane_clipping_matches_ray_casting_and_is_watertight() {
        let (cam, pos, faces) = floor_scene();
        let clip = cam.project(&pos);
        assert!(clip[0].w < 0.0 && clip[1].w < 0.0, "two vertices behind the eye");
        let (w, h) = (64, 48);
        let mut cam = cam;
        cam.aspect = w as f32 / h as f32;
        let clip = cam.project(&pos);
        let r = rasterize(&clip, &faces, w, h, RasterOptions::default()).unwrap();
        // Reference: the ray through each pixel centre against the floor polygon, in front
        // of the near plane and before the far plane (view depth along the camera axis).
        let axis = (cam.target - cam.eye).normalize();
        let inside_quad = |p: glam::Vec3| {
            let n = pos.len();
            let side = |i: usize| {
                let (a, b) = (pos[i], pos[(i + 1) % n]);
                (b.z - a.z) * (p.x - a.x) - (b.x - a.x) * (p.z - a.z)
            };
            (0..n).all(|i| side(i) >= 0.0) || (0..n).all(|i| side(i) <= 0.0)
        };
        let (mut covered, mut mismatched, mut worst) = (0, 0, 0.0f32);
        for i in 0..w * h {
            let (ray_o, ray_d) = crate::passes::pixel_ray(&cam, i % w, i / w, w, h);
            let t = (-0.5 - ray_o.y) / ray_d.y;
            let hit = (t > 0.0).then(|| ray_o + ray_d * t);
            let depth_ok = hit.is_some_and(|p| {
                let z = (p - cam.eye).dot(axis);
                z > cam.near && z < cam.far
            });
            let want = depth_ok && hit.is_some_and(inside_quad);
            let got = r.tri[i] != 0;
            if want != got {
                mismatched += 1;
                continue;
            }
            if got {
                covered += 1;
                let f = faces[r.tri[i] as usize - 1];
                let [b0, b1] = r.bary[i];
                let p = pos[f[0] as usize] * b0 + pos[f[1] as usize] * b1 + pos[f[2] as usize] * (1.0 - b0 - b1);
                worst = worst.max(p.distance(hit.unwrap()) / t);
            }
        }
        assert!(covered > w * h / 3, "{covered} covered");
        // Edge pixels may differ by rounding; there is no band of missing pixels.
        assert!(mismatched <= w / 4, "{mismatched} pixels disagree with ray casting");
        assert!(worst < 1e-4, "interpolated point off the ray by {worst} (relative)");
        // Watertight across the clipped diagonal: every pixel at most once, and the union is
        // the two-triangle raster.
        let a = rasterize(&clip, &faces[..1], w, h, RasterOptions::default()).unwrap();
        let b = rasterize(&clip, &faces[1..], w, h, RasterOptions::default()).unwrap();
        for i in 0..w * h {
            let n = (a.tri[i] != 0) as u32 + (b.tri[i] != 0) as u32;
            assert!(n <= 1, "pixel {i} covered twice");
            assert_eq!(n == 1, r.tri[i] != 0, "pixel {i}");
        }
    }

    #[test]
    fn guard_band_clipping_draws_huge_triangles() {
        // Vertices a million NDC units (8 million pixels) off-screen, beyond the guard band
        // (formerly rejected): the triangle covers the whole screen and the barycentrics
        // reproduce the pixel up to their f32 precision (b·1e6 ≈ 0.03 NDC, a quarter pixel).
        let clip = [Vec4::new(-1e6, -1e6, 0.0, 1.0), Vec4::new(1e6, -1e6, 0.0, 1.0), Vec4::new(0.0, 1e6, 0.0, 1.0)];
        let r = rasterize(&clip, &[[0, 1, 2]], 16, 16, RasterOptions::default()).unwrap();
        assert!(r.tri.iter().all(|&t| t == 1));
        for i in 0..256 {
            let [b0, b1] = r.bary[i];
            let b = [b0, b1, 1.0 - b0 - b1];
            let x: f64 = (0..3).map(|k| clip[k].x as f64 * b[k] as f64).sum();
            let (px, _) = r.pixel_ndc(i % 16, i / 16);
            assert!((x - px as f64).abs() < 0.06, "{x} vs {px}");
        }
    }

    #[test]
    fn large_triangles_match_between_paths() {
        // A big triangle (tiled path) gives the same coverage as the same area split into
        // many small ones would at pixel centres: compare against a direct edge test.
        let clip =
            vec![Vec4::new(-0.9, -0.95, 0.0, 1.0), Vec4::new(0.97, -0.3, 0.0, 1.0), Vec4::new(-0.2, 0.99, 0.0, 1.0)];
        let r = rasterize(&clip, &[[0, 1, 2]], 200, 200, RasterOptions::default()).unwrap();
        let mut wrong = 0;
        for i in 0..200 * 200 {
            let (x, y) = r.pixel_ndc(i % 200, i / 200);
            let (b, _) = perspective_barycentrics([clip[0], clip[1], clip[2]], x, y);
            let inside = b.iter().all(|&v| v > 1e-4);
            let outside = b.iter().any(|&v| v < -1e-4);
            if (inside && r.tri[i] == 0) || (outside && r.tri[i] != 0) {
                wrong += 1;
            }
        }
        assert_eq!(wrong, 0);
    }

    #[test]
    fn bad_input_is_an_error() {
        let (clip, _) = quad_clip();
        assert!(matches!(
            rasterize(&clip, &[[0, 1, 9]], 8, 8, RasterOptions::default()),
            Err(RenderError::FaceIndex { face: 0, index: 9, .. })
        ));
        assert!(matches!(rasterize(&clip, &[], 0, 8, RasterOptions::default()), Err(RenderError::BadSize { .. })));
        let r = rasterize(&clip, &[[0, 1, 2]], 8, 8, RasterOptions::default()).unwrap();
        assert!(rasterize_backward(&clip, &[[0, 1, 2]], &r, &[[0.0; 2]; 3]).is_err());
    }
}
