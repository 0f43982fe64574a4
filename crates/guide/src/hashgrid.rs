//! The texture field's multi-resolution hash-grid lookup as one explicit operation with its
//! own backward, for the CPU.
//!
//! The lookup is linear in the hash tables: with the corner rows c(n, l, k) and trilinear
//! weights w(n, l, k) of point n at level l (fixed once the geometry is frozen),
//!
//! ```text
//! out[n, l·F + f] = Σ_k w(n, l, k) · table[c(n, l, k), f]
//! ```
//!
//! and its adjoint is the scatter-add `dtable[c(n, l, k), f] += w(n, l, k) · dout[n, l·F + f]`.
//! Written as candle operations (gather of N·L·8 rows, a broadcast multiply, a sum) the
//! forward materialises an (N·L·8, F) temporary and the backward goes through candle's
//! generic `index_add`; here both are single loops over the points (forward, parallel over
//! points) and over the levels (backward, parallel over levels: each level owns its own slice
//! of the stacked tables, so the scatter has no write conflicts). [`HashGridLookup`] is a
//! candle [`CustomOp1`] on the table, so `Tensor::backward` and the optimisers see it as any
//! other operation; its backward is [`HashGridScatter`], whose own backward is the lookup
//! again (the pair are adjoint linear maps).

use candle_core::backend::BackendStorage;
use candle_core::{bail, CpuStorage, CustomOp1, Layout, Result as CResult, Shape, Tensor};
use rayon::prelude::*;
use std::ops::{AddAssign, Mul};
use std::sync::Arc;

/// The fixed corner rows and weights of a set of points: `corners[(n·L + l)·8 + k]` is a row of
/// the stacked (L·T, F) tables inside level l's block `[l·T, (l + 1)·T)`.
#[derive(Clone, Debug)]
pub struct GridCorners {
    pub points: usize,
    pub levels: usize,
    pub features: usize,
    /// Entries per level T.
    pub table_size: usize,
    pub corners: Arc<[u32]>,
    pub weights: Arc<[f32]>,
}

impl GridCorners {
    /// Rows of the stacked tables, L·T.
    pub fn rows(&self) -> usize {
        self.levels * self.table_size
    }

    fn check(&self) -> CResult<()> {
        let m = self.points * self.levels * 8;
        if self.corners.len() != m || self.weights.len() != m {
            bail!(
                "hash grid: {} corners and {} weights for {m} point-level-corner slots",
                self.corners.len(),
                self.weights.len()
            )
        }
        Ok(())
    }
}

/// Element types the CPU kernels run in (the field trains in f32, tests run in f64).
trait Elem: Copy + Default + AddAssign + Mul<Output = Self> + From<f32> + Send + Sync {}
impl Elem for f32 {}
impl Elem for f64 {}

fn contiguous<'a, T>(data: &'a [T], layout: &Layout, what: &str) -> CResult<&'a [T]> {
    match layout.contiguous_offsets() {
        Some((a, b)) => Ok(&data[a..b]),
        None => bail!("hash grid: the {what} must be contiguous"),
    }
}

fn lookup<T: Elem>(g: &GridCorners, table: &[T]) -> Vec<T> {
    let (l, f) = (g.levels, g.features);
    let mut out = vec![T::default(); g.points * l * f];
    out.par_chunks_mut(l * f).enumerate().for_each(|(n, row)| {
        for lv in 0..l {
            let base = (n * l + lv) * 8;
            let acc = &mut row[lv * f..(lv + 1) * f];
            for k in 0..8 {
                let w = T::from(g.weights[base + k]);
                let r = g.corners[base + k] as usize * f;
                for (a, t) in acc.iter_mut().zip(&table[r..r + f]) {
                    *a += w * *t;
                }
            }
        }
    });
    out
}

fn scatter<T: Elem>(g: &GridCorners, grad: &[T]) -> Vec<T> {
    let (l, f, t) = (g.levels, g.features, g.table_size);
    let mut out = vec![T::default(); g.rows() * f];
    out.par_chunks_mut(t * f).enumerate().for_each(|(lv, block)| {
        let first = lv * t;
        for n in 0..g.points {
            let base = (n * l + lv) * 8;
            let d = &grad[n * l * f + lv * f..n * l * f + (lv + 1) * f];
            for k in 0..8 {
                let w = T::from(g.weights[base + k]);
                let r = (g.corners[base + k] as usize - first) * f;
                for (o, v) in block[r..r + f].iter_mut().zip(d) {
                    *o += w * *v;
                }
            }
        }
    });
    out
}

/// The lookup: (L·T, F) table → (N, L·F) interpolated features.
#[derive(Clone, Debug)]
pub struct HashGridLookup(pub GridCorners);

/// The lookup's adjoint: (N, L·F) feature gradients → (L·T, F) table gradients.
#[derive(Clone, Debug)]
pub struct HashGridScatter(pub GridCorners);

impl CustomOp1 for HashGridLookup {
    fn name(&self) -> &'static str {
        "hash-grid-lookup"
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> CResult<(CpuStorage, Shape)> {
        let g = &self.0;
        g.check()?;
        if layout.dims() != [g.rows(), g.features] {
            bail!("hash grid lookup: table shape {:?}, expected [{}, {}]", layout.dims(), g.rows(), g.features)
        }
        let out = match storage {
            CpuStorage::F32(d) => CpuStorage::F32(lookup(g, contiguous(d, layout, "table")?)),
            CpuStorage::F64(d) => CpuStorage::F64(lookup(g, contiguous(d, layout, "table")?)),
            s => bail!("hash grid lookup: dtype {:?} is not f32 or f64", s.dtype()),
        };
        Ok((out, Shape::from((g.points, g.levels * g.features))))
    }

    fn bwd(&self, _arg: &Tensor, _res: &Tensor, grad_res: &Tensor) -> CResult<Option<Tensor>> {
        // The gradient often arrives as a strided view (the narrow of a concatenation's backward).
        Ok(Some(grad_res.contiguous()?.apply_op1(HashGridScatter(self.0.clone()))?))
    }
}

impl CustomOp1 for HashGridScatter {
    fn name(&self) -> &'static str {
        "hash-grid-scatter"
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> CResult<(CpuStorage, Shape)> {
        let g = &self.0;
        g.check()?;
        if layout.dims() != [g.points, g.levels * g.features] {
            bail!(
                "hash grid scatter: gradient shape {:?}, expected [{}, {}]",
                layout.dims(),
                g.points,
                g.levels * g.features
            )
        }
        let out = match storage {
            CpuStorage::F32(d) => CpuStorage::F32(scatter(g, contiguous(d, layout, "gradient")?)),
            CpuStorage::F64(d) => CpuStorage::F64(scatter(g, contiguous(d, layout, "gradient")?)),
            s => bail!("hash grid scatter: dtype {:?} is not f32 or f64", s.dtype()),
        };
        Ok((out, Shape::from((g.rows(), g.features))))
    }

    fn bwd(&self, _arg: &Tensor, _res: &Tensor, grad_res: &Tensor) -> CResult<Option<Tensor>> {
        Ok(Some(grad_res.contiguous()?.apply_op1(HashGridLookup(self.0.clone()))?))
    }
}
