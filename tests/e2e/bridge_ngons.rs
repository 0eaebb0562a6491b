//! N-gon triangulation and `orientation = leftHanded`, through the flattened triangles and the
//! rendered image: pxr's world points give each face's front (USD: counter-clockwise for
//! rightHanded, clockwise for leftHanded) and area; the N AOV and alpha of an orthographic render
//! must show that normal and that area.
//!
//! Reel's shading normal is turned toward the viewer (its surfaces are two-sided), so the N AOV
//! shows the facing normal whichever way a face is wound: the winding itself is checked on the
//! flattened triangles, the render checks triangulation (normal and coverage per mesh).

use glam::DVec3;
use serde_json::{Value, json};

use crate::util::{expected, fixtures, flatten_fixture, python_json, reel};

fn vec3(v: &Value) -> DVec3 {
    let a: [f64; 3] = serde_json::from_value(v.clone()).unwrap();
    DVec3::from(a)
}

#[test]
fn ngon_and_left_handed_triangles_face_the_authored_front() {
    let exp = expected("ngons");
    let desc = flatten_fixture("ngons", "1");
    for (path, e) in exp["meshes"].as_object().unwrap() {
        let obj = desc.objects.iter().find(|o| &o.path == path).unwrap();
        let mesh = &desc.meshes[obj.mesh as usize];
        let m = obj.transform.at(0);
        let pts = mesh.points.at(0);
        let front = vec3(&e["front"]);
        // Every triangle of the fan faces the face's front.
        for (t, tri) in mesh.triangles.iter().enumerate() {
            let p = tri.map(|i| m.transform_point3(DVec3::from(pts[i as usize].map(f64::from))));
            let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize();
            assert!(
                n.dot(front) > 0.9999,
                "{path} triangle {t}: normal {n} vs the authored front {front}"
            );
        }
    }
    // Fan triangulation: k − 2 triangles per k-gon, each mapped back to its authored face.
    let faces = |p: &str| {
        let o = desc.objects.iter().find(|o| o.path == p).unwrap();
        let mesh = &desc.meshes[o.mesh as usize];
        (mesh.triangles.len(), mesh.triangle_faces.clone())
    };
    assert_eq!(faces("/World/Pentagon"), (3, vec![0; 3]));
    assert_eq!(faces("/World/Mixed"), (7, vec![0, 0, 0, 0, 1, 2, 2]));
    assert_eq!(faces("/World/Lefty"), (5, vec![0; 5]));
}

#[test]
fn rendered_ngons_show_their_normal_and_cover_their_area() {
    let exp = expected("ngons");
    let dir = tempfile::tempdir().unwrap();
    let shot = fixtures().join("ngons.usda");
    let out = dir.path().join("ngons.exr");
    reel(&[
        "render".as_ref(),
        shot.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--frames".as_ref(),
        "1".as_ref(),
        "--samples".as_ref(),
        "16".as_ref(),
        "--integrator".as_ref(),
        "pt".as_ref(),
        "--aov".as_ref(),
        "N".as_ref(),
    ])
    .success();
    // Per mesh: the pixels in its columns (the meshes are a metre or more apart).
    let regions: serde_json::Map<String, Value> = exp["meshes"]
        .as_object()
        .unwrap()
        .iter()
        .map(|(k, e)| {
            (
                k.clone(),
                json!({"x": e["x_range"], "normal": e["seen_normal"]}),
            )
        })
        .collect();
    let spec = json!({"film": exp["film_m"], "meshes": regions});
    let script = r#"
import json, sys, numpy as np, OpenEXR
p = OpenEXR.File(sys.argv[1], separate_channels=True).parts[0]
ch = {k: v.pixels.astype(np.float64) for k, v in p.channels.items()}
spec = json.loads(sys.argv[2])
a = ch["A"]
h, w = a.shape
fw, fh = spec["film"]
xs = -fw / 2 + (np.arange(w) + 0.5) * fw / w
pixel_area = (fw / w) * (fh / h)
n = np.stack([ch["N.X"], ch["N.Y"], ch["N.Z"]], -1)
out, elsewhere = {"size": [w, h]}, np.ones(w, bool)
for name, r in spec["meshes"].items():
    cols = (xs > r["x"][0] - 0.4) & (xs < r["x"][1] + 0.4)
    elsewhere &= ~cols
    full = a[:, cols] > 0.999
    err = np.abs(n[:, cols][full] - np.array(r["normal"])).max(axis=-1)
    out[name] = {"area": float(a[:, cols].sum() * pixel_area), "pixels": int(full.sum()),
                 "normal_error": float(err.max())}
out["stray_alpha"] = float(a[:, elsewhere].sum())
print(json.dumps(out))
"#;
    let got: Value = python_json(&[
        "-c".as_ref(),
        script.as_ref(),
        out.as_ref(),
        spec.to_string().as_ref(),
    ]);
    assert_eq!(got["size"], exp["resolution"], "{got}");
    // Nothing outside the meshes' columns (a wrong fan would spill triangles elsewhere).
    assert!(got["stray_alpha"].as_f64().unwrap() < 1e-6, "{got}");
    for (path, e) in exp["meshes"].as_object().unwrap() {
        let g = &got[path.as_str()];
        assert!(g["pixels"].as_u64().unwrap() > 100, "{path}: {got}");
        assert!(
            g["normal_error"].as_f64().unwrap() < 1e-3,
            "{path}: N vs {}: {got}",
            e["seen_normal"]
        );
        let (ours, theirs) = (
            g["area"].as_f64().unwrap(),
            e["projected_area"].as_f64().unwrap(),
        );
        assert!(
            (ours - theirs).abs() < 0.02 * theirs,
            "{path}: covered {ours} m² vs the polygon's {theirs} m²"
        );
    }
}
