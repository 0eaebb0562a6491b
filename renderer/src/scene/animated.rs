//! Time-varying values and the time axis they are sampled on.

use serde::{Deserialize, Serialize};

/// The time axis of a scene: which frames are rendered and where varying values are sampled.
///
/// Times are USD time codes. `frames` are the frames the job renders (in order, as the FrameSpec
/// gave them). `samples` is the sorted, de-duplicated list of every time code at which varying data
/// is sampled: each frame, plus the shutter sub-samples of each frame when the camera's shutter is
/// open. Every [`Animated::Sampled`] holds exactly one value per entry of `samples`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TimeDesc {
    /// The frames to render, as time codes.
    pub frames: Vec<f64>,
    /// Every sample time (frames and shutter sub-samples), ascending.
    pub samples: Vec<f64>,
    /// The stage's `timeCodesPerSecond`.
    pub time_codes_per_second: f64,
    /// The stage's `framesPerSecond` (playback rate; usually equal to `time_codes_per_second`).
    pub frames_per_second: f64,
}

impl TimeDesc {
    /// A time axis whose samples are exactly its frames (no motion blur).
    pub fn from_frames(frames: Vec<f64>, fps: f64) -> Self {
        let mut samples = frames.clone();
        samples.sort_by(f64::total_cmp);
        samples.dedup();
        Self {
            frames,
            samples,
            time_codes_per_second: fps,
            frames_per_second: fps,
        }
    }

    /// The index in `samples` of time `t`, if `t` is one of the sample times.
    pub fn sample_index(&self, t: f64) -> Option<usize> {
        self.samples.binary_search_by(|s| s.total_cmp(&t)).ok()
    }

    /// Indices into `samples` of the sample times in the shutter interval `[open, close]`
    /// (absolute time codes). Both the geometry's and the camera's motion keys come from here.
    pub fn samples_in(&self, open: f64, close: f64) -> Vec<usize> {
        const EPS: f64 = 1e-9;
        self.samples
            .iter()
            .enumerate()
            .filter(|(_, s)| **s >= open - EPS && **s <= close + EPS)
            .map(|(i, _)| i)
            .collect()
    }

    /// The samples that key frame `frame_index`'s motion under a shutter of `shutter` (offsets
    /// from the frame's time code, either order): every sample inside the shutter, or only the
    /// frame's own when fewer than two lie inside (a closed shutter). Returns the frame's own
    /// sample (the first key where the frame's time is not a sample) and the keys. The
    /// geometry's motion and the camera's poses both take their keys from here.
    pub fn shutter_keys(&self, frame_index: usize, shutter: [f64; 2]) -> (usize, Vec<usize>) {
        let frame = self.frames.get(frame_index).copied().unwrap_or(0.0);
        let (open, close) = (shutter[0].min(shutter[1]), shutter[0].max(shutter[1]));
        let keys = self.samples_in(frame + open, frame + close);
        let own = self
            .frame_sample_index(frame_index)
            .or_else(|| keys.first().copied())
            .unwrap_or(0);
        if keys.len() < 2 {
            (own, vec![own])
        } else {
            (own, keys)
        }
    }

    /// The index in `samples` of frame `frame_index` (an index into `frames`).
    pub fn frame_sample_index(&self, frame_index: usize) -> Option<usize> {
        self.frames
            .get(frame_index)
            .and_then(|&t| self.sample_index(t))
    }
}

/// A value that is either constant over the shot (stored once) or sampled at every
/// [`TimeDesc::samples`] entry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Animated<T> {
    /// Constant over the whole shot.
    Static(T),
    /// One value per sample time.
    Sampled(Vec<T>),
}

impl<T> Animated<T> {
    /// The value at sample index `i` (the static value for any `i`).
    pub fn at(&self, i: usize) -> &T {
        match self {
            Animated::Static(v) => v,
            Animated::Sampled(vs) => &vs[i.min(vs.len().saturating_sub(1))],
        }
    }

    /// True when the value is stored once.
    pub fn is_static(&self) -> bool {
        matches!(self, Animated::Static(_))
    }

    /// Every stored value.
    pub fn values(&self) -> std::slice::Iter<'_, T> {
        match self {
            Animated::Static(v) => std::slice::from_ref(v).iter(),
            Animated::Sampled(vs) => vs.iter(),
        }
    }
}

impl<T: PartialEq> Animated<T> {
    /// Builds from per-sample values, collapsing to `Static` when all are equal.
    pub fn from_samples(mut values: Vec<T>) -> Self {
        if values.windows(2).all(|w| w[0] == w[1]) {
            values.truncate(1);
            if let Some(v) = values.pop() {
                return Animated::Static(v);
            }
        }
        Animated::Sampled(values)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shutter_keys_are_the_samples_inside_or_the_frames_own() {
        let t = TimeDesc {
            frames: vec![1.0, 2.0],
            samples: vec![0.75, 1.0, 1.25, 2.0],
            time_codes_per_second: 24.0,
            frames_per_second: 24.0,
        };
        // Open around frame 1: its three samples; frame 2 has only its own inside.
        assert_eq!(t.shutter_keys(0, [-0.25, 0.25]), (1, vec![0, 1, 2]));
        assert_eq!(t.shutter_keys(0, [0.25, -0.25]), (1, vec![0, 1, 2]));
        assert_eq!(t.shutter_keys(1, [-0.1, 0.1]), (3, vec![3]));
        // Closed: the frame's own sample only.
        assert_eq!(t.shutter_keys(0, [0.0, 0.0]), (1, vec![1]));
        // A frame whose time is no sample keys on the first sample inside the shutter.
        let off = TimeDesc {
            frames: vec![1.1],
            ..t
        };
        assert_eq!(off.shutter_keys(0, [-0.2, 0.2]), (1, vec![1, 2]));
    }

    #[test]
    fn collapses_equal_samples() {
        assert_eq!(Animated::from_samples(vec![1, 1, 1]), Animated::Static(1));
        assert_eq!(
            Animated::from_samples(vec![1, 2]),
            Animated::Sampled(vec![1, 2])
        );
        assert_eq!(*Animated::Sampled(vec![1, 2]).at(1), 2);
        assert_eq!(*Animated::Static(7).at(5), 7);
    }

    #[test]
    fn sample_index_finds_frames() {
        let t = TimeDesc::from_frames(vec![3.0, 1.0, 2.0], 24.0);
        assert_eq!(t.samples, vec![1.0, 2.0, 3.0]);
        assert_eq!(t.frame_sample_index(0), Some(2));
        assert_eq!(t.sample_index(2.5), None);
    }
}
