//! The losses do their job under PointAdam: constraints get satisfied, priors move the
//! statistics to their targets, roots never move.

use glam::Vec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use strandhead_geom::{stats, StrandSet};
use strandhead_loss::*;

mod support;
use support::sphere_grid;

/// Strands rooted on a sphere of radius `r`, growing tangentially with noise, so that half
/// of each strand dips into the sphere.
fn groom_on_sphere(rng: &mut ChaCha8Rng, n: usize, pts: usize, r: f32) -> StrandSet {
    let mut s = StrandSet::new();
    for i in 0..n {
        let phi = i as f32 * 0.3;
        let root = Vec3::new(phi.cos() * 0.6, 0.8, phi.sin() * 0.6).normalize() * r;
        let tangent = Vec3::new(0.0, -1.0, 0.0).reject_from(root).normalize();
        s.push_strand_iter((0..pts).map(|j| {
            let t = j as f32 / (pts - 1) as f32;
            root + tangent * 0.1 * t - root.normalize() * 0.02 * (t * 3.0).sin()
                + Vec3::new(rng.gen_range(-1e-3..1e-3), rng.gen_range(-1e-3..1e-3), rng.gen_range(-1e-3..1e-3))
        }));
    }
    s
}

#[test]
fn collision_penalty_pushes_hair_out_and_roots_stay() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let grid = sphere_grid(0.08, 0.004, 0.2);
    let mut s = groom_on_sphere(&mut rng, 20, 30, 0.08);
    let roots: Vec<Vec3> = (0..s.num_strands()).map(|i| s.root(i).unwrap()).collect();
    let before = fraction_inside(&s, &grid, 0.0);
    assert!(before > 0.2, "{before}");
    let pairs: Vec<(usize, usize)> = (0..19).map(|i| (i, i + 1)).collect();
    let mut adam = PointAdam::new(s.num_points(), 5e-4);
    for _ in 0..300 {
        let mut g = vec![Vec3::ZERO; s.num_points()];
        l_ori(&s, &pairs, weights::ORI, &mut g);
        l_sdf_inside(&s, &grid, 0.002, weights::COLLI, &mut g);
        adam.step(&mut s, &g);
    }
    assert_eq!(fraction_inside(&s, &grid, 0.0), 0.0);
    for (i, r) in roots.iter().enumerate() {
        assert_eq!(s.root(i).unwrap(), *r);
    }
}

#[test]
fn curvature_loss_reaches_target() {
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let mut s = StrandSet::new();
    for i in 0..10 {
        // Nearly straight strands (a perfectly straight one has a zero subgradient).
        s.push_strand_iter((0..50).map(|j| {
            Vec3::new(0.01 * i as f32 + rng.gen_range(-2e-4..2e-4), -0.005 * j as f32, rng.gen_range(-2e-4..2e-4))
        }));
    }
    let c0 = stats::c_mean(&s);
    assert!(c0 < 0.1);
    let mut adam = PointAdam::new(s.num_points(), 2e-4);
    for step in 0..1000 {
        // L1 under Adam hovers around the target; a decaying step settles it.
        adam.lr = 2e-4 * (1.0 - step as f64 / 1100.0);
        let mut g = vec![Vec3::ZERO; s.num_points()];
        l_cur_per_strand(&s, 0.2, weights::CUR, &mut g);
        adam.step(&mut s, &g);
    }
    for st in s.iter() {
        let (sum, n) = strand_curvature_sum(st);
        let c = sum / n as f64;
        assert!((c - 0.2).abs() < 0.03, "strand C_mean {c}");
    }
}

#[test]
fn bbox_loss_pulls_points_back() {
    let mut s = StrandSet::new();
    s.push_strand_iter((0..20).map(|j| Vec3::new(0.0, -0.01 * j as f32, 0.0)));
    let bbox = BBox { min: Vec3::new(-0.05, -0.1, -0.05), max: Vec3::new(0.05, 0.01, 0.05) };
    let mut adam = PointAdam::new(s.num_points(), 1e-3);
    for _ in 0..300 {
        let mut g = vec![Vec3::ZERO; s.num_points()];
        l_bbox(&s, &bbox, weights::BBOX, &mut g);
        adam.step(&mut s, &g);
    }
    assert!(s.points().iter().all(|p| bbox.sdf(*p) < 2e-3), "{:?}", s.points());
}
