"""The table of bench/real_dolly.sh and bench/real_spin.sh: RMSE of each run against the mean of
the two reference halves (over pixels below 1; the reference's own noise, from its halves'
difference, taken off), efficiency 1/(RMSE² · s), flicker over the pixels that hold still, and
each pass run's speed-up at equal error, frame by frame's seconds there read between its two
runs that bracket the error (log error against log time)."""
import glob
import os
import re
import sys

import numpy as np
import OpenEXR

out = sys.argv[1]
# The shot's frames: those of the first reference half.
FRAMES = sorted(os.path.basename(p) for p in glob.glob(f"{out}/refa/f.*.exr"))


def load(name):
    frames = []
    for f in FRAMES:
        ch = OpenEXR.File(f"{out}/{name}/{f}").parts[0].channels
        key = "RGBA" if "RGBA" in ch else "RGB"
        frames.append(ch[key].pixels[..., :3].astype(np.float64))
    return np.array(frames)


a, b = load("refa"), load("refb")
ref = (a + b) / 2
mask = ref.max(-1) < 1.0
ref_var = ((a - b) ** 2).mean(-1)[mask].mean() / 4
# Flicker: mean absolute frame-to-frame difference, less the reference's, over the pixels that
# hold still (their reference changes between frames by no more than its own noise explains:
# 1.5 times the mean |difference| of two estimates with the reference's per-pixel noise).
def flicker_of(x):
    return np.abs(np.diff(x, axis=0)).mean(-1).mean(0)


pixel_sigma = np.sqrt(((a - b) ** 2).mean(-1).mean(0) / 4)
still = mask.all(0) & (flicker_of(ref) < 1.5 * 2 * pixel_sigma / np.sqrt(np.pi))
ref_flicker = flicker_of(ref)[still].mean() if still.any() else float("nan")
times = {}
for line in open(f"{out}/times.txt"):
    m = re.match(r"(\w+) ([0-9.]+)$", line.strip())
    if m:
        times.setdefault(m.group(1), []).append(float(m.group(2)))
print(f"reference noise (RMSE) {np.sqrt(ref_var):.5f}, taken off every error")
print(f"flicker over the {still.mean():.0%} of pixels that hold still, less the reference's {ref_flicker:.5f}")
print("| run | seconds | RMSE | efficiency 1/(RMSE²·s) | flicker − reference's | mean |")
print("|---|---|---|---|---|---|")
rows = []
for name in sorted(times, key=lambda n: (not n.startswith("fbf"), n)):
    if name.startswith("ref"):
        continue
    x = load(name)
    err = np.sqrt(max(((x - ref) ** 2).mean(-1)[mask].mean() - ref_var, 0.0))
    t = float(np.median(times[name]))
    rows.append((name, t, err))
    flicker = flicker_of(x)[still].mean() - ref_flicker if still.any() else float("nan")
    print(
        f"| {name} | {t:.2f} | {err:.5f} | {1 / (err * err * t):.0f} | {flicker:.5f} | {x.mean():.5f} |"
    )
fbf = sorted([r for r in rows if r[0].startswith("fbf")], key=lambda r: -r[2])
for name, t, err in rows:
    if not name.startswith("pass"):
        continue
    for hi, lo in zip(fbf, fbf[1:]):
        if hi[2] >= err >= lo[2]:
            u = (np.log(err) - np.log(hi[2])) / (np.log(lo[2]) - np.log(hi[2]))
            t_fbf = np.exp(np.log(hi[1]) * (1 - u) + np.log(lo[1]) * u)
            print(f"{name}: frame by frame takes {t_fbf:.2f} s to its error: {t_fbf / t:.2f}x")
            break
    else:
        print(f"{name}: its error lies outside frame by frame's runs")
