//! Wavefront OBJ: `l` polylines for strands, `v`/`vn`/`f` for meshes.
//!
//! **Written**: `v x y z` (or `v x y z r g b` with sRGB vertex colours in `[0, 1]`, the
//! extension MeshLab, Blender and Houdini read), `vn`, `g name` face groups, `f` triangles
//! (`f a//a b//b c//c` when normals are written), `l` polylines with 1-based indices.
//! Numbers use the crate's round-trip-exact format ([`crate::fmt`]).
//!
//! **Read**: `v` (3 to 7 numbers: 4 = with w, ignored; 6 or 7 = with colour), `vn`, `f` with
//! any of `a`, `a/t`, `a/t/n`, `a//n` corners and negative (relative) indices, polygons
//! fan-triangulated, `l` polylines, `g` groups. `vt`, `o`, `s`, `usemtl`, `mtllib` and
//! other statements are skipped. Indices must refer to vertices defined earlier in the file.
//!
//! **Cannot carry**: strands with fewer than two points (an `l` needs two), so they are
//! dropped on write and strand indices after them shift; per-strand attributes.

use crate::color::{convert_rgb, ColorSpace};
use crate::error::Location;
use crate::fmt::push_f32;
use crate::mesh_data::{validate, MeshData, MeshExtras};
use crate::IoError;
use glam::Vec3;
use std::fmt::Write;
use strandhead_geom::{StrandSet, TriMesh};

fn push_v(out: &mut String, tag: &str, v: &[f32]) {
    out.push_str(tag);
    for &x in v {
        out.push(' ');
        push_f32(out, x);
    }
    out.push('\n');
}

/// Encodes strands as OBJ `v` + `l` lines. Strands with fewer than two points are dropped
/// (OBJ cannot express them).
pub fn encode_strands(strands: &StrandSet, name: &str) -> Result<Vec<u8>, IoError> {
    strands.check_finite().map_err(|e| IoError::invalid(name, e.to_string()))?;
    let kept = strands.iter().filter(|s| s.len() >= 2).count();
    let mut out = String::with_capacity(40 * strands.num_points());
    out.push_str(&format!(
        "# strandhead strands: {kept} polylines ({} of {} strands had < 2 points and were dropped)\n",
        strands.num_strands() - kept,
        strands.num_strands()
    ));
    for s in strands.iter().filter(|s| s.len() >= 2) {
        for p in s {
            push_v(&mut out, "v", &p.to_array());
        }
    }
    let mut next = 1usize;
    for s in strands.iter().filter(|s| s.len() >= 2) {
        out.push('l');
        for k in 0..s.len() {
            let _ = write!(out, " {}", next + k);
        }
        out.push('\n');
        next += s.len();
    }
    Ok(out.into_bytes())
}

/// Encodes a mesh as OBJ, with optional normals, vertex colours and face groups
/// (vertex attributes have no place in OBJ and are ignored).
pub fn encode_mesh(mesh: &TriMesh, extras: &MeshExtras<'_>, name: &str) -> Result<Vec<u8>, IoError> {
    validate(mesh, extras, name)?;
    let mut out = String::with_capacity(40 * mesh.positions.len() + 30 * mesh.faces.len());
    out.push_str(&format!("# strandhead mesh: {} vertices, {} triangles\n", mesh.positions.len(), mesh.faces.len()));
    let colors =
        extras.colors.map(|c| c.rgb.iter().map(|&v| convert_rgb(v, c.space, ColorSpace::Srgb)).collect::<Vec<_>>());
    for (i, p) in mesh.positions.iter().enumerate() {
        match &colors {
            Some(c) => {
                let mut v = p.to_array().to_vec();
                v.extend_from_slice(&c[i]);
                push_v(&mut out, "v", &v);
            }
            None => push_v(&mut out, "v", &p.to_array()),
        }
    }
    if let Some(n) = extras.normals {
        for v in n {
            push_v(&mut out, "vn", &v.to_array());
        }
    }
    let mut group: Option<u32> = None;
    for (fi, f) in mesh.faces.iter().enumerate() {
        if let Some(g) = &extras.face_groups {
            let gi = g.face_group[fi];
            if group != Some(gi) {
                out.push_str("g ");
                out.push_str(&g.names[gi as usize]);
                out.push('\n');
                group = Some(gi);
            }
        }
        out.push('f');
        for &i in f {
            let i = i + 1;
            // `write!` into the String itself: no temporary allocation per corner.
            let _ = if extras.normals.is_some() { write!(out, " {i}//{i}") } else { write!(out, " {i}") };
        }
        out.push('\n');
    }
    Ok(out.into_bytes())
}

/// One `f` statement: its corners as (vertex, optional normal) indices, and its group.
struct Face {
    corners: Vec<(u32, Option<u32>)>,
    group: Option<u32>,
}

/// What one pass over an OBJ file collects.
#[derive(Default)]
struct ObjContent {
    positions: Vec<Vec3>,
    colors: Vec<[f32; 3]>,
    colors_on_all: bool,
    normals: Vec<Vec3>,
    faces: Vec<Face>,
    lines: Vec<Vec<u32>>,
    group_names: Vec<String>,
}

fn parse_content(bytes: &[u8], file: &str, want_faces: bool, want_lines: bool) -> Result<ObjContent, IoError> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let line = bytes[..e.valid_up_to()].iter().filter(|&&b| b == b'\n').count() + 1;
        IoError::format(file, Location::Line(line), "file is not UTF-8 text")
    })?;
    let mut c = ObjContent { colors_on_all: true, ..Default::default() };
    let mut group: Option<u32> = None;
    for (ln, raw) in text.lines().enumerate() {
        let line_no = ln + 1;
        let err = |m: String| IoError::format(file, Location::Line(line_no), m);
        let line = raw.split('#').next().unwrap_or("");
        let mut words = line.split_ascii_whitespace();
        let Some(tag) = words.next() else { continue };
        let num = |w: &str| -> Result<f32, IoError> {
            let v: f32 = w.parse().map_err(|_| err(format!("{w:?} is not a number")))?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(err(format!("value {w} is not finite")))
            }
        };
        // Resolves a 1-based or negative (relative) index against `count` items so far.
        let resolve = |w: &str, count: usize, what: &str| -> Result<u32, IoError> {
            let i: i64 = w.parse().map_err(|_| err(format!("{w:?} is not a {what} index")))?;
            let r = if i > 0 { i - 1 } else { count as i64 + i };
            if i == 0 || r < 0 || r >= count as i64 {
                return Err(err(format!("{what} index {i} is out of range (1..={count} so far)")));
            }
            Ok(r as u32)
        };
        match tag {
            "v" => {
                let vals: Vec<f32> = words.map(num).collect::<Result<_, _>>()?;
                if vals.len() < 3 || vals.len() > 7 {
                    return Err(err(format!("v needs 3 to 7 numbers, found {}", vals.len())));
                }
                c.positions.push(Vec3::new(vals[0], vals[1], vals[2]));
                if vals.len() >= 6 {
                    c.colors.push([vals[3], vals[4], vals[5]]);
                } else {
                    c.colors_on_all = false;
                }
            }
            "vn" if want_faces => {
                let vals: Vec<f32> = words.map(num).collect::<Result<_, _>>()?;
                if vals.len() != 3 {
                    return Err(err(format!("vn needs 3 numbers, found {}", vals.len())));
                }
                c.normals.push(Vec3::new(vals[0], vals[1], vals[2]));
            }
            "f" if want_faces => {
                let mut corners = Vec::new();
                for w in words {
                    let mut parts = w.split('/');
                    let v = resolve(parts.next().unwrap_or(""), c.positions.len(), "vertex")?;
                    let _texture = parts.next();
                    let n = match parts.next() {
                        Some(n) if !n.is_empty() => Some(resolve(n, c.normals.len(), "normal")?),
                        _ => None,
                    };
                    corners.push((v, n));
                }
                if corners.len() < 3 {
                    return Err(err(format!("face has {} corners (needs 3)", corners.len())));
                }
                c.faces.push(Face { corners, group });
            }
            "l" if want_lines => {
                let idx: Vec<u32> = words
                    .map(|w| resolve(w.split('/').next().unwrap_or(""), c.positions.len(), "vertex"))
                    .collect::<Result<_, _>>()?;
                if idx.len() < 2 {
                    return Err(err(format!("l has {} vertices (needs 2)", idx.len())));
                }
                c.lines.push(idx);
            }
            "g" if want_faces => {
                let name = words.collect::<Vec<_>>().join(" ");
                let name = if name.is_empty() { "default".to_string() } else { name };
                let gi = match c.group_names.iter().position(|n| *n == name) {
                    Some(i) => i,
                    None => {
                        c.group_names.push(name);
                        c.group_names.len() - 1
                    }
                };
                group = Some(gi as u32);
            }
            _ => {}
        }
    }
    Ok(c)
}

/// Parses strands from OBJ `l` lines (one strand per line, in file order).
pub fn parse_strands(bytes: &[u8], name: &str) -> Result<StrandSet, IoError> {
    let c = parse_content(bytes, name, false, true)?;
    let mut s = StrandSet::with_capacity(c.lines.len(), c.lines.iter().map(Vec::len).sum());
    for l in &c.lines {
        s.push_strand_iter(l.iter().map(|&i| c.positions[i as usize]));
    }
    Ok(s)
}

/// Parses a mesh from OBJ `v`/`vn`/`f`/`g` lines; polygons are fan-triangulated.
///
/// Normals are returned per vertex when every vertex gets exactly one normal through the
/// faces' `a//n` corners; colours when every `v` line has them.
pub fn parse_mesh(bytes: &[u8], name: &str) -> Result<MeshData, IoError> {
    let c = parse_content(bytes, name, true, false)?;
    let nv = c.positions.len();
    let mut faces = Vec::with_capacity(c.faces.len());
    let mut face_group = Vec::with_capacity(c.faces.len());
    let mut vertex_normal: Vec<Option<u32>> = vec![None; nv];
    let mut normals_ok = !c.normals.is_empty();
    let mut group_names = c.group_names.clone();
    let any_group = c.faces.iter().any(|f| f.group.is_some());
    let default_group = group_names.iter().position(|n| n == "default").unwrap_or(group_names.len()) as u32;
    for Face { corners, group: g } in &c.faces {
        for &(v, n) in corners {
            match (n, vertex_normal[v as usize]) {
                (None, _) => normals_ok = false,
                (Some(n), None) => vertex_normal[v as usize] = Some(n),
                (Some(n), Some(m)) if c.normals[n as usize] != c.normals[m as usize] => normals_ok = false,
                _ => {}
            }
        }
        for w in corners[1..].windows(2) {
            faces.push([corners[0].0, w[0].0, w[1].0]);
            face_group.push(g.unwrap_or(default_group));
        }
    }
    if any_group && face_group.iter().any(|&g| g as usize == group_names.len()) {
        group_names.push("default".into());
    }
    let mut out = MeshData::new(TriMesh::new(c.positions, faces));
    if normals_ok && vertex_normal.iter().all(Option::is_some) {
        out.normals = Some(vertex_normal.iter().map(|n| c.normals[n.unwrap() as usize]).collect());
    }
    if c.colors_on_all && nv > 0 {
        out.colors = Some(c.colors);
    }
    if any_group {
        out.group_names = group_names;
        out.face_groups = Some(face_group);
    }
    Ok(out)
}
