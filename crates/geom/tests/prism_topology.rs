//! Mesh invariants of the prismatization and quad strip: counts, closed consistent
//! 2-manifolds with positive volume for K ≥ 3, outward normals, layout bookkeeping.

use glam::Vec3;
use proptest::prelude::*;
use strandhead_geom::prism::{self, prismatize, prismatize_into, PrismConfig, Radius, StrandMesh};
use strandhead_geom::{quad_strip, StrandSet, TriMesh};

const CENTER: Vec3 = Vec3::new(0.0, 1.7, 0.0);

fn hair(strands: &[Vec<[f32; 3]>]) -> StrandSet {
    let mut s = StrandSet::new();
    for st in strands {
        s.push_strand_iter(st.iter().map(|&[x, y, z]| Vec3::new(x, y, z) * 0.01 + Vec3::new(0.0, 1.8, 0.0)));
    }
    s
}

fn strand_strategy(points: usize) -> impl Strategy<Value = Vec<[f32; 3]>> {
    // A random walk with steps of at least 0.5 cm so segments are clearly non-degenerate.
    prop::collection::vec(prop::array::uniform3(-1.0f32..1.0), points).prop_map(|steps| {
        let mut p = [0.0f32; 3];
        steps
            .iter()
            .map(|s| {
                let len = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt().max(1e-3);
                for c in 0..3 {
                    p[c] += s[c] / len * (0.5 + s[c].abs());
                }
                p
            })
            .collect()
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Every strand's prism (K ≥ 3) is a closed, consistently wound 2-manifold with
    /// positive signed volume, and the counts are P·K + 2 vertices, 2(P−1)K + 2K faces.
    #[test]
    fn prisms_are_closed_outward_manifolds(
        (p, strands) in (2usize..12).prop_flat_map(|p| (Just(p), prop::collection::vec(strand_strategy(p), 1..4))),
        sides in 3usize..9,
    ) {
        let set = hair(&strands);
        let cfg = PrismConfig { sides, center: CENTER };
        let mesh = prismatize(&set, Radius::Uniform(0.001), &cfg).unwrap();
        prop_assert_eq!(mesh.vertices_per_strand(), p * sides + 2);
        prop_assert_eq!(mesh.faces_per_strand(), 2 * (p - 1) * sides + 2 * sides);
        prop_assert_eq!(mesh.positions().len(), strands.len() * (p * sides + 2));
        prop_assert!(mesh.positions().iter().chain(mesh.normals()).all(|v| v.is_finite()));
        let whole = mesh.to_trimesh();
        prop_assert!(whole.is_closed_consistent());
        for s in 0..strands.len() {
            let base = (s * mesh.vertices_per_strand()) as u32;
            let faces = mesh.strand_faces(s).iter().map(|f| f.map(|i| i - base)).collect();
            let one = TriMesh::new(mesh.strand_positions(s).to_vec(), faces);
            prop_assert!(one.is_closed_consistent());
            // A K-gon prism of circumradius w around each segment: volume ≈ ½Kw² sin(2π/K)·length
            // (bends make it differ; the sign must not).
            prop_assert!(one.signed_volume() > 0.0, "strand {} volume {}", s, one.signed_volume());
        }
    }
}

#[test]
fn straight_prism_volume_and_normals_are_exact() {
    // A straight vertical strand: the prism is a right K-gon prism of circumradius w.
    let (p, k, w) = (11usize, 6usize, 0.002f32);
    let pts: Vec<Vec3> = (0..p).map(|j| Vec3::new(0.1, 1.8 - 0.01 * j as f32, 0.0)).collect();
    let cfg = PrismConfig { sides: k, center: CENTER };
    let mut mesh = StrandMesh::new();
    prismatize_into(&pts, p, Radius::Uniform(w), &cfg, &mut mesh).unwrap();
    let area = 0.5 * k as f64 * (w as f64).powi(2) * (std::f64::consts::TAU / k as f64).sin();
    let want = area * 0.1;
    let got = mesh.to_trimesh().signed_volume();
    assert!((got - want).abs() < 1e-3 * want, "{got} vs {want}");
    // Interior rings shade like a cylinder: the normal is the radial offset direction.
    for (j, pj) in pts.iter().enumerate().take(p - 1).skip(1) {
        for e in 0..k {
            let i = j * k + e;
            let radial = (mesh.positions()[i] - *pj).normalize();
            assert!(mesh.normals()[i].dot(radial) > 0.9999, "ring {j} side {e}");
        }
    }
    // Cap centres face along the strand, out of the prism.
    assert!(mesh.normals()[p * k].dot(Vec3::Y) > 0.9999);
    assert!(mesh.normals()[p * k + 1].dot(Vec3::NEG_Y) > 0.9999);
    // Bookkeeping.
    assert_eq!(mesh.strand_ids().iter().filter(|&&s| s == 0).count(), p * k + 2);
    assert_eq!(mesh.point_indices()[3 * k + 2], 3);
    assert_eq!(mesh.point_indices()[p * k], 0);
    assert_eq!(mesh.point_indices()[p * k + 1], (p - 1) as u32);
}

#[test]
fn ribbon_faces_away_from_the_centre() {
    let p = 5;
    let pts: Vec<Vec3> = (0..p).map(|j| Vec3::new(0.0, 1.8, 0.1 + 0.01 * j as f32)).collect();
    let cfg = PrismConfig { sides: 2, center: CENTER };
    let mut mesh = StrandMesh::new();
    prismatize_into(&pts, p, Radius::Uniform(0.001), &cfg, &mut mesh).unwrap();
    assert_eq!(mesh.positions().len(), 2 * p);
    assert_eq!(mesh.faces().len(), 2 * (p - 1));
    for (q, n) in mesh.positions().iter().zip(mesh.normals()) {
        // The ribbon lies across the radial direction and its normal points away from c.
        let radial = (*q - CENTER).normalize();
        assert!(n.dot(radial) > 0.5, "{n} vs {radial}");
    }
}

#[test]
fn topology_is_reused_and_rebuilt_when_the_layout_changes() {
    let pts: Vec<Vec3> = (0..8).map(|j| Vec3::new(0.05 * (j / 4) as f32, 1.8 - 0.01 * (j % 4) as f32, 0.1)).collect();
    let cfg = PrismConfig { sides: 4, center: CENTER };
    let mut mesh = StrandMesh::new();
    prismatize_into(&pts, 4, Radius::Uniform(0.001), &cfg, &mut mesh).unwrap();
    let first = mesh.clone();
    let moved: Vec<Vec3> = pts.iter().map(|p| *p + Vec3::X * 0.01).collect();
    // Moving points and centre together translates the whole mesh (the construction is
    // translation invariant).
    let moved_cfg = PrismConfig { center: CENTER + Vec3::X * 0.01, ..cfg };
    prismatize_into(&moved, 4, Radius::Uniform(0.001), &moved_cfg, &mut mesh).unwrap();
    assert_eq!(mesh.faces(), first.faces());
    assert!((mesh.positions()[0] - first.positions()[0] - Vec3::X * 0.01).length() < 1e-6);
    // Same points as 4 strands of 2: new layout, fresh topology.
    prismatize_into(&pts, 2, Radius::Uniform(0.001), &cfg, &mut mesh).unwrap();
    assert_eq!(mesh.num_strands(), 4);
    assert_eq!(mesh.faces().len(), 4 * prism::faces_per_strand(2, 4));
    assert!(mesh.to_trimesh().is_closed_consistent());
    assert_eq!(*mesh.strand_ids().last().unwrap(), 3);
}

#[test]
fn quad_strip_faces_the_camera() {
    let p = 6;
    let pts: Vec<Vec3> = (0..p).map(|j| Vec3::new(0.01 * j as f32, 1.8 - 0.02 * j as f32, 0.1)).collect();
    for view in [Vec3::NEG_Z, Vec3::new(0.5, -0.3, -0.8).normalize(), Vec3::X] {
        let mesh = quad_strip::quad_strip(&pts, p, Radius::Uniform(0.001), view).unwrap();
        assert_eq!(mesh.positions().len(), 2 * p);
        assert_eq!(mesh.faces().len(), 2 * (p - 1));
        for f in mesh.faces() {
            let [a, b, c] = f.map(|i| mesh.positions()[i as usize]);
            let n = (b - a).cross(c - a);
            assert!(n.dot(view) < 0.0, "face {f:?} faces away from the camera");
        }
        // Width 2w, perpendicular to the view ray.
        let off = mesh.positions()[0] - mesh.positions()[1];
        assert!((off.length() - 0.002).abs() < 1e-6 && off.dot(view).abs() < 1e-6);
    }
    assert!(quad_strip::quad_strip(&pts, p, Radius::Uniform(0.001), Vec3::ZERO).is_err());
}
