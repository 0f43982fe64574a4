//! `strandhead edit IN_DIR -o OUT_DIR OPS...`: strand-level edits of a generated folder,
//! applied in order, written as a folder with the same layout (through `generate`'s writer).
//!
//! OPS: `--cut LENGTH_M`, `--cut-plane HEIGHT_M` (trim below a horizontal plane this far
//! above the chin), `--scale-length F`, `--curl C_TARGET`, `--straighten`, `--recolor
//! NAME|#RRGGBB`, `--thin F`, `--densify N`, `--comb DIR` (front|back|left|right|up|down or
//! X,Y,Z), and `--region front|back|left|right|top|all`, which restricts the operations after
//! it (until the next `--region`).

use anyhow::{anyhow, bail, Context, Result};
use glam::Vec3;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use strandhead_edit::{Edit, EditOptions, EditReport, Groom, Op, Region};
use strandhead_geom::StrandSet;
use strandhead_head::Head;
use strandhead_pipeline::{Acceptance, ColourModel, Config, Generated, LossRecord, Report};
use strandhead_spec::Spec;

/// The operations, for `strandhead edit --help`.
pub const OPS_HELP: &str = "Operations (applied in the order given; options go before them):
  --cut LENGTH_M          trim every strand to at most LENGTH_M
  --cut-plane HEIGHT_M    trim below a horizontal plane HEIGHT_M above the chin (bob line)
  --scale-length F        trim to F*L (F < 1) or grow the tips on (F > 1)
  --curl C_TARGET         re-optimise each strand's mean curvature to C_TARGET (L_cur per strand)
  --straighten            the same with the straight target 0.02
  --recolor NAME|#RRGGBB  a colour word (\"honey blonde\", \"auburn\", ...) or hex
  --thin F                remove the fraction F of the strands (seeded)
  --densify N             add N guides between neighbouring ones
  --comb DIR              bend near the roots towards front|back|left|right|up|down|X,Y,Z
  --region R              front|back|left|right|top|all: restricts the operations after it

Example: strandhead edit long -o bob --region front --cut 0.1 --region all --comb back";

#[derive(clap::Args)]
pub struct Args {
    /// A folder written by `strandhead generate` (or `edit` / `transfer`).
    pub input: PathBuf,
    /// Output folder (written atomically).
    #[arg(short = 'o', long = "out")]
    pub out: PathBuf,
    /// Seed for the edits' random choices (thin, densify) and the dense hair.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Folder with the unpacked head assets (default: $STRANDHEAD_ASSETS, the cache, or fetch).
    #[arg(long)]
    pub assets: Option<PathBuf>,
    /// The edit operations, applied in the order given (see the module notes).
    #[arg(trailing_var_arg = true, allow_hyphen_values = true, num_args = 1.., value_name = "OPS")]
    pub ops: Vec<String>,
}

/// A generated folder read back.
pub(crate) struct Folder {
    pub spec: Spec,
    pub head: Head,
    pub guides: StrandSet,
    pub dense_count: usize,
    pub config: Config,
    pub seed: u64,
}

pub(crate) fn read_folder(dir: &Path, assets: &strandhead_head::Assets) -> Result<Folder> {
    if !dir.is_dir() {
        bail!("{}: not a folder", dir.display());
    }
    let read = |name: &str| -> Result<String> {
        let p = dir.join(name);
        std::fs::read_to_string(&p).with_context(|| format!("reading {}", p.display()))
    };
    let spec: Spec = serde_json::from_str(&read("spec.json")?)
        .with_context(|| format!("parsing {}", dir.join("spec.json").display()))?;
    let head_json: serde_json::Value = serde_json::from_str(&read("head.json")?)
        .with_context(|| format!("parsing {}", dir.join("head.json").display()))?;
    let attrs =
        head_json.get("attributes").ok_or_else(|| anyhow!("{}: no \"attributes\"", dir.join("head.json").display()))?;
    let head_spec: strandhead_spec::head_words::HeadSpec = serde_json::from_value(attrs.clone())
        .with_context(|| format!("{}: \"attributes\" is not a head spec", dir.join("head.json").display()))?;
    let head = Head::build(&head_spec, assets).context("rebuilding the head from head.json")?;
    let p = dir.join("hair_guides.data");
    let guides = strandhead_io::read_strands(&p).with_context(|| format!("reading {}", p.display()))?;
    guides.check_finite().with_context(|| format!("{}", p.display()))?;
    let p = dir.join("hair.data");
    let dense_count = if p.exists() {
        strandhead_io::read_strands(&p).with_context(|| format!("reading {}", p.display()))?.num_strands()
    } else {
        0
    };
    let config = match std::fs::read_to_string(dir.join("config.toml")) {
        Ok(t) => Config::from_toml(&t, &dir.join("config.toml").display().to_string())?,
        Err(_) => Config::default(),
    };
    let seed = std::fs::read_to_string(dir.join("report.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| v.get("seed").and_then(|s| s.as_u64()))
        .unwrap_or(0);
    Ok(Folder { spec, head, guides, dense_count, config, seed })
}

/// Writes `groom` on `head` as a full output folder through `generate::write_outputs`
/// (dense hair re-interpolated from the guides, colours from the melanin model, metrics in
/// report.json), plus `extra` files (name, JSON).
#[allow(clippy::too_many_arguments)] // one call site each in edit and transfer; a struct would only rename them
pub(crate) fn write_folder(
    out: &Path,
    mut spec: Spec,
    head: Head,
    groom: &Groom,
    dense_count: usize,
    config: &Config,
    seed: u64,
    metrics_before: strandhead_pipeline::Metrics,
    projected_points: usize,
    guidance: &str,
    extra: &[(&str, String)],
) -> Result<()> {
    spec.hair.color = groom.color.clone();
    let guides = groom.to_guides(&head, &spec.hair)?;
    let dense = if dense_count > 0 && guides.strands.num_strands() > 0 {
        Some(strandhead_hair::densify(&head, &guides, dense_count, seed).context("interpolating dense hair")?)
    } else {
        None
    };
    let colours = ColourModel::new(&spec.hair.color, &config.colour)
        .strands(dense.as_ref().map_or(0, |d| d.strands.num_strands()), seed);
    let m = strandhead_pipeline::metrics::measure_guides(&head, &guides.strands, &spec.hair, None);
    let acceptance = Acceptance::new(&m, spec.hair.fringe, true);
    let report = Report {
        prompt: spec.prompt.clone(),
        seed,
        spec: spec.clone(),
        metrics: m,
        init_metrics: metrics_before.clone(),
        library_metrics: metrics_before,
        loss_curve: Vec::new(),
        losses_init: LossRecord::default(),
        losses_final: LossRecord::default(),
        acceptance,
        fit: None,
        bbox: None,
        guidance: guidance.to_string(),
        projected_points,
        stage_losses: Vec::new(),
        curvature_search: None,
        timings_s: Default::default(),
        version: env!("CARGO_PKG_VERSION").to_string(),
    };
    let mut g = Generated { spec, head, library: guides.clone(), guides, dense, colours, nst: None, report };
    let staging = crate::outdir::Staging::new(out)?;
    let cancel = AtomicBool::new(false);
    super::generate::write_outputs(staging.path(), &mut g, config, false, &mut strandhead_pipeline::Silent, &cancel)?;
    for (name, text) in extra {
        strandhead_io::write_atomic(&staging.path().join(name), text.as_bytes())
            .with_context(|| format!("writing {name}"))?;
    }
    staging.commit()?;
    let m = &g.report.metrics;
    eprintln!(
        "strandhead: {} guides, {} dense → {}; CS_ori {:.3}, C_mean {:.3}, collision {:.4}, face {:.4}",
        g.guides.strands.num_strands(),
        g.dense.as_ref().map_or(0, |d| d.strands.num_strands()),
        out.display(),
        m.cs_ori,
        m.c_mean,
        m.collision_fraction,
        m.face_fraction
    );
    Ok(())
}

fn parse_direction(s: &str) -> Result<Vec3> {
    Ok(match s.to_ascii_lowercase().as_str() {
        "front" | "forward" => Vec3::Z,
        "back" | "backward" => Vec3::NEG_Z,
        "left" => Vec3::X,
        "right" => Vec3::NEG_X,
        "up" => Vec3::Y,
        "down" => Vec3::NEG_Y,
        other => {
            let v: Vec<f32> = other
                .split(',')
                .map(|c| c.trim().parse::<f32>())
                .collect::<Result<_, _>>()
                .map_err(|_| anyhow!("--comb {s:?}: use front|back|left|right|up|down or X,Y,Z"))?;
            if v.len() != 3 || Vec3::new(v[0], v[1], v[2]).length() < 1e-6 {
                bail!("--comb {s:?}: need three numbers, not all zero");
            }
            Vec3::new(v[0], v[1], v[2])
        }
    })
}

/// Parses the OPS list into edits (in order).
pub fn parse_ops(ops: &[String], head: &Head) -> Result<Vec<Edit>> {
    let mut edits = Vec::new();
    let mut region = Region::All;
    let mut it = ops.iter();
    while let Some(flag) = it.next() {
        let mut value = |what: &str| -> Result<&String> { it.next().ok_or_else(|| anyhow!("{flag}: missing {what}")) };
        let num =
            |v: &str, f: &str| -> Result<f32> { v.parse::<f32>().map_err(|_| anyhow!("{f} {v:?}: not a number")) };
        let op = match flag.as_str() {
            "--region" => {
                let v = value("front|back|left|right|top|all")?;
                region = Region::from_name(v).ok_or_else(|| anyhow!("--region {v:?}: use front|back|left|right|top|all"))?;
                continue;
            }
            "--cut" => Op::Cut { max_length_m: num(value("LENGTH_M")?, flag)? },
            "--cut-plane" => {
                let h = num(value("HEIGHT_M (above the chin)")?, flag)?;
                Op::CutPlane { point: head.landmarks.chin + Vec3::Y * h, normal: Vec3::Y }
            }
            "--scale-length" => Op::ScaleLength { factor: num(value("F")?, flag)? },
            "--curl" => Op::Curl { c_target: num(value("C_TARGET")?, flag)? },
            "--straighten" => Op::Straighten,
            "--recolor" => Op::Recolor(strandhead_edit::parse_color(value("NAME|#RRGGBB")?)?),
            "--thin" => Op::Thin { fraction: num(value("F")?, flag)? },
            "--densify" => {
                let v = value("N")?;
                Op::Densify { count: v.parse().map_err(|_| anyhow!("--densify {v:?}: not a whole number"))? }
            }
            "--comb" => Op::Comb { direction: parse_direction(value("DIR")?)?, length_m: 0.06 },
            other => bail!("{other:?}: not an edit operation (--cut, --cut-plane, --scale-length, --curl, --straighten, --recolor, --thin, --densify, --comb, --region)"),
        };
        edits.push(Edit { op, region });
    }
    if edits.is_empty() {
        bail!("no edit operations given (e.g. --cut 0.1)");
    }
    Ok(edits)
}

pub fn run(a: Args) -> Result<()> {
    let assets = strandhead_head::Assets::locate_or_fetch(a.assets.as_deref()).context("locating the head assets")?;
    let f = read_folder(&a.input, &assets)?;
    let edits = parse_ops(&a.ops, &f.head)?;
    let before = strandhead_pipeline::metrics::measure_guides(&f.head, &f.guides, &f.spec.hair, None);
    let mut groom = Groom::new(&f.head, f.guides, f.spec.hair.color.clone());
    let opts = EditOptions { seed: a.seed, fringe: f.spec.hair.fringe, ..Default::default() };
    let mut reports: Vec<EditReport> = Vec::new();
    let mut projected = 0;
    for e in &edits {
        let r = strandhead_edit::apply(&f.head, &mut groom, e, &opts)?;
        eprintln!(
            "edit: {} ({}; {} strands): C_mean {:.3} → {:.3}, mean length {:.3} → {:.3} m",
            r.op,
            r.region.name(),
            r.selected,
            r.c_mean_before,
            r.c_mean_after,
            r.mean_length_before_m,
            r.mean_length_after_m
        );
        projected += r.projected_points;
        reports.push(r);
    }
    let edits_json =
        serde_json::to_string_pretty(&serde_json::json!({ "input": a.input, "ops": a.ops, "edits": reports }))? + "\n";
    write_folder(
        &a.out,
        f.spec,
        f.head,
        &groom,
        f.dense_count,
        &f.config,
        f.seed ^ a.seed,
        before,
        projected,
        "edit",
        &[("edits.json", edits_json)],
    )
}
