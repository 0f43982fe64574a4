//! The prismatization hot loops, shared by the `f32` and `f64` entry points of
//! [`crate::prism`]: one strand at a time through structure-of-arrays scratch (frames per
//! point, vertex rows per side), so every stage is a straight loop over the strand's
//! points that the compiler vectorizes; blocks of strands go to rayon tasks, each with its
//! own scratch allocated once per block. On x86_64 with AVX2 the `f32` blocks run in a
//! function compiled for AVX2 (chosen at run time); the code is the same.
//!
//! Scratch layout: "rows" of `P` values, row `3e + axis` holding coordinate `axis` of side
//! `e` at every point, which transposes to the output's point-major order in 4×4 blocks.

use crate::prism_math::{frame_backward, Frames, Real, Reference, V3};
use crate::prism_mesh::RadiusOf;

/// The fixed parameters of one prismatization call.
pub(crate) struct Kernel<T> {
    pub p: usize,
    pub k: usize,
    pub center: V3<T>,
    /// `(cos θ_e, sin θ_e)`.
    pub trig: Vec<(T, T)>,
}

impl<T: Real> Kernel<T> {
    pub fn new(p: usize, k: usize, center: V3<T>) -> Self {
        let kf = k as f64;
        let trig = (0..k)
            .map(|e| {
                let th =
                    std::f64::consts::TAU * e as f64 / kf + std::f64::consts::FRAC_PI_2 + std::f64::consts::PI / kf;
                (T::from_f64(th.cos()), T::from_f64(th.sin()))
            })
            .collect();
        Self { p, k, center, trig }
    }

    /// Vertices per strand (side rings, then two caps for K ≥ 3).
    pub fn vps(&self) -> usize {
        self.p * self.k + if self.k >= 3 { 2 } else { 0 }
    }

    /// Is side quad `e` (between sides e and e+1) part of the mesh? (K = 2: only e = 1.)
    #[inline(always)]
    fn has_quad(&self, e: usize) -> bool {
        self.k >= 3 || e == 1
    }
}

/// Per-task scratch of the forward pass.
pub(crate) struct ForwardScratch<T> {
    frames: Frames<T>,
    /// Vertex rows, 3K × P.
    verts: Vec<T>,
    /// Each vertex's share of the twice-area normals of the quads on its own ring's side
    /// (`lower`: quads j..j+1 at vertex j) and on the previous ring's side (`upper`), 3K rows
    /// × P each; `lower` ends up holding the vertex normals.
    lower: Vec<T>,
    upper: Vec<T>,
}

impl<T: Real> ForwardScratch<T> {
    pub fn new(kern: &Kernel<T>) -> Self {
        let (p, k) = (kern.p, kern.k);
        Self {
            frames: Frames::new(p),
            verts: vec![T::ZERO; 3 * k * p],
            lower: vec![T::ZERO; 3 * k * p],
            upper: vec![T::ZERO; 3 * k * p],
        }
    }
}

/// Forward pass of strands `first..first + n` (`pts`: their points; `out_v`, `out_n`: their
/// vertices and normals). Normals are skipped when `out_n` is `None`.
#[inline(always)]
pub(crate) fn forward_block<T: Real>(
    kern: &Kernel<T>,
    radius: RadiusOf<T>,
    first: usize,
    pts: &[V3<T>],
    out_v: &mut [V3<T>],
    mut out_n: Option<&mut [V3<T>]>,
) {
    let (p, vps) = (kern.p, kern.vps());
    let mut sc = ForwardScratch::new(kern);
    for (i, (strand, v)) in pts.chunks_exact(p).zip(out_v.chunks_exact_mut(vps)).enumerate() {
        let n = out_n.as_deref_mut().map(|n| &mut n[i * vps..(i + 1) * vps]);
        forward_strand(kern, radius.of(first + i), strand, &mut sc, v, n);
    }
}

#[inline(always)]
fn vrow<T>(buf: &[T], e: usize, p: usize) -> [&[T]; 3] {
    [row(buf, 3 * e, p), row(buf, 3 * e + 1, p), row(buf, 3 * e + 2, p)]
}

#[inline(always)]
fn row<T>(buf: &[T], r: usize, len: usize) -> &[T] {
    &buf[r * len..(r + 1) * len]
}

#[inline(always)]
fn forward_strand<T: Real>(
    kern: &Kernel<T>,
    w: T,
    pts: &[V3<T>],
    sc: &mut ForwardScratch<T>,
    out_v: &mut [V3<T>],
    out_n: Option<&mut [V3<T>]>,
) {
    let (p, k) = (kern.p, kern.k);
    let f = &mut sc.frames;
    f.compute(pts, Reference::FromCenter(kern.center));
    // Vertex rows: v[j,e] = p_j + cos θ_e·w n_j + sin θ_e·w b_j with b = u × n.
    let f = &sc.frames;
    chunked(p, |j, wide| match wide {
        true => vertex_chunk::<T, CHUNK>(kern, f, w, j, &mut sc.verts),
        false => vertex_chunk::<T, 1>(kern, f, w, j, &mut sc.verts),
    });
    T::interleave_rows(&sc.verts, 3 * k, p, flat_mut(&mut out_v[..p * k]));
    if k >= 3 {
        out_v[p * k] = pts[0];
        out_v[p * k + 1] = pts[p - 1];
    }
    if let Some(out_n) = out_n {
        strand_normals(kern, pts, sc, out_n);
    }
}

/// Area-weighted vertex normals of one strand from the vertex rows in `sc.verts`.
///
/// Quad (j, e) has corners A = v[j,e], B = v[j,e+1], C = v[j+1,e], D = v[j+1,e+1] and
/// triangles T1 = (B − A) × (C − A), T2 = (D − B) × (C − B) (twice-area normals), whose sum
/// is the quad's S = (D − A) × (C − B). Each vertex sums the triangles it belongs to:
/// A gets T1, B and C get S, D gets T2, so
/// `n[j,e] = T1(j,e) + S(j,e−1)` (its own ring's quads, `lower`) `+ S(j−1,e) + T2(j−1,e−1)`
/// (the previous ring's, `upper`), plus the cap fans at the two end rings.
#[inline(always)]
fn strand_normals<T: Real>(kern: &Kernel<T>, pts: &[V3<T>], sc: &mut ForwardScratch<T>, out_n: &mut [V3<T>]) {
    let (p, k) = (kern.p, kern.k);
    chunked(p - 1, |j, wide| match wide {
        true => quad_chunk::<T, CHUNK>(kern, &sc.verts, j, &mut sc.lower, &mut sc.upper),
        false => quad_chunk::<T, 1>(kern, &sc.verts, j, &mut sc.lower, &mut sc.upper),
    });
    // Ends: the last ring has no quads above it, the first none below; the caps go there.
    let (mut c0n, mut c1n) = (V3::zero(), V3::zero());
    let last = p - 1;
    let at =
        |buf: &[T], j: usize, e: usize| V3::new(buf[3 * e * p + j], buf[(3 * e + 1) * p + j], buf[(3 * e + 2) * p + j]);
    let set = |buf: &mut [T], j: usize, e: usize, n: V3<T>| {
        buf[3 * e * p + j] = n.x;
        buf[(3 * e + 1) * p + j] = n.y;
        buf[(3 * e + 2) * p + j] = n.z;
    };
    for e in 0..k {
        set(&mut sc.lower, last, e, V3::zero());
        set(&mut sc.upper, 0, e, V3::zero());
    }
    // Caps: fans (C0, v[0,e+1], v[0,e]) and (C1, v[last,e], v[last,e+1]).
    if k >= 3 {
        let (c0, c1) = (pts[0], pts[last]);
        for e in 0..k {
            let e1 = (e + 1) % k;
            let n0 = (at(&sc.verts, 0, e1) - c0).cross(at(&sc.verts, 0, e) - c0);
            let n1 = (at(&sc.verts, last, e) - c1).cross(at(&sc.verts, last, e1) - c1);
            c0n += n0;
            c1n += n1;
            for ee in [e, e1] {
                let sum = at(&sc.upper, 0, ee) + n0;
                set(&mut sc.upper, 0, ee, sum);
                let sum = at(&sc.lower, last, ee) + n1;
                set(&mut sc.lower, last, ee, sum);
            }
        }
    }
    for e in 0..k {
        let (nx, rest) = sc.lower[3 * e * p..3 * (e + 1) * p].split_at_mut(p);
        let (ny, nz) = rest.split_at_mut(p);
        let [ux, uy, uz] = vrow(&sc.upper, e, p);
        add_normalize_rows(nx, ny, nz, ux, uy, uz);
    }
    T::interleave_rows(&sc.lower, 3 * k, p, flat_mut(&mut out_n[..p * k]));
    if k >= 3 {
        out_n[p * k] = c0n.normalize_or_zero();
        out_n[p * k + 1] = c1n.normalize_or_zero();
    }
}

/// Points per chunk of the chunked passes (one AVX register of `f32`).
const CHUNK: usize = 8;

/// Runs a pass over `0..len` in chunks of [`CHUNK`]: `f(j, true)` covers j..j+CHUNK, and
/// the last chunk is moved back to end at `len` (redoing a few indices, which is harmless
/// for passes that write rather than accumulate), so there is no scalar tail; below one
/// chunk, `f(j, false)` for every single j.
#[inline(always)]
fn chunked(len: usize, mut f: impl FnMut(usize, bool)) {
    if len >= CHUNK {
        let mut j = 0;
        while j < len {
            f(j.min(len - CHUNK), true);
            j += CHUNK;
        }
    } else {
        (0..len).for_each(|j| f(j, false));
    }
}

/// `N` points' worth of one coordinate triple, in local arrays (vector registers).
#[derive(Clone, Copy)]
struct Pack3<T, const N: usize> {
    x: [T; N],
    y: [T; N],
    z: [T; N],
}

impl<T: Real, const N: usize> Pack3<T, N> {
    #[inline(always)]
    fn zero() -> Self {
        Self { x: [T::ZERO; N], y: [T::ZERO; N], z: [T::ZERO; N] }
    }
    /// Points j..j+N of side `e` from rows `3e + axis` of `p` values.
    ///
    /// # Safety
    /// `j + N ≤ p` and `rows.len() ≥ 3(e + 1)·p` (checked once per chunk by the caller, so
    /// the chunk's dozens of loads and stores carry no bounds checks of their own).
    #[inline(always)]
    unsafe fn load(rows: &[T], p: usize, e: usize, j: usize) -> Self {
        // SAFETY: in bounds by the contract above; [T; N] has T's alignment, read unaligned.
        let r = |a: usize| unsafe { std::ptr::read_unaligned(rows.as_ptr().add((3 * e + a) * p + j) as *const [T; N]) };
        Self { x: r(0), y: r(1), z: r(2) }
    }
    /// # Safety
    /// As for [`load`](Self::load).
    #[inline(always)]
    unsafe fn store(&self, rows: &mut [T], p: usize, e: usize, j: usize) {
        let base = rows.as_mut_ptr();
        for (a, v) in [self.x, self.y, self.z].into_iter().enumerate() {
            // SAFETY: in bounds by the contract above.
            unsafe { std::ptr::write_unaligned(base.add((3 * e + a) * p + j) as *mut [T; N], v) };
        }
    }
    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(T, T) -> T) -> Self {
        let mut r = self;
        for l in 0..N {
            (r.x[l], r.y[l], r.z[l]) = (f(self.x[l], o.x[l]), f(self.y[l], o.y[l]), f(self.z[l], o.z[l]));
        }
        r
    }
    #[inline(always)]
    fn scale(self, c: T) -> Self {
        self.zip(self, |a, _| a * c)
    }
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        self.zip(o, |a, b| a + b)
    }
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        self.zip(o, |a, b| a - b)
    }
    #[inline(always)]
    fn cross(self, o: Self) -> Self {
        let mut r = self;
        for l in 0..N {
            let c = V3::new(self.x[l], self.y[l], self.z[l]).cross(V3::new(o.x[l], o.y[l], o.z[l]));
            (r.x[l], r.y[l], r.z[l]) = (c.x, c.y, c.z);
        }
        r
    }
}

/// Vertex rows of every side at points j..j+N, from the frame rows in registers.
#[inline(always)]
fn vertex_chunk<T: Real, const N: usize>(kern: &Kernel<T>, f: &Frames<T>, w: T, j: usize, verts: &mut [T]) {
    let p = kern.p;
    let at = |x: &[T], y: &[T], z: &[T]| -> Pack3<T, N> {
        let r = |v: &[T]| -> [T; N] { v[j..j + N].try_into().unwrap() };
        Pack3 { x: r(x), y: r(y), z: r(z) }
    };
    let pos = at(&f.px, &f.py, &f.pz);
    let n = at(&f.nx, &f.ny, &f.nz);
    let wb = at(&f.ux, &f.uy, &f.uz).cross(n).scale(w);
    let wn = n.scale(w);
    assert!(j + N <= p && verts.len() >= 3 * kern.k * p);
    for (e, &(co, si)) in kern.trig.iter().enumerate() {
        let v = pos.add(wn.scale(co)).add(wb.scale(si));
        // SAFETY: e < K and j + N ≤ p, checked above.
        unsafe { v.store(verts, p, e, j) };
    }
}

/// Twice-area normals `(T1, S, T2)` of quad strip `e` at rows j..j+N (zero where the mesh
/// has no such quad).
///
/// # Safety
/// `j + N < p` and `verts.len() ≥ 3K·p`.
#[inline(always)]
unsafe fn quad_pack<T: Real, const N: usize>(kern: &Kernel<T>, verts: &[T], e: usize, j: usize) -> [Pack3<T, N>; 3] {
    if !kern.has_quad(e) {
        return [Pack3::zero(); 3];
    }
    let (p, e1) = (kern.p, (e + 1) % kern.k);
    // SAFETY: rows j..j+N+1 of sides e, e1 < K exist by the contract.
    let (a, b, c, d) = unsafe {
        (
            Pack3::<T, N>::load(verts, p, e, j),
            Pack3::load(verts, p, e1, j),
            Pack3::load(verts, p, e, j + 1),
            Pack3::load(verts, p, e1, j + 1),
        )
    };
    let t1 = b.sub(a).cross(c.sub(a));
    let s = d.sub(a).cross(c.sub(b));
    [t1, s, s.sub(t1)]
}

/// `lower` at rows j..j+N and `upper` at rows j+1..j+N+1 for every side (see
/// [`strand_normals`]). Each quad is computed once: quad 0 is kept for side 0, which is
/// written last (it needs quad K − 1).
#[inline(always)]
fn quad_chunk<T: Real, const N: usize>(kern: &Kernel<T>, verts: &[T], j: usize, lower: &mut [T], upper: &mut [T]) {
    let (p, k) = (kern.p, kern.k);
    let n = 3 * k * p;
    assert!(j + N < p && verts.len() >= n && lower.len() >= n && upper.len() >= n);
    // SAFETY: the assertion above is the contract of quad_pack, load and store for every
    // side e < K at rows j..j+N+1.
    unsafe {
        let first = quad_pack::<T, N>(kern, verts, 0, j);
        let [_, mut s_prev, mut t2_prev] = first;
        for e in 1..k {
            let [t1, s, t2] = quad_pack::<T, N>(kern, verts, e, j);
            t1.add(s_prev).store(lower, p, e, j);
            s.add(t2_prev).store(upper, p, e, j + 1);
            (s_prev, t2_prev) = (s, t2);
        }
        let [t1, s, _] = first;
        t1.add(s_prev).store(lower, p, 0, j);
        s.add(t2_prev).store(upper, p, 0, j + 1);
    }
}

/// Per-task scratch of the backward pass.
pub(crate) struct BackwardScratch<T> {
    frames: Frames<T>,
    /// dL/dv rows, 3K × P.
    grad: Vec<T>,
    /// Σ_e g, Σ_e cos θ_e g, Σ_e sin θ_e g: 9 rows.
    sums: Vec<T>,
    /// dL/dd per point (3 rows), the point's own terms (3 rows), radius terms (1 row).
    work: Vec<T>,
}

impl<T: Real> BackwardScratch<T> {
    pub fn new(kern: &Kernel<T>) -> Self {
        let (p, k) = (kern.p, kern.k);
        Self {
            frames: Frames::new(p),
            grad: vec![T::ZERO; 3 * k * p],
            sums: vec![T::ZERO; 9 * p],
            work: vec![T::ZERO; 7 * p],
        }
    }
}

/// Backward pass of strands `first..first + n`: `g` their dL/dvertices, `gp` their
/// dL/dpoints (overwritten), `gw` their dL/dradius (overwritten).
#[inline(always)]
pub(crate) fn backward_block<T: Real>(
    kern: &Kernel<T>,
    radius: RadiusOf<T>,
    first: usize,
    pts: &[V3<T>],
    g: &[V3<T>],
    gp: &mut [V3<T>],
    gw: &mut [T],
) {
    let (p, vps) = (kern.p, kern.vps());
    let mut sc = BackwardScratch::new(kern);
    for (i, ((strand, gp), gw)) in pts.chunks_exact(p).zip(gp.chunks_exact_mut(p)).zip(gw.iter_mut()).enumerate() {
        *gw = backward_strand(kern, radius.of(first + i), strand, &g[i * vps..(i + 1) * vps], &mut sc, gp);
    }
}

#[inline(always)]
fn backward_strand<T: Real>(
    kern: &Kernel<T>,
    w: T,
    pts: &[V3<T>],
    g: &[V3<T>],
    sc: &mut BackwardScratch<T>,
    gp: &mut [V3<T>],
) -> T {
    let (p, k) = (kern.p, kern.k);
    sc.frames.compute(pts, Reference::FromCenter(kern.center));
    T::deinterleave_rows(flat(&g[..p * k]), 3 * k, p, &mut sc.grad);
    // Ring sums: s0 (rows 0–2), sc (3–5), ss (6–8).
    chunked(p, |j, wide| match wide {
        true => ring_sums_chunk::<T, CHUNK>(kern, &sc.grad, j, &mut sc.sums),
        false => ring_sums_chunk::<T, 1>(kern, &sc.grad, j, &mut sc.sums),
    });
    // Per point: v = p + w (cos θ n + sin θ b), b = u × n, n and u from the frame.
    {
        let f = &sc.frames;
        let s = |r: usize| row(&sc.sums, r, p);
        let (s0x, s0y, s0z, scx, scy, scz, ssx, ssy, ssz) = (s(0), s(1), s(2), s(3), s(4), s(5), s(6), s(7), s(8));
        let (gd, rest) = sc.work.split_at_mut(3 * p);
        let (gdx, gd) = gd.split_at_mut(p);
        let (gdy, gdz) = gd.split_at_mut(p);
        let (own, gwt) = rest.split_at_mut(3 * p);
        let (ox, own) = own.split_at_mut(p);
        let (oy, oz) = own.split_at_mut(p);
        point_backward(f, w, [s0x, s0y, s0z, scx, scy, scz, ssx, ssy, ssz], gdx, gdy, gdz, ox, oy, oz, gwt);
    }
    // d_j = p_{j+1} − p_j for j < P−1; the last point reuses d_{P−2}: dL/dd moves into the
    // point rows, which then go out point-major.
    let (gd, rest) = sc.work.split_at_mut(3 * p);
    let (own, gwt) = rest.split_at_mut(3 * p);
    let (ox, own) = own.split_at_mut(p);
    let (oy, oz) = own.split_at_mut(p);
    segment_scatter(ox, &gd[..p]);
    segment_scatter(oy, &gd[p..2 * p]);
    segment_scatter(oz, &gd[2 * p..]);
    for (((out, &x), &y), &z) in gp[..p].iter_mut().zip(&*ox).zip(&*oy).zip(&*oz) {
        *out = V3::new(x, y, z);
    }
    if k >= 3 {
        gp[0] += g[p * k];
        gp[p - 1] += g[p * k + 1];
    }
    sum_lanes(gwt)
}

/// Adds dL/dd (`gd`, one coordinate row) into the point row `own`: `d_j = p_{j+1} − p_j`
/// gives `+gd_j` to point j+1 and `−gd_j` to point j; the last point's `d` is `d_{P−2}`,
/// so its `gd` goes to points P−1 (+) and P−2 (−). The same sums, in the same order, as
/// adding segment by segment from the root, as a loop without a carried dependence.
#[inline(always)]
fn segment_scatter<T: Real>(own: &mut [T], gd: &[T]) {
    let p = own.len();
    let gd = &gd[..p];
    own[0] -= gd[0];
    for ((o, &prev), &cur) in own[1..p - 1].iter_mut().zip(&gd[..p - 2]).zip(&gd[1..p - 1]) {
        *o = *o + prev - cur;
    }
    own[p - 2] -= gd[p - 1];
    own[p - 1] = own[p - 1] + gd[p - 2] + gd[p - 1];
}

/// Sum of `v` in eight interleaved partial sums (a fixed order: deterministic, and not a
/// serial chain of dependent additions).
#[inline(always)]
fn sum_lanes<T: Real>(v: &[T]) -> T {
    let mut acc = [T::ZERO; 8];
    let mut chunks = v.chunks_exact(8);
    for c in &mut chunks {
        for (a, &x) in acc.iter_mut().zip(c) {
            *a += x;
        }
    }
    for (a, &x) in acc.iter_mut().zip(chunks.remainder()) {
        *a += x;
    }
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]))
}

// The loops below are separate functions so that every output slice is its own `&mut`
// parameter: after inlining, the compiler still knows they do not alias and vectorizes
// without run-time overlap checks (which it otherwise hoists over the whole strand, where
// the rows of one buffer do interleave, and then always takes the scalar path).

/// `n = normalize(n + u)` row by row (the two halves of each vertex normal).
#[inline(always)]
fn add_normalize_rows<T: Real>(nx: &mut [T], ny: &mut [T], nz: &mut [T], ux: &[T], uy: &[T], uz: &[T]) {
    let p = nx.len();
    let (ny, nz, ux, uy, uz) = (&mut ny[..p], &mut nz[..p], &ux[..p], &uy[..p], &uz[..p]);
    for j in 0..p {
        let n = (V3::new(nx[j], ny[j], nz[j]) + V3::new(ux[j], uy[j], uz[j])).normalize_or_zero();
        (nx[j], ny[j], nz[j]) = (n.x, n.y, n.z);
    }
}

/// Ring sums `Σ_e g_e`, `Σ_e cos θ_e g_e`, `Σ_e sin θ_e g_e` of the dL/dv rows at points
/// j..j+N, accumulated in registers over the sides and written once.
#[inline(always)]
fn ring_sums_chunk<T: Real, const N: usize>(kern: &Kernel<T>, grad: &[T], j: usize, sums: &mut [T]) {
    let (p, k) = (kern.p, kern.k);
    assert!(j + N <= p && grad.len() >= 3 * k * p && sums.len() >= 9 * p);
    // SAFETY: the assertion is the contract of `load` (sides e < K) and `store` (rows 0–8).
    unsafe {
        let (co, si) = kern.trig[0];
        let g = Pack3::<T, N>::load(grad, p, 0, j);
        let (mut s0, mut sc, mut ss) = (g, g.scale(co), g.scale(si));
        for (e, &(co, si)) in kern.trig.iter().enumerate().skip(1) {
            let g = Pack3::load(grad, p, e, j);
            (s0, sc, ss) = (s0.add(g), sc.add(g.scale(co)), ss.add(g.scale(si)));
        }
        s0.store(sums, p, 0, j);
        sc.store(sums, p, 1, j);
        ss.store(sums, p, 2, j);
    }
}

/// Per point: v = p + w (cos θ n + sin θ b), b = u × n, n and u from the frame; writes
/// dL/dd (`gd*`), the point's own terms (`o*`: Σg + dL/dr) and the radius terms (`gwt`).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn point_backward<T: Real>(
    f: &Frames<T>,
    w: T,
    sums: [&[T]; 9],
    gdx: &mut [T],
    gdy: &mut [T],
    gdz: &mut [T],
    ox: &mut [T],
    oy: &mut [T],
    oz: &mut [T],
    gwt: &mut [T],
) {
    let p = f.len();
    let f = f.rows();
    let [s0x, s0y, s0z, scx, scy, scz, ssx, ssy, ssz] = sums.map(|s| &s[..p]);
    let (gdx, gdy, gdz, ox, oy, oz, gwt) =
        (&mut gdx[..p], &mut gdy[..p], &mut gdz[..p], &mut ox[..p], &mut oy[..p], &mut oz[..p], &mut gwt[..p]);
    for j in 0..p {
        let fr = f.get(j);
        let b = fr.u.cross(fr.n);
        let sum_c = V3::new(scx[j], scy[j], scz[j]);
        let sum_s = V3::new(ssx[j], ssy[j], ssz[j]);
        gwt[j] = fr.n.dot(sum_c) + b.dot(sum_s);
        let g_b = sum_s * w;
        let g_u = fr.n.cross(g_b);
        let g_n = sum_c * w + g_b.cross(fr.u);
        let (g_d, g_r) = frame_backward(&fr, g_n, g_u);
        (gdx[j], gdy[j], gdz[j]) = (g_d.x, g_d.y, g_d.z);
        // r = p_j − c.
        (ox[j], oy[j], oz[j]) = (s0x[j] + g_r.x, s0y[j] + g_r.y, s0z[j] + g_r.z);
    }
}

#[inline(always)]
fn flat<T>(v: &[V3<T>]) -> &[T] {
    // SAFETY: V3<T> is #[repr(C)] of three T with no padding.
    unsafe { std::slice::from_raw_parts(v.as_ptr() as *const T, v.len() * 3) }
}

#[inline(always)]
fn flat_mut<T>(v: &mut [V3<T>]) -> &mut [T] {
    // SAFETY: as in `flat`; the borrow is carried over.
    unsafe { std::slice::from_raw_parts_mut(v.as_mut_ptr() as *mut T, v.len() * 3) }
}

/// [`forward_block`] in `f32`, in an AVX2 build of the same code where the CPU has it.
pub(crate) fn forward_block_f32(
    kern: &Kernel<f32>,
    radius: RadiusOf<f32>,
    first: usize,
    pts: &[V3<f32>],
    out_v: &mut [V3<f32>],
    out_n: Option<&mut [V3<f32>]>,
) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        #[target_feature(enable = "avx2")]
        unsafe fn avx2(
            kern: &Kernel<f32>,
            radius: RadiusOf<f32>,
            first: usize,
            pts: &[V3<f32>],
            out_v: &mut [V3<f32>],
            out_n: Option<&mut [V3<f32>]>,
        ) {
            forward_block(kern, radius, first, pts, out_v, out_n)
        }
        // SAFETY: the CPU supports AVX2 (checked above).
        unsafe { avx2(kern, radius, first, pts, out_v, out_n) };
        return;
    }
    forward_block(kern, radius, first, pts, out_v, out_n)
}

/// [`backward_block`] in `f32`, in an AVX2 build of the same code where the CPU has it.
pub(crate) fn backward_block_f32(
    kern: &Kernel<f32>,
    radius: RadiusOf<f32>,
    first: usize,
    pts: &[V3<f32>],
    g: &[V3<f32>],
    gp: &mut [V3<f32>],
    gw: &mut [f32],
) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        #[target_feature(enable = "avx2")]
        unsafe fn avx2(
            kern: &Kernel<f32>,
            radius: RadiusOf<f32>,
            first: usize,
            pts: &[V3<f32>],
            g: &[V3<f32>],
            gp: &mut [V3<f32>],
            gw: &mut [f32],
        ) {
            backward_block(kern, radius, first, pts, g, gp, gw)
        }
        // SAFETY: the CPU supports AVX2 (checked above).
        unsafe { avx2(kern, radius, first, pts, g, gp, gw) };
        return;
    }
    backward_block(kern, radius, first, pts, g, gp, gw)
}

#[cfg(test)]
mod tests {
    use crate::prism::{prism_backward_into, prismatize_into, PrismConfig, Radius, StrandMesh};
    use crate::prism_bench::{synthetic_groom, SYNTHETIC_CENTER};
    use glam::Vec3;

    /// The fused normal pass (chunks of 8 quad rows, the last chunk moved back; single rows
    /// for short strands) gives the mesh's own area-weighted vertex normals, for every K
    /// and for strands shorter than, equal to and longer than a chunk.
    #[test]
    fn normals_are_the_meshs_area_weighted_normals() {
        for sides in [2, 3, 4, 5, 8] {
            for points in [2, 3, 8, 9, 10, 17, 100] {
                let hair = synthetic_groom(5, points, 7);
                let cfg = PrismConfig { sides, center: SYNTHETIC_CENTER };
                let mut mesh = StrandMesh::new();
                prismatize_into(hair.points(), points, Radius::Uniform(0.002), &cfg, &mut mesh).unwrap();
                let want = mesh.to_trimesh().vertex_normals();
                for (i, (a, b)) in mesh.normals().iter().zip(&want).enumerate() {
                    assert!((*a - *b).length() < 2e-5, "K={sides} P={points} vertex {i}: {a} vs {b}");
                }
            }
        }
    }

    /// Strands are split into fixed blocks, so the thread count cannot change a bit of the
    /// output, forward or backward.
    #[test]
    fn results_do_not_depend_on_the_thread_count() {
        let (strands, points) = (200, 100);
        let hair = synthetic_groom(strands, points, 3);
        let cfg = PrismConfig { sides: 4, center: SYNTHETIC_CENTER };
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                let mut mesh = StrandMesh::new();
                prismatize_into(hair.points(), points, Radius::Uniform(0.001), &cfg, &mut mesh).unwrap();
                let g: Vec<Vec3> =
                    (0..mesh.positions().len()).map(|i| Vec3::new((i % 7) as f32 - 3.0, 1.0, (i % 5) as f32)).collect();
                let mut gp = vec![Vec3::ZERO; hair.num_points()];
                let mut gw = vec![0.0f32; strands];
                prism_backward_into(hair.points(), points, Radius::Uniform(0.001), &cfg, &g, &mut gp, &mut gw).unwrap();
                let bits = |v: &[Vec3]| v.iter().flat_map(|q| q.to_array().map(f32::to_bits)).collect::<Vec<u32>>();
                (
                    bits(mesh.positions()),
                    bits(mesh.normals()),
                    bits(&gp),
                    gw.iter().map(|w| w.to_bits()).collect::<Vec<_>>(),
                )
            })
        };
        assert!(run(1) == run(2), "outputs differ between 1 and 2 threads");
    }
}
