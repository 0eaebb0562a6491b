# The equal-error bench on a flattened real shot, shared by bench/real_dolly.sh,
# bench/real_spin.sh and bench/real_skel.sh (sourced, not run): a reference of two 128-spp
# frame-by-frame halves (kept in the output folder), frame by frame at 4 … 64 spp and the pass
# at 1 … 8 spp with the default window and at 4 and 8 spp with each extra window, each run twice
# (times: medians; errors from the second), then the table from bench/real_dolly/report.py.
#
# Set `root` (the repository) and `out` (the output folder) before sourcing; then
# `flattened_shot SHOT.usda` (writes $out/shot.reel once) and `equal_error_bench "K …" FLAG …`,
# the FLAGs given to every `reel render`.
# REEL_REF_SPP: the samples of each reference half (default 128).
# REEL_BIN: the reel binary to time (default: this tree's, built first); REEL_PYTHON: the
# Python that runs the report.
python="${REEL_PYTHON:-$root/.venv/bin/python}"
reel="${REEL_BIN:-$root/target/release/reel}"
[ -n "${REEL_BIN:-}" ] || cargo build -q --release -p pipeline --manifest-path "$root/Cargo.toml"

flattened_shot() { # usda: $out/shot.reel flattened from it once
  # The output folder keeps one shot's flattened file and references: another shot's refused.
  local shot=$1
  mkdir -p "$out"
  if [ -f "$out/shot.txt" ] && [ "$(cat "$out/shot.txt")" != "$shot" ]; then
    echo "$(basename "$0"): $out holds $(cat "$out/shot.txt"), not $shot: give another OUT_DIR" >&2
    exit 2
  fi
  echo "$shot" >"$out/shot.txt"
  [ -f "$out/shot.reel" ] || "$reel" flatten -q "$shot" -o "$out/shot.reel"
}

equal_error_bench() { # "windows", flags...
  local windows=$1
  shift
  local flags=("$@")
  run() { # name, flags...
    local name=$1
    shift
    mkdir -p "$out/$name"
    local start end
    start=$(date +%s.%N)
    "$reel" render "$out/shot.reel" -q "${flags[@]}" "$@" -o "$out/$name/f.\$F4.exr" >/dev/null
    end=$(date +%s.%N)
    echo "$name $(echo "$end - $start" | bc)" >>"$out/times.txt"
  }
  : >"$out/times.txt"
  local ref_spp="${REEL_REF_SPP:-128}"
  [ -f "$out/refa/f.0024.exr" ] || run refa --reuse off -p "$ref_spp" --seed 101
  [ -f "$out/refb/f.0024.exr" ] || run refb --reuse off -p "$ref_spp" --seed 202
  local round spp k
  for round in 1 2; do
    for spp in 4 8 16 32 64; do run "fbf$spp" --reuse off -p "$spp" --seed $((10 + round)); done
    for spp in 1 2 4 8; do run "pass$spp" -p "$spp" --seed $((10 + round)); done
    for k in $windows; do
      for spp in 4 8; do run "pass${spp}_k$k" -p "$spp" --window "$k" --seed $((10 + round)); done
    done
  done
  "$python" "$root/bench/real_dolly/report.py" "$out"
}
