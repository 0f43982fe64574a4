//! Safetensors weight files of a diffusers folder, checked and served to candle's
//! `VarBuilder` with errors that name the file and the tensor (missing tensor, wrong shape,
//! non-float dtype). fp16, bf16 and fp32 files load; every tensor is converted to the
//! compute dtype on the way in. Non-float tensors the model never asks for (the int64
//! `position_ids` older transformers exports carry) are skipped; every tensor of the file the
//! model did not ask for is listed by [`Loaded::unused`]. Pickle (`.bin`) folders are refused
//! with the command that converts them.

use crate::GuideError;
use candle_core::{DType, Device, Shape, Tensor};
use candle_nn::var_builder::SimpleBackend;
use candle_nn::VarBuilder;
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// File names diffusers and transformers use for one model's weights, fp32 first.
pub const WEIGHT_FILES: [&str; 4] = [
    "diffusion_pytorch_model.safetensors",
    "model.safetensors",
    "diffusion_pytorch_model.fp16.safetensors",
    "model.fp16.safetensors",
];

/// Pickle weight files (refused: they can run code when read).
pub const PICKLE_FILES: [&str; 4] =
    ["diffusion_pytorch_model.bin", "pytorch_model.bin", "diffusion_pytorch_model.fp16.bin", "pytorch_model.fp16.bin"];

/// The weights of one model folder.
pub struct WeightFile {
    pub path: PathBuf,
    tensors: HashMap<String, Tensor>,
    /// Non-float tensors of the file (name → dtype), not loaded.
    skipped: BTreeMap<String, String>,
}

/// Which tensor names a model built from a [`WeightFile`] asked for.
#[derive(Clone)]
pub struct Loaded {
    pub path: PathBuf,
    names: Vec<String>,
    requested: Arc<Mutex<BTreeSet<String>>>,
}

impl Loaded {
    /// Tensors of the file the model did not ask for (sorted), skipped non-float ones included.
    pub fn unused(&self) -> Vec<String> {
        let req = self.requested.lock().expect("lock");
        self.names.iter().filter(|n| !req.contains(*n)).cloned().collect()
    }

    /// Every name the model asked for (sorted).
    pub fn requested(&self) -> Vec<String> {
        self.requested.lock().expect("lock").iter().cloned().collect()
    }
}

/// The command that rewrites a pickle folder as safetensors, for the refusal message.
fn conversion_hint(folder: &Path) -> String {
    let part = folder.file_name().and_then(|n| n.to_str()).unwrap_or("");
    let parent = folder.parent().unwrap_or(folder);
    if matches!(part, "unet" | "vae" | "text_encoder") {
        format!(
            "convert the pipeline folder once with diffusers: python3 -c \"import diffusers; \
             diffusers.DiffusionPipeline.from_pretrained('{0}').save_pretrained('{0}', safe_serialization=True)\"",
            parent.display()
        )
    } else {
        format!(
            "convert it once with diffusers: python3 -c \"import diffusers; \
             diffusers.ControlNetModel.from_pretrained('{0}').save_pretrained('{0}', safe_serialization=True)\"",
            folder.display()
        )
    }
}

impl WeightFile {
    /// Finds the weights in `folder` (one of [`WEIGHT_FILES`]); with `prefer_fp16` the
    /// `.fp16` variant comes first. A folder with only pickle weights is refused with the
    /// conversion command.
    pub fn find_for(folder: &Path, prefer_fp16: bool) -> Result<PathBuf, GuideError> {
        if !folder.is_dir() {
            return Err(GuideError::Missing { path: folder.to_path_buf(), what: "a model folder".into() });
        }
        let mut order: Vec<&str> = WEIGHT_FILES.to_vec();
        if prefer_fp16 {
            order.rotate_left(2);
        }
        if let Some(p) = order.iter().map(|n| folder.join(n)).find(|p| p.is_file()) {
            return Ok(p);
        }
        if let Some(p) = PICKLE_FILES.iter().map(|n| folder.join(n)).find(|p| p.is_file()) {
            return Err(GuideError::malformed(
                p,
                format!(
                    "PyTorch pickle weights are not read (only .safetensors: a pickle can run code when loaded); {}",
                    conversion_hint(folder)
                ),
            ));
        }
        Err(GuideError::Missing {
            path: folder.to_path_buf(),
            what: format!("a weight file ({})", WEIGHT_FILES.join(" or ")),
        })
    }

    /// [`WeightFile::find_for`] with the fp32 file first.
    pub fn find(folder: &Path) -> Result<PathBuf, GuideError> {
        Self::find_for(folder, false)
    }

    /// Reads `path`; float tensors are loaded, the others only noted (an error if asked for).
    pub fn open(path: &Path, device: &Device) -> Result<Self, GuideError> {
        let bytes = std::fs::read(path).map_err(|e| GuideError::malformed(path, e.to_string()))?;
        let st = safetensors::SafeTensors::deserialize(&bytes)
            .map_err(|e| GuideError::malformed(path, format!("not a safetensors file: {e}")))?;
        let mut tensors = HashMap::new();
        let mut skipped = BTreeMap::new();
        for (name, view) in st.tensors() {
            use safetensors::Dtype as D;
            if !matches!(view.dtype(), D::F16 | D::BF16 | D::F32 | D::F64) {
                skipped.insert(name, format!("{:?}", view.dtype()));
                continue;
            }
            let t = candle_core::safetensors::Load::load(&view, device)
                .map_err(|e| GuideError::malformed(path, format!("tensor {name}: {e}")))?;
            tensors.insert(name, t);
        }
        Ok(Self { path: path.to_path_buf(), tensors, skipped })
    }

    /// Tensors already in memory, served as if read from `path` (the key-manifest test
    /// builds full-size models from zero-stride stand-ins this way).
    pub fn from_tensors(path: impl Into<PathBuf>, tensors: HashMap<String, Tensor>) -> Self {
        Self { path: path.into(), tensors, skipped: BTreeMap::new() }
    }

    /// Names of the tensors in the file (float and skipped), sorted.
    pub fn names(&self) -> Vec<&str> {
        let mut v: Vec<&str> = self.tensors.keys().chain(self.skipped.keys()).map(String::as_str).collect();
        v.sort();
        v
    }

    /// The shape of tensor `name` (empty when it is missing).
    pub fn dims(&self, name: &str) -> Vec<usize> {
        self.tensors.get(name).map(|t| t.dims().to_vec()).unwrap_or_default()
    }

    /// A `VarBuilder` over these tensors in `dtype` on `device`.
    pub fn var_builder(self, dtype: DType, device: &Device) -> VarBuilder<'static> {
        self.tracked(dtype, device).0
    }

    /// A `VarBuilder` and the record of what the model built from it asks for.
    pub fn tracked(self, dtype: DType, device: &Device) -> (VarBuilder<'static>, Loaded) {
        let names = self.names().into_iter().map(str::to_string).collect();
        let requested = Arc::new(Mutex::new(BTreeSet::new()));
        let loaded = Loaded { path: self.path.clone(), names, requested: requested.clone() };
        let backend: Box<dyn SimpleBackend> =
            Box::new(Checked { path: self.path, tensors: self.tensors, skipped: self.skipped, requested });
        (VarBuilder::from_backend(backend, dtype, device.clone()), loaded)
    }
}

struct Checked {
    path: PathBuf,
    tensors: HashMap<String, Tensor>,
    skipped: BTreeMap<String, String>,
    requested: Arc<Mutex<BTreeSet<String>>>,
}

impl Checked {
    fn tensor(&self, name: &str) -> candle_core::Result<&Tensor> {
        self.requested.lock().expect("lock").insert(name.to_string());
        if let Some(dt) = self.skipped.get(name) {
            return Err(candle_core::Error::Msg(format!(
                "{}: tensor {name}: dtype {dt} is not a float type (fp16, bf16 or fp32 expected)",
                self.path.display()
            )));
        }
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
        // A probe (candle asks "to_q.weight or query.weight?"), not a use.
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
