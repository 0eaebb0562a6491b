"""Ray-casting benchmark against Embree (PyPI `embreex`, Embree 4) on the same triangles and rays.

`dump OUT_DIR` writes one folder per scene, each with `mesh.bin` and two ray sets (`coherent.bin`:
primary rays of a pinhole camera; `incoherent.bin`: random origins inside the scene's box and
random directions):
  - `sphere`: a ~1 M-triangle displaced sphere (the rays start inside it, so every one hits);
  - `shaderball`: the real shader-ball scene (`shared/testdata/real/shaderball`, 16 k triangles:
    ball, bars, room and light planes), coherent rays from its own camera;
  - `pigrid`: the real 70,000-instance PointInstancer grid (`shared/testdata/real/pi-grid-70k`)
    flattened to 840 k world-space triangles of unit cubes.
The USD scenes are read with usd-core's `pxr` (points, fan-triangulated faces, world transforms,
PointInstancer instance transforms).

`embree OUT_DIR` builds an Embree scene over each mesh and traces both sets on one core and on
every core (one process per core, each tracing its share), median of 5 runs (on one core also
rays per second of the thread's CPU time, which other processes on a shared machine skew far
less than wall time), and appends its
numbers to `OUT_DIR/results.jsonl`; `report OUT_DIR` prints the table of Reel, obvhs and Embree
side by side from that file (the Rust side, `cargo bench --bench rays`, appends its own lines).
Run through bench/embree_rays.sh.
"""

import json
import multiprocessing as mp
import os
import sys
import time

import numpy as np

RINGS, SEGMENTS = 500, 1000  # 2 * 500 * 1000 - 2 * 1000 triangles, about 1 M
RAYS = 1024 * 1024
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
REAL = os.environ.get("REEL_REAL_ASSETS", os.path.join(ROOT, "..", "shared", "testdata", "real"))
SCENES = ("sphere", "shaderball", "pigrid")


def sphere():
    theta = np.linspace(0.0, np.pi, RINGS + 1)[:, None]
    phi = np.linspace(0.0, 2.0 * np.pi, SEGMENTS, endpoint=False)[None, :]
    r = 1.0 + 0.05 * np.sin(23 * phi) * np.sin(17 * theta) + 0.02 * np.sin(91 * phi + 7 * theta)
    pts = np.stack(
        [r * np.sin(theta) * np.cos(phi), r * np.cos(theta) + 0 * phi, -r * np.sin(theta) * np.sin(phi)],
        axis=-1,
    ).reshape(-1, 3).astype(np.float32)
    ri, si = np.meshgrid(np.arange(RINGS), np.arange(SEGMENTS), indexing="ij")
    a = ri * SEGMENTS + si
    b = ri * SEGMENTS + (si + 1) % SEGMENTS
    c = (ri + 1) * SEGMENTS + si
    d = (ri + 1) * SEGMENTS + (si + 1) % SEGMENTS
    t1 = np.stack([a, c, b], -1)[1:].reshape(-1, 3)
    t2 = np.stack([b, c, d], -1)[:-1].reshape(-1, 3)
    return pts, np.concatenate([t1, t2]).astype(np.uint32)


def _fan(counts, indices):
    """Triangle corner indices of polygons `counts` over `indices`, as fans."""
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    tris = [
        np.stack([indices[s] + 0 * k, indices[s + k], indices[s + k + 1]], -1)
        for s, n in zip(starts, counts)
        for k in [np.arange(1, n - 1)]
        if n >= 3
    ]
    return np.concatenate(tris).reshape(-1, 3) if tris else np.zeros((0, 3), np.int64)


def _apply(m, pts):
    """Points (n, 3) through row-vector matrices (4, 4) or (k, 4, 4): (n, 3) or (k * n, 3)."""
    h = np.concatenate([pts, np.ones((len(pts), 1))], 1)
    out = h @ np.asarray(m)
    return out.reshape(-1, 4)[:, :3]


def usd_scene(path):
    """World-space triangles of every Mesh on the stage at its start time, PointInstancers
    expanded, and the first camera as (world-from-camera matrix, horizontal and vertical
    aperture over focal length) or None."""
    from pxr import Usd, UsdGeom

    stage = Usd.Stage.Open(path)
    t = Usd.TimeCode(stage.GetStartTimeCode()) if stage.HasAuthoredTimeCodeRange() else Usd.TimeCode.Default()
    cache = UsdGeom.XformCache(t)
    pts_all, tris_all, n = [], [], 0

    def mesh_data(prim):
        mesh = UsdGeom.Mesh(prim)
        p = np.array(mesh.GetPointsAttr().Get(t), np.float64)
        counts = np.array(mesh.GetFaceVertexCountsAttr().Get(t), np.int64)
        idx = np.array(mesh.GetFaceVertexIndicesAttr().Get(t), np.int64)
        return p, _fan(counts, idx)

    def add(p, tris, copies=1):
        nonlocal n
        k = len(p) // copies
        pts_all.append(p)
        tris_all.append((tris[None] + (n + k * np.arange(copies))[:, None, None]).reshape(-1, 3))
        n += len(p)

    instancers = [p for p in stage.Traverse() if p.IsA(UsdGeom.PointInstancer)]
    under = lambda prim: any(prim.GetPath().HasPrefix(i.GetPath()) for i in instancers)
    camera = None
    for prim in Usd.PrimRange.Stage(stage, Usd.TraverseInstanceProxies()):
        if prim.IsA(UsdGeom.Camera) and camera is None:
            cam = UsdGeom.Camera(prim).GetCamera(t)
            f = cam.focalLength
            camera = (np.array(cache.GetLocalToWorldTransform(prim)), cam.horizontalAperture / f, cam.verticalAperture / f)
        if not prim.IsA(UsdGeom.Mesh) or under(prim):
            continue
        if UsdGeom.Imageable(prim).ComputeVisibility(t) == UsdGeom.Tokens.invisible:
            continue
        p, tris = mesh_data(prim)
        add(_apply(cache.GetLocalToWorldTransform(prim), p), tris)
    for inst in instancers:
        pi = UsdGeom.PointInstancer(inst)
        xf = np.array(pi.ComputeInstanceTransformsAtTime(t, t), np.float64)
        ids = np.array(pi.GetProtoIndicesAttr().Get(t), np.int64)
        world = np.array(cache.GetLocalToWorldTransform(inst))
        for k, target in enumerate(pi.GetPrototypesRel().GetTargets()):
            proto = stage.GetPrimAtPath(target)
            parent = np.linalg.inv(np.array(cache.GetLocalToWorldTransform(proto.GetParent())))
            for prim in Usd.PrimRange(proto, Usd.TraverseInstanceProxies()):
                if not prim.IsA(UsdGeom.Mesh):
                    continue
                p, tris = mesh_data(prim)
                rel = np.array(cache.GetLocalToWorldTransform(prim)) @ parent
                add(_apply(rel @ xf[ids == k] @ world, p), tris, copies=int((ids == k).sum()))
    return np.concatenate(pts_all).astype(np.float32), np.concatenate(tris_all).astype(np.uint32), camera


def rays(pts, camera, rng, inside=None):
    """Coherent rays from `camera` (or from a default camera looking at the mesh's box), and
    incoherent rays from random points in `inside` (default: the box) in random directions."""
    lo, hi = pts.min(0).astype(np.float64), pts.max(0).astype(np.float64)
    side = int(np.sqrt(RAYS))
    v, u = np.meshgrid(np.linspace(0.5, -0.5, side), np.linspace(-0.5, 0.5, side), indexing="ij")
    if camera is None:
        center, radius = (lo + hi) / 2, np.linalg.norm(hi - lo) / 2
        fwd = -np.array([0.3, 0.4, 1.0]) / np.linalg.norm([0.3, 0.4, 1.0])
        org = center - fwd * 2.5 * radius
        right = np.cross(fwd, [0.0, 1.0, 0.0])
        right /= np.linalg.norm(right)
        up = np.cross(right, fwd)
        span = 2 * np.tan(np.arcsin(1 / 2.5))
        d = fwd + span * (u.ravel()[:, None] * right + v.ravel()[:, None] * up)
        o = np.tile(org, (len(d), 1))
    else:
        m, h, w = camera
        local = np.stack([u.ravel() * h, v.ravel() * w, -np.ones(side * side)], -1)
        d = local @ m[:3, :3]
        o = np.tile(m[3, :3], (len(d), 1))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    coherent = (o, d)
    a, b = inside if inside is not None else (lo, hi)
    o = rng.uniform(a, b, (RAYS, 3))
    d = rng.normal(size=(RAYS, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return {"coherent": coherent, "incoherent": (o, d)}


def scene_data(name, rng):
    if name == "sphere":
        pts, tris = sphere()
        side = int(np.sqrt(RAYS))
        y, x = np.meshgrid(np.linspace(-0.5, 0.5, side), np.linspace(-0.5, 0.5, side), indexing="ij")
        d = np.stack([x.ravel(), y.ravel(), -np.ones(side * side)], -1)
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        sets = rays(pts, None, rng, inside=(-0.55, 0.55))
        sets["coherent"] = (np.tile([0.0, 0.0, 3.0], (side * side, 1)), d)
        return pts, tris, sets
    path = {
        "shaderball": os.path.join(REAL, "shaderball", "standard_shader_ball_scene.usda"),
        "pigrid": os.path.join(REAL, "pi-grid-70k", "PointInstancer_Grid_70k.usda"),
    }[name]
    pts, tris, camera = usd_scene(path)
    return pts, tris, rays(pts, camera, rng)


def dump(out):
    rng = np.random.default_rng(1)
    for name in SCENES:
        d = os.path.join(out, name)
        os.makedirs(d, exist_ok=True)
        pts, tris, sets = scene_data(name, rng)
        with open(os.path.join(d, "mesh.bin"), "wb") as f:
            f.write(np.array([len(pts), len(tris)], "<u4").tobytes())
            f.write(pts.astype("<f4").tobytes())
            f.write(tris.astype("<u4").tobytes())
        for kind, (o, dirs) in sets.items():
            with open(os.path.join(d, f"{kind}.bin"), "wb") as f:
                f.write(np.array([len(o)], "<u4").tobytes())
                f.write(o.astype("<f4").tobytes())
                f.write(dirs.astype("<f4").tobytes())
        print(f"dumped {name}: {len(tris)} triangles and 2 x {RAYS} rays to {d}")


def load(d):
    with open(os.path.join(d, "mesh.bin"), "rb") as f:
        b = f.read()
    n, m = np.frombuffer(b[:8], "<u4")
    pts = np.frombuffer(b[8 : 8 + 12 * n], "<f4").reshape(-1, 3)
    tris = np.frombuffer(b[8 + 12 * n : 8 + 12 * n + 12 * m], "<u4").reshape(-1, 3)
    sets = {}
    for kind in ("coherent", "incoherent"):
        with open(os.path.join(d, f"{kind}.bin"), "rb") as f:
            b = f.read()
        k = int(np.frombuffer(b[:4], "<u4")[0])
        o = np.frombuffer(b[4 : 4 + 12 * k], "<f4").reshape(-1, 3)
        dirs = np.frombuffer(b[4 + 12 * k : 4 + 24 * k], "<f4").reshape(-1, 3)
        sets[kind] = (o, dirs)
    return pts, tris, sets


def scene(pts, tris):
    from embreex import rtcore_scene as rtcs
    from embreex.mesh_construction import TriangleMesh

    s = rtcs.EmbreeScene()
    TriangleMesh(s, pts.astype(np.float32), tris.astype(np.int32))
    return s


def _worker(args):
    d, kind, lo, hi, runs, barrier = args
    pts, tris, sets = load(d)
    s = scene(pts, tris)
    o, dirs = sets[kind]
    o, dirs = np.ascontiguousarray(o[lo:hi]), np.ascontiguousarray(dirs[lo:hi])
    s.run(o[:1000], dirs[:1000], query="DISTANCE")  # build before timing
    times = []
    for _ in range(runs):
        barrier.wait()
        t = time.perf_counter()
        s.run(o, dirs, query="DISTANCE")
        times.append(time.perf_counter() - t)
    return times


def record(out, **row):
    with open(os.path.join(out, "results.jsonl"), "a") as f:
        f.write(json.dumps(row) + "\n")


def embree(out):
    for name in os.environ.get("REEL_SCENES", " ".join(SCENES)).split():
        d = os.path.join(out, name)
        pts, tris, sets = load(d)
        builds = []
        for _ in range(5):
            t = time.perf_counter()
            s = scene(pts, tris)
            o, dirs = sets["coherent"]
            s.run(o[:1], dirs[:1], query="DISTANCE")
            builds.append(time.perf_counter() - t)
        build = float(np.median(builds))
        print(f"embree {name} build {len(tris)} triangles: {build:.3f} s")
        record(out, engine="embree", scene=name, kind="build", threads=0, value=build)
        runs = 5
        for kind, (o, dirs) in sets.items():
            times, cpu = [], []
            for _ in range(runs):
                t0, c0 = time.perf_counter(), time.thread_time()
                dist = s.run(o, dirs, query="DISTANCE")
                cpu.append(time.thread_time() - c0)
                times.append(time.perf_counter() - t0)
            hit = np.isfinite(dist) & (dist < 1e30)
            rate = len(o) / np.median(times) / 1e6
            cpu_rate = len(o) / np.median(cpu) / 1e6
            print(
                f"embree {name} {kind} 1 thread: {rate:.2f} Mrays/s ({cpu_rate:.2f} per CPU second), "
                f"hits {int(hit.sum())}, sum t {float(dist[hit].sum()):.1f}"
            )
            record(out, engine="embree", scene=name, kind=kind, threads=1, value=rate, hits=int(hit.sum()))
            record(out, engine="embree", scene=name, kind=kind, threads=0, value=cpu_rate)
            cores = os.cpu_count() or 1
            with mp.Manager() as m:
                barrier = m.Barrier(cores)
                bounds = np.linspace(0, len(o), cores + 1).astype(int)
                with mp.Pool(cores) as pool:
                    per = pool.map(
                        _worker,
                        [(d, kind, bounds[i], bounds[i + 1], runs, barrier) for i in range(cores)],
                    )
            # Wall time of a run is its slowest worker.
            wall = [max(w[r] for w in per) for r in range(runs)]
            rate = len(o) / np.median(wall) / 1e6
            print(f"embree {name} {kind} {cores} threads: {rate:.2f} Mrays/s")
            record(out, engine="embree", scene=name, kind=kind, threads=cores, value=rate)


def report(out):
    """A markdown table: each engine's median and its ratio to Embree's, per scene and query."""
    rows = [json.loads(line) for line in open(os.path.join(out, "results.jsonl"))]
    val = {(r["engine"], r["scene"], r["kind"], r["threads"]): r for r in rows}
    engines = list(dict.fromkeys(r["engine"] for r in rows if r["engine"] != "embree"))
    head = "| scene | query | Embree | " + " | ".join(f"{e} | {e} / Embree" for e in engines) + " |"
    print(head)
    print("|" + "---|" * (3 + 2 * len(engines)))
    for (eng, scene_, kind, threads), r in val.items():
        if eng != "embree":
            continue
        if kind == "build":
            what = "build (s)"
        elif threads == 0:
            what = f"{kind}, 1 thread (Mrays per CPU second)"
        else:
            what = f"{kind}, {threads} thread{'s' * (threads > 1)} (Mrays/s)"
        cells = [f"{r['value']:.2f}"]
        for e in engines:
            o = val.get((e, scene_, kind, threads))
            if o is None and kind == "build":
                o = next((v for k, v in val.items() if k[:3] == (e, scene_, kind)), None)
            if o is None:
                cells += ["—", "—"]
                continue
            ratio = o["value"] / r["value"]
            if o.get("hits") is not None and r.get("hits") is not None and o["hits"] != r["hits"]:
                note = f" (hits {o['hits']} vs {r['hits']})"
            else:
                note = ""
            cells += [f"{o['value']:.2f}{note}", f"{100 * ratio:.0f} %"]
        print(f"| {scene_} | {what} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    {"dump": dump, "embree": embree, "report": report}[sys.argv[1]](sys.argv[2])
