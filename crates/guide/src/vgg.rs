//! VGG feature extractor for MSDS's perceptual loss, from user-supplied weights: a folder
//! holding `vgg16.safetensors` or `model.safetensors` with torchvision's names
//! (`features.{i}.weight` / `.bias`, i the index in `vgg16().features`). The layer layout is
//! read from the file: convolutions sorted by index, a 2×2 max-pool wherever the next
//! convolution's index is 3 further on (conv, ReLU, pool), and a feature tap after the last
//! ReLU of each block — so VGG16 (taps relu1_2 … relu5_3), VGG19 and small test networks all
//! load. Inputs are [0, 1] RGB, normalised with the ImageNet mean and standard deviation.

use crate::weights::WeightFile;
use crate::GuideError;
use candle_core::{DType, Device, Module, Result as CResult, Tensor};
use candle_nn::{Conv2d, Conv2dConfig};
use std::path::Path;

/// Weight file names looked for in the VGG folder.
pub const VGG_FILES: [&str; 2] = ["vgg16.safetensors", "model.safetensors"];

/// The convolutional part of a VGG network.
pub struct VggFeatures {
    /// Blocks of 3×3 convolutions (each followed by ReLU); a max-pool precedes every block
    /// but the first.
    blocks: Vec<Vec<Conv2d>>,
    mean: Tensor,
    std: Tensor,
    device: Device,
    dtype: DType,
}

impl VggFeatures {
    /// Loads the network from `dir` (see the module docs).
    pub fn load(dir: &Path, device: &Device, dtype: DType) -> Result<Self, GuideError> {
        if !dir.is_dir() {
            return Err(GuideError::Missing { path: dir.to_path_buf(), what: "a folder with VGG weights".into() });
        }
        let path = VGG_FILES.iter().map(|n| dir.join(n)).find(|p| p.is_file()).ok_or_else(|| GuideError::Missing {
            path: dir.to_path_buf(),
            what: format!("VGG weights ({})", VGG_FILES.join(" or ")),
        })?;
        let file = WeightFile::open(&path, device)?;
        let mut convs: Vec<usize> = file
            .names()
            .iter()
            .filter_map(|n| n.strip_prefix("features.")?.strip_suffix(".weight")?.parse().ok())
            .collect();
        convs.sort_unstable();
        if convs.is_empty() {
            return Err(GuideError::malformed(
                &path,
                "no features.{i}.weight tensors (torchvision VGG names expected)",
            ));
        }
        let shapes: Vec<(String, Vec<usize>)> =
            convs.iter().map(|i| format!("features.{i}.weight")).map(|n| (n.clone(), file.dims(&n))).collect();
        let vb = file.var_builder(dtype, device);
        let tensor_err =
            |name: &str, message: String| GuideError::Tensor { path: path.clone(), tensor: name.to_string(), message };
        let mut blocks: Vec<Vec<Conv2d>> = vec![vec![]];
        let mut in_ch = 3;
        for (k, &i) in convs.iter().enumerate() {
            let (name, dims) = &shapes[k];
            if dims.len() != 4 || dims[1] != in_ch || dims[2] != 3 || dims[3] != 3 {
                return Err(tensor_err(name, format!("shape {dims:?}, expected [out, {in_ch}, 3, 3]")));
            }
            let out = dims[0];
            if k > 0 && i - convs[k - 1] == 3 {
                blocks.push(vec![]);
            } else if k > 0 && i - convs[k - 1] != 2 {
                return Err(tensor_err(
                    name,
                    format!("follows features.{} (VGG layers are 2 apart, or 3 across a pool)", convs[k - 1]),
                ));
            }
            let cfg = Conv2dConfig { padding: 1, ..Default::default() };
            let conv = candle_nn::conv2d(in_ch, out, 3, cfg, vb.pp(format!("features.{i}")))
                .map_err(|e| crate::weights::build_error(&path, e))?;
            blocks.last_mut().expect("one block at least").push(conv);
            in_ch = out;
        }
        let mean = Tensor::new(&[0.485f32, 0.456, 0.406], device)?.to_dtype(dtype)?.reshape((1, 3, 1, 1))?;
        let std = Tensor::new(&[0.229f32, 0.224, 0.225], device)?.to_dtype(dtype)?.reshape((1, 3, 1, 1))?;
        Ok(Self { blocks, mean, std, device: device.clone(), dtype })
    }

    /// Number of feature taps (blocks).
    pub fn taps(&self) -> usize {
        self.blocks.len()
    }

    pub fn device(&self) -> &Device {
        &self.device
    }

    pub fn dtype(&self) -> DType {
        self.dtype
    }

    /// Features after each block of `x` (B, 3, H, W) in [0, 1]; differentiable in `x`.
    pub fn features(&self, x: &Tensor) -> CResult<Vec<Tensor>> {
        let mut h = x.broadcast_sub(&self.mean)?.broadcast_div(&self.std)?;
        let mut out = Vec::with_capacity(self.blocks.len());
        for (b, convs) in self.blocks.iter().enumerate() {
            if b > 0 && h.dim(2)? >= 2 && h.dim(3)? >= 2 {
                h = h.max_pool2d(2)?;
            }
            for c in convs {
                h = c.forward(&h)?.relu()?;
            }
            out.push(h.clone());
        }
        Ok(out)
    }
}

/// Writes a small random VGG-layout file (torchvision names, 2 blocks) for tests.
pub fn write_test_vgg(dir: &Path, seed: u64) -> Result<(), GuideError> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let layers = [(0usize, 3usize, 8usize), (2, 8, 8), (5, 8, 16), (7, 16, 16)];
    let mut tensors = std::collections::BTreeMap::new();
    for (i, cin, cout) in layers {
        let a = (2.0 / (9.0 * cin as f64)).sqrt();
        let w: Vec<f32> = (0..cout * cin * 9).map(|_| rng.gen_range(-a..a) as f32).collect();
        tensors.insert(format!("features.{i}.weight"), Tensor::from_vec(w, (cout, cin, 3, 3), &Device::Cpu)?);
        tensors.insert(format!("features.{i}.bias"), Tensor::zeros(cout, DType::F32, &Device::Cpu)?);
    }
    std::fs::create_dir_all(dir).map_err(|e| GuideError::malformed(dir, e.to_string()))?;
    let path = dir.join(VGG_FILES[0]);
    candle_core::safetensors::save(&tensors.into_iter().collect::<std::collections::HashMap<_, _>>(), &path)
        .map_err(|e| GuideError::malformed(&path, e.to_string()))?;
    Ok(())
}
