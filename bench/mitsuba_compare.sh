#!/usr/bin/env bash
# Reel's path tracer against Mitsuba 3 (PyPI `mitsuba`, variant llvm_ad_rgb; scalar_rgb too) on
# the same shot at the same resolution and samples: bench/cornell/cornell.usda (the Cornell box of
# renderer/src/scenes/mod.rs, 320x240, 16 spp, RenderVars on), flattened once with `reel flatten`
# (untimed), then `reel render` of the .reel (whole process, job and render-only times, median
# of 5) against Mitsuba's render of the same geometry read with usd-core (median of 5 after a
# warm-up that compiles its kernels); then both at 1024 spp, compared image to image.
# Target (issue 11): Reel's camera samples/s >= 0.9x Mitsuba llvm's.
#
#   pipeline/bootstrap.sh bench/mitsuba_compare.sh [--truth-spp N] [--runs N] [--variants V,...]
#
# REEL_BIN=PATH uses that reel binary (default: cargo build --release -p pipeline, then
# target/release/reel); REEL_MITSUBA_DIR=DIR keeps the work files (images, timings.json) in DIR.
# Mitsuba's llvm variants need LLVM 19 (`apt-get install libllvm19`; LLVM 15 aborts): found in
# the usual places, or given as DRJIT_LIBLLVM_PATH.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
python="${REEL_PYTHON:-$root/.venv/bin/python}"
export REEL_VENV="${REEL_VENV:-$root/.venv}"
"$python" -c 'import mitsuba' 2>/dev/null || "$python" -m pip install -q 'mitsuba==3.9.1'
if [ -z "${DRJIT_LIBLLVM_PATH:-}" ]; then
  for lib in /usr/lib/llvm-19/lib/libLLVM.so.1 /usr/lib/llvm-19/lib/libLLVM.so \
             /usr/lib/x86_64-linux-gnu/libLLVM.so.19.1 /usr/lib/x86_64-linux-gnu/libLLVM-19.so \
             /usr/lib/aarch64-linux-gnu/libLLVM.so.19.1 /usr/lib/aarch64-linux-gnu/libLLVM-19.so; do
    if [ -e "$lib" ]; then export DRJIT_LIBLLVM_PATH="$lib"; break; fi
  done
fi
if [ -z "${DRJIT_LIBLLVM_PATH:-}" ] || [ ! -e "$DRJIT_LIBLLVM_PATH" ]; then
  echo "mitsuba_compare: LLVM 19 not found (Mitsuba's llvm variants abort with LLVM 15)." >&2
  echo "  install it: sudo apt-get install libllvm19   (or set DRJIT_LIBLLVM_PATH)" >&2
  exit 1
fi
if [ -n "${REEL_BIN:-}" ]; then
  reel="$REEL_BIN"
else
  cargo build -q --release -p pipeline --manifest-path "$root/Cargo.toml"
  reel="$root/target/release/reel"
fi
if [ -n "${REEL_MITSUBA_DIR:-}" ]; then
  out="$REEL_MITSUBA_DIR"
  mkdir -p "$out"
else
  out="$(mktemp -d)"
  trap 'rm -rf "$out"' EXIT
fi
echo "reel: $reel ($(git -C "$root" rev-parse --short HEAD)$(git -C "$root" diff --quiet HEAD -- renderer pipeline usd_bridge || echo ', working tree modified')); LLVM: $DRJIT_LIBLLVM_PATH; $(nproc) cores"
"$python" "$root/bench/mitsuba_compare.py" --reel "$reel" --usd "$root/bench/cornell/cornell.usda" \
  --work "$out" "$@"
