#!/usr/bin/env bash
# GPU check of the diffusion mode (docs/DIFFUSION.md "GPU check"). On a machine with an
# NVIDIA GPU, its driver and a Rust toolchain with this workspace's crates available:
#   1. finds nvcc (CUDA_ROOT, PATH, or the CUDA 13 wheel tree that `--fetch-nvcc DIR`
#      prepares on a machine that reaches PyPI; carry DIR over if the GPU machine cannot),
#   2. builds the CLI with `--features cuda`,
#   3. runs the diffusers parity tests and the loading tests on the GPU
#      (STRANDHEAD_PARITY_DEVICE=cuda),
#   4. times one geometry SDS step and one texture step at 512² with full-size random SD 1.5
#      weights generated locally (crates/guide/examples/gpu_check.rs), in f16 and f32,
# and prints one JSON line per dtype (the last lines of its output).
#
#   bench/gpu_check.sh [--fetch-nvcc DIR] [--out DIR] [--tiny]
#
# --tiny runs step 4 with the tiny test models (seconds; also works on a CPU-only machine
# with --device cpu via GPU_CHECK_DEVICE=cpu, to check the script itself).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=out/gpu_check
TINY=
while [ $# -gt 0 ]; do
  case "$1" in
    --fetch-nvcc)
      # The CUDA 13 wheels ship nvcc (the cu12 ones ship only ptxas); five wheels, one tree.
      dir=$2; mkdir -p "$dir/whl"
      python3 -m pip download --no-deps nvidia-cuda-nvcc nvidia-cuda-runtime nvidia-cuda-crt \
        nvidia-cuda-cccl nvidia-nvvm -d "$dir/whl"
      for w in "$dir"/whl/*.whl; do
        python3 -c "import zipfile,sys; zipfile.ZipFile(sys.argv[1]).extractall(sys.argv[2])" "$w" "$dir/cu"
      done
      chmod +x "$dir"/cu/nvidia/cu13/bin/* "$dir"/cu/nvidia/cu13/nvvm/bin/* || true
      echo "nvcc tree ready: export CUDA_ROOT=$PWD/$dir/cu/nvidia/cu13" >&2
      exit 0 ;;
    --out) OUT=$2; shift 2 ;;
    --tiny) TINY=--tiny; shift ;;
    *) echo "gpu_check.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
DEVICE=${GPU_CHECK_DEVICE:-cuda}
FEATURES=()
if [ "$DEVICE" != cpu ]; then
  if [ -n "${CUDA_ROOT:-}" ] && [ -x "$CUDA_ROOT/bin/nvcc" ]; then
    export PATH="$CUDA_ROOT/bin:$PATH"
  fi
  if ! command -v nvcc >/dev/null; then
    echo "gpu_check.sh: no nvcc: set CUDA_ROOT to a CUDA toolkit, or run bench/gpu_check.sh --fetch-nvcc DIR" >&2
    echo "  where PyPI is reachable and export CUDA_ROOT=DIR/cu/nvidia/cu13 (docs/DIFFUSION.md, CUDA)" >&2
    exit 2
  fi
  export CUDA_ROOT=${CUDA_ROOT:-$(dirname "$(dirname "$(command -v nvcc)")")}
  if [ -z "${CUDA_COMPUTE_CAP:-}" ]; then
    cap=$(nvidia-smi --query-gpu=compute_cap --format=csv,noheader | head -1 | tr -d .)
    export CUDA_COMPUTE_CAP=$cap
  fi
  # cudarc knows CUDA up to 13.4; newer toolkits build with this version's bindings.
  export CUDARC_CUDA_VERSION=${CUDARC_CUDA_VERSION:-13040}
  FEATURES=(--features cuda)
  nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader >&2
fi
mkdir -p "$OUT"
echo "== build" >&2
cargo build --release -p strandhead "${FEATURES[@]}" >&2
echo "== parity and loading tests on $DEVICE" >&2
STRANDHEAD_PARITY_DEVICE=$DEVICE cargo test --release -p strandhead-guide "${FEATURES[@]}" \
  --test parity --test loading >&2
echo "== one geometry SDS step and one texture step at 512²" >&2
for dtype in f16 f32; do
  if [ "$DEVICE" = cpu ] && [ "$dtype" = f16 ]; then continue; fi
  cargo run --release -q -p strandhead-guide "${FEATURES[@]}" --example gpu_check -- \
    --device "$DEVICE" --dtype "$dtype" --weights "$OUT/weights$TINY" $TINY | tee -a "$OUT/gpu_check.jsonl"
done
