//! The inverse-rendering experiment shared by `tests/inverse.rs` (fewer steps, asserted
//! thresholds) and `examples/inverse_rendering.rs` (the full
//! protocol, which regenerates `docs/inverse_rendering.{csv,png}`).
//!
//! Protocol: a known groom on an ellipsoid head is perturbed per restart (seeded) by
//! rotating every strand about its root and bending it progressively, which keeps every
//! segment length; normal + mask targets are rendered from several views around the head;
//! the strand points (roots pinned) are optimised back with Adam through the hair mesh
//! (differentiable prisms, or the camera-facing quad strip of NeuralHaircut, rebuilt per
//! view) and the rasteriser, every view in every step. The loss per view is the mean
//! squared difference of box-blurred images (normal map and mask; the blur radius shrinks
//! over the run, coarse to fine) plus a segment-length term that keeps each segment at its
//! length in the initial (perturbed) groom — information an optimiser has, not the truth.
//! Adam updates smoothed displacements ([`smooth_along_strands`], "large steps"
//! preconditioning) rather than raw points: per-point image gradients on a dense groom are
//! noisy (a quarter point the wrong way), and pooling them along each strand roughly
//! doubles their agreement with the true correction ([`diagnose`] measures this).
//! Measured: the mean 3-D distance of every point to its true position, before and after.

#![allow(dead_code)]

use glam::Vec3;
use strandhead_geom::prism::{self, PrismConfig, Radius};
use strandhead_geom::{quad_strip, StrandMesh, StrandSet, TriMesh};
use strandhead_render::camera::{orbit_eye, Camera};
use strandhead_render::diff::{mask, mask_backward, normal_map, normal_map_backward, Frame};
use strandhead_render::normals::vertex_normals;
use strandhead_render::shapes::{ellipsoid, groom_on_ellipsoid};
use strandhead_render::{RasterOptions, Topology};

/// Hair mesh used to render strands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// Differentiable prisms with K = 4 sides.
    Prism,
    QuadStrip,
    /// K-sided prisms (round tubes for large K): the target renderer.
    Tube(usize),
}

impl Kind {
    pub fn name(self) -> &'static str {
        match self {
            Kind::Prism => "prism",
            Kind::QuadStrip => "quad_strip",
            Kind::Tube(_) => "tube",
        }
    }
}

/// Parameters of one experiment.
#[derive(Clone, Debug)]
pub struct Config {
    pub strands: usize,
    pub points: usize,
    /// Strand (prism / quad half-width) radius, metres.
    pub radius: f32,
    pub size: usize,
    /// (azimuth, elevation) of each view, degrees.
    pub views: Vec<(f32, f32)>,
    pub steps: usize,
    /// Adam step, metres (cosine-decayed to 10 % over the run).
    pub lr: f32,
    /// Blur radius in pixels at the start and at the end of the run.
    pub blur: (usize, usize),
    /// Weight of the segment-length term (per segment, relative squared length change).
    pub length_weight: f64,
    /// Rotation about the root (radians) and bend (radians from root to tip) of the
    /// perturbation: each drawn uniformly in [0.5, 1] × this value per strand.
    pub rotate: f32,
    pub bend: f32,
    /// Sides of the round tubes the targets are rendered with (the same targets for both
    /// kinds): images of the true hair as a watertight surface, as the diffusion priors have
    /// seen of real hair; `None` renders targets with the kind being optimised.
    pub target_sides: Option<usize>,
    /// Weights of the normal-map and mask terms.
    pub normal_weight: f32,
    pub mask_weight: f32,
    /// λ of the smoothness preconditioner along each strand (0: plain per-point Adam): the
    /// optimiser's variables w give the displacement from the initial groom as
    /// (I + λ·L)⁻¹·w per strand ([`smooth_along_strands`]).
    pub smooth: f32,
}

impl Config {
    /// The protocol behind `docs/inverse_rendering.*`: 200 strands at 256² (the strands are
    /// 3 px wide and the perturbation 2.5 px; at 128² both are under 1.6 px and a dense groom
    /// is not recovered), Adam on smoothed displacements (λ = 16), a strong length term.
    pub fn full() -> Self {
        Self {
            strands: 200,
            points: 12,
            radius: 0.0025,
            size: 256,
            views: vec![
                (0.0, 10.0),
                (45.0, 35.0),
                (90.0, 10.0),
                (135.0, 35.0),
                (180.0, 10.0),
                (-135.0, 35.0),
                (-90.0, 10.0),
                (-45.0, 35.0),
                (0.0, 80.0),
            ],
            steps: 100,
            lr: 1e-3,
            blur: (2, 1),
            length_weight: 3.0,
            rotate: 0.06,
            bend: 0.08,
            target_sides: Some(8),
            normal_weight: 1.0,
            mask_weight: 1.0,
            smooth: 16.0,
        }
    }
}

/// The fixed part of an experiment: head, cameras, truth.
pub struct Setup {
    pub cfg: Config,
    pub head: TriMesh,
    pub center: Vec3,
    pub cameras: Vec<Camera>,
    pub truth: StrandSet,
}

impl Setup {
    pub fn new(cfg: Config) -> Self {
        let (c, r) = (Vec3::new(0.0, 1.72, 0.0), Vec3::new(0.078, 0.115, 0.098));
        let head = ellipsoid(c, r, 10, 16);
        let truth = groom_on_ellipsoid(c, r, cfg.strands, cfg.points, 7);
        let target = c - Vec3::new(0.0, 0.05, 0.0);
        let cameras = cfg
            .views
            .iter()
            .map(|&(az, el)| Camera::look_at(target + orbit_eye(az, el, 0.9), target, 26.0, 0.3, 2.0))
            .collect();
        Self { cfg, head, center: c, cameras, truth }
    }
}

/// Deterministic hash → [−1, 1].
fn unit(seed: u64, s: usize, k: u64) -> f32 {
    let mut x = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ (s as u64).wrapping_mul(0xbf58_476d_1ce4_e5b9) ^ k;
    x ^= x >> 31;
    x = x.wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^= x >> 29;
    (x >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
}

fn random_axis(seed: u64, s: usize, k: u64) -> Vec3 {
    Vec3::new(unit(seed, s, k), unit(seed, s, k + 1), unit(seed, s, k + 2)).normalize_or(Vec3::X)
}

/// Perturbs every strand (seeded): a rotation about its root, then a bend that turns
/// segment j by `bend·j/(P − 1)` about a second axis. Segment lengths are kept.
pub fn perturb(s: &Setup, seed: u64) -> Vec<Vec3> {
    let p = s.cfg.points;
    let mut out = s.truth.points().to_vec();
    for k in 0..s.truth.num_strands() {
        let scale = |i: u64| 0.75 + 0.25 * unit(seed, k, i);
        let rot = glam::Quat::from_axis_angle(random_axis(seed, k, 10), s.cfg.rotate * scale(1));
        let axis = random_axis(seed, k, 20);
        let bend = s.cfg.bend * scale(2) * unit(seed, k, 3).signum();
        let pts = &s.truth.points()[k * p..(k + 1) * p];
        let mut q = pts[0];
        for j in 1..p {
            let turn = glam::Quat::from_axis_angle(axis, bend * j as f32 / (p - 1) as f32);
            q += turn * (rot * (pts[j] - pts[j - 1]));
            out[k * p + j] = q;
        }
    }
    out
}

/// Mean distance of corresponding points (metres).
pub fn mean_error(a: &[Vec3], b: &[Vec3]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x.distance(*y) as f64).sum::<f64>() / a.len() as f64
}

/// Separable box blur of radius `r` with zero padding (a symmetric linear map, so it is its
/// own backward).
pub fn blur(img: &[f32], size: usize, channels: usize, r: usize) -> Vec<f32> {
    if r == 0 {
        return img.to_vec();
    }
    let k = 1.0 / (2 * r + 1) as f32;
    let pass = |src: &[f32], horizontal: bool| -> Vec<f32> {
        let mut out = vec![0.0f32; src.len()];
        let at = |line: usize, i: usize| if horizontal { line * size + i } else { i * size + line };
        for line in 0..size {
            for c in 0..channels {
                // Running sum over the window [i − r, i + r].
                let mut acc = 0.0f32;
                for i in 0..r.min(size) {
                    acc += src[at(line, i) * channels + c];
                }
                for i in 0..size {
                    if i + r < size {
                        acc += src[at(line, i + r) * channels + c];
                    }
                    if i > r {
                        acc -= src[at(line, i - r - 1) * channels + c];
                    }
                    out[at(line, i) * channels + c] = acc * k;
                }
            }
        }
        out
    };
    pass(&pass(img, true), false)
}

/// Rendered targets (per view: normal map, mask).
pub struct Targets {
    pub normal: Vec<Vec<f32>>,
    pub mask: Vec<Vec<f32>>,
}

/// Hair mesh builder that keeps buffers (and topology) between calls.
struct Mesher {
    // Uniform radius (the lifetime-free form of `Radius`).
    width: f32,
    kind: Kind,
    cfg: PrismConfig,
    points: usize,
    mesh: StrandMesh,
}

impl Mesher {
    fn build(&mut self, pts: &[Vec3], view_dir: Vec3) {
        match self.kind {
            Kind::Prism | Kind::Tube(_) => {
                prism::prismatize_into(pts, self.points, Radius::Uniform(self.width), &self.cfg, &mut self.mesh)
                    .unwrap()
            }
            Kind::QuadStrip => {
                quad_strip::quad_strip_into(pts, self.points, Radius::Uniform(self.width), view_dir, &mut self.mesh)
                    .unwrap()
            }
        }
    }

    fn backward(&self, pts: &[Vec3], view_dir: Vec3, g: &[Vec3]) -> Vec<Vec3> {
        match self.kind {
            Kind::Prism | Kind::Tube(_) => {
                prism::prism_backward(pts, self.points, Radius::Uniform(self.width), &self.cfg, g).unwrap().points
            }
            Kind::QuadStrip => {
                quad_strip::quad_strip_backward(pts, self.points, Radius::Uniform(self.width), view_dir, g)
                    .unwrap()
                    .points
            }
        }
    }
}

/// One run's evaluator: renders, and returns the loss and its gradient.
pub struct Evaluator<'a> {
    s: &'a Setup,
    mesher: Mesher,
    faces: Vec<[u32; 3]>,
    topo: Option<Topology>,
}

impl<'a> Evaluator<'a> {
    pub fn new(s: &'a Setup, kind: Kind) -> Self {
        let mesher = Mesher {
            kind,
            cfg: PrismConfig { sides: if let Kind::Tube(k) = kind { k } else { 4 }, center: s.center },
            width: s.cfg.radius,
            points: s.cfg.points,
            mesh: StrandMesh::new(),
        };
        Self { s, mesher, faces: Vec::new(), topo: None }
    }

    /// Renders the normal maps and masks of `pts` from every view.
    pub fn render(&mut self, pts: &[Vec3]) -> Targets {
        let mut t = Targets { normal: vec![], mask: vec![] };
        for v in 0..self.s.cameras.len() {
            let (frame, normals, _) = self.frame(pts, v);
            let topo = self.topo.as_ref().unwrap();
            t.normal.push(normal_map(&frame, &normals, &self.faces, topo).unwrap().image);
            t.mask.push(mask(&frame, &self.faces, topo).unwrap().image);
        }
        t
    }

    /// Head + hair for view `v`: the frame, the vertex normals and the positions.
    fn frame(&mut self, pts: &[Vec3], v: usize) -> (Frame, Vec<Vec3>, Vec<Vec3>) {
        let cam = &self.s.cameras[v];
        let view_dir = (cam.target - cam.eye).normalize();
        self.mesher.build(pts, view_dir);
        let nh = self.s.head.positions.len();
        let mut positions = self.s.head.positions.clone();
        positions.extend_from_slice(self.mesher.mesh.positions());
        if self.topo.is_none() {
            // The faces do not change between views or steps (both meshes keep topology).
            self.faces = self.s.head.faces.clone();
            self.faces.extend(self.mesher.mesh.faces().iter().map(|f| f.map(|i| i + nh as u32)));
            self.topo = Some(Topology::new(&self.faces));
        }
        let normals = vertex_normals(&positions, &self.faces);
        let (size, opts) = (self.s.cfg.size, RasterOptions::default());
        (Frame::new(cam, &positions, &self.faces, size, size, opts).unwrap(), normals, positions)
    }

    /// Blurred image loss summed over views (mean over pixels per view), its gradient in
    /// `pts`, and the same loss without blur (comparable between blur radii).
    pub fn loss_and_grad(&mut self, pts: &[Vec3], targets: &Targets, blur_r: usize) -> (f64, Vec<Vec3>, f64) {
        let (mut total, mut raw) = (0.0, 0.0);
        let mut grad = vec![Vec3::ZERO; pts.len()];
        for v in 0..self.s.cameras.len() {
            let t = self.view_term(pts, targets, v, blur_r, false);
            total += t.loss;
            raw += t.raw;
            for (a, b) in grad.iter_mut().zip(&t.normal) {
                *a += *b;
            }
        }
        (total, grad, raw)
    }

    /// View `v`'s blurred loss, unblurred loss and gradient in the strand points: all of it
    /// in `normal`, or (`split`) the normal-map term's in `normal` and the mask term's in
    /// `mask`.
    pub fn view_term(&mut self, pts: &[Vec3], targets: &Targets, v: usize, blur_r: usize, split: bool) -> ViewTerm {
        let size = self.s.cfg.size;
        let npx = (size * size) as f64;
        let nh = self.s.head.positions.len();
        let (mut total, mut raw) = (0.0, 0.0);
        let cam = self.s.cameras[v];
        let view_dir = (cam.target - cam.eye).normalize();
        let (frame, normals, positions) = self.frame(pts, v);
        let topo = self.topo.as_ref().unwrap();
        let nm = normal_map(&frame, &normals, &self.faces, topo).unwrap();
        let mk = mask(&frame, &self.faces, topo).unwrap();
        let mut image_term = |img: &[f32], target: &[f32], ch: usize, wt: f32| -> Vec<f32> {
            let sq = |a: &[f32], b: &[f32]| a.iter().zip(b).map(|(x, y)| ((x - y) as f64).powi(2)).sum::<f64>();
            raw += wt as f64 * sq(img, target) / npx;
            let (a, b) = (blur(img, size, ch, blur_r), blur(target, size, ch, blur_r));
            total += wt as f64 * sq(&a, &b) / npx;
            let d: Vec<f32> = a.iter().zip(&b).map(|(x, y)| 2.0 * wt * (x - y) / npx as f32).collect();
            blur(&d, size, ch, blur_r)
        };
        let gn = image_term(&nm.image, &targets.normal[v], 3, self.s.cfg.normal_weight);
        let gm = image_term(&mk.image, &targets.mask[v], 1, self.s.cfg.mask_weight);
        let g1 = normal_map_backward(&frame, &normals, &self.faces, &nm, &gn).unwrap();
        let g2 = mask_backward(&frame, &self.faces, &mk, &gm).unwrap();
        let gp = g1.through_vertex_normals(&positions, &self.faces);
        let (normal, mask) = if split {
            let a: Vec<Vec3> = (nh..positions.len()).map(|i| gp[i]).collect();
            let b: Vec<Vec3> = (nh..positions.len()).map(|i| g2[i]).collect();
            (self.mesher.backward(pts, view_dir, &a), self.mesher.backward(pts, view_dir, &b))
        } else {
            let g: Vec<Vec3> = (nh..positions.len()).map(|i| gp[i] + g2[i]).collect();
            (self.mesher.backward(pts, view_dir, &g), Vec::new())
        };
        ViewTerm { loss: total, raw, normal, mask }
    }
}

/// One view's part of the loss (see [`Evaluator::view_term`]).
pub struct ViewTerm {
    pub loss: f64,
    pub raw: f64,
    pub normal: Vec<Vec3>,
    pub mask: Vec<Vec3>,
}

/// Applies (I + λ·L)⁻¹ to each strand's values in place, L the path Laplacian of the
/// strand's points with the root held at zero (Dirichlet) and a free tip: the Sobolev
/// preconditioner of "large steps" inverse rendering (Nicolet et al. 2021) along a strand.
/// The matrix is symmetric, so the same map turns a gradient in the displacements into
/// the gradient in the smoothed parameters. Tridiagonal: one Thomas sweep per strand.
pub fn smooth_along_strands(values: &mut [Vec3], points: usize, lambda: f32) {
    if lambda <= 0.0 || points < 2 {
        return;
    }
    let n = points - 1;
    let mut c = vec![0.0f32; n];
    for strand in values.chunks_exact_mut(points) {
        strand[0] = Vec3::ZERO;
        let x = &mut strand[1..];
        // Row j: diag 1 + λ·deg_j (deg 2 inside, 1 at the tip; the root neighbour is fixed
        // at zero), off-diagonals −λ.
        let diag = |j: usize| 1.0 + lambda * if j + 1 == n { 1.0 } else { 2.0 };
        let mut denom = diag(0);
        c[0] = -lambda / denom;
        x[0] /= denom;
        for j in 1..n {
            denom = diag(j) + lambda * c[j - 1];
            c[j] = -lambda / denom;
            x[j] = (x[j] + lambda * x[j - 1]) / denom;
        }
        for j in (0..n - 1).rev() {
            x[j] -= c[j] * x[j + 1];
        }
    }
}

/// Σ over segments of w·(|d| − l)²/l² (l: the segment's initial length); adds its gradient.
pub fn length_term(pts: &[Vec3], rest: &[f32], points: usize, w: f64, grad: &mut [Vec3]) -> f64 {
    let mut total = 0.0;
    for (i, &l) in rest.iter().enumerate() {
        let (s, j) = (i / (points - 1), i % (points - 1));
        let (a, b) = (s * points + j, s * points + j + 1);
        let d = pts[b] - pts[a];
        let len = d.length();
        if len <= 0.0 || l <= 0.0 {
            continue;
        }
        let e = (len - l) / l;
        total += w * (e * e) as f64;
        let g = d / len * (2.0 * w as f32 * e / l);
        grad[b] += g;
        grad[a] -= g;
    }
    total
}

/// Segment lengths of every strand, strand after strand.
pub fn segment_lengths(pts: &[Vec3], points: usize) -> Vec<f32> {
    pts.chunks_exact(points).flat_map(|s| s.windows(2).map(|w| w[0].distance(w[1]))).collect()
}

/// One optimisation record.
#[derive(Clone, Copy, Debug)]
pub struct Record {
    /// Image loss without blur (and without the length term).
    pub loss: f64,
    /// Mean point error, metres.
    pub error: f64,
}

/// Runs Adam from the seeded perturbation; returns the record before each step and after
/// the last.
pub fn optimise(s: &Setup, kind: Kind, seed: u64) -> Vec<Record> {
    let cfg = &s.cfg;
    let mut ev = Evaluator::new(s, kind);
    let targets = match cfg.target_sides {
        Some(k) => Evaluator::new(s, Kind::Tube(k)).render(s.truth.points()),
        None => ev.render(s.truth.points()),
    };
    let x0 = perturb(s, seed);
    let mut x = x0.clone();
    let rest = segment_lengths(&x, cfg.points);
    // Adam runs on w; the displacement from x0 is (I + λL)⁻¹·w (w itself when λ = 0).
    let mut w = vec![Vec3::ZERO; x.len()];
    let (mut m, mut v) = (vec![Vec3::ZERO; x.len()], vec![Vec3::ZERO; x.len()]);
    let (b1, b2, eps) = (0.9f32, 0.99f32, 1e-8f32);
    let mut curve = Vec::with_capacity(cfg.steps + 1);
    for it in 0..=cfg.steps {
        let f = it as f32 / cfg.steps.max(1) as f32;
        let blur_r = (cfg.blur.0 as f32 + (cfg.blur.1 as f32 - cfg.blur.0 as f32) * f).round() as usize;
        let (_, mut g, loss) = ev.loss_and_grad(&x, &targets, blur_r);
        curve.push(Record { loss, error: mean_error(&x, s.truth.points()) });
        if it == cfg.steps {
            break;
        }
        length_term(&x, &rest, cfg.points, cfg.length_weight, &mut g);
        assert!(g.iter().all(|v| v.is_finite()), "non-finite gradient at step {it}");
        // The map is symmetric, so it also takes dL/dx to dL/dw.
        smooth_along_strands(&mut g, cfg.points, cfg.smooth);
        let lr = cfg.lr * (0.1 + 0.9 * 0.5 * (1.0 + (std::f32::consts::PI * f).cos()));
        let t = (it + 1) as i32;
        for i in 0..x.len() {
            if i % cfg.points == 0 {
                continue;
            }
            m[i] = b1 * m[i] + (1.0 - b1) * g[i];
            v[i] = b2 * v[i] + (1.0 - b2) * g[i] * g[i];
            let mh = m[i] / (1.0 - b1.powi(t));
            let vh = v[i] / (1.0 - b2.powi(t));
            w[i] -= lr * mh / (vh.map(f32::sqrt) + Vec3::splat(eps));
        }
        let mut d = w.clone();
        smooth_along_strands(&mut d, cfg.points, cfg.smooth);
        for ((xi, x0i), di) in x.iter_mut().zip(&x0).zip(&d) {
            *xi = *x0i + *di;
        }
    }
    curve
}

/// Gradient diagnostics at the start of a run (the seeded perturbation), printed: per view
/// the loss and the share of strands / points that receive any image gradient; over all
/// views the share of points reached by the normal-map term, the mask term, both or
/// neither; the share of strands owning at least one pixel in some view (the rest are
/// hidden under other strands); how well the descent direction agrees with the true
/// correction (cosine, over all points and per strand); and the spread of per-strand
/// gradient norms.
pub fn diagnose(s: &Setup, kind: Kind, seed: u64, blur_r: usize) {
    let cfg = &s.cfg;
    let mut ev = Evaluator::new(s, kind);
    let targets = match cfg.target_sides {
        Some(k) => Evaluator::new(s, Kind::Tube(k)).render(s.truth.points()),
        None => ev.render(s.truth.points()),
    };
    let x = perturb(s, seed);
    let (n, p) = (x.len(), cfg.points);
    let strands = n / p;
    let correction: Vec<Vec3> = s.truth.points().iter().zip(&x).map(|(t, a)| *t - *a).collect();
    let dist = s.cameras[0].eye.distance(s.cameras[0].target);
    let pixel = 2.0 * dist * (s.cameras[0].fovy * 0.5).tan() / cfg.size as f32;
    println!(
        "{}: {strands} strands, pixel {:.2} mm at the head, strand width {:.2} mm = {:.2} px, perturbation {:.2} mm = {:.2} px",
        kind.name(),
        pixel * 1e3,
        2e3 * cfg.radius,
        2.0 * cfg.radius / pixel,
        mean_error(&x, s.truth.points()) * 1e3,
        mean_error(&x, s.truth.points()) as f32 / pixel
    );
    let (mut gn, mut gm) = (vec![Vec3::ZERO; n], vec![Vec3::ZERO; n]);
    let mut owns_pixel = vec![false; strands];
    let head_faces = s.head.faces.len();
    for v in 0..s.cameras.len() {
        let t = ev.view_term(&x, &targets, v, blur_r, true);
        let hit = |g: &[Vec3], i: usize| g[i].length_squared() > 0.0;
        let pts_hit = (0..n).filter(|&i| i % p != 0 && (hit(&t.normal, i) || hit(&t.mask, i))).count();
        let strands_hit =
            (0..strands).filter(|&k| (k * p..(k + 1) * p).any(|i| hit(&t.normal, i) || hit(&t.mask, i))).count();
        // Pixels owned by each strand in this view (hair faces are laid out strand after strand).
        let (frame, _, _) = ev.frame(&x, v);
        let hair_faces = ev.faces.len() - head_faces;
        for &id in &frame.raster.tri {
            if id as usize > head_faces {
                let k = (id as usize - 1 - head_faces) * strands / hair_faces;
                owns_pixel[k] = true;
            }
        }
        println!(
            "  view {v} (az {:6.1}, el {:5.1}): loss {:.5}, strands with gradient {:5.1} %, points {:5.1} %",
            cfg.views[v].0,
            cfg.views[v].1,
            t.raw,
            100.0 * strands_hit as f64 / strands as f64,
            100.0 * pts_hit as f64 / (n - strands) as f64
        );
        for i in 0..n {
            gn[i] += t.normal[i];
            gm[i] += t.mask[i];
        }
    }
    let movable: Vec<usize> = (0..n).filter(|i| i % p != 0).collect();
    let share =
        |f: &dyn Fn(usize) -> bool| 100.0 * movable.iter().filter(|&&i| f(i)).count() as f64 / movable.len() as f64;
    let (hn, hm) = (|i: usize| gn[i].length_squared() > 0.0, |i: usize| gm[i].length_squared() > 0.0);
    println!(
        "  points reached: normal and mask {:.1} %, normal only {:.1} %, mask only {:.1} %, none {:.1} %; strands owning a pixel in some view {:.1} %",
        share(&|i| hn(i) && hm(i)),
        share(&|i| hn(i) && !hm(i)),
        share(&|i| !hn(i) && hm(i)),
        share(&|i| !hn(i) && !hm(i)),
        100.0 * owns_pixel.iter().filter(|&&o| o).count() as f64 / strands as f64
    );
    let g: Vec<Vec3> = gn.iter().zip(&gm).map(|(a, b)| *a + *b).collect();
    let cos = |a: &[Vec3], b: &[Vec3]| {
        let dot: f64 = a.iter().zip(b).map(|(x, y)| x.dot(*y) as f64).sum();
        let na: f64 = a.iter().map(|x| x.length_squared() as f64).sum::<f64>().sqrt();
        let nb: f64 = b.iter().map(|x| x.length_squared() as f64).sum::<f64>().sqrt();
        dot / (na * nb).max(1e-30)
    };
    let neg = |g: &[Vec3]| g.iter().map(|v| -*v).collect::<Vec<_>>();
    let mut per_strand = Vec::new();
    let mut norms = Vec::new();
    for k in 0..strands {
        let r = k * p + 1..(k + 1) * p;
        let gk = neg(&g[r.clone()]);
        let nk: f64 = gk.iter().map(|v| v.length_squared() as f64).sum::<f64>().sqrt();
        norms.push(nk);
        if nk > 0.0 {
            per_strand.push(cos(&gk, &correction[r]));
        }
    }
    per_strand.sort_by(f64::total_cmp);
    norms.sort_by(f64::total_cmp);
    let q = |v: &[f64], f: f64| if v.is_empty() { f64::NAN } else { v[((v.len() - 1) as f64 * f) as usize] };
    let max = norms.last().copied().unwrap_or(0.0).max(1e-30);
    println!(
        "  per-strand gradient norm / max: median {:.3}, p10 {:.3}, p90 {:.3}; zero for {} strands",
        q(&norms, 0.5) / max,
        q(&norms, 0.1) / max,
        q(&norms, 0.9) / max,
        norms.iter().filter(|&&v| v == 0.0).count()
    );
    for lambda in [1.0, 4.0, 16.0, 64.0] {
        let mut gs = g.clone();
        smooth_along_strands(&mut gs, p, lambda);
        let mut ps: Vec<f64> =
            (0..strands).map(|k| cos(&neg(&gs[k * p + 1..(k + 1) * p]), &correction[k * p + 1..(k + 1) * p])).collect();
        ps.sort_by(f64::total_cmp);
        println!(
            "  smoothed (I + {lambda}·L)⁻¹: cosine all {:.3}, per strand median {:.3}, quartiles {:.3} / {:.3}",
            cos(&neg(&gs), &correction),
            q(&ps, 0.5),
            q(&ps, 0.25),
            q(&ps, 0.75)
        );
    }
    println!(
        "  cosine(−grad, truth − x): all {:.3}, normal term {:.3}, mask term {:.3}; per strand (with gradient) median {:.3}, quartiles {:.3} / {:.3}",
        cos(&neg(&g), &correction),
        cos(&neg(&gn), &correction),
        cos(&neg(&gm), &correction),
        q(&per_strand, 0.5),
        q(&per_strand, 0.25),
        q(&per_strand, 0.75)
    );
}
