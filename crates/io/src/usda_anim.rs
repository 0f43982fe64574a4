//! Animated USD ASCII (`.usda`): hair as one `BasisCurves` prim whose `points` carry one
//! time sample per frame, and optionally a head `Mesh` under an `Xform` whose
//! `xformOp:transform` carries the head's rigid motion, so the stage plays in usdview and
//! imports into Blender as an animation.
//!
//! Layout written (stage metadata `upAxis = "Y"`, `metersPerUnit = 1`, `defaultPrim`,
//! `startTimeCode = 0`, `endTimeCode = frames − 1`, `timeCodesPerSecond = framesPerSecond = fps`):
//!
//! ```text
//! def Xform "Avatar"                       (defaultPrim)
//!     def Xform "Head"                     (optional) xformOp:transform.timeSamples
//!         def Mesh "Mesh"                  points (head rest frame), faceVertexCounts,
//!                                          faceVertexIndices, normals, displayColor
//!     def BasisCurves "Hair"               type "linear", curveVertexCounts,
//!                                          points.timeSamples, extent.timeSamples,
//!                                          widths (constant), displayColor (uniform, linear)
//! ```
//!
//! Coordinates are written with 6 decimals (1 µm), which keeps a 1000-strand, 100-point,
//! 48-frame file near 150 MB instead of the ~230 MB of round-trip-exact floats; the output
//! is still byte-deterministic. Matrices follow USD's row-vector convention (translation
//! in the last row). Strands with fewer than two points cannot be a linear curve and are
//! refused (the caller filters them, so strand indices are its decision).

use crate::color::ColorSpace;
use crate::groom::StrandColors;
use crate::IoError;
use glam::{Mat4, Vec3};
use std::fmt::Write;
use strandhead_geom::{StrandSet, TriMesh};

/// A static mesh moved rigidly by one transform per frame.
#[derive(Clone, Debug)]
pub struct AnimatedMesh<'a> {
    /// Positions in the mesh's own (rest) frame.
    pub mesh: &'a TriMesh,
    pub normals: Option<&'a [Vec3]>,
    /// One sRGB colour for the whole mesh.
    pub color_srgb: Option<[f32; 3]>,
    /// Rest frame → world, one per frame (column-vector convention, as glam).
    pub transforms: &'a [Mat4],
}

/// Animated hair (and optionally a moving head) for [`encode_curve_animation`].
#[derive(Clone, Debug)]
pub struct CurveAnimation<'a> {
    /// Strand structure and the first frame's points. Every strand needs ≥ 2 points.
    pub strands: &'a StrandSet,
    /// Points of every frame (each `strands.num_points()` long), world frame, metres.
    pub frames: &'a [Vec<Vec3>],
    /// Frames per second (time codes per second).
    pub fps: f32,
    /// Curve width (diameter, metres), constant.
    pub width: f32,
    /// Per-strand colours, written as linear RGB.
    pub colors: Option<&'a StrandColors>,
    /// Root prim name (the stage's `defaultPrim`).
    pub root_name: &'a str,
    pub head: Option<AnimatedMesh<'a>>,
}

fn f6(out: &mut String, v: f32) {
    // `{:.6}` of a tiny negative number prints "-0.000000"; write it as 0.
    let r = (v as f64 * 1e6).round() / 1e6;
    let r = if r == 0.0 { 0.0 } else { r };
    let _ = write!(out, "{r:.6}");
    // Trim trailing zeros (and a bare point) so small values stay short.
    while out.ends_with('0') {
        out.pop();
    }
    if out.ends_with('.') {
        out.pop();
    }
}

fn push_vec3s(out: &mut String, pts: &[Vec3], indent: &str) {
    out.push('[');
    for (i, p) in pts.iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
            if i % 4 == 0 {
                out.push('\n');
                out.push_str(indent);
            }
        }
        out.push('(');
        f6(out, p.x);
        out.push_str(", ");
        f6(out, p.y);
        out.push_str(", ");
        f6(out, p.z);
        out.push(')');
    }
    out.push(']');
}

fn push_ints(out: &mut String, vals: impl Iterator<Item = usize>, indent: &str) {
    out.push('[');
    for (i, v) in vals.enumerate() {
        if i > 0 {
            out.push_str(", ");
            if i % 16 == 0 {
                out.push('\n');
                out.push_str(indent);
            }
        }
        let _ = write!(out, "{v}");
    }
    out.push(']');
}

/// Encodes an animated stage (see the module docs); `name` labels errors.
///
/// ```
/// use glam::Vec3;
/// use strandhead_geom::StrandSet;
/// use strandhead_io::usda_anim::{encode_curve_animation, CurveAnimation};
/// let mut s = StrandSet::new();
/// s.push_strand(&[Vec3::new(0.0, 1.7, 0.0), Vec3::new(0.0, 1.6, 0.05)]);
/// let frames = vec![s.points().to_vec(), vec![Vec3::new(0.0, 1.7, 0.0), Vec3::new(0.01, 1.6, 0.05)]];
/// let anim = CurveAnimation { strands: &s, frames: &frames, fps: 24.0, width: 1e-4, colors: None, root_name: "Avatar", head: None };
/// let text = String::from_utf8(encode_curve_animation(&anim, "anim.usda").unwrap()).unwrap();
/// assert!(text.contains("points.timeSamples") && text.contains("1: [(0, 1.7, 0), (0.01, 1.6, 0.05)]"));
/// ```
pub fn encode_curve_animation(a: &CurveAnimation<'_>, name: &str) -> Result<Vec<u8>, IoError> {
    crate::usda::check_prim_name(a.root_name, name)?;
    let s = a.strands;
    let np = s.num_points();
    if a.frames.is_empty() {
        return Err(IoError::invalid(name, "an animation needs at least one frame"));
    }
    if !(a.fps.is_finite() && a.fps > 0.0) {
        return Err(IoError::invalid(name, format!("fps {} must be positive", a.fps)));
    }
    if !(a.width.is_finite() && a.width > 0.0) {
        return Err(IoError::invalid(name, format!("width {} must be positive", a.width)));
    }
    if let Some(i) = (0..s.num_strands()).find(|&i| s.strand_len(i) < 2) {
        return Err(IoError::invalid(name, format!("strand {i} has fewer than 2 points (not a linear curve)")));
    }
    for (f, pts) in a.frames.iter().enumerate() {
        if pts.len() != np {
            return Err(IoError::invalid(name, format!("frame {f} has {} points, the strands {np}", pts.len())));
        }
        if let Some(i) = pts.iter().position(|p| !p.is_finite()) {
            return Err(IoError::invalid(name, format!("frame {f}, point {i} is not finite")));
        }
    }
    if let Some(c) = a.colors {
        if c.rgb.len() != s.num_strands() {
            return Err(IoError::invalid(name, format!("{} colours for {} strands", c.rgb.len(), s.num_strands())));
        }
    }
    if let Some(h) = &a.head {
        if h.transforms.len() != a.frames.len() {
            return Err(IoError::invalid(
                name,
                format!("{} head transforms for {} frames", h.transforms.len(), a.frames.len()),
            ));
        }
        let nv = h.mesh.positions.len();
        if h.mesh.faces.iter().flatten().any(|&i| i as usize >= nv) {
            return Err(IoError::invalid(name, "head mesh has a face index out of range"));
        }
        if h.normals.is_some_and(|n| n.len() != nv) {
            return Err(IoError::invalid(name, "head normals do not match its vertices"));
        }
        if !h.transforms.iter().all(|m| m.is_finite()) || !h.mesh.positions.iter().all(|p| p.is_finite()) {
            return Err(IoError::invalid(name, "head mesh or transform is not finite"));
        }
    }

    let mut out = String::with_capacity(64 + a.frames.len() * np * 30);
    let last = a.frames.len() - 1;
    let _ = write!(
        out,
        "#usda 1.0\n(\n    defaultPrim = \"{root}\"\n    endTimeCode = {last}\n    framesPerSecond = {fps}\n    metersPerUnit = 1\n    startTimeCode = 0\n    timeCodesPerSecond = {fps}\n    upAxis = \"Y\"\n)\n\ndef Xform \"{root}\"\n{{\n",
        root = a.root_name,
        fps = a.fps
    );
    if let Some(h) = &a.head {
        out.push_str("    def Xform \"Head\"\n    {\n        matrix4d xformOp:transform.timeSamples = {\n");
        for (f, m) in h.transforms.iter().enumerate() {
            // glam columns are USD rows (row-vector convention, translation last).
            let _ = write!(out, "            {f}: (");
            for (c, col) in m.to_cols_array_2d().iter().enumerate() {
                if c > 0 {
                    out.push_str(", ");
                }
                out.push('(');
                for (k, v) in col.iter().enumerate() {
                    if k > 0 {
                        out.push_str(", ");
                    }
                    let _ = write!(out, "{}", crate::fmt::f32_str(*v));
                }
                out.push(')');
            }
            out.push_str("),\n");
        }
        out.push_str("        }\n        uniform token[] xformOpOrder = [\"xformOp:transform\"]\n\n");
        let ind = "                ";
        out.push_str("        def Mesh \"Mesh\"\n        {\n            float3[] extent = ");
        push_vec3s(&mut out, &crate::usda::extent(&h.mesh.positions), ind);
        out.push_str("\n            int[] faceVertexCounts = ");
        push_ints(&mut out, std::iter::repeat_n(3, h.mesh.faces.len()), ind);
        out.push_str("\n            int[] faceVertexIndices = ");
        push_ints(&mut out, h.mesh.faces.iter().flatten().map(|&i| i as usize), ind);
        if let Some(n) = h.normals {
            out.push_str("\n            normal3f[] normals = ");
            push_vec3s(&mut out, n, ind);
            out.push_str(" (\n                interpolation = \"vertex\"\n            )");
        }
        out.push_str("\n            point3f[] points = ");
        push_vec3s(&mut out, &h.mesh.positions, ind);
        if let Some(c) = h.color_srgb {
            let lin = crate::convert_rgb(c, ColorSpace::Srgb, ColorSpace::Linear);
            out.push_str("\n            color3f[] primvars:displayColor = ");
            push_vec3s(&mut out, &[Vec3::from_array(lin)], ind);
            out.push_str(" (\n                interpolation = \"constant\"\n            )");
        }
        out.push_str("\n            uniform token subdivisionScheme = \"none\"\n        }\n    }\n\n");
    }
    let ind = "                ";
    out.push_str("    def BasisCurves \"Hair\"\n    {\n        uniform token type = \"linear\"\n        uniform token wrap = \"nonperiodic\"\n");
    out.push_str("        int[] curveVertexCounts = ");
    push_ints(&mut out, s.iter().map(|p| p.len()), ind);
    out.push_str("\n        float[] widths = [");
    f6(&mut out, a.width);
    out.push_str("] (\n            interpolation = \"constant\"\n        )\n");
    if let Some(c) = a.colors {
        let lin: Vec<Vec3> = c.to_space(ColorSpace::Linear).into_iter().map(Vec3::from_array).collect();
        out.push_str("        color3f[] primvars:displayColor = ");
        push_vec3s(&mut out, &lin, ind);
        out.push_str(" (\n            interpolation = \"uniform\"\n        )\n");
    }
    out.push_str("        float3[] extent.timeSamples = {\n");
    for (f, pts) in a.frames.iter().enumerate() {
        let _ = write!(out, "            {f}: ");
        push_vec3s(&mut out, &crate::usda::extent(pts), ind);
        out.push_str(",\n");
    }
    out.push_str("        }\n        point3f[] points.timeSamples = {\n");
    for (f, pts) in a.frames.iter().enumerate() {
        let _ = write!(out, "            {f}: ");
        push_vec3s(&mut out, pts, ind);
        out.push_str(",\n");
    }
    out.push_str("        }\n    }\n}\n");
    Ok(out.into_bytes())
}

/// Writes an animated stage to `path` atomically (the extension must be `.usda`).
pub fn write_curve_animation(path: impl AsRef<std::path::Path>, a: &CurveAnimation<'_>) -> Result<(), IoError> {
    let path = path.as_ref();
    if crate::HairFormat::from_path(path) != Some(crate::HairFormat::Usda) {
        return Err(IoError::UnknownExtension {
            path: path.to_path_buf(),
            operation: "writing a USD animation",
            supported: ".usda",
        });
    }
    let bytes = encode_curve_animation(a, &path.display().to_string())?;
    crate::write_atomic(path, &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_frames() -> (StrandSet, Vec<Vec<Vec3>>) {
        let mut s = StrandSet::new();
        s.push_strand(&[Vec3::new(0.0, 1.7, 0.0), Vec3::new(0.0, 1.6, 0.05), Vec3::new(-1e-9, 1.5, 0.1)]);
        let f1 = s.points().iter().map(|p| *p + Vec3::X * 0.01).collect();
        (s.clone(), vec![s.points().to_vec(), f1])
    }

    #[test]
    fn writes_deterministic_short_numbers_and_checks_input() {
        let (s, frames) = two_frames();
        let a = CurveAnimation {
            strands: &s,
            frames: &frames,
            fps: 24.0,
            width: 7e-5,
            colors: None,
            root_name: "A",
            head: None,
        };
        let t1 = encode_curve_animation(&a, "x").unwrap();
        assert_eq!(t1, encode_curve_animation(&a, "x").unwrap());
        let text = String::from_utf8(t1).unwrap();
        // −1e-9 rounds to 0, never "-0".
        assert!(text.contains("(0, 1.5, 0.1)") && !text.contains("-0,"), "{text}");
        assert!(text.contains("endTimeCode = 1"));
        let short = vec![frames[0].clone(), frames[1][..2].to_vec()];
        let bad = CurveAnimation { frames: &short, ..a.clone() };
        assert!(encode_curve_animation(&bad, "x").unwrap_err().to_string().contains("frame 1"));
        let bad = CurveAnimation { root_name: "1x", ..a.clone() };
        assert!(encode_curve_animation(&bad, "x").is_err());
        let mut one = StrandSet::new();
        one.push_strand(&[Vec3::ZERO]);
        let f = vec![vec![Vec3::ZERO]];
        let bad = CurveAnimation { strands: &one, frames: &f, ..a };
        assert!(encode_curve_animation(&bad, "x").unwrap_err().to_string().contains("fewer than 2"));
    }
}
