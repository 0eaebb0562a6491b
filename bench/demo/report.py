"""The table of bench/demo.sh: per run kind and samples, RMSE against the reference (frames 6,
12, 18), isolated bright pixels over the 24 frames, the brightest pixel over the reference and
the CPU seconds; medians over the rounds."""

import glob
import os
import sys

import numpy as np
import OpenEXR
from numpy.lib.stride_tricks import sliding_window_view


def load(path):
    channels = OpenEXR.File(path).channels()
    return np.asarray(channels["RGBA"].pixels)[..., :3].astype(np.float64)


def isolated_bright(img):
    lum = img.mean(-1)
    windows = sliding_window_view(np.pad(lum, 1, mode="edge"), (3, 3))
    median = np.median(windows.reshape(lum.shape + (9,)), -1)
    return int((lum > 4 * median + 0.05).sum())


def main(out):
    refs = {f: load(f"{out}/ref/f.{f:04d}.exr") for f in (6, 12, 18)}
    cpu = {}
    for line in open(f"{out}/times.txt"):
        name, user, system = line.split()
        cpu[name] = float(user) + float(system)
    rows = {}
    for d in sorted(glob.glob(f"{out}/*-*-*")):
        name = os.path.basename(d)
        kind, spp, _ = name.split("-")
        err = np.mean([((load(f"{d}/f.{f:04d}.exr") - r) ** 2).mean() for f, r in refs.items()])
        bright = sum(isolated_bright(load(p)) for p in glob.glob(f"{d}/*.exr"))
        peak = max(
            (load(f"{d}/f.{f:04d}.exr").mean(-1) / np.maximum(r.mean(-1), 1e-3)).max()
            for f, r in refs.items()
        )
        rows.setdefault((kind, int(spp)), []).append((np.sqrt(err), bright, peak, cpu[name]))
    print("| run | spp | RMSE (median) | isolated bright pixels | brightest / reference | CPU s | RMSE² × CPU s |")
    print("|---|---|---|---|---|---|---|")
    for (kind, spp), runs in sorted(rows.items()):
        a = np.array(runs)
        rmse, t = np.median(a[:, 0]), np.median(a[:, 3])
        counts = " / ".join(str(int(c)) for c in a[:, 1])
        print(f"| {kind} | {spp} | {rmse:.4f} | {counts} | {a[:, 2].max():.1f} | {t:.1f} | {rmse * rmse * t:.4f} |")


if __name__ == "__main__":
    main(sys.argv[1])
