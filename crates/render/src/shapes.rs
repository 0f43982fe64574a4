//! Simple closed meshes for tests, benchmarks and fallbacks (a stand-in head when no head
//! mesh is available): UV ellipsoids and boxes, counter-clockwise from outside.

use glam::Vec3;
use rand::{Rng, SeedableRng};
use strandhead_geom::{StrandSet, TriMesh};

/// A closed UV ellipsoid with semi-axes `radii` around `center`: `rings` latitude bands
/// (≥ 2) and `segments` longitude steps (≥ 3); `2·segments·(rings − 1)` triangles.
pub fn ellipsoid(center: Vec3, radii: Vec3, rings: usize, segments: usize) -> TriMesh {
    let (rings, segments) = (rings.max(2), segments.max(3));
    let mut pos = vec![center + Vec3::new(0.0, radii.y, 0.0)];
    for r in 1..rings {
        let th = std::f32::consts::PI * r as f32 / rings as f32;
        for s in 0..segments {
            let ph = std::f32::consts::TAU * s as f32 / segments as f32;
            let d = Vec3::new(th.sin() * ph.sin(), th.cos(), th.sin() * ph.cos());
            pos.push(center + d * radii);
        }
    }
    pos.push(center - Vec3::new(0.0, radii.y, 0.0));
    let bottom = (pos.len() - 1) as u32;
    let ring = |r: usize, s: usize| (1 + (r - 1) * segments + s % segments) as u32;
    let mut faces = Vec::new();
    for s in 0..segments {
        faces.push([0, ring(1, s), ring(1, s + 1)]);
        faces.push([bottom, ring(rings - 1, s + 1), ring(rings - 1, s)]);
    }
    for r in 1..rings - 1 {
        for s in 0..segments {
            let (a, b, c, d) = (ring(r, s), ring(r, s + 1), ring(r + 1, s), ring(r + 1, s + 1));
            faces.push([a, c, b]);
            faces.push([b, c, d]);
        }
    }
    TriMesh::new(pos, faces)
}

/// An axis-aligned box from `lo` to `hi` (12 triangles).
pub fn cuboid(lo: Vec3, hi: Vec3) -> TriMesh {
    let p = |i: usize| {
        Vec3::new(
            if i & 1 != 0 { hi.x } else { lo.x },
            if i & 2 != 0 { hi.y } else { lo.y },
            if i & 4 != 0 { hi.z } else { lo.z },
        )
    };
    let pos = (0..8).map(p).collect();
    let quads = [[0, 4, 6, 2], [1, 3, 7, 5], [0, 1, 5, 4], [2, 6, 7, 3], [0, 2, 3, 1], [4, 5, 7, 6]];
    let faces = quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect();
    TriMesh::new(pos, faces)
}

/// The stand-in head used by `bench render` when no head mesh is given: an ellipsoid of
/// head size (semi-axes 0.078 × 0.115 × 0.098 m, centred at y = 1.72 m) with
/// 2·176·(86 − 1) = 29 920 triangles.
pub fn standin_head() -> TriMesh {
    ellipsoid(Vec3::new(0.0, 1.72, 0.0), Vec3::new(0.078, 0.115, 0.098), 86, 176)
}

/// The ellipsoid a synthetic groom ([`groom_on_ellipsoid`]) is rooted on for an arbitrary
/// head mesh (y up): for the ellipsoid stand-in its own bounding ellipsoid; for a real head
/// (which has a neck and a face below the cranium) the box of the vertices within 0.12 m of
/// the top, with a 0.115 m vertical semi-axis ending at the top of the head. `None` for an
/// empty mesh.
pub fn cranium_ellipsoid(head: &TriMesh) -> Option<(Vec3, Vec3)> {
    let (lo, hi) = head.bounds()?;
    let upper = head.positions.iter().copied().filter(|p| p.y > hi.y - 0.12);
    let (lo_u, hi_u) = upper.fold((hi, lo), |(l, h), p| (l.min(p), h.max(p)));
    if hi.y - lo.y <= 0.24 {
        // Head-sized or smaller (the stand-in): the whole mesh is the cranium.
        return Some((0.5 * (lo + hi), 0.5 * (hi - lo)));
    }
    let r = Vec3::new(0.5 * (hi_u.x - lo_u.x), 0.115, 0.5 * (hi_u.z - lo_u.z));
    Some((Vec3::new(0.5 * (lo_u.x + hi_u.x), hi.y - r.y, 0.5 * (lo_u.z + hi_u.z)), r))
}

/// A seeded synthetic groom on an ellipsoidal head (centre `center`, semi-axes `radii`):
/// `strands` strands of `points` points, rooted on the crown and back of the head (the
/// face, front of the ellipsoid below the hairline, is left bare), leaving along the
/// surface normal and bending down under a gravity-like pull while kept just outside the
/// ellipsoid; lengths 0.18–0.3 m with a slight per-strand wave. For benchmarks and tests.
pub fn groom_on_ellipsoid(center: Vec3, radii: Vec3, strands: usize, points: usize, seed: u64) -> StrandSet {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let points = points.max(2);
    let mut set = StrandSet::with_capacity(strands, strands * points);
    let inside = |p: Vec3| ((p - center) / radii).length();
    while set.num_strands() < strands {
        // Uniform direction on the upper part of the sphere, then onto the ellipsoid.
        let y: f32 = rng.gen_range(-0.25..1.0);
        let ph: f32 = rng.gen_range(0.0..std::f32::consts::TAU);
        let r = (1.0 - y * y).max(0.0).sqrt();
        let d = Vec3::new(r * ph.sin(), y, r * ph.cos());
        // Bare face: in front (z > 0.35) below the hairline (y < 0.55).
        if d.z > 0.35 && d.y < 0.55 {
            continue;
        }
        let root = center + d * radii;
        let normal = (d / radii).normalize();
        let length: f32 = rng.gen_range(0.18..0.3);
        let step = length / (points - 1) as f32;
        let wave_phase: f32 = rng.gen_range(0.0..std::f32::consts::TAU);
        let wave_amp: f32 = rng.gen_range(0.0..0.25);
        let side = normal.cross(Vec3::Y).normalize_or(Vec3::X);
        let mut p = root;
        let mut dir = normal;
        let mut pts = Vec::with_capacity(points);
        pts.push(p);
        for j in 1..points {
            let t = j as f32 / (points - 1) as f32;
            // Turn toward −y by ~25 rad per metre (independent of `points`), using the part of
            // −y perpendicular to the strand so a strand pointing straight up turns too.
            let pull = 25.0 * step;
            let down = Vec3::NEG_Y + dir * dir.y;
            let down = if down.length() > 1e-3 { down.normalize() } else { side };
            let wave = side * (wave_amp * (t * 18.0 + wave_phase).sin() * 0.5 * pull);
            dir = (dir + down * pull + wave).normalize();
            p += dir * step;
            // Keep the strand 3 mm off the head surface (a cheap collision response).
            let k = inside(p);
            let lim = 1.0 + 0.003 / radii.min_element();
            if k < lim {
                p = center + (p - center) * (lim / k);
                let n = ((p - center) / (radii * radii)).normalize();
                dir = (dir - n * dir.dot(n).min(0.0)).normalize_or(Vec3::NEG_Y);
            }
            pts.push(p);
        }
        set.push_strand(&pts);
    }
    set
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shapes_are_closed_with_outward_faces() {
        let e = ellipsoid(Vec3::ZERO, Vec3::new(1.0, 2.0, 3.0), 12, 20);
        assert!(e.is_closed_consistent());
        let v = e.signed_volume();
        let exact = 4.0 / 3.0 * std::f64::consts::PI * 6.0;
        assert!(v > 0.9 * exact && v < exact, "{v}");
        let b = cuboid(Vec3::ZERO, Vec3::new(1.0, 2.0, 3.0));
        assert!(b.is_closed_consistent());
        assert!((b.signed_volume() - 6.0).abs() < 1e-6);
        assert_eq!(standin_head().faces.len(), 29_920);
        // The stand-in's groom ellipsoid is the stand-in itself.
        let (c, r) = cranium_ellipsoid(&standin_head()).unwrap();
        assert!(
            (c - Vec3::new(0.0, 1.72, 0.0)).length() < 1e-4 && (r - Vec3::new(0.078, 0.115, 0.098)).length() < 1e-3
        );
        // A tall body: the cranium's ellipsoid ends at its top and is 0.23 m tall.
        let tall = ellipsoid(Vec3::ZERO, Vec3::new(0.1, 0.5, 0.1), 40, 40);
        let (c, r) = cranium_ellipsoid(&tall).unwrap();
        assert!((c.y + r.y - 0.5).abs() < 1e-4 && (r.y - 0.115).abs() < 1e-6 && r.x < 0.1, "{c} {r}");
    }

    #[test]
    fn groom_is_seeded_rooted_on_the_head_and_outside_it() {
        let (c, r) = (Vec3::new(0.0, 1.72, 0.0), Vec3::new(0.078, 0.115, 0.098));
        let a = groom_on_ellipsoid(c, r, 50, 30, 4);
        assert_eq!(a, groom_on_ellipsoid(c, r, 50, 30, 4));
        assert_ne!(a, groom_on_ellipsoid(c, r, 50, 30, 5));
        assert_eq!(a.uniform_points(), Some(30));
        for s in a.iter() {
            assert!((((s[0] - c) / r).length() - 1.0).abs() < 1e-4);
            assert!(s[1..].iter().all(|p| ((*p - c) / r).length() > 1.0));
            assert!(s[29].y < s[0].y, "root {:?} tip {:?}", s[0], s[29]);
        }
    }
}
