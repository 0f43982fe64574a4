//! Finite-difference checks of every backward pass on small scenes: rasterize (through
//! barycentrics), interpolate (attributes and positions), antialias (silhouette edges, via
//! the mask and the normal map), and the camera projection.

use glam::{Vec3, Vec4};
use strandhead_geom::TriMesh;
use strandhead_render::antialias::{antialias, antialias_backward, Topology};
use strandhead_render::camera::Camera;
use strandhead_render::diff::{
    depth_pass, depth_pass_backward, mask, mask_backward, normal_map, normal_map_backward, Frame,
};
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

#[test]
fn depth_pass_gradients_match_finite_differences() {
    let (m, cam) = scene();
    let opts = RasterOptions::default();
    let topo = Topology::new(&m.faces);
    let f = Frame::new(&cam, &m.positions, &m.faces, SIZE, SIZE, opts).unwrap();
    let d = depth_pass(&f, &m.faces, &topo).unwrap();
    let range = d.range.expect("the scene covers pixels");
    assert_eq!(d.normalized()[range.near_pixel], 1.0);
    assert_eq!(d.normalized()[range.far_pixel], 0.0);
    assert!(d.image.iter().all(|v| (0.0..=1.0).contains(v)));
    for (i, &t) in f.raster.tri.iter().enumerate() {
        assert_eq!(d.image[3 * i], d.image[3 * i + 2]);
        if t == 0 && d.events().iter().all(|e| e.target as usize != i) {
            assert_eq!(d.image[3 * i], 0.0, "background must be black");
        }
    }
    let w = weights(SIZE * SIZE * 3, 17);
    let g = depth_pass_backward(&f, &m.faces, &d, &w).unwrap();
    assert!(g.iter().all(|v| v.is_finite()));
    // The discrete state includes the pixels that attain the min and max disparity.
    let loss = |p: &[Vec3]| {
        let f = Frame::new(&cam, p, &m.faces, SIZE, SIZE, opts).unwrap();
        let d = depth_pass(&f, &m.faces, &topo).unwrap();
        let r = d.range.unwrap();
        let mut sig = signature(&f.raster.tri, d.events());
        sig.extend([r.near_pixel as u32, r.far_pixel as u32]);
        (dot(&d.image, &w), sig)
    };
    let n = check_positions(&m.positions, &g, &visible_vertices(&f, &m.faces, 2), 1e-3, 2e-2, &loss);
    assert!(n >= 30, "only {n} coordinates checked");
    // The vertices of the triangles at the extremes carry the min–max share: moving the
    // nearest point nearer changes every normalised value, so they must be among the checked.
    let near_t = f.raster.triangle(range.near_pixel).unwrap();
    let far_t = f.raster.triangle(range.far_pixel).unwrap();
    let extremes: Vec<usize> = [m.faces[near_t], m.faces[far_t]].iter().flatten().map(|&v| v as usize).collect();
    let n = check_positions(&m.positions, &g, &extremes, 1e-3, 2e-2, &loss);
    assert!(n >= 6, "only {n} extreme-vertex coordinates checked");
    // Scaling the scene about the eye leaves every projection, and so the coverage and the
    // silhouettes, unchanged, and multiplies every disparity by the same factor, which the
    // min–max normalisation removes: the image is invariant, so the directional derivative
    // along (p − eye) must vanish. (Without the min–max share it would not.)
    let radial: f64 = (0..m.positions.len()).map(|v| g[v].dot(m.positions[v] - cam.eye) as f64).sum();
    let scale: f64 = (0..m.positions.len()).map(|v| (g[v].length() * (m.positions[v] - cam.eye).length()) as f64).sum();
    assert!(radial.abs() < 1e-3 * scale, "derivative along the eye rays {radial} (scale {scale})");
}

#[test]
fn depth_pass_background_and_bad_input() {
    let (m, cam) = scene();
    let topo = Topology::new(&m.faces);
    // Looking away from the scene: nothing covered, all black, zero gradient.
    let away = Camera::look_at(Vec3::new(0.0, 0.0, 4.0), Vec3::new(0.0, 0.0, 8.0), 38.0, 0.5, 20.0);
    let f = Frame::new(&away, &m.positions, &m.faces, SIZE, SIZE, RasterOptions::default()).unwrap();
    let d = depth_pass(&f, &m.faces, &topo).unwrap();
    assert!(d.range.is_none() && d.image.iter().all(|&v| v == 0.0));
    let g = depth_pass_backward(&f, &m.faces, &d, &vec![1.0; SIZE * SIZE * 3]).unwrap();
    assert!(g.iter().all(|v| *v == Vec3::ZERO));
    let f = Frame::new(&cam, &m.positions, &m.faces, SIZE, SIZE, RasterOptions::default()).unwrap();
    let d = depth_pass(&f, &m.faces, &topo).unwrap();
    assert!(depth_pass_backward(&f, &m.faces, &d, &[0.0; 7]).is_err());
}

/// Prism normals are area-weighted vertex normals of each strand's own triangles, so
/// [`VertexGrad::through_vertex_normals`] carries the normal-map gradient to the prism
/// vertices, and `prism_backward` on to the strand points: checked end to end against
/// finite differences in the strand points.
#[test]
fn normal_map_gradient_reaches_strand_points_through_prisms() {
    use strandhead_geom::prism::{self, PrismConfig, Radius};
    use strandhead_render::normals::vertex_normals;
    let (c, r) = (Vec3::new(0.0, 1.72, 0.0), Vec3::new(0.078, 0.115, 0.098));
    let groom = strandhead_render::shapes::groom_on_ellipsoid(c, r, 6, 8, 3);
    let cfg = PrismConfig { sides: 4, center: c };
    let radius = Radius::Uniform(0.004);
    let mesh = prism::prismatize(&groom, radius, &cfg).unwrap();
    let own = vertex_normals(mesh.positions(), mesh.faces());
    let worst = own.iter().zip(mesh.normals()).map(|(a, b)| a.distance(*b)).fold(0.0f32, f32::max);
    assert!(worst < 1e-5, "prism normals differ from area-weighted vertex normals by {worst}");
    let faces = mesh.faces().to_vec();
    let topo = Topology::new(&faces);
    let cam = Camera::look_at(c + Vec3::new(0.25, 0.05, -0.35), c - Vec3::new(0.0, 0.08, 0.0), 30.0, 0.1, 5.0);
    let size = 48;
    let w = weights(size * size * 3, 21);
    let opts = RasterOptions::default();
    let loss = |pts: &[Vec3]| {
        let m = {
            let mut out = strandhead_geom::StrandMesh::new();
            prism::prismatize_into(pts, 8, radius, &cfg, &mut out).unwrap();
            out
        };
        let f = Frame::new(&cam, m.positions(), &faces, size, size, opts).unwrap();
        let nm = normal_map(&f, m.normals(), &faces, &topo).unwrap();
        (dot(&nm.image, &w), signature(&f.raster.tri, nm.events()))
    };
    let f = Frame::new(&cam, mesh.positions(), &faces, size, size, opts).unwrap();
    let nm = normal_map(&f, mesh.normals(), &faces, &topo).unwrap();
    assert!(f.raster.tri.iter().filter(|&&t| t != 0).count() > 100);
    let g = normal_map_backward(&f, mesh.normals(), &faces, &nm, &w).unwrap();
    let g_vert = g.through_vertex_normals(mesh.positions(), &faces);
    let g_pts = prism::prism_backward(groom.points(), 8, radius, &cfg, &g_vert).unwrap().points;
    // Every non-root point of every strand.
    let pts: Vec<usize> = (0..groom.num_points()).filter(|i| i % 8 != 0).collect();
    // h = 0.1 mm: small against the 4 mm prisms, large against f32 rounding of positions
    // near y = 1.7 m (steps of 1e-5 m are already noise-dominated).
    let n = check_positions(groom.points(), &g_pts, &pts, 1e-4, 2e-2, &loss);
    assert!(n >= 60, "only {n} coordinates checked");
}

/// Triangles crossing the near plane (here with vertices behind the eye) are clipped by the
/// rasteriser; their barycentrics are still those of the original triangle, so the
/// gradient through interpolate and rasterize is exact for every vertex, the ones behind
/// the eye included.
#[test]
fn clipped_triangles_have_exact_barycentric_gradients() {
    let cam = Camera::look_at(Vec3::ZERO, Vec3::new(0.0, -0.3, -1.0), 60.0, 0.1, 50.0);
    let positions = vec![
        Vec3::new(-3.0, -0.5, 2.0),
        Vec3::new(3.0, -0.6, 2.5),
        Vec3::new(2.5, -0.4, -12.0),
        Vec3::new(-2.0, -0.5, -11.0),
    ];
    let faces = vec![[0, 1, 2], [0, 2, 3]];
    let opts = RasterOptions::default();
    let f = Frame::new(&cam, &positions, &faces, SIZE, SIZE, opts).unwrap();
    assert!(f.clip[0].w < 0.0 && f.clip[1].w < 0.0);
    let covered = f.raster.tri.iter().filter(|&&t| t != 0).count();
    assert!(covered > SIZE * SIZE / 3, "{covered}");
    let attr = weights(positions.len() * 2, 31);
    let g_out = weights(SIZE * SIZE * 2, 37);
    let ig = interpolate_backward(&attr, 2, &faces, &f.raster, &g_out).unwrap();
    let g_pos = f.clip_backward(&rasterize_backward(&f.clip, &faces, &f.raster, &ig.bary).unwrap());
    assert!(g_pos.iter().all(|g| g.is_finite()));
    // Coverage changes along the near-plane edge as vertices move: coordinates where any
    // pixel changes triangle at ±h are skipped (the loss is only piecewise smooth).
    let loss = |p: &[Vec3]| {
        let f = Frame::new(&cam, p, &faces, SIZE, SIZE, opts).unwrap();
        (dot(&interpolate(&attr, 2, &faces, &f.raster).unwrap(), &g_out), f.raster.tri)
    };
    let n = check_positions(&positions, &g_pos, &[0, 1, 2, 3], 1e-3, 2e-2, &loss);
    assert!(n >= 6, "only {n} coordinates checked");
}
