//! The daemon's durable job store: one SQLite file (rusqlite, SQLite built in), WAL mode,
//! `synchronous = FULL`, every state transition one transaction that also appends to `events`.
//!
//! States: `queued → running → done | failed`, `queued | running → cancelled`,
//! `failed | cancelled → queued` (retry), `running → queued` (requeued after a restart or a
//! graceful shutdown). Transitions are conditional on the state they leave (`WHERE state =
//! 'running'`), so a `reel cancel` racing a finishing render leaves exactly one outcome, and a
//! job reaches `done` once. A job is keyed by its inbox and the shot's fingerprint (name, size,
//! modification time): the same shot seen again is not queued twice, and one whose job is done
//! is never rendered again.

use std::path::Path;

use rusqlite::{Connection, OptionalExtension, params};
use serde::Serialize;

use crate::error::ReelError;

/// A job's state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum State {
    Queued,
    Running,
    Done,
    Failed,
    Cancelled,
}

impl State {
    pub fn as_str(self) -> &'static str {
        match self {
            State::Queued => "queued",
            State::Running => "running",
            State::Done => "done",
            State::Failed => "failed",
            State::Cancelled => "cancelled",
        }
    }
    fn parse(s: &str) -> State {
        match s {
            "running" => State::Running,
            "done" => State::Done,
            "failed" => State::Failed,
            "cancelled" => State::Cancelled,
            _ => State::Queued,
        }
    }
}

/// One job as stored.
#[derive(Clone, Debug, Serialize)]
pub struct Job {
    pub id: i64,
    pub inbox: String,
    /// The sanitised shot name: its output folder under the daemon's `--out`.
    pub name: String,
    /// Where the shot is now (in the inbox, or moved to `failed/` or `done/`).
    pub source: String,
    pub fingerprint: String,
    pub out_dir: String,
    /// The job as JSON (a [`crate::job::JobSpec`]).
    pub spec: String,
    pub state: State,
    pub attempts: i64,
    pub created: f64,
    pub started: Option<f64>,
    pub finished: Option<f64>,
    pub outputs: Vec<String>,
    pub error: Option<String>,
    pub error_kind: Option<String>,
}

/// An open store.
pub struct Store {
    conn: Connection,
}

const SCHEMA: &str = "
CREATE TABLE IF NOT EXISTS jobs (
    id          INTEGER PRIMARY KEY,
    inbox       TEXT NOT NULL,
    name        TEXT NOT NULL,
    source      TEXT NOT NULL,
    fingerprint TEXT NOT NULL,
    out_dir     TEXT NOT NULL,
    spec        TEXT NOT NULL,
    state       TEXT NOT NULL CHECK (state IN ('queued','running','done','failed','cancelled')),
    attempts    INTEGER NOT NULL DEFAULT 0,
    created     REAL NOT NULL,
    started     REAL,
    finished    REAL,
    outputs     TEXT NOT NULL DEFAULT '[]',
    error       TEXT,
    error_kind  TEXT,
    UNIQUE (inbox, fingerprint)
);
CREATE TABLE IF NOT EXISTS events (
    id    INTEGER PRIMARY KEY,
    job   INTEGER NOT NULL REFERENCES jobs(id),
    state TEXT NOT NULL,
    at    REAL NOT NULL,
    note  TEXT
);
";

const COLUMNS: &str = "id, inbox, name, source, fingerprint, out_dir, spec, state, attempts, \
                       created, started, finished, outputs, error, error_kind";

fn now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

fn row_to_job(r: &rusqlite::Row<'_>) -> rusqlite::Result<Job> {
    let outputs: String = r.get(12)?;
    Ok(Job {
        id: r.get(0)?,
        inbox: r.get(1)?,
        name: r.get(2)?,
        source: r.get(3)?,
        fingerprint: r.get(4)?,
        out_dir: r.get(5)?,
        spec: r.get(6)?,
        state: State::parse(&r.get::<_, String>(7)?),
        attempts: r.get(8)?,
        created: r.get(9)?,
        started: r.get(10)?,
        finished: r.get(11)?,
        outputs: serde_json::from_str(&outputs).unwrap_or_default(),
        error: r.get(13)?,
        error_kind: r.get(14)?,
    })
}

fn db_err(path: &Path) -> impl Fn(rusqlite::Error) -> ReelError + '_ {
    move |e| ReelError::Render(anyhow::anyhow!("job store {}: {e}", path.display()))
}

fn store_err(e: rusqlite::Error) -> ReelError {
    ReelError::Render(anyhow::anyhow!("job store: {e}"))
}

/// What a new job is made of.
pub struct NewJob<'a> {
    pub inbox: &'a str,
    pub name: &'a str,
    pub source: &'a str,
    pub fingerprint: &'a str,
    pub out_dir: &'a str,
    pub spec: &'a str,
}

impl Store {
    /// Opens (creating) the store at `path`.
    pub fn open(path: &Path) -> Result<Self, ReelError> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| {
                ReelError::Render(anyhow::anyhow!("creating {}: {e}", dir.display()))
            })?;
        }
        let err = db_err(path);
        let conn = Connection::open(path).map_err(&err)?;
        conn.busy_timeout(std::time::Duration::from_secs(10))
            .map_err(&err)?;
        conn.pragma_update(None, "journal_mode", "WAL")
            .map_err(&err)?;
        conn.pragma_update(None, "synchronous", "FULL")
            .map_err(&err)?;
        conn.execute_batch(SCHEMA).map_err(&err)?;
        Ok(Self { conn })
    }

    /// Runs `f` in one immediate transaction (the write lock taken up front, so two processes
    /// never interleave a read and a write of one transition).
    fn transaction<R>(
        &mut self,
        f: impl FnOnce(&rusqlite::Transaction<'_>) -> rusqlite::Result<R>,
    ) -> Result<R, ReelError> {
        let err = store_err;
        let tx = self
            .conn
            .transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)
            .map_err(&err)?;
        let r = f(&tx).map_err(&err)?;
        tx.commit().map_err(&err)?;
        Ok(r)
    }

    /// Queues a new job, or returns `None` when the inbox already has one for this fingerprint.
    pub fn insert(
        &mut self,
        job: &NewJob<'_>,
        state: State,
        error: Option<(&str, &str)>,
    ) -> Result<Option<i64>, ReelError> {
        self.transaction(|tx| {
            let t = now();
            let n = tx.execute(
                "INSERT OR IGNORE INTO jobs (inbox, name, source, fingerprint, out_dir, spec, \
                 state, created, error_kind, error, finished) \
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11)",
                params![
                    job.inbox,
                    job.name,
                    job.source,
                    job.fingerprint,
                    job.out_dir,
                    job.spec,
                    state.as_str(),
                    t,
                    error.map(|e| e.0),
                    error.map(|e| e.1),
                    (state != State::Queued).then_some(t),
                ],
            )?;
            if n == 0 {
                return Ok(None);
            }
            let id = tx.last_insert_rowid();
            event(tx, id, state, "picked up from the inbox")?;
            Ok(Some(id))
        })
    }

    /// The job of `inbox` with this fingerprint, if any.
    pub fn by_fingerprint(&self, inbox: &str, fingerprint: &str) -> Result<Option<Job>, ReelError> {
        self.conn
            .query_row(
                &format!("SELECT {COLUMNS} FROM jobs WHERE inbox = ?1 AND fingerprint = ?2"),
                params![inbox, fingerprint],
                row_to_job,
            )
            .optional()
            .map_err(store_err)
    }

    pub fn get(&self, id: i64) -> Result<Option<Job>, ReelError> {
        self.conn
            .query_row(
                &format!("SELECT {COLUMNS} FROM jobs WHERE id = ?1"),
                params![id],
                row_to_job,
            )
            .optional()
            .map_err(store_err)
    }

    /// Every job, oldest first (of one inbox, or all).
    pub fn list(&self, inbox: Option<&str>) -> Result<Vec<Job>, ReelError> {
        let mut stmt = self
            .conn
            .prepare(&format!(
                "SELECT {COLUMNS} FROM jobs WHERE ?1 IS NULL OR inbox = ?1 ORDER BY id"
            ))
            .map_err(store_err)?;
        let rows = stmt
            .query_map(params![inbox], row_to_job)
            .map_err(store_err)?;
        rows.collect::<rusqlite::Result<Vec<_>>>()
            .map_err(store_err)
    }

    /// Takes the oldest queued job of `inbox`: running, one more attempt.
    pub fn claim_next(&mut self, inbox: &str) -> Result<Option<Job>, ReelError> {
        let id = self.transaction(|tx| {
            let id: Option<i64> = tx
                .query_row(
                    "SELECT id FROM jobs WHERE inbox = ?1 AND state = 'queued' ORDER BY id LIMIT 1",
                    params![inbox],
                    |r| r.get(0),
                )
                .optional()?;
            if let Some(id) = id {
                tx.execute(
                    "UPDATE jobs SET state = 'running', attempts = attempts + 1, started = ?2, \
                     error = NULL, error_kind = NULL WHERE id = ?1",
                    params![id, now()],
                )?;
                event(tx, id, State::Running, "")?;
            }
            Ok(id)
        })?;
        match id {
            Some(id) => self.get(id),
            None => Ok(None),
        }
    }

    /// `from → to` for job `id` when it is in one of `from`; true when it was.
    pub fn transition(
        &mut self,
        id: i64,
        from: &[State],
        to: State,
        note: &str,
        error: Option<(&str, &str)>,
    ) -> Result<bool, ReelError> {
        self.transaction(|tx| {
            let state: Option<String> = tx
                .query_row("SELECT state FROM jobs WHERE id = ?1", params![id], |r| {
                    r.get(0)
                })
                .optional()?;
            let Some(state) = state else { return Ok(false) };
            if !from.contains(&State::parse(&state)) {
                return Ok(false);
            }
            let finished = matches!(to, State::Done | State::Failed | State::Cancelled).then(now);
            tx.execute(
                "UPDATE jobs SET state = ?2, finished = ?3, error_kind = ?4, error = ?5 \
                 WHERE id = ?1",
                params![
                    id,
                    to.as_str(),
                    finished,
                    error.map(|e| e.0),
                    error.map(|e| e.1)
                ],
            )?;
            event(tx, id, to, note)?;
            Ok(true)
        })
    }

    /// Records a finished job's outputs and marks it done (once: only from running).
    pub fn finish(&mut self, id: i64, outputs: &[String]) -> Result<bool, ReelError> {
        let outputs = serde_json::to_string(outputs).unwrap_or_else(|_| "[]".into());
        self.transaction(|tx| {
            let n = tx.execute(
                "UPDATE jobs SET state = 'done', finished = ?2, outputs = ?3 \
                 WHERE id = ?1 AND state = 'running'",
                params![id, now(), outputs],
            )?;
            if n == 1 {
                event(tx, id, State::Done, "")?;
            }
            Ok(n == 1)
        })
    }

    /// Where a job's shot now is (moved to `failed/` or `done/`), with its spec pointing there.
    pub fn set_source(
        &mut self,
        id: i64,
        source: &str,
        spec: Option<&str>,
    ) -> Result<(), ReelError> {
        self.transaction(|tx| {
            tx.execute(
                "UPDATE jobs SET source = ?2, spec = COALESCE(?3, spec) WHERE id = ?1",
                params![id, source, spec],
            )
            .map(|_| ())
        })
    }

    /// After a restart: every job of `inbox` left running goes back to the queue.
    pub fn requeue_running(&mut self, inbox: &str) -> Result<Vec<i64>, ReelError> {
        self.transaction(|tx| {
            let ids: Vec<i64> = {
                let mut stmt =
                    tx.prepare("SELECT id FROM jobs WHERE inbox = ?1 AND state = 'running'")?;
                stmt.query_map(params![inbox], |r| r.get(0))?
                    .collect::<rusqlite::Result<_>>()?
            };
            for &id in &ids {
                tx.execute(
                    "UPDATE jobs SET state = 'queued' WHERE id = ?1",
                    params![id],
                )?;
                event(tx, id, State::Queued, "requeued: the daemon restarted")?;
            }
            Ok(ids)
        })
    }

    /// How often job `id` entered `state` (the tests' "done once").
    pub fn times_entered(&self, id: i64, state: State) -> Result<i64, ReelError> {
        self.conn
            .query_row(
                "SELECT COUNT(*) FROM events WHERE job = ?1 AND state = ?2",
                params![id, state.as_str()],
                |r| r.get(0),
            )
            .map_err(store_err)
    }
}

fn event(
    tx: &rusqlite::Transaction<'_>,
    id: i64,
    state: State,
    note: &str,
) -> rusqlite::Result<()> {
    tx.execute(
        "INSERT INTO events (job, state, at, note) VALUES (?1, ?2, ?3, ?4)",
        params![id, state.as_str(), now(), note],
    )
    .map(|_| ())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn new_job<'a>(fp: &'a str) -> NewJob<'a> {
        NewJob {
            inbox: "/in",
            name: "a",
            source: "/in/a.usda",
            fingerprint: fp,
            out_dir: "/out/a",
            spec: "{}",
        }
    }

    #[test]
    fn transitions_happen_once_and_survive_reopening() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("jobs.sqlite");
        let mut s = Store::open(&path).unwrap();
        let id = s
            .insert(&new_job("a:1:2"), State::Queued, None)
            .unwrap()
            .unwrap();
        assert!(
            s.insert(&new_job("a:1:2"), State::Queued, None)
                .unwrap()
                .is_none()
        );
        let job = s.claim_next("/in").unwrap().unwrap();
        assert_eq!((job.id, job.state, job.attempts), (id, State::Running, 1));
        drop(s);
        // A restart requeues what was running; the second attempt finishes it, once.
        let mut s = Store::open(&path).unwrap();
        assert_eq!(s.requeue_running("/in").unwrap(), vec![id]);
        let job = s.claim_next("/in").unwrap().unwrap();
        assert_eq!(job.attempts, 2);
        assert!(s.finish(id, &["/out/a/a.0001.exr".into()]).unwrap());
        assert!(!s.finish(id, &[]).unwrap());
        assert!(
            !s.transition(
                id,
                &[State::Queued, State::Running],
                State::Cancelled,
                "",
                None
            )
            .unwrap()
        );
        let job = s.get(id).unwrap().unwrap();
        assert_eq!(job.state, State::Done);
        assert_eq!(job.outputs, vec!["/out/a/a.0001.exr".to_string()]);
        assert_eq!(s.times_entered(id, State::Done).unwrap(), 1);
        assert!(s.claim_next("/in").unwrap().is_none());
    }
}
