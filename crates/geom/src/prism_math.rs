//! Float-generic vector maths shared by the strand-mesh kernels ([`crate::prism`],
//! [`crate::quad_strip`]).
//!
//! The kernels are written once over [`Real`] so that the same code runs in `f32` (speed)
//! and in `f64` (finite-difference gradient checks). [`V3`] is a minimal 3-vector with the
//! same memory layout as `glam::Vec3` (for `f32`) and `glam::DVec3` (for `f64`), so flat
//! buffers can be reinterpreted without copying.

use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub, SubAssign};

/// The float types the kernels run in (`f32`, `f64`).
pub trait Real:
    Copy
    + PartialOrd
    + Send
    + Sync
    + std::fmt::Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + 'static
{
    const ZERO: Self;
    const ONE: Self;
    /// Squared lengths at or below this are treated as zero (a zero-length segment).
    const TINY_LEN2: Self;
    /// A cross product `r × u` of a unit `u` is used only when `‖r × u‖² > PARALLEL_EPS · ‖r‖²`
    /// (sine of the angle above `sqrt(PARALLEL_EPS)`); below that its direction is rounding
    /// noise in this precision and a fallback reference is used.
    const PARALLEL_EPS: Self;
    fn sqrt(self) -> Self;
    fn sin(self) -> Self;
    fn cos(self) -> Self;
    fn abs(self) -> Self;
    fn from_f64(v: f64) -> Self;
    fn to_f64(self) -> f64;

    /// Transposes `rows` rows of `p` values (`src[r·p + j]`) into point-major order
    /// (`dst[j·rows + r]`): structure-of-arrays scratch to interleaved output.
    #[inline(always)]
    fn interleave_rows(src: &[Self], rows: usize, p: usize, dst: &mut [Self]) {
        let (src, dst) = (&src[..rows * p], &mut dst[..rows * p]);
        for j in 0..p {
            for r in 0..rows {
                dst[j * rows + r] = src[r * p + j];
            }
        }
    }

    /// The inverse of [`interleave_rows`](Self::interleave_rows): `dst[r·p + j] = src[j·rows + r]`.
    #[inline(always)]
    fn deinterleave_rows(src: &[Self], rows: usize, p: usize, dst: &mut [Self]) {
        let (src, dst) = (&src[..rows * p], &mut dst[..rows * p]);
        for j in 0..p {
            for r in 0..rows {
                dst[r * p + j] = src[j * rows + r];
            }
        }
    }
}

macro_rules! impl_real {
    ($t:ty, $tiny:expr, $par:expr $(, $extra:item)*) => {
        impl Real for $t {
            const ZERO: Self = 0.0;
            const ONE: Self = 1.0;
            const TINY_LEN2: Self = $tiny;
            const PARALLEL_EPS: Self = $par;
            #[inline(always)]
            fn sqrt(self) -> Self {
                <$t>::sqrt(self)
            }
            #[inline(always)]
            fn sin(self) -> Self {
                <$t>::sin(self)
            }
            #[inline(always)]
            fn cos(self) -> Self {
                <$t>::cos(self)
            }
            #[inline(always)]
            fn abs(self) -> Self {
                <$t>::abs(self)
            }
            #[inline(always)]
            fn from_f64(v: f64) -> Self {
                v as $t
            }
            #[inline(always)]
            fn to_f64(self) -> f64 {
                self as f64
            }
            $($extra)*
        }
    };
}
// f32: segments shorter than ~1e-18 m are zero; sin < ~3e-6 is noise after the f32 cross.
impl_real!(
    f32,
    1e-36,
    1e-11,
    #[inline(always)]
    fn interleave_rows(src: &[f32], rows: usize, p: usize, dst: &mut [f32]) {
        transpose_f32(src, rows, p, dst, false)
    },
    #[inline(always)]
    fn deinterleave_rows(src: &[f32], rows: usize, p: usize, dst: &mut [f32]) {
        transpose_f32(src, rows, p, dst, true)
    }
);

/// `f32` transposes between `rows × p` (row-major) and `p × rows`; with SSE, blocks of 4×4
/// when `rows` is a multiple of 4 (K a multiple of 4, as for the paper's K = 4).
/// `back = false`: `dst[j·rows + r] = src[r·p + j]`; `back = true`: the inverse.
#[inline(always)]
fn transpose_f32(src: &[f32], rows: usize, p: usize, dst: &mut [f32], back: bool) {
    let n = rows * p;
    let (src, dst) = (&src[..n], &mut dst[..n]);
    let mut j0 = 0;
    #[cfg(target_arch = "x86_64")]
    if rows.is_multiple_of(4) {
        use std::arch::x86_64::*;
        // In row-major terms (`a[r·p + j]`) vs point-major (`b[j·rows + r]`).
        let (sp, dp) = (src.as_ptr(), dst.as_mut_ptr());
        while j0 + 4 <= p {
            for g in (0..rows).step_by(4) {
                // SAFETY: every index below is < rows·p = n, the length of both slices
                // (j0 + 3 < p, g + 3 < rows); SSE is part of the x86_64 baseline.
                unsafe {
                    let at = |k: usize| if back { (j0 + k) * rows + g } else { (g + k) * p + j0 };
                    let to = |k: usize| if back { (g + k) * p + j0 } else { (j0 + k) * rows + g };
                    let mut r0 = _mm_loadu_ps(sp.add(at(0)));
                    let mut r1 = _mm_loadu_ps(sp.add(at(1)));
                    let mut r2 = _mm_loadu_ps(sp.add(at(2)));
                    let mut r3 = _mm_loadu_ps(sp.add(at(3)));
                    _MM_TRANSPOSE4_PS(&mut r0, &mut r1, &mut r2, &mut r3);
                    _mm_storeu_ps(dp.add(to(0)), r0);
                    _mm_storeu_ps(dp.add(to(1)), r1);
                    _mm_storeu_ps(dp.add(to(2)), r2);
                    _mm_storeu_ps(dp.add(to(3)), r3);
                }
            }
            j0 += 4;
        }
    }
    for j in j0..p {
        for r in 0..rows {
            if back {
                dst[r * p + j] = src[j * rows + r];
            } else {
                dst[j * rows + r] = src[r * p + j];
            }
        }
    }
}
// f64: the same ideas at double precision.
impl_real!(f64, 1e-200, 1e-26);

/// A 3-vector of [`Real`]s, `#[repr(C)]` so `[V3<f32>]` has the layout of `[glam::Vec3]`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C)]
pub struct V3<T> {
    pub x: T,
    pub y: T,
    pub z: T,
}

impl<T: Real> V3<T> {
    pub const fn new(x: T, y: T, z: T) -> Self {
        Self { x, y, z }
    }
    #[inline(always)]
    pub fn zero() -> Self {
        Self::new(T::ZERO, T::ZERO, T::ZERO)
    }
    #[inline(always)]
    pub fn dot(self, o: Self) -> T {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    #[inline(always)]
    pub fn cross(self, o: Self) -> Self {
        Self::new(self.y * o.z - self.z * o.y, self.z * o.x - self.x * o.z, self.x * o.y - self.y * o.x)
    }
    #[inline(always)]
    pub fn length_squared(self) -> T {
        self.dot(self)
    }
    /// Unit vector, or zero when the length is zero. Branch-free (so loops vectorize).
    /// Vectors shorter than about `sqrt(TINY_LEN2)` come out shorter than unit.
    #[inline(always)]
    pub fn normalize_or_zero(self) -> Self {
        // Pure arithmetic (a select here gets turned back into a branch): the tiny bias keeps
        // the zero vector at zero, and is below rounding for any length above ~1e-15.
        self * (T::ONE / (self.length_squared() + T::TINY_LEN2).sqrt())
    }
    /// The coordinate axis least aligned with `self` (a stable non-parallel reference).
    #[inline]
    pub fn least_aligned_axis(self) -> Self {
        let (ax, ay, az) = (self.x.abs(), self.y.abs(), self.z.abs());
        if ax <= ay && ax <= az {
            Self::new(T::ONE, T::ZERO, T::ZERO)
        } else if ay <= az {
            Self::new(T::ZERO, T::ONE, T::ZERO)
        } else {
            Self::new(T::ZERO, T::ZERO, T::ONE)
        }
    }
    pub fn to_f64(self) -> [f64; 3] {
        [self.x.to_f64(), self.y.to_f64(), self.z.to_f64()]
    }
}

/// `1/sqrt(x)` where `x > floor`, else 0. Written with selects around an unconditional
/// square root, so the compiler can vectorize loops that use it.
#[inline(always)]
pub fn inv_sqrt_or_zero<T: Real>(x: T, floor: T) -> T {
    let ok = x > floor;
    let safe = if ok { x } else { T::ONE };
    let mask = if ok { T::ONE } else { T::ZERO };
    T::ONE / safe.sqrt() * mask
}

impl<T: Real> Add for V3<T> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Self::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}
impl<T: Real> Sub for V3<T> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Self::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}
impl<T: Real> Neg for V3<T> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Self::new(-self.x, -self.y, -self.z)
    }
}
impl<T: Real> Mul<T> for V3<T> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, s: T) -> Self {
        Self::new(self.x * s, self.y * s, self.z * s)
    }
}
impl<T: Real> AddAssign for V3<T> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
impl<T: Real> SubAssign for V3<T> {
    #[inline(always)]
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}

/// Reinterprets `glam::Vec3`s as `V3<f32>`s (same `#[repr(C)]` layout of three `f32`).
#[inline]
pub fn as_v3(v: &[glam::Vec3]) -> &[V3<f32>] {
    // SAFETY: both types are #[repr(C)] structs of exactly three f32 fields, no padding.
    unsafe { std::slice::from_raw_parts(v.as_ptr() as *const V3<f32>, v.len()) }
}

/// Mutable form of [`as_v3`].
#[inline]
pub fn as_v3_mut(v: &mut [glam::Vec3]) -> &mut [V3<f32>] {
    // SAFETY: as in `as_v3`; the borrow is carried over.
    unsafe { std::slice::from_raw_parts_mut(v.as_mut_ptr() as *mut V3<f32>, v.len()) }
}

/// Index `s` of the segment whose direction point `j` uses: `d_j = p_{s+1} − p_s` with
/// `s = j`, except the last point, which copies the previous direction (`s = len − 2`).
#[inline(always)]
pub fn segment_index(j: usize, len: usize) -> usize {
    if j + 1 < len {
        j
    } else {
        len - 2
    }
}

/// The local frame at one strand point, with what the backward pass needs to undo it.
///
/// `u` is the unit segment direction and `n = normalize(r × u)` a unit vector perpendicular
/// to it, where `r` is the kernel's reference (for prisms `p − c`, for quad strips
/// `−view_dir`) or, when that is parallel to `u`, a fallback (see [`Frames`]).
#[derive(Clone, Copy, Debug)]
pub struct Frame<T> {
    pub u: V3<T>,
    pub n: V3<T>,
    /// `1 / ‖d‖`, or 0 where the direction is borrowed (a zero-length segment): that zero is
    /// what stops gradients flowing into the segment's endpoints.
    pub inv_d: T,
    /// `1 / ‖r × u‖`.
    pub inv_m: T,
    /// The reference actually crossed with `u`.
    pub r: V3<T>,
    /// 1 when `r` is the kernel's own reference (gradients flow into it), 0 for a fallback.
    pub r_live: T,
}

/// Where the reference `r` of each point comes from.
#[derive(Clone, Copy, Debug)]
pub enum Reference<T> {
    /// `r_j = p_j − c` (prisms).
    FromCenter(V3<T>),
    /// The same `r` at every point (quad strips: `−view_dir`).
    Fixed(V3<T>),
}

/// The frames of one strand, root to tip, structure-of-arrays (so the common case runs
/// as straight vector loops); buffers are reused from strand to strand.
///
/// Fallbacks (the non-smooth points of the kernels), resolved root to tip:
/// - a zero-length segment (`‖d‖² ≤ TINY_LEN2`) borrows the previous point's direction,
///   or for leading zero-length segments the first non-zero one, or −y for a strand that
///   is a single point; its derivative with respect to the points is taken as zero;
/// - when the reference is (nearly) parallel to `u` (also when it is zero), `r` becomes the
///   vector that reproduces the previous point's `n` (`u_prev × n_prev`), or for leading
///   points that of the first well-conditioned point, else the coordinate axis least
///   aligned with `u`; the fallback is held constant in the backward pass.
///
/// Forward and backward compute frames with this same code, so they always agree.
#[derive(Clone, Debug, Default)]
pub struct Frames<T> {
    len: usize,
    pub px: Vec<T>,
    pub py: Vec<T>,
    pub pz: Vec<T>,
    pub ux: Vec<T>,
    pub uy: Vec<T>,
    pub uz: Vec<T>,
    pub nx: Vec<T>,
    pub ny: Vec<T>,
    pub nz: Vec<T>,
    pub rx: Vec<T>,
    pub ry: Vec<T>,
    pub rz: Vec<T>,
    pub r_live: Vec<T>,
    pub inv_d: Vec<T>,
    pub inv_m: Vec<T>,
}

impl<T: Real> Frames<T> {
    /// Buffers for strands of `len` points.
    pub fn new(len: usize) -> Self {
        let v = || vec![T::ZERO; len];
        Self {
            len,
            px: v(),
            py: v(),
            pz: v(),
            ux: v(),
            uy: v(),
            uz: v(),
            nx: v(),
            ny: v(),
            nz: v(),
            rx: v(),
            ry: v(),
            rz: v(),
            r_live: v(),
            inv_d: v(),
            inv_m: v(),
        }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True for zero points.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// All rows cut to exactly `len()` values, so loops over `0..len()` need no bounds checks.
    #[inline(always)]
    pub fn rows(&self) -> FrameRows<'_, T> {
        let p = self.len;
        FrameRows {
            ux: &self.ux[..p],
            uy: &self.uy[..p],
            uz: &self.uz[..p],
            nx: &self.nx[..p],
            ny: &self.ny[..p],
            nz: &self.nz[..p],
            rx: &self.rx[..p],
            ry: &self.ry[..p],
            rz: &self.rz[..p],
            r_live: &self.r_live[..p],
            inv_d: &self.inv_d[..p],
            inv_m: &self.inv_m[..p],
        }
    }

    /// Frame `j` as a struct.
    #[inline(always)]
    pub fn get(&self, j: usize) -> Frame<T> {
        self.rows().get(j)
    }

    #[inline(always)]
    fn set(&mut self, j: usize, f: &Frame<T>) {
        (self.ux[j], self.uy[j], self.uz[j]) = (f.u.x, f.u.y, f.u.z);
        (self.nx[j], self.ny[j], self.nz[j]) = (f.n.x, f.n.y, f.n.z);
        (self.rx[j], self.ry[j], self.rz[j]) = (f.r.x, f.r.y, f.r.z);
        self.inv_d[j] = f.inv_d;
        self.inv_m[j] = f.inv_m;
        self.r_live[j] = f.r_live;
    }

    /// Point `j`.
    #[inline(always)]
    pub fn point(&self, j: usize) -> V3<T> {
        V3::new(self.px[j], self.py[j], self.pz[j])
    }

    /// Computes the frames of `points` (`points.len() == self.len() ≥ 2`).
    #[inline(always)]
    pub fn compute(&mut self, points: &[V3<T>], reference: Reference<T>) {
        let p = self.len;
        assert!(points.len() == p && p >= 2);
        {
            // Every slice cut to `p` so the copy has no bounds checks (and vectorizes).
            let (px, py, pz) = (&mut self.px[..p], &mut self.py[..p], &mut self.pz[..p]);
            for (((q, x), y), z) in points.iter().zip(px).zip(py).zip(pz) {
                (*x, *y, *z) = (q.x, q.y, q.z);
            }
        }
        // Does any point need pass 2? Or-reduced in pass 1 (it vectorizes), not searched after.
        let mut any_bad = false;
        // Pass 1, branch-free so it vectorizes: the frame wherever direction and reference
        // are well-conditioned; r_live = 0 marks points that need pass 2.
        {
            let (px, py, pz) = (&self.px[..p], &self.py[..p], &self.pz[..p]);
            let (ux, uy, uz) = (&mut self.ux[..p], &mut self.uy[..p], &mut self.uz[..p]);
            // Raw segment vectors first (stored in u), the last point copying the previous.
            for j in 0..p - 1 {
                ux[j] = px[j + 1] - px[j];
                uy[j] = py[j + 1] - py[j];
                uz[j] = pz[j + 1] - pz[j];
            }
            (ux[p - 1], uy[p - 1], uz[p - 1]) = (ux[p - 2], uy[p - 2], uz[p - 2]);
            let (nx, ny, nz) = (&mut self.nx[..p], &mut self.ny[..p], &mut self.nz[..p]);
            let (rx, ry, rz) = (&mut self.rx[..p], &mut self.ry[..p], &mut self.rz[..p]);
            let (rl, inv_d, inv_m) = (&mut self.r_live[..p], &mut self.inv_d[..p], &mut self.inv_m[..p]);
            for j in 0..p {
                let d = V3::new(ux[j], uy[j], uz[j]);
                let d2 = d.length_squared();
                let dir_ok = d2 > T::TINY_LEN2;
                let id = inv_sqrt_or_zero(d2, T::TINY_LEN2);
                let u = d * id;
                let r = match reference {
                    Reference::FromCenter(c) => V3::new(px[j], py[j], pz[j]) - c,
                    Reference::Fixed(r) => r,
                };
                let m = r.cross(u);
                let m2 = m.length_squared();
                let ok = dir_ok & (m2 > T::PARALLEL_EPS * r.length_squared()) & (m2 > T::TINY_LEN2);
                let im = inv_sqrt_or_zero(if ok { m2 } else { T::ZERO }, T::ZERO);
                (ux[j], uy[j], uz[j]) = (u.x, u.y, u.z);
                (nx[j], ny[j], nz[j]) = (m.x * im, m.y * im, m.z * im);
                (rx[j], ry[j], rz[j]) = (r.x, r.y, r.z);
                rl[j] = if ok { T::ONE } else { T::ZERO };
                any_bad |= !ok;
                inv_d[j] = id;
                inv_m[j] = im;
            }
        }
        // Pass 2, sequential: resolve the (rare) ill-conditioned points root to tip.
        if !any_bad {
            return;
        }
        let Some(first_bad) = self.r_live.iter().position(|&l| l == T::ZERO) else { return };
        let first_u = (0..p).find(|&j| self.inv_d[j] > T::ZERO).map(|j| self.get(j).u);
        let seed = (0..p).find(|&j| self.r_live[j] > T::ZERO).map(|j| self.get(j));
        let mut prev: Option<Frame<T>> = (first_bad > 0).then(|| self.get(first_bad - 1));
        for j in first_bad..p {
            if self.r_live[j] > T::ZERO {
                prev = Some(self.get(j));
                continue;
            }
            let mut f = self.get(j);
            if f.inv_d == T::ZERO {
                f.u = match (prev, first_u) {
                    (Some(q), _) => q.u,
                    (None, Some(u)) => u,
                    (None, None) => V3::new(T::ZERO, -T::ONE, T::ZERO),
                };
            }
            let m = f.r.cross(f.u);
            let m2 = m.length_squared();
            if m2 > T::PARALLEL_EPS * f.r.length_squared() && m2 > T::TINY_LEN2 {
                f.r_live = T::ONE;
                f.inv_m = T::ONE / m2.sqrt();
                f.n = m * f.inv_m;
            } else {
                let like = prev.or(seed).map(|q| q.u.cross(q.n));
                f.r = match like {
                    Some(q) if q.cross(f.u).length_squared() > T::from_f64(0.25) => q,
                    _ => f.u.least_aligned_axis(),
                };
                f.r_live = T::ZERO;
                let m = f.r.cross(f.u);
                f.inv_m = T::ONE / m.length_squared().sqrt();
                f.n = m * f.inv_m;
            }
            self.set(j, &f);
            prev = Some(f);
        }
    }
}

/// Borrowed rows of [`Frames`], each exactly one strand long.
#[derive(Clone, Copy)]
pub struct FrameRows<'a, T> {
    pub ux: &'a [T],
    pub uy: &'a [T],
    pub uz: &'a [T],
    pub nx: &'a [T],
    pub ny: &'a [T],
    pub nz: &'a [T],
    pub rx: &'a [T],
    pub ry: &'a [T],
    pub rz: &'a [T],
    pub r_live: &'a [T],
    pub inv_d: &'a [T],
    pub inv_m: &'a [T],
}

impl<T: Real> FrameRows<'_, T> {
    /// Frame `j` as a struct.
    #[inline(always)]
    pub fn get(&self, j: usize) -> Frame<T> {
        Frame {
            u: V3::new(self.ux[j], self.uy[j], self.uz[j]),
            n: V3::new(self.nx[j], self.ny[j], self.nz[j]),
            inv_d: self.inv_d[j],
            inv_m: self.inv_m[j],
            r: V3::new(self.rx[j], self.ry[j], self.rz[j]),
            r_live: self.r_live[j],
        }
    }
}

/// Backward through a [`Frame`]: given `∂L/∂n` and `∂L/∂u` (from other uses of `u`), returns
/// `(∂L/∂d, ∂L/∂r)` where `d` is the raw segment vector; zero for held-constant parts.
/// Branch-free, so loops over points vectorize.
#[inline(always)]
pub fn frame_backward<T: Real>(f: &Frame<T>, g_n: V3<T>, g_u: V3<T>) -> (V3<T>, V3<T>) {
    // n = m / ‖m‖, m = r × u.
    let g_m = (g_n - f.n * f.n.dot(g_n)) * f.inv_m;
    let g_r = f.u.cross(g_m) * f.r_live;
    let g_u = g_u + g_m.cross(f.r);
    // u = d / ‖d‖ (inv_d = 0 for a borrowed direction).
    let g_d = (g_u - f.u * f.u.dot(g_u)) * f.inv_d;
    (g_d, g_r)
}
