#!/usr/bin/env bash
# The multi-frame pass against frame by frame at equal error on a real asset with sub-pixel
# geometry against the sky: the PointInstancer grid (../shared/testdata/real/pi-grid-70k,
# untouched) under a sideways dolly, a sun and a dome (bench/real_grid/shot.usda; with
# REEL_GRID_DIMMING=1 the dome dims and brightens, bench/real_grid/dimming.usda), 160×90,
# flattened first so USD loading is not timed; the table and the speed-up at equal error from
# bench/real_dolly/report.py (bench/real_bench.sh). The pass's failure case: bench/README.md.
#
#   pipeline/bootstrap.sh bench/real_grid.sh [OUT_DIR]   (default: $TMPDIR/reel-real-grid)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
shot="$root/bench/real_grid/shot.usda"
[ -z "${REEL_GRID_DIMMING:-}" ] || shot="$root/bench/real_grid/dimming.usda"
out="${1:-${TMPDIR:-/tmp}/reel-real-grid}"
source "$root/bench/real_bench.sh"
flattened_shot "$shot"
REEL_REF_SPP="${REEL_REF_SPP:-64}" equal_error_bench 6 --res 160 90
