//! Loading real diffusers folders (the committed fixture from `bench/diffusers_parity.py`,
//! saved by diffusers/transformers' `save_pretrained`) and what real folders contain: an int64
//! `position_ids` in the text encoder, `.fp16` variants, pickle-only folders, a VAE
//! `sample_size` other than the UNet's latent size; and the full-size SD 1.5 key manifest
//! against the names and shapes our loaders ask for.
#![cfg(feature = "diffusion")]

use candle_core::{DType, Device, Tensor};
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::{Path, PathBuf};
use strandhead_guide::clip::ClipText;
use strandhead_guide::config::{self, JsonFile};
use strandhead_guide::controlnet::{controlnet_spec, ControlNet};
use strandhead_guide::humannorm::SdModel;
use strandhead_guide::vae::VaeEncoder;
use strandhead_guide::weights::{Loaded, WeightFile};

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/diffusers")
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let p = e.path();
        if p.is_dir() {
            copy_dir(&p, &to.join(e.file_name()));
        } else {
            std::fs::copy(&p, to.join(e.file_name())).unwrap();
        }
    }
}

fn copy_sd(to: &Path) -> PathBuf {
    let dst = to.join("normal-aligned-sd1.5");
    copy_dir(&fixtures().join("weights/normal-aligned-sd1.5"), &dst);
    dst
}

fn refs() -> HashMap<String, Tensor> {
    candle_core::safetensors::load(fixtures().join("reference.safetensors"), &Device::Cpu).unwrap()
}

#[test]
fn int64_position_ids_are_skipped_and_reported_by_name() {
    let file = fixtures().join("weights/normal-aligned-sd1.5/text_encoder/model.safetensors");
    let st = std::fs::read(&file).unwrap();
    let st = safetensors::SafeTensors::deserialize(&st).unwrap();
    let pos = st.tensor("text_model.embeddings.position_ids").expect("the fixture carries position_ids");
    assert_eq!(pos.dtype(), safetensors::Dtype::I64);
    let m = SdModel::load(&fixtures().join("weights/normal-aligned-sd1.5"), &Device::Cpu, DType::F32).unwrap();
    let note =
        m.notes.iter().find(|n| n.contains("text_encoder/model.safetensors")).expect("a note on the text encoder");
    assert!(note.contains("1 unused tensors: text_model.embeddings.position_ids"), "{note}");
    // The UNet and the VAE encoder use every tensor of theirs (the decoder half is not loaded).
    assert!(
        !m.notes.iter().any(|n| n.contains("unused") && (n.contains("unet/") || n.contains("vae/"))),
        "{:?}",
        m.notes
    );
}

#[test]
fn a_non_float_tensor_the_model_needs_is_an_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let sd = copy_sd(dir.path());
    let file = sd.join("text_encoder/model.safetensors");
    let mut t = candle_core::safetensors::load(&file, &Device::Cpu).unwrap();
    let name = "text_model.final_layer_norm.bias";
    let v = t[name].to_dtype(DType::I64).unwrap();
    t.insert(name.into(), v);
    candle_core::safetensors::save(&t, &file).unwrap();
    let e = SdModel::load(&sd, &Device::Cpu, DType::F32).err().unwrap().to_string();
    assert!(e.contains(name) && e.contains("I64 is not a float type") && e.contains("model.safetensors"), "{e}");
}

#[test]
fn fp16_variants_load_and_match_the_reference_to_fp16_precision() {
    // dtype F16 prefers the variant, f32 the fp32 file; a folder with only the variant (the
    // fixture's UNet and ControlNet, as many downloads are) loads either way.
    let sd = fixtures().join("weights/normal-aligned-sd1.5");
    assert!(WeightFile::find_for(&sd.join("vae"), true).unwrap().ends_with("diffusion_pytorch_model.fp16.safetensors"));
    assert!(WeightFile::find_for(&sd.join("vae"), false).unwrap().ends_with("diffusion_pytorch_model.safetensors"));
    assert!(WeightFile::find(&sd.join("unet")).unwrap().ends_with("diffusion_pytorch_model.fp16.safetensors"));
    // An fp16-only VAE computes in f32 within fp16 rounding of the fp32 reference.
    let dir = tempfile::tempdir().unwrap();
    let sd = copy_sd(dir.path());
    std::fs::remove_file(sd.join("vae/diffusion_pytorch_model.safetensors")).unwrap();
    let m = SdModel::load(&sd, &Device::Cpu, DType::F32).unwrap();
    let r = refs();
    let (mean, _) = m.vae_encoder().posterior(&r["vae_input"]).unwrap();
    let d = (mean - &r["vae_mean"]).unwrap().abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap();
    let scale = r["vae_mean"].abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap();
    eprintln!("fp16 VAE: max |ours − fp32 reference| = {d:e} (reference max {scale})");
    assert!(d < 2e-2 * scale.max(1.0), "fp16 VAE: max diff {d}");
    assert!(d > 0.0, "the fp16 file was not the one read");
}

#[test]
fn pickle_folders_are_refused_with_the_conversion_command() {
    let dir = tempfile::tempdir().unwrap();
    let sd = copy_sd(dir.path());
    std::fs::remove_file(sd.join("unet/diffusion_pytorch_model.fp16.safetensors")).unwrap();
    std::fs::write(sd.join("unet/diffusion_pytorch_model.bin"), b"PK\x03\x04 not read").unwrap();
    let e = SdModel::load(&sd, &Device::Cpu, DType::F32).err().unwrap().to_string();
    assert!(e.contains("unet/diffusion_pytorch_model.bin"), "{e}");
    assert!(e.contains("pickle") && e.contains("only .safetensors"), "{e}");
    assert!(
        e.contains("DiffusionPipeline.from_pretrained(")
            && e.contains("safe_serialization=True")
            && e.contains(&*sd.to_string_lossy()),
        "{e}"
    );
    // A ControlNet folder gets the ControlNetModel command.
    let cn = dir.path().join("controlnet-normal-sd1.5");
    std::fs::create_dir_all(&cn).unwrap();
    std::fs::write(cn.join("diffusion_pytorch_model.bin"), b"x").unwrap();
    let e = WeightFile::find(&cn).unwrap_err().to_string();
    assert!(e.contains("ControlNetModel.from_pretrained(") && e.contains("safe_serialization=True"), "{e}");
}

#[test]
fn sample_size_is_checked_against_the_unet_latents() {
    let m = SdModel::load(&fixtures().join("weights/normal-aligned-sd1.5"), &Device::Cpu, DType::F32).unwrap();
    assert_eq!(m.image_size(), 128, "16² latents × 8");
    assert!(m.notes.iter().any(|n| n.contains("not SD 1.5's 64² latents at 512²")), "{:?}", m.notes);
    // A VAE config whose sample_size disagrees (e.g. a swapped-in fine-tuned VAE): reported,
    // and the UNet's latent size decides the render size.
    let dir = tempfile::tempdir().unwrap();
    let sd = copy_sd(dir.path());
    let cfg = sd.join("vae/config.json");
    let text = std::fs::read_to_string(&cfg).unwrap().replace("\"sample_size\": 128", "\"sample_size\": 256");
    std::fs::write(&cfg, text).unwrap();
    let m = SdModel::load(&sd, &Device::Cpu, DType::F32).unwrap();
    assert_eq!(m.image_size(), 128);
    assert!(
        m.notes.iter().any(|n| n.contains("sample_size 256 differs") && n.contains("vae/config.json")),
        "{:?}",
        m.notes
    );
}

/// The full-size manifest (keys, shapes, dtypes of SD 1.5 and its ControlNet, written from
/// diffusers/transformers by bench/diffusers_parity.py).
fn manifest() -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(fixtures().join("manifest_sd15.json")).unwrap()).unwrap()
}

/// Zero-stride stand-ins (no memory) for every key of `model` in the manifest, plus `extra`.
fn standins(model: &str, extra: &[(&str, &[usize])]) -> (WeightFile, BTreeMap<String, Vec<usize>>) {
    let m = manifest();
    let zero = Tensor::zeros((), DType::F32, &Device::Cpu).unwrap();
    let mut tensors = HashMap::new();
    let mut want = BTreeMap::new();
    for (k, v) in m["models"][model].as_object().unwrap() {
        assert_eq!(v["dtype"], "float32", "{model}.{k}");
        let shape: Vec<usize> = v["shape"].as_array().unwrap().iter().map(|x| x.as_u64().unwrap() as usize).collect();
        tensors.insert(k.clone(), zero.broadcast_as(shape.as_slice()).unwrap());
        want.insert(k.clone(), shape);
    }
    for (k, shape) in extra {
        tensors.insert(k.to_string(), zero.broadcast_as(*shape).unwrap());
    }
    (WeightFile::from_tensors(format!("manifest_sd15.json#{model}"), tensors), want)
}

fn config_of(model: &str) -> JsonFile {
    JsonFile { path: format!("manifest_sd15.json#configs.{model}").into(), value: manifest()["configs"][model].clone() }
}

/// Builds `model` at full size from the manifest's names and shapes through our loaders.
fn build(model: &str, wf: WeightFile) -> Loaded {
    let (vb, used) = wf.tracked(DType::F32, &Device::Cpu);
    let cfg = config_of(model);
    match model {
        "unet" => {
            let s = config::unet_spec(&cfg).unwrap();
            let unet = candle_transformers::models::stable_diffusion::unet_2d::UNet2DConditionModel::new(
                vb,
                s.in_channels,
                s.out_channels,
                false,
                s.config,
            );
            unet.map(|_| ()).unwrap()
        }
        "vae" => {
            let s = config::vae_spec(&cfg).unwrap();
            VaeEncoder::new(vb.clone(), &s).unwrap();
            candle_transformers::models::stable_diffusion::vae::AutoEncoderKL::new(vb, 3, 3, s.config).unwrap();
        }
        "text_encoder" => {
            ClipText::new(vb, &config::clip_spec(&cfg).unwrap()).unwrap();
        }
        "controlnet" => {
            ControlNet::new(vb, &controlnet_spec(&cfg).unwrap()).unwrap();
        }
        other => panic!("unknown model {other}"),
    }
    used
}

#[test]
fn loaders_ask_for_exactly_the_full_size_manifest() {
    let m = manifest();
    let models: Vec<String> = m["models"].as_object().unwrap().keys().cloned().collect();
    assert_eq!(models, ["controlnet", "text_encoder", "unet", "vae"]);
    for model in &models {
        let (wf, want) = standins(model, &[]);
        // Shapes are checked on every request (a mismatch fails the build above).
        let used = build(model, wf);
        let asked: BTreeSet<String> = used.requested().into_iter().collect();
        let have: BTreeSet<String> = want.keys().cloned().collect();
        let missing: Vec<_> = asked.difference(&have).collect();
        let unused: Vec<_> = have.difference(&asked).collect();
        assert!(missing.is_empty(), "{model}: the loaders ask for keys the manifest lacks: {missing:?}");
        assert!(unused.is_empty(), "{model}: manifest keys no loader asks for: {unused:?}");
        assert!(used.unused().is_empty());
        eprintln!("{model}: {} tensors, all asked for", asked.len());
    }
}

#[test]
fn extra_keys_are_reported_by_name_and_wrong_shapes_fail() {
    let (wf, _) = standins("controlnet", &[("controlnet_extra.weight", &[3, 3])]);
    let used = build("controlnet", wf);
    assert_eq!(used.unused(), ["controlnet_extra.weight"]);
    // A wrong shape in the full-size set is an error naming the tensor and both shapes.
    let m = manifest();
    let zero = Tensor::zeros((), DType::F32, &Device::Cpu).unwrap();
    let mut tensors = HashMap::new();
    for (k, v) in m["models"]["text_encoder"].as_object().unwrap() {
        let mut shape: Vec<usize> =
            v["shape"].as_array().unwrap().iter().map(|x| x.as_u64().unwrap() as usize).collect();
        if k == "text_model.encoder.layers.3.mlp.fc1.weight" {
            shape[0] = 3000;
        }
        tensors.insert(k.clone(), zero.broadcast_as(shape.as_slice()).unwrap());
    }
    let (vb, _) = WeightFile::from_tensors("te.safetensors", tensors).tracked(DType::F32, &Device::Cpu);
    let e = ClipText::new(vb, &config::clip_spec(&config_of("text_encoder")).unwrap()).err().unwrap().to_string();
    assert!(e.contains("text_model.encoder.layers.3.mlp.fc1.weight") && e.contains("[3000, 768]"), "{e}");
}
