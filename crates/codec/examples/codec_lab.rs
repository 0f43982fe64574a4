//! Architecture experiments for docs/CODEC.md: decoder speed and short training runs.
//!
//! `cargo run -p strandhead-codec --profile test --example codec_lab -- speed HIDDEN LAYERS SKIP`
//! `cargo run -p strandhead-codec --release --example codec_lab -- committed` (the committed codec)
//! `cargo run -p strandhead-codec --profile test --example codec_lab -- train HIDDEN LAYERS SKIP STEPS`
use candle_core::{Device, Tensor, Var};
use std::time::Instant;
use strandhead_codec::{corpus, train, CodecConfig, StrandCodec, TrainConfig};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    if a[1] == "pieces" {
        pieces();
        return;
    }
    if a[1] == "fit" {
        fit(&a);
        return;
    }
    if a[1] == "committed" {
        let codec = strandhead_codec::weights::load_default().unwrap();
        println!("{}", fast_speed(&codec, 3000, 50));
        return;
    }
    let hidden: usize = a[2].parse().unwrap();
    let layers: usize = a[3].parse().unwrap();
    let skip = a[4] == "1";
    let cfg = CodecConfig {
        decoder_hidden: hidden,
        decoder_layers: layers,
        encoder_hidden: hidden,
        linear_skip: skip,
        ..CodecConfig::default()
    };
    match a[1].as_str() {
        "speed" => {
            let codec = StrandCodec::init(cfg.clone(), 1).unwrap();
            let z = Var::from_tensor(&Tensor::randn(0f32, 1.0, (3000, 64), &Device::Cpu).unwrap()).unwrap();
            let mut times = Vec::new();
            for _ in 0..30 {
                let t = Instant::now();
                let p = codec.decode_local(z.as_tensor()).unwrap();
                let loss = p.sqr().unwrap().mean_all().unwrap();
                let g = loss.backward().unwrap();
                assert!(g.get(z.as_tensor()).is_some());
                times.push(t.elapsed().as_secs_f64() * 1e3);
            }
            times.sort_by(f64::total_cmp);
            // The hand-written path on the same latents, 30 runs interleaved after the candle ones.
            let block: usize =
                std::env::var("FAST_BLOCK").ok().and_then(|v| v.parse().ok()).unwrap_or(strandhead_codec::fast::BLOCK);
            let fast = strandhead_codec::fast::FastDecoder::<f32>::from_codec(&codec).unwrap().with_block(block);
            let zh = z.as_tensor().flatten_all().unwrap().to_vec1::<f32>().unwrap();
            let ftimes = fast_times(&fast, &zh, 30);
            println!("{{\"hidden\":{hidden},\"layers\":{layers},\"skip\":{skip},\"params\":{},\"fwd_bwd_ms_median\":{:.2},\"min\":{:.2},\"fast_median\":{:.2},\"fast_min\":{:.2}}}", cfg.num_parameters(), times[15], times[0], ftimes[15], ftimes[0]);
        }
        "train" => {
            let steps: usize = a[5].parse().unwrap();
            let data = corpus::synthetic(60_000, 11);
            let held = corpus::synthetic(4_000, 12);
            let tc = TrainConfig { codec: cfg, steps, log_every: 500, ..TrainConfig::default() };
            let (_, rep) = train(&tc, &data, &held, |l| eprintln!("{l}")).unwrap();
            println!("{}", serde_json::to_string(&(rep.seconds, &rep.heldout, &rep.heldout_by_class)).unwrap());
        }
        "pieces" => pieces(),
        "final" => {
            // Same corpus and config as `strandhead train-codec --hidden H --layers L
            // --steps S --batch B --synthetic N --heldout M --seed 1`.
            let steps: usize = a[5].parse().unwrap();
            let batch: usize = a[6].parse().unwrap();
            let n: usize = a[7].parse().unwrap();
            let out = std::path::PathBuf::from(&a[8]);
            let train_c = corpus::synthetic(n, 1);
            let held = corpus::synthetic(8000, 1u64.wrapping_add(1_000_003));
            let tc =
                TrainConfig { codec: cfg, steps, batch, max_seconds: 1e9, log_every: 100, ..TrainConfig::default() };
            let (codec, rep) = train(&tc, &train_c, &held, |l| eprintln!("{l}")).unwrap();
            strandhead_codec::weights::save(&codec, &out).unwrap();
            let mut rp = out.clone().into_os_string();
            rp.push(".report.json");
            std::fs::write(rp, serde_json::to_string_pretty(&rep).unwrap()).unwrap();
            println!("{}", serde_json::to_string(&(rep.seconds, &rep.heldout, &rep.heldout_by_class)).unwrap());
        }
        _ => panic!("speed|train"),
    }
}

/// Median and min of `runs` hand-written decoder forward + backward passes over `n` random
/// latents (gradient of the mean squared point coordinate), as a JSON line.
fn fast_speed(codec: &StrandCodec, n: usize, runs: usize) -> String {
    let z = Tensor::randn(0f32, 1.0, (n, codec.latent_dim()), &Device::Cpu).unwrap();
    let zh = z.flatten_all().unwrap().to_vec1::<f32>().unwrap();
    let fast = strandhead_codec::fast::FastDecoder::<f32>::from_codec(codec).unwrap();
    let times = fast_times(&fast, &zh, runs);
    format!("{{\"strands\":{n},\"fast_median_ms\":{:.2},\"fast_min_ms\":{:.2}}}", times[runs / 2], times[0])
}

/// Sorted wall times (ms) of `runs` forward + backward passes of `fast` on latents `z`.
fn fast_times(fast: &strandhead_codec::fast::FastDecoder<f32>, z: &[f32], runs: usize) -> Vec<f64> {
    let (mut pts, mut gz, mut tape) = (Vec::new(), Vec::new(), strandhead_codec::fast::DecoderTape::new());
    let mut times = Vec::with_capacity(runs);
    for _ in 0..runs {
        let t = Instant::now();
        fast.forward(z, &mut pts, &mut tape).unwrap();
        let g: Vec<f32> = pts.iter().map(|p| 2.0 * p / pts.len() as f32).collect();
        fast.backward(&mut tape, &g, &mut gz).unwrap();
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    times
}

#[allow(dead_code)]
pub fn pieces() {
    let x = Tensor::randn(0f32, 1.0, (3000, 256), &Device::Cpu).unwrap();
    let w = Tensor::randn(0f32, 1.0, (256, 256), &Device::Cpu).unwrap();
    for name in ["matmul", "silu", "triu"] {
        let t = Instant::now();
        for _ in 0..10 {
            match name {
                "matmul" => {
                    x.matmul(&w).unwrap();
                }
                "silu" => {
                    x.silu().unwrap();
                }
                _ => {
                    let tr = Tensor::triu2(99, candle_core::DType::F32, &Device::Cpu).unwrap();
                    let y = Tensor::randn(0f32, 1.0, (9000, 99), &Device::Cpu).unwrap();
                    y.matmul(&tr).unwrap();
                }
            }
        }
        println!("{name}: {:.2} ms", t.elapsed().as_secs_f64() * 100.0);
    }
}

/// A clumped groom on a sphere cap: 3000 roots, each taking the shape of its nearest of
/// 300 prototype strands (in uv), scaled by ±3 %.
pub fn clumped_groom(
    n: usize,
    seed: u64,
) -> (strandhead_geom::StrandSet, Vec<glam::Vec2>, Vec<strandhead_codec::RootFrame>) {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let protos: Vec<(glam::Vec2, Vec<glam::Vec3>)> = (0..300)
        .map(|i| {
            let uv = glam::Vec2::new(rng.gen_range(0.0..1.0), rng.gen_range(0.0..1.0));
            (uv, corpus::synthetic_strand(&mut rng, corpus::Curliness::ALL[i % 4]).0)
        })
        .collect();
    let mut uvs = Vec::new();
    let mut frames = Vec::new();
    let mut roots = Vec::new();
    let mut disp = Vec::new();
    for _ in 0..n {
        let uv = glam::Vec2::new(rng.gen_range(0.0..1.0), rng.gen_range(0.0..1.0));
        let (_, pts) = protos.iter().min_by(|a, b| a.0.distance(uv).total_cmp(&b.0.distance(uv))).unwrap();
        let s = rng.gen_range(0.97..1.03);
        let (th, ph) = (uv.x * 3.0 - 1.5, uv.y * 1.2 + 0.2);
        let nrm = glam::Vec3::new(ph.sin() * th.sin(), ph.cos(), ph.sin() * th.cos());
        frames.push(strandhead_codec::RootFrame::from_normal_tangent(nrm, glam::Vec3::X).unwrap());
        roots.push(glam::Vec3::new(0.0, 1.6, 0.0) + nrm * 0.095);
        for w in pts.windows(2) {
            disp.extend(((w[1] - w[0]) * s).to_array());
        }
        uvs.push(uv);
    }
    let strands = strandhead_codec::frame::from_local(&roots, &frames, &disp).unwrap();
    (strands, uvs, frames)
}

fn fit(a: &[String]) {
    let codec = strandhead_codec::weights::load(std::path::Path::new(&a[2])).unwrap();
    let res: usize = a[3].parse().unwrap();
    let kind = if a[4] == "fourier" {
        strandhead_codec::NstKind::Fourier { frequencies: 6, hidden: 64 }
    } else {
        strandhead_codec::NstKind::Direct
    };
    let init = a.get(5).map(|s| s != "noinit").unwrap_or(true);
    let steps: usize = a.get(6).map(|s| s.parse().unwrap()).unwrap_or(400);
    let lr: f64 = a.get(7).map(|s| s.parse().unwrap()).unwrap_or(0.02);
    let (strands, uvs, frames) = clumped_groom(3000, 5);
    let cfg = strandhead_codec::FitConfig {
        resolution: res,
        kind,
        init_from_encoder: init,
        init_solve_smoothness: a.get(8).map(|s| s.parse().unwrap()),
        steps,
        lr,
        max_seconds: 1e9,
        ..Default::default()
    };
    let (_, rep) = strandhead_codec::fit_nst(&codec, &strands, &uvs, &frames, &cfg, |l| eprintln!("{l}")).unwrap();
    println!("{}", serde_json::to_string(&serde_json::json!({"res": res, "kind": a[4], "init": init, "steps": rep.steps_done, "seconds": rep.seconds,
        "initial_mm": rep.initial.mean_m * 1e3, "final_mm": rep.final_error.mean_m * 1e3, "final_p95_mm": rep.final_error.p95_m * 1e3,
        "curve": rep.curve})).unwrap());
}
