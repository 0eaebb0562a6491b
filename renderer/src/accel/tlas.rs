//! The top level: an 8-wide BVH over placed instances of bottom-level structures, each with its
//! transform at the frame or its transforms at the motion keys inside the shutter. A ray is taken
//! into an instance's object space once per visit of its top-level leaf.

use std::sync::Arc;

use glam::{Affine3A, Vec3};

use super::blas::Blas;
use super::fan::{Fan, Touched};
use super::triangle::RayPrep;
use super::wide_bvh::{BoxRay, WideBvh, traverse};
use crate::geometry::{Aabb, Motion, Ray};

/// One placed bottom-level structure.
#[derive(Clone, Debug)]
pub struct Instance {
    /// Index into the structure's bottom levels.
    pub blas: u32,
    pub motion: Motion,
}

/// A hit in the world: distance, barycentrics, which instance and which of its mesh's triangles.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    pub t: f32,
    pub b1: f32,
    pub b2: f32,
    pub instance: u32,
    pub prim: u32,
}

/// The two-level structure for one frame.
#[derive(Debug, Default)]
pub struct Accel {
    blas: Vec<Arc<Blas>>,
    instances: Vec<Instance>,
    top: WideBvh,
    /// Leaf order → instance index.
    order: Vec<u32>,
    /// Per instance: true when it is placed by the identity (the world ray is its ray).
    identity: Vec<bool>,
}

impl Accel {
    /// Builds the top level over `instances` of `blas`.
    pub fn build(blas: Vec<Arc<Blas>>, instances: Vec<Instance>) -> Self {
        let bounds: Vec<Aabb> = instances
            .iter()
            .map(|i| {
                blas.get(i.blas as usize)
                    .map_or(Aabb::EMPTY, |b| i.motion.bounds(b.bounds()))
            })
            .collect();
        let (top, order) = WideBvh::over_boxes(&bounds);
        let identity = instances
            .iter()
            .map(|i| {
                matches!(&i.motion, Motion::Static { object_from_world, .. }
                    if *object_from_world == Affine3A::IDENTITY)
            })
            .collect();
        Self {
            blas,
            instances,
            top,
            order,
            identity,
        }
    }

    pub fn instances(&self) -> &[Instance] {
        &self.instances
    }

    /// The bottom levels the instances index.
    pub fn bottom_levels(&self) -> &[Arc<Blas>] {
        &self.blas
    }

    /// The world box of everything.
    pub fn bounds(&self) -> Aabb {
        self.top.bounds()
    }

    /// The closest hit along `ray` before `ray.t_max`.
    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        let world = RayPrep::new(ray.origin, ray.dir);
        let mut best: Option<Hit> = None;
        let mut t_max = ray.t_max;
        if let [inst] = self.instances.as_slice() {
            // One instance (a static scene merged into one world BVH): no top level to walk.
            let prep = self.object_ray(0, ray, &world);
            let (h, prim) = self.blas[inst.blas as usize].intersect(&prep, &mut t_max)?;
            return Some(Hit {
                t: h.t,
                b1: h.b1,
                b2: h.b2,
                instance: 0,
                prim,
            });
        }
        traverse(
            &self.top,
            &BoxRay::new(world.org, world.inv_dir),
            &mut t_max,
            |first, count, t_max| {
                for k in first..first + count {
                    let id = self.order[k as usize];
                    let inst = &self.instances[id as usize];
                    let prep = self.object_ray(id, ray, &world);
                    if let Some((h, prim)) = self.blas[inst.blas as usize].intersect(&prep, t_max) {
                        best = Some(Hit {
                            t: h.t,
                            b1: h.b1,
                            b2: h.b2,
                            instance: id,
                            prim,
                        });
                    }
                }
                false
            },
        );
        best
    }

    /// True when anything lies along `ray` before `ray.t_max`.
    pub fn occluded(&self, ray: &Ray) -> bool {
        let world = RayPrep::new(ray.origin, ray.dir);
        let mut t_max = ray.t_max;
        if let [inst] = self.instances.as_slice() {
            let prep = self.object_ray(0, ray, &world);
            return self.blas[inst.blas as usize].occluded(&prep, t_max);
        }
        let mut hit = false;
        traverse(
            &self.top,
            &BoxRay::new(world.org, world.inv_dir),
            &mut t_max,
            |first, count, t_max| {
                hit = (first..first + count).any(|k| {
                    let id = self.order[k as usize];
                    let inst = &self.instances[id as usize];
                    let prep = self.object_ray(id, ray, &world);
                    self.blas[inst.blas as usize].occluded(&prep, *t_max)
                });
                hit
            },
        );
        hit
    }

    /// True when nothing may touch any segment of `fan` (world space) at `time`; `false` where
    /// something may (see [`super::fan`]). Each instance the hull reaches is tested with the fan
    /// taken into its object space.
    pub fn fan_clear(&self, fan: &Fan, time: f32) -> bool {
        let instance_clear = |id: u32| {
            let blas = &self.blas[self.instances[id as usize].blas as usize];
            if self.identity[id as usize] {
                return blas.fan_clear(fan);
            }
            let m = self.instances[id as usize].motion.inverse_at(time);
            fan.mapped(|p| m.transform_point3(p))
                .is_some_and(|f| blas.fan_clear(&f))
        };
        if let [_] = self.instances.as_slice() {
            return instance_clear(0);
        }
        self.top.visit(
            |b| fan.touches_box(b),
            |planes| fan.touches_boxes(planes),
            |first, count| (first..first + count).any(|k| !instance_clear(self.order[k as usize])),
        )
    }

    /// Fills `touched` with the packets of triangles that may touch a segment of `fan` (world
    /// space) at `time`, each instance the hull reaches tested with the fan taken into its
    /// object space; false where they do not all fit (the segments then need their own
    /// tests). The segments' answers then come from [`Accel::occluded_among`].
    pub fn fan_touched(&self, fan: &Fan, time: f32, touched: &mut Touched) -> bool {
        touched.clear();
        let instance_fits = |id: u32, touched: &mut Touched| {
            let blas = &self.blas[self.instances[id as usize].blas as usize];
            if self.identity[id as usize] {
                return blas.fan_touched(fan, id, touched);
            }
            let m = self.instances[id as usize].motion.inverse_at(time);
            fan.mapped(|p| m.transform_point3(p))
                .is_some_and(|f| blas.fan_touched(&f, id, touched))
        };
        if let [_] = self.instances.as_slice() {
            return instance_fits(0, touched);
        }
        self.top.visit(
            |b| fan.touches_box(b),
            |planes| fan.touches_boxes(planes),
            |first, count| {
                (first..first + count).any(|k| !instance_fits(self.order[k as usize], touched))
            },
        )
    }

    /// Whether a segment of the fan that filled `touched` ([`Accel::fan_touched`]) meets one
    /// of those packets, each tested as its leaf would test it. No other triangle can meet the
    /// segment, so `false` is [`Accel::occluded`]'s answer; `true` is too but for hits at
    /// rounding scale on a box's face, which the traversal's box tests may cull (confirm with
    /// [`Accel::occluded`] where it matters).
    pub fn occluded_among(&self, ray: &Ray, touched: &Touched) -> bool {
        let world = RayPrep::new(ray.origin, ray.dir);
        touched.pairs().iter().any(|&(id, k)| {
            let prep = self.object_ray(id, ray, &world);
            self.blas[self.instances[id as usize].blas as usize]
                .packet_occludes(&prep, k, ray.t_max)
        })
    }

    /// `ray` (prepared as `world`) in the object space of instance `id`.
    #[inline]
    fn object_ray(&self, id: u32, ray: &Ray, world: &RayPrep) -> RayPrep {
        if self.identity[id as usize] {
            return *world;
        }
        let m = self.instances[id as usize].motion.inverse_at(ray.time);
        let o: Vec3 = m.transform_point3(ray.origin);
        if m.matrix3 == glam::Mat3A::IDENTITY {
            // A translation: the world ray's direction and all it determines (the multi-frame
            // visibility structure takes a translated placement's ray the same way).
            return world.with_origin(o);
        }
        let d: Vec3 = m.transform_vector3(ray.dir);
        RayPrep::new(o, d)
    }
}
