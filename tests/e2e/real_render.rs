//! Every real asset renders as a user would render it: an override layer of our own adds a
//! camera framing the asset's bounds and a light (the asset itself is never edited), then
//! `reel render` must exit 0 with a picture that shows the subject (a sensible share of the
//! frame covered — at least 1 %: the focus chart of `abc-subdiv-camera` is a sparse set of
//! marks, 2 % of its frame — and some light) and no NaN or infinity in any channel.

use crate::util::{python_json, real, reel, root};

/// The top-level shots of `../shared/testdata/real` (layers and baselines they use are left
/// out; the flatten test covers every file).
const ASSETS: [&str; 8] = [
    "abc-subdiv-camera/original.usda",
    "pi-grid-70k/PointInstancer_Grid_70k.usda",
    "shaderball/standard_shader_ball_scene.usda",
    "skel-bake-reference/lbs.usda",
    "skel-bake-reference/dqs.usda",
    "skel-bake-reference/blendshapes.usda",
    "skel-bake-reference/blendshapesWithNormals.usda",
    "spinning-pyramids/Creases_SpinningPyramids.usda",
];

const CHECK: &str = r#"
import json, sys, numpy as np, OpenEXR
p = OpenEXR.File(sys.argv[1], separate_channels=True).parts[0]
ch = {k: v.pixels.astype(np.float64) for k, v in p.channels.items()}
rgb = np.stack([ch["R"], ch["G"], ch["B"]], -1)
print(json.dumps({
    "finite": bool(all(np.isfinite(v).all() for k, v in ch.items() if k != "Z")),
    "coverage": float(ch["A"].mean()),
    "mean": float(rgb.mean()),
}))
"#;

#[test]
fn every_real_asset_renders_through_an_override_layer() {
    for asset in ASSETS {
        let dir = tempfile::tempdir().unwrap();
        let info = python_json(&[
            root().join("tests/fixtures/real_overrides.py").as_os_str(),
            real(asset).as_os_str(),
            dir.path().as_os_str(),
        ]);
        let out = dir.path().join("frame.exr");
        let frame = info["frame"].as_f64().unwrap().to_string();
        let run = reel(&[
            "render",
            info["shot"].as_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--frames",
            &frame,
            "--camera",
            info["camera"].as_str().unwrap(),
            "--res",
            "64",
            "48",
            "--samples",
            "4",
            "--aov",
            "Z",
            // The shader ball references MaterialX files usd-core cannot open here and a texture
            // the test data lacks: missing assets fail a render unless allowed.
            "--allow-missing",
        ]);
        assert!(run.ok(), "{asset}: reel render failed:\n{}", run.stderr());
        let v = python_json(&["-c".as_ref(), CHECK.as_ref(), out.as_os_str()]);
        eprintln!("{asset}: {v}");
        assert!(v["finite"].as_bool().unwrap(), "{asset}: NaN or ∞ in {v}");
        let coverage = v["coverage"].as_f64().unwrap();
        assert!(
            (0.01..0.98).contains(&coverage),
            "{asset}: the subject covers {coverage} of the frame"
        );
        assert!(
            v["mean"].as_f64().unwrap() > 1e-3,
            "{asset}: a black frame: {v}"
        );
    }
}
