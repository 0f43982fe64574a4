//! Cutting the morphed body with a horizontal plane: the clean neck (or bust) opening.
//!
//! Selecting whole faces above a height leaves a jagged opening that follows the quads
//! (on MakeHuman's neck it runs into lobes over the trapezius). Clipping the triangles at
//! the plane instead leaves one planar opening, which a fan to its centroid closes flat.

use glam::Vec3;
use std::collections::BTreeMap;

/// Vertices this close to the plane (m) are moved onto it rather than cut next to it, so
/// the clip makes no sliver triangles.
const SNAP: f32 = 2e-4;

/// What [`clip_above`] kept.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Clipped {
    /// The kept triangles, wound as the input.
    pub faces: Vec<[u32; 3]>,
    /// Index of the input face each kept triangle comes from.
    pub source: Vec<u32>,
    /// Vertex index of the first vertex made on a cut edge.
    pub first_new: u32,
    /// Per made vertex (from `first_new` on): the edge's vertices `(a, b)` and where along
    /// it the vertex lies (`a + t (b - a)`), to interpolate attributes such as UVs.
    pub splits: Vec<(u32, u32, f32)>,
}

/// Keeps the part of `faces` above `y = cut_y`. `positions` are indexed by the faces'
/// vertex indices; vertices made on cut edges are appended to `positions` (and vertices
/// within [`SNAP`] of the plane moved onto it). Deterministic: new vertices are numbered
/// in face order.
pub fn clip_above(positions: &mut Vec<Vec3>, faces: &[[u32; 3]], cut_y: f32) -> Clipped {
    // −1 below, 0 on, +1 above, per vertex used by a face.
    let side = |p: Vec3| {
        let d = p.y - cut_y;
        if d > SNAP {
            1i8
        } else if d < -SNAP {
            -1
        } else {
            0
        }
    };
    let mut snapped = vec![false; positions.len()];
    for f in faces {
        for &v in f {
            let p = &mut positions[v as usize];
            if !snapped[v as usize] && side(*p) == 0 {
                p.y = cut_y;
            }
            snapped[v as usize] = true;
        }
    }
    let mut on_edge: BTreeMap<(u32, u32), u32> = BTreeMap::new();
    let mut out = Clipped { first_new: positions.len() as u32, ..Default::default() };
    for (fi, f) in faces.iter().enumerate() {
        let s = f.map(|v| side(positions[v as usize]));
        if s.iter().all(|&x| x >= 0) {
            if s.contains(&1) {
                out.faces.push(*f);
                out.source.push(fi as u32);
            }
            continue;
        }
        if !s.contains(&1) {
            continue;
        }
        // Walk the triangle's edges, keeping vertices above or on the plane and adding
        // the crossing point of every edge between an above and a below vertex.
        let mut poly: Vec<u32> = Vec::with_capacity(4);
        for e in 0..3 {
            let (a, b) = (f[e], f[(e + 1) % 3]);
            let (sa, sb) = (s[e], s[(e + 1) % 3]);
            if sa >= 0 {
                poly.push(a);
            }
            if sa * sb < 0 {
                let key = (a.min(b), a.max(b));
                let v = *on_edge.entry(key).or_insert_with(|| {
                    let (pa, pb) = (positions[key.0 as usize], positions[key.1 as usize]);
                    let t = (cut_y - pa.y) / (pb.y - pa.y);
                    let mut p = pa + (pb - pa) * t;
                    p.y = cut_y;
                    positions.push(p);
                    out.splits.push((key.0, key.1, t));
                    (positions.len() - 1) as u32
                });
                poly.push(v);
            }
        }
        for k in 1..poly.len().saturating_sub(1) {
            out.faces.push([poly[0], poly[k], poly[k + 1]]);
            out.source.push(fi as u32);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use strandhead_geom::TriMesh;

    /// A closed, outward-wound UV sphere of radius 1 about the origin, `n` rings.
    fn sphere(n: usize) -> TriMesh {
        let m = 2 * n;
        let mut p = vec![Vec3::Y];
        for r in 1..n {
            let th = std::f32::consts::PI * r as f32 / n as f32;
            for s in 0..m {
                let ph = std::f32::consts::TAU * s as f32 / m as f32;
                p.push(Vec3::new(th.sin() * ph.cos(), th.cos(), -th.sin() * ph.sin()));
            }
        }
        p.push(-Vec3::Y);
        let at = |r: usize, s: usize| (1 + r * m + s % m) as u32;
        let mut f = Vec::new();
        for s in 0..m {
            f.push([0, at(0, s), at(0, s + 1)]);
        }
        for r in 0..n - 2 {
            for s in 0..m {
                f.push([at(r, s), at(r + 1, s), at(r + 1, s + 1)]);
                f.push([at(r, s), at(r + 1, s + 1), at(r, s + 1)]);
            }
        }
        let last = (p.len() - 1) as u32;
        for s in 0..m {
            f.push([last, at(n - 2, s + 1), at(n - 2, s)]);
        }
        TriMesh::new(p, f)
    }

    #[test]
    fn clipping_leaves_one_planar_opening() {
        let s = sphere(12);
        assert!(s.is_closed_consistent() && s.signed_volume() > 0.0);
        for cut in [-0.3f32, 0.0, 0.37] {
            let mut pos = s.positions.clone();
            let clipped = clip_above(&mut pos, &s.faces, cut);
            for (k, &(a, b, t)) in clipped.splits.iter().enumerate() {
                let p = pos[a as usize].lerp(pos[b as usize], t);
                assert!(p.distance(pos[clipped.first_new as usize + k]) < 1e-5, "split record matches the vertex");
            }
            let faces = clipped.faces;
            let loops = crate::topo::boundary_loops(&faces).expect("no pinch");
            assert_eq!(loops.len(), 1, "cut at {cut}");
            for &v in &loops[0] {
                assert_eq!(pos[v as usize].y, cut, "boundary vertex off the plane");
            }
            for f in &faces {
                for &v in f {
                    assert!(pos[v as usize].y >= cut);
                }
                // No slivers: every kept triangle has a real area.
                let [a, b, c] = f.map(|v| pos[v as usize]);
                assert!((b - a).cross(c - a).length() > 1e-6);
            }
            // The opening's circumference is that of the sphere's section (the ring is a
            // polygon inscribed in it, so a little shorter).
            let l = &loops[0];
            let len: f32 = (0..l.len()).map(|k| pos[l[k] as usize].distance(pos[l[(k + 1) % l.len()] as usize])).sum();
            let want = std::f32::consts::TAU * (1.0 - cut * cut).sqrt();
            assert!(len < want && len > 0.97 * want, "opening {len} vs circle {want}");
        }
    }

    #[test]
    fn a_vertex_ring_on_the_plane_is_kept_without_new_vertices() {
        let s = sphere(12);
        // The equator is a ring of vertices (r = 6): cutting there adds nothing.
        let mut pos = s.positions.clone();
        let faces = clip_above(&mut pos, &s.faces, 0.0).faces;
        assert_eq!(pos.len(), s.positions.len());
        assert_eq!(faces.len(), 24 + 5 * 48);
    }
}
