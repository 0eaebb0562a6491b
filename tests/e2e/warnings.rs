//! What Reel cannot render yet is said, naming the prim (UsdLux shaping), and what it renders
//! is not warned about (camera exposure, which scales the image).

use crate::util::reel;

fn shot(camera: &str, light: &str) -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("shot.usda");
    let text = format!(
        "#usda 1.0\n(\n    upAxis = \"Y\"\n    startTimeCode = 1\n    endTimeCode = 2\n)\n\
         def Camera \"Cam\"\n{{\n{camera}\n}}\n\
         def SphereLight \"Spot\" (\n    prepend apiSchemas = [\"ShapingAPI\"]\n)\n{{\n{light}\n}}\n\
         def Sphere \"Ball\"\n{{\n}}\n"
    );
    std::fs::write(&path, text).expect("writing the shot");
    (dir, path)
}

fn warnings(path: &std::path::Path) -> Vec<String> {
    let json = reel(&["inspect".as_ref(), path.as_os_str(), "--json".as_ref()]).json();
    json["warnings"]
        .as_array()
        .expect("warnings")
        .iter()
        .map(|w| w.as_str().expect("a string").to_string())
        .collect()
}

#[test]
fn light_shaping_is_warned_about() {
    let (_dir, path) = shot(
        "    float exposure.timeSamples = { 1: 0, 2: 1 }",
        "    float inputs:shaping:cone:angle = 30\n    float inputs:shaping:focus = 2\n    \
         asset inputs:shaping:ies:file = @profile.ies@",
    );
    let w = warnings(&path);
    let shaping = w
        .iter()
        .find(|w| w.starts_with("/Spot: UsdLux shaping"))
        .unwrap_or_else(|| panic!("no shaping warning in {w:?}"));
    for part in [
        "shaping:cone:angle = 30",
        "shaping:focus = 2",
        "profile.ies",
    ] {
        assert!(shaping.contains(part), "{shaping} lacks {part}");
    }
    // Camera exposure is rendered (not warned about).
    assert!(!w.iter().any(|w| w.contains("exposure")), "{w:?}");
}

#[test]
fn unshaped_lights_and_unexposed_cameras_are_not_warned_about() {
    // The schema's defaults (cone 90°, no focus, no profile, exposure 0) change nothing.
    let (_dir, path) = shot(
        "    float exposure = 0",
        "    float inputs:shaping:cone:angle = 90",
    );
    let w = warnings(&path);
    assert!(
        !w.iter()
            .any(|w| w.contains("shaping") || w.contains("exposure")),
        "{w:?}"
    );
}

#[test]
fn usd_core_diagnostics_become_grouped_warnings() {
    // A missing sublayer and one missing asset referenced from 40 prims: usd-core would print a
    // multi-line diagnostic for each; Reel says each problem once, naming the layer, with a
    // count, and nothing raw reaches stderr.
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("shot.usda");
    let mut text = String::from(
        "#usda 1.0\n(\n    subLayers = [@./missing_layer.usda@]\n)\ndef Camera \"Cam\"\n{\n}\n",
    );
    for i in 0..40 {
        text.push_str(&format!(
            "def Xform \"Rock{i}\" (\n    references = @./rocks.usda@</Rock>\n)\n{{\n}}\n"
        ));
    }
    std::fs::write(&path, text).unwrap();
    let run = reel(&["inspect".as_ref(), path.as_os_str(), "--json".as_ref()]);
    let err = run.stderr();
    assert!(!err.contains("Warning: in"), "raw usd-core output: {err}");
    let w = warnings(&path);
    let sublayer: Vec<&String> = w
        .iter()
        .filter(|w| w.contains("missing_layer.usda"))
        .collect();
    assert_eq!(sublayer.len(), 1, "{w:?}");
    let rocks: Vec<&String> = w.iter().filter(|w| w.contains("rocks.usda")).collect();
    assert_eq!(rocks.len(), 1, "{w:?}");
    assert!(rocks[0].contains("39 more"), "{}", rocks[0]);
    assert!(
        rocks[0].contains("shot.usda"),
        "names the layer: {}",
        rocks[0]
    );
}

#[test]
fn camera_exposure_scales_the_image() {
    // pxr's linear exposure scale: 2^exposure · (ISO/100 · time / f-stop² · responsivity). One
    // stop and a half-second exposure time: twice, then half, the unexposed image.
    let render = |camera: &str| -> f64 {
        let (dir, path) = shot(
            &format!(
                "    double3 xformOp:translate = (0, 0, 4)\n    \
                 uniform token[] xformOpOrder = [\"xformOp:translate\"]\n{camera}"
            ),
            "    float inputs:intensity = 20\n    double3 xformOp:translate = (0, 3, 3)\n    \
             uniform token[] xformOpOrder = [\"xformOp:translate\"]",
        );
        let out = dir.path().join("e.exr");
        reel(&[
            "render".as_ref(),
            path.as_os_str(),
            "-o".as_ref(),
            out.as_os_str(),
            "--frames".as_ref(),
            "1".as_ref(),
            "--res".as_ref(),
            "32".as_ref(),
            "24".as_ref(),
            "--samples".as_ref(),
            "4".as_ref(),
            "--seed".as_ref(),
            "3".as_ref(),
            "--integrator".as_ref(),
            "pt".as_ref(),
        ])
        .success();
        let script = "import sys, numpy as np, OpenEXR\n\
             p = OpenEXR.File(sys.argv[1], separate_channels=True).parts[0]\n\
             print(float(np.mean(p.channels['R'].pixels.astype(np.float64))))";
        crate::util::python_json(&["-c".as_ref(), script.as_ref(), out.as_os_str()])
            .as_f64()
            .unwrap()
    };
    let plain = render("");
    let stop = render("    float exposure = 1");
    let half = render("    float exposure:time = 0.5");
    assert!(plain > 1e-3, "a dark frame: {plain}");
    assert!(
        (stop / plain - 2.0).abs() < 2e-3,
        "one stop: {stop} vs {plain}"
    );
    assert!(
        (half / plain - 0.5).abs() < 2e-3,
        "half the time: {half} vs {plain}"
    );
}

/// An override layer `name` in `dir` over the abc-subdiv-camera asset (sublayered with
/// `offset`, e.g. ` (offset = 100)`), authoring no time range, with a dome light.
fn abc_override(dir: &std::path::Path, name: &str, offset: &str) -> std::path::PathBuf {
    let path = dir.join(name);
    let asset = crate::util::real("abc-subdiv-camera/original.usda");
    std::fs::write(
        &path,
        format!(
            "#usda 1.0\n(\n    subLayers = [@{}@{offset}]\n)\ndef DomeLight \"Sky\"\n{{\n}}\n",
            asset.display()
        ),
    )
    .expect("writing the override");
    path
}

#[test]
fn an_override_layer_without_a_time_range_says_which_range_its_sublayer_has() {
    // USD reads a stage's range from its root layer alone: an override over an animated asset
    // that authors none renders frame 0 only. Said, with the sublayer's range and the flag.
    let dir = tempfile::tempdir().expect("temp dir");
    let path = abc_override(dir.path(), "over.usda", "");
    let w = warnings(&path);
    assert!(
        w.iter()
            .any(|w| w.contains("authors no startTimeCode/endTimeCode")
                && w.contains("only frame 0 is rendered")
                && w.contains("authors 1 to 9: pass --frames 1:9")),
        "{w:?}"
    );
    // The range is given in the root layer's time codes, through the sublayer's offset.
    let shifted = abc_override(dir.path(), "shifted.usda", " (offset = 100)");
    let w = warnings(&shifted);
    assert!(
        w.iter()
            .any(|w| w.contains("authors 101 to 109: pass --frames 101:109")),
        "{w:?}"
    );
    // And through the layers' rates: a sublayer that authors none counts 24 time codes a
    // second (as usd-core reads it), so under a root at 48 its frames 10-20 are 20-40.
    std::fs::write(
        dir.path().join("slow.usda"),
        "#usda 1.0\n(\n    startTimeCode = 10\n    endTimeCode = 20\n)\ndef Sphere \"Ball\"\n{\n}\n",
    )
    .expect("writing the sublayer");
    let fast = dir.path().join("fast.usda");
    std::fs::write(
        &fast,
        "#usda 1.0\n(\n    subLayers = [@./slow.usda@]\n    timeCodesPerSecond = 48\n)\n",
    )
    .expect("writing the root layer");
    let w = warnings(&fast);
    assert!(
        w.iter()
            .any(|w| w.contains("authors 20 to 40: pass --frames 20:40")),
        "{w:?}"
    );
    // A root layer with its own range is not warned about.
    let (_d, ranged) = shot("", "");
    assert!(
        !warnings(&ranged)
            .iter()
            .any(|w| w.contains("startTimeCode")),
        "{:?}",
        warnings(&ranged)
    );
}

#[test]
fn frames_that_show_no_geometry_are_said() {
    // The abc-subdiv-camera asset's own camera is an optics test that looks away from its
    // chart at frame 1 (pxr's frustum holds none of its meshes): the frame is only background,
    // which is said, naming the camera. A camera that sees the shot is not warned about.
    let dir = tempfile::tempdir().expect("temp dir");
    let over = abc_override(dir.path(), "over.usda", "");
    let render = |shot: &std::path::Path, name: &str| {
        let out = dir.path().join(format!("{name}.$F4.exr"));
        let run = reel(&[
            "render".as_ref(),
            shot.as_os_str(),
            "-o".as_ref(),
            out.as_os_str(),
            "--frames".as_ref(),
            "1:2".as_ref(),
            "--res".as_ref(),
            "32".as_ref(),
            "24".as_ref(),
            "-p".as_ref(),
            "1".as_ref(),
        ]);
        run.success();
        run.stderr()
    };
    let err = render(&over, "away");
    assert!(
        err.contains("2 of 2 frame(s) show no geometry (1, 2): camera /World/main_cam sees only"),
        "{err}"
    );
    let err = render(&crate::util::root().join("pipeline/demo/shot.usda"), "demo");
    assert!(!err.contains("show no geometry"), "{err}");
}
