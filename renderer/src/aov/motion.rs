//! Motion vectors: how far the point a camera sample hits moves on the film in one time code.
//!
//! A frame's motion comes from the shot's own time samples, never from which other frames the
//! job renders:
//!
//! - **shutter open** (two or more sample times inside it): the point is followed along its
//!   instance's keys and the camera's from the shutter's open to its close, and the film
//!   displacement is divided by the shutter's length. Those samples exist for every frame, and
//!   the vectors describe the blur the beauty shows.
//! - **shutter closed**: the point is carried to the scene at the next time code (frame + 1),
//!   which the caller builds when the shot has a sample there, and projected by that time's
//!   camera. Without one (a `.reel` file flattened without it) the motion is zero.
//!
//! Both are film positions through the lens centre, so depth of field adds no noise; transforms
//! move points, deforming meshes do not (they render the frame's shape, as the beauty does).

use std::collections::HashMap;

use glam::{Vec2, Vec3};

use crate::scene::SceneDesc;
use crate::world::FrameScene;

/// Where a frame's motion vectors come from; built once per frame.
pub struct MotionVectors<'a> {
    frame: Option<&'a FrameScene<'a>>,
    source: Source<'a>,
}

enum Source<'a> {
    /// No motion: not asked for, or nothing to measure it against.
    Zero,
    /// The frame's own shutter interval (times relative to the frame).
    Shutter { open: f32, close: f32 },
    /// The scene `dt` time codes later; per instance of the frame, its index there.
    Next {
        scene: &'a FrameScene<'a>,
        instances: Vec<Option<u32>>,
        dt: f32,
    },
}

impl<'a> MotionVectors<'a> {
    /// No motion vectors (every sample's motion is zero).
    pub fn zero() -> Self {
        Self {
            frame: None,
            source: Source::Zero,
        }
    }

    /// The motion of `frame`: from its shutter when open, else toward `next` (the scene at the
    /// next time code; `None`: zero motion).
    pub fn new(frame: &'a FrameScene<'a>, next: Option<&'a FrameScene<'a>>) -> Self {
        let source = match (open_shutter(&frame.scene.desc, frame.time), next) {
            (Some((open, close)), _) => Source::Shutter {
                open: open as f32,
                close: close as f32,
            },
            (None, Some(next)) if next.time > frame.time => Source::Next {
                scene: next,
                instances: match_instances(frame, next),
                dt: (next.time - frame.time) as f32,
            },
            (None, _) => Source::Zero,
        };
        Self {
            frame: Some(frame),
            source,
        }
    }

    /// True when the motion of the frame at time code `frame` comes from its own shutter: the
    /// caller need not build the scene at the next time code.
    pub fn from_shutter(desc: &SceneDesc, frame: f64) -> bool {
        open_shutter(desc, frame).is_some()
    }

    /// The film motion over one time code of world point `p` on instance `instance`, hit at
    /// `time` (relative to the frame), in pixels (x right, y down).
    pub fn at(&self, instance: u32, p: Vec3, time: f32) -> Vec2 {
        let Some(frame) = self.frame else {
            return Vec2::ZERO;
        };
        let Some(inst) = frame.instances.get(instance as usize) else {
            return Vec2::ZERO;
        };
        // The point in its object's space, where it was when the sample saw it.
        let object = inst.motion.inverse_at(time).transform_point3(p);
        let film = match &self.source {
            Source::Zero => None,
            Source::Shutter { open, close } => {
                let at = |t: f32| {
                    frame
                        .camera
                        .raster(inst.motion.at(t).transform_point3(object), t)
                };
                at(*open)
                    .zip(at(*close))
                    .map(|(a, b)| (b - a) / (close - open))
            }
            Source::Next {
                scene,
                instances,
                dt,
            } => instances
                .get(instance as usize)
                .copied()
                .flatten()
                .and_then(|j| {
                    let there = scene.instances[j as usize].motion.at(time);
                    let here = frame.camera.raster(p, time)?;
                    let later = scene.camera.raster(there.transform_point3(object), time)?;
                    Some((later - here) / dt)
                }),
        };
        film.filter(|m| m.is_finite()).unwrap_or(Vec2::ZERO)
    }
}

/// The shutter interval of the frame at time code `frame` (relative times) when it is open and
/// keyed: two or more sample times inside it (as the camera and the instances are keyed).
fn open_shutter(desc: &SceneDesc, frame: f64) -> Option<(f64, f64)> {
    let [a, b] = desc.camera.as_ref()?.shutter;
    let (open, close) = (a.min(b), a.max(b));
    let keys = desc.time.samples_in(frame + open, frame + close);
    (close > open && keys.len() >= 2).then_some((open, close))
}

/// For each instance of `frame`, the same instance in `next`: the same prim path and mesh, the
/// k-th such in both (visibility may have changed which instances exist).
fn match_instances(frame: &FrameScene, next: &FrameScene) -> Vec<Option<u32>> {
    let mut there: HashMap<(&str, u32), Vec<u32>> = HashMap::new();
    for (j, inst) in next.instances.iter().enumerate().rev() {
        there
            .entry((inst.path.as_str(), inst.mesh))
            .or_default()
            .push(j as u32);
    }
    frame
        .instances
        .iter()
        .map(|inst| {
            there
                .get_mut(&(inst.path.as_str(), inst.mesh))
                .and_then(Vec::pop)
        })
        .collect()
}
