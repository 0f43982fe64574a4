//! A render scene from any folder: the head mesh (head.obj / head.ply …) and the hair
//! (hair.data, hair_guides.data, .ply, .obj or .usda), coloured from the files' own colours
//! or from any JSON metadata beside them (spec.json first). `strandhead render` draws
//! folders through this, including folders other tools wrote.

use anyhow::{bail, Context};
use glam::Vec3;
use serde_json::Value;
use std::path::{Path, PathBuf};
use strandhead_geom::prism::{self, PrismConfig, Radius};
use strandhead_geom::{StrandMesh, StrandSet, TriMesh};
use strandhead_render::image::srgb_to_linear;
use strandhead_render::preview::{preview_radius, strand_jitter};
use strandhead_render::scene::{Material, Scene};

const SKIN_SRGB: [f32; 3] = [0.80, 0.62, 0.52];
const HAIR_SRGB: [f32; 3] = [0.24, 0.15, 0.09];

fn first_existing(dir: &Path, names: &[&str]) -> Option<PathBuf> {
    names.iter().map(|n| dir.join(n)).find(|p| p.is_file())
}

/// Loads head and hair from an output folder into a scene; returns it with the centre and
/// radius to frame.
pub fn load_scene(dir: &Path) -> anyhow::Result<(Scene, Vec3, f32)> {
    if !dir.is_dir() {
        bail!("{} is not a folder", dir.display());
    }
    let meta = read_metadata(dir);
    let skin = find_color(&meta, &["skin"]).unwrap_or(SKIN_SRGB);
    let hair_color = find_color(&meta, &["hair"]).unwrap_or(HAIR_SRGB);
    let mut scene = Scene::new();
    let head_path = first_existing(dir, &["head.obj", "head.ply", "bald_head.obj", "mesh.obj"]);
    let mut head_mesh: Option<TriMesh> = None;
    if let Some(p) = &head_path {
        let m = strandhead_io::read_mesh(p).with_context(|| format!("reading the head mesh {}", p.display()))?;
        let colour = m.colors.as_ref().map_or(skin, |c| average(c));
        scene.add_mesh("head", Material::Skin, &m.mesh, Vec3::from_array(colour.map(srgb_to_linear)));
        head_mesh = Some(m.mesh);
    }
    let hair_path = first_existing(
        dir,
        &["hair.data", "hair_guides.data", "hair.ply", "hair_guides.ply", "hair.obj", "hair.usda", "strands.data"],
    );
    if let Some(p) = &hair_path {
        let groom = strandhead_io::read_groom(p).with_context(|| format!("reading the hair {}", p.display()))?;
        let strands = groom.strands.filter(|_, s| s.len() >= 2);
        if !strands.is_empty() {
            let strands = match strands.uniform_points() {
                Some(_) => strands,
                None => strands.resample(100),
            };
            let center = head_mesh
                .as_ref()
                .and_then(|m| m.bounds())
                .or_else(|| strands.bounds())
                .map_or(Vec3::ZERO, |(lo, hi)| 0.5 * (lo + hi));
            let mesh = prism_mesh(&strands, center)?;
            // Per-strand colours from the file if present (kept only where every strand has one).
            let kept: Vec<usize> =
                (0..groom.strands.num_strands()).filter(|&i| groom.strands.strand_len(i) >= 2).collect();
            let base: Vec<[f32; 3]> = match &groom.colors {
                Some(c) if c.rgb.len() == groom.strands.num_strands() => {
                    let lin = c.to_space(strandhead_io::ColorSpace::Linear);
                    kept.iter().map(|&i| lin[i]).collect()
                }
                _ => vec![hair_color.map(srgb_to_linear); strands.num_strands()],
            };
            let albedo: Vec<Vec3> =
                base.iter().enumerate().map(|(i, c)| Vec3::from_array(*c) * strand_jitter(i)).collect();
            scene.add_strands("hair", &mesh, strands.points(), &albedo);
        }
    }
    if scene.positions.is_empty() {
        bail!(
            "{}: found no head mesh (head.obj / head.ply) and no hair (hair.data / hair_guides.data …)",
            dir.display()
        );
    }
    let (c, r) = scene.bounding_sphere().context("empty scene")?;
    Ok((scene, c, r.max(1e-3)))
}

fn prism_mesh(strands: &StrandSet, center: Vec3) -> anyhow::Result<StrandMesh> {
    let cfg = PrismConfig { sides: 4, center };
    Ok(prism::prismatize(strands, Radius::Uniform(preview_radius(strands.num_strands())), &cfg)?)
}

fn average(c: &[[f32; 3]]) -> [f32; 3] {
    let n = c.len().max(1) as f32;
    let s = c.iter().fold([0.0; 3], |a, v| [a[0] + v[0], a[1] + v[1], a[2] + v[2]]);
    s.map(|v| v / n)
}

/// Every JSON file in the folder (spec.json first), parsed; unreadable ones are skipped.
fn read_metadata(dir: &Path) -> Vec<Value> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|rd| rd.flatten().map(|e| e.path()).filter(|p| p.extension().is_some_and(|e| e == "json")).collect())
        .unwrap_or_default();
    files.sort_by_key(|p| (p.file_name().is_none_or(|n| n != "spec.json"), p.clone()));
    files.iter().filter_map(|p| std::fs::read(p).ok()).filter_map(|b| serde_json::from_slice(&b).ok()).collect()
}

/// Finds a colour under a key that mentions one of `words` and "col" (color / colour /
/// color_srgb …), anywhere in the JSON: [r, g, b] in 0–1 or 0–255, or "#rrggbb".
fn find_color(meta: &[Value], words: &[&str]) -> Option<[f32; 3]> {
    fn parse(v: &Value) -> Option<[f32; 3]> {
        match v {
            Value::Array(a) if a.len() >= 3 => {
                let c: Vec<f32> = a.iter().take(3).filter_map(|x| x.as_f64()).map(|x| x as f32).collect();
                if c.len() != 3 || c.iter().any(|x| !x.is_finite() || *x < 0.0) {
                    return None;
                }
                let scale = if c.iter().any(|&x| x > 1.0) { 255.0 } else { 1.0 };
                Some([c[0] / scale, c[1] / scale, c[2] / scale].map(|x| x.min(1.0)))
            }
            Value::String(s) if s.len() == 7 && s.starts_with('#') => {
                let h = |i: usize| u8::from_str_radix(&s[i..i + 2], 16).ok().map(|x| x as f32 / 255.0);
                Some([h(1)?, h(3)?, h(5)?])
            }
            Value::Object(o) => o.get("srgb").or_else(|| o.get("rgb")).and_then(parse),
            _ => None,
        }
    }
    fn walk(v: &Value, words: &[&str], in_ctx: bool) -> Option<[f32; 3]> {
        match v {
            Value::Object(o) => {
                for (k, x) in o {
                    let k = k.to_ascii_lowercase();
                    let ctx = in_ctx || words.iter().any(|w| k.contains(w));
                    if ctx && k.contains("col") {
                        if let Some(c) = parse(x) {
                            return Some(c);
                        }
                    }
                    if let Some(c) = walk(x, words, ctx) {
                        return Some(c);
                    }
                }
                None
            }
            Value::Array(a) => a.iter().find_map(|x| walk(x, words, in_ctx)),
            _ => None,
        }
    }
    meta.iter().find_map(|m| walk(m, words, false))
}
