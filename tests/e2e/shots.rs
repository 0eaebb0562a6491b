//! Shots that rendered wrong without saying so (issue 9, §2 and §3). Each test authors a small
//! shot with usd-core, renders it with the `reel` binary and reads the frames back with the
//! official OpenEXR bindings:
//!
//! - a shot without a camera is refused, not rendered black from a camera at the origin;
//! - motion vectors come from the shot's own time samples, whatever frames the job renders;
//! - Z is the nearest depth over a pixel's samples, the ids are the ones covering most of it;
//! - Hydra's AOV tokens as RenderVar `sourceName`s render as Reel's AOVs;
//! - messages: no colour codes off a terminal, an OS error said once.

use std::collections::BTreeMap;
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::util::*;

/// Shared by every authored shot: a Y-up, metric stage with time codes 1 to 5 at 24 fps, a
/// dome light, and helpers for cards and cameras.
const PRELUDE: &str = r#"
import sys
from pxr import Usd, UsdGeom, UsdLux, UsdRender, Gf, Sdf, Vt
stage = Usd.Stage.CreateNew(sys.argv[1])
UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
UsdGeom.SetStageMetersPerUnit(stage, 1.0)
stage.SetStartTimeCode(1)
stage.SetEndTimeCode(5)
stage.SetTimeCodesPerSecond(24)
stage.SetFramesPerSecond(24)
UsdLux.DomeLight.Define(stage, "/Sky")

def card(path, width, height, z, x=0.0, faces=1):
    """A quad facing +Z at depth -z, centred on x, cut into `faces` vertical strips."""
    m = UsdGeom.Mesh.Define(stage, path)
    xs = [x - width / 2 + width * i / faces for i in range(faces + 1)]
    pts = [Gf.Vec3f(px, -height / 2, z) for px in xs] + [Gf.Vec3f(px, height / 2, z) for px in xs]
    n = faces + 1
    m.CreatePointsAttr(pts)
    m.CreateFaceVertexCountsAttr([4] * faces)
    m.CreateFaceVertexIndicesAttr([v for i in range(faces) for v in (i, i + 1, n + i + 1, n + i)])
    m.CreateSubdivisionSchemeAttr("none")
    return m

def camera(path="/Cam", shutter=None):
    """A 35 mm lens on a 36 x 24 back at the origin, looking down -Z."""
    c = UsdGeom.Camera.Define(stage, path)
    c.CreateFocalLengthAttr(35.0)
    c.CreateHorizontalApertureAttr(36.0)
    c.CreateVerticalApertureAttr(24.0)
    c.CreateClippingRangeAttr(Gf.Vec2f(0.1, 1000.0))
    if shutter:
        c.CreateShutterOpenAttr(shutter[0])
        c.CreateShutterCloseAttr(shutter[1])
    return c
"#;

/// Authors `shot.usda` in a fresh folder: `body` is Python run after [`PRELUDE`].
fn author(body: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("shot.usda");
    let script = format!("{PRELUDE}\n{body}\nstage.GetRootLayer().Save()\n");
    let out = Command::new(python())
        .args(["-c".as_ref(), script.as_str().as_ref(), path.as_os_str()])
        .output()
        .expect("running python");
    assert!(
        out.status.success(),
        "authoring the shot failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    (dir, path)
}

const RES: [usize; 2] = [32, 24];

/// `reel render SHOT -o OUT` at [`RES`] with the path tracer, then `extra`.
fn render(shot: &Path, out: &Path, extra: &[&str]) -> Run {
    let mut args: Vec<OsString> = vec!["render".into(), shot.into(), "-o".into(), out.into()];
    for a in [
        "--res",
        &RES[0].to_string(),
        &RES[1].to_string(),
        "--integrator",
        "pt",
    ] {
        args.push(a.into());
    }
    args.extend(extra.iter().map(OsString::from));
    reel(&args)
}

/// An EXR's channels (row by row, ∞ kept) and its `worldToCamera`, read by OpenEXR.
struct Exr {
    channels: BTreeMap<String, Vec<f32>>,
    world_to_camera: [f32; 16],
}

impl Exr {
    fn read(path: &Path) -> Self {
        // JSON has no ∞: it travels as 1e38.
        let script = r#"
import json, sys, numpy as np, OpenEXR
p = OpenEXR.File(sys.argv[1], separate_channels=True).parts[0]
ch = {}
for k, v in p.channels.items():
    a = v.pixels.astype(np.float64).reshape(-1)
    assert not np.isnan(a).any(), k + " has NaN"
    ch[k] = np.where(np.isinf(a), np.sign(a) * 1e38, a).tolist()
w2c = p.header.get("worldToCamera")
print(json.dumps({"channels": ch, "w2c": np.asarray(w2c, np.float64).reshape(-1).tolist() if w2c is not None else [0.0] * 16}))
"#;
        let out = Command::new(python())
            .args(["-c".as_ref(), script.as_ref(), path.as_os_str()])
            .output()
            .expect("running python");
        assert!(
            out.status.success(),
            "reading {}: {}",
            path.display(),
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
        let channels = v["channels"]
            .as_object()
            .expect("channels")
            .iter()
            .map(|(k, vals)| {
                let vals = vals
                    .as_array()
                    .expect("values")
                    .iter()
                    .map(|x| {
                        let x = x.as_f64().expect("a number");
                        if x.abs() >= 1e38 {
                            f32::INFINITY.copysign(x as f32)
                        } else {
                            x as f32
                        }
                    })
                    .collect();
                (k.clone(), vals)
            })
            .collect();
        let w2c: Vec<f32> = serde_json::from_value(v["w2c"].clone()).expect("worldToCamera");
        Self {
            channels,
            world_to_camera: w2c.try_into().expect("16 values"),
        }
    }

    fn ch(&self, name: &str) -> &[f32] {
        self.channels
            .get(name)
            .unwrap_or_else(|| panic!("no channel {name}; have {:?}", self.channels.keys()))
    }
}

// ---------------------------------------------------------------------------------------------
// §2.1 No camera

#[test]
fn a_shot_without_a_camera_is_refused() {
    let (dir, shot) = author(r#"card("/World/Card", 1.0, 1.0, -3.0)"#);
    let out = dir.path().join("f.####.exr");
    let run = render(&shot, &out, &["--frames", "1", "--samples", "1"]);
    let err = run.failure();
    // Bad input: exit 3.
    assert_eq!(run.output.status.code(), Some(3), "{err}");
    assert!(
        err.contains("no camera") && err.contains("--camera"),
        "the refusal says there is no camera and how to pass one: {err}"
    );
    assert!(!dir.path().join("f.0001.exr").exists(), "no black frame");
    // Flattened (which does not need a camera), the shot is still refused at render time.
    let reel_file = dir.path().join("shot.reel");
    reel(&[
        "flatten".as_ref(),
        shot.as_os_str(),
        "-o".as_ref(),
        reel_file.as_os_str(),
    ])
    .success();
    let err = render(&reel_file, &out, &["--samples", "1"]).failure();
    assert!(
        err.contains("no camera") && err.contains("--camera"),
        "{err}"
    );
    assert!(!dir.path().join("f.0001.exr").exists());
}

// ---------------------------------------------------------------------------------------------
// §2.5 Motion vectors from the shot, not from the job

/// A 1 m card 3 m in front of a still camera, sliding 0.1 m along +x per time code.
fn sliding_card(shutter: Option<[f64; 2]>) -> (tempfile::TempDir, PathBuf) {
    let shutter = shutter.map_or("None".to_string(), |[o, c]| format!("({o}, {c})"));
    author(&format!(
        r#"
camera(shutter={shutter})
c = card("/World/Card", 1.0, 1.0, -3.0)
op = c.AddTranslateOp()
op.Set(Gf.Vec3d(0, 0, 0), 1)
op.Set(Gf.Vec3d(0.4, 0, 0), 5)
op.Set(Gf.Vec3d(0.5, 0, 0), 6)
"#
    ))
}

/// Pixels per time code of the card: 0.1 m at 3 m, across a film 36/35 wide at distance 1.
const CARD_MOTION_X: f32 = 0.1 / 3.0 * RES[0] as f32 * 35.0 / 36.0;

/// The motion of every card pixel of `exr` (primId ≥ 0), asserting the background has none.
fn card_motion(exr: &Exr) -> Vec<[f32; 2]> {
    let (ids, mx, my) = (exr.ch("primId"), exr.ch("motion.X"), exr.ch("motion.Y"));
    let mut card = Vec::new();
    for i in 0..ids.len() {
        if ids[i] >= 0.0 {
            card.push([mx[i], my[i]]);
        } else {
            assert_eq!([mx[i], my[i]], [0.0, 0.0], "background pixel {i}");
        }
    }
    assert!(card.len() > 50, "{} card pixels", card.len());
    card
}

fn assert_card_motion(exr: &Exr, what: &str) {
    for [x, y] in card_motion(exr) {
        assert!(
            (x - CARD_MOTION_X).abs() < 2e-3 && y.abs() < 2e-3,
            "{what}: card moves ({x}, {y}) px per time code, expected ({CARD_MOTION_X}, 0)"
        );
    }
}

#[test]
fn motion_of_a_frame_does_not_depend_on_the_frames_in_the_job() {
    let (dir, shot) = sliding_card(None);
    let aovs = ["--aov", "motion", "--aov", "primId", "--samples", "1"];
    // Frame 3 alone (a farm task), last of 1:3, first of 3:5, and inside 1:5x2 (whose next
    // rendered frame is two time codes away).
    for (job, frames) in [
        ("alone", "3"),
        ("last", "1:3"),
        ("first", "3:5"),
        ("strided", "1:5x2"),
    ] {
        let out = dir.path().join(format!("{job}.####.exr"));
        let mut args = vec!["--frames", frames];
        args.extend(aovs);
        render(&shot, &out, &args).success();
        let exr = Exr::read(&dir.path().join(format!("{job}.0003.exr")));
        assert_card_motion(&exr, &format!("frame 3 rendered {job} ({frames})"));
    }
}

#[test]
fn motion_with_an_open_shutter_comes_from_the_shutter() {
    // The shutter's end is sampled for every frame: a one-frame render has its motion.
    let (dir, shot) = sliding_card(Some([0.0, 0.5]));
    let out = dir.path().join("open.####.exr");
    render(
        &shot,
        &out,
        &[
            "--frames",
            "3",
            "--aov",
            "motion",
            "--aov",
            "primId",
            "--samples",
            "1",
        ],
    )
    .success();
    assert_card_motion(
        &Exr::read(&dir.path().join("open.0003.exr")),
        "open shutter",
    );
}

#[test]
fn a_flattened_frame_without_its_next_time_code_warns_that_its_motion_is_zero() {
    let (dir, shot) = sliding_card(None);
    let reel_file = dir.path().join("shot.reel");
    reel(&[
        "flatten".as_ref(),
        shot.as_os_str(),
        "-o".as_ref(),
        reel_file.as_os_str(),
        "--frames".as_ref(),
        "3".as_ref(),
    ])
    .success();
    let out = dir.path().join("r.####.exr");
    let err = render(
        &reel_file,
        &out,
        &["--aov", "motion", "--aov", "primId", "--samples", "1"],
    )
    .stderr();
    assert!(
        err.contains("motion") && err.contains("time code 4"),
        "the zero motion is explained: {err}"
    );
}

#[test]
fn motion_on_the_last_frame_of_the_stage_range() {
    // Without --frames the job is the stage's range (1 to 5); its last frame's motion needs
    // time code 6 (the card keeps moving past the range, as a shot with handles does), which
    // the bridge adds to the samples.
    let (dir, shot) = sliding_card(None);
    let out = dir.path().join("range.####.exr");
    render(
        &shot,
        &out,
        &["--aov", "motion", "--aov", "primId", "--samples", "1"],
    )
    .success();
    assert_card_motion(&Exr::read(&dir.path().join("range.0005.exr")), "frame 5");
}

// ---------------------------------------------------------------------------------------------
// §2.4 instantaneousShutter

#[test]
fn instantaneous_shutter_renders_without_motion_blur() {
    // A 1 m card crossing 1 m per time code under a one-frame shutter centred on the frame:
    // blurred, it would smear over 20 pixels' width.
    let (dir, shot) = author(
        r#"
camera(shutter=(-0.5, 0.5))
c = card("/World/Card", 1.0, 1.0, -3.0)
op = c.AddTranslateOp()
op.Set(Gf.Vec3d(-2, 0, 0), 1)
op.Set(Gf.Vec3d(2, 0, 0), 5)
s = UsdRender.Settings.Define(stage, "/Render/Settings")
s.CreateCameraRel().SetTargets(["/Cam"])
s.CreateInstantaneousShutterAttr(True)
stage.SetMetadata("renderSettingsPrimPath", "/Render/Settings")
"#,
    );
    let out = dir.path().join("i.####.exr");
    render(&shot, &out, &["--frames", "3", "--samples", "16"]).success();
    // Still, the card covers each pixel wholly or not at all away from its edges (about 40
    // pixels); blurred, some 200 pixels are partly covered.
    let exr = Exr::read(&dir.path().join("i.0003.exr"));
    let partial = exr
        .ch("A")
        .iter()
        .filter(|a| **a > 0.0 && **a < 1.0)
        .count();
    assert!(
        partial < 80,
        "{partial} partially covered pixels: the card is blurred"
    );
}

// ---------------------------------------------------------------------------------------------
// §2.6 Z and ids of partially covered pixels

#[test]
fn partially_covered_pixels_keep_the_nearest_depth_and_the_majority_id() {
    // A small card 3 m away over a wide one 5 m away, over the sky; 16 samples per pixel.
    let (dir, shot) = author(
        r#"
camera()
card("/World/Front", 0.7, 0.5, -3.0, x=0.15)
card("/World/Back", 2.2, 1.4, -5.0, x=-0.3)
"#,
    );
    let out = dir.path().join("z.####.exr");
    render(
        &shot,
        &out,
        &[
            "--frames",
            "1",
            "--samples",
            "16",
            "--aov",
            "Z",
            "--aov",
            "primId",
            "--aov",
            "CryptoObject",
        ],
    )
    .success();
    let exr = Exr::read(&dir.path().join("z.0001.exr"));
    let (a, z, ids) = (exr.ch("A"), exr.ch("Z"), exr.ch("primId"));
    let (rank0_id, rank0_cov) = (exr.ch("CryptoObject00.R"), exr.ch("CryptoObject00.G"));
    let front = cryptomatte_id("/World/Front");
    let covered_by_front = |i: usize| {
        (0..3).any(|layer| {
            ["R", "B"].iter().any(|c| {
                let ids = exr.ch(&format!("CryptoObject{layer:02}.{c}"));
                ids[i] == front
            })
        })
    };
    // primId ↔ Cryptomatte id, learnt where one object covers the whole pixel.
    let mut object_of = BTreeMap::new();
    for i in 0..a.len() {
        if rank0_cov[i] == 1.0 {
            object_of.insert(ids[i] as i64, rank0_id[i].to_bits());
        }
    }
    assert_eq!(
        object_of.len(),
        2,
        "both cards are seen whole: {object_of:?}"
    );
    let (mut partial, mut front_edges) = (0, 0);
    for i in 0..a.len() {
        let hit = a[i] > 0.0;
        if hit && a[i] < 1.0 {
            partial += 1;
        }
        // ∞ only where nothing was hit; −1 likewise.
        assert_eq!(
            z[i].is_finite(),
            hit,
            "pixel {i}: Z {} at alpha {}",
            z[i],
            a[i]
        );
        assert_eq!(
            ids[i] >= 0.0,
            hit,
            "pixel {i}: primId {} at alpha {}",
            ids[i],
            a[i]
        );
        if !hit {
            continue;
        }
        // The nearest depth: the front card's wherever it covers any sample.
        if covered_by_front(i) {
            front_edges += usize::from(rank0_cov[i] < 1.0);
            assert!(
                (z[i] - 3.0).abs() < 1e-4,
                "pixel {i}: Z {} under the front card",
                z[i]
            );
        } else {
            assert!(
                (z[i] - 5.0).abs() < 1e-4,
                "pixel {i}: Z {} on the back card",
                z[i]
            );
        }
        // The id covering most samples, as Cryptomatte ranks them.
        assert_eq!(
            object_of.get(&(ids[i] as i64)),
            Some(&rank0_id[i].to_bits()),
            "pixel {i}: primId {} is not the object of rank 0 (coverage {})",
            ids[i],
            rank0_cov[i]
        );
    }
    assert!(
        partial > 30 && front_edges > 10,
        "{partial} partial pixels, {front_edges} front edges"
    );
}

/// Cryptomatte's id of `name`: MurmurHash3_32 as float bits, exponent kept from 0 and 255.
fn cryptomatte_id(name: &str) -> f32 {
    renderer::aov::cryptomatte::id_float(name)
}

// ---------------------------------------------------------------------------------------------
// §2.8 Hydra AOV tokens

#[test]
fn hydra_aov_tokens_render_as_reels_aovs() {
    // A camera turned 25° to the left, so eye-space normals differ from world ones; a card of
    // two faces.
    let (dir, shot) = author(
        r#"
cam = camera()
cam.AddRotateYOp().Set(25.0)
card("/World/Card", 4.0, 2.0, -3.0, x=-1.0, faces=2)
s = UsdRender.Settings.Define(stage, "/Render/Settings")
s.CreateCameraRel().SetTargets(["/Cam"])
p = UsdRender.Product.Define(stage, "/Render/Product")
s.CreateProductsRel().SetTargets(["/Render/Product"])
names = ["color", "depth", "normal", "Neye", "primId", "instanceId", "elementId"]
for n in names:
    v = UsdRender.Var.Define(stage, "/Render/Vars/" + n)
    v.CreateSourceNameAttr(n)
    v.CreateSourceTypeAttr("raw")
p.CreateOrderedVarsRel().SetTargets(["/Render/Vars/" + n for n in names])
stage.SetMetadata("renderSettingsPrimPath", "/Render/Settings")
"#,
    );
    let out = dir.path().join("h.####.exr");
    let err = render(&shot, &out, &["--frames", "1", "--samples", "1"]).stderr();
    assert!(
        !err.contains("not an AOV"),
        "a Hydra token was refused: {err}"
    );
    let exr = Exr::read(&dir.path().join("h.0001.exr"));
    let (a, n, neye) = (
        exr.ch("A"),
        ["N.X", "N.Y", "N.Z"].map(|c| exr.ch(c)),
        ["Neye.X", "Neye.Y", "Neye.Z"].map(|c| exr.ch(c)),
    );
    let (z, elements) = (exr.ch("Z"), exr.ch("elementId"));
    assert!(exr.channels.contains_key("primId"), "primId and instanceId");
    // Neye is N turned into camera space by the header's worldToCamera (row vectors).
    let m = exr.world_to_camera;
    let mut seen = std::collections::BTreeSet::new();
    let mut hits = 0;
    for i in 0..a.len() {
        if a[i] == 0.0 {
            assert_eq!(elements[i], -1.0, "pixel {i}");
            continue;
        }
        hits += 1;
        assert!(
            z[i].is_finite() && z[i] > 2.0,
            "pixel {i}: depth is Z ({})",
            z[i]
        );
        let w = [n[0][i], n[1][i], n[2][i]];
        for c in 0..3 {
            let expected = w[0] * m[c] + w[1] * m[4 + c] + w[2] * m[8 + c];
            assert!(
                (neye[c][i] - expected).abs() < 1e-4,
                "pixel {i}: Neye {:?} vs worldToCamera · N {expected} (channel {c})",
                [neye[0][i], neye[1][i], neye[2][i]]
            );
        }
        seen.insert(elements[i] as i64);
    }
    assert!(hits > 100, "{hits} hits");
    // The card faces the camera's right side: its eye-space normal is not its world one.
    assert!(
        neye[0].iter().zip(a).any(|(x, a)| *a > 0.0 && *x < -0.3),
        "Neye.X"
    );
    assert_eq!(seen, [0, 1].into(), "elementId is the face index");
}

// ---------------------------------------------------------------------------------------------
// §3 Messages

#[test]
fn warnings_carry_no_colour_codes_off_a_terminal() {
    let (dir, shot) = author(
        r#"
camera()
card("/World/Card", 1.0, 1.0, -3.0)
s = UsdRender.Settings.Define(stage, "/Render/Settings")
s.GetPrim().CreateAttribute("reel:bogus", Sdf.ValueTypeNames.Int).Set(1)
stage.SetMetadata("renderSettingsPrimPath", "/Render/Settings")
"#,
    );
    let out = dir.path().join("c.####.exr");
    let err = render(&shot, &out, &["--frames", "1", "--samples", "1"]).stderr();
    assert!(err.contains("reel:bogus"), "the warning is shown: {err}");
    assert!(
        !err.contains('\u{1b}'),
        "colour codes in piped stderr: {err:?}"
    );
}

#[test]
fn an_os_error_is_said_once() {
    let (dir, shot) = author("camera()\ncard('/World/Card', 1.0, 1.0, -3.0)");
    // A regular file where the output folder should be.
    let file = dir.path().join("taken");
    std::fs::write(&file, "not a folder").unwrap();
    let exr = file.join("x.exr");
    let err = render(&shot, &exr, &["--frames", "1", "--samples", "1"]).failure();
    assert_eq!(err.matches("os error").count(), 1, "{err}");
    let reel_file = file.join("x.reel");
    let err = reel(&[
        "flatten".as_ref(),
        shot.as_os_str(),
        "-o".as_ref(),
        reel_file.as_os_str(),
    ])
    .failure();
    assert_eq!(err.matches("os error").count(), 1, "{err}");
    let missing = dir.path().join("missing.reel");
    let err = reel(&["inspect".as_ref(), missing.as_os_str()]).failure();
    assert_eq!(err.matches("os error").count(), 1, "{err}");
    assert!(err.contains("missing.reel"), "{err}");
}

#[test]
fn frames_outside_the_stage_range_are_warned_about() {
    let (dir, shot) = author("camera()\ncard('/World/Card', 1.0, 1.0, -3.0)");
    let out = dir.path().join("o.####.exr");
    let err = render(&shot, &out, &["--frames", "4:7", "--samples", "1"]).stderr();
    let warning = err
        .lines()
        .find(|l| l.contains("outside"))
        .unwrap_or_else(|| panic!("no warning about frames 6 and 7: {err}"));
    assert!(
        warning.contains("6")
            && warning.contains("7")
            && warning.contains("1")
            && warning.contains("5"),
        "the warning names the frames and the stage's range 1 to 5: {warning}"
    );
}
