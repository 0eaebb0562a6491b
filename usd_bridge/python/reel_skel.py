"""UsdSkel for Reel: skinned meshes become deforming meshes, posed by pxr's own
`UsdSkelBakeSkinning` at every time Reel samples.

Runs inside the interpreter that the `usd_bridge` crate embeds (registered in `sys.modules` by
the bridge, beside `reel_flatten`). `bake_skinning(stage, samples, varies)` writes into the stage's
session layer, which lives and dies with the stage (the user's files are never touched), and
returns warnings, one line each. Three things are set up there before pxr bakes:

- the session layer's `timeCodesPerSecond` (and `framesPerSecond`) are the stage's: a layer
  without them counts 24 time codes per second, so at 60 tcps its baked samples would be read
  2.5 times later than they were baked;
- instances whose prototype holds skinning are de-instanced (`deinstance_skinned`):
  UsdSkelBakeSkinning cannot bake instances, and refuses the whole stage when one SkelRoot in its
  range is instanced; each agent of a crowd is then skinned with its own pose, and every other
  instance stays instanced;
- the bound animations are sampled at Reel's sample times (`sample_animations`): the bake poses
  meshes only at the animation's own samples and the stage's playback frames, and leaves the rest
  pose at any other time (a one-frame job at a frame without a sample, a sub-frame, a shutter
  sample).
"""

from pxr import Gf, Sdf, Usd, UsdGeom, UsdSkel, UsdUtils


def bake_skinning(stage, samples, varies):
    """Bakes every skinned prim of `stage` at each time of `samples` (sorted) into its session
    layer; returns the warnings and the paths of the skinned prims whose animation varies over
    the stage's timeline (`varies(attr)` of one of its attributes, asked before any is
    resampled): their baked samples cover only `samples`, so whether they deform is read from
    the animation, not from them. usd-core's own diagnostics during the bake become warnings
    instead of raw text on stderr."""
    session = stage.GetSessionLayer()
    session.timeCodesPerSecond = stage.GetTimeCodesPerSecond()
    session.framesPerSecond = stage.GetFramesPerSecond()
    stage.SetEditTarget(session)
    warnings = []
    animated = set()
    delegate = UsdUtils.CoalescingDiagnosticDelegate()
    try:
        deinstance_skinned(stage)
        animated = sample_animations(stage, samples, warnings, varies)
        ok = UsdSkel.BakeSkinning(stage.Traverse(), Gf.Interval(samples[0], samples[-1]))
    finally:
        diagnostics = delegate.TakeUncoalescedDiagnostics()
        del delegate
    warnings.extend(f"UsdSkel: {d.commentary.strip()}" for d in diagnostics)
    if not ok:
        warnings.append("UsdSkel skinning could not be baked; skinned meshes are shown in their "
                        "rest pose")
    return warnings, animated


def deinstance_skinned(stage):
    """Makes every instance whose prototype holds a SkelRoot or skinned prims an ordinary prim
    (`instanceable = false` in the session layer), outermost first, until no instance holds
    skinning. Returns how many were de-instanced."""
    session = stage.GetSessionLayer()
    count = 0
    while True:
        # Prototypes are renumbered when the stage recomposes: a fresh answer each round.
        holds = {}

        def holds_skinning(proto):
            key = proto.GetPath()
            if key not in holds:
                holds[key] = any(
                    p.IsA(UsdSkel.Root) or p.HasAPI(UsdSkel.BindingAPI)
                    or (p.IsInstance() and holds_skinning(p.GetPrototype()))
                    for p in Usd.PrimRange(proto))
            return holds[key]

        found = [p for p in stage.Traverse() if p.IsInstance() and (
            p.IsA(UsdSkel.Root) or holds_skinning(p.GetPrototype()))]
        if not found:
            return count
        with Sdf.ChangeBlock():
            for p in found:
                Sdf.CreatePrimInLayer(session, p.GetPath()).instanceable = False
        count += len(found)


def sample_animations(stage, samples, warnings, varies):
    """Authors each bound SkelAnimation's animated attributes at every time of `samples`, with
    pxr's own interpolated value there (and its authored samples inside the sampled interval, so
    the curve is unchanged). The bake then poses the meshes at exactly those times: between the
    animation's samples its joints are interpolated, not its baked points. Each skeleton's own
    transform is resampled likewise.
    Returns the paths of the skinned prims posed by something that `varies`."""
    cache = UsdSkel.Cache()
    # What poses each skinned prim: its animation's attributes, and the transforms of its
    # skeleton and the skeleton's ancestors below the prim they share with it (the bake poses
    # the prim from the skeleton's place relative to it). Prims by path, with their attributes.
    sources = {}
    animated = set()
    for prim in stage.Traverse():
        if not prim.IsA(UsdSkel.Root):
            continue
        root = UsdSkel.Root(prim)
        cache.Populate(root, Usd.PrimDefaultPredicate)
        for binding in cache.ComputeSkelBindings(root, Usd.PrimDefaultPredicate):
            skel = binding.GetSkeleton().GetPrim()
            query = cache.GetSkelQuery(binding.GetSkeleton())
            anim = query.GetAnimQuery() if query else None
            drivers = []
            if anim and anim.GetPrim():
                sources[anim.GetPrim().GetPath()] = (anim.GetPrim(), anim.GetPrim().GetAttributes())
                drivers += anim.GetPrim().GetAttributes()
            # The skeleton's own transform poses its skins (the bake reads it, not its
            # ancestors': a skin does not follow a time-sampled parent of its skeleton, said).
            ops = [op.GetAttr() for op in UsdGeom.Xformable(skel).GetOrderedXformOps()]
            sources.setdefault(skel.GetPath(), (skel, ops))
            for target in binding.GetSkinningTargets():
                path = target.GetPrim().GetPath()
                shared = skel.GetPath().GetCommonPrefix(path)
                p = skel.GetParent()
                while p and p.GetPath() != shared and p.GetPath().HasPrefix(shared):
                    if p.IsA(UsdGeom.Xformable) and any(
                            op.GetAttr().GetNumTimeSamples() for op in
                            UsdGeom.Xformable(p).GetOrderedXformOps()):
                        warnings.append(
                            f"{path}: its skeleton {skel.GetPath()} sits under {p.GetPath()}, "
                            "whose transform is time-sampled; UsdSkel's bake poses the skin from "
                            "the skeleton's own transform only, so the skin does not follow it")
                        break
                    p = p.GetParent()
                if any(varies(a) for a in drivers + ops):
                    animated.add(path)
    # Read every value first, then write them all through Sdf in one change block (as the bake
    # itself does): a crowd has one animation per agent.
    interval = Gf.Interval(samples[0], samples[-1])
    writes = []
    for path, (prim, attrs) in sources.items():
        if prim.IsInstanceProxy():
            warnings.append(f"{path}: an animation inside an instance cannot be resampled; its "
                            "meshes are skinned at its own samples only")
            continue
        try:
            for attr in attrs:
                if attr.GetNumTimeSamples() == 0:
                    continue
                times = set(attr.GetTimeSamplesInInterval(interval)) | set(samples)
                writes.append((attr, {t: attr.Get(Usd.TimeCode(t)) for t in times}))
        except Exception as e:
            e.add_note(f"while reading prim {path}")
            raise
    session = stage.GetSessionLayer()
    with Sdf.ChangeBlock():
        for attr, values in writes:
            prim_spec = Sdf.CreatePrimInLayer(session, attr.GetPrim().GetPath())
            spec = prim_spec.attributes.get(attr.GetName()) or Sdf.AttributeSpec(
                prim_spec, attr.GetName(), attr.GetTypeName(), attr.GetVariability())
            for t, value in values.items():
                if value is not None:
                    session.SetTimeSample(spec.path, t, value)
    return animated
