//! The staged run: spec → head → library groom → NST fit → loss-driven optimisation of the
//! NST (+ guidance hook) → decoded guides → dense hair → strand colour.

use crate::checkpoint::{run_key, Checkpoint};
use crate::colour::{ColourModel, StrandColour};
use crate::metrics::{measure_guides, neighbour_pairs, Acceptance, BoxBounds, Metrics};
use crate::{Config, GuidanceHook, PipelineError, Progress};
use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;
use strandhead_codec::{fit_nst, FitConfig, Nst, NstDecoder, NstKind, RootFrame, StrandCodec};
use strandhead_geom::StrandSet;
use strandhead_hair::{densify, grow_guides, Dense, GrowOptions, Guides};
use strandhead_head::{Assets, Head};
use strandhead_spec::Spec;

/// Points per strand (the codec's).
pub const POINTS: usize = strandhead_codec::POINTS;
/// Most L_cur line searches of the final "curvature" stage (each stops the loop when it
/// finds no improving step).
const CURVATURE_ROUNDS: usize = 4;

/// What to generate.
pub struct Request<'a> {
    pub prompt: &'a str,
    pub seed: u64,
    pub config: Config,
    pub assets: &'a Assets,
    /// The strand codec (default: [`strandhead_codec::weights::load_default`]).
    pub codec: Option<StrandCodec>,
}

/// Everything the caller can plug into a run.
#[derive(Default)]
pub struct Hooks<'a> {
    /// Guidance gradients added every optimisation step (`None`: prior mode).
    pub guidance: Option<Box<dyn GuidanceHook + 'a>>,
    /// Stage progress (`None`: silent).
    pub progress: Option<&'a mut dyn Progress>,
    /// Called with a checkpoint after the fit and every `checkpoint.every` steps; an error
    /// stops the run.
    #[allow(clippy::type_complexity)]
    pub checkpoint: Option<Box<dyn FnMut(&Checkpoint) -> Result<(), String> + 'a>>,
    /// Continue from this checkpoint (its key must match the run's).
    pub resume: Option<Checkpoint>,
    /// Set to stop the run at the next step (Ctrl-C).
    pub cancel: Option<&'a AtomicBool>,
}

/// The loss terms at one step (each weighted, as added to the total).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LossRecord {
    pub step: usize,
    pub total: f64,
    pub ori: f64,
    pub cur: f64,
    pub bbox: f64,
    pub face: f64,
    pub colli: f64,
    /// The guidance hook's loss (0 in prior mode).
    pub guidance: f64,
}

/// The loss terms on the guides right after one post-optimisation stage.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StageLosses {
    pub stage: String,
    pub losses: LossRecord,
}

/// How the hair initialisation (NST fit) went.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitSummary {
    pub resolution: usize,
    pub steps: usize,
    /// Mean / p95 point distance of the decoded initial guides from the library groom (mm).
    pub mean_error_mm: f64,
    pub p95_error_mm: f64,
    /// The same before the fit steps (right after the least-squares initialisation).
    pub init_mean_error_mm: f64,
}

/// `report.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Report {
    pub prompt: String,
    pub seed: u64,
    pub spec: Spec,
    /// Measured on the final guides (`hair_guides.data`).
    pub metrics: Metrics,
    /// Measured on the guides decoded from the fitted NST, before the optimisation.
    pub init_metrics: Metrics,
    /// Measured on the library groom the NST was fitted to.
    pub library_metrics: Metrics,
    pub loss_curve: Vec<LossRecord>,
    /// Loss terms at the start of the optimisation and on the final guides.
    pub losses_init: LossRecord,
    pub losses_final: LossRecord,
    pub acceptance: Acceptance,
    pub fit: Option<FitSummary>,
    /// L_bbox's box (so `eval` can measure `bbox_fraction`).
    pub bbox: Option<BoxBounds>,
    /// `"prior"` or the guidance hook's name.
    pub guidance: String,
    /// Points moved by the final projection out of the head / face volume.
    pub projected_points: usize,
    /// The loss terms after each stage that changes the guides once the latent optimisation
    /// is over ("decode", then "refine", "box", "project" where they ran), so a regression
    /// in a term can be traced to the stage that caused it.
    #[serde(default)]
    pub stage_losses: Vec<StageLosses>,
    /// What the final L_cur line search did (`None` when `refine.line_search` is off).
    #[serde(default)]
    pub curvature_search: Option<crate::curvature::LineSearch>,
    pub timings_s: BTreeMap<String, f64>,
    pub version: String,
    /// Guide and dense strand counts and the dense density of every hair group, as written
    /// (filled by the folder writer).
    #[serde(default)]
    pub hair_groups: Vec<HairGroupReport>,
}

/// One hair group in `report.json`: its strands and their density on the area it grows from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HairGroupReport {
    /// `scalp`, `eyebrows`, `eyelashes` or `facial_hair`.
    pub group: String,
    pub guides: usize,
    pub dense: usize,
    /// The area the group grows from (the measured scalp area for the scalp), cm².
    pub area_cm2: f64,
    /// Dense strands per cm² of that area.
    pub dense_per_cm2: f64,
}

/// A finished run.
pub struct Generated {
    pub spec: Spec,
    pub head: Head,
    /// The library groom (initialisation target).
    pub library: Guides,
    /// The final guides (same roots as `library`).
    pub guides: Guides,
    pub dense: Option<Dense>,
    /// Colour of every dense strand (empty without dense hair).
    pub colours: Vec<StrandColour>,
    pub nst: Option<Nst>,
    pub report: Report,
}

struct Stages<'p, 'a> {
    progress: Option<&'p mut (dyn Progress + 'a)>,
    timings: BTreeMap<String, f64>,
    current: Option<(String, Instant)>,
}

impl<'p, 'a> Stages<'p, 'a> {
    fn start(&mut self, name: &str, total: usize) {
        self.end();
        if let Some(p) = self.progress.as_deref_mut() {
            p.start(name, total);
        }
        self.current = Some((name.to_string(), Instant::now()));
    }
    fn step(&mut self, done: usize, msg: &str) {
        if let Some(p) = self.progress.as_deref_mut() {
            p.step(done, msg);
        }
    }
    fn end(&mut self) {
        if let Some((name, t)) = self.current.take() {
            let s = t.elapsed().as_secs_f64();
            *self.timings.entry(name.clone()).or_insert(0.0) += s;
            if let Some(p) = self.progress.as_deref_mut() {
                p.finish(&name, s);
            }
        }
    }
}

/// The prior losses (and their gradient) of one set of guides.
struct Losses<'h> {
    head: &'h Head,
    pairs: Vec<(usize, usize)>,
    bbox: Option<strandhead_loss::BBox>,
    c_target: f64,
    fringe: bool,
    cfg: Config,
}

impl Losses<'_> {
    fn eval(&self, s: &StrandSet, grad: &mut [Vec3]) -> LossRecord {
        let w = &self.cfg.weights;
        let g = &self.cfg.geometry;
        let ori = strandhead_loss::l_ori(s, &self.pairs, w.ori, grad);
        let cur = strandhead_loss::l_cur(s, self.c_target, w.cur, grad);
        let bbox = self.bbox.as_ref().map_or(0.0, |b| strandhead_loss::l_bbox(s, b, w.bbox, grad));
        let face = if self.fringe {
            0.0
        } else {
            strandhead_loss::l_sdf_inside(s, &self.head.face_sdf, g.face_margin_m, w.face, grad)
        };
        let colli = strandhead_loss::l_sdf_inside(s, &self.head.sdf, g.collision_margin_m, w.colli, grad);
        LossRecord { step: 0, total: ori + cur + bbox + face + colli, ori, cur, bbox, face, colli, guidance: 0.0 }
    }
}

/// Runs the pipeline.
pub fn generate(req: Request<'_>, hooks: Hooks<'_>) -> Result<Generated, PipelineError> {
    let Hooks { mut guidance, progress, mut checkpoint, resume, cancel } = hooks;
    let cfg = req.config.clone();
    cfg.validate().map_err(PipelineError::Config)?;
    let key = run_key(req.prompt, req.seed, &cfg.to_toml());
    let cancelled = || cancel.is_some_and(|c| c.load(Ordering::Relaxed));
    if let Some(ck) = &resume {
        if ck.key != key {
            return Err(PipelineError::Checkpoint(
                "the checkpoint belongs to a different run (prompt, seed or config changed); run without --resume"
                    .into(),
            ));
        }
    }
    let mut st = Stages { progress, timings: BTreeMap::new(), current: None };

    st.start("spec", 0);
    let spec = strandhead_spec::parse_prompt(req.prompt)?;
    st.start("head", 0);
    let head = Head::build(&spec.head, req.assets)?;
    if cancelled() {
        return Err(PipelineError::Cancelled);
    }
    st.start("groom", 0);
    let opts = GrowOptions { guides: cfg.guides.strands, points: POINTS, seed: req.seed };
    let library = grow_guides(&head, &spec.hair, &opts)?;
    let bbox = strandhead_loss::BBox::around(&library.strands, cfg.geometry.bbox_enlarge);
    let bounds = bbox.as_ref().map(|b| BoxBounds { min: b.min.to_array(), max: b.max.to_array() });
    let library_metrics = measure_guides(&head, &library.strands, &spec.hair, bounds.as_ref());
    let guidance_name = guidance.as_ref().map_or_else(|| "prior".to_string(), |g| g.name());
    // SDS needs the paper's long schedule; the prior losses alone converge in tens of steps.
    let iters = if guidance.is_some() { cfg.optimise.guided_iterations } else { cfg.optimise.iterations };

    // Bald (or nothing grew): no strands to fit or optimise.
    if library.strands.is_empty() {
        st.end();
        let m = measure_guides(&head, &library.strands, &spec.hair, None);
        let report = Report {
            prompt: req.prompt.to_string(),
            seed: req.seed,
            spec: spec.clone(),
            acceptance: Acceptance::new(&m, spec.hair.fringe, true),
            metrics: m.clone(),
            init_metrics: m.clone(),
            library_metrics: m,
            loss_curve: Vec::new(),
            losses_init: LossRecord::default(),
            losses_final: LossRecord::default(),
            fit: None,
            bbox: None,
            guidance: guidance_name,
            projected_points: 0,
            stage_losses: Vec::new(),
            curvature_search: None,
            timings_s: st.timings,
            version: env!("CARGO_PKG_VERSION").to_string(),
            hair_groups: Vec::new(),
        };
        return Ok(Generated {
            spec,
            head,
            guides: library.clone(),
            library,
            dense: None,
            colours: Vec::new(),
            nst: None,
            report,
        });
    }

    // Hair initialisation: the NST whose decoded strands reproduce the library groom.
    st.start("fit", cfg.fit.steps);
    let codec = match req.codec {
        Some(c) => c,
        None => strandhead_codec::weights::load_default()?,
    };
    let n = library.strands.num_strands();
    let mut uvs: Vec<Vec2> = Vec::with_capacity(n);
    let mut frames: Vec<RootFrame> = Vec::with_capacity(n);
    let mut roots: Vec<Vec3> = Vec::with_capacity(n);
    for r in &library.roots {
        let sp = head.scalp.project(r.position);
        uvs.push(r.uv.clamp(Vec2::ZERO, Vec2::ONE));
        frames.push(RootFrame::from_normal_tangent(r.normal, sp.tangent)?);
        roots.push(r.position);
    }
    let res = cfg.fit.resolution;
    let (fit_map, mut adam_m, mut adam_v, mut curve, start_step, fit_summary, resumed_map) = match resume {
        Some(ck) => {
            if ck.resolution != res || ck.channels != codec.latent_dim() || ck.step > iters {
                return Err(PipelineError::Checkpoint("checkpoint shape or step does not fit this config".into()));
            }
            let fit: Option<FitSummary> = serde_json::from_str(&ck.fit_json).ok();
            (ck.fit_map, ck.adam_m, ck.adam_v, ck.curve, ck.step, fit, Some(ck.map))
        }
        None => {
            let fc = FitConfig {
                resolution: res,
                kind: NstKind::Direct,
                steps: cfg.fit.steps,
                lr: cfg.fit.lr,
                max_seconds: f64::INFINITY,
                init_from_encoder: true,
                init_solve_smoothness: Some(cfg.fit.init_smoothness),
                seed: req.seed,
                log_every: 1,
                ..FitConfig::default()
            };
            let mut done = 0;
            let (nst, rep) = fit_nst(&codec, &library.strands, &uvs, &frames, &fc, |_| {
                done += 1;
            })?;
            let fit = FitSummary {
                resolution: res,
                steps: rep.steps_done,
                mean_error_mm: rep.final_error.mean_m * 1e3,
                p95_error_mm: rep.final_error.p95_m * 1e3,
                init_mean_error_mm: rep.initial.mean_m * 1e3,
            };
            let len = nst.map.len();
            (nst.map, vec![0.0; len], vec![0.0; len], Vec::new(), 0, Some(fit), None)
        }
    };
    let mut map = resumed_map.unwrap_or_else(|| fit_map.clone());
    let fit_json = serde_json::to_string(&fit_summary).unwrap_or_else(|_| "null".into());
    let decoder = NstDecoder::new(&codec, &uvs, &roots, &frames, res)?;
    // Strand detail the codec cannot represent (tight coils, the library's flyaway combing,
    // hem shapes): the per-point difference between the library groom and the decoded fit,
    // added back to every decoded state as a constant, so the latent map carries the shape
    // changes and the groom keeps its strand-level detail. Its gradient is the identity.
    let detail: Option<Vec<Vec3>> = if cfg.fit.keep_detail {
        let fitted = decoder.decode(&fit_map)?;
        Some(library.strands.points().iter().zip(fitted.points()).map(|(l, f)| *l - *f).collect())
    } else {
        None
    };
    let with_detail = |mut s: StrandSet| -> StrandSet {
        if let Some(d) = &detail {
            if d.len() == s.num_points() {
                for (p, r) in s.points_mut().iter_mut().zip(d) {
                    *p += *r;
                }
            }
        }
        s
    };
    let losses = Losses {
        head: &head,
        pairs: neighbour_pairs(&head, &library.strands),
        bbox,
        c_target: spec.hair.c_target as f64,
        fringe: spec.hair.fringe,
        cfg: cfg.clone(),
    };
    // The initial guides: decoded from the fitted map (before any optimisation step).
    let init_strands = with_detail(decoder.decode(&fit_map)?);
    // The optimiser state after `step` steps, as `--resume` reads it back.
    let snapshot = |step: usize, map: &[f32], adam_m: &[f32], adam_v: &[f32], curve: &[LossRecord]| Checkpoint {
        key: key.clone(),
        step,
        resolution: res,
        channels: codec.latent_dim(),
        map: map.to_vec(),
        fit_map: fit_map.clone(),
        adam_m: adam_m.to_vec(),
        adam_v: adam_v.to_vec(),
        curve: curve.to_vec(),
        fit_json: fit_json.clone(),
    };
    if start_step == 0 {
        if let Some(save) = checkpoint.as_mut() {
            save(&snapshot(0, &map, &adam_m, &adam_v, &curve)).map_err(PipelineError::Checkpoint)?;
        }
    }

    // Hair geometry optimisation: Adam on the latent map.
    st.start("optimise", iters);
    let o = &cfg.optimise;
    let mut init_record: Option<LossRecord> = curve.first().cloned();
    for step in start_step..iters {
        if cancelled() {
            return Err(PipelineError::Cancelled);
        }
        let fwd = decoder.forward(&map)?;
        let current = with_detail(fwd.strands.clone());
        let mut grad = vec![Vec3::ZERO; current.num_points()];
        let mut rec = losses.eval(&current, &mut grad);
        if let Some(h) = guidance.as_mut() {
            let mut g2 = vec![Vec3::ZERO; grad.len()];
            let l = h
                .add_gradients(step, iters, &current, &mut g2)
                .map_err(|e| PipelineError::Guidance { name: h.name(), source: e })?;
            let w = cfg.weights.guidance as f32;
            for (a, b) in grad.iter_mut().zip(&g2) {
                *a += *b * w;
            }
            rec.guidance = l * cfg.weights.guidance;
            rec.total += rec.guidance;
        }
        rec.step = step;
        if !rec.total.is_finite() || grad.iter().any(|g| !g.is_finite()) {
            return Err(PipelineError::Diverged { step, what: "non-finite loss or point gradient".into() });
        }
        if step == 0 {
            init_record = Some(rec.clone());
        }
        if step == 0 || step + 1 == iters || step % o.log_every.max(1) == 0 {
            curve.push(rec.clone());
        }
        let gmap = decoder.backward(fwd, &grad)?;
        let lr = cfg.lr_at(step, iters);
        let t = (step + 1) as i32;
        let (b1, b2) = (o.beta1, o.beta2);
        let (c1, c2) = (1.0 - b1.powi(t), 1.0 - b2.powi(t));
        for i in 0..map.len() {
            let g = gmap[i] as f64;
            let m = b1 * adam_m[i] as f64 + (1.0 - b1) * g;
            let v = b2 * adam_v[i] as f64 + (1.0 - b2) * g * g;
            adam_m[i] = m as f32;
            adam_v[i] = v as f32;
            map[i] = (map[i] as f64 - lr * (m / c1) / ((v / c2).sqrt() + o.eps)) as f32;
        }
        st.step(
            step + 1,
            &format!("L {:.1} (ori {:.1} cur {:.1} colli {:.2})", rec.total, rec.ori, rec.cur, rec.colli),
        );
        let every = cfg.checkpoint.every;
        if every > 0 && (step + 1) % every == 0 && step + 1 < iters {
            if let Some(save) = checkpoint.as_mut() {
                save(&snapshot(step + 1, &map, &adam_m, &adam_v, &curve)).map_err(PipelineError::Checkpoint)?;
            }
        }
    }
    st.start("decode", 0);
    let mut final_strands = with_detail(decoder.decode(&map)?);
    let mut stage_losses = Vec::new();
    let mut record_stage = |name: &str, s: &StrandSet| {
        let mut g = vec![Vec3::ZERO; s.num_points()];
        let mut losses = losses.eval(s, &mut g);
        losses.step = iters;
        stage_losses.push(StageLosses { stage: name.to_string(), losses });
    };
    record_stage("decode", &final_strands);
    let mut projected = 0;
    let off_target = {
        let c = strandhead_geom::stats::c_mean(&final_strands) as f64;
        let t = spec.hair.c_target as f64;
        t > 0.0 && (c - t).abs() / t > cfg.refine.tolerance
    };
    if cfg.refine.steps > 0 && off_target {
        st.start("refine", 0);
        let uv: Vec<_> = library.roots.iter().map(|r| r.uv).collect();
        let all: Vec<usize> = (0..final_strands.num_strands()).filter(|&i| final_strands.strand_len(i) > 1).collect();
        let t = strandhead_edit::RelaxTargets {
            c_target: Some(spec.hair.c_target as f64),
            avoid_face: !spec.hair.fringe,
            steps: cfg.refine.steps,
            lr_per_segment: cfg.refine.lr_per_segment,
            ori_weight: cfg.weights.ori,
            bbox: losses.bbox,
        };
        projected += strandhead_edit::relax(&head, &mut final_strands, &uv, &all, &t);
        record_stage("refine", &final_strands);
    }
    // The hard constraints the final guides get: L_colli's, L_face's margin and L_bbox's
    // box, by a walk that keeps segment lengths and the directions of unpushed segments.
    let clearance = strandhead_edit::Clearance {
        head: cfg.geometry.collision_margin_m,
        face: (!spec.hair.fringe).then_some(cfg.geometry.face_margin_m),
        bbox: losses.bbox,
    };
    let project = |s: &mut StrandSet| -> usize {
        if cfg.geometry.project_out {
            strandhead_edit::project_out_within(&head, s, &clearance)
        } else {
            0
        }
    };
    if cfg.geometry.project_out {
        projected += project(&mut final_strands);
        record_stage("project", &final_strands);
    }
    let mut curvature_search = None;
    if cfg.refine.line_search {
        st.start("curvature", 0);
        let total = |s: &StrandSet| {
            let mut g = vec![Vec3::ZERO; s.num_points()];
            losses.eval(s, &mut g).total
        };
        let keep_ori = |s: &StrandSet, g: &mut [Vec3]| {
            strandhead_loss::l_ori(s, &losses.pairs, cfg.weights.ori, g);
        };
        curvature_search = Some(crate::curvature::line_search_cur_rounds(
            &mut final_strands,
            spec.hair.c_target as f64,
            CURVATURE_ROUNDS,
            &keep_ori,
            &|s| {
                project(s);
            },
            &total,
        ));
        record_stage("curvature", &final_strands);
    }
    let mut g = vec![Vec3::ZERO; final_strands.num_points()];
    let mut final_record = losses.eval(&final_strands, &mut g);
    final_record.step = iters;
    let init_record = match init_record {
        Some(r) => r,
        None => {
            let mut g = vec![Vec3::ZERO; init_strands.num_points()];
            losses.eval(&init_strands, &mut g)
        }
    };
    let init_metrics = measure_guides(&head, &init_strands, &spec.hair, bounds.as_ref());
    let metrics = measure_guides(&head, &final_strands, &spec.hair, bounds.as_ref());
    let lower = |a: f64, b: f64| b < a || (a == 0.0 && b == 0.0);
    let every_lower = lower(init_record.ori, final_record.ori)
        && lower(init_record.cur, final_record.cur)
        && lower(init_record.bbox, final_record.bbox)
        && lower(init_record.face, final_record.face)
        && lower(init_record.colli, final_record.colli);
    let guides = Guides { strands: final_strands, ..library.clone() };

    st.start("dense", 0);
    let dense = densify(&head, &guides, cfg.dense.count(head.scalp.area), req.seed)?;
    st.start("colour", 0);
    let colours = ColourModel::new(&spec.hair.color, &cfg.colour).strands(dense.strands.num_strands(), req.seed);
    st.end();
    let report = Report {
        prompt: req.prompt.to_string(),
        seed: req.seed,
        spec: spec.clone(),
        acceptance: Acceptance::new(&metrics, spec.hair.fringe, every_lower),
        metrics,
        init_metrics,
        library_metrics,
        loss_curve: curve,
        losses_init: init_record,
        losses_final: final_record,
        fit: fit_summary,
        bbox: bounds,
        guidance: guidance_name,
        projected_points: projected,
        stage_losses,
        curvature_search,
        timings_s: st.timings,
        version: env!("CARGO_PKG_VERSION").to_string(),
        hair_groups: Vec::new(),
    };
    let nst = Nst { resolution: res, channels: codec.latent_dim(), map };
    Ok(Generated { spec, head, library, guides, dense: Some(dense), colours, nst: Some(nst), report })
}
