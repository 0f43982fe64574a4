//! Alembic `.abc` grooms for Unreal Engine (and Blender, Houdini, Maya): hair groups as
//! `ICurves` objects carrying Unreal's groom schema, written on the Ogawa container by this
//! crate ([`crate::abc_core`], [`crate::ogawa`]); no Alembic library is involved.
//!
//! Layout written (every curves object is a child of the archive's top object):
//!
//! ```text
//! /<group>            ICurves (AbcGeom_Curve_v2), linear, non-periodic: the render strands
//!   .geom/P              float32[3] vertex   positions, in centimetres (see below)
//!   .geom/nVertices      int32      uniform  points per curve
//!   .geom/curveBasisAndType uint8[4]         (linear, non-periodic, no basis)
//!   .geom/width          float32    vertex   strand diameter, centimetres
//!   .geom/.selfBnds      float64[6]          bounding box
//!   .geom/.arbGeomParams groom_* attributes (names, types and scopes in docs/FORMATS.md)
//! /<group>_guides     ICurves with groom_guide = 1: that group's simulation guides
//! ```
//!
//! **Units and axes.** Unreal measures in centimetres; its groom importer's default
//! conversion (rotation 90° about X, scale −1 on Y) takes a Y-up, right-handed file, which
//! is what Maya and Houdini write, into its Z-up, left-handed world. So positions and widths
//! are our metres × [`AbcOptions::units_per_metre`] (100 by default), axes unchanged: +Y up,
//! +Z forward (the face looks down +Z), right-handed. Blender's Alembic importer maps file
//! (x, y, z) to its (x, −z, y), in the file's centimetres.
//!
//! Colours in `groom_color` are **linear** RGB, one per strand. Strands with fewer than two
//! points are dropped (a curve needs two), with their attributes.
//!
//! The reader ([`parse_groups`]) reads the files this module writes and other static
//! grooms of the same shape: every `ICurves` object, grouped by `groom_group_id` (or one
//! group per object without it), guides told apart by `groom_guide`, the first time sample
//! of animated files.

use crate::abc_core::{self, meta_get, Object, Pod, Property, Value};
use crate::color::ColorSpace;
use crate::groom::{Groom, StrandColors};
use crate::usda::check_prim_name;
use crate::IoError;
use glam::Vec3;
use strandhead_geom::StrandSet;

/// One hair group of a groom: scalp hair, eyebrows, eyelashes, beard...
#[derive(Clone, Debug, PartialEq)]
pub struct GroomGroup {
    /// Group name (`groom_group_name`; `[A-Za-z_][A-Za-z0-9_]*`, also the object's name).
    pub name: String,
    /// The render strands with their per-strand colour, width and root UV.
    pub groom: Groom,
    /// Simulation guides of this group, written as a separate curves set flagged
    /// `groom_guide = 1`.
    pub guides: Option<StrandSet>,
}

/// Settings of the Alembic writer and reader.
#[derive(Clone, Debug, PartialEq)]
pub struct AbcOptions {
    /// File units per metre: 100 writes centimetres, Unreal's unit.
    pub units_per_metre: f32,
    /// Strand width (diameter, metres) written when a group has no per-strand widths.
    pub default_width: f32,
}

impl Default for AbcOptions {
    fn default() -> Self {
        Self { units_per_metre: 100.0, default_width: 7e-5 }
    }
}

/// The groom schema version written (`groom_version_major` / `_minor`): the version of
/// Unreal's "Alembic for Grooms" specification whose attributes this writer follows.
pub const GROOM_VERSION: (i16, i16) = (1, 4);

const CURVE_SCHEMA: &str = "AbcGeom_Curve_v2";

fn le<T: Copy, const N: usize>(v: &[T], f: impl Fn(T) -> [u8; N]) -> Vec<u8> {
    v.iter().flat_map(|&x| f(x)).collect()
}

/// A geometry parameter (an array property carrying Alembic's geomparam metadata).
fn geom_param(name: &str, scope: &str, pod: Pod, extent: u8, interp: &str, len: usize, bytes: Vec<u8>) -> Property {
    let interp = if interp.is_empty() { String::new() } else { format!(";interpretation={interp}") };
    let meta =
        format!("arrayExtent=1;geoScope={scope}{interp};isGeomParam=true;podExtent={extent};podName={}", pod.name());
    Property { name: name.into(), meta, value: Value::Array { pod, extent, len, bytes } }
}

fn strings(v: &[&str]) -> Vec<u8> {
    v.iter().flat_map(|s| s.bytes().chain([0])).collect()
}

/// Encodes groom groups as an Alembic archive; `name` labels errors.
pub fn encode_groups(groups: &[GroomGroup], opts: &AbcOptions, name: &str) -> Result<Vec<u8>, IoError> {
    if !(opts.units_per_metre.is_finite() && opts.units_per_metre > 0.0) {
        return Err(IoError::invalid(
            name,
            format!("units_per_metre {} is not a positive number", opts.units_per_metre),
        ));
    }
    if !(opts.default_width.is_finite() && opts.default_width >= 0.0) {
        return Err(IoError::invalid(name, format!("default width {} is not a finite width", opts.default_width)));
    }
    let mut top = Object { name: "ABC".into(), ..Default::default() };
    let mut next_id = 0i32;
    for (gi, g) in groups.iter().enumerate() {
        check_prim_name(&g.name, name)?;
        g.groom.validate(name)?;
        if groups[..gi].iter().any(|o| o.name == g.name) {
            return Err(IoError::invalid(name, format!("two hair groups are named {:?}", g.name)));
        }
        let kept = g.groom.filter(|i| g.groom.strands.strand_len(i) >= 2);
        let id = (gi as i32, g.name.as_str());
        top.children.push(curves_object(&g.name, id, &kept, false, &mut next_id, opts, name)?);
        if let Some(guides) = &g.guides {
            guides.check_finite().map_err(|e| IoError::invalid(name, format!("guides of {:?}: {e}", g.name)))?;
            let kept = Groom::new(guides.filter(|_, p| p.len() >= 2));
            let obj_name = format!("{}_guides", g.name);
            top.children.push(curves_object(&obj_name, id, &kept, true, &mut next_id, opts, name)?);
        }
    }
    let meta = format!("_ai_Application=strandhead {}", env!("CARGO_PKG_VERSION"));
    Ok(abc_core::encode_archive(&top, &meta))
}

/// One `ICurves` object for `groom` (strands of two or more points only) of the group
/// `(id, name)`.
fn curves_object(
    obj_name: &str,
    (group_id, group_name): (i32, &str),
    groom: &Groom,
    guide: bool,
    next_id: &mut i32,
    opts: &AbcOptions,
    file: &str,
) -> Result<Object, IoError> {
    let s = &groom.strands;
    let (n, np) = (s.num_strands(), s.num_points());
    if np > (u32::MAX / 12) as usize {
        return Err(IoError::invalid(file, format!("{np} points are more than one Alembic array holds")));
    }
    let k = opts.units_per_metre;
    let pts: Vec<f32> = s.points().iter().flat_map(|p| (*p * k).to_array()).collect();
    let counts: Vec<i32> = (0..n).map(|i| s.strand_len(i) as i32).collect();
    let strand_width: Vec<f32> = match &groom.widths {
        Some(w) => w.iter().map(|w| w * k).collect(),
        None => vec![opts.default_width * k; n],
    };
    let vertex_width: Vec<f32> = (0..n).flat_map(|i| std::iter::repeat_n(strand_width[i], s.strand_len(i))).collect();
    let (lo, hi) = s.bounds().map(|(a, b)| (a * k, b * k)).unwrap_or((Vec3::ZERO, Vec3::ZERO));
    let bounds: Vec<f64> = lo.to_array().into_iter().chain(hi.to_array()).map(f64::from).collect();
    let ids: Vec<i32> = (0..n as i32).map(|i| *next_id + i).collect();
    *next_id += n as i32;

    let mut arb = vec![
        geom_param("groom_version_major", "con", Pod::I16, 1, "", 1, GROOM_VERSION.0.to_le_bytes().to_vec()),
        geom_param("groom_version_minor", "con", Pod::I16, 1, "", 1, GROOM_VERSION.1.to_le_bytes().to_vec()),
        geom_param(
            "groom_tool",
            "con",
            Pod::Str,
            1,
            "",
            1,
            strings(&[&format!("strandhead {}", env!("CARGO_PKG_VERSION"))]),
        ),
        geom_param("groom_group_name", "con", Pod::Str, 1, "", 1, strings(&[group_name])),
        geom_param("groom_group_id", "uni", Pod::I32, 1, "", n, le(&vec![group_id; n], i32::to_le_bytes)),
        geom_param("groom_guide", "con", Pod::I16, 1, "", 1, i16::from(guide).to_le_bytes().to_vec()),
        geom_param("groom_id", "uni", Pod::I32, 1, "", n, le(&ids, i32::to_le_bytes)),
        geom_param("groom_width", "vtx", Pod::F32, 1, "", np, le(&vertex_width, f32::to_le_bytes)),
    ];
    if let Some(uv) = &groom.root_uv {
        let flat: Vec<f32> = uv.iter().flatten().copied().collect();
        arb.push(geom_param("groom_root_uv", "uni", Pod::F32, 2, "vector", n, le(&flat, f32::to_le_bytes)));
    }
    if let Some(c) = &groom.colors {
        let flat: Vec<f32> = c.to_space(ColorSpace::Linear).into_iter().flatten().collect();
        arb.push(geom_param("groom_color", "uni", Pod::F32, 3, "rgb", n, le(&flat, f32::to_le_bytes)));
    }
    let geom = vec![
        Property {
            name: "P".into(),
            meta: "geoScope=vtx;interpretation=point".into(),
            value: Value::Array { pod: Pod::F32, extent: 3, len: np, bytes: le(&pts, f32::to_le_bytes) },
        },
        Property {
            name: "nVertices".into(),
            meta: String::new(),
            value: Value::Array { pod: Pod::I32, extent: 1, len: n, bytes: le(&counts, i32::to_le_bytes) },
        },
        Property {
            name: "curveBasisAndType".into(),
            meta: String::new(),
            // kLinear, kNonPeriodic, kNoBasis, (basis repeated).
            value: Value::Scalar { pod: Pod::U8, extent: 4, bytes: vec![1, 0, 0, 0] },
        },
        geom_param("width", "vtx", Pod::F32, 1, "", np, le(&vertex_width, f32::to_le_bytes)),
        Property {
            name: ".selfBnds".into(),
            meta: "interpretation=box".into(),
            value: Value::Scalar { pod: Pod::F64, extent: 6, bytes: le(&bounds, f64::to_le_bytes) },
        },
        Property { name: ".arbGeomParams".into(), meta: String::new(), value: Value::Compound(arb) },
    ];
    Ok(Object {
        name: obj_name.into(),
        meta: format!("schema={CURVE_SCHEMA};schemaBaseType=AbcGeom_GeomBase_v1;schemaObjTitle={CURVE_SCHEMA}:.geom"),
        props: vec![Property {
            name: ".geom".into(),
            meta: format!("schema={CURVE_SCHEMA};schemaBaseType=AbcGeom_GeomBase_v1"),
            value: Value::Compound(geom),
        }],
        children: Vec::new(),
    })
}

/// A typed array as read, checked for its POD.
fn array_of<'p>(props: &'p [Property], key: &str) -> Option<(&'p Property, Pod, u8, usize, &'p [u8])> {
    props.iter().find(|p| p.name == key).and_then(|p| match &p.value {
        Value::Array { pod, extent, len, bytes } => Some((p, *pod, *extent, *len, bytes.as_slice())),
        _ => None,
    })
}

fn f32_values(b: &[u8]) -> Vec<f32> {
    b.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().expect("4"))).collect()
}

/// Integer values of any integer POD, widened.
fn int_values(pod: Pod, b: &[u8]) -> Option<Vec<i64>> {
    let w = pod.size();
    let f = |c: &[u8]| -> i64 {
        match pod {
            Pod::I8 => i64::from(c[0] as i8),
            Pod::U8 | Pod::Bool => i64::from(c[0]),
            Pod::I16 => i64::from(i16::from_le_bytes([c[0], c[1]])),
            Pod::U16 => i64::from(u16::from_le_bytes([c[0], c[1]])),
            Pod::I32 => i64::from(i32::from_le_bytes(c.try_into().expect("4"))),
            Pod::U32 => i64::from(u32::from_le_bytes(c.try_into().expect("4"))),
            _ => i64::from_le_bytes(c.try_into().expect("8")),
        }
    };
    matches!(pod, Pod::Bool | Pod::U8 | Pod::I8 | Pod::U16 | Pod::I16 | Pod::U32 | Pod::I32 | Pod::U64 | Pod::I64)
        .then(|| b.chunks_exact(w).map(f).collect())
}

/// One curves object as read.
struct ReadCurves {
    name: String,
    group_id: Option<i64>,
    group_name: Option<String>,
    guide: bool,
    groom: Groom,
}

fn read_curves(obj: &Object, opts: &AbcOptions, file: &str) -> Result<ReadCurves, IoError> {
    let bad = |m: String| IoError::format(file, crate::Location::File, format!("curves object {:?}: {m}", obj.name));
    let geom = obj.props.iter().find(|p| p.name == ".geom").and_then(|p| match &p.value {
        Value::Compound(c) => Some(c.as_slice()),
        _ => None,
    });
    let geom = geom.ok_or_else(|| bad("has no .geom compound".into()))?;
    let (_, ppod, pext, np, pbytes) = array_of(geom, "P").ok_or_else(|| bad("has no P array".into()))?;
    if ppod != Pod::F32 || pext != 3 {
        return Err(bad(format!("P is {}[{pext}], expected float32[3]", ppod.name())));
    }
    let (_, cpod, _, n, cbytes) = array_of(geom, "nVertices").ok_or_else(|| bad("has no nVertices array".into()))?;
    let counts = int_values(cpod, cbytes).ok_or_else(|| bad("nVertices is not an integer array".into()))?;
    if counts.iter().any(|&c| c < 0) || counts.iter().sum::<i64>() != np as i64 {
        return Err(bad(format!("nVertices adds up to {} but P has {np} points", counts.iter().sum::<i64>())));
    }
    let k = 1.0 / opts.units_per_metre;
    let pts: Vec<Vec3> = f32_values(pbytes).chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2]) * k).collect();
    let mut offsets = Vec::with_capacity(n + 1);
    offsets.push(0usize);
    for &c in &counts {
        offsets.push(offsets.last().expect("one") + c as usize);
    }
    let strands = StrandSet::from_parts(pts, offsets).map_err(|e| bad(e.to_string()))?;
    let arb: &[Property] = geom
        .iter()
        .find(|p| p.name == ".arbGeomParams")
        .and_then(|p| match &p.value {
            Value::Compound(c) => Some(c.as_slice()),
            _ => None,
        })
        .unwrap_or(&[]);
    let scope = |p: &Property| meta_get(&p.meta, "geoScope").unwrap_or("con").to_string();
    // Per-strand values from a uniform (one per curve) or vertex (first point's) array.
    let per_strand = |key: &str, ext: u8| -> Option<Vec<f32>> {
        let (p, pod, e, len, b) = array_of(arb, key).or_else(|| array_of(geom, key))?;
        let v = (pod == Pod::F32 && e == ext).then(|| f32_values(b))?;
        let e = usize::from(ext);
        match (scope(p).as_str(), len) {
            ("uni", l) if l == n => Some(v),
            ("vtx" | "var", l) if l == np => {
                Some((0..n).flat_map(|i| v[strands.range(i).start * e..][..e].to_vec()).collect())
            }
            ("con", 1) => Some((0..n).flat_map(|_| v[..e].to_vec()).collect()),
            _ => None,
        }
    };
    let width = per_strand("groom_width", 1).or_else(|| per_strand("width", 1));
    let widths = width.map(|w| w.into_iter().map(|x| x * k).collect());
    let root_uv = per_strand("groom_root_uv", 2).map(|v| v.chunks_exact(2).map(|c| [c[0], c[1]]).collect());
    let colors = per_strand("groom_color", 3).map(|v| StrandColors {
        rgb: v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        space: ColorSpace::Linear,
    });
    let groom = Groom { strands, colors, widths, root_uv };
    let first_int = |key: &str| {
        let (_, pod, _, _, b) = array_of(arb, key)?;
        int_values(pod, b)?.first().copied()
    };
    let group_name = array_of(arb, "groom_group_name").and_then(|(_, pod, _, _, b)| {
        (pod == Pod::Str).then(|| String::from_utf8_lossy(b.split(|&c| c == 0).next().unwrap_or(&[])).into_owned())
    });
    Ok(ReadCurves {
        name: obj.name.clone(),
        group_id: first_int("groom_group_id"),
        group_name,
        guide: first_int("groom_guide").is_some_and(|g| g != 0),
        groom,
    })
}

fn collect_curves<'o>(obj: &'o Object, out: &mut Vec<&'o Object>) {
    for c in &obj.children {
        if meta_get(&c.meta, "schema") == Some(CURVE_SCHEMA) {
            out.push(c);
        }
        collect_curves(c, out);
    }
}

/// Reads the hair groups of an Alembic groom; `name` labels errors. Curves objects with the
/// same `groom_group_id` are one group (render strands concatenated in file order); guide
/// curves become that group's `guides`.
pub fn parse_groups(bytes: &[u8], opts: &AbcOptions, name: &str) -> Result<Vec<GroomGroup>, IoError> {
    if !(opts.units_per_metre.is_finite() && opts.units_per_metre > 0.0) {
        return Err(IoError::invalid(
            name,
            format!("units_per_metre {} is not a positive number", opts.units_per_metre),
        ));
    }
    let (top, _) = abc_core::parse_archive(bytes, name)?;
    let mut objs = Vec::new();
    collect_curves(&top, &mut objs);
    let mut keys: Vec<String> = Vec::new();
    let mut groups: Vec<GroomGroup> = Vec::new();
    for o in objs {
        let c = read_curves(o, opts, name)?;
        let key = c.group_id.map_or_else(|| format!("object {}", c.name), |id| format!("id {id}"));
        let gi = match keys.iter().position(|k| *k == key) {
            Some(i) => i,
            None => {
                keys.push(key);
                let gname = c.group_name.clone().unwrap_or_else(|| c.name.trim_end_matches("_guides").to_string());
                groups.push(GroomGroup { name: gname, groom: Groom::new(StrandSet::new()), guides: None });
                groups.len() - 1
            }
        };
        let g = &mut groups[gi];
        if c.guide {
            g.guides.get_or_insert_with(StrandSet::new).extend(&c.groom.strands);
        } else {
            append_groom(&mut g.groom, c.groom);
        }
    }
    Ok(groups)
}

/// Appends `b` to `a`; an attribute survives only when both sides have it (or `a` is empty).
fn append_groom(a: &mut Groom, b: Groom) {
    if a.strands.num_strands() == 0 {
        *a = b;
        return;
    }
    fn join<T: Clone>(x: &mut Option<Vec<T>>, y: Option<Vec<T>>) {
        *x = match (x.take(), y) {
            (Some(mut x), Some(y)) => {
                x.extend(y);
                Some(x)
            }
            _ => None,
        };
    }
    a.strands.extend(&b.strands);
    join(&mut a.widths, b.widths);
    join(&mut a.root_uv, b.root_uv);
    let mut ca = a.colors.take().map(|c| c.to_space(ColorSpace::Linear));
    join(&mut ca, b.colors.map(|c| c.to_space(ColorSpace::Linear)));
    a.colors = ca.map(|rgb| StrandColors { rgb, space: ColorSpace::Linear });
}

/// All render strands of an Alembic groom as one [`Groom`] (groups concatenated, guides left
/// out), for converting to formats without groups.
pub fn parse_groom(bytes: &[u8], name: &str) -> Result<Groom, IoError> {
    let mut out = Groom::new(StrandSet::new());
    for g in parse_groups(bytes, &AbcOptions::default(), name)? {
        append_groom(&mut out, g.groom);
    }
    Ok(out)
}

/// One group named "hair" holding `groom`, encoded with default options.
pub fn encode_groom(groom: &Groom, opts: &AbcOptions, name: &str) -> Result<Vec<u8>, IoError> {
    encode_groups(&[GroomGroup { name: "hair".into(), groom: groom.clone(), guides: None }], opts, name)
}
