//! Fixtures shared by the loss tests.

use glam::Vec3;
use strandhead_geom::sdf::SdfGrid;

/// An exact-sphere SDF (radius `r` at the origin) sampled on a grid of spacing `cell` over
/// the cube [−half, half]³, every node exact.
pub fn sphere_grid(r: f32, cell: f32, half: f32) -> SdfGrid {
    let n = (2.0 * half / cell).round() as usize + 1;
    let origin = Vec3::splat(-half);
    let mut values = Vec::with_capacity(n * n * n);
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                values.push((origin + Vec3::new(i as f32, j as f32, k as f32) * cell).length() - r);
            }
        }
    }
    SdfGrid { origin, cell, dims: [n, n, n], values, exact_band: half, bricks: Default::default() }
}
