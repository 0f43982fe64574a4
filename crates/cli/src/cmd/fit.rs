//! `strandhead fit HAIR.data --head DIR -o OUT_DIR`: fits a neural scalp texture to a
//! groom on the head of DIR (a folder written by `strandhead hair`: its `spec.json` gives
//! the head, rebuilt with the head crate so every root gets its scalp UV and [T B N]
//! frame from `Scalp::project`). Writes `nst.safetensors`, `hair_guides.data` (the decoded
//! strands, same order as the input) and `fit_error.json`.

use anyhow::{bail, Context, Result};
use glam::{Vec2, Vec3};
use std::path::{Path, PathBuf};
use strandhead_codec::{fit_nst, weights, FitConfig, NstKind, RootFrame, POINTS};
use strandhead_geom::strands::resample_polyline_into;
use strandhead_geom::StrandSet;

#[derive(clap::Args)]
pub struct Args {
    /// The groom to fit (.data, .ply, .obj or .usda).
    pub hair: PathBuf,
    /// Head folder written by `strandhead hair` (reads its spec.json).
    #[arg(long)]
    pub head: PathBuf,
    /// Output folder (created if missing; files are written atomically).
    #[arg(short = 'o', long = "out")]
    pub out: PathBuf,
    /// Codec weights (default: the built-in assets/codec/codec.safetensors).
    #[arg(long)]
    pub codec: Option<PathBuf>,
    /// Latent map side length in texels.
    #[arg(long, default_value_t = 128)]
    pub resolution: usize,
    /// Adam steps.
    #[arg(long, default_value_t = 400)]
    pub steps: usize,
    /// Stop the optimisation after this many seconds.
    #[arg(long, default_value_t = 28.0)]
    pub max_seconds: f64,
    /// Map parameterisation: `direct` (optimise texels) or `fourier` (conv net on a
    /// Fourier encoding).
    #[arg(long, default_value = "direct")]
    pub kind: String,
    /// Initial Adam learning rate (dropped ×0.3 at 50 % and 80 % of the steps or of
    /// --max-seconds, whichever comes first).
    #[arg(long, default_value_t = 0.02)]
    pub lr: f64,
    /// Initialise the map by the smoothed least-squares solve of the encoder latents with
    /// this smoothness weight instead of the splat average (0: splat).
    #[arg(long, default_value_t = 0.0)]
    pub init_smoothness: f64,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Folder with the unpacked head assets (default: $STRANDHEAD_ASSETS, the cache, or fetch).
    #[arg(long)]
    pub assets: Option<PathBuf>,
}

pub fn run(a: Args) -> Result<()> {
    if !(a.lr.is_finite() && a.lr > 0.0) {
        bail!("--lr {}: must be positive and finite", a.lr);
    }
    if !(a.init_smoothness.is_finite() && a.init_smoothness >= 0.0) {
        bail!("--init-smoothness {}: must be zero or positive", a.init_smoothness);
    }
    let kind = match a.kind.as_str() {
        "direct" => NstKind::Direct,
        "fourier" => NstKind::Fourier { frequencies: 6, hidden: 64 },
        k => bail!("--kind {k}: expected `direct` or `fourier`"),
    };
    let codec = match &a.codec {
        Some(p) => weights::load(p).context("loading the codec")?,
        None => weights::load_default().context("loading the built-in codec")?,
    };
    let raw = strandhead_io::read_strands(&a.hair).with_context(|| format!("reading {}", a.hair.display()))?;
    if raw.is_empty() {
        bail!("{}: no strands to fit", a.hair.display());
    }
    let strands = resample_all(&raw, &a.hair)?;

    let spec_path = a.head.join("spec.json");
    let spec_text = std::fs::read_to_string(&spec_path)
        .with_context(|| format!("--head {}: reading spec.json", a.head.display()))?;
    let spec: strandhead_spec::Spec =
        serde_json::from_str(&spec_text).with_context(|| format!("{}: not a strandhead spec", spec_path.display()))?;
    let assets = strandhead_head::Assets::locate_or_fetch(a.assets.as_deref()).context("locating the head assets")?;
    let head = strandhead_head::Head::build(&spec.head, &assets).context("rebuilding the head from spec.json")?;

    let mut uvs: Vec<Vec2> = Vec::with_capacity(strands.num_strands());
    let mut frames: Vec<RootFrame> = Vec::with_capacity(strands.num_strands());
    let mut far = 0usize;
    for (i, s) in strands.iter().enumerate() {
        let sp = head.scalp.project(s[0]);
        if sp.position.distance(s[0]) > 0.01 {
            far += 1;
        }
        uvs.push(sp.uv.clamp(Vec2::ZERO, Vec2::ONE));
        frames.push(
            RootFrame::from_normal_tangent(sp.normal, sp.tangent)
                .with_context(|| format!("strand {i}: degenerate scalp frame at its root"))?,
        );
    }
    if far > 0 {
        eprintln!("fit: warning: {far} roots are more than 1 cm from the scalp of {}", a.head.display());
    }
    let cfg = FitConfig {
        resolution: a.resolution,
        steps: a.steps,
        max_seconds: a.max_seconds,
        kind,
        lr: a.lr,
        init_solve_smoothness: if a.init_smoothness > 0.0 { Some(a.init_smoothness) } else { None },
        seed: a.seed,
        ..FitConfig::default()
    };
    let (nst, report) =
        fit_nst(&codec, &strands, &uvs, &frames, &cfg, |l| eprintln!("fit: {l}")).context("fitting the NST")?;
    let roots: Vec<Vec3> = strands.iter().map(|s| s[0]).collect();
    let decoded = nst.decode(&codec, &uvs, &roots, &frames).context("decoding the fitted NST")?;

    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let p = a.out.join("nst.safetensors");
    nst.save(&p).with_context(|| format!("writing {}", p.display()))?;
    let p = a.out.join("hair_guides.data");
    strandhead_io::write_strands(&p, &decoded).with_context(|| format!("writing {}", p.display()))?;
    let p = a.out.join("fit_error.json");
    let json = serde_json::to_string_pretty(&serde_json::json!({
        "input": a.hair.display().to_string(),
        "head": a.head.display().to_string(),
        "roots_off_scalp_over_1cm": far,
        "report": report,
    }))?;
    strandhead_io::write_atomic(&p, json.as_bytes()).with_context(|| format!("writing {}", p.display()))?;
    eprintln!(
        "fit: {} strands, mean error {:.3} mm (p95 {:.3} mm) after {} steps in {:.1} s → {}",
        report.strands,
        report.final_error.mean_m * 1e3,
        report.final_error.p95_m * 1e3,
        report.steps_done,
        report.seconds,
        a.out.display()
    );
    Ok(())
}

/// Every strand resampled to 100 points by arc length, in input order; a strand that
/// cannot be (fewer than 2 points, zero length) is an error naming it.
fn resample_all(raw: &StrandSet, path: &Path) -> Result<StrandSet> {
    let mut out = StrandSet::with_capacity(raw.num_strands(), raw.num_strands() * POINTS);
    let mut buf = Vec::with_capacity(POINTS);
    for (i, s) in raw.iter().enumerate() {
        if s.len() < 2 || strandhead_geom::strands::polyline_length(s) <= 0.0 || s.iter().any(|p| !p.is_finite()) {
            bail!(
                "{}: strand {i} has {} points / zero length / non-finite points; it cannot be encoded",
                path.display(),
                s.len()
            );
        }
        buf.clear();
        resample_polyline_into(s, POINTS, &mut buf);
        out.push_strand(&buf);
    }
    Ok(out)
}
