//! The strand-aware texture field (the paper's supplement, DESIGN.md): a colour per strand
//! point from (root scalp UV, position along the strand h ∈ [−1, 1]) through a
//! multi-resolution hash grid (instant-ngp) plus the unit strand orientation through a
//! frequency encoding, then a small MLP (one hidden layer, 64 wide) and a sigmoid to RGB.
//!
//! The inputs are fixed while the texture is optimised (the geometry is frozen), so the
//! grid's corner indices, trilinear weights and the orientation encoding are computed once
//! per groom ([`FieldInputs`]); the forward pass is then the hash-grid lookup (a weighted sum
//! of table rows) and the MLP. On the CPU the lookup is one explicit operation with its own
//! backward ([`crate::hashgrid`]); elsewhere (CUDA) it is a candle gather, multiply and sum
//! ([`GridLookup`]); both are candle graph operations, so `backward` reaches every parameter,
//! and they give the same values and gradients (tested). Parameters are seeded
//! (same seed ⇒ same field), and the dtype is the caller's (f32 for training, f64 for the
//! finite-difference tests).

use crate::hashgrid::{GridCorners, HashGridLookup};
use crate::GuideError;
use candle_core::{DType, Device, Result as CResult, Tensor, Var};
use glam::{Vec2, Vec3};
use rand::{Rng, SeedableRng};
use std::sync::{Arc, OnceLock};
use strandhead_geom::StrandSet;

/// Sizes of the field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextureFieldConfig {
    /// Hash-grid levels L.
    pub levels: usize,
    /// Features per level F.
    pub features: usize,
    /// log2 of the entries per level T.
    pub log2_table: u32,
    /// Coarsest and finest grid resolution (geometric in between).
    pub base_resolution: usize,
    pub max_resolution: usize,
    /// Octaves of the orientation's frequency encoding (sin, cos of 2^k π o, k < this).
    pub frequencies: usize,
    /// Hidden width of the MLP.
    pub hidden: usize,
    /// Seed of the initial parameters.
    pub seed: u64,
}

impl Default for TextureFieldConfig {
    /// L = 8, F = 2, T = 2^15, resolutions 16 … 512, 4 octaves, 64 hidden.
    fn default() -> Self {
        Self {
            levels: 8,
            features: 2,
            log2_table: 15,
            base_resolution: 16,
            max_resolution: 512,
            frequencies: 4,
            hidden: 64,
            seed: 0,
        }
    }
}

impl TextureFieldConfig {
    fn validate(&self) -> Result<(), GuideError> {
        let bad = |m: String| Err(GuideError::Input(format!("texture field: {m}")));
        if self.levels == 0 || self.features == 0 || self.hidden == 0 {
            return bad(format!(
                "levels {}, features {}, hidden {} must be positive",
                self.levels, self.features, self.hidden
            ));
        }
        if !(4..=24).contains(&self.log2_table) {
            return bad(format!("log2_table {} outside 4..=24", self.log2_table));
        }
        if self.base_resolution < 1 || self.max_resolution < self.base_resolution || self.max_resolution > 1 << 16 {
            return bad(format!(
                "resolutions {}..{} must satisfy 1 <= base <= max <= 65536",
                self.base_resolution, self.max_resolution
            ));
        }
        if self.frequencies > 16 {
            return bad(format!("{} frequency octaves is more than 16", self.frequencies));
        }
        Ok(())
    }

    /// Grid resolution of level `l`.
    pub fn resolution(&self, l: usize) -> usize {
        if self.levels == 1 {
            return self.base_resolution;
        }
        let growth = (self.max_resolution as f64 / self.base_resolution as f64).ln() / (self.levels - 1) as f64;
        (self.base_resolution as f64 * (growth * l as f64).exp()).round() as usize
    }

    /// Width of the MLP's input: L·F grid features + 3(1 + 2·octaves) orientation values.
    pub fn input_width(&self) -> usize {
        self.levels * self.features + 3 * (1 + 2 * self.frequencies)
    }

    fn table_size(&self) -> usize {
        1 << self.log2_table
    }
}

/// The precomputed, constant inputs of the field for a set of strand points.
pub struct FieldInputs {
    points: usize,
    /// Per point, level and corner: the row of the stacked tables and its trilinear weight.
    grid: GridCorners,
    /// The same as candle tensors ((N·L·8) u32 rows, (N, L, 8) weights) for the
    /// candle-operations lookup, built on first use.
    gather: OnceLock<(Tensor, Tensor)>,
    /// (N, 3(1 + 2·octaves)) orientation encoding.
    orientation: Tensor,
}

/// Per-point positions along the strand, h = −1 at the root … +1 at the tip.
pub fn along_strand(j: usize, points: usize) -> f32 {
    if points < 2 {
        return 0.0;
    }
    -1.0 + 2.0 * j as f32 / (points - 1) as f32
}

/// The unit orientation at each point of a strand: the direction to the next point (the last
/// point copies the previous one), as in the prismatization.
fn orientations(strand: &[Vec3], out: &mut Vec<Vec3>) {
    let n = strand.len();
    for j in 0..n {
        let d = if j + 1 < n {
            strand[j + 1] - strand[j]
        } else if n >= 2 {
            strand[n - 1] - strand[n - 2]
        } else {
            Vec3::Y
        };
        out.push(d.normalize_or_zero());
    }
}

impl FieldInputs {
    /// Inputs for every point of `strands`; `root_uv[i]` is strand i's root on the scalp UV
    /// chart (values outside [0, 1] are clamped).
    pub fn new(
        cfg: &TextureFieldConfig,
        strands: &StrandSet,
        root_uv: &[Vec2],
        dtype: DType,
        device: &Device,
    ) -> Result<Self, GuideError> {
        cfg.validate()?;
        if root_uv.len() != strands.num_strands() {
            return Err(GuideError::Input(format!("{} root UVs for {} strands", root_uv.len(), strands.num_strands())));
        }
        if strands.is_empty() {
            return Err(GuideError::Input("texture field: no strands".into()));
        }
        strands.check_finite().map_err(|e| GuideError::Input(format!("texture field strands: {e}")))?;
        if let Some(i) = root_uv.iter().position(|u| !u.is_finite()) {
            return Err(GuideError::Input(format!("root UV of strand {i} is not finite")));
        }
        let n = strands.num_points();
        let mut uvh = Vec::with_capacity(n);
        let mut dirs = Vec::with_capacity(n);
        for (i, s) in strands.iter().enumerate() {
            let uv = root_uv[i].clamp(Vec2::ZERO, Vec2::ONE);
            for j in 0..s.len() {
                uvh.push(Vec3::new(uv.x, uv.y, 0.5 * (along_strand(j, s.len()) + 1.0)));
            }
            orientations(s, &mut dirs);
        }
        Self::from_parts(cfg, &uvh, &dirs, dtype, device)
    }

    /// Inputs from explicit per-point grid coordinates in [0, 1]³ (u, v, (h + 1)/2) and unit
    /// orientations.
    pub fn from_parts(
        cfg: &TextureFieldConfig,
        uvh: &[Vec3],
        dirs: &[Vec3],
        dtype: DType,
        device: &Device,
    ) -> Result<Self, GuideError> {
        cfg.validate()?;
        if uvh.len() != dirs.len() || uvh.is_empty() {
            return Err(GuideError::Input(format!("{} grid positions for {} orientations", uvh.len(), dirs.len())));
        }
        let n = uvh.len();
        let (levels, t) = (cfg.levels, cfg.table_size());
        let mut corners = Vec::with_capacity(n * levels * 8);
        let mut weights = Vec::with_capacity(n * levels * 8);
        for x in uvh {
            let x = x.clamp(Vec3::ZERO, Vec3::ONE);
            for l in 0..levels {
                let r = cfg.resolution(l);
                let s = x * r as f32;
                let cell = s.floor().min(Vec3::splat((r - 1) as f32)).max(Vec3::ZERO);
                let f = s - cell;
                let c = [cell.x as u64, cell.y as u64, cell.z as u64];
                let dense = ((r + 1) as u64).pow(3) <= t as u64;
                for k in 0..8u64 {
                    let b = [k & 1, (k >> 1) & 1, (k >> 2) & 1];
                    let ix = [c[0] + b[0], c[1] + b[1], c[2] + b[2]];
                    let slot = if dense {
                        let side = (r + 1) as u64;
                        ix[0] + side * (ix[1] + side * ix[2])
                    } else {
                        // instant-ngp's spatial hash.
                        (ix[0] ^ ix[1].wrapping_mul(2_654_435_761) ^ ix[2].wrapping_mul(805_459_861)) % t as u64
                    };
                    corners.push((l * t) as u32 + slot as u32);
                    let w = |a: usize| if b[a] == 1 { f[a] } else { 1.0 - f[a] };
                    weights.push(w(0) * w(1) * w(2));
                }
            }
        }
        let octaves = cfg.frequencies;
        let width = 3 * (1 + 2 * octaves);
        let mut enc = Vec::with_capacity(n * width);
        for d in dirs {
            let d = d.normalize_or_zero();
            enc.extend_from_slice(&d.to_array());
            for k in 0..octaves {
                let a = std::f32::consts::PI * (1u32 << k) as f32;
                enc.extend(d.to_array().iter().map(|v| (a * v).sin()));
                enc.extend(d.to_array().iter().map(|v| (a * v).cos()));
            }
        }
        Ok(Self {
            points: n,
            grid: GridCorners {
                points: n,
                levels,
                features: cfg.features,
                table_size: t,
                corners: Arc::from(corners),
                weights: Arc::from(weights),
            },
            gather: OnceLock::new(),
            orientation: Tensor::from_vec(enc, (n, width), device)?.to_dtype(dtype)?,
        })
    }

    /// The corner rows and weights as tensors on the inputs' device, in their dtype.
    fn gather_tensors(&self) -> CResult<&(Tensor, Tensor)> {
        if let Some(t) = self.gather.get() {
            return Ok(t);
        }
        let (dev, g) = (self.orientation.device(), &self.grid);
        let corners = Tensor::from_slice(&g.corners, g.corners.len(), dev)?;
        let weights =
            Tensor::from_slice(&g.weights, (g.points, g.levels, 8), dev)?.to_dtype(self.orientation.dtype())?;
        Ok(self.gather.get_or_init(|| (corners, weights)))
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points
    }

    /// Whether there are no points (never, once built).
    pub fn is_empty(&self) -> bool {
        self.points == 0
    }
}

/// How [`TextureField::forward`] evaluates the hash-grid lookup.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum GridLookup {
    /// The explicit lookup operation ([`crate::hashgrid`]) on the CPU, candle operations on
    /// other devices (the explicit operation has no GPU kernel).
    #[default]
    Auto,
    /// Always candle operations (gather, broadcast multiply, sum): the reference the explicit
    /// operation is tested against, and the before/after baseline of `field_fit_cost`.
    CandleOps,
}

/// The field's parameters.
pub struct TextureField {
    cfg: TextureFieldConfig,
    lookup: GridLookup,
    /// (L·T, F) stacked hash tables.
    table: Var,
    w1: Var,
    b1: Var,
    w2: Var,
    b2: Var,
}

fn uniform(rng: &mut impl Rng, n: usize, a: f64) -> Vec<f32> {
    (0..n).map(|_| rng.gen_range(-a..a) as f32).collect()
}

impl TextureField {
    /// A seeded field: tables U(−1e−4, 1e−4) (instant-ngp), layers U(±1/√fan_in).
    pub fn new(cfg: &TextureFieldConfig, dtype: DType, device: &Device) -> Result<Self, GuideError> {
        cfg.validate()?;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x7e57_u64);
        let (rows, f, i, h) = (cfg.levels * cfg.table_size(), cfg.features, cfg.input_width(), cfg.hidden);
        let var = |v: Vec<f32>, shape: &[usize]| -> CResult<Var> {
            Var::from_tensor(&Tensor::from_vec(v, shape, device)?.to_dtype(dtype)?)
        };
        let a1 = 1.0 / (i as f64).sqrt();
        let a2 = 1.0 / (h as f64).sqrt();
        Ok(Self {
            cfg: *cfg,
            lookup: GridLookup::Auto,
            table: var(uniform(&mut rng, rows * f, 1e-4), &[rows, f])?,
            w1: var(uniform(&mut rng, i * h, a1), &[i, h])?,
            b1: var(uniform(&mut rng, h, a1), &[h])?,
            w2: var(uniform(&mut rng, h * 3, a2), &[h, 3])?,
            b2: var(uniform(&mut rng, 3, a2), &[3])?,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &TextureFieldConfig {
        &self.cfg
    }

    /// Every parameter (hash tables, then the MLP's weights and biases).
    pub fn vars(&self) -> Vec<Var> {
        vec![self.table.clone(), self.w1.clone(), self.b1.clone(), self.w2.clone(), self.b2.clone()]
    }

    /// Number of scalar parameters.
    pub fn parameter_count(&self) -> usize {
        self.vars().iter().map(|v| v.elem_count()).sum()
    }

    /// Chooses how the hash-grid lookup is evaluated (same values either way).
    pub fn set_lookup(&mut self, lookup: GridLookup) {
        self.lookup = lookup;
    }

    /// The (N, L·F) interpolated hash-grid features of the inputs.
    fn grid_features(&self, x: &FieldInputs) -> CResult<Tensor> {
        let g = &x.grid;
        if (g.levels, g.features, g.table_size) != (self.cfg.levels, self.cfg.features, self.cfg.table_size()) {
            candle_core::bail!("texture field: inputs were built for another field configuration")
        }
        let table = self.table.as_tensor();
        if self.lookup == GridLookup::Auto && table.device().is_cpu() {
            return table.apply_op1(HashGridLookup(g.clone()));
        }
        let (corners, weights) = x.gather_tensors()?;
        table
            .index_select(corners, 0)?
            .reshape((g.points, g.levels, 8, g.features))?
            .broadcast_mul(&weights.unsqueeze(3)?)?
            .sum(2)?
            .reshape((g.points, g.levels * g.features))
    }

    /// RGB in (0, 1) per input point, (N, 3), differentiable in the parameters.
    pub fn forward(&self, x: &FieldInputs) -> CResult<Tensor> {
        let grid = self.grid_features(x)?;
        let input = Tensor::cat(&[&grid, &x.orientation], 1)?;
        let hidden = input.matmul(self.w1.as_tensor())?.broadcast_add(self.b1.as_tensor())?.relu()?;
        let logits = hidden.matmul(self.w2.as_tensor())?.broadcast_add(self.b2.as_tensor())?;
        // σ(x) = 1/(1 + e^−x), from basic operations so that every dtype has a backward. The
        // clamp keeps e^−x finite: at |x| > 30 σ' < 1e−13, and an infinite e^−x would make the
        // backward 0·∞ = NaN (a large learning rate reached it).
        (logits.clamp(-30.0, 30.0)?.neg()?.exp()? + 1.0)?.recip()
    }

    /// Colours as plain `[r, g, b]` per point.
    pub fn colours(&self, x: &FieldInputs) -> Result<Vec<[f32; 3]>, GuideError> {
        let c: Vec<f32> = self.forward(x)?.to_dtype(DType::F32)?.flatten_all()?.to_vec1()?;
        Ok(c.chunks_exact(3).map(|v| [v[0], v[1], v[2]]).collect())
    }

    /// Back-propagates a per-point colour gradient dL/dcolour (N × 3, e.g. from the colour
    /// render pass's backward) into the parameters: returns the candle gradient store of
    /// `Σ colour · grad`.
    pub fn backward(&self, x: &FieldInputs, grad: &[[f32; 3]]) -> Result<candle_core::backprop::GradStore, GuideError> {
        if grad.len() != x.points {
            return Err(GuideError::Input(format!("{} colour gradients for {} points", grad.len(), x.points)));
        }
        let c = self.forward(x)?;
        let g = Tensor::from_slice(grad.as_flattened(), (x.points, 3), c.device())?.to_dtype(c.dtype())?;
        Ok((c * g)?.sum_all()?.backward()?)
    }

    /// Fits the field to target colours (N × 3, in [0, 1]) by Adam on the mean squared error,
    /// full batch; returns the RMS and the largest per-channel error after the last step.
    pub fn fit(
        &mut self,
        x: &FieldInputs,
        target: &[[f32; 3]],
        steps: usize,
        learning_rate: f64,
    ) -> Result<FitReport, GuideError> {
        if target.len() != x.points {
            return Err(GuideError::Input(format!("{} target colours for {} points", target.len(), x.points)));
        }
        if let Some(i) = target.iter().position(|c| c.iter().any(|v| !v.is_finite())) {
            return Err(GuideError::Input(format!("target colour {i} is not finite")));
        }
        let dtype = self.table.dtype();
        let dev = self.table.device().clone();
        let y = Tensor::from_slice(target.as_flattened(), (x.points, 3), &dev)?.to_dtype(dtype)?;
        // Start the output bias at the logit of the mean target colour, so that Adam spends its
        // steps on the variations rather than on leaving σ(·) ≈ 0.5.
        let mean: Vec<f64> = (0..3)
            .map(|c| target.iter().map(|t| t[c] as f64).sum::<f64>() / target.len().max(1) as f64)
            .map(|m| m.clamp(1e-3, 1.0 - 1e-3))
            .collect();
        let logit: Vec<f32> = mean.iter().map(|m| (m / (1.0 - m)).ln() as f32).collect();
        self.b2.set(&Tensor::from_vec(logit, 3, &dev)?.to_dtype(dtype)?)?;
        let mut opt = FieldAdam::new(self, learning_rate)?;
        for _ in 0..steps {
            let loss = (self.forward(x)? - &y)?.sqr()?.mean_all()?;
            opt.step(&loss.backward()?)?;
        }
        let err: Vec<f32> = (self.forward(x)? - &y)?.to_dtype(DType::F32)?.flatten_all()?.to_vec1()?;
        let rms = (err.iter().map(|e| (*e as f64).powi(2)).sum::<f64>() / err.len() as f64).sqrt();
        let max = err.iter().fold(0.0f32, |m, e| m.max(e.abs()));
        Ok(FitReport { steps, rms, max: max as f64 })
    }
}

/// Adam without weight decay (β₁ = 0.9, β₂ = 0.999, ε = 1e−8, bias-corrected) over a field's
/// parameters, one pass over each tensor per step. The same update as candle's `AdamW` with
/// `weight_decay: 0` (tested), without its dozen full-size temporaries per tensor: the hash
/// tables hold L·T·F = 524 288 values by default and most of a step's time went there.
/// The moments are kept in f64.
pub struct FieldAdam {
    learning_rate: f64,
    step: i32,
    state: Vec<(Var, Vec<f64>, Vec<f64>)>,
}

impl FieldAdam {
    const BETA1: f64 = 0.9;
    const BETA2: f64 = 0.999;
    const EPS: f64 = 1e-8;

    /// Zero moments for every parameter of `field`.
    pub fn new(field: &TextureField, learning_rate: f64) -> Result<Self, GuideError> {
        if !(learning_rate > 0.0 && learning_rate.is_finite()) {
            return Err(GuideError::Input(format!("learning rate {learning_rate} must be positive")));
        }
        let state = field.vars().into_iter().map(|v| (v.clone(), vec![0.0; v.elem_count()], vec![0.0; v.elem_count()]));
        Ok(Self { learning_rate, step: 0, state: state.collect() })
    }

    /// One update from `grads` (parameters without a gradient are left alone, as candle does).
    pub fn step(&mut self, grads: &candle_core::backprop::GradStore) -> Result<(), GuideError> {
        self.step += 1;
        let lr = self.learning_rate;
        let scale_m = 1.0 / (1.0 - Self::BETA1.powi(self.step));
        let scale_v = 1.0 / (1.0 - Self::BETA2.powi(self.step));
        for (var, m, v) in &mut self.state {
            let Some(g) = grads.get(var) else { continue };
            let g: Vec<f64> = g.to_dtype(DType::F64)?.flatten_all()?.to_vec1()?;
            let mut theta: Vec<f64> = var.as_tensor().to_dtype(DType::F64)?.flatten_all()?.to_vec1()?;
            for (((p, g), m), v) in theta.iter_mut().zip(&g).zip(m.iter_mut()).zip(v.iter_mut()) {
                *m = Self::BETA1 * *m + (1.0 - Self::BETA1) * g;
                *v = Self::BETA2 * *v + (1.0 - Self::BETA2) * g * g;
                *p -= lr * (*m * scale_m) / ((*v * scale_v).sqrt() + Self::EPS);
            }
            let t = Tensor::from_vec(theta, var.shape(), var.device())?.to_dtype(var.dtype())?;
            var.set(&t)?;
        }
        Ok(())
    }
}

/// A root and a tip colour per strand (linear RGB); the colour in between is the linear ramp.
pub type RootTip = ([f32; 3], [f32; 3]);

/// The field's colours along each strand summarised as a root and a tip colour: the
/// least-squares line c(h) = a + b·h through `samples` evenly spaced points (h ∈ [−1, 1]),
/// root = a − b, tip = a + b (exact when the field is linear along the strand).
pub fn strand_root_tip(
    field: &TextureField,
    strands: &StrandSet,
    root_uv: &[Vec2],
    samples: usize,
) -> Result<Vec<RootTip>, GuideError> {
    let samples = samples.max(2);
    let dev = field.table.device().clone();
    let x = FieldInputs::new(&field.cfg, &strands.resample(samples), root_uv, field.table.dtype(), &dev)?;
    let c = field.colours(&x)?;
    let hs: Vec<f32> = (0..samples).map(|j| along_strand(j, samples)).collect();
    let h2: f32 = hs.iter().map(|h| h * h).sum();
    Ok(c.chunks_exact(samples)
        .map(|cs| {
            let mut root = [0.0f32; 3];
            let mut tip = [0.0f32; 3];
            for ch in 0..3 {
                let a = cs.iter().map(|v| v[ch]).sum::<f32>() / samples as f32;
                let b = cs.iter().zip(&hs).map(|(v, h)| v[ch] * h).sum::<f32>() / h2;
                root[ch] = a - b;
                tip[ch] = a + b;
            }
            (root, tip)
        })
        .collect())
}

/// Fits a new field to per-strand root → tip colour ramps (the prior mode's melanin colours),
/// sampled at `samples` points per strand, with `steps` full-batch Adam steps of
/// `learning_rate`.
#[allow(clippy::too_many_arguments)]
pub fn fit_root_tip(
    cfg: &TextureFieldConfig,
    strands: &StrandSet,
    root_uv: &[Vec2],
    colours: &[RootTip],
    samples: usize,
    steps: usize,
    learning_rate: f64,
    device: &Device,
) -> Result<(TextureField, FitReport), GuideError> {
    if colours.len() != strands.num_strands() {
        return Err(GuideError::Input(format!("{} colours for {} strands", colours.len(), strands.num_strands())));
    }
    let samples = samples.max(2);
    let x = FieldInputs::new(cfg, &strands.resample(samples), root_uv, DType::F32, device)?;
    let target: Vec<[f32; 3]> = colours
        .iter()
        .flat_map(|(r, t)| {
            (0..samples).map(move |j| {
                let w = 0.5 * (along_strand(j, samples) + 1.0);
                [0, 1, 2].map(|c| r[c] + (t[c] - r[c]) * w)
            })
        })
        .collect();
    let mut field = TextureField::new(cfg, DType::F32, device)?;
    let report = field.fit(&x, &target, steps, learning_rate)?;
    Ok((field, report))
}

/// The result of [`TextureField::fit`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitReport {
    pub steps: usize,
    /// RMS error over all points and channels.
    pub rms: f64,
    /// Largest absolute per-channel error.
    pub max: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn groom(strands: usize, points: usize) -> (StrandSet, Vec<Vec2>) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut s = StrandSet::new();
        let mut uv = vec![];
        for _ in 0..strands {
            let u = Vec2::new(rng.gen(), rng.gen());
            let root = Vec3::new(u.x - 0.5, 0.1, u.y - 0.5);
            let bend: f32 = rng.gen_range(-1.0..1.0);
            s.push_strand_iter((0..points).map(|j| {
                let t = j as f32 * 0.01;
                root + Vec3::new(bend * t * t * 20.0, -t, 0.3 * t)
            }));
            uv.push(u);
        }
        (s, uv)
    }

    #[test]
    fn resolutions_are_geometric_and_inputs_are_partitions_of_unity() {
        let cfg = TextureFieldConfig::default();
        assert_eq!(cfg.resolution(0), 16);
        assert_eq!(cfg.resolution(7), 512);
        assert!((1..8).all(|l| cfg.resolution(l) > cfg.resolution(l - 1)));
        let (s, uv) = groom(5, 7);
        let x = FieldInputs::new(&cfg, &s, &uv, DType::F32, &Device::Cpu).unwrap();
        assert_eq!(x.len(), 35);
        // Trilinear weights of each point and level sum to 1; indices stay in their level's table.
        let w: Vec<f32> = x.grid.weights.chunks_exact(8).map(|w| w.iter().sum()).collect();
        assert!(w.iter().all(|v| (v - 1.0).abs() < 1e-5));
        let c = &x.grid.corners;
        let t = cfg.table_size() as u32;
        for (i, idx) in c.iter().enumerate() {
            let level = (i / 8) % cfg.levels;
            assert!(*idx >= level as u32 * t && *idx < (level as u32 + 1) * t);
        }
        let bad = TextureFieldConfig { log2_table: 30, ..cfg };
        assert!(TextureField::new(&bad, DType::F32, &Device::Cpu).is_err());
        assert!(FieldInputs::new(&cfg, &s, &uv[..3], DType::F32, &Device::Cpu).is_err());
    }

    #[test]
    fn field_is_seeded_and_in_unit_range() {
        let cfg = TextureFieldConfig { log2_table: 12, ..Default::default() };
        let (s, uv) = groom(4, 10);
        let x = FieldInputs::new(&cfg, &s, &uv, DType::F32, &Device::Cpu).unwrap();
        let a = TextureField::new(&cfg, DType::F32, &Device::Cpu).unwrap().colours(&x).unwrap();
        let b = TextureField::new(&cfg, DType::F32, &Device::Cpu).unwrap().colours(&x).unwrap();
        assert_eq!(a, b);
        assert!(a.iter().flatten().all(|v| *v > 0.0 && *v < 1.0));
        let other = TextureField::new(&TextureFieldConfig { seed: 1, ..cfg }, DType::F32, &Device::Cpu).unwrap();
        assert_ne!(other.colours(&x).unwrap(), a);
    }

    /// dL/dθ from `backward` against central differences in f64 of L = Σ c(θ)·G, for hash
    /// table entries that the points touch and for MLP weights.
    #[test]
    fn parameter_gradients_match_finite_differences() {
        let cfg = TextureFieldConfig { log2_table: 10, levels: 4, max_resolution: 64, seed: 5, ..Default::default() };
        let dev = Device::Cpu;
        let (s, uv) = groom(6, 8);
        let x = FieldInputs::new(&cfg, &s, &uv, DType::F64, &dev).unwrap();
        let field = TextureField::new(&cfg, DType::F64, &dev).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        // Larger table values than the init so the grid actually matters.
        let t: Vec<f64> = (0..field.table.elem_count()).map(|_| rng.gen_range(-0.5..0.5)).collect();
        field.table.set(&Tensor::from_vec(t, field.table.shape(), &dev).unwrap()).unwrap();
        let g: Vec<[f32; 3]> = (0..x.len()).map(|_| [rng.gen(), rng.gen(), rng.gen()]).collect();
        let loss = |f: &TextureField| -> f64 {
            let c = f.forward(&x).unwrap().flatten_all().unwrap().to_vec1::<f64>().unwrap();
            c.iter().zip(g.as_flattened()).map(|(a, b)| a * *b as f64).sum()
        };
        let grads = field.backward(&x, &g).unwrap();
        let corners = &x.grid.corners;
        let checks: Vec<(usize, usize)> = vec![
            (0, corners[0] as usize * cfg.features),
            (0, corners[8 * 3 + 5] as usize * cfg.features + 1),
            (1, 7),
            (1, 200),
            (2, 3),
            (3, 10),
            (4, 2),
        ];
        let mut worst = 0.0f64;
        for (vi, flat) in checks {
            let var = &field.vars()[vi];
            let analytic = grads.get(var).unwrap().flatten_all().unwrap().to_vec1::<f64>().unwrap()[flat];
            let base = var.as_tensor().flatten_all().unwrap().to_vec1::<f64>().unwrap();
            let h = 1e-6;
            let eval = |d: f64| {
                let mut v = base.clone();
                v[flat] += d;
                var.set(&Tensor::from_vec(v, var.shape(), &dev).unwrap()).unwrap();
                loss(&field)
            };
            let fd = (eval(h) - eval(-h)) / (2.0 * h);
            eval(0.0);
            assert!(analytic.abs() > 1e-8, "parameter {vi}/{flat} has no gradient");
            // f64 central differences with h = 1e-6 on a loss of size ~10 carry ~1e-9 of
            // rounding; the bound is that plus 1e-5 relative.
            let err = (analytic - fd).abs();
            worst = worst.max(err / fd.abs());
            assert!(err < 1e-8 + 1e-5 * fd.abs(), "parameter {vi}/{flat}: analytic {analytic}, fd {fd}");
        }
        assert!(worst < 1e-3);
    }

    fn random_table(field: &TextureField, seed: u64) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let t: Vec<f64> = (0..field.table.elem_count()).map(|_| rng.gen_range(-0.5..0.5)).collect();
        let t = Tensor::from_vec(t, field.table.shape(), field.table.device()).unwrap();
        field.table.set(&t.to_dtype(field.table.dtype()).unwrap()).unwrap();
    }

    fn max_abs_diff(a: &Tensor, b: &Tensor) -> f64 {
        let d = (a - b).unwrap().abs().unwrap().flatten_all().unwrap().max(0).unwrap();
        d.to_dtype(DType::F64).unwrap().to_scalar::<f64>().unwrap()
    }

    /// The explicit lookup (CPU) and the candle-operations lookup give the same colours and
    /// the same gradients for every parameter, in f64 (to rounding) and f32, on a field with
    /// both densely indexed and hashed levels.
    #[test]
    fn explicit_lookup_matches_candle_operations() {
        let cfg = TextureFieldConfig {
            log2_table: 10,
            levels: 6,
            base_resolution: 4,
            max_resolution: 128,
            seed: 2,
            ..Default::default()
        };
        assert!((cfg.resolution(0) + 1).pow(3) <= 1 << 10 && (cfg.resolution(5) + 1).pow(3) > 1 << 10);
        let (s, uv) = groom(30, 9);
        for (dtype, tol) in [(DType::F64, 1e-12), (DType::F32, 2e-6)] {
            let x = FieldInputs::new(&cfg, &s, &uv, dtype, &Device::Cpu).unwrap();
            let mut field = TextureField::new(&cfg, dtype, &Device::Cpu).unwrap();
            random_table(&field, 4);
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
            let g: Vec<[f32; 3]> = (0..x.len()).map(|_| [rng.gen(), rng.gen(), rng.gen()]).collect();
            let explicit = (field.forward(&x).unwrap(), field.backward(&x, &g).unwrap());
            field.set_lookup(GridLookup::CandleOps);
            let reference = (field.forward(&x).unwrap(), field.backward(&x, &g).unwrap());
            assert!(max_abs_diff(&explicit.0, &reference.0) < tol, "{dtype:?} colours differ");
            for (i, v) in field.vars().iter().enumerate() {
                let (a, b) = (explicit.1.get(v).unwrap(), reference.1.get(v).unwrap());
                let scale = b.abs().unwrap().flatten_all().unwrap().max(0).unwrap();
                let scale = scale.to_dtype(DType::F64).unwrap().to_scalar::<f64>().unwrap();
                assert!(scale > 0.0, "parameter {i} has no gradient");
                let d = max_abs_diff(a, b);
                assert!(d <= tol * scale.max(1.0), "{dtype:?} parameter {i}: gradients differ by {d} (scale {scale})");
            }
        }
    }

    /// The scatter is the lookup's adjoint, <lookup(t), g> = <t, scatter(g)>, and both ops
    /// refuse tensors of the wrong shape.
    #[test]
    fn scatter_is_the_adjoint_of_the_lookup() {
        use crate::hashgrid::{HashGridLookup, HashGridScatter};
        let cfg = TextureFieldConfig { log2_table: 8, levels: 3, max_resolution: 32, ..Default::default() };
        let (s, uv) = groom(7, 5);
        let x = FieldInputs::new(&cfg, &s, &uv, DType::F64, &Device::Cpu).unwrap();
        let g = &x.grid;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut rand = |n: usize, shape: (usize, usize)| {
            let v: Vec<f64> = (0..n).map(|_| rng.gen_range(-1.0..1.0)).collect();
            Tensor::from_vec(v, shape, &Device::Cpu).unwrap()
        };
        let t = rand(g.rows() * g.features, (g.rows(), g.features));
        let d = rand(g.points * g.levels * g.features, (g.points, g.levels * g.features));
        let lhs = (t.apply_op1(HashGridLookup(g.clone())).unwrap() * &d).unwrap().sum_all().unwrap();
        let rhs = (t.clone() * d.apply_op1(HashGridScatter(g.clone())).unwrap()).unwrap().sum_all().unwrap();
        let (lhs, rhs) = (lhs.to_scalar::<f64>().unwrap(), rhs.to_scalar::<f64>().unwrap());
        assert!((lhs - rhs).abs() < 1e-10 * lhs.abs().max(1.0), "{lhs} vs {rhs}");
        assert!(d.apply_op1(HashGridLookup(g.clone())).is_err());
        assert!(t.apply_op1(HashGridScatter(g.clone())).is_err());
    }

    /// Saturated outputs keep finite colours and gradients (no 0·∞ in the sigmoid's backward).
    #[test]
    fn saturated_field_has_finite_gradients() {
        let cfg = TextureFieldConfig { log2_table: 8, levels: 3, max_resolution: 32, ..Default::default() };
        let (s, uv) = groom(4, 5);
        let x = FieldInputs::new(&cfg, &s, &uv, DType::F32, &Device::Cpu).unwrap();
        let field = TextureField::new(&cfg, DType::F32, &Device::Cpu).unwrap();
        field.b2.set(&Tensor::new(&[-200.0f32, 0.0, 200.0], &Device::Cpu).unwrap()).unwrap();
        let c = field.colours(&x).unwrap();
        assert!(c.iter().all(|v| v[0] < 1e-6 && v[2] > 1.0 - 1e-6));
        let grads = field.backward(&x, &vec![[1.0; 3]; x.len()]).unwrap();
        for v in field.vars() {
            let g = grads.get(&v).unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap();
            assert!(g.iter().all(|x| x.is_finite()));
        }
    }

    /// Five steps of [`FieldAdam`] move every parameter as candle's AdamW (weight decay 0) does.
    #[test]
    fn field_adam_matches_candle_adamw() {
        use candle_nn::optim::{AdamW, Optimizer, ParamsAdamW};
        let cfg = TextureFieldConfig { log2_table: 8, levels: 3, max_resolution: 32, ..Default::default() };
        let (s, uv) = groom(10, 6);
        let x = FieldInputs::new(&cfg, &s, &uv, DType::F64, &Device::Cpu).unwrap();
        let (a, b) = (
            TextureField::new(&cfg, DType::F64, &Device::Cpu).unwrap(),
            TextureField::new(&cfg, DType::F64, &Device::Cpu).unwrap(),
        );
        random_table(&a, 6);
        random_table(&b, 6);
        let mut ours = FieldAdam::new(&a, 1e-2).unwrap();
        let params = ParamsAdamW { lr: 1e-2, weight_decay: 0.0, ..Default::default() };
        let mut theirs = AdamW::new(b.vars(), params).unwrap();
        let target = Tensor::full(0.3f64, (x.len(), 3), &Device::Cpu).unwrap();
        for _ in 0..5 {
            let loss =
                |f: &TextureField| (f.forward(&x).unwrap() - &target).unwrap().sqr().unwrap().mean_all().unwrap();
            ours.step(&loss(&a).backward().unwrap()).unwrap();
            theirs.backward_step(&loss(&b)).unwrap();
        }
        for (i, (va, vb)) in a.vars().iter().zip(b.vars()).enumerate() {
            let moved =
                max_abs_diff(va.as_tensor(), &TextureField::new(&cfg, DType::F64, &Device::Cpu).unwrap().vars()[i]);
            assert!(moved > 1e-3, "parameter {i} did not move");
            let d = max_abs_diff(va.as_tensor(), vb.as_tensor());
            assert!(d < 1e-9, "parameter {i} differs by {d}");
        }
        assert!(FieldAdam::new(&a, 0.0).is_err());
    }

    #[test]
    fn fitted_root_tip_colours_match_per_strand_ramps() {
        // Per-strand colours that vary smoothly over the scalp (as the melanin model's mean
        // does) with a root-to-tip ramp; the fit's root and tip must match within 0.02.
        let cfg = TextureFieldConfig { log2_table: 12, levels: 6, max_resolution: 128, ..Default::default() };
        let (s, uv) = groom(60, 20);
        let colours: Vec<RootTip> = uv
            .iter()
            .map(|u| {
                let base = [0.05 + 0.3 * u.x, 0.03 + 0.2 * u.y, 0.02 + 0.05 * u.x];
                (base, base.map(|c| c * 1.4 + 0.01))
            })
            .collect();
        let (field, report) = fit_root_tip(&cfg, &s, &uv, &colours, 8, 300, 1e-2, &Device::Cpu).unwrap();
        assert!(report.rms < 0.01, "{report:?}");
        let got = strand_root_tip(&field, &s, &uv, 8).unwrap();
        let worst = got
            .iter()
            .zip(&colours)
            .flat_map(|(g, w)| (0..3).flat_map(move |c| [(g.0[c] - w.0[c]).abs(), (g.1[c] - w.1[c]).abs()]))
            .fold(0.0f32, f32::max);
        assert!(worst < 0.02, "worst root/tip error {worst}");
        assert!(fit_root_tip(&cfg, &s, &uv, &colours[1..], 8, 1, 1e-2, &Device::Cpu).is_err());
    }

    #[test]
    fn fit_reproduces_root_to_tip_ramps() {
        let cfg = TextureFieldConfig { log2_table: 12, levels: 6, max_resolution: 128, ..Default::default() };
        let dev = Device::Cpu;
        let (s, uv) = groom(40, 12);
        let x = FieldInputs::new(&cfg, &s, &uv, DType::F32, &dev).unwrap();
        // Per strand a colour that depends on its UV, darker at the root.
        let target: Vec<[f32; 3]> = (0..40)
            .flat_map(|i| {
                let u = uv[i];
                (0..12).map(move |j| {
                    let h = 0.5 * (along_strand(j, 12) + 1.0);
                    [0.2 + 0.5 * u.x + 0.1 * h, 0.15 + 0.3 * u.y + 0.1 * h, 0.1 + 0.1 * h]
                })
            })
            .collect();
        let mut field = TextureField::new(&cfg, DType::F32, &dev).unwrap();
        let r = field.fit(&x, &target, 300, 1e-2).unwrap();
        assert!(r.rms < 0.01 && r.max < 0.05, "{r:?}");
    }
}
