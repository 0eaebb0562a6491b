//! Where an instance (or anything placed with it, like the emissive triangles of a moving mesh)
//! is at a time inside the shutter.

use glam::Affine3A;

use super::Aabb;

/// Where an instance is over the shutter.
#[derive(Clone, Debug)]
pub enum Motion {
    /// One placement for the whole frame.
    Static {
        world_from_object: Affine3A,
        object_from_world: Affine3A,
    },
    /// Placements at ascending key times; between keys the matrices are interpolated linearly,
    /// so each point moves on a straight line (which keeps the union of the keys' boxes a bound).
    Keys {
        times: Vec<f32>,
        world_from_object: Vec<Affine3A>,
    },
}

impl Motion {
    /// One placement, or keys that collapse to one when they are all equal.
    pub fn new(times: Vec<f32>, transforms: Vec<Affine3A>) -> Self {
        if transforms.len() <= 1 || transforms.windows(2).all(|w| w[0] == w[1]) {
            let m = transforms.first().copied().unwrap_or(Affine3A::IDENTITY);
            return Motion::Static {
                world_from_object: m,
                object_from_world: m.inverse(),
            };
        }
        Motion::Keys {
            times,
            world_from_object: transforms,
        }
    }

    /// World from object at `time`.
    pub fn at(&self, time: f32) -> Affine3A {
        match self {
            Motion::Static {
                world_from_object, ..
            } => *world_from_object,
            Motion::Keys {
                times,
                world_from_object: m,
            } => {
                let i = times.partition_point(|&t| t <= time);
                if i == 0 {
                    return m[0];
                }
                if i >= times.len() {
                    return m[m.len() - 1];
                }
                let f = (time - times[i - 1]) / (times[i] - times[i - 1]);
                let (a, b) = (m[i - 1], m[i]);
                Affine3A {
                    matrix3: a.matrix3 * (1.0 - f) + b.matrix3 * f,
                    translation: a.translation.lerp(b.translation, f),
                }
            }
        }
    }

    /// Object from world at `time`.
    pub fn inverse_at(&self, time: f32) -> Affine3A {
        match self {
            Motion::Static {
                object_from_world, ..
            } => *object_from_world,
            Motion::Keys { .. } => self.at(time).inverse(),
        }
    }

    /// Bounds of `object` (object space) over every key.
    pub(crate) fn bounds(&self, object: Aabb) -> Aabb {
        match self {
            Motion::Static {
                world_from_object, ..
            } => object.transformed(world_from_object),
            Motion::Keys {
                world_from_object, ..
            } => world_from_object
                .iter()
                .fold(Aabb::EMPTY, |b, m| b.union(object.transformed(m))),
        }
    }
}
