//! `reel watch` (issue 12 §2): shots dropped into a temp inbox — valid, malformed, copied in
//! slowly; SIGKILL at random moments and restarts; names and paths that try to write outside
//! the output root; `reel status`, `retry`, `cancel` against the store.

use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

use pipeline::daemon::store::{State, Store};

use crate::pipeline_cli::{assert_whole_exrs, tiny_shot};
use crate::util::*;

/// A daemon on `inbox`, writing to `out`, with its store at `store`.
struct Daemon {
    child: Child,
}

impl Daemon {
    fn start(inbox: &Path, out: &Path, store: &Path) -> Self {
        let child = reel_cmd()
            .arg("watch")
            .arg(inbox)
            .arg("--out")
            .arg(out)
            .arg("--store")
            .arg(store)
            .args(["--settle", "1", "--rescan", "0.5"])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("starting reel watch");
        Daemon { child }
    }

    fn alive(&mut self) -> bool {
        self.child.try_wait().unwrap().is_none()
    }

    fn kill9(&mut self) {
        std::process::Command::new("kill")
            .args(["-KILL", &self.child.id().to_string()])
            .status()
            .unwrap();
        let _ = self.child.wait();
    }

    fn term(&mut self) -> Option<i32> {
        std::process::Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status()
            .unwrap();
        self.child.wait().unwrap().code()
    }
}

impl Drop for Daemon {
    fn drop(&mut self) {
        if self.alive() {
            self.kill9();
        }
    }
}

/// The jobs of the store, by name.
fn jobs(store: &Path) -> Vec<pipeline::daemon::store::Job> {
    Store::open(store).unwrap().list(None).unwrap()
}

/// Waits until `done` holds, up to `secs`, panicking with `what` and the jobs.
fn wait_for(
    store: &Path,
    secs: u64,
    what: &str,
    done: impl Fn(&[pipeline::daemon::store::Job]) -> bool,
) {
    let start = Instant::now();
    loop {
        let j = if store.exists() {
            jobs(store)
        } else {
            Vec::new()
        };
        if done(&j) {
            return;
        }
        assert!(
            start.elapsed() < Duration::from_secs(secs),
            "{what}; jobs: {j:#?}"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

fn state_of(jobs: &[pipeline::daemon::store::Job], name: &str) -> Option<State> {
    jobs.iter().find(|j| j.name == name).map(|j| j.state)
}

fn exrs(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|d| d.flatten().map(|e| e.path()).collect())
        .unwrap_or_default();
    v.retain(|p| p.extension().is_some_and(|e| e == "exr"));
    v.sort();
    v
}

#[test]
fn valid_malformed_and_slowly_copied_shots() {
    let tmp = tempfile::tempdir().unwrap();
    let (inbox, out, store) = (
        tmp.path().join("inbox"),
        tmp.path().join("out"),
        tmp.path().join("jobs.sqlite"),
    );
    std::fs::create_dir_all(&inbox).unwrap();
    let mut daemon = Daemon::start(&inbox, &out, &store);
    // A valid shot, renamed in (atomic: taken at once).
    let staging = tmp.path().join("staging");
    std::fs::create_dir_all(&staging).unwrap();
    let good = tiny_shot(&staging, "good.usda", 2);
    std::fs::rename(&good, inbox.join("good.usda")).unwrap();
    // A malformed one.
    std::fs::write(inbox.join("bad.usda"), "#usda 1.0\n def Xform \"A\" {{{").unwrap();
    // One copied in slowly: six chunks over 2.4 seconds, each gap well under the settle time
    // (1 s), so it must not be taken half-written.
    let slow_text = std::fs::read(tiny_shot(&staging, "slow_src.usda", 2)).unwrap();
    let slow = inbox.join("slow.usda");
    {
        use std::io::Write;
        let mut f = std::fs::File::create(&slow).unwrap();
        for chunk in slow_text.chunks(slow_text.len().div_ceil(6)) {
            f.write_all(chunk).unwrap();
            f.flush().unwrap();
            std::thread::sleep(Duration::from_millis(400));
            assert!(
                state_of(&jobs_if(&store), "slow").is_none(),
                "the slow shot was taken while being written"
            );
        }
    }
    wait_for(&store, 90, "good and slow done, bad failed", |j| {
        state_of(j, "good") == Some(State::Done)
            && state_of(j, "slow") == Some(State::Done)
            && state_of(j, "bad") == Some(State::Failed)
    });
    assert!(daemon.alive(), "the daemon died");
    for name in ["good", "slow"] {
        let files = exrs(&out.join(name));
        assert_eq!(files.len(), 2, "{name}: {files:?}");
        assert_whole_exrs(&files);
        let status: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out.join(name).join("status.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(status["state"], "done");
        assert!(out.join(name).join("reel.log").is_file());
        assert!(inbox.join("done").join(format!("{name}.usda")).is_file());
    }
    // The malformed shot is in failed/ with a report saying what went wrong.
    assert!(inbox.join("failed/bad.usda").is_file());
    let report = std::fs::read_to_string(inbox.join("failed/bad.usda.report.txt")).unwrap();
    assert!(
        report.contains("bad.usda") && report.contains("input error"),
        "{report}"
    );
    assert!(report.contains("What to do"), "{report}");
    // status, while it runs.
    let status = reel(&[
        "status".as_ref(),
        "--store".as_ref(),
        store.as_os_str(),
        "--json".as_ref(),
    ])
    .json();
    assert_eq!(status.as_array().unwrap().len(), 3, "{status}");
    let text = reel(&["status".as_ref(), "--store".as_ref(), store.as_os_str()]).success();
    assert!(text.contains("good") && text.contains("failed"), "{text}");
    // retry and cancel: the bad shot is retried (fails again), a cancelled retry stays cancelled.
    let bad = jobs(&store).into_iter().find(|j| j.name == "bad").unwrap();
    reel(&[
        "retry".as_ref(),
        "--store".as_ref(),
        store.as_os_str(),
        bad.id.to_string().as_ref(),
    ])
    .success();
    // Retried: one more attempt than it had (an earlier attempt a stray signal interrupted
    // counts too), failed again.
    let before = bad.attempts;
    wait_for(&store, 30, "bad retried", |j| {
        j.iter()
            .any(|b| b.name == "bad" && b.attempts > before && b.state == State::Failed)
    });
    let run = reel(&[
        "cancel".as_ref(),
        "--store".as_ref(),
        store.as_os_str(),
        bad.id.to_string().as_ref(),
    ]);
    assert_eq!(
        run.output.status.code(),
        Some(2),
        "a failed job cannot be cancelled"
    );
    assert_eq!(daemon.term(), Some(0), "graceful shutdown on SIGTERM");
}

fn jobs_if(store: &Path) -> Vec<pipeline::daemon::store::Job> {
    if store.exists() {
        jobs(store)
    } else {
        Vec::new()
    }
}

/// A small deterministic generator for the kill moments (the seed is printed).
fn next(seed: &mut u64) -> u64 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    *seed >> 33
}

#[test]
fn sigkill_at_random_moments_loses_nothing_and_renders_nothing_twice() {
    let tmp = tempfile::tempdir().unwrap();
    let (inbox, out, store) = (
        tmp.path().join("inbox"),
        tmp.path().join("out"),
        tmp.path().join("jobs.sqlite"),
    );
    std::fs::create_dir_all(&inbox).unwrap();
    // A folder shot: twelve frames at 48×27, 4 spp: flattening takes a second or two, each
    // frame a fraction of one, so the kills land in flattening, rendering and writing alike.
    let shot_dir = tmp.path().join("staging/kill");
    std::fs::create_dir_all(&shot_dir).unwrap();
    tiny_shot(&shot_dir, "shot.usda", 12);
    std::fs::write(
        shot_dir.join("shot.json"),
        r#"{"shot": "shot.usda", "settings": {"resolution": [48, 27], "samples": 4}, "output": "k.####.exr"}"#,
    )
    .unwrap();
    std::fs::rename(&shot_dir, inbox.join("kill")).unwrap();
    let mut seed = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64;
    eprintln!("kill moments seed: {seed}");
    // Frames on disk at each kill must never be rewritten (a finished frame is not rendered
    // twice) and must be whole.
    let mut seen: std::collections::BTreeMap<PathBuf, std::time::SystemTime> = Default::default();
    for round in 0..5 {
        let mut daemon = Daemon::start(&inbox, &out, &store);
        let delay = 500 + next(&mut seed) % 4500;
        std::thread::sleep(Duration::from_millis(delay));
        daemon.kill9();
        // Its render stops once it sees the daemon gone (its stdin closes).
        std::thread::sleep(Duration::from_millis(300));
        let files = exrs(&out.join("kill"));
        eprintln!(
            "round {round}: killed after {delay} ms, {} frame(s) on disk",
            files.len()
        );
        for f in &files {
            let m = std::fs::metadata(f).unwrap().modified().unwrap();
            if let Some(before) = seen.get(f) {
                assert_eq!(*before, m, "{} was rendered again", f.display());
            }
            seen.insert(f.clone(), m);
        }
        assert_whole_exrs(&files);
        if jobs_if(&store).iter().any(|j| j.state == State::Done) {
            break;
        }
    }
    let mut daemon = Daemon::start(&inbox, &out, &store);
    wait_for(&store, 120, "the shot completes after the kills", |j| {
        j.len() == 1 && j[0].state == State::Done
    });
    assert!(daemon.alive());
    let job = &jobs(&store)[0];
    let s = Store::open(&store).unwrap();
    assert_eq!(
        s.times_entered(job.id, State::Done).unwrap(),
        1,
        "done once"
    );
    let files = exrs(&out.join("kill"));
    let names: Vec<String> = files
        .iter()
        .map(|f| f.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    let want: Vec<String> = (1..=12).map(|f| format!("k.{f:04}.exr")).collect();
    assert_eq!(names, want, "each frame once");
    let leftovers: Vec<String> = std::fs::read_dir(out.join("kill"))
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| renderer::fs::is_temporary(n))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    assert_whole_exrs(&files);
    for (f, m) in &seen {
        assert_eq!(
            std::fs::metadata(f).unwrap().modified().unwrap(),
            *m,
            "{} re-rendered",
            f.display()
        );
    }
    assert_eq!(job.outputs.len(), 12);
    drop(s);
    assert_eq!(daemon.term(), Some(0));
}

#[test]
fn nothing_in_the_inbox_can_write_outside_the_output_root() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("root");
    let (inbox, out, store) = (
        root.join("inbox"),
        root.join("out"),
        root.join("jobs.sqlite"),
    );
    std::fs::create_dir_all(&inbox).unwrap();
    let outside = tmp.path().join("outside");
    std::fs::create_dir_all(&outside).unwrap();
    let staging = tmp.path().join("staging");
    // A shot.json with an absolute output path, and one climbing out with `..`.
    for (name, output) in [
        (
            "abs",
            outside.join("x.####.exr").to_string_lossy().into_owned(),
        ),
        ("climb", "../../../outside/y.####.exr".to_string()),
    ] {
        let d = staging.join(name);
        std::fs::create_dir_all(&d).unwrap();
        tiny_shot(&d, "shot.usda", 1);
        std::fs::write(
            d.join("shot.json"),
            serde_json::json!({"shot": "shot.usda", "output": output}).to_string(),
        )
        .unwrap();
        std::fs::rename(&d, inbox.join(name)).unwrap();
    }
    // A symlink in the inbox pointing elsewhere.
    let target = tiny_shot(&outside, "linked.usda", 1);
    std::os::unix::fs::symlink(&target, inbox.join("link.usda")).unwrap();
    // A file whose name holds odd Unicode and dots.
    let odd = "..\u{202e}evil\u{2028}name.usda";
    std::fs::write(
        inbox.join(format!("x{odd}")),
        std::fs::read(tiny_shot(&staging, "odd.usda", 1)).unwrap(),
    )
    .unwrap();
    let mut daemon = Daemon::start(&inbox, &out, &store);
    wait_for(&store, 60, "every shot decided", |j| {
        j.len() == 4
            && j.iter()
                .all(|j| matches!(j.state, State::Done | State::Failed))
    });
    assert!(daemon.alive());
    let j = jobs(&store);
    for name in ["abs", "climb", "link"] {
        assert_eq!(state_of(&j, name), Some(State::Failed), "{name}: {j:#?}");
    }
    let climb = j.iter().find(|j| j.name == "climb").unwrap();
    assert!(
        climb
            .error
            .as_deref()
            .unwrap_or_default()
            .contains("leaves its folder"),
        "{climb:?}"
    );
    let abs = j.iter().find(|j| j.name == "abs").unwrap();
    assert!(
        abs.error
            .as_deref()
            .unwrap_or_default()
            .contains("absolute"),
        "{abs:?}"
    );
    // The odd name was sanitised and rendered inside the output root.
    let odd_job = j
        .iter()
        .find(|j| j.state == State::Done)
        .expect("the odd name renders");
    assert!(
        odd_job
            .name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c)),
        "{}",
        odd_job.name
    );
    assert!(!odd_job.name.contains(".."));
    assert_eq!(exrs(&out.join(&odd_job.name)).len(), 1);
    // Nothing was written outside: the outside folder holds only the link's target, which is
    // untouched, and the link itself went to failed/ (not what it points to).
    let outside_now: Vec<String> = std::fs::read_dir(&outside)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(outside_now, ["linked.usda"]);
    assert!(
        std::fs::symlink_metadata(inbox.join("failed/link.usda"))
            .unwrap()
            .file_type()
            .is_symlink()
    );
    let root_now: std::collections::BTreeSet<String> = std::fs::read_dir(&root)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| !n.starts_with("jobs.sqlite"))
        .collect();
    assert_eq!(root_now, ["inbox".to_string(), "out".to_string()].into());
    assert_eq!(daemon.term(), Some(0));
}

#[test]
fn cancel_stops_a_running_render_and_sigterm_requeues() {
    let tmp = tempfile::tempdir().unwrap();
    let (inbox, out, store) = (
        tmp.path().join("inbox"),
        tmp.path().join("out"),
        tmp.path().join("jobs.sqlite"),
    );
    std::fs::create_dir_all(&inbox).unwrap();
    for name in ["first", "second"] {
        let d = tmp.path().join("staging").join(name);
        std::fs::create_dir_all(&d).unwrap();
        tiny_shot(&d, "shot.usda", 120);
        std::fs::write(
            d.join("shot.json"),
            // Slow and long enough (a few tenths of a second a frame, 120 frames) that neither
            // finishes before it is cancelled or stopped, even on a fast ray kernel.
            r#"{"settings": {"resolution": [96, 54], "samples": 16, "reuse": false}}"#,
        )
        .unwrap();
        std::fs::rename(&d, inbox.join(name)).unwrap();
    }
    let mut daemon = Daemon::start(&inbox, &out, &store);
    // Cancel the first once it has written a frame: its render stops, the second starts.
    let frames_of = |name: &str| exrs(&out.join(name)).len();
    let start = Instant::now();
    while frames_of("first") == 0 {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no frame of the first shot"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let first = jobs(&store)
        .into_iter()
        .find(|j| j.name == "first")
        .unwrap();
    reel(&[
        "cancel".as_ref(),
        "--store".as_ref(),
        store.as_os_str(),
        first.id.to_string().as_ref(),
    ])
    .success();
    wait_for(&store, 30, "the second shot running", |j| {
        state_of(j, "second") == Some(State::Running)
    });
    std::thread::sleep(Duration::from_millis(500));
    let stopped_at = frames_of("first");
    assert!(stopped_at < 120, "the cancelled render ran to the end");
    std::thread::sleep(Duration::from_millis(1000));
    assert_eq!(
        frames_of("first"),
        stopped_at,
        "the cancelled render went on"
    );
    assert_eq!(state_of(&jobs(&store), "first"), Some(State::Cancelled));
    // SIGTERM while the second renders: it stops, is requeued (not failed), the daemon exits 0.
    while frames_of("second") == 0 {
        assert!(
            start.elapsed() < Duration::from_secs(90),
            "no frame of the second shot"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    assert_eq!(daemon.term(), Some(0));
    assert_eq!(state_of(&jobs(&store), "second"), Some(State::Queued));
    for name in ["first", "second"] {
        let names: Vec<String> = std::fs::read_dir(out.join(name))
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        assert!(
            !names.iter().any(|n| renderer::fs::is_temporary(n)),
            "{names:?}"
        );
    }
    assert_whole_exrs(&exrs(&out.join("second")));
}
