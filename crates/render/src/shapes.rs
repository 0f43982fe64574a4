//! Simple closed meshes for tests, benchmarks and fallbacks (a stand-in head when no head
//! mesh is available): UV ellipsoids and boxes, counter-clockwise from outside.

use glam::Vec3;
use strandhead_geom::TriMesh;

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
    }
}
