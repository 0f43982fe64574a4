//! Choosing the candle device by name (`--device cpu|cuda|cuda:N`). CUDA needs this crate's
//! `cuda` cargo feature, which builds candle's CUDA kernels and so needs `nvcc` at build time.

use crate::GuideError;
use candle_core::Device;

/// How to get a CUDA build, for error messages and docs.
pub const CUDA_HELP: &str = "rebuild with the `cuda` cargo feature (cargo build --release -p strandhead --features cuda); \
building it needs the CUDA toolkit's nvcc on PATH (the nvidia-cuda-nvcc Python wheels provide one) and a CUDA driver at run time";

/// `"cpu"`, `"cuda"` (GPU 0) or `"cuda:N"`.
pub fn device_from_name(name: &str) -> Result<Device, GuideError> {
    let name = name.trim().to_ascii_lowercase();
    if name == "cpu" {
        return Ok(Device::Cpu);
    }
    let ordinal = match name.strip_prefix("cuda") {
        Some("") => 0,
        Some(rest) => match rest.strip_prefix(':').and_then(|n| n.parse::<usize>().ok()) {
            Some(n) => n,
            None => return Err(GuideError::Input(format!("device {name:?}: expected cpu, cuda or cuda:N"))),
        },
        None => return Err(GuideError::Input(format!("device {name:?}: expected cpu, cuda or cuda:N"))),
    };
    cuda(ordinal, &name)
}

#[cfg(feature = "cuda")]
fn cuda(ordinal: usize, name: &str) -> Result<Device, GuideError> {
    Device::new_cuda(ordinal).map_err(|e| GuideError::Input(format!("device {name}: CUDA is not usable: {e}")))
}

#[cfg(not(feature = "cuda"))]
fn cuda(_ordinal: usize, name: &str) -> Result<Device, GuideError> {
    Err(GuideError::Input(format!("device {name}: this strandhead was built without CUDA support; {CUDA_HELP}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_and_cuda_without_the_feature_says_how() {
        assert!(device_from_name("cpu").unwrap().is_cpu());
        assert!(device_from_name("CPU").unwrap().is_cpu());
        assert!(device_from_name("gpu").unwrap_err().to_string().contains("expected cpu, cuda"));
        assert!(device_from_name("cuda:x").is_err());
        if !cfg!(feature = "cuda") {
            let e = device_from_name("cuda").unwrap_err().to_string();
            assert!(e.contains("--features cuda") && e.contains("nvcc"), "{e}");
        }
    }
}
