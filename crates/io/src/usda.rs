//! USD ASCII (`.usda`): hair as `BasisCurves`, optionally with a head `Mesh` in the same stage.
//!
//! Layout written (stage metadata `upAxis = "Y"`, `metersPerUnit = 1`, `defaultPrim`):
//!
//! ```text
//! def Xform "Avatar"                      (defaultPrim)
//!     def Mesh "Head"                     (optional) points, faceVertexCounts,
//!                                         faceVertexIndices, normals (vertex),
//!                                         primvars:displayColor (vertex, linear), extent
//!     def BasisCurves "Hair"              (one or more curves prims, see [`encode_stage`])
//!                                         type "linear", wrap "nonperiodic",
//!                                         curveVertexCounts, points, widths, extent,
//!                                         primvars:st (texCoord2f, uniform) = root UV,
//!                                         primvars:displayColor (color3f, uniform, linear)
//!     def Scope "Looks"                   (with UsdOptions::materials, the default)
//!         def Material "Skin", "Hair"     UsdPreviewSurface, bound by material:binding
//! ```
//!
//! Colours are written as **linear** RGB, as USD expects: callers state the space of their
//! values ([`crate::ColorSpace`]) and sRGB input is converted with [`crate::srgb_to_linear`].
//! Widths are diameters in metres; per-strand widths are written with `vertex`
//! interpolation (repeated along each strand, which every importer handles), a missing
//! width as one `constant` value ([`UsdOptions::default_width`]).
//!
//! **Cannot carry**: strands with fewer than two points (a linear curve needs two); they are
//! dropped, with their attributes, and later strand indices shift.
//!
//! The reader understands the files this module writes (and hand-edited files of the same
//! shape): it concatenates every `BasisCurves` prim's `curveVertexCounts` and `points`, and
//! reads `widths`, `primvars:st` and `primvars:displayColor` of the first curves prim when
//! their lengths match. It is not a general USD parser (no composition, references or
//! time samples).

use crate::color::{convert_rgb, ColorSpace};
use crate::error::Location;
use crate::fmt::push_f32;
use crate::groom::{Groom, StrandColors};
use crate::mesh_data::{validate, MeshExtras, VertexColors};
use crate::IoError;
use glam::Vec3;
use strandhead_geom::{StrandSet, TriMesh};

/// Settings for the USD writers.
#[derive(Clone, Debug, PartialEq)]
pub struct UsdOptions {
    /// Width (diameter, metres) written when the groom has no per-strand widths.
    pub default_width: f32,
    /// Name of the root `Xform` (the stage's `defaultPrim`).
    pub root_name: String,
    /// Write `UsdPreviewSurface` materials (skin, hair) bound to the head and the curves
    /// (see [`crate::usd_looks`]).
    pub materials: bool,
}

impl Default for UsdOptions {
    fn default() -> Self {
        // 70 µm: a typical human hair diameter.
        Self { default_width: 7e-5, root_name: "Avatar".into(), materials: true }
    }
}

/// A head (or any) mesh to put in the stage beside the hair.
#[derive(Clone, Debug)]
pub struct UsdMesh<'a> {
    /// Prim name (`[A-Za-z_][A-Za-z0-9_]*`).
    pub name: &'a str,
    /// Positions and triangles.
    pub mesh: &'a TriMesh,
    /// Per-vertex normals.
    pub normals: Option<&'a [Vec3]>,
    /// Per-vertex colours (converted to linear on write).
    pub colors: Option<VertexColors<'a>>,
}

/// A USD prim name is `[A-Za-z_][A-Za-z0-9_]*`; anything else would make the stage unreadable.
pub(crate) fn check_prim_name(n: &str, file: &str) -> Result<(), IoError> {
    let mut b = n.bytes();
    let ok = matches!(b.next(), Some(c) if c.is_ascii_alphabetic() || c == b'_')
        && b.all(|c| c.is_ascii_alphanumeric() || c == b'_');
    if ok {
        Ok(())
    } else {
        Err(IoError::invalid(file, format!("{n:?} is not a valid USD prim name")))
    }
}

/// Writes `[a, b, c]` arrays of scalars, eight per line so files diff and read well.
fn push_scalar_array<T: Copy>(out: &mut String, vals: &[T], mut push: impl FnMut(&mut String, T)) {
    out.push('[');
    for (i, &v) in vals.iter().enumerate() {
        if i > 0 {
            out.push_str(if i % 8 == 0 { ",\n            " } else { ", " });
        }
        push(out, v);
    }
    out.push(']');
}

fn push_tuple_array<const N: usize>(out: &mut String, vals: impl ExactSizeIterator<Item = [f32; N]>) {
    out.push('[');
    for (i, v) in vals.enumerate() {
        if i > 0 {
            out.push_str(if i % 4 == 0 { ",\n            " } else { ", " });
        }
        out.push('(');
        for (k, x) in v.iter().enumerate() {
            if k > 0 {
                out.push_str(", ");
            }
            push_f32(out, *x);
        }
        out.push(')');
    }
    out.push(']');
}

fn push_int(out: &mut String, v: u64) {
    out.push_str(&v.to_string());
}

/// Axis-aligned bounds `[min, max]` of `pts` (zeros when empty), as USD's `extent` wants them.
pub(crate) fn extent(pts: &[Vec3]) -> [Vec3; 2] {
    match pts.first() {
        Some(&f) => {
            let (lo, hi) = pts.iter().fold((f, f), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
            [lo, hi]
        }
        None => [Vec3::ZERO; 2],
    }
}

fn push_extent(out: &mut String, pts: &[Vec3]) {
    let [lo, hi] = extent(pts);
    out.push_str("        float3[] extent = ");
    push_tuple_array(out, [lo.to_array(), hi.to_array()].into_iter());
    out.push('\n');
}

fn push_mesh(out: &mut String, m: &UsdMesh<'_>, opts: &UsdOptions) {
    let mesh = m.mesh;
    if opts.materials {
        crate::usd_looks::push_bound_def(out, "Mesh", m.name, &opts.root_name, "Skin");
    } else {
        out.push_str(&format!("    def Mesh \"{}\"\n    {{\n", m.name));
    }
    push_extent(out, &mesh.positions);
    out.push_str("        int[] faceVertexCounts = ");
    push_scalar_array(out, &vec![3u64; mesh.faces.len()], push_int);
    out.push_str("\n        int[] faceVertexIndices = ");
    let idx: Vec<u64> = mesh.faces.iter().flatten().map(|&i| i as u64).collect();
    push_scalar_array(out, &idx, push_int);
    out.push('\n');
    if let Some(n) = m.normals {
        out.push_str("        normal3f[] normals = ");
        push_tuple_array(out, n.iter().map(|v| v.to_array()));
        out.push_str(" (\n            interpolation = \"vertex\"\n        )\n");
    }
    out.push_str("        point3f[] points = ");
    push_tuple_array(out, mesh.positions.iter().map(|v| v.to_array()));
    out.push('\n');
    if let Some(c) = &m.colors {
        out.push_str("        color3f[] primvars:displayColor = ");
        push_tuple_array(out, c.rgb.iter().map(|&v| convert_rgb(v, c.space, ColorSpace::Linear)));
        out.push_str(" (\n            interpolation = \"vertex\"\n        )\n");
    }
    out.push_str("        uniform token subdivisionScheme = \"none\"\n    }\n");
}

fn push_curves(out: &mut String, prim: &str, g: &Groom, opts: &UsdOptions) {
    let s = &g.strands;
    if opts.materials {
        crate::usd_looks::push_bound_def(out, "BasisCurves", prim, &opts.root_name, "Hair");
    } else {
        out.push_str(&format!("    def BasisCurves \"{prim}\"\n    {{\n"));
    }
    out.push_str("        uniform token type = \"linear\"\n        uniform token wrap = \"nonperiodic\"\n");
    push_extent(out, s.points());
    out.push_str("        int[] curveVertexCounts = ");
    let counts: Vec<u64> = s.iter().map(|p| p.len() as u64).collect();
    push_scalar_array(out, &counts, push_int);
    out.push_str("\n        point3f[] points = ");
    push_tuple_array(out, s.points().iter().map(|v| v.to_array()));
    out.push('\n');
    match &g.widths {
        Some(w) => {
            let per_vertex: Vec<f32> = s.iter().zip(w).flat_map(|(p, &w)| std::iter::repeat_n(w, p.len())).collect();
            out.push_str("        float[] widths = ");
            push_scalar_array(out, &per_vertex, push_f32);
            out.push_str(" (\n            interpolation = \"vertex\"\n        )\n");
        }
        None => {
            out.push_str("        float[] widths = [");
            push_f32(out, opts.default_width);
            out.push_str("] (\n            interpolation = \"constant\"\n        )\n");
        }
    }
    if let Some(uv) = &g.root_uv {
        out.push_str("        texCoord2f[] primvars:st = ");
        push_tuple_array(out, uv.iter().copied());
        out.push_str(" (\n            interpolation = \"uniform\"\n        )\n");
    }
    if let Some(c) = &g.colors {
        out.push_str("        color3f[] primvars:displayColor = ");
        push_tuple_array(out, c.to_space(ColorSpace::Linear).into_iter());
        out.push_str(" (\n            interpolation = \"uniform\"\n        )\n");
    }
    out.push_str("    }\n");
}

/// Encodes a stage with an optional head mesh and optional hair; `name` labels errors.
///
/// ```
/// use strandhead_io::{usda, Groom};
/// use strandhead_geom::StrandSet;
/// use glam::Vec3;
/// let mut s = StrandSet::new();
/// s.push_strand(&[Vec3::new(0.0, 1.7, 0.0), Vec3::new(0.0, 1.6, 0.05)]);
/// let text = usda::encode_scene(None, Some(&Groom::new(s)), &Default::default(), "hair.usda").unwrap();
/// let text = String::from_utf8(text).unwrap();
/// assert!(text.contains("upAxis = \"Y\"") && text.contains("int[] curveVertexCounts = [2]"));
/// ```
pub fn encode_scene(
    head: Option<&UsdMesh<'_>>,
    groom: Option<&Groom>,
    opts: &UsdOptions,
    name: &str,
) -> Result<Vec<u8>, IoError> {
    let curves: Vec<UsdCurves<'_>> = groom.map(|g| UsdCurves { name: "Hair", groom: g }).into_iter().collect();
    encode_stage(head, &curves, opts, name)
}

/// One `BasisCurves` prim of a stage written by [`encode_stage`].
#[derive(Clone, Copy, Debug)]
pub struct UsdCurves<'a> {
    /// Prim name (`[A-Za-z_][A-Za-z0-9_]*`, distinct from the others and the mesh's).
    pub name: &'a str,
    pub groom: &'a Groom,
}

/// Encodes a stage with an optional head mesh and any number of curves prims (several hair
/// groups, or guides beside a display subset of the dense hair), in the order given.
pub fn encode_stage(
    head: Option<&UsdMesh<'_>>,
    curves: &[UsdCurves<'_>],
    opts: &UsdOptions,
    name: &str,
) -> Result<Vec<u8>, IoError> {
    check_prim_name(&opts.root_name, name)?;
    if !(opts.default_width.is_finite() && opts.default_width >= 0.0) {
        return Err(IoError::invalid(name, "default width must be finite and non-negative"));
    }
    let mut names: Vec<&str> = head.map(|h| h.name).into_iter().collect();
    if opts.materials {
        // The materials live in a "Looks" scope beside the prims.
        names.push("Looks");
    }
    for c in curves {
        check_prim_name(c.name, name)?;
        if names.contains(&c.name) {
            return Err(IoError::invalid(name, format!("two prims are named {}", c.name)));
        }
        names.push(c.name);
    }
    let mut out = String::new();
    out.push_str(&format!(
        "#usda 1.0\n(\n    defaultPrim = \"{}\"\n    doc = \"strandhead avatar\"\n    metersPerUnit = 1\n    upAxis = \"Y\"\n)\n\n",
        opts.root_name
    ));
    out.push_str(&format!("def Xform \"{}\" (\n    kind = \"component\"\n)\n{{\n", opts.root_name));
    if let Some(h) = head {
        check_prim_name(h.name, name)?;
        let extras = MeshExtras { normals: h.normals, colors: h.colors, ..Default::default() };
        validate(h.mesh, &extras, name)?;
        push_mesh(&mut out, h, opts);
    }
    let mut hair_mean = None;
    for (k, c) in curves.iter().enumerate() {
        let g = c.groom;
        g.validate(name)?;
        let kept = g.filter(|i| g.strands.strand_len(i) >= 2);
        if head.is_some() || k > 0 {
            out.push('\n');
        }
        push_curves(&mut out, c.name, &kept, opts);
        // The hair material's colour: the first prim that carries colours (the scalp hair).
        if hair_mean.is_none() {
            hair_mean = kept.colors.as_ref().and_then(|c| crate::usd_looks::mean(&c.to_space(ColorSpace::Linear)));
        }
    }
    if opts.materials {
        use crate::usd_looks::{mean, push_looks};
        let lin = |c: &crate::VertexColors| -> Vec<[f32; 3]> {
            c.rgb.iter().map(|&v| convert_rgb(v, c.space, ColorSpace::Linear)).collect()
        };
        // Without colours: a mid skin tone and dark brown hair (linear).
        let skin = head.map(|h| h.colors.as_ref().and_then(|c| mean(&lin(c))).unwrap_or([0.6, 0.38, 0.28]));
        let hair = (!curves.is_empty()).then(|| hair_mean.unwrap_or([0.033, 0.013, 0.006]));
        push_looks(&mut out, &opts.root_name, skin, hair);
    }
    out.push_str("}\n");
    Ok(out.into_bytes())
}

/// Encodes a groom alone (see [`encode_scene`]).
pub fn encode_groom(groom: &Groom, opts: &UsdOptions, name: &str) -> Result<Vec<u8>, IoError> {
    encode_scene(None, Some(groom), opts, name)
}

fn line_of(text: &str, byte: usize) -> usize {
    text.as_bytes()[..byte.min(text.len())].iter().filter(|&&b| b == b'\n').count() + 1
}

/// Finds `attr = [ ... ]` inside `block` (which starts at `base` in the file): returns the
/// text between the brackets, its byte offset in the file, and the `interpolation` given in
/// the metadata after it, if any.
fn find_array<'a>(block: &'a str, base: usize, attr: &str) -> Option<(&'a str, usize, Option<&'a str>)> {
    let mut from = 0;
    while let Some(k) = block[from..].find(attr) {
        let start = from + k;
        from = start + attr.len();
        let before_ok = start == 0 || block.as_bytes()[start - 1].is_ascii_whitespace();
        let rest = &block[from..];
        let trimmed = rest.trim_start();
        if !before_ok || !trimmed.starts_with('=') {
            continue;
        }
        let after_eq = trimmed[1..].trim_start();
        if !after_eq.starts_with('[') {
            continue;
        }
        let open = block.len() - after_eq.len();
        let close = open + block[open..].find(']')?;
        let inner = &block[open + 1..close];
        let tail = block[close + 1..].trim_start();
        let interp = if tail.starts_with('(') {
            let meta = &tail[..tail.find(')').unwrap_or(tail.len())];
            meta.find("interpolation").and_then(|i| {
                let m = &meta[i..];
                let q1 = m.find('"')?;
                let q2 = q1 + 1 + m[q1 + 1..].find('"')?;
                Some(&m[q1 + 1..q2])
            })
        } else {
            None
        };
        return Some((inner, base + open + 1, interp));
    }
    None
}

fn numbers(inner: &str, file: &str, text: &str, at: usize, what: &str) -> Result<Vec<f32>, IoError> {
    let mut out = Vec::new();
    for tok in inner.split(|c: char| c == ',' || c == '(' || c == ')' || c.is_ascii_whitespace()) {
        if tok.is_empty() {
            continue;
        }
        let v: f32 = tok.parse().map_err(|_| {
            IoError::format(file, Location::Line(line_of(text, at)), format!("{what}: {tok:?} is not a number"))
        })?;
        if !v.is_finite() {
            return Err(IoError::format(
                file,
                Location::Line(line_of(text, at)),
                format!("{what}: {tok} is not finite"),
            ));
        }
        out.push(v);
    }
    Ok(out)
}

/// Reads strands and per-strand attributes from `.usda` text written by this module.
pub fn parse_groom(bytes: &[u8], name: &str) -> Result<Groom, IoError> {
    let text =
        std::str::from_utf8(bytes).map_err(|_| IoError::format(name, Location::File, "file is not UTF-8 text"))?;
    if !text.starts_with("#usda") {
        return Err(IoError::format(name, Location::Line(1), "not a USD ASCII file (must start with #usda)"));
    }
    let mut points: Vec<Vec3> = Vec::new();
    let mut offsets = vec![0usize];
    let mut first_attrs: Option<(usize, usize, usize)> = None; // (block start, block end, strand count)
    let mut from = 0;
    while let Some(k) = text[from..].find("def BasisCurves") {
        let start = from + k;
        let open = start
            + text[start..].find('{').ok_or_else(|| {
                IoError::format(name, Location::Line(line_of(text, start)), "BasisCurves prim without a body")
            })?;
        // Match braces to find the end of this prim.
        let mut depth = 0i64;
        let mut end = None;
        for (i, ch) in text[open..].char_indices() {
            match ch {
                '{' => depth += 1,
                '}' => {
                    depth -= 1;
                    if depth == 0 {
                        end = Some(open + i);
                        break;
                    }
                }
                _ => {}
            }
        }
        let end = end.ok_or_else(|| {
            IoError::format(name, Location::Line(line_of(text, start)), "BasisCurves prim is not closed")
        })?;
        let block = &text[open..end];
        let line = Location::Line(line_of(text, start));
        let (ci, cat, _) = find_array(block, open, "curveVertexCounts")
            .ok_or_else(|| IoError::format(name, line.clone(), "BasisCurves without curveVertexCounts"))?;
        let (pi, pat, _) = find_array(block, open, "points")
            .ok_or_else(|| IoError::format(name, line.clone(), "BasisCurves without points"))?;
        let counts = numbers(ci, name, text, cat, "curveVertexCounts")?;
        let pts = numbers(pi, name, text, pat, "points")?;
        if !pts.len().is_multiple_of(3) {
            return Err(IoError::format(name, Location::Line(line_of(text, pat)), "points are not (x, y, z) triples"));
        }
        let n_pts = pts.len() / 3;
        let mut total = 0usize;
        for (i, &c) in counts.iter().enumerate() {
            if !(c >= 0.0 && c.fract() == 0.0 && total as f64 + c as f64 <= n_pts as f64) {
                return Err(IoError::format(
                    name,
                    Location::Line(line_of(text, cat)),
                    format!("curve {i}: vertex count {c} is negative or runs past the {n_pts} points"),
                ));
            }
            total += c as usize;
            offsets.push(points.len() + total);
        }
        if total != n_pts {
            return Err(IoError::format(
                name,
                Location::Line(line_of(text, cat)),
                format!("curveVertexCounts add up to {total} but there are {n_pts} points"),
            ));
        }
        if first_attrs.is_none() {
            first_attrs = Some((open, end, counts.len()));
        }
        points.extend(pts.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])));
        from = end;
    }
    if first_attrs.is_none() {
        return Err(IoError::format(name, Location::File, "no BasisCurves prim"));
    }
    let strands =
        StrandSet::from_parts(points, offsets).map_err(|e| IoError::format(name, Location::File, e.to_string()))?;
    let mut g = Groom::new(strands);
    // Attributes only when there is a single curves prim, so they line up with the strands.
    let Some((open, end, n)) = first_attrs.filter(|a| a.2 == g.strands.num_strands()) else { return Ok(g) };
    let block = &text[open..end];
    if let Some((inner, at, interp)) = find_array(block, open, "widths") {
        let w = numbers(inner, name, text, at, "widths")?;
        g.widths = match interp {
            Some("uniform") if w.len() == n => Some(w),
            // Per-vertex widths come back as each strand's root width.
            Some("vertex") | Some("varying") if w.len() == g.strands.num_points() => {
                (0..n).map(|i| w.get(g.strands.offsets()[i]).copied()).collect()
            }
            _ => None,
        };
    }
    if let Some((inner, at, Some("uniform"))) = find_array(block, open, "primvars:st") {
        let v = numbers(inner, name, text, at, "primvars:st")?;
        if v.len() == 2 * n {
            g.root_uv = Some(v.chunks_exact(2).map(|c| [c[0], c[1]]).collect());
        }
    }
    if let Some((inner, at, Some("uniform"))) = find_array(block, open, "primvars:displayColor") {
        let v = numbers(inner, name, text, at, "primvars:displayColor")?;
        if v.len() == 3 * n {
            g.colors = Some(StrandColors {
                rgb: v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
                space: ColorSpace::Linear,
            });
        }
    }
    Ok(g)
}

/// Reads strands from `.usda` text written by this module.
pub fn parse_strands(bytes: &[u8], name: &str) -> Result<StrandSet, IoError> {
    parse_groom(bytes, name).map(|g| g.strands)
}
