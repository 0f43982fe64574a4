//! `strandhead render DIR -o FILE.png|FILE.gif`: previews of an output folder (head mesh +
//! hair) through the differentiable rasteriser; and `strandhead bench render`.

use anyhow::{bail, Context};
use glam::Vec3;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use strandhead_geom::prism::{self, PrismConfig, Radius};
use strandhead_geom::{StrandMesh, StrandSet, TriMesh};
use strandhead_render::camera::{orbit_eye, Camera, HeadCameraSampler, HeadNormalization};
use strandhead_render::image::{save_gif, srgb_to_linear, Image};
use strandhead_render::passes::{render_pass, Pass};
use strandhead_render::scene::{Material, Scene};
use strandhead_render::{diff, shapes, Cull, RasterOptions, Topology};

#[derive(clap::Args)]
pub struct Args {
    /// Output folder holding head.obj (or head.ply) and hair.data / hair_guides.data (or
    /// .ply / .obj / .usda); colours are taken from spec.json or other JSON metadata there.
    pub dir: PathBuf,
    /// Output image: .png (one view or a grid of several), or .gif with --turntable.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Comma-separated views: front, left, back, right, top.
    #[arg(long, default_value = "front")]
    pub views: String,
    /// Side of each view in pixels.
    #[arg(long, default_value_t = 512, value_parser = clap::value_parser!(u32).range(16..=4096))]
    pub size: u32,
    /// shaded, normal, depth, mask or albedo.
    #[arg(long, default_value = "shaded")]
    pub pass: String,
    /// Render N views around the head into an animated GIF (-o must end in .gif).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=720))]
    pub turntable: Option<u32>,
    /// Also write the camera of each view to this JSON file (intrinsics, world-to-camera).
    #[arg(long)]
    pub camera_json: Option<PathBuf>,
}

const SKIN_SRGB: [f32; 3] = [0.80, 0.62, 0.52];
const HAIR_SRGB: [f32; 3] = [0.24, 0.15, 0.09];

pub fn run(a: Args) -> anyhow::Result<()> {
    let pass: Pass = a.pass.parse().with_context(|| "--pass")?;
    let size = a.size as usize;
    let (scene, center, radius) = load_scene(&a.dir)?;
    let topo = Topology::new(&scene.faces);
    let views: Vec<(String, Camera)> = match a.turntable {
        Some(n) => {
            if a.output.extension().and_then(|e| e.to_str()) != Some("gif") {
                bail!("--turntable writes an animated GIF: {} must end in .gif", a.output.display());
            }
            (0..n).map(|k| (format!("az{k}"), view_camera(center, radius, 360.0 * k as f32 / n as f32, 8.0))).collect()
        }
        None => a
            .views
            .split(',')
            .map(|v| {
                let v = v.trim();
                let (az, el) = match v {
                    "front" => (0.0, 0.0),
                    "left" => (90.0, 0.0),
                    "back" => (180.0, 0.0),
                    "right" => (-90.0, 0.0),
                    "top" => (0.0, 90.0),
                    _ => bail!("--views: unknown view {v:?} (front, left, back, right, top)"),
                };
                Ok((v.to_string(), view_camera(center, radius, az, el)))
            })
            .collect::<anyhow::Result<_>>()?,
    };
    let images: Vec<Image> = views
        .iter()
        .map(|(name, cam)| {
            render_pass(&scene, &topo, cam, pass, size).with_context(|| format!("rendering view {name}"))
        })
        .collect::<anyhow::Result<_>>()?;
    if let Some(path) = &a.camera_json {
        let cams: serde_json::Map<String, Value> =
            views.iter().map(|(n, c)| (n.clone(), serde_json::to_value(c.to_json(size, size)).unwrap())).collect();
        let text = serde_json::to_string_pretty(&Value::Object(cams))? + "\n";
        strandhead_render::image::write_atomic(path, text.as_bytes())?;
    }
    if a.turntable.is_some() {
        save_gif(&images, 8, &a.output)?;
    } else {
        let ext = a.output.extension().and_then(|e| e.to_str()).unwrap_or("");
        if !ext.eq_ignore_ascii_case("png") {
            bail!("{}: the output must be a .png (or a .gif with --turntable)", a.output.display());
        }
        let cols = images.len().min(5);
        Image::grid(&images, cols)?.save_png(&a.output)?;
    }
    eprintln!("wrote {} ({} view(s), {} triangles)", a.output.display(), images.len(), scene.num_faces());
    Ok(())
}

/// A camera orbiting the scene's bounding sphere so that it fills most of the frame.
pub fn view_camera(center: Vec3, radius: f32, az: f32, el: f32) -> Camera {
    let fovy = 30.0f32;
    let dist = radius * 1.08 / (0.5 * fovy).to_radians().sin();
    let el = el.clamp(-89.9, 90.0);
    let eye = center + orbit_eye(az, el, dist);
    Camera::look_at(eye, center, fovy, dist - 2.0 * radius, dist + 2.0 * radius)
}

fn first_existing(dir: &Path, names: &[&str]) -> Option<PathBuf> {
    names.iter().map(|n| dir.join(n)).find(|p| p.is_file())
}

/// Loads head and hair from an output folder into a scene; returns it with the centre and
/// radius to frame.
fn load_scene(dir: &Path) -> anyhow::Result<(Scene, Vec3, f32)> {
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

/// Brightness per strand in 0.75–1.15 (deterministic), so a groom does not shade as one
/// sheet and neighbouring strands stay apart (light colours, silver and blond, saturate
/// in the tone curve and need the darker side).
fn strand_jitter(i: usize) -> f32 {
    0.75 + 0.4 * hash_unit(i, 0)
}

/// Deterministic hash of (strand, channel) → [0, 1).
fn hash_unit(i: usize, k: u32) -> f32 {
    let x = (i as u32).wrapping_mul(2_654_435_761) ^ k.wrapping_mul(0x85eb_ca6b);
    let x = (x ^ (x >> 15)).wrapping_mul(0x2c1b_3c6d);
    (x >> 8) as f32 / (1 << 24) as f32
}

/// Strands drawn by previews of a subset of a groom (generate draws an evenly spread few
/// thousand of the dense strands): below this count every strand gets child strands.
const PREVIEW_DRAWN_STRANDS: usize = 7500;

/// Adds child strands next to each strand (as hair renderers interpolate children around
/// guides) until about [`PREVIEW_DRAWN_STRANDS`] are drawn, at most 2 per strand (the
/// cost grows with the count): each
/// follows its parent, offset sideways and away from `center` (never toward the head) by
/// 2–5 mm at the tip, growing from 0 at the root as t². Returns the strands (parents first) and
/// the parent index of each.
fn with_children(strands: &StrandSet, center: Vec3) -> (StrandSet, Vec<usize>) {
    let n = strands.num_strands();
    let children = (PREVIEW_DRAWN_STRANDS / n.max(1)).saturating_sub(1).min(2);
    let mut out = StrandSet::with_capacity(n * (1 + children), strands.points().len() * (1 + children));
    let mut parent: Vec<usize> = (0..n).collect();
    for i in 0..n {
        out.push_strand(strands.strand(i));
    }
    for c in 0..children {
        for i in 0..n {
            let s = strands.strand(i);
            let last = (s.len() - 1).max(1) as f32;
            let id = (c + 1) * n + i;
            let (side_amount, out_amount) = (2.0 * hash_unit(id, 1) - 1.0, hash_unit(id, 2));
            let reach = 0.002 + 0.003 * hash_unit(id, 3);
            out.push_strand_iter(s.iter().enumerate().map(|(j, &p)| {
                let tangent = (s[(j + 1).min(s.len() - 1)] - s[j.saturating_sub(1)]).normalize_or_zero();
                let away = p - center;
                let away = (away - tangent * away.dot(tangent)).normalize_or_zero();
                let side = tangent.cross(away);
                let t = j as f32 / last;
                p + (side * side_amount + away * out_amount) * (reach * t * t)
            }));
            parent.push(i);
        }
    }
    (out, parent)
}

/// Prism radius for previews: DESIGN's w = sqrt(A_scalp / (π N)), with the scalp area
/// taken as 0.035 m² when the folder does not say, kept within 0.2–2 mm.
fn preview_radius(n: usize) -> f32 {
    (0.035 / (std::f32::consts::PI * n.max(1) as f32)).sqrt().clamp(0.0002, 0.002)
}

/// A scene of a head mesh (sRGB skin colour) and strands with a linear-RGB colour per
/// strand at its root and at its tip (interpolated along it); returns it with the centre
/// and radius to frame. `generate` renders its preview and turntable through this.
pub fn hair_scene(
    head: &TriMesh,
    skin_srgb: [f32; 3],
    strands: &StrandSet,
    root_linear: &[[f32; 3]],
    tip_linear: &[[f32; 3]],
) -> anyhow::Result<(Scene, Vec3, f32)> {
    let mut scene = Scene::new();
    scene.add_mesh("head", Material::Skin, head, Vec3::from_array(skin_srgb.map(srgb_to_linear)));
    let strands = strands.filter(|_, s| s.len() >= 2);
    if !strands.is_empty() {
        let strands = match strands.uniform_points() {
            Some(_) => strands,
            None => strands.resample(100),
        };
        let center = head.bounds().map_or(Vec3::ZERO, |(lo, hi)| 0.5 * (lo + hi));
        let (strands, parent) = with_children(&strands, center);
        // Thinner than the covering rule: the children fill the gaps, and strands a pixel or
        // less wide read as hair where 4 mm tubes read as noodles.
        let radius = 0.7 * preview_radius(strands.num_strands());
        let mesh = prism::prismatize(&strands, Radius::Uniform(radius), &PrismConfig { sides: 4, center })?;
        let start = scene.albedo.len();
        scene.add_strands("hair", &mesh, strands.points(), &[Vec3::splat(0.1)]);
        // Per-vertex colour: the parent strand's root→tip ramp at the vertex's position along
        // it, a brightness of its own per drawn strand.
        let n = root_linear.len().min(tip_linear.len());
        if n > 0 {
            for (k, (&s, _)) in mesh.strand_ids().iter().zip(mesh.point_indices()).enumerate() {
                let p = parent[s as usize];
                let (r, t) = (root_linear[p % n], tip_linear[p % n]);
                let a = scene.along[start + k];
                let c = Vec3::from_array(r).lerp(Vec3::from_array(t), a);
                scene.albedo[start + k] = c * strand_jitter(s as usize);
            }
        }
    }
    let (c, r) = scene.bounding_sphere().context("empty scene")?;
    Ok((scene, c, r.max(1e-3)))
}

/// Shaded views of a scene at (azimuth, elevation) degrees, `size` pixels square.
pub fn shaded_views(
    scene: &Scene,
    center: Vec3,
    radius: f32,
    views: &[(f32, f32)],
    size: usize,
) -> anyhow::Result<Vec<Image>> {
    let topo = Topology::new(&scene.faces);
    views
        .iter()
        .map(|&(az, el)| {
            render_pass(scene, &topo, &view_camera(center, radius, az, el), Pass::Shaded, size)
                .with_context(|| format!("rendering the view at azimuth {az}°"))
        })
        .collect()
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

#[derive(clap::Args)]
pub struct BenchArgs {
    /// Number of K = 4 prism strands (100 points each) on the head.
    #[arg(long, default_value_t = 3000, value_parser = clap::value_parser!(u32).range(0..=100_000))]
    pub strands: u32,
    /// Image side in pixels.
    #[arg(long, default_value_t = 512, value_parser = clap::value_parser!(u32).range(16..=4096))]
    pub size: u32,
    /// Timed runs (the median is reported).
    #[arg(long, default_value_t = 9, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub runs: u32,
    /// Head mesh (.obj / .ply); default: the default MakeHuman head when its assets are
    /// available, else a 29 920-triangle ellipsoid stand-in (the JSON's "head" says which).
    #[arg(long)]
    pub head: Option<PathBuf>,
    /// Rasterise back faces too (nvdiffrast's default); by default they are culled.
    #[arg(long)]
    pub no_cull: bool,
    /// Also write the benchmark scene to this folder (scene.json, positions.f32,
    /// normals.f32, faces.u32, little-endian) for bench/render_llvmpipe.py.
    #[arg(long)]
    pub export: Option<PathBuf>,
}

fn export_scene(
    dir: &Path,
    positions: &[Vec3],
    normals: &[Vec3],
    faces: &[[u32; 3]],
    cam: &Camera,
    size: usize,
) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let f32s = |v: &[Vec3]| -> Vec<u8> { v.iter().flat_map(|p| p.to_array()).flat_map(f32::to_le_bytes).collect() };
    let write = |name: &str, b: &[u8]| strandhead_render::image::write_atomic(&dir.join(name), b);
    write("positions.f32", &f32s(positions))?;
    write("normals.f32", &f32s(normals))?;
    write("faces.u32", &faces.iter().flatten().flat_map(|i| i.to_le_bytes()).collect::<Vec<u8>>())?;
    let mut c = *cam;
    c.aspect = 1.0;
    let meta = json!({
        "vertices": positions.len(),
        "faces": faces.len(),
        "size": size,
        "view_proj_column_major": c.view_proj().to_cols_array(),
        "view_rotation_column_major": c.view_rotation().to_cols_array(),
    });
    write("scene.json", (serde_json::to_string_pretty(&meta)? + "\n").as_bytes())?;
    Ok(())
}

/// The benchmark's default head: the default MakeHuman head when its assets can be found
/// (`"makehuman"`), else the 29 920-triangle ellipsoid stand-in (`"standin"`, with a note on
/// stderr saying why).
fn bench_head() -> (TriMesh, &'static str) {
    let real = strandhead_head::Assets::locate_or_fetch(None).map_err(anyhow::Error::from).and_then(|assets| {
        Ok(strandhead_head::Head::build(&strandhead_spec::head_words::HeadSpec::default(), &assets)?)
    });
    match real {
        Ok(head) => (head.mesh, "makehuman"),
        Err(e) => {
            eprintln!("bench render: no MakeHuman head ({e:#}); timing the ellipsoid stand-in instead");
            (shapes::standin_head(), "standin")
        }
    }
}

/// `strandhead bench render`: normal pass (rasterize + interpolate + normalise + antialias)
/// forward and backward of a head plus prism hair, from a HumanNorm front camera.
pub fn run_bench(a: BenchArgs) -> anyhow::Result<()> {
    let (head, head_name) = match &a.head {
        Some(p) => (strandhead_io::read_mesh(p).with_context(|| format!("reading {}", p.display()))?.mesh, "file"),
        None => bench_head(),
    };
    let (c, radii) = shapes::cranium_ellipsoid(&head).context("the head mesh is empty")?;
    let groom = shapes::groom_on_ellipsoid(c, radii, a.strands as usize, 100, 1);
    let mut positions = head.positions.clone();
    let mut normals = head.vertex_normals();
    let mut faces = head.faces.clone();
    if a.strands > 0 {
        let mesh = prism::prismatize(
            &groom,
            Radius::Uniform(preview_radius(groom.num_strands())),
            &PrismConfig { sides: 4, center: c },
        )?;
        let base = positions.len() as u32;
        positions.extend_from_slice(mesh.positions());
        normals.extend_from_slice(mesh.normals());
        faces.extend(mesh.faces().iter().map(|f| f.map(|i| i + base)));
    }
    let norm = HeadNormalization::of_mesh(&head).context("degenerate head mesh")?;
    let cam = norm.camera_to_world(&HeadCameraSampler::default().view_at(20.0, 5.0, 4.0, 42.0).camera);
    let size = a.size as usize;
    if let Some(dir) = &a.export {
        export_scene(dir, &positions, &normals, &faces, &cam, size)?;
    }
    let t0 = std::time::Instant::now();
    let topo = Topology::new(&faces);
    let topology_ms = t0.elapsed().as_secs_f64() * 1e3;
    // Back-face culling: the head and the prisms are closed, so culled triangles are never
    // visible and the images (and gradients) are the same as without culling.
    let opts = RasterOptions { cull: if a.no_cull { Cull::None } else { Cull::Back } };
    let forward = || -> anyhow::Result<(diff::Frame, diff::NormalMap)> {
        let f = diff::Frame::new(&cam, &positions, &faces, size, size, opts)?;
        let m = diff::normal_map(&f, &normals, &faces, &topo)?;
        Ok((f, m))
    };
    let forward_ms = super::bench::median_ms(a.runs, || forward().map(|_| ()))?;
    let (frame, map) = forward()?;
    let covered = frame.raster.tri.iter().filter(|&&t| t != 0).count();
    // Upstream gradient of an L2 loss against mid-grey.
    let grad: Vec<f32> = map.image.iter().map(|v| 2.0 * (v - 0.5)).collect();
    let backward_ms = super::bench::median_ms(a.runs, || {
        let g = diff::normal_map_backward(&frame, &normals, &faces, &map, &grad)?;
        if g.positions.iter().any(|v| !v.is_finite()) {
            bail!("non-finite gradient");
        }
        Ok(())
    })?;
    let r3 = |x: f64| (x * 1e3).round() / 1e3;
    // Written by hand to keep the documented key order (serde_json sorts keys).
    println!(
        "{{\"triangles\":{},\"size\":{},\"forward_ms\":{},\"backward_ms\":{},\"topology_ms\":{},\"covered_pixels\":{},\"head\":\"{}\",\"head_triangles\":{},\"cull_back\":{}}}",
        faces.len(),
        size,
        r3(forward_ms),
        r3(backward_ms),
        r3(topology_ms),
        covered,
        head_name,
        head.faces.len(),
        !a.no_cull
    );
    Ok(())
}
