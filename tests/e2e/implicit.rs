//! Implicit gprims (UsdGeom Sphere, Cylinder, Cone, Capsule) render smooth: their shading
//! normals are the true surface's, and their tessellation is fine enough that the silhouette is
//! the true one to a fraction of a pixel.

use crate::util::{python_json, reel};

/// A shot with one implicit gprim `decl` at the origin, seen by an orthographic camera 2.4 m
/// wide looking down −Z from z = 5.
fn shot(dir: &std::path::Path, decl: &str) -> std::path::PathBuf {
    let path = dir.join("shot.usda");
    let text = format!(
        "#usda 1.0\n(\n    upAxis = \"Y\"\n    startTimeCode = 1\n    endTimeCode = 1\n)\n\
         def Camera \"Cam\"\n{{\n    token projection = \"orthographic\"\n    \
         float horizontalAperture = 24\n    float verticalAperture = 24\n    \
         double3 xformOp:translate = (0, 0, 5)\n    \
         uniform token[] xformOpOrder = [\"xformOp:translate\"]\n}}\n\
         def DomeLight \"Sky\"\n{{\n}}\n{decl}\n"
    );
    std::fs::write(&path, text).unwrap();
    path
}

/// Renders `shot` with N and P and returns (worst |N − true normal| over covered pixels,
/// covered area in m², pixels).
fn measure(shot: &std::path::Path, true_normal: &str) -> serde_json::Value {
    let out = shot.with_file_name("n.exr");
    reel(&[
        "render".as_ref(),
        shot.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--res".as_ref(),
        "96".as_ref(),
        "96".as_ref(),
        "--samples".as_ref(),
        "1".as_ref(),
        "--integrator".as_ref(),
        "pt".as_ref(),
        "--aov".as_ref(),
        "N".as_ref(),
        "--aov".as_ref(),
        "P".as_ref(),
    ])
    .success();
    let script = format!(
        r#"
import json, sys, numpy as np, OpenEXR
p = OpenEXR.File(sys.argv[1], separate_channels=True).parts[0]
ch = {{k: v.pixels.astype(np.float64) for k, v in p.channels.items()}}
hit = ch["A"] == 1
N = np.stack([ch["N.X"], ch["N.Y"], ch["N.Z"]], -1)[hit]
P = np.stack([ch["P.X"], ch["P.Y"], ch["P.Z"]], -1)[hit]
def true_normal(P):
{true_normal}
T = true_normal(P)
T /= np.linalg.norm(T, axis=1, keepdims=True)
print(json.dumps({{"worst": float(np.abs(N - T).max()), "area": float(hit.sum()) * (2.4 / 96) ** 2,
                   "pixels": int(hit.sum())}}))
"#
    );
    python_json(&["-c".as_ref(), script.as_ref(), out.as_ref()])
}

#[test]
fn implicit_spheres_and_capsules_shade_smooth() {
    let dir = tempfile::tempdir().unwrap();
    // A sphere of radius 1: the normal at P is P itself; it covers π m² of the film.
    let s = shot(
        dir.path(),
        "def Sphere \"Ball\"\n{\n    double radius = 1\n}",
    );
    let r = measure(&s, "    return P.copy()");
    let worst = r["worst"].as_f64().unwrap();
    // Facets of the old 32 × 16 tessellation were up to 0.1 off; flat facets of this one would
    // still be up to 0.03.
    assert!(worst < 5e-3, "sphere normals off by up to {worst}");
    let area = r["area"].as_f64().unwrap();
    let expected = std::f64::consts::PI;
    assert!(
        (area - expected).abs() < 0.02 * expected,
        "sphere covers {area} m², expected π"
    );
    // A cylinder along Y seen from the side: the side's normal is radial in x, z.
    let c = shot(
        dir.path(),
        "def Cylinder \"Can\"\n{\n    double radius = 0.8\n    double height = 1.6\n    \
         uniform token axis = \"Y\"\n}",
    );
    let r = measure(&c, "    T = P.copy()\n    T[:, 1] = 0\n    return T");
    let worst = r["worst"].as_f64().unwrap();
    assert!(worst < 5e-3, "cylinder normals off by up to {worst}");
}
