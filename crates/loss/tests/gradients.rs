//! Every loss's gradient against central finite differences, plus degenerate input,
//! agreement with `strandhead_geom::stats` and thread-count independence.

use glam::Vec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use strandhead_geom::{stats, StrandSet};
use strandhead_loss::*;

mod support;
use support::sphere_grid;

/// Wavy random-walk strands near the origin with 2..=max_len points, segments ~1 cm.
fn random_strands(rng: &mut ChaCha8Rng, n: usize, min_len: usize, max_len: usize) -> StrandSet {
    let mut s = StrandSet::new();
    for i in 0..n {
        let len = rng.gen_range(min_len..=max_len);
        let mut p = Vec3::new(0.01 * i as f32, 0.05, 0.0);
        let mut dir = Vec3::new(0.0, -1.0, 0.2).normalize();
        let mut pts = Vec::with_capacity(len);
        for _ in 0..len {
            pts.push(p);
            let turn = Vec3::new(rng.gen_range(-0.4..0.4), rng.gen_range(-0.4..0.4), rng.gen_range(-0.4..0.4));
            dir = (dir + turn).normalize();
            p += dir * rng.gen_range(0.006..0.014);
        }
        s.push_strand(&pts);
    }
    s
}

type LossFn<'a> = dyn Fn(&StrandSet, &mut [Vec3]) -> f64 + 'a;

/// Checks the analytic gradient of `f` against central differences at every point of
/// `check` (indices into the point buffer), all three axes.
#[allow(clippy::needless_range_loop)] // axes index both the point and its gradient
fn check_fd(s: &StrandSet, f: &LossFn, check: &[usize], h: f32, rel: f64, abs: f64) {
    let mut grad = vec![Vec3::ZERO; s.num_points()];
    f(s, &mut grad);
    let mut scratch = vec![Vec3::ZERO; s.num_points()];
    let mut worst = 0.0f64;
    for &idx in check {
        for a in 0..3 {
            let mut plus = s.clone();
            let mut minus = s.clone();
            plus.points_mut()[idx][a] += h;
            minus.points_mut()[idx][a] -= h;
            // The step actually stored in f32.
            let span = (plus.points()[idx][a] as f64) - (minus.points()[idx][a] as f64);
            scratch.iter_mut().for_each(|g| *g = Vec3::ZERO);
            let lp = f(&plus, &mut scratch);
            scratch.iter_mut().for_each(|g| *g = Vec3::ZERO);
            let lm = f(&minus, &mut scratch);
            let fd = (lp - lm) / span;
            let an = grad[idx][a] as f64;
            let err = (fd - an).abs();
            worst = worst.max(err / (abs + rel * an.abs().max(fd.abs())));
            assert!(err <= abs + rel * an.abs().max(fd.abs()), "point {idx} axis {a}: analytic {an} vs fd {fd}");
        }
    }
    assert!(worst.is_finite());
}

fn all_points(s: &StrandSet) -> Vec<usize> {
    (0..s.num_points()).collect()
}

fn chain_pairs(n: usize) -> Vec<(usize, usize)> {
    let mut p: Vec<(usize, usize)> = (0..n - 1).map(|i| (i, i + 1)).collect();
    p.extend((0..n.saturating_sub(2)).map(|i| (i, i + 2)));
    p
}

#[test]
fn l_ori_gradient_matches_fd_with_uneven_lengths_and_degrees() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let s = random_strands(&mut rng, 8, 2, 12);
    let mut pairs = chain_pairs(8);
    pairs.extend([(0, 7), (3, 3), (2, 99), (1, 0)]); // plus a duplicate, a self and an out-of-range pair
    let f = |s: &StrandSet, g: &mut [Vec3]| l_ori(s, &pairs, 3.0, g);
    check_fd(&s, &f, &all_points(&s), 1e-5, 2e-3, 1e-4);
}

#[test]
fn l_ori_equals_one_minus_cs_ori() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let s = random_strands(&mut rng, 20, 0, 30);
    let pairs = chain_pairs(20);
    let mut g = vec![Vec3::ZERO; s.num_points()];
    let l = l_ori(&s, &pairs, 1.0, &mut g);
    let want = 1.0 - stats::cs_ori(&s, &pairs) as f64;
    assert!((l - want).abs() < 1e-5, "{l} vs {want}");
    // Identical strands: no loss, no gradient.
    let mut same = StrandSet::new();
    for i in 0..3 {
        same.push_strand_iter(s.strand(1).iter().map(|p| *p + Vec3::X * 0.0625 * i as f32));
    }
    let mut g = vec![Vec3::ZERO; same.num_points()];
    assert!(l_ori(&same, &[(0, 1), (1, 2)], 1.0, &mut g).abs() < 1e-9);
    // Only f32 rounding of the translated points is left, far below a real signal (~1).
    assert!(g.iter().all(|v| v.length() < 1e-3), "{g:?}");
}

#[test]
fn l_cur_gradient_matches_fd_and_c_mean() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let s = random_strands(&mut rng, 6, 0, 15);
    for target in [0.01, 0.9] {
        let f = |s: &StrandSet, g: &mut [Vec3]| l_cur(s, target, 2.0, g);
        check_fd(&s, &f, &all_points(&s), 1e-5, 2e-3, 1e-4);
        let mut g = vec![Vec3::ZERO; s.num_points()];
        let l = l_cur(&s, target, 1.0, &mut g);
        let want = (stats::c_mean(&s) as f64 - target).abs();
        assert!((l - want).abs() < 1e-6, "{l} vs {want}");
    }
}

#[test]
fn l_cur_targets_gradient_matches_fd_and_zero_at_own_curvature() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let s = random_strands(&mut rng, 6, 0, 15);
    // Targets 0.1 above or below each strand's own C_mean, away from the |·| kink.
    let targets: Vec<f64> = strand_c_means(&s)
        .iter()
        .enumerate()
        .map(|(i, c)| if i % 2 == 0 { c + 0.1 } else { (c - 0.1).max(0.0) })
        .collect();
    let f = |s: &StrandSet, g: &mut [Vec3]| l_cur_targets(s, &targets, 1.5, g);
    check_fd(&s, &f, &all_points(&s), 2e-6, 2e-3, 1e-4);
    let own = strand_c_means(&s);
    let mut g = vec![Vec3::ZERO; s.num_points()];
    assert!(l_cur_targets(&s, &own, 1e4, &mut g) < 1e-9);
}

#[test]
fn l_cur_per_strand_gradient_matches_fd() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let s = random_strands(&mut rng, 6, 0, 15);
    // Target in the middle so some strands are above it and some below.
    let f = |s: &StrandSet, g: &mut [Vec3]| l_cur_per_strand(s, 0.3, 1.5, g);
    check_fd(&s, &f, &all_points(&s), 1e-5, 2e-3, 1e-4);
}

#[test]
fn sdf_penalty_gradient_matches_fd() {
    let grid = sphere_grid(0.05, 0.004, 0.12);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let s = random_strands(&mut rng, 6, 3, 12);
    let f = |s: &StrandSet, g: &mut [Vec3]| l_sdf_inside(s, &grid, 0.003, 7.0, g);
    let mut g = vec![Vec3::ZERO; s.num_points()];
    let val = f(&s, &mut g);
    assert!(val > 0.0, "test strands must enter the sphere");
    // Check points whose penalty is clearly active or clearly inactive and which are away
    // from grid cell faces (the trilinear interpolant has kinks there).
    let check: Vec<usize> = (0..s.num_points())
        .filter(|&i| {
            let p = s.points()[i];
            let pen = 0.003 - grid.value(p);
            let t = (p - grid.origin) / grid.cell;
            let frac = t - t.floor();
            pen.abs() > 1e-4 && frac.min_element() > 0.01 && frac.max_element() < 0.99
        })
        .collect();
    assert!(check.len() > 20);
    check_fd(&s, &f, &check, 1e-5, 2e-3, 1e-3);
    // Roots never contribute.
    for i in 0..s.num_strands() {
        assert_eq!(g[s.offsets()[i]], Vec3::ZERO);
    }
    // Equals the direct sum.
    let direct: f64 = s.iter().flat_map(|st| st.iter().skip(1)).map(|p| (0.003 - grid.value(*p)).max(0.0) as f64).sum();
    assert!((val - 7.0 * direct).abs() < 1e-4 * val.max(1.0));
}

#[test]
fn bbox_loss_gradient_matches_fd_and_is_zero_inside() {
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let s = random_strands(&mut rng, 6, 3, 12);
    let full = BBox::around(&s, BBOX_ENLARGE).unwrap();
    let mut g = vec![Vec3::ZERO; s.num_points()];
    assert_eq!(l_bbox(&s, &full, 1e3, &mut g), 0.0);
    assert!(g.iter().all(|v| *v == Vec3::ZERO));
    assert!(s.points().iter().all(|p| full.contains(*p) && full.sdf(*p) <= 0.0));
    // The enlarged box is 11 % larger per half extent.
    let (lo, hi) = s.bounds().unwrap();
    assert!((((full.max - full.min) / (hi - lo)) - Vec3::splat(1.11)).abs().max_element() < 1e-4);
    // A box half the size: many points outside, on faces, edges and corners.
    let c = (lo + hi) * 0.5;
    let small = BBox { min: c - (hi - lo) * 0.2, max: c + (hi - lo) * 0.2 };
    let f = |s: &StrandSet, g: &mut [Vec3]| l_bbox(s, &small, 2.5, g);
    let check: Vec<usize> = (0..s.num_points()).filter(|&i| small.sdf(s.points()[i]) > 1e-4).collect();
    assert!(check.len() > 10);
    check_fd(&s, &f, &check, 1e-5, 2e-3, 1e-4);
}

#[test]
fn degenerate_strands_give_finite_values_and_gradients() {
    let mut s = StrandSet::new();
    s.push_strand(&[]);
    s.push_strand(&[Vec3::ONE]);
    s.push_strand(&[Vec3::ZERO, Vec3::ZERO, Vec3::ZERO]); // all zero-length segments
    s.push_strand(&[
        Vec3::ZERO,
        Vec3::ZERO,
        Vec3::new(0.0, -0.01, 0.0),
        Vec3::new(0.0, -0.01, 0.0),
        Vec3::new(0.001, -0.02, 0.0),
    ]);
    s.push_strand(&[Vec3::X * 0.01, Vec3::new(0.01, -0.01, 0.0)]);
    let pairs = [(0, 1), (1, 2), (2, 3), (3, 4), (4, 0)];
    let grid = sphere_grid(0.05, 0.01, 0.1);
    let bbox = BBox { min: Vec3::splat(-0.005), max: Vec3::splat(0.005) };
    let mut g = vec![Vec3::ZERO; s.num_points()];
    let vals = [
        l_ori(&s, &pairs, 1e4, &mut g),
        l_cur(&s, 0.1, 1e4, &mut g),
        l_cur_per_strand(&s, 0.1, 1e4, &mut g),
        l_sdf_inside(&s, &grid, 0.0, 1e3, &mut g),
        l_bbox(&s, &bbox, 1e3, &mut g),
    ];
    assert!(vals.iter().all(|v| v.is_finite()), "{vals:?}");
    assert!(g.iter().all(|v| v.is_finite()), "{g:?}");
    let mut adam = PointAdam::new(s.num_points(), 1e-3);
    adam.step(&mut s, &g);
    assert!(s.check_finite().is_ok());

    // Nothing to measure: every loss is 0 and adds nothing.
    let empty = StrandSet::new();
    let mut none: Vec<Vec3> = Vec::new();
    assert_eq!(l_ori(&empty, &[], 1.0, &mut none), 0.0);
    assert_eq!(l_cur(&empty, 0.1, 1.0, &mut none), 0.0);
    assert_eq!(l_cur_per_strand(&empty, 0.1, 1.0, &mut none), 0.0);
    assert!(BBox::around(&empty, 0.11).is_none());
    let mut singles = StrandSet::new();
    singles.push_strand(&[Vec3::ONE]);
    singles.push_strand(&[Vec3::ZERO]);
    let mut g = vec![Vec3::ZERO; 2];
    assert_eq!(l_ori(&singles, &[(0, 1)], 1.0, &mut g), 0.0);
    assert_eq!(l_cur(&singles, 0.1, 1.0, &mut g), 0.0);
    assert_eq!(g, vec![Vec3::ZERO; 2]);
    // A single-point groom still gets a usable (non-flat) box.
    let b = BBox::around(&singles, 0.0).unwrap();
    assert!((b.max - b.min).min_element() >= 2e-3 - 1e-7);
    assert!(BBox::around(&singles, f32::NAN).is_none());
}

#[test]
fn results_do_not_depend_on_thread_count() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let s = random_strands(&mut rng, 200, 0, 40);
    let pairs = chain_pairs(200);
    let grid = sphere_grid(0.05, 0.005, 0.15);
    let bbox = BBox { min: Vec3::splat(-0.1), max: Vec3::splat(0.1) };
    let run = || {
        let mut g = vec![Vec3::ZERO; s.num_points()];
        let v = [
            l_ori(&s, &pairs, 1e4, &mut g),
            l_cur(&s, 0.1, 1e4, &mut g),
            l_cur_per_strand(&s, 0.1, 1e4, &mut g),
            l_sdf_inside(&s, &grid, 0.0, 1e3, &mut g),
            l_bbox(&s, &bbox, 1e3, &mut g),
        ];
        let mut t = s.clone();
        let mut adam = PointAdam::new(t.num_points(), 1e-3);
        adam.step(&mut t, &g);
        (v, g, t)
    };
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap().install(run);
    let four = rayon::ThreadPoolBuilder::new().num_threads(4).build().unwrap().install(run);
    assert_eq!(one.0.map(f64::to_bits), four.0.map(f64::to_bits));
    assert_eq!(one.1, four.1);
    assert_eq!(one.2, four.2);
}

#[test]
fn size_mismatch_is_reported() {
    let mut s = StrandSet::new();
    s.push_strand(&[Vec3::ZERO, Vec3::X]);
    let mut adam = PointAdam::new(3, 1e-3);
    assert_eq!(adam.try_step(&mut s, &[Vec3::ZERO; 2]), Err(AdamError::Points { expected: 3, found: 2 }));
    let mut adam = PointAdam::new(2, 1e-3);
    assert_eq!(adam.try_step(&mut s, &[Vec3::ZERO; 5]), Err(AdamError::Grad { expected: 2, found: 5 }));
    assert_eq!(s.strand(0), &[Vec3::ZERO, Vec3::X]);
}
