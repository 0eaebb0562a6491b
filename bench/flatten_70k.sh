#!/usr/bin/env bash
# Flatten benchmark: PointInstancer_Grid_70k.usda (70,000 instances of 7 prototypes, 840 k
# triangles) through `reel flatten`, run N times (default 5); prints each wall time and the median.
# Target (issue "Foundation"): under 5 s, and the .reel file holds each prototype once.
#
#   pipeline/bootstrap.sh bench/flatten_70k.sh [N]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
shot="$root/../shared/testdata/real/pi-grid-70k/PointInstancer_Grid_70k.usda"
runs="${1:-5}"
cargo build --release -q -p pipeline --manifest-path "$root/Cargo.toml"
reel="$root/target/release/reel"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
times=()
for _ in $(seq "$runs"); do
  start=$(date +%s.%N)
  "$reel" flatten "$shot" -o "$out/grid.reel" 2>/dev/null
  end=$(date +%s.%N)
  times+=("$(awk "BEGIN { print $end - $start }")")
done
printf 'run %s s\n' "${times[@]}"
median=$(printf '%s\n' "${times[@]}" | sort -g | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}')
echo "median ${median} s over ${runs} runs; .reel size $(stat -c %s "$out/grid.reel") bytes"
"$reel" inspect "$out/grid.reel" --json | python3 -c 'import json,sys; s=json.load(sys.stdin)["stats"]; print("stored once:", s["triangles_stored_once"], "triangles; rendered:", s["triangles_rendered"], "; instances:", s["instances"])'
