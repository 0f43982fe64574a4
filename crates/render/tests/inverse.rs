//! Inverse rendering through differentiable prismatization (DP) and the rasteriser, and the
//! same with NeuralHaircut's camera-facing quad strip (the paper's Fig. 3(c) comparison):
//! a small, fast configuration of the protocol in `support/inverse.rs` with asserted
//! thresholds. The full protocol, which regenerates `docs/inverse_rendering.{csv,png}`, is
//! `cargo run --release -p strandhead-render --example inverse_rendering`; this test
//! writes nothing into the repository.

mod support;

use support::inverse::{optimise, perturb, segment_lengths, Config, Kind, Setup};

fn small() -> Config {
    let mut cfg = Config::full();
    cfg.strands = 32;
    cfg.steps = 50;
    cfg
}

#[test]
fn perturbation_keeps_segment_lengths_and_is_seeded() {
    let s = Setup::new(small());
    let (a, b) = (perturb(&s, 1), perturb(&s, 2));
    assert_eq!(a, perturb(&s, 1));
    assert_ne!(a, b);
    let (la, lt) = (segment_lengths(&a, s.cfg.points), segment_lengths(s.truth.points(), s.cfg.points));
    assert!(la.iter().zip(&lt).all(|(x, y)| (x - y).abs() < 1e-6));
    let err = support::inverse::mean_error(&a, s.truth.points());
    assert!(err > 0.002 && err < 0.006, "mean perturbation {err} m");
}

#[test]
fn inverse_rendering_recovers_a_perturbed_groom() {
    let s = Setup::new(small());
    let prism = optimise(&s, Kind::Prism, 1);
    let quad = optimise(&s, Kind::QuadStrip, 1);
    let report = |name: &str, c: &[support::inverse::Record]| {
        let (a, b) = (c[0], c[c.len() - 1]);
        eprintln!(
            "{name}: point error {:.3} -> {:.3} mm, image loss {:.4} -> {:.4}",
            a.error * 1e3,
            b.error * 1e3,
            a.loss,
            b.loss
        );
        (a, b)
    };
    let (p0, p1) = report("prism", &prism);
    let (q0, q1) = report("quad strip", &quad);
    // Stated factors (measured: prism 3.80 → 2.12 mm and image loss ÷ 2.4; quad strip
    // 3.80 → 1.96 mm, ÷ 2.5): for both meshes the image loss falls at least 1.8× and the 3-D
    // point error by at least 25 %; nothing diverges. Which mesh recovers more is reported,
    // not asserted (on this synthetic protocol the quad strip is level or slightly ahead;
    // docs/RENDER.md).
    for (name, a, b) in [("prism", p0, p1), ("quad strip", q0, q1)] {
        assert!(b.loss < a.loss / 1.8, "{name}: image loss only {} -> {}", a.loss, b.loss);
        assert!(b.error < 0.75 * a.error, "{name}: point error only {} -> {}", a.error, b.error);
    }
    assert!(prism.iter().chain(&quad).all(|r| r.loss.is_finite() && r.error.is_finite()));
}
