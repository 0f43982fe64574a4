//! Inverse rendering through differentiable prismatization (DP) and the rasteriser: a
//! dense groom (200 strands) perturbed, recovered from normal + mask images of 9 views
//! with Adam on smoothed displacements (the protocol in `support/inverse.rs`, fewer steps
//! than the full run). The full protocol for prisms and NeuralHaircut's quad strips, which
//! regenerates `docs/inverse_rendering.{csv,png}`, is `cargo run --release -p
//! strandhead-render --example inverse_rendering`; this test writes nothing into the
//! repository.

mod support;

use glam::Vec3;
use support::inverse::{mean_error, optimise, perturb, segment_lengths, smooth_along_strands, Config, Kind, Setup};

fn test_config() -> Config {
    let mut cfg = Config::full();
    cfg.steps = 60;
    cfg
}

#[test]
fn perturbation_keeps_segment_lengths_and_is_seeded() {
    let s = Setup::new(test_config());
    let (a, b) = (perturb(&s, 1), perturb(&s, 2));
    assert_eq!(a, perturb(&s, 1));
    assert_ne!(a, b);
    let (la, lt) = (segment_lengths(&a, s.cfg.points), segment_lengths(s.truth.points(), s.cfg.points));
    assert!(la.iter().zip(&lt).all(|(x, y)| (x - y).abs() < 1e-6));
    let err = mean_error(&a, s.truth.points());
    assert!(err > 0.002 && err < 0.006, "mean perturbation {err} m");
}

/// The preconditioner solves (I + λL)·y = x per strand with the root held at zero: applying
/// the matrix to the result gives the input back, constants along the strand are damped
/// least at the tip, and λ = 0 is the identity.
#[test]
fn smoothing_solves_the_strand_laplacian_system() {
    let (points, lambda) = (7usize, 5.0f32);
    let input: Vec<Vec3> = (0..2 * points)
        .map(|i| if i % points == 0 { Vec3::ZERO } else { Vec3::new((i as f32).sin(), (i * i % 5) as f32, 1.0) })
        .collect();
    let mut y = input.clone();
    smooth_along_strands(&mut y, points, lambda);
    for (ys, xs) in y.chunks(points).zip(input.chunks(points)) {
        assert_eq!(ys[0], Vec3::ZERO);
        for j in 1..points {
            let next = if j + 1 < points { ys[j + 1] } else { ys[j] };
            let applied = ys[j] + lambda * ((ys[j] - ys[j - 1]) + (ys[j] - next));
            assert!((applied - xs[j]).length() < 1e-4, "row {j}: {applied} vs {}", xs[j]);
        }
    }
    let mut same = input.clone();
    smooth_along_strands(&mut same, points, 0.0);
    assert_eq!(same, input);
}

#[test]
fn inverse_rendering_recovers_a_dense_perturbed_groom() {
    let s = Setup::new(test_config());
    assert!(s.truth.num_strands() >= 200);
    let run = optimise(&s, Kind::Prism, 1);
    let (a, b) = (run[0], run[run.len() - 1]);
    eprintln!(
        "prism, {} strands: point error {:.3} -> {:.3} mm, image loss {:.4} -> {:.4}",
        s.truth.num_strands(),
        a.error * 1e3,
        b.error * 1e3,
        a.loss,
        b.loss
    );
    // Stated factors (measured, seed 1, 60 steps: 4.07 → 2.26 mm, image loss ÷ 2.5): the 3-D
    // point error falls by at least a third and the image loss at least 2×; nothing diverges.
    // Without the smoothing (λ = 0) the same run ends at 3.5 mm, and at 128² at 3.96 mm.
    assert!(b.loss < a.loss / 2.0, "image loss only {} -> {}", a.loss, b.loss);
    assert!(b.error < 0.67 * a.error, "point error only {} -> {}", a.error, b.error);
    assert!(run.iter().all(|r| r.loss.is_finite() && r.error.is_finite()));
}
