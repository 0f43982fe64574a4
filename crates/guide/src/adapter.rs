//! The adapter the hair-geometry optimiser calls: guide strands → prisms (K = 4) → head + hair
//! rasterised from a sampled HumanNorm camera → normal and depth passes → [`Guidance`] →
//! image gradients carried back through the passes' backward, the rasteriser and antialias
//! backward, the prism vertex normals and `prism_backward`, to the guide points.
//!
//! The head is fixed scenery (it occludes hair and is part of the image); only the hair
//! receives gradients. Weights follow the paper: L = L_SDS^depth + 1e-3 · L_SDS^normal.

use crate::guidance::{Guidance, GuidanceRequest, ImageBatch, PassKind};
use crate::GuideError;
use glam::Vec3;
use rand::SeedableRng;
use strandhead_geom::prism::{prism_backward, prismatize_into, PrismConfig, Radius};
use strandhead_geom::{StrandMesh, StrandSet, TriMesh};
use strandhead_render::diff::{depth_pass, depth_pass_backward, DepthMap, NormalMap};
use strandhead_render::normals::vertex_normals_backward;
use strandhead_render::{
    normal_map, normal_map_backward, Frame, HeadCameraSampler, HeadNormalization, HeadView, RasterOptions, Topology,
};

/// Settings of [`HairGeometrySds`].
#[derive(Clone, Debug)]
pub struct HairSdsOptions {
    /// Scalp area A_scalp in m²: the prism radius is √(A_scalp / (π N_s)) · `radius_scale`.
    pub scalp_area: f32,
    /// 1 for the geometry stage (DESIGN.md).
    pub radius_scale: f32,
    /// Prism sides K.
    pub sides: usize,
    /// Render side length; `None` uses the guidance's preferred size (512 for SD 1.5).
    pub render_size: Option<usize>,
    /// λ_SDS^normal (paper: 1e-3).
    pub normal_weight: f64,
    /// Depth SDS weight (paper: 1).
    pub depth_weight: f64,
    pub sampler: HeadCameraSampler,
    /// Seed of the camera draws (each step draws from its own stream, so a step is repeatable).
    pub seed: u64,
    /// Options of the HumanNorm models (used by [`HairGeometrySds::from_weights`]).
    #[cfg(feature = "diffusion")]
    pub humannorm: crate::humannorm::HumanNormOptions,
}

impl HairSdsOptions {
    /// The paper's geometry-stage settings for a scalp of `scalp_area` m².
    pub fn for_scalp_area(scalp_area: f32) -> Self {
        Self {
            scalp_area,
            radius_scale: 1.0,
            sides: 4,
            render_size: None,
            normal_weight: 1e-3,
            depth_weight: 1.0,
            sampler: HeadCameraSampler::geometry(),
            seed: 0,
            #[cfg(feature = "diffusion")]
            humannorm: crate::humannorm::HumanNormOptions::default(),
        }
    }
}

/// The normal and depth passes of one view, with what their backward needs.
pub struct RenderedPasses {
    pub view: HeadView,
    pub size: usize,
    /// (n + 1)/2 RGB, black background.
    pub normal: ImageBatch,
    /// Normalised disparity repeated into RGB.
    pub depth: ImageBatch,
    frame: Frame,
    normal_map: NormalMap,
    depth_map: DepthMap,
}

/// What the last [`HairGeometrySds::add_gradients`] call did.
#[derive(Clone, Debug, PartialEq)]
pub struct SdsStepReport {
    pub azimuth_deg: f32,
    pub elevation_deg: f32,
    pub normal_loss: f64,
    pub depth_loss: f64,
    pub normal_timestep: usize,
    pub depth_timestep: usize,
    /// Σ‖dL/dp‖ added to the guide points.
    pub grad_norm: f64,
}

/// SDS guidance for the hair-geometry stage (CONTRACTS.md §2).
pub struct HairGeometrySds {
    guidance: Box<dyn Guidance + Send>,
    prompt: String,
    head: TriMesh,
    head_normals: Vec<Vec3>,
    norm: HeadNormalization,
    center: Vec3,
    opts: HairSdsOptions,
    hair: StrandMesh,
    topo: Option<(usize, usize, Topology)>,
    last: Option<SdsStepReport>,
}

impl HairGeometrySds {
    /// Wraps any [`Guidance`] (tests and other models); `head` is the bald head in world metres.
    pub fn new(
        guidance: Box<dyn Guidance + Send>,
        prompt: &str,
        head: &TriMesh,
        opts: HairSdsOptions,
    ) -> Result<Self, GuideError> {
        let (norm, center) = head_frame(head, opts.scalp_area, opts.sides, opts.render_size)?;
        Ok(Self {
            guidance,
            prompt: prompt.to_string(),
            head_normals: head.vertex_normals(),
            head: head.clone(),
            norm,
            center,
            opts,
            hair: StrandMesh::new(),
            topo: None,
            last: None,
        })
    }

    /// Loads HumanNorm's models from `dir` (see docs/DIFFUSION.md for the layout) and wraps
    /// them. `head` is the bald head in world metres.
    #[cfg(feature = "diffusion")]
    pub fn from_weights(
        dir: &std::path::Path,
        prompt: &str,
        head: &TriMesh,
        opts: HairSdsOptions,
    ) -> Result<Self, GuideError> {
        let g = crate::humannorm::HumanNormGuidance::geometry(dir, &opts.humannorm)?;
        Self::new(Box::new(g), prompt, head, opts)
    }

    /// What loading the guidance noticed but did not refuse.
    pub fn load_notes(&self) -> Vec<String> {
        self.guidance.load_notes()
    }

    /// The guidance's name.
    pub fn name(&self) -> String {
        format!("hair-geometry SDS ({})", self.guidance.name())
    }

    /// What the last step did.
    pub fn last_report(&self) -> Option<&SdsStepReport> {
        self.last.as_ref()
    }

    /// The prism radius for `strands` guide strands.
    pub fn radius(&self, strands: usize) -> f32 {
        prism_radius(self.opts.scalp_area, strands, self.opts.radius_scale)
    }

    /// The camera of step `step` (seeded per step).
    pub fn view_of_step(&self, step: usize) -> HeadView {
        view_of_step(&self.opts.sampler, self.opts.seed, step, 0x9E37_79B9_7F4A_7C15)
    }

    fn size(&self) -> usize {
        render_side(self.opts.render_size, self.guidance.as_ref())
    }

    /// Renders the normal and depth passes of head + prismatized `guides` seen from `view`
    /// (a camera in the normalised head space).
    pub fn render(&mut self, guides: &StrandSet, view: &HeadView) -> Result<RenderedPasses, GuideError> {
        let p = check_guides(guides)?;
        let cfg = PrismConfig { sides: self.opts.sides, center: self.center };
        let w = self.radius(guides.num_strands());
        prismatize_into(guides.points(), p, Radius::Uniform(w), &cfg, &mut self.hair)?;
        let (positions, normals, faces) = self.scene();
        let key = (faces.len(), self.head.positions.len());
        if self.topo.as_ref().is_none_or(|(f, h, _)| (*f, *h) != key) {
            self.topo = Some((key.0, key.1, Topology::new(&faces)));
        }
        let topo = &self.topo.as_ref().expect("just set").2;
        let size = self.size();
        let camera = self.norm.camera_to_world(&view.camera);
        let frame = Frame::new(&camera, &positions, &faces, size, size, RasterOptions::default())?;
        let nm = normal_map(&frame, &normals, &faces, topo)?;
        let dm = depth_pass(&frame, &faces, topo)?;
        Ok(RenderedPasses {
            view: *view,
            size,
            normal: ImageBatch::single(size, size, nm.image.clone())?,
            depth: ImageBatch::single(size, size, dm.image.clone())?,
            frame,
            normal_map: nm,
            depth_map: dm,
        })
    }

    fn scene(&self) -> (Vec<Vec3>, Vec<Vec3>, Vec<[u32; 3]>) {
        let nh = self.head.positions.len() as u32;
        let mut positions = self.head.positions.clone();
        positions.extend_from_slice(self.hair.positions());
        let mut normals = self.head_normals.clone();
        normals.extend_from_slice(self.hair.normals());
        let mut faces = self.head.faces.clone();
        faces.extend(self.hair.faces().iter().map(|f| f.map(|i| i + nh)));
        (positions, normals, faces)
    }

    /// Carries dL/d(normal image) and dL/d(depth image) (RGB per pixel each, already weighted)
    /// back to the guide points; returns dL/dp per point.
    pub fn backward(
        &self,
        guides: &StrandSet,
        passes: &RenderedPasses,
        grad_normal: &[f32],
        grad_depth: &[f32],
    ) -> Result<Vec<Vec3>, GuideError> {
        let p = check_guides(guides)?;
        let (positions, normals, faces) = self.scene();
        let nh = self.head.positions.len();
        let f = &passes.frame;
        let vg = normal_map_backward(f, &normals, &faces, &passes.normal_map, grad_normal)?;
        let g_depth = depth_pass_backward(f, &faces, &passes.depth_map, grad_depth)?;
        let hair_faces = self.hair.faces();
        let hair_pos = &positions[nh..];
        // Prism normals are area-weighted vertex normals of the prism faces (local indices).
        let g_from_normals = vertex_normals_backward(hair_pos, hair_faces, &vg.normals[nh..]);
        let g_vertices: Vec<Vec3> =
            (0..hair_pos.len()).map(|i| vg.positions[nh + i] + g_depth[nh + i] + g_from_normals[i]).collect();
        let cfg = PrismConfig { sides: self.opts.sides, center: self.center };
        let w = self.radius(guides.num_strands());
        let pg = prism_backward(guides.points(), p, Radius::Uniform(w), &cfg, &g_vertices)?;
        Ok(pg.points)
    }

    /// One SDS evaluation for optimisation step `step` of `steps`: ADDS dL/dp (world metres)
    /// into `grad` (len = guides.num_points()) and returns the weighted loss
    /// `depth_weight·L_depth + normal_weight·L_normal`.
    pub fn add_gradients(
        &mut self,
        step: usize,
        steps: usize,
        guides: &StrandSet,
        grad: &mut [Vec3],
    ) -> Result<f64, GuideError> {
        if grad.len() != guides.num_points() {
            return Err(GuideError::Input(format!(
                "gradient buffer has {} entries for {} guide points",
                grad.len(),
                guides.num_points()
            )));
        }
        let view = self.view_of_step(step);
        let passes = self.render(guides, &view)?;
        let prompt = self.prompt.clone();
        let mut ask = |images: &ImageBatch, kind| {
            self.guidance.guide(&GuidanceRequest {
                images,
                kind,
                control: None,
                view: view.view,
                prompt: &prompt,
                step,
                steps,
            })
        };
        let n = ask(&passes.normal, PassKind::Normal)?;
        let d = ask(&passes.depth, PassKind::Depth)?;
        let (wn, wd) = (self.opts.normal_weight as f32, self.opts.depth_weight as f32);
        let gn: Vec<f32> = n.grad.iter().map(|g| g * wn).collect();
        let gd: Vec<f32> = d.grad.iter().map(|g| g * wd).collect();
        let gp = self.backward(guides, &passes, &gn, &gd)?;
        let mut norm = 0.0f64;
        for (a, b) in grad.iter_mut().zip(&gp) {
            if b.is_finite() {
                *a += *b;
                norm += b.length() as f64;
            }
        }
        self.last = Some(SdsStepReport {
            azimuth_deg: view.azimuth_deg,
            elevation_deg: view.elevation_deg,
            normal_loss: n.loss,
            depth_loss: d.loss,
            normal_timestep: n.timestep,
            depth_timestep: d.timestep,
            grad_norm: norm,
        });
        Ok(self.opts.depth_weight * d.loss + self.opts.normal_weight * n.loss)
    }
}

/// What both hair stages (geometry SDS and texture) need from the head before rendering it:
/// its camera normalisation and its bounding-box centre (the DP reference centre), after
/// checking the prism and render options they share.
pub(crate) fn head_frame(
    head: &TriMesh,
    scalp_area: f32,
    sides: usize,
    render_size: Option<usize>,
) -> Result<(HeadNormalization, Vec3), GuideError> {
    let norm =
        HeadNormalization::of_mesh(head).ok_or_else(|| GuideError::Input("head mesh is empty or degenerate".into()))?;
    let (lo, hi) = head.bounds().expect("non-empty: checked by of_mesh");
    if !(scalp_area > 0.0 && scalp_area.is_finite()) {
        return Err(GuideError::Input(format!("scalp area {scalp_area} m² must be positive")));
    }
    if sides < 3 {
        return Err(GuideError::Input(format!("prism sides {sides} must be at least 3")));
    }
    if render_size == Some(0) {
        return Err(GuideError::Input("render size must be positive".into()));
    }
    Ok((norm, 0.5 * (lo + hi)))
}

/// The paper's prism radius √(A_scalp / (π N_s)) · `scale` for `strands` guide strands.
pub(crate) fn prism_radius(scalp_area: f32, strands: usize, scale: f32) -> f32 {
    (scalp_area / (std::f32::consts::PI * strands.max(1) as f32)).sqrt() * scale
}

/// Checks guide strands for rendering (non-empty, uniform, finite, ≥ 2 points) and returns
/// the points per strand.
pub(crate) fn check_guides(guides: &StrandSet) -> Result<usize, GuideError> {
    if guides.is_empty() {
        return Err(GuideError::Input("no guide strands".into()));
    }
    let p = guides.strand_len(0);
    guides.require_uniform(p).map_err(|e| GuideError::Input(format!("guide strands: {e}")))?;
    guides.check_finite().map_err(|e| GuideError::Input(format!("guide strands: {e}")))?;
    if p < 2 {
        return Err(GuideError::Input("guide strands need at least 2 points".into()));
    }
    Ok(p)
}

/// The camera of `step` drawn from `sampler`, seeded by (`seed`, `step`); `salt` keeps the
/// stages' camera sequences apart.
pub(crate) fn view_of_step(sampler: &HeadCameraSampler, seed: u64, step: usize, salt: u64) -> HeadView {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ (step as u64).wrapping_mul(salt));
    sampler.sample(&mut rng)
}

/// The render side: the configured one, else the guidance's preferred size.
pub(crate) fn render_side(configured: Option<usize>, guidance: &(dyn Guidance + Send)) -> usize {
    configured.unwrap_or_else(|| guidance.preferred_size())
}
