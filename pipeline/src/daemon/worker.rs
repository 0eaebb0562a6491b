//! One running job: a child `reel render --job FILE --progress json`, its log and status JSON.
//!
//! The child's standard input is a pipe the daemon holds and never writes: closing it (cancel,
//! graceful shutdown) or the daemon dying (even by SIGKILL) makes the child stop after the
//! frame write in flight, exit 130, with nothing partial on disk (see [`crate::interrupt`]).
//! Its stdout is JSON progress lines, read by a thread that rewrites `status.json`; its stderr
//! is appended to the shot's `reel.log`.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::{Arc, Mutex};

use serde::Serialize;

use crate::job::JobSpec;
use crate::progress::Progress;

use super::store::{Job, State};

/// What `DIR/<shot>/status.json` holds.
#[derive(Clone, Debug, Serialize)]
pub struct Status {
    pub job: i64,
    pub name: String,
    pub state: State,
    pub attempts: i64,
    pub progress: Option<Progress>,
    pub outputs: Vec<String>,
    pub error: Option<String>,
    pub log: String,
}

/// Writes `status` as the shot's status JSON (atomically: readers never see half of it).
pub fn write_status(out_dir: &Path, status: &Status) {
    if let Ok(text) = serde_json::to_vec_pretty(status) {
        let _ = renderer::fs::write_bytes_atomic(&out_dir.join("status.json"), &text);
    }
}

/// A child render in flight.
pub struct Running {
    pub job: Job,
    pub out_dir: PathBuf,
    child: Child,
    /// Dropping it asks the child to stop.
    stdin: Option<ChildStdin>,
    pub progress: Arc<Mutex<Option<Progress>>>,
    reader: Option<std::thread::JoinHandle<()>>,
}

impl Running {
    /// Starts job `job` (its spec already rewritten for this attempt) with the `reel` at `exe`.
    pub fn start(exe: &Path, job: Job, spec: &JobSpec, out_dir: PathBuf) -> std::io::Result<Self> {
        // Temporaries a killed child left behind are never anyone's output.
        if let Ok(entries) = std::fs::read_dir(&out_dir) {
            for e in entries.flatten() {
                if renderer::fs::is_temporary(&e.file_name().to_string_lossy()) {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
        let job_file = out_dir.join(".reel-job.json");
        let text = serde_json::to_vec_pretty(spec).map_err(std::io::Error::other)?;
        renderer::fs::write_bytes_atomic(&job_file, &text)?;
        let log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(out_dir.join("reel.log"))?;
        let mut child = Command::new(exe)
            .arg("--exit-with-stdin")
            .arg("--log-file")
            .arg(out_dir.join("reel.log"))
            .arg("render")
            .arg("--job")
            .arg(&job_file)
            .arg("--progress")
            .arg("json")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::from(log))
            .env("NO_COLOR", "1")
            .spawn()?;
        let stdin = child.stdin.take();
        let progress = Arc::new(Mutex::new(None));
        let reader = child.stdout.take().map(|out| {
            let progress = Arc::clone(&progress);
            let (dir, base) = (out_dir.clone(), status_of(&job, None));
            std::thread::spawn(move || {
                for line in BufReader::new(out).lines().map_while(Result::ok) {
                    if let Ok(p) = serde_json::from_str::<Progress>(&line) {
                        let mut status = base.clone();
                        status.progress = Some(p.clone());
                        write_status(&dir, &status);
                        *progress.lock().unwrap_or_else(|e| e.into_inner()) = Some(p);
                    }
                }
            })
        });
        let running = Self {
            job,
            out_dir,
            child,
            stdin,
            progress,
            reader,
        };
        write_status(&running.out_dir, &status_of(&running.job, None));
        Ok(running)
    }

    /// Asks the child to stop (it exits 130 after any write in flight).
    pub fn stop(&mut self) {
        self.stdin = None;
    }

    /// The child's exit code once it has exited (`Some(None)`: killed by a signal).
    pub fn try_finish(&mut self) -> Option<Option<i32>> {
        match self.child.try_wait() {
            Ok(Some(status)) => {
                if let Some(r) = self.reader.take() {
                    let _ = r.join();
                }
                Some(status.code())
            }
            Ok(None) => None,
            Err(_) => Some(None),
        }
    }

    /// Waits for the child to exit.
    pub fn wait(&mut self) -> Option<i32> {
        let code = self.child.wait().ok().and_then(|s| s.code());
        if let Some(r) = self.reader.take() {
            let _ = r.join();
        }
        code
    }
}

/// The status JSON of `job` as stored, with `progress`.
pub fn status_of(job: &Job, progress: Option<Progress>) -> Status {
    Status {
        job: job.id,
        name: job.name.clone(),
        state: job.state,
        attempts: job.attempts,
        progress,
        outputs: job.outputs.clone(),
        error: job.error.clone(),
        log: Path::new(&job.out_dir)
            .join("reel.log")
            .to_string_lossy()
            .into_owned(),
    }
}

/// The last error line of a shot's log (what the child said as `reel: error: …`).
pub fn last_error(out_dir: &Path) -> Option<String> {
    let text = std::fs::read_to_string(out_dir.join("reel.log")).ok()?;
    let start = text.rfind("reel: error: ")?;
    Some(text[start + "reel: error: ".len()..].trim().to_string())
}

/// The EXR files under a shot's output folder (`shot.json` outputs may sit in subfolders; no
/// hidden files or temporaries), sorted.
pub fn outputs(out_dir: &Path) -> Vec<String> {
    let mut files = Vec::new();
    let mut stack = vec![out_dir.to_path_buf()];
    while let Some(dir) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') {
                continue;
            }
            match e.file_type() {
                Ok(t) if t.is_dir() => stack.push(e.path()),
                Ok(t) if t.is_file() && name.ends_with(".exr") => {
                    files.push(e.path().to_string_lossy().into_owned())
                }
                _ => {}
            }
        }
    }
    files.sort();
    files
}
