//! Synthetic windows for the MFVDS tests and benchmark: a static ground and spheres, and dynamic
//! spheres that move rigidly, deform, blink in and out, or hold still, with the plain per-frame
//! [`Accel`]s that answer the same questions frame by frame (the brute force the multi-frame
//! answers are checked and timed against).

use std::sync::Arc;

use glam::{Affine3A, Quat, Vec3};

use super::DynamicInstance;
use crate::accel::{Accel, Blas, Hit, Instance, Motion};
use crate::geometry::Ray;

/// How a dynamic object is animated over the window.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Animation {
    /// One bottom level, a different transform per frame (translation and rotation).
    Rigid,
    /// A different bottom level per frame, at a fixed transform.
    Deforming,
    /// Present in some frames only (runs of three frames on, three off), never moving.
    Blinking,
    /// Dynamic in the caller's eyes but the same in every frame.
    Still,
}

/// What to generate.
#[derive(Clone, Debug)]
pub struct SceneSpec {
    /// Frame slots (W).
    pub window: usize,
    /// Triangles per frame, static and dynamic together (roughly).
    pub triangles: usize,
    /// Share of each frame's triangles that are dynamic, 0 to 1.
    pub dynamic_share: f32,
    /// Dynamic object `k` is animated as `animations[k % len]`.
    pub animations: Vec<Animation>,
    /// Distance a rigid object travels per frame (its radius is 0.3–0.8).
    pub speed: f32,
    pub seed: u64,
}

/// A generated window: the static world (as instances of bottom levels) and each frame slot's
/// dynamic instances.
#[derive(Debug)]
pub struct Scene {
    pub static_blas: Vec<Arc<Blas>>,
    pub static_instances: Vec<Instance>,
    pub frames: Vec<Vec<DynamicInstance>>,
    /// Static and dynamic triangles in frame 0.
    pub static_triangles: usize,
    pub dynamic_triangles: usize,
}

/// The scene spans `[-HALF, HALF]` in x and z, the ground at y = 0.
pub const HALF: f32 = 10.0;
const RINGS: u32 = 8;
const SEGMENTS: u32 = 16;
/// Triangles of one sphere.
const SPHERE_TRIS: usize = (2 * SEGMENTS * (RINGS - 1)) as usize;

/// A small deterministic generator (SplitMix64): the tests and the benchmark must see the same
/// scenes on every run.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`.
    pub fn f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    pub fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.f32()
    }

    /// A uniformly distributed unit vector.
    pub fn direction(&mut self) -> Vec3 {
        let z = self.range(-1.0, 1.0);
        let phi = self.range(0.0, std::f32::consts::TAU);
        let r = (1.0 - z * z).max(0.0).sqrt();
        Vec3::new(r * phi.cos(), r * phi.sin(), z)
    }
}

/// A UV sphere of radius 1 at the origin, its radius scaled by `radial(point)` per point.
pub fn sphere(radial: impl Fn(Vec3) -> f32) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    let mut points = vec![Vec3::Y];
    for r in 1..RINGS {
        let theta = std::f32::consts::PI * r as f32 / RINGS as f32;
        for s in 0..SEGMENTS {
            let phi = std::f32::consts::TAU * s as f32 / SEGMENTS as f32;
            points.push(Vec3::new(
                theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            ));
        }
    }
    points.push(-Vec3::Y);
    let ring = |r: u32, s: u32| 1 + (r - 1) * SEGMENTS + s % SEGMENTS;
    let bottom = (points.len() - 1) as u32;
    let mut tris = Vec::new();
    for s in 0..SEGMENTS {
        tris.push([0, ring(1, s + 1), ring(1, s)]);
        tris.push([bottom, ring(RINGS - 1, s), ring(RINGS - 1, s + 1)]);
        for r in 1..RINGS - 1 {
            let (a, b, c, d) = (
                ring(r, s),
                ring(r, s + 1),
                ring(r + 1, s),
                ring(r + 1, s + 1),
            );
            tris.push([a, b, d]);
            tris.push([a, d, c]);
        }
    }
    let points = points.iter().map(|&p| (p * radial(p)).into()).collect();
    (points, tris)
}

/// A ground grid of `cells × cells` squares over the scene's floor.
fn ground(cells: u32) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    let n = cells + 1;
    let points = (0..n * n)
        .map(|i| {
            let (x, z) = (i % n, i / n);
            [
                -HALF + 2.0 * HALF * x as f32 / cells as f32,
                0.0,
                -HALF + 2.0 * HALF * z as f32 / cells as f32,
            ]
        })
        .collect();
    let mut tris = Vec::new();
    for z in 0..cells {
        for x in 0..cells {
            let a = z * n + x;
            tris.push([a, a + n, a + 1]);
            tris.push([a + 1, a + n, a + n + 1]);
        }
    }
    (points, tris)
}

fn placed(m: Affine3A) -> Instance {
    Instance {
        blas: 0,
        motion: Motion::new(vec![0.0], vec![m]),
    }
}

impl Scene {
    /// Generates the window `spec` describes.
    pub fn generate(spec: &SceneSpec) -> Scene {
        let mut rng = Rng::new(spec.seed);
        let total = spec.triangles.max(SPHERE_TRIS);
        let dynamic_objects = (total as f32 * spec.dynamic_share / SPHERE_TRIS as f32).round();
        let dynamic_objects = dynamic_objects as usize;
        let static_tris = total.saturating_sub(dynamic_objects * SPHERE_TRIS);

        // Static: a ground of a quarter of the static triangles, spheres for the rest. The
        // spheres are placed instances of one bottom level, as a scene's static world would be
        // after flattening; the ground is an identity instance.
        let cells = ((static_tris as f32 / 8.0).sqrt() as u32).max(1);
        let (gp, gt) = ground(cells);
        let (sp, st) = sphere(|_| 1.0);
        let static_blas = vec![
            Arc::new(Blas::build(&gp, &gt)),
            Arc::new(Blas::build(&sp, &st)),
        ];
        let mut static_instances = vec![placed(Affine3A::IDENTITY)];
        let spheres = static_tris.saturating_sub(gt.len()) / SPHERE_TRIS;
        for _ in 0..spheres {
            let r = rng.range(0.3, 1.2);
            let c = Vec3::new(
                rng.range(-HALF, HALF),
                rng.range(0.0, 4.0),
                rng.range(-HALF, HALF),
            );
            let mut inst = placed(Affine3A::from_scale_rotation_translation(
                Vec3::splat(r),
                Quat::IDENTITY,
                c,
            ));
            inst.blas = 1;
            static_instances.push(inst);
        }

        // Dynamic spheres, each animated one way.
        let unit = Arc::new(Blas::build(&sp, &st));
        let mut frames = vec![Vec::new(); spec.window];
        for k in 0..dynamic_objects {
            let animation = spec.animations[k % spec.animations.len().max(1)];
            let r = rng.range(0.3, 0.8);
            let c = Vec3::new(
                rng.range(-HALF, HALF),
                rng.range(0.3, 4.0),
                rng.range(-HALF, HALF),
            );
            let v = rng.direction() * spec.speed;
            let axis = rng.direction();
            let spin = rng.range(0.0, 0.3);
            let phase = (rng.next_u64() % 6) as usize;
            let id = 1000 + k as u32;
            for (f, slot) in frames.iter_mut().enumerate() {
                let time = f as f32;
                let (blas, m) = match animation {
                    Animation::Rigid => (
                        unit.clone(),
                        Affine3A::from_scale_rotation_translation(
                            Vec3::splat(r),
                            Quat::from_axis_angle(axis, spin * time),
                            c + v * time,
                        ),
                    ),
                    Animation::Deforming => {
                        let (p, t) =
                            sphere(|p| 1.0 + 0.2 * (4.0 * p.x + 3.0 * p.y + 0.7 * time).sin());
                        (
                            Arc::new(Blas::build(&p, &t)),
                            Affine3A::from_scale_rotation_translation(
                                Vec3::splat(r),
                                Quat::IDENTITY,
                                c,
                            ),
                        )
                    }
                    Animation::Blinking => {
                        if (f + phase) / 3 % 2 == 1 {
                            continue;
                        }
                        (
                            unit.clone(),
                            Affine3A::from_scale_rotation_translation(
                                Vec3::splat(r),
                                Quat::IDENTITY,
                                c,
                            ),
                        )
                    }
                    Animation::Still => (
                        unit.clone(),
                        Affine3A::from_scale_rotation_translation(
                            Vec3::splat(r),
                            Quat::IDENTITY,
                            c,
                        ),
                    ),
                };
                slot.push(DynamicInstance {
                    id,
                    blas,
                    world_from_object: m,
                });
            }
        }
        Scene {
            static_triangles: gt.len() + spheres * SPHERE_TRIS,
            dynamic_triangles: frames
                .first()
                .map_or(0, |s| s.iter().map(|d| d.blas.triangle_count()).sum()),
            static_blas,
            static_instances,
            frames,
        }
    }

    /// The static world alone, as the caller builds it once per shot.
    pub fn static_accel(&self) -> Accel {
        Accel::build(self.static_blas.clone(), self.static_instances.clone())
    }

    /// A plain single-frame structure for frame slot `f`: the static instances first (same
    /// indices as in [`Scene::static_accel`]), then the frame's dynamic instances in order.
    /// `with_static: false` leaves the static world out (the same indices are kept, pointing at
    /// an empty bottom level).
    pub fn frame_accel(&self, f: usize, with_static: bool) -> Accel {
        let mut blas = self.static_blas.clone();
        let mut instances = self.static_instances.clone();
        if !with_static {
            blas = vec![Arc::new(Blas::default())];
            instances.iter_mut().for_each(|i| i.blas = 0);
        }
        for d in &self.frames[f] {
            instances.push(Instance {
                blas: blas.len() as u32,
                motion: Motion::new(vec![0.0], vec![d.world_from_object]),
            });
            blas.push(d.blas.clone());
        }
        Accel::build(blas, instances)
    }

    /// What a hit from [`Scene::frame_accel`]`(f, ..)` lies on: `Err(static instance)` or
    /// `Ok(dynamic id)`.
    pub fn hit_owner(&self, f: usize, hit: &Hit) -> Result<u32, u32> {
        let n = self.static_instances.len() as u32;
        match hit.instance.checked_sub(n) {
            Some(k) => Ok(self.frames[f][k as usize].id),
            None => Err(hit.instance),
        }
    }

    /// `n` rays from random points above the ground: half in uniformly random directions, half
    /// aimed at a dynamic object in a random frame (so that many meet dynamic geometry). Each
    /// ends at a random distance up to `2 · HALF` when `segments`, else runs to infinity.
    pub fn rays(&self, n: usize, segments: bool, seed: u64) -> Vec<Ray> {
        let mut rng = Rng::new(seed);
        (0..n)
            .map(|i| {
                let o = Vec3::new(
                    rng.range(-HALF, HALF),
                    rng.range(0.05, 5.0),
                    rng.range(-HALF, HALF),
                );
                let f = (rng.next_u64() % self.frames.len() as u64) as usize;
                let target = self.frames[f]
                    .get((rng.next_u64() % self.frames[f].len().max(1) as u64) as usize)
                    .map(|d| d.world_from_object.translation.into());
                let dir = match target {
                    Some(t) if i % 2 == 1 => {
                        let t: Vec3 = t;
                        (t + rng.direction() * 0.6 - o).normalize_or(Vec3::Y)
                    }
                    _ => rng.direction(),
                };
                let t_max = if segments {
                    rng.range(0.0, 2.0 * HALF)
                } else {
                    f32::INFINITY
                };
                Ray::new(o, dir, t_max, 0.0)
            })
            .collect()
    }
}
