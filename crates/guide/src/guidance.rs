//! The [`Guidance`] trait: rendered images in, a loss and its gradient with respect to every
//! image value out. Implementations: [`crate::humannorm::HumanNormGuidance`] (SDS with
//! HumanNorm's diffusion models, feature `diffusion`) and anything a caller writes (tests use
//! analytic image losses).

use crate::GuideError;
use strandhead_render::ViewWord;

/// Which render pass the images are; selects the diffusion model and the prompt suffix.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PassKind {
    /// Camera-space normals stored as (n + 1)/2 on black.
    Normal,
    /// Disparity min–max normalised inside the mask, black background, three equal channels.
    Depth,
    /// Albedo / colour; the request's `control` carries the normal map for the ControlNet.
    Colour,
}

impl PassKind {
    /// HumanNorm's prompt suffix for the pass (before the view word).
    pub fn prompt_suffix(self) -> &'static str {
        match self {
            PassKind::Normal => ", black background, normal map",
            PassKind::Depth => ", black background, depth map",
            PassKind::Colour => "",
        }
    }
}

/// A batch of RGB images, `batch × height × width × 3` floats in [0, 1], row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageBatch {
    pub batch: usize,
    pub height: usize,
    pub width: usize,
    pub data: Vec<f32>,
}

impl ImageBatch {
    /// Checks that `data` holds `batch·height·width·3` finite values.
    pub fn new(batch: usize, height: usize, width: usize, data: Vec<f32>) -> Result<Self, GuideError> {
        let expected = batch * height * width * 3;
        if batch == 0 || height == 0 || width == 0 {
            return Err(GuideError::Input(format!("image batch {batch}x{height}x{width} is empty")));
        }
        if data.len() != expected {
            return Err(GuideError::Input(format!(
                "image batch {batch}x{height}x{width}x3 needs {expected} values, got {}",
                data.len()
            )));
        }
        if let Some(i) = data.iter().position(|v| !v.is_finite()) {
            return Err(GuideError::Input(format!("image value {i} is not finite")));
        }
        Ok(Self { batch, height, width, data })
    }

    /// One image from interleaved RGB pixels.
    pub fn single(height: usize, width: usize, data: Vec<f32>) -> Result<Self, GuideError> {
        Self::new(1, height, width, data)
    }

    /// A single-channel image repeated into three channels (the depth pass).
    pub fn gray_to_rgb(height: usize, width: usize, gray: &[f32]) -> Result<Self, GuideError> {
        Self::single(height, width, gray.iter().flat_map(|&g| [g, g, g]).collect())
    }
}

/// One guidance query.
#[derive(Clone, Copy, Debug)]
pub struct GuidanceRequest<'a> {
    pub images: &'a ImageBatch,
    pub kind: PassKind,
    /// The normal map that conditions the ControlNet (colour pass only).
    pub control: Option<&'a ImageBatch>,
    /// The camera's view word (", front view" …), shared by the batch.
    pub view: ViewWord,
    /// The prompt without pass or view suffixes.
    pub prompt: &'a str,
    /// Optimisation step and total steps (for timestep schedules).
    pub step: usize,
    pub steps: usize,
}

/// What a guidance query returns.
#[derive(Clone, Debug, PartialEq)]
pub struct GuidanceOutput {
    /// The (unweighted) loss value.
    pub loss: f64,
    /// dL/dimages, same layout as the request's images.
    pub grad: Vec<f32>,
    /// The diffusion timestep used (0 for losses that have none).
    pub timestep: usize,
}

/// Image-space guidance: a loss on rendered images and its gradient.
pub trait Guidance {
    /// Evaluates the loss of `req.images` and dL/dimages.
    fn guide(&mut self, req: &GuidanceRequest<'_>) -> Result<GuidanceOutput, GuideError>;
    /// The side length the guidance wants its images rendered at (512 for SD 1.5).
    fn preferred_size(&self) -> usize;
    /// A short name for logs and reports.
    fn name(&self) -> String;
    /// What loading noticed but did not refuse (unused tensors by name, unusual sizes), for
    /// the user to see; empty by default.
    fn load_notes(&self) -> Vec<String> {
        Vec::new()
    }
    /// MSDS: a multi-step denoising of the noised render `req.image` to a target image of the
    /// same size (`None`: this guidance cannot make targets, the default).
    fn multi_step_target(
        &mut self,
        req: &crate::msds::TargetRequest<'_>,
        opts: &crate::msds::MsdsOptions,
    ) -> Result<Option<ImageBatch>, GuideError> {
        let _ = (req, opts);
        Ok(None)
    }
}
