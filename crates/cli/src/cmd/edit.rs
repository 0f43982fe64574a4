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
use strandhead_folder::{Contents, ReadFolder, WriteOptions};
use strandhead_head::Head;
use strandhead_pipeline::Regroom;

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
    /// Print nothing but errors.
    #[arg(long, short = 'q')]
    pub quiet: bool,
    /// The edit operations, applied in the order given (see the module notes).
    #[arg(trailing_var_arg = true, allow_hyphen_values = true, num_args = 1.., value_name = "OPS")]
    pub ops: Vec<String>,
}

/// Writes an edited or transferred groom as a full output folder (dense hair
/// re-interpolated from the guides, colours from the melanin model, metrics in report.json),
/// plus the command's `extra` files (name, JSON text).
pub(crate) fn write_regroomed(
    out: &Path,
    r: strandhead_pipeline::Regroom<'_>,
    extra: Vec<(String, String)>,
    quiet: bool,
) -> Result<()> {
    let config = r.config;
    let made_by = r.made_by;
    let mut g = strandhead_pipeline::regroom(r)?;
    let mut contents = Contents::generated(&g, config, made_by);
    contents.extra = extra.into_iter().map(|(n, t)| (n, t.into_bytes())).collect();
    let opts = WriteOptions { output: config.output.clone(), preview: true, turntable: false };
    let mut report = g.report.clone();
    let mut progress = crate::progress::make_progress(quiet);
    strandhead_folder::write_folder(
        out,
        &contents,
        Some(&mut report),
        &opts,
        progress.as_mut(),
        &AtomicBool::new(false),
    )?;
    g.report = report;
    if quiet {
        return Ok(());
    }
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
    let f = ReadFolder::read(&a.input, &assets)?;
    let edits = parse_ops(&a.ops, &f.head)?;
    let before = strandhead_pipeline::metrics::measure_guides(&f.head, &f.guides, &f.spec.hair, None);
    let mut groom = Groom::new(&f.head, f.guides, f.spec.hair.color.clone());
    let opts = EditOptions { seed: a.seed, fringe: f.spec.hair.fringe, ..Default::default() };
    let mut reports: Vec<EditReport> = Vec::new();
    let mut projected = 0;
    for e in &edits {
        let r = strandhead_edit::apply(&f.head, &mut groom, e, &opts)?;
        if !a.quiet {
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
        }
        projected += r.projected_points;
        reports.push(r);
    }
    let edits_json =
        serde_json::to_string_pretty(&serde_json::json!({ "input": a.input, "ops": a.ops, "edits": reports }))? + "\n";
    let r = Regroom {
        spec: f.spec,
        head: f.head,
        groom: &groom,
        dense_count: f.dense_count,
        config: &f.config,
        seed: f.seed ^ a.seed,
        metrics_before: before,
        projected_points: projected,
        made_by: "edit",
    };
    write_regroomed(&a.out, r, vec![("edits.json".into(), edits_json)], a.quiet)
}
