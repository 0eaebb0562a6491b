//! The embedded interpreter: finding usd-core and loading the bridge's Python modules.
//!
//! The interpreter is the libpython this crate linked (pinned by an rpath, see `build.rs`). It
//! does not know about any virtual environment, so before the first import the project venv's
//! `site-packages` is put at the front of `sys.path`: the venv named by `REEL_VENV` at run time,
//! else the one baked in at build time (`REEL_DEFAULT_VENV`). This works from any shell, with or
//! without the venv activated.

use std::ffi::CString;
use std::sync::OnceLock;

use pyo3::prelude::*;
use pyo3::types::PyModule;

use crate::error::BridgeError;

const TESSELLATE_PY: &str = include_str!("../python/reel_tessellate.py");
const SKEL_PY: &str = include_str!("../python/reel_skel.py");
const FLATTEN_PY: &str = include_str!("../python/reel_flatten.py");

const SETUP_PY: &str = r#"
import os, site, sys

def add_venv(venv):
    ver = "python%d.%d" % sys.version_info[:2]
    sp = os.path.join(venv, "lib", ver, "site-packages")
    if os.path.isdir(sp) and sp not in sys.path:
        before = list(sys.path)
        site.addsitedir(sp)
        added = [p for p in sys.path if p not in before]
        sys.path[:] = added + before
    return sp

def describe(venv, sp):
    return ("Python %s (prefix %s) looked in %s%s" % (
        sys.version.split()[0], sys.prefix, sp,
        "" if os.path.isdir(sp) else " (missing)"))
"#;

/// Starts the interpreter with its home set to the one it was built against (`REEL_PYTHON_HOME`),
/// unless the user set `PYTHONHOME` or an interpreter is already running.
///
/// Without this, CPython derives its home from the first `python3` on PATH: with a Debian
/// `/usr/bin/python3` first, a pyenv libpython would load Debian's standard library and fail in
/// odd places (numpy's import of `datetime`, for one).
#[allow(unsafe_code)]
fn initialize() -> Result<(), BridgeError> {
    use pyo3::ffi;
    let home = env!("REEL_PYTHON_HOME");
    // SAFETY: called once per process (from `with_flatten_module`'s `OnceLock`) before any other
    // use of the C API, with a config initialised by `PyConfig_InitPythonConfig` and cleared
    // after use; the C string outlives the calls that read it. The GIL that a successful
    // initialisation holds is released, as pyo3's own initialisation does.
    unsafe {
        if ffi::Py_IsInitialized() != 0 {
            return Ok(());
        }
        let mut config = std::mem::MaybeUninit::<ffi::PyConfig>::uninit();
        ffi::PyConfig_InitPythonConfig(config.as_mut_ptr());
        let mut config = config.assume_init();
        let home_c = CString::new(home).unwrap_or_default();
        if std::env::var_os("PYTHONHOME").is_none() && !home.is_empty() {
            let _ = ffi::PyConfig_SetBytesString(&mut config, &mut config.home, home_c.as_ptr());
        }
        let status = ffi::Py_InitializeFromConfig(&config);
        ffi::PyConfig_Clear(&mut config);
        if ffi::PyStatus_Exception(status) != 0 {
            let why = if status.err_msg.is_null() {
                "unknown error".to_string()
            } else {
                std::ffi::CStr::from_ptr(status.err_msg)
                    .to_string_lossy()
                    .into_owned()
            };
            return Err(BridgeError::Startup(format!(
                "the embedded Python could not start (home {home}; set PYTHONHOME to override): {why}"
            )));
        }
        ffi::PyEval_SaveThread();
    }
    Ok(())
}

/// The virtual environment the embedded interpreter takes packages from.
pub fn venv_path() -> String {
    std::env::var("REEL_VENV").unwrap_or_else(|_| env!("REEL_DEFAULT_VENV").to_string())
}

fn code(src: &str) -> Result<CString, BridgeError> {
    CString::new(src).map_err(|e| BridgeError::Internal(e.to_string()))
}

fn load_modules(py: Python<'_>) -> Result<(), BridgeError> {
    let internal = |e: PyErr| BridgeError::Internal(format_err(py, &e));
    let setup = PyModule::from_code(py, &code(SETUP_PY)?, c"reel_setup.py", c"reel_setup")
        .map_err(internal)?;
    let venv = venv_path();
    let sp: String = setup
        .call_method1("add_venv", (&venv,))
        .and_then(|v| v.extract())
        .map_err(internal)?;
    if let Err(e) = py.import("pxr.Usd") {
        let where_ = setup
            .call_method1("describe", (&venv, &sp))
            .and_then(|v| v.extract::<String>())
            .unwrap_or_default();
        return Err(BridgeError::UsdMissing {
            detail: format!("{} ({where_})", e.value(py)),
        });
    }
    let sys_modules = py
        .import("sys")
        .and_then(|s| s.getattr("modules"))
        .map_err(internal)?;
    let tess = PyModule::from_code(
        py,
        &code(TESSELLATE_PY)?,
        c"reel_tessellate.py",
        c"reel_tessellate",
    )
    .map_err(internal)?;
    sys_modules
        .set_item("reel_tessellate", tess)
        .map_err(internal)?;
    let skel = PyModule::from_code(py, &code(SKEL_PY)?, c"reel_skel.py", c"reel_skel")
        .map_err(internal)?;
    sys_modules.set_item("reel_skel", skel).map_err(internal)?;
    let flatten = PyModule::from_code(py, &code(FLATTEN_PY)?, c"reel_flatten.py", c"reel_flatten")
        .map_err(internal)?;
    sys_modules
        .set_item("reel_flatten", flatten)
        .map_err(internal)?;
    Ok(())
}

/// Whether (and how) the interpreter was started and the bridge's modules loaded.
static LOADED: OnceLock<Result<(), String>> = OnceLock::new();

/// Ends the process with `code`. Where this process started the interpreter, through
/// `os._exit` after flushing the standard streams: neither Python's finalisation nor usd-core's
/// C++ static destructors run, since tearing those down while usd-core's worker threads still
/// run could abort the process ("pure virtual method called") after it had reported its
/// result, and a parent would then read a crash instead of the exit code. Everything the
/// process writes is written and synced before it returns here.
pub fn exit_process(code: u8) -> ! {
    use std::io::Write;
    let _ = std::io::stdout().flush();
    let _ = std::io::stderr().flush();
    if matches!(LOADED.get(), Some(Ok(()))) {
        Python::attach(|py| {
            let _ = py.run(
                c"import sys\nfor s in (sys.stdout, sys.stderr):\n    s and s.flush()",
                None,
                None,
            );
            if let Ok(os) = py.import("os") {
                let _ = os.call_method1("_exit", (i32::from(code),));
            }
        });
    }
    std::process::exit(i32::from(code))
}

/// Runs `f` with the GIL held and the bridge's `reel_flatten` module loaded.
pub fn with_flatten_module<R>(
    f: impl for<'py> FnOnce(Python<'py>, &Bound<'py, PyModule>) -> Result<R, BridgeError>,
) -> Result<R, BridgeError> {
    // Starting and loading run once per process (a CPython extension such as numpy cannot be
    // imported again after a failed first import); a failure is remembered and returned to every
    // later call.
    let loaded = LOADED.get_or_init(|| {
        initialize()
            .and_then(|()| Python::attach(load_modules))
            .map_err(|e| e.to_string())
    });
    if let Err(msg) = loaded {
        return Err(BridgeError::Startup(msg.clone()));
    }
    Python::attach(|py| {
        let module = py
            .import("reel_flatten")
            .map_err(|e| BridgeError::Internal(format_err(py, &e)))?;
        f(py, &module)
    })
}

/// A Python exception with its traceback, as text, followed by its notes (`__notes__`): the
/// flattener notes there which prim, and which instances around it, it was reading.
pub fn format_err(py: Python<'_>, err: &PyErr) -> String {
    let tb = err
        .traceback(py)
        .and_then(|tb| tb.format().ok())
        .unwrap_or_default();
    let notes: Vec<String> = err
        .value(py)
        .getattr("__notes__")
        .and_then(|n| n.extract())
        .unwrap_or_default();
    let mut text = format!("{tb}{}", err.value(py));
    for note in notes {
        text.push_str("\n  ");
        text.push_str(&note);
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formatted_errors_end_with_their_notes() {
        // The flattener notes the prim (and the instances around it) on an unexpected failure.
        initialize().unwrap();
        let text = Python::attach(|py| {
            let err = py
                .run(
                    c"e = RuntimeError('boom')\ne.add_note('while reading prim /World/A/Ball')\nraise e",
                    None,
                    None,
                )
                .unwrap_err();
            format_err(py, &err)
        });
        assert!(
            text.ends_with("boom\n  while reading prim /World/A/Ball"),
            "{text}"
        );
    }
}
