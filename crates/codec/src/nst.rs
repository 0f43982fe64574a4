//! Neural scalp texture (NST): a latent map over the scalp UV square, sampled bilinearly
//! at root UVs and decoded by the strand codec; and fitting it to a groom.
//!
//! Layout: the map is `resolution × resolution × latent`, row-major `[v][u][channel]`;
//! texel centres sit at `((i + ½)/R, (j + ½)/R)`; UVs outside the centre grid clamp to the
//! border texels. Two parameterisations are fitted (see docs/CODEC.md for the
//! comparison): [`NstKind::Direct`] optimises the map itself (initialised by splatting the
//! codec encoder's latents of the target strands); [`NstKind::Fourier`] produces it with a
//! small conv net from a Fourier positional encoding of the UV grid, as in the paper.

use crate::fast::{DecoderTape, FastDecoder};
use crate::frame::{check_frames, to_local, RootFrame};
use crate::loss::{fit_loss_host, strand_loss, target_oc, HostTarget, LossWeights};
use crate::model::{local_points_host, local_points_tensor, StrandCodec};
use crate::train::{error_stats, lr_at_progress, scheduled_lr, ErrorStats};
use crate::CodecError;
use candle_core::{DType, Device, Tensor, Var};
use candle_nn::optim::{AdamW, Optimizer, ParamsAdamW};
use glam::{Vec2, Vec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Instant;
use strandhead_geom::StrandSet;

/// How the latent map is parameterised during a fit.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum NstKind {
    /// The map's texels are the optimised variables.
    Direct,
    /// map = conv3×3 → SiLU → conv3×3 → SiLU → conv1×1 applied to a Fourier encoding of the
    /// texel UVs (`frequencies` octaves of sin/cos for u and v), `hidden` channels.
    Fourier { frequencies: usize, hidden: usize },
}

/// Fitting settings.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FitConfig {
    /// Map side length in texels (HAAR: 32; NeuralHaircut: 256).
    pub resolution: usize,
    /// Parameterisation.
    pub kind: NstKind,
    /// Adam steps.
    pub steps: usize,
    /// Initial learning rate.
    pub lr: f64,
    /// Step schedule: `(fraction of steps, factor)`.
    pub lr_drops: Vec<(f64, f64)>,
    /// Stop after this many seconds even if steps remain.
    pub max_seconds: f64,
    /// L_fit weights.
    pub loss: LossWeights,
    /// Initialise a direct map by splatting encoder latents (otherwise zeros).
    pub init_from_encoder: bool,
    /// With `init_from_encoder`: instead of the splat (a per-texel weighted average, which
    /// blends the latents of neighbouring roots), solve for the map whose bilinear samples
    /// best reproduce each root's encoder latent, with this weight on a texel-Laplacian
    /// smoothness term (see [`solve_map`]). `None` keeps the splat.
    #[serde(default)]
    pub init_solve_smoothness: Option<f64>,
    /// Seed (Fourier net init).
    pub seed: u64,
    /// Log every this many steps.
    pub log_every: usize,
}

impl Default for FitConfig {
    fn default() -> Self {
        FitConfig {
            resolution: 128,
            kind: NstKind::Direct,
            steps: 400,
            lr: 0.02,
            lr_drops: vec![(0.5, 0.3), (0.8, 0.3)],
            max_seconds: 28.0,
            loss: LossWeights::default(),
            init_from_encoder: true,
            init_solve_smoothness: None,
            seed: 1,
            log_every: 25,
        }
    }
}

/// One logged step of a fit.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FitStep {
    /// Step index.
    pub step: usize,
    /// Seconds since the start of the fit.
    pub seconds: f64,
    /// L_fit.
    pub loss: f64,
    /// Mean point error (mm).
    pub position_mm: f64,
}

/// What a fit did and how close it got.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FitReport {
    /// Settings used.
    pub config: FitConfig,
    /// Strands fitted.
    pub strands: usize,
    /// Steps run.
    pub steps_done: usize,
    /// Wall time including init (s).
    pub seconds: f64,
    /// Error of the initial map (before any step).
    pub initial: ErrorStats,
    /// Error of the final map, decoded to world strands and compared point by point.
    pub final_error: ErrorStats,
    /// Loss curve.
    pub curve: Vec<FitStep>,
}

/// A fitted latent map.
#[derive(Clone, Debug, PartialEq)]
pub struct Nst {
    /// Side length in texels.
    pub resolution: usize,
    /// Latent channels.
    pub channels: usize,
    /// `resolution² × channels` floats, `[v][u][channel]`.
    pub map: Vec<f32>,
}

/// Bilinear sampling weights of a set of UVs on a map: four texel indices and weights per
/// UV, as tensors (`(N,)` u32 and `(N, 1)` floats).
pub struct Bilinear {
    idx: [Tensor; 4],
    w: [Tensor; 4],
    host: Vec<([u32; 4], [f32; 4])>,
}

impl Bilinear {
    /// Weights for `uvs` on a `resolution²` map. Errors when a UV is outside `[0, 1]²` or
    /// not finite.
    pub fn new(uvs: &[Vec2], resolution: usize, dtype: DType) -> Result<Bilinear, CodecError> {
        if resolution == 0 || resolution > 4096 {
            return Err(CodecError::Config(format!("NST resolution {resolution} is outside 1..=4096")));
        }
        let r = resolution as f32;
        let mut host = Vec::with_capacity(uvs.len());
        for (i, uv) in uvs.iter().enumerate() {
            if !(uv.is_finite() && (0.0..=1.0).contains(&uv.x) && (0.0..=1.0).contains(&uv.y)) {
                return Err(CodecError::Config(format!("root {i}: uv {uv:?} is outside [0, 1]²")));
            }
            let x = (uv.x * r - 0.5).clamp(0.0, r - 1.0);
            let y = (uv.y * r - 0.5).clamp(0.0, r - 1.0);
            let (x0, y0) = (x.floor() as usize, y.floor() as usize);
            let (x1, y1) = ((x0 + 1).min(resolution - 1), (y0 + 1).min(resolution - 1));
            let (fx, fy) = (x - x0 as f32, y - y0 as f32);
            let at = |yy: usize, xx: usize| (yy * resolution + xx) as u32;
            host.push((
                [at(y0, x0), at(y0, x1), at(y1, x0), at(y1, x1)],
                [(1.0 - fx) * (1.0 - fy), fx * (1.0 - fy), (1.0 - fx) * fy, fx * fy],
            ));
        }
        let n = uvs.len();
        let mk_idx = |k: usize| Tensor::from_vec(host.iter().map(|h| h.0[k]).collect::<Vec<_>>(), n, &Device::Cpu);
        let mk_w = |k: usize| {
            Tensor::from_vec(host.iter().map(|h| h.1[k]).collect::<Vec<_>>(), (n, 1), &Device::Cpu)
                .and_then(|t| t.to_dtype(dtype))
        };
        Ok(Bilinear {
            idx: [mk_idx(0)?, mk_idx(1)?, mk_idx(2)?, mk_idx(3)?],
            w: [mk_w(0)?, mk_w(1)?, mk_w(2)?, mk_w(3)?],
            host,
        })
    }

    /// Samples a `(R², C)` map tensor at the UVs: `(N, C)`. Differentiable in the map.
    pub fn sample(&self, map: &Tensor) -> Result<Tensor, CodecError> {
        let mut acc: Option<Tensor> = None;
        for k in 0..4 {
            let t = map.index_select(&self.idx[k], 0)?.broadcast_mul(&self.w[k])?;
            acc = Some(match acc {
                None => t,
                Some(a) => (a + t)?,
            });
        }
        Ok(acc.expect("four taps"))
    }

    /// Samples a host map (`R² × C` floats) at the UVs: `N × C` floats.
    pub fn sample_host(&self, map: &[f32], channels: usize) -> Vec<f32> {
        let mut out = Vec::new();
        self.sample_host_into(map, channels, &mut out);
        out
    }

    /// [`Bilinear::sample_host`] into a reused buffer (resized to `N × C`).
    pub fn sample_host_into(&self, map: &[f32], channels: usize, out: &mut Vec<f32>) {
        out.clear();
        out.resize(self.host.len() * channels, 0.0);
        for (i, (idx, w)) in self.host.iter().enumerate() {
            let o = &mut out[i * channels..(i + 1) * channels];
            for k in 0..4 {
                let src = &map[idx[k] as usize * channels..(idx[k] as usize + 1) * channels];
                for c in 0..channels {
                    o[c] += w[k] * src[c];
                }
            }
        }
    }

    /// The backward of [`Bilinear::sample_host`]: `dL/dmap` (`R² × C`, overwritten) from
    /// `dL/dz` (`N × C`), each root's gradient scattered onto its four texels with its
    /// weights, in root order (deterministic).
    pub fn scatter_host(&self, grad_z: &[f32], channels: usize, grad_map: &mut [f32]) {
        grad_map.iter_mut().for_each(|g| *g = 0.0);
        for (i, (idx, w)) in self.host.iter().enumerate() {
            let src = &grad_z[i * channels..(i + 1) * channels];
            for k in 0..4 {
                let dst = &mut grad_map[idx[k] as usize * channels..(idx[k] as usize + 1) * channels];
                for c in 0..channels {
                    dst[c] += w[k] * src[c];
                }
            }
        }
    }

    /// Number of sampled UVs.
    pub fn len(&self) -> usize {
        self.host.len()
    }

    /// True when no UV is sampled.
    pub fn is_empty(&self) -> bool {
        self.host.is_empty()
    }
}

/// Adam on a host parameter vector, with candle's `AdamW` defaults (β = 0.9, 0.999,
/// ε = 1e-8, bias-corrected) and no weight decay.
#[derive(Clone, Debug)]
pub struct HostAdam {
    m: Vec<f32>,
    v: Vec<f32>,
    t: i32,
}

impl HostAdam {
    /// Zero moments for `len` parameters.
    pub fn new(len: usize) -> HostAdam {
        HostAdam { m: vec![0.0; len], v: vec![0.0; len], t: 0 }
    }

    /// One step with learning rate `lr`.
    pub fn step(&mut self, params: &mut [f32], grad: &[f32], lr: f64) {
        let (b1, b2, eps) = (0.9f64, 0.999f64, 1e-8f64);
        self.t += 1;
        let c1 = 1.0 - b1.powi(self.t);
        let c2 = 1.0 - b2.powi(self.t);
        let (step, b1, b2, c2, eps) = ((lr / c1) as f32, b1 as f32, b2 as f32, c2 as f32, eps as f32);
        for (((p, g), m), v) in params.iter_mut().zip(grad).zip(&mut self.m).zip(&mut self.v) {
            *m = b1 * *m + (1.0 - b1) * g;
            *v = b2 * *v + (1.0 - b2) * g * g;
            *p -= step * *m / ((*v / c2).sqrt() + eps);
        }
    }
}

impl Nst {
    /// A zero map.
    pub fn zeros(resolution: usize, channels: usize) -> Nst {
        Nst { resolution, channels, map: vec![0.0; resolution * resolution * channels] }
    }

    /// The map as a `(R², C)` tensor.
    pub fn map_tensor(&self, dtype: DType) -> Result<Tensor, CodecError> {
        Ok(Tensor::from_slice(&self.map, (self.resolution * self.resolution, self.channels), &Device::Cpu)?
            .to_dtype(dtype)?)
    }

    /// Latents at root UVs (`N × C`), bilinear.
    pub fn sample(&self, uvs: &[Vec2]) -> Result<Vec<f32>, CodecError> {
        Ok(Bilinear::new(uvs, self.resolution, DType::F32)?.sample_host(&self.map, self.channels))
    }

    /// Decodes the strands at the given roots: 100-point world strands, in root order.
    pub fn decode(
        &self,
        codec: &StrandCodec,
        uvs: &[Vec2],
        roots: &[Vec3],
        frames: &[RootFrame],
    ) -> Result<StrandSet, CodecError> {
        if self.channels != codec.latent_dim() {
            return Err(CodecError::Mismatch {
                what: "NST channels vs codec latent",
                expected: codec.latent_dim(),
                got: self.channels,
            });
        }
        if uvs.len() != roots.len() {
            return Err(CodecError::Mismatch { what: "root uvs", expected: roots.len(), got: uvs.len() });
        }
        let z = self.sample(uvs)?;
        codec.decode(roots, frames, &z)
    }

    /// Serialises as safetensors with one F32 tensor `latent_map` `[R, R, C]`.
    pub fn to_bytes(&self) -> Result<Vec<u8>, CodecError> {
        let bytes: Vec<u8> = self.map.iter().flat_map(|x| x.to_le_bytes()).collect();
        let view = safetensors::tensor::TensorView::new(
            safetensors::Dtype::F32,
            vec![self.resolution, self.resolution, self.channels],
            &bytes,
        )
        .map_err(|e| CodecError::Config(e.to_string()))?;
        safetensors::serialize([("latent_map", view)], None).map_err(|e| CodecError::Config(e.to_string()))
    }

    /// Writes atomically.
    pub fn save(&self, path: &Path) -> Result<(), CodecError> {
        crate::weights::write_atomic(path, &self.to_bytes()?)
    }

    /// Parses a map written by [`Nst::to_bytes`]; `name` appears in errors.
    pub fn from_bytes(bytes: &[u8], name: &Path) -> Result<Nst, CodecError> {
        let st = safetensors::SafeTensors::deserialize(bytes).map_err(|e| CodecError::WeightFile {
            path: name.to_path_buf(),
            what: format!("not a safetensors file ({e})"),
        })?;
        let terr =
            |what: String| CodecError::WeightTensor { path: name.to_path_buf(), tensor: "latent_map".into(), what };
        let v = st.tensor("latent_map").map_err(|_| terr("missing".into()))?;
        let s = v.shape();
        if v.dtype() != safetensors::Dtype::F32 || s.len() != 3 || s[0] != s[1] || s[0] == 0 || s[2] == 0 {
            return Err(terr(format!("expected F32 [R, R, C], got {:?} {:?}", v.dtype(), s)));
        }
        let map: Vec<f32> = v.data().chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
        if map.iter().any(|x| !x.is_finite()) {
            return Err(terr("non-finite value".into()));
        }
        Ok(Nst { resolution: s[0], channels: s[2], map })
    }
}

/// The map generator of a fit: either the texels themselves or the Fourier conv net.
enum Generator {
    Direct(Var),
    Fourier { pe: Tensor, layers: Vec<(Var, Var)>, resolution: usize, channels: usize },
}

impl Generator {
    fn vars(&self) -> Vec<Var> {
        match self {
            Generator::Direct(v) => vec![v.clone()],
            Generator::Fourier { layers, .. } => layers.iter().flat_map(|(w, b)| [w.clone(), b.clone()]).collect(),
        }
    }

    /// The `(R², C)` map.
    fn map(&self) -> candle_core::Result<Tensor> {
        match self {
            Generator::Direct(v) => Ok(v.as_tensor().clone()),
            Generator::Fourier { pe, layers, resolution, channels } => {
                let mut h = pe.clone();
                for (i, (w, b)) in layers.iter().enumerate() {
                    let pad = w.dim(2)? / 2;
                    h = h.conv2d(w, pad, 1, 1, 1)?.broadcast_add(&b.reshape((1, b.dim(0)?, 1, 1))?)?;
                    if i + 1 < layers.len() {
                        h = h.silu()?;
                    }
                }
                h.reshape((*channels, resolution * resolution))?.t()?.contiguous()
            }
        }
    }
}

/// Fourier features of the texel-centre UV grid: `(1, 4·F, R, R)`.
fn fourier_grid(resolution: usize, frequencies: usize, dtype: DType) -> Result<Tensor, CodecError> {
    let r = resolution;
    let ch = 4 * frequencies;
    let mut v = vec![0f32; ch * r * r];
    for y in 0..r {
        for x in 0..r {
            let (u, w) = ((x as f32 + 0.5) / r as f32, (y as f32 + 0.5) / r as f32);
            for f in 0..frequencies {
                let s = std::f32::consts::PI * (1u32 << f) as f32;
                let vals = [(s * u).sin(), (s * u).cos(), (s * w).sin(), (s * w).cos()];
                for (k, val) in vals.iter().enumerate() {
                    v[((4 * f + k) * r + y) * r + x] = *val;
                }
            }
        }
    }
    Ok(Tensor::from_vec(v, (1, ch, r, r), &Device::Cpu)?.to_dtype(dtype)?)
}

/// Splat: per-texel bilinear-weighted average of per-root latents (zero where no root
/// contributes).
fn splat(b: &Bilinear, latents: &[f32], resolution: usize, channels: usize) -> Vec<f32> {
    let t = resolution * resolution;
    let mut sum = vec![0f64; t * channels];
    let mut wsum = vec![0f64; t];
    for (i, (idx, w)) in b.host.iter().enumerate() {
        for k in 0..4 {
            let ti = idx[k] as usize;
            wsum[ti] += w[k] as f64;
            for c in 0..channels {
                sum[ti * channels + c] += w[k] as f64 * latents[i * channels + c] as f64;
            }
        }
    }
    (0..t * channels)
        .map(|i| if wsum[i / channels] > 1e-9 { (sum[i] / wsum[i / channels]) as f32 } else { 0.0 })
        .collect()
}

/// The latent map `M` (`R² × C`) minimising `Σ_i ‖B_i M − z_i‖² + λ Σ_{texel edges} ‖M_a − M_b‖²`:
/// bilinear samples at the roots reproduce the per-root latents `z` (`N × C`) as closely as a
/// smooth map allows. The splat average blends neighbouring roots' latents inside a texel;
/// this solve does not, so a decoded root starts near the codec's own reconstruction instead
/// of a mix of its neighbours. Solved per channel by conjugate gradients on the normal
/// equations (shared sparse matrix `BᵀB + λL`, SPD for λ > 0), starting from the splat, at
/// most `max_iters` iterations; deterministic (sequential sums).
pub fn solve_map(
    b: &Bilinear,
    latents: &[f32],
    resolution: usize,
    channels: usize,
    lambda: f64,
    max_iters: usize,
) -> Result<Vec<f32>, CodecError> {
    if !(lambda.is_finite() && lambda > 0.0) {
        return Err(CodecError::Config(format!("NST solve smoothness {lambda} must be positive and finite")));
    }
    let n = b.host.len();
    if latents.len() != n * channels {
        return Err(CodecError::Mismatch { what: "latent floats", expected: n * channels, got: latents.len() });
    }
    let r = resolution;
    let t = r * r;
    let start = splat(b, latents, r, channels);
    // A·x = Bᵀ(B x) + λ L x, with L the 4-neighbour grid Laplacian (Neumann border).
    let apply = |x: &[f64], out: &mut [f64]| {
        out.iter_mut().for_each(|o| *o = 0.0);
        for (idx, w) in &b.host {
            let s: f64 = (0..4).map(|k| w[k] as f64 * x[idx[k] as usize]).sum();
            for k in 0..4 {
                out[idx[k] as usize] += w[k] as f64 * s;
            }
        }
        for y in 0..r {
            for xx in 0..r {
                let i = y * r + xx;
                let mut acc = 0.0;
                for (ny, nx) in [(y.wrapping_sub(1), xx), (y + 1, xx), (y, xx.wrapping_sub(1)), (y, xx + 1)] {
                    if ny < r && nx < r {
                        acc += x[i] - x[ny * r + nx];
                    }
                }
                out[i] += lambda * acc;
            }
        }
    };
    let dot = |a: &[f64], c: &[f64]| a.iter().zip(c).map(|(x, y)| x * y).sum::<f64>();
    let mut map = start.clone();
    let (mut x, mut rhs, mut res, mut p, mut ap) =
        (vec![0f64; t], vec![0f64; t], vec![0f64; t], vec![0f64; t], vec![0f64; t]);
    for ch in 0..channels {
        rhs.iter_mut().for_each(|v| *v = 0.0);
        for (i, (idx, w)) in b.host.iter().enumerate() {
            let z = latents[i * channels + ch] as f64;
            for k in 0..4 {
                rhs[idx[k] as usize] += w[k] as f64 * z;
            }
        }
        for i in 0..t {
            x[i] = start[i * channels + ch] as f64;
        }
        apply(&x, &mut ap);
        for i in 0..t {
            res[i] = rhs[i] - ap[i];
            p[i] = res[i];
        }
        let tol = 1e-10 * dot(&rhs, &rhs).max(1e-30);
        let mut rr = dot(&res, &res);
        for _ in 0..max_iters {
            if rr <= tol {
                break;
            }
            apply(&p, &mut ap);
            let pap = dot(&p, &ap);
            if pap <= 0.0 || !pap.is_finite() {
                break;
            }
            let alpha = rr / pap;
            for i in 0..t {
                x[i] += alpha * p[i];
                res[i] -= alpha * ap[i];
            }
            let rr_new = dot(&res, &res);
            let beta = rr_new / rr;
            rr = rr_new;
            for i in 0..t {
                p[i] = res[i] + beta * p[i];
            }
        }
        for i in 0..t {
            map[i * channels + ch] = x[i] as f32;
        }
    }
    if map.iter().any(|v| !v.is_finite()) {
        return Err(CodecError::Diverged("NST least-squares init"));
    }
    Ok(map)
}

/// Fits a latent map to a groom. `strands`: the target guides (100 points each, world);
/// `uvs`, `frames`: each root's scalp UV and frame. Returns the fitted map and a report;
/// the report's final error is measured on strands decoded through [`Nst::decode`].
pub fn fit_nst(
    codec: &StrandCodec,
    strands: &StrandSet,
    uvs: &[Vec2],
    frames: &[RootFrame],
    cfg: &FitConfig,
    mut progress: impl FnMut(&str),
) -> Result<(Nst, FitReport), CodecError> {
    let start = Instant::now();
    let n = strands.num_strands();
    if n == 0 {
        return Err(CodecError::Strands("no strands to fit".into()));
    }
    check_frames(frames, n)?;
    if uvs.len() != n {
        return Err(CodecError::Mismatch { what: "root uvs", expected: n, got: uvs.len() });
    }
    let codec = codec.detached();
    let c = codec.latent_dim();
    let r = cfg.resolution;
    let (roots, disp) = to_local(strands, frames)?;
    let bil = Bilinear::new(uvs, r, DType::F32)?;
    let target = local_points_tensor(&disp, DType::F32)?;
    let toc = target_oc(&target, &cfg.loss)?;

    let gen = match cfg.kind {
        NstKind::Direct => {
            let init = if cfg.init_from_encoder {
                let z = codec.encode_local(&disp)?;
                match cfg.init_solve_smoothness {
                    Some(lambda) => solve_map(&bil, &z, r, c, lambda, 200)?,
                    None => splat(&bil, &z, r, c),
                }
            } else {
                vec![0.0; r * r * c]
            };
            Generator::Direct(Var::from_vec(init, (r * r, c), &Device::Cpu)?)
        }
        NstKind::Fourier { frequencies, hidden } => {
            if frequencies == 0 || frequencies > 16 || hidden == 0 || hidden > 1024 {
                return Err(CodecError::Config("Fourier NST: frequencies in 1..=16, hidden in 1..=1024".into()));
            }
            let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
            let mut layer = |cin: usize, cout: usize, k: usize, gain: f32| -> Result<(Var, Var), CodecError> {
                let a = gain * (3.0 / (cin * k * k) as f32).sqrt();
                let w: Vec<f32> = (0..cout * cin * k * k).map(|_| rng.gen_range(-a..a)).collect();
                Ok((Var::from_vec(w, (cout, cin, k, k), &Device::Cpu)?, Var::zeros(cout, DType::F32, &Device::Cpu)?))
            };
            let layers = vec![
                layer(4 * frequencies, hidden, 3, 1.0)?,
                layer(hidden, hidden, 3, 1.0)?,
                layer(hidden, c, 1, 0.5)?,
            ];
            Generator::Fourier { pe: fourier_grid(r, frequencies, DType::F32)?, layers, resolution: r, channels: c }
        }
    };
    let eval = |map: &Tensor| -> Result<ErrorStats, CodecError> {
        let z = bil.sample(map)?.detach();
        let rec = codec.decode_local_slice(&z.flatten_all()?.to_vec1::<f32>()?)?;
        Ok(error_stats(&disp, &rec))
    };
    let initial = eval(&gen.map()?)?;
    if let Generator::Direct(var) = &gen {
        // The direct map runs on the hand-written decoder and loss (src/fast.rs,
        // loss::fit_loss_host): same function and gradients as the candle graph below,
        // several times faster per step.
        let mut map = var.as_tensor().flatten_all()?.to_vec1::<f32>()?;
        let (steps_done, curve) = fit_direct_fast(&codec, &bil, &disp, &mut map, cfg, start, &mut progress)?;
        return finish_fit(
            &codec,
            Nst { resolution: r, channels: c, map },
            uvs,
            &roots,
            frames,
            &disp,
            cfg,
            start,
            FitRun { steps_done, initial, curve },
        );
    }
    let params = ParamsAdamW { lr: cfg.lr, weight_decay: 0.0, ..ParamsAdamW::default() };
    let mut opt = AdamW::new(gen.vars(), params)?;
    let mut curve = Vec::new();
    let mut steps_done = 0;
    for step in 0..cfg.steps {
        if start.elapsed().as_secs_f64() > cfg.max_seconds {
            break;
        }
        opt.set_learning_rate(scheduled_lr(cfg.lr, &cfg.lr_drops, step, cfg.steps));
        let z = bil.sample(&gen.map()?)?;
        let pred = codec.decode_local(&z)?;
        let terms = strand_loss(&pred, &target, Some(&toc), &cfg.loss)?;
        let lv = terms.total.to_scalar::<f32>()? as f64;
        if !lv.is_finite() {
            return Err(CodecError::Diverged("NST fit"));
        }
        opt.backward_step(&terms.total)?;
        steps_done = step + 1;
        if step % cfg.log_every.max(1) == 0 || steps_done == cfg.steps {
            let p = FitStep {
                step,
                seconds: start.elapsed().as_secs_f64(),
                loss: lv,
                position_mm: terms.position.to_scalar::<f32>()? as f64 * cfg.loss.position_unit * 1000.0,
            };
            progress(&format!(
                "fit step {:>4}  {:>5.1}s  L_fit {:.4}  point err {:.3} mm",
                p.step, p.seconds, p.loss, p.position_mm
            ));
            curve.push(p);
        }
    }
    let map = gen.map()?.detach().flatten_all()?.to_vec1::<f32>()?;
    let nst = Nst { resolution: r, channels: c, map };
    finish_fit(&codec, nst, uvs, &roots, frames, &disp, cfg, start, FitRun { steps_done, initial, curve })
}

/// What the optimisation loop of a fit hands to [`finish_fit`].
struct FitRun {
    steps_done: usize,
    initial: ErrorStats,
    curve: Vec<FitStep>,
}

/// Decodes the fitted map through the public decode path and measures its error.
#[allow(clippy::too_many_arguments)]
fn finish_fit(
    codec: &StrandCodec,
    nst: Nst,
    uvs: &[Vec2],
    roots: &[Vec3],
    frames: &[RootFrame],
    disp: &[f32],
    cfg: &FitConfig,
    start: Instant,
    run: FitRun,
) -> Result<(Nst, FitReport), CodecError> {
    let decoded = nst.decode(codec, uvs, roots, frames)?;
    // Final error on world strands, through the public decode path.
    let (_, dec_disp) = to_local(&decoded, frames)?;
    let final_error = error_stats(disp, &dec_disp);
    let report = FitReport {
        config: cfg.clone(),
        strands: roots.len(),
        steps_done: run.steps_done,
        seconds: start.elapsed().as_secs_f64(),
        initial: run.initial,
        final_error,
        curve: run.curve,
    };
    Ok((nst, report))
}

/// Adam on a direct latent map with the hand-written decoder and L_fit (bilinear sample →
/// [`FastDecoder`] → [`fit_loss_host`] and back). Returns the steps run and the logged curve.
fn fit_direct_fast(
    codec: &StrandCodec,
    bil: &Bilinear,
    disp: &[f32],
    map: &mut [f32],
    cfg: &FitConfig,
    start: Instant,
    progress: &mut impl FnMut(&str),
) -> Result<(usize, Vec<FitStep>), CodecError> {
    let c = codec.latent_dim();
    let fast = FastDecoder::<f32>::from_codec(codec)?;
    let target = HostTarget::new(local_points_host(disp), &cfg.loss);
    let mut adam = HostAdam::new(map.len());
    let (mut z, mut pts, mut gpts, mut gz) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut gmap = vec![0f32; map.len()];
    let mut tape = DecoderTape::new();
    let mut curve = Vec::new();
    let mut steps_done = 0;
    for step in 0..cfg.steps {
        if start.elapsed().as_secs_f64() > cfg.max_seconds {
            break;
        }
        bil.sample_host_into(map, c, &mut z);
        fast.forward(&z, &mut pts, &mut tape)?;
        let terms = fit_loss_host(&pts, &target, &cfg.loss, &mut gpts);
        if !terms.total.is_finite() {
            return Err(CodecError::Diverged("NST fit"));
        }
        fast.backward(&mut tape, &gpts, &mut gz)?;
        bil.scatter_host(&gz, c, &mut gmap);
        // Progress through the schedule: by steps, or by the time budget when that binds
        // first (so a time-limited fit still takes its learning-rate drops). With an
        // infinite budget (the pipeline) the schedule is by steps only and deterministic.
        let mut progress_frac = step as f64 / cfg.steps as f64;
        if cfg.max_seconds.is_finite() && cfg.max_seconds > 0.0 {
            progress_frac = progress_frac.max(start.elapsed().as_secs_f64() / cfg.max_seconds);
        }
        adam.step(map, &gmap, lr_at_progress(cfg.lr, &cfg.lr_drops, progress_frac));
        steps_done = step + 1;
        if step % cfg.log_every.max(1) == 0 || steps_done == cfg.steps {
            let p = FitStep {
                step,
                seconds: start.elapsed().as_secs_f64(),
                loss: terms.total,
                position_mm: terms.position * cfg.loss.position_unit * 1000.0,
            };
            progress(&format!(
                "fit step {:>4}  {:>5.1}s  L_fit {:.4}  point err {:.3} mm",
                p.step, p.seconds, p.loss, p.position_mm
            ));
            curve.push(p);
        }
    }
    Ok((steps_done, curve))
}

/// A latent map's decoder with gradients, for optimising the map under losses computed
/// elsewhere (on the host): [`NstDecoder::forward`] decodes the world points of every root
/// and keeps what the backward needs; [`NstDecoder::backward`] takes `dL/dpoints` (one
/// vector per point, roots included and ignored: they are fixed) and returns `dL/dmap`.
/// Runs on the hand-written decoder ([`FastDecoder`]): bilinear sample → decoder → root
/// frame rotation + root offset, and the transposes of those steps in reverse.
pub struct NstDecoder {
    fast: FastDecoder<f32>,
    bil: Bilinear,
    roots: Vec<Vec3>,
    frames: Vec<RootFrame>,
    resolution: usize,
    channels: usize,
    /// Tapes returned by [`NstDecoder::backward`], reused by the next forward.
    spare: std::sync::Mutex<Vec<DecoderTape<f32>>>,
}

/// One forward pass of [`NstDecoder`]: the decoded strands and the decoder's tape.
pub struct DecodedMap {
    tape: DecoderTape<f32>,
    /// The decoded world strands (100 points each, root first, in root order).
    pub strands: StrandSet,
}

impl NstDecoder {
    /// A decoder for roots at `uvs` (in `[0, 1]²`) with world positions `roots` and frames
    /// `frames`, on a `resolution²` map with the codec's latent size.
    pub fn new(
        codec: &StrandCodec,
        uvs: &[Vec2],
        roots: &[Vec3],
        frames: &[RootFrame],
        resolution: usize,
    ) -> Result<NstDecoder, CodecError> {
        if uvs.len() != roots.len() {
            return Err(CodecError::Mismatch { what: "root uvs", expected: roots.len(), got: uvs.len() });
        }
        check_frames(frames, roots.len())?;
        Ok(NstDecoder {
            fast: FastDecoder::from_codec(codec)?,
            bil: Bilinear::new(uvs, resolution, DType::F32)?,
            channels: codec.latent_dim(),
            roots: roots.to_vec(),
            frames: frames.to_vec(),
            resolution,
            spare: std::sync::Mutex::new(Vec::new()),
        })
    }

    /// Floats in a map this decoder reads (`resolution² × latent`).
    pub fn map_len(&self) -> usize {
        self.resolution * self.resolution * self.channels
    }

    fn check(&self, map: &[f32]) -> Result<(), CodecError> {
        if map.len() != self.map_len() {
            return Err(CodecError::Mismatch { what: "latent map floats", expected: self.map_len(), got: map.len() });
        }
        Ok(())
    }

    /// World strands from local points (`N × 297` component-major): `root + x T + y B + z N`.
    fn to_world(&self, local: &[f32]) -> Result<StrandSet, CodecError> {
        use crate::frame::{POINTS, SEGMENTS};
        let mut pts = Vec::with_capacity(self.roots.len() * POINTS);
        for (i, (root, f)) in self.roots.iter().zip(&self.frames).enumerate() {
            let p = &local[i * 3 * SEGMENTS..(i + 1) * 3 * SEGMENTS];
            pts.push(*root);
            for j in 0..SEGMENTS {
                pts.push(*root + f.t * p[j] + f.b * p[SEGMENTS + j] + f.n * p[2 * SEGMENTS + j]);
            }
        }
        StrandSet::from_uniform(pts, POINTS).map_err(|e| CodecError::Strands(format!("decoded strands: {e}")))
    }

    fn decode_with(&self, map: &[f32], tape: &mut DecoderTape<f32>) -> Result<StrandSet, CodecError> {
        self.check(map)?;
        let z = self.bil.sample_host(map, self.channels);
        let mut local = Vec::new();
        self.fast.forward(&z, &mut local, tape)?;
        self.to_world(&local)
    }

    /// Decodes every root's strand from `map`, keeping what [`NstDecoder::backward`] needs.
    pub fn forward(&self, map: &[f32]) -> Result<DecodedMap, CodecError> {
        let mut tape = self.spare.lock().ok().and_then(|mut v| v.pop()).unwrap_or_default();
        let strands = self.decode_with(map, &mut tape)?;
        Ok(DecodedMap { tape, strands })
    }

    /// `dL/dmap` (`resolution² × latent` floats) for `dL/dpoints` = `grad` (one per decoded
    /// point, strand-major).
    pub fn backward(&self, decoded: DecodedMap, grad: &[Vec3]) -> Result<Vec<f32>, CodecError> {
        use crate::frame::{POINTS, SEGMENTS};
        let n = self.roots.len() * POINTS;
        if grad.len() != n {
            return Err(CodecError::Mismatch { what: "point gradients", expected: n, got: grad.len() });
        }
        // World → local: dL/d(x, y, z) = (T · g, B · g, N · g); the root's gradient is dropped.
        let mut local = vec![0f32; self.roots.len() * 3 * SEGMENTS];
        for (i, f) in self.frames.iter().enumerate() {
            let l = &mut local[i * 3 * SEGMENTS..(i + 1) * 3 * SEGMENTS];
            for j in 0..SEGMENTS {
                let g = grad[i * POINTS + j + 1];
                l[j] = f.t.dot(g);
                l[SEGMENTS + j] = f.b.dot(g);
                l[2 * SEGMENTS + j] = f.n.dot(g);
            }
        }
        let mut tape = decoded.tape;
        let mut gz = Vec::new();
        self.fast.backward(&mut tape, &local, &mut gz)?;
        let mut gm = vec![0f32; self.map_len()];
        self.bil.scatter_host(&gz, self.channels, &mut gm);
        if let Ok(mut v) = self.spare.lock() {
            v.push(tape);
        }
        Ok(gm)
    }

    /// Decodes without a graph.
    pub fn decode(&self, map: &[f32]) -> Result<StrandSet, CodecError> {
        let mut tape = self.spare.lock().ok().and_then(|mut v| v.pop()).unwrap_or_default();
        let out = self.decode_with(map, &mut tape);
        if let Ok(mut v) = self.spare.lock() {
            v.push(tape);
        }
        out
    }
}
