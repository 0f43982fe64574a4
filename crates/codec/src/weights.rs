//! Codec weights in safetensors files, with the configuration in the header metadata.
//!
//! Loading checks everything before building a codec: the file parses, the metadata
//! holds a valid [`CodecConfig`], every expected tensor is present with dtype F32, the
//! expected shape and finite values, and there are no unexpected tensors. Each failure
//! names the file and (where one is at fault) the tensor.

use crate::model::{CodecConfig, StrandCodec};
use crate::CodecError;
use candle_core::{DType, Device, Tensor};
use safetensors::tensor::{Dtype, TensorView};
use safetensors::SafeTensors;
use std::collections::HashMap;
use std::path::Path;

/// Metadata key holding the codec configuration as JSON.
pub const CONFIG_KEY: &str = "strandhead_codec_config";

/// The committed default weights (trained by `strandhead train-codec`; the command and
/// the corpus are in docs/CODEC.md).
pub const DEFAULT_WEIGHTS: &[u8] = include_bytes!("../../../assets/codec/codec.safetensors");

/// The committed default codec.
pub fn load_default() -> Result<StrandCodec, CodecError> {
    from_bytes(DEFAULT_WEIGHTS, Path::new("assets/codec/codec.safetensors (built in)"))
}

/// Serialises a codec (deterministic bytes: tensors sorted by name, one metadata key).
pub fn to_bytes(codec: &StrandCodec) -> Result<Vec<u8>, CodecError> {
    let shapes = codec.config().tensor_shapes();
    let mut bufs: Vec<(String, Vec<usize>, Vec<u8>)> = Vec::new();
    for ((name, shape), t) in shapes.into_iter().zip(codec.weights()) {
        let v = t.to_dtype(DType::F32)?.flatten_all()?.to_vec1::<f32>()?;
        bufs.push((name, shape, v.iter().flat_map(|x| x.to_le_bytes()).collect()));
    }
    let views = bufs
        .iter()
        .map(|(n, s, b)| {
            Ok((n.clone(), TensorView::new(Dtype::F32, s.clone(), b).map_err(|e| CodecError::Config(e.to_string()))?))
        })
        .collect::<Result<Vec<_>, CodecError>>()?;
    let cfg = serde_json::to_string(codec.config()).map_err(|e| CodecError::Config(e.to_string()))?;
    let meta = HashMap::from([(CONFIG_KEY.to_string(), cfg)]);
    safetensors::serialize(views, Some(meta)).map_err(|e| CodecError::Config(e.to_string()))
}

/// Parses codec weights from bytes; `name` is used in error messages.
pub fn from_bytes(bytes: &[u8], name: &Path) -> Result<StrandCodec, CodecError> {
    let path = name.to_path_buf();
    let file_err = |what: String| CodecError::WeightFile { path: path.clone(), what };
    let (_, meta) = SafeTensors::read_metadata(bytes).map_err(|e| file_err(format!("not a safetensors file ({e})")))?;
    let st = SafeTensors::deserialize(bytes).map_err(|e| file_err(format!("not a safetensors file ({e})")))?;
    let cfg_json = meta
        .metadata()
        .as_ref()
        .and_then(|m| m.get(CONFIG_KEY))
        .ok_or_else(|| file_err(format!("header metadata has no `{CONFIG_KEY}` (not a strandhead codec file)")))?;
    let config: CodecConfig = serde_json::from_str(cfg_json)
        .map_err(|e| file_err(format!("metadata `{CONFIG_KEY}` is not a codec config: {e}")))?;
    config.validate().map_err(|e| file_err(format!("metadata `{CONFIG_KEY}`: {e}")))?;
    let tensor_err =
        |tensor: &str, what: String| CodecError::WeightTensor { path: path.clone(), tensor: tensor.to_string(), what };
    let shapes = config.tensor_shapes();
    let mut names: Vec<&str> = st.names();
    names.sort_unstable();
    for n in &names {
        if !shapes.iter().any(|(s, _)| s == n) {
            return Err(tensor_err(n, "unexpected tensor for this codec configuration".into()));
        }
    }
    let mut weights = Vec::with_capacity(shapes.len());
    for (tname, shape) in &shapes {
        let view = st.tensor(tname).map_err(|_| tensor_err(tname, "missing".into()))?;
        if view.dtype() != Dtype::F32 {
            return Err(tensor_err(tname, format!("dtype {:?}, expected F32", view.dtype())));
        }
        if view.shape() != shape.as_slice() {
            return Err(tensor_err(tname, format!("shape {:?}, expected {shape:?}", view.shape())));
        }
        let data: Vec<f32> =
            view.data().chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
        if let Some(i) = data.iter().position(|x| !x.is_finite()) {
            return Err(tensor_err(tname, format!("value {i} is not finite")));
        }
        weights.push(Tensor::from_vec(data, shape.clone(), &Device::Cpu)?);
    }
    StrandCodec::from_weights(config, weights)
}

/// Writes a codec atomically (temp file in the same folder, then rename).
pub fn save(codec: &StrandCodec, path: &Path) -> Result<(), CodecError> {
    let bytes = to_bytes(codec)?;
    write_atomic(path, &bytes)
}

/// Reads a codec from a file.
pub fn load(path: &Path) -> Result<StrandCodec, CodecError> {
    let bytes = std::fs::read(path)
        .map_err(|e| CodecError::WeightFile { path: path.to_path_buf(), what: format!("cannot read: {e}") })?;
    from_bytes(&bytes, path)
}

/// Writes bytes to `path` atomically ([`strandhead_geom::fs::write_atomic`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), CodecError> {
    strandhead_geom::fs::write_atomic(path, bytes)
        .map_err(|source| CodecError::Write { path: path.to_path_buf(), source })
}
