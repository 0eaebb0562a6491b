//! `import reel`: Reel for pipeline tools, in Python.
//!
//! - `reel.inspect(path, frames=None, camera=None) -> dict`: what `reel inspect --json` prints.
//! - `reel.render(path, output, frames=None, samples=None, aovs=None, ..., progress=None) ->
//!   dict`: renders like `reel render` (the same runner), releasing the GIL while it renders;
//!   `progress(event)` is called on the calling thread with each progress event (a dict: phase,
//!   frame, frames_done, frames, pass, percent, eta_s, samples_per_s, elapsed_s).
//! - `reel.submit(inbox, path, name=None, ...) -> str`: drops a shot into a watch folder as a
//!   folder with a `shot.json`, atomically (written under a hidden name, then renamed in).
//!
//! Errors raise `reel.UsageError`, `reel.InputError` or `reel.RenderError` (all
//! `reel.ReelError`, with `exit_code` as the CLI's) carrying the CLI's messages; an interrupt
//! (Ctrl-C) stops the render after the frame in flight, writes nothing partial, and raises
//! `KeyboardInterrupt`.
//!
//! This is the extension-module set-up of pyo3 (see `Cargo.toml`): USD shots are flattened by
//! usd-core in the host interpreter — the `reel` binary's embedded one is never started here.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use pipeline::ErrorKind;
use pipeline::ReelError as JobError;
use pipeline::job::{Integrator, JobSpec, Overrides, ShotFile};
use pipeline::progress::{Channel, Progress};
use pipeline::shot::Flattener;
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyKeyboardInterrupt};
use pyo3::prelude::*;

create_exception!(reel, ReelError, PyException, "Base class of Reel's errors.");
create_exception!(
    reel,
    UsageError,
    ReelError,
    "A wrong argument (the CLI's exit code 2)."
);
create_exception!(
    reel,
    InputError,
    ReelError,
    "A bad shot: parse or composition error, missing asset, no camera (exit 3)."
);
create_exception!(reel, RenderError, ReelError, "The render failed (exit 4).");

fn to_py(e: JobError) -> PyErr {
    let message = e.to_string();
    match e.kind() {
        ErrorKind::Usage => UsageError::new_err(message),
        ErrorKind::Input => InputError::new_err(message),
        ErrorKind::Render => RenderError::new_err(message),
        ErrorKind::Interrupted => PyKeyboardInterrupt::new_err(message),
    }
}

/// Any serde value as a Python object, through `json` (plain dicts, lists, numbers).
fn to_object<'py>(py: Python<'py>, value: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value).map_err(|e| RenderError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

fn frames_arg(frames: Option<&Bound<'_, PyAny>>) -> PyResult<Option<String>> {
    let Some(f) = frames else { return Ok(None) };
    if let Ok(s) = f.extract::<String>() {
        return Ok(Some(s));
    }
    if let Ok(n) = f.extract::<f64>() {
        return Ok(Some(n.to_string()));
    }
    let list: Vec<f64> = f.extract().map_err(|_| {
        UsageError::new_err("frames: a FrameSpec string ('1:10x2'), a number or a list of numbers")
    })?;
    Ok(Some(
        list.iter()
            .map(f64::to_string)
            .collect::<Vec<_>>()
            .join(","),
    ))
}

fn integrator_arg(name: Option<&str>) -> PyResult<Option<Integrator>> {
    match name {
        None => Ok(None),
        Some("bdpt") => Ok(Some(Integrator::Bdpt)),
        Some("pt") => Ok(Some(Integrator::Pt)),
        Some(other) => Err(UsageError::new_err(format!(
            "integrator {other:?}: expected 'bdpt' or 'pt'"
        ))),
    }
}

/// Summarises a shot: the dict `reel inspect --json` prints.
#[pyfunction]
#[pyo3(signature = (path, frames=None, camera=None))]
fn inspect<'py>(
    py: Python<'py>,
    path: PathBuf,
    frames: Option<&Bound<'py, PyAny>>,
    camera: Option<String>,
) -> PyResult<Bound<'py, PyAny>> {
    let spec = JobSpec {
        shot: path,
        frames: frames_arg(frames)?,
        camera,
        ..JobSpec::default()
    };
    let scene = pipeline::shot::load(&spec, false).map_err(to_py)?;
    to_object(py, &pipeline::inspect::Report::new(&scene))
}

/// Renders a shot to EXR files; returns what was written (`written`, `skipped`, `seconds`, …).
#[pyfunction]
#[pyo3(signature = (path, output, frames=None, samples=None, aovs=None, resolution=None,
                    camera=None, integrator=None, seed=None, threads=None, skip_existing=false,
                    allow_missing=false, progress=None))]
#[allow(clippy::too_many_arguments)]
fn render<'py>(
    py: Python<'py>,
    path: PathBuf,
    output: String,
    frames: Option<&Bound<'py, PyAny>>,
    samples: Option<u32>,
    aovs: Option<Vec<String>>,
    resolution: Option<(u32, u32)>,
    camera: Option<String>,
    integrator: Option<&str>,
    seed: Option<u32>,
    threads: Option<usize>,
    skip_existing: bool,
    allow_missing: bool,
    progress: Option<Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let spec = JobSpec {
        shot: path,
        frames: frames_arg(frames)?,
        camera,
        output,
        aovs: aovs.unwrap_or_default(),
        overrides: Overrides {
            resolution: resolution.map(|(w, h)| [w, h]),
            samples,
            integrator: integrator_arg(integrator)?,
            seed,
            threads,
            ..Overrides::default()
        },
        skip_existing,
        allow_missing,
        ..JobSpec::default()
    };
    let cancel = AtomicBool::new(false);
    let (tx, rx) = std::sync::mpsc::channel::<Progress>();
    let sink = Channel(std::sync::Mutex::new(tx));
    // Behind a lock only to be `Sync` for `detach`: this thread alone receives.
    let rx = std::sync::Mutex::new(rx);
    let mut interrupt: Option<PyErr> = None;
    let result = std::thread::scope(|s| {
        let job = s.spawn(|| {
            let r = pipeline::render::run_job(&spec, &Flattener::InProcess, &sink, Some(&cancel));
            drop(sink);
            r
        });
        // The GIL is released while waiting; the callback and signal checks run with it.
        loop {
            let event = py.detach(|| {
                rx.lock()
                    .unwrap_or_else(|e| e.into_inner())
                    .recv_timeout(Duration::from_millis(50))
            });
            match event {
                Ok(e) => {
                    if let Some(cb) = progress.as_ref().filter(|_| interrupt.is_none()) {
                        if let Err(err) = to_object(py, &e).and_then(|d| cb.call1((d,))) {
                            cancel.store(true, Ordering::SeqCst);
                            interrupt.get_or_insert(err);
                        }
                    }
                }
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {}
                Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => break,
            }
            if interrupt.is_none()
                && let Err(err) = py.check_signals()
            {
                cancel.store(true, Ordering::SeqCst);
                interrupt = Some(err);
            }
        }
        job.join()
    });
    if let Some(err) = interrupt {
        return Err(err);
    }
    match result {
        Ok(r) => to_object(py, &r.map_err(to_py)?),
        Err(_) => Err(RenderError::new_err(
            "the render thread panicked (please report it)",
        )),
    }
}

/// Drops `path` into the watch folder `inbox` as a shot folder with a `shot.json`, atomically
/// (built under a hidden name, renamed in). Returns the folder's path.
#[pyfunction]
#[pyo3(signature = (inbox, path, name=None, frames=None, samples=None, aovs=None,
                    resolution=None, camera=None, output=None))]
#[allow(clippy::too_many_arguments)]
fn submit(
    inbox: PathBuf,
    path: PathBuf,
    name: Option<String>,
    frames: Option<&Bound<'_, PyAny>>,
    samples: Option<u32>,
    aovs: Option<Vec<String>>,
    resolution: Option<(u32, u32)>,
    camera: Option<String>,
    output: Option<String>,
) -> PyResult<String> {
    if !inbox.is_dir() {
        return Err(UsageError::new_err(format!(
            "{}: the inbox is not a folder",
            inbox.display()
        )));
    }
    let shot = std::path::absolute(&path)
        .map_err(|e| UsageError::new_err(format!("{}: {e}", path.display())))?;
    if !shot.is_file() {
        return Err(InputError::new_err(format!(
            "{}: no such file",
            shot.display()
        )));
    }
    let stem = shot
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = pipeline::daemon::inbox::sanitise(name.as_deref().unwrap_or(&stem));
    let file = ShotFile {
        shot: Some(shot),
        frames: frames_arg(frames)?,
        camera,
        settings: Overrides {
            samples,
            resolution: resolution.map(|(w, h)| [w, h]),
            ..Overrides::default()
        },
        aovs: aovs.unwrap_or_default(),
        output,
        ..ShotFile::default()
    };
    let text = serde_json::to_vec_pretty(&file).map_err(|e| RenderError::new_err(e.to_string()))?;
    let io =
        |e: std::io::Error| RenderError::new_err(format!("submitting to {}: {e}", inbox.display()));
    let staging = tempfile::Builder::new()
        .prefix(&format!(".{name}."))
        .suffix(".tmp")
        .tempdir_in(&inbox)
        .map_err(io)?;
    renderer::fs::write_bytes_atomic(&staging.path().join("shot.json"), &text).map_err(io)?;
    let mut target = inbox.join(&name);
    let mut k = 1;
    while std::fs::symlink_metadata(&target).is_ok() {
        target = inbox.join(format!("{name}_{k}"));
        k += 1;
    }
    let staged = staging.keep();
    std::fs::rename(&staged, &target).map_err(io)?;
    Ok(target.to_string_lossy().into_owned())
}

#[pymodule]
fn reel(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_function(wrap_pyfunction!(inspect, m)?)?;
    m.add_function(wrap_pyfunction!(render, m)?)?;
    m.add_function(wrap_pyfunction!(submit, m)?)?;
    m.add("ReelError", py.get_type::<ReelError>())?;
    for (cls, kind) in [
        (py.get_type::<UsageError>(), ErrorKind::Usage),
        (py.get_type::<InputError>(), ErrorKind::Input),
        (py.get_type::<RenderError>(), ErrorKind::Render),
    ] {
        cls.setattr("exit_code", kind.exit_code())?;
        m.add(cls.name()?.to_string(), cls)?;
    }
    Ok(())
}
