//! The bridge against pxr's own answers: world bounds (`ComputeWorldBound`) and camera
//! transforms (`ComputeLocalToWorldTransform`) at every frame, after Reel's Y-up/metre conversion.

use serde_json::Value;

use crate::util::{expected, fixtures, reel};

fn inspect(name: &str, frames: &str) -> Value {
    let shot = fixtures().join(format!("{name}.usda"));
    reel(&[
        "inspect".as_ref(),
        shot.as_os_str(),
        "--json".as_ref(),
        "--frames".as_ref(),
        frames.as_ref(),
    ])
    .json()
}

fn close(a: f64, b: f64, scale: f64) -> bool {
    (a - b).abs() <= 1e-5 * scale.max(1e-3)
}

fn union(a: Option<Vec<f64>>, b: &Value) -> Option<Vec<f64>> {
    let b: Option<Vec<f64>> = serde_json::from_value(b.clone()).unwrap();
    match (a, b) {
        (None, b) => b,
        (a, None) => a,
        (Some(a), Some(b)) => Some(
            (0..6)
                .map(|i| {
                    if i < 3 {
                        a[i].min(b[i])
                    } else {
                        a[i].max(b[i])
                    }
                })
                .collect(),
        ),
    }
}

/// Compares every group's bounds and the camera at every frame.
fn check(name: &str, frames: &str) {
    let got = inspect(name, frames);
    let exp = expected(name);
    let n_frames = exp["frames"].as_array().unwrap().len();
    assert_eq!(
        got["frames"].as_array().unwrap().len(),
        n_frames,
        "{name}: frame count"
    );
    for (group, spec) in exp["groups"].as_object().unwrap() {
        let keys = spec["keys"].as_array().unwrap();
        if keys.is_empty() {
            continue;
        }
        for f in 0..n_frames {
            let mut ours = None;
            for k in keys {
                let entry = &got["meshes"][k.as_str().unwrap()];
                assert!(!entry.is_null(), "{name}: mesh {k} missing from the report");
                ours = union(ours, &entry["world_bounds"][f]);
            }
            let theirs: Option<Vec<f64>> = match spec.get("union_of") {
                Some(list) => list.as_array().unwrap().iter().fold(None, |acc, g| {
                    union(acc, &exp["groups"][g.as_str().unwrap()]["bounds"][f])
                }),
                None => serde_json::from_value(spec["bounds"][f].clone()).unwrap(),
            };
            let (ours, theirs) = (ours.expect("bounds"), theirs.expect("pxr bounds"));
            let scale = (0..3)
                .map(|i| theirs[i + 3] - theirs[i])
                .fold(0.0, f64::max);
            for i in 0..6 {
                assert!(
                    close(ours[i], theirs[i], scale),
                    "{name}/{group} frame #{f}: bounds {ours:?} vs pxr {theirs:?}"
                );
            }
        }
    }
    if !exp["camera"].is_null() {
        let ours = &got["camera"];
        assert_eq!(ours["path"], exp["camera"]["path"]);
        for f in 0..n_frames {
            let a: Vec<Vec<f64>> =
                serde_json::from_value(ours["world_from_camera"][f].clone()).unwrap();
            let b: Vec<Vec<f64>> =
                serde_json::from_value(exp["camera"]["world_from_camera"][f].clone()).unwrap();
            for r in 0..4 {
                for c in 0..4 {
                    assert!(
                        close(a[r][c], b[r][c], 1.0),
                        "{name} camera frame #{f}: {a:?} vs {b:?}"
                    );
                }
            }
            let fa = ours["focal_length_mm"][f].as_f64().unwrap();
            let fb = exp["camera"]["focal_length_mm"][f].as_f64().unwrap();
            assert!(
                (fa - fb).abs() < 1e-3 * fb,
                "{name} focal length frame #{f}: {fa} vs {fb}"
            );
        }
    }
}

#[test]
fn nested_xforms_deforming_mesh_and_camera_match_pxr_y_up() {
    check("nested_yup", "1:8,2.5");
}

#[test]
fn z_up_centimetre_stage_matches_pxr_after_conversion() {
    check("nested_zup_cm", "1:8,2.5");
    let got = inspect("nested_zup_cm", "1:8");
    assert_eq!(got["up_axis"], "Z");
    assert_eq!(got["meters_per_unit"], 0.01);
    // Deforming points are stored per sample, the static box once.
    assert_eq!(got["meshes"]["/World/Deform"]["static"], false);
    assert_eq!(got["meshes"]["/World/A/B/Box"]["static"], true);
    assert_eq!(got["stats"]["triangles_per_frame"], 12);
}

#[test]
fn references_variants_inherits_and_purpose() {
    check("refs", "1:2");
    let got = inspect("refs", "1:2");
    assert!(
        got["meshes"]["/World/Proxy"].is_null(),
        "proxy purpose must not be flattened"
    );
}

#[test]
fn instancing_is_kept_and_matches_pxr() {
    check("instancing", "1:4");
    let got = inspect("instancing", "1:4");
    let stats = &got["stats"];
    // Three scene-graph instances of one prototype and ten point instances (one invisible).
    assert_eq!(stats["instances"], 13);
    assert_eq!(got["meshes"]["/World/Inst0/Geo"]["instances"], 3);
    // Each prototype's triangles are stored once.
    let sphere_tris = got["meshes"]["/World/Scatter/Prototypes/B"]["triangles"]
        .as_u64()
        .unwrap();
    assert_eq!(
        stats["triangles_stored_once"].as_u64().unwrap(),
        12 + 12 + sphere_tris
    );
}

#[test]
fn render_settings_and_reel_attributes_are_read() {
    let got = inspect("settings", "1:3");
    let s = &got["settings"];
    assert_eq!(s["resolution"], serde_json::json!([64, 32]));
    assert_eq!(s["camera"], "/World/Cam");
    assert_eq!(s["reel"]["samples"], 12);
    assert_eq!(s["reel"]["integrator"], "pt");
    assert_eq!(s["reel"]["reuse"], false);
    assert_eq!(s["reel"]["window"], 5);
    assert_eq!(s["products"][0]["vars"][0]["name"], "albedo");
    let warnings = got["warnings"].to_string();
    assert!(
        warnings.contains("reel:colour"),
        "unknown reel: attribute should be warned: {warnings}"
    );
}
