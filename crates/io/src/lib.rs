//! File formats of strandhead: USC-HairSalon `.data`, PLY, OBJ, USD `.usda` and Alembic
//! `.abc` (Unreal's groom schema), read and written, for strands (optionally with per-strand colour, width and root UV, see
//! [`Groom`]) and for triangle meshes (optionally with normals, vertex colours, vertex
//! attributes and face groups, see [`MeshExtras`]).
//!
//! This crate turns bytes into `strandhead_geom` types and back. It knows nothing about
//! heads, prompts, optimisation or rendering; it does not decide what to write, only how.
//!
//! Guarantees shared by every format:
//! - Readers never panic and never allocate more than a small multiple of the input's size:
//!   every count is checked against the bytes that remain before anything is reserved.
//!   Errors name the file and the byte offset, line, strand or point where the problem is.
//! - Every reader has an in-memory entry point (`<format>::parse_*(bytes, name)`) that does
//!   not touch the filesystem (the fuzz targets use these).
//! - Writers are deterministic (same input ⇒ same bytes; text formats use the
//!   round-trip-exact float format of [`fmt`]) and atomic (temp file in the destination's
//!   folder, then rename; see [`write_atomic`]).
//!
//! Which format carries what (details in each module and in `docs/FORMATS.md`):
//!
//! | | empty / 1-point strands | colour, width, root UV | meshes |
//! |---|---|---|---|
//! | `.data` | kept | no | no |
//! | `.ply` | kept (custom `strand` element) | yes | yes (normals, colours, attributes) |
//! | `.obj` | dropped | no | yes (normals, colours, groups) |
//! | `.usda` | dropped | yes | written beside hair ([`usda::encode_scene`]) |
//! | `.abc` | dropped | yes, plus hair groups and guides ([`alembic`]) | no |
//!
//! ```no_run
//! use strandhead_io::{read_strands, write_strands};
//! let hair = read_strands("strands00001.data")?;
//! write_strands("strands00001.usda", &hair)?;
//! # Ok::<(), strandhead_io::IoError>(())
//! ```

mod abc_core;
pub mod alembic;
mod atomic;
pub mod color;
pub mod data;
mod error;
pub mod fmt;
pub mod gltf;
mod groom;
mod mesh_data;
pub mod obj;
mod ogawa;
pub mod ply;
pub mod usd_looks;
pub mod usda;
pub mod usda_anim;

pub use alembic::{AbcOptions, GroomGroup};
pub use atomic::{read_file, write_atomic};
pub use color::{convert_rgb, linear_to_srgb, srgb_to_linear, ColorSpace};
pub use error::{IoError, Location};
pub use gltf::GltfMesh;
pub use groom::{Groom, StrandColors};
pub use mesh_data::{FaceGroups, MeshData, MeshExtras, VertexAttribute, VertexColors};
pub use usda::{UsdCurves, UsdMesh, UsdOptions};
pub use usda_anim::{write_curve_animation, AnimatedMesh, CurveAnimation};

use std::path::Path;
use strandhead_geom::{StrandSet, TriMesh};

/// A hair file format, chosen by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HairFormat {
    /// USC-HairSalon `.data`.
    Data,
    /// Binary little-endian `.ply`.
    Ply,
    /// Wavefront `.obj`.
    Obj,
    /// USD ASCII `.usda`.
    Usda,
    /// Alembic `.abc` (Ogawa), Unreal's groom schema.
    Abc,
}

/// Extensions accepted for strands, for error messages.
pub const STRAND_EXTENSIONS: &str = ".data, .ply, .obj, .usda, .abc";
/// Extensions accepted for meshes, for error messages.
pub const MESH_EXTENSIONS: &str = ".obj, .ply";

impl HairFormat {
    /// The format named by `path`'s extension (case-insensitive).
    pub fn from_path(path: &Path) -> Option<HairFormat> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        Some(match ext.as_str() {
            "data" => HairFormat::Data,
            "ply" => HairFormat::Ply,
            "obj" => HairFormat::Obj,
            "usda" => HairFormat::Usda,
            "abc" => HairFormat::Abc,
            _ => return None,
        })
    }

    /// True for the formats that hold triangle meshes (`.obj`, `.ply`).
    pub fn holds_meshes(self) -> bool {
        matches!(self, HairFormat::Obj | HairFormat::Ply)
    }

    fn for_strands(path: &Path, operation: &'static str) -> Result<HairFormat, IoError> {
        HairFormat::from_path(path).ok_or_else(|| IoError::UnknownExtension {
            path: path.to_path_buf(),
            operation,
            supported: STRAND_EXTENSIONS,
        })
    }

    fn for_meshes(path: &Path, operation: &'static str) -> Result<HairFormat, IoError> {
        HairFormat::from_path(path).filter(|f| f.holds_meshes()).ok_or_else(|| IoError::UnknownExtension {
            path: path.to_path_buf(),
            operation,
            supported: MESH_EXTENSIONS,
        })
    }
}

fn label(path: &Path) -> String {
    path.display().to_string()
}

/// Parses a groom from bytes in a given format; `name` labels errors.
/// `.data` and `.obj` carry no per-strand attributes, so those come back `None`.
pub fn parse_groom(bytes: &[u8], format: HairFormat, name: &str) -> Result<Groom, IoError> {
    match format {
        HairFormat::Data => data::parse(bytes, name).map(Groom::new),
        HairFormat::Ply => ply::parse_groom(bytes, name),
        HairFormat::Obj => obj::parse_strands(bytes, name).map(Groom::new),
        HairFormat::Usda => usda::parse_groom(bytes, name),
        HairFormat::Abc => alembic::parse_groom(bytes, name),
    }
}

/// Encodes a groom in a given format; `name` labels errors. `.data` and `.obj` drop the
/// per-strand attributes; `.obj`, `.usda` and `.abc` drop strands with fewer than two
/// points. `.abc` writes one hair group named "hair" with `opts.default_width`.
pub fn encode_groom(groom: &Groom, format: HairFormat, opts: &UsdOptions, name: &str) -> Result<Vec<u8>, IoError> {
    groom.validate(name)?;
    match format {
        HairFormat::Data => data::encode(&groom.strands, name),
        HairFormat::Ply => ply::encode_groom(groom, name),
        HairFormat::Obj => obj::encode_strands(&groom.strands, name),
        HairFormat::Usda => usda::encode_groom(groom, opts, name),
        HairFormat::Abc => {
            let abc = AbcOptions { default_width: opts.default_width, ..Default::default() };
            alembic::encode_groom(groom, &abc, name)
        }
    }
}

/// Reads strands (and any per-strand attributes the format carries) from `path`, choosing
/// the format by extension.
pub fn read_groom(path: impl AsRef<Path>) -> Result<Groom, IoError> {
    let path = path.as_ref();
    let format = HairFormat::for_strands(path, "reading strands")?;
    let bytes = read_file(path)?;
    parse_groom(&bytes, format, &label(path))
}

/// Reads strands from `path` (`.data`, `.ply`, `.obj`, `.usda`, `.abc`, by extension).
pub fn read_strands(path: impl AsRef<Path>) -> Result<StrandSet, IoError> {
    read_groom(path).map(|g| g.strands)
}

/// Writes a groom to `path` atomically, choosing the format by extension (see
/// [`encode_groom`] for what each format keeps). USD output uses `opts`.
pub fn write_groom_with(path: impl AsRef<Path>, groom: &Groom, opts: &UsdOptions) -> Result<(), IoError> {
    let path = path.as_ref();
    let format = HairFormat::for_strands(path, "writing strands")?;
    let bytes = encode_groom(groom, format, opts, &label(path))?;
    write_atomic(path, &bytes)
}

/// Writes a groom to `path` atomically with default USD options.
pub fn write_groom(path: impl AsRef<Path>, groom: &Groom) -> Result<(), IoError> {
    write_groom_with(path, groom, &UsdOptions::default())
}

/// Writes strands to `path` atomically (`.data`, `.ply`, `.obj`, `.usda`, `.abc`, by
/// extension).
pub fn write_strands(path: impl AsRef<Path>, strands: &StrandSet) -> Result<(), IoError> {
    let path = path.as_ref();
    let format = HairFormat::for_strands(path, "writing strands")?;
    let name = label(path);
    let bytes = match format {
        HairFormat::Data => data::encode(strands, &name)?,
        HairFormat::Ply => ply::encode_strands(strands, &name)?,
        HairFormat::Obj => obj::encode_strands(strands, &name)?,
        HairFormat::Usda => usda::encode_groom(&Groom::new(strands.clone()), &UsdOptions::default(), &name)?,
        HairFormat::Abc => alembic::encode_groom(&Groom::new(strands.clone()), &AbcOptions::default(), &name)?,
    };
    write_atomic(path, &bytes)
}

/// Writes a triangle mesh to `path` atomically (`.obj` or `.ply`, by extension), with
/// whatever extras that format can carry (see [`MeshExtras`]).
pub fn write_mesh(path: impl AsRef<Path>, mesh: &TriMesh, extras: &MeshExtras<'_>) -> Result<(), IoError> {
    let path = path.as_ref();
    let format = HairFormat::for_meshes(path, "writing a mesh")?;
    let name = label(path);
    let bytes = match format {
        HairFormat::Obj => obj::encode_mesh(mesh, extras, &name)?,
        _ => ply::encode_mesh(mesh, extras, &name)?,
    };
    write_atomic(path, &bytes)
}

/// Reads a triangle mesh from `path` (`.obj` or `.ply`, by extension).
pub fn read_mesh(path: impl AsRef<Path>) -> Result<MeshData, IoError> {
    let path = path.as_ref();
    let format = HairFormat::for_meshes(path, "reading a mesh")?;
    let bytes = read_file(path)?;
    match format {
        HairFormat::Obj => obj::parse_mesh(&bytes, &label(path)),
        _ => ply::parse_mesh(&bytes, &label(path)),
    }
}

/// Writes a USD stage with an optional head mesh and optional hair to `path` atomically
/// (the extension must be `.usda`).
pub fn write_usda_scene(
    path: impl AsRef<Path>,
    head: Option<&UsdMesh<'_>>,
    groom: Option<&Groom>,
    opts: &UsdOptions,
) -> Result<(), IoError> {
    let path = path.as_ref();
    if HairFormat::from_path(path) != Some(HairFormat::Usda) {
        return Err(IoError::UnknownExtension {
            path: path.to_path_buf(),
            operation: "writing a USD stage",
            supported: ".usda",
        });
    }
    let bytes = usda::encode_scene(head, groom, opts, &label(path))?;
    write_atomic(path, &bytes)
}

/// Writes hair groups (with their guides) to an Alembic `.abc` groom at `path` atomically.
pub fn write_abc_groups(path: impl AsRef<Path>, groups: &[GroomGroup], opts: &AbcOptions) -> Result<(), IoError> {
    let path = path.as_ref();
    if HairFormat::from_path(path) != Some(HairFormat::Abc) {
        return Err(IoError::UnknownExtension {
            path: path.to_path_buf(),
            operation: "writing an Alembic groom",
            supported: ".abc",
        });
    }
    let bytes = alembic::encode_groups(groups, opts, &label(path))?;
    write_atomic(path, &bytes)
}

/// Reads the hair groups of an Alembic `.abc` groom at `path`.
pub fn read_abc_groups(path: impl AsRef<Path>, opts: &AbcOptions) -> Result<Vec<GroomGroup>, IoError> {
    let path = path.as_ref();
    let bytes = read_file(path)?;
    alembic::parse_groups(&bytes, opts, &label(path))
}
