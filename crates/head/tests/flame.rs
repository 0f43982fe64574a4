//! FLAME `.npz` head models through the real path: the test writes a small synthetic model
//! (an ellipsoidal head with a neck opening, two eyeballs, a scalp mask and one shape
//! direction), reads it back with `Head::from_flame_npz` and checks the head it gives.

use glam::Vec3;
use std::path::Path;
use strandhead_head::flame::{FlameOptions, EYE_MIDPOINT};
use strandhead_head::npz::write_npz;
use strandhead_head::{BuildOptions, Head, HeadError};

/// A UV ellipsoid about `c` with radii `r`, outward-facing; rows below `open_from` rings are
/// left out (a neck opening) when given.
fn ellipsoid(c: Vec3, r: Vec3, rings: usize, segs: usize, open_from: Option<usize>) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let last_ring = open_from.unwrap_or(rings - 1);
    let mut pos = vec![c + Vec3::new(0.0, r.y, 0.0)];
    for i in 1..=last_ring {
        let th = std::f32::consts::PI * i as f32 / rings as f32;
        for j in 0..segs {
            let ph = 2.0 * std::f32::consts::PI * j as f32 / segs as f32;
            pos.push(c + Vec3::new(r.x * th.sin() * ph.cos(), r.y * th.cos(), r.z * th.sin() * ph.sin()));
        }
    }
    let ring = |i: usize, j: usize| (1 + (i - 1) * segs + j % segs) as u32;
    let mut f = Vec::new();
    for j in 0..segs {
        f.push([0, ring(1, j + 1), ring(1, j)]);
    }
    for i in 1..last_ring {
        for j in 0..segs {
            f.push([ring(i, j), ring(i, j + 1), ring(i + 1, j + 1)]);
            f.push([ring(i, j), ring(i + 1, j + 1), ring(i + 1, j)]);
        }
    }
    if open_from.is_none() {
        let bottom = pos.len() as u32;
        pos.push(c - Vec3::new(0.0, r.y, 0.0));
        for j in 0..segs {
            f.push([bottom, ring(last_ring, j), ring(last_ring, j + 1)]);
        }
    }
    (pos, f)
}

struct Model {
    verts: Vec<Vec3>,
    faces: Vec<[u32; 3]>,
    scalp: Vec<bool>,
}

/// Head (FLAME-like: centred near the origin, metres) + two eyeballs.
fn model() -> Model {
    let (mut verts, mut faces) = ellipsoid(Vec3::ZERO, Vec3::new(0.075, 0.11, 0.095), 40, 64, Some(34));
    let head_n = verts.len();
    for x in [0.033f32, -0.033] {
        let (v, f) = ellipsoid(Vec3::new(x, 0.035, 0.07), Vec3::splat(0.012), 8, 12, None);
        let off = verts.len() as u32;
        verts.extend(v);
        faces.extend(f.iter().map(|t| t.map(|i| i + off)));
    }
    // Hair on the top and the back: above a forehead line, and behind the ears higher up.
    let scalp = (0..verts.len())
        .map(|i| {
            let p = verts[i];
            i < head_n && (p.y > 0.06 || (p.z < -0.01 && p.y > -0.03))
        })
        .collect();
    Model { verts, faces, scalp }
}

fn le<T: Copy>(xs: &[T], f: impl Fn(T) -> Vec<u8>) -> Vec<u8> {
    xs.iter().flat_map(|&x| f(x)).collect()
}

/// Writes `m` with a shape direction that stretches y by 10 % per unit beta, and `betas`.
fn write_model(path: &Path, m: &Model, betas: Option<&[f32]>, with_scalp: bool) {
    let n = m.verts.len();
    let v: Vec<f64> = m.verts.iter().flat_map(|p| [p.x as f64, p.y as f64, p.z as f64]).collect();
    let f: Vec<i32> = m.faces.iter().flatten().map(|&i| i as i32).collect();
    // shapedirs (n, 3, 2): component 0 stretches y, component 1 is zero.
    let mut sd = vec![0f32; n * 3 * 2];
    for (i, p) in m.verts.iter().enumerate() {
        sd[(i * 3 + 1) * 2] = 0.1 * p.y;
    }
    let mut arrays = vec![
        ("v_template", "<f8", vec![n, 3], le(&v, |x| x.to_le_bytes().to_vec())),
        ("f", "<i4", vec![m.faces.len(), 3], le(&f, |x| x.to_le_bytes().to_vec())),
        ("shapedirs", "<f4", vec![n, 3, 2], le(&sd, |x| x.to_le_bytes().to_vec())),
    ];
    if with_scalp {
        arrays.push(("scalp_mask", "|b1", vec![n], m.scalp.iter().map(|&b| b as u8).collect()));
    }
    if let Some(b) = betas {
        arrays.push(("betas", "<f4", vec![b.len()], le(b, |x| x.to_le_bytes().to_vec())));
    }
    write_npz(path, &arrays).unwrap();
}

fn opts(betas: Option<Vec<f32>>) -> FlameOptions {
    FlameOptions { betas, build: BuildOptions::with_sdf_resolution(32), ..Default::default() }
}

#[test]
fn a_flame_model_becomes_a_head_with_its_own_scalp() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("flame.npz");
    let m = model();
    write_model(&path, &m, Some(&[1.0]), true);
    let h = Head::from_flame_npz(&path, &opts(None)).unwrap();
    assert!(h.mesh.is_closed_consistent() && h.mesh.signed_volume() > 0.0);
    assert_eq!(h.eyes.len(), 2);
    let mid = 0.5 * (h.landmarks.eye_left + h.landmarks.eye_right);
    assert!(mid.distance(EYE_MIDPOINT) < 1e-4, "eyes at {mid}, expected {EYE_MIDPOINT}");
    assert!(h.landmarks.eye_left.x > h.landmarks.eye_right.x);
    // The head was translated only: crown height = eye height + (crown − eye) of the model,
    // stretched by the beta (1.1 in y about the model's origin).
    let eye_y_model = 0.035 * 1.1;
    assert!((h.landmarks.crown.y - (EYE_MIDPOINT.y + 0.11 * 1.1 - eye_y_model)).abs() < 1e-3, "{}", h.landmarks.crown);
    // The scalp is the mask (all scalp vertices masked; area close to the masked faces').
    let shift = EYE_MIDPOINT - Vec3::new(0.0, eye_y_model, 0.07);
    let masked_area: f32 = m
        .faces
        .iter()
        .filter(|f| f.iter().all(|&v| m.scalp[v as usize]))
        .map(|f| {
            let [a, b, c] = f.map(|v| {
                let p = m.verts[v as usize];
                Vec3::new(p.x, p.y * 1.1, p.z)
            });
            0.5 * (b - a).cross(c - a).length()
        })
        .sum();
    assert!((h.scalp.area - masked_area).abs() < 0.02 * masked_area, "scalp {} vs mask {masked_area}", h.scalp.area);
    for p in &h.scalp.mesh.positions {
        let q = *p - shift;
        assert!(
            q.y > 0.06 * 1.1 - 1e-4 || (q.z < -0.01 + 1e-4 && q.y > -0.03 * 1.1 - 1e-4),
            "scalp vertex {q} unmasked"
        );
    }
    // The chart and the SDFs work on it.
    let root = h.scalp.locate(glam::Vec2::new(0.5, 0.5)).unwrap();
    assert!(root.position.y > h.landmarks.crown.y - 0.08);
    assert!(h.sdf.value(h.center()) < -0.03);
    let above = h.landmarks.crown + Vec3::Y * 0.01;
    assert!((h.sdf.value(above) - 0.01).abs() < 1.5e-3, "{}", h.sdf.value(above));
    assert!(h.face_volume.is_closed_consistent());
    assert!(h.regions.contains(&strandhead_head::Region::Face));

    // Betas from the options win over the file's.
    let flat = Head::from_flame_npz(&path, &opts(Some(vec![0.0]))).unwrap();
    let ratio = (h.landmarks.crown.y - mid.y) / (flat.landmarks.crown.y - mid.y);
    assert!((ratio - 1.1).abs() < 0.01, "crown above the eyes grew by {ratio}");
    // Deterministic.
    let again = Head::from_flame_npz(&path, &opts(None)).unwrap();
    assert_eq!(again.mesh, h.mesh);
    assert_eq!(again.sdf, h.sdf);
}

#[test]
fn bad_flame_models_are_errors_naming_file_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let m = model();
    let no_scalp = dir.path().join("noscalp.npz");
    write_model(&no_scalp, &m, None, false);
    let e = Head::from_flame_npz(&no_scalp, &opts(None)).unwrap_err().to_string();
    assert!(e.contains("noscalp.npz") && e.contains("scalp_mask"), "{e}");

    let path = dir.path().join("ok.npz");
    write_model(&path, &m, None, true);
    let e = Head::from_flame_npz(&path, &opts(Some(vec![0.1, 0.2, 0.3]))).unwrap_err().to_string();
    assert!(e.contains("ok.npz") && e.contains("3 betas") && e.contains("2 components"), "{e}");

    // v_template with the wrong width.
    let bad = dir.path().join("bad.npz");
    write_npz(&bad, &[("v_template", "<f4", vec![2, 2], vec![0; 16]), ("f", "<i4", vec![0, 3], vec![])]).unwrap();
    let e = Head::from_flame_npz(&bad, &opts(None)).unwrap_err().to_string();
    assert!(e.contains("bad.npz") && e.contains("'v_template'") && e.contains("(n, 3)"), "{e}");

    // Millimetres instead of metres.
    let mm = Model { verts: m.verts.iter().map(|p| *p * 1000.0).collect(), ..model() };
    let mm_path = dir.path().join("mm.npz");
    write_model(&mm_path, &mm, None, true);
    let e = Head::from_flame_npz(&mm_path, &opts(None)).unwrap_err().to_string();
    assert!(e.contains("mm.npz") && e.contains("metres"), "{e}");

    // Missing file.
    let e = Head::from_flame_npz(&dir.path().join("nope.npz"), &opts(None)).unwrap_err();
    assert!(matches!(e, HeadError::Io { .. }) && e.to_string().contains("nope.npz"));
}
