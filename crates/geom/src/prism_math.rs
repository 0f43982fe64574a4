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
}

macro_rules! impl_real {
    ($t:ty, $tiny:expr, $par:expr) => {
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
        }
    };
}
// f32: segments shorter than ~1e-18 m are zero; sin < ~3e-6 is noise after the f32 cross.
impl_real!(f32, 1e-36, 1e-11);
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
    /// Unit vector, or zero when the length is zero.
    #[inline(always)]
    pub fn normalize_or_zero(self) -> Self {
        let l2 = self.length_squared();
        if l2 > T::ZERO {
            self * (T::ONE / l2.sqrt())
        } else {
            Self::zero()
        }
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

/// Per-segment direction of a polyline as the kernels use it: `d_j = p_{j+1} − p_j`, the
/// last point copying the previous one.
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
/// `−view_dir`) or, when that is parallel to `u`, a fallback (see [`FrameWalker`]).
#[derive(Clone, Copy, Debug)]
pub struct Frame<T> {
    pub u: V3<T>,
    pub n: V3<T>,
    /// `1 / ‖d‖`; meaningful only when `direction_live`.
    pub inv_d: T,
    /// `1 / ‖r × u‖`.
    pub inv_m: T,
    /// The reference actually crossed with `u`.
    pub r: V3<T>,
    /// `u` came from this point's own segment (so gradients flow into its endpoints);
    /// false for a zero-length segment, whose direction is borrowed and held constant.
    pub direction_live: bool,
    /// `r` is the kernel's own reference (so gradients flow into it); false for a fallback.
    pub reference_live: bool,
}

/// Walks a strand root to tip producing [`Frame`]s with stable fallbacks.
///
/// Fallbacks (the non-smooth points of the kernels):
/// - a zero-length segment (`‖d‖² ≤ TINY_LEN2`) borrows the previous point's direction,
///   or for leading zero-length segments the first non-zero one, or −y for a strand that
///   is a single point; its own derivative with respect to the points is taken as zero;
/// - when the reference is (nearly) parallel to `u` (also when it is zero), `r` becomes the
///   vector that reproduces the previous point's `n` (`u_prev × n_prev`), or for the first
///   points the first well-conditioned point's, else the coordinate axis least aligned
///   with `u`; the fallback is held constant in the backward pass.
///
/// The walker is deterministic, so forward and backward see identical frames.
pub struct FrameWalker<T> {
    prev_u: V3<T>,
    prev_r_equiv: Option<V3<T>>,
}

impl<T: Real> FrameWalker<T> {
    /// Prepares a walk over `points` (≥ 2) with per-point references from `reference(j)`.
    #[inline]
    pub fn new(points: &[V3<T>], reference: impl Fn(usize) -> V3<T>) -> Self {
        let len = points.len();
        let mut first_u = None;
        for j in 0..len - 1 {
            let d = points[j + 1] - points[j];
            let d2 = d.length_squared();
            if d2 > T::TINY_LEN2 {
                first_u = Some(d * (T::ONE / d2.sqrt()));
                break;
            }
        }
        let prev_u = first_u.unwrap_or(V3::new(T::ZERO, -T::ONE, T::ZERO));
        // Seed the reference fallback from the first well-conditioned point, so a root whose
        // direction points at the centre gets the frame of its neighbours, not an axis.
        let mut seed = None;
        let mut walker = Self { prev_u, prev_r_equiv: None };
        for j in 0..len {
            let u = walker.direction(points, j).0;
            let r = reference(j);
            let m = r.cross(u);
            if m.length_squared() > T::PARALLEL_EPS * r.length_squared() && m.length_squared() > T::TINY_LEN2 {
                let n = m * (T::ONE / m.length_squared().sqrt());
                seed = Some(u.cross(n));
                break;
            }
            walker.prev_u = u;
        }
        Self { prev_u, prev_r_equiv: seed }
    }

    #[inline(always)]
    fn direction(&self, points: &[V3<T>], j: usize) -> (V3<T>, T, bool) {
        let s = segment_index(j, points.len());
        let d = points[s + 1] - points[s];
        let d2 = d.length_squared();
        if d2 > T::TINY_LEN2 {
            let inv = T::ONE / d2.sqrt();
            (d * inv, inv, true)
        } else {
            (self.prev_u, T::ZERO, false)
        }
    }

    /// The frame at point `j` given its reference `r`; call for j = 0, 1, … in order.
    #[inline(always)]
    pub fn frame(&mut self, points: &[V3<T>], j: usize, r: V3<T>) -> Frame<T> {
        let (u, inv_d, direction_live) = self.direction(points, j);
        let mut m = r.cross(u);
        let mut m2 = m.length_squared();
        let mut r_used = r;
        let mut reference_live = true;
        if !(m2 > T::PARALLEL_EPS * r.length_squared() && m2 > T::TINY_LEN2) {
            reference_live = false;
            r_used = match self.prev_r_equiv {
                Some(q) if q.cross(u).length_squared() > T::from_f64(0.25) => q,
                _ => u.least_aligned_axis(),
            };
            m = r_used.cross(u);
            m2 = m.length_squared();
        }
        let inv_m = T::ONE / m2.sqrt();
        let n = m * inv_m;
        self.prev_u = u;
        self.prev_r_equiv = Some(u.cross(n));
        Frame { u, n, inv_d, inv_m, r: r_used, direction_live, reference_live }
    }
}

/// Backward through a [`Frame`]: given `∂L/∂n` and `∂L/∂u` (from other uses of `u`), returns
/// `(∂L/∂d, ∂L/∂r)` where `d` is the raw segment vector. Zero for held-constant parts.
#[inline(always)]
pub fn frame_backward<T: Real>(f: &Frame<T>, g_n: V3<T>, g_u: V3<T>) -> (V3<T>, V3<T>) {
    // n = m / ‖m‖, m = r × u.
    let g_m = (g_n - f.n * f.n.dot(g_n)) * f.inv_m;
    let g_r = if f.reference_live { f.u.cross(g_m) } else { V3::zero() };
    let g_u = g_u + g_m.cross(f.r);
    // u = d / ‖d‖.
    let g_d = if f.direction_live { (g_u - f.u * f.u.dot(g_u)) * f.inv_d } else { V3::zero() };
    (g_d, g_r)
}
