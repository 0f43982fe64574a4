//! `strandhead render DIR -o FILE.png|FILE.gif`: previews of an output folder (head mesh +
//! hair) through the differentiable rasteriser; and `strandhead bench render`.

use anyhow::{bail, Context};
use glam::Vec3;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use strandhead_geom::prism::{self, PrismConfig, Radius};
use strandhead_geom::TriMesh;
use strandhead_render::camera::{Camera, HeadCameraSampler, HeadNormalization};
use strandhead_render::image::{save_gif, Image};
use strandhead_render::passes::{render_pass, Pass};
use strandhead_render::preview::{preview_radius, view_camera};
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
    /// Print nothing but errors.
    #[arg(long, short = 'q')]
    pub quiet: bool,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let pass: Pass = a.pass.parse().with_context(|| "--pass")?;
    let size = a.size as usize;
    let (scene, center, radius) = strandhead_folder::scene::load_scene(&a.dir)?;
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
    let mut progress = crate::progress::make_progress(a.quiet);
    progress.start("render", views.len());
    let t = std::time::Instant::now();
    let images: Vec<Image> = views
        .iter()
        .enumerate()
        .map(|(k, (name, cam))| {
            progress.step(k + 1, name);
            render_pass(&scene, &topo, cam, pass, size).with_context(|| format!("rendering view {name}"))
        })
        .collect::<anyhow::Result<_>>()?;
    progress.finish("render", t.elapsed().as_secs_f64());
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
    if !a.quiet {
        eprintln!("wrote {} ({} view(s), {} triangles)", a.output.display(), images.len(), scene.num_faces());
    }
    Ok(())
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
