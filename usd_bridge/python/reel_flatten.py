"""Flatten a composed, time-sampled USD stage into plain data for Reel's SceneDesc.

Runs inside the interpreter that the `usd_bridge` crate embeds. `flatten(path, options)` returns
a dict of plain Python values; every large array is a `bytes` object of little-endian values
(moved out of `Vt` arrays in bulk through numpy, never element by element), which the Rust side
reinterprets without another copy per element.

Everything is returned as USD authored it: in the stage's up axis and units, with USD's row-major
matrices. The Rust side (`usd_bridge::convert`) applies Reel's Y-up and metre conversion once.

Animated values are `{"static": v}` or `{"sampled": [v0, v1, ...]}`, one entry per sample time.
"""

import bisect
import contextlib
import math
import os
import re

import numpy as np
from pxr import Ar, Gf, Sdf, Tf, Usd, UsdGeom, UsdRender, UsdShade, UsdSkel
from reel_skel import bake_skinning  # registered in sys.modules by the bridge
from reel_tessellate import tessellate  # registered in sys.modules by the bridge



def handle_times(frames, handles):
    """Time codes of `handles` frames each side of `frames`, one frame step (the smallest gap
    between the frames, else 1) before the first and after the last: renderer::scene::handle_times."""
    ordered = sorted(set(frames))
    if not ordered or handles <= 0:
        return []
    gaps = [b - a for a, b in zip(ordered, ordered[1:]) if b - a > 0]
    step = min(gaps) if gaps else 1.0
    first, last = ordered[0], ordered[-1]
    out = []
    for j in range(1, handles + 1):
        out += [first - j * step, last + j * step]
    return out

class FlattenError(Exception):
    """An error the user must fix; its message names the file, prim or option."""


@contextlib.contextmanager
def _reading(what, innermost=True):
    """Names `what` (a prim, an instance) in any unexpected failure inside the block, as a note
    on the exception (`__notes__`, which the bridge prints after the message). `innermost`
    notes are added once, by the deepest prim; the others (instances around a prototype) are
    added at every level, so the note chain reads from the prim out to the shot."""
    try:
        yield
    except FlattenError:
        raise
    except Exception as e:
        notes = getattr(e, "__notes__", [])
        if not innermost or not any(n.startswith("while reading prim") for n in notes):
            e.add_note(what)
        raise


# Prim types that carry no renderable geometry of their own and need no warning.
_QUIET_TYPES = {
    "", "Xform", "Scope", "SkelRoot", "Skeleton", "SkelAnimation", "BlendShape", "Material",
    "Shader", "NodeGraph", "Camera", "GeomSubset", "RenderSettings", "RenderProduct", "RenderVar",
    "RenderPass", "PointInstancer", "Mesh", "Sphere", "Cube", "Cylinder", "Cone", "Capsule",
    "Plane", "Cylinder_1", "Capsule_1", "GeometryLight", "LightFilter", "PluginLight",
    "PluginLightFilter", "PortalLight",
}
_LIGHT_TYPES = {"RectLight", "DiskLight", "SphereLight", "DistantLight", "DomeLight", "DomeLight_1",
                "CylinderLight"}
_IMPLICIT = {"Sphere", "Cube", "Cylinder", "Cylinder_1", "Cone", "Capsule", "Capsule_1", "Plane"}
_KNOWN_REEL = {"reel:samples": int, "reel:integrator": str, "reel:reuse": bool,
               "reel:window": int, "reel:motionSamples": int, "reel:seed": int}


def _anim(values):
    """Values read once (what does not vary: `_HELD`) -> {"static": v}; read at every sample
    time -> {"sampled": values}, kept even where they are all equal. Callers
    read every sample only where the value varies over the stage's timeline
    (`_Flattener.varies`), so whether a thing is animated is a property of the stage, never of
    the frames a run samples: a chunk of a shot in which something holds still stores it
    animated, as the whole range does, and the multi-frame pass treats it alike in both."""
    if len(values) == 1:
        return {"static": values[0]}
    return {"sampled": list(values)}


# When a value that does not vary is read (`_Flattener.times`): its first authored sample (or
# its default), the same in every run. Not the run's first sample time: between two equal keys
# usd-core interpolates (1 − α)·a + α·a, which can be a last bit off a, so two runs sampling
# different frames would read a constant a little differently.
_HELD = Usd.TimeCode.EarliestTime().GetValue()


def _when(t):
    """A sample time for a message (`_HELD`: the value read once)."""
    return "its first authored sample" if t == _HELD else f"time {t:g}"


def _samples_differ(attr):
    """True when two of `attr`'s authored time samples hold different values, or when it may
    vary (`ValueMightBeTimeVarying`) without two samples to compare (a spline, say): assumed
    to vary."""
    if not attr.ValueMightBeTimeVarying():
        return False
    times = attr.GetTimeSamples()
    if len(times) < 2:
        return True
    first = attr.Get(Usd.TimeCode(times[0]))
    return any(not _equal(first, attr.Get(Usd.TimeCode(t))) for t in times[1:])


def _baked(name):
    """True for an attribute UsdSkelBakeSkinning writes: points, normals, transform operations."""
    return name in ("points", "normals", "primvars:normals") or name.startswith("xformOp")


def _nonzero_anywhere(attr):
    """True when `attr` (an array of vectors) holds a nonzero element at its default or at any of
    its time samples."""
    if not attr or not attr.HasAuthoredValue():
        return False
    times = [Usd.TimeCode.Default()] + [Usd.TimeCode(t) for t in attr.GetTimeSamples()]
    for t in times:
        v = attr.Get(t)
        if v is not None and len(v) and np.any(np.asarray(v, dtype=np.float64) != 0.0):
            return True
    return False


def _equal(a, b):
    """Two attribute values equal (arrays element by element; NaN never equals)."""
    if a is None or b is None:
        return a is b
    try:
        return bool(a == b)
    except (TypeError, ValueError):
        return bool(np.array_equal(np.asarray(a), np.asarray(b)))


class _HeldRuns:
    """Where a set of attributes holds still: each attribute's runs of consecutive equal time
    samples. A camera keyed with one pose at frames 1 and 24 is read, between them, by usd-core
    as (1 − α)·a + α·a, which wanders in the last bit from frame to frame, and the renderer
    judges a camera's stillness bit for bit; so where every attribute holds still at a time,
    the camera is read at one time for that whole stretch (`when`): the latest start of the
    attributes' runs there, a time of the stage alone, so every run of a shot reads the same
    value there (a chunk as the whole range)."""

    def __init__(self, attrs):
        self.runs = []
        # An attribute that may vary without two samples to compare (a spline): the camera
        # is read at every time itself.
        self.moving = False
        for a in attrs:
            times = a.GetTimeSamples() if a and a.ValueMightBeTimeVarying() else []
            if len(times) < 2:
                self.moving = self.moving or bool(a and a.ValueMightBeTimeVarying())
                continue
            values = [a.Get(Usd.TimeCode(t)) for t in times]
            # Runs (first time, last time) of equal consecutive values, in time order.
            runs, start = [], 0
            for i in range(1, len(times) + 1):
                if i == len(times) or not _equal(values[i], values[start]):
                    runs.append((times[start], times[i - 1]))
                    start = i
            self.runs.append(runs)
        self.starts = [[a for a, _ in runs] for runs in self.runs]

    def varies(self):
        """True when some attribute takes two values (two runs, or a spline)."""
        return self.moving or any(len(runs) > 1 for runs in self.runs)

    def when(self, t):
        """The time to read the attributes at for time `t`: `t` itself where one of them
        changes at `t`, else the latest start of their runs holding `t` (`_HELD` for an
        attribute's first run, and before its first sample, where it holds its first value)."""
        if self.moving:
            return t
        latest = _HELD
        for runs, starts in zip(self.runs, self.starts):
            k = bisect.bisect_right(starts, t) - 1  # the last run starting at or before t
            if k < 0:
                continue  # before the first sample: the first value, exactly
            a, b = runs[k]
            if t > b and k + 1 < len(runs):
                return t  # between two different samples: it moves at `t`
            if k > 0:
                latest = max(latest, a)
        return latest


def _is_gprim(prim):
    """A Mesh or an implicit surface: what Reel renders as triangles."""
    return prim.IsA(UsdGeom.Mesh) or prim.GetTypeName() in _IMPLICIT


def _ever(anim):
    """False only for a visibility stored once as hidden: such a thing never renders and is not
    stored. One whose visibility varies over the stage is kept even where this run's samples
    all hide it, as a run over frames that show it keeps it: what a run holds must not depend on
    its frames (see `_anim`)."""
    return "sampled" in anim or bool(anim["static"])


def _zip_anim(f, *anims):
    """`f` applied sample by sample to animated values (static ones repeat)."""
    if all("static" in a for a in anims):
        return {"static": f(*(a["static"] for a in anims))}
    n = max(len(a["sampled"]) for a in anims if "sampled" in a)
    return {"sampled": [f(*(a["static"] if "static" in a else a["sampled"][i] for a in anims))
                        for i in range(n)]}


def _compose(inner, outer):
    """Two row-major matrices (bytes): `inner` then `outer` (USD's row vectors: p · inner · outer)."""
    a = np.frombuffer(inner, dtype="<f8").reshape(4, 4)
    b = np.frombuffer(outer, dtype="<f8").reshape(4, 4)
    return np.ascontiguousarray(a @ b).astype("<f8").tobytes()


def _f32(a):
    return np.ascontiguousarray(np.asarray(a, dtype="<f4")).tobytes()


def _f64(a):
    return np.ascontiguousarray(np.asarray(a, dtype="<f8")).tobytes()


def _u32(a):
    return np.ascontiguousarray(np.asarray(a, dtype="<u4")).tobytes()


def _i32(a):
    return np.ascontiguousarray(np.asarray(a, dtype="<i4")).tobytes()


def _matrix(m):
    """A GfMatrix4d as 16 row-major float64 values (bytes)."""
    return np.asarray(m, dtype="<f8").reshape(16).tobytes()


class _Flattener:
    def __init__(self, path, options):
        self.path = path
        self.options = options
        self.warnings = []
        self.meshes = []
        self.objects = []
        self.instancers = []
        self.lights = []
        self.materials = []
        self.material_ids = {}
        self.unsupported = {}
        self.subdivided = []
        self.dropped_primvars = []
        self.mesh_ids = {}
        self.native_groups = {}
        self.native_order = []
        # Prototype parts by (prototype root, frame) path: nested prototypes are read once.
        self.proto_parts = {}
        # Gprims pruned per purpose, and gprims or instances invisible at every sample.
        self.pruned_by_purpose = {}
        self.invisible = 0
        # Bytes of assets only the resolver can read (inside packages), by resolved path.
        self.asset_bytes = {}
        # `varies` answers by attribute path, and the skinned prims whose animation varies.
        self.varying_attrs = {}
        self.animated_skins = set()

    def varies(self, attr):
        """True when `attr` takes more than one value over the stage's whole timeline: two of
        its authored time samples differ (held or linearly interpolated, a value equal at every
        sample is constant), or pxr says it may vary in a way its samples do not list.
        Attributes keyed with one value throughout (as exporters often write them) do not vary.
        Chunk-independent by design: what a run samples decides nothing (see `_anim`). What
        the skinning bake writes on a prim whose animation varies (`animated_skins`: points,
        normals, transform operations) varies: its baked samples cover only the run's frames."""
        if not attr:
            return False
        if attr.GetPrim().GetPath() in self.animated_skins and _baked(attr.GetName()):
            return True
        if not attr.ValueMightBeTimeVarying():
            return False
        key = attr.GetPath()
        known = self.varying_attrs.get(key)
        if known is None:
            known = _samples_differ(attr)
            self.varying_attrs[key] = known
        return known

    def times(self, varying):
        """The times to read a value at: every sample time where it varies, else once (`_HELD`)."""
        return self.samples if varying else [_HELD]

    def xform_varies(self, xformable):
        """True when one of a prim's own transform operations varies (`varies`)."""
        return any(self.varies(op.GetAttr()) for op in xformable.GetOrderedXformOps())

    def primvar_varies(self, pv):
        """True when a primvar's values or its indices vary (`varies`)."""
        return self.varies(pv.GetAttr()) or (pv.IsIndexed() and self.varies(pv.GetIndicesAttr()))

    def survey(self):
        """One pass over the stage for what must be known before the walk: cameras, render
        settings prims and skeleton roots."""
        self.cameras, self.settings_prims, self.has_skel = [], [], False
        for prim in self.stage.Traverse():
            if prim.IsA(UsdGeom.Camera):
                self.cameras.append(prim)
            elif prim.IsA(UsdRender.Settings):
                self.settings_prims.append(prim)
            elif prim.IsA(UsdSkel.Root):
                self.has_skel = True
        # Crowds keep their agents' SkelRoots inside instance prototypes.
        self.has_skel = self.has_skel or any(
            p.IsA(UsdSkel.Root) for proto in self.stage.GetPrototypes() for p in Usd.PrimRange(proto))

    # -----------------------------------------------------------------------------------------
    # Stage and time

    def open(self):
        path = self.path
        if not os.path.exists(path):
            raise FlattenError(f"{path}: no such file")
        if not Usd.Stage.IsSupportedFile(path):
            raise FlattenError(f"{path}: not a USD file (expected .usd, .usda, .usdc or .usdz)")
        try:
            stage = Usd.Stage.Open(path, Usd.Stage.LoadAll)
        except Tf.ErrorException as e:
            raise FlattenError(f"{path}: USD could not open it: {str(e).strip()}") from None
        if stage is None:
            raise FlattenError(f"{path}: USD could not open it")
        # One line per problem: errors that differ only in the prim they name (a missing asset
        # referenced from hundreds of prims) are said once, with a count.
        groups = {}
        for err in stage.GetCompositionErrors():
            text = " ".join(str(err).split())
            key = re.sub(r"</[^>]*>", "</…>", text)
            first, n = groups.get(key, (text, 0))
            groups[key] = (first, n + 1)
        for first, n in groups.values():
            more = f" (and {n - 1} more like it)" if n > 1 else ""
            self.warnings.append(f"composition error: {first}{more}")
        self.stage = stage
        self.up_axis = "Z" if UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z else "Y"
        self.mpu = UsdGeom.GetStageMetersPerUnit(stage)
        if not self.mpu > 0:
            self.warnings.append(f"metersPerUnit {self.mpu} is not positive; using 0.01")
            self.mpu = 0.01

    def setup_time(self, settings):
        stage = self.stage
        tcps = stage.GetTimeCodesPerSecond()
        fps = stage.GetFramesPerSecond()
        frames = self.options.get("frames")
        if frames is None:
            start, end = stage.GetStartTimeCode(), stage.GetEndTimeCode()
            end = max(end, start)
            n = int(math.floor(end - start + 1e-9)) + 1
            frames = [start + i for i in range(n)]
            if not stage.HasAuthoredTimeCodeRange():
                self.warn_range_in_sublayer(start)
        self.frames = [float(f) for f in frames]
        if self.options.get("frames") is not None and stage.HasAuthoredTimeCodeRange():
            lo, hi = stage.GetStartTimeCode(), stage.GetEndTimeCode()
            outside = [f for f in self.frames if f < lo - 1e-9 or f > hi + 1e-9]
            if outside:
                shown = ", ".join(f"{f:g}" for f in outside[:8]) + (", ..." if len(outside) > 8 else "")
                self.warnings.append(
                    f"frame(s) {shown} lie outside the stage's time range {lo:g}..{hi:g} "
                    "(startTimeCode/endTimeCode); animated values hold their nearest samples there")
        # Handle frames around the range (sampled, never rendered as frames here): the
        # multi-frame pass renders them to feed its reuse. The same rule as Rust's
        # renderer::scene::handle_times, so both sides compute the same time codes.
        handles = handle_times(self.frames, int(self.options.get("handles") or 0))
        # Shutter sub-samples: only when the render camera's shutter is open.
        samples = set(self.frames) | set(handles)
        # Each frame's next time code, for motion vectors (samples only, never rendered).
        if self.options.get("next_time_codes"):
            samples.update(f + 1.0 for f in self.frames)
        self.shutter = (0.0, 0.0)
        cam = self.camera_prim
        # RenderSettings disableMotionBlur (formerly instantaneousShutter) closes the shutter.
        if cam is not None and not settings.get("motion_blur", True):
            cam = None
        if cam is not None:
            c = UsdGeom.Camera(cam)
            # Read once, at the first authored value (a value authored only as a time sample
            # has no default): Reel does not animate the shutter.
            open_ = c.GetShutterOpenAttr().Get(Usd.TimeCode(_HELD))
            close = c.GetShutterCloseAttr().Get(Usd.TimeCode(_HELD))
            open_ = float(open_ or 0.0)
            close = float(close or 0.0)
            self.shutter = (open_, close)
            m = settings["reel"].get("motion_samples") or 2
            if close > open_ and m >= 2:
                for f in self.frames + handles:
                    for k in range(m):
                        samples.add(f + open_ + (close - open_) * k / (m - 1))
        self.samples = sorted(samples)
        self.time = {"frames": self.frames, "samples": self.samples, "tcps": tcps, "fps": fps}

    def warn_range_in_sublayer(self, frame):
        """USD takes a stage's time range from its root layer alone: an override layer over an
        animated asset that authors none renders one frame. Say so, with the range the first
        sublayer that authors one holds, in the root layer's time codes (through the sublayers'
        offsets and scales, and their timeCodesPerSecond)."""
        root = self.stage.GetRootLayer()

        def tcps(layer):
            # A layer's own rate (as usd-core's layer stacks read it): its timeCodesPerSecond,
            # else its framesPerSecond, else 24; never its parent's.
            if layer.HasTimeCodesPerSecond():
                return layer.timeCodesPerSecond
            return layer.framesPerSecond if layer.HasFramesPerSecond() else 24.0

        def walk(layer, to_root, rate, seen):
            for path, offset in zip(layer.subLayerPaths, layer.subLayerOffsets):
                sub = Sdf.Layer.FindOrOpenRelativeToLayer(layer, path)
                if sub is None or sub.identifier in seen:
                    continue
                seen.add(sub.identifier)
                sub_rate = tcps(sub)
                ratio = rate / sub_rate if sub_rate > 0 else 1.0

                def mapped(t, o=offset, r=ratio, up=to_root):
                    return up(o.offset + o.scale * (t * r))

                if sub.HasStartTimeCode() and sub.HasEndTimeCode():
                    return sub, mapped(sub.startTimeCode), mapped(sub.endTimeCode)
                found = walk(sub, mapped, sub_rate, seen)
                if found:
                    return found
            return None

        found = walk(root, lambda t: t, tcps(root), {root.identifier})
        if found:
            layer, lo, hi = found
            lo, hi = min(lo, hi), max(lo, hi)
            self.warnings.append(
                f"{root.identifier} authors no startTimeCode/endTimeCode (USD reads a stage's "
                f"range from its root layer only), so only frame {frame:g} is rendered; its "
                f"sublayer {layer.identifier} authors {lo:g} to {hi:g}: pass --frames "
                f"{lo:g}:{hi:g}, or author the range in the root layer")

    # -----------------------------------------------------------------------------------------
    # Render settings

    def read_settings(self):
        stage = self.stage
        wanted = self.options.get("render_settings")
        if wanted:
            prim = stage.GetPrimAtPath(wanted) if Sdf.Path.IsValidPathString(wanted) else None
            if not prim or not prim.IsA(UsdRender.Settings):
                listing = ", ".join(str(p.GetPath()) for p in self.settings_prims) or "none"
                raise FlattenError(
                    f"-s {wanted}: no UsdRender.Settings prim at that path in {self.path} "
                    f"(RenderSettings prims in the stage: {listing})")
            rs = UsdRender.Settings(prim)
        else:
            rs = UsdRender.Settings.GetStageRenderSettings(stage)
        if not rs and self.settings_prims:
            rs = UsdRender.Settings(self.settings_prims[0])
        out = {"path": None, "resolution": [640, 480], "pixel_aspect": 1.0, "camera": None,
               "products": [], "purposes": ["default", "render"], "reel": {}}
        if not rs:
            self.settings = out
            return out
        prim = rs.GetPrim()
        out["path"] = str(prim.GetPath())
        for getter in ("GetDisableMotionBlurAttr", "GetInstantaneousShutterAttr"):
            attr = getattr(rs, getter, lambda: None)()
            if attr and attr.Get(Usd.TimeCode(_HELD)):
                out["motion_blur"] = False
        res = rs.GetResolutionAttr().Get()
        if res is not None:
            out["resolution"] = [int(res[0]), int(res[1])]
        par = rs.GetPixelAspectRatioAttr().Get()
        if par:
            out["pixel_aspect"] = float(par)
        cams = rs.GetCameraRel().GetForwardedTargets()
        if cams:
            out["camera"] = str(cams[0])
        purposes = rs.GetIncludedPurposesAttr().Get()
        if purposes is not None:
            out["purposes"] = sorted(set(["default"] + [str(p) for p in purposes]))
        for ppath in rs.GetProductsRel().GetForwardedTargets():
            pprim = stage.GetPrimAtPath(ppath)
            if not pprim or not pprim.IsA(UsdRender.Product):
                self.warnings.append(f"{prim.GetPath()}: product {ppath} is not a RenderProduct; ignored")
                continue
            product = UsdRender.Product(pprim)
            name = product.GetProductNameAttr().Get(Usd.TimeCode(_HELD))
            vars_ = []
            for vpath in product.GetOrderedVarsRel().GetForwardedTargets():
                vprim = stage.GetPrimAtPath(vpath)
                if not vprim or not vprim.IsA(UsdRender.Var):
                    self.warnings.append(f"{ppath}: RenderVar {vpath} not found; ignored")
                    continue
                v = UsdRender.Var(vprim)
                vars_.append({
                    "path": str(vpath), "name": vprim.GetName(),
                    "source_name": str(v.GetSourceNameAttr().Get() or ""),
                    "source_type": str(v.GetSourceTypeAttr().Get() or "raw"),
                    "data_type": str(v.GetDataTypeAttr().Get() or "color3f"),
                })
            out["products"].append({"path": str(ppath), "name": str(name) if name else None,
                                    "vars": vars_})
        reel = {}
        for attr in prim.GetAuthoredAttributes():
            name = attr.GetName()
            if not name.startswith("reel:"):
                continue
            if name not in _KNOWN_REEL:
                self.warnings.append(
                    f"{prim.GetPath()}: unknown setting '{name}' ignored "
                    f"(known: {', '.join(sorted(_KNOWN_REEL))})")
                continue
            value = attr.Get(Usd.TimeCode(_HELD))
            if value is None:
                # Declared without a value, or blocked (`= None`) by a stronger layer: unset,
                # so the renderer's default applies.
                continue
            kind = _KNOWN_REEL[name]
            ok = (isinstance(value, bool) if kind is bool else
                  isinstance(value, int) and not isinstance(value, bool) if kind is int else
                  isinstance(value, str))
            if not ok:
                raise FlattenError(
                    f"{prim.GetPath()}.{name}: expected a {kind.__name__} value, found {value!r} "
                    f"({attr.GetTypeName()})")
            if kind is int and value < 0:
                raise FlattenError(f"{prim.GetPath()}.{name}: must not be negative (found {value})")
            key = {"reel:motionSamples": "motion_samples"}.get(name, name[len("reel:"):])
            reel[key] = value
        out["reel"] = reel
        self.settings = out
        return out

    # -----------------------------------------------------------------------------------------
    # Camera

    def choose_camera(self, settings):
        stage = self.stage
        wanted = self.options.get("camera")
        cameras = self.cameras
        listing = ", ".join(str(p.GetPath()) for p in cameras) or "none"
        if wanted:
            prim = stage.GetPrimAtPath(wanted) if Sdf.Path.IsValidPathString(wanted) else None
            if not prim or not prim.IsA(UsdGeom.Camera):
                raise FlattenError(
                    f"--camera {wanted}: no camera prim at that path in {self.path} "
                    f"(cameras in the stage: {listing})")
            self.camera_prim = prim
            return
        if settings["camera"]:
            prim = stage.GetPrimAtPath(settings["camera"])
            if prim and prim.IsA(UsdGeom.Camera):
                self.camera_prim = prim
                return
            self.warnings.append(
                f"{settings['path']}: camera {settings['camera']} is not a camera; ignored")
        if not cameras:
            self.camera_prim = None
            if self.options.get("require_camera"):
                raise FlattenError(
                    f"{self.path}: the stage has no camera; add one or pass --camera PATH")
            self.warnings.append("the stage has no camera: rendering it needs --camera PATH")
            return
        if len(cameras) > 1:
            self.warnings.append(
                f"{len(cameras)} cameras and no render settings camera: using "
                f"{cameras[0].GetPath()} (pass --camera to choose; cameras: {listing})")
        self.camera_prim = cameras[0]

    def read_camera(self):
        prim = self.camera_prim
        if prim is None:
            return None
        cam = UsdGeom.Camera(prim)
        xforms, lenses = [], []
        held = _HeldRuns(self._camera_attrs(prim))
        # Sampled (every sample kept) wherever the view varies over the stage, as everything
        # else (`_anim`): a camera stored once in a chunk where it holds still would give that
        # chunk one pose per frame where the whole range interpolates between its shutter's.
        times = [held.when(t) for t in self.samples] if held.varies() else [_HELD]
        for t in times:
            gc = cam.GetCamera(Usd.TimeCode(t))
            xforms.append(_matrix(gc.transform))
            clip = gc.clippingRange
            lenses.append((gc.focalLength, gc.horizontalAperture, gc.verticalAperture,
                           gc.horizontalApertureOffset, gc.verticalApertureOffset,
                           clip.min, clip.max, gc.fStop, gc.focusDistance))
        proj = cam.GetProjectionAttr().Get(Usd.TimeCode(_HELD))
        exposure = [float(cam.ComputeLinearExposureScale(Usd.TimeCode(t))) for t in times]
        return {"path": str(prim.GetPath()), "transform": _anim(xforms),
                "lens": _anim(lenses), "projection": str(proj or "perspective"),
                "shutter": list(self.shutter), "exposure": _anim(exposure)}

    @staticmethod
    def _camera_attrs(prim):
        """What the camera's view is read from: the camera prim's attributes and the transform
        operations of its ancestors (up to a reset of the transform stack)."""
        attrs = list(prim.GetAttributes())
        p = prim
        # Every ancestor composes (a Scope or a typeless prim between them composes nothing
        # but does not stop the walk), up to a prim that resets the transform stack.
        while p and not (p.IsA(UsdGeom.Xformable) and UsdGeom.Xformable(p).GetResetXformStack()):
            p = p.GetParent()
            if p and p.IsA(UsdGeom.Xformable):
                attrs += [op.GetAttr() for op in UsdGeom.Xformable(p).GetOrderedXformOps()]
        return attrs

    # -----------------------------------------------------------------------------------------
    # Traversal

    def traverse(self):
        self.purposes = set(self.settings["purposes"]) | {"default"}
        if self.options.get("purposes"):
            self.purposes = set(self.options["purposes"]) | {"default"}
        root = self.stage.GetPseudoRoot()
        for child in root.GetFilteredChildren(Usd.PrimDefaultPredicate):
            self.visit(child, False, False)
        for type_name, count in sorted(self.unsupported.items()):
            self.warnings.append(f"unsupported prim type {type_name}: {count} prim(s) skipped")
        if self.subdivided:
            self.warnings.append(
                f"{len(self.subdivided)} subdivision mesh(es) rendered from their control cage "
                f"(true subdivision is not implemented), e.g. {self.subdivided[0]}")
        if self.dropped_primvars:
            self.warnings.append("primvars with the wrong number of values were ignored: "
                                 + "; ".join(self.dropped_primvars[:10]))

    def _purpose_ok(self, prim):
        """False for a prim whose authored purpose is not rendered (its subtree is pruned); the
        gprims pruned are counted per purpose, for the warning when nothing is left."""
        if not prim.IsA(UsdGeom.Imageable):
            return True
        attr = UsdGeom.Imageable(prim).GetPurposeAttr()
        if not attr.HasAuthoredValue():
            return True
        purpose = str(attr.Get())
        if purpose in self.purposes:
            return True
        pred = Usd.TraverseInstanceProxies(Usd.PrimIsActive & Usd.PrimIsLoaded)
        gprims = sum(1 for p in Usd.PrimRange(prim, pred) if _is_gprim(p))
        self.pruned_by_purpose[purpose] = self.pruned_by_purpose.get(purpose, 0) + gprims
        return False

    def visit(self, prim, xform_varying, vis_varying):
        with _reading(f"while reading prim {prim.GetPath()}"):
            # Purpose is inherited: a pruned subtree stays pruned.
            if not self._purpose_ok(prim):
                return
            if prim.IsA(UsdGeom.Xformable):
                xf = UsdGeom.Xformable(prim)
                if xf.GetResetXformStack():
                    xform_varying = False
                xform_varying = xform_varying or self.xform_varies(xf)
            if prim.IsA(UsdGeom.Imageable):
                vis_varying = vis_varying or self.varies(UsdGeom.Imageable(prim).GetVisibilityAttr())
            type_name = prim.GetTypeName()
            if prim.IsInstance():
                with _reading(f"in instance {prim.GetPath()}", innermost=False):
                    self.add_native_instance(prim, xform_varying, vis_varying)
                return
            if prim.IsA(UsdGeom.PointInstancer):
                self.add_point_instancer(prim, xform_varying, vis_varying)
                return
            if _is_gprim(prim):
                visible = self.visibility(prim, vis_varying)
                if not _ever(visible):
                    # Invisible at every sample time: it never renders, so it is not stored.
                    self.invisible += 1
                else:
                    mesh_id = self.add_mesh(prim)
                    if mesh_id is not None:
                        self.objects.append({
                            "path": str(prim.GetPath()), "mesh": mesh_id,
                            "transform": self.world_xform(prim, xform_varying),
                            "visible": visible,
                            "material": self.bound_material(prim),
                        })
            elif type_name in _LIGHT_TYPES:
                self.add_light(prim, xform_varying, vis_varying)
            elif type_name not in _QUIET_TYPES:
                self.unsupported[type_name] = self.unsupported.get(type_name, 0) + 1
            for child in prim.GetFilteredChildren(Usd.PrimDefaultPredicate):
                self.visit(child, xform_varying, vis_varying)

    def warn_if_nothing_renders(self):
        """A shot whose purposes or visibility leave no geometry renders an empty frame: say so,
        and which purposes would show geometry."""
        if self.objects:
            return
        for inst in self.instancers:
            masks = inst["visible"].get("sampled") or [inst["visible"]["static"]]
            if any(any(m) for m in masks) and any(p["parts"] for p in inst["prototypes"]):
                return
        included = ", ".join(sorted(self.purposes))
        why = []
        order = {"render": 0, "proxy": 1, "guide": 2}
        for purpose, n in sorted(self.pruned_by_purpose.items(), key=lambda kv: (order.get(kv[0], 3), kv[0])):
            if n:
                why.append(f"{n} gprim(s) of purpose {purpose} would show with --purpose {purpose}")
        if why:
            why[-1] += " (or add the purposes to the render settings' includedPurposes)"
        if self.invisible:
            why.append(f"{self.invisible} gprim(s) or instance(s) are invisible")
        if not why:
            why.append("the stage has no gprims")
        self.warnings.append(f"no visible geometry: nothing in the shot renders with purposes "
                             f"{included}; " + "; ".join(why))

    def world_xform(self, prim, varying):
        if not varying:
            return {"static": _matrix(self.held_xforms.GetLocalToWorldTransform(prim))}
        return _anim([_matrix(c.GetLocalToWorldTransform(prim)) for c in self.xform_caches])

    def relative_xform(self, prim, ancestor):
        """`ancestor` from `prim` (identity when they are the same prim)."""
        if prim == ancestor:
            return {"static": _matrix(Gf.Matrix4d(1.0))}
        varying = any(self.xform_varies(UsdGeom.Xformable(p))
                      for p in self._chain(prim, ancestor) if p.IsA(UsdGeom.Xformable))
        caches = self.xform_caches if varying else [self.held_xforms]
        return _anim([_matrix(c.ComputeRelativeTransform(prim, ancestor)[0]) for c in caches])

    def visible_at(self, prim, varying):
        """Computed visibility at every sample time (once when not varying: `times`)."""
        img = UsdGeom.Imageable(prim)
        times = self.times(varying)
        return [img.ComputeVisibility(Usd.TimeCode(t)) != UsdGeom.Tokens.invisible for t in times]

    def visibility(self, prim, varying):
        return _anim(self.visible_at(prim, varying))

    @staticmethod
    def _chain(prim, stop):
        """`prim` and its ancestors up to, not including, `stop`."""
        while prim and prim != stop:
            yield prim
            prim = prim.GetParent()

    def chain_visibility(self, prim, root):
        """Visibility inside a prototype: only `prim` up to the prototype `root` count (what is
        above a prototype, such as an invisible scope keeping it from rendering on its own, does
        not hide its instances)."""
        attrs = [UsdGeom.Imageable(p).GetVisibilityAttr()
                 for p in self._chain(prim, root.GetParent()) if p.IsA(UsdGeom.Imageable)]
        times = self.times(any(self.varies(a) for a in attrs))
        return _anim([all(a.Get(Usd.TimeCode(t)) != UsdGeom.Tokens.invisible for a in attrs)
                      for t in times])

    # -----------------------------------------------------------------------------------------
    # Instancing

    def prototype_parts(self, root, under, display_root=None):
        """Meshes under `root` (inclusive), placed relative to `under` (root's frame).

        Prims of an excluded purpose are pruned with their subtree. Instancing nested inside a
        prototype (a scene-graph instance, a PointInstancer) is expanded into parts of this
        prototype: the nested prototype's meshes are still stored once, and the instancing of
        the outer prototype is kept.

        `display_root` renames the meshes for reports: scene-graph prototypes (`/__Prototype_1`)
        have unstable names, so their meshes are named under their first instance instead.
        """
        key = (str(root.GetPath()), str(under.GetPath()))
        cached = self.proto_parts.get(key)
        if cached is not None:
            # Another instance of it: its pruned and invisible gprims count again.
            parts, pruned, invisible = cached
            for purpose, n in pruned.items():
                self.pruned_by_purpose[purpose] = self.pruned_by_purpose.get(purpose, 0) + n
            self.invisible += invisible
            return parts
        pruned_before, invisible_before = dict(self.pruned_by_purpose), self.invisible
        parts = []
        self._walk_prototype(root, root, under, display_root, parts)
        pruned = {k: v - pruned_before.get(k, 0) for k, v in self.pruned_by_purpose.items()}
        self.proto_parts[key] = (parts, pruned, self.invisible - invisible_before)
        return parts

    def _walk_prototype(self, p, root, under, display_root, parts):
        shown = p.GetPath()
        if display_root is not None:
            shown = shown.ReplacePrefix(root.GetPath(), display_root)
        where = f" (prototype prim {p.GetPath()})" if shown != p.GetPath() else ""
        with _reading(f"while reading prim {shown}{where}"):
            if not self._purpose_ok(p):
                return
            if p.IsInstance():
                with _reading(f"in nested instance {shown}", innermost=False):
                    parts.extend(self._nested_instance_parts(p, under, shown))
                return
            if p.IsA(UsdGeom.PointInstancer):
                parts.extend(self._nested_point_instancer_parts(p, under, shown))
                return
            if _is_gprim(p):
                visible = self.chain_visibility(p, under)
                if not _ever(visible):
                    self.invisible += 1
                    return
                mesh_id = self.add_mesh(p, str(shown) if display_root is not None else None)
                if mesh_id is not None:
                    parts.append({"mesh": mesh_id,
                                  "transform": self.relative_xform(p, under),
                                  "material": self.bound_material(p),
                                  "visible": visible})
            # Prototypes are often kept under an `over` or a class so they do not render on
            # their own; only activity and loading matter inside one.
            for child in p.GetFilteredChildren(Usd.PrimIsActive & Usd.PrimIsLoaded):
                self._walk_prototype(child, root, under, display_root, parts)

    def _nested_instance_parts(self, inst, under, shown):
        """The parts of instance `inst`'s prototype, placed in `under`'s frame: its transform
        and visibility relative to `under` applied, its bound material for parts binding none."""
        proto = inst.GetPrototype()
        inner = self.prototype_parts(proto, proto, shown)
        place = self.relative_xform(inst, under)
        visible = self.chain_visibility(inst, under)
        material = self.bound_material(inst)
        return [{"mesh": part["mesh"],
                 "transform": _zip_anim(_compose, part["transform"], place),
                 "material": part["material"] if part["material"] is not None else material,
                 "visible": _zip_anim(lambda a, b: a and b, part["visible"], visible)}
                for part in inner]

    def _nested_point_instancer_parts(self, prim, under, shown):
        """A PointInstancer inside a prototype: one part per instance and prototype mesh, placed
        in `under`'s frame (its instances are copies inside every instance of the outer one)."""
        protos, proto_idx, _times, xforms, masks = self.point_instances(prim, False, False)
        if not len(proto_idx):
            return []
        place = self.relative_xform(prim, under)
        chain = self.chain_visibility(prim, under)
        proto_parts = [self.prototype_parts(p, p, p.GetPath().ReplacePrefix(prim.GetPath(), shown))
                       if p else [] for p in protos]
        parts = []
        for i, k in enumerate(proto_idx):
            inst_xf = _anim([np.ascontiguousarray(x[i]).astype("<f8").tobytes() for x in xforms])
            inst_vis = _anim([bool(m[i]) for m in masks])
            visible = _zip_anim(lambda a, b: a and b, inst_vis, chain)
            if not _ever(visible):
                continue
            placed = _zip_anim(_compose, inst_xf, place)
            for part in proto_parts[k]:
                parts.append({"mesh": part["mesh"],
                              "transform": _zip_anim(_compose, part["transform"], placed),
                              "material": part["material"],
                              "visible": _zip_anim(lambda a, b: a and b, part["visible"], visible)})
        return parts

    def point_instances(self, prim, xform_varying, vis_varying):
        """A PointInstancer's instances, relative to the instancer prim: (prototype prims,
        protoIndices, (the transforms' times, the masks' times), per time an n × 4 × 4 array of
        instance transforms, per time a mask of the instances shown). Times are every sample
        where anything varies, else once (`_Flattener.times`)."""
        pi = UsdGeom.PointInstancer(prim)
        path = str(prim.GetPath())
        targets = pi.GetPrototypesRel().GetForwardedTargets()
        protos = []
        for t in targets:
            proto = self.stage.GetPrimAtPath(t)
            if not proto:
                self.warnings.append(f"{path}: prototype {t} does not exist; its instances are skipped")
            protos.append(proto or None)
        indices = pi.GetProtoIndicesAttr()
        proto_idx = np.asarray(indices.Get(Usd.TimeCode(_HELD)) or [], dtype=np.int64)
        n = len(proto_idx)
        if n and (proto_idx.min() < 0 or proto_idx.max() >= len(targets)):
            raise FlattenError(f"{path}: protoIndices refer to prototype {int(proto_idx.max())}, "
                               f"but only {len(targets)} prototypes are targeted")
        # Each instance transform includes its prototype root's own transform
        # (IncludeProtoXform), so an animated root animates the instances.
        # Velocities (and accelerations) move instances between positions' samples even where
        # every sample holds the same positions: nonzero anywhere, the instancer moves.
        motion = [pi.GetVelocitiesAttr(), pi.GetAngularVelocitiesAttr(),
                  pi.GetAccelerationsAttr() if hasattr(pi, "GetAccelerationsAttr") else None]
        varying = xform_varying or any(
            self.varies(a) for a in (pi.GetPositionsAttr(), pi.GetOrientationsAttr(),
                                     pi.GetOrientationsfAttr(), pi.GetScalesAttr(), *motion)
        ) or any(_nonzero_anywhere(a) for a in motion) or any(
            self.xform_varies(UsdGeom.Xformable(r)) for r in protos if r and r.IsA(UsdGeom.Xformable))
        if self.varies(indices):
            self.warnings.append(f"{path}: time-varying protoIndices: its first authored value is "
                                 "used")
        times = self.times(varying)
        xforms = []
        for t in times:
            tc = Usd.TimeCode(t)
            inst = pi.ComputeInstanceTransformsAtTime(
                tc, tc, UsdGeom.PointInstancer.IncludeProtoXform, UsdGeom.PointInstancer.IgnoreMask)
            arr = np.asarray(inst, dtype="<f8").reshape(-1, 4, 4) if len(inst) else np.zeros((0, 4, 4))
            if arr.shape[0] != n:
                raise FlattenError(
                    f"{path}: at {_when(t)}, {arr.shape[0]} instance transforms for {n} protoIndices "
                    "(positions/orientations/scales disagree in length)")
            xforms.append(arr)
        mask_varying = vis_varying or self.varies(pi.GetInvisibleIdsAttr())
        masks = []
        mask_times = self.times(mask_varying)
        for t in mask_times:
            mask = np.asarray(pi.ComputeMaskAtTime(Usd.TimeCode(t)), dtype=bool) if n else np.zeros(0, bool)
            masks.append(mask if mask.size else np.ones(n, dtype=bool))
        return protos, proto_idx, (times, mask_times), xforms, masks

    def add_point_instancer(self, prim, xform_varying, vis_varying):
        path = str(prim.GetPath())
        protos, proto_idx, (times, mask_times), xforms, masks = self.point_instances(
            prim, xform_varying, vis_varying)
        # The prototype root's own transform is part of each instance transform
        # (IncludeProtoXform), so parts are placed relative to the root itself.
        targets = UsdGeom.PointInstancer(prim).GetPrototypesRel().GetForwardedTargets()
        prototypes = [{"path": str(t), "parts": self.prototype_parts(p, p) if p else []}
                      for t, p in zip(targets, protos)]
        if not any(p["parts"] for p in prototypes):
            return  # nothing of it renders
        # The instancer's own place at the times its instances were read (once, or at every
        # sample, `times`), and its visibility at the masks'.
        caches = [self.held_xforms] if times == [_HELD] else self.xform_caches
        world = [np.asarray(c.GetLocalToWorldTransform(prim)) for c in caches]
        transforms = _anim([np.ascontiguousarray(x @ w).astype("<f8").tobytes()
                            for x, w in zip(xforms, world)])
        shown = []
        for t, mask in zip(mask_times, masks):
            vis = UsdGeom.Imageable(prim).ComputeVisibility(Usd.TimeCode(t)) != UsdGeom.Tokens.invisible
            shown.append((mask & vis).astype(np.uint8).tobytes())
        self.instancers.append({
            "path": path, "prototypes": prototypes, "proto_indices": _u32(proto_idx),
            "transforms": transforms, "visible": _anim(shown), "instance_paths": [],
            "instance_materials": b"",
        })

    def add_native_instance(self, prim, xform_varying, vis_varying):
        visible = self.visible_at(prim, vis_varying)
        if not _ever(_anim(visible)):
            self.invisible += 1  # never renders: not stored
            return
        proto = prim.GetPrototype()
        key = str(proto.GetPath())
        parts = self.prototype_parts(proto, proto, prim.GetPath())
        group = self.native_groups.get(key)
        if group is None:
            group = {"path": key, "prototypes": [{"path": key, "parts": parts}],
                     "xforms": [], "visible": [], "paths": [], "materials": []}
            self.native_groups[key] = group
            self.native_order.append(key)
        group["paths"].append(str(prim.GetPath()))
        caches = self.xform_caches if xform_varying else [self.held_xforms]
        group["xforms"].append([np.asarray(c.GetLocalToWorldTransform(prim)) for c in caches])
        group["visible"].append(visible)
        group["materials"].append(self.bound_material(prim))

    def finish_native_groups(self):
        def per_sample(rows, dtype):
            """Per-instance rows (one value, or one per sample) -> one array per sample."""
            ns = len(self.samples) if any(len(r) > 1 for r in rows) else 1
            return _anim([np.array([r[min(s, len(r) - 1)] for r in rows], dtype=dtype).tobytes()
                          for s in range(ns)])

        for key in self.native_order:
            g = self.native_groups[key]
            if not g["prototypes"][0]["parts"]:
                continue  # every prim of the prototype pruned or invisible: nothing renders
            n = len(g["paths"])
            mats = g["materials"]
            self.instancers.append({
                "path": key, "prototypes": g["prototypes"], "proto_indices": _u32(np.zeros(n)),
                "transforms": per_sample(g["xforms"], "<f8"),
                "visible": per_sample(g["visible"], np.uint8),
                "instance_paths": g["paths"],
                "instance_materials": b"" if all(m is None for m in mats)
                else _i32([-1 if m is None else m for m in mats]),
            })

    # -----------------------------------------------------------------------------------------
    # Meshes

    def add_mesh(self, prim, name=None):
        path = str(prim.GetPath())
        cached = self.mesh_ids.get(path)
        if cached is not None:
            return cached
        if prim.IsA(UsdGeom.Mesh):
            mesh = self.read_mesh(prim)
        else:
            mesh = self.read_implicit(prim)
        if mesh is None:
            return None
        if name is not None:
            mesh["path"] = name
        mesh_id = len(self.meshes)
        self.meshes.append(mesh)
        self.mesh_ids[path] = mesh_id
        return mesh_id

    def read_mesh(self, prim):
        path = str(prim.GetPath())
        mesh = UsdGeom.Mesh(prim)
        t0 = Usd.TimeCode(_HELD)
        counts = np.asarray(mesh.GetFaceVertexCountsAttr().Get(t0) or [], dtype=np.int64)
        indices = np.asarray(mesh.GetFaceVertexIndicesAttr().Get(t0) or [], dtype=np.int64)
        if self.varies(mesh.GetFaceVertexIndicesAttr()) or \
                self.varies(mesh.GetFaceVertexCountsAttr()):
            self.warnings.append(f"{path}: time-varying topology: its first authored value is used")
        points_attr = mesh.GetPointsAttr()
        times = self.times(self.varies(points_attr))
        points = [np.asarray(points_attr.Get(Usd.TimeCode(t)) or [], dtype="<f4").reshape(-1, 3)
                  for t in times]
        n_points = len(points[0])
        if any(len(p) != n_points for p in points):
            raise FlattenError(f"{path}: the number of points changes over time "
                               "(topology-changing meshes are not supported)")
        for p, t in zip(points, times):
            if not np.isfinite(p).all():
                bad = int(np.argwhere(~np.isfinite(p).all(axis=1))[0][0])
                raise FlattenError(f"{path}: points[{bad}] is {p[bad].tolist()} at {_when(t)}: "
                                   "NaN or infinite points are not allowed")
        if counts.sum() != len(indices):
            raise FlattenError(f"{path}: faceVertexCounts sum to {int(counts.sum())}, but there "
                               f"are {len(indices)} faceVertexIndices")
        if len(indices) and (indices.min() < 0 or indices.max() >= n_points):
            raise FlattenError(f"{path}: faceVertexIndices refer to point {int(indices.max())}, but "
                               f"the mesh has {n_points} points")
        # Fan triangulation, vectorised over all faces.
        valid = counts >= 3
        if not valid.all():
            self.warnings.append(f"{path}: {int((~valid).sum())} face(s) with fewer than 3 "
                                 "vertices skipped")
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64) if len(counts) else counts
        ntri = np.where(valid, counts - 2, 0)
        total = int(ntri.sum())
        tri_face = np.repeat(np.arange(len(counts)), ntri)
        tri_start = np.concatenate([[0], np.cumsum(ntri)[:-1]]) if len(ntri) else ntri
        local = np.arange(total) - np.repeat(tri_start, ntri)
        c0 = starts[tri_face]
        c1 = c0 + local + 1
        c2 = c0 + local + 2
        if mesh.GetOrientationAttr().Get() == UsdGeom.Tokens.leftHanded:
            c1, c2 = c2, c1
        corners = np.stack([c0, c1, c2], axis=1)
        tris = indices[corners]
        all_triangles = bool((counts == 3).all())
        ctx = {"n_points": n_points, "faces": len(counts), "corners": corners, "path": path}

        normals = None
        pv_api = UsdGeom.PrimvarsAPI(prim)
        npv = pv_api.GetPrimvar("normals")
        if npv and npv.HasAuthoredValue():
            normals = self.read_primvar(npv, ctx, 3)
        elif mesh.GetNormalsAttr().HasAuthoredValue():
            normals = self.read_attr_primvar(mesh.GetNormalsAttr(), mesh.GetNormalsInterpolation(), ctx, 3)
        st = None
        st_pv = pv_api.GetPrimvar("st")
        if not (st_pv and st_pv.HasAuthoredValue()):
            st_pv = next((p for p in pv_api.GetPrimvarsWithAuthoredValues()
                          if p.GetTypeName().role == Sdf.ValueRoleNames.TextureCoordinate), None)
        if st_pv:
            st = self.read_primvar(st_pv, ctx, 2)
        dc = pv_api.GetPrimvar("displayColor")
        display_color = self.read_primvar(dc, ctx, 3) if dc and dc.HasAuthoredValue() else None

        tri_materials = b""
        subsets = UsdShade.MaterialBindingAPI(prim).GetMaterialBindSubsets()
        if subsets:
            face_mat = np.full(len(counts), -1, dtype=np.int64)
            for subset in subsets:
                mat = self.bound_material(subset.GetPrim())
                if mat is None:
                    continue
                if self.varies(subset.GetIndicesAttr()):
                    self.warnings.append(f"{subset.GetPath()}: time-varying GeomSubset indices: "
                                         "their first authored value is used")
                ids = np.asarray(subset.GetIndicesAttr().Get(t0) or [], dtype=np.int64)
                ids = ids[(ids >= 0) & (ids < len(counts))]
                face_mat[ids] = mat
            if (face_mat >= 0).any():
                tri_materials = _i32(face_mat[tri_face])

        scheme = mesh.GetSubdivisionSchemeAttr().Get()
        subdivided = scheme is not None and scheme != UsdGeom.Tokens.none
        if subdivided:
            self.subdivided.append(path)
        return {
            "path": path, "triangles": _u32(tris),
            "triangle_faces": b"" if all_triangles else _u32(tri_face),
            "points": _anim([_f32(p) for p in points]),
            "normals": normals, "st": st, "display_color": display_color,
            "triangle_materials": tri_materials,
            "double_sided": bool(mesh.GetDoubleSidedAttr().Get()), "subdivided": subdivided,
        }

    def _expand(self, values, interp, ctx, width):
        n = len(values)
        if interp == UsdGeom.Tokens.constant:
            expected, kind = 1, "constant"
        elif interp == UsdGeom.Tokens.uniform:
            expected, kind = ctx["faces"], "uniform"
        elif interp in (UsdGeom.Tokens.vertex, UsdGeom.Tokens.varying):
            expected, kind = ctx["n_points"], "vertex"
        elif interp == UsdGeom.Tokens.faceVarying:
            expected, kind = int(ctx["corners"].max()) + 1 if len(ctx["corners"]) else 0, "faceVarying"
        else:
            return None, None
        if kind == "faceVarying":
            if n < expected:
                return None, None
            values = values[ctx["corners"].reshape(-1)]
        elif n != expected and not (kind == "constant" and n >= 1):
            return None, None
        if kind == "constant":
            values = values[:1]
        return values.reshape(-1, width), kind

    def read_attr_primvar(self, attr, interp, ctx, width):
        """A plain attribute with an interpolation (UsdGeomMesh `normals`)."""
        return self._read_values(lambda t: attr.Get(t), self.varies(attr), interp,
                                 ctx, width, attr.GetName())

    def read_primvar(self, pv, ctx, width):
        """A primvar, de-indexed by `ComputeFlattened`."""
        return self._read_values(lambda t: pv.ComputeFlattened(t), self.primvar_varies(pv),
                                 pv.GetInterpolation(), ctx, width, pv.GetPrimvarName())

    def _read_values(self, read, varying, interp, ctx, width, name):
        times = self.times(varying)
        out, kind = [], None
        for t in times:
            raw = read(Usd.TimeCode(t))
            raw = np.asarray(raw if raw is not None else [], dtype="<f4")
            if raw.size % width:
                self.dropped_primvars.append(f"{ctx['path']}.{name} ({raw.size} floats)")
                return None
            raw = raw.reshape(-1, width)
            vals, kind = self._expand(raw, interp, ctx, width)
            if vals is None:
                self.dropped_primvars.append(f"{ctx['path']}.{name} ({len(raw)} values, {interp})")
                return None
            if not np.isfinite(vals).all():
                vals = np.nan_to_num(vals, nan=0.0, posinf=0.0, neginf=0.0)
            out.append(_f32(vals))
        return {"interpolation": kind, "values": _anim(out)}

    # -----------------------------------------------------------------------------------------
    # Implicit gprims

    def read_implicit(self, prim):
        path = str(prim.GetPath())
        attrs = [a for a in prim.GetAttributes()
                 if a.GetName() in ("radius", "size", "height", "axis", "width", "length",
                                    "radiusTop", "radiusBottom")]
        times = self.times(any(self.varies(a) for a in attrs))
        pts_list, normals_list, tris = [], [], None
        for t in times:
            params = {a.GetName(): a.Get(Usd.TimeCode(t)) for a in attrs}
            pts, tris, normals = tessellate(prim.GetTypeName(), params)
            if not np.isfinite(pts).all():
                raise FlattenError(f"{path}: its size parameters are not finite at {_when(t)}")
            pts_list.append(_f32(pts))
            if normals is not None:
                normals_list.append(_f32(normals))
        # The true surface's normals, per point: curved implicit surfaces shade smooth.
        normals = ({"interpolation": "vertex", "values": _anim(normals_list)}
                   if normals_list else None)
        gprim = UsdGeom.Gprim(prim)
        dc = UsdGeom.PrimvarsAPI(prim).GetPrimvar("displayColor")
        display_color = None
        if dc and dc.HasAuthoredValue():
            # One colour (constant), at each time it is read (`times`), as a mesh's primvars.
            colours = []
            for t in self.times(self.primvar_varies(dc)):
                vals = np.asarray(dc.ComputeFlattened(Usd.TimeCode(t)) or [], dtype="<f4")
                colours.append(vals.reshape(-1, 3)[:1])
            if all(len(c) for c in colours):
                display_color = {"interpolation": "constant",
                                 "values": _anim([_f32(c) for c in colours])}
        return {
            "path": path, "triangles": _u32(tris), "triangle_faces": b"",
            "points": _anim(pts_list), "normals": normals, "st": None,
            "display_color": display_color, "triangle_materials": b"",
            "double_sided": bool(gprim.GetDoubleSidedAttr().Get()), "subdivided": False,
        }

    # -----------------------------------------------------------------------------------------
    # Materials

    def bound_material(self, prim):
        mat, _rel = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
        if not mat:
            return None
        key = str(mat.GetPath())
        if key in self.material_ids:
            return self.material_ids[key]
        desc = self.read_material(mat)
        mid = len(self.materials)
        self.materials.append(desc)
        self.material_ids[key] = mid
        return mid

    def read_material(self, mat):
        path = str(mat.GetPath())
        out = {"path": path, "inputs": {}, "use_specular_workflow": False, "ior": 1.5,
               "opacity_threshold": 0.0, "normal": None, "embedded_textures": {}}
        shader = mat.ComputeSurfaceSource()[0]
        # Render contexts one at a time: usd-core 26 takes a single token here, not a list.
        for context in ("reel", "glslfx"):
            if not shader:
                shader = mat.ComputeSurfaceSource(context)[0]
        shader_id = shader.GetIdAttr().Get() if shader else None
        if shader_id != "UsdPreviewSurface":
            self.warnings.append(f"{path}: surface shader is {shader_id or 'missing'}, not "
                                 "UsdPreviewSurface; UsdPreviewSurface defaults used")
            return out
        for name, width in (("diffuseColor", 3), ("emissiveColor", 3), ("specularColor", 3),
                            ("metallic", 1), ("roughness", 1), ("clearcoat", 1),
                            ("clearcoatRoughness", 1), ("opacity", 1)):
            inp = shader.GetInput(name)
            if inp:
                v = self.read_input(inp, width, path)
                if v is not None:
                    out["inputs"][name] = v
        for name, key, kind in (("useSpecularWorkflow", "use_specular_workflow", bool),
                                ("ior", "ior", float),
                                ("opacityThreshold", "opacity_threshold", float)):
            inp = shader.GetInput(name)
            v = self.read_input(inp, 1, path) if inp else None
            if v is not None and v[0] == "const":
                out[key] = kind(v[1][0])
        inp = shader.GetInput("normal")
        if inp:
            v = self.read_input(inp, 3, path)
            if v is not None and v[0] == "tex":
                out["normal"] = v[1]
        # Bytes of the textures only the resolver can read travel with the material, by path.
        textures = [v[1] for v in out["inputs"].values() if v[0] == "tex"] + (
            [out["normal"]] if out["normal"] else [])
        for t in textures:
            data = t.pop("data", None)
            if data is not None:
                out["embedded_textures"][t["file"]] = data
        return out

    def material_value(self, attr, mat_path):
        """A shading attribute's value. Materials are not animated in Reel: read once (`_HELD`:
        its first authored sample, in every run), with a warning when the attribute is
        animated."""
        if self.varies(attr):
            self.warnings.append(f"{mat_path}: {attr.GetPath()} is animated; materials are not "
                                 "animated in Reel, so its first authored value is used")
        return attr.Get(Usd.TimeCode(_HELD))

    def read_input(self, inp, width, mat_path):
        attrs = UsdShade.Utils.GetValueProducingAttributes(inp)
        if not attrs:
            return None
        attr = attrs[0]
        if UsdShade.Utils.GetBaseNameAndType(attr.GetName())[1] == UsdShade.AttributeType.Output:
            src = UsdShade.Shader(attr.GetPrim())
            src_id = src.GetIdAttr().Get()
            if src_id == "UsdUVTexture":
                return ("tex", self.read_texture(src, attr.GetBaseName(), mat_path))
            if src_id and str(src_id).startswith("UsdPrimvarReader"):
                var = src.GetInput("varname")
                var = self.material_value(var.GetAttr(), mat_path) if var else None
                varname = str(var) if var is not None else ""
                fb = src.GetInput("fallback")
                fallback = _vec(self.material_value(fb.GetAttr(), mat_path) if fb else None, width)
                return ("primvar", varname, fallback)
            self.warnings.append(f"{mat_path}.{inp.GetBaseName()}: connected to {src_id}, which "
                                 "Reel does not evaluate; its value is ignored")
            return None
        value = self.material_value(attr, mat_path)
        if value is None:
            return None
        return ("const", _vec(value, width))

    def read_texture(self, tex, output, mat_path):
        def get(name, default):
            i = tex.GetInput(name)
            if not i:
                return default
            vals = UsdShade.Utils.GetValueProducingAttributes(i)
            v = self.material_value(vals[0], mat_path) if vals else None
            return default if v is None else v
        asset = get("file", None)
        resolved = ""
        data = None
        if asset is not None:
            resolved = asset.resolvedPath or ""
            if not resolved:
                self.warnings.append(f"{mat_path}: texture {asset.path} not found; its fallback "
                                     "value is used")
            elif not os.path.isfile(resolved):
                data = self.read_asset(resolved, mat_path)
        st_name = "st"
        st_in = tex.GetInput("st")
        if st_in:
            attrs = UsdShade.Utils.GetValueProducingAttributes(st_in)
            if attrs and UsdShade.Utils.GetBaseNameAndType(attrs[0].GetName())[1] == UsdShade.AttributeType.Output:
                reader = UsdShade.Shader(attrs[0].GetPrim())
                var = reader.GetInput("varname")
                if var:
                    vv = UsdShade.Utils.GetValueProducingAttributes(var)
                    name = self.material_value(vv[0], mat_path) if vv else None
                    if name:
                        st_name = str(name)
        return {
            "file": resolved, "channel": output,
            "wrap_s": str(get("wrapS", "useMetadata")), "wrap_t": str(get("wrapT", "useMetadata")),
            "scale": _vec(get("scale", (1, 1, 1, 1)), 4), "bias": _vec(get("bias", (0, 0, 0, 0)), 4),
            "fallback": _vec(get("fallback", (0, 0, 0, 1)), 4),
            "source_color_space": str(get("sourceColorSpace", "auto")), "st_primvar": st_name,
            "data": data,
        }

    def read_asset(self, resolved, mat_path):
        """The bytes of an asset that is not a plain file (inside a `.usdz` package such as
        `char.usdz[0/albedo.jpg]`, or behind a custom resolver), read through usd-core's Ar
        resolver; None, with a warning, when it cannot be read."""
        if resolved not in self.asset_bytes:
            data = None
            try:
                handle = Ar.GetResolver().OpenAsset(Ar.ResolvedPath(resolved))
                data = handle.GetBuffer() if handle else None
            except Tf.ErrorException:
                data = None
            if data is None:
                self.warnings.append(f"{mat_path}: texture {resolved} could not be read through "
                                     "USD's asset resolver; its fallback value is used")
            self.asset_bytes[resolved] = bytes(data) if data is not None else None
        return self.asset_bytes[resolved]

    # -----------------------------------------------------------------------------------------
    # Lights

    def add_light(self, prim, xform_varying, vis_varying):
        path = str(prim.GetPath())
        type_name = prim.GetTypeName()

        def attr(name):
            for spelling in ("inputs:" + name, name):
                a = prim.GetAttribute(spelling)
                if a and a.HasAuthoredValue():
                    return a
            return prim.GetAttribute("inputs:" + name)

        def get(name, default, t=None):
            # Unsampled values are read once (`_HELD`: the first authored sample), not at USD's
            # default time: a value authored only as time samples has no default, and reading
            # one would give the schema fallback instead of the authored value.
            a = attr(name)
            if not a:
                return default
            v = a.Get(Usd.TimeCode(_HELD if t is None else t))
            return default if v is None else v

        emission_attrs = [attr(n) for n in ("intensity", "exposure", "color", "colorTemperature",
                                            "enableColorTemperature", "diffuse", "specular")]
        varying = any(self.varies(a) for a in emission_attrs)

        def emission_at(t):
            temp = float(get("colorTemperature", 6500.0, t)) if get("enableColorTemperature", False, t) else None
            return (float(get("intensity", 1.0, t)), float(get("exposure", 0.0, t)),
                    _vec(get("color", (1, 1, 1), t), 3), temp,
                    float(get("diffuse", 1.0, t)), float(get("specular", 1.0, t)))

        emissions = [emission_at(t) for t in self.times(varying)]
        # Where it animates, the emission at every authored key over the stage's whole timeline
        # (not only the run's frames): the pass picks the light by its peak and reuses its paths
        # only where it never goes dark, the same in every chunk.
        stamps = sorted({t for a in emission_attrs if a for t in a.GetTimeSamples()}) if varying else []
        emission_keys = [emission_at(t) for t in stamps]
        shape = {"type": type_name}
        if type_name == "RectLight":
            tex = get("texture:file", None)
            shape.update(width=float(get("width", 1.0)), height=float(get("height", 1.0)),
                         texture=(tex.resolvedPath or None) if tex else None)
        elif type_name == "DiskLight":
            shape.update(radius=float(get("radius", 0.5)))
        elif type_name == "SphereLight":
            shape.update(radius=float(get("radius", 0.5)),
                         treat_as_point=bool(get("treatAsPoint", False)))
        elif type_name == "DistantLight":
            shape.update(angle=float(get("angle", 0.53)))
        elif type_name in ("DomeLight", "DomeLight_1"):
            shape["type"] = "DomeLight"
            tex = get("texture:file", None)
            resolved = (tex.resolvedPath or None) if tex else None
            if resolved:
                self.warnings.append(f"{path}: dome textures are not rendered yet; the dome's "
                                     "colour is used")
            shape.update(texture=resolved)
        elif type_name == "CylinderLight":
            shape.update(length=float(get("length", 1.0)), radius=float(get("radius", 0.5)),
                         treat_as_line=bool(get("treatAsLine", False)))
        self.warn_shaping(prim, path, get)
        shape_attrs = [a for a in prim.GetAttributes()
                       if a.GetName().split(":")[-1] in ("width", "height", "radius", "length", "angle")]
        if any(self.varies(a) for a in shape_attrs):
            self.warnings.append(f"{path}: animated light size is not supported; its first "
                                 "authored value is used")
        self.lights.append({
            "path": path, "shape": shape, "transform": self.world_xform(prim, xform_varying),
            "emission": _anim(emissions), "normalize": bool(get("normalize", False)),
            "visible": self.visibility(prim, vis_varying), "emission_keys": emission_keys,
        })

    def warn_shaping(self, prim, path, get):
        """UsdLux ShapingAPI (spot cones, focus, IES profiles) is not rendered: say which parts a
        light authors, since it then lights far more than the artist aimed it at."""
        shaped = []
        cone = get("shaping:cone:angle", 90.0)
        if cone is not None and float(cone) < 90.0:
            shaped.append(f"shaping:cone:angle = {float(cone):g}")
        focus = get("shaping:focus", 0.0)
        if focus is not None and float(focus) != 0.0:
            shaped.append(f"shaping:focus = {float(focus):g}")
        ies = get("shaping:ies:file", None)
        if ies is not None and ies.path:
            shaped.append(f"shaping:ies:file = {ies.path}")
        if shaped:
            self.warnings.append(f"{path}: UsdLux shaping is not rendered yet ({', '.join(shaped)}); "
                                 "the light emits unshaped")

    # -----------------------------------------------------------------------------------------

    def run(self):
        self.open()
        self.survey()
        settings = self.read_settings()
        self.choose_camera(settings)
        self.setup_time(settings)
        if self.has_skel:
            self.bake_skinning()
        # After the bake: skinned prims' transforms come from the session layer.
        self.xform_caches = [UsdGeom.XformCache(t) for t in self.samples]
        self.held_xforms = UsdGeom.XformCache(Usd.TimeCode(_HELD))
        self.traverse()
        self.finish_native_groups()
        self.warn_if_nothing_renders()
        camera = self.read_camera()
        return {
            "source": self.path, "up_axis": self.up_axis, "meters_per_unit": self.mpu,
            "time": self.time, "meshes": self.meshes, "objects": self.objects,
            "instancers": self.instancers, "materials": self.materials, "lights": self.lights,
            "camera": camera, "render": settings, "warnings": self.warnings,
        }

    def bake_skinning(self):
        """Skinned meshes become deforming meshes, posed by pxr's own UsdSkelBakeSkinning at
        every sample time (see `reel_skel`), in the stage's session layer."""
        warnings, self.animated_skins = bake_skinning(self.stage, self.samples, _samples_differ)
        self.warnings.extend(warnings)


def _vec(value, width):
    if value is None:
        return [0.0] * width
    if isinstance(value, (int, float, bool)):
        return [float(value)] * width if width > 1 else [float(value)]
    vals = [float(v) for v in value]
    if len(vals) >= width:
        return vals[:width]
    return vals + [vals[-1] if vals else 0.0] * (width - len(vals))


def flatten(path, options):
    """Flattens the stage at `path`. Raises FlattenError with a user-facing message.

    usd-core's own diagnostics (a missing sublayer prints a line per layer that names it, with
    source file and line numbers) are caught here instead of reaching stderr, and become Reel
    warnings: one line per distinct message, with how often it was said, leaving out what the
    stage's composition errors already say."""
    from pxr import UsdUtils

    delegate = UsdUtils.CoalescingDiagnosticDelegate()
    try:
        result = _Flattener(path, options).run()
    finally:
        diagnostics = delegate.TakeUncoalescedDiagnostics()
        del delegate
    said = result["warnings"]

    def key(text):
        # What a message says without the prim it says it of.
        return re.sub(r"</[^>]*>", "</…>", re.sub(r"^In <[^>]*>: ", "", text))

    known = [key(w) for w in said]
    groups = {}
    for d in diagnostics:
        text = " ".join(str(d.commentary).split())
        # usd-core appends which stage it was building, with a pointer: not for a reader.
        text = re.sub(r"\s*\(instantiating stage on stage @[^@]*@ <0x[0-9a-fA-F]+>\)$", "", text)
        if text:
            first, n = groups.get(key(text), (text, 0))
            groups[key(text)] = (first, n + 1)
    for k, (first, n) in groups.items():
        if any(k in w for w in known):
            continue
        said.append(f"usd-core: {first}" + (f" (and {n - 1} more like it)" if n > 1 else ""))
    return result
