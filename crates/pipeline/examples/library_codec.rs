//! Retrains the strand codec on the synthetic corpus plus hairstyle-library grooms grown on
//! real heads, with the root frames the pipeline uses (scalp normal + chart tangent), and
//! compares old and new codec on library grooms of prompts it did not train on.
//!
//! `cargo run --release -p strandhead-pipeline --example library_codec -- OUT.safetensors [STEPS]`
//! (≈ 10 min on 2 cores). Writes OUT.safetensors and OUT.report.json.

use strandhead_codec::corpus::{self, Corpus};
use strandhead_codec::{train, weights, RootFrame, StrandCodec, TrainConfig};

const TRAIN_PROMPTS: &[&str] = &[
    "A beautiful girl with delicate features and long, silky black wavy hair.",
    "A cheerful fat European man with a short, spiky light brown haircut.",
    "A confident black woman with a curly dark brown afro.",
    "A handsome American man with slicked-back sandy blonde hair.",
    "A kind grandmother with big ears and a silver curly bob hairstyle.",
    "A lively European boy with tousled light brown hair.",
    "A lively black girl with tight, curly dark brown hair.",
    "A mature European woman with a straight nose and medium-length, straight auburn hair.",
    "A middle-aged Hispanic woman with a strong jawline and medium-length, wavy magenta hair.",
    "A stylish African woman with a sleek, shoulder-length black bob haircut.",
    "A thin man with a sharp jawline and a spiky light brown mohawk hairstyle.",
    "A wise elderly European grandfather with wrinkles and a side-swept silver haircut.",
    "Michael Jordan with a short, neatly-trimmed black buzz cut.",
    "Taylor Swift with long, straight platinum blonde hair.",
];
const HELD_PROMPTS: &[&str] = &[
    "A sexy woman with full lips and long, wavy chestnut brown hair.",
    "A mature African man with deep-set eyes and a short, curly black afro.",
    "Emma Watson with a short, wavy brown bob.",
    "A muscular European man with a wide forehead and slicked-back black hair.",
];

fn library(prompt: &str, seed: u64, guides: usize, assets: &strandhead_head::Assets) -> Corpus {
    let spec = strandhead_spec::parse_prompt(prompt).unwrap();
    let head = strandhead_head::Head::build(&spec.head, assets).unwrap();
    let opts = strandhead_hair::GrowOptions { guides, points: 100, seed };
    let g = strandhead_hair::grow_guides(&head, &spec.hair, &opts).unwrap();
    let frames: Vec<RootFrame> = g
        .roots
        .iter()
        .map(|r| RootFrame::from_normal_tangent(r.normal, head.scalp.project(r.position).tangent).unwrap())
        .collect();
    Corpus::from_world(&g.strands, &frames, prompt).unwrap()
}

fn eval(codec: &StrandCodec, c: &Corpus) -> f64 {
    train::evaluate(codec, c).unwrap().0.mean_m * 1e3
}

/// Held-out table rows: per corpus (synthetic, then each held-out prompt) and class.
fn heldout_table(codec: &StrandCodec, held: &Corpus, held_lib: &[Corpus]) -> serde_json::Value {
    let mut rows = Vec::new();
    let names = std::iter::once("synthetic (8000, seed 1000004)").chain(HELD_PROMPTS.iter().copied());
    for (name, c) in names.zip(std::iter::once(held).chain(held_lib)) {
        let (all, by_class) = train::evaluate(codec, c).unwrap();
        let row = |class: &str, s: &strandhead_codec::train::ErrorStats| {
            serde_json::json!({"set": name, "class": class, "strands": s.strands, "mean_mm": s.mean_m * 1e3,
                "p95_mm": s.p95_m * 1e3, "curvature_abs_err": s.curvature_abs_err, "curvature_mean": s.curvature_mean})
        };
        rows.push(row("all", &all));
        for cs in &by_class {
            rows.push(row(cs.class.name(), &cs.stats));
        }
    }
    serde_json::Value::Array(rows)
}

fn main() {
    let mut a: Vec<String> = std::env::args().collect();
    // `--pca K`: fit the linear (PCA) codec of size K instead of training the MLP codec.
    let pca_k: Option<usize> = a.iter().position(|s| s == "--pca").map(|i| {
        let k = a[i + 1].parse().expect("--pca K");
        a.drain(i..i + 2);
        k
    });
    let out = std::path::PathBuf::from(a.get(1).expect("usage: library_codec [--pca K] OUT.safetensors [STEPS]"));
    let steps: usize = a.get(2).map(|s| s.parse().unwrap()).unwrap_or(2000);
    let assets = strandhead_head::Assets::locate_or_fetch(None).unwrap();
    let mut train_set = corpus::synthetic(60_000, 1);
    let held = corpus::synthetic(8_000, 1_000_004);
    for (i, p) in TRAIN_PROMPTS.iter().enumerate() {
        let c = library(p, i as u64, 3000, &assets);
        eprintln!("library: {p} → {} strands", c.len());
        train_set.extend(&c);
    }
    let held_lib: Vec<Corpus> = HELD_PROMPTS.iter().map(|p| library(p, 0, 3000, &assets)).collect();
    if let Some(k) = pca_k {
        let t = std::time::Instant::now();
        let space = if std::env::var("PCA_SPACE").as_deref() == Ok("displacements") {
            strandhead_codec::pca::PcaSpace::Displacements
        } else {
            strandhead_codec::pca::PcaSpace::Points
        };
        let pca = strandhead_codec::pca::Pca::fit(&train_set.disp, 0.005, space).unwrap();
        let codec = pca.to_codec(k, -6.0).unwrap();
        let secs = t.elapsed().as_secs_f64();
        weights::save(&codec, &out).unwrap();
        let json = serde_json::json!({"kind": "pca", "space": format!("{space:?}"), "latent": k, "train_strands": train_set.len(), "fit_seconds": secs,
            "explained_variance": pca.explained(k), "heldout": heldout_table(&codec, &held, &held_lib)});
        std::fs::write(out.with_extension("report.json"), serde_json::to_string_pretty(&json).unwrap()).unwrap();
        println!("{}", serde_json::to_string_pretty(&json).unwrap());
        return;
    }
    let cfg = TrainConfig {
        codec: strandhead_codec::CodecConfig { decoder_hidden: 256, encoder_hidden: 256, ..Default::default() },
        seed: 1,
        batch: 256,
        steps,
        lr: 1e-3,
        max_seconds: 1e9,
        ..TrainConfig::default()
    };
    eprintln!("training on {} strands", train_set.len());
    let (codec, report) = train::train(&cfg, &train_set, &held, |l| eprintln!("{l}")).unwrap();
    weights::save(&codec, &out).unwrap();
    let old = weights::load_default().unwrap();
    let rows: Vec<serde_json::Value> = HELD_PROMPTS
        .iter()
        .zip(&held_lib)
        .map(|(p, c)| serde_json::json!({"prompt": p, "strands": c.len(), "old_mm": eval(&old, c), "new_mm": eval(&codec, c)}))
        .collect();
    let synth_old = eval(&old, &held);
    let json = serde_json::json!({"train": report, "heldout_library": rows, "heldout_synthetic_old_mm": synth_old});
    let rp = out.with_extension("report.json");
    std::fs::write(&rp, serde_json::to_string_pretty(&json).unwrap()).unwrap();
    println!("{}", serde_json::to_string_pretty(&serde_json::json!({"heldout_library": json["heldout_library"], "synthetic_new_mm": report.heldout.mean_m * 1e3, "synthetic_old_mm": synth_old})).unwrap());
}
