#!/usr/bin/env bash
# Reel's BVH, obvhs's CWBVH and Embree 4 (PyPI embreex) on the same meshes and the same rays:
# coherent primary rays and random incoherent rays, one core and all cores, on a ~1 M-triangle
# displaced sphere and two real scenes (the shader ball, the 70k-instance cube grid flattened);
# ends with a table of each engine's rays/s as a fraction of Embree's, all from this one run.
# Target (issue 11): Reel ≥ 70 % of Embree's rays/s, coherent and incoherent, one thread and all,
# and a build no slower than Embree's.
#
#   pipeline/bootstrap.sh bench/embree_rays.sh [SCENE ...]     (default: sphere shaderball pigrid)
#
# REEL_RAYS_DIR=DIR keeps the dumped scenes in DIR (and reuses them when present).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
python="${REEL_PYTHON:-$root/.venv/bin/python}"
"$python" -c 'import embreex' 2>/dev/null || "$python" -m pip install -q 'embreex==4.4.0.post1'
if [ -n "${REEL_RAYS_DIR:-}" ]; then
  out="$REEL_RAYS_DIR"
  mkdir -p "$out"
else
  out="$(mktemp -d)"
  trap 'rm -rf "$out"' EXIT
fi
[ -f "$out/pigrid/incoherent.bin" ] || "$python" "$root/bench/embree_rays.py" dump "$out"
rm -f "$out/results.jsonl"
scenes=("${@:-sphere shaderball pigrid}")
read -r -a scenes <<<"${scenes[*]}"
cargo bench -q -p renderer --bench rays --manifest-path "$root/Cargo.toml" -- \
  --results "$out/results.jsonl" "${scenes[@]/#/$out/}"
REEL_SCENES="${scenes[*]}" "$python" "$root/bench/embree_rays.py" embree "$out"
"$python" "$root/bench/embree_rays.py" report "$out"
