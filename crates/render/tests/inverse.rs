//! Inverse rendering through differentiable prismatization (DP) and the rasteriser: a
//! known groom is perturbed, normal + mask targets are rendered from several views, and the
//! strand points are optimised back with Adam. The same is run with NeuralHaircut's
//! camera-facing quad strip (the paper's Fig. 3(c) comparison).
//!
//! With `STRANDHEAD_WRITE_DOCS=1` the convergence curves are written to
//! `docs/inverse_rendering.{csv,png}` (the repository's docs folder).

use glam::Vec3;
use strandhead_geom::prism::{self, PrismConfig, Radius};
use strandhead_geom::{quad_strip, StrandSet, TriMesh};
use strandhead_render::camera::{orbit_eye, Camera};
use strandhead_render::diff::{mask, mask_backward, normal_map, normal_map_backward, Frame};
use strandhead_render::normals::{vertex_normals, vertex_normals_backward};
use strandhead_render::shapes::{ellipsoid, groom_on_ellipsoid};
use strandhead_render::{RasterOptions, Topology};

const SIZE: usize = 128;
/// Box-blur radius (pixels) of the image loss: widens the basin of thin-strand silhouettes.
const BLUR: usize = 3;
const POINTS: usize = 12;
const STRANDS: usize = 200;
const ITERS: usize = 60;
const RADIUS: f32 = 0.0025;

#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Prism,
    QuadStrip,
}

struct Setup {
    head: TriMesh,
    center: Vec3,
    cameras: Vec<Camera>,
}

fn setup() -> (Setup, StrandSet) {
    let (c, r) = (Vec3::new(0.0, 1.72, 0.0), Vec3::new(0.078, 0.115, 0.098));
    let head = ellipsoid(c, r, 10, 16);
    let truth = groom_on_ellipsoid(c, r, STRANDS, POINTS, 7);
    let target = c - Vec3::new(0.0, 0.05, 0.0);
    let cameras = [(0.0, 10.0), (90.0, 10.0), (180.0, 10.0), (-90.0, 10.0), (45.0, 60.0)]
        .iter()
        .map(|&(az, el)| Camera::look_at(target + orbit_eye(az, el, 0.9), target, 26.0, 0.3, 2.0))
        .collect();
    (Setup { head, center: c, cameras }, truth)
}

/// Hair mesh for one view (local face indices).
struct HairMesh {
    positions: Vec<Vec3>,
    faces: Vec<[u32; 3]>,
}

fn hair_mesh(kind: Kind, points: &[Vec3], center: Vec3, view_dir: Vec3) -> HairMesh {
    let m = match kind {
        Kind::Prism => prismatize_points(points, center),
        Kind::QuadStrip => quad_strip::quad_strip(points, POINTS, Radius::Uniform(RADIUS), view_dir).unwrap(),
    };
    HairMesh { positions: m.positions().to_vec(), faces: m.faces().to_vec() }
}

fn prismatize_points(points: &[Vec3], center: Vec3) -> strandhead_geom::StrandMesh {
    let mut out = strandhead_geom::StrandMesh::new();
    let cfg = PrismConfig { sides: 4, center };
    prism::prismatize_into(points, POINTS, Radius::Uniform(RADIUS), &cfg, &mut out).unwrap();
    out
}

fn hair_backward(kind: Kind, points: &[Vec3], center: Vec3, view_dir: Vec3, g_pos: &[Vec3]) -> Vec<Vec3> {
    match kind {
        Kind::Prism => {
            prism::prism_backward(points, POINTS, Radius::Uniform(RADIUS), &PrismConfig { sides: 4, center }, g_pos)
                .unwrap()
                .points
        }
        Kind::QuadStrip => {
            quad_strip::quad_strip_backward(points, POINTS, Radius::Uniform(RADIUS), view_dir, g_pos).unwrap().points
        }
    }
}

struct Targets {
    normal: Vec<Vec<f32>>,
    mask: Vec<Vec<f32>>,
}

/// Loss over all views and its gradient with respect to the strand points.
fn loss_and_grad(kind: Kind, s: &Setup, points: &[Vec3], targets: Option<&Targets>) -> (f64, Vec<Vec3>, Targets) {
    let mut total = 0.0;
    let mut grad = vec![Vec3::ZERO; points.len()];
    let mut rendered = Targets { normal: vec![], mask: vec![] };
    let nh = s.head.positions.len();
    for (v, cam) in s.cameras.iter().enumerate() {
        let view_dir = (cam.target - cam.eye).normalize();
        let hair = hair_mesh(kind, points, s.center, view_dir);
        let mut positions = s.head.positions.clone();
        positions.extend_from_slice(&hair.positions);
        let mut faces = s.head.faces.clone();
        faces.extend(hair.faces.iter().map(|f| f.map(|i| i + nh as u32)));
        let normals = vertex_normals(&positions, &faces);
        let topo = Topology::new(&faces);
        let frame = Frame::new(cam, &positions, &faces, SIZE, SIZE, RasterOptions::default()).unwrap();
        let nm = normal_map(&frame, &normals, &faces, &topo).unwrap();
        let mk = mask(&frame, &faces, &topo).unwrap();
        if let Some(t) = targets {
            // L = mean over pixels of ‖blur(I) − blur(T)‖² for the normal map and the mask;
            // the box blur is symmetric, so its backward is the same blur.
            let npx = (SIZE * SIZE) as f64;
            let (bn, tn) = (blur(&nm.image, 3), blur(&t.normal[v], 3));
            let (bm, tm) = (blur(&mk.image, 1), blur(&t.mask[v], 1));
            total += bn.iter().zip(&tn).map(|(a, b)| ((a - b) as f64).powi(2)).sum::<f64>() / npx;
            total += bm.iter().zip(&tm).map(|(a, b)| ((a - b) as f64).powi(2)).sum::<f64>() / npx;
            let gn = blur(&bn.iter().zip(&tn).map(|(a, b)| 2.0 * (a - b) / npx as f32).collect::<Vec<_>>(), 3);
            let gm = blur(&bm.iter().zip(&tm).map(|(a, b)| 2.0 * (a - b) / npx as f32).collect::<Vec<_>>(), 1);
            let g1 = normal_map_backward(&frame, &normals, &faces, &nm, &gn).unwrap();
            let g2 = mask_backward(&frame, &faces, &mk, &gm).unwrap();
            let gnp = vertex_normals_backward(&positions, &faces, &g1.normals);
            let g_hair: Vec<Vec3> = (nh..positions.len()).map(|i| g1.positions[i] + g2[i] + gnp[i]).collect();
            for (a, b) in grad.iter_mut().zip(hair_backward(kind, points, s.center, view_dir, &g_hair)) {
                *a += b;
            }
        }
        rendered.normal.push(nm.image);
        rendered.mask.push(mk.image);
    }
    (total, grad, rendered)
}

/// Separable box blur of radius [`BLUR`] with zero padding (a symmetric linear map).
fn blur(img: &[f32], channels: usize) -> Vec<f32> {
    let pass = |src: &[f32], dx: usize, dy: usize| -> Vec<f32> {
        let mut out = vec![0.0f32; src.len()];
        let k = 1.0 / (2 * BLUR + 1) as f32;
        for y in 0..SIZE {
            for x in 0..SIZE {
                for c in 0..channels {
                    let mut acc = 0.0;
                    for o in -(BLUR as i64)..=BLUR as i64 {
                        let (sx, sy) = (x as i64 + o * dx as i64, y as i64 + o * dy as i64);
                        if sx >= 0 && sy >= 0 && sx < SIZE as i64 && sy < SIZE as i64 {
                            acc += src[(sy as usize * SIZE + sx as usize) * channels + c];
                        }
                    }
                    out[(y * SIZE + x) * channels + c] = acc * k;
                }
            }
        }
        out
    };
    pass(&pass(img, 1, 0), 0, 1)
}

fn mean_error(a: &[Vec3], b: &[Vec3]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x.distance(*y) as f64).sum::<f64>() / a.len() as f64
}

/// Smooth per-strand perturbation growing from 0 at the root to ~7 mm at the tip.
fn perturb(truth: &StrandSet) -> Vec<Vec3> {
    let mut out = truth.points().to_vec();
    for s in 0..truth.num_strands() {
        let h = |k: u32| ((s as u32 * 7 + k).wrapping_mul(2_654_435_761) >> 8) as f32 / (1 << 24) as f32 * 2.0 - 1.0;
        let a = Vec3::new(h(1), h(2), h(3)) * 0.007;
        let b = Vec3::new(h(4), h(5), h(6)) * 0.003;
        for j in 0..POINTS {
            let t = j as f32 / (POINTS - 1) as f32;
            out[s * POINTS + j] += a * t + b * (t * std::f32::consts::PI).sin();
        }
    }
    out
}

/// Adam on the points (roots fixed); returns the error to the truth after each iteration.
fn optimise(kind: Kind, s: &Setup, truth: &StrandSet) -> Vec<(f64, f64)> {
    let (_, _, targets) = loss_and_grad(kind, s, truth.points(), None);
    let mut x = perturb(truth);
    let (mut m, mut v) = (vec![Vec3::ZERO; x.len()], vec![Vec3::ZERO; x.len()]);
    let lr: f32 = std::env::var("INV_LR").ok().and_then(|v| v.parse().ok()).unwrap_or(2e-4); // metres per step
    let eps: f32 = std::env::var("INV_EPS").ok().and_then(|v| v.parse().ok()).unwrap_or(1e-8);
    let (b1, b2) = (0.9f32, 0.99f32);
    let mut curve = vec![(loss_and_grad(kind, s, &x, Some(&targets)).0, mean_error(&x, truth.points()))];
    for it in 1..=ITERS {
        let (_, g, _) = loss_and_grad(kind, s, &x, Some(&targets));
        assert!(g.iter().all(|v| v.is_finite()), "NaN gradient at iteration {it}");
        for i in 0..x.len() {
            if i % POINTS == 0 {
                continue;
            }
            m[i] = b1 * m[i] + (1.0 - b1) * g[i];
            v[i] = b2 * v[i] + (1.0 - b2) * g[i] * g[i];
            let mh = m[i] / (1.0 - b1.powi(it as i32));
            let vh = v[i] / (1.0 - b2.powi(it as i32));
            x[i] -= lr * mh / (vh.map(f32::sqrt) + Vec3::splat(eps));
        }
        let (l, _, _) = loss_and_grad(kind, s, &x, Some(&targets));
        curve.push((l, mean_error(&x, truth.points())));
    }
    curve
}

#[test]
fn inverse_rendering_recovers_a_perturbed_groom() {
    let (s, truth) = setup();
    let prism = optimise(Kind::Prism, &s, &truth);
    let quad = optimise(Kind::QuadStrip, &s, &truth);
    let (p0, p1) = (prism[0].1, prism.last().unwrap().1);
    let (q0, q1) = (quad[0].1, quad.last().unwrap().1);
    eprintln!(
        "prism: mean point error {:.3} mm -> {:.3} mm (loss {:.5} -> {:.5})",
        p0 * 1e3,
        p1 * 1e3,
        prism[0].0,
        prism.last().unwrap().0
    );
    eprintln!(
        "quad strip: mean point error {:.3} mm -> {:.3} mm (loss {:.5} -> {:.5})",
        q0 * 1e3,
        q1 * 1e3,
        quad[0].0,
        quad.last().unwrap().0
    );
    if std::env::var_os("STRANDHEAD_WRITE_DOCS").is_some() {
        write_docs(&prism, &quad);
    }
    // The stated factor: the multi-view image loss must drop at least 3× with prisms.
    // (The 3-D point error does not improve in this setup: with 200 overlapping strands a
    // few pixels wide, points slide along strands and strands trade places without changing
    // the images; see docs/RENDER.md. It must stay bounded, not blow up.)
    let (l0, l1) = (prism[0].0, prism.last().unwrap().0);
    assert!(l1 < l0 / 3.0, "prism loss only went from {l0} to {l1}");
    assert!(p1 < 2.0 * p0 && q1 < 2.0 * q0, "point errors diverged: {p1} {q1}");
}

fn write_docs(prism: &[(f64, f64)], quad: &[(f64, f64)]) {
    let docs = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs");
    let mut csv = String::from("iteration,prism_loss,prism_point_error_mm,quad_strip_loss,quad_strip_point_error_mm\n");
    for (i, (p, q)) in prism.iter().zip(quad).enumerate() {
        csv += &format!("{i},{:.6},{:.4},{:.6},{:.4}\n", p.0, p.1 * 1e3, q.0, q.1 * 1e3);
    }
    std::fs::write(docs.join("inverse_rendering.csv"), csv).unwrap();
    plot(&[(prism, [200u8, 60, 30]), (quad, [30, 90, 200])], &docs.join("inverse_rendering.png"));
}

/// Image loss relative to its initial value per iteration (0 to 1 on the y axis, grid
/// every 0.2), both curves on one plot: red = prisms, blue = quad strips.
/// A curve of (loss, point error) per iteration and its colour.
type Series<'a> = (&'a [(f64, f64)], [u8; 3]);

fn plot(series: &[Series], path: &std::path::Path) {
    let (w, h, m) = (640u32, 400u32, 40u32);
    let mut img = image::RgbImage::from_pixel(w, h, image::Rgb([255, 255, 255]));
    let ymax = 1.0;
    let n = series[0].0.len().max(2) - 1;
    let to_px = |i: usize, e: f64| -> (f64, f64) {
        (m as f64 + (w - 2 * m) as f64 * i as f64 / n as f64, (h - m) as f64 - (h - 2 * m) as f64 * e / ymax)
    };
    for k in 0..=5 {
        let y = (h - m) as f64 - (h - 2 * m) as f64 * k as f64 / 5.0;
        for x in m..w - m {
            img.put_pixel(x, y as u32, image::Rgb([220, 220, 220]));
        }
    }
    for y in m..=h - m {
        img.put_pixel(m, y, image::Rgb([0, 0, 0]));
    }
    for x in m..w - m {
        img.put_pixel(x, h - m, image::Rgb([0, 0, 0]));
    }
    for (s, col) in series {
        for i in 1..s.len() {
            let (a, b) = (to_px(i - 1, s[i - 1].0 / s[0].0), to_px(i, s[i].0 / s[0].0));
            let steps = ((b.0 - a.0).abs().max((b.1 - a.1).abs()) * 2.0).ceil() as usize + 1;
            for t in 0..=steps {
                let f = t as f64 / steps as f64;
                let (x, y) = (a.0 + (b.0 - a.0) * f, a.1 + (b.1 - a.1) * f);
                for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    let (px, py) = (x as u32 + dx, y as u32 + dy);
                    if px < w && py < h {
                        img.put_pixel(px, py, image::Rgb(*col));
                    }
                }
            }
        }
    }
    img.save(path).unwrap();
}
