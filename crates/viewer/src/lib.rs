//! `viewer.html`: one self-contained web page that shows a result in 3D: the head with its
//! colours, every hair group as coloured lines (root to tip), orbit controls, a toggle per
//! group and the strand/point counts. three.js (npm, fetched once into the cache, see
//! [`three`]) is inlined as `data:` modules behind an import map, and the geometry is
//! inlined as base64 arrays, so opening the page fetches nothing.
//!
//! This crate knows meshes, strand sets and colours; it does not know how a head or a groom
//! was made, nor where the output folder is.
//!
//! Density: a laptop browser draws a few hundred thousand line segments smoothly, so the
//! page shows at most [`ViewerOptions::max_strands`] strands (every k-th strand of each group,
//! groups in proportion to their size) resampled to [`ViewerOptions::points_per_strand`]
//! points; the counts shown say how many of how many.

pub mod three;

use glam::Vec3;
use serde_json::json;
use std::path::Path;
use strandhead_geom::{StrandSet, TriMesh};
pub use three::ThreeJs;

/// What can go wrong making the page.
#[derive(Debug, thiserror::Error)]
pub enum ViewerError {
    /// three.js could not be found or fetched.
    #[error("three.js for the viewer: {0}")]
    Three(String),
    /// The scene handed in is inconsistent.
    #[error("viewer: {0}")]
    Invalid(String),
    /// Writing the page failed.
    #[error(transparent)]
    Io(#[from] strandhead_io::IoError),
}

/// A mesh with its sRGB colours (one per vertex, or one for all).
#[derive(Clone, Debug)]
pub struct ViewerMesh<'a> {
    pub name: &'a str,
    pub mesh: &'a TriMesh,
    /// Per-vertex sRGB colours; `None` paints the whole mesh `base_srgb`.
    pub colors_srgb: Option<&'a [[f32; 3]]>,
    pub base_srgb: [f32; 3],
}

/// A hair group: its strands and their root and tip colours (sRGB, one per strand).
#[derive(Clone, Debug)]
pub struct ViewerGroup<'a> {
    pub name: &'a str,
    pub strands: &'a StrandSet,
    pub root_srgb: &'a [[f32; 3]],
    pub tip_srgb: &'a [[f32; 3]],
}

/// Settings of the page.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewerOptions {
    /// Page title (the prompt).
    pub title: String,
    /// Most strands drawn, over all groups.
    pub max_strands: usize,
    /// Points per drawn strand.
    pub points_per_strand: usize,
}

impl Default for ViewerOptions {
    fn default() -> Self {
        // 15 000 strands x 11 segments: 165 000 segments, smooth on integrated laptop GPUs.
        Self { title: "strandhead".into(), max_strands: 15_000, points_per_strand: 12 }
    }
}

const B64: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

/// Standard base64 with padding.
pub fn base64(bytes: &[u8]) -> String {
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let n =
            (u32::from(c[0]) << 16) | (u32::from(*c.get(1).unwrap_or(&0)) << 8) | u32::from(*c.get(2).unwrap_or(&0));
        for k in 0..4 {
            if k <= c.len() {
                out.push(B64[((n >> (18 - 6 * k)) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

fn f32s(v: impl IntoIterator<Item = f32>) -> String {
    base64(&v.into_iter().flat_map(f32::to_le_bytes).collect::<Vec<u8>>())
}

fn rgb8(c: &[f32; 3]) -> [u8; 3] {
    c.map(|x| (x.clamp(0.0, 1.0) * 255.0).round() as u8)
}

/// How many strands of each group to draw: all when they fit, else shares in proportion to
/// group size (at least one per non-empty group).
fn shares(sizes: &[usize], max: usize) -> Vec<usize> {
    let total: usize = sizes.iter().sum();
    if total <= max {
        return sizes.to_vec();
    }
    sizes.iter().map(|&n| if n == 0 { 0 } else { (n * max / total).clamp(1, n) }).collect()
}

fn mesh_json(m: &ViewerMesh) -> Result<serde_json::Value, ViewerError> {
    let n = m.mesh.positions.len();
    if m.colors_srgb.is_some_and(|c| c.len() != n) {
        return Err(ViewerError::Invalid(format!("mesh {:?} has colours for other than its {n} vertices", m.name)));
    }
    if m.mesh.faces.iter().flatten().any(|&i| i as usize >= n) {
        return Err(ViewerError::Invalid(format!("mesh {:?} has a triangle past its {n} vertices", m.name)));
    }
    let colours: Vec<u8> = match m.colors_srgb {
        Some(c) => c.iter().flat_map(rgb8).collect(),
        None => std::iter::repeat_n(rgb8(&m.base_srgb), n).flatten().collect(),
    };
    Ok(json!({
        "name": m.name,
        "positions": f32s(m.mesh.positions.iter().flat_map(|p| p.to_array())),
        "indices": base64(&m.mesh.faces.iter().flatten().flat_map(|i| i.to_le_bytes()).collect::<Vec<u8>>()),
        "colors": base64(&colours),
    }))
}

/// The page for `meshes` (head first, then eyes) and `groups`.
pub fn build_html(
    meshes: &[ViewerMesh],
    groups: &[ViewerGroup],
    three: &ThreeJs,
    opts: &ViewerOptions,
) -> Result<String, ViewerError> {
    if opts.points_per_strand < 2 {
        return Err(ViewerError::Invalid(format!("points_per_strand {} must be at least 2", opts.points_per_strand)));
    }
    let sizes: Vec<usize> = groups.iter().map(|g| g.strands.num_strands()).collect();
    let shown = shares(&sizes, opts.max_strands);
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    let mut gjson = Vec::new();
    for (g, &k) in groups.iter().zip(&shown) {
        let n = g.strands.num_strands();
        if g.root_srgb.len() != n || g.tip_srgb.len() != n {
            return Err(ViewerError::Invalid(format!("group {:?}: colours for other than its {n} strands", g.name)));
        }
        g.strands.check_finite().map_err(|e| ViewerError::Invalid(format!("group {:?}: {e}", g.name)))?;
        // Every step-th strand with at least two points.
        let pick: Vec<usize> = if k == 0 { Vec::new() } else { (0..n).step_by(n.div_ceil(k)).collect() };
        let pick: Vec<usize> = pick.into_iter().filter(|&i| g.strands.strand_len(i) >= 2).collect();
        let mut sub = StrandSet::with_capacity(pick.len(), pick.len() * opts.points_per_strand);
        for &i in &pick {
            sub.push_strand(g.strands.strand(i));
        }
        let sub = sub.resample(opts.points_per_strand);
        for p in sub.points() {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        let cols = |c: &[[f32; 3]]| base64(&pick.iter().flat_map(|&i| rgb8(&c[i])).collect::<Vec<u8>>());
        gjson.push(json!({
            "name": g.name,
            "strands": n,
            "points": g.strands.num_points(),
            "shown": pick.len(),
            "positions": f32s(sub.points().iter().flat_map(|p| p.to_array())),
            "root": cols(g.root_srgb),
            "tip": cols(g.tip_srgb),
        }));
    }
    let mut mjson = Vec::new();
    for m in meshes {
        for p in &m.mesh.positions {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        mjson.push(mesh_json(m)?);
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return Err(ViewerError::Invalid("nothing to show (no mesh and no strands)".into()));
    }
    let scene = json!({
        "title": opts.title,
        "pointsPerStrand": opts.points_per_strand,
        "bounds": [lo.to_array(), hi.to_array()],
        "meshes": mjson,
        "groups": gjson,
    });
    // JSON inside <script>: "<" only occurs in strings, where \u003c means the same.
    let scene = serde_json::to_string(&scene).map_err(|e| ViewerError::Invalid(e.to_string()))?.replace('<', "\\u003c");
    let title = opts.title.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;");
    let import_map = json!({"imports": {
        "three": format!("data:text/javascript;base64,{}", base64(three.module.as_bytes())),
        "three/addons/controls/OrbitControls.js":
            format!("data:text/javascript;base64,{}", base64(three.orbit_controls.as_bytes())),
    }});
    let licence = three.license.replace("--", "- -");
    Ok(PAGE
        .replace("{{TITLE}}", &title)
        .replace("{{LICENSE}}", &licence)
        .replace("{{IMPORTMAP}}", &import_map.to_string())
        .replace("{{SCENE}}", &scene))
}

/// Writes the page to `path` atomically.
pub fn write_viewer(
    path: &Path,
    meshes: &[ViewerMesh],
    groups: &[ViewerGroup],
    three: &ThreeJs,
    opts: &ViewerOptions,
) -> Result<(), ViewerError> {
    let html = build_html(meshes, groups, three, opts)?;
    strandhead_io::write_atomic(path, html.as_bytes())?;
    Ok(())
}

const PAGE: &str = include_str!("page.html");

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_the_rfc_examples() {
        let cases =
            [("", ""), ("f", "Zg=="), ("fo", "Zm8="), ("foo", "Zm9v"), ("foob", "Zm9vYg=="), ("fooba", "Zm9vYmE=")];
        for (a, b) in cases {
            assert_eq!(base64(a.as_bytes()), b);
        }
        assert_eq!(base64(b"foobar"), "Zm9vYmFy");
    }

    #[test]
    fn shares_stay_within_the_budget_and_keep_every_group() {
        assert_eq!(shares(&[10, 5], 100), vec![10, 5]);
        let s = shares(&[100_000, 300, 0], 10_000);
        assert!(s.iter().sum::<usize>() <= 10_000 + 2 && s[1] >= 1 && s[2] == 0, "{s:?}");
    }
}
