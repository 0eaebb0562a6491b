#!/usr/bin/env bash
# bench/real_dolly.sh on the shader ball lacquered (bench/real_dolly/lacquered.usda: the ball,
# bars and base at roughness 0.15, narrow lobes the pass reuses in every frame with its weights
# by the whole path's density): the same runs, table and speed-up at equal error.
#
#   pipeline/bootstrap.sh bench/real_lacquered.sh [OUT_DIR]  (default: $TMPDIR/reel-real-lacquered)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="${1:-${TMPDIR:-/tmp}/reel-real-lacquered}"
source "$root/bench/real_bench.sh"
flattened_shot "$root/bench/real_dolly/lacquered.usda"
equal_error_bench "8 15" --allow-missing --res 160 120
