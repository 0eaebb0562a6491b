#!/usr/bin/env bash
# The bundled demo shot (pipeline/demo/shot.usda, 24 frames) at 160 × 90 as a user renders it:
# frame by frame and the multi-frame pass at 4 / 8 / 16 spp, three rounds (seeds 1-3), against a
# 1024-spp frame-by-frame reference of frames 6, 12 and 18; then per run the RMSE over those
# frames, the isolated bright pixels (brighter than 4× their 3×3 neighbourhood's median + 0.05)
# over all 24 frames, the brightest pixel over the reference, and the CPU seconds (medians).
#
#   pipeline/bootstrap.sh bench/demo.sh [OUT_DIR]     (default: $TMPDIR/reel-demo)
# REEL_BIN: the reel binary to time (default: this tree's, built first); REEL_BASE_BIN: a second
# binary whose pass runs alongside, round by round, for a side-by-side comparison.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="${1:-${TMPDIR:-/tmp}/reel-demo}"
python="${REEL_PYTHON:-$root/.venv/bin/python}"
reel="${REEL_BIN:-$root/target/release/reel}"
[ -n "${REEL_BIN:-}" ] || cargo build -q --release -p pipeline --manifest-path "$root/Cargo.toml"
shot="$root/pipeline/demo/shot.usda"
mkdir -p "$out"
[ -f "$out/ref/f.0018.exr" ] ||
  "$reel" render "$shot" --res 160 90 -p 1024 --reuse off --frames 6,12,18 -q -o "$out/ref/f.\$F4.exr"
: >"$out/times.txt"
run() { # name, binary, flags...
  local name=$1 bin=$2
  shift 2
  local cpu
  cpu=$({ /usr/bin/time -f "%U %S" "$bin" render "$shot" --res 160 90 -q "$@" -o "$out/$name/f.\$F4.exr" >/dev/null; } 2>&1 | tail -1)
  echo "$name $cpu" >>"$out/times.txt"
}
for round in 1 2 3; do
  for spp in 4 8 16; do
    run "fbf-$spp-$round" "$reel" --reuse off -p "$spp" --seed "$round"
    run "pass-$spp-$round" "$reel" -p "$spp" --seed "$round"
    [ -z "${REEL_BASE_BIN:-}" ] || run "base-$spp-$round" "$REEL_BASE_BIN" -p "$spp" --seed "$round"
  done
done
"$python" "$root/bench/demo/report.py" "$out"
