//! `reel status`, `reel retry JOB`, `reel cancel JOB`: the store, read and changed while the
//! daemon runs (each change one transaction; the daemon notices a cancelled job on its next
//! tick and stops its render).

use std::path::{Path, PathBuf};

use crate::cli::StoreArg;
use crate::error::ReelError;

use super::store::{State, Store};
use super::worker;

/// The store of `--store`, `$REEL_STORE`, else `$XDG_STATE_HOME/reel/jobs.sqlite`.
pub fn store_path(arg: &StoreArg) -> Result<PathBuf, ReelError> {
    if let Some(p) = &arg.store {
        return Ok(p.clone());
    }
    if let Some(p) = std::env::var_os("REEL_STORE") {
        return Ok(PathBuf::from(p));
    }
    let state = std::env::var_os("XDG_STATE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".local/state")))
        .ok_or_else(|| {
            ReelError::usage("--store: no HOME to put the job store under; pass --store FILE")
        })?;
    Ok(state.join("reel/jobs.sqlite"))
}

/// `reel status`.
pub fn status(store_file: &Path, json: bool) -> Result<(), ReelError> {
    if !store_file.exists() {
        return Err(ReelError::usage(format!(
            "{}: no job store here (has `reel watch` run with this --store?)",
            store_file.display()
        )));
    }
    let store = Store::open(store_file)?;
    let jobs = store.list(None)?;
    let statuses: Vec<worker::Status> = jobs
        .iter()
        .map(|j| {
            let progress = (j.state == State::Running)
                .then(|| {
                    let text =
                        std::fs::read_to_string(Path::new(&j.out_dir).join("status.json")).ok()?;
                    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
                    serde_json::from_value(v.get("progress")?.clone()).ok()
                })
                .flatten();
            worker::status_of(j, progress)
        })
        .collect();
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&statuses).unwrap_or_default()
        );
        return Ok(());
    }
    println!(
        "{:>5}  {:<10} {:>3}  {:<24} detail",
        "job", "state", "try", "shot"
    );
    for s in &statuses {
        let detail = match (&s.progress, &s.error) {
            (_, Some(e)) => e.lines().next().unwrap_or_default().to_string(),
            (Some(p), None) if s.state == State::Running => format!("{:.0}%", p.percent),
            _ => String::new(),
        };
        println!(
            "{:>5}  {:<10} {:>3}  {:<24} {detail}",
            s.job,
            s.state.as_str(),
            s.attempts,
            s.name
        );
    }
    Ok(())
}

/// `reel retry JOB`: a failed or cancelled job goes back to the queue.
pub fn retry(store_file: &Path, id: i64) -> Result<(), ReelError> {
    let mut store = Store::open(store_file)?;
    let Some(job) = store.get(id)? else {
        return Err(ReelError::usage(format!("job {id}: no such job")));
    };
    if !store.transition(
        id,
        &[State::Failed, State::Cancelled],
        State::Queued,
        "retry",
        None,
    )? {
        return Err(ReelError::usage(format!(
            "job {id} is {}; only failed or cancelled jobs can be retried",
            job.state.as_str()
        )));
    }
    eprintln!("reel: job {id} ({}) queued again", job.name);
    Ok(())
}

/// `reel cancel JOB`: a queued job is dropped, a running one stopped by its daemon.
pub fn cancel(store_file: &Path, id: i64) -> Result<(), ReelError> {
    let mut store = Store::open(store_file)?;
    let Some(job) = store.get(id)? else {
        return Err(ReelError::usage(format!("job {id}: no such job")));
    };
    if !store.transition(
        id,
        &[State::Queued, State::Running],
        State::Cancelled,
        "cancel",
        None,
    )? {
        return Err(ReelError::usage(format!(
            "job {id} is {}; only queued or running jobs can be cancelled",
            job.state.as_str()
        )));
    }
    eprintln!("reel: job {id} ({}) cancelled", job.name);
    Ok(())
}
