//! Safetensors weight files of a diffusers folder, checked and served to candle's
//! `VarBuilder` with errors that name the file and the tensor (missing tensor, wrong shape,
//! non-float dtype). fp16, bf16 and fp32 files load; every tensor is converted to the
//! compute dtype on the way in.

use crate::GuideError;
use candle_core::{DType, Device, Shape, Tensor};
use candle_nn::var_builder::SimpleBackend;
use candle_nn::VarBuilder;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// File names diffusers and transformers use for one model's weights, in preference order.
pub const WEIGHT_FILES: [&str; 4] = [
    "diffusion_pytorch_model.safetensors",
    "diffusion_pytorch_model.fp16.safetensors",
    "model.safetensors",
    "model.fp16.safetensors",
];

/// The weights of one model folder.
pub struct WeightFile {
    pub path: PathBuf,
    tensors: HashMap<String, Tensor>,
}

impl WeightFile {
    /// Finds the weights in `folder` (one of [`WEIGHT_FILES`]).
    pub fn find(folder: &Path) -> Result<PathBuf, GuideError> {
        if !folder.is_dir() {
            return Err(GuideError::Missing { path: folder.to_path_buf(), what: "a model folder".into() });
        }
        WEIGHT_FILES.iter().map(|n| folder.join(n)).find(|p| p.is_file()).ok_or_else(|| GuideError::Missing {
            path: folder.to_path_buf(),
            what: format!("a weight file ({})", WEIGHT_FILES.join(" or ")),
        })
    }

    /// Reads `path`, checking every tensor's dtype before anything is converted.
    pub fn open(path: &Path, device: &Device) -> Result<Self, GuideError> {
        let bytes = std::fs::read(path).map_err(|e| GuideError::malformed(path, e.to_string()))?;
        let st = safetensors::SafeTensors::deserialize(&bytes)
            .map_err(|e| GuideError::malformed(path, format!("not a safetensors file: {e}")))?;
        let mut names = st.names();
        names.sort();
        for name in names {
            let view = st.tensor(name).map_err(|e| GuideError::malformed(path, e.to_string()))?;
            use safetensors::Dtype as D;
            if !matches!(view.dtype(), D::F16 | D::BF16 | D::F32 | D::F64) {
                return Err(GuideError::Tensor {
                    path: path.to_path_buf(),
                    tensor: name.to_string(),
                    message: format!("dtype {:?} is not a float type (fp16, bf16 or fp32 expected)", view.dtype()),
                });
            }
        }
        let tensors = candle_core::safetensors::load_buffer(&bytes, device)
            .map_err(|e| GuideError::malformed(path, e.to_string()))?;
        Ok(Self { path: path.to_path_buf(), tensors })
    }

    /// Names of the tensors in the file, sorted.
    pub fn names(&self) -> Vec<&str> {
        let mut v: Vec<&str> = self.tensors.keys().map(String::as_str).collect();
        v.sort();
        v
    }

    /// The shape of tensor `name` (empty when it is missing).
    pub fn dims(&self, name: &str) -> Vec<usize> {
        self.tensors.get(name).map(|t| t.dims().to_vec()).unwrap_or_default()
    }

    /// A `VarBuilder` over these tensors in `dtype` on `device`.
    pub fn var_builder(self, dtype: DType, device: &Device) -> VarBuilder<'static> {
        let backend: Box<dyn SimpleBackend> = Box::new(Checked { path: self.path, tensors: self.tensors });
        VarBuilder::from_backend(backend, dtype, device.clone())
    }
}

struct Checked {
    path: PathBuf,
    tensors: HashMap<String, Tensor>,
}

impl Checked {
    fn tensor(&self, name: &str) -> candle_core::Result<&Tensor> {
        self.tensors
            .get(name)
            .ok_or_else(|| candle_core::Error::Msg(format!("{}: tensor {name} is missing", self.path.display())))
    }
}

impl SimpleBackend for Checked {
    fn get(
        &self,
        s: Shape,
        name: &str,
        _h: candle_nn::Init,
        dtype: DType,
        dev: &Device,
    ) -> candle_core::Result<Tensor> {
        let t = self.tensor(name)?;
        if t.shape() != &s {
            return Err(candle_core::Error::Msg(format!(
                "{}: tensor {name} has shape {:?}, the config needs {:?}",
                self.path.display(),
                t.dims(),
                s.dims()
            )));
        }
        t.to_dtype(dtype)?.to_device(dev)
    }

    fn get_unchecked(&self, name: &str, dtype: DType, dev: &Device) -> candle_core::Result<Tensor> {
        self.tensor(name)?.to_dtype(dtype)?.to_device(dev)
    }

    fn contains_tensor(&self, name: &str) -> bool {
        self.tensors.contains_key(name)
    }
}

/// Converts a candle error raised while building a model from `path` into a [`GuideError`]
/// that names the file (the message names the tensor).
pub fn build_error(path: &Path, e: candle_core::Error) -> GuideError {
    let msg = e.to_string();
    let prefix = format!("{}: ", path.display());
    GuideError::malformed(path, msg.strip_prefix(&prefix).unwrap_or(&msg).to_string())
}
