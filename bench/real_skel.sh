#!/usr/bin/env bash
# The multi-frame pass against frame by frame at equal error on a real deforming asset:
# Pixar's UsdSkel skinning test (../shared/testdata/real/skel-bake-reference/lbs.usda,
# untouched: three skinned meshes and three skinned implicit shapes over frames 1-30) on a
# ground of my own under a still camera, a sun and a dome (bench/real_skel/shot.usda; with
# REEL_SKEL_DIMMING=1 the dome dims and brightens, bench/real_skel/dimming.usda), 160×90,
# flattened first so USD loading is not timed. A reference of two 64-spp frame-by-frame halves
# (REEL_REF_SPP; kept in the output folder), frame by frame at 4 … 64 spp and the pass at 1 … 8
# spp with the default window and at ±8, each run twice (times: medians; errors from the
# second), then the table and the speed-up at equal error from bench/real_dolly/report.py.
#
#   pipeline/bootstrap.sh bench/real_skel.sh [OUT_DIR]   (default: $TMPDIR/reel-real-skel)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="${1:-${TMPDIR:-/tmp}/reel-real-skel}"
source "$root/bench/real_bench.sh"
shot="$root/bench/real_skel/shot.usda"
[ -z "${REEL_SKEL_DIMMING:-}" ] || shot="$root/bench/real_skel/dimming.usda"
flattened_shot "$shot"
REEL_REF_SPP="${REEL_REF_SPP:-64}" equal_error_bench 8 --res 160 90
