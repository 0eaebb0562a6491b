//! Links the embedded interpreter deliberately.
//!
//! Two CPython 3.11 builds can sit on one machine (a pyenv/python.org build and Debian's
//! `libpython3.11`, which the dynamic loader finds first). pyo3 links against the interpreter named
//! by `PYO3_PYTHON` (the project venv's python, set by `pipeline/bootstrap.sh`); the rpath below
//! makes this crate's test binaries load that same `libpython` at run time instead of whichever the
//! loader finds first. The `reel` binary's build script does the same for itself.
//!
//! `REEL_PYTHON_HOME` (that interpreter's `sys.base_prefix`) is baked in and set as the embedded
//! interpreter's home before it starts: otherwise CPython derives its home from the first
//! `python3` on PATH (Debian's, say) and loads another build's standard library.
//!
//! `REEL_DEFAULT_VENV` is baked in so the embedded interpreter can find usd-core without any
//! environment: the venv that `PYO3_PYTHON` lives in, else `<workspace>/.venv`.

use std::path::{Path, PathBuf};

fn main() {
    println!("cargo:rerun-if-env-changed=PYO3_PYTHON");
    println!("cargo:rerun-if-env-changed=REEL_VENV");
    let config = pyo3_build_config::get();
    if let Some(dir) = &config.lib_dir {
        println!("cargo:rustc-link-arg=-Wl,-rpath,{dir}");
    }
    // The interpreter's home (sys.base_prefix), so the embedded interpreter loads the standard
    // library that belongs to the linked libpython whatever `python3` is first on PATH.
    let python = std::env::var("PYO3_PYTHON").unwrap_or_else(|_| "python3".into());
    let home = std::process::Command::new(&python)
        .args(["-c", "import sys; print(sys.base_prefix)"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    println!("cargo:rustc-env=REEL_PYTHON_HOME={home}");
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap_or_default());
    let venv = std::env::var("REEL_VENV")
        .ok()
        .map(PathBuf::from)
        .or_else(|| {
            let py = PathBuf::from(std::env::var("PYO3_PYTHON").ok()?);
            let venv = py.parent()?.parent()?.to_path_buf();
            venv.join("pyvenv.cfg").exists().then_some(venv)
        })
        .unwrap_or_else(|| manifest.parent().unwrap_or(Path::new(".")).join(".venv"));
    println!("cargo:rustc-env=REEL_DEFAULT_VENV={}", venv.display());
}
