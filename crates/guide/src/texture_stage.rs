//! The hair texture stage: the geometry is frozen, the guide strands become prisms (K = 4,
//! radius × 0.5 as in the paper's texture stage), every strand point gets a colour from the
//! [`TextureField`], the colours are copied to the point's K prism vertices (and the caps),
//! and a colour (albedo) pass of head + hair is rendered with strandhead-render's
//! `interpolate` + `antialias`. An image loss on that pass — ControlNet SDS
//! ([`HairTextureStage::sds_step`]) or MSDS ([`HairTextureStage::msds_step`]) — is carried
//! back through `antialias_backward` and `interpolate_backward` to the prism vertices' colours,
//! summed per strand point, and from there into the field's parameters by candle's backward;
//! Adam updates the field.
//!
//! The field's colours are linear albedo (what the exporters write); the pass is converted to
//! sRGB (with its derivative) before the diffusion model sees it. The head is fixed scenery
//! with a constant albedo (the head texture field is not part of this crate).

use crate::guidance::{Guidance, GuidanceRequest, ImageBatch, PassKind};
use crate::texture::{FieldAdam, FieldInputs, TextureField, TextureFieldConfig};
use crate::GuideError;
use candle_core::{DType, Device};
use glam::{Vec2, Vec3};
use strandhead_geom::prism::{prismatize_into, vertices_per_strand, PrismConfig, Radius};
use strandhead_geom::{StrandMesh, StrandSet, TriMesh};
use strandhead_render::{
    antialias, antialias_backward, interpolate, interpolate_backward, normal_map, AaEvent, Frame, HeadCameraSampler,
    HeadNormalization, HeadView, RasterOptions, Topology, ViewWord,
};

/// sRGB encoding of a linear value in [0, 1].
pub fn srgb_encode(c: f32) -> f32 {
    let c = c.clamp(0.0, 1.0);
    if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// d srgb_encode / dc (0 outside [0, 1], where the encoding clamps).
pub fn srgb_encode_derivative(c: f32) -> f32 {
    if !(0.0..=1.0).contains(&c) {
        0.0
    } else if c <= 0.003_130_8 {
        12.92
    } else {
        1.055 / 2.4 * c.powf(1.0 / 2.4 - 1.0)
    }
}

/// The fixed camera set of the MSDS (fine) stage: StrandHead's strand-texture-fine runs over
/// 120 views at distance 3, fovy 45°, elevation 5°; `views = 0` draws a view from the
/// texture sampler per refresh block instead.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MsdsCameras {
    pub views: usize,
    pub distance: f32,
    pub fovy_deg: f32,
    pub elevation_deg: f32,
}

impl Default for MsdsCameras {
    fn default() -> Self {
        Self { views: 120, distance: 3.0, fovy_deg: 45.0, elevation_deg: 5.0 }
    }
}

/// Settings of [`HairTextureStage`].
#[derive(Clone, Debug)]
pub struct TextureStageOptions {
    /// Scalp area A_scalp in m²; radius √(A_scalp / (π N_s)) · `radius_scale`.
    pub scalp_area: f32,
    /// 0.5 in the texture stage (the paper's supplement).
    pub radius_scale: f32,
    pub sides: usize,
    /// Render side; `None`: the guidance's preferred size.
    pub render_size: Option<usize>,
    /// The texture-stage camera sampler (elevation up to 45°).
    pub sampler: HeadCameraSampler,
    /// Linear albedo of the (fixed) head.
    pub head_albedo: [f32; 3],
    /// Background colour of the colour pass (StrandHead's texture stages: white).
    pub background: [f32; 3],
    pub field: TextureFieldConfig,
    /// Adam learning rate of the field.
    pub learning_rate: f64,
    /// Steps of ControlNet SDS (paper: 2000) and of MSDS afterwards (paper: 5000).
    pub coarse_steps: usize,
    pub fine_steps: usize,
    pub msds: crate::msds::MsdsOptions,
    /// The fine stage's fixed camera set.
    pub msds_cameras: MsdsCameras,
    /// Seed of the camera draws.
    pub seed: u64,
}

impl TextureStageOptions {
    /// The paper's texture-stage settings for a scalp of `scalp_area` m².
    pub fn for_scalp_area(scalp_area: f32) -> Self {
        Self {
            scalp_area,
            radius_scale: 0.5,
            sides: 4,
            render_size: None,
            sampler: HeadCameraSampler::texture(),
            head_albedo: [0.45, 0.3, 0.25],
            background: [1.0, 1.0, 1.0],
            field: TextureFieldConfig::default(),
            learning_rate: 1e-2,
            coarse_steps: 2000,
            fine_steps: 5000,
            msds: crate::msds::MsdsOptions::default(),
            msds_cameras: MsdsCameras::default(),
            seed: 0,
        }
    }
}

/// One rendered colour pass and what its backward needs.
pub struct ColourPass {
    pub view: HeadView,
    /// sRGB colour image (what the diffusion model sees) on the options' background.
    pub colour: ImageBatch,
    /// The normal map of the same view, (n + 1)/2 (the ControlNet's condition).
    pub normal: ImageBatch,
    /// Linear antialiased colour before the sRGB encoding.
    linear: Vec<f32>,
    /// Per-vertex linear colours (head then hair).
    attr: Vec<f32>,
    /// Interpolated colours before antialiasing.
    interpolated: Vec<f32>,
    events: Vec<AaEvent>,
    frame: Frame,
}

/// What one texture step did.
#[derive(Clone, Debug, PartialEq)]
pub struct TextureStepReport {
    pub azimuth_deg: f32,
    pub elevation_deg: f32,
    pub view: ViewWord,
    pub loss: f64,
    pub timestep: usize,
    /// Σ‖dL/dcolour‖ over the strand points.
    pub point_grad_norm: f64,
    /// ‖dL/dθ‖ over the field's parameters.
    pub param_grad_norm: f64,
}

/// The texture stage of one groom (frozen geometry).
pub struct HairTextureStage {
    guidance: Box<dyn Guidance + Send>,
    prompt: String,
    head: TriMesh,
    head_normals: Vec<Vec3>,
    norm: HeadNormalization,
    center: Vec3,
    opts: TextureStageOptions,
    guides: StrandSet,
    points: usize,
    hair: StrandMesh,
    faces: Vec<[u32; 3]>,
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    topo: Topology,
    field: TextureField,
    inputs: FieldInputs,
    optimiser: FieldAdam,
    msds_cache: crate::msds::TargetCache,
}

impl HairTextureStage {
    /// Builds the stage for `guides` (uniform point count) with roots at `root_uv` on the scalp
    /// chart; `head` is the bald head in world metres. The field lives on `device` in f32.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        guidance: Box<dyn Guidance + Send>,
        prompt: &str,
        head: &TriMesh,
        guides: &StrandSet,
        root_uv: &[Vec2],
        opts: TextureStageOptions,
        device: &Device,
    ) -> Result<Self, GuideError> {
        let (norm, center) = crate::adapter::head_frame(head, opts.scalp_area, opts.sides, opts.render_size)?;
        if !(opts.learning_rate > 0.0 && opts.learning_rate.is_finite()) {
            return Err(GuideError::Input(format!("learning rate {} must be positive", opts.learning_rate)));
        }
        opts.msds.validate()?;
        let p = crate::adapter::check_guides(guides)?;
        let field = TextureField::new(&opts.field, DType::F32, device)?;
        let inputs = FieldInputs::new(&opts.field, guides, root_uv, DType::F32, device)?;
        let optimiser = FieldAdam::new(&field, opts.learning_rate)?;
        let radius = crate::adapter::prism_radius(opts.scalp_area, guides.num_strands(), opts.radius_scale);
        let mut hair = StrandMesh::new();
        prismatize_into(
            guides.points(),
            p,
            Radius::Uniform(radius),
            &PrismConfig { sides: opts.sides, center },
            &mut hair,
        )?;
        let nh = head.positions.len() as u32;
        let mut positions = head.positions.clone();
        positions.extend_from_slice(hair.positions());
        let head_normals = head.vertex_normals();
        let mut normals = head_normals.clone();
        normals.extend_from_slice(hair.normals());
        let mut faces = head.faces.clone();
        faces.extend(hair.faces().iter().map(|f| f.map(|i| i + nh)));
        let topo = Topology::new(&faces);
        Ok(Self {
            guidance,
            prompt: prompt.to_string(),
            head: head.clone(),
            head_normals,
            norm,
            center,
            msds_cache: crate::msds::TargetCache::new(opts.msds.refresh_every),
            opts,
            guides: guides.clone(),
            points: p,
            hair,
            faces,
            positions,
            normals,
            topo,
            field,
            inputs,
            optimiser,
        })
    }

    /// The field being optimised.
    pub fn field(&self) -> &TextureField {
        &self.field
    }

    /// Mutable access (e.g. to fit it to prior colours first).
    pub fn field_mut(&mut self) -> &mut TextureField {
        &mut self.field
    }

    /// The field's inputs for the guide points.
    pub fn inputs(&self) -> &FieldInputs {
        &self.inputs
    }

    /// The guidance's name.
    pub fn name(&self) -> String {
        format!("hair-texture ({})", self.guidance.name())
    }

    /// The camera of step `step` (seeded per step).
    pub fn view_of_step(&self, step: usize) -> HeadView {
        crate::adapter::view_of_step(&self.opts.sampler, self.opts.seed, step, 0xD1B5_4A32_D192_ED03)
    }

    fn size(&self) -> usize {
        crate::adapter::render_side(self.opts.render_size, self.guidance.as_ref())
    }

    /// Per-point colours → per-vertex attributes (head albedo, then each point's colour on its
    /// K side vertices; the root cap takes point 0, the tip cap the last point).
    fn vertex_colours(&self, colours: &[[f32; 3]]) -> Vec<f32> {
        let (p, k) = (self.points, self.opts.sides);
        let vps = vertices_per_strand(p, k);
        let mut attr = Vec::with_capacity(self.positions.len() * 3);
        for _ in 0..self.head.positions.len() {
            attr.extend_from_slice(&self.opts.head_albedo);
        }
        for s in 0..self.guides.num_strands() {
            for v in 0..vps {
                attr.extend_from_slice(&colours[s * p + point_of_vertex(v, p, k)]);
            }
        }
        attr
    }

    /// Renders the colour pass of the current field (and the normal map) from `view`.
    pub fn render(&self, view: &HeadView) -> Result<ColourPass, GuideError> {
        let colours = self.field.colours(&self.inputs)?;
        self.render_colours(view, &colours)
    }

    /// Renders the colour pass of explicit per-point linear colours from `view`.
    pub fn render_colours(&self, view: &HeadView, colours: &[[f32; 3]]) -> Result<ColourPass, GuideError> {
        if colours.len() != self.guides.num_points() {
            return Err(GuideError::Input(format!(
                "{} colours for {} guide points",
                colours.len(),
                self.guides.num_points()
            )));
        }
        let size = self.size();
        let camera = self.norm.camera_to_world(&view.camera);
        let frame = Frame::new(&camera, &self.positions, &self.faces, size, size, RasterOptions::default())?;
        let attr = self.vertex_colours(colours);
        let mut interpolated = interpolate(&attr, 3, &self.faces, &frame.raster)?;
        // The background is filled before antialiasing, so silhouettes blend into it; it is
        // constant, so its pixels carry no gradient.
        for (px, &tri) in interpolated.chunks_exact_mut(3).zip(&frame.raster.tri) {
            if tri == 0 {
                px.copy_from_slice(&self.opts.background);
            }
        }
        let aa = antialias(&interpolated, 3, &frame.raster, &frame.clip, &self.faces, &self.topo)?;
        let srgb: Vec<f32> = aa.color.iter().map(|&c| srgb_encode(c)).collect();
        let nm = normal_map(&frame, &self.normals, &self.faces, &self.topo)?;
        Ok(ColourPass {
            view: *view,
            colour: ImageBatch::single(size, size, srgb)?,
            normal: ImageBatch::single(size, size, nm.image)?,
            linear: aa.color,
            attr,
            interpolated,
            events: aa.events,
            frame,
        })
    }

    /// dL/d(sRGB colour image) → dL/dcolour per strand point (linear colours), through the
    /// sRGB encoding, `antialias_backward` and `interpolate_backward`, summing each point's
    /// prism vertices.
    pub fn colour_backward(&self, pass: &ColourPass, grad_srgb: &[f32]) -> Result<Vec<[f32; 3]>, GuideError> {
        if grad_srgb.len() != pass.linear.len() {
            return Err(GuideError::Input(format!(
                "image gradient has {} values, the pass {}",
                grad_srgb.len(),
                pass.linear.len()
            )));
        }
        let g_linear: Vec<f32> = grad_srgb
            .iter()
            .zip(&pass.linear)
            .map(|(g, &c)| if g.is_finite() { g * srgb_encode_derivative(c) } else { 0.0 })
            .collect();
        let f = &pass.frame;
        let aa = antialias_backward(&pass.interpolated, 3, &f.raster, &f.clip, &self.faces, &pass.events, &g_linear)?;
        let ig = interpolate_backward(&pass.attr, 3, &self.faces, &f.raster, &aa.color)?;
        let (p, k) = (self.points, self.opts.sides);
        let vps = vertices_per_strand(p, k);
        let nh = self.head.positions.len();
        let mut out = vec![[0.0f32; 3]; self.guides.num_points()];
        for s in 0..self.guides.num_strands() {
            for v in 0..vps {
                let a = 3 * (nh + s * vps + v);
                let o = &mut out[s * p + point_of_vertex(v, p, k)];
                for (oc, g) in o.iter_mut().zip(&ig.attr[a..a + 3]) {
                    *oc += g;
                }
            }
        }
        Ok(out)
    }

    /// Carries dL/d(sRGB image) into the field: returns (per-point colour gradients, the
    /// parameter gradient store).
    pub fn field_gradients(
        &self,
        pass: &ColourPass,
        grad_srgb: &[f32],
    ) -> Result<(Vec<[f32; 3]>, candle_core::backprop::GradStore), GuideError> {
        let gp = self.colour_backward(pass, grad_srgb)?;
        let store = self.field.backward(&self.inputs, &gp)?;
        Ok((gp, store))
    }

    fn apply(
        &mut self,
        pass: &ColourPass,
        grad_srgb: &[f32],
        loss: f64,
        timestep: usize,
    ) -> Result<TextureStepReport, GuideError> {
        let (gp, store) = self.field_gradients(pass, grad_srgb)?;
        let mut param_norm = 0.0f64;
        for v in self.field.vars() {
            if let Some(g) = store.get(&v) {
                param_norm += g.sqr()?.sum_all()?.to_dtype(DType::F64)?.to_scalar::<f64>()?;
            }
        }
        self.optimiser.step(&store)?;
        Ok(TextureStepReport {
            azimuth_deg: pass.view.azimuth_deg,
            elevation_deg: pass.view.elevation_deg,
            view: pass.view.view,
            loss,
            timestep,
            point_grad_norm: gp.iter().map(|g| Vec3::from_array(*g).length() as f64).sum(),
            param_grad_norm: param_norm.sqrt(),
        })
    }

    /// One ControlNet SDS step (coarse texture): render, ask the guidance for the colour pass
    /// with the normal map as control, update the field.
    pub fn sds_step(&mut self, step: usize, steps: usize) -> Result<TextureStepReport, GuideError> {
        let view = self.view_of_step(step);
        let pass = self.render(&view)?;
        let out = self.guidance.guide(&GuidanceRequest {
            images: &pass.colour,
            kind: PassKind::Colour,
            control: Some(&pass.normal),
            view: view.view,
            prompt: &self.prompt,
            step,
            steps,
        })?;
        self.apply(&pass, &out.grad, out.loss, out.timestep)
    }

    /// The fixed MSDS camera set: `msds_views` azimuths evenly spaced over 360°, at the
    /// options' elevation, distance and field of view (empty when `msds_views` is 0).
    pub fn msds_cameras(&self) -> Vec<HeadView> {
        (0..self.opts.msds_cameras.views).map(|i| self.msds_camera(i)).collect()
    }

    fn msds_camera(&self, i: usize) -> HeadView {
        let c = &self.opts.msds_cameras;
        let az = -180.0 + 360.0 * i as f32 / c.views.max(1) as f32;
        self.opts.sampler.view_at(az, c.elevation_deg, c.distance, c.fovy_deg)
    }

    /// The MSDS view of `step` and its cache key: a seeded draw from the fixed camera set, or
    /// (no fixed set) the sampler's view of the step's refresh block.
    pub fn msds_view_of_step(&self, step: usize) -> (HeadView, usize) {
        let n = self.opts.msds_cameras.views;
        if n == 0 {
            let block = step / self.opts.msds.refresh_every.max(1);
            return (self.view_of_step(block), block);
        }
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(
            self.opts.seed ^ (step as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0x4D53_4453,
        );
        let i = rng.gen_range(0..n);
        (self.msds_camera(i), i)
    }

    /// One MSDS step (fine texture): the step's view (from the fixed camera set) keeps its
    /// target image, the guidance's multi-step denoising of the render, until a step that is
    /// a multiple of `refresh_every` visits it again; the field follows L1 + perceptual
    /// towards it.
    pub fn msds_step(&mut self, step: usize, loss: &crate::msds::MsdsLoss) -> Result<TextureStepReport, GuideError> {
        let (view, key) = self.msds_view_of_step(step);
        let fixed = self.opts.msds_cameras.views > 0;
        let refresh = fixed && step.is_multiple_of(self.opts.msds.refresh_every.max(1));
        let pass = self.render(&view)?;
        let (guidance, prompt, msds) = (&mut self.guidance, &self.prompt, &self.opts.msds);
        let target = self.msds_cache.get_or_make(key, refresh, fixed, || {
            let req = crate::msds::TargetRequest {
                image: &pass.colour,
                control: &pass.normal,
                view: view.view,
                prompt,
                step,
            };
            guidance.multi_step_target(&req, msds)?.ok_or_else(|| {
                GuideError::Input(format!("{} cannot make MSDS targets (multi-step denoising)", guidance.name()))
            })
        })?;
        let (value, grad) = loss.evaluate(&pass.colour, &target)?;
        self.apply(&pass, &grad, value, 0)
    }

    /// Runs `coarse_steps` of ControlNet SDS, then `fine_steps` of MSDS under `loss`;
    /// `on_step` sees each report (step index over both phases) and returns false to stop
    /// early. Returns the number of steps done.
    pub fn run(
        &mut self,
        loss: &crate::msds::MsdsLoss,
        mut on_step: impl FnMut(usize, &TextureStepReport) -> bool,
    ) -> Result<usize, GuideError> {
        let (coarse, fine) = (self.opts.coarse_steps, self.opts.fine_steps);
        for s in 0..coarse {
            let r = self.sds_step(s, coarse)?;
            if !on_step(s, &r) {
                return Ok(s + 1);
            }
        }
        for s in 0..fine {
            let r = self.msds_step(s, loss)?;
            if !on_step(coarse + s, &r) {
                return Ok(coarse + s + 1);
            }
        }
        Ok(coarse + fine)
    }

    /// How many MSDS targets were made so far.
    pub fn targets_made(&self) -> usize {
        self.msds_cache.made
    }

    /// The field's colours at the guide points (linear), strand-major.
    pub fn colours(&self) -> Result<Vec<[f32; 3]>, GuideError> {
        self.field.colours(&self.inputs)
    }

    /// The prism geometry's reference centre (the head's bounding-box centre).
    pub fn center(&self) -> Vec3 {
        self.center
    }

    /// The head's vertex normals used in the normal map.
    pub fn head_normals(&self) -> &[Vec3] {
        &self.head_normals
    }

    /// The prism mesh of the guides.
    pub fn hair_mesh(&self) -> &StrandMesh {
        &self.hair
    }
}

/// The strand point a prism vertex belongs to (side vertices point-major, then the root cap,
/// then the tip cap).
fn point_of_vertex(v: usize, points: usize, sides: usize) -> usize {
    let side = points * sides;
    if v < side {
        v / sides
    } else if v == side {
        0
    } else {
        points - 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_derivative_matches_differences() {
        for &c in &[0.001f32, 0.01, 0.2, 0.5, 0.9] {
            let h = 1e-4 * c.max(0.01);
            let fd = (srgb_encode(c + h) - srgb_encode(c - h)) / (2.0 * h);
            assert!((fd - srgb_encode_derivative(c)).abs() < 1e-2 * fd.abs(), "{c}: {fd}");
        }
        assert_eq!(srgb_encode(0.0), 0.0);
        assert!((srgb_encode(1.0) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn prism_vertices_map_to_their_points() {
        assert_eq!(point_of_vertex(0, 5, 4), 0);
        assert_eq!(point_of_vertex(7, 5, 4), 1);
        assert_eq!(point_of_vertex(19, 5, 4), 4);
        assert_eq!(point_of_vertex(20, 5, 4), 0);
        assert_eq!(point_of_vertex(21, 5, 4), 4);
    }
}
