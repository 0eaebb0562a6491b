//! UsdSkel: skinned meshes become deforming meshes posed by pxr's own skinning, checked against
//! Pixar's baked baselines (`skel-bake-reference/baseline/*.baked.usda`) at every frame.

use std::collections::HashMap;

use glam::DVec3;
use renderer::SceneDesc;

use crate::util::{real, reel, run_python};

fn compare(input: &str, baseline: &str, first: u32, last: u32) {
    let dir = tempfile::tempdir().unwrap();
    let reel_file = dir.path().join("skel.reel");
    let frames = format!("{first}:{last}");
    reel(&[
        "flatten".as_ref(),
        real(input).as_os_str(),
        "-o".as_ref(),
        reel_file.as_os_str(),
        "--frames".as_ref(),
        frames.as_ref(),
    ])
    .success();
    let json = dir.path().join("baseline.json");
    let (f0, f1) = (first.to_string(), last.to_string());
    run_python(
        "skel_baseline.py",
        &[&real(baseline), f0.as_ref(), f1.as_ref(), &json],
    );
    let expected: HashMap<String, Vec<Vec<[f64; 3]>>> =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let scene = SceneDesc::load(&reel_file).unwrap();
    assert!(!expected.is_empty());
    for (path, frames) in &expected {
        let obj = scene
            .objects
            .iter()
            .find(|o| &o.path == path)
            .unwrap_or_else(|| panic!("{input}: {path} was not flattened"));
        let mesh = &scene.meshes[obj.mesh as usize];
        let mut worst: f64 = 0.0;
        for (f, want) in frames.iter().enumerate() {
            let s = scene.time.frame_sample_index(f).unwrap();
            let pts = mesh.points.at(s);
            assert_eq!(pts.len(), want.len(), "{path}: point count");
            let m = obj.transform.at(s);
            for (p, w) in pts.iter().zip(want) {
                let got = m.transform_point3(DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64));
                worst = worst.max((got - DVec3::from_array(*w)).length());
            }
        }
        // Points are float32 in centimetre stages: 1e-5 m is far below a visible difference.
        assert!(
            worst < 1e-5,
            "{input}: {path} deviates from Pixar's bake by {worst} m"
        );
    }
}

#[test]
fn linear_blend_skinning_matches_pixars_bake() {
    compare(
        "skel-bake-reference/lbs.usda",
        "skel-bake-reference/baseline/lbs.baked.usda",
        1,
        30,
    );
}

#[test]
fn dual_quaternion_skinning_matches_pixars_bake() {
    compare(
        "skel-bake-reference/dqs.usda",
        "skel-bake-reference/baseline/dqs.baked.usda",
        1,
        30,
    );
}

#[test]
fn blendshapes_match_pixars_bake() {
    compare(
        "skel-bake-reference/blendshapes.usda",
        "skel-bake-reference/baseline/blendshapes.baked.usda",
        1,
        131,
    );
    compare(
        "skel-bake-reference/blendshapesWithNormals.usda",
        "skel-bake-reference/baseline/blendshapesWithNormals.baked.usda",
        1,
        17,
    );
}
