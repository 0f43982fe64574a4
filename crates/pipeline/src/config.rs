//! Every weight, schedule and iteration count of a run, read from TOML
//! (`strandhead generate --config FILE.toml`). Unknown keys are errors (a typo must not
//! silently fall back to a default); missing keys take the defaults below, which are the
//! paper's weights (DESIGN.md "Losses") and the iteration counts measured to fit the
//! one-minute budget on 2 cores (docs/GENERATE.md).

use serde::{Deserialize, Serialize};

/// The whole configuration. `Config::default()` is the default run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    pub guides: GuidesConfig,
    pub fit: FitStage,
    pub optimise: OptimiseStage,
    pub refine: RefineStage,
    pub weights: LossWeights,
    pub geometry: GeometryConfig,
    pub colour: ColourConfig,
    pub dense: DenseConfig,
    pub checkpoint: CheckpointConfig,
    pub output: OutputConfig,
    pub texture: TextureConfig,
}

/// The hair texture stage after the pipeline (the CLI runs it with strandhead-guide): the
/// strand-aware texture field's sizes, the diffusion mode's schedule (ControlNet SDS, then
/// MSDS) and the prior mode's fit to the melanin colours. The defaults are the paper's
/// (docs/DIFFUSION.md); `generate --texture-*` flags override them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TextureConfig {
    /// Prior mode: fit the field to the melanin colours of every dense strand and export the
    /// field's colours, as the diffusion mode does (off: export the melanin colours
    /// directly). On by default: it costs ~4.3 s of a ~24 s default run on 2 quiet cores
    /// (~13 s at load 6).
    pub prior_fit: bool,
    /// Full-batch Adam steps of the prior-mode fit (on every dense strand).
    pub prior_fit_steps: usize,
    /// Points per strand, root to tip, where the prior-mode fit matches the melanin ramp
    /// and reads the field back (2: exactly the root and the tip colour).
    pub prior_fit_samples: usize,
    /// Diffusion mode: points per strand where each dense strand's root/tip colour is read
    /// from the field (least-squares line through them).
    pub samples_per_strand: usize,
    /// Diffusion mode: ControlNet SDS steps (coarse) and MSDS steps after them (fine).
    pub coarse_steps: usize,
    pub fine_steps: usize,
    /// Adam learning rate of the field (both modes).
    pub lr: f64,
    /// Prism sides K of the colour pass, and the prism radius relative to the geometry stage's.
    pub sides: usize,
    pub radius_scale: f64,
    /// Side of the rendered colour pass in pixels; 0: the diffusion model's own size (512
    /// for SD 1.5).
    pub resolution: usize,
    /// MSDS: a view keeps its multi-step target for this many steps.
    pub msds_refresh_every: usize,
    /// MSDS: the noising timestep range and the DDIM steps back to t = 0.
    pub msds_t_min: usize,
    pub msds_t_max: usize,
    pub msds_ddim_steps: usize,
    /// MSDS loss weights: mean |x − y| and the VGG perceptual term (with `--vgg`).
    pub l1_weight: f64,
    pub vgg_weight: f64,
    /// Field sizes: hash-grid levels L, features per level F, log2 entries per level T,
    /// coarsest/finest grid resolution, orientation octaves, MLP hidden width, seed offset.
    pub field_levels: usize,
    pub field_features: usize,
    pub field_log2_table: u32,
    pub field_base_resolution: usize,
    pub field_max_resolution: usize,
    pub field_frequencies: usize,
    pub field_hidden: usize,
}

impl Default for TextureConfig {
    fn default() -> Self {
        TextureConfig {
            prior_fit: true,
            prior_fit_steps: 60,
            prior_fit_samples: 2,
            samples_per_strand: 8,
            coarse_steps: 2000,
            fine_steps: 5000,
            lr: 1e-2,
            sides: 4,
            radius_scale: 0.5,
            resolution: 0,
            msds_refresh_every: 10,
            msds_t_min: 500,
            msds_t_max: 510,
            msds_ddim_steps: 21,
            l1_weight: 1.0,
            vgg_weight: 1.0,
            field_levels: 8,
            field_features: 2,
            field_log2_table: 15,
            field_base_resolution: 16,
            field_max_resolution: 512,
            field_frequencies: 4,
            field_hidden: 64,
        }
    }
}

impl TextureConfig {
    /// Checks every value; the message names the key (`texture.…`).
    pub fn validate(&self) -> Result<(), String> {
        let range = |v: usize, lo: usize, hi: usize, k: &str| -> Result<(), String> {
            if (lo..=hi).contains(&v) {
                Ok(())
            } else {
                Err(format!("texture.{k} = {v}: use {lo}..={hi}"))
            }
        };
        range(self.prior_fit_steps, 0, MAX_ITERATIONS, "prior_fit_steps")?;
        range(self.prior_fit_samples, 2, 64, "prior_fit_samples")?;
        range(self.samples_per_strand, 2, 64, "samples_per_strand")?;
        range(self.coarse_steps, 0, MAX_ITERATIONS, "coarse_steps")?;
        range(self.fine_steps, 0, MAX_ITERATIONS, "fine_steps")?;
        range(self.sides, 3, 16, "sides")?;
        if self.resolution != 0 {
            range(self.resolution, 8, 2048, "resolution")?;
        }
        range(self.msds_refresh_every, 1, MAX_ITERATIONS, "msds_refresh_every")?;
        range(self.msds_t_max, 1, 999, "msds_t_max")?;
        range(self.msds_t_min, 1, self.msds_t_max, "msds_t_min")?;
        range(self.msds_ddim_steps, 1, 1000, "msds_ddim_steps")?;
        range(self.field_levels, 1, 32, "field_levels")?;
        range(self.field_features, 1, 8, "field_features")?;
        range(self.field_log2_table as usize, 4, 24, "field_log2_table")?;
        range(self.field_base_resolution, 1, 1 << 16, "field_base_resolution")?;
        range(self.field_max_resolution, self.field_base_resolution, 1 << 16, "field_max_resolution")?;
        range(self.field_frequencies, 0, 16, "field_frequencies")?;
        range(self.field_hidden, 1, 1024, "field_hidden")?;
        for (v, k) in [(self.lr, "lr"), (self.radius_scale, "radius_scale")] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("texture.{k} = {v}: must be positive and finite"));
            }
        }
        for (v, k) in [(self.l1_weight, "l1_weight"), (self.vgg_weight, "vgg_weight")] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("texture.{k} = {v}: must be ≥ 0 and finite"));
            }
        }
        Ok(())
    }
}

/// Preview images (the CLI renders them; rendering every dense strand as prisms would cost
/// more than the whole pipeline, so previews draw an evenly spread subset, thicker).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputConfig {
    /// Side of each of preview.png's four views (pixels).
    pub preview_size: usize,
    /// Dense strands drawn in preview.png (at most).
    pub preview_strands: usize,
    /// Frames of turntable.gif (0: no turntable).
    pub turntable_frames: usize,
    /// Side of each turntable frame (pixels).
    pub turntable_size: usize,
    /// Dense strands drawn in turntable.gif (at most).
    pub turntable_strands: usize,
}

impl Default for OutputConfig {
    fn default() -> Self {
        OutputConfig {
            preview_size: 320,
            preview_strands: 2500,
            turntable_frames: 12,
            turntable_size: 160,
            turntable_strands: 1200,
        }
    }
}

/// Guide strands of the initial groom (paper: N_s = 3000, N_p = 100).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GuidesConfig {
    /// Number of guide strands.
    pub strands: usize,
}

/// Hair initialisation: fitting the neural scalp texture to the library groom.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FitStage {
    /// Latent map side length (texels).
    pub resolution: usize,
    /// Smoothness weight of the least-squares map initialisation from encoder latents.
    pub init_smoothness: f64,
    /// Adam steps of L_fit after the initialisation (0: keep the solved map).
    pub steps: usize,
    /// Adam learning rate of the fit.
    pub lr: f64,
    /// Add the library groom's strand detail that the codec cannot represent (library −
    /// decoded fit, per point) back onto every decoded state (see docs/GENERATE.md).
    pub keep_detail: bool,
}

/// Hair geometry optimisation: Adam on the latent map under the losses.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OptimiseStage {
    /// Adam steps in prior mode (no guidance hook): the prior losses converge in tens.
    pub iterations: usize,
    /// Adam steps when a guidance hook (SDS) is configured: the paper's 5000.
    pub guided_iterations: usize,
    /// Adam learning rate on the latent map.
    pub lr: f64,
    /// Learning-rate drops: `[fraction of iterations, factor]`, applied cumulatively.
    pub lr_drops: Vec<(f64, f64)>,
    /// Adam β1, β2, ε.
    pub beta1: f64,
    pub beta2: f64,
    pub eps: f64,
    /// Record the loss terms every this many steps in `loss_curve` (the first and last
    /// step are always recorded).
    pub log_every: usize,
}

/// Point-space refinement after decoding: the decoder carries ~0.03–0.06 of curvature
/// jitter on straight strands (the codec's reconstruction noise), which 40 latent steps do
/// not remove. A short Adam run on the decoded points with L_cur per strand against
/// C_target + L_ori (weight `weights.ori`) + L_colli + L_face, ended by a length-preserving
/// projection out of the head and face volume (`strandhead_edit::relax`), brings C_mean to
/// the target while keeping roots, flow and strand lengths. `steps = 0` switches it off
/// (then the guides are exactly the decoder's output, projected out of the head).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RefineStage {
    /// Adam steps on the points.
    pub steps: usize,
    /// Initial step as a fraction of the mean segment length (decays to 10 %).
    pub lr_per_segment: f64,
    /// Run only when the decoded guides miss C_target by more than this fraction
    /// (|C_mean − C_target| / C_target); 0 always runs. Curly styles usually arrive on target
    /// from the latent optimisation, and per-strand curvature targets would re-shape their coils.
    pub tolerance: f64,
    /// End with an exact line search on L_cur along its gradient, through the final
    /// projection, kept only where it lowers the whole prior loss (see `line_search_cur`).
    /// Runs on every prompt: it is cheap, and the latent steps leave C_mean a few 1e-4 off.
    pub line_search: bool,
}

/// Loss weights λ (paper supplement).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LossWeights {
    pub ori: f64,
    pub cur: f64,
    pub bbox: f64,
    pub face: f64,
    pub colli: f64,
    /// Scale applied to the guidance hook's gradient. 1 uses it as it comes: the SDS hook
    /// already weights its terms as the paper does (normal SDS 1e-3, depth SDS 1).
    pub guidance: f64,
}

/// Geometric constants of the losses.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GeometryConfig {
    /// L_colli penalises points closer than this to the head surface (metres).
    pub collision_margin_m: f32,
    /// L_face penalises points closer than this to the face volume (metres).
    pub face_margin_m: f32,
    /// The bounding box is the initial hair's bounds enlarged by this fraction (paper ≈ 0.11).
    pub bbox_enlarge: f32,
    /// After decoding (and the refine), move every strand with a point closer than
    /// `collision_margin_m` to the head, closer than `face_margin_m` to the face volume (no
    /// fringe) or outside the L_bbox box back within them, keeping segment lengths and the
    /// directions of the segments that were not pushed (`strandhead_edit::project_out_within`);
    /// strands that satisfy all three are left as they are. Off leaves the decoder output
    /// untouched.
    pub project_out: bool,
}

/// Strand colour model (see [`crate::colour`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ColourConfig {
    /// Standard deviation of the per-strand melanin offset.
    pub melanin_sigma: f32,
    /// Standard deviation of the per-strand redness offset.
    pub redness_sigma: f32,
    /// Melanin added at the root relative to the tip (roots are darker; tips are
    /// sun-bleached).
    pub root_to_tip_melanin: f32,
    /// Grey hair is a mix of pigmented and unpigmented (white) strands: for grey, silver,
    /// white and "salt and pepper" colours, mix the two (the white share follows the
    /// colour's lightness); off makes greys one uniform colour.
    pub grey_mix: bool,
}

/// Dense hair interpolated from the optimised guides.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DenseConfig {
    /// Dense strands per cm² of the measured scalp area (real scalps carry 150–220; the
    /// renderers and engines that read the output expect the full density).
    pub per_cm2: f64,
    /// A fixed number of dense strands instead (0: from `per_cm2`).
    pub strands: usize,
}

impl DenseConfig {
    /// The dense strand count for a scalp of `scalp_area_m2`.
    pub fn count(&self, scalp_area_m2: f32) -> usize {
        if self.strands > 0 {
            return self.strands;
        }
        ((self.per_cm2 * scalp_area_m2 as f64 * 1e4).ceil() as usize).clamp(1, MAX_DENSE)
    }
}

/// Checkpoints for `--resume`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CheckpointConfig {
    /// Save the optimiser state every this many iterations (0: only after the fit).
    pub every: usize,
}

impl Default for GuidesConfig {
    fn default() -> Self {
        GuidesConfig { strands: 3000 }
    }
}
impl Default for FitStage {
    fn default() -> Self {
        FitStage { resolution: 128, init_smoothness: 0.01, steps: 0, lr: 0.01, keep_detail: true }
    }
}
impl Default for OptimiseStage {
    fn default() -> Self {
        OptimiseStage {
            iterations: 40,
            guided_iterations: 5000,
            lr: 0.01,
            lr_drops: vec![(0.7, 0.3)],
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            log_every: 5,
        }
    }
}
impl Default for RefineStage {
    fn default() -> Self {
        RefineStage { steps: 120, lr_per_segment: 0.02, tolerance: 0.1, line_search: true }
    }
}
impl Default for LossWeights {
    fn default() -> Self {
        LossWeights { ori: 1e4, cur: 1e4, bbox: 1e3, face: 1e3, colli: 1e3, guidance: 1.0 }
    }
}
impl Default for GeometryConfig {
    fn default() -> Self {
        GeometryConfig { collision_margin_m: 0.001, face_margin_m: 0.002, bbox_enlarge: 0.11, project_out: true }
    }
}
impl Default for ColourConfig {
    fn default() -> Self {
        ColourConfig { melanin_sigma: 0.035, redness_sigma: 0.04, root_to_tip_melanin: 0.08, grey_mix: true }
    }
}
impl Default for DenseConfig {
    fn default() -> Self {
        DenseConfig { per_cm2: 120.0, strands: 0 }
    }
}
impl Default for CheckpointConfig {
    fn default() -> Self {
        CheckpointConfig { every: 10 }
    }
}

/// Largest guide count a run accepts (the library and the codec handle more, but the
/// optimiser's memory grows with it: ≈ 2 kB per strand per tensor).
pub const MAX_GUIDES: usize = 100_000;
/// Largest dense count.
pub const MAX_DENSE: usize = 2_000_000;
/// Largest dense density (strands per cm²; real scalps carry up to about 300).
pub const MAX_DENSE_PER_CM2: f64 = 1000.0;
/// Largest latent map side.
pub const MAX_RESOLUTION: usize = 1024;
/// Largest iteration count of either stage.
pub const MAX_ITERATIONS: usize = 1_000_000;

impl Config {
    /// Parses TOML; `name` appears in errors.
    pub fn from_toml(text: &str, name: &str) -> Result<Config, crate::PipelineError> {
        let c: Config = toml::from_str(text).map_err(|e| {
            // The message alone omits the key of a wrongly typed value: add the line it is on.
            let at = e.span().map(|r| {
                let line = text[..r.start.min(text.len())].matches('\n').count();
                format!(" (line {}: `{}`)", line + 1, text.lines().nth(line).unwrap_or("").trim())
            });
            crate::PipelineError::Config(format!("{name}: {}{}", e.message(), at.unwrap_or_default()))
        })?;
        c.validate().map_err(|e| crate::PipelineError::Config(format!("{name}: {e}")))?;
        Ok(c)
    }

    /// The configuration as TOML (what a run writes next to its outputs).
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("the config serialises")
    }

    /// Checks every value; the message names the key.
    pub fn validate(&self) -> Result<(), String> {
        let g = self.guides.strands;
        if g == 0 || g > MAX_GUIDES {
            return Err(format!("guides.strands = {g}: use 1..={MAX_GUIDES}"));
        }
        let d = self.dense.strands;
        if d > MAX_DENSE {
            return Err(format!("dense.strands = {d}: use 1..={MAX_DENSE} (or 0: from dense.per_cm2)"));
        }
        let p = self.dense.per_cm2;
        if !(p.is_finite() && p > 0.0 && p <= MAX_DENSE_PER_CM2) {
            return Err(format!("dense.per_cm2 = {p}: use a density in (0, {MAX_DENSE_PER_CM2}] strands per cm²"));
        }
        let r = self.fit.resolution;
        if !(2..=MAX_RESOLUTION).contains(&r) {
            return Err(format!("fit.resolution = {r}: use 2..={MAX_RESOLUTION}"));
        }
        if self.fit.steps > MAX_ITERATIONS
            || self.optimise.iterations > MAX_ITERATIONS
            || self.optimise.guided_iterations > MAX_ITERATIONS
        {
            return Err(format!(
                "fit.steps / optimise.iterations / optimise.guided_iterations: at most {MAX_ITERATIONS}"
            ));
        }
        let pos = |v: f64, k: &str| -> Result<(), String> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("{k} = {v}: must be positive and finite"))
            }
        };
        let nonneg = |v: f64, k: &str| -> Result<(), String> {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(format!("{k} = {v}: must be ≥ 0 and finite"))
            }
        };
        pos(self.fit.init_smoothness, "fit.init_smoothness")?;
        pos(self.fit.lr, "fit.lr")?;
        pos(self.optimise.lr, "optimise.lr")?;
        pos(self.optimise.eps, "optimise.eps")?;
        if self.refine.steps > MAX_ITERATIONS {
            return Err(format!("refine.steps = {}: at most {MAX_ITERATIONS}", self.refine.steps));
        }
        if !(self.refine.lr_per_segment.is_finite() && (0.0..=1.0).contains(&self.refine.lr_per_segment)) {
            return Err(format!("refine.lr_per_segment = {}: must be in [0, 1]", self.refine.lr_per_segment));
        }
        nonneg(self.refine.tolerance, "refine.tolerance")?;
        for (b, k) in [(self.optimise.beta1, "optimise.beta1"), (self.optimise.beta2, "optimise.beta2")] {
            if !(0.0..1.0).contains(&b) {
                return Err(format!("{k} = {b}: must be in [0, 1)"));
            }
        }
        for (i, &(f, k)) in self.optimise.lr_drops.iter().enumerate() {
            if !((0.0..=1.0).contains(&f) && k.is_finite() && k > 0.0) {
                return Err(format!("optimise.lr_drops[{i}] = [{f}, {k}]: fraction in [0, 1], factor > 0"));
            }
        }
        let w = &self.weights;
        for (v, k) in [
            (w.ori, "weights.ori"),
            (w.cur, "weights.cur"),
            (w.bbox, "weights.bbox"),
            (w.face, "weights.face"),
            (w.colli, "weights.colli"),
            (w.guidance, "weights.guidance"),
        ] {
            nonneg(v, k)?;
        }
        let geo = &self.geometry;
        for (v, k) in [
            (geo.collision_margin_m, "geometry.collision_margin_m"),
            (geo.face_margin_m, "geometry.face_margin_m"),
            (geo.bbox_enlarge, "geometry.bbox_enlarge"),
        ] {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                return Err(format!("{k} = {v}: must be in [0, 1]"));
            }
        }
        let out = &self.output;
        if !(16..=2048).contains(&out.preview_size) || !(16..=1024).contains(&out.turntable_size) {
            return Err("output.preview_size in 16..=2048, output.turntable_size in 16..=1024".into());
        }
        if out.turntable_frames > 360 || out.preview_strands == 0 || out.turntable_strands == 0 {
            return Err("output.turntable_frames ≤ 360; output.*_strands ≥ 1".into());
        }
        let c = &self.colour;
        for (v, k) in [
            (c.melanin_sigma, "colour.melanin_sigma"),
            (c.redness_sigma, "colour.redness_sigma"),
            (c.root_to_tip_melanin, "colour.root_to_tip_melanin"),
        ] {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                return Err(format!("{k} = {v}: must be in [0, 1]"));
            }
        }
        self.texture.validate()
    }

    /// Learning rate of optimisation step `step` of `steps`.
    pub fn lr_at(&self, step: usize, steps: usize) -> f64 {
        let f = step as f64 / steps.max(1) as f64;
        self.optimise.lr_drops.iter().filter(|(at, _)| f >= *at).fold(self.optimise.lr, |lr, (_, k)| lr * k)
    }
}
