//! `reel watch INBOX --out DIR`: the watch-folder daemon, and `reel status|retry|cancel`.
//!
//! - [`inbox`]: what a shot is, when it is ready, names, moving shots out.
//! - [`store`]: the SQLite job store (every transition one transaction).
//! - [`worker`]: one child `reel render` per running job, its log and status JSON.
//! - [`control`]: `reel status`, `retry` and `cancel`, against the store while the daemon runs.
//!
//! The loop: `notify` events and a periodic rescan (network file systems drop events) find
//! ready shots; each becomes a queued job (a bad `shot.json` or a symlink fails at once, moved
//! to `INBOX/failed/` with a report); up to `--jobs` queued jobs run as child processes. A bad
//! shot fails its child (exit 2 or 3), never the daemon: its shot moves to `failed/` with a
//! report saying what to fix. Render failures (exit 4) are retried up to three attempts. A done
//! shot moves to `INBOX/done/`.
//!
//! Restarts: the store is the truth. On start, jobs left `running` are requeued; their next
//! attempt skips frames whose files exist (files are whole or absent: atomic writes), so a
//! killed render resumes by frame and a finished frame is never rendered twice. A done job is
//! never queued again (its fingerprint is kept), and a shot is never lost: it stays in the
//! inbox until its job is done or failed. SIGTERM/SIGINT stop the daemon gracefully: the
//! children are asked to stop, their jobs requeued, and the daemon exits 0.

pub mod control;
pub mod inbox;
pub mod store;
pub mod worker;

pub use control::{cancel, retry, status, store_path};

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crate::cli::StoreArg;
use crate::error::{ErrorKind, ReelError};
use crate::job::{JobSpec, ShotFile};

use inbox::{Entry, EntryKind, Readiness};
use store::{Job, NewJob, State, Store};
use worker::Running;

/// Attempts a job gets when its render fails for reasons outside the shot (exit 4).
const MAX_ATTEMPTS: i64 = 3;

/// `reel watch`'s flags.
#[derive(Debug, clap::Args, Clone)]
pub struct WatchArgs {
    /// The inbox folder shots are dropped into.
    pub inbox: PathBuf,
    /// The output root: each shot renders into `DIR/<shot>/`.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Shots rendered at once (a render already uses every core).
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub jobs: usize,
    /// Seconds a shot's size and modification time must stay unchanged before it is taken
    /// (without a `.ready` sentinel or an atomic rename into the inbox).
    #[arg(long, value_name = "SECS", default_value_t = 3.0)]
    pub settle: f64,
    /// Seconds between full rescans of the inbox (events can be lost on network file systems).
    #[arg(long, value_name = "SECS", default_value_t = 5.0)]
    pub rescan: f64,
    #[command(flatten)]
    pub store: StoreArg,
}

fn io_err(what: impl std::fmt::Display) -> impl Fn(std::io::Error) -> ReelError {
    move |e| ReelError::Render(anyhow::anyhow!("{what}: {e}"))
}

/// The daemon's state between ticks.
struct Daemon {
    inbox: PathBuf,
    inbox_key: String,
    out: PathBuf,
    exe: PathBuf,
    store: Store,
    readiness: Readiness,
    running: Vec<Running>,
    jobs: usize,
}

/// Runs the daemon until SIGTERM or SIGINT.
pub fn watch(args: &WatchArgs) -> Result<(), ReelError> {
    if args.jobs == 0 {
        return Err(ReelError::usage("--jobs 0: at least one job at a time"));
    }
    if args.settle.is_nan() || args.settle < 0.0 || args.rescan.is_nan() || args.rescan <= 0.0 {
        return Err(ReelError::usage(
            "--settle and --rescan take seconds (rescan above 0)",
        ));
    }
    if !args.inbox.is_dir() {
        return Err(ReelError::usage(format!(
            "{}: the inbox is not a folder",
            args.inbox.display()
        )));
    }
    std::fs::create_dir_all(&args.out)
        .map_err(io_err(format!("creating {}", args.out.display())))?;
    let inbox = args.inbox.canonicalize().map_err(io_err("the inbox"))?;
    let out = args.out.canonicalize().map_err(io_err("the output root"))?;
    let store_file = store_path(&args.store)?;
    let mut daemon = Daemon {
        inbox_key: inbox.to_string_lossy().into_owned(),
        inbox,
        out,
        exe: std::env::current_exe().map_err(io_err("finding the reel executable"))?,
        store: Store::open(&store_file)?,
        readiness: Readiness::new(Duration::from_secs_f64(args.settle)),
        running: Vec::new(),
        jobs: args.jobs,
    };
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGTERM, signal_hook::consts::SIGINT] {
        signal_hook::flag::register(sig, Arc::clone(&stop))
            .map_err(io_err("installing the signal handlers"))?;
    }
    for id in daemon.store.requeue_running(&daemon.inbox_key)? {
        tracing::warn!("job {id}: was running when the daemon stopped; requeued");
    }
    // Inbox events: renames into it mark a shot ready; any event triggers a scan.
    let (tx, rx) = std::sync::mpsc::channel();
    let mut watcher = notify::recommended_watcher(tx)
        .map_err(|e| ReelError::Render(anyhow::anyhow!("watching the inbox: {e}")))?;
    notify::Watcher::watch(
        &mut watcher,
        &daemon.inbox,
        notify::RecursiveMode::NonRecursive,
    )
    .map_err(|e| ReelError::Render(anyhow::anyhow!("watching {}: {e}", daemon.inbox.display())))?;
    eprintln!(
        "reel: watching {} → {} (store {}, {} job(s) at a time)",
        daemon.inbox.display(),
        daemon.out.display(),
        store_file.display(),
        daemon.jobs
    );
    let rescan = Duration::from_secs_f64(args.rescan);
    let mut last_scan: Option<Instant> = None;
    let mut settling = false;
    while !stop.load(Ordering::SeqCst) {
        let mut dirty = false;
        while let Ok(event) = rx.try_recv() {
            dirty = true;
            if let Ok(event) = event {
                daemon.note_event(&event);
            }
        }
        // A full rescan every --rescan; while a shot is settling, every half second.
        let every = if settling {
            rescan.min(Duration::from_millis(500))
        } else {
            rescan
        };
        if dirty || last_scan.is_none_or(|t| t.elapsed() >= every) {
            match daemon.scan() {
                Ok(s) => settling = s,
                Err(e) => tracing::error!("scanning {}: {e}", daemon.inbox.display()),
            }
            last_scan = Some(Instant::now());
        }
        daemon.reap();
        daemon.start_jobs();
        std::thread::sleep(Duration::from_millis(100));
    }
    daemon.shutdown();
    Ok(())
}

impl Daemon {
    fn note_event(&mut self, event: &notify::Event) {
        use notify::EventKind;
        use notify::event::{ModifyKind, RenameMode};
        for p in &event.paths {
            if p.parent() != Some(self.inbox.as_path()) {
                continue;
            }
            let Some(name) = p.file_name().map(|n| n.to_string_lossy().into_owned()) else {
                continue;
            };
            match event.kind {
                EventKind::Modify(ModifyKind::Name(RenameMode::To)) => {
                    self.readiness.renamed_in(&name)
                }
                EventKind::Modify(ModifyKind::Data(_)) | EventKind::Create(_) => {
                    self.readiness.written(&name)
                }
                _ => {}
            }
        }
    }

    /// Looks at every inbox entry: ready shots become jobs. True when a shot is still
    /// settling (to be looked at again soon).
    fn scan(&mut self) -> Result<bool, ReelError> {
        let mut settling = false;
        let entries = inbox::scan(&self.inbox).map_err(io_err("reading the inbox"))?;
        for entry in entries {
            let fingerprint = entry.fingerprint();
            if let Some(job) = self.store.by_fingerprint(&self.inbox_key, &fingerprint)? {
                // Left in the inbox by a daemon killed after the job ended: finish the move.
                if job.source == entry.path.to_string_lossy() {
                    match job.state {
                        State::Done => self.move_out(&job, inbox::DONE),
                        State::Failed => self.move_out(&job, inbox::FAILED),
                        _ => {}
                    }
                }
                continue;
            }
            if entry.kind != EntryKind::Symlink && !self.readiness.ready(&entry, &self.inbox) {
                settling = true;
                continue;
            }
            self.readiness.forget(&entry.file_name);
            self.pick_up(&entry, &fingerprint)?;
        }
        Ok(settling)
    }

    /// Makes `entry` a job: queued, or failed at once when it cannot be one.
    fn pick_up(&mut self, entry: &Entry, fingerprint: &str) -> Result<(), ReelError> {
        let name = inbox::shot_name(entry);
        let out_dir = self.out.join(&name);
        let source = entry.path.to_string_lossy().into_owned();
        let spec = self.spec_of(entry, &name, &out_dir);
        let out_dir_text = out_dir.to_string_lossy().into_owned();
        let (spec_text, state, error) = match &spec {
            Ok(s) => (
                serde_json::to_string(s).unwrap_or_default(),
                State::Queued,
                None,
            ),
            Err(e) => ("{}".to_string(), State::Failed, Some(e.to_string())),
        };
        let new = NewJob {
            inbox: &self.inbox_key,
            name: &name,
            source: &source,
            fingerprint,
            out_dir: &out_dir_text,
            spec: &spec_text,
        };
        let kind = spec.as_ref().err().map(|e| kind_name(e.kind()));
        let err = error.as_deref().zip(kind).map(|(e, k)| (k, e));
        let Some(id) = self.store.insert(&new, state, err)? else {
            return Ok(());
        };
        match state {
            State::Queued => tracing::info!("job {id}: {name} queued"),
            _ => {
                tracing::warn!("job {id}: {name} refused: {}", error.unwrap_or_default());
                if let Some(job) = self.store.get(id)? {
                    self.move_out(&job, inbox::FAILED);
                }
            }
        }
        Ok(())
    }

    /// The job an entry asks for, with every path checked to stay inside the output root.
    fn spec_of(&self, entry: &Entry, name: &str, out_dir: &Path) -> Result<JobSpec, ReelError> {
        let default_output = format!("{name}.####.exr");
        match entry.kind {
            EntryKind::Symlink => Err(ReelError::input(format!(
                "{}: a symbolic link; the inbox takes files and folders only (copy or move the \
                 shot in)",
                entry.file_name
            ))),
            EntryKind::File => {
                let mut spec = ShotFile::default().into_spec(entry.path.clone(), String::new());
                spec.output = out_dir.join(default_output).to_string_lossy().into_owned();
                Ok(spec)
            }
            EntryKind::Folder => {
                let text = std::fs::read_to_string(entry.path.join("shot.json"))
                    .map_err(|e| ReelError::input(format!("shot.json: {e}")))?;
                let file = ShotFile::parse(&text)?;
                // The shot is only read, so it may live anywhere (absolute paths to a show's
                // tree are common); only outputs are held inside the output root.
                let shot = match &file.shot {
                    Some(p) if p.is_absolute() => p.clone(),
                    Some(rel) => entry.path.join(rel),
                    None => only_usd_file(&entry.path)?,
                };
                let pattern = file.output.clone().unwrap_or(default_output);
                let rel =
                    inbox::contained(&pattern, "shot.json `output`").map_err(ReelError::input)?;
                let output = out_dir.join(rel).to_string_lossy().into_owned();
                Ok(file.into_spec(shot, output))
            }
        }
    }

    /// Starts queued jobs while there is room.
    fn start_jobs(&mut self) {
        while self.running.len() < self.jobs {
            let job = match self.store.claim_next(&self.inbox_key) {
                Ok(Some(job)) => job,
                Ok(None) => return,
                Err(e) => {
                    tracing::error!("{e}");
                    return;
                }
            };
            if let Err(e) = self.start(job.clone()) {
                let msg = e.to_string();
                tracing::error!("job {}: {msg}", job.id);
                let _ = self.store.transition(
                    job.id,
                    &[State::Running],
                    State::Failed,
                    "could not start",
                    Some(("render", &msg)),
                );
            }
        }
    }

    fn start(&mut self, job: Job) -> Result<(), ReelError> {
        let mut spec: JobSpec = serde_json::from_str(&job.spec)
            .map_err(|e| ReelError::Render(anyhow::anyhow!("stored job: {e}")))?;
        // A later attempt resumes: frames already on disk are whole (atomic writes).
        spec.skip_existing = job.attempts > 1;
        let out_dir =
            inbox::output_folder(&self.out, &job.name).map_err(io_err("output folder"))?;
        tracing::info!(
            "job {}: {} rendering (attempt {})",
            job.id,
            job.name,
            job.attempts
        );
        let running = Running::start(&self.exe, job, &spec, out_dir)
            .map_err(io_err("starting reel render"))?;
        self.running.push(running);
        Ok(())
    }

    /// Collects finished children and stops cancelled ones.
    fn reap(&mut self) {
        let mut i = 0;
        while i < self.running.len() {
            let id = self.running[i].job.id;
            let cancelled =
                matches!(self.store.get(id), Ok(Some(j)) if j.state == State::Cancelled);
            if cancelled {
                self.running[i].stop();
            }
            match self.running[i].try_finish() {
                Some(code) => {
                    let done = self.running.swap_remove(i);
                    self.finished(done, code);
                }
                None => i += 1,
            }
        }
    }

    /// Records how a child ended.
    fn finished(&mut self, run: Running, code: Option<i32>) {
        let id = run.job.id;
        let progress = run.progress.lock().map(|p| p.clone()).unwrap_or(None);
        let result = match code {
            Some(0) => {
                let outputs = worker::outputs(&run.out_dir);
                self.store.finish(id, &outputs).map(|_| ())
            }
            Some(c) if ErrorKind::from_exit_code(c) == Some(ErrorKind::Interrupted) => {
                // Cancelled stays cancelled; anything else (a stray signal) runs again.
                self.store
                    .transition(
                        id,
                        &[State::Running],
                        State::Queued,
                        "interrupted; requeued",
                        None,
                    )
                    .map(|_| ())
            }
            _ => {
                let kind = code
                    .and_then(ErrorKind::from_exit_code)
                    .unwrap_or(ErrorKind::Render);
                let message = worker::last_error(&run.out_dir).unwrap_or_else(|| {
                    format!("reel render ended without a message ({code:?}); see the log")
                });
                let shot_is_bad = matches!(kind, ErrorKind::Input | ErrorKind::Usage);
                if !shot_is_bad && run.job.attempts < MAX_ATTEMPTS {
                    tracing::warn!(
                        "job {id}: attempt {} failed: {message}; requeued",
                        run.job.attempts
                    );
                    self.store
                        .transition(id, &[State::Running], State::Queued, &message, None)
                        .map(|_| ())
                } else {
                    tracing::warn!("job {id}: {} failed: {message}", run.job.name);
                    self.store
                        .transition(
                            id,
                            &[State::Running],
                            State::Failed,
                            "",
                            Some((kind_name(kind), &message)),
                        )
                        .map(|_| ())
                }
            }
        };
        if let Err(e) = result {
            tracing::error!("job {id}: {e}");
        }
        if let Ok(Some(job)) = self.store.get(id) {
            worker::write_status(&run.out_dir, &worker::status_of(&job, progress));
            match job.state {
                State::Done => {
                    tracing::info!("job {id}: {} done ({} files)", job.name, job.outputs.len());
                    self.move_out(&job, inbox::DONE);
                }
                State::Failed => self.move_out(&job, inbox::FAILED),
                _ => {}
            }
        }
    }

    /// Moves a finished job's shot out of the inbox (a failed one with its report).
    fn move_out(&mut self, job: &Job, folder: &str) {
        let source = PathBuf::from(&job.source);
        if source.parent() != Some(self.inbox.as_path())
            || std::fs::symlink_metadata(&source).is_err()
        {
            return;
        }
        match inbox::move_into(&self.inbox, folder, &source) {
            Ok(moved) => {
                // The stored job follows its shot, so `reel retry` renders it where it now is.
                let spec = serde_json::from_str::<JobSpec>(&job.spec)
                    .ok()
                    .map(|mut spec| {
                        if let Ok(rel) = spec.shot.strip_prefix(&source) {
                            spec.shot = if rel.as_os_str().is_empty() {
                                moved.clone()
                            } else {
                                moved.join(rel)
                            };
                        }
                        serde_json::to_string(&spec).unwrap_or_default()
                    });
                let _ = self
                    .store
                    .set_source(job.id, &moved.to_string_lossy(), spec.as_deref());
                if folder == inbox::FAILED {
                    write_report(job, &moved);
                }
            }
            Err(e) => tracing::error!(
                "job {}: moving {} to {folder}/: {e}",
                job.id,
                source.display()
            ),
        }
    }

    /// Stops every child, requeues their jobs.
    fn shutdown(&mut self) {
        eprintln!(
            "reel: stopping: {} render(s) asked to stop",
            self.running.len()
        );
        for r in &mut self.running {
            r.stop();
        }
        for mut r in std::mem::take(&mut self.running) {
            let code = r.wait();
            self.finished(r, code);
        }
    }
}

fn kind_name(kind: ErrorKind) -> &'static str {
    match kind {
        ErrorKind::Usage => "usage",
        ErrorKind::Input => "input",
        ErrorKind::Render => "render",
        ErrorKind::Interrupted => "interrupted",
    }
}

/// The one USD file of a shot folder without `shot` in its `shot.json`.
fn only_usd_file(dir: &Path) -> Result<PathBuf, ReelError> {
    let mut found: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| ReelError::input(format!("{}: {e}", dir.display())))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.extension().is_some_and(|e| {
                matches!(
                    e.to_string_lossy().as_ref(),
                    "usd" | "usda" | "usdc" | "usdz"
                )
            })
        })
        .collect();
    found.sort();
    match found.len() {
        1 => Ok(found.remove(0)),
        0 => Err(ReelError::input(
            "shot.json names no `shot` and the folder holds no USD file",
        )),
        _ => Err(ReelError::input(format!(
            "shot.json names no `shot` and the folder holds {} USD files; say which in `shot`",
            found.len()
        ))),
    }
}

/// `<shot>.report.txt` beside a failed shot: what went wrong and what to do.
fn write_report(job: &Job, moved: &Path) {
    let report = format!(
        "Reel could not render {} (job {}, {} error).\n\n{}\n\nWhat to do: fix what the message \
         above names, then drop the shot into the inbox again, or fix it here and run `reel \
         retry {}`.\nLog: {}\n",
        job.name,
        job.id,
        job.error_kind.as_deref().unwrap_or("unknown"),
        job.error.as_deref().unwrap_or("(no message)"),
        job.id,
        Path::new(&job.out_dir).join("reel.log").display()
    );
    let name = moved
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let path = moved.with_file_name(format!("{name}.report.txt"));
    let _ = renderer::fs::write_bytes_atomic(&path, report.as_bytes());
}
