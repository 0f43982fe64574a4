//! `strandhead bench ...`: micro-benchmarks, each printing one JSON line on stdout.
//!
//! To add a benchmark: a variant of [`BenchCommand`] with its own `clap::Args` struct, a
//! `run_<name>` function that prints one JSON line, and a match arm in [`run`]. Shared
//! helpers: [`median_ms`] (timing) and [`print_json`].

use anyhow::bail;
use glam::Vec3;
use serde_json::json;
use std::time::Instant;
use strandhead_geom::prism::{self, PrismConfig, Radius, StrandMesh};
use strandhead_geom::prism_bench::{copy_bandwidth_gbs, synthetic_groom, SYNTHETIC_CENTER};

// Parsed once per process: the size of the generate variant (its flags) does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(clap::Subcommand)]
pub enum BenchCommand {
    /// Differentiable prismatization, forward and backward, on a seeded synthetic groom.
    /// forward_ms is the steady state of an optimisation loop: positions and normals
    /// rewritten into a reused mesh (faces and ids are built once, before timing);
    /// backward_ms maps dL/dvertices to dL/dpoints and dL/dradius.
    Prism(PrismArgs),
    /// Memory copy bandwidth (read + written bytes per second, all cores): the
    /// denominator of the kernels' memory-bandwidth floor.
    Copy(CopyArgs),
    /// Rasteriser: normal pass forward and backward of a head plus K = 4 prism strands.
    Render(super::render::BenchArgs),
    /// The whole default `generate` (every output at full density) into a scratch folder:
    /// wall time, the stage breakdown, the write stage, the folder's file sizes and the peak
    /// resident memory.
    Generate(GenerateBenchArgs),
}

#[derive(clap::Args)]
pub struct GenerateBenchArgs {
    /// The prompt.
    #[arg(default_value = "A confident black woman with a curly dark brown afro")]
    pub prompt: String,
    /// Where the folder goes (kept; default: a scratch folder removed afterwards).
    #[arg(short = 'o', long = "out")]
    pub out: Option<std::path::PathBuf>,
    /// The run's options, as for generate.
    #[command(flatten)]
    pub opts: super::generate::GenerateOptions,
}

#[derive(clap::Args)]
pub struct PrismArgs {
    #[arg(long, default_value_t = 3000)]
    pub strands: usize,
    #[arg(long, default_value_t = 100)]
    pub points: usize,
    #[arg(long, default_value_t = 4)]
    pub sides: usize,
    /// Timed runs of each pass (the median is reported).
    #[arg(long, default_value_t = 31, value_parser = clap::value_parser!(u32).range(20..=10_000))]
    pub runs: u32,
    /// Seed of the synthetic groom.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

#[derive(clap::Args)]
pub struct CopyArgs {
    /// Buffer size in MiB (keep it well above the last-level cache).
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u64).range(1..=8192))]
    pub mib: u64,
    #[arg(long, default_value_t = 21, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub runs: u32,
}

pub fn run(c: BenchCommand) -> anyhow::Result<()> {
    match c {
        BenchCommand::Prism(a) => run_prism(a),
        BenchCommand::Copy(a) => run_copy(a),
        BenchCommand::Render(a) => super::render::run_bench(a),
        BenchCommand::Generate(a) => run_generate(a),
    }
}

fn run_generate(a: GenerateBenchArgs) -> anyhow::Result<()> {
    let scratch = std::env::temp_dir().join(format!("strandhead-bench-generate-{}", std::process::id()));
    let out = a.out.clone().unwrap_or_else(|| scratch.clone());
    let mut opts = a.opts;
    opts.quiet = true;
    let ga = super::generate::Args { prompt: a.prompt.clone(), out: out.clone(), opts };
    let cancel = std::sync::atomic::AtomicBool::new(false);
    let t = Instant::now();
    let g = super::generate::run_with(&ga, None, &cancel)?;
    let wall = t.elapsed().as_secs_f64();
    let manifest = strandhead_folder::read::read_manifest(&out)?;
    let files: serde_json::Map<String, serde_json::Value> =
        manifest.iter().flat_map(|m| &m.files).map(|f| (f.name.clone(), json!(f.bytes))).collect();
    let r = &g.report;
    print_json(&json!({
        "prompt": a.prompt,
        "wall_s": round3(wall),
        "stages_s": r.timings_s.iter().map(|(k, v)| (k.clone(), json!(round3(*v)))).collect::<serde_json::Map<_, _>>(),
        "write_s": r.timings_s.get("write").map(|v| round3(*v)),
        "hair_groups": r.hair_groups,
        "files_bytes": files,
        "peak_rss_mb": peak_rss_mb(),
        "threads": rayon_threads(),
    }));
    if a.out.is_none() {
        let _ = std::fs::remove_dir_all(&scratch);
    }
    Ok(())
}

/// Peak resident memory of this process so far (Linux `VmHWM`), in MB.
fn peak_rss_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let kb: f64 = status.lines().find(|l| l.starts_with("VmHWM:"))?.split_whitespace().nth(1)?.parse().ok()?;
    Some((kb / 1024.0).round())
}

/// Median wall time of `runs` calls of `f`, in milliseconds (after one warm-up call).
pub fn median_ms(runs: u32, mut f: impl FnMut() -> anyhow::Result<()>) -> anyhow::Result<f64> {
    f()?;
    let mut t = Vec::with_capacity(runs as usize);
    for _ in 0..runs {
        let start = Instant::now();
        f()?;
        t.push(start.elapsed().as_secs_f64() * 1e3);
    }
    t.sort_by(f64::total_cmp);
    Ok(t[t.len() / 2])
}

/// Prints one JSON value on one line.
pub fn print_json(v: &serde_json::Value) {
    println!("{v}");
}

/// Vertex count above which the benchmark refuses (about 1.2 GB of positions and normals).
const MAX_BENCH_VERTICES: usize = 50_000_000;

fn run_prism(a: PrismArgs) -> anyhow::Result<()> {
    if a.strands == 0 || a.points < 2 || a.sides < 2 {
        bail!("need --strands ≥ 1, --points ≥ 2, --sides ≥ 2 (got {}, {}, {})", a.strands, a.points, a.sides);
    }
    let per_strand = prism::vertices_per_strand(a.points, a.sides);
    if a.strands.saturating_mul(per_strand) > MAX_BENCH_VERTICES {
        bail!("{} strands × {per_strand} vertices exceeds the benchmark limit of {MAX_BENCH_VERTICES}", a.strands);
    }
    let hair = synthetic_groom(a.strands, a.points, a.seed);
    let cfg = PrismConfig { sides: a.sides, center: SYNTHETIC_CENTER };
    let radius = Radius::Uniform(0.001);
    let mut mesh = StrandMesh::new();
    let forward_ms =
        median_ms(a.runs, || Ok(prism::prismatize_into(hair.points(), a.points, radius, &cfg, &mut mesh)?))?;
    // A deterministic upstream gradient with every vertex non-zero.
    let grad_v: Vec<Vec3> =
        (0..mesh.positions().len()).map(|i| Vec3::new((i % 7) as f32 - 3.0, 1.0, (i % 5) as f32 - 2.0)).collect();
    let mut grad_p = vec![Vec3::ZERO; hair.num_points()];
    let mut grad_w = vec![0.0f32; a.strands];
    let backward_ms = median_ms(a.runs, || {
        Ok(prism::prism_backward_into(hair.points(), a.points, radius, &cfg, &grad_v, &mut grad_p, &mut grad_w)?)
    })?;
    if !grad_p.iter().all(|g| g.is_finite()) {
        bail!("backward produced non-finite gradients");
    }
    // Written by hand to keep the documented key order (serde_json sorts keys).
    println!(
        "{{\"strands\":{},\"points\":{},\"sides\":{},\"forward_ms\":{},\"backward_ms\":{}}}",
        a.strands,
        a.points,
        a.sides,
        round3(forward_ms),
        round3(backward_ms)
    );
    Ok(())
}

fn run_copy(a: CopyArgs) -> anyhow::Result<()> {
    let bytes = (a.mib as usize) << 20;
    let gbs = copy_bandwidth_gbs(bytes, a.runs as usize);
    print_json(&json!({ "bytes": bytes, "threads": rayon_threads(), "copy_gb_s": round3(gbs) }));
    Ok(())
}

fn rayon_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

fn round3(x: f64) -> f64 {
    (x * 1e3).round() / 1e3
}
