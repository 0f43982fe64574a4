//! Correctness against an independent reference: the rasteriser's depth of a head-sized
//! closed mesh versus parry3d ray casting of the same mesh through every pixel centre.

use glam::Vec3;
use parry3d::math::{Isometry, Point, Vector};
use parry3d::query::{Ray, RayCast};
use strandhead_render::camera::Camera;
use strandhead_render::diff::Frame;
use strandhead_render::interpolate::interpolate;
use strandhead_render::passes::pixel_ray;
use strandhead_render::raster::RasterOptions;
use strandhead_render::shapes::{cuboid, ellipsoid};

#[test]
fn depth_matches_parry3d_ray_casting() {
    // A 0.25 m-tall head-like ellipsoid with a box "nose", seen from 0.7 m.
    let mut head = ellipsoid(Vec3::new(0.0, 1.7, 0.0), Vec3::new(0.08, 0.125, 0.1), 40, 64);
    let split = head.faces.len();
    head.append(&cuboid(Vec3::new(-0.015, 1.66, 0.07), Vec3::new(0.015, 1.7, 0.115)));
    let cam = Camera::look_at(Vec3::new(0.25, 1.78, 0.65), Vec3::new(0.0, 1.7, 0.0), 30.0, 0.05, 5.0);
    let n = 128;
    let frame = Frame::new(&cam, &head.positions, &head.faces, n, n, RasterOptions::default()).unwrap();
    // Camera-space depth: perspective-correct interpolation of w (= distance along the view axis).
    let w: Vec<f32> = frame.clip.iter().map(|c| c.w).collect();
    let depth = interpolate(&w, 1, &head.faces, &frame.raster).unwrap();

    let verts: Vec<Point<f32>> = head.positions.iter().map(|p| Point::new(p.x, p.y, p.z)).collect();
    // The box intersects the ellipsoid, so this is a union of two closed meshes, not one
    // manifold: cast against each separately and keep the nearer hit.
    let parts = [&head.faces[..split], &head.faces[split..]];
    let meshes: Vec<parry3d::shape::TriMesh> =
        parts.iter().map(|f| parry3d::shape::TriMesh::new(verts.clone(), f.to_vec()).expect("valid mesh")).collect();
    let fwd = (cam.target - cam.eye).normalize();
    let (mut both, mut err_sum, mut max_err, mut mismatched_interior) = (0usize, 0.0f64, 0.0f32, 0usize);
    let mut mismatched = 0;
    for row in 0..n {
        for col in 0..n {
            let i = row * n + col;
            let (o, d) = pixel_ray(&frame.camera, col, row, n, n);
            let ray = Ray::new(Point::new(o.x, o.y, o.z), Vector::new(d.x, d.y, d.z));
            let hit = meshes
                .iter()
                .filter_map(|m| m.cast_ray(&Isometry::identity(), &ray, 10.0, false))
                .fold(None, |a: Option<f32>, t| Some(a.map_or(t, |a| a.min(t))));
            let covered = frame.raster.tri[i] != 0;
            match (covered, hit) {
                (true, Some(t)) => {
                    let p = o + d * t;
                    let z = (p - cam.eye).dot(fwd);
                    let e = (z - depth[i]).abs();
                    err_sum += e as f64;
                    max_err = max_err.max(e);
                    both += 1;
                }
                (false, None) => {}
                _ => {
                    mismatched += 1;
                    // A coverage difference is allowed only on an edge pixel: one whose
                    // 4-neighbourhood has both covered and uncovered pixels.
                    let nb = [(0i64, 1i64), (0, -1), (1, 0), (-1, 0)];
                    let edge = nb.iter().any(|(dx, dy)| {
                        let (x, y) = (col as i64 + dx, row as i64 + dy);
                        x >= 0
                            && y >= 0
                            && x < n as i64
                            && y < n as i64
                            && (frame.raster.tri[y as usize * n + x as usize] != 0) != covered
                    });
                    if !edge {
                        mismatched_interior += 1;
                    }
                }
            }
        }
    }
    let mean_mm = err_sum / both as f64 * 1000.0;
    eprintln!("depth vs ray casting: {both} pixels, mean |dz| = {mean_mm:.4} mm, max = {:.4} mm, {mismatched} edge mismatches", max_err * 1000.0);
    assert!(both > 3000, "the head should fill a good part of the image ({both} pixels)");
    assert!(mean_mm < 0.5, "mean depth error {mean_mm} mm");
    assert_eq!(mismatched_interior, 0);
    assert!(mismatched < both / 50, "{mismatched} coverage mismatches");
}
