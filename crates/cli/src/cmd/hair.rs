//! `strandhead hair "<prompt>" -o OUT_DIR`: prompt → head + procedural hair, written
//! atomically as one folder (head.obj, spec.json, hair_guides.data, hair.data, hair.usda,
//! metrics.json, preview.png).

use anyhow::{bail, Context, Result};
use rand::{Rng, SeedableRng};
use std::path::{Path, PathBuf};
use strandhead_hair::preview::{render_views, Scene};
use strandhead_hair::{densify, grow_guides, metrics, GrowOptions};
use strandhead_io::{ColorSpace, Groom, MeshExtras, StrandColors, UsdOptions, VertexColors};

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

    let out = a.out.clone();
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&parent).with_context(|| format!("creating {}", parent.display()))?;
    let name = out.file_name().with_context(|| format!("-o {}: not a folder name", out.display()))?;
    let tmp = parent.join(format!(".{}.tmp-{}", name.to_string_lossy(), std::process::id()));
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).with_context(|| format!("removing stale {}", tmp.display()))?;
    }
    std::fs::create_dir(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
    let written = write_all(&tmp, &spec, &head, &guides, dense.as_ref(), &m, a.seed);
    if let Err(e) = written {
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(e);
    }
    replace_dir(&tmp, &out)?;
    eprintln!(
        "strandhead: {} ({} guides, {} dense) → {}; checks {}",
        spec.hair.style.name(),
        guides.strands.num_strands(),
        dense.as_ref().map_or(0, |d| d.strands.num_strands()),
        out.display(),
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
    let skin = vec![head.skin_srgb; head.mesh.positions.len()];
    let extras = MeshExtras {
        normals: Some(&head.normals),
        colors: Some(VertexColors { rgb: &skin, space: ColorSpace::Srgb }),
        ..Default::default()
    };
    let p = dir.join("head.obj");
    strandhead_io::write_mesh(&p, &head.mesh, &extras).with_context(|| format!("writing {}", p.display()))?;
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

/// Puts the finished folder `tmp` at `out`, replacing an existing folder only once the new
/// one is complete.
fn replace_dir(tmp: &Path, out: &Path) -> Result<()> {
    if out.exists() {
        if !out.is_dir() {
            let _ = std::fs::remove_dir_all(tmp);
            bail!("-o {}: exists and is not a folder", out.display());
        }
        let old = out.with_file_name(format!(
            ".{}.old-{}",
            out.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default(),
            std::process::id()
        ));
        std::fs::rename(out, &old).with_context(|| format!("moving the old {} aside", out.display()))?;
        std::fs::rename(tmp, out).with_context(|| format!("renaming into {}", out.display()))?;
        std::fs::remove_dir_all(&old).with_context(|| format!("removing the old {}", old.display()))?;
    } else {
        std::fs::rename(tmp, out).with_context(|| format!("renaming into {}", out.display()))?;
    }
    Ok(())
}
