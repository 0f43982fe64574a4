//! End-to-end pipeline runs on the real head assets, kept small (few guides, few steps) so
//! the crate's tests stay well under a minute.

use glam::Vec3;
use std::cell::RefCell;
use std::rc::Rc;
use strandhead_geom::StrandSet;
use strandhead_pipeline::{generate, Checkpoint, Config, GuidanceHook, Hooks, PipelineError, Progress, Request};

fn small_config() -> Config {
    let mut c = Config::default();
    c.guides.strands = 200;
    c.dense.strands = 400;
    c.fit.resolution = 32;
    c.optimise.iterations = 6;
    c.optimise.guided_iterations = 6;
    c.optimise.log_every = 1;
    c.checkpoint.every = 2;
    c
}

fn assets() -> strandhead_head::Assets {
    strandhead_head::Assets::locate_or_fetch(None).expect("head assets (run `strandhead assets fetch` once)")
}

/// The bytes `hair.data` would hold.
fn bytes(s: &StrandSet) -> Vec<u8> {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("h.data");
    strandhead_io::write_strands(&p, s).unwrap();
    std::fs::read(p).unwrap()
}

const PROMPT: &str = "A woman with long wavy chestnut brown hair";

#[derive(Default)]
struct Recorder(Vec<String>);
impl Progress for Recorder {
    fn start(&mut self, stage: &str, _: usize) {
        self.0.push(stage.to_string());
    }
    fn step(&mut self, _: usize, _: &str) {}
    fn finish(&mut self, _: &str, _: f64) {}
}

#[test]
fn same_seed_same_bytes_and_resume_matches_an_uninterrupted_run() {
    let assets = assets();
    let saved: Rc<RefCell<Vec<Checkpoint>>> = Rc::default();
    let s2 = saved.clone();
    let mut rec = Recorder::default();
    let a = generate(
        Request { prompt: PROMPT, seed: 3, config: small_config(), assets: &assets, codec: None },
        Hooks {
            checkpoint: Some(Box::new(move |c: &Checkpoint| {
                s2.borrow_mut().push(c.clone());
                Ok(())
            })),
            progress: Some(&mut rec),
            ..Hooks::default()
        },
    )
    .unwrap();
    // Stages in order; every one timed.
    assert_eq!(rec.0, ["spec", "head", "groom", "fit", "optimise", "decode", "curvature", "dense", "colour"]);
    for s in &rec.0 {
        assert!(a.report.timings_s.contains_key(s), "no timing for {s}");
    }
    let r = &a.report;
    assert_eq!(r.metrics.strands, 200);
    assert_eq!(r.metrics.points_per_strand, 100);
    assert_eq!(r.loss_curve.len(), 6);
    assert_eq!(a.dense.as_ref().unwrap().strands.num_strands(), 400);
    assert_eq!(a.colours.len(), 400);
    // Roots never move: the decoder starts every strand at its root.
    for i in 0..200 {
        assert_eq!(a.guides.strands.root(i), a.library.strands.root(i));
    }
    // Checkpoints after the fit and every 2 steps (not after the last).
    let steps: Vec<usize> = saved.borrow().iter().map(|c| c.step).collect();
    assert_eq!(steps, [0, 2, 4]);

    let b = generate(
        Request { prompt: PROMPT, seed: 3, config: small_config(), assets: &assets, codec: None },
        Hooks::default(),
    )
    .unwrap();
    assert_eq!(bytes(&a.guides.strands), bytes(&b.guides.strands), "guides differ between identical runs");
    assert_eq!(bytes(&a.dense.as_ref().unwrap().strands), bytes(&b.dense.as_ref().unwrap().strands));
    assert_eq!(a.report.metrics, b.report.metrics);
    assert_eq!(a.report.loss_curve, b.report.loss_curve);

    // Resume from the step-2 checkpoint (through its byte form) → the same bytes.
    let ck = saved.borrow()[1].clone();
    let ck = Checkpoint::from_bytes(&ck.to_bytes().unwrap(), "test").unwrap();
    let c = generate(
        Request { prompt: PROMPT, seed: 3, config: small_config(), assets: &assets, codec: None },
        Hooks { resume: Some(ck), ..Hooks::default() },
    )
    .unwrap();
    assert_eq!(bytes(&a.guides.strands), bytes(&c.guides.strands), "resumed run differs");
    assert_eq!(a.report.metrics, c.report.metrics);
    assert_eq!(a.report.init_metrics, c.report.init_metrics);
    assert_eq!(a.report.loss_curve, c.report.loss_curve);
}

#[test]
fn a_checkpoint_of_another_run_is_refused_before_any_work() {
    let assets = assets();
    let ck = Checkpoint {
        key: "0000000000000000".into(),
        step: 1,
        resolution: 2,
        channels: 1,
        map: vec![0.0; 4],
        fit_map: vec![0.0; 4],
        adam_m: vec![0.0; 4],
        adam_v: vec![0.0; 4],
        curve: Vec::new(),
        fit_json: "null".into(),
    };
    let t = std::time::Instant::now();
    let e = generate(
        Request { prompt: PROMPT, seed: 3, config: small_config(), assets: &assets, codec: None },
        Hooks { resume: Some(ck), ..Hooks::default() },
    );
    assert!(matches!(e, Err(PipelineError::Checkpoint(_))));
    assert!(t.elapsed().as_secs_f64() < 1.0, "the key check must come before the head build");
}

/// A hook that pulls every point towards +x and counts its calls.
struct PullX {
    calls: Rc<RefCell<Vec<(usize, usize)>>>,
}
impl GuidanceHook for PullX {
    fn add_gradients(&mut self, step: usize, steps: usize, g: &StrandSet, grad: &mut [Vec3]) -> anyhow::Result<f64> {
        assert_eq!(grad.len(), g.num_points());
        self.calls.borrow_mut().push((step, steps));
        let mut l = 0.0;
        for (p, d) in g.points().iter().zip(grad.iter_mut()) {
            l -= p.x as f64;
            *d -= Vec3::X;
        }
        Ok(l)
    }
    fn name(&self) -> String {
        "pull-x".into()
    }
}

#[test]
fn guidance_hook_is_called_every_step_and_moves_the_hair() {
    let assets = assets();
    let calls: Rc<RefCell<Vec<(usize, usize)>>> = Rc::default();
    let mut cfg = small_config();
    cfg.weights.guidance = 1e4;
    cfg.geometry.project_out = false;
    let with = generate(
        Request { prompt: PROMPT, seed: 1, config: cfg.clone(), assets: &assets, codec: None },
        Hooks { guidance: Some(Box::new(PullX { calls: calls.clone() })), ..Hooks::default() },
    )
    .unwrap();
    assert_eq!(*calls.borrow(), (0..6).map(|s| (s, 6)).collect::<Vec<_>>());
    // With a hook the guided schedule applies (the paper's 5000 by default, 6 here).
    assert_eq!(Config::default().optimise.guided_iterations, 5000);
    assert_eq!(with.report.guidance, "pull-x");
    assert!(with.report.loss_curve.iter().all(|r| r.guidance != 0.0));
    let without =
        generate(Request { prompt: PROMPT, seed: 1, config: cfg, assets: &assets, codec: None }, Hooks::default())
            .unwrap();
    assert_eq!(without.report.guidance, "prior");
    let mean_x = |s: &StrandSet| s.points().iter().map(|p| p.x as f64).sum::<f64>() / s.num_points() as f64;
    assert!(
        mean_x(&with.guides.strands) > mean_x(&without.guides.strands) + 1e-4,
        "{} vs {}",
        mean_x(&with.guides.strands),
        mean_x(&without.guides.strands)
    );
}

#[test]
fn bald_prompt_gives_no_hair_and_no_error() {
    let assets = assets();
    let g = generate(
        Request { prompt: "A bald man", seed: 0, config: small_config(), assets: &assets, codec: None },
        Hooks::default(),
    )
    .unwrap();
    assert_eq!(g.guides.strands.num_strands(), 0);
    assert!(g.dense.is_none());
    assert_eq!(g.report.metrics.strands, 0);
    assert!(g.report.acceptance.all());
}

/// Straight hair is the hardest case for the curvature target (codec jitter and the bends
/// of pushing strands out of the head); the detail term and the refine stage must bring it
/// within the issue's ±30 % with no point left inside the head, and the fit's detail must
/// make the initial guides reproduce the library groom closely.
#[test]
fn straight_hair_meets_the_curvature_target_without_collisions() {
    let assets = assets();
    let mut cfg = small_config();
    cfg.guides.strands = 300;
    let prompt = "A mature European woman with medium-length, straight auburn hair";
    let g = generate(Request { prompt, seed: 0, config: cfg.clone(), assets: &assets, codec: None }, Hooks::default())
        .unwrap();
    let m = &g.report.metrics;
    assert!((m.c_mean - m.c_target).abs() / m.c_target < 0.3, "C_mean {} vs C_target {}", m.c_mean, m.c_target);
    assert_eq!(m.collision_fraction, 0.0);
    assert!(m.cs_ori >= 0.9, "CS_ori {}", m.cs_ori);
    // With the detail kept, the initial guides are the library groom up to float rounding.
    let init = &g.report.init_metrics;
    assert!(
        (init.c_mean - g.report.library_metrics.c_mean).abs() < 1e-3,
        "{} vs {}",
        init.c_mean,
        g.report.library_metrics.c_mean
    );
    // Without the refine stage the same run misses the target (the stage is what fixes it).
    cfg.refine.steps = 0;
    let g0 =
        generate(Request { prompt, seed: 0, config: cfg, assets: &assets, codec: None }, Hooks::default()).unwrap();
    let m0 = &g0.report.metrics;
    assert!(
        (m0.c_mean - m0.c_target).abs() > (m.c_mean - m.c_target).abs(),
        "refine did not help: {} vs {}",
        m0.c_mean,
        m.c_mean
    );
}

/// Flat-lying styles start from a library groom whose C_mean is already within 1e-4 of the
/// target, so L_cur at the start is tiny and the latent steps leave it higher; the final
/// line search must bring it below its starting value without raising any other term, and
/// the projection must leave nothing inside the margins (L_colli, L_face, L_bbox all 0).
#[test]
fn slicked_back_ends_with_every_loss_lower() {
    let assets = assets();
    let prompt = "A handsome American man with slicked-back sandy blonde hair.";
    let g =
        generate(Request { prompt, seed: 0, config: small_config(), assets: &assets, codec: None }, Hooks::default())
            .unwrap();
    let (i, f) = (&g.report.losses_init, &g.report.losses_final);
    assert!(g.report.acceptance.every_loss_lower, "init {i:?}\nfinal {f:?}\nstages {:?}", g.report.stage_losses);
    assert!(f.cur < i.cur, "L_cur {} → {}", i.cur, f.cur);
    assert_eq!((f.colli, f.face, f.bbox), (0.0, 0.0, 0.0));
    let names: Vec<&str> = g.report.stage_losses.iter().map(|s| s.stage.as_str()).collect();
    assert_eq!(names.first(), Some(&"decode"));
    assert_eq!(names.last(), Some(&"curvature"));
    assert_eq!(g.report.stage_losses.last().unwrap().losses.total, f.total);
    let search = g.report.curvature_search.as_ref().expect("the line search ran");
    assert!(search.after <= search.before, "{search:?}");
}
