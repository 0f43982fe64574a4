//! Finite-difference checks (in f64) of the prismatization and quad-strip backward passes,
//! on random strands and on near-degenerate ones, plus a check that the f32 path agrees.

use glam::Vec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use strandhead_geom::prism::{self, prism_backward_generic, prism_vertices_generic, PrismConfig, Radius, RadiusOf};
use strandhead_geom::prism_math::V3;
use strandhead_geom::quad_strip::{self, quad_strip_backward_generic, quad_strip_vertices_generic};

type D3 = V3<f64>;

fn v(x: f64, y: f64, z: f64) -> D3 {
    V3::new(x, y, z)
}

const CENTER: D3 = V3::new(0.0, 1.7, 0.0);

/// A hair-like strand: root on a sphere about the centre, growing outward then falling.
fn random_strand(rng: &mut ChaCha8Rng, points: usize) -> Vec<D3> {
    let th: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
    let ph: f64 = rng.gen_range(0.2..1.4);
    let dir = v(ph.sin() * th.cos(), ph.cos(), ph.sin() * th.sin());
    let mut p = CENTER + dir * 0.1;
    let mut d = dir * 0.01;
    let mut out = vec![p];
    for _ in 1..points {
        d += v(rng.gen_range(-0.004..0.004), -0.003 + rng.gen_range(-0.002..0.002), rng.gen_range(-0.004..0.004));
        p += d;
        out.push(p);
    }
    out
}

enum Kernel {
    Prism { sides: usize },
    Quad { view: D3 },
}

impl Kernel {
    fn vertices(&self, pts: &[D3], p: usize, radius: &[f64]) -> Vec<D3> {
        let s = pts.len() / p;
        match *self {
            Kernel::Prism { sides } => {
                let mut out = vec![V3::zero(); s * prism::vertices_per_strand(p, sides)];
                prism_vertices_generic(pts, p, RadiusOf::PerStrand(radius), sides, CENTER, &mut out).unwrap();
                out
            }
            Kernel::Quad { view } => {
                let mut out = vec![V3::zero(); s * 2 * p];
                quad_strip_vertices_generic(pts, p, RadiusOf::PerStrand(radius), view, &mut out).unwrap();
                out
            }
        }
    }
    fn backward(&self, pts: &[D3], p: usize, radius: &[f64], g: &[D3]) -> (Vec<D3>, Vec<f64>) {
        let mut gp = vec![V3::zero(); pts.len()];
        let mut gw = vec![0.0; pts.len() / p];
        match *self {
            Kernel::Prism { sides } => {
                prism_backward_generic(pts, p, RadiusOf::PerStrand(radius), sides, CENTER, g, &mut gp, &mut gw).unwrap()
            }
            Kernel::Quad { view } => {
                quad_strip_backward_generic(pts, p, RadiusOf::PerStrand(radius), view, g, &mut gp, &mut gw).unwrap()
            }
        }
        (gp, gw)
    }
}

fn coord(q: &mut D3, c: usize) -> &mut f64 {
    match c {
        0 => &mut q.x,
        1 => &mut q.y,
        _ => &mut q.z,
    }
}

fn loss(vs: &[D3], g: &[D3]) -> f64 {
    vs.iter().zip(g).map(|(a, b)| a.dot(*b)).sum()
}

/// Central differences of L = Σ ⟨G, v⟩ against the backward pass; returns the worst relative
/// error (entries smaller than 1e-6 of the largest gradient are compared against that floor).
fn check(kernel: &Kernel, pts: &[D3], p: usize, radius: &[f64], h: f64, seed: u64) -> f64 {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let nv = kernel.vertices(pts, p, radius).len();
    let g: Vec<D3> =
        (0..nv).map(|_| v(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0))).collect();
    let (gp, gw) = kernel.backward(pts, p, radius, &g);
    assert!(gp.iter().all(|x| x.x.is_finite() && x.y.is_finite() && x.z.is_finite()));
    assert!(gw.iter().all(|x| x.is_finite()));
    let mut analytic = Vec::new();
    let mut numeric = Vec::new();
    let mut work = pts.to_vec();
    for i in 0..pts.len() {
        for c in 0..3 {
            let x0 = *coord(&mut work[i], c);
            *coord(&mut work[i], c) = x0 + h;
            let lp = loss(&kernel.vertices(&work, p, radius), &g);
            *coord(&mut work[i], c) = x0 - h;
            let lm = loss(&kernel.vertices(&work, p, radius), &g);
            *coord(&mut work[i], c) = x0;
            numeric.push((lp - lm) / (2.0 * h));
            analytic.push(gp[i].to_f64()[c]);
        }
    }
    let mut wr = radius.to_vec();
    for s in 0..radius.len() {
        let w0 = wr[s];
        let hw = h.min(w0 * 0.1);
        wr[s] = w0 + hw;
        let lp = loss(&kernel.vertices(pts, p, &wr), &g);
        wr[s] = w0 - hw;
        let lm = loss(&kernel.vertices(pts, p, &wr), &g);
        wr[s] = w0;
        numeric.push((lp - lm) / (2.0 * hw));
        analytic.push(gw[s]);
    }
    let scale = analytic.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    assert!(scale > 0.0);
    analytic
        .iter()
        .zip(&numeric)
        .map(|(a, n)| (a - n).abs() / a.abs().max(n.abs()).max(1e-6 * scale))
        .fold(0.0, f64::max)
}

#[test]
fn prism_gradients_match_finite_differences_on_random_strands() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for (case, sides) in [2usize, 3, 4, 5, 8].into_iter().enumerate() {
        let p = 7;
        let pts: Vec<D3> = (0..3).flat_map(|_| random_strand(&mut rng, p)).collect();
        let radius: Vec<f64> = (0..3).map(|_| rng.gen_range(0.0005..0.003)).collect();
        let err = check(&Kernel::Prism { sides }, &pts, p, &radius, 1e-6, case as u64);
        assert!(err < 1e-3, "K={sides}: relative error {err}");
    }
}

#[test]
fn quad_strip_gradients_match_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    for (case, view) in [v(0.0, 0.0, -1.0), v(0.3, -0.2, 0.9), v(1.0, 0.0, 0.0)].into_iter().enumerate() {
        let p = 6;
        let pts: Vec<D3> = (0..3).flat_map(|_| random_strand(&mut rng, p)).collect();
        let radius: Vec<f64> = (0..3).map(|_| rng.gen_range(0.0005..0.003)).collect();
        let err = check(&Kernel::Quad { view }, &pts, p, &radius, 1e-6, 100 + case as u64);
        assert!(err < 1e-3, "view {case}: relative error {err}");
    }
}

/// Strands with one very short segment (1e-5 of the others) and strands whose direction
/// is within 1e-2 rad of p − c: still smooth, just stiff, so a smaller step is used.
#[test]
fn gradients_hold_near_degenerate_configurations() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let p = 6;
    let mut short = random_strand(&mut rng, p);
    let d = short[3] - short[2];
    for q in short.iter_mut().skip(3) {
        *q -= d * (1.0 - 1e-5);
    }
    // Radial strand: points along a ray from the centre, bent by 1e-2 rad.
    let dir = v(0.3, 0.8, 0.5).normalize_or_zero();
    let side = dir.cross(v(1.0, 0.0, 0.0)).normalize_or_zero();
    let radial: Vec<D3> =
        (0..p).map(|j| CENTER + dir * (0.1 + 0.01 * j as f64) + side * (1e-4 * (j * j) as f64)).collect();
    for (name, pts, h) in [("short segment", short, 1e-10), ("towards centre", radial, 1e-9)] {
        for kernel in [Kernel::Prism { sides: 4 }, Kernel::Prism { sides: 2 }, Kernel::Quad { view: dir * -1.0 }] {
            let err = check(&kernel, &pts, p, &[0.001], h, 5);
            assert!(err < 1e-3, "{name}: relative error {err}");
        }
    }
}

/// Exactly degenerate input (zero-length segments, a strand along p − c, a point at c, a
/// strand of identical points, a strand along the view ray) gives finite output everywhere.
#[test]
fn exactly_degenerate_strands_stay_finite() {
    let p = 5;
    let dir = v(0.0, 1.0, 0.0);
    let strands: Vec<Vec<D3>> = vec![
        (0..p).map(|j| CENTER + dir * (0.1 + 0.02 * j as f64)).collect(), // radial
        (0..p).map(|j| CENTER + v(0.0, 0.0, 0.02 * j as f64)).collect(),  // root at the centre
        vec![CENTER + v(0.1, 0.0, 0.0); p],                               // a single point
        vec![v(0.1, 1.8, 0.0), v(0.1, 1.8, 0.0), v(0.1, 1.7, 0.0), v(0.1, 1.7, 0.0), v(0.2, 1.7, 0.0)],
        (0..p).map(|j| v(0.0, 1.7, 0.1 + 0.02 * j as f64)).collect(), // along the view ray
    ];
    let pts: Vec<D3> = strands.concat();
    let radius = vec![0.001; strands.len()];
    let finite = |x: &D3| x.x.is_finite() && x.y.is_finite() && x.z.is_finite();
    for kernel in [Kernel::Prism { sides: 4 }, Kernel::Prism { sides: 2 }, Kernel::Quad { view: v(0.0, 0.0, -1.0) }] {
        let vs = kernel.vertices(&pts, p, &radius);
        assert!(vs.iter().all(finite));
        let g = vec![v(0.3, -0.7, 0.2); vs.len()];
        let (gp, gw) = kernel.backward(&pts, p, &radius, &g);
        assert!(gp.iter().all(finite) && gw.iter().all(|x| x.is_finite()));
    }
    // Prism rings keep their radius even where the fallback frame is used.
    let vs = Kernel::Prism { sides: 4 }.vertices(&pts, p, &radius);
    let vps = prism::vertices_per_strand(p, 4);
    for s in 0..strands.len() {
        for j in 0..p {
            for e in 0..4 {
                let r = (vs[s * vps + j * 4 + e] - pts[s * p + j]).length_squared().sqrt();
                assert!((r - 0.001).abs() < 1e-12, "strand {s} point {j}: ring radius {r}");
            }
        }
    }
}

/// The generic kernel reproduces DESIGN.md's literal construction: Rodrigues rotation of
/// n = normalize((p − c) × d) about d/‖d‖ by θ_e = 2πe/K + π/2 + π/K.
#[test]
fn vertices_follow_the_literal_rodrigues_construction() {
    let mut rng = ChaCha8Rng::seed_from_u64(10);
    let (p, k, w) = (9, 5, 0.002);
    let pts = random_strand(&mut rng, p);
    let mut out = vec![V3::zero(); prism::vertices_per_strand(p, k)];
    prism_vertices_generic(&pts, p, RadiusOf::Uniform(w), k, CENTER, &mut out).unwrap();
    for j in 0..p {
        let d = if j + 1 < p { pts[j + 1] - pts[j] } else { pts[j] - pts[j - 1] };
        let n = (pts[j] - CENTER).cross(d).normalize_or_zero();
        let axis = d.normalize_or_zero();
        for e in 0..k {
            let th = std::f64::consts::TAU * e as f64 / k as f64
                + std::f64::consts::FRAC_PI_2
                + std::f64::consts::PI / k as f64;
            let rot = n * th.cos() + axis.cross(n) * th.sin() + axis * (axis.dot(n) * (1.0 - th.cos()));
            let want = pts[j] + rot * w;
            assert!((out[j * k + e] - want).length_squared().sqrt() < 1e-14);
        }
    }
    assert_eq!(out[p * k], pts[0]);
    assert_eq!(out[p * k + 1], pts[p - 1]);
}

/// The f32 public API agrees with the f64 generic kernel, forward and backward.
#[test]
fn f32_path_agrees_with_f64() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let p = 20;
    let pts32: Vec<Vec3> = (0..50)
        .flat_map(|_| random_strand(&mut rng, p))
        .map(|q| Vec3::new(q.x as f32, q.y as f32, q.z as f32))
        .collect();
    // The same (f32-representable) points in f64, so only the arithmetic differs.
    let pts64: Vec<D3> = pts32.iter().map(|q| v(q.x as f64, q.y as f64, q.z as f64)).collect();
    let cfg = PrismConfig { sides: 4, center: Vec3::new(0.0, 1.7, 0.0) };
    let mut mesh = prism::StrandMesh::new();
    prism::prismatize_into(&pts32, p, Radius::Uniform(0.001), &cfg, &mut mesh).unwrap();
    let want = Kernel::Prism { sides: 4 }.vertices(&pts64, p, &vec![0.001; 50]);
    for (a, b) in mesh.positions().iter().zip(&want) {
        assert!((a.as_dvec3() - glam::DVec3::new(b.x, b.y, b.z)).length() < 1e-6);
    }
    let g32: Vec<Vec3> = (0..want.len()).map(|i| Vec3::new((i % 7) as f32 - 3.0, 1.0, (i % 3) as f32)).collect();
    let g64: Vec<D3> = g32.iter().map(|q| v(q.x as f64, q.y as f64, q.z as f64)).collect();
    let grad = prism::prism_backward(&pts32, p, Radius::Uniform(0.001), &cfg, &g32).unwrap();
    let (gp, gw) = Kernel::Prism { sides: 4 }.backward(&pts64, p, &vec![0.001; 50], &g64);
    let scale = gp.iter().fold(0.0f64, |m, q| m.max(q.length_squared().sqrt()));
    for (a, b) in grad.points.iter().zip(&gp) {
        let err = (a.as_dvec3() - glam::DVec3::new(b.x, b.y, b.z)).length();
        assert!(err < 1e-4 * scale, "{a} vs {b:?}: {err} (scale {scale})");
    }
    let total64: f64 = gw.iter().sum();
    assert!((grad.radius_total() - total64).abs() < 1e-4 * total64.abs().max(1.0));
    // The quad strip too.
    let view = Vec3::new(0.2, -0.1, -1.0);
    let q = quad_strip::quad_strip(&pts32, p, Radius::Uniform(0.001), view).unwrap();
    let want = Kernel::Quad { view: v(0.2, -0.1, -1.0) }.vertices(&pts64, p, &vec![0.001; 50]);
    for (a, b) in q.positions().iter().zip(&want) {
        assert!((a.as_dvec3() - glam::DVec3::new(b.x, b.y, b.z)).length() < 1e-6);
    }
}
