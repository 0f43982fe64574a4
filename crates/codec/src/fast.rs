//! The decoder as a sharp operation: forward and its backward to the latents written out
//! by hand (GEMMs + fused SiLU), for the NST fit and the pipeline's map optimisation.
//!
//! **Contract.** [`FastDecoder::forward`] maps latents `z` (`N × latent`, strand-major) to
//! root-local points in metres, `N × 297` component-major (`[x_1..x_99, y_1..y_99,
//! z_1..z_99]`, the root excluded), exactly the function of
//! [`StrandCodec::decode_local`](crate::StrandCodec::decode_local) (the cumulative sum and
//! length scale folded into the output layer, the linear skip stacked under it so the
//! output layer reads `[h_last | z]`). It records on a [`DecoderTape`] what the backward
//! needs (each hidden layer's SiLU output and sigmoid). [`FastDecoder::backward`] takes
//! that tape and `g = dL/dpoints` (same layout) and returns `dL/dz = Jᵀ g`; it does not
//! produce weight gradients (training stays in candle). Work is split into blocks of
//! [`BLOCK`] strands (by default) run in parallel with rayon, each block calling single-threaded GEMMs
//! from the `gemm` crate (the kernel candle's CPU matmul uses) on its own rows, so the
//! result does not depend on the thread count. Buffers live on the tape and are reused
//! across calls. Generic over `f32` (production) and `f64` (gradient checks).

use crate::frame::{SEGMENTS, STRAND_DIM};
use crate::model::StrandCodec;
use crate::CodecError;
use candle_core::DType;
use rayon::prelude::*;

/// Default strands per parallel block (rows of each block's GEMMs); see docs/CODEC.md for
/// the measurement that picked it.
pub const BLOCK: usize = 64;

/// Floating-point types the fast decoder runs in.
pub trait Real:
    Copy
    + Send
    + Sync
    + Default
    + PartialOrd
    + std::fmt::Debug
    + 'static
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::Div<Output = Self>
    + std::ops::AddAssign
{
    /// Conversion from f64.
    fn from_f64(v: f64) -> Self;
    /// Conversion to f64.
    fn to_f64(self) -> f64;
    /// `1 / (1 + e^−x)`.
    fn sigmoid(self) -> Self;
    /// Square root.
    fn sqrt(self) -> Self;
    /// candle dtype of the same width.
    const DTYPE: DType;
}

impl Real for f32 {
    fn from_f64(v: f64) -> Self {
        v as f32
    }
    fn to_f64(self) -> f64 {
        self as f64
    }
    fn sigmoid(self) -> Self {
        1.0 / (1.0 + (-self).exp())
    }
    fn sqrt(self) -> Self {
        f32::sqrt(self)
    }
    const DTYPE: DType = DType::F32;
}

impl Real for f64 {
    fn from_f64(v: f64) -> Self {
        v
    }
    fn to_f64(self) -> f64 {
        self
    }
    fn sigmoid(self) -> Self {
        1.0 / (1.0 + (-self).exp())
    }
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    const DTYPE: DType = DType::F64;
}

/// One dense layer, weights kept both as `[in, out]` (forward) and `[out, in]` (backward),
/// row-major, so both GEMMs stream their right operand contiguously.
#[derive(Clone, Debug)]
struct Dense<T> {
    inputs: usize,
    outputs: usize,
    w: Vec<T>,
    wt: Vec<T>,
    b: Vec<T>,
}

impl<T: Real> Dense<T> {
    fn new(inputs: usize, outputs: usize, w: Vec<T>, b: Vec<T>) -> Dense<T> {
        let mut wt = vec![T::default(); w.len()];
        for i in 0..inputs {
            for o in 0..outputs {
                wt[o * inputs + i] = w[i * outputs + o];
            }
        }
        Dense { inputs, outputs, w, wt, b }
    }
}

/// `dst (m × n, row stride dst_rs) = [dst +] lhs (m × k, row stride lhs_rs) · rhs (k × n,
/// contiguous rows)`, single-threaded.
///
/// # Safety
/// The pointers must address matrices of the stated shapes and strides.
#[allow(clippy::too_many_arguments)]
unsafe fn gemm_rows<T: Real>(
    m: usize,
    n: usize,
    k: usize,
    dst: *mut T,
    dst_rs: usize,
    accumulate: bool,
    lhs: *const T,
    lhs_rs: usize,
    rhs: *const T,
) {
    // SAFETY: forwarded from the caller; gemm reads `lhs`/`rhs` and writes `dst` within the
    // given shapes only.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst,
            1,
            dst_rs as isize,
            accumulate,
            lhs,
            1,
            lhs_rs as isize,
            rhs,
            1,
            n as isize,
            T::from_f64(1.0),
            T::from_f64(1.0),
            false,
            false,
            false,
            gemm::Parallelism::None,
        )
    }
}

/// A raw pointer that may cross threads: every block writes only its own rows.
#[derive(Clone, Copy)]
struct Rows<T>(*mut T);
// SAFETY: used only to hand disjoint row ranges of one buffer to parallel blocks.
unsafe impl<T: Send> Send for Rows<T> {}
// SAFETY: as above; no two blocks touch the same rows.
unsafe impl<T: Sync> Sync for Rows<T> {}
impl<T> Rows<T> {
    /// Pointer to row `row` of a buffer with `stride` elements per row.
    ///
    /// # Safety
    /// The row must lie inside the buffer.
    unsafe fn at(self, row: usize, stride: usize) -> *mut T {
        // SAFETY: forwarded from the caller.
        unsafe { self.0.add(row * stride) }
    }
}

/// What [`FastDecoder::forward`] leaves for [`FastDecoder::backward`], and the reused
/// buffers of both.
#[derive(Clone, Debug, Default)]
pub struct DecoderTape<T> {
    strands: usize,
    /// Per hidden layer `N × stride` SiLU outputs; the last one's row is `[h | z]` when the
    /// decoder has a linear skip (the output layer's input).
    acts: Vec<Vec<T>>,
    /// Per hidden layer `N × hidden` sigmoids of the pre-activations.
    sigs: Vec<Vec<T>>,
    /// Backward scratch: `N × (hidden + latent)` gradients, two of them (ping-pong).
    grad_a: Vec<T>,
    grad_b: Vec<T>,
}

impl<T: Real> DecoderTape<T> {
    /// An empty tape (buffers grow on first use).
    pub fn new() -> DecoderTape<T> {
        DecoderTape { strands: 0, acts: Vec::new(), sigs: Vec::new(), grad_a: Vec::new(), grad_b: Vec::new() }
    }

    /// Strands recorded by the last forward.
    pub fn strands(&self) -> usize {
        self.strands
    }
}

/// The codec's decoder with hand-written forward and backward (see the module contract).
#[derive(Clone, Debug)]
pub struct FastDecoder<T> {
    latent: usize,
    hidden: usize,
    skip: bool,
    layers: Vec<Dense<T>>,
    /// Output layer: input `[h_last | z]` (or `z` alone with no hidden layer, or `h_last`
    /// alone without the skip), output 297 component-major points in metres.
    out: Dense<T>,
    block: usize,
}

fn tensor_values(t: &candle_core::Tensor) -> Result<Vec<f64>, CodecError> {
    Ok(t.to_dtype(DType::F64)?.flatten_all()?.to_vec1::<f64>()?)
}

impl<T: Real> FastDecoder<T> {
    /// Copies (and converts) a codec's decoder weights, folding the cumulative sum and the
    /// length scale into the output layer and stacking the linear skip under it.
    pub fn from_codec(codec: &StrandCodec) -> Result<FastDecoder<T>, CodecError> {
        let cfg = codec.config();
        let w = codec.weights();
        let first = 2 * (cfg.encoder_layers + 1);
        let (l, h) = (cfg.latent, cfg.decoder_hidden);
        let mut layers = Vec::new();
        let mut d = l;
        for i in 0..cfg.decoder_layers {
            let wv = tensor_values(&w[first + 2 * i])?.into_iter().map(T::from_f64).collect();
            let bv = tensor_values(&w[first + 2 * i + 1])?.into_iter().map(T::from_f64).collect();
            layers.push(Dense::new(d, h, wv, bv));
            d = h;
        }
        let scale = cfg.length_scale as f64;
        // Row r of W (component-major displacements) → points: p[k][j] = s Σ_{i ≤ j} d[k][i].
        let fold = |rows: &[f64], nrows: usize| -> Vec<f64> {
            let mut out = vec![0f64; nrows * STRAND_DIM];
            for r in 0..nrows {
                for k in 0..3 {
                    let mut acc = 0.0;
                    for j in 0..SEGMENTS {
                        acc += rows[r * STRAND_DIM + k * SEGMENTS + j];
                        out[r * STRAND_DIM + k * SEGMENTS + j] = acc * scale;
                    }
                }
            }
            out
        };
        let last = first + 2 * cfg.decoder_layers;
        let mut w_out = fold(&tensor_values(&w[last])?, d);
        let b_out = fold(&tensor_values(&w[last + 1])?, 1);
        let mut inputs = d;
        let skip = cfg.linear_skip && cfg.decoder_layers > 0;
        if cfg.linear_skip {
            let ws = fold(&tensor_values(w.last().expect("skip weight"))?, l);
            if skip {
                w_out.extend(ws);
                inputs = d + l;
            } else {
                // No hidden layer: output = z (W + W_skip), one matrix.
                for (a, b) in w_out.iter_mut().zip(ws) {
                    *a += b;
                }
            }
        }
        let out = Dense::new(
            inputs,
            STRAND_DIM,
            w_out.into_iter().map(T::from_f64).collect(),
            b_out.into_iter().map(T::from_f64).collect(),
        );
        Ok(FastDecoder {
            latent: l,
            hidden: if cfg.decoder_layers > 0 { h } else { 0 },
            skip,
            layers,
            out,
            block: BLOCK,
        })
    }

    /// Latent size.
    pub fn latent_dim(&self) -> usize {
        self.latent
    }

    /// The same decoder with `block` strands per parallel block (at least 1). Results do not
    /// depend on it beyond rounding of the GEMM kernel's blocking.
    pub fn with_block(mut self, block: usize) -> FastDecoder<T> {
        self.block = block.max(1);
        self
    }

    /// Multiply-adds per strand of one forward (the backward costs the same minus nothing:
    /// it runs the transposed GEMMs).
    pub fn macs_per_strand(&self) -> usize {
        self.layers.iter().map(|d| d.inputs * d.outputs).sum::<usize>() + self.out.inputs * self.out.outputs
    }

    fn act_stride(&self, layer: usize) -> usize {
        if layer + 1 == self.layers.len() && self.skip {
            self.hidden + self.latent
        } else {
            self.hidden
        }
    }

    fn check_latents(&self, z: &[T]) -> Result<usize, CodecError> {
        if !z.len().is_multiple_of(self.latent) {
            return Err(CodecError::Mismatch {
                what: "latent floats (multiple of latent size)",
                expected: self.latent,
                got: z.len(),
            });
        }
        Ok(z.len() / self.latent)
    }

    /// Decodes `z` into `points` (resized to `N × 297`) and records the tape.
    pub fn forward(&self, z: &[T], points: &mut Vec<T>, tape: &mut DecoderTape<T>) -> Result<(), CodecError> {
        let n = self.check_latents(z)?;
        tape.strands = n;
        tape.acts.resize_with(self.layers.len(), Vec::new);
        tape.sigs.resize_with(self.layers.len(), Vec::new);
        for i in 0..self.layers.len() {
            tape.acts[i].resize(n * self.act_stride(i), T::default());
            tape.sigs[i].resize(n * self.hidden, T::default());
        }
        points.resize(n * STRAND_DIM, T::default());
        let acts: Vec<Rows<T>> = tape.acts.iter_mut().map(|v| Rows(v.as_mut_ptr())).collect();
        let sigs: Vec<Rows<T>> = tape.sigs.iter_mut().map(|v| Rows(v.as_mut_ptr())).collect();
        let pts = Rows(points.as_mut_ptr());
        let (l, h) = (self.latent, self.hidden);
        let block = self.block;
        (0..n.div_ceil(block)).into_par_iter().for_each(|blk| {
            let r0 = blk * block;
            let m = block.min(n - r0);
            // SAFETY: rows r0..r0+m of every buffer belong to this block alone; all buffers
            // were sized above for n rows of their strides.
            unsafe {
                let mut input: *const T = z.as_ptr().add(r0 * l);
                let mut in_rs = l;
                for (i, layer) in self.layers.iter().enumerate() {
                    let stride = self.act_stride(i);
                    let a = acts[i].at(r0, stride);
                    let s = sigs[i].at(r0, h);
                    gemm_rows(m, h, layer.inputs, a, stride, false, input, in_rs, layer.w.as_ptr());
                    for r in 0..m {
                        let ar = std::slice::from_raw_parts_mut(a.add(r * stride), h);
                        let sr = std::slice::from_raw_parts_mut(s.add(r * h), h);
                        for ((av, sv), bv) in ar.iter_mut().zip(sr.iter_mut()).zip(&layer.b) {
                            let x = *av + *bv;
                            let sg = x.sigmoid();
                            *sv = sg;
                            *av = x * sg;
                        }
                    }
                    if stride > h {
                        for r in 0..m {
                            std::ptr::copy_nonoverlapping(z.as_ptr().add((r0 + r) * l), a.add(r * stride + h), l);
                        }
                    }
                    input = a;
                    in_rs = stride;
                }
                let p = pts.at(r0, STRAND_DIM);
                for r in 0..m {
                    std::ptr::copy_nonoverlapping(self.out.b.as_ptr(), p.add(r * STRAND_DIM), STRAND_DIM);
                }
                gemm_rows(m, STRAND_DIM, self.out.inputs, p, STRAND_DIM, true, input, in_rs, self.out.w.as_ptr());
            }
        });
        Ok(())
    }

    /// `dL/dz` (`N × latent`, into `grad_z`) for `grad_points = dL/dpoints` (`N × 297`,
    /// component-major) at the latents of the tape's forward. Overwrites the tape's scratch.
    pub fn backward(
        &self,
        tape: &mut DecoderTape<T>,
        grad_points: &[T],
        grad_z: &mut Vec<T>,
    ) -> Result<(), CodecError> {
        let n = tape.strands;
        if grad_points.len() != n * STRAND_DIM {
            return Err(CodecError::Mismatch {
                what: "point gradients",
                expected: n * STRAND_DIM,
                got: grad_points.len(),
            });
        }
        let (l, h) = (self.latent, self.hidden);
        grad_z.resize(n * l, T::default());
        let wide = h + l;
        tape.grad_a.resize(n * wide, T::default());
        tape.grad_b.resize(n * wide, T::default());
        let acts: Vec<Rows<T>> = tape.acts.iter_mut().map(|v| Rows(v.as_mut_ptr())).collect();
        let sigs: Vec<Rows<T>> = tape.sigs.iter_mut().map(|v| Rows(v.as_mut_ptr())).collect();
        let (ga, gb) = (Rows(tape.grad_a.as_mut_ptr()), Rows(tape.grad_b.as_mut_ptr()));
        let gz = Rows(grad_z.as_mut_ptr());
        let nl = self.layers.len();
        let block = self.block;
        (0..n.div_ceil(block)).into_par_iter().for_each(|blk| {
            let r0 = blk * block;
            let m = block.min(n - r0);
            // SAFETY: rows r0..r0+m of every buffer belong to this block alone; sizes as
            // set in forward and above.
            unsafe {
                let g = grad_points.as_ptr().add(r0 * STRAND_DIM);
                if nl == 0 {
                    gemm_rows(m, l, STRAND_DIM, gz.at(r0, l), l, false, g, STRAND_DIM, self.out.wt.as_ptr());
                    return;
                }
                // d[h_last | z] = g · W_outᵀ.
                let (mut cur, mut other) = (ga.at(r0, wide), gb.at(r0, wide));
                let out_in = self.out.inputs;
                gemm_rows(m, out_in, STRAND_DIM, cur, wide, false, g, STRAND_DIM, self.out.wt.as_ptr());
                let zg = gz.at(r0, l);
                // Skip part of dz (zero without a skip).
                for r in 0..m {
                    let dst = std::slice::from_raw_parts_mut(zg.add(r * l), l);
                    if self.skip {
                        std::ptr::copy_nonoverlapping(cur.add(r * wide + h), dst.as_mut_ptr(), l);
                    } else {
                        dst.iter_mut().for_each(|v| *v = T::default());
                    }
                }
                for i in (0..nl).rev() {
                    let stride = self.act_stride(i);
                    let a = acts[i].at(r0, stride);
                    let s = sigs[i].at(r0, h);
                    // d pre = d h ⊙ silu'(pre), silu' = σ + h (1 − σ).
                    for r in 0..m {
                        let dr = std::slice::from_raw_parts_mut(cur.add(r * wide), h);
                        let ar = std::slice::from_raw_parts(a.add(r * stride), h);
                        let sr = std::slice::from_raw_parts(s.add(r * h), h);
                        for ((dv, av), sv) in dr.iter_mut().zip(ar).zip(sr) {
                            *dv = *dv * (*sv + *av - *av * *sv);
                        }
                    }
                    let layer = &self.layers[i];
                    if i == 0 {
                        gemm_rows(m, l, h, zg, l, true, cur, wide, layer.wt.as_ptr());
                    } else {
                        gemm_rows(m, h, h, other, wide, false, cur, wide, layer.wt.as_ptr());
                        std::mem::swap(&mut cur, &mut other);
                    }
                }
            }
        });
        Ok(())
    }
}
