//! glTF 2.0 binary (`.glb`): triangle meshes (the head, the eyes) for web viewers and game
//! engines, one node and one material each.
//!
//! glTF's conventions are ours: metres, +Y up, +Z the front of the asset, right-handed, so
//! positions are written as they are. Per-vertex colours go to `COLOR_0` as **linear**
//! RGB floats (glTF's rule; sRGB input is converted) and multiply the material's base
//! colour, which is then white; without them the material carries the mesh's colour.
//! Normals are renormalised (glTF requires unit normals; a zero normal becomes +Y).
//!
//! Layout: 12-byte header (`glTF`, version 2, length), a JSON chunk padded with spaces and a
//! BIN chunk padded with zeros, both to 4 bytes; one buffer view per attribute and index
//! array. Deterministic: same meshes, same bytes.

use crate::color::{convert_rgb, ColorSpace};
use crate::mesh_data::VertexColors;
use crate::IoError;
use glam::Vec3;
use serde_json::{json, Value};
use strandhead_geom::TriMesh;

/// A mesh to put in the file.
#[derive(Clone, Debug)]
pub struct GltfMesh<'a> {
    /// Node, mesh and material name.
    pub name: &'a str,
    /// Positions (metres) and triangles.
    pub mesh: &'a TriMesh,
    /// Per-vertex normals.
    pub normals: Option<&'a [Vec3]>,
    /// Per-vertex colours (written as `COLOR_0`, linear).
    pub colors: Option<VertexColors<'a>>,
    /// The material's base colour, sRGB, used when there are no vertex colours.
    pub base_srgb: [f32; 3],
    /// The material's roughness (0 mirror, 1 matte).
    pub roughness: f32,
}

const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;

struct Builder {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Builder {
    /// Appends `bytes` as a buffer view and an accessor over it; returns the accessor index.
    fn push(&mut self, bytes: &[u8], target: u32, accessor: Value) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        self.views.push(json!({
            "buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len(), "target": target
        }));
        self.bin.extend_from_slice(bytes);
        let mut a = accessor;
        a["bufferView"] = json!(self.views.len() - 1);
        self.accessors.push(a);
        self.accessors.len() - 1
    }

    fn vec3s(&mut self, v: &[[f32; 3]], with_bounds: bool) -> usize {
        let bytes: Vec<u8> = v.iter().flatten().flat_map(|x| x.to_le_bytes()).collect();
        let mut a = json!({"componentType": FLOAT, "count": v.len(), "type": "VEC3"});
        if with_bounds {
            let lo = v.iter().fold([f32::INFINITY; 3], |m, p| [m[0].min(p[0]), m[1].min(p[1]), m[2].min(p[2])]);
            let hi = v.iter().fold([f32::NEG_INFINITY; 3], |m, p| [m[0].max(p[0]), m[1].max(p[1]), m[2].max(p[2])]);
            a["min"] = json!(lo);
            a["max"] = json!(hi);
        }
        self.push(&bytes, ARRAY_BUFFER, a)
    }
}

fn check(m: &GltfMesh, file: &str) -> Result<(), IoError> {
    let n = m.mesh.positions.len();
    let bad = |msg: String| Err(IoError::invalid(file, format!("mesh {:?}: {msg}", m.name)));
    if n == 0 || m.mesh.faces.is_empty() {
        return bad("has no vertices or no triangles".into());
    }
    if let Some(i) = m.mesh.positions.iter().position(|p| !p.is_finite()) {
        return bad(format!("vertex {i} is not finite"));
    }
    if let Some(f) = m.mesh.faces.iter().position(|f| f.iter().any(|&i| i as usize >= n)) {
        return bad(format!("triangle {f} uses a vertex past the {n} there are"));
    }
    if m.normals.is_some_and(|v| v.len() != n) {
        return bad(format!("has {} normals for {n} vertices", m.normals.map_or(0, |v| v.len())));
    }
    if let Some(c) = &m.colors {
        if c.rgb.len() != n {
            return bad(format!("has {} colours for {n} vertices", c.rgb.len()));
        }
        if c.rgb.iter().flatten().any(|x| !x.is_finite()) {
            return bad("has a colour that is not finite".into());
        }
    }
    if !m.base_srgb.iter().chain([&m.roughness]).all(|x| x.is_finite()) {
        return bad("material colour or roughness is not finite".into());
    }
    Ok(())
}

/// Encodes `meshes` as one `.glb` scene; `file` labels errors. `generator` goes to
/// `asset.generator`.
pub fn encode_glb(meshes: &[GltfMesh], generator: &str, file: &str) -> Result<Vec<u8>, IoError> {
    if meshes.is_empty() {
        return Err(IoError::invalid(file, "no meshes to write"));
    }
    let mut b = Builder { bin: Vec::new(), views: Vec::new(), accessors: Vec::new() };
    let (mut gl_meshes, mut materials, mut nodes) = (Vec::new(), Vec::new(), Vec::new());
    for (k, m) in meshes.iter().enumerate() {
        check(m, file)?;
        let pos: Vec<[f32; 3]> = m.mesh.positions.iter().map(|p| p.to_array()).collect();
        let mut attrs = json!({"POSITION": b.vec3s(&pos, true)});
        if let Some(nv) = m.normals {
            let unit: Vec<[f32; 3]> = nv.iter().map(|v| v.try_normalize().unwrap_or(Vec3::Y).to_array()).collect();
            attrs["NORMAL"] = json!(b.vec3s(&unit, false));
        }
        let base = match &m.colors {
            Some(c) => {
                let lin: Vec<[f32; 3]> = c
                    .rgb
                    .iter()
                    .map(|&v| convert_rgb(v, c.space, ColorSpace::Linear).map(|x| x.clamp(0.0, 1.0)))
                    .collect();
                attrs["COLOR_0"] = json!(b.vec3s(&lin, false));
                [1.0, 1.0, 1.0]
            }
            None => convert_rgb(m.base_srgb, ColorSpace::Srgb, ColorSpace::Linear).map(|x| x.clamp(0.0, 1.0)),
        };
        let idx: Vec<u8> = m.mesh.faces.iter().flatten().flat_map(|i| i.to_le_bytes()).collect();
        let count = m.mesh.faces.len() * 3;
        let indices = b.push(
            &idx,
            ELEMENT_ARRAY_BUFFER,
            json!({"componentType": UNSIGNED_INT, "count": count, "type": "SCALAR"}),
        );
        materials.push(json!({
            "name": m.name,
            "pbrMetallicRoughness": {
                "baseColorFactor": [base[0], base[1], base[2], 1.0],
                "metallicFactor": 0.0,
                "roughnessFactor": m.roughness.clamp(0.0, 1.0)
            }
        }));
        gl_meshes.push(json!({
            "name": m.name,
            "primitives": [{"attributes": attrs, "indices": indices, "material": k, "mode": 4}]
        }));
        nodes.push(json!({"name": m.name, "mesh": k}));
    }
    while !b.bin.len().is_multiple_of(4) {
        b.bin.push(0);
    }
    let doc = json!({
        "asset": {"version": "2.0", "generator": generator},
        "scene": 0,
        "scenes": [{"nodes": (0..nodes.len()).collect::<Vec<_>>()}],
        "nodes": nodes,
        "meshes": gl_meshes,
        "materials": materials,
        "accessors": b.accessors,
        "bufferViews": b.views,
        "buffers": [{"byteLength": b.bin.len()}]
    });
    let mut text = serde_json::to_vec(&doc).map_err(|e| IoError::invalid(file, e.to_string()))?;
    while !text.len().is_multiple_of(4) {
        text.push(b' ');
    }
    let total = 12 + 8 + text.len() + 8 + b.bin.len();
    let total32 = u32::try_from(total).map_err(|_| IoError::invalid(file, "more than 4 GiB of mesh data"))?;
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&total32.to_le_bytes());
    out.extend_from_slice(&(text.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&text);
    out.extend_from_slice(&(b.bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&b.bin);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri() -> TriMesh {
        TriMesh::new(vec![Vec3::ZERO, Vec3::X, Vec3::Y], vec![[0, 1, 2]])
    }

    #[test]
    fn chunks_are_aligned_and_the_json_describes_the_data() {
        let m = tri();
        let n = [Vec3::Z * 2.0, Vec3::Z, Vec3::ZERO];
        let c = [[0.5f32, 0.5, 0.5]; 3];
        let meshes = [GltfMesh {
            name: "Head",
            mesh: &m,
            normals: Some(&n),
            colors: Some(VertexColors { rgb: &c, space: ColorSpace::Srgb }),
            base_srgb: [1.0; 3],
            roughness: 0.6,
        }];
        let glb = encode_glb(&meshes, "test", "t.glb").unwrap();
        assert_eq!(&glb[..4], b"glTF");
        assert_eq!(u32::from_le_bytes(glb[8..12].try_into().unwrap()) as usize, glb.len());
        let jlen = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
        assert_eq!(jlen % 4, 0);
        let doc: Value = serde_json::from_slice(&glb[20..20 + jlen]).unwrap();
        assert_eq!(doc["accessors"][0]["max"], json!([1.0, 1.0, 0.0]));
        let bin = &glb[20 + jlen + 8..];
        // Normals are unit length, colours linear (sRGB 0.5 = linear 0.214).
        let f = |off: usize| f32::from_le_bytes(bin[off..off + 4].try_into().unwrap());
        let nv = doc["bufferViews"][1]["byteOffset"].as_u64().unwrap() as usize;
        assert_eq!((f(nv + 8), f(nv + 12 + 8), f(nv + 24 + 4)), (1.0, 1.0, 1.0));
        let cv = doc["bufferViews"][2]["byteOffset"].as_u64().unwrap() as usize;
        assert!((f(cv) - 0.214_041).abs() < 1e-5);
        assert_eq!(encode_glb(&meshes, "test", "t.glb").unwrap(), glb);
    }

    #[test]
    fn bad_meshes_are_refused_naming_file_and_mesh() {
        let mut m = tri();
        m.faces[0][2] = 3;
        let mesh =
            [GltfMesh { name: "Eye", mesh: &m, normals: None, colors: None, base_srgb: [1.0; 3], roughness: 0.5 }];
        let e = encode_glb(&mesh, "x", "o.glb").unwrap_err().to_string();
        assert!(e.contains("o.glb") && e.contains("\"Eye\"") && e.contains("triangle 0"), "{e}");
        assert!(encode_glb(&[], "x", "o.glb").is_err());
    }
}
