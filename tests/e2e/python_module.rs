//! The `reel` Python module (issue 12 §3): builds it into the project venv
//! (`pipeline/python/build.sh`, maturin) and runs its pytest suite, `tests/python/`.

use crate::util::*;

#[test]
fn pytest_suite_passes() {
    let root = root();
    let venv = python()
        .parent()
        .and_then(|b| b.parent())
        .expect("the venv of the project's python")
        .to_path_buf();
    let build = std::process::Command::new(root.join("pipeline/python/build.sh"))
        .env("REEL_VENV", &venv)
        .output()
        .expect("running pipeline/python/build.sh");
    assert!(
        build.status.success(),
        "building the Python module failed:\n{}{}",
        String::from_utf8_lossy(&build.stdout),
        String::from_utf8_lossy(&build.stderr)
    );
    let run = std::process::Command::new(python())
        .args(["-m", "pytest", "-q", "-p", "no:cacheprovider"])
        .arg(root.join("tests/python"))
        .current_dir(&root)
        .output()
        .expect("running pytest");
    let out = String::from_utf8_lossy(&run.stdout);
    eprintln!("{out}");
    assert!(
        run.status.success(),
        "pytest failed:\n{out}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(out.contains(" passed"), "pytest ran no test:\n{out}");
}
