//! Times the texture field's fit to per-strand colour ramps (the prior mode's fit): before
//! (candle-operations hash-grid lookup + candle's AdamW), with the explicit lookup only, and
//! after (explicit lookup + `FieldAdam`, i.e. `TextureField::fit`), interleaved per round so all
//! three see the same machine load; plus reading the field back on 10 000 strands.
//! `cargo run --profile test -p strandhead-guide --example field_fit_cost [-- ROUNDS]`

use candle_nn::optim::{AdamW, Optimizer, ParamsAdamW};
use glam::{Vec2, Vec3};
use std::time::Instant;
use strandhead_guide::{strand_root_tip, Device, FieldInputs, GridLookup, TextureField, TextureFieldConfig};
use strandhead_render::shapes::groom_on_ellipsoid;

fn main() {
    let rounds: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(3);
    // An optional second argument runs only that variant (for a profiler).
    let only = std::env::args().nth(2);
    let (steps, strands, samples) = (60, 1000, 8);
    let c = Vec3::new(0.0, 1.72, 0.0);
    let groom = groom_on_ellipsoid(c, Vec3::new(0.078, 0.115, 0.098), strands, 100, 5).resample(samples);
    let uv: Vec<Vec2> = (0..strands).map(|i| Vec2::new((i % 40) as f32 / 39.0, (i / 40) as f32 / 24.0)).collect();
    let target: Vec<[f32; 3]> = uv
        .iter()
        .flat_map(|u| (0..samples).map(move |j| [0.05 + 0.1 * u.x, 0.03 + 0.05 * u.y, 0.02 + 0.003 * j as f32]))
        .collect();
    let cfg = TextureFieldConfig::default();
    let x = FieldInputs::new(&cfg, &groom, &uv, candle_core::DType::F32, &Device::Cpu).unwrap();
    let y = candle_core::Tensor::from_slice(target.as_flattened(), (x.len(), 3), &Device::Cpu).unwrap();
    for round in 0..rounds {
        // before: candle-operations lookup + candle's AdamW (the code before the explicit op);
        // lookup only: explicit lookup + candle's AdamW; after: explicit lookup + FieldAdam (`fit`).
        for variant in ["before", "lookup only", "after"] {
            if only.as_deref().is_some_and(|o| o != variant) {
                continue;
            }
            let mut field = TextureField::new(&cfg, candle_core::DType::F32, &Device::Cpu).unwrap();
            field.set_lookup(if variant == "before" { GridLookup::CandleOps } else { GridLookup::Auto });
            let t = Instant::now();
            let rms = if variant == "after" {
                field.fit(&x, &target, steps, 1e-2).unwrap().rms
            } else {
                let params = ParamsAdamW { lr: 1e-2, weight_decay: 0.0, ..Default::default() };
                let mut opt = AdamW::new(field.vars(), params).unwrap();
                for _ in 0..steps {
                    let loss = (field.forward(&x).unwrap() - &y).unwrap().sqr().unwrap().mean_all().unwrap();
                    opt.backward_step(&loss).unwrap();
                }
                let e = (field.forward(&x).unwrap() - &y).unwrap().sqr().unwrap().mean_all().unwrap();
                (e.to_scalar::<f32>().unwrap() as f64).sqrt()
            };
            let s = t.elapsed().as_secs_f64();
            println!(
                "round {round}: {variant:>11}: fit {strands} strands x {samples} samples, {steps} Adam steps: {s:.2} s \
                 ({:.1} ms/step; rms {rms:.5})",
                1e3 * s / steps as f64,
            );
        }
    }
    if only.as_deref() == Some("split") {
        let field = TextureField::new(&cfg, candle_core::DType::F32, &Device::Cpu).unwrap();
        let t = Instant::now();
        for _ in 0..steps {
            field.forward(&x).unwrap();
        }
        let fwd = t.elapsed().as_secs_f64() / steps as f64;
        let t = Instant::now();
        let mut store = None;
        for _ in 0..steps {
            let loss = (field.forward(&x).unwrap() - &y).unwrap().sqr().unwrap().mean_all().unwrap();
            store = Some(loss.backward().unwrap());
        }
        let fb = t.elapsed().as_secs_f64() / steps as f64;
        let mut adam = strandhead_guide::FieldAdam::new(&field, 1e-2).unwrap();
        let t = Instant::now();
        for _ in 0..steps {
            adam.step(store.as_ref().unwrap()).unwrap();
        }
        let ad = t.elapsed().as_secs_f64() / steps as f64;
        println!(
            "per step: forward {:.1} ms, forward + loss + backward {:.1} ms, FieldAdam {:.1} ms",
            1e3 * fwd,
            1e3 * fb,
            1e3 * ad
        );
    }
    let dense = groom_on_ellipsoid(c, Vec3::new(0.078, 0.115, 0.098), 10_000, 100, 6);
    let duv: Vec<Vec2> = (0..10_000).map(|i| Vec2::new((i % 100) as f32 / 99.0, (i / 100) as f32 / 99.0)).collect();
    let field = TextureField::new(&cfg, candle_core::DType::F32, &Device::Cpu).unwrap();
    let t = Instant::now();
    strand_root_tip(&field, &dense, &duv, samples).unwrap();
    println!("read root/tip colours of 10000 strands x {samples} samples: {:.2} s", t.elapsed().as_secs_f64());
}
