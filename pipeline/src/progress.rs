//! Progress of a job: one event type, [`Progress`], and the sinks that consume it.
//!
//! The renderer reports tiles done per frame; [`Tracker`] turns that into job-level events
//! (frame, pass, fraction of the job, ETA, samples per second) and hands them to a
//! [`ProgressSink`]: the terminal bar ([`Bar`]), farm-parsable `ALF_PROGRESS nn%` lines
//! ([`AlfLines`]), JSON lines ([`JsonLines`], what the daemon reads from its child renders and
//! writes into each shot's status JSON), and the Python module's callback (a channel). The
//! tracker emits an event only when the job's whole percent changes or a frame starts or
//! ends, so no consumer sees more than about a hundred events plus two per frame.

use std::io::Write;
use std::sync::Mutex;
use std::time::Instant;

use serde::{Deserialize, Serialize};

/// What a job is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Phase {
    /// Opening and flattening the shot, building the scene.
    Loading,
    /// Rendering frames.
    Rendering,
    /// Every frame is written.
    Done,
}

/// One progress event.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Progress {
    pub phase: Phase,
    /// The time code of the frame being rendered (`None` while loading or when done).
    pub frame: Option<f64>,
    /// Frames of the job finished (written or skipped).
    pub frames_done: usize,
    /// Frames the job writes.
    pub frames: usize,
    /// The renderer's pass over the frame range: always 0 frame by frame; the multi-frame pass
    /// numbers its passes.
    pub pass: u32,
    /// The whole job's progress, 0 to 100.
    pub percent: f64,
    /// Estimated seconds left, from the rate so far (`None` before any progress).
    pub eta_s: Option<f64>,
    /// Camera samples traced per second so far.
    pub samples_per_s: Option<f64>,
    pub elapsed_s: f64,
}

/// Something that consumes progress events. Called from render worker threads.
pub trait ProgressSink: Send + Sync {
    fn report(&self, event: &Progress);
}

/// Discards events.
pub struct Quiet;
impl ProgressSink for Quiet {
    fn report(&self, _: &Progress) {}
}

/// Several sinks at once.
pub struct Fanout(pub Vec<Box<dyn ProgressSink>>);
impl ProgressSink for Fanout {
    fn report(&self, event: &Progress) {
        for s in &self.0 {
            s.report(event);
        }
    }
}

/// `ALF_PROGRESS nn%` lines on stdout, the line Tractor, Deadline and OpenCue plugins parse:
/// one per whole percent, rising, ending at 100.
pub struct AlfLines {
    last: Mutex<Option<u32>>,
}
impl AlfLines {
    pub fn new() -> Self {
        Self {
            last: Mutex::new(None),
        }
    }
}
impl Default for AlfLines {
    fn default() -> Self {
        Self::new()
    }
}
impl ProgressSink for AlfLines {
    fn report(&self, event: &Progress) {
        let pct = event.percent.floor().clamp(0.0, 100.0) as u32;
        let mut last = self.last.lock().unwrap_or_else(|e| e.into_inner());
        if last.is_some_and(|l| l >= pct) {
            return;
        }
        *last = Some(pct);
        let mut out = std::io::stdout().lock();
        let _ = writeln!(out, "ALF_PROGRESS {pct}%");
        let _ = out.flush();
    }
}

/// One JSON object per event on stdout (the fields of [`Progress`]).
pub struct JsonLines;
impl ProgressSink for JsonLines {
    fn report(&self, event: &Progress) {
        if let Ok(line) = serde_json::to_string(event) {
            let mut out = std::io::stdout().lock();
            let _ = writeln!(out, "{line}");
            let _ = out.flush();
        }
    }
}

/// The progress bar on a terminal (hidden when stderr is not one).
pub struct Bar {
    bar: indicatif::ProgressBar,
}
impl Bar {
    pub fn new() -> Self {
        let bar = indicatif::ProgressBar::new(1000);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{prefix} [{bar:30}] {percent:>3}% {msg} ({elapsed} elapsed, eta {eta})",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        bar.set_prefix("reel");
        Self { bar }
    }
}
impl Default for Bar {
    fn default() -> Self {
        Self::new()
    }
}
impl ProgressSink for Bar {
    fn report(&self, event: &Progress) {
        self.bar.set_position((event.percent * 10.0) as u64);
        let frame = event
            .frame
            .map(|f| format!("frame {f}, "))
            .unwrap_or_default();
        self.bar.set_message(format!(
            "{frame}{}/{} done",
            event.frames_done, event.frames
        ));
        if event.phase == Phase::Done {
            self.bar.finish_and_clear();
        }
    }
}

/// Sends events to a channel (the Python module's callback runs on the thread that reads it).
pub struct Channel(pub Mutex<std::sync::mpsc::Sender<Progress>>);
impl ProgressSink for Channel {
    fn report(&self, event: &Progress) {
        let _ = self
            .0
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .send(event.clone());
    }
}

/// Turns the renderer's per-frame tile counts into job-level [`Progress`] events.
pub struct Tracker<'a> {
    sink: &'a dyn ProgressSink,
    frames: usize,
    /// Camera samples of one frame (pixels × samples per pixel).
    samples_per_frame: f64,
    started: Instant,
    state: Mutex<TrackerState>,
}

struct TrackerState {
    frame: Option<f64>,
    frames_done: usize,
    /// Fraction of the frame in flight.
    within: f64,
    /// Frames skipped (their time is not rendering time).
    skipped: usize,
    last_percent: Option<i64>,
}

impl<'a> Tracker<'a> {
    /// A tracker for a job of `frames` frames of `samples_per_frame` camera samples each.
    pub fn new(sink: &'a dyn ProgressSink, frames: usize, samples_per_frame: u64) -> Self {
        Self {
            sink,
            frames,
            samples_per_frame: samples_per_frame as f64,
            started: Instant::now(),
            state: Mutex::new(TrackerState {
                frame: None,
                frames_done: 0,
                within: 0.0,
                skipped: 0,
                last_percent: None,
            }),
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, TrackerState> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn emit(&self, state: &mut TrackerState, phase: Phase, force: bool) {
        let total = self.frames.max(1) as f64;
        let done = state.frames_done as f64 + state.within;
        let fraction = if phase == Phase::Done {
            1.0
        } else {
            (done / total).clamp(0.0, 1.0)
        };
        let percent = fraction * 100.0;
        let whole = percent.floor() as i64;
        if !force && state.last_percent == Some(whole) {
            return;
        }
        state.last_percent = Some(whole);
        let elapsed = self.started.elapsed().as_secs_f64();
        let rendered = (done - state.skipped as f64).max(0.0);
        let left = total - done;
        let rate = (rendered > 0.0 && elapsed > 0.0).then(|| rendered / elapsed);
        self.sink.report(&Progress {
            phase,
            frame: if phase == Phase::Rendering {
                state.frame
            } else {
                None
            },
            frames_done: state.frames_done,
            frames: self.frames,
            pass: 0,
            percent,
            eta_s: rate.map(|r| left / r),
            samples_per_s: rate.map(|r| r * self.samples_per_frame),
            elapsed_s: elapsed,
        });
    }

    /// The shot is being loaded.
    pub fn loading(&self) {
        let mut s = self.lock();
        self.emit(&mut s, Phase::Loading, true);
    }

    /// Frame `time` starts rendering.
    pub fn frame_started(&self, time: f64) {
        let mut s = self.lock();
        s.frame = Some(time);
        s.within = 0.0;
        self.emit(&mut s, Phase::Rendering, true);
    }

    /// The renderer's tile callback: `done` of `total` tiles of the frame in flight.
    pub fn tiles(&self, done: usize, total: usize) {
        let mut s = self.lock();
        s.within = if total == 0 {
            0.0
        } else {
            (done as f64 / total as f64).min(1.0)
        };
        self.emit(&mut s, Phase::Rendering, false);
    }

    /// A frame is written (or `skipped`: its file existed).
    pub fn frame_finished(&self, skipped: bool) {
        let mut s = self.lock();
        s.frames_done += 1;
        s.within = 0.0;
        if skipped {
            s.skipped += 1;
        }
        self.emit(&mut s, Phase::Rendering, true);
    }

    /// Every frame is done.
    pub fn done(&self) {
        let mut s = self.lock();
        s.frame = None;
        self.emit(&mut s, Phase::Done, true);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Collect(Mutex<Vec<Progress>>);
    impl ProgressSink for Collect {
        fn report(&self, e: &Progress) {
            self.0.lock().unwrap().push(e.clone());
        }
    }

    #[test]
    fn tile_counts_become_whole_job_percentages_at_most_once_each() {
        let sink = Collect(Mutex::new(Vec::new()));
        let t = Tracker::new(&sink, 2, 100);
        t.loading();
        for f in 0..2 {
            t.frame_started(f as f64 + 1.0);
            for done in 1..=400 {
                t.tiles(done, 400);
            }
            t.frame_finished(false);
        }
        t.done();
        let events = sink.0.into_inner().unwrap();
        let rendering: Vec<&Progress> = events
            .iter()
            .filter(|e| e.phase == Phase::Rendering)
            .collect();
        // Whole percents rise through the job, half of it per frame.
        let percents: Vec<f64> = rendering.iter().map(|e| e.percent).collect();
        assert!(percents.windows(2).all(|w| w[0] <= w[1]), "{percents:?}");
        assert!(events.len() < 120, "{} events", events.len());
        let mid = rendering
            .iter()
            .find(|e| e.frame == Some(2.0))
            .expect("frame 2 started");
        assert_eq!(mid.percent, 50.0);
        let last = events.last().unwrap();
        assert_eq!(
            (last.phase, last.percent, last.frames_done),
            (Phase::Done, 100.0, 2)
        );
        assert!(rendering.iter().all(|e| e.frame.is_some()));
    }
}
