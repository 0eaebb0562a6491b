//! What the bridge stores as animated is a property of the stage, not of the frames a run
//! samples: a chunk of a shot in which something holds still (it moves only outside the
//! chunk and its handles) stores it animated, as the whole range does, or the multi-frame
//! pass would reuse it in the chunk and not in the range, and the chunk's pixels would differ.
//! Attributes keyed with one value throughout (as exporters often write them) stay static.

use std::path::{Path, PathBuf};

use renderer::SceneDesc;
use renderer::scene::{Animated, Input, LightShape, Projection};

use crate::util::{flatten_with, real, sample_of};

const STAGE: &str = r#"#usda 1.0
(
    startTimeCode = 1
    endTimeCode = 12
    upAxis = "Y"
    metersPerUnit = 1
)

def Xform "World"
{
    def Camera "Cam"
    {
        double3 xformOp:translate = (0, 0, 10)
        uniform token[] xformOpOrder = ["xformOp:translate"]
    }

    def Cube "Early"
    {
        double3 xformOp:translate.timeSamples = { 1: (0, 0, 0), 3: (1, 0, 0) }
        uniform token[] xformOpOrder = ["xformOp:translate"]
    }

    def Xform "Parent"
    {
        double3 xformOp:translate.timeSamples = { 1: (0, 0, 0), 2: (0, 1, 0) }
        uniform token[] xformOpOrder = ["xformOp:translate"]

        def Cube "Child"
        {
        }
    }

    def Cube "Keyed"
    {
        double3 xformOp:translate.timeSamples = { 1: (2, 0, 0), 6: (2, 0, 0), 12: (2, 0, 0) }
        uniform token[] xformOpOrder = ["xformOp:translate"]
    }

    def Cube "Still" (
        prepend apiSchemas = ["MaterialBindingAPI"]
    )
    {
        double3 xformOp:translate = (3, 0, 0)
        uniform token[] xformOpOrder = ["xformOp:translate"]
        rel material:binding = </World/Looks/Fading>
    }

    def Scope "Looks"
    {
        def Material "Fading"
        {
            token outputs:surface.connect = </World/Looks/Fading/Surface.outputs:surface>

            def Shader "Surface"
            {
                uniform token info:id = "UsdPreviewSurface"
                float inputs:roughness.timeSamples = { 1: 0.2, 3: 0.8 }
                token outputs:surface
            }
        }
    }

    def Mesh "Morph"
    {
        int[] faceVertexCounts = [3]
        int[] faceVertexIndices = [0, 1, 2]
        point3f[] points.timeSamples = {
            1: [(0, 0, 0), (1, 0, 0), (0, 1, 0)],
            2: [(0, 0, 0), (1, 0, 0), (0, 2, 0)],
        }
    }

    def Sphere "Blink"
    {
        token visibility.timeSamples = { 1: "invisible", 2: "inherited" }
    }

    def Mesh "Tinted"
    {
        int[] faceVertexCounts = [3]
        int[] faceVertexIndices = [0, 1, 2]
        point3f[] points = [(0, 0, 1), (1, 0, 1), (0, 1, 1)]
        color3f[] primvars:displayColor.timeSamples = { 1: [(1, 0, 0)], 2: [(0, 1, 0)] }
    }

    def PointInstancer "Crowd"
    {
        rel prototypes = [</World/Crowd/Protos/Box>]
        int[] protoIndices = [0, 0]
        point3f[] positions.timeSamples = {
            1: [(0, 0, -2), (1, 0, -2)],
            2: [(0, 0, -2), (2, 0, -2)],
        }

        def Scope "Protos"
        {
            def Cube "Box"
            {
            }
        }
    }

    def RectLight "Lamp"
    {
        float inputs:intensity.timeSamples = { 1: 5, 2: 10 }
        float inputs:width.timeSamples = { 1: 1, 3: 2 }
    }

    def DomeLight "Sky"
    {
        float inputs:intensity.timeSamples = { 1: 1, 12: 1 }
    }
}
"#;

/// `text` written as `name` in a new temporary folder (removed when the guard drops).
fn stage(name: &str, text: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let shot = dir.path().join(name);
    std::fs::write(&shot, text).unwrap();
    (dir, shot)
}

fn flatten(shot: &Path, frames: &str, handles: &str) -> SceneDesc {
    flatten_with(shot, &["--frames", frames, "--sample-handles", handles]).0
}

/// Whether each thing of the stage is stored animated: (name, animated).
fn animated(desc: &SceneDesc) -> Vec<(String, bool)> {
    let object = |name: &str| {
        desc.objects
            .iter()
            .find(|o| o.path.ends_with(name))
            .unwrap_or_else(|| panic!("no object {name}"))
    };
    let mesh = |name: &str| &desc.meshes[object(name).mesh as usize];
    let light = |name: &str| {
        desc.lights
            .iter()
            .find(|l| l.path.ends_with(name))
            .unwrap_or_else(|| panic!("no light {name}"))
    };
    let crowd = &desc.instancers[0];
    let moving = |a: bool| !a;
    vec![
        (
            "Early".into(),
            moving(object("Early").transform.is_static()),
        ),
        (
            "Child".into(),
            moving(object("Child").transform.is_static()),
        ),
        (
            "Keyed".into(),
            moving(object("Keyed").transform.is_static()),
        ),
        (
            "Still".into(),
            moving(object("Still").transform.is_static()),
        ),
        ("Morph".into(), moving(mesh("Morph").points.is_static())),
        ("Blink".into(), moving(object("Blink").visible.is_static())),
        (
            "Tinted".into(),
            moving(
                mesh("Tinted")
                    .display_color
                    .as_ref()
                    .unwrap()
                    .values
                    .is_static(),
            ),
        ),
        ("Crowd".into(), moving(crowd.transforms.is_static())),
        ("Lamp".into(), moving(light("Lamp").emission.is_static())),
        ("Sky".into(), moving(light("Sky").emission.is_static())),
    ]
}

#[test]
fn what_moves_only_outside_a_chunk_is_stored_animated_in_it() {
    let (_dir, shot) = stage("early.usda", STAGE);
    // Frames 7-10 with two frames of handles sample 5-12: everything that moves has stopped.
    let chunk = flatten(&shot, "7:10", "2");
    let whole = flatten(&shot, "1:12", "0");
    let expected: Vec<(String, bool)> = [
        ("Early", true),
        ("Child", true),
        ("Keyed", false),
        ("Still", false),
        ("Morph", true),
        ("Blink", true),
        ("Tinted", true),
        ("Crowd", true),
        ("Lamp", true),
        ("Sky", false),
    ]
    .into_iter()
    .map(|(n, a)| (n.to_string(), a))
    .collect();
    assert_eq!(animated(&whole), expected, "the whole range");
    assert_eq!(animated(&chunk), expected, "the chunk 7:10 with 2 handles");
    // The chunk's samples hold pxr's values there (the ball rests at x = 1 from frame 3 on),
    // the same as the whole range's at those times.
    let early = |d: &SceneDesc| {
        d.objects
            .iter()
            .find(|o| o.path.ends_with("Early"))
            .unwrap()
            .transform
            .clone()
    };
    let (ours, theirs) = (early(&chunk), early(&whole));
    for t in 5..=12 {
        let t = f64::from(t);
        let a = *ours.at(sample_of(&chunk, t));
        let b = *theirs.at(sample_of(&whole, t));
        assert_eq!(a, b, "Early at frame {t}");
        assert_eq!(a.translation.x, 1.0, "Early at frame {t}");
    }
    assert!(matches!(ours, Animated::Sampled(_)));
    // What Reel does not animate (materials, light sizes) is read once, at its first authored
    // sample, in every run: the chunk's value is the whole range's (both warned about).
    for d in [&chunk, &whole] {
        assert!(
            matches!(d.materials[0].roughness, Input::Constant(r) if r == 0.2),
            "{:?}",
            d.materials[0].roughness
        );
        let lamp = d.lights.iter().find(|l| l.path.ends_with("Lamp")).unwrap();
        assert!(
            matches!(lamp.shape, LightShape::Rect { width, .. } if width == 1.0),
            "{:?}",
            lamp.shape
        );
        // The lamp's emission keys are the stage's (intensity 5 at frame 1, 10 at frame 2),
        // whatever frames the run holds; the sky's, keyed with one value, animates nothing.
        let keys: Vec<f32> = lamp
            .emission_keys
            .iter()
            .flatten()
            .map(|e| e.intensity)
            .collect();
        assert_eq!(keys, [5.0, 10.0]);
        let sky = d.lights.iter().find(|l| l.path.ends_with("Sky")).unwrap();
        assert_eq!(sky.emission_keys.as_deref(), Some(&[][..]));
        for warned in ["inputs:roughness is animated", "animated light size"] {
            assert!(
                d.warnings.iter().any(|w| w.contains(warned)),
                "{:?}",
                d.warnings
            );
        }
    }
}

#[test]
fn a_skinned_mesh_whose_animation_ends_before_a_chunk_is_stored_deforming_in_it() {
    // Pixar's linear-blend-skinning test asset animates over frames 1-30; frames 35-40 (past
    // its last sample, where it holds its pose) still deform, as in a range that covers both.
    let shot = real("skel-bake-reference/lbs.usda");
    let dir = tempfile::tempdir().unwrap();
    let copy = dir.path().join("lbs.usda");
    // An override layer beside the asset (the asset itself is never touched).
    std::fs::write(
        &copy,
        format!("#usda 1.0\n(\n    subLayers = [@{}@]\n)\n", shot.display()),
    )
    .unwrap();
    let chunk = flatten(&copy, "35:40", "0");
    let whole = flatten(&copy, "28:40", "0");
    for desc in [&chunk, &whole] {
        let skinned: Vec<&str> = desc
            .meshes
            .iter()
            .filter(|m| !m.points.is_static())
            .map(|m| m.path.as_str())
            .collect();
        assert!(!skinned.is_empty(), "no deforming mesh in {:?}", desc.time);
        assert_eq!(
            skinned.len(),
            whole
                .meshes
                .iter()
                .filter(|m| !m.points.is_static())
                .count()
        );
    }
}

/// The reviewer's cases: instances moved by velocities alone, a constant keyed at two frames
/// (usd-core interpolates it a last bit off between the keys), a prim hidden over a chunk's
/// frames, GeomSubset indices keyed, a skeleton whose own transform moves; a material with no
/// surface output.
const HARDER: &str = r#"#usda 1.0
(
    startTimeCode = 1
    endTimeCode = 12
    timeCodesPerSecond = 24
    upAxis = "Y"
    metersPerUnit = 1
)

def Xform "World"
{
    def Camera "Cam"
    {
        double3 xformOp:translate = (0, 0, 10)
        uniform token[] xformOpOrder = ["xformOp:translate"]
    }

    def PointInstancer "Drift"
    {
        rel prototypes = [</World/Drift/Protos/Box>]
        int[] protoIndices = [0]
        point3f[] positions.timeSamples = { 1: [(0, 0, -4)], 6: [(0, 0, -4)], 12: [(0, 0, -4)] }
        vector3f[] velocities.timeSamples = { 1: [(24, 0, 0)], 6: [(24, 0, 0)], 12: [(24, 0, 0)] }

        def Scope "Protos"
        {
            def Cube "Box"
            {
            }
        }
    }

    def Cube "Keyed" (
        prepend apiSchemas = ["MaterialBindingAPI"]
    )
    {
        double3 xformOp:translate.timeSamples = { 1: (0.3, 0.6, 0.9), 12: (0.3, 0.6, 0.9) }
        uniform token[] xformOpOrder = ["xformOp:translate"]
        rel material:binding = </World/Looks/Bare>
    }

    def Sphere "Hidden"
    {
        token visibility.timeSamples = { 1: "inherited", 3: "invisible" }
    }

    def Mesh "Split" (
        prepend apiSchemas = ["MaterialBindingAPI"]
    )
    {
        int[] faceVertexCounts = [3, 3]
        int[] faceVertexIndices = [0, 1, 2, 0, 2, 3]
        point3f[] points = [(0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)]

        def GeomSubset "Part" (
            prepend apiSchemas = ["MaterialBindingAPI"]
        )
        {
            uniform token elementType = "face"
            uniform token familyName = "materialBind"
            int[] indices.timeSamples = { 1: [0], 3: [1] }
            rel material:binding = </World/Looks/Red>
        }
    }

    def Scope "Looks"
    {
        def Material "Bare"
        {
        }

        def Material "Red"
        {
            token outputs:surface.connect = </World/Looks/Red/Surface.outputs:surface>

            def Shader "Surface"
            {
                uniform token info:id = "UsdPreviewSurface"
                color3f inputs:diffuseColor = (1, 0, 0)
                token outputs:surface
            }
        }
    }

    def SkelRoot "Rig" (
        prepend apiSchemas = ["SkelBindingAPI"]
    )
    {
        def Skeleton "Skel" (
            prepend apiSchemas = ["SkelBindingAPI"]
        )
        {
            uniform token[] joints = ["a"]
            uniform matrix4d[] bindTransforms = [((1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1))]
            uniform matrix4d[] restTransforms = [((1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1))]
            double3 xformOp:translate.timeSamples = { 1: (0, 0, 0), 3: (0, 2, 0) }
            uniform token[] xformOpOrder = ["xformOp:translate"]
        }

        def Mesh "Skin" (
            prepend apiSchemas = ["SkelBindingAPI"]
        )
        {
            int[] faceVertexCounts = [3]
            int[] faceVertexIndices = [0, 1, 2]
            point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]
            int[] primvars:skel:jointIndices = [0, 0, 0] (
                interpolation = "vertex"
                elementSize = 1
            )
            float[] primvars:skel:jointWeights = [1, 1, 1] (
                interpolation = "vertex"
                elementSize = 1
            )
            matrix4d primvars:skel:geomBindTransform = ((1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1))
            rel skel:skeleton = </World/Rig/Skel>
        }
    }
}
"#;

/// `a` and `b` store the same things the same way (static or sampled), with bit-identical
/// values at every sample time both hold.
fn assert_same<T: PartialEq + std::fmt::Debug>(
    what: &str,
    a: &Animated<T>,
    da: &SceneDesc,
    b: &Animated<T>,
    db: &SceneDesc,
) {
    assert_eq!(
        a.is_static(),
        b.is_static(),
        "{what}: static in one run only"
    );
    for (i, &t) in db.time.samples.iter().enumerate() {
        if let Some(j) = da.time.sample_index(t) {
            assert_eq!(a.at(j), b.at(i), "{what} at time {t}");
        }
    }
}

#[test]
fn a_chunk_stores_what_the_whole_range_stores_at_its_times() {
    let (_dir, shot) = stage("harder.usda", HARDER);
    let chunk = flatten(&shot, "8:10", "2");
    let whole = flatten(&shot, "1:12", "2");
    let paths = |d: &SceneDesc| d.objects.iter().map(|o| o.path.clone()).collect::<Vec<_>>();
    assert_eq!(paths(&chunk), paths(&whole), "objects");
    for (a, b) in whole.objects.iter().zip(&chunk.objects) {
        assert_same(&a.path, &a.transform, &whole, &b.transform, &chunk);
        assert_same(&a.path, &a.visible, &whole, &b.visible, &chunk);
        let (ma, mb) = (
            &whole.meshes[a.mesh as usize],
            &chunk.meshes[b.mesh as usize],
        );
        assert_same(&ma.path, &ma.points, &whole, &mb.points, &chunk);
        assert_eq!(ma.triangle_materials, mb.triangle_materials, "{}", ma.path);
    }
    for (a, b) in whole.instancers.iter().zip(&chunk.instancers) {
        assert_same(&a.path, &a.transforms, &whole, &b.transforms, &chunk);
    }
    // And what each run holds is what moves: the drifting instance, the skin, the hidden
    // sphere's visibility; the constant keyed twice does not.
    let object = |name: &str| {
        chunk
            .objects
            .iter()
            .find(|o| o.path.ends_with(name))
            .unwrap()
    };
    assert!(!chunk.instancers[0].transforms.is_static(), "Drift");
    assert!(
        !chunk.meshes[object("Skin").mesh as usize]
            .points
            .is_static(),
        "Skin"
    );
    assert!(!object("Hidden").visible.is_static(), "Hidden");
    assert!(object("Keyed").transform.is_static(), "Keyed");
    let keyed = object("Keyed").transform.at(0).translation;
    assert_eq!(
        keyed.to_array(),
        [0.3, 0.6, 0.9],
        "Keyed holds its authored value"
    );
    // A material without a surface output is warned about, not a failure.
    assert!(
        chunk
            .warnings
            .iter()
            .any(|w| w.contains("/World/Looks/Bare: surface shader is missing")),
        "{:?}",
        chunk.warnings
    );
}

#[test]
fn a_camera_keyed_with_one_pose_at_both_ends_is_stored_once() {
    // usd-core interpolates between two equal keys a last bit off from frame to frame; the
    // bridge reads a stretch where every attribute holds at one time, so a locked-off camera
    // keyed at frames 1 and 24 (as exporters write them) is one pose, not 24 that differ in
    // the last bit.
    let (_dir, shot) = stage(
        "locked.usda",
        r#"#usda 1.0
(
    startTimeCode = 1
    endTimeCode = 24
    upAxis = "Y"
    metersPerUnit = 1
)
def Camera "Cam"
{
    double3 xformOp:translate.timeSamples = { 1: (0.3, 0.6, 5.1), 24: (0.3, 0.6, 5.1) }
    float3 xformOp:rotateXYZ.timeSamples = { 1: (-3.3, 7.7, 0.1), 24: (-3.3, 7.7, 0.1) }
    uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateXYZ"]
    float focalLength.timeSamples = { 1: 35.3, 24: 35.3 }
}
def Sphere "Ball"
{
}
"#,
    );
    let desc = flatten(&shot, "1:24", "0");
    let camera = desc.camera.as_ref().unwrap();
    assert!(camera.transform.is_static(), "{:?}", camera.transform);
    assert!(camera.lens.is_static());
}

#[test]
fn a_camera_moves_with_every_ancestor_and_with_a_spline() {
    // From the second review: a Scope between the camera and an animated Xform composes
    // nothing but must not stop the held reading's walk up the ancestors; a spline-animated
    // lens has no two time samples to compare, so the camera is read at every time.
    let (_dir, shot) = stage(
        "scoped.usda",
        r#"#usda 1.0
(
    startTimeCode = 1
    endTimeCode = 10
    metersPerUnit = 1
)
def Xform "World"
{
    double3 xformOp:translate.timeSamples = { 1: (0, 0, 0), 10: (9, 0, 0) }
    uniform token[] xformOpOrder = ["xformOp:translate"]
    def Scope "Cams"
    {
        def Camera "cam"
        {
            double3 xformOp:translate.timeSamples = { 1: (0, 0, 5), 10: (0, 0, 5) }
            uniform token[] xformOpOrder = ["xformOp:translate"]
            float focalLength.spline = {
                1: 20,
                10: 80,
            }
        }
    }
    def Sphere "s"
    {
    }
}
"#,
    );
    let desc = flatten(&shot, "1:10", "0");
    let camera = desc.camera.as_ref().unwrap();
    let x = |t: f64| camera.transform.at(sample_of(&desc, t)).translation.x;
    for (t, want) in [(1.0, 0.0), (5.0, 4.0), (10.0, 9.0)] {
        assert!((x(t) - want).abs() < 1e-9, "x at {t}: {}", x(t));
    }
    let focal = |t: f64| camera.lens.at(sample_of(&desc, t)).focal_length_mm;
    assert!(focal(10.0) > focal(1.0), "{} {}", focal(1.0), focal(10.0));
}

#[test]
fn a_skin_under_a_moving_parent_of_its_skeleton_is_warned_about() {
    // UsdSkel's bake poses a skin from its skeleton's own transform, not its ancestors': said.
    let (_dir, shot) = stage(
        "parent.usda",
        r#"#usda 1.0
(
    startTimeCode = 1
    endTimeCode = 10
)
def SkelRoot "R" (
    prepend apiSchemas = ["SkelBindingAPI"]
)
{
    rel skel:skeleton = </R/S/skel>
    def Xform "S"
    {
        double3 xformOp:translate.timeSamples = { 1: (0, 0, 0), 3: (2, 0, 0) }
        uniform token[] xformOpOrder = ["xformOp:translate"]
        def Skeleton "skel" (
            prepend apiSchemas = ["SkelBindingAPI"]
        )
        {
            uniform token[] joints = ["a"]
            uniform matrix4d[] bindTransforms = [((1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1))]
            uniform matrix4d[] restTransforms = [((1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1))]
        }
    }
    def Xform "G"
    {
        def Mesh "m" (
            prepend apiSchemas = ["SkelBindingAPI"]
        )
        {
            int[] faceVertexCounts = [3]
            int[] faceVertexIndices = [0, 1, 2]
            point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]
            int[] primvars:skel:jointIndices = [0, 0, 0] (
                interpolation = "vertex"
                elementSize = 1
            )
            float[] primvars:skel:jointWeights = [1, 1, 1] (
                interpolation = "vertex"
                elementSize = 1
            )
            matrix4d primvars:skel:geomBindTransform = ((1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1))
        }
    }
}
def Camera "cam"
{
    double3 xformOp:translate = (0, 0, 5)
    uniform token[] xformOpOrder = ["xformOp:translate"]
}
"#,
    );
    let desc = flatten(&shot, "1:10", "0");
    assert!(
        desc.warnings
            .iter()
            .any(|w| w.contains("/R/G/m: its skeleton /R/S/skel sits under /R/S")),
        "{:?}",
        desc.warnings
    );
}

#[test]
fn a_single_frame_reads_what_varies_at_its_own_time() {
    // A run of one sample stores everything once, and what varies must be read at that
    // sample, not at the first authored one: a PointInstancer under a parent that moves from
    // x = 0 at frame 1 to 9 at frame 10 sits at 4 at frame 5 (and is hidden at 10 by its
    // invisibleIds), as a cube under the same parent does.
    let (_dir, shot) = stage(
        "one.usda",
        r#"#usda 1.0
(
    startTimeCode = 1
    endTimeCode = 10
    metersPerUnit = 1
)
def Xform "P"
{
    double3 xformOp:translate.timeSamples = { 1: (0, 0, 0), 10: (9, 0, 0) }
    uniform token[] xformOpOrder = ["xformOp:translate"]
    def PointInstancer "PI"
    {
        rel prototypes = [</P/PI/Protos/Box>]
        int[] protoIndices = [0]
        point3f[] positions = [(0, 0, 0)]
        int64[] invisibleIds.timeSamples = { 1: [], 10: [0] }
        def Scope "Protos"
        {
            def Cube "Box"
            {
            }
        }
    }
    def Cube "Plain"
    {
    }
}
def Camera "Cam"
{
    double3 xformOp:translate = (0, 0, 20)
    uniform token[] xformOpOrder = ["xformOp:translate"]
}
"#,
    );
    for (frame, x, shown) in [("5", 4.0, true), ("10", 9.0, false)] {
        let desc = flatten(&shot, frame, "0");
        let pi = &desc.instancers[0];
        assert!(pi.transforms.is_static(), "one sample: stored once");
        let placed = pi.transforms.at(0)[0].translation.x;
        assert!(
            (placed - x).abs() < 1e-9,
            "frame {frame}: instance at {placed}"
        );
        assert_eq!(pi.visible.at(0)[0], shown, "frame {frame}");
        let plain = desc
            .objects
            .iter()
            .find(|o| o.path.ends_with("Plain"))
            .unwrap();
        assert!((plain.transform.at(0).translation.x - x).abs() < 1e-9);
    }
}

#[test]
fn values_authored_only_as_time_samples_are_read() {
    // From a review: an implicit prim's displayColor, the camera's projection and its shutter
    // were read at USD's default time, where a value authored only as time samples has none
    // (exporters often write constants as one time sample). pxr's values at frame 5: the ball
    // green; the other ball's red-to-blue keys at 1 and 10 at 4/9 of the way; orthographic; a
    // shutter of -0.25 to 0.25 (so the frame's shutter is sampled).
    let (_dir, shot) = stage(
        "sampled.usda",
        r#"#usda 1.0
(
    startTimeCode = 1
    endTimeCode = 10
)
def Sphere "Ball"
{
    color3f[] primvars:displayColor.timeSamples = { 1: [(0, 1, 0)] }
}
def Sphere "Ball2"
{
    color3f[] primvars:displayColor = [(1, 1, 1)]
    color3f[] primvars:displayColor.timeSamples = { 1: [(1, 0, 0)], 10: [(0, 0, 1)] }
}
def Camera "Cam"
{
    token projection.timeSamples = { 1: "orthographic" }
    double shutter:open.timeSamples = { 1: -0.25 }
    double shutter:close.timeSamples = { 1: 0.25 }
}
"#,
    );
    let desc = flatten(&shot, "5", "0");
    let colour = |name: &str| {
        let object = desc
            .objects
            .iter()
            .find(|o| o.path.ends_with(name))
            .unwrap();
        let mesh = &desc.meshes[object.mesh as usize];
        let values = &mesh.display_color.as_ref().expect("a displayColor").values;
        values.at(sample_of(&desc, 5.0))[0]
    };
    assert_eq!(colour("Ball"), [0.0, 1.0, 0.0]);
    let [r, g, b] = colour("Ball2");
    assert!((r - 5.0 / 9.0).abs() < 1e-6 && g == 0.0 && (b - 4.0 / 9.0).abs() < 1e-6);
    let camera = desc.camera.as_ref().unwrap();
    assert_eq!(camera.projection, Projection::Orthographic);
    assert_eq!(camera.shutter, [-0.25, 0.25]);
    assert!(desc.time.samples.len() > 1, "{:?}", desc.time.samples);
}
