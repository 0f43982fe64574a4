//! The hook through which guidance (SDS from diffusion models) adds gradients to the hair
//! geometry optimisation. The pipeline knows nothing of diffusion: it calls the hook once
//! per step after the prior losses, with the decoded guide strands, and adds whatever
//! `dL/dp` the hook writes (scaled by `weights.guidance`) before back-propagating through
//! the decoder. With no hook the run is the prior mode.

use glam::Vec3;
use strandhead_geom::StrandSet;

/// Guidance gradients on the decoded guide strands (CONTRACTS.md §2).
pub trait GuidanceHook {
    /// Called once per hair-geometry optimisation step after the prior losses. Adds dL/dp (world metres)
    /// for the current decoded guide strands into `grad` (len = guides.num_points()) and returns its loss.
    fn add_gradients(
        &mut self,
        step: usize,
        steps: usize,
        guides: &StrandSet,
        grad: &mut [Vec3],
    ) -> anyhow::Result<f64>;
    fn name(&self) -> String;
}
