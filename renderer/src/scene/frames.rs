//! USD's FrameSpec grammar, as `usdrecord` and `husk` read it.
//!
//! A spec is a comma-separated list of items; each item is a single frame (`101`), a range
//! (`101:148`, inclusive) or a range with a stride (`101:148x2`). Frames may be fractional
//! (`1.5`), strides too (`1:2x0.25`), and ranges may run backwards (`10:1x-1` — a stride in the
//! range's own direction is implied when omitted). The result keeps the spec's order.

use super::error::SceneError;

/// A parsed frame specification.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameSpec {
    frames: Vec<f64>,
}

/// At most this many frames from one spec: far more than any shot, and it stops a typo like
/// `1:1000000000` from allocating gigabytes.
const MAX_FRAMES: usize = 1_000_000;

impl FrameSpec {
    /// Parses `spec`.
    pub fn parse(spec: &str) -> Result<Self, SceneError> {
        let err = |why: String| SceneError::FrameSpec {
            spec: spec.to_string(),
            why,
        };
        let mut frames = Vec::new();
        if spec.trim().is_empty() {
            return Err(err("empty".into()));
        }
        for item in spec.split(',') {
            let item = item.trim();
            let num = |s: &str| -> Result<f64, SceneError> {
                let v: f64 = s
                    .trim()
                    .parse()
                    .map_err(|_| err(format!("'{s}' is not a number")))?;
                if v.is_finite() {
                    Ok(v)
                } else {
                    Err(err(format!("'{s}' is not finite")))
                }
            };
            match item.split_once(':') {
                None => frames.push(num(item)?),
                Some((start, rest)) => {
                    let (end, stride) = match rest.split_once('x') {
                        Some((end, stride)) => (num(end)?, Some(num(stride)?)),
                        None => (num(rest)?, None),
                    };
                    let start = num(start)?;
                    let stride = stride.unwrap_or(if end >= start { 1.0 } else { -1.0 });
                    if stride == 0.0 {
                        return Err(err(format!("stride of '{item}' is zero")));
                    }
                    if (end - start) * stride < 0.0 {
                        return Err(err(format!("stride of '{item}' runs away from its end")));
                    }
                    let count = ((end - start) / stride + 1e-9).floor() as usize + 1;
                    if frames.len() + count > MAX_FRAMES {
                        return Err(err(format!("more than {MAX_FRAMES} frames")));
                    }
                    // Frame i is start + i·stride, computed from the start each time so strides
                    // like 0.1 do not accumulate rounding error.
                    frames.extend((0..count).map(|i| start + i as f64 * stride));
                }
            }
        }
        Ok(Self { frames })
    }

    /// The frames, in the spec's order.
    pub fn frames(&self) -> &[f64] {
        &self.frames
    }
}

/// The time codes of `handles` frames each side of `frames` (any order): one frame step (the
/// smallest gap between the frames, else 1) apart, before the first and after the last. The
/// multi-frame pass renders them to feed its reuse and writes nothing for them; the USD bridge
/// samples the same times (`reel_flatten.py`'s `handle_times` follows this rule).
pub fn handle_times(frames: &[f64], handles: u32) -> Vec<f64> {
    let mut sorted = frames.to_vec();
    sorted.sort_by(f64::total_cmp);
    sorted.dedup();
    let (Some(&first), Some(&last)) = (sorted.first(), sorted.last()) else {
        return Vec::new();
    };
    let step = sorted
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| *d > 0.0)
        .fold(f64::INFINITY, f64::min);
    let step = if step.is_finite() { step } else { 1.0 };
    (1..=handles)
        .flat_map(|j| [first - j as f64 * step, last + j as f64 * step])
        .collect()
}

impl std::str::FromStr for FrameSpec {
    type Err = SceneError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        FrameSpec::parse(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frames(s: &str) -> Vec<f64> {
        FrameSpec::parse(s).unwrap().frames().to_vec()
    }

    #[test]
    fn grammar() {
        assert_eq!(frames("101:104"), vec![101.0, 102.0, 103.0, 104.0]);
        assert_eq!(frames("101:108x2"), vec![101.0, 103.0, 105.0, 107.0]);
        assert_eq!(frames("1,5,9"), vec![1.0, 5.0, 9.0]);
        assert_eq!(frames("3"), vec![3.0]);
        assert_eq!(frames("1:2x0.5"), vec![1.0, 1.5, 2.0]);
        assert_eq!(frames("4:1"), vec![4.0, 3.0, 2.0, 1.0]);
        assert_eq!(frames("1:3, 10"), vec![1.0, 2.0, 3.0, 10.0]);
        assert_eq!(frames("0:1x0.1").len(), 11);
    }

    #[test]
    fn handles_sit_one_frame_step_outside_the_range() {
        assert_eq!(handle_times(&[3.0, 1.0, 2.0], 2), vec![0.0, 4.0, -1.0, 5.0]);
        assert_eq!(handle_times(&[101.0, 103.0, 105.0], 1), vec![99.0, 107.0]);
        assert_eq!(handle_times(&[7.0], 1), vec![6.0, 8.0]);
        assert!(handle_times(&[1.0, 2.0], 0).is_empty());
    }

    #[test]
    fn rejects_bad_specs() {
        for bad in ["", "a", "1:b", "1:5x0", "1:5x-1", "1:", "1e999", "0:1e12"] {
            let e = FrameSpec::parse(bad).unwrap_err().to_string();
            assert!(e.contains("invalid frame spec"), "{bad}: {e}");
        }
    }
}
