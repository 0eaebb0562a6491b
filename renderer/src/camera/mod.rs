//! The render camera, from USD's physical camera parameters.
//!
//! USD describes a camera as a film back (`horizontalAperture` × `verticalAperture`, offsets) at
//! `focalLength` behind a lens, looking down −Z with +Y up. The film is fitted to the image by
//! USD's default conform policy, `expandAperture`: the aperture grows along one axis until its
//! aspect matches the image's. `fStop` and `focusDistance` give a thin lens; the shutter interval
//! gives each ray a time, and the camera moves along its keys inside the shutter.
//!
//! Besides generating rays, the camera answers the questions light tracing asks of it
//! (BDPT strategies with t = 1): where a world point lands on the film, the importance a
//! direction carries, and the density of sampling it.

mod lanes;

use glam::{Affine3A, Quat, Vec2, Vec3};

pub use lanes::ViewLanes;

use crate::geometry::Ray;
use crate::sampling::warp::concentric_disk;
use crate::scene::{CameraDesc, LensDesc, Projection, SceneDesc};

/// A camera pose (rigid) at one key.
#[derive(Clone, Copy, Debug)]
struct Pose {
    time: f32,
    rotation: Quat,
    translation: Vec3,
}

/// The camera of one frame.
#[derive(Clone, Debug)]
pub struct Camera {
    poses: Vec<Pose>,
    /// World from camera and its inverse when the camera holds still inside the shutter (one
    /// pose): the reuse asks every frame's camera about every sample, so they are kept.
    fixed: Option<(Affine3A, Affine3A)>,
    projection: Projection,
    /// Film half-extent at distance 1 in front of the lens (perspective), or in metres
    /// (orthographic), after conforming to the image aspect.
    half: Vec2,
    /// Film centre offset, same units as `half`.
    offset: Vec2,
    lens_radius: f32,
    focus_distance: f32,
    near: f32,
    far: f32,
    resolution: [u32; 2],
    /// Shutter interval in time codes relative to the frame (times inside a frame are offsets
    /// from its time code, so f32 keeps sub-frame precision at any frame number).
    shutter: [f32; 2],
    /// Linear exposure scale of everything the camera sees (USD camera `exposure`).
    exposure: f32,
}

/// A camera ray and the point on the lens it leaves from.
#[derive(Clone, Copy, Debug)]
pub struct CameraRay {
    pub ray: Ray,
    /// Lens normal (the camera's forward axis) at the ray's time.
    pub forward: Vec3,
    /// The point on the lens the ray leaves (its origin before clipping moves it forward).
    pub lens: Vec3,
}

/// The camera seen from a world point: what light tracing needs to splat onto the film.
#[derive(Clone, Copy, Debug)]
pub struct CameraConnection {
    /// Film position in pixels.
    pub raster: Vec2,
    /// The lens point.
    pub lens_point: Vec3,
    /// Direction from the world point to the lens point, and the distance.
    pub wi: Vec3,
    pub dist: f32,
    /// Where the segment from the world point to the lens point crosses the near clipping
    /// plane: camera rays start there, so a shadow ray toward the lens ends there (the lens
    /// point itself without clipping).
    pub near_point: Vec3,
    /// Importance arriving along `-wi`, and the solid-angle density of choosing this lens point
    /// from the world point.
    pub importance: f32,
    pub pdf: f32,
    pub forward: Vec3,
    /// Solid-angle density of the direction `-wi` among the camera's rays from the lens point
    /// (uniform over the film): with the cosine at the point over the distance squared, the
    /// camera's area density of the point.
    pub pdf_dir: f32,
}

/// A world point as a camera at one time and lens point sees it ([`Camera::sight`]).
struct Sight {
    m: Affine3A,
    inv: Affine3A,
    lens_cam: Vec3,
    p_cam: Vec3,
    depth: f32,
    raster: Vec2,
}

/// What a point a camera looks at stands for, to [`Camera::view`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Depth {
    /// A point of the scene: seen between the clipping planes.
    Scene,
    /// A far point standing for a direction (a background record's,
    /// `integrator::bdpt::Record::at_infinity`): the background lies behind every far plane
    /// (a camera ray that meets nothing before the far plane sees it), so only the near plane
    /// clips it.
    Background,
}

/// Camera's view of a world point for the multi-frame pass ([`Camera::view`]): the parts of a
/// [`CameraConnection`] that reuse needs, and how far the camera ray through it runs.
#[derive(Clone, Copy, Debug)]
pub struct CameraView {
    /// Film position in pixels.
    pub raster: Vec2,
    /// Direction from the world point to the lens point, and the distance.
    pub wi: Vec3,
    pub dist: f32,
    /// Where the segment to the lens point crosses the near clipping plane.
    pub near_point: Vec3,
    /// How far the camera ray through the point runs from `near_point` to the far clipping
    /// plane (a camera ray that meets nothing there sees the background).
    pub near_to_far: f32,
    /// Solid-angle density of the direction `-wi` among the camera's rays from the lens point.
    pub pdf_dir: f32,
}

impl Camera {
    /// The camera of frame `frame_index` (index into `desc.time.frames`), rendering at
    /// `resolution`. Without a camera in the shot, a default one looks down −Z from the origin.
    pub fn new(desc: &SceneDesc, frame_index: usize, resolution: [u32; 2]) -> Self {
        let frame = desc.time.frames.get(frame_index).copied().unwrap_or(0.0);
        let default_cam;
        let cam: &CameraDesc = match &desc.camera {
            Some(c) => c,
            None => {
                default_cam = default_camera();
                &default_cam
            }
        };
        let (open, close) = (
            cam.shutter[0].min(cam.shutter[1]),
            cam.shutter[0].max(cam.shutter[1]),
        );
        let shutter = [open as f32, close as f32];
        // Keys: every sample time inside the shutter, else the frame's own sample (the same
        // keys as the geometry's motion).
        let (frame_key, keys) = desc.time.shutter_keys(frame_index, cam.shutter);
        let poses = keys
            .iter()
            .map(|&i| {
                let m = cam.transform.at(i);
                let (_, r, t) = m.to_scale_rotation_translation();
                Pose {
                    time: (desc.time.samples.get(i).copied().unwrap_or(frame) - frame) as f32,
                    rotation: r.as_quat().normalize(),
                    translation: t.as_vec3(),
                }
            })
            .collect();
        let lens = *cam.lens.at(frame_key);
        let mut camera = Self::from_lens(poses, cam.projection, &lens, resolution, shutter);
        let exposure = *cam.exposure.at(frame_key);
        camera.exposure = if exposure.is_finite() && exposure >= 0.0 {
            exposure
        } else {
            1.0
        };
        camera
    }

    fn from_lens(
        poses: Vec<Pose>,
        projection: Projection,
        lens: &LensDesc,
        resolution: [u32; 2],
        shutter: [f32; 2],
    ) -> Self {
        let image_aspect = resolution[0].max(1) as f32 / resolution[1].max(1) as f32;
        let (mut h, mut v) = (
            lens.horizontal_aperture_mm.max(1e-6),
            lens.vertical_aperture_mm.max(1e-6),
        );
        // expandAperture
        if h / v < image_aspect {
            h = v * image_aspect;
        } else {
            v = h / image_aspect;
        }
        let (scale, lens_radius) = match projection {
            Projection::Perspective => {
                let f = lens.focal_length_mm.max(1e-6);
                let radius = if lens.f_stop > 0.0 {
                    lens.focal_length_mm / 1000.0 / (2.0 * lens.f_stop)
                } else {
                    0.0
                };
                (1.0 / f, radius)
            }
            Projection::Orthographic => (1.0 / 1000.0, 0.0),
        };
        let fixed = (poses.len() == 1).then(|| {
            let m = Affine3A::from_rotation_translation(poses[0].rotation, poses[0].translation);
            (m, m.inverse())
        });
        Self {
            fixed,
            poses,
            projection,
            half: Vec2::new(h, v) * 0.5 * scale,
            offset: Vec2::new(
                lens.horizontal_aperture_offset_mm,
                lens.vertical_aperture_offset_mm,
            ) * scale,
            lens_radius,
            focus_distance: lens.focus_distance_m.max(1e-4),
            near: lens.clipping_range_m[0].max(0.0),
            far: if lens.clipping_range_m[1] > lens.clipping_range_m[0] {
                lens.clipping_range_m[1]
            } else {
                f32::INFINITY
            },
            resolution,
            shutter,
            exposure: 1.0,
        }
    }

    pub fn resolution(&self) -> [u32; 2] {
        self.resolution
    }

    /// The linear exposure scale every radiance reaching the film is multiplied by.
    pub fn exposure(&self) -> f32 {
        self.exposure
    }

    /// False when no light path can reach the film by connecting to the lens: an orthographic
    /// camera sees along one direction per film point (a delta direction), so the light-tracing
    /// strategy (t = 1) cannot produce its paths and must get no MIS weight.
    pub fn connectible(&self) -> bool {
        self.projection == Projection::Perspective
    }

    /// True when `other` sees the world exactly as this camera does, bit for bit (a camera that
    /// holds still between two frames): the same poses over the shutter, lens, film and
    /// resolution. Exposure may differ (it scales what is seen, not where).
    pub fn same_view(&self, other: &Camera) -> bool {
        let same = |a: &[f32], b: &[f32]| {
            a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
        };
        let pose = |p: &Pose| {
            let (r, t) = (p.rotation.to_array(), p.translation.to_array());
            [p.time, r[0], r[1], r[2], r[3], t[0], t[1], t[2]]
        };
        let optics = |c: &Camera| {
            [
                c.half.x,
                c.half.y,
                c.offset.x,
                c.offset.y,
                c.lens_radius,
                c.focus_distance,
                c.near,
                c.far,
                c.shutter[0],
                c.shutter[1],
            ]
        };
        self.projection == other.projection
            && self.resolution == other.resolution
            && self.poses.len() == other.poses.len()
            && self
                .poses
                .iter()
                .zip(&other.poses)
                .all(|(a, b)| same(&pose(a), &pose(b)))
            && same(&optics(self), &optics(other))
    }

    /// The time at shutter position `u` in [0, 1).
    pub fn time(&self, u: f32) -> f32 {
        self.shutter[0] + u * (self.shutter[1] - self.shutter[0])
    }

    /// Camera from world at `time` (the inverse of [`Camera::world_from_camera`], kept for a
    /// camera that does not move).
    pub fn camera_from_world(&self, time: f32) -> Affine3A {
        self.fixed
            .map_or_else(|| self.world_from_camera(time).inverse(), |(_, inv)| inv)
    }

    /// World from camera at `time`.
    pub fn world_from_camera(&self, time: f32) -> Affine3A {
        if let Some((m, _)) = self.fixed {
            return m;
        }
        let p = &self.poses;
        let i = p.partition_point(|k| k.time <= time);
        let (r, t) = if i == 0 || p.len() == 1 {
            (p[0].rotation, p[0].translation)
        } else if i >= p.len() {
            (p[p.len() - 1].rotation, p[p.len() - 1].translation)
        } else {
            let (a, b) = (&p[i - 1], &p[i]);
            let f = (time - a.time) / (b.time - a.time);
            (
                a.rotation.slerp(b.rotation, f),
                a.translation.lerp(b.translation, f),
            )
        };
        Affine3A::from_rotation_translation(r, t)
    }

    /// The ray through film position `raster` (pixels, y down) at `time`, through lens position
    /// `u_lens`.
    pub fn generate_ray(&self, raster: Vec2, u_lens: Vec2, time: f32) -> CameraRay {
        let [w, h] = self.resolution;
        let ndc = Vec2::new(
            2.0 * raster.x / w as f32 - 1.0,
            1.0 - 2.0 * raster.y / h as f32,
        );
        let film = ndc * self.half + self.offset;
        let m = self.world_from_camera(time);
        let forward = m.transform_vector3(-Vec3::Z).normalize();
        let (origin, dir) = match self.projection {
            Projection::Perspective => {
                let d = Vec3::new(film.x, film.y, -1.0);
                if self.lens_radius > 0.0 {
                    let lens = concentric_disk(u_lens) * self.lens_radius;
                    let focus = d * self.focus_distance;
                    let o = Vec3::new(lens.x, lens.y, 0.0);
                    (o, (focus - o).normalize())
                } else {
                    (Vec3::ZERO, d.normalize())
                }
            }
            Projection::Orthographic => (Vec3::new(film.x, film.y, 0.0), -Vec3::Z),
        };
        let dir_cam = dir;
        let cos = -dir_cam.z;
        // Clipping planes are distances along the view axis.
        let t_min = self.near / cos;
        let t_far = self.far / cos;
        let world_dir = m.transform_vector3(dir_cam).normalize();
        let lens = m.transform_point3(origin);
        CameraRay {
            ray: Ray::new(lens + world_dir * t_min, world_dir, t_far - t_min, time),
            forward,
            lens,
        }
    }

    /// Area of the film at distance 1 (perspective) times the lens area: the normalisation of
    /// the importance function.
    fn film_area(&self) -> f32 {
        4.0 * self.half.x * self.half.y
    }

    fn lens_area(&self) -> f32 {
        if self.lens_radius > 0.0 {
            std::f32::consts::PI * self.lens_radius * self.lens_radius
        } else {
            1.0
        }
    }

    /// Raster position of a camera-space direction through the lens centre (perspective).
    fn raster_of(&self, d_cam: Vec3) -> Option<Vec2> {
        if d_cam.z >= 0.0 {
            return None;
        }
        let film = Vec2::new(d_cam.x, d_cam.y) / -d_cam.z;
        let ndc = (film - self.offset) / self.half;
        if ndc.x.abs() > 1.0 || ndc.y.abs() > 1.0 {
            return None;
        }
        let [w, h] = self.resolution;
        Some(Vec2::new(
            (ndc.x + 1.0) * 0.5 * w as f32,
            (1.0 - ndc.y) * 0.5 * h as f32,
        ))
    }

    /// Importance emitted along world direction `dir` from lens point `origin` at `time`
    /// (Veach's W_e, normalised to integrate to 1 over film and lens), and the position and
    /// direction densities of sampling that ray. Zero outside the film. Perspective only:
    /// orthographic cameras are not reached by light tracing.
    pub fn importance(&self, origin: Vec3, dir: Vec3, time: f32) -> (f32, f32, f32) {
        self.importance_in(&self.camera_from_world(time), origin, dir)
    }

    /// [`Camera::importance`] with camera-from-world at the time already known.
    fn importance_in(&self, inv: &Affine3A, origin: Vec3, dir: Vec3) -> (f32, f32, f32) {
        if self.projection != Projection::Perspective {
            return (0.0, 0.0, 0.0);
        }
        let d_cam = inv.transform_vector3(dir).normalize();
        let cos = -d_cam.z;
        if cos <= 0.0 {
            return (0.0, 0.0, 0.0);
        }
        let o_cam = inv.transform_point3(origin);
        if self.film_position(o_cam, o_cam + d_cam).is_none() {
            return (0.0, 0.0, 0.0);
        }
        let a = self.film_area();
        let cos2 = cos * cos;
        let we = 1.0 / (a * self.lens_area() * cos2 * cos2);
        (we, 1.0 / self.lens_area(), 1.0 / (a * cos2 * cos))
    }

    /// Raster position of the ray from lens point `lens` through `p` (camera space): where it
    /// crosses the focus plane, seen through the lens centre.
    fn film_position(&self, lens: Vec3, p: Vec3) -> Option<Vec2> {
        let depth = lens.z - p.z;
        if depth <= 0.0 {
            return None;
        }
        let fd = if self.lens_radius > 0.0 {
            self.focus_distance
        } else {
            1.0
        };
        let on_focus = lens + (p - lens) * (fd / depth);
        self.raster_of(on_focus / fd)
    }

    /// `worldToCamera` and `worldToNDC` for an OpenEXR header at `time`, in Imath's row-vector,
    /// row-major layout. Camera space is USD's (looking down −Z); NDC has x and y in [−1, 1]
    /// across the film (y up) after the divide by w = depth, and z = depth.
    pub fn header_matrices(&self, time: f32) -> ([f32; 16], [f32; 16]) {
        let w2c = glam::Mat4::from(self.world_from_camera(time).inverse());
        // Column-vector projection: x' = (x/hx) + (ox/hx)·z, y' likewise, z' = −z, w = −z.
        let (hx, hy) = (self.half.x.max(1e-12), self.half.y.max(1e-12));
        let proj = glam::Mat4::from_cols(
            glam::Vec4::new(1.0 / hx, 0.0, 0.0, 0.0),
            glam::Vec4::new(0.0, 1.0 / hy, 0.0, 0.0),
            glam::Vec4::new(self.offset.x / hx, self.offset.y / hy, -1.0, -1.0),
            glam::Vec4::new(0.0, 0.0, 0.0, 0.0),
        );
        // A column-vector matrix's column-major array is the row-vector matrix's row-major one.
        (w2c.to_cols_array(), (proj * w2c).to_cols_array())
    }

    /// Where world point `p` lands on the film at `time` through the lens centre, in pixels
    /// (`None` behind the camera or outside the film). Perspective only.
    pub fn raster(&self, p: Vec3, time: f32) -> Option<Vec2> {
        if self.projection != Projection::Perspective {
            return None;
        }
        let p_cam = self.camera_from_world(time).transform_point3(p);
        let depth = -p_cam.z;
        if depth <= 0.0 {
            return None;
        }
        let film = Vec2::new(p_cam.x, p_cam.y) / depth;
        let ndc = (film - self.offset) / self.half;
        let [w, h] = self.resolution;
        Some(Vec2::new(
            (ndc.x + 1.0) * 0.5 * w as f32,
            (1.0 - ndc.y) * 0.5 * h as f32,
        ))
    }

    /// What [`Camera::connect`] and [`Camera::view`] share: the camera's pose at `time`, the
    /// lens point for `u_lens` and `p` in camera space, `p`'s depth (`None` in front of the
    /// near plane or, for a point in the scene, behind the far one) and where it lands on the
    /// film (`None` off the film). Perspective only.
    fn sight(&self, p: Vec3, u_lens: Vec2, time: f32, depth_of: Depth) -> Option<Sight> {
        let m = self.world_from_camera(time);
        let lens_cam = if self.lens_radius > 0.0 {
            let l = concentric_disk(u_lens) * self.lens_radius;
            Vec3::new(l.x, l.y, 0.0)
        } else {
            Vec3::ZERO
        };
        let inv = self.fixed.map_or_else(|| m.inverse(), |(_, inv)| inv);
        let p_cam = inv.transform_point3(p);
        let depth = -p_cam.z;
        if depth < self.near || (depth > self.far && depth_of == Depth::Scene) {
            return None;
        }
        let raster = self.film_position(lens_cam, p_cam)?;
        Some(Sight {
            m,
            inv,
            lens_cam,
            p_cam,
            depth,
            raster,
        })
    }

    /// Chooses a lens point seen from world point `p` and says where it lands on the film.
    pub fn connect(&self, p: Vec3, u_lens: Vec2, time: f32) -> Option<CameraConnection> {
        if self.projection != Projection::Perspective {
            return None;
        }
        let Sight {
            m,
            inv,
            lens_cam,
            p_cam,
            depth,
            raster,
        } = self.sight(p, u_lens, time, Depth::Scene)?;
        let lens_point = m.transform_point3(lens_cam);
        let near_point = m.transform_point3(lens_cam + (p_cam - lens_cam) * (self.near / depth));
        let to_lens = lens_point - p;
        let dist = to_lens.length();
        if !(dist > 0.0) {
            return None;
        }
        let wi = to_lens / dist;
        let forward = m.transform_vector3(-Vec3::Z).normalize();
        let (we, _, pdf_dir) = self.importance_in(&inv, lens_point, -wi);
        let cos = forward.dot(-wi);
        if !(we > 0.0) || cos <= 0.0 {
            return None;
        }
        // Density of the lens point, converted from area to solid angle at p.
        let pdf = dist * dist / (cos * self.lens_area());
        Some(CameraConnection {
            raster,
            lens_point,
            wi,
            dist,
            near_point,
            importance: we,
            pdf,
            forward,
            pdf_dir,
        })
    }

    /// What [`Camera::connect`] answers that the multi-frame pass needs, for the many cameras
    /// of a window that look at each reused point: for a point of the scene the same lens
    /// point, raster position and direction density (to rounding), without the importance,
    /// taking the point to camera space once and the lens direction's cosine from there.
    /// `depth_of` says what `p` is: a point of the scene, which the clipping planes clip (as
    /// `connect` does), or one standing for a direction (the background), which the far
    /// plane does not.
    pub fn view(&self, p: Vec3, u_lens: Vec2, time: f32, depth_of: Depth) -> Option<CameraView> {
        if self.projection != Projection::Perspective {
            return None;
        }
        let Sight {
            m,
            lens_cam,
            p_cam,
            depth,
            raster,
            ..
        } = self.sight(p, u_lens, time, depth_of)?;
        // Camera poses are rigid: distances are the same in camera and world space.
        let to_p = p_cam - lens_cam;
        let dist = to_p.length();
        if !(dist > 0.0) {
            return None;
        }
        let cos = depth / dist;
        let near_point = m.transform_point3(lens_cam + to_p * (self.near / depth));
        let wi = (m.transform_point3(lens_cam) - p) / dist;
        Some(CameraView {
            raster,
            wi,
            dist,
            near_point,
            near_to_far: (self.far - self.near) / cos,
            pdf_dir: 1.0 / (self.film_area() * cos * cos * cos),
        })
    }
}

/// The camera used when a shot has none: 35 mm lens on a 36 × 24 mm back at the origin.
fn default_camera() -> CameraDesc {
    use crate::scene::Animated;
    CameraDesc {
        path: "<default camera>".into(),
        transform: Animated::Static(glam::DAffine3::IDENTITY),
        projection: Projection::Perspective,
        lens: Animated::Static(LensDesc {
            focal_length_mm: 35.0,
            horizontal_aperture_mm: 36.0,
            vertical_aperture_mm: 24.0,
            horizontal_aperture_offset_mm: 0.0,
            vertical_aperture_offset_mm: 0.0,
            clipping_range_m: [0.01, 1e6],
            f_stop: 0.0,
            focus_distance_m: 1.0,
        }),
        shutter: [0.0, 0.0],
        exposure: Animated::Static(1.0),
    }
}
