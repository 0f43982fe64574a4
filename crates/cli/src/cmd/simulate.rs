//! `strandhead simulate IN_DIR -o OUT_DIR --frames N`: guide-strand physics on a moving
//! head (strandhead-sim), dense hair skinned to the guides, written atomically as one
//! folder: hair_anim.usda (animated BasisCurves + moving head), frames/guides_NNNN.data
//! (head rest frame), motion.gif and sim.json (parameters and per-frame measurements).

use anyhow::{bail, Context, Result};
use glam::{Quat, Vec3};
use std::path::{Path, PathBuf};
use strandhead_folder::GroupKind;
use strandhead_geom::StrandSet;
use strandhead_render::image::Image;
use strandhead_render::preview;
use strandhead_sim::{HeadMotion, Keyframe, Pose, SimParams, Simulator, Skinning};

#[derive(clap::Args)]
pub struct Args {
    /// Folder written by `strandhead hair` / `generate` (head.json, hair_guides.data, hair.data).
    pub dir: PathBuf,
    /// Output folder (replaced only once complete).
    #[arg(short = 'o', long = "out")]
    pub out: PathBuf,
    /// Number of output frames (frame 0 is the rest state).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=10000))]
    pub frames: u32,
    #[arg(long, default_value_t = 24.0)]
    pub fps: f32,
    #[arg(long, default_value_t = 4)]
    pub substeps: usize,
    /// Gravity on (9.81 m/s² down, with the groom pre-compensated as its rest state).
    #[arg(long)]
    pub gravity: bool,
    /// Wind velocity X,Y,Z in m/s (world frame).
    #[arg(long)]
    pub wind: Option<String>,
    /// nod, shake, or a JSON file: [{"t": s, "rotation": [x,y,z,w], "translation": [x,y,z]}, ...].
    #[arg(long)]
    pub head_motion: Option<String>,
    /// Dense strands written to hair_anim.usda (a deterministic stride subset of hair.data; 0 = guides).
    #[arg(long, default_value_t = 1000)]
    pub usd_strands: usize,
    /// Every k-th frame goes into motion.gif.
    #[arg(long, default_value_t = 2)]
    pub gif_every: usize,
    #[arg(long)]
    pub assets: Option<PathBuf>,
    /// Print nothing but errors.
    #[arg(long, short = 'q')]
    pub quiet: bool,
}

/// Strands drawn per motion.gif frame (a stride subset of the simulated guides).
const MOTION_GIF_STRANDS: usize = 1500;
/// motion.gif's hair colour (linear RGB; the guides carry none).
const MOTION_GIF_HAIR: [f32; 3] = [0.05, 0.025, 0.01];

fn parse_vec3(s: &str, what: &str) -> Result<Vec3> {
    let v: Vec<f32> = s
        .split(',')
        .map(|x| x.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("{what} {s:?}: expected X,Y,Z numbers"))?;
    if v.len() != 3 || v.iter().any(|x| !x.is_finite()) {
        bail!("{what} {s:?}: expected three finite numbers X,Y,Z");
    }
    Ok(Vec3::new(v[0], v[1], v[2]))
}

fn read_motion_file(path: &Path) -> Result<HeadMotion> {
    let bytes = std::fs::read(path).with_context(|| format!("--head-motion {}: cannot read", path.display()))?;
    let v: serde_json::Value =
        serde_json::from_slice(&bytes).with_context(|| format!("--head-motion {}: not JSON", path.display()))?;
    let arr = v
        .as_array()
        .with_context(|| format!("--head-motion {}: expected a JSON array of keyframes", path.display()))?;
    let mut keys = Vec::with_capacity(arr.len());
    for (i, k) in arr.iter().enumerate() {
        let num = |x: &serde_json::Value| x.as_f64().map(|f| f as f32);
        let list = |name: &str, n: usize| -> Result<Vec<f32>> {
            let a = k.get(name).and_then(|x| x.as_array());
            let out: Option<Vec<f32>> = a.map(|a| a.iter().map(num).collect()).unwrap_or(None);
            match out {
                Some(o) if o.len() == n => Ok(o),
                _ => bail!("--head-motion {}: keyframe {i}: \"{name}\" must be {n} numbers", path.display()),
            }
        };
        let t = k
            .get("t")
            .and_then(num)
            .with_context(|| format!("--head-motion {}: keyframe {i}: missing \"t\"", path.display()))?;
        let r = if k.get("rotation").is_some() { list("rotation", 4)? } else { vec![0.0, 0.0, 0.0, 1.0] };
        let tr = if k.get("translation").is_some() { list("translation", 3)? } else { vec![0.0; 3] };
        keys.push(Keyframe {
            time: t,
            pose: Pose {
                rotation: Quat::from_xyzw(r[0], r[1], r[2], r[3]),
                translation: Vec3::new(tr[0], tr[1], tr[2]),
            },
        });
    }
    HeadMotion::keyframes(keys).with_context(|| format!("--head-motion {}", path.display()))
}

pub fn run(a: Args) -> Result<()> {
    let t0 = std::time::Instant::now();
    if a.gif_every == 0 {
        bail!("--gif-every must be at least 1");
    }
    let assets = strandhead_head::Assets::locate_or_fetch(a.assets.as_deref()).context("locating the head assets")?;
    let head = strandhead_folder::read::read_head(&a.dir, &assets)?;
    let guides = strandhead_folder::read::read_guides(&a.dir, GroupKind::Scalp)?;
    if guides.is_empty() {
        bail!("{}: no guide strands to simulate", a.dir.join(GroupKind::Scalp.guides_file()).display());
    }
    let dense = strandhead_folder::read::read_dense(&a.dir, GroupKind::Scalp)?;
    let lm = &head.landmarks;
    let pivot = 0.5 * (lm.ear_left + lm.ear_right) - Vec3::Y * 0.02;
    let motion = match a.head_motion.as_deref() {
        None => HeadMotion::Still,
        Some("nod") => HeadMotion::nod(pivot),
        Some("shake") => HeadMotion::shake(pivot),
        Some(file) => read_motion_file(Path::new(file))?,
    };
    let params = SimParams {
        fps: a.fps,
        substeps: a.substeps,
        gravity: if a.gravity { Vec3::new(0.0, -9.81, 0.0) } else { Vec3::ZERO },
        wind: match &a.wind {
            Some(w) => parse_vec3(w, "--wind")?,
            None => Vec3::ZERO,
        },
        ..Default::default()
    };
    let mut sim = Simulator::new(&guides, &head.sdf, motion, params.clone()).context("setting up the simulation")?;
    // The USD carries a stride subset of the dense hair (or the guides).
    let usd_src: StrandSet = if a.usd_strands > 0 && !dense.is_empty() {
        let stride = dense.num_strands().div_ceil(a.usd_strands).max(1);
        dense.filter(|i, s| i % stride == 0 && s.len() >= 2)
    } else {
        StrandSet::new()
    };
    let skin = if usd_src.is_empty() {
        None
    } else {
        Some(Skinning::new(&sim.rest(), &usd_src).context("binding dense hair to the guides")?)
    };

    let staging = strandhead_folder::Staging::new(&a.out)?;
    // The camera of motion.gif is fixed by the rest frame, so the head moves in the picture.
    let mut framing: Option<(Vec3, f32)> = None;
    let frames_dir = staging.path().join("frames");
    std::fs::create_dir(&frames_dir).with_context(|| format!("creating {}", frames_dir.display()))?;
    let mut usd_frames: Vec<Vec<Vec3>> = Vec::new();
    let mut transforms = Vec::new();
    let mut gif_frames = Vec::new();
    let mut per_frame = Vec::new();
    let rest = sim.rest();
    let mut sim_ms = 0.0f64;
    let mut progress = crate::progress::make_progress(a.quiet);
    progress.start("simulate", a.frames as usize);
    for f in 0..a.frames as usize {
        progress.step(f + 1, "");
        if f > 0 {
            let ts = std::time::Instant::now();
            sim.step_frame();
            sim_ms += ts.elapsed().as_secs_f64() * 1e3;
        }
        let pose = sim.pose();
        let local = sim.strands_head_frame();
        let p = frames_dir.join(format!("guides_{f:04}.data"));
        strandhead_io::write_strands(&p, &local).with_context(|| format!("writing {}", p.display()))?;
        let world = sim.strands_world();
        let shown = match &skin {
            Some(sk) => sk.pose(sim.positions(), pose, Some(&head.sdf)).context("skinning dense hair")?,
            None => world.filter(|_, s| s.len() >= 2),
        };
        usd_frames.push(shown.points().to_vec());
        transforms.push(pose.to_mat4());
        let drift = local.points().iter().zip(rest.points()).map(|(x, y)| x.distance(*y)).fold(0.0f32, f32::max);
        let min_sdf =
            local.iter().flat_map(|s| s.iter().skip(1)).map(|q| head.sdf.value(*q)).fold(f32::INFINITY, f32::min);
        let e = sim.energy();
        per_frame.push(serde_json::json!({"frame": f, "max_drift_m": drift, "min_sdf_m": min_sdf, "kinetic": e.kinetic, "gravitational": e.gravitational}));
        if f % a.gif_every == 0 {
            let mut mesh = head.mesh.clone();
            for v in mesh.positions.iter_mut() {
                *v = pose.apply(*v);
            }
            let (shown, _) = preview::stride_subset(&world, MOTION_GIF_STRANDS);
            let (scene, c, r) =
                preview::hair_scene(&mesh, head.skin_srgb, &shown, &[MOTION_GIF_HAIR], &[MOTION_GIF_HAIR])?;
            let (c, r) = *framing.get_or_insert((c, r));
            let views = preview::shaded_views(&scene, c, r, &[(0.0, 0.0), (-90.0, 0.0)], 160)?;
            gif_frames.push(Image::grid(&views, 2)?);
        }
    }
    progress.finish("simulate", t0.elapsed().as_secs_f64());
    let usd_strands = match &skin {
        Some(_) => usd_src.clone(),
        None => rest.filter(|_, s| s.len() >= 2),
    };
    let normals = head.normals.clone();
    let anim = strandhead_io::CurveAnimation {
        strands: &usd_strands,
        frames: &usd_frames,
        fps: a.fps,
        width: 1e-4,
        colors: None,
        root_name: "Avatar",
        head: Some(strandhead_io::AnimatedMesh {
            mesh: &head.mesh,
            normals: Some(&normals),
            color_srgb: Some(head.skin_srgb),
            transforms: &transforms,
        }),
    };
    let p = staging.path().join("hair_anim.usda");
    strandhead_io::write_curve_animation(&p, &anim).with_context(|| format!("writing {}", p.display()))?;
    let p = staging.path().join("motion.gif");
    let delay_cs = ((100.0 * a.gif_every as f32 / a.fps).round() as u16).max(2);
    strandhead_render::image::save_gif(&gif_frames, delay_cs, &p)
        .with_context(|| format!("writing {}", p.display()))?;
    let s = sim.settle();
    let report = serde_json::json!({
        "frames": a.frames, "fps": a.fps, "substeps": a.substeps, "gravity": params.gravity, "wind": params.wind,
        "head_motion": a.head_motion, "guides": guides.num_strands(), "usd_strands": usd_strands.num_strands(),
        "settle": {"points_pushed_out": s.points_pushed_out, "max_push_m": s.max_push_m, "residual_m": s.residual_m, "sag_per_substep_without_preload_m": s.initial_residual_m},
        "sim_ms_per_frame": if a.frames > 1 { sim_ms / (a.frames - 1) as f64 } else { 0.0 },
        "per_frame": per_frame,
    });
    let p = staging.path().join("sim.json");
    strandhead_io::write_atomic(&p, (serde_json::to_string_pretty(&report)? + "\n").as_bytes())
        .with_context(|| format!("writing {}", p.display()))?;
    strandhead_folder::write::write_manifest(staging.path(), "simulate", "", Vec::new())?;
    staging.commit()?;
    if a.quiet {
        return Ok(());
    }
    eprintln!("strandhead simulate: {} frames → {} in {:.1} s", a.frames, a.out.display(), t0.elapsed().as_secs_f64());
    Ok(())
}
