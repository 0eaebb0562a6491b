"""Reel's path tracer against Mitsuba 3 at equal samples, on the same USD shot.

Run through bench/mitsuba_compare.sh, which installs `mitsuba` and finds LLVM 19 for its llvm
variants. What it does:

  1. `reel flatten SHOT -o WORK/shot.reel` once, untimed (USD loading is not what is measured).
  2. Reel: `reel render WORK/shot.reel --integrator pt -p SPP --res W H --progress json`, one
     untimed warm-up and then RUNS timed runs; per run the whole process's wall time, its CPU
     time (user + sys of the child), and from the JSON progress lines the render's own time
     (the first event of the frame to its last tile: tracing and AOVs, not the BVH build or the
     EXR write) and the job's time (`done`'s elapsed_s: build, render, EXR write; the figure the
     `reel: rendered ... in X s` line prints). The shot's RenderVars (AOVs) are on. Also the same
     with a RenderSettings prim whose product holds the beauty only (`--beauty-settings`).
  3. Mitsuba: the same USD read with usd-core (meshes with world transforms, each bound
     UsdPreviewSurface's diffuseColor as a `diffuse` BSDF, each RectLight as a `rectangle` with
     an `area` emitter of radiance intensity * 2^exposure * color, the camera as `perspective`
     with the conformed vertical field of view), the `path` integrator at Reel's depths
     (max_depth = Reel's max_depth + 1, rr_depth the same number: see the README), `multijitter`
     sampler, `hdrfilm` with a `box` filter; per variant the scene is loaded (untimed), rendered
     once (the first time: kernel compilation included in llvm) and then RUNS timed renders
     (wall and process CPU time, `dr.eval` + `dr.sync_thread` so the work is finished).
     Optionally also the `aov` integrator (albedo, shading normal, depth, primitive index)
     around the same `path` integrator, Reel's AOV cost's counterpart.
  4. `--truth-spp N`: both at N samples in two independent halves (Reel: two seeds; Mitsuba: passes
     of 64 samples, alternately summed into two halves), then per channel means, the RMSE between
     the two renderers against the RMSE their own noise explains, and per-object means (pixels
     split by Reel's primId AOV) with their standard errors.

Camera samples per second = W * H * SPP / seconds.
"""

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time

import numpy as np

REEL_MAX_DEPTH = 8  # renderer/src/integrator/mod.rs, RenderSettings::default()
REEL_RR_DEPTH = 3


# ---------------------------------------------------------------------------------------------
# Reel


def reel_flatten(reel, usd, out, settings=None):
    cmd = [reel, "flatten", usd, "-o", out, "-q"]
    if settings:
        cmd += ["-s", settings]
    subprocess.run(cmd, check=True)


def reel_render(reel, shot, exr, spp, res, seed=None, float_color=False, threads=None):
    """One `reel render`; returns (wall s, child CPU s, render-only s, job s)."""
    cmd = [reel, "render", shot, "-o", exr, "--integrator", "pt", "-p", str(spp),
           "--res", str(res[0]), str(res[1]), "--progress", "json"]
    if seed is not None:
        cmd += ["--seed", str(seed)]
    if float_color:
        cmd += ["--color-format", "float"]
    if threads:
        cmd += ["--threads", str(threads)]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if p.returncode != 0:
        sys.exit(f"reel render failed ({p.returncode}):\n{p.stderr}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    events = [json.loads(line) for line in p.stdout.splitlines() if line.startswith("{")]
    rendering = [e for e in events if e["phase"] == "rendering" and e["frames_done"] == 0]
    done = [e for e in events if e["phase"] == "done"]
    render_only = rendering[-1]["elapsed_s"] - rendering[0]["elapsed_s"] if rendering else float("nan")
    job = done[-1]["elapsed_s"] if done else float("nan")
    return wall, cpu, render_only, job


def read_exr(path, channels=3):
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(path)
    if inp is None:
        sys.exit(f"cannot read {path}: {oiio.geterror()}")
    spec = inp.spec()
    names = list(spec.channelnames)
    pix = inp.read_image(0, 0, 0, spec.nchannels, "float")
    inp.close()
    return pix, names


# ---------------------------------------------------------------------------------------------
# USD -> Mitsuba


def _fan(counts, indices):
    tris, s = [], 0
    for c in counts:
        for k in range(1, c - 1):
            tris.append((indices[s], indices[s + k], indices[s + k + 1]))
        s += c
    return np.asarray(tris, dtype=np.int32).reshape(-1, 3)


def _write_ply(path, pts, tris):
    with open(path, "wb") as f:
        f.write((
            "ply\nformat binary_little_endian 1.0\n"
            f"element vertex {len(pts)}\nproperty float x\nproperty float y\nproperty float z\n"
            f"element face {len(tris)}\nproperty list uchar int vertex_indices\nend_header\n"
        ).encode())
        f.write(np.asarray(pts, dtype="<f4").tobytes())
        faces = np.zeros(len(tris), dtype=[("n", "u1"), ("i", "<i4", 3)])
        faces["n"] = 3
        faces["i"] = tris
        f.write(faces.tobytes())


def _surface_inputs(prim, warnings):
    """The bound UsdPreviewSurface's diffuseColor (default 0.18) of a gprim."""
    from pxr import UsdShade

    mat, _ = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
    if not mat:
        return (0.18, 0.18, 0.18), "<none>"
    shader = mat.ComputeSurfaceSource()[0]
    if not shader:
        return (0.18, 0.18, 0.18), str(mat.GetPath())

    def get(name, default):
        i = shader.GetInput(name)
        if i and i.HasConnectedSource():
            warnings.append(f"{shader.GetPath()}.{name} is connected; using its default")
            return default
        v = i.Get() if i else None
        return default if v is None else v

    diffuse = tuple(float(c) for c in get("diffuseColor", (0.18, 0.18, 0.18)))
    spec_wf = int(get("useSpecularWorkflow", 0))
    spec = get("specularColor", (0.0, 0.0, 0.0))
    metallic = float(get("metallic", 0.0))
    emissive = get("emissiveColor", (0.0, 0.0, 0.0))
    if (spec_wf and max(spec) > 0) or (not spec_wf) or metallic > 0 or float(get("clearcoat", 0)) > 0:
        warnings.append(f"{shader.GetPath()}: has a specular lobe; converted as Lambert only")
    if max(emissive) > 0:
        warnings.append(f"{shader.GetPath()}: emissiveColor ignored")
    return diffuse, str(mat.GetPath())


def _mat(m):
    """A Gf.Matrix4d (row vectors) as a nested list in Mitsuba's column-vector convention."""
    return np.array([[m[r][c] for c in range(4)] for r in range(4)], dtype=np.float64).T


def usd_scene(usd_path, work, res, settings_path=None):
    """Reads the shot: meshes (written as PLY under `work`), materials, rect lights, camera."""
    from pxr import Gf, Usd, UsdGeom, UsdLux, UsdRender

    stage = Usd.Stage.Open(usd_path)
    t = Usd.TimeCode(stage.GetStartTimeCode())
    warnings = []
    settings = None
    path = settings_path or stage.GetMetadata("renderSettingsPrimPath")
    if path:
        settings = UsdRender.Settings(stage.GetPrimAtPath(path))
    cache = UsdGeom.XformCache(t)
    shapes, lights, camera = [], [], None
    os.makedirs(work, exist_ok=True)
    for prim in stage.Traverse():
        img = UsdGeom.Imageable(prim)
        if img and img.ComputeVisibility(t) == UsdGeom.Tokens.invisible:
            continue
        if prim.IsA(UsdGeom.Mesh):
            m = UsdGeom.Mesh(prim)
            pts = np.asarray(m.GetPointsAttr().Get(t), dtype=np.float64)
            tris = _fan(m.GetFaceVertexCountsAttr().Get(t), m.GetFaceVertexIndicesAttr().Get(t))
            if m.GetOrientationAttr().Get() == UsdGeom.Tokens.leftHanded:
                tris = tris[:, [0, 2, 1]]
            if m.GetSubdivisionSchemeAttr().Get() not in (None, UsdGeom.Tokens.none):
                warnings.append(f"{prim.GetPath()}: subdivision ignored (converted as its cage)")
            xf = _mat(cache.GetLocalToWorldTransform(prim))
            world = (np.c_[pts, np.ones(len(pts))] @ xf.T)[:, :3]
            ply = os.path.join(work, str(prim.GetPath()).strip("/").replace("/", "_") + ".ply")
            _write_ply(ply, world, tris)
            diffuse, mat = _surface_inputs(prim, warnings)
            shapes.append({"path": str(prim.GetPath()), "ply": ply, "diffuse": diffuse,
                           "material": mat, "triangles": len(tris)})
        elif prim.IsA(UsdGeom.Gprim):
            warnings.append(f"{prim.GetPath()}: {prim.GetTypeName()} not converted")
        elif prim.IsA(UsdLux.RectLight):
            light = UsdLux.RectLight(prim)
            get = lambda a, d: (a.Get(t) if a and a.Get(t) is not None else d)  # noqa: E731
            intensity = float(get(light.GetIntensityAttr(), 1.0))
            exposure = float(get(light.GetExposureAttr(), 0.0))
            color = np.array(get(light.GetColorAttr(), Gf.Vec3f(1, 1, 1)), dtype=np.float64)
            w = float(get(light.GetWidthAttr(), 1.0))
            h = float(get(light.GetHeightAttr(), 1.0))
            radiance = intensity * 2.0 ** exposure * color
            if get(light.GetNormalizeAttr(), False):
                radiance = radiance / (w * h)  # per world area; the transform has no scale here
            if get(light.GetEnableColorTemperatureAttr(), False):
                warnings.append(f"{prim.GetPath()}: colour temperature ignored")
            xf = _mat(cache.GetLocalToWorldTransform(prim))
            # Mitsuba's rectangle spans [-1, 1]^2 facing +Z; UsdLux's emits towards -Z: half
            # sizes, turned half a turn about X.
            to_world = xf @ np.diag([w / 2, -h / 2, -1.0, 1.0])
            lights.append({"path": str(prim.GetPath()), "to_world": to_world,
                           "radiance": [float(c) for c in radiance]})
        elif prim.IsA(UsdLux.BoundableLightBase) or prim.IsA(UsdLux.NonboundableLightBase):
            warnings.append(f"{prim.GetPath()}: {prim.GetTypeName()} not converted")
    cam_path = None
    if settings:
        targets = settings.GetCameraRel().GetTargets()
        cam_path = targets[0] if targets else None
        policy = settings.GetAspectRatioConformPolicyAttr().Get()
        if policy not in (None, UsdRender.Tokens.expandAperture):
            warnings.append(f"conform policy {policy}: converted as expandAperture (Reel's)")
    if cam_path is None:
        cam_path = next(p.GetPath() for p in stage.Traverse() if p.IsA(UsdGeom.Camera))
    cam = UsdGeom.Camera(stage.GetPrimAtPath(cam_path)).GetCamera(t)
    ha, va, f = cam.horizontalAperture, cam.verticalAperture, cam.focalLength
    aspect = res[0] / res[1]
    if ha / va < aspect:  # expandAperture: grow one side to the image's aspect
        ha = va * aspect
    else:
        va = ha / aspect
    if cam.horizontalApertureOffset or cam.verticalApertureOffset:
        warnings.append("camera aperture offsets ignored")
    if cam.fStop > 0:
        warnings.append("camera depth of field ignored (pinhole)")
    xf = _mat(cam.transform)
    # USD's camera looks down -Z with +X right; Mitsuba's looks down +Z with +X left.
    camera = {"path": str(cam_path), "to_world": xf @ np.diag([-1.0, 1.0, -1.0, 1.0]),
              "fov_y": float(np.degrees(2 * np.arctan(0.5 * va / f))),
              "clip": (float(cam.clippingRange.min), float(cam.clippingRange.max))}
    return {"shapes": shapes, "lights": lights, "camera": camera, "warnings": warnings}


def mitsuba_dict(mi, scene, res, spp, aovs=False):
    T = mi.ScalarTransform4f
    cam = scene["camera"]
    path = {"type": "path", "max_depth": REEL_MAX_DEPTH + 1, "rr_depth": REEL_RR_DEPTH}
    integrator = path
    if aovs:
        integrator = {"type": "aov", "aovs": "albedo:albedo,nn:sh_normal,dd:depth,pi:prim_index",
                      "path": path}
    d = {
        "type": "scene",
        "integrator": integrator,
        "sensor": {
            "type": "perspective",
            "fov": cam["fov_y"],
            "fov_axis": "y",
            "near_clip": max(cam["clip"][0], 1e-4),
            "far_clip": min(cam["clip"][1], 1e7),
            "to_world": T(cam["to_world"].tolist()),
            "sampler": {"type": "multijitter", "sample_count": spp},
            "film": {"type": "hdrfilm", "width": res[0], "height": res[1],
                     "rfilter": {"type": "box"}, "pixel_format": "rgb",
                     "component_format": "float32"},
        },
    }
    for i, s in enumerate(scene["shapes"]):
        d[f"shape{i}"] = {"type": "ply", "filename": s["ply"], "face_normals": True,
                          "bsdf": {"type": "diffuse",
                                   "reflectance": {"type": "rgb", "value": list(s["diffuse"])}}}
    for i, l in enumerate(scene["lights"]):
        d[f"light{i}"] = {
            "type": "rectangle", "to_world": T(l["to_world"].tolist()),
            # A UsdLux light does not reflect: black, so Mitsuba's default BSDF does not apply.
            "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.0, 0.0, 0.0]}},
            "emitter": {"type": "area", "radiance": {"type": "rgb", "value": l["radiance"]}},
        }
    return d


def mitsuba_time(variant, scene, res, spp, runs, aovs=False):
    import drjit as dr
    import mitsuba as mi

    mi.set_variant(variant)
    t0 = time.perf_counter()
    sc = mi.load_dict(mitsuba_dict(mi, scene, res, spp, aovs))
    load = time.perf_counter() - t0

    def once(seed):
        c0, w0 = time.process_time(), time.perf_counter()
        img = mi.render(sc, spp=spp, seed=seed)
        dr.eval(img)
        dr.sync_thread()
        return time.perf_counter() - w0, time.process_time() - c0, img

    first, first_cpu, img = once(0)
    walls, cpus = [], []
    for _ in range(runs):
        w, c, img = once(0)  # the same seed: the compiled kernel is reused as it is
        walls.append(w)
        cpus.append(c)
    return {"load": load, "first": first, "first_cpu": first_cpu, "walls": walls, "cpus": cpus,
            "image": np.array(img)}


def mitsuba_truth(scene, res, spp, variant="llvm_ad_rgb", per_pass=64):
    """Two independent halves of `spp` samples, as sums of `per_pass`-sample renders."""
    import drjit as dr
    import mitsuba as mi

    mi.set_variant(variant)
    sc = mi.load_dict(mitsuba_dict(mi, scene, res, per_pass))
    halves = [np.zeros((res[1], res[0], 3)), np.zeros((res[1], res[0], 3))]
    passes = max(2, spp // per_pass)
    t0 = time.perf_counter()
    for k in range(passes):
        seed = mi.UInt32(1000 + k) if variant.startswith("llvm") else 1000 + k
        img = mi.render(sc, spp=per_pass, seed=seed)
        dr.eval(img)
        halves[k % 2] += np.array(img)[..., :3]
    wall = time.perf_counter() - t0
    n = passes // 2
    return halves[0] / ((passes + 1) // 2), halves[1] / n, passes * per_pass, wall


# ---------------------------------------------------------------------------------------------
# Report


def med(xs):
    return statistics.median(xs)


def row(name, samples, walls, extra=""):
    m = med(walls)
    return (f"| {name} | {m:.3f} | {', '.join(f'{w:.3f}' for w in walls)} | "
            f"{samples / m / 1e6:.3f} |{extra}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--reel", required=True, help="the reel binary")
    ap.add_argument("--usd", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--beauty-settings", default="/Render/BeautyOnly",
                    help="a RenderSettings prim with the beauty only ('' to skip that row)")
    ap.add_argument("--res", type=int, nargs=2, default=(320, 240))
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--variants", default="llvm_ad_rgb,scalar_rgb")
    ap.add_argument("--no-mitsuba-aovs", action="store_true")
    ap.add_argument("--truth-spp", type=int, default=1024,
                    help="also compare images at this many spp (0: no comparison)")
    ap.add_argument("--skip-timing", action="store_true")
    args = ap.parse_args()
    res, spp, runs = tuple(args.res), args.spp, args.runs
    samples = res[0] * res[1] * spp
    os.makedirs(args.work, exist_ok=True)
    shot = os.path.join(args.work, "shot.reel")
    reel_flatten(args.reel, args.usd, shot)
    scene = usd_scene(args.usd, os.path.join(args.work, "mitsuba"), res)
    for w in scene["warnings"]:
        print(f"warning: {w}", file=sys.stderr)
    cam = scene["camera"]
    print(f"shot {args.usd}: {len(scene['shapes'])} meshes, "
          f"{sum(s['triangles'] for s in scene['shapes'])} triangles, {len(scene['lights'])} rect "
          f"light(s), camera {cam['path']} vertical fov {cam['fov_y']:.3f} deg; {res[0]}x{res[1]}, "
          f"{spp} spp = {samples} camera samples; median of {runs}")
    results = {}
    lines = []
    if not args.skip_timing:
        lines.append("| renderer | median s | runs (s) | M camera samples/s |")
        lines.append("|---|---|---|---|")
        rows = [("aovs", shot)]
        if args.beauty_settings:
            beauty = os.path.join(args.work, "beauty.reel")
            reel_flatten(args.reel, args.usd, beauty, args.beauty_settings)
            rows.append(("beauty", beauty))
        for tag, path in rows:
            exr = os.path.join(args.work, f"reel_{tag}.exr")
            reel_render(args.reel, path, exr, spp, res)  # warm-up: page cache, binary
            r = [reel_render(args.reel, path, exr, spp, res) for _ in range(runs)]
            walls, cpus, renders, jobs = (list(x) for x in zip(*r))
            results[f"reel_{tag}"] = {"wall": walls, "cpu": cpus, "render": renders, "job": jobs}
            what = "RenderVars on" if tag == "aovs" else "beauty only"
            lines.append(row(f"Reel pt, {what}: whole process", samples, walls))
            lines.append(row(f"Reel pt, {what}: job (`done` elapsed_s: build, render, EXR)", samples, jobs))
            lines.append(row(f"Reel pt, {what}: render only (first to last tile)", samples, renders))
            lines.append(row(f"Reel pt, {what}: whole process, CPU seconds", samples, cpus))
            print("\n".join(lines[-4:]), flush=True)
        for variant in [v for v in args.variants.split(",") if v]:
            for aovs in ([False] if args.no_mitsuba_aovs else [False, True]):
                if aovs and variant != "llvm_ad_rgb":
                    continue
                m = mitsuba_time(variant, scene, res, spp, runs, aovs)
                key = variant + ("_aov" if aovs else "")
                results[key] = {k: v for k, v in m.items() if k != "image"}
                name = f"Mitsuba {variant}" + (" + aov (albedo, sh_normal, depth, prim_index)" if aovs else "")
                lines.append(row(f"{name}: render", samples, m["walls"],
                                 f" first render{' (kernel compilation included)' if variant.startswith('llvm') else ''}: "
                                 f"{m['first']:.3f} s; scene load {m['load']:.3f} s"))
                lines.append(row(f"{name}: render, CPU seconds", samples, m["cpus"]))
                print("\n".join(lines[-2:]), flush=True)
                if key == "llvm_ad_rgb":
                    results["mitsuba_image_spp"] = m["image"]
        if "llvm_ad_rgb" in results:
            mw = med(results["llvm_ad_rgb"]["walls"])
            mc = med(results["llvm_ad_rgb"]["cpus"])
            print()
            for k in ("wall", "job", "render", "cpu"):
                r = results["reel_aovs"][k]
                base = mc if k == "cpu" else mw
                print(f"Reel ({k}, RenderVars on) / Mitsuba llvm_ad_rgb ({'CPU' if k == 'cpu' else 'wall'}): "
                      f"{base / med(r):.3f}x samples/s")
            if "llvm_ad_rgb_aov" in results:
                ma = med(results["llvm_ad_rgb_aov"]["walls"])
                print(f"Reel (render only, RenderVars on) / Mitsuba llvm + aov: "
                      f"{ma / med(results['reel_aovs']['render']):.3f}x")
            print("target: >= 0.9x (Reel whole process against Mitsuba's render)")
        with open(os.path.join(args.work, "timings.json"), "w") as f:
            json.dump({k: v for k, v in results.items() if k != "mitsuba_image_spp"}, f, indent=1)
    if args.truth_spp:
        truth(args, scene, shot, res)


def truth(args, scene, shot, res):
    n = args.truth_spp
    half = n // 2
    reel_h = []
    t0 = time.perf_counter()
    for seed in (101, 202):
        exr = os.path.join(args.work, f"truth_reel_{seed}.exr")
        reel_render(args.reel, shot, exr, half, res, seed=seed, float_color=True)
        pix, names = read_exr(exr)
        reel_h.append(pix[..., :3].astype(np.float64))
    reel_wall = time.perf_counter() - t0
    prim = pix[..., names.index("primId")] if "primId" in names else None
    albedo = pix[..., [names.index(f"albedo.{c}") for c in "RGB"]] if "albedo.R" in names else None
    m1, m2, msamples, mwall = mitsuba_truth(scene, res, n)
    reel_img, mi_img = (reel_h[0] + reel_h[1]) / 2, (m1 + m2) / 2
    np.save(os.path.join(args.work, "truth_reel.npy"), reel_img)
    np.save(os.path.join(args.work, "truth_mitsuba.npy"), mi_img)
    # Per-pixel noise variance of each full-sample image: (a - b)^2 / 4 of its two halves.
    var_r = ((reel_h[0] - reel_h[1]) ** 2) / 4
    var_m = ((m1 - m2) ** 2) / 4
    print(f"\n## truth check: Reel {2 * half} spp ({reel_wall:.0f} s, two seeds), Mitsuba llvm_ad_rgb "
          f"{msamples} spp ({mwall:.0f} s, passes of 64)")
    print(f"own noise (per-pixel RMSE of each {n}-spp image, from its halves): Reel "
          f"{np.sqrt(var_r.mean()):.4f}, Mitsuba {np.sqrt(var_m.mean()):.4f}")
    for name, mask in (("all pixels", np.ones(res[::-1], bool)),
                       ("without the light's pixels", (reel_img.max(-1) < 2) & (mi_img.max(-1) < 2))):
        d = reel_img[mask] - mi_img[mask]
        rmse = float(np.sqrt((d ** 2).mean()))
        noise = float(np.sqrt((var_r[mask] + var_m[mask]).mean()))
        print(f"{name} ({mask.sum()}): mean R G B  Reel {fmt(reel_img[mask].mean(0))}  Mitsuba "
              f"{fmt(mi_img[mask].mean(0))}  Reel/Mitsuba {fmt(reel_img[mask].mean(0) / mi_img[mask].mean(0))}; "
              f"RMSE {rmse:.4f} against {noise:.4f} the two images' noise explains")
    if prim is not None:
        print("| primId | pixels | albedo | Reel mean (RGB) | Mitsuba mean | Reel / Mitsuba | z (mean diff / its std. error) |")
        print("|---|---|---|---|---|---|---|")
        for pid in np.unique(prim):
            mask = prim == pid
            k = int(mask.sum())
            if k < 50:
                continue
            r, m = reel_img[mask].mean(0), mi_img[mask].mean(0)
            se = np.sqrt((var_r[mask].sum(0) + var_m[mask].sum(0))) / k
            alb = albedo[mask].mean(0) if albedo is not None else np.zeros(3)
            label = "-1 (no prim: background, the light)" if pid < 0 else str(int(pid))
            print(f"| {label} | {k} | {fmt(alb, 2)} | {fmt(r)} | {fmt(m)} | "
                  f"{fmt(r / np.maximum(m, 1e-9))} | {fmt((r - m) / np.maximum(se, 1e-12), 1)} |")
    # A side-by-side PNG: Reel | Mitsuba | 4x |difference|.
    try:
        import OpenImageIO as oiio

        side = np.concatenate([reel_img, mi_img, np.abs(reel_img - mi_img) * 4], axis=1)
        png = os.path.join(args.work, "truth_side_by_side.png")
        u8 = (np.clip(side, 0, 1) ** (1 / 2.2) * 255 + 0.5).astype(np.uint8)
        out = oiio.ImageOutput.create(png)
        out.open(png, oiio.ImageSpec(u8.shape[1], u8.shape[0], 3, "uint8"))
        out.write_image(u8)
        out.close()
        print(f"images: {png} (Reel | Mitsuba | 4 x |difference|)")
    except Exception as e:  # noqa: BLE001
        print(f"(no PNG: {e})")


def fmt(v, digits=4):
    return " ".join(f"{x:.{digits}f}" for x in v)


if __name__ == "__main__":
    main()
