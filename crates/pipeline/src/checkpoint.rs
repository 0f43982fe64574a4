//! Optimisation checkpoints for `--resume`: the latent map, the Adam moments, the step and
//! the loss curve so far, in one safetensors file whose metadata carries a key of the run
//! (prompt, seed, config): a checkpoint of a different run is refused, not silently mixed
//! in. Resuming replays nothing and gives the same bytes as an uninterrupted run, because
//! every input of the remaining steps is in the file.

use crate::LossRecord;
use safetensors::tensor::TensorView;
use std::collections::HashMap;

/// Where an interrupted optimisation stood.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    /// [`run_key`] of the run that wrote it.
    pub key: String,
    /// Optimisation steps done (0: right after the fit).
    pub step: usize,
    /// Map side length.
    pub resolution: usize,
    pub channels: usize,
    pub map: Vec<f32>,
    /// The map right after the fit (the optimisation's start, for `init_metrics`).
    pub fit_map: Vec<f32>,
    pub adam_m: Vec<f32>,
    pub adam_v: Vec<f32>,
    pub curve: Vec<LossRecord>,
    /// The fit's summary (JSON), kept so the resumed report says how the fit went.
    pub fit_json: String,
}

/// A stable 64-bit FNV-1a hash, hex (run keys must not depend on the Rust version's
/// `Hash` implementation).
pub fn fnv1a(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// The key of a run: prompt, seed, effective config and the crate version.
pub fn run_key(prompt: &str, seed: u64, config_toml: &str) -> String {
    let text = format!("{}\n{seed}\n{config_toml}\n{}", prompt, env!("CARGO_PKG_VERSION"));
    fnv1a(text.as_bytes())
}

impl Checkpoint {
    pub fn to_bytes(&self) -> Result<Vec<u8>, String> {
        let n = self.map.len();
        if self.adam_m.len() != n
            || self.adam_v.len() != n
            || self.fit_map.len() != n
            || n != self.resolution * self.resolution * self.channels
        {
            return Err("checkpoint arrays disagree in size".into());
        }
        let to_bytes = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        let (a, b, c, d) =
            (to_bytes(&self.map), to_bytes(&self.adam_m), to_bytes(&self.adam_v), to_bytes(&self.fit_map));
        let shape = vec![self.resolution, self.resolution, self.channels];
        fn view<'d>(d: &'d [u8], shape: &[usize]) -> Result<TensorView<'d>, String> {
            TensorView::new(safetensors::Dtype::F32, shape.to_vec(), d).map_err(|e| e.to_string())
        }
        let mut meta = HashMap::new();
        meta.insert("key".to_string(), self.key.clone());
        meta.insert("step".to_string(), self.step.to_string());
        meta.insert("curve".to_string(), serde_json::to_string(&self.curve).map_err(|e| e.to_string())?);
        meta.insert("fit".to_string(), self.fit_json.clone());
        safetensors::serialize(
            [
                ("map", view(&a, &shape)?),
                ("adam_m", view(&b, &shape)?),
                ("adam_v", view(&c, &shape)?),
                ("fit_map", view(&d, &shape)?),
            ],
            Some(meta),
        )
        .map_err(|e| e.to_string())
    }

    /// Parses a checkpoint; `name` appears in errors.
    pub fn from_bytes(bytes: &[u8], name: &str) -> Result<Checkpoint, String> {
        let (_, header) =
            safetensors::SafeTensors::read_metadata(bytes).map_err(|e| format!("{name}: not a checkpoint ({e})"))?;
        let st = safetensors::SafeTensors::deserialize(bytes).map_err(|e| format!("{name}: not a checkpoint ({e})"))?;
        let meta = header.metadata().clone().ok_or_else(|| format!("{name}: no metadata"))?;
        let get = |k: &str| meta.get(k).cloned().ok_or_else(|| format!("{name}: metadata {k} missing"));
        let read = |t: &str| -> Result<(Vec<usize>, Vec<f32>), String> {
            let v = st.tensor(t).map_err(|_| format!("{name}: tensor {t} missing"))?;
            if v.dtype() != safetensors::Dtype::F32 || v.shape().len() != 3 {
                return Err(format!("{name}: tensor {t} is not F32 [R, R, C]"));
            }
            let d: Vec<f32> = v.data().chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
            if d.iter().any(|x| !x.is_finite()) {
                return Err(format!("{name}: tensor {t} has a non-finite value"));
            }
            Ok((v.shape().to_vec(), d))
        };
        let (shape, map) = read("map")?;
        let (s2, adam_m) = read("adam_m")?;
        let (s3, adam_v) = read("adam_v")?;
        let (s4, fit_map) = read("fit_map")?;
        if s2 != shape || s3 != shape || s4 != shape || shape[0] != shape[1] {
            return Err(format!("{name}: tensor shapes disagree"));
        }
        Ok(Checkpoint {
            key: get("key")?,
            step: get("step")?.parse().map_err(|_| format!("{name}: bad step"))?,
            resolution: shape[0],
            channels: shape[2],
            map,
            fit_map,
            adam_m,
            adam_v,
            curve: serde_json::from_str(&get("curve")?).map_err(|e| format!("{name}: bad curve ({e})"))?,
            fit_json: get("fit")?,
        })
    }
}
