//! Intersection queries on a frame, and the shading data at a hit.

use glam::{Affine3A, Vec2, Vec3};

use super::frame::{FrameScene, InstanceData, primvar_corner};
use crate::accel::Hit;
use crate::geometry::{Frame, Ray, Rgb, offset_origin};
use crate::material::bsdf::Transmission;
use crate::material::{Bsdf, Material, ShadingContext};

/// Shading data at a point on a mesh.
#[derive(Clone, Debug)]
pub struct SurfaceHit<'a> {
    pub t: f32,
    pub p: Vec3,
    /// Geometric normal as wound (unit, world).
    pub ng: Vec3,
    /// Shading normal (interpolated authored normals, or `ng`), on the side of `ng`.
    pub ns: Vec3,
    /// Tangent along increasing `s`, for normal maps.
    pub dpds: Vec3,
    pub st: Vec2,
    pub display_color: Option<Rgb>,
    pub material_id: Option<u32>,
    pub material: &'a Material,
    pub instance: u32,
    pub prim: u32,
    /// The light this triangle is, when its material emits.
    pub light: Option<u32>,
}

/// What a ray hits first.
#[derive(Clone, Debug)]
pub enum Intersection<'a> {
    Surface(SurfaceHit<'a>),
    /// A light's own shape (rect, disk, sphere): the point and outward normal.
    Light {
        light: u32,
        t: f32,
        p: Vec3,
        n: Vec3,
    },
}

/// At most this many cut-out holes along one ray (foliage cards stacked deeper than this
/// count as opaque).
const MAX_CUTOUT_LAYERS: usize = 64;

impl SurfaceHit<'_> {
    /// What the material's inputs may depend on at this point.
    pub fn shading_context(&self) -> ShadingContext {
        ShadingContext {
            st: self.st,
            display_color: self.display_color,
        }
    }

    /// The BSDF for light leaving toward `wo`: both normals flipped to `wo`'s side, the normal
    /// map applied.
    pub fn bsdf(&self, wo: Vec3) -> Bsdf {
        let flip = if self.ng.dot(wo) < 0.0 { -1.0 } else { 1.0 };
        let ng = self.ng * flip;
        let mut ns = self.ns * flip;
        if let Some(nm) = self.material.normal_map(self.st) {
            let f = Frame::from_normal_tangent(ns, self.dpds);
            let n = f.to_world(nm).normalize_or_zero();
            if n.dot(ng) > 0.0 {
                ns = n;
            }
        }
        let ctx = ShadingContext {
            st: self.st,
            display_color: self.display_color,
        };
        // Entering the object when wo is on the side its wound normal points to.
        let ior = self.material.ior();
        Bsdf::new(
            Frame::from_normal_tangent(ns, self.dpds),
            ng,
            self.material.lobes(&ctx),
            Transmission {
                weight: self.material.transmission(&ctx),
                eta: if flip > 0.0 { ior } else { 1.0 / ior },
            },
        )
    }

    /// Radiance the surface emits toward `w`: from its front (the side of `ng`), or from both
    /// faces when its mesh is `doubleSided` (the light knows which).
    pub fn emission(&self, frame: &FrameScene, w: Vec3) -> Rgb {
        match self.light {
            Some(l) => frame.lights[l as usize].radiance_at(self.ng, w, self.st),
            None => Rgb::ZERO,
        }
    }
}

impl<'s> FrameScene<'s> {
    /// The first thing along `ray`: a mesh surface or a light's shape. Cut-out surfaces are
    /// absent where their opacity is below the threshold: the ray goes on through the hole.
    pub fn intersect(&self, ray: &Ray) -> Option<Intersection<'s>> {
        let mut r = *ray;
        // Distance (in `ray.dir` units) from `ray.origin` to `r.origin`.
        let mut travelled = 0.0;
        for layer in 0..MAX_CUTOUT_LAYERS {
            let hit = self.accel.intersect(&r);
            let mut seg = r;
            if let Some(h) = &hit {
                seg.t_max = h.t;
            }
            let mut light_hit = None;
            for &li in &self.shape_lights {
                if let Some((t, p, n)) = self.lights[li as usize].intersect(&seg) {
                    seg.t_max = t;
                    light_hit = Some(Intersection::Light {
                        light: li,
                        t: t + travelled,
                        p,
                        n,
                    });
                }
            }
            if light_hit.is_some() {
                return light_hit;
            }
            let h = hit?;
            let mut s = self.surface(&r, &h);
            // Past the last hole counted, a cut-out is opaque (as for shadow rays).
            if layer + 1 == MAX_CUTOUT_LAYERS || s.material.present(&s.shading_context()) {
                s.t += travelled;
                return Some(Intersection::Surface(s));
            }
            travelled += h.t;
            r = self.through(&r, &s);
        }
        None
    }

    /// True when nothing blocks the segment between `ray.origin` and `ray.at(ray.t_max)`.
    pub fn unoccluded(&self, ray: &Ray) -> bool {
        if self
            .shape_lights
            .iter()
            .any(|&li| self.lights[li as usize].intersect(ray).is_some())
        {
            return false;
        }
        if !self.scene.has_cutouts {
            return !self.accel.occluded(ray);
        }
        let mut r = *ray;
        for _ in 0..MAX_CUTOUT_LAYERS {
            let Some(h) = self.accel.intersect(&r) else {
                return true;
            };
            // Only a cut-out material needs the shading data (its texture coordinates).
            if !self.hit_material(&h).is_cutout() {
                return false;
            }
            let s = self.surface(&r, &h);
            if s.material.present(&s.shading_context()) {
                return false;
            }
            r = self.through(&r, &s);
            if !(r.t_max > 0.0) {
                return true;
            }
        }
        false
    }

    /// Which of `rays`' segments, the segments of `fan` ([`crate::accel::Fan::of_segments`]),
    /// something blocks (bit i for the i-th), as [`Self::unoccluded`] answers each of them;
    /// `None` where the fan cannot settle them (then each needs its own test). One traversal
    /// for the whole fan finds the few triangles any of them can meet
    /// ([`crate::accel::Accel::fan_touched`]); each segment is tested against those alone.
    pub fn blocked_fan<'r>(
        &self,
        fan: &crate::accel::Fan,
        rays: impl Iterator<Item = &'r Ray> + Clone,
    ) -> Option<u64> {
        let first = rays.clone().next()?;
        if self.scene.has_cutouts {
            return None;
        }
        let mut touched = crate::accel::Touched::default();
        if !self.accel.fan_touched(fan, first.time, &mut touched) {
            return None;
        }
        let mut blocked = 0u64;
        // A light's shape blocks too: each segment tested where the fan reaches its box.
        for &li in &self.shape_lights {
            let light = &self.lights[li as usize];
            let b = light.bounds();
            if !b.is_empty() && !fan.touches_box(&b) {
                continue;
            }
            for (i, r) in rays.clone().enumerate() {
                if light.intersect(r).is_some() {
                    blocked |= 1 << i;
                }
            }
        }
        // A segment clear of the touched packets is clear (no other triangle can meet it); one
        // they block is confirmed by its own traversal, which alone decides at rounding scale
        // (a hit at a leaf box's face that the box test culls). Few segments are blocked.
        for (i, r) in rays.enumerate() {
            if blocked & (1 << i) == 0
                && self.accel.occluded_among(r, &touched)
                && self.accel.occluded(r)
            {
                blocked |= 1 << i;
            }
        }
        Some(blocked)
    }

    /// The rest of `ray` beyond the cut-out hole it hit at `s`: from just behind the surface,
    /// with what is left of its length.
    fn through(&self, ray: &Ray, s: &SurfaceHit<'_>) -> Ray {
        let n = if s.ng.dot(ray.dir) > 0.0 { s.ng } else { -s.ng };
        Ray::new(offset_origin(s.p, n), ray.dir, ray.t_max - s.t, ray.time)
    }

    /// A shadow ray from surface point `p` (geometric normal `n`, any orientation) to `q`, with
    /// both ends moved off their surfaces. `nq` is `q`'s geometric normal, zero when `q` is not
    /// on a surface.
    pub fn segment(&self, p: Vec3, n: Vec3, q: Vec3, nq: Vec3, time: f32) -> Ray {
        let d = q - p;
        let o = if n == Vec3::ZERO {
            p
        } else {
            offset_origin(p, if n.dot(d) > 0.0 { n } else { -n })
        };
        let e = if nq == Vec3::ZERO {
            q
        } else {
            offset_origin(q, if nq.dot(d) < 0.0 { nq } else { -nq })
        };
        Ray::new(o, e - o, 1.0 - 1e-5, time)
    }

    /// A ray from surface point `p` with geometric normal `n` in direction `dir`.
    pub fn spawn(&self, p: Vec3, n: Vec3, dir: Vec3, time: f32) -> Ray {
        let o = offset_origin(p, if n.dot(dir) > 0.0 { n } else { -n });
        Ray::new(o, dir, f32::INFINITY, time)
    }

    /// The instance (index into `instances`) and mesh triangle an accel hit is on.
    fn resolve(&self, h: &Hit) -> (u32, u32) {
        match self
            .accel_to_instance
            .get(h.instance as usize)
            .copied()
            .flatten()
        {
            Some(i) => (i, h.prim),
            None => {
                let (object, tri) = self
                    .scene
                    .static_world
                    .as_ref()
                    .map_or((0, 0), |(_, map)| map[h.prim as usize]);
                (self.object_to_instance[object as usize].unwrap_or(0), tri)
            }
        }
    }

    /// The material of the triangle an accel hit is on.
    fn hit_material(&self, h: &Hit) -> &'s Material {
        let (instance, prim) = self.resolve(h);
        let inst = &self.instances[instance as usize];
        let mesh = &self.scene.desc.meshes[inst.mesh as usize];
        self.scene
            .material(mesh.material_of(prim as usize, inst.material))
    }

    /// Shading data for a mesh hit.
    pub fn surface(&self, ray: &Ray, h: &Hit) -> SurfaceHit<'s> {
        let (instance, prim) = self.resolve(h);
        let mut s = self.surface_at(instance, prim, [h.b1, h.b2], ray.time, -ray.dir);
        s.t = h.t;
        s
    }

    /// The corners of triangle `prim` of instance `instance` (an index into `instances`) in
    /// world space at `time`, as this frame places it; `None` where there is no such
    /// triangle.
    pub(crate) fn triangle_at(&self, instance: u32, prim: u32, time: f32) -> Option<[Vec3; 3]> {
        let inst = self.instances.get(instance as usize)?;
        self.corners(inst, prim, &inst.motion.at(time))
    }

    /// The corners of triangle `prim` of `inst`'s mesh placed by `m`.
    fn corners(&self, inst: &InstanceData, prim: u32, m: &Affine3A) -> Option<[Vec3; 3]> {
        let tri = *self.scene.desc.meshes[inst.mesh as usize]
            .triangles
            .get(prim as usize)?;
        let pts = self.points[inst.mesh as usize];
        Some(tri.map(|i| m.transform_point3(Vec3::from(pts[i as usize]))))
    }

    /// Shading data at barycentric coordinates `[b1, b2]` of triangle `prim` of instance
    /// `instance` at `time` (`t` left 0); the normal is along `facing` where the triangle has
    /// none (degenerate).
    pub(crate) fn surface_at(
        &self,
        instance: u32,
        prim: u32,
        [b1, b2]: [f32; 2],
        time: f32,
        facing: Vec3,
    ) -> SurfaceHit<'s> {
        let inst = &self.instances[instance as usize];
        let desc = &self.scene.desc;
        let mesh = &desc.meshes[inst.mesh as usize];
        let key = self.sample_key();
        let t = prim as usize;
        let m = inst.motion.at(time);
        let p = self
            .corners(inst, prim, &m)
            .expect("a triangle of the instance's mesh");
        let b0 = 1.0 - b1 - b2;
        let pos = p[0] * b0 + p[1] * b1 + p[2] * b2;
        // The wound normal; a mirroring transform keeps the authored front (as Hydra does).
        let ng =
            (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero() * m.matrix3.determinant().signum();
        let ng = if ng == Vec3::ZERO {
            facing.normalize()
        } else {
            ng
        };
        let ns = mesh
            .normals
            .as_ref()
            .and_then(|pv| {
                let c = [0, 1, 2].map(|k| primvar_corner(pv, mesh, t, k, key));
                let [Some(n0), Some(n1), Some(n2)] = c else {
                    return None;
                };
                let n = Vec3::from(n0) * b0 + Vec3::from(n1) * b1 + Vec3::from(n2) * b2;
                let normal_xf = m.matrix3.inverse().transpose();
                let n = normal_xf.mul_vec3(n).normalize_or_zero();
                (n != Vec3::ZERO && n.is_finite()).then_some(n)
            })
            .map_or(ng, |n| if n.dot(ng) < 0.0 { -n } else { n });
        let (st, dpds) = match &mesh.st {
            Some(pv) => {
                let c = [0, 1, 2].map(|k| primvar_corner(pv, mesh, t, k, key).map(Vec2::from));
                match c {
                    [Some(s0), Some(s1), Some(s2)] => {
                        let st = s0 * b0 + s1 * b1 + s2 * b2;
                        // dp/ds from the triangle's edges in st space.
                        let (d1, d2) = (s1 - s0, s2 - s0);
                        let det = d1.x * d2.y - d1.y * d2.x;
                        let dpds = if det.abs() > 1e-12 {
                            ((p[1] - p[0]) * d2.y - (p[2] - p[0]) * d1.y) / det
                        } else {
                            Vec3::ZERO
                        };
                        (st, dpds)
                    }
                    _ => (Vec2::ZERO, Vec3::ZERO),
                }
            }
            None => (Vec2::ZERO, Vec3::ZERO),
        };
        let display_color = mesh.display_color.as_ref().and_then(|pv| {
            let c = [0, 1, 2].map(|k| primvar_corner(pv, mesh, t, k, key).map(Rgb::from));
            match c {
                [Some(c0), Some(c1), Some(c2)] => Some(c0 * b0 + c1 * b1 + c2 * b2),
                _ => None,
            }
        });
        let material_id = mesh.material_of(t, inst.material);
        SurfaceHit {
            t: 0.0,
            p: pos,
            ng,
            ns,
            dpds,
            st,
            display_color,
            material_id,
            material: self.scene.material(material_id),
            instance,
            prim,
            light: if self.emits[instance as usize] {
                self.emissive.get(&(instance, prim)).copied()
            } else {
                None
            },
        }
    }

    /// Radiance arriving along a ray that leaves the scene in direction `dir`.
    pub fn escaped(&self, dir: Vec3) -> Rgb {
        self.infinite_lights
            .iter()
            .map(|&i| self.lights[i as usize].radiance_escaping(dir))
            .sum()
    }
}
