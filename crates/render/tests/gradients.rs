//! Finite-difference checks of every backward pass on small scenes: rasterize (through
//! barycentrics), interpolate (attributes and positions), antialias (silhouette edges, via
//! the mask and the normal map), and the camera projection.

use glam::{Vec3, Vec4};
use strandhead_geom::TriMesh;
use strandhead_render::antialias::{antialias, antialias_backward, Topology};
use strandhead_render::camera::Camera;
use strandhead_render::diff::{mask, mask_backward, normal_map, normal_map_backward, Frame};
use strandhead_render::interpolate::{interpolate, interpolate_backward};
use strandhead_render::raster::{rasterize_backward, RasterOptions};
use strandhead_render::shapes::{cuboid, ellipsoid};

const SIZE: usize = 40;

/// An ellipsoid partly hidden behind a tilted box: silhouettes against the background and
/// occlusion edges between the two objects.
fn scene() -> (TriMesh, Camera) {
    let mut m = ellipsoid(Vec3::ZERO, Vec3::new(0.9, 0.7, 0.6), 7, 11);
    let mut b = cuboid(Vec3::new(-0.3, -0.9, 0.7), Vec3::new(0.25, -0.1, 1.1));
    for p in &mut b.positions {
        *p = glam::Quat::from_rotation_z(0.3) * *p;
    }
    m.append(&b);
    let cam = Camera::look_at(Vec3::new(0.4, 0.5, 4.0), Vec3::new(0.0, -0.1, 0.0), 38.0, 0.5, 20.0);
    (m, cam)
}

/// Deterministic pseudo-random weights in [−1, 1].
fn weights(n: usize, seed: u32) -> Vec<f32> {
    (0..n)
        .map(|i| {
            let x = (i as u32).wrapping_mul(2_654_435_761).wrapping_add(seed.wrapping_mul(40_503)) ^ 0x5bd1_e995;
            let x = x.wrapping_mul(1_103_515_245).wrapping_add(12345);
            ((x >> 8) as f32 / (1 << 24) as f32) * 2.0 - 1.0
        })
        .collect()
}

fn dot(a: &[f32], b: &[f32]) -> f64 {
    a.iter().zip(b).map(|(x, y)| *x as f64 * *y as f64).sum()
}

/// A loss and the signature of the discrete state it was evaluated in.
type LossFn<'a> = dyn Fn(&[Vec3]) -> (f64, Vec<u32>) + 'a;

/// Central differences of `loss` in each coordinate of the listed vertices, skipping any
/// where the perturbation changes which triangle covers a pixel (the function is only
/// piecewise smooth). Returns how many coordinates were checked.
fn check_positions(
    positions: &[Vec3],
    analytic: &[Vec3],
    vertices: &[usize],
    h: f32,
    tol: f64,
    loss: &LossFn,
) -> usize {
    let mut checked = 0;
    let mut nonzero = 0;
    for &v in vertices {
        for k in 0..3 {
            let mut p = positions.to_vec();
            p[v][k] += h;
            let (up, tri_up) = loss(&p);
            p[v][k] -= 2.0 * h;
            let (dn, tri_dn) = loss(&p);
            if tri_up != tri_dn {
                continue;
            }
            let fd = (up - dn) / (2.0 * h as f64);
            let a = analytic[v][k] as f64;
            assert!(a.is_finite());
            assert!(
                (fd - a).abs() <= tol * (1.0 + fd.abs().max(a.abs())),
                "vertex {v} axis {k}: FD {fd} vs analytic {a}"
            );
            checked += 1;
            nonzero += (a.abs() > 1e-3) as usize;
        }
    }
    assert!(nonzero * 2 >= checked, "most checked gradients should be non-zero ({nonzero} of {checked})");
    checked
}

/// Triangle ids plus the set of antialias blends: the loss is smooth while these stay fixed
/// (a blend appears or disappears when a neighbour triangle turns edge-on, a jump).
fn signature(tri: &[u32], events: &[strandhead_render::AaEvent]) -> Vec<u32> {
    let mut s = tri.to_vec();
    for e in events {
        s.extend([e.target, e.source, e.tri, e.edge as u32]);
    }
    s
}

fn visible_vertices(frame: &Frame, faces: &[[u32; 3]], every: usize) -> Vec<usize> {
    let mut v: Vec<usize> =
        frame.raster.tri.iter().filter(|&&t| t != 0).map(|&t| faces[t as usize - 1][0] as usize).collect();
    v.sort_unstable();
    v.dedup();
    v.into_iter().step_by(every).collect()
}

#[test]
fn interpolate_gradients_match_finite_differences() {
    let (m, cam) = scene();
    let opts = RasterOptions::default();
    let attr = weights(m.positions.len() * 2, 7);
    let g_out = weights(SIZE * SIZE * 2, 3);
    let f = Frame::new(&cam, &m.positions, &m.faces, SIZE, SIZE, opts).unwrap();
    let ig = interpolate_backward(&attr, 2, &m.faces, &f.raster, &g_out).unwrap();
    // Attributes: the map is linear, so one FD step per entry is exact up to rounding.
    for i in (0..attr.len()).step_by(5) {
        let mut a = attr.clone();
        a[i] += 0.5;
        let up = dot(&interpolate(&a, 2, &m.faces, &f.raster).unwrap(), &g_out);
        a[i] -= 1.0;
        let dn = dot(&interpolate(&a, 2, &m.faces, &f.raster).unwrap(), &g_out);
        assert!(((up - dn) - ig.attr[i] as f64).abs() < 1e-3 * (1.0 + (up - dn).abs()));
    }
    // Positions, through perspective-correct barycentrics and the camera.
    let g_clip = rasterize_backward(&f.clip, &m.faces, &f.raster, &ig.bary).unwrap();
    let g_pos = f.clip_backward(&g_clip);
    let loss = |p: &[Vec3]| {
        let f = Frame::new(&cam, p, &m.faces, SIZE, SIZE, opts).unwrap();
        (dot(&interpolate(&attr, 2, &m.faces, &f.raster).unwrap(), &g_out), f.raster.tri)
    };
    let n = check_positions(&m.positions, &g_pos, &visible_vertices(&f, &m.faces, 2), 1e-3, 2e-2, &loss);
    assert!(n >= 30, "only {n} coordinates checked");
}

#[test]
fn antialias_gradients_match_finite_differences() {
    let (m, cam) = scene();
    let opts = RasterOptions::default();
    let topo = Topology::new(&m.faces);
    let attr = weights(m.positions.len() * 3, 11);
    let g_out = weights(SIZE * SIZE * 3, 5);
    let f = Frame::new(&cam, &m.positions, &m.faces, SIZE, SIZE, opts).unwrap();
    let color = interpolate(&attr, 3, &m.faces, &f.raster).unwrap();
    let aa = antialias(&color, 3, &f.raster, &f.clip, &m.faces, &topo).unwrap();
    assert!(aa.events.len() > 40, "the scene should have silhouette blends, found {}", aa.events.len());
    let ag = antialias_backward(&color, 3, &f.raster, &f.clip, &m.faces, &aa.events, &g_out).unwrap();
    // Colour gradient (linear in the colours).
    for i in (0..color.len()).step_by(7) {
        let mut c = color.clone();
        c[i] += 0.5;
        let up = dot(&antialias(&c, 3, &f.raster, &f.clip, &m.faces, &topo).unwrap().color, &g_out);
        c[i] -= 1.0;
        let dn = dot(&antialias(&c, 3, &f.raster, &f.clip, &m.faces, &topo).unwrap().color, &g_out);
        assert!(((up - dn) - ag.color[i] as f64).abs() < 1e-3 * (1.0 + (up - dn).abs()));
    }
    // Positions through the whole chain rasterize → interpolate → antialias.
    let ig = interpolate_backward(&attr, 3, &m.faces, &f.raster, &ag.color).unwrap();
    let mut g_clip = rasterize_backward(&f.clip, &m.faces, &f.raster, &ig.bary).unwrap();
    for (a, b) in g_clip.iter_mut().zip(&ag.clip) {
        *a += *b;
    }
    let g_pos = f.clip_backward(&g_clip);
    let loss = |p: &[Vec3]| {
        let f = Frame::new(&cam, p, &m.faces, SIZE, SIZE, opts).unwrap();
        let c = interpolate(&attr, 3, &m.faces, &f.raster).unwrap();
        let aa = antialias(&c, 3, &f.raster, &f.clip, &m.faces, &topo).unwrap();
        (dot(&aa.color, &g_out), signature(&f.raster.tri, &aa.events))
    };
    let n = check_positions(&m.positions, &g_pos, &visible_vertices(&f, &m.faces, 2), 1e-3, 2e-2, &loss);
    assert!(n >= 30);
}

#[test]
fn silhouette_mask_gradient_moves_edges_and_matches_finite_differences() {
    let (m, cam) = scene();
    let opts = RasterOptions::default();
    let topo = Topology::new(&m.faces);
    let f = Frame::new(&cam, &m.positions, &m.faces, SIZE, SIZE, opts).unwrap();
    let mk = mask(&f, &m.faces, &topo).unwrap();
    // Loss = total mask: growing the silhouette outward must increase it.
    let ones = vec![1.0f32; SIZE * SIZE];
    let g = mask_backward(&f, &m.faces, &mk, &ones).unwrap();
    assert!(g.iter().all(|v| v.is_finite()));
    let silhouette: Vec<usize> = (0..m.positions.len()).filter(|&i| g[i].length() > 1e-3).collect();
    assert!(silhouette.len() >= 8, "{} silhouette vertices", silhouette.len());
    // Scaling the scene up about the centre grows the mask: directional derivative > 0.
    let c = m.positions.iter().copied().sum::<Vec3>() / m.positions.len() as f32;
    let growth: f32 = (0..m.positions.len()).map(|i| g[i].dot(m.positions[i] - c)).sum();
    assert!(growth > 0.0, "{growth}");
    let w = weights(SIZE * SIZE, 9);
    let gw = mask_backward(&f, &m.faces, &mk, &w).unwrap();
    let loss = |p: &[Vec3]| {
        let f = Frame::new(&cam, p, &m.faces, SIZE, SIZE, opts).unwrap();
        let mk = mask(&f, &m.faces, &topo).unwrap();
        (dot(&mk.image, &w), signature(&f.raster.tri, mk.events()))
    };
    let n = check_positions(&m.positions, &gw, &silhouette, 1e-3, 2e-2, &loss);
    assert!(n >= 12);
}

#[test]
fn normal_map_gradients_match_finite_differences() {
    let (m, cam) = scene();
    let opts = RasterOptions::default();
    let topo = Topology::new(&m.faces);
    let normals = m.vertex_normals();
    let f = Frame::new(&cam, &m.positions, &m.faces, SIZE, SIZE, opts).unwrap();
    let nm = normal_map(&f, &normals, &m.faces, &topo).unwrap();
    assert!(nm.image.iter().all(|v| (0.0..=1.0 + 1e-6).contains(v)));
    let w = weights(SIZE * SIZE * 3, 13);
    let g = normal_map_backward(&f, &normals, &m.faces, &nm, &w).unwrap();
    let loss_p = |p: &[Vec3]| {
        let f = Frame::new(&cam, p, &m.faces, SIZE, SIZE, opts).unwrap();
        let nm = normal_map(&f, &normals, &m.faces, &topo).unwrap();
        (dot(&nm.image, &w), signature(&f.raster.tri, nm.events()))
    };
    let n = check_positions(&m.positions, &g.positions, &visible_vertices(&f, &m.faces, 2), 1e-3, 2e-2, &loss_p);
    assert!(n >= 30);
    // Normals (world), with positions fixed.
    let loss_n = |nrm: &[Vec3]| (dot(&normal_map(&f, nrm, &m.faces, &topo).unwrap().image, &w), vec![]);
    let n = check_positions(&normals, &g.normals, &visible_vertices(&f, &m.faces, 3), 1e-3, 2e-2, &loss_n);
    assert!(n >= 20);
}

#[test]
fn camera_projection_backward_is_the_transpose() {
    let cam = Camera::look_at(Vec3::new(1.0, 2.0, 3.0), Vec3::ZERO, 40.0, 0.1, 10.0);
    let p = [Vec3::new(0.2, -0.1, 0.4)];
    let g = [Vec4::new(0.3, -0.7, 0.2, 0.9)];
    let a = cam.project_backward(&g)[0];
    for k in 0..3 {
        let mut q = p;
        q[0][k] += 1e-2;
        let up = cam.project(&q)[0].dot(g[0]);
        q[0][k] -= 2e-2;
        let dn = cam.project(&q)[0].dot(g[0]);
        assert!(((up - dn) / 2e-2 - a[k]).abs() < 1e-3);
    }
}
