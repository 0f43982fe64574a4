//! Validates our `.glb` output with the Khronos glTF validator (npm `gltf-validator`, run
//! with node from the global npm root).
//!
//! Runs when node can load `gltf-validator`; otherwise prints that it was skipped. Set
//! `STRANDHEAD_REQUIRE_GLTF=1` (CI does) to make a missing validator a failure instead.

use glam::Vec3;
use std::path::Path;
use std::process::Command;
use strandhead_geom::TriMesh;
use strandhead_io::gltf::{encode_glb, GltfMesh};
use strandhead_io::{ColorSpace, VertexColors};

fn npm_root() -> Option<String> {
    let o = Command::new("npm").args(["root", "-g"]).output().ok()?;
    let root = String::from_utf8(o.stdout).ok()?.trim().to_string();
    Path::new(&root).join("gltf-validator").exists().then_some(root)
}

/// A UV sphere of radius `r` around `c` (a stand-in head or eye).
fn sphere(c: Vec3, r: f32, rings: u32, segs: u32) -> TriMesh {
    let mut p = Vec::new();
    for i in 0..=rings {
        let th = std::f32::consts::PI * i as f32 / rings as f32;
        for j in 0..segs {
            let ph = std::f32::consts::TAU * j as f32 / segs as f32;
            p.push(c + r * Vec3::new(th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin()));
        }
    }
    let mut f = Vec::new();
    for i in 0..rings {
        for j in 0..segs {
            let a = i * segs + j;
            let b = i * segs + (j + 1) % segs;
            let (c2, d) = (a + segs, b + segs);
            if i > 0 {
                f.push([a, b, c2]);
            }
            if i + 1 < rings {
                f.push([b, d, c2]);
            }
        }
    }
    TriMesh::new(p, f)
}

#[test]
fn head_glb_passes_the_khronos_validator() {
    let Some(root) = npm_root() else {
        assert!(
            std::env::var("STRANDHEAD_REQUIRE_GLTF").map(|v| v != "1").unwrap_or(true),
            "STRANDHEAD_REQUIRE_GLTF=1 but the npm package gltf-validator is not installed (npm install -g gltf-validator)"
        );
        eprintln!("skipped: gltf-validator not installed (npm install -g gltf-validator to run this check)");
        return;
    };
    let head = sphere(Vec3::new(0.0, 1.65, 0.0), 0.1, 24, 32);
    let normals: Vec<Vec3> = head.positions.iter().map(|p| *p - Vec3::new(0.0, 1.65, 0.0)).collect();
    let colours: Vec<[f32; 3]> = head.positions.iter().map(|p| [0.8, 0.6 + 0.5 * (p.y - 1.65), 0.5]).collect();
    let eye = sphere(Vec3::new(0.03, 1.67, 0.08), 0.012, 8, 12);
    let meshes = [
        GltfMesh {
            name: "Head",
            mesh: &head,
            normals: Some(&normals),
            colors: Some(VertexColors { rgb: &colours, space: ColorSpace::Srgb }),
            base_srgb: [1.0; 3],
            roughness: 0.6,
        },
        GltfMesh { name: "EyeL", mesh: &eye, normals: None, colors: None, base_srgb: [0.9, 0.9, 0.88], roughness: 0.1 },
    ];
    let glb = encode_glb(&meshes, "strandhead test", "head.glb").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("head.glb");
    std::fs::write(&path, &glb).unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/gltf_validate.js");
    let out = Command::new("node").arg(&script).arg(&path).env("NODE_PATH", &root).output().unwrap();
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "glTF validator found errors:\n{text}");
    assert!(text.contains(" 0 errors"), "{text}");
    eprintln!("{}", text.trim());
}
