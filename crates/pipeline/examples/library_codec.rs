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

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let out = std::path::PathBuf::from(a.get(1).expect("usage: library_codec OUT.safetensors [STEPS]"));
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
