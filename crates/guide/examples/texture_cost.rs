//! Times the texture stage with the tiny models: one ControlNet SDS step and one MSDS step
//! (target refresh and cached), and the texture field's forward + backward / fit cost.
//! `cargo run --profile test -p strandhead-guide --example texture_cost`

use glam::{Vec2, Vec3};
use std::time::Instant;
use strandhead_guide::humannorm::{HumanNormGuidance, HumanNormOptions};
use strandhead_guide::texture_stage::{HairTextureStage, TextureStageOptions};
use strandhead_guide::tiny::{write_tiny_weights, TinyOptions, TINY_IMAGE};
use strandhead_guide::{fit_root_tip, Device, MsdsLoss, MsdsOptions, TextureFieldConfig};
use strandhead_render::shapes::{groom_on_ellipsoid, standin_head};

fn best(n: usize, mut f: impl FnMut()) -> f64 {
    (0..n)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() {
    let dir = tempfile::tempdir().unwrap();
    write_tiny_weights(dir.path(), &TinyOptions::default()).unwrap();
    let head = standin_head();
    let c = Vec3::new(0.0, 1.72, 0.0);
    let guides = groom_on_ellipsoid(c, Vec3::new(0.078, 0.115, 0.098), 300, 100, 3);
    let uv: Vec<Vec2> = (0..guides.num_strands())
        .map(|i| {
            let d = (guides.root(i).unwrap() - c).normalize();
            Vec2::new(0.5 + d.x.atan2(d.z) / std::f32::consts::TAU, 0.5 + 0.5 * d.y)
        })
        .collect();
    let g = HumanNormGuidance::texture(dir.path(), &HumanNormOptions::default()).unwrap();
    let opts = TextureStageOptions { render_size: Some(TINY_IMAGE), ..TextureStageOptions::for_scalp_area(0.03) };
    let mut stage =
        HairTextureStage::new(Box::new(g), "a man with brown hair", &head, &guides, &uv, opts, &Device::Cpu).unwrap();
    let mut k = 0;
    let sds = best(5, || {
        stage.sds_step(k, 100).unwrap();
        k += 1;
    });
    println!("tiny texture SDS step (300 guides x 100 points, {TINY_IMAGE}², default field): {:.3} s", sds);
    let loss = MsdsLoss::l1(&MsdsOptions::default());
    let mut step = 0;
    let refresh = best(3, || {
        stage.msds_step(step, &loss).unwrap();
        step += 10;
    });
    let cached = best(5, || {
        stage.msds_step(step + 1, &loss).unwrap();
    });
    println!("tiny MSDS step with a new target (21 DDIM steps + decode): {refresh:.3} s; with the cached target: {cached:.3} s");
    for strands in [1000usize, 10000] {
        let dense = groom_on_ellipsoid(c, Vec3::new(0.078, 0.115, 0.098), strands, 100, 5);
        let duv: Vec<Vec2> =
            (0..strands).map(|i| Vec2::new((i % 100) as f32 / 100.0, (i / 100) as f32 / 100.0)).collect();
        let colours: Vec<([f32; 3], [f32; 3])> =
            (0..strands).map(|_| ([0.05, 0.03, 0.02], [0.08, 0.05, 0.03])).collect();
        let t = Instant::now();
        let steps = 20;
        fit_root_tip(&TextureFieldConfig::default(), &dense, &duv, &colours, 8, steps, 1e-2, &Device::Cpu).unwrap();
        println!(
            "texture field fit, {strands} strands x 8 samples, default field: {:.1} ms per Adam step",
            1e3 * t.elapsed().as_secs_f64() / steps as f64
        );
    }
}
