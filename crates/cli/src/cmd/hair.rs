//! `strandhead hair "<prompt>" -o OUT_DIR`: prompt → head + procedural hair (no
//! optimisation), written atomically through strandhead-folder with generate's layout
//! (head files, spec.json, the scalp group's files, hair.usda, preview.png) plus metrics.json.

use anyhow::{bail, Context, Result};
use rand::{Rng, SeedableRng};
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use strandhead_folder::{Contents, GroupKind, HairGroup, WriteOptions};
use strandhead_hair::{densify, grow_guides, metrics, GrowOptions};
use strandhead_pipeline::StrandColour;

#[derive(clap::Args)]
pub struct Args {
    /// The prompt, e.g. "A woman with long wavy chestnut brown hair".
    pub prompt: String,
    /// Output folder (created; an existing one is replaced only after the new one is complete).
    #[arg(short = 'o', long = "out")]
    pub out: PathBuf,
    /// Seed for every random choice.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Number of guide strands.
    #[arg(long, default_value_t = 3000)]
    pub strands: usize,
    /// Number of dense strands interpolated from the guides (default: 120 per cm² of the
    /// measured scalp area, as generate).
    #[arg(long)]
    pub dense: Option<usize>,
    /// Points per strand.
    #[arg(long, default_value_t = 100)]
    pub points: usize,
    /// Folder with the unpacked head assets (default: $STRANDHEAD_ASSETS, the cache, or fetch).
    #[arg(long)]
    pub assets: Option<PathBuf>,
    /// Print nothing but errors.
    #[arg(long, short = 'q')]
    pub quiet: bool,
}

pub fn run(a: Args) -> Result<()> {
    if a.strands == 0 || a.strands > 200_000 {
        bail!("--strands {}: use 1..=200000 guide strands", a.strands);
    }
    if let Some(d) = a.dense {
        if d == 0 || d > 2_000_000 {
            bail!("--dense {d}: use 1..=2000000 dense strands");
        }
    }
    if a.points < 3 || a.points > 1000 {
        bail!("--points {}: use 3..=1000 points per strand", a.points);
    }
    let spec = strandhead_spec::parse_prompt(&a.prompt).context("reading the prompt")?;
    let assets = strandhead_head::Assets::locate_or_fetch(a.assets.as_deref()).context("locating the head assets")?;
    let head = strandhead_head::Head::build(&spec.head, &assets).context("building the head")?;
    let opts = GrowOptions { guides: a.strands, points: a.points, seed: a.seed };
    let guides = grow_guides(&head, &spec.hair, &opts).context("growing the guide strands")?;
    let dense = if spec.hair.is_bald() {
        None
    } else {
        let count =
            a.dense.unwrap_or_else(|| strandhead_pipeline::config::DenseConfig::default().count(head.scalp.area));
        Some(densify(&head, &guides, count, a.seed).context("interpolating dense hair")?)
    };
    let uv: Vec<_> = guides.roots.iter().map(|r| r.uv).collect();
    let m = metrics::measure(&head, &guides.strands, &uv, &spec.hair);

    let n = dense.as_ref().map_or(0, |d| d.strands.num_strands());
    let colours = strand_colours(spec.hair.color.srgb, n, a.seed);
    let scalp = HairGroup {
        kind: GroupKind::Scalp,
        guides: &guides.strands,
        dense: dense.as_ref().map_or(strandhead_folder::write::no_strands(), |d| &d.strands),
        root_uv: dense.as_ref().map(|d| d.roots.iter().map(|r| r.uv.to_array()).collect()),
        colours: &colours,
        area_m2: head.scalp.area,
    };
    let contents = Contents {
        written_by: "hair",
        prompt: &spec.prompt,
        head: Some(&head),
        decisions: &spec.decisions,
        ignored: &spec.ignored,
        spec: Some(&spec),
        groups: vec![scalp],
        extra: vec![("metrics.json".into(), serde_json::to_string_pretty(&m)?.into_bytes())],
        ..Default::default()
    };
    let opts = WriteOptions { turntable: false, ..Default::default() };
    let mut progress = crate::progress::make_progress(a.quiet);
    strandhead_folder::write_folder(&a.out, &contents, None, &opts, progress.as_mut(), &AtomicBool::new(false))?;
    if a.quiet {
        return Ok(());
    }
    eprintln!(
        "strandhead: {} ({} guides, {} dense) → {}; checks {}",
        spec.hair.style.name(),
        guides.strands.num_strands(),
        n,
        a.out.display(),
        if m.checks.all() { "all pass".to_string() } else { format!("FAILED: {}", m.checks.failed().join(", ")) }
    );
    Ok(())
}

/// Per-strand colours (linear, the same at root and tip): the spec's colour with a small
/// seeded lightness variation (real hair is never one flat colour).
fn strand_colours(base_srgb: [f32; 3], n: usize, seed: u64) -> Vec<StrandColour> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0xc010);
    (0..n)
        .map(|_| {
            let k = 1.0 + rng.gen_range(-0.06f32..0.06);
            let c = base_srgb.map(|c| strandhead_io::srgb_to_linear((c * k).clamp(0.0, 1.0)));
            StrandColour { root: c, tip: c }
        })
        .collect()
}
