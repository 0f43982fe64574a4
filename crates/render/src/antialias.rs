//! `antialias`: analytic silhouette antialiasing in the manner of nvdiffrast, and its
//! backward, which is where gradients with respect to vertex positions at occlusion edges
//! come from (rasterised coverage by itself is piecewise constant).
//!
//! For every pair of horizontally or vertically adjacent pixels whose triangle ids differ,
//! the nearer pixel's triangle T (or the only covered one) is tested: the segment between
//! the two pixel centres leaves T through one of its edges; if that edge is a silhouette
//! edge (no neighbouring triangle across it, or the neighbour faces the other way on screen),
//! the crossing position s ∈ (0, 1) along the segment, measured from the front pixel,
//! gives a 1-D coverage: when s > ½, T covers the fraction s − ½ of the other pixel, which
//! is blended toward the front pixel's colour; when s < ½, the front pixel is uncovered by
//! ½ − s and is blended toward the other pixel's colour. Blends are added to the input
//! colours (each computed from the input, not from other blends), so the result does not
//! depend on the order pairs are visited in. Since s is a smooth function of the edge's
//! projected end points, the output is differentiable in the vertex positions.
//!
//! Contract (nvdiffrast's `antialias`): input: per-pixel colours (any channel count, as
//! interpolate produces them on the same raster), the raster, the clip positions, the
//! faces and their [`Topology`]. Output: colours with silhouette pixels blended, and the
//! blends ([`AaEvent`]) for the backward. Differentiable in the colours (linear) and in the
//! clip positions of silhouette-edge end points ([`antialias_backward`]); triangle ids are
//! constants, and a blend that appears or vanishes as a neighbour turns edge-on is a jump
//! (no gradient). Triangles clipped at the near plane get no blends.

use crate::raster::{check_len, Raster};
use crate::RenderError;
use glam::{Vec2, Vec4};
use rayon::prelude::*;

/// Marks "no neighbour across this edge".
pub const NO_NEIGHBOUR: u32 = u32::MAX;

/// Triangle adjacency: for triangle t and edge e (from vertex e to vertex e + 1), the
/// triangle across it. Built once per face list (it depends only on the indices), like
/// nvdiffrast's topology hash. Edges shared by more than two triangles count as open.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Topology {
    pub neighbours: Vec<[u32; 3]>,
}

impl Topology {
    /// Builds the adjacency of `faces` (sorting the 3F directed edges by their vertex pair).
    pub fn new(faces: &[[u32; 3]]) -> Self {
        let mut edges: Vec<(u64, u32)> = faces
            .par_iter()
            .enumerate()
            .flat_map_iter(|(t, f)| {
                (0..3).map(move |e| {
                    let (a, b) = (f[e], f[(e + 1) % 3]);
                    (((a.min(b) as u64) << 32) | a.max(b) as u64, (t * 3 + e) as u32)
                })
            })
            .collect();
        edges.par_sort_unstable();
        let mut neighbours = vec![[NO_NEIGHBOUR; 3]; faces.len()];
        let mut i = 0;
        while i < edges.len() {
            let mut j = i + 1;
            while j < edges.len() && edges[j].0 == edges[i].0 {
                j += 1;
            }
            if j - i == 2 {
                let (x, y) = (edges[i].1, edges[i + 1].1);
                neighbours[(x / 3) as usize][(x % 3) as usize] = y / 3;
                neighbours[(y / 3) as usize][(y % 3) as usize] = x / 3;
            }
            i = j;
        }
        Self { neighbours }
    }
}

/// One blend found by [`antialias`] (kept for the backward pass).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AaEvent {
    /// Pixel whose colour changes.
    pub target: u32,
    /// Pixel whose colour it is blended toward.
    pub source: u32,
    /// Pixel holding the front triangle, and the other pixel of the pair.
    pub front: u32,
    pub other: u32,
    /// The front triangle and the index of its silhouette edge (vertex e → e + 1).
    pub tri: u32,
    pub edge: u8,
    /// Blend weight in [0, ½].
    pub alpha: f32,
}

/// Result of [`antialias`].
#[derive(Clone, Debug)]
pub struct Antialiased {
    /// Antialiased colours, same layout as the input.
    pub color: Vec<f32>,
    /// The blends applied (pass to [`antialias_backward`]).
    pub events: Vec<AaEvent>,
}

/// Gradients returned by [`antialias_backward`].
#[derive(Clone, Debug)]
pub struct AntialiasGrad {
    /// dL/dcolor (input colours).
    pub color: Vec<f32>,
    /// dL/dclip per vertex (from silhouette edges only).
    pub clip: Vec<Vec4>,
}

#[inline]
fn screen(c: Vec4, w: f32, h: f32) -> Vec2 {
    Vec2::new((c.x / c.w * 0.5 + 0.5) * w, (0.5 - 0.5 * c.y / c.w) * h)
}

#[inline]
fn edge_fn(a: Vec2, b: Vec2, p: Vec2) -> f32 {
    (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x)
}

/// Signed screen area (×2) of triangle t, `None` when a vertex is behind the eye.
fn facing(clip: &[Vec4], f: [u32; 3], w: f32, h: f32) -> Option<f32> {
    let c = f.map(|i| clip[i as usize]);
    if c.iter().any(|v| v.w.is_nan() || v.w <= 0.0) {
        return None;
    }
    let s = c.map(|v| screen(v, w, h));
    Some(edge_fn(s[0], s[1], s[2]))
}

struct Ctx<'a> {
    raster: &'a Raster,
    clip: &'a [Vec4],
    faces: &'a [[u32; 3]],
    topo: &'a Topology,
}

fn pixel_center(i: usize, w: usize) -> Vec2 {
    Vec2::new((i % w) as f32 + 0.5, (i / w) as f32 + 0.5)
}

fn pair_event(ctx: &Ctx, p: usize, q: usize) -> Option<AaEvent> {
    let r = ctx.raster;
    let (tp, tq) = (r.tri[p], r.tri[q]);
    if tp == tq {
        return None;
    }
    let (front, other) = if tp == 0 {
        (q, p)
    } else if tq == 0 || r.depth[p] <= r.depth[q] {
        (p, q)
    } else {
        (q, p)
    };
    let t = r.tri[front] as usize - 1;
    let f = ctx.faces[t];
    // A triangle the rasteriser clipped at the near plane ends on screen where it meets the
    // plane, not at a mesh edge, and its projected vertices may be behind the eye: no blend.
    if f.iter().any(|&i| {
        let c = ctx.clip[i as usize];
        !(c.w > 0.0 && c.z >= -c.w)
    }) {
        return None;
    }
    let (w, h) = (r.width as f32, r.height as f32);
    let s = f.map(|i| screen(ctx.clip[i as usize], w, h));
    let area = edge_fn(s[0], s[1], s[2]);
    if area == 0.0 || !area.is_finite() {
        return None;
    }
    let (pf, po) = (pixel_center(front, r.width), pixel_center(other, r.width));
    let sg = area.signum();
    let mut best: Option<(f32, usize)> = None;
    for e in 0..3 {
        let (a, b) = (s[e], s[(e + 1) % 3]);
        let (ef, eo) = (sg * edge_fn(a, b, pf), sg * edge_fn(a, b, po));
        if eo < 0.0 && ef > 0.0 {
            let te = ef / (ef - eo);
            if best.is_none_or(|(bt, _)| te < bt) {
                best = Some((te, e));
            }
        }
    }
    let (s_cross, e) = best?;
    let n = ctx.topo.neighbours[t][e];
    // The rasteriser recorded every triangle's orientation (0: rejected, e.g. behind the
    // near plane); an unrecorded raster (built by hand) falls back to projecting.
    let neighbour_facing = |n: usize| -> f32 {
        match r.facing.get(n) {
            // Recorded in y-up pixel space; `sg` is in y-down screen space: opposite signs.
            Some(&f) => -(f as f32),
            None => facing(ctx.clip, ctx.faces[n], w, h).map_or(0.0, f32::signum),
        }
    };
    let silhouette = n == NO_NEIGHBOUR || neighbour_facing(n as usize) != sg;
    if !silhouette {
        return None;
    }
    let (target, source, alpha) =
        if s_cross > 0.5 { (other, front, s_cross - 0.5) } else { (front, other, 0.5 - s_cross) };
    if alpha.is_nan() || alpha <= 0.0 {
        return None;
    }
    Some(AaEvent {
        target: target as u32,
        source: source as u32,
        front: front as u32,
        other: other as u32,
        tri: t as u32,
        edge: e as u8,
        alpha,
    })
}

/// Antialiases `color` (`channels` floats per pixel, as produced by
/// [`interpolate`](crate::interpolate::interpolate) on the same `raster`).
pub fn antialias(
    color: &[f32],
    channels: usize,
    raster: &Raster,
    clip: &[Vec4],
    faces: &[[u32; 3]],
    topo: &Topology,
) -> Result<Antialiased, RenderError> {
    crate::raster::validate_raster(raster, clip.len(), faces)?;
    check_len("color", raster.tri.len() * channels, color.len())?;
    check_len("topology", faces.len(), topo.neighbours.len())?;
    let ctx = Ctx { raster, clip, faces, topo };
    let (w, h) = (raster.width, raster.height);
    let events: Vec<AaEvent> = (0..h)
        .into_par_iter()
        .flat_map_iter(|row| {
            let ctx = &ctx;
            (0..w).flat_map(move |col| {
                let p = row * w + col;
                let right = (col + 1 < w).then(|| pair_event(ctx, p, p + 1)).flatten();
                let down = (row + 1 < h).then(|| pair_event(ctx, p, p + w)).flatten();
                right.into_iter().chain(down)
            })
        })
        .collect();
    let mut out = color.to_vec();
    for ev in &events {
        let (t, s) = (ev.target as usize * channels, ev.source as usize * channels);
        for c in 0..channels {
            out[t + c] += ev.alpha * (color[s + c] - color[t + c]);
        }
    }
    Ok(Antialiased { color: out, events })
}

/// Backward of [`antialias`]: dL/dout → dL/dcolor and dL/dclip (silhouette edges).
#[allow(clippy::too_many_arguments)]
pub fn antialias_backward(
    color: &[f32],
    channels: usize,
    raster: &Raster,
    clip: &[Vec4],
    faces: &[[u32; 3]],
    events: &[AaEvent],
    grad_out: &[f32],
) -> Result<AntialiasGrad, RenderError> {
    crate::raster::validate_raster(raster, clip.len(), faces)?;
    check_len("color", raster.tri.len() * channels, color.len())?;
    check_len("grad_out", color.len(), grad_out.len())?;
    let mut gc = grad_out.to_vec();
    let mut gclip = vec![Vec4::ZERO; clip.len()];
    let (w, h) = (raster.width as f32, raster.height as f32);
    for ev in events {
        if ev.tri as usize >= faces.len()
            || ev.target as usize >= raster.tri.len()
            || ev.source as usize >= raster.tri.len()
        {
            return Err(RenderError::Length {
                what: "antialias events (from another raster?)",
                expected: raster.tri.len(),
                found: ev.target as usize,
            });
        }
        let (t, s) = (ev.target as usize * channels, ev.source as usize * channels);
        let mut g_alpha = 0.0f32;
        for c in 0..channels {
            let g = grad_out[t + c];
            g_alpha += g * (color[s + c] - color[t + c]);
            gc[s + c] += ev.alpha * g;
            gc[t + c] -= ev.alpha * g;
        }
        if g_alpha == 0.0 {
            continue;
        }
        // alpha = s − ½ when the other pixel is blended, ½ − s when the front pixel is.
        let g_s = if ev.target == ev.other { g_alpha } else { -g_alpha };
        let f = faces[ev.tri as usize];
        let e = ev.edge as usize;
        let (ia, ib) = (f[e] as usize, f[(e + 1) % 3] as usize);
        let (ca, cb) = (clip[ia], clip[ib]);
        let (a, b) = (screen(ca, w, h), screen(cb, w, h));
        let (pf, po) = (pixel_center(ev.front as usize, raster.width), pixel_center(ev.other as usize, raster.width));
        // s = E_f / (E_f − E_o); the orientation sign cancels.
        let (ef, eo) = (edge_fn(a, b, pf), edge_fn(a, b, po));
        let d = ef - eo;
        if d == 0.0 {
            continue;
        }
        let (ds_def, ds_deo) = (-eo / (d * d), ef / (d * d));
        // ∂E(x)/∂a = (b.y − x.y, x.x − b.x); ∂E(x)/∂b = (x.y − a.y, a.x − x.x).
        let de_da = |x: Vec2| Vec2::new(b.y - x.y, x.x - b.x);
        let de_db = |x: Vec2| Vec2::new(x.y - a.y, a.x - x.x);
        let ga = g_s * (ds_def * de_da(pf) + ds_deo * de_da(po));
        let gb = g_s * (ds_def * de_db(pf) + ds_deo * de_db(po));
        gclip[ia] += screen_backward(ca, ga, w, h);
        gclip[ib] += screen_backward(cb, gb, w, h);
    }
    Ok(AntialiasGrad { color: gc, clip: gclip })
}

/// dL/dclip from dL/d(screen x, screen y) of one vertex.
#[inline]
fn screen_backward(c: Vec4, g: Vec2, w: f32, h: f32) -> Vec4 {
    let iw = 1.0 / c.w;
    let (kx, ky) = (0.5 * w, 0.5 * h);
    Vec4::new(g.x * kx * iw, -g.y * ky * iw, 0.0, -g.x * kx * c.x * iw * iw + g.y * ky * c.y * iw * iw)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn topology_of_a_tetrahedron_is_complete() {
        let faces = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
        let t = Topology::new(&faces);
        for (i, n) in t.neighbours.iter().enumerate() {
            for (e, &j) in n.iter().enumerate() {
                assert_ne!(j, NO_NEIGHBOUR);
                let (a, b) = (faces[i][e], faces[i][(e + 1) % 3]);
                let other = faces[j as usize];
                assert!(other.contains(&a) && other.contains(&b) && j as usize != i);
            }
        }
        let open = Topology::new(&faces[..1]);
        assert!(open.neighbours[0].iter().all(|&n| n == NO_NEIGHBOUR));
    }
}
