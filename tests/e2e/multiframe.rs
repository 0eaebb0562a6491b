//! The multi-frame pass through `reel render`: the default, farm chunks with handles that give
//! the whole range's bits, the reuse statistics in the EXR header.

use std::path::Path;

use crate::util::*;

/// `reel render` of the demo shot at a tiny size, window ±2, with `extra` flags.
fn render(out: &Path, frames: &str, extra: &[&str]) -> String {
    let mut with_window = vec!["--window", "2"];
    with_window.extend(extra);
    render_with(out, frames, &with_window)
}

/// `reel render` of the demo shot at a tiny size with `extra` flags.
fn render_with(out: &Path, frames: &str, extra: &[&str]) -> String {
    render_shot(&root().join("pipeline/demo/shot.usda"), out, frames, extra)
}

/// `reel render` of `shot` at a tiny size with `extra` flags.
fn render_shot(shot: &Path, out: &Path, frames: &str, extra: &[&str]) -> String {
    let pattern = out.join("f.$F4.exr");
    let mut args: Vec<&std::ffi::OsStr> = vec![
        "render".as_ref(),
        shot.as_os_str(),
        "-o".as_ref(),
        pattern.as_os_str(),
        "--frames".as_ref(),
        frames.as_ref(),
        "--res".as_ref(),
        "24".as_ref(),
        "14".as_ref(),
        "--samples".as_ref(),
        "2".as_ref(),
        "-v".as_ref(),
    ];
    args.extend(extra.iter().map(|a| a.as_ref() as &std::ffi::OsStr));
    let run = reel(&args);
    run.success();
    run.stderr()
}

/// The pixels of every channel of an EXR, as the reference OpenEXR library reads them, and its
/// header's reuse statistics.
fn read(path: &Path) -> serde_json::Value {
    let script = r#"
import json, sys, numpy as np, OpenEXR
p = OpenEXR.File(sys.argv[1]).parts[0]
h = p.header
print(json.dumps({
    "pixels": {k: c.pixels.astype(np.float64).ravel().tolist() for k, c in sorted(p.channels.items())},
    "window": str(h.get("reel/reuseWindow")),
    "survived": str(h.get("reel/reuseSurvived")),
    "effective": str(h.get("reel/effectiveSamples")),
}))
"#;
    python_json(&["-c".as_ref(), script.as_ref(), path.as_ref()])
}

/// Writes `name` in `dir`: an override layer over the demo shot holding `body` (USDA prims).
fn demo_override(dir: &Path, name: &str, body: &str) -> std::path::PathBuf {
    let shot = dir.join(name);
    std::fs::write(
        &shot,
        format!(
            "#usda 1.0\n(\n    subLayers = [@{}@]\n)\n\n{body}\n",
            root().join("pipeline/demo/shot.usda").display()
        ),
    )
    .unwrap();
    shot
}

/// Asserts that `frames` rendered into `whole` and into `chunks` have the same pixels and the
/// same reuse statistics in their headers.
fn assert_chunks_agree(whole: &Path, chunks: &Path, frames: std::ops::RangeInclusive<u32>) {
    for f in frames {
        let name = format!("f.{f:04}.exr");
        let (a, b) = (read(&whole.join(&name)), read(&chunks.join(&name)));
        assert!(
            a["pixels"] == b["pixels"],
            "frame {f}: a chunk's pixels differ from the whole range's"
        );
        for key in ["window", "survived", "effective"] {
            assert_eq!(a[key], b[key], "frame {f}: {key}");
        }
    }
}

/// Renders `shot`'s frames 3-10 with `flags` into `DIR/whole`, and returns that folder.
fn whole_range(dir: &Path, shot: &Path, flags: &[&str]) -> std::path::PathBuf {
    let whole = dir.join("whole");
    render_shot(shot, &whole, "3:10", flags);
    whole
}

/// Renders `shot`'s frames 3-10 as the chunks 3:6 and 7:10 with `flags` into `chunks`, and
/// asserts they agree with `whole` ([`whole_range`]).
fn chunks_match(whole: &Path, shot: &Path, chunks: &Path, flags: &[&str]) {
    render_shot(shot, chunks, "3:6", flags);
    render_shot(shot, chunks, "7:10", flags);
    assert_chunks_agree(whole, chunks, 3..=10);
}

/// The effective samples per pixel in the header of frame `f` under `dir`.
fn effective(dir: &Path, f: u32) -> f64 {
    let h = read(&dir.join(format!("f.{f:04}.exr")));
    h["effective"].as_str().unwrap().parse().unwrap()
}

#[test]
fn chunks_with_handles_give_the_whole_ranges_frames() {
    let dir = tempfile::tempdir().unwrap();
    let (whole, chunks) = (dir.path().join("whole"), dir.path().join("chunks"));
    let log = render(&whole, "3:10", &["--handles", "2"]);
    assert!(log.contains("multi-frame pass"), "{log}");
    render(&chunks, "3:6", &["--handles", "2"]);
    render(&chunks, "7:10", &["--handles", "2"]);
    // Handles are rendered, never written.
    let mut names: Vec<String> = std::fs::read_dir(&chunks)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let expected: Vec<String> = (3..=10).map(|f| format!("f.{f:04}.exr")).collect();
    assert_eq!(names, expected);
    for f in [3, 6, 7, 10] {
        let name = format!("f.{f:04}.exr");
        let (a, b) = (read(&whole.join(&name)), read(&chunks.join(&name)));
        assert!(
            a["pixels"] == b["pixels"],
            "frame {f}: a chunk's pixels differ from the whole range's"
        );
        for key in ["window", "survived", "effective"] {
            assert_eq!(a[key], b[key], "frame {f}: {key}");
        }
        assert_eq!(a["window"], "2");
        let effective: f64 = a["effective"].as_str().unwrap().parse().unwrap();
        assert!(
            effective > 2.5,
            "frame {f}: {effective} effective samples from 2 own"
        );
    }
    // Without handles the chunk's first frame is a different (still consistent) render: the
    // comparison above is not vacuous.
    let bare = dir.path().join("bare");
    render(&bare, "7:10", &[]);
    assert!(read(&bare.join("f.0007.exr"))["pixels"] != read(&whole.join("f.0007.exr"))["pixels"]);
}

#[test]
fn chunks_given_only_handles_agree_without_a_window() {
    // A farm that gives each chunk the same --handles and no --window: every chunk reuses
    // across its handles, so the chunks agree with the whole range bit for bit (the
    // motion-based default depends on the frames a run holds and would differ between them).
    let dir = tempfile::tempdir().unwrap();
    // The demo shot as a farm without `reel:window` meets it: an override layer blocks it.
    let shot = demo_override(
        dir.path(),
        "no_window.usda",
        "over \"Render\"\n{\n    over \"Settings\"\n    {\n        int reel:window = None\n    }\n}",
    );
    let (whole, chunks) = (dir.path().join("whole"), dir.path().join("chunks"));
    let log = render_shot(&shot, &whole, "3:8", &["--handles", "3"]);
    assert!(log.contains("window ±3"), "{log}");
    assert!(!log.contains("less than the window"), "{log}");
    render_shot(&shot, &chunks, "3:5", &["--handles", "3"]);
    render_shot(&shot, &chunks, "6:8", &["--handles", "3"]);
    for f in [5, 6] {
        let name = format!("f.{f:04}.exr");
        let (a, b) = (read(&whole.join(&name)), read(&chunks.join(&name)));
        assert_eq!(a["window"], "3");
        assert_eq!(b["window"], "3");
        assert!(
            a["pixels"] == b["pixels"],
            "frame {f}: a chunk's pixels differ from the whole range's"
        );
    }
}

#[test]
fn a_camera_held_between_two_equal_keys_holds_still_for_the_pass() {
    // The demo's camera moves over frames 1-5 and is then held by one more key at frame 12
    // with the same pose, its rotation keyed with one value at frames 1 and 12: usd-core
    // interpolates between two equal keys, a last bit off from frame to frame (0.3 · a +
    // 0.7 · a is not always a). The bridge reads each stretch where every attribute holds at
    // one time, so the pass sees a still camera over frames 5-12 and reuses the polished
    // floor's narrow lobes there, and chunks agree. (A dim light blinks: light sampling changes
    // between frames, so the pass reuses narrow lobes only where the window holds still.)
    let dir = tempfile::tempdir().unwrap();
    let shot = demo_override(
        dir.path(),
        "held.usda",
        "over \"World\"\n{\n    over \"Camera\"\n    {\n        double3 xformOp:translate.timeSamples = { 1: (0.03, 1.21, 6.07), 5: (0.43, 1.23, 6.01), 12: (0.43, 1.23, 6.01) }\n        float3 xformOp:rotateXYZ.timeSamples = { 1: (-8.3, 1.7, 0.1), 12: (-8.3, 1.7, 0.1) }\n    }\n    over \"Looks\"\n    {\n        over \"Floor\"\n        {\n            over \"Surface\"\n            {\n                float inputs:roughness = 0.1\n            }\n        }\n    }\n    def SphereLight \"Blink\"\n    {\n        float inputs:intensity = 1\n        float inputs:radius = 0.05\n        double3 xformOp:translate = (1, 2, 1)\n        uniform token[] xformOpOrder = [\"xformOp:translate\"]\n        token visibility.timeSamples = { 1: \"inherited\", 2: \"invisible\", 3: \"inherited\", 4: \"invisible\", 5: \"inherited\", 6: \"invisible\", 7: \"inherited\", 8: \"invisible\", 9: \"inherited\", 10: \"invisible\", 11: \"inherited\", 12: \"invisible\", 13: \"inherited\", 14: \"invisible\", 15: \"inherited\", 16: \"invisible\", 17: \"inherited\", 18: \"invisible\", 19: \"inherited\", 20: \"invisible\", 21: \"inherited\", 22: \"invisible\", 23: \"inherited\", 24: \"invisible\" }\n    }\n}",
    );
    let flags = ["--window", "2", "--handles", "2"];
    let whole = whole_range(dir.path(), &shot, &flags);
    chunks_match(&whole, &shot, &dir.path().join("chunks"), &flags);
    for held in 7..=10 {
        assert!(
            effective(&whole, held) > 1.2 * effective(&whole, 3),
            "held frame {held}: {}, moving frame 3: {}",
            effective(&whole, held),
            effective(&whole, 3)
        );
    }
}

#[test]
fn chunks_agree_where_a_polished_floor_is_seen_by_a_camera_that_stops() {
    // The demo shot with its floor polished and a dim light that blinks (light sampling changes
    // between frames: narrow lobes are reused only by frames whose window holds still) and a camera that moves, holds still over frames 5-7, moves a step and holds
    // still from frame 8 on. With a window of ±2 frames 10-12 reuse the floor; no frame near
    // 5-7 does, but chunk 7:10's first handle, frame 5, sees a window cut short at the chunk's
    // edge (5-7) that holds still: what it judges must not reach the written frames.
    let dir = tempfile::tempdir().unwrap();
    let x = |f: i32| 0.1 * f64::from(f.min(5) + i32::from(f >= 8));
    let keys: Vec<String> = (1..=12)
        .map(|f| format!("{f}: ({:.2}, 1.2, 6)", x(f)))
        .collect();
    let shot = demo_override(
        dir.path(),
        "stop.usda",
        &format!(
            "over \"World\"\n{{\n    over \"Camera\"\n    {{\n        double3 xformOp:translate.timeSamples = {{ {} }}\n    }}\n    over \"Looks\"\n    {{\n        over \"Floor\"\n        {{\n            over \"Surface\"\n            {{\n                float inputs:roughness = 0.1\n            }}\n        }}\n    }}\n    def SphereLight \"Blink\"\n    {{\n        float inputs:intensity = 1\n        float inputs:radius = 0.05\n        double3 xformOp:translate = (1, 2, 1)\n        uniform token[] xformOpOrder = [\"xformOp:translate\"]\n        token visibility.timeSamples = {{ 1: \"inherited\", 2: \"invisible\", 3: \"inherited\", 4: \"invisible\", 5: \"inherited\", 6: \"invisible\", 7: \"inherited\", 8: \"invisible\", 9: \"inherited\", 10: \"invisible\", 11: \"inherited\", 12: \"invisible\", 13: \"inherited\", 14: \"invisible\", 15: \"inherited\", 16: \"invisible\", 17: \"inherited\", 18: \"invisible\", 19: \"inherited\", 20: \"invisible\", 21: \"inherited\", 22: \"invisible\", 23: \"inherited\", 24: \"invisible\" }}\n    }}\n}}",
            keys.join(", ")
        ),
    );
    let flags = ["--window", "2", "--handles", "2"];
    let whole = whole_range(dir.path(), &shot, &flags);
    chunks_match(&whole, &shot, &dir.path().join("chunks"), &flags);
    // A frame whose window holds still reuses its floor: more effective samples than a frame
    // whose camera moves.
    assert!(
        effective(&whole, 10) > 1.2 * effective(&whole, 3),
        "held {}, moving {}",
        effective(&whole, 10),
        effective(&whole, 3)
    );
}

#[test]
fn chunks_agree_where_something_moves_only_outside_them() {
    // The demo shot with its ball moving over frames 1-3 only, then holding still. Chunk 7:10
    // and its handles see the ball hold still; it is still stored moving (what animates is
    // read from the stage, not from a run's samples), so it is not reused there, as in the
    // whole range. Rendered from the USD per chunk, and flattened once (frames 1-12) and
    // rendered in chunks from the .reel file, the chunks give the whole range's bits, headers
    // included.
    let dir = tempfile::tempdir().unwrap();
    let shot = demo_override(
        dir.path(),
        "early.usda",
        "over \"World\"\n{\n    over \"Ball\"\n    {\n        double3 xformOp:translate.timeSamples = { 1: (0, 1.5, 0), 3: (0, 0.5, 0) }\n        float xformOp:rotateY.timeSamples = { 1: 0, 3: 90 }\n    }\n}",
    );
    let flat = dir.path().join("early.reel");
    reel(&[
        "flatten".as_ref(),
        shot.as_os_str(),
        "-o".as_ref(),
        flat.as_os_str(),
        "--frames".as_ref(),
        "1:12".as_ref(),
    ])
    .success();
    let flags = ["--window", "2", "--handles", "2"];
    let whole = whole_range(dir.path(), &shot, &flags);
    chunks_match(&whole, &shot, &dir.path().join("usd_chunks"), &flags);
    let chunks = dir.path().join("chunks");
    chunks_match(&whole, &flat, &chunks, &flags);
    let mut names: Vec<String> = std::fs::read_dir(&chunks)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let expected: Vec<String> = (3..=10).map(|f| format!("f.{f:04}.exr")).collect();
    assert_eq!(names, expected);
    // A frame the file does not hold is refused, naming the file and the frame.
    let pattern = dir.path().join("x.$F4.exr");
    let run = reel(&[
        "render".as_ref(),
        flat.as_os_str(),
        "-o".as_ref(),
        pattern.as_os_str(),
        "--frames".as_ref(),
        "11:13".as_ref(),
    ]);
    let err = run.failure();
    assert_eq!(run.output.status.code(), Some(2), "{err}");
    assert!(err.contains("early.reel holds no frame 13"), "{err}");
}

#[test]
fn reuse_off_renders_frame_by_frame() {
    let dir = tempfile::tempdir().unwrap();
    let log = render(dir.path(), "3:4", &["--reuse", "off"]);
    assert!(!log.contains("multi-frame pass"), "{log}");
    let h = read(&dir.path().join("f.0003.exr"));
    assert_eq!(h["window"], "0");
}

#[test]
fn validate_counts_the_window_s_open_films() {
    // `--validate` says the window the render would reuse across and counts its 2K + 1 open
    // films: at 1080p with every AOV they are most of the memory, so ±3 (seven films) is
    // several times frame by frame's one.
    let dir = tempfile::tempdir().unwrap();
    let shot = root().join("pipeline/demo/shot.usda");
    let out = dir.path().join("v.$F4.exr");
    let plan = |extra: &[&str]| {
        let mut args: Vec<&std::ffi::OsStr> = vec![
            "render".as_ref(),
            shot.as_os_str(),
            "-o".as_ref(),
            out.as_os_str(),
            "--validate".as_ref(),
            "--res".as_ref(),
            "1920".as_ref(),
            "1080".as_ref(),
        ];
        for a in [
            "albedo",
            "N",
            "P",
            "Z",
            "primId",
            "CryptoObject",
            "diffuse_direct",
        ] {
            args.push("--aov".as_ref());
            args.push(a.as_ref());
        }
        args.extend(extra.iter().map(|a| a.as_ref() as &std::ffi::OsStr));
        let run = reel(&args);
        run.success();
        let text = run.stdout();
        let mib: f64 = text
            .lines()
            .find_map(|l| l.strip_prefix("memory:     about "))
            .and_then(|l| l.strip_suffix(" MiB"))
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("no memory line:\n{text}"));
        (text, mib)
    };
    let (pass, pass_mib) = plan(&["--window", "3"]);
    assert!(pass.contains("window:     ±3 frames"), "{pass}");
    let (fbf, fbf_mib) = plan(&["--reuse", "off"]);
    assert!(fbf.contains("window:     none (frame by frame)"), "{fbf}");
    assert!(pass_mib > 5.0 * fbf_mib, "{pass_mib} MiB against {fbf_mib}");
    assert!(
        !dir.path().join("v.0001.exr").exists(),
        "validate wrote something"
    );
}

#[test]
fn a_flickering_light_is_reused_scaled_and_chunks_agree() {
    // The demo shot with its key light flickering (its intensity keyed frame to frame): the
    // paths it ends are the same in every frame but for its emission, so the pass reuses them
    // scaled (`temporal::reuse`), and a farm's chunks given handles (and no `reel:window`)
    // reuse across them and agree with the whole range bit for bit.
    let dir = tempfile::tempdir().unwrap();
    let flicker = |name: &str, low: f32| {
        let keys: Vec<String> = (1..=12)
            .map(|f| format!("{f}: {}", if f % 3 == 0 { low } else { 20.0 + f as f32 }))
            .collect();
        demo_override(
            dir.path(),
            name,
            &format!(
                "over \"World\"\n{{\n    over \"Key\"\n    {{\n        float inputs:intensity.timeSamples = {{ {} }}\n    }}\n}}\nover \"Render\"\n{{\n    over \"Settings\"\n    {{\n        int reel:window = None\n    }}\n}}",
                keys.join(", ")
            ),
        )
    };
    let shot = flicker("flicker.usda", 6.0);
    let flags = ["--handles", "2"];
    let whole = dir.path().join("whole");
    let log = render_shot(&shot, &whole, "3:10", &flags);
    assert!(log.contains("multi-frame pass"), "{log}");
    assert_eq!(read(&whole.join("f.0005.exr"))["window"], "2");
    chunks_match(&whole, &shot, &dir.path().join("chunks"), &flags);
    // A key that goes dark at every third frame cannot be scaled there: frame by frame.
    let dark = flicker("dark.usda", 0.0);
    let out = dir.path().join("dark");
    let log = render_shot(&dark, &out, "3:6", &flags);
    assert!(log.contains("window ±0"), "{log}");
    assert_eq!(read(&out.join("f.0004.exr"))["window"], "0");
}
