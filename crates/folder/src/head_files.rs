//! The head's files: head.obj (head + eyes, one group per region, sRGB vertex colours),
//! scalp.obj (the scalp with its UV chart as texture coordinates) and head.json (attributes,
//! decisions, target weights, scalp area, bounds, eye positions, landmarks).

use anyhow::{Context, Result};
use std::path::Path;
use strandhead_head::{Head, Region};
use strandhead_io::{ColorSpace, FaceGroups, MeshExtras, VertexColors};

const GROUPS: [&str; 7] = ["skin", "scalp", "face", "ears", "neck_cap", "eye_left", "eye_right"];

/// Writes head.obj (head + eyes, one group per region), scalp.obj and head.json into `dir`;
pub fn write_head_files(
    dir: &Path,
    prompt: &str,
    head: &Head,
    decisions: &[strandhead_spec::Decision],
    ignored: &[String],
) -> Result<()> {
    // Head + eyes in one OBJ, one group per region.
    let mut mesh = head.mesh.clone();
    let mut normals = head.normals.clone();
    let mut groups: Vec<u32> = (0..head.mesh.faces.len())
        .map(|f| {
            let r = head.mesh.faces[f].map(|v| head.regions[v as usize]);
            if f >= head.neck_cap_start {
                4
            } else if r.iter().all(|&x| x == Region::Scalp) {
                1
            } else if r.iter().all(|&x| x == Region::Face) {
                2
            } else if r.contains(&Region::Ear) {
                3
            } else {
                0
            }
        })
        .collect();
    let mut colors = vec![head.skin_srgb; head.mesh.positions.len()];
    for (k, eye) in head.eyes.iter().enumerate() {
        mesh.append(eye);
        normals.extend(eye.vertex_normals());
        colors.extend(std::iter::repeat_n([0.95, 0.95, 0.93], eye.positions.len()));
        groups.extend(std::iter::repeat_n(5 + k as u32, eye.faces.len()));
    }
    let names: Vec<String> = GROUPS.iter().map(|s| s.to_string()).collect();
    let extras = MeshExtras {
        normals: Some(&normals),
        colors: Some(VertexColors { rgb: &colors, space: ColorSpace::Srgb }),
        attributes: Vec::new(),
        face_groups: Some(FaceGroups { names: &names, face_group: &groups }),
    };
    strandhead_io::write_mesh(dir.join("head.obj"), &mesh, &extras).context("writing head.obj")?;
    strandhead_io::write_atomic(&dir.join("scalp.obj"), scalp_obj(head).as_bytes()).context("writing scalp.obj")?;
    let (lo, hi) = head.bounds();
    let json = serde_json::json!({
        "prompt": prompt,
        "attributes": head.spec,
        "decisions": decisions,
        "ignored": ignored,
        "target_weights": head.target_weights.iter().map(|(n, w)| serde_json::json!({"target": n, "weight": w})).collect::<Vec<_>>(),
        "skin_srgb": head.skin_srgb,
        "scalp_area_m2": head.scalp.area,
        "bbox": {"min": lo, "max": hi},
        "center": head.center(),
        "crown_to_chin_m": head.landmarks.head_height(),
        "eye_left": head.landmarks.eye_left,
        "eye_right": head.landmarks.eye_right,
        "landmarks": head.landmarks,
        "scalp_uv_chart": "disc of radius 0.5 about (0.5, 0.5); +u from the right ear to the left ear, +v from the nape to the forehead",
        "triangles": head.mesh.faces.len(),
        "scalp_triangles": head.scalp.mesh.faces.len(),
    });
    let text = serde_json::to_string_pretty(&json)? + "\n";
    strandhead_io::write_atomic(&dir.join("head.json"), text.as_bytes()).context("writing head.json")?;
    Ok(())
}

/// scalp.obj: the scalp with its chart as texture coordinates (`vt` = the scalp UV, the disc
/// of radius 0.5 about (0.5, 0.5)), so a density or colour map painted in that square lands
/// where the hair reads it; normals from the whole head.
fn scalp_obj(head: &Head) -> String {
    use std::fmt::Write;
    let s = &head.scalp;
    let mut out = String::with_capacity(s.mesh.positions.len() * 90 + s.mesh.faces.len() * 40);
    out.push_str("# strandhead scalp: metres, y up, +z forward; vt = scalp chart (u: right ear -> left ear, v: nape -> forehead)\n");
    for p in &s.mesh.positions {
        let _ = writeln!(out, "v {} {} {}", p.x, p.y, p.z);
    }
    for q in &s.uv {
        let _ = writeln!(out, "vt {} {}", q.x, q.y);
    }
    for n in &s.normals {
        let _ = writeln!(out, "vn {} {} {}", n.x, n.y, n.z);
    }
    out.push_str("g scalp\n");
    for f in &s.mesh.faces {
        let [a, b, c] = f.map(|i| i + 1);
        let _ = writeln!(out, "f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}");
    }
    out
}
