//! The solver on the real parametric head with grown grooms (≤ 300 guides): rest
//! stability under gravity, a head shake (lengths, collisions, energy, curls), skinning,
//! determinism and bad input.

use glam::Vec3;
use std::sync::OnceLock;
use strandhead_geom::{c_mean, StrandSet};
use strandhead_hair::{grow_guides, GrowOptions};
use strandhead_head::{Assets, Head};
use strandhead_sim::{HeadMotion, Pose, SimError, SimParams, Simulator, Skinning};

fn head() -> &'static Head {
    static HEAD: OnceLock<Head> = OnceLock::new();
    HEAD.get_or_init(|| {
        let assets = Assets::locate_or_fetch(None).expect("head assets");
        Head::build(&Default::default(), &assets).expect("default head")
    })
}

fn groom(prompt: &str, guides: usize) -> StrandSet {
    let spec = strandhead_spec::parse_prompt(prompt).unwrap();
    grow_guides(head(), &spec.hair, &GrowOptions { guides, points: 100, seed: 3 }).unwrap().strands
}

/// Top of the neck, between the ears (where the skull turns).
fn pivot() -> Vec3 {
    let l = &head().landmarks;
    0.5 * (l.ear_left + l.ear_right) - Vec3::Y * 0.02
}

fn max_drift(a: &StrandSet, b: &StrandSet) -> f32 {
    a.points().iter().zip(b.points()).map(|(p, q)| p.distance(*q)).fold(0.0, f32::max)
}

/// Largest |segment length / rest length − 1| over all segments.
fn max_length_error(s: &StrandSet, rest: &StrandSet) -> f32 {
    let mut worst = 0.0f32;
    for (a, b) in s.iter().zip(rest.iter()) {
        for (wa, wb) in a.windows(2).zip(b.windows(2)) {
            let l0 = wb[0].distance(wb[1]);
            if l0 > 1e-6 {
                worst = worst.max((wa[0].distance(wa[1]) / l0 - 1.0).abs());
            }
        }
    }
    worst
}

/// Smallest head SDF over all non-root points (strands in the head rest frame).
fn min_sdf(s: &StrandSet) -> f32 {
    s.iter().flat_map(|st| st.iter().skip(1)).map(|p| head().sdf.value(*p)).fold(f32::INFINITY, f32::min)
}

#[test]
fn gravity_only_groom_stays_at_rest_for_two_seconds() {
    for prompt in ["long straight black hair", "shoulder-length curly hair"] {
        let rest = groom(prompt, 300);
        let mut sim = Simulator::new(&rest, &head().sdf, HeadMotion::Still, SimParams::default()).unwrap();
        let settle = sim.settle().clone();
        let start = sim.rest();
        let mut worst = 0.0f32;
        for _ in 0..48 {
            sim.step_frame();
            worst = worst.max(max_drift(&sim.strands_head_frame(), &start));
        }
        let drift = max_drift(&sim.strands_head_frame(), &start);
        eprintln!(
            "{prompt}: settle {settle:?}; max point drift after 2 s = {:.3} mm (largest at any frame {:.3} mm)",
            drift * 1e3,
            worst * 1e3
        );
        assert!(settle.residual_m < 1e-5, "{prompt}: the groom is not an equilibrium: {settle:?}");
        assert!(worst < 0.003, "{prompt}: drift {worst} m");
        // Without pre-compensation the same groom sags by centimetres: the test can fail.
        let p = SimParams { compensate_gravity: false, ..Default::default() };
        let mut sag = Simulator::new(&rest, &head().sdf, HeadMotion::Still, p).unwrap();
        for _ in 0..48 {
            sag.step_frame();
        }
        let sag_drift = max_drift(&sag.strands_head_frame(), &start);
        eprintln!("{prompt}: without pre-compensation: {:.1} mm", sag_drift * 1e3);
        assert!(sag_drift > 5.0 * drift.max(1e-4), "{prompt}: {sag_drift}");
    }
}

struct ShakeRun {
    max_len_err: f32,
    min_sdf: f32,
    max_energy: f64,
    energy_last_half: f64,
    energy_first_half: f64,
    max_tip_motion: f32,
    c_before: f32,
    c_after: f32,
}

fn shake(prompt: &str, guides: usize, frames: usize) -> ShakeRun {
    let rest = groom(prompt, guides);
    let mut sim = Simulator::new(&rest, &head().sdf, HeadMotion::shake(pivot()), SimParams::default()).unwrap();
    let rest = sim.rest();
    let c_before = c_mean(&rest);
    let mut run = ShakeRun {
        max_len_err: 0.0,
        min_sdf: f32::INFINITY,
        max_energy: 0.0,
        energy_last_half: 0.0,
        energy_first_half: 0.0,
        max_tip_motion: 0.0,
        c_before,
        c_after: 0.0,
    };
    for f in 0..frames {
        sim.step_frame();
        let local = sim.strands_head_frame();
        run.max_len_err = run.max_len_err.max(max_length_error(&local, &rest));
        run.min_sdf = run.min_sdf.min(min_sdf(&local));
        let e = sim.energy();
        assert!(e.kinetic.is_finite() && e.gravitational.is_finite());
        let total = e.kinetic + e.gravitational.max(0.0);
        run.max_energy = run.max_energy.max(total);
        if f < frames / 2 {
            run.energy_first_half = run.energy_first_half.max(total);
        } else {
            run.energy_last_half = run.energy_last_half.max(total);
        }
        run.max_tip_motion = run.max_tip_motion.max(max_drift(&local, &rest));
    }
    run.c_after = c_mean(&sim.strands_head_frame());
    run
}

fn report(prompt: &str, r: &ShakeRun) {
    eprintln!(
        "{prompt}: max |Δl/l| {:.5}, min SDF {:.6} m, energy max {:.5} (first half {:.5}, last half {:.5}), \
         max motion relative to the head {:.1} mm, C_mean {:.4} → {:.4}",
        r.max_len_err,
        r.min_sdf,
        r.max_energy,
        r.energy_first_half,
        r.energy_last_half,
        r.max_tip_motion * 1e3,
        r.c_before,
        r.c_after
    );
}

#[test]
fn head_shake_keeps_lengths_collisions_and_energy() {
    // 1.5 s: the ramp-in and one full shake period at full amplitude.
    for prompt in ["long straight hair", "long curly hair"] {
        let r = shake(prompt, 150, 36);
        report(prompt, &r);
        assert!(r.max_len_err < 0.01, "{prompt}: length error {}", r.max_len_err);
        assert!(r.min_sdf >= 0.0, "{prompt}: a point went inside the head (SDF {})", r.min_sdf);
        // The head keeps shaking, so energy oscillates; it must not grow from one half to
        // the next (an unstable solver would gain energy every period).
        assert!(r.energy_last_half < 2.0 * r.energy_first_half, "{prompt}: energy grows");
        // The hair does move relative to the head (the shake is not absorbed rigidly).
        assert!(r.max_tip_motion > 0.01, "{prompt}: hair did not move ({} m)", r.max_tip_motion);
        if prompt.contains("straight") {
            // Straight hair swinging through ±35° bends for real, so its C_mean rises
            // (measured +19 %); the bound still catches kinking (chaos was > +100 %).
            let rel = (r.c_after - r.c_before).abs() / r.c_before;
            assert!(rel < 0.35, "{prompt}: C_mean {} → {} ({:+.0} %)", r.c_before, r.c_after, rel * 100.0);
        }
    }
}

#[test]
fn head_shake_keeps_curls() {
    for prompt in ["long curly hair", "long wavy hair"] {
        let r = shake(prompt, 150, 36);
        report(prompt, &r);
        assert!((r.c_after - r.c_before).abs() < 0.15 * r.c_before, "{prompt}: C_mean {} → {}", r.c_before, r.c_after);
        // The curls swing with the head rather than being thrown out (they were 454 mm
        // from rest without the follow-the-leader velocity correction).
        assert!(r.max_tip_motion < 0.2, "{prompt}: points {} m from rest", r.max_tip_motion);
    }
    // The same curls with the plain position-based velocity update: the test can fail.
    let rest = groom("long curly hair", 150);
    let p = SimParams { ftl_damping: 0.0, ..Default::default() };
    let mut sim = Simulator::new(&rest, &head().sdf, HeadMotion::shake(pivot()), p).unwrap();
    let c_before = c_mean(&sim.rest());
    for _ in 0..36 {
        sim.step_frame();
    }
    let c_after = c_mean(&sim.strands_head_frame());
    eprintln!("long curly hair without ftl_damping: C_mean {c_before:.4} → {c_after:.4}");
    assert!(c_after > 1.3 * c_before, "expected the undamped run to lose the curl shape: {c_before} → {c_after}");
}

#[test]
fn dense_hair_follows_guides_and_stays_pinned() {
    let spec = strandhead_spec::parse_prompt("long wavy hair").unwrap();
    let g = grow_guides(head(), &spec.hair, &GrowOptions { guides: 200, points: 100, seed: 1 }).unwrap();
    let dense = strandhead_hair::densify(head(), &g, 600, 1).unwrap();
    let sk = Skinning::new(&g.strands, &dense.strands).unwrap();
    // At rest the blend reproduces the dense groom.
    let at_rest = sk.pose(g.strands.points(), Pose::IDENTITY, None).unwrap();
    let err = max_drift(&at_rest, &dense.strands);
    assert!(err < 1e-4, "rest blend error {err}");
    // Rigidly moved guides carry the dense hair rigidly.
    let pose = Pose::about(pivot(), glam::Quat::from_rotation_y(0.5));
    let moved: Vec<Vec3> = g.strands.points().iter().map(|p| pose.apply(*p)).collect();
    let posed = sk.pose(&moved, pose, None).unwrap();
    let expect: Vec<Vec3> = dense.strands.points().iter().map(|p| pose.apply(*p)).collect();
    let rigid_err = posed.points().iter().zip(&expect).map(|(a, b)| a.distance(*b)).fold(0.0, f32::max);
    assert!(rigid_err < 1e-4, "rigid blend error {rigid_err}");
    // Under a simulated shake dense roots stay on the moving scalp and nothing is inside.
    let mut sim = Simulator::new(&g.strands, &head().sdf, HeadMotion::shake(pivot()), SimParams::default()).unwrap();
    let sk = Skinning::new(&sim.rest(), &dense.strands).unwrap();
    for _ in 0..18 {
        sim.step_frame();
    }
    let pose = sim.pose();
    let d = sk.pose(sim.positions(), pose, Some(&head().sdf)).unwrap();
    for (s, r) in d.iter().zip(dense.strands.iter()) {
        assert!(s[0].distance(pose.apply(r[0])) < 1e-4);
    }
    let local =
        StrandSet::from_parts(d.points().iter().map(|p| pose.inverse_apply(*p)).collect(), d.offsets().to_vec())
            .unwrap();
    let dense_min = min_sdf(&local);
    eprintln!("dense min SDF after 18 shake frames: {:.5} m", dense_min);
    assert!(dense_min >= 0.0, "a skinned dense point is inside the head (SDF {dense_min})");
    // The dense hair moved with the guides (not left at rest).
    assert!(max_drift(&local, &dense.strands) > 0.005);
}

#[test]
fn same_input_gives_bit_identical_frames_for_any_thread_count() {
    let rest = groom("medium wavy hair", 150);
    let run_with = |threads: usize, early_out: bool, simd: bool| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut sim = Simulator::new(&rest, &head().sdf, HeadMotion::shake(pivot()), SimParams::default()).unwrap();
            sim.set_sdf_early_out(early_out);
            sim.set_simd(simd);
            for _ in 0..12 {
                sim.step_frame();
            }
            sim.positions().iter().flat_map(|p| p.to_array().map(f32::to_bits)).collect::<Vec<u32>>()
        })
    };
    let run = |threads: usize, early_out: bool| run_with(threads, early_out, true);
    let one = run(1, true);
    assert_eq!(one, run(1, true), "not repeatable");
    assert_eq!(one, run(3, true), "depends on the thread count");
    // The SDF early-out only skips look-ups it can prove would find no collision.
    assert_eq!(one, run(2, false), "the SDF early-out changed the result");
    // The kernel's AVX build (where the CPU has AVX) against the generic one.
    assert_eq!(one, run_with(2, true, false), "the AVX kernel changed the result");
}

#[test]
fn bad_input_is_refused_with_a_reason() {
    let rest = groom("short hair", 20);
    let sdf = &head().sdf;
    let bad = |p: SimParams| match Simulator::new(&rest, sdf, HeadMotion::Still, p) {
        Err(SimError::Params(m)) => m,
        other => panic!("expected a parameter error, got {:?}", other.map(|_| ())),
    };
    assert!(bad(SimParams { fps: 0.0, ..Default::default() }).contains("fps"));
    assert!(bad(SimParams { substeps: 0, ..Default::default() }).contains("substeps"));
    assert!(bad(SimParams { bend_stiffness: 1.5, ..Default::default() }).contains("bend_stiffness"));
    assert!(bad(SimParams { ftl_damping: -0.1, ..Default::default() }).contains("ftl_damping"));
    assert!(bad(SimParams { wind: Vec3::new(f32::NAN, 0.0, 0.0), ..Default::default() }).contains("wind"));
    assert!(bad(SimParams { damping: 1e6, ..Default::default() }).contains("damping"));
    let mut nan = rest.clone();
    nan.points_mut()[5].x = f32::NAN;
    assert!(matches!(Simulator::new(&nan, sdf, HeadMotion::Still, SimParams::default()), Err(SimError::Input(_))));
    let motion =
        HeadMotion::Oscillate { pivot: Vec3::ZERO, axis: Vec3::ZERO, amplitude_deg: 10.0, period_s: 1.0, ramp_s: 0.0 };
    assert!(matches!(Simulator::new(&rest, sdf, motion, SimParams::default()), Err(SimError::Motion(_))));
    // Dense hair without guides.
    assert!(Skinning::new(&StrandSet::new(), &rest).is_err());
}
