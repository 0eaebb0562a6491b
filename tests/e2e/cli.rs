//! The command line: errors a user meets, the demo, and the embedded interpreter outside the
//! project's shell.

use crate::util::{fixtures, reel, reel_cmd};

#[test]
fn missing_file_is_named() {
    let err = reel(&["inspect", "/nonexistent/shot.usda"]).failure();
    assert!(
        err.contains("/nonexistent/shot.usda") && err.contains("no such file"),
        "{err}"
    );
}

#[test]
fn non_usd_file_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("notes.txt");
    std::fs::write(&f, "hello").unwrap();
    let err = reel(&["inspect".as_ref(), f.as_os_str()]).failure();
    assert!(err.contains("not a USD file"), "{err}");
    // A file named .usda that is not USD: pxr's parse error is passed on.
    let g = dir.path().join("broken.usda");
    std::fs::write(&g, "#usda 1.0\n def Xform \"A\" {{{").unwrap();
    let err = reel(&["inspect".as_ref(), g.as_os_str()]).failure();
    assert!(err.contains("broken.usda"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

/// `reel inspect FIXTURE EXTRA...`, which must fail; its stderr.
fn inspect_fails(fixture: &str, extra: &[&str]) -> String {
    let f = fixtures().join(fixture);
    let mut args: Vec<&std::ffi::OsStr> = vec!["inspect".as_ref(), f.as_os_str()];
    args.extend(extra.iter().map(std::ffi::OsStr::new));
    reel(&args).failure()
}

#[test]
fn nan_points_are_rejected_naming_the_prim() {
    let err = inspect_fails("nan.usda", &[]);
    assert!(err.contains("/World/Bad") && err.contains("NaN"), "{err}");
}

#[test]
fn unknown_camera_names_the_flag_and_lists_cameras() {
    let err = inspect_fails("nested_yup.usda", &["--camera", "/World/Nope"]);
    assert!(
        err.contains("--camera /World/Nope") && err.contains("/World/Cam"),
        "{err}"
    );
}

#[test]
fn bad_frame_spec_is_a_clear_error() {
    let err = inspect_fails("nested_yup.usda", &["--frames", "1:x"]);
    assert!(
        err.contains("--frames") && err.contains("invalid frame spec"),
        "{err}"
    );
}

#[test]
fn flatten_round_trips_through_the_reel_file() {
    let dir = tempfile::tempdir().unwrap();
    let f = fixtures().join("instancing.usda");
    let out = dir.path().join("shot.reel");
    reel(&[
        "flatten".as_ref(),
        f.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
    ])
    .success();
    let from_usd = reel(&["inspect".as_ref(), f.as_os_str(), "--json".as_ref()]).json();
    let from_reel = reel(&["inspect".as_ref(), out.as_os_str(), "--json".as_ref()]).json();
    assert_eq!(from_usd["meshes"], from_reel["meshes"]);
    assert_eq!(from_usd["stats"], from_reel["stats"]);
    // A truncated file is refused, not misread.
    let bytes = std::fs::read(&out).unwrap();
    std::fs::write(&out, &bytes[..bytes.len() / 2]).unwrap();
    let err = reel(&["inspect".as_ref(), out.as_os_str()]).failure();
    assert!(err.contains("truncated"), "{err}");
}

/// The embedded interpreter finds usd-core without the venv's shell: no PATH to the venv, no
/// PYTHONPATH, no VIRTUAL_ENV — only what was baked in at build time.
#[test]
fn runs_outside_the_venv_shell() {
    let f = fixtures().join("nested_yup.usda");
    let out = reel_cmd()
        .env_clear()
        .env("PATH", "/usr/bin:/bin")
        .args(["inspect".as_ref(), f.as_os_str(), "--json".as_ref()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn missing_usd_core_says_how_to_install_it() {
    // Build the condition instead of assuming it: an empty venv, and a `pxr` package first on
    // the path that fails to import the way a missing one does. A base Python with usd-core
    // installed (a common studio setup) then cannot hide the message.
    let dir = tempfile::tempdir().unwrap();
    let shadow = dir.path().join("shadow");
    std::fs::create_dir_all(shadow.join("pxr")).unwrap();
    std::fs::write(
        shadow.join("pxr/__init__.py"),
        "raise ModuleNotFoundError(\"No module named 'pxr'\", name='pxr')\n",
    )
    .unwrap();
    let venv = dir.path().join("venv");
    std::fs::create_dir_all(&venv).unwrap();
    let f = fixtures().join("nested_yup.usda");
    let out = reel_cmd()
        .env_clear()
        .env("PATH", "/usr/bin:/bin")
        .env("REEL_VENV", &venv)
        .env("PYTHONPATH", &shadow)
        .args(["inspect".as_ref(), f.as_os_str()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("usd-core") && err.contains("pip install usd-core"),
        "{err}"
    );
}
