//! `reel render` as farm tools drive it (issue 12 §1): husk-style flags, padding patterns,
//! `--skip-existing`, `--validate`, the exit code of each failure class, progress lines and
//! SIGTERM.

use std::path::{Path, PathBuf};
use std::process::Stdio;

use crate::util::*;

/// The demo shot made tiny: `frames` frames at 16×9, 1 sample per pixel, path tracing.
pub fn tiny_shot(dir: &Path, name: &str, frames: u32) -> PathBuf {
    let text = pipeline::commands::DEMO_SHOT
        .replace("endTimeCode = 24", &format!("endTimeCode = {frames}"))
        .replace("int2 resolution = (320, 180)", "int2 resolution = (16, 9)")
        .replace("int reel:samples = 16", "int reel:samples = 1")
        .replace(
            "token reel:integrator = \"bdpt\"",
            "token reel:integrator = \"pt\"",
        );
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// A shot whose material reads a texture file that does not exist.
pub fn missing_texture_shot(dir: &Path) -> PathBuf {
    let path = dir.join("missing_tex.usda");
    std::fs::write(
        &path,
        r#"#usda 1.0
(
    startTimeCode = 1
    endTimeCode = 1
    upAxis = "Y"
)
def Camera "Cam"
{
    double3 xformOp:translate = (0, 0, 5)
    uniform token[] xformOpOrder = ["xformOp:translate"]
}
def Mesh "Card" (prepend apiSchemas = ["MaterialBindingAPI"])
{
    int[] faceVertexCounts = [4]
    int[] faceVertexIndices = [0, 1, 2, 3]
    point3f[] points = [(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)]
    texCoord2f[] primvars:st = [(0, 0), (1, 0), (1, 1), (0, 1)] (interpolation = "vertex")
    rel material:binding = </Mat>
}
def Material "Mat"
{
    token outputs:surface.connect = </Mat/PBR.outputs:surface>
    def Shader "PBR"
    {
        uniform token info:id = "UsdPreviewSurface"
        color3f inputs:diffuseColor.connect = </Mat/Tex.outputs:rgb>
        token outputs:surface
    }
    def Shader "Tex"
    {
        uniform token info:id = "UsdUVTexture"
        asset inputs:file = @./textures/brick_missing.png@
        float3 outputs:rgb
    }
}
def DistantLight "Sun"
{
    float inputs:intensity = 3
}
"#,
    )
    .unwrap();
    path
}

fn exr_names(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .map(|d| {
            d.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    names
}

/// Every file of `paths` opens with the reference OpenEXR library and has all its pixels.
pub fn assert_whole_exrs(paths: &[PathBuf]) {
    let script = r#"
import json, sys, OpenEXR
ok = []
for p in sys.argv[1:]:
    f = OpenEXR.File(p)
    px = f.parts[0].channels["RGBA"].pixels
    ok.append(int(px.shape[0] * px.shape[1]))
print(json.dumps(ok))
"#;
    let mut args: Vec<&std::ffi::OsStr> = vec!["-c".as_ref(), script.as_ref()];
    args.extend(paths.iter().map(|p| p.as_os_str()));
    let v = python_json(&args);
    assert_eq!(v.as_array().unwrap().len(), paths.len());
    assert!(
        v.as_array().unwrap().iter().all(|n| n.as_u64() > Some(0)),
        "{v}"
    );
}

#[test]
fn husk_flags_and_every_padding_pattern() {
    let dir = tempfile::tempdir().unwrap();
    let shot = tiny_shot(dir.path(), "shot.usda", 6);
    // husk's start/count/step, camera, samples and a printf pattern.
    let out = dir.path().join("husk/a.%04d.exr");
    reel(&[
        "render".as_ref(),
        shot.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "-f".as_ref(),
        "2".as_ref(),
        "-n".as_ref(),
        "3".as_ref(),
        "-i".as_ref(),
        "2".as_ref(),
        "-c".as_ref(),
        "/World/Camera".as_ref(),
        "-p".as_ref(),
        "1".as_ref(),
        "--make-output-path".as_ref(),
        "--reuse".as_ref(),
        "off".as_ref(),
        "--window".as_ref(),
        "4".as_ref(),
        "--handles".as_ref(),
        "1".as_ref(),
    ])
    .success();
    assert_eq!(
        exr_names(&dir.path().join("husk")),
        ["a.0002.exr", "a.0004.exr", "a.0006.exr"]
    );
    // A camera that is not there is bad input, naming it.
    let run = reel(&[
        "render".as_ref(),
        shot.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "-f".as_ref(),
        "1".as_ref(),
        "-c".as_ref(),
        "/World/Nope".as_ref(),
    ]);
    assert_eq!(run.output.status.code(), Some(3), "{}", run.stderr());
    assert!(run.stderr().contains("/World/Nope"), "{}", run.stderr());
    // `$F`, `$F4`, `####`: one flattened .reel, four patterns.
    let reel_file = dir.path().join("shot.reel");
    reel(&[
        "flatten".as_ref(),
        shot.as_os_str(),
        "-o".as_ref(),
        reel_file.as_os_str(),
        "--frames".as_ref(),
        "9:10".as_ref(),
    ])
    .success();
    for (pattern, names) in [
        ("f.$F.exr", ["f.9.exr", "f.10.exr"]),
        ("f.$F4.exr", ["f.0009.exr", "f.0010.exr"]),
        ("f.####.exr", ["f.0009.exr", "f.0010.exr"]),
        ("f.%03d.exr", ["f.009.exr", "f.010.exr"]),
    ] {
        let sub = dir.path().join(format!("p{}", pattern.len()));
        let _ = std::fs::remove_dir_all(&sub);
        reel(&[
            "render".as_ref(),
            reel_file.as_os_str(),
            "-o".as_ref(),
            sub.join(pattern).as_os_str(),
        ])
        .success();
        let mut want: Vec<String> = names.iter().map(|s| s.to_string()).collect();
        want.sort();
        assert_eq!(exr_names(&sub), want, "{pattern}");
    }
}

#[test]
fn skip_existing_leaves_finished_frames_alone() {
    let dir = tempfile::tempdir().unwrap();
    let shot = tiny_shot(dir.path(), "shot.usda", 3);
    let pattern = dir.path().join("out/s.####.exr");
    let args = |extra: &[&str]| {
        let mut a: Vec<std::ffi::OsString> = vec![
            "render".into(),
            shot.clone().into(),
            "-o".into(),
            pattern.clone().into(),
        ];
        a.extend(extra.iter().map(|s| s.into()));
        a
    };
    reel(&args(&[])).success();
    let kept = dir.path().join("out/s.0001.exr");
    let before = std::fs::metadata(&kept).unwrap().modified().unwrap();
    std::fs::remove_file(dir.path().join("out/s.0002.exr")).unwrap();
    std::thread::sleep(std::time::Duration::from_millis(20));
    let run = reel(&args(&["--skip-existing"]));
    run.success();
    assert!(
        run.stderr()
            .contains("rendered 1 frame(s) (2 existing, skipped)"),
        "{}",
        run.stderr()
    );
    assert_eq!(
        std::fs::metadata(&kept).unwrap().modified().unwrap(),
        before
    );
    assert!(dir.path().join("out/s.0002.exr").is_file());
    // Without the flag every frame is rendered again.
    reel(&args(&[])).success();
    assert_ne!(
        std::fs::metadata(&kept).unwrap().modified().unwrap(),
        before
    );
}

#[test]
fn validate_names_a_missing_texture_and_renders_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let shot = missing_texture_shot(dir.path());
    let out = dir.path().join("out/v.####.exr");
    let run = reel(&[
        "render".as_ref(),
        shot.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--validate".as_ref(),
        "--aov".as_ref(),
        "albedo".as_ref(),
    ]);
    assert_eq!(run.output.status.code(), Some(3), "{}", run.stderr());
    let plan = run.stdout();
    for want in [
        "camera:     /Cam",
        "frames:     1",
        "aovs:       beauty, albedo",
        "memory:",
        "brick_missing.png",
    ] {
        assert!(plan.contains(want), "{want} not in the plan:\n{plan}");
    }
    assert!(plan.contains("v.0001.exr"), "{plan}");
    assert!(!dir.path().join("out").exists(), "validate wrote something");
    // Rendering fails the same way; --allow-missing warns and renders.
    let run = reel(&[
        "render".as_ref(),
        shot.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
    ]);
    assert_eq!(run.output.status.code(), Some(3));
    assert!(run.stderr().contains("brick_missing.png") && run.stderr().contains("--allow-missing"));
    let run = reel(&[
        "render".as_ref(),
        shot.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--allow-missing".as_ref(),
        "--res".as_ref(),
        "8".as_ref(),
        "8".as_ref(),
        "-p".as_ref(),
        "1".as_ref(),
    ]);
    run.success();
    assert!(
        run.stderr().contains("brick_missing.png"),
        "warned: {}",
        run.stderr()
    );
    assert!(dir.path().join("out/v.0001.exr").is_file());
}

#[test]
fn each_failure_class_has_its_exit_code() {
    let dir = tempfile::tempdir().unwrap();
    let shot = tiny_shot(dir.path(), "shot.usda", 2);
    let out = dir.path().join("o.####.exr");
    let code = |args: &[&std::ffi::OsStr]| {
        let run = reel(args);
        (run.output.status.code(), run.stderr())
    };
    let r = |extra: &[&str]| {
        let mut a: Vec<std::ffi::OsString> = vec![
            "render".into(),
            shot.clone().into(),
            "-o".into(),
            out.clone().into(),
        ];
        a.extend(extra.iter().map(|s| s.into()));
        a
    };
    let os = |v: &[std::ffi::OsString]| -> (Option<i32>, String) {
        let refs: Vec<&std::ffi::OsStr> = v.iter().map(|s| s.as_os_str()).collect();
        code(&refs)
    };
    // Usage: 2 (clap's own, and Reel's checks of values).
    for extra in [
        &["--no-such-flag"][..],
        &["--frames", "1:x"],
        &["--samples", "0"],
        &["--reuse", "maybe"],
    ] {
        let (c, err) = os(&r(extra));
        assert_eq!(c, Some(2), "{extra:?}: {err}");
    }
    let (c, err) = os(&[
        "render".into(),
        shot.clone().into(),
        "-o".into(),
        dir.path().join("one.exr").into(),
    ]);
    assert_eq!(c, Some(2), "two frames into one file: {err}");
    // Bad input: 3 (a parse error, no camera).
    let broken = dir.path().join("broken.usda");
    std::fs::write(&broken, "#usda 1.0\n def Xform \"A\" {{{").unwrap();
    let (c, err) = os(&[
        "render".into(),
        broken.clone().into(),
        "-o".into(),
        out.clone().into(),
    ]);
    assert_eq!(c, Some(3), "{err}");
    assert!(err.contains("broken.usda"), "{err}");
    let camless = dir.path().join("camless.usda");
    std::fs::write(&camless, "#usda 1.0\ndef Sphere \"Ball\"\n{\n}\n").unwrap();
    let (c, err) = os(&[
        "render".into(),
        camless.into(),
        "-o".into(),
        out.clone().into(),
    ]);
    assert_eq!(c, Some(3), "{err}");
    // Render failure: 4 (the output folder cannot be made: a file is in the way).
    std::fs::write(dir.path().join("blocker"), "").unwrap();
    let (c, err) = os(&[
        "render".into(),
        shot.clone().into(),
        "-o".into(),
        dir.path().join("blocker/o.####.exr").into(),
    ]);
    assert_eq!(c, Some(4), "{err}");
    assert!(err.contains("blocker"), "{err}");
}

#[test]
fn alf_and_json_progress_lines_parse_and_reach_100() {
    let dir = tempfile::tempdir().unwrap();
    let shot = tiny_shot(dir.path(), "shot.usda", 3);
    let out = dir.path().join("o.####.exr");
    let run = reel(&[
        "render".as_ref(),
        shot.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--progress".as_ref(),
        "alf".as_ref(),
    ]);
    let stdout = run.success();
    let pct: Vec<u32> = stdout
        .lines()
        .map(|l| {
            l.strip_prefix("ALF_PROGRESS ")
                .and_then(|r| r.strip_suffix('%'))
                .and_then(|n| n.parse().ok())
                .unwrap_or_else(|| panic!("not an ALF line: {l:?}"))
        })
        .collect();
    assert!(pct.windows(2).all(|w| w[0] < w[1]), "{pct:?}");
    assert_eq!(pct.last(), Some(&100));
    assert!(pct.len() >= 3, "{pct:?}");
    let run = reel(&[
        "render".as_ref(),
        shot.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--progress".as_ref(),
        "json".as_ref(),
    ]);
    let events: Vec<serde_json::Value> = run
        .success()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect();
    let last = events.last().unwrap();
    assert_eq!(last["phase"], "done");
    assert_eq!(last["percent"], 100.0);
    assert_eq!(last["frames_done"], 3);
    let rendering: Vec<&serde_json::Value> = events
        .iter()
        .filter(|e| e["phase"] == "rendering")
        .collect();
    assert!(rendering.iter().all(|e| {
        e["frame"]
            .as_f64()
            .is_some_and(|f| (1.0..=3.0).contains(&f))
    }));
    let done: Vec<u64> = rendering
        .iter()
        .map(|e| e["frames_done"].as_u64().unwrap())
        .collect();
    assert!(
        done.windows(2).all(|w| w[0] <= w[1]) && done.last() == Some(&3),
        "{done:?}"
    );
    assert!(
        rendering
            .iter()
            .all(|e| e["pass"] == 0 && e.get("eta_s").is_some())
    );
    assert!(
        rendering
            .iter()
            .any(|e| e["samples_per_s"].as_f64().is_some_and(|s| s > 0.0))
    );
}

#[test]
fn sigterm_stops_cleanly_with_130_and_no_partial_frame() {
    let dir = tempfile::tempdir().unwrap();
    let shot = tiny_shot(dir.path(), "shot.usda", 40);
    let outdir = dir.path().join("out");
    let mut child = reel_cmd()
        .args(["render".as_ref(), shot.as_os_str(), "-o".as_ref()])
        .arg(outdir.join("s.####.exr"))
        .args(["--res", "96", "54", "-p", "4", "--progress", "json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait for the second frame to start, then stop it.
    let stdout = child.stdout.take().unwrap();
    let mut lines = std::io::BufRead::lines(std::io::BufReader::new(stdout));
    for line in lines.by_ref() {
        let v: serde_json::Value = serde_json::from_str(&line.unwrap()).unwrap();
        if v["frames_done"].as_u64() >= Some(2) {
            break;
        }
    }
    let kill = std::process::Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    for _ in lines {}
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130));
    let names = exr_names(&outdir);
    assert!(names.len() >= 2 && names.len() < 40, "{names:?}");
    assert!(
        names
            .iter()
            .all(|n| n.starts_with("s.") && n.ends_with(".exr")),
        "temporaries left: {names:?}"
    );
    let files: Vec<PathBuf> = names.iter().map(|n| outdir.join(n)).collect();
    assert_whole_exrs(&files);
}

#[test]
fn settings_prim_logs_and_quiet() {
    let dir = tempfile::tempdir().unwrap();
    let shot = tiny_shot(dir.path(), "shot.usda", 1);
    // A second RenderSettings prim at another resolution.
    let text = std::fs::read_to_string(&shot).unwrap().replacen(
        "def Scope \"Render\"\n{",
        "def Scope \"Render\"\n{\n    def RenderSettings \"Small\"\n    {\n        rel camera = \
         </World/Camera>\n        int2 resolution = (4, 2)\n        int reel:samples = 1\n    }",
        1,
    );
    assert!(text.contains("\"Small\""));
    std::fs::write(&shot, text).unwrap();
    let out = dir.path().join("o.####.exr");
    let log = dir.path().join("reel.log");
    let render = |extra: &[&str]| {
        let mut a: Vec<std::ffi::OsString> = vec![
            "render".into(),
            shot.clone().into(),
            "-o".into(),
            out.clone().into(),
        ];
        a.extend(extra.iter().map(|s| s.into()));
        reel(&a)
    };
    // `-s` picks the RenderSettings prim (here a second one at another resolution); a path
    // that is not one is refused as bad input, naming it and the stage's prims.
    render(&["-s", "/Render/Settings"]).success();
    render(&["-s", "/Render/Small"]).success();
    let size = std::fs::metadata(dir.path().join("o.0001.exr"))
        .unwrap()
        .len();
    render(&["-s", "/Render/Settings"]).success();
    assert_ne!(
        size,
        std::fs::metadata(dir.path().join("o.0001.exr"))
            .unwrap()
            .len(),
        "-s /Render/Small rendered the default settings"
    );
    let run = render(&["-s", "/Render/Other", "--log-file", log.to_str().unwrap()]);
    assert_eq!(run.output.status.code(), Some(3), "{}", run.stderr());
    assert!(run.stderr().contains("/Render/Other") && run.stderr().contains("/Render/Settings"));
    // The log file gets the error line too; -v adds info lines (each frame written).
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(text.contains("reel: error: -s /Render/Other"), "{text}");
    render(&["-v", "--log-file", log.to_str().unwrap()]).success();
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(
        text.contains("INFO") && text.contains("o.0001.exr"),
        "{text}"
    );
    // -q: nothing but errors on stderr (no warnings, no summary from the tracing layer).
    let missing = missing_texture_shot(dir.path());
    let run = reel(&[
        "-q".as_ref(),
        "render".as_ref(),
        missing.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--allow-missing".as_ref(),
        "--res".as_ref(),
        "8".as_ref(),
        "8".as_ref(),
    ]);
    run.success();
    assert!(!run.stderr().contains("WARN"), "{}", run.stderr());
}
