//! The harness: the `reel` binary, the project's Python, generated fixtures and
//! the real third-party scenes in `../shared/testdata/real`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

/// The workspace root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ has a parent")
        .to_path_buf()
}

/// The real scenes shipped beside the checkout.
pub fn real(rel: &str) -> PathBuf {
    root().join("../shared/testdata/real").join(rel)
}

/// The project venv's Python (with usd-core), for writing fixtures and reading pxr's answers.
pub fn python() -> PathBuf {
    std::env::var_os("REEL_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join(".venv/bin/python"))
}

/// Runs a Python script of this crate's `fixtures/` folder with `args`, panicking with its output
/// on failure.
pub fn run_python(script: &str, args: &[&Path]) {
    let out = Command::new(python())
        .arg(root().join("tests/fixtures").join(script))
        .args(args)
        .output()
        .unwrap_or_else(|e| {
            panic!(
                "running {}: {e} (run through pipeline/bootstrap.sh)",
                python().display()
            )
        });
    assert!(
        out.status.success(),
        "{script} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Runs the project's Python with `args` (`-c SCRIPT …`, or a script file and its arguments) and
/// parses what it prints as JSON, panicking with its stderr when it fails.
pub fn python_json(args: &[&std::ffi::OsStr]) -> serde_json::Value {
    let out = Command::new(python())
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("running {}: {e}", python().display()));
    assert!(
        out.status.success(),
        "python {:?} failed:\n{}",
        args.first(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "python printed no JSON ({e}):\n{}",
            String::from_utf8_lossy(&out.stdout)
        )
    })
}

/// The generated fixture shots (written once per test process).
pub fn fixtures() -> &'static Path {
    static DIR: OnceLock<tempfile::TempDir> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = tempfile::tempdir().expect("temp dir");
        run_python("make_fixtures.py", &[dir.path()]);
        dir
    })
    .path()
}

/// A finished `reel` run.
pub struct Run {
    pub output: Output,
}

impl Run {
    pub fn ok(&self) -> bool {
        self.output.status.success()
    }
    pub fn stdout(&self) -> String {
        String::from_utf8_lossy(&self.output.stdout).into_owned()
    }
    pub fn stderr(&self) -> String {
        String::from_utf8_lossy(&self.output.stderr).into_owned()
    }
    /// Asserts success and returns stdout.
    pub fn success(&self) -> String {
        assert!(
            self.ok(),
            "reel failed ({}):\n{}",
            self.output.status,
            self.stderr()
        );
        self.stdout()
    }
    /// Asserts failure and returns stderr.
    pub fn failure(&self) -> String {
        assert!(
            !self.ok(),
            "reel should have failed; stdout:\n{}",
            self.stdout()
        );
        self.stderr()
    }
    pub fn json(&self) -> serde_json::Value {
        serde_json::from_str(&self.success()).expect("reel printed valid JSON")
    }
}

/// A `reel` command, ready for arguments.
pub fn reel_cmd() -> Command {
    Command::new(env!("CARGO_BIN_EXE_reel-e2e"))
}

/// Runs `reel ARGS`.
pub fn reel<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> Run {
    Run {
        output: reel_cmd().args(args).output().expect("running reel"),
    }
}

/// pxr's answers for fixture `name` (`<name>.expected.json`, written beside the shot).
pub fn expected(name: &str) -> serde_json::Value {
    let path = fixtures().join(format!("{name}.expected.json"));
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("reading {}: {e}", path.display()));
    serde_json::from_str(&text).expect("expected JSON")
}

/// `reel flatten SHOT ARGS…` into a temporary `.reel` file, loaded back: the scene exactly as the
/// renderer receives it, and reel's stderr.
pub fn flatten_with(shot: &Path, args: &[&str]) -> (renderer::SceneDesc, String) {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("shot.reel");
    let mut all: Vec<&std::ffi::OsStr> = vec![
        "flatten".as_ref(),
        shot.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
    ];
    all.extend(args.iter().map(|a| a.as_ref() as &std::ffi::OsStr));
    let run = reel(&all);
    run.success();
    let desc = renderer::SceneDesc::load(&out)
        .unwrap_or_else(|e| panic!("loading {}: {e}", out.display()));
    (desc, run.stderr())
}

/// Fixture `name` flattened by `reel flatten --frames FRAMES` ([`flatten_with`]).
pub fn flatten_fixture(name: &str, frames: &str) -> renderer::SceneDesc {
    let shot = fixtures().join(format!("{name}.usda"));
    flatten_with(&shot, &["--frames", frames]).0
}

/// The sample index of time `t` in `desc` (a frame or shutter sample the bridge must have
/// sampled).
pub fn sample_of(desc: &renderer::SceneDesc, t: f64) -> usize {
    desc.time
        .sample_index(t)
        .unwrap_or_else(|| panic!("time {t} is not sampled: {:?}", desc.time.samples))
}

/// Asserts that a Reel transform equals a 4×4 of the expected JSON (USD's row-major,
/// row-vector layout, already in Reel's world).
pub fn assert_matrix(ours: &glam::DAffine3, theirs: &serde_json::Value, what: &str) {
    let theirs: [[f64; 4]; 4] = serde_json::from_value(theirs.clone()).expect("a 4x4 matrix");
    let ours = renderer::scene::usd_matrix(ours);
    let scale = theirs.iter().flatten().fold(1.0f64, |m, v| m.max(v.abs()));
    for r in 0..4 {
        for c in 0..4 {
            assert!(
                (ours[r][c] - theirs[r][c]).abs() <= 1e-9 * scale,
                "{what}: Reel {ours:?}\n  vs pxr {theirs:?}"
            );
        }
    }
}

/// Asserts `a ≈ b` to a relative `tol` (absolute near zero).
pub fn assert_close(a: f64, b: f64, tol: f64, what: &str) {
    assert!(
        (a - b).abs() <= tol * b.abs().max(1e-3),
        "{what}: Reel {a} vs pxr {b}"
    );
}
