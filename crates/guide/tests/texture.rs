//! The hair texture stage: ControlNet SDS end to end with tiny HumanNorm-layout models (VAE,
//! UNet, ControlNet, rasteriser) with gradients to the strand points' colours and the texture
//! field's parameters (checked against finite differences), MSDS towards a known target with a
//! stand-in denoiser, prior-colour fitting, and the VGG / decoder loading errors.

use candle_core::{DType, Device, Tensor};
use glam::{Vec2, Vec3};
use strandhead_geom::{StrandSet, TriMesh};
use strandhead_guide::guidance::{Guidance, GuidanceOutput, GuidanceRequest, ImageBatch};
use strandhead_guide::msds::{ddim_to_x0, image_tensor, tensor_image, MsdsLoss, MsdsOptions, TargetRequest};
use strandhead_guide::texture_stage::{HairTextureStage, TextureStageOptions};
use strandhead_guide::vgg::{write_test_vgg, VggFeatures};
use strandhead_guide::{GuideError, NoiseSchedule, TextureFieldConfig};
use strandhead_render::shapes::{groom_on_ellipsoid, standin_head};
use strandhead_render::HeadCameraSampler;

fn scene() -> (TriMesh, StrandSet, Vec<Vec2>) {
    let head = standin_head();
    let c = Vec3::new(0.0, 1.72, 0.0);
    let guides = groom_on_ellipsoid(c, Vec3::new(0.078, 0.115, 0.098), 24, 10, 3);
    // A simple scalp chart for the test: longitude and latitude of the root about the centre.
    let uv = (0..guides.num_strands())
        .map(|i| {
            let d = (guides.root(i).unwrap() - c).normalize();
            Vec2::new(0.5 + d.x.atan2(d.z) / std::f32::consts::TAU, 0.5 + 0.5 * d.y)
        })
        .collect();
    (head, guides, uv)
}

fn small_field() -> TextureFieldConfig {
    TextureFieldConfig { levels: 4, log2_table: 12, max_resolution: 64, hidden: 32, ..Default::default() }
}

/// A fixed front view (degenerate sampler ranges) so that every step sees the same camera.
fn front_sampler() -> HeadCameraSampler {
    HeadCameraSampler {
        distance: (3.2, 3.2),
        fovy_deg: (42.0, 42.0),
        elevation_deg: (10.0, 10.0),
        azimuth_deg: (20.0, 20.0),
        ..HeadCameraSampler::texture()
    }
}

fn stage_opts(size: usize) -> TextureStageOptions {
    TextureStageOptions {
        render_size: Some(size),
        field: small_field(),
        sampler: front_sampler(),
        ..TextureStageOptions::for_scalp_area(0.03)
    }
}

#[cfg(feature = "diffusion")]
mod diffusion {
    use super::*;
    use strandhead_guide::humannorm::{HumanNormGuidance, HumanNormOptions, NORMAL_ALIGNED};
    use strandhead_guide::tiny::{write_tiny_weights, TinyOptions};

    /// One ControlNet SDS step through the tiny VAE, UNet and ControlNet and the rasteriser:
    /// the strand points' colours and the field's parameters get non-zero gradients, and the
    /// parameter gradient agrees with central differences of Σ g·render(θ) (g = the SDS image
    /// gradient of that step) for the largest-gradient entry of every parameter tensor.
    #[test]
    fn one_texture_sds_step_reaches_points_and_field_parameters() {
        let dir = tempfile::tempdir().unwrap();
        write_tiny_weights(dir.path(), &TinyOptions::default()).unwrap();
        let g = HumanNormGuidance::texture(dir.path(), &HumanNormOptions::default()).unwrap();
        let (head, guides, uv) = scene();
        let prompt = "a man with short brown hair";
        let mut stage =
            HairTextureStage::new(Box::new(g), prompt, &head, &guides, &uv, stage_opts(40), &Device::Cpu).unwrap();
        let view = stage.view_of_step(0);
        let pass = stage.render(&view).unwrap();
        // The SDS image gradient of this view (the same call sds_step makes).
        let mut g2 = HumanNormGuidance::texture(dir.path(), &HumanNormOptions::default()).unwrap();
        let out = g2
            .guide(&GuidanceRequest {
                images: &pass.colour,
                kind: strandhead_guide::PassKind::Colour,
                control: Some(&pass.normal),
                view: view.view,
                prompt,
                step: 0,
                steps: 1,
            })
            .unwrap();
        assert!(out.grad.iter().all(|v| v.is_finite()) && out.grad.iter().any(|v| *v != 0.0));
        let (gp, store) = stage.field_gradients(&pass, &out.grad).unwrap();
        let touched = gp.iter().filter(|g| g.iter().any(|v| *v != 0.0)).count();
        assert!(touched > guides.num_points() / 10, "only {touched} of {} points got a gradient", guides.num_points());
        let lin = |stage: &HairTextureStage| -> f64 {
            let img = stage.render(&view).unwrap().colour;
            img.data.iter().zip(&out.grad).map(|(a, b)| *a as f64 * *b as f64).sum()
        };
        let vars = stage.field().vars();
        let mut checked = 0;
        for (vi, var) in vars.iter().enumerate() {
            let grad: Vec<f32> = store.get(var).unwrap().flatten_all().unwrap().to_vec1().unwrap();
            let (k, &analytic) = grad.iter().enumerate().max_by(|a, b| a.1.abs().total_cmp(&b.1.abs())).unwrap();
            assert!(analytic != 0.0, "parameter tensor {vi} has a zero gradient");
            let base: Vec<f32> = var.as_tensor().flatten_all().unwrap().to_vec1().unwrap();
            let h = 1e-2f32 * base[k].abs().max(0.05);
            let at = |d: f32| {
                let mut v = base.clone();
                v[k] += d;
                var.set(&Tensor::from_vec(v, var.shape(), &Device::Cpu).unwrap()).unwrap();
                lin(&stage)
            };
            let fd = (at(h) - at(-h)) / (2.0 * h as f64);
            at(0.0);
            let rel = (fd - analytic as f64).abs() / (analytic as f64).abs();
            assert!(rel < 0.03, "parameter tensor {vi} entry {k}: analytic {analytic}, central difference {fd}");
            checked += 1;
        }
        assert_eq!(checked, 5);
        // The step itself: finite loss, non-zero gradients, and the field changes.
        let before = stage.colours().unwrap();
        let r = stage.sds_step(0, 10).unwrap();
        assert!(r.loss.is_finite() && r.param_grad_norm > 0.0 && r.point_grad_norm > 0.0, "{r:?}");
        assert_ne!(stage.colours().unwrap(), before);
    }

    #[test]
    fn multi_step_target_runs_through_the_tiny_models() {
        let dir = tempfile::tempdir().unwrap();
        write_tiny_weights(dir.path(), &TinyOptions::default()).unwrap();
        let mut g = HumanNormGuidance::texture(dir.path(), &HumanNormOptions::default()).unwrap();
        let img = ImageBatch::single(40, 40, vec![0.3; 40 * 40 * 3]).unwrap();
        let ctrl = ImageBatch::single(40, 40, vec![0.5; 40 * 40 * 3]).unwrap();
        let opts = MsdsOptions { ddim_steps: 4, ..Default::default() };
        let req = TargetRequest {
            image: &img,
            control: &ctrl,
            view: strandhead_render::ViewWord::Front,
            prompt: "a man",
            step: 3,
        };
        let a = g.multi_step_target(&req, &opts).unwrap().unwrap();
        let b = g.multi_step_target(&req, &opts).unwrap().unwrap();
        assert_eq!((a.height, a.width), (40, 40));
        assert_eq!(a, b, "a target is repeatable for its step");
        assert!(a.data.iter().all(|v| (0.0..=1.0).contains(v)));
    }

    #[test]
    fn missing_decoder_tensor_names_file_and_tensor() {
        let dir = tempfile::tempdir().unwrap();
        write_tiny_weights(dir.path(), &TinyOptions::default()).unwrap();
        let f = dir.path().join(NORMAL_ALIGNED).join("vae/diffusion_pytorch_model.safetensors");
        let mut t = candle_core::safetensors::load(&f, &Device::Cpu).unwrap();
        assert!(t.remove("decoder.conv_out.weight").is_some());
        candle_core::safetensors::save(&t, &f).unwrap();
        let e = HumanNormGuidance::texture(dir.path(), &HumanNormOptions::default()).err().unwrap().to_string();
        assert!(e.contains("diffusion_pytorch_model.safetensors") && e.contains("decoder.conv_out.weight"), "{e}");
        // The geometry models do not need the decoder.
        assert!(strandhead_guide::humannorm::SdModel::load(&dir.path().join(NORMAL_ALIGNED), &Device::Cpu, DType::F32)
            .is_ok());
    }
}

/// A stand-in whose "denoiser" is exact for a known clean image: the MSDS target is DDIM
/// (identity autoencoder: the image is its own latent) from the noised render, which returns
/// that clean image.
struct ExactDenoiser {
    clean: ImageBatch,
    size: usize,
}

impl Guidance for ExactDenoiser {
    fn guide(&mut self, _req: &GuidanceRequest<'_>) -> Result<GuidanceOutput, GuideError> {
        Err(GuideError::Input("SDS is not used in this test".into()))
    }
    fn preferred_size(&self) -> usize {
        self.size
    }
    fn name(&self) -> String {
        "exact denoiser".into()
    }
    fn multi_step_target(
        &mut self,
        req: &TargetRequest<'_>,
        opts: &MsdsOptions,
    ) -> Result<Option<ImageBatch>, GuideError> {
        let s = NoiseSchedule::sd15();
        let dev = Device::Cpu;
        let x = image_tensor(req.image, &dev, DType::F32)?;
        let x0 = image_tensor(&self.clean, &dev, DType::F32)?;
        let noise = Tensor::ones_like(&x)?.affine(0.3, 0.0)?;
        let t0 = opts.t_min;
        let x_t = s.add_noise(&x, &noise, t0)?;
        let exact = |xt: &Tensor, t: usize| {
            let a = s.alpha_bar(t);
            let e = ((xt - (&x0 * a.sqrt())?)? / (1.0 - a).sqrt())?;
            Ok((e.clone(), e))
        };
        Ok(Some(tensor_image(&ddim_to_x0(&s, &x_t, t0, opts.ddim_steps, 7.5, exact)?)?))
    }
}

#[test]
fn msds_moves_the_render_toward_the_target() {
    let (head, guides, uv) = scene();
    let size = 40;
    // The target: the same hair rendered with one known colour per point (reachable).
    let probe = HairTextureStage::new(
        Box::new(ExactDenoiser { clean: ImageBatch::single(1, 1, vec![0.0; 3]).unwrap(), size }),
        "",
        &head,
        &guides,
        &uv,
        stage_opts(size),
        &Device::Cpu,
    )
    .unwrap();
    let view = probe.view_of_step(0);
    let want: Vec<[f32; 3]> = (0..guides.num_points())
        .map(|i| if (i / 10) % 2 == 0 { [0.45, 0.2, 0.08] } else { [0.1, 0.06, 0.03] })
        .collect();
    let clean = probe.render_colours(&view, &want).unwrap().colour;
    // Views drawn from the (degenerate, fixed) sampler per refresh block, not the fixed set.
    let cams = strandhead_guide::MsdsCameras { views: 0, ..Default::default() };
    let opts = TextureStageOptions { learning_rate: 2e-2, msds_cameras: cams, ..stage_opts(size) };
    let mut stage = HairTextureStage::new(
        Box::new(ExactDenoiser { clean: clean.clone(), size }),
        "",
        &head,
        &guides,
        &uv,
        opts,
        &Device::Cpu,
    )
    .unwrap();
    let dist = |s: &HairTextureStage| -> f64 {
        let img = s.render(&view).unwrap().colour;
        img.data.iter().zip(&clean.data).map(|(a, b)| (a - b).abs() as f64).sum::<f64>() / img.data.len() as f64
    };
    let d0 = dist(&stage);
    let loss = MsdsLoss::l1(&MsdsOptions::default());
    for s in 0..60 {
        let r = stage.msds_step(s, &loss).unwrap();
        assert!(r.loss.is_finite());
    }
    let d1 = dist(&stage);
    assert!(d1 < 0.5 * d0, "L1 to the target {d0:.4} → {d1:.4}");
    assert_eq!(stage.targets_made(), 6, "one target per 10 steps");
}

#[test]
fn perceptual_loss_loads_vgg_and_has_a_gradient() {
    let dir = tempfile::tempdir().unwrap();
    write_test_vgg(dir.path(), 1).unwrap();
    let vgg = VggFeatures::load(dir.path(), &Device::Cpu, DType::F32).unwrap();
    assert_eq!(vgg.taps(), 2);
    let loss = MsdsLoss::with_vgg(&MsdsOptions { l1_weight: 0.0, ..Default::default() }, vgg);
    assert!(loss.has_perceptual());
    let a = ImageBatch::single(16, 16, (0..768).map(|i| (i % 7) as f32 / 7.0).collect()).unwrap();
    let b = ImageBatch::single(16, 16, (0..768).map(|i| (i % 5) as f32 / 5.0).collect()).unwrap();
    let (same, g0) = loss.evaluate(&a, &a).unwrap();
    assert!(same.abs() < 1e-9 && g0.iter().all(|v| v.abs() < 1e-6));
    let (v, g) = loss.evaluate(&a, &b).unwrap();
    assert!(v > 0.0 && g.iter().any(|x| *x != 0.0));
    // Central difference on one pixel value.
    let k = g.iter().enumerate().max_by(|x, y| x.1.abs().total_cmp(&y.1.abs())).unwrap().0;
    let h = 1e-3;
    let mut ap = a.clone();
    ap.data[k] += h;
    let mut am = a.clone();
    am.data[k] -= h;
    let fd = (loss.evaluate(&ap, &b).unwrap().0 - loss.evaluate(&am, &b).unwrap().0) / (2.0 * h as f64);
    assert!((fd - g[k] as f64).abs() < 0.05 * g[k].abs() as f64, "fd {fd}, analytic {}", g[k]);
}

#[test]
fn bad_vgg_folders_name_the_file_and_tensor() {
    let e = VggFeatures::load(std::path::Path::new("/nonexistent/vgg"), &Device::Cpu, DType::F32).err().unwrap();
    assert!(e.to_string().contains("/nonexistent/vgg"), "{e}");
    let dir = tempfile::tempdir().unwrap();
    let e = VggFeatures::load(dir.path(), &Device::Cpu, DType::F32).err().unwrap().to_string();
    assert!(e.contains("vgg16.safetensors"), "{e}");
    write_test_vgg(dir.path(), 2).unwrap();
    let f = dir.path().join("vgg16.safetensors");
    let mut t = candle_core::safetensors::load(&f, &Device::Cpu).unwrap();
    t.insert("features.5.weight".into(), Tensor::zeros((16, 4, 3, 3), DType::F32, &Device::Cpu).unwrap());
    candle_core::safetensors::save(&t, &f).unwrap();
    let e = VggFeatures::load(dir.path(), &Device::Cpu, DType::F32).err().unwrap().to_string();
    assert!(e.contains("vgg16.safetensors") && e.contains("features.5.weight") && e.contains("[16, 4, 3, 3]"), "{e}");
    t.remove("features.5.weight");
    t.insert("features.5.weight".into(), Tensor::zeros((16, 8, 3, 3), DType::F32, &Device::Cpu).unwrap());
    t.remove("features.5.bias");
    candle_core::safetensors::save(&t, &f).unwrap();
    let e = VggFeatures::load(dir.path(), &Device::Cpu, DType::F32).err().unwrap().to_string();
    assert!(e.contains("vgg16.safetensors") && e.contains("features.5.bias"), "{e}");
}

#[test]
fn stage_rejects_bad_inputs() {
    let (head, guides, uv) = scene();
    let mk = |o: TextureStageOptions, uv: &[Vec2]| {
        HairTextureStage::new(
            Box::new(ExactDenoiser { clean: ImageBatch::single(1, 1, vec![0.0; 3]).unwrap(), size: 16 }),
            "",
            &head,
            &guides,
            uv,
            o,
            &Device::Cpu,
        )
    };
    assert!(mk(stage_opts(16), &uv).is_ok());
    assert!(mk(stage_opts(16), &uv[1..]).is_err());
    assert!(mk(TextureStageOptions { learning_rate: 0.0, ..stage_opts(16) }, &uv).is_err());
    assert!(mk(TextureStageOptions { render_size: Some(0), ..stage_opts(16) }, &uv).is_err());
    let m = MsdsOptions { refresh_every: 0, ..Default::default() };
    assert!(mk(TextureStageOptions { msds: m, ..stage_opts(16) }, &uv).is_err());
    let s = mk(stage_opts(16), &uv).unwrap();
    let pass = s.render(&s.view_of_step(0)).unwrap();
    assert!(s.colour_backward(&pass, &[0.0; 5]).is_err());
    assert!(s.render_colours(&s.view_of_step(0), &[[0.0; 3]; 3]).is_err());
}
