#!/usr/bin/env bash
# Camera samples per second of this tree against an earlier revision, side by side in one run:
# builds `cargo bench -p renderer --bench throughput` of both (the earlier one in a git worktree,
# with this tree's bench file so both print the same lines), then alternates them N times and
# prints per configuration the median rates (wall clock, and per CPU second: what a busy shared
# machine disturbs least), their ratio, and whether the images' checksums agree (a pure speed
# change keeps every beauty and AOV bit).
#
#   bench/throughput_ab.sh BASE_REV [N=5] [-- BENCH_ARGS...]     e.g. bench/throughput_ab.sh HEAD~3 5 -- pt aovs
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
base_rev="${1:?usage: bench/throughput_ab.sh BASE_REV [N] [-- BENCH_ARGS...]}"
shift
n=5
if [ $# -gt 0 ] && [ "$1" != "--" ]; then n="$1"; shift; fi
[ "${1:-}" = "--" ] && shift
work="${REEL_AB_DIR:-${TMPDIR:-/tmp}/reel-throughput-ab}"
mkdir -p "$work"
rev="$(git -C "$root" rev-parse "$base_rev")"
tree="$work/tree-$rev"
if [ ! -d "$tree" ]; then
  git -C "$root" worktree add -f --detach "$tree" "$rev" >/dev/null
fi
cp "$root/renderer/benches/throughput.rs" "$tree/renderer/benches/throughput.rs"
bench_bin() { # manifest dir, target dir
  cargo bench -q -p renderer --bench throughput --no-run --manifest-path "$1/Cargo.toml" \
    --target-dir "$2" --message-format json 2>/dev/null |
    python3 -c 'import json,sys
for l in sys.stdin:
    m=json.loads(l)
    if m.get("reason")=="compiler-artifact" and m["target"]["name"]=="throughput" and m.get("executable"):
        print(m["executable"])' | tail -1
}
base_bin="$(bench_bin "$tree" "$work/target")"
new_bin="$(bench_bin "$root" "$root/target")"
out="$work/runs.txt"
: >"$out"
for i in $(seq "$n"); do
  "$base_bin" "$@" | sed 's/^/base /' >>"$out"
  "$new_bin" "$@" | sed 's/^/new /' >>"$out"
done
python3 - "$out" "$rev" <<'PY'
import re, statistics, sys
runs, rev = sys.argv[1], sys.argv[2][:10]
rows = {}
pat = re.compile(r"^(base|new) cornell \((.*?)\) (\w+): ([0-9.]+) M camera samples/s .*?; ([0-9.]+) M samples per CPU second\), image ([0-9a-f]+)")
for line in open(runs):
    m = pat.match(line)
    if not m:
        continue
    who, scene, kind, wall, cpu, image = m.groups()
    r = rows.setdefault((scene, kind), {"base": [], "new": [], "images": {"base": set(), "new": set()}})
    r[who].append((float(wall), float(cpu)))
    r["images"][who].add(image)
print(f"median of the runs; base = {rev}")
print(f"{'configuration':<34} {'base M/s':>9} {'new M/s':>9} {'ratio':>6} {'base /CPU s':>11} {'new /CPU s':>10} {'ratio':>6}  images")
for (scene, kind), r in rows.items():
    bw = statistics.median(w for w, _ in r["base"]); nw = statistics.median(w for w, _ in r["new"])
    bc = statistics.median(c for _, c in r["base"]); nc = statistics.median(c for _, c in r["new"])
    same = "identical" if r["images"]["base"] == r["images"]["new"] and len(r["images"]["new"]) == 1 else "DIFFER"
    print(f"{scene + ' ' + kind:<34} {bw:9.3f} {nw:9.3f} {nw / bw:5.2f}x {bc:11.3f} {nc:10.3f} {nc / bc:5.2f}x  {same}")
PY
