#!/usr/bin/env bash
# The multi-frame pass against frame by frame at equal error on a real asset with moving
# objects: the spinning pyramids (../shared/testdata/real/spinning-pyramids, untouched: three
# instanced subdivision pyramids, matrix-animated, seen by the asset's own still camera) over
# frames 1-24, with a floor, a wall and lights of my own (bench/real_spin/shot.usda), 280×120,
# flattened first so USD loading is not timed. A reference of two 128-spp frame-by-frame halves
# (kept in the output folder), frame by frame at 4 … 64 spp and the pass at 1 … 8 spp with the
# default window and at ±8, each run twice (times: medians; errors from the second), then the
# table and the speed-up at equal error from bench/real_dolly/report.py.
#
#   pipeline/bootstrap.sh bench/real_spin.sh [OUT_DIR] [SHOT]  (default: $TMPDIR/reel-real-spin,
#                                                                bench/real_spin/shot.usda)
# SHOT bench/real_spin/glossy_floor.usda: the same with a polished floor.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="${1:-${TMPDIR:-/tmp}/reel-real-spin}"
shot="${2:-$root/bench/real_spin/shot.usda}"
source "$root/bench/real_bench.sh"
flattened_shot "$shot"
equal_error_bench 8 --res 280 120
