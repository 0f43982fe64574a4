//! `strandhead hair "<prompt>" -o OUT_DIR`: prompt → head + procedural hair, written
//! atomically as one folder (head.obj, scalp.obj, head.json, spec.json, hair_guides.data, hair.data, hair.usda,
//! metrics.json, preview.png).

use anyhow::{bail, Context, Result};
use rand::{Rng, SeedableRng};
use std::path::{Path, PathBuf};
use strandhead_hair::preview::{render_views, Scene};
use strandhead_hair::{densify, grow_guides, metrics, GrowOptions};
use strandhead_io::{ColorSpace, Groom, StrandColors, UsdOptions};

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
    /// Number of dense strands interpolated from the guides.
    #[arg(long, default_value_t = 30000)]
    pub dense: usize,
    /// Points per strand.
    #[arg(long, default_value_t = 100)]
    pub points: usize,
    /// Folder with the unpacked head assets (default: $STRANDHEAD_ASSETS, the cache, or fetch).
    #[arg(long)]
    pub assets: Option<PathBuf>,
}

pub fn run(a: Args) -> Result<()> {
    if a.strands == 0 || a.strands > 200_000 {
        bail!("--strands {}: use 1..=200000 guide strands", a.strands);
    }
    if a.dense == 0 || a.dense > 2_000_000 {
        bail!("--dense {}: use 1..=2000000 dense strands", a.dense);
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
        Some(densify(&head, &guides, a.dense, a.seed).context("interpolating dense hair")?)
    };
    let uv: Vec<_> = guides.roots.iter().map(|r| r.uv).collect();
    let m = metrics::measure(&head, &guides.strands, &uv, &spec.hair);

    let staging = crate::outdir::Staging::new(&a.out)?;
    write_all(staging.path(), &spec, &head, &guides, dense.as_ref(), &m, a.seed)?;
    staging.commit()?;
    eprintln!(
        "strandhead: {} ({} guides, {} dense) → {}; checks {}",
        spec.hair.style.name(),
        guides.strands.num_strands(),
        dense.as_ref().map_or(0, |d| d.strands.num_strands()),
        a.out.display(),
        if m.checks.all() { "all pass".to_string() } else { format!("FAILED: {}", m.checks.failed().join(", ")) }
    );
    Ok(())
}

/// Per-strand colours: the spec's colour with a small seeded lightness variation (real hair
/// is never one flat colour).
fn strand_colors(base: [f32; 3], n: usize, seed: u64) -> StrandColors {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0xc010);
    let rgb = (0..n)
        .map(|_| {
            let k = 1.0 + rng.gen_range(-0.06f32..0.06);
            base.map(|c| (c * k).clamp(0.0, 1.0))
        })
        .collect();
    StrandColors { rgb, space: ColorSpace::Srgb }
}

fn write_all(
    dir: &Path,
    spec: &strandhead_spec::Spec,
    head: &strandhead_head::Head,
    guides: &strandhead_hair::Guides,
    dense: Option<&strandhead_hair::Dense>,
    m: &metrics::HairMetrics,
    seed: u64,
) -> Result<()> {
    super::head::write_head_files(dir, &spec.prompt, head, &spec.decisions, &spec.ignored)?;
    let p = dir.join("spec.json");
    let json = serde_json::to_string_pretty(spec)?;
    strandhead_io::write_atomic(&p, json.as_bytes()).with_context(|| format!("writing {}", p.display()))?;
    let p = dir.join("hair_guides.data");
    strandhead_io::write_strands(&p, &guides.strands).with_context(|| format!("writing {}", p.display()))?;
    let empty = strandhead_geom::StrandSet::new();
    let dense_strands = dense.map_or(&empty, |d| &d.strands);
    let p = dir.join("hair.data");
    strandhead_io::write_strands(&p, dense_strands).with_context(|| format!("writing {}", p.display()))?;
    let mut groom = Groom::new(dense_strands.clone());
    groom.colors = Some(strand_colors(spec.hair.color.srgb, dense_strands.num_strands(), seed));
    groom.root_uv = dense.map(|d| d.roots.iter().map(|r| r.uv.to_array()).collect());
    let p = dir.join("hair.usda");
    strandhead_io::write_groom_with(&p, &groom, &UsdOptions::default())
        .with_context(|| format!("writing {}", p.display()))?;
    let p = dir.join("metrics.json");
    let json = serde_json::to_string_pretty(m)?;
    strandhead_io::write_atomic(&p, json.as_bytes()).with_context(|| format!("writing {}", p.display()))?;
    let scene = Scene {
        head: &head.mesh,
        skin_srgb: head.skin_srgb,
        hair: dense_strands,
        hair_srgb: spec.hair.color.srgb,
        surface: head,
    };
    let img = render_views(&scene, 320, 384);
    let p = dir.join("preview.png");
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png).context("encoding preview.png")?;
    strandhead_io::write_atomic(&p, &png).with_context(|| format!("writing {}", p.display()))?;
    Ok(())
}
