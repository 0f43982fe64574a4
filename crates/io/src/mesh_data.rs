//! Per-vertex and per-face extras that mesh formats carry besides positions and triangles:
//! [`MeshExtras`] (borrowed, for writers) and [`MeshData`] (owned, what readers return).

use crate::color::ColorSpace;
use crate::IoError;
use glam::Vec3;
use strandhead_geom::TriMesh;

/// Per-vertex colours with their colour space stated explicitly.
#[derive(Clone, Copy, Debug)]
pub struct VertexColors<'a> {
    /// One RGB triple in `[0, 1]` per vertex.
    pub rgb: &'a [[f32; 3]],
    /// How `rgb` is encoded. OBJ and PLY store sRGB (8-bit in PLY), USD stores linear.
    pub space: ColorSpace,
}

/// A named per-vertex float attribute (for example a strand id or a point index).
#[derive(Clone, Copy, Debug)]
pub struct VertexAttribute<'a> {
    /// Property name: ASCII letters, digits and `_`, not one of the standard names.
    pub name: &'a str,
    /// One value per vertex.
    pub values: &'a [f32],
}

/// Named face groups: `face_group[f]` indexes `names` (OBJ writes `g name` lines).
#[derive(Clone, Copy, Debug)]
pub struct FaceGroups<'a> {
    /// Group names (no whitespace).
    pub names: &'a [String],
    /// Group index of every face.
    pub face_group: &'a [u32],
}

/// Optional extras handed to mesh writers; `MeshExtras::default()` writes the bare mesh.
#[derive(Clone, Debug, Default)]
pub struct MeshExtras<'a> {
    /// Per-vertex normals (unit length).
    pub normals: Option<&'a [Vec3]>,
    /// Per-vertex colours.
    pub colors: Option<VertexColors<'a>>,
    /// Per-vertex float attributes (PLY only; OBJ has no place for them).
    pub attributes: Vec<VertexAttribute<'a>>,
    /// Face groups (OBJ only; PLY has no standard for them).
    pub face_groups: Option<FaceGroups<'a>>,
}

/// A mesh as read from a file, with whatever extras the file had.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshData {
    /// Positions and triangles (polygons are fan-triangulated).
    pub mesh: TriMesh,
    /// Per-vertex normals, when the file has them for every vertex.
    pub normals: Option<Vec<Vec3>>,
    /// Per-vertex sRGB colours in `[0, 1]`, when present.
    pub colors: Option<Vec<[f32; 3]>>,
    /// Other per-vertex scalar properties (PLY), in file order.
    pub attributes: Vec<(String, Vec<f32>)>,
    /// Face group names (OBJ `g`), in order of first use.
    pub group_names: Vec<String>,
    /// Group index of every triangle, when the file names groups.
    pub face_groups: Option<Vec<u32>>,
}

impl MeshData {
    /// A bare mesh.
    pub fn new(mesh: TriMesh) -> Self {
        Self { mesh, ..Default::default() }
    }

    /// Borrowed extras, to write this mesh back out.
    pub fn extras(&self) -> MeshExtras<'_> {
        MeshExtras {
            normals: self.normals.as_deref(),
            colors: self.colors.as_deref().map(|rgb| VertexColors { rgb, space: ColorSpace::Srgb }),
            attributes: self.attributes.iter().map(|(n, v)| VertexAttribute { name: n, values: v }).collect(),
            face_groups: self.face_groups.as_deref().map(|g| FaceGroups { names: &self.group_names, face_group: g }),
        }
    }
}

/// Checks extras against the mesh before writing; `file` names the output in errors.
pub(crate) fn validate(mesh: &TriMesh, extras: &MeshExtras<'_>, file: &str) -> Result<(), IoError> {
    let nv = mesh.positions.len();
    if let Some(i) = mesh.positions.iter().position(|p| !p.is_finite()) {
        return Err(IoError::invalid(file, format!("vertex {i} position is not finite")));
    }
    if let Some(f) = mesh.faces.iter().position(|f| f.iter().any(|&i| i as usize >= nv)) {
        return Err(IoError::invalid(file, format!("face {f} refers to a vertex past the {nv} vertices")));
    }
    if let Some(n) = extras.normals {
        if n.len() != nv {
            return Err(IoError::invalid(file, format!("{} normals for {nv} vertices", n.len())));
        }
        if let Some(i) = n.iter().position(|p| !p.is_finite()) {
            return Err(IoError::invalid(file, format!("normal of vertex {i} is not finite")));
        }
    }
    if let Some(c) = &extras.colors {
        if c.rgb.len() != nv {
            return Err(IoError::invalid(file, format!("{} colours for {nv} vertices", c.rgb.len())));
        }
        if let Some(i) = c.rgb.iter().position(|v| v.iter().any(|x| !x.is_finite())) {
            return Err(IoError::invalid(file, format!("colour of vertex {i} is not finite")));
        }
    }
    const RESERVED: [&str; 9] = ["x", "y", "z", "nx", "ny", "nz", "red", "green", "blue"];
    for (k, a) in extras.attributes.iter().enumerate() {
        let ok_name = !a.name.is_empty()
            && a.name.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_')
            && !RESERVED.contains(&a.name)
            && !extras.attributes[..k].iter().any(|b| b.name == a.name);
        if !ok_name {
            return Err(IoError::invalid(
                file,
                format!("attribute name {:?} is empty, reserved, repeated or not [A-Za-z0-9_]", a.name),
            ));
        }
        if a.values.len() != nv {
            return Err(IoError::invalid(
                file,
                format!("attribute {} has {} values for {nv} vertices", a.name, a.values.len()),
            ));
        }
    }
    if let Some(g) = &extras.face_groups {
        if g.face_group.len() != mesh.faces.len() {
            return Err(IoError::invalid(
                file,
                format!("{} face group entries for {} faces", g.face_group.len(), mesh.faces.len()),
            ));
        }
        if let Some(f) = g.face_group.iter().position(|&i| i as usize >= g.names.len()) {
            return Err(IoError::invalid(
                file,
                format!("face {f} names group {} of {}", g.face_group[f], g.names.len()),
            ));
        }
        if let Some(n) = g.names.iter().find(|n| n.is_empty() || n.chars().any(char::is_whitespace)) {
            return Err(IoError::invalid(file, format!("group name {n:?} is empty or has whitespace")));
        }
    }
    Ok(())
}
