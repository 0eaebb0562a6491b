//! Production-style USD that broke Reel (issue 9), one repro shot each, written by
//! `fixtures/real_shots_fixtures.py` with pxr's own answers beside it: prototypes holding
//! excluded prims and nested instances, UsdSkel at other timeCodesPerSecond and between the
//! animation's samples, instanced SkelRoots, shots whose purposes hide every gprim, and a texture
//! that exists only inside a `.usdz` package.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use glam::{DAffine3, DVec3};
use renderer::SceneDesc;

use crate::util::{python, python_json, reel, root, run_python};

/// The shots, written once per test process.
fn shots() -> &'static Path {
    static DIR: OnceLock<tempfile::TempDir> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = tempfile::tempdir().expect("temp dir");
        run_python("real_shots_fixtures.py", &[dir.path()]);
        dir
    })
    .path()
}

fn shot(name: &str) -> PathBuf {
    shots().join(format!("{name}.usda"))
}

fn expected(name: &str) -> serde_json::Value {
    let path = shots().join(format!("{name}.expected.json"));
    serde_json::from_str(&std::fs::read_to_string(&path).expect("expected JSON")).unwrap()
}

/// `reel flatten SHOT --frames FRAMES`, loaded back; also returns reel's stderr.
fn flatten(shot: &Path, frames: &str) -> (SceneDesc, String) {
    crate::util::flatten_with(shot, &["--frames", frames])
}

/// The key pxr's answers use for time `t` (Python's `f"{t:g}"`).
fn key(t: f64) -> String {
    format!("{t}")
}

fn aligned_box(points: &[[f32; 3]], m: &DAffine3) -> [f64; 6] {
    let mut b = [
        f64::INFINITY,
        f64::INFINITY,
        f64::INFINITY,
        -f64::INFINITY,
        -f64::INFINITY,
        -f64::INFINITY,
    ];
    for p in points {
        let w = m.transform_point3(DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64));
        for k in 0..3 {
            b[k] = b[k].min(w[k]);
            b[k + 3] = b[k + 3].max(w[k]);
        }
    }
    b
}

/// Every visible placement of every mesh at sample `s`, as world boxes, sorted.
fn world_boxes(scene: &SceneDesc, s: usize) -> Vec<[f64; 6]> {
    let mut boxes = Vec::new();
    for o in &scene.objects {
        if *o.visible.at(s) {
            let pts = scene.meshes[o.mesh as usize].points.at(s);
            boxes.push(aligned_box(pts, o.transform.at(s)));
        }
    }
    for inst in &scene.instancers {
        for (i, &p) in inst.proto_indices.iter().enumerate() {
            if !inst.visible.at(s)[i] {
                continue;
            }
            for part in &inst.prototypes[p as usize].parts {
                if *part.visible.at(s) {
                    let pts = scene.meshes[part.mesh as usize].points.at(s);
                    let m = inst.transforms.at(s)[i] * *part.transform.at(s);
                    boxes.push(aligned_box(pts, &m));
                }
            }
        }
    }
    boxes.sort_by(|a, b| a.partial_cmp(b).unwrap());
    boxes
}

/// World points of the object at `path` at sample `s`.
fn object_points(scene: &SceneDesc, path: &str, s: usize) -> Vec<DVec3> {
    let obj = scene
        .objects
        .iter()
        .find(|o| o.path == path)
        .unwrap_or_else(|| {
            let paths: Vec<_> = scene.objects.iter().map(|o| &o.path).collect();
            panic!("{path} was not flattened as an object (objects: {paths:?})")
        });
    let m = obj.transform.at(s);
    scene.meshes[obj.mesh as usize]
        .points
        .at(s)
        .iter()
        .map(|p| m.transform_point3(DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)))
        .collect()
}

/// The largest distance between Reel's skinned points and pxr's, over `paths` and every sample
/// time of `scene` (`answers`: pxr's `{path: {time: points}}`).
fn worst_skinning_error(
    scene: &SceneDesc,
    answers: &serde_json::Value,
    paths: &[&str],
    what: &str,
) -> f64 {
    let mut worst: f64 = 0.0;
    for path in paths {
        for (s, &t) in scene.time.samples.iter().enumerate() {
            let want: Vec<[f64; 3]> = serde_json::from_value(answers[*path][key(t)].clone())
                .unwrap_or_else(|_| panic!("pxr's answer has no {path} at time {t}"));
            let got = object_points(scene, path, s);
            assert_eq!(got.len(), want.len(), "{path}: point count");
            for (g, w) in got.iter().zip(&want) {
                let d = (*g - DVec3::from_array(*w)).length();
                assert!(
                    d < 1e-4,
                    "{what}: {path} at time {t}: Reel {g} vs pxr {w:?} ({d} m off)"
                );
                worst = worst.max(d);
            }
        }
    }
    worst
}

// ---------------------------------------------------------------------------------------------
// §1.1 Prototypes

#[test]
fn prototype_holding_a_guide_prim_flattens() {
    let run = reel(&[
        "inspect".as_ref(),
        shot("proto_guide").as_os_str(),
        "--json".as_ref(),
    ]);
    let json = run.json();
    let meshes = json["meshes"].as_object().unwrap();
    assert!(meshes.contains_key("/A/Ball"), "{json}");
    assert!(
        !meshes.keys().any(|k| k.contains("Helper")),
        "the guide cube must be pruned: {json}"
    );
}

#[test]
fn nested_instances_and_excluded_prims_in_prototypes_match_pxr() {
    let (scene, _) = flatten(&shot("proto_nested"), "1:3");
    let want = expected("proto_nested");
    for (f, &t) in scene.time.frames.iter().enumerate() {
        let s = scene.time.frame_sample_index(f).unwrap();
        let ours = world_boxes(&scene, s);
        let theirs: Vec<[f64; 6]> = serde_json::from_value(want["boxes"][key(t)].clone()).unwrap();
        assert_eq!(
            ours.len(),
            theirs.len(),
            "frame {t}: Reel {ours:?}\n  vs pxr {theirs:?}"
        );
        for (a, b) in ours.iter().zip(&theirs) {
            for k in 0..6 {
                assert!(
                    (a[k] - b[k]).abs() < 1e-6,
                    "frame {t}: Reel {a:?} vs pxr {b:?}"
                );
            }
        }
    }
    // Instancing is kept where it is: one instancer for the outer prototype, its nested
    // prototype's mesh and the pebble stored once.
    assert_eq!(scene.instancers.len(), 1, "{:?}", scene.instancers);
    assert_eq!(scene.instancers[0].instance_paths, ["/World/A", "/World/B"]);
    assert_eq!(scene.meshes.len(), 3, "Ball, Leaf and Pebble once each");
    assert!(scene.objects.is_empty());
    assert!(
        !scene.warnings.iter().any(|w| w.contains("nested")),
        "{:?}",
        scene.warnings
    );
}

#[test]
fn bridge_failures_name_the_prim() {
    // An unexpected failure while reading one prim (here: a mesh reader that raises) must say
    // which prim it was reading, whatever the failure.
    let script = r#"
import sys
sys.path.insert(0, sys.argv[1])
import reel_flatten
def broken(self, prim):
    raise RuntimeError("simulated reader bug")
reel_flatten._Flattener.read_mesh = broken
try:
    reel_flatten.flatten(sys.argv[2], {})
except RuntimeError as e:
    print("\n".join(getattr(e, "__notes__", [])))
"#;
    let out = Command::new(python())
        .args(["-c", script])
        .arg(root().join("usd_bridge/python"))
        .arg(shot("proto_nested"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        text.contains("/World/A/Ball"),
        "the prim is not named: {text:?}"
    );
    assert!(
        text.contains("/World/A"),
        "the instance is not named: {text:?}"
    );
}

// ---------------------------------------------------------------------------------------------
// UsdSkel

#[test]
fn skinning_is_baked_at_the_stages_time_codes_per_second() {
    for tcps in [24, 25, 30, 48, 60] {
        let name = format!("skel_tcps{tcps}");
        let (scene, _) = flatten(&shot(&name), "1,4,7,10");
        let want = expected(&name);
        let what = format!("{tcps} tcps");
        worst_skinning_error(&scene, &want["skinned"], &["/Char/Tri"], &what);
        worst_skinning_error(&scene, &want["baked"], &["/Char/Tri"], &what);
        // The issue's analytic answer: the triangle's first point at x = 1 + (f - 1).
        for (f, &t) in scene.time.frames.iter().enumerate() {
            let s = scene.time.frame_sample_index(f).unwrap();
            let x = object_points(&scene, "/Char/Tri", s)[0].x;
            assert!((x - t).abs() < 1e-5, "{tcps} tcps, frame {t}: x = {x}");
        }
    }
}

#[test]
fn skinning_is_evaluated_at_every_time_reel_renders() {
    let want = expected("skel_subframe");
    // One-frame farm tasks at a frame between the animation's samples, at a sub-frame, past the
    // last sample; and a range, whose shutter samples fall between frames.
    for frames in ["5", "10.5", "11", "1:10"] {
        let (scene, _) = flatten(&shot("skel_subframe"), frames);
        assert!(
            scene.time.samples.len() > scene.time.frames.len(),
            "shutter samples"
        );
        let what = format!("--frames {frames}");
        let worst = worst_skinning_error(&scene, &want["skinned"], &["/Char/Tri"], &what);
        assert!(
            worst < 1e-5,
            "--frames {frames}: {worst} m from pxr's skinning"
        );
    }
}

#[test]
fn instanced_skel_roots_are_skinned_and_other_instances_kept() {
    let (scene, stderr) = flatten(&shot("skel_crowd"), "1,4,5.5,10");
    let want = expected("skel_crowd");
    let agents = [
        "/Crowd/A0/Tri",
        "/Crowd/A1/Tri",
        "/Crowd/G0/Agent/Tri",
        "/Hero/Tri",
    ];
    let worst = worst_skinning_error(&scene, &want["skinned"], &agents, "crowd");
    assert!(worst < 1e-5, "{worst} m from pxr's skinning");
    // The rocks stay instanced: one prototype mesh, three instances.
    let rocks: Vec<_> = scene
        .instancers
        .iter()
        .filter(|i| i.instance_paths.iter().any(|p| p.starts_with("/Crowd/R")))
        .collect();
    assert_eq!(rocks.len(), 1, "{:?}", scene.instancers);
    assert_eq!(
        rocks[0].instance_paths,
        ["/Crowd/R0", "/Crowd/R1", "/Crowd/R2"]
    );
    assert!(
        !stderr.contains("UsdSkelBakeSkinning") && !stderr.contains("Cannot bake"),
        "pxr's raw diagnostics leaked: {stderr}"
    );
}

// ---------------------------------------------------------------------------------------------
// §1.5 Nothing left to render

#[test]
fn no_visible_geometry_warns_and_inspect_counts_nothing() {
    let run = reel(&[
        "inspect".as_ref(),
        shot("purpose_empty").as_os_str(),
        "--json".as_ref(),
    ]);
    let json = run.json();
    let warnings: Vec<String> = serde_json::from_value(json["warnings"].clone()).unwrap();
    let w = warnings
        .iter()
        .find(|w| w.contains("no visible geometry"))
        .unwrap_or_else(|| panic!("no warning about the empty shot: {warnings:?}"));
    for needed in ["render", "proxy", "--purpose"] {
        assert!(
            w.contains(needed),
            "the warning does not mention {needed}: {w}"
        );
    }
    assert!(
        w.contains("--purpose guide"),
        "guides show with --purpose guide: {w}"
    );
    assert_eq!(json["stats"]["triangles_rendered"], 0, "{json}");
    assert_eq!(json["stats"]["instances"], 0, "{json}");
    assert!(json["meshes"].as_object().unwrap().is_empty(), "{json}");

    let run = reel(&[
        "inspect".as_ref(),
        shot("invisible_all").as_os_str(),
        "--json".as_ref(),
    ]);
    let json = run.json();
    let warnings: Vec<String> = serde_json::from_value(json["warnings"].clone()).unwrap();
    assert!(
        warnings
            .iter()
            .any(|w| w.contains("no visible geometry") && w.contains("invisible")),
        "{warnings:?}"
    );
    assert_eq!(json["stats"]["triangles_rendered"], 0, "{json}");
    assert_eq!(json["stats"]["instances"], 0, "{json}");
}

// ---------------------------------------------------------------------------------------------
// §2.2 Textures inside a .usdz

/// Mean R, G, B of an EXR's beauty, read by the reference OpenEXR library.
fn mean_rgb(exr: &Path) -> [f64; 3] {
    let script = r#"
import json, sys, numpy as np, OpenEXR
ch = OpenEXR.File(sys.argv[1], separate_channels=True).parts[0].channels
print(json.dumps([float(np.asarray(ch[c].pixels, np.float64).mean()) for c in "RGB"]))
"#;
    serde_json::from_value(python_json(&["-c".as_ref(), script.as_ref(), exr.as_ref()])).unwrap()
}

#[test]
fn texture_inside_a_usdz_renders_its_colour() {
    let want = expected("usdz_texture");
    let linear: [f64; 3] = serde_json::from_value(want["linear_rgb"].clone()).unwrap();
    // A copy of the shot and its package, so the package can be taken away afterwards.
    let dir = tempfile::tempdir().unwrap();
    for f in ["usdz_texture.usda", "char.usdz"] {
        std::fs::copy(shots().join(f), dir.path().join(f)).unwrap();
    }
    let usda = dir.path().join("usdz_texture.usda");
    let reel_file = dir.path().join("shot.reel");
    let (scene, _) = flatten(&usda, "1");
    let tex = scene
        .materials
        .iter()
        .find_map(|m| match &m.emissive_color {
            renderer::scene::Input::Texture(t) => Some(t.clone()),
            _ => None,
        })
        .expect("the emissive texture");
    assert!(
        tex.file.ends_with("char.usdz[0/albedo.png]"),
        "{}",
        tex.file
    );

    let render = |input: &Path, out: &Path| {
        let run = reel(&[
            "render".as_ref(),
            input.as_os_str(),
            "-o".as_ref(),
            out.as_os_str(),
            "--samples".as_ref(),
            "4".as_ref(),
            "--integrator".as_ref(),
            "pt".as_ref(),
        ]);
        run.success();
        run.stderr()
    };
    let check = |exr: &Path, what: &str| {
        let got = mean_rgb(exr);
        for k in 0..3 {
            assert!(
                (got[k] - linear[k]).abs() <= 2e-3 * linear[k].max(0.05),
                "{what}: rendered {got:?}, the texture is {linear:?} (fallback: blue)"
            );
        }
    };
    let stderr = render(&usda, &dir.path().join("direct.exr"));
    assert!(!stderr.contains("fallback"), "{stderr}");
    check(&dir.path().join("direct.exr"), "from the USD shot");

    // A flattened .reel carries what only the resolver could read: it renders the texture
    // with the package gone.
    let run = reel(&[
        "flatten".as_ref(),
        usda.as_os_str(),
        "-o".as_ref(),
        reel_file.as_os_str(),
    ]);
    run.success();
    std::fs::remove_file(dir.path().join("char.usdz")).unwrap();
    let stderr = render(&reel_file, &dir.path().join("flat.exr"));
    assert!(!stderr.contains("fallback"), "{stderr}");
    check(&dir.path().join("flat.exr"), "from the flattened .reel");
}
