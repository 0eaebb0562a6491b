//! The light shapes and their sampling routines.

use std::f32::consts::PI;
use std::sync::Arc;

use glam::{Vec2, Vec3};

use super::{EmissionSample, LightSample, SceneSphere, disk_around};
use crate::geometry::{Aabb, Frame, Motion, Ray, Rgb};
use crate::material::{Material, ShadingContext};
use crate::sampling::warp;

/// Where and how a light emits, in world space.
#[derive(Clone, Debug)]
pub enum LightShapeKind {
    /// A parallelogram `corner + u·ex + v·ey` emitting on the side of `normal`.
    Quad {
        corner: Vec3,
        ex: Vec3,
        ey: Vec3,
        normal: Vec3,
        area: f32,
    },
    /// An ellipse `center + x·ex + y·ey` (x² + y² ≤ 1) emitting on the side of `normal`.
    Disk {
        center: Vec3,
        ex: Vec3,
        ey: Vec3,
        normal: Vec3,
        area: f32,
    },
    Sphere {
        center: Vec3,
        radius: f32,
    },
    /// A point emitting `radiance` as radiant intensity in every direction.
    Point {
        position: Vec3,
    },
    /// Light from the directions within θmax of `toward` (the direction to the light), given by
    /// `versine` = 1 − cos θmax (exact for the narrow cones of real suns); `versine == 0` is a
    /// delta direction whose radiance is an irradiance.
    Distant {
        toward: Vec3,
        versine: f32,
    },
    /// Constant radiance from every direction.
    Dome,
    /// One triangle of an emissive mesh. It emits from its front (the side its wound normal
    /// points to), and from both faces when the mesh is `doubleSided` (`two_sided`). `p`,
    /// `normal` and `area` are its placement at the frame's time; a triangle of an instance that
    /// moves inside the shutter also carries that motion, and is sampled where it is at each
    /// sample's time (where rays find it).
    Triangle {
        p: [Vec3; 3],
        normal: Vec3,
        area: f32,
        two_sided: bool,
        moving: Option<MovingTriangle>,
        st: [Vec2; 3],
        display_color: Option<Rgb>,
        material: Arc<Material>,
    },
}

/// The corners of an emissive triangle in its object's space, and the object's motion.
#[derive(Clone, Debug)]
pub struct MovingTriangle {
    pub motion: Arc<Motion>,
    pub object: [Vec3; 3],
}

/// A triangle's corners, unit normal and area at one time; `mirrored` when the transform that
/// placed it mirrors (the authored front is kept).
fn placed_triangle(p: [Vec3; 3], mirrored: bool) -> ([Vec3; 3], Vec3, f32) {
    let cross = (p[1] - p[0]).cross(p[2] - p[0]) * if mirrored { -1.0 } else { 1.0 };
    let len = cross.length();
    let n = if len > 0.0 { cross / len } else { Vec3::ZERO };
    (p, n, 0.5 * len)
}

/// A light of one frame.
#[derive(Clone, Debug)]
pub struct Light {
    pub shape: LightShapeKind,
    /// Radiance (intensity for points, irradiance for delta distant lights). For triangles the
    /// material's mean emission; the material gives the value at each point.
    pub radiance: Rgb,
    /// The UsdLux prim, or the emissive mesh's prim.
    pub path: String,
}

impl Light {
    pub fn is_delta_position(&self) -> bool {
        matches!(self.shape, LightShapeKind::Point { .. })
    }

    pub fn is_delta_direction(&self) -> bool {
        matches!(self.shape, LightShapeKind::Distant { versine, .. } if versine <= 0.0)
    }

    pub fn is_delta(&self) -> bool {
        self.is_delta_position() || self.is_delta_direction()
    }

    /// Lights at infinity: distant and dome.
    pub fn is_infinite(&self) -> bool {
        matches!(
            self.shape,
            LightShapeKind::Distant { .. } | LightShapeKind::Dome
        )
    }

    /// Surface area (zero for points and lights at infinity).
    pub fn area(&self) -> f32 {
        match &self.shape {
            LightShapeKind::Quad { area, .. }
            | LightShapeKind::Disk { area, .. }
            | LightShapeKind::Triangle { area, .. } => *area,
            LightShapeKind::Sphere { radius, .. } => 4.0 * PI * radius * radius,
            _ => 0.0,
        }
    }

    /// World-space bounds of the light's shape (empty for points' and infinite lights').
    pub fn bounds(&self) -> Aabb {
        match &self.shape {
            LightShapeKind::Quad { corner, ex, ey, .. } => {
                Aabb::from_points([*corner, *corner + *ex, *corner + *ey, *corner + *ex + *ey])
            }
            LightShapeKind::Disk { center, ex, ey, .. } => {
                // The ellipse lies in the box of its conjugate semi-axes' extents.
                let r = Vec3::new(ex.x.hypot(ey.x), ex.y.hypot(ey.y), ex.z.hypot(ey.z));
                Aabb::from_points([*center - r, *center + r])
            }
            LightShapeKind::Sphere { center, radius } => Aabb::from_points([
                *center - Vec3::splat(*radius),
                *center + Vec3::splat(*radius),
            ]),
            LightShapeKind::Point { position } => Aabb::from_points([*position]),
            LightShapeKind::Triangle { p, .. } => Aabb::from_points(*p),
            LightShapeKind::Distant { .. } | LightShapeKind::Dome => Aabb::EMPTY,
        }
    }

    /// Emitted power (for light selection).
    pub fn power(&self, sphere: &SceneSphere) -> Rgb {
        let disk = PI * sphere.radius * sphere.radius;
        match &self.shape {
            LightShapeKind::Triangle { two_sided, .. } => {
                let faces = if *two_sided { 2.0 } else { 1.0 };
                faces * PI * self.area() * self.radiance
            }
            LightShapeKind::Quad { .. }
            | LightShapeKind::Disk { .. }
            | LightShapeKind::Sphere { .. } => PI * self.area() * self.radiance,
            LightShapeKind::Point { .. } => 4.0 * PI * self.radiance,
            LightShapeKind::Distant { versine, .. } => {
                if *versine <= 0.0 {
                    disk * self.radiance
                } else {
                    disk * self.radiance * PI * versine * (2.0 - versine)
                }
            }
            LightShapeKind::Dome => disk * PI * self.radiance,
        }
    }

    /// Radiance leaving a point of this light's surface toward `w` (unit, away from the light);
    /// `normal` is the surface's outward (for triangles: wound) normal there.
    #[inline]
    pub fn radiance_at(&self, normal: Vec3, w: Vec3, st: Vec2) -> Rgb {
        match &self.shape {
            // The side is the given normal's (every caller hands the shape's own, and a path
            // carried onto the light as another frame places it, that frame's).
            LightShapeKind::Quad { .. }
            | LightShapeKind::Disk { .. }
            | LightShapeKind::Sphere { .. } => {
                if normal.dot(w) > 0.0 {
                    self.radiance
                } else {
                    Rgb::ZERO
                }
            }
            LightShapeKind::Triangle {
                material,
                display_color,
                two_sided,
                ..
            } => {
                if !*two_sided && normal.dot(w) <= 0.0 {
                    return Rgb::ZERO;
                }
                triangle_emission(material, *display_color, st)
            }
            _ => Rgb::ZERO,
        }
    }

    /// Radiance arriving along a ray that escapes the scene in direction `dir`.
    pub fn radiance_escaping(&self, dir: Vec3) -> Rgb {
        match &self.shape {
            LightShapeKind::Dome => self.radiance,
            LightShapeKind::Distant { toward, versine } if *versine > 0.0 => {
                if warp::in_cone(dir, *toward, *versine) {
                    self.radiance
                } else {
                    Rgb::ZERO
                }
            }
            _ => Rgb::ZERO,
        }
    }

    /// Hit distance, point and outward normal where `ray` meets this light's surface.
    ///
    /// Every ray of the frame tests every shape light: rays that miss a light's plane in
    /// front of `t_max` leave before any division.
    #[inline(always)]
    pub fn intersect(&self, ray: &Ray) -> Option<(f32, Vec3, Vec3)> {
        match &self.shape {
            LightShapeKind::Quad {
                corner,
                ex,
                ey,
                normal,
                ..
            } => {
                let (t, p) = plane_hit(*corner, *normal, ray)?;
                let d = p - *corner;
                // u = d·ex / |ex|² in [0, 1], without the divisions: for |ex|² > 0 the rounded
                // quotient is at most 1 exactly when d·ex ≤ |ex|², and not negative exactly when
                // d·ex ≥ 0, but for a d·ex in (−|ex|²·2⁻¹⁵⁰, 0), whose quotient rounds to −0
                // (a hit the division accepted; no float of that size but a subnormal).
                let (du, dv) = (d.dot(*ex), d.dot(*ey));
                (du >= 0.0 && du <= ex.length_squared() && dv >= 0.0 && dv <= ey.length_squared())
                    .then_some((t, p, *normal))
            }
            LightShapeKind::Disk {
                center,
                ex,
                ey,
                normal,
                ..
            } => {
                let (t, p) = plane_hit(*center, *normal, ray)?;
                let d = p - *center;
                let (u, v) = (
                    d.dot(*ex) / ex.length_squared(),
                    d.dot(*ey) / ey.length_squared(),
                );
                (u * u + v * v <= 1.0).then_some((t, p, *normal))
            }
            LightShapeKind::Sphere { center, radius } => sphere_light_hit(*center, *radius, ray),
            _ => None,
        }
    }

    /// An emissive triangle's corners, unit normal and area at `time`.
    pub fn triangle_at(&self, time: f32) -> Option<([Vec3; 3], Vec3, f32)> {
        let LightShapeKind::Triangle {
            p,
            normal,
            area,
            moving,
            ..
        } = &self.shape
        else {
            return None;
        };
        Some(match moving {
            None => (*p, *normal, *area),
            Some(m) => {
                let x = m.motion.at(time);
                placed_triangle(
                    m.object.map(|c| x.transform_point3(c)),
                    x.matrix3.determinant() < 0.0,
                )
            }
        })
    }

    /// Surface area at `time` (differs from [`Light::area`] only for emissive triangles whose
    /// object scales inside the shutter).
    #[inline]
    fn area_at(&self, time: f32) -> f32 {
        match &self.shape {
            LightShapeKind::Triangle {
                moving: Some(_), ..
            } => self.triangle_at(time).map_or(0.0, |(_, _, a)| a),
            _ => self.area(),
        }
    }

    /// A point on the surface at `time`, uniform by area, with its normal, texture coordinates
    /// and the surface's area at `time` ([`Light::area_at`], from the same placement).
    #[inline(always)]
    fn sample_area(&self, u: Vec2, time: f32) -> Option<(Vec3, Vec3, Vec2, f32)> {
        match &self.shape {
            LightShapeKind::Quad {
                corner,
                ex,
                ey,
                normal,
                area,
            } => Some((*corner + *ex * u.x + *ey * u.y, *normal, Vec2::ZERO, *area)),
            LightShapeKind::Disk {
                center,
                ex,
                ey,
                normal,
                area,
            } => {
                let d = warp::concentric_disk(u);
                Some((*center + *ex * d.x + *ey * d.y, *normal, Vec2::ZERO, *area))
            }
            LightShapeKind::Sphere { center, radius } => {
                let n = warp::uniform_sphere(u);
                Some((*center + n * *radius, n, Vec2::ZERO, self.area()))
            }
            LightShapeKind::Triangle { .. } => self.sample_triangle(u, time),
            _ => None,
        }
    }

    /// [`Light::sample_area`] of an emissive triangle (out of line: the other shapes' branches
    /// inline into their callers, and hand back their sample in registers).
    #[inline(never)]
    fn sample_triangle(&self, u: Vec2, time: f32) -> Option<(Vec3, Vec3, Vec2, f32)> {
        let LightShapeKind::Triangle { st, .. } = &self.shape else {
            return None;
        };
        let (p, normal, area) = self.triangle_at(time)?;
        let (b1, b2) = warp::uniform_triangle(u);
        let b0 = 1.0 - b1 - b2;
        Some((
            p[0] * b0 + p[1] * b1 + p[2] * b2,
            normal,
            st[0] * b0 + st[1] * b1 + st[2] * b2,
            area,
        ))
    }

    /// Samples a direction from `p` toward the light as it is at `time`.
    pub fn sample_li(
        &self,
        p: Vec3,
        u: Vec2,
        sphere: &SceneSphere,
        time: f32,
    ) -> Option<LightSample> {
        match &self.shape {
            LightShapeKind::Point { position } => {
                let d = *position - p;
                let dist2 = d.length_squared();
                if !(dist2 > 0.0) {
                    return None;
                }
                let dist = dist2.sqrt();
                Some(LightSample {
                    wi: d / dist,
                    dist,
                    li: self.radiance / dist2,
                    pdf: 1.0,
                    delta: true,
                    point: *position,
                    normal: Vec3::ZERO,
                })
            }
            LightShapeKind::Distant { toward, versine } => {
                let (wi, pdf, delta) = if *versine <= 0.0 {
                    (*toward, 1.0, true)
                } else {
                    let f = Frame::from_normal(*toward);
                    (
                        f.to_world(warp::uniform_cone(u, *versine)),
                        warp::uniform_cone_pdf(*versine),
                        false,
                    )
                };
                Some(LightSample {
                    wi,
                    dist: f32::INFINITY,
                    li: self.radiance,
                    pdf,
                    delta,
                    point: p + wi * (2.0 * sphere.radius),
                    normal: Vec3::ZERO,
                })
            }
            LightShapeKind::Dome => {
                let wi = warp::uniform_sphere(u);
                Some(LightSample {
                    wi,
                    dist: f32::INFINITY,
                    li: self.radiance,
                    pdf: warp::UNIFORM_SPHERE_PDF,
                    delta: false,
                    point: p + wi * (2.0 * sphere.radius),
                    normal: Vec3::ZERO,
                })
            }
            LightShapeKind::Sphere { center, radius } => {
                let to_center = *center - p;
                let dc2 = to_center.length_squared();
                let r2 = radius * radius;
                if dc2 <= r2 * 1.0001 {
                    return self.sample_li_area(p, u, time);
                }
                // Uniform in the cone the sphere subtends. The point is placed on the sphere from
                // the angle at its centre (law of sines), so it lies on the sphere however narrow
                // the cone; the direction is taken from that point.
                let versine = warp::sphere_cone_versine(r2, dc2);
                let sin2_max = (r2 / dc2).min(1.0);
                let local = warp::uniform_cone(u, versine);
                let sin2 = local.x * local.x + local.y * local.y;
                let cos = local.z;
                let cos_alpha =
                    sin2 / sin2_max.sqrt() + cos * (1.0 - sin2 / sin2_max).max(0.0).sqrt();
                let sin_alpha = (1.0 - cos_alpha * cos_alpha).max(0.0).sqrt();
                // The normal is α away from the axis toward `p`, at the direction's azimuth.
                let phi = 2.0 * PI * u.y;
                let f = Frame::from_normal(-to_center / dc2.sqrt());
                let normal = f
                    .to_world(Vec3::new(
                        sin_alpha * phi.cos(),
                        sin_alpha * phi.sin(),
                        cos_alpha,
                    ))
                    .normalize();
                let point = *center + normal * *radius;
                let d = point - p;
                let dist = d.length();
                if !(dist > 0.0) {
                    return None;
                }
                let wi = d / dist;
                Some(LightSample {
                    wi,
                    dist,
                    li: self.radiance_at(normal, -wi, Vec2::ZERO),
                    pdf: warp::uniform_cone_pdf(versine),
                    delta: false,
                    point,
                    normal,
                })
            }
            _ => self.sample_li_area(p, u, time),
        }
    }

    fn sample_li_area(&self, p: Vec3, u: Vec2, time: f32) -> Option<LightSample> {
        let (q, n, st, area) = self.sample_area(u, time)?;
        let d = q - p;
        let dist2 = d.length_squared();
        if !(dist2 > 0.0) {
            return None;
        }
        let dist = dist2.sqrt();
        let wi = d / dist;
        let cos = n.dot(-wi).abs();
        if !(cos > 1e-8) {
            return None;
        }
        let pdf = dist2 / (cos * area);
        let li = self.radiance_at(n, -wi, st);
        Some(LightSample {
            wi,
            dist,
            li,
            pdf,
            delta: false,
            point: q,
            normal: n,
        })
    }

    /// Solid-angle density with which [`Light::sample_li`] from `p` at `time` picks direction
    /// `wi`, reaching the light at `point` with normal `normal` (unused for lights at infinity).
    pub fn pdf_li(&self, p: Vec3, wi: Vec3, point: Vec3, normal: Vec3, time: f32) -> f32 {
        match &self.shape {
            LightShapeKind::Point { .. } => 0.0,
            LightShapeKind::Distant { toward, versine } => {
                if *versine <= 0.0 || !warp::in_cone(wi, *toward, *versine) {
                    0.0
                } else {
                    warp::uniform_cone_pdf(*versine)
                }
            }
            LightShapeKind::Dome => warp::UNIFORM_SPHERE_PDF,
            LightShapeKind::Sphere { center, radius } => {
                let dc2 = (*center - p).length_squared();
                let r2 = radius * radius;
                if dc2 <= r2 * 1.0001 {
                    return self.pdf_li_area(p, wi, point, normal, time);
                }
                warp::uniform_cone_pdf(warp::sphere_cone_versine(r2, dc2))
            }
            _ => self.pdf_li_area(p, wi, point, normal, time),
        }
    }

    fn pdf_li_area(&self, p: Vec3, wi: Vec3, point: Vec3, normal: Vec3, time: f32) -> f32 {
        let dist2 = (point - p).length_squared();
        let cos = normal.dot(wi).abs();
        if !(cos > 1e-8) {
            return 0.0;
        }
        dist2 / (cos * self.area_at(time))
    }

    /// Samples a ray leaving the light at `time`.
    pub fn sample_emission(
        &self,
        u_pos: Vec2,
        u_dir: Vec2,
        sphere: &SceneSphere,
        time: f32,
    ) -> Option<EmissionSample> {
        let disk_pdf = 1.0 / (PI * sphere.radius * sphere.radius);
        match &self.shape {
            LightShapeKind::Point { position } => Some(EmissionSample {
                origin: *position,
                dir: warp::uniform_sphere(u_dir),
                normal: Vec3::ZERO,
                le: self.radiance,
                pdf_pos: 1.0,
                pdf_dir: warp::UNIFORM_SPHERE_PDF,
            }),
            LightShapeKind::Distant { toward, versine } => {
                let (dir, pdf_dir) = if *versine <= 0.0 {
                    (-*toward, 1.0)
                } else {
                    let f = Frame::from_normal(*toward);
                    (
                        -f.to_world(warp::uniform_cone(u_dir, *versine)),
                        warp::uniform_cone_pdf(*versine),
                    )
                };
                let origin =
                    disk_around(sphere.center, dir, sphere.radius, u_pos) - dir * sphere.radius;
                Some(EmissionSample {
                    origin,
                    dir,
                    normal: Vec3::ZERO,
                    le: self.radiance,
                    pdf_pos: disk_pdf,
                    pdf_dir,
                })
            }
            LightShapeKind::Dome => {
                let dir = -warp::uniform_sphere(u_dir);
                let origin =
                    disk_around(sphere.center, dir, sphere.radius, u_pos) - dir * sphere.radius;
                Some(EmissionSample {
                    origin,
                    dir,
                    normal: Vec3::ZERO,
                    le: self.radiance,
                    pdf_pos: disk_pdf,
                    pdf_dir: warp::UNIFORM_SPHERE_PDF,
                })
            }
            LightShapeKind::Triangle { two_sided, .. } => {
                let (p, n, st, area) = self.sample_area(u_pos, time)?;
                // Both faces emit when two-sided: the first half of u picks the front.
                let (side, ux, faces) = if !*two_sided {
                    (n, u_dir.x, 1.0)
                } else if u_dir.x < 0.5 {
                    (n, u_dir.x * 2.0, 2.0)
                } else {
                    (-n, (u_dir.x - 0.5) * 2.0, 2.0)
                };
                let local = warp::cosine_hemisphere(Vec2::new(ux.min(0.999_999), u_dir.y));
                let dir = Frame::from_normal(side).to_world(local);
                Some(EmissionSample {
                    origin: p,
                    dir,
                    normal: side,
                    le: self.radiance_at(side, dir, st),
                    pdf_pos: 1.0 / area,
                    pdf_dir: warp::cosine_hemisphere_pdf(local.z) / faces,
                })
            }
            _ => {
                let (p, n, st, area) = self.sample_area(u_pos, time)?;
                let local = warp::cosine_hemisphere(u_dir);
                let dir = Frame::from_normal(n).to_world(local);
                Some(EmissionSample {
                    origin: p,
                    dir,
                    normal: n,
                    le: self.radiance_at(n, dir, st),
                    pdf_pos: 1.0 / area,
                    pdf_dir: warp::cosine_hemisphere_pdf(local.z),
                })
            }
        }
    }

    /// Densities `(pdf_pos, pdf_dir)` of [`Light::sample_emission`] at `time` producing a ray
    /// from a point with surface normal `normal` in direction `dir`. Zero position density for
    /// point lights, which no path can reach.
    pub fn pdf_emission(
        &self,
        dir: Vec3,
        normal: Vec3,
        sphere: &SceneSphere,
        time: f32,
    ) -> (f32, f32) {
        let disk_pdf = 1.0 / (PI * sphere.radius * sphere.radius);
        match &self.shape {
            LightShapeKind::Point { .. } => (0.0, warp::UNIFORM_SPHERE_PDF),
            LightShapeKind::Distant { toward, versine } => {
                if *versine <= 0.0 {
                    (disk_pdf, 0.0)
                } else if warp::in_cone(-dir, *toward, *versine) {
                    (disk_pdf, warp::uniform_cone_pdf(*versine))
                } else {
                    (disk_pdf, 0.0)
                }
            }
            LightShapeKind::Dome => (disk_pdf, warp::UNIFORM_SPHERE_PDF),
            LightShapeKind::Triangle {
                two_sided: true, ..
            } => (
                1.0 / self.area_at(time),
                0.5 * warp::cosine_hemisphere_pdf(normal.dot(dir).abs()),
            ),
            _ => (
                1.0 / self.area_at(time),
                warp::cosine_hemisphere_pdf(normal.dot(dir)),
            ),
        }
    }
}

/// An emissive triangle's emission at `st` (zero in a cut-out's holes: rays pass them). Out of
/// line so that the area lights' branches of [`Light::radiance_at`] inline small.
#[inline(never)]
fn triangle_emission(material: &Material, display_color: Option<Rgb>, st: Vec2) -> Rgb {
    let ctx = ShadingContext { st, display_color };
    if !material.present(&ctx) {
        return Rgb::ZERO;
    }
    material.emission(&ctx)
}

/// Where `ray` crosses the plane through `origin` with normal `n`, strictly between 0 and
/// `ray.t_max`: the distance and the point.
///
/// t = num / denom is positive only when num and denom have the same sign, and below `t_max`
/// only when |num| ≤ fl(t_max · |denom|) (rounding is monotonic, and |num| and `t_max` are
/// floats): rays failing either leave before the division. The rays that pass get the very `t`
/// and point the plain formula gives.
#[inline(always)]
fn plane_hit(origin: Vec3, n: Vec3, ray: &Ray) -> Option<(f32, Vec3)> {
    let denom = n.dot(ray.dir);
    let num = n.dot(origin - ray.origin);
    // Negation is exact: num_abs / denom_abs is num / denom.
    let (num_abs, denom_abs) = if denom < 0.0 {
        (-num, -denom)
    } else {
        (num, denom)
    };
    if !(num_abs > 0.0 && num_abs <= ray.t_max * denom_abs) || denom_abs < 1e-12 {
        return None;
    }
    let t = num / denom;
    (t > 0.0 && t < ray.t_max).then(|| (t, ray.at(t)))
}

/// [`sphere_hit`] with the outward normal; out of line, so that [`Light::intersect`] inlines
/// small into the loops over the frame's shape lights.
#[inline(never)]
fn sphere_light_hit(center: Vec3, radius: f32, ray: &Ray) -> Option<(f32, Vec3, Vec3)> {
    sphere_hit(center, radius, ray).map(|(t, p)| (t, p, (p - center).normalize()))
}

/// The nearest hit of `ray` with a sphere beyond a small epsilon, and the point. The discriminant
/// is formed from the ray's closest approach to the centre (Haines et al., "Precision
/// Improvements for Ray/Sphere Intersection", Ray Tracing Gems 2019), so a small sphere far away
/// is hit where it is, not where the cancellation of |o − c|² − r² puts it.
fn sphere_hit(center: Vec3, radius: f32, ray: &Ray) -> Option<(f32, Vec3)> {
    let len = ray.dir.length();
    if !(len > 0.0) {
        return None;
    }
    let d = ray.dir / len;
    let oc = ray.origin - center;
    let b = oc.dot(d);
    let closest = oc - d * b;
    let disc = radius * radius - closest.length_squared();
    if disc < 0.0 {
        return None;
    }
    let sq = disc.sqrt();
    // The root of larger magnitude without cancellation; the other from the product c = t0 · t1.
    let q = -b - sq.copysign(b);
    let c = oc.length_squared() - radius * radius;
    let (mut t0, mut t1) = (q, if q != 0.0 { c / q } else { 0.0 });
    if t0 > t1 {
        std::mem::swap(&mut t0, &mut t1);
    }
    let eps = 1e-6 * radius.max(1.0);
    let t = if t0 > eps { t0 } else { t1 };
    // Distances along the unnormalised direction.
    let t = t / len;
    if !(t > 0.0 && t < ray.t_max) {
        return None;
    }
    Some((t, ray.at(t)))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The intersection as it was written before the division-free tests: the reference the
    /// new one must match bit for bit.
    fn reference_intersect(light: &Light, ray: &Ray) -> Option<(f32, Vec3, Vec3)> {
        let plane = |origin: Vec3, n: Vec3| -> Option<(f32, Vec3)> {
            let denom = n.dot(ray.dir);
            if denom.abs() < 1e-12 {
                return None;
            }
            let t = n.dot(origin - ray.origin) / denom;
            (t > 0.0 && t < ray.t_max).then(|| (t, ray.at(t)))
        };
        match &light.shape {
            LightShapeKind::Quad {
                corner,
                ex,
                ey,
                normal,
                ..
            } => {
                let (t, p) = plane(*corner, *normal)?;
                let d = p - *corner;
                let (u, v) = (
                    d.dot(*ex) / ex.length_squared(),
                    d.dot(*ey) / ey.length_squared(),
                );
                ((0.0..=1.0).contains(&u) && (0.0..=1.0).contains(&v)).then_some((t, p, *normal))
            }
            LightShapeKind::Disk {
                center,
                ex,
                ey,
                normal,
                ..
            } => {
                let (t, p) = plane(*center, *normal)?;
                let d = p - *center;
                let (u, v) = (
                    d.dot(*ex) / ex.length_squared(),
                    d.dot(*ey) / ey.length_squared(),
                );
                (u * u + v * v <= 1.0).then_some((t, p, *normal))
            }
            LightShapeKind::Sphere { center, radius } => {
                sphere_hit(*center, *radius, ray).map(|(t, p)| (t, p, (p - *center).normalize()))
            }
            _ => None,
        }
    }

    fn bits(h: Option<(f32, Vec3, Vec3)>) -> Option<[u32; 7]> {
        h.map(|(t, p, n)| [t, p.x, p.y, p.z, n.x, n.y, n.z].map(f32::to_bits))
    }

    /// SplitMix64's uniform f32s in [0, 1).
    struct Rng(u64);
    impl Rng {
        fn f32(&mut self) -> f32 {
            self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            ((z ^ (z >> 31)) >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
        }
        fn vec3(&mut self) -> Vec3 {
            Vec3::new(self.f32(), self.f32(), self.f32()) * 2.0 - 1.0
        }
        /// A coordinate on a light: often on or a rounding away from its edges.
        fn edge_coordinate(&mut self) -> f32 {
            let e = f32::EPSILON * (self.f32() * 8.0 - 4.0);
            match (self.f32() * 4.0) as u32 {
                0 => e,
                1 => 1.0 + e,
                2 => -1.0 + e,
                _ => self.f32() * 2.4 - 1.2,
            }
        }
    }

    fn area_light(shape: LightShapeKind) -> Light {
        Light {
            shape,
            radiance: Rgb::ONE,
            path: String::new(),
        }
    }

    /// A quad, a disk and a sphere, placed off the axes at a few scales.
    fn test_lights() -> Vec<Light> {
        let mut lights = Vec::new();
        for (scale, offset) in [
            (0.3, Vec3::new(0.35, 0.999, 0.35)),
            (7.0, Vec3::new(-3.0, 20.0, 11.0)),
            (1e-3, Vec3::new(100.0, -2.0, 0.5)),
        ] {
            let ex = Vec3::new(1.0, 0.1, -0.3) * scale;
            let ey = Vec3::new(0.2, -0.4, 1.3) * scale * 0.7;
            let normal = ex.cross(ey).normalize();
            let area = ex.cross(ey).length();
            lights.push(area_light(LightShapeKind::Quad {
                corner: offset,
                ex,
                ey,
                normal,
                area,
            }));
            lights.push(area_light(LightShapeKind::Disk {
                center: offset,
                ex,
                ey,
                normal: -normal,
                area: PI * area,
            }));
            lights.push(area_light(LightShapeKind::Sphere {
                center: offset,
                radius: scale,
            }));
        }
        lights
    }

    /// `SceneSphere::reached_from_infinity` answers for the rays a dome and a distant light
    /// emit: every point of a sampled ray downstream of its origin is reached along its
    /// direction; a point beside the disk's reach, or upstream of the disk, is not.
    #[test]
    fn rays_from_infinity_reach_what_the_sphere_says() {
        let sphere = SceneSphere {
            center: Vec3::new(0.3, -2.0, 5.0),
            radius: 1.7,
        };
        let lights = [
            area_light(LightShapeKind::Dome),
            area_light(LightShapeKind::Distant {
                toward: Vec3::new(0.3, 0.8, -0.2).normalize(),
                versine: 0.0,
            }),
        ];
        let mut rng = Rng(7);
        let mut beside = 0;
        for light in &lights {
            for _ in 0..2000 {
                let u = (
                    Vec2::new(rng.f32(), rng.f32()),
                    Vec2::new(rng.f32(), rng.f32()),
                );
                let e = light
                    .sample_emission(u.0, u.1, &sphere, 0.0)
                    .expect("a ray");
                let t = (0.02 + 0.96 * rng.f32()) * 2.0 * sphere.radius;
                let p = e.origin + e.dir * t;
                assert!(
                    sphere.reached_from_infinity(p, e.dir),
                    "{p} along {}",
                    e.dir
                );
                // Upstream of the origin's plane.
                let up = e.origin - e.dir * (0.01 + rng.f32());
                assert!(!sphere.reached_from_infinity(up, e.dir), "{up}");
                // Pushed off the line through the centre past the disk's radius.
                let off = p - sphere.center;
                let side = off - e.dir * off.dot(e.dir);
                if side.length() > 1e-3 {
                    let far = p + side.normalize() * (sphere.radius * 1.01);
                    assert!(!sphere.reached_from_infinity(far, e.dir), "{far}");
                    beside += 1;
                }
            }
        }
        assert!(beside > 3000, "{beside}");
    }

    #[test]
    fn intersect_is_bit_identical_to_the_division_form() {
        let mut rng = Rng(11);
        let mut hits = 0;
        let lights = test_lights();
        for _ in 0..400_000 {
            let light = &lights[(rng.f32() * lights.len() as f32) as usize];
            // A point on or near the light's plane, often at its edges, and a ray toward it.
            let (target, size) = match light.shape {
                LightShapeKind::Quad { corner, ex, ey, .. } => {
                    let (u, v) = (rng.edge_coordinate(), rng.edge_coordinate());
                    (corner + ex * u + ey * v, ex.length())
                }
                LightShapeKind::Disk { center, ex, ey, .. } => {
                    let (u, v) = (rng.edge_coordinate(), rng.edge_coordinate());
                    (center + ex * u + ey * v, ex.length())
                }
                LightShapeKind::Sphere { center, radius } => (center + rng.vec3() * radius, radius),
                _ => unreachable!(),
            };
            let dir = rng.vec3() * 10f32.powf(rng.f32() * 6.0 - 3.0);
            let origin = target - dir * (size * 10f32.powf(rng.f32() * 4.0 - 1.0) / dir.length());
            let mut ray = Ray::new(origin, dir, f32::INFINITY, 0.0);
            let reference = reference_intersect(light, &ray);
            // Bounds at, around and short of the hit distance, and none.
            let t_hit = reference.map_or(rng.f32() * 10.0, |h| h.0);
            let t_maxes = [
                f32::INFINITY,
                t_hit,
                f32::from_bits(t_hit.to_bits() + 1),
                f32::from_bits(t_hit.to_bits().saturating_sub(1)),
                t_hit * (0.5 + rng.f32()),
                0.0,
            ];
            for t_max in t_maxes {
                ray.t_max = t_max;
                let want = reference_intersect(light, &ray);
                hits += usize::from(want.is_some());
                assert_eq!(
                    bits(light.intersect(&ray)),
                    bits(want),
                    "{:?} with {ray:?}",
                    light.shape
                );
            }
        }
        assert!(hits > 200_000, "{hits} hits");
        // Rays along the plane, and from on it.
        for light in &lights[..2] {
            let (LightShapeKind::Quad { corner, ex, .. }
            | LightShapeKind::Disk {
                center: corner, ex, ..
            }) = light.shape
            else {
                unreachable!()
            };
            for ray in [
                Ray::new(corner - ex, ex, f32::INFINITY, 0.0),
                Ray::new(corner + ex * 0.5, Vec3::Y, f32::INFINITY, 0.0),
                Ray::new(corner, -Vec3::Y, f32::INFINITY, 0.0),
                Ray::new(corner + Vec3::Y, Vec3::splat(f32::NAN), f32::INFINITY, 0.0),
            ] {
                assert_eq!(
                    bits(light.intersect(&ray)),
                    bits(reference_intersect(light, &ray))
                );
            }
        }
    }
    /// [`Light::sample_li`]'s area sampling as it was before the area came with the sample
    /// point: the reference the new one must match bit for bit.
    fn reference_sample_li_area(l: &Light, p: Vec3, u: Vec2, time: f32) -> Option<LightSample> {
        let (q, n, st) = match &l.shape {
            LightShapeKind::Quad {
                corner,
                ex,
                ey,
                normal,
                ..
            } => (*corner + *ex * u.x + *ey * u.y, *normal, Vec2::ZERO),
            LightShapeKind::Disk {
                center,
                ex,
                ey,
                normal,
                ..
            } => {
                let d = warp::concentric_disk(u);
                (*center + *ex * d.x + *ey * d.y, *normal, Vec2::ZERO)
            }
            LightShapeKind::Sphere { center, radius } => {
                let n = warp::uniform_sphere(u);
                (*center + n * *radius, n, Vec2::ZERO)
            }
            LightShapeKind::Triangle { st, .. } => {
                let (p, normal, _) = l.triangle_at(time)?;
                let (b1, b2) = warp::uniform_triangle(u);
                let b0 = 1.0 - b1 - b2;
                (
                    p[0] * b0 + p[1] * b1 + p[2] * b2,
                    normal,
                    st[0] * b0 + st[1] * b1 + st[2] * b2,
                )
            }
            _ => return None,
        };
        let d = q - p;
        let dist2 = d.length_squared();
        if !(dist2 > 0.0) {
            return None;
        }
        let dist = dist2.sqrt();
        let wi = d / dist;
        let cos = n.dot(-wi).abs();
        if !(cos > 1e-8) {
            return None;
        }
        let area = match l.triangle_at(time) {
            Some((_, _, a)) => a,
            None => l.area(),
        };
        let pdf = dist2 / (cos * area);
        let li = l.radiance_at(n, -wi, st);
        Some(LightSample {
            wi,
            dist,
            li,
            pdf,
            delta: false,
            point: q,
            normal: n,
        })
    }

    fn sample_bits(s: Option<LightSample>) -> Option<Vec<u32>> {
        s.map(|s| {
            [s.wi, s.li, s.point, s.normal]
                .iter()
                .flat_map(|v| v.to_array())
                .chain([s.dist, s.pdf, f32::from(u8::from(s.delta))])
                .map(f32::to_bits)
                .collect()
        })
    }

    #[test]
    fn area_sampling_is_bit_identical_to_before() {
        let sphere = SceneSphere {
            center: Vec3::ZERO,
            radius: 10.0,
        };
        // The test lights, and the emissive triangles of the Cornell box's panel.
        let mut lights = test_lights();
        let box_scene = crate::world::Scene::new(crate::scenes::cornell_box(false));
        let box_frame = box_scene.frame(0, &crate::world::FrameOptions { resolution: [8, 8] });
        lights.extend(box_frame.lights.iter().cloned());
        assert!(
            lights
                .iter()
                .any(|l| matches!(l.shape, LightShapeKind::Triangle { .. }))
        );
        let mut rng = Rng(5);
        let mut some = 0;
        for _ in 0..200_000 {
            let l = &lights[(rng.f32() * lights.len() as f32) as usize];
            let c = Vec3::from(l.bounds().center());
            let size = l.bounds().extent().length();
            // Spheres are area-sampled from inside.
            let p = match l.shape {
                LightShapeKind::Sphere { center, radius } => center + rng.vec3() * radius * 0.5,
                _ => c + rng.vec3() * size * 3.0,
            };
            let u = Vec2::new(rng.f32(), rng.f32());
            let got = l.sample_li(p, u, &sphere, 0.0);
            let want = reference_sample_li_area(l, p, u, 0.0);
            some += usize::from(want.is_some());
            assert_eq!(
                sample_bits(got),
                sample_bits(want),
                "{:?} from {p}",
                l.shape
            );
            // The emission sample's position density is the same area's.
            if let Some(e) = l.sample_emission(u, Vec2::new(u.y, u.x), &sphere, 0.0) {
                assert_eq!(e.pdf_pos.to_bits(), (1.0 / l.area()).to_bits());
            }
        }
        assert!(some > 150_000, "{some} samples");
    }
}

/// Nanoseconds per [`Light::intersect`] and per [`Light::sample_li`] of the Cornell box's
/// RectLight, on rays like the path tracer's (ignored: a measurement, run with `cargo test -p
/// renderer --release --lib light_timing -- --ignored --nocapture`).
#[cfg(test)]
mod light_timing {
    use std::hint::black_box;
    use std::time::Instant;

    use glam::{Vec2, Vec3};

    use crate::geometry::Ray;
    use crate::world::{FrameOptions, Scene};

    #[test]
    #[ignore]
    fn light_timing() {
        let scene = Scene::new(crate::scenes::cornell_box(true));
        let frame = scene.frame(0, &FrameOptions { resolution: [8, 8] });
        let light = &frame.lights[0];
        let mut s = 0x2545_f491_4f6c_dd1du64;
        let mut f = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 40) as f32 / (1u64 << 24) as f32
        };
        let n = 1 << 20;
        // Half scattered rays (from a point in the box in a uniform direction, bounded by the
        // box's walls, as `FrameScene::intersect` bounds them by the mesh hit), half shadow rays
        // to a point on the light (`FrameScene::segment`'s: the whole vector, t_max 1 − 1e-5).
        let rays: Vec<Ray> = (0..n)
            .map(|k| {
                let o = Vec3::new(f(), f() * 0.99, f());
                if k % 2 == 0 {
                    let z = 2.0 * f() - 1.0;
                    let phi = std::f32::consts::TAU * f();
                    let r = (1.0 - z * z).max(0.0).sqrt();
                    let d = Vec3::new(r * phi.cos(), z, r * phi.sin());
                    let exit = |o: f32, d: f32| {
                        if d > 0.0 {
                            (1.0 - o) / d
                        } else if d < 0.0 {
                            -o / d
                        } else {
                            f32::INFINITY
                        }
                    };
                    let t = exit(o.x, d.x).min(exit(o.y, d.y)).min(exit(o.z, d.z));
                    Ray::new(o, d, t, 0.0)
                } else {
                    let ls = light
                        .sample_li(o, Vec2::new(f(), f()), &frame.sphere, 0.0)
                        .unwrap();
                    Ray::new(o, ls.point - o, 1.0 - 1e-5, 0.0)
                }
            })
            .collect();
        let points: Vec<(Vec3, Vec2)> = (0..n)
            .map(|_| (Vec3::new(f(), f() * 0.99, f()), Vec2::new(f(), f())))
            .collect();
        let mut isect = Vec::new();
        let mut sample = Vec::new();
        for _ in 0..7 {
            let t = Instant::now();
            let mut hits = 0u32;
            for r in &rays {
                hits += u32::from(light.intersect(black_box(r)).is_some());
            }
            isect.push(t.elapsed().as_secs_f64() * 1e9 / n as f64);
            let t = Instant::now();
            let mut acc = 0.0f32;
            for &(p, u) in &points {
                let (p, u) = black_box((p, u));
                acc += light
                    .sample_li(p, u, &frame.sphere, 0.0)
                    .map_or(0.0, |s| s.pdf);
            }
            sample.push(t.elapsed().as_secs_f64() * 1e9 / n as f64);
            black_box((hits, acc));
        }
        isect.sort_by(f64::total_cmp);
        sample.sort_by(f64::total_cmp);
        println!(
            "RectLight: intersect {:.2} ns per ray (min {:.2}), sample_li {:.2} ns (min {:.2}); \
             medians of 7",
            isect[3], isect[0], sample[3], sample[0]
        );
    }
}
