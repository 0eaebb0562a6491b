#!/usr/bin/env bash
# The multi-frame pass against frame by frame at equal error on a real asset: the shader ball
# (../shared/testdata/real/shaderball, untouched) under a 24-frame camera dolly
# (bench/real_dolly/shot.usda), 160×120, flattened first so USD loading is not timed. A
# reference of two 128-spp frame-by-frame halves (kept in the output folder), frame by frame at
# 4 … 64 spp and the pass at 1 … 8 spp with the default window and at ±8 and ±15, each run twice
# (times: medians; errors from the second), then a table and the speed-up at equal error
# (read between frame by frame's runs) from bench/real_dolly/report.py (bench/real_bench.sh).
#
#   pipeline/bootstrap.sh bench/real_dolly.sh [OUT_DIR]      (default: $TMPDIR/reel-real-dolly)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="${1:-${TMPDIR:-/tmp}/reel-real-dolly}"
source "$root/bench/real_bench.sh"
flattened_shot "$root/bench/real_dolly/shot.usda"
equal_error_bench "8 15" --allow-missing --res 160 120
