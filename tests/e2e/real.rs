//! Every real third-party scene flattens (or fails with a clear error), and what it holds is
//! what its catalog (`shared/testdata/real/README.md`) says it holds.

use serde_json::Value;

use crate::util::{real, reel};

fn inspect(rel: &str) -> Value {
    let path = real(rel);
    reel(&["inspect".as_ref(), path.as_os_str(), "--json".as_ref()]).json()
}

#[test]
fn every_real_usd_file_flattens_or_fails_clearly() {
    let root = real("");
    let mut files = Vec::new();
    let mut stack = vec![root.clone()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let p = entry.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if matches!(
                p.extension().and_then(|e| e.to_str()),
                Some("usda" | "usd" | "usdc")
            ) {
                files.push(p);
            }
        }
    }
    assert!(
        files.len() >= 15,
        "expected the real scenes beside the checkout, found {files:?}"
    );
    let out = tempfile::tempdir().unwrap();
    for f in &files {
        let target = out.path().join("x.reel");
        let run = reel(&[
            "flatten".as_ref(),
            f.as_os_str(),
            "-o".as_ref(),
            target.as_os_str(),
        ]);
        let stderr = run.stderr();
        assert!(
            !stderr.contains("panicked"),
            "{}: panic\n{stderr}",
            f.display()
        );
        assert!(run.ok(), "{} failed to flatten:\n{stderr}", f.display());
        // The written file loads back.
        renderer::SceneDesc::load(&target).unwrap();
    }
}

#[test]
fn shaderball_lights_materials_and_missing_mtlx() {
    let r = inspect("shaderball/standard_shader_ball_scene.usda");
    assert_eq!(r["frames"], serde_json::json!([3.0]));
    let lights = r["lights"].as_array().unwrap();
    assert_eq!(lights.len(), 5);
    assert!(lights.iter().all(|l| l["type"] == "RectLight"));
    assert_eq!(r["camera"]["path"], "/standard_shader_ball_scene/camera");
    assert_eq!(r["stats"]["triangles_rendered"], 15980);
    let warnings = r["warnings"].to_string();
    assert!(
        warnings.contains("composition error") && warnings.contains(".mtlx"),
        "{warnings}"
    );
    assert!(
        warnings.contains("ground.ACEScg.exr"),
        "missing texture named: {warnings}"
    );
    assert!(warnings.contains("control cage"), "{warnings}");
}

#[test]
fn point_instancer_grid_stores_prototypes_once() {
    let r = inspect("pi-grid-70k/PointInstancer_Grid_70k.usda");
    let stats = &r["stats"];
    assert_eq!(stats["instances"], 70000);
    assert_eq!(stats["triangles_rendered"], 840000);
    // 7 cube prototypes of 12 triangles each, stored once.
    assert_eq!(stats["triangles_stored_once"], 84);
    // Far smaller than 70k copies of the geometry would be (840k triangles ≈ 10 MB of indices).
    assert!(stats["bytes"].as_u64().unwrap() < 8_000_000, "{stats}");
    assert!(r["warnings"].to_string().contains("--camera"));
}

#[test]
fn spinning_pyramids_animate_instances_over_192_frames() {
    let r = inspect("spinning-pyramids/Creases_SpinningPyramids.usda");
    assert_eq!(r["frames"].as_array().unwrap().len(), 192);
    assert_eq!(r["stats"]["instances"], 3);
    assert_eq!(r["stats"]["triangles_stored_once"], 144);
    // Bounds change over time: the pyramids spin.
    let (_, m) = r["meshes"].as_object().unwrap().iter().next().unwrap();
    assert_ne!(m["world_bounds"][0], m["world_bounds"][40]);
}

#[test]
fn alembic_camera_optics_are_time_sampled() {
    let r = inspect("abc-subdiv-camera/original.usda");
    assert_eq!(r["up_axis"], "Z");
    let focal: Vec<f64> = serde_json::from_value(r["camera"]["focal_length_mm"].clone()).unwrap();
    assert_eq!(focal.len(), 9);
    assert!(
        focal.iter().any(|&f| (f - focal[0]).abs() > 1e-3),
        "focal length should vary: {focal:?}"
    );
    assert_eq!(r["meshes"].as_object().unwrap().len(), 42);
}

#[test]
fn frames_flag_overrides_the_stage_range() {
    let path = real("spinning-pyramids/Creases_SpinningPyramids.usda");
    let r = reel(&[
        "inspect".as_ref(),
        path.as_os_str(),
        "--json".as_ref(),
        "--frames".as_ref(),
        "190:193".as_ref(),
    ])
    .json();
    assert_eq!(r["frames"], serde_json::json!([190.0, 191.0, 192.0, 193.0]));
}
