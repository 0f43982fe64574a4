//! The render → points chain of `HairGeometrySds`: a finite-difference check with an analytic
//! image loss, and one SDS step end to end with tiny HumanNorm-layout models.

use glam::Vec3;
use rand::{Rng, SeedableRng};
use strandhead_geom::{StrandSet, TriMesh};
use strandhead_guide::guidance::{Guidance, GuidanceOutput, GuidanceRequest, PassKind};
use strandhead_guide::{GuideError, HairGeometrySds, HairSdsOptions};
use strandhead_render::shapes::{groom_on_ellipsoid, standin_head};
use strandhead_render::HeadCameraSampler;

/// L = Σ c_k · image_k with smooth fixed weights per pass: the gradient is c.
struct LinearImageLoss {
    size: usize,
}

impl LinearImageLoss {
    fn weights(&self, kind: PassKind) -> Vec<f32> {
        let s = self.size;
        let phase = if kind == PassKind::Normal { 0.0 } else { 1.3 };
        (0..s * s * 3)
            .map(|i| {
                let (p, c) = (i / 3, i % 3);
                let (y, x) = ((p / s) as f32 / s as f32, (p % s) as f32 / s as f32);
                (3.0 * x + 2.0 * y + phase + c as f32).sin() + 0.5
            })
            .collect()
    }
}

impl Guidance for LinearImageLoss {
    fn guide(&mut self, req: &GuidanceRequest<'_>) -> Result<GuidanceOutput, GuideError> {
        let c = self.weights(req.kind);
        let loss = req.images.data.iter().zip(&c).map(|(a, b)| (*a as f64) * (*b as f64)).sum();
        Ok(GuidanceOutput { loss, grad: c, timestep: 0 })
    }
    fn preferred_size(&self) -> usize {
        self.size
    }
    fn name(&self) -> String {
        "linear image loss".into()
    }
}

fn scene() -> (TriMesh, StrandSet) {
    let head = standin_head();
    let c = Vec3::new(0.0, 1.72, 0.0);
    let guides = groom_on_ellipsoid(c, Vec3::new(0.078, 0.115, 0.098), 24, 10, 3);
    (head, guides)
}

fn opts(size: usize) -> HairSdsOptions {
    HairSdsOptions {
        render_size: Some(size),
        normal_weight: 1.0,
        depth_weight: 1.0,
        ..HairSdsOptions::for_scalp_area(0.03)
    }
}

/// Central differences of L = Σ c_n·normal + Σ c_d·depth on a few strand points against the
/// analytic chain (passes' backward → rasteriser/antialias backward → prism normals →
/// prism_backward). Returns (cosine, coordinates within tolerance, coordinates checked).
fn finite_difference_check(use_normal: bool, use_depth: bool) -> (f64, usize, usize) {
    let (head, guides) = scene();
    let size = 64;
    let mut sds = HairGeometrySds::new(Box::new(LinearImageLoss { size }), "x", &head, opts(size)).unwrap();
    let loss_fn = LinearImageLoss { size };
    let mut cn = loss_fn.weights(PassKind::Normal);
    let mut cd = loss_fn.weights(PassKind::Depth);
    if !use_normal {
        cn.iter_mut().for_each(|v| *v = 0.0);
    }
    if !use_depth {
        cd.iter_mut().for_each(|v| *v = 0.0);
    }
    let view = HeadCameraSampler::default().view_at(160.0, 10.0, 3.2, 42.0);
    let eval = |sds: &mut HairGeometrySds, g: &StrandSet| -> f64 {
        let r = sds.render(g, &view).unwrap();
        let dot = |a: &[f32], b: &[f32]| a.iter().zip(b).map(|(x, y)| (*x as f64) * (*y as f64)).sum::<f64>();
        dot(&r.normal.data, &cn) + dot(&r.depth.data, &cd)
    };
    let passes = sds.render(&guides, &view).unwrap();
    assert!(passes.normal.data.iter().any(|v| *v > 0.0), "the hair must be in view");
    let grad = sds.backward(&guides, &passes, &cn, &cd).unwrap();
    assert_eq!(grad.len(), guides.num_points());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let h = 5e-5f32;
    let (mut dot, mut na, mut nf) = (0.0f64, 0.0f64, 0.0f64);
    let mut close = 0;
    let mut total = 0;
    let gscale = grad.iter().map(|g| g.length()).fold(0.0f32, f32::max) as f64;
    for _ in 0..8 {
        let s = rng.gen_range(0..guides.num_strands());
        let i = guides.range(s).start + rng.gen_range(2..9);
        for axis in 0..3 {
            let mut a = guides.clone();
            let mut b = guides.clone();
            a.points_mut()[i][axis] += h;
            b.points_mut()[i][axis] -= h;
            let fd = (eval(&mut sds, &a) - eval(&mut sds, &b)) / (2.0 * h as f64);
            let an = grad[i].to_array()[axis] as f64;
            dot += fd * an;
            na += an * an;
            nf += fd * fd;
            total += 1;
            if (fd - an).abs() <= 0.1 * an.abs().max(fd.abs()) + 0.02 * gscale {
                close += 1;
            }
        }
    }
    assert!(na > 0.0, "no gradient reached the points");
    let cos = dot / (na.sqrt() * nf.sqrt()).max(1e-30);
    eprintln!("normal {use_normal} depth {use_depth}: cosine {cos:.4}, {close}/{total} coordinates within tolerance");
    (cos, close, total)
}

#[test]
fn point_gradients_match_finite_differences_of_normal_and_depth_losses() {
    for (n, d) in [(true, false), (false, true), (true, true)] {
        let (cos, close, total) = finite_difference_check(n, d);
        assert!(cos > 0.95, "normal {n} depth {d}: cosine(analytic, finite differences) = {cos}");
        assert!(close * 10 >= total * 7, "normal {n} depth {d}: {close}/{total} coordinates agree");
    }
}

#[cfg(feature = "diffusion")]
fn tiny_dir() -> tempfile::TempDir {
    let d = tempfile::tempdir().unwrap();
    strandhead_guide::tiny::write_tiny_weights(d.path(), &Default::default()).unwrap();
    d
}

#[cfg(feature = "diffusion")]
#[test]
fn one_sds_step_with_tiny_models_reaches_the_strand_points() {
    let dir = tiny_dir();
    let (head, guides) = scene();
    let o = HairSdsOptions { render_size: Some(32), ..HairSdsOptions::for_scalp_area(0.03) };
    let mut sds = HairGeometrySds::from_weights(dir.path(), "a man with short black hair", &head, o).unwrap();
    assert!(sds.name().contains("HumanNorm"));
    let mut grad = vec![Vec3::ZERO; guides.num_points()];
    let loss = sds.add_gradients(0, 5000, &guides, &mut grad).unwrap();
    assert!(loss.is_finite() && loss > 0.0, "loss {loss}");
    assert!(grad.iter().all(|g| g.is_finite()));
    let moved = grad.iter().filter(|g| g.length() > 0.0).count();
    eprintln!("{moved} of {} points received a gradient", guides.num_points());
    assert!(moved > 0, "no point received a gradient");
    let rep = sds.last_report().unwrap().clone();
    assert!((20..=800).contains(&rep.normal_timestep) && (20..=800).contains(&rep.depth_timestep));
    // Adds (does not overwrite), and a step is repeatable.
    let mut twice = grad.clone();
    let loss2 = sds.add_gradients(0, 5000, &guides, &mut twice).unwrap();
    assert_eq!(loss, loss2);
    for (a, b) in grad.iter().zip(&twice) {
        assert!((*b - 2.0 * *a).length() <= 1e-6 * a.length().max(1e-12));
    }
    // A different step draws another camera.
    let mut other = vec![Vec3::ZERO; guides.num_points()];
    sds.add_gradients(1, 5000, &guides, &mut other).unwrap();
    assert_ne!(sds.last_report().unwrap().azimuth_deg, rep.azimuth_deg);
    // Wrong buffer length is an error, not a panic.
    let mut short = vec![Vec3::ZERO; 3];
    assert!(sds.add_gradients(0, 5000, &guides, &mut short).is_err());
}

#[test]
fn bad_inputs_are_errors() {
    let (head, guides) = scene();
    let new = |o: HairSdsOptions, h: &TriMesh| HairGeometrySds::new(Box::new(LinearImageLoss { size: 16 }), "x", h, o);
    assert!(new(HairSdsOptions::for_scalp_area(0.0), &head).is_err());
    assert!(new(HairSdsOptions { sides: 2, ..opts(16) }, &head).is_err());
    assert!(new(HairSdsOptions { render_size: Some(0), ..opts(16) }, &head).is_err());
    assert!(new(opts(16), &TriMesh::default()).is_err());
    let mut sds = new(opts(16), &head).unwrap();
    let mut grad = vec![Vec3::ZERO; 0];
    let e = sds.add_gradients(0, 1, &StrandSet::new(), &mut grad).unwrap_err();
    assert!(e.to_string().contains("no guide strands"), "{e}");
    let mut uneven = guides.clone();
    uneven.push_strand(&[Vec3::new(0.0, 1.8, 0.0), Vec3::new(0.0, 1.9, 0.0)]);
    let mut grad = vec![Vec3::ZERO; uneven.num_points()];
    assert!(sds.add_gradients(0, 1, &uneven, &mut grad).is_err());
    let mut nan = guides.clone();
    nan.points_mut()[5].x = f32::NAN;
    let mut grad = vec![Vec3::ZERO; nan.num_points()];
    assert!(sds.add_gradients(0, 1, &nan, &mut grad).is_err());
    // The radius follows √(A / (π N_s)).
    let w = sds.radius(3000);
    assert!((w - (0.03f32 / (std::f32::consts::PI * 3000.0)).sqrt()).abs() < 1e-9);
}
