#!/usr/bin/env bash
# The multi-frame pass against frame by frame at equal error where the lights move: the shader
# ball (../shared/testdata/real/shaderball, untouched) under its own still camera while its
# whole light rig slides (bench/real_rig/shot.usda), 120×90, 24 frames, flattened first so USD
# loading is not timed. References of two 64-spp frame-by-frame halves, frame by frame at 4 … 64
# spp and the pass at 1 … 8 spp with the default window (±1: the lights that move carry all the
# light) and at ±2 and ±4 (the default before), each run twice, then the table and the speed-up
# at equal error from bench/real_dolly/report.py (bench/real_bench.sh).
#
#   pipeline/bootstrap.sh bench/real_rig.sh [OUT_DIR]      (default: $TMPDIR/reel-real-rig)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="${1:-${TMPDIR:-/tmp}/reel-real-rig}"
source "$root/bench/real_bench.sh"
flattened_shot "$root/bench/real_rig/shot.usda"
REEL_REF_SPP="${REEL_REF_SPP:-64}" equal_error_bench "2 4" --allow-missing --res 120 90
