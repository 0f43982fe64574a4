//! The strand codec: a VAE over root-local strands (latent 64 by default).
//!
//! Encoder: the 99 root-local displacements (divided by [`CodecConfig::length_scale`]) go
//! through an MLP to a mean and a log-variance. Decoder: an MLP (plus an optional linear
//! skip from the latent) emits 99 displacements in units of `length_scale`, which are
//! summed from the root (a cumulative sum, written as a matmul with a triangular matrix so
//! the backward pass is a matmul too).
//!
//! Tensor layout inside the codec is component-major: a strand's 297 floats are
//! `[x_0..x_98, y_0..y_98, z_0..z_98]` so that the cumulative sum is one contiguous
//! `(N·3, 99) × (99, 99)` matmul. Point tensors are `(N, 3, 99)` (root excluded: it is the
//! origin of the local frame). The public slice API ([`crate::frame`]) is segment-major.

use crate::frame::{RootFrame, SEGMENTS, STRAND_DIM};
use crate::CodecError;
use candle_core::{DType, Device, Tensor};
use glam::Vec3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use strandhead_geom::StrandSet;

/// Shape of the codec network.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CodecConfig {
    /// Latent size per strand (64 in the paper).
    pub latent: usize,
    /// Width of the decoder's hidden layers.
    pub decoder_hidden: usize,
    /// Number of hidden layers of the decoder.
    pub decoder_layers: usize,
    /// Width of the encoder's hidden layers.
    pub encoder_hidden: usize,
    /// Number of hidden layers of the encoder.
    pub encoder_layers: usize,
    /// Adds a linear map latent → displacements beside the MLP (a learned linear basis
    /// that the MLP corrects).
    pub linear_skip: bool,
    /// Metres per network unit for displacements: the largest segment of a 0.5 m,
    /// 100-point strand is ≈ 5 mm, so 0.005 keeps network values in about [−1, 1].
    pub length_scale: f32,
}

impl Default for CodecConfig {
    fn default() -> Self {
        CodecConfig {
            latent: 64,
            decoder_hidden: 384,
            decoder_layers: 2,
            encoder_hidden: 384,
            encoder_layers: 2,
            linear_skip: true,
            length_scale: 0.005,
        }
    }
}

impl CodecConfig {
    /// Checks that every size is usable.
    pub fn validate(&self) -> Result<(), CodecError> {
        let bad = |m: &str| Err(CodecError::Config(m.to_string()));
        if self.latent == 0 || self.latent > 4096 {
            return bad("latent must be in 1..=4096");
        }
        if self.decoder_hidden == 0
            || self.decoder_hidden > 8192
            || self.encoder_hidden == 0
            || self.encoder_hidden > 8192
        {
            return bad("hidden widths must be in 1..=8192");
        }
        if self.decoder_layers > 16 || self.encoder_layers > 16 {
            return bad("at most 16 hidden layers");
        }
        if !(self.length_scale.is_finite() && self.length_scale > 0.0) {
            return bad("length_scale must be positive and finite");
        }
        Ok(())
    }

    /// Names and shapes of every weight tensor, in a fixed order. Linear weights are stored
    /// `[in, out]` (so a layer is `x · W + b`), biases `[out]`.
    pub fn tensor_shapes(&self) -> Vec<(String, Vec<usize>)> {
        let mut v = Vec::new();
        let mut push_mlp = |prefix: &str, input: usize, hidden: usize, layers: usize, output: usize| {
            let mut d = input;
            for i in 0..layers {
                v.push((format!("{prefix}.{i}.weight"), vec![d, hidden]));
                v.push((format!("{prefix}.{i}.bias"), vec![hidden]));
                d = hidden;
            }
            v.push((format!("{prefix}.{layers}.weight"), vec![d, output]));
            v.push((format!("{prefix}.{layers}.bias"), vec![output]));
        };
        push_mlp("encoder", STRAND_DIM, self.encoder_hidden, self.encoder_layers, 2 * self.latent);
        push_mlp("decoder", self.latent, self.decoder_hidden, self.decoder_layers, STRAND_DIM);
        if self.linear_skip {
            v.push(("decoder.skip.weight".to_string(), vec![self.latent, STRAND_DIM]));
        }
        v
    }

    /// Number of parameters.
    pub fn num_parameters(&self) -> usize {
        self.tensor_shapes().iter().map(|(_, s)| s.iter().product::<usize>()).sum()
    }
}

/// A trained (or freshly initialised) strand codec. Weights are candle tensors on the CPU;
/// they are plain tensors (no gradient) unless the codec was built from training
/// variables.
#[derive(Clone, Debug)]
pub struct StrandCodec {
    config: CodecConfig,
    /// Weight tensors in [`CodecConfig::tensor_shapes`] order.
    weights: Vec<Tensor>,
    /// Upper-triangular ones (99 × 99): `d · triu` is the cumulative sum over segments.
    triu: Tensor,
}

impl StrandCodec {
    /// A codec with freshly initialised weights (He-style uniform init, biases zero),
    /// seeded so that the same seed gives the same weights.
    pub fn init(config: CodecConfig, seed: u64) -> Result<StrandCodec, CodecError> {
        use rand::Rng;
        config.validate()?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut weights = Vec::new();
        for (name, shape) in config.tensor_shapes() {
            let n: usize = shape.iter().product();
            let data: Vec<f32> = if name.ends_with("bias") {
                vec![0.0; n]
            } else {
                // Uniform with variance 1/fan_in (≈ unit-variance activations through SiLU);
                // the output layers start smaller so the first decoded strands are short.
                let fan_in = shape[0] as f32;
                let out_layer = name.starts_with("decoder") && shape[1] == STRAND_DIM;
                let gain = if out_layer { 0.3 } else { 1.0 };
                let a = gain * (3.0 / fan_in).sqrt();
                (0..n).map(|_| rng.gen_range(-a..a)).collect()
            };
            weights.push(Tensor::from_vec(data, shape, &Device::Cpu)?);
        }
        StrandCodec::from_weights(config, weights)
    }

    /// A codec from weight tensors in [`CodecConfig::tensor_shapes`] order (shapes are
    /// checked). Passing `Var` tensors makes the codec trainable.
    pub fn from_weights(config: CodecConfig, weights: Vec<Tensor>) -> Result<StrandCodec, CodecError> {
        config.validate()?;
        let shapes = config.tensor_shapes();
        if shapes.len() != weights.len() {
            return Err(CodecError::Mismatch { what: "weight tensors", expected: shapes.len(), got: weights.len() });
        }
        for ((name, s), w) in shapes.iter().zip(&weights) {
            if w.dims() != s.as_slice() {
                return Err(CodecError::Config(format!("tensor {name}: shape {:?}, expected {s:?}", w.dims())));
            }
        }
        let dtype = weights[0].dtype();
        let triu = Tensor::triu2(SEGMENTS, dtype, &Device::Cpu)?;
        Ok(StrandCodec { config, weights, triu })
    }

    /// The network shape.
    pub fn config(&self) -> &CodecConfig {
        &self.config
    }

    /// Latent size.
    pub fn latent_dim(&self) -> usize {
        self.config.latent
    }

    /// The weight tensors, in [`CodecConfig::tensor_shapes`] order.
    pub fn weights(&self) -> &[Tensor] {
        &self.weights
    }

    /// The floating-point type of the weights.
    pub fn dtype(&self) -> DType {
        self.weights[0].dtype()
    }

    /// A copy with every weight converted to `dtype` (f64 for gradient checks).
    pub fn to_dtype(&self, dtype: DType) -> Result<StrandCodec, CodecError> {
        let w = self.weights.iter().map(|t| t.to_dtype(dtype)).collect::<Result<Vec<_>, _>>()?;
        StrandCodec::from_weights(self.config.clone(), w)
    }

    /// A copy whose weights are detached from any autograd graph.
    pub fn detached(&self) -> StrandCodec {
        StrandCodec {
            config: self.config.clone(),
            weights: self.weights.iter().map(|t| t.detach()).collect(),
            triu: self.triu.clone(),
        }
    }

    fn mlp(&self, x: &Tensor, first: usize, layers: usize) -> candle_core::Result<Tensor> {
        let mut h = x.clone();
        for i in 0..=layers {
            let w = &self.weights[first + 2 * i];
            let b = &self.weights[first + 2 * i + 1];
            h = h.matmul(w)?.broadcast_add(b)?;
            if i < layers {
                h = h.silu()?;
            }
        }
        Ok(h)
    }

    fn decoder_first(&self) -> usize {
        2 * (self.config.encoder_layers + 1)
    }

    /// Encoder: `(N, 297)` displacements in network units (component-major) →
    /// `(mean, log_variance)`, each `(N, latent)`.
    pub fn encode_tensor(&self, disp_units: &Tensor) -> Result<(Tensor, Tensor), CodecError> {
        let out = self.mlp(disp_units, 0, self.config.encoder_layers)?;
        let l = self.config.latent;
        Ok((out.narrow(1, 0, l)?, out.narrow(1, l, l)?))
    }

    /// Decoder: `(N, latent)` → `(N, 297)` displacements in network units
    /// (component-major).
    pub fn decode_displacements(&self, z: &Tensor) -> Result<Tensor, CodecError> {
        let mut d = self.mlp(z, self.decoder_first(), self.config.decoder_layers)?;
        if self.config.linear_skip {
            d = (d + z.matmul(self.weights.last().expect("skip weight"))?)?;
        }
        Ok(d)
    }

    /// Decoder to root-local points in metres: `(N, latent)` → `(N, 3, 99)` (points 1..99;
    /// point 0 is the root, the local origin).
    ///
    /// The cumulative sum over displacements and the length scale are linear, so they are
    /// folded into the output layer's weights (`W · triu · s`, a `(hidden·3, 99) × (99, 99)`
    /// product) instead of being applied to the `(N·3, 99)` output: the same function at a
    /// fraction of the cost for large N, and still differentiable in the weights.
    pub fn decode_local(&self, z: &Tensor) -> Result<Tensor, CodecError> {
        let n = z.dim(0)?;
        let first = self.decoder_first();
        let layers = self.config.decoder_layers;
        let mut h = z.clone();
        for i in 0..layers {
            h = h.matmul(&self.weights[first + 2 * i])?.broadcast_add(&self.weights[first + 2 * i + 1])?.silu()?;
        }
        let s = self.config.length_scale as f64;
        let fuse = |w: &Tensor| -> candle_core::Result<Tensor> {
            let rows = w.dim(0)?;
            w.reshape((rows * 3, SEGMENTS))?.matmul(&self.triu)?.affine(s, 0.0)?.reshape((rows, STRAND_DIM))
        };
        let w_out = fuse(&self.weights[first + 2 * layers])?;
        let b_out = fuse(&self.weights[first + 2 * layers + 1].reshape((1, STRAND_DIM))?)?;
        let mut p = h.matmul(&w_out)?.broadcast_add(&b_out)?;
        if self.config.linear_skip {
            p = (p + z.matmul(&fuse(self.weights.last().expect("skip weight"))?)?)?;
        }
        Ok(p.reshape((n, 3, SEGMENTS))?)
    }

    /// Decoder to world points: `z (N, latent)`, `roots (N, 3)`, `frames (N, 3, 3)` whose
    /// rows are T, B, N → `(N, 100, 3)` world points, root first. Differentiable in `z`
    /// (and in roots and frames when they are variables).
    pub fn decode_world(&self, z: &Tensor, roots: &Tensor, frames: &Tensor) -> Result<Tensor, CodecError> {
        let local = self.decode_local(z)?; // (N, 3, 99)
        let n = local.dim(0)?;
        // (N, 99, 3) · (N, 3, 3): row-vector local coordinates times rows [T; B; N].
        let world = local.transpose(1, 2)?.contiguous()?.matmul(frames)?;
        let roots = roots.reshape((n, 1, 3))?;
        let pts = world.broadcast_add(&roots)?;
        Ok(Tensor::cat(&[&roots, &pts], 1)?)
    }

    /// Encodes world strands (100 points each) given their root frames: the latent means,
    /// `N × latent` floats, strand-major.
    pub fn encode(&self, strands: &StrandSet, frames: &[RootFrame]) -> Result<Vec<f32>, CodecError> {
        let (_, disp) = crate::frame::to_local(strands, frames)?;
        self.encode_local(&disp)
    }

    /// Encodes root-local displacements (segment-major, metres; see [`crate::frame`]).
    pub fn encode_local(&self, disp: &[f32]) -> Result<Vec<f32>, CodecError> {
        if !disp.len().is_multiple_of(STRAND_DIM) {
            return Err(CodecError::Mismatch {
                what: "displacement floats (multiple of 297)",
                expected: STRAND_DIM,
                got: disp.len(),
            });
        }
        let n = disp.len() / STRAND_DIM;
        let mut out = Vec::with_capacity(n * self.config.latent);
        for chunk in disp.chunks(STRAND_DIM * 4096) {
            let t = displacements_to_tensor(chunk, self.config.length_scale, self.dtype())?;
            let (mu, _) = self.encode_tensor(&t)?;
            out.extend(mu.to_dtype(DType::F32)?.flatten_all()?.to_vec1::<f32>()?);
        }
        Ok(out)
    }

    /// Decodes latents (`N × latent`, strand-major) to root-local displacements
    /// (segment-major, metres).
    pub fn decode_local_slice(&self, latents: &[f32]) -> Result<Vec<f32>, CodecError> {
        let l = self.config.latent;
        if !latents.len().is_multiple_of(l) {
            return Err(CodecError::Mismatch {
                what: "latent floats (multiple of latent size)",
                expected: l,
                got: latents.len(),
            });
        }
        let n = latents.len() / l;
        let mut out = Vec::with_capacity(n * STRAND_DIM);
        for chunk in latents.chunks(l * 4096) {
            let z = Tensor::from_slice(chunk, (chunk.len() / l, l), &Device::Cpu)?.to_dtype(self.dtype())?;
            let d = self.decode_displacements(&z)?;
            out.extend(tensor_to_displacements(&d, self.config.length_scale)?);
        }
        Ok(out)
    }

    /// Decodes latents to world strands of 100 points.
    pub fn decode(&self, roots: &[Vec3], frames: &[RootFrame], latents: &[f32]) -> Result<StrandSet, CodecError> {
        if latents.len() != roots.len() * self.config.latent {
            return Err(CodecError::Mismatch {
                what: "latent floats",
                expected: roots.len() * self.config.latent,
                got: latents.len(),
            });
        }
        let disp = self.decode_local_slice(latents)?;
        crate::frame::from_local(roots, frames, &disp)
    }

    /// Encode then decode (with the latent means): the codec's reconstruction of
    /// root-local displacements.
    pub fn reconstruct_local(&self, disp: &[f32]) -> Result<Vec<f32>, CodecError> {
        let z = self.encode_local(disp)?;
        self.decode_local_slice(&z)
    }
}

/// Segment-major metres → component-major network units, `(N, 297)`.
pub fn displacements_to_tensor(disp: &[f32], length_scale: f32, dtype: DType) -> Result<Tensor, CodecError> {
    let n = disp.len() / STRAND_DIM;
    let inv = 1.0 / length_scale;
    let mut v = vec![0f32; n * STRAND_DIM];
    for i in 0..n {
        let src = &disp[i * STRAND_DIM..(i + 1) * STRAND_DIM];
        let dst = &mut v[i * STRAND_DIM..(i + 1) * STRAND_DIM];
        for j in 0..SEGMENTS {
            for k in 0..3 {
                dst[k * SEGMENTS + j] = src[3 * j + k] * inv;
            }
        }
    }
    Ok(Tensor::from_vec(v, (n, STRAND_DIM), &Device::Cpu)?.to_dtype(dtype)?)
}

/// Component-major network units `(N, 297)` → segment-major metres.
pub fn tensor_to_displacements(t: &Tensor, length_scale: f32) -> Result<Vec<f32>, CodecError> {
    let v = t.to_dtype(DType::F32)?.flatten_all()?.to_vec1::<f32>()?;
    let n = v.len() / STRAND_DIM;
    let mut out = vec![0f32; v.len()];
    for i in 0..n {
        let src = &v[i * STRAND_DIM..(i + 1) * STRAND_DIM];
        let dst = &mut out[i * STRAND_DIM..(i + 1) * STRAND_DIM];
        for j in 0..SEGMENTS {
            for k in 0..3 {
                dst[3 * j + k] = src[k * SEGMENTS + j] * length_scale;
            }
        }
    }
    Ok(out)
}

/// Root-local points in metres as a `(N, 3, 99)` tensor (component-major, root excluded)
/// from segment-major displacements.
pub fn local_points_tensor(disp: &[f32], dtype: DType) -> Result<Tensor, CodecError> {
    let n = disp.len() / STRAND_DIM;
    let v = local_points_host(disp);
    Ok(Tensor::from_vec(v, (n, 3, SEGMENTS), &Device::Cpu)?.to_dtype(dtype)?)
}

/// Root-local points in metres, `N × 297` component-major floats (root excluded), from
/// segment-major displacements: the layout of [`crate::fast::FastDecoder`]'s output.
pub fn local_points_host(disp: &[f32]) -> Vec<f32> {
    let n = disp.len() / STRAND_DIM;
    let mut v = vec![0f32; n * STRAND_DIM];
    for i in 0..n {
        let src = &disp[i * STRAND_DIM..(i + 1) * STRAND_DIM];
        let dst = &mut v[i * STRAND_DIM..(i + 1) * STRAND_DIM];
        let mut acc = [0f32; 3];
        for j in 0..SEGMENTS {
            for k in 0..3 {
                acc[k] += src[3 * j + k];
                dst[k * SEGMENTS + j] = acc[k];
            }
        }
    }
    v
}

/// Roots `(N, 3)` and frames `(N, 3, 3)` (rows T, B, N) as tensors for
/// [`StrandCodec::decode_world`].
pub fn frames_tensors(roots: &[Vec3], frames: &[RootFrame], dtype: DType) -> Result<(Tensor, Tensor), CodecError> {
    crate::frame::check_frames(frames, roots.len())?;
    let r: Vec<f32> = roots.iter().flat_map(|p| p.to_array()).collect();
    let f: Vec<f32> = frames.iter().flat_map(|f| [f.t.to_array(), f.b.to_array(), f.n.to_array()].concat()).collect();
    let n = roots.len();
    Ok((
        Tensor::from_vec(r, (n, 3), &Device::Cpu)?.to_dtype(dtype)?,
        Tensor::from_vec(f, (n, 3, 3), &Device::Cpu)?.to_dtype(dtype)?,
    ))
}
