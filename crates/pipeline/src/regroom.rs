//! A finished run from an edited or transferred groom: the dense hair re-interpolated from
//! its guides, the colours from the melanin model, the metrics measured on the guides and a
//! report saying which command made it. `edit` and `transfer` write their folders from this,
//! so their folders hold what a generate folder holds.

use crate::colour::ColourModel;
use crate::metrics::{measure_guides, Acceptance, Metrics};
use crate::run::{Generated, LossRecord, Report};
use crate::Config;
use strandhead_hair::densify;
use strandhead_head::Head;
use strandhead_spec::Spec;

/// What an edit or transfer produced.
pub struct Regroom<'a> {
    pub spec: Spec,
    pub head: Head,
    pub groom: &'a strandhead_edit::Groom,
    /// Dense strands to interpolate (0: none).
    pub dense_count: usize,
    pub config: &'a Config,
    pub seed: u64,
    /// The metrics of the groom before the edit (the report's init and library metrics).
    pub metrics_before: Metrics,
    pub projected_points: usize,
    /// `edit` or `transfer` (the report's `guidance`).
    pub made_by: &'a str,
}

/// The run that `r` amounts to.
pub fn regroom(r: Regroom<'_>) -> anyhow::Result<Generated> {
    let mut spec = r.spec;
    spec.hair.color = r.groom.color.clone();
    let guides = r.groom.to_guides(&r.head, &spec.hair)?;
    let dense = if r.dense_count > 0 && guides.strands.num_strands() > 0 {
        Some(densify(&r.head, &guides, r.dense_count, r.seed)?)
    } else {
        None
    };
    let colours = ColourModel::new(&spec.hair.color, &r.config.colour)
        .strands(dense.as_ref().map_or(0, |d| d.strands.num_strands()), r.seed);
    let m = measure_guides(&r.head, &guides.strands, &spec.hair, None);
    let acceptance = Acceptance::new(&m, spec.hair.fringe, true);
    let report = Report {
        prompt: spec.prompt.clone(),
        seed: r.seed,
        spec: spec.clone(),
        metrics: m,
        init_metrics: r.metrics_before.clone(),
        library_metrics: r.metrics_before,
        loss_curve: Vec::new(),
        losses_init: LossRecord::default(),
        losses_final: LossRecord::default(),
        acceptance,
        fit: None,
        bbox: None,
        guidance: r.made_by.to_string(),
        projected_points: r.projected_points,
        stage_losses: Vec::new(),
        curvature_search: None,
        timings_s: Default::default(),
        version: env!("CARGO_PKG_VERSION").to_string(),
        hair_groups: Vec::new(),
    };
    Ok(Generated { spec, head: r.head, library: guides.clone(), guides, dense, colours, nst: None, report })
}
