//! Eight cameras' views of one point at once, for the multi-frame pass: each of its samples asks
//! every camera of its window where its first vertex lands ([`Camera::view`]), and for cameras
//! that hold still inside the shutter through a pinhole (the common case) the question is the
//! same arithmetic in every camera. [`ViewLanes`] keeps such cameras' poses as `f32x8` lanes and
//! answers for eight of them in one pass of vector operations — the scalar view's operations in
//! the scalar view's order, lane by lane (no fused multiply-add on either side), so the answers
//! are [`Camera::view`]'s bit for bit (tested).

use glam::{Vec2, Vec3};
use wide::{CmpGe, CmpGt, CmpLe, CmpLt, f32x8};

use super::{Camera, CameraView, Depth, Projection};

/// A group of at most eight cameras in lanes.
#[derive(Clone, Debug)]
struct Group {
    /// Camera from world (its inverse pose) and world from camera: three axes' components and
    /// the translation, each component one lane per camera.
    inv: [[f32x8; 3]; 4],
    m: [[f32x8; 3]; 4],
    near: f32x8,
    far: f32x8,
    half: [f32x8; 2],
    offset: [f32x8; 2],
    size: [f32x8; 2],
    film_area: f32x8,
    /// Cameras in use (the last group of a window may be partial).
    count: usize,
}

/// The views of a run of cameras, eight at a time; `None` where some camera of the run moves
/// inside its shutter or has a lens or another projection (its views are [`Camera::view`]'s).
#[derive(Clone, Debug, Default)]
pub struct ViewLanes {
    groups: Vec<Group>,
}

impl ViewLanes {
    /// The lanes of `cameras`, or `None` where one of them is not a still pinhole.
    pub fn new(cameras: &[Camera]) -> Option<Self> {
        let still_pinhole = |c: &Camera| {
            c.projection == Projection::Perspective && c.lens_radius <= 0.0 && c.fixed.is_some()
        };
        if !cameras.iter().all(still_pinhole) {
            return None;
        }
        let groups = cameras
            .chunks(8)
            .map(|chunk| {
                // Unused lanes repeat the first camera (their answers are dropped).
                let at = |i: usize| &chunk[i.min(chunk.len() - 1)];
                let lanes = |f: &dyn Fn(&Camera) -> f32| {
                    f32x8::from(std::array::from_fn::<f32, 8, _>(|i| f(at(i))))
                };
                let affine = |which: usize| -> [[f32x8; 3]; 4] {
                    let pick = move |c: &Camera| {
                        let (m, inv) = c.fixed.expect("a still camera");
                        if which == 0 { inv } else { m }
                    };
                    std::array::from_fn(|col| {
                        std::array::from_fn(|k| {
                            lanes(&|c| {
                                let a = pick(c);
                                let v = match col {
                                    0 => a.matrix3.x_axis,
                                    1 => a.matrix3.y_axis,
                                    2 => a.matrix3.z_axis,
                                    _ => a.translation,
                                };
                                v[k]
                            })
                        })
                    })
                };
                Group {
                    inv: affine(0),
                    m: affine(1),
                    near: lanes(&|c| c.near),
                    far: lanes(&|c| c.far),
                    half: [lanes(&|c| c.half.x), lanes(&|c| c.half.y)],
                    offset: [lanes(&|c| c.offset.x), lanes(&|c| c.offset.y)],
                    size: [
                        lanes(&|c| c.resolution[0] as f32),
                        lanes(&|c| c.resolution[1] as f32),
                    ],
                    film_area: lanes(&|c| c.film_area()),
                    count: chunk.len(),
                }
            })
            .collect();
        Some(Self { groups })
    }

    /// Calls `each(i, view)` for every camera i of the run in order, with its view of world
    /// point `p` (`None` where it does not see it): [`Camera::view`]`(p, _, _, depth_of)` of
    /// each.
    pub fn views(&self, p: Vec3, depth_of: Depth, mut each: impl FnMut(usize, Option<CameraView>)) {
        for (gi, g) in self.groups.iter().enumerate() {
            let v = g.views(p, depth_of);
            for (lane, view) in v.into_iter().take(g.count).enumerate() {
                each(gi * 8 + lane, view);
            }
        }
    }
}

/// `-x` as scalar negation does it (`wide`'s is `0 − x`, which differs at +0): the sign bit flipped.
fn neg(x: f32x8) -> f32x8 {
    x ^ f32x8::splat(-0.0)
}

/// `((a.x · x + a.y · y) + a.z · z) + t`, one component: glam's `Affine3A::transform_point3`.
fn transform(a: &[[f32x8; 3]; 4], k: usize, p: [f32x8; 3]) -> f32x8 {
    a[0][k] * p[0] + a[1][k] * p[1] + a[2][k] * p[2] + a[3][k]
}

impl Group {
    fn views(&self, p: Vec3, depth_of: Depth) -> [Option<CameraView>; 8] {
        let zero = f32x8::splat(0.0);
        let one = f32x8::splat(1.0);
        let pw = [p.x, p.y, p.z].map(f32x8::splat);
        // Camera::sight: the point in camera space, its depth, the near and far planes.
        let p_cam: [f32x8; 3] = std::array::from_fn(|k| transform(&self.inv, k, pw));
        let depth = neg(p_cam[2]);
        let mut ok = !depth.cmp_lt(self.near);
        if depth_of == Depth::Scene {
            ok &= !depth.cmp_gt(self.far);
        }
        // Camera::film_position with the lens centre and focus distance 1.
        let depth2 = zero - p_cam[2];
        ok &= !depth2.cmp_le(zero);
        let s = one / depth2;
        let on: [f32x8; 3] = std::array::from_fn(|k| (zero + (p_cam[k] - zero) * s) / one);
        // Camera::raster_of.
        ok &= !on[2].cmp_ge(zero);
        let film = [on[0] / neg(on[2]), on[1] / neg(on[2])];
        let ndc = [
            (film[0] - self.offset[0]) / self.half[0],
            (film[1] - self.offset[1]) / self.half[1],
        ];
        ok &= !(ndc[0].abs().cmp_gt(one) | ndc[1].abs().cmp_gt(one));
        let half = f32x8::splat(0.5);
        let raster = [
            (ndc[0] + one) * half * self.size[0],
            (one - ndc[1]) * half * self.size[1],
        ];
        // Camera::view.
        let to_p: [f32x8; 3] = std::array::from_fn(|k| p_cam[k] - zero);
        let dist = (to_p[0] * to_p[0] + to_p[1] * to_p[1] + to_p[2] * to_p[2]).sqrt();
        ok &= dist.cmp_gt(zero);
        let cos = depth / dist;
        let k_near = self.near / depth;
        let v: [f32x8; 3] = std::array::from_fn(|k| zero + to_p[k] * k_near);
        let near_point: [f32x8; 3] = std::array::from_fn(|k| transform(&self.m, k, v));
        let lens: [f32x8; 3] = std::array::from_fn(|k| transform(&self.m, k, [zero; 3]));
        let wi: [f32x8; 3] = std::array::from_fn(|k| (lens[k] - pw[k]) / dist);
        let pdf_dir = one / (self.film_area * cos * cos * cos);
        let near_to_far = ((self.far - self.near) / cos).to_array();
        let ok = ok.to_array();
        let (rx, ry) = (raster[0].to_array(), raster[1].to_array());
        let wi = wi.map(|c| c.to_array());
        let np = near_point.map(|c| c.to_array());
        let (dist, pdf_dir) = (dist.to_array(), pdf_dir.to_array());
        std::array::from_fn(|i| {
            (ok[i] != 0.0).then(|| CameraView {
                raster: Vec2::new(rx[i], ry[i]),
                wi: Vec3::new(wi[0][i], wi[1][i], wi[2][i]),
                dist: dist[i],
                near_point: Vec3::new(np[0][i], np[1][i], np[2][i]),
                near_to_far: near_to_far[i],
                pdf_dir: pdf_dir[i],
            })
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenes::temporal::dolly_box;

    fn bits(v: &Option<CameraView>) -> Option<[u32; 11]> {
        v.map(|v| {
            [
                v.raster.x,
                v.raster.y,
                v.wi.x,
                v.wi.y,
                v.wi.z,
                v.dist,
                v.near_point.x,
                v.near_point.y,
                v.near_point.z,
                v.near_to_far,
                v.pdf_dir,
            ]
            .map(f32::to_bits)
        })
    }

    #[test]
    fn eight_lanes_answer_what_each_camera_answers_bit_for_bit() {
        // Eleven frames of a dollying camera (a full group and a partial one), at points in
        // and around the box, behind the cameras, off their films and behind a far clipping
        // plane: every view, and every refusal, is the scalar view's, for points of the scene
        // and for the background's far points (which the far plane does not clip).
        let mut desc = dolly_box(11, 0.8);
        if let Some(c) = desc.camera.as_mut() {
            c.lens = crate::scene::Animated::Static(crate::scene::LensDesc {
                clipping_range_m: [0.05, 2.5],
                ..*c.lens.at(0)
            });
        }
        let cameras: Vec<Camera> = (0..11).map(|f| Camera::new(&desc, f, [37, 29])).collect();
        let lanes = ViewLanes::new(&cameras).expect("still pinholes");
        let mut next = {
            let mut s = 0x2545_f491u32;
            move || {
                s ^= s << 13;
                s ^= s >> 17;
                s ^= s << 5;
                s as f32 / u32::MAX as f32
            }
        };
        let (mut seen, mut unseen, mut beyond_far) = (0, 0, 0);
        for _ in 0..4000 {
            let p = Vec3::new(3.0 * next() - 1.0, 3.0 * next() - 1.0, 4.0 * next() - 1.0);
            for depth_of in [Depth::Scene, Depth::Background] {
                let mut count = 0;
                lanes.views(p, depth_of, |i, v| {
                    let want = cameras[i].view(p, Vec2::splat(0.5), 0.0, depth_of);
                    assert_eq!(bits(&v), bits(&want), "camera {i} at {p}, {depth_of:?}");
                    match (depth_of, v.is_some()) {
                        (Depth::Scene, true) => seen += 1,
                        (Depth::Scene, false) => unseen += 1,
                        (Depth::Background, true) => {
                            let scene = cameras[i].view(p, Vec2::splat(0.5), 0.0, Depth::Scene);
                            beyond_far += usize::from(scene.is_none());
                        }
                        (Depth::Background, false) => {}
                    }
                    count += 1;
                });
                assert_eq!(count, cameras.len());
            }
        }
        assert!(
            beyond_far > 1000,
            "{beyond_far} seen only as the background"
        );
        assert!(seen > 1000 && unseen > 1000, "{seen} {unseen}");
        // A camera with a lens is not a pinhole: no lanes.
        let mut lens = desc.clone();
        if let Some(c) = lens.camera.as_mut() {
            c.lens = crate::scene::Animated::Static(crate::scene::LensDesc {
                f_stop: 2.0,
                ..*c.lens.at(0)
            });
        }
        let with_lens: Vec<Camera> = (0..3).map(|f| Camera::new(&lens, f, [37, 29])).collect();
        assert!(ViewLanes::new(&with_lens).is_none());
    }
}
