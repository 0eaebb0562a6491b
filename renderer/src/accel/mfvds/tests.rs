//! The multi-frame answers against brute force: a plain [`Accel`] per frame, built from the same
//! static world and that frame's dynamic instances, traced frame by frame.

use std::sync::Arc;

use glam::{Affine3A, Vec3};

use super::synthetic::{Animation, Rng, Scene, SceneSpec};
use super::*;
use crate::accel::{Hit, Instance, Motion};
use crate::geometry::Ray;

/// A hit as brute force and MFVDS can both name it: `Err(static instance)` or `Ok(dynamic id)`,
/// the triangle, and the exact distance and barycentrics.
type Key = Option<(Result<u32, u32>, u32, [u32; 3])>;

fn key_of_brute(scene: &Scene, f: usize, h: Option<Hit>) -> Key {
    h.map(|h| {
        (
            scene.hit_owner(f, &h),
            h.prim,
            [h.t.to_bits(), h.b1.to_bits(), h.b2.to_bits()],
        )
    })
}

fn key_of(h: Option<MfHit>) -> Key {
    h.map(|h| {
        let owner = match h.surface {
            Surface::Static { instance } => Err(instance),
            Surface::Dynamic { id, .. } => Ok(id),
        };
        (
            owner,
            h.prim,
            [h.t.to_bits(), h.b1.to_bits(), h.b2.to_bits()],
        )
    })
}

/// How often the answers were not trivial, so a test can show it exercised the masks.
#[derive(Debug, Default)]
struct Seen {
    /// Rays whose changed mask was neither empty nor the whole rest of the window.
    partial_changed: usize,
    any_changed: usize,
    /// Segments blocked in some frames but not all.
    partial_blocked: usize,
    /// Query answers that disagreed with brute force.
    mismatches: usize,
    /// Segments also asked of the clusters near them alone ([`Mfvds::occluded_near`]).
    asked_near: usize,
}

/// Traces `rays` and `segments` through `mf` and through per-frame structures of `scene`,
/// counting disagreements (rather than stopping at the first, so a negative control can count).
fn compare(mf: &Mfvds, scene: &Scene, rays: &[Ray], segments: &[Ray], seed: u64) -> Seen {
    let w = scene.frames.len();
    let full: Vec<Accel> = (0..w).map(|f| scene.frame_accel(f, true)).collect();
    let dynamic: Vec<Accel> = (0..w).map(|f| scene.frame_accel(f, false)).collect();
    let mut rng = Rng::new(seed);
    let mut seen = Seen::default();
    for ray in rays {
        let keys: Vec<Key> = (0..w)
            .map(|f| key_of_brute(scene, f, full[f].intersect(ray)))
            .collect();
        // Every query frame for small windows; for large ones the ends, the middle and one more.
        let queries: Vec<usize> = if w <= 8 {
            (0..w).collect()
        } else {
            vec![0, w / 2, w - 1, (rng.next_u64() % w as u64) as usize]
        };
        for q in queries {
            let got = mf.intersect(ray, q);
            let expected = (0..w)
                .filter(|&f| keys[f] != keys[q])
                .fold(0u64, |m, f| m | 1 << f);
            if key_of(got.hit) != keys[q] || got.changed != expected {
                seen.mismatches += 1;
            }
            let others = window_mask(w) & !(1 << q);
            seen.any_changed += usize::from(expected != 0);
            seen.partial_changed += usize::from(expected != 0 && expected != others);
        }
    }
    for seg in segments {
        let occluded = (0..w)
            .filter(|&f| full[f].occluded(seg))
            .fold(0u64, |m, f| m | 1 << f);
        let dyn_occluded = (0..w)
            .filter(|&f| dynamic[f].occluded(seg))
            .fold(0u64, |m, f| m | 1 << f);
        seen.mismatches += usize::from(mf.occluded_mask(seg) != occluded);
        let f = (rng.next_u64() % w as u64) as usize;
        seen.mismatches += usize::from(mf.occluded_in(seg, f) != (occluded >> f & 1 == 1));
        seen.mismatches += usize::from(mf.dynamic_occluded_mask(seg) != dyn_occluded);
        let some = window_mask(w) & !0xa5a5_a5a5_a5a5_a5a5;
        seen.mismatches +=
            usize::from(mf.dynamic_occluded_mask_in(seg, some) != dyn_occluded & some);
        seen.partial_blocked += usize::from(occluded != 0 && occluded != window_mask(w));
        // The clusters the segment's box overlaps, asked frame by frame.
        let end = seg.at(seg.t_max);
        let reach = crate::geometry::Aabb {
            min: seg.origin.min(end).into(),
            max: seg.origin.max(end).into(),
        };
        let overlaps = |b: &crate::geometry::Aabb| {
            b.min.cmple(reach.max).all() && b.max.cmpge(reach.min).all()
        };
        if let Some(near) = mf.clusters_near(window_mask(w), overlaps) {
            seen.asked_near += usize::from(!near.is_empty());
            for f in 0..w {
                seen.mismatches +=
                    usize::from(mf.occluded_near(&near, seg, f) != (dyn_occluded >> f & 1 == 1));
            }
        }
    }
    seen
}

fn spec(window: usize, share: f32, animations: &[Animation], seed: u64) -> SceneSpec {
    SceneSpec {
        window,
        triangles: 9000,
        dynamic_share: share,
        animations: animations.to_vec(),
        speed: 0.15,
        seed,
    }
}

const ALL: [Animation; 4] = [
    Animation::Rigid,
    Animation::Deforming,
    Animation::Blinking,
    Animation::Still,
];

fn check(spec: &SceneSpec, rays: usize) -> Seen {
    let scene = Scene::generate(spec);
    let mf = Mfvds::build(Arc::new(scene.static_accel()), &scene.frames).unwrap();
    let r = scene.rays(rays, false, spec.seed + 1);
    let s = scene.rays(rays, true, spec.seed + 2);
    let seen = compare(&mf, &scene, &r, &s, spec.seed + 3);
    assert_eq!(seen.mismatches, 0, "{spec:?}: {seen:?}");
    seen
}

#[test]
fn bitmasks_equal_brute_force_for_every_window_and_dynamic_share() {
    for window in [1, 8, 32, 64] {
        for share in [0.0, 0.1, 0.5] {
            let spec = spec(window, share, &ALL, 7 + window as u64);
            let seen = check(&spec, 2000);
            if share == 0.0 || window == 1 {
                // Nothing changes between frames (or there is only one).
                assert_eq!(seen.any_changed + seen.partial_blocked, 0, "{spec:?}");
            } else {
                // The comparison was not vacuous: masks with some frames set and some clear.
                assert!(seen.partial_changed > 50, "{spec:?}: {seen:?}");
                assert!(seen.partial_blocked > 50, "{spec:?}: {seen:?}");
            }
        }
    }
}

#[test]
fn bitmasks_equal_brute_force_for_each_kind_of_animation() {
    for animation in ALL {
        for window in [8, 32] {
            let spec = spec(window, 0.5, &[animation], 100 + window as u64);
            let seen = check(&spec, 1500);
            if animation == Animation::Still {
                assert_eq!(seen.any_changed + seen.partial_blocked, 0, "{spec:?}");
            } else {
                assert!(seen.partial_changed > 50, "{spec:?}: {seen:?}");
            }
        }
    }
}

#[test]
fn deforming_objects_tested_swept_answer_as_each_placement_alone() {
    // Deforming blobs (a bottom level per frame under one transform) beside rigid and
    // blinking objects: the swept clusters give brute force's answers, as the per-placement
    // tests do; lanes that answer for the wrong placement's frames do not.
    let spec = spec(
        17,
        0.5,
        &[Animation::Deforming, Animation::Rigid, Animation::Blinking],
        41,
    );
    let scene = Scene::generate(&spec);
    let r = scene.rays(1500, false, 1);
    let s = scene.rays(1500, true, 2);
    let build = |sweep_deforming| {
        let options = BuildOptions {
            sweep_deforming,
            ..Default::default()
        };
        Mfvds::build_with(Arc::new(scene.static_accel()), &scene.frames, options).unwrap()
    };
    let (swept, alone) = (build(true), build(false));
    assert!(swept.swept_cluster_count() > 0);
    assert_eq!(alone.swept_cluster_count(), 0);
    for mf in [&swept, &alone] {
        let seen = compare(mf, &scene, &r, &s, 3);
        assert_eq!(seen.mismatches, 0, "{seen:?}");
        assert!(seen.partial_blocked > 50, "{seen:?}");
        assert!(seen.asked_near > 50, "{seen:?}");
    }
    let mut wrong = build(true);
    for c in &mut wrong.clusters {
        if let Some(sw) = &mut c.swept {
            sw.misattribute_lanes();
        }
    }
    let seen = compare(&wrong, &scene, &r, &s, 3);
    assert!(seen.mismatches > 20, "negative control: {seen:?}");
}

#[test]
fn fast_motion_and_every_placement_alone_or_one_cluster_per_object() {
    // Objects that cross several of their own sizes per frame, under each clustering extreme.
    let spec = SceneSpec {
        speed: 1.0,
        ..spec(32, 0.3, &[Animation::Rigid, Animation::Blinking], 5)
    };
    let scene = Scene::generate(&spec);
    let r = scene.rays(1500, false, 1);
    let s = scene.rays(1500, true, 2);
    let mut clusters = Vec::new();
    for max_growth in [0.0, 2.0, f32::INFINITY] {
        let mf = Mfvds::build_with(
            Arc::new(scene.static_accel()),
            &scene.frames,
            BuildOptions {
                max_growth,
                ..Default::default()
            },
        )
        .unwrap();
        let seen = compare(&mf, &scene, &r, &s, 3);
        assert_eq!(seen.mismatches, 0, "max_growth {max_growth}: {seen:?}");
        clusters.push(mf.cluster_count());
        // Every placement lies in the swept box of a cluster that lists its frames.
        for p in mf.placements() {
            assert!(
                mf.cluster_bounds().any(|(b, frames)| {
                    frames & p.frames == p.frames && b.union(p.bounds()) == b
                })
            );
        }
    }
    assert!(
        clusters[0] > clusters[1] && clusters[1] > clusters[2],
        "{clusters:?}"
    );
}

#[test]
fn negative_control_a_structure_of_the_wrong_frames_disagrees() {
    // The same instances shifted by one frame slot: the comparison must notice.
    let spec = spec(8, 0.5, &ALL, 11);
    let scene = Scene::generate(&spec);
    let mut shifted = scene.frames.clone();
    shifted.rotate_left(1);
    let mf = Mfvds::build(Arc::new(scene.static_accel()), &shifted).unwrap();
    let r = scene.rays(500, false, 1);
    let s = scene.rays(500, true, 2);
    let seen = compare(&mf, &scene, &r, &s, 3);
    assert!(seen.mismatches > 50, "{seen:?}");
}

// Hand-made cases.

fn quad(half_x: f32, half_y: f32) -> Arc<Blas> {
    let p = [
        [-half_x, -half_y, 0.0],
        [half_x, -half_y, 0.0],
        [half_x, half_y, 0.0],
        [-half_x, half_y, 0.0],
    ];
    Arc::new(Blas::build(&p, &[[0, 1, 2], [0, 2, 3]]))
}

/// A wall at z = −5 (static instance 0).
fn wall() -> Arc<Accel> {
    let m = Affine3A::from_translation(Vec3::new(0.0, 0.0, -5.0));
    Arc::new(Accel::build(
        vec![quad(50.0, 50.0)],
        vec![Instance {
            blas: 0,
            motion: Motion::new(vec![0.0], vec![m]),
        }],
    ))
}

fn mask(frames: &[usize]) -> u64 {
    frames.iter().fold(0, |m, f| m | 1 << f)
}

#[test]
fn an_object_crossing_the_ray_between_frames() {
    // A 2.5-wide card at z = 0 slides along x by 1 per frame: centred at x = f − 4, it covers the
    // ray down the z axis in frames 3, 4 and 5, each time at a different point.
    let card = quad(1.25, 1.25);
    let frames: Vec<Vec<DynamicInstance>> = (0..8)
        .map(|f| {
            vec![DynamicInstance {
                id: 7,
                blas: card.clone(),
                world_from_object: Affine3A::from_translation(Vec3::new(f as f32 - 4.0, 0.0, 0.0)),
            }]
        })
        .collect();
    let mf = Mfvds::build(wall(), &frames).unwrap();
    let ray = Ray::new(Vec3::new(0.0, 0.0, 5.0), -Vec3::Z, f32::INFINITY, 0.0);

    // From a frame where the wall is seen: the card changes frames 3–5.
    let a = mf.intersect(&ray, 0);
    let h = a.hit.unwrap();
    assert_eq!(h.surface, Surface::Static { instance: 0 });
    assert!((h.t - 10.0).abs() < 1e-5);
    assert_eq!(a.changed, mask(&[3, 4, 5]));

    // From frame 4, on the card: frames 3 and 5 hit the card elsewhere, the others the wall.
    let b = mf.intersect(&ray, 4);
    let h = b.hit.unwrap();
    assert!(matches!(h.surface, Surface::Dynamic { id: 7, .. }));
    assert!((h.t - 5.0).abs() < 1e-5);
    assert_eq!(b.changed, mf.window_mask() & !mask(&[4]));
    let in3 = mf.intersect(&ray, 3).hit.unwrap();
    assert!(matches!(in3.surface, Surface::Dynamic { id: 7, .. }) && !in3.same_answer(&h));

    // Segments: blocked by the card in 3–5 when they reach past it, by the wall in all frames
    // when they reach past the wall, by nothing when they stop short.
    let seg = |t_max| Ray::new(ray.origin, ray.dir, t_max, 0.0);
    assert_eq!(mf.occluded_mask(&seg(7.0)), mask(&[3, 4, 5]));
    assert_eq!(mf.occluded_mask(&seg(4.0)), 0);
    assert!(mf.occluded_in(&seg(7.0), 4) && !mf.occluded_in(&seg(7.0), 2));
    assert!(!mf.occluded_in(&seg(7.0), 8) && mf.occluded_in(&seg(11.0), 8));
    assert_eq!(mf.occluded_mask(&seg(11.0)), mf.window_mask());
    assert_eq!(mf.dynamic_occluded_mask(&seg(11.0)), mask(&[3, 4, 5]));
    assert_eq!(
        mf.dynamic_occluded_mask_in(&seg(11.0), mask(&[0, 4, 5])),
        mask(&[4, 5])
    );
    // A frame outside the window sees the static world alone.
    assert_eq!(
        mf.intersect(&ray, 8).hit.unwrap().surface,
        Surface::Static { instance: 0 }
    );
}

#[test]
fn what_differs_and_what_does_not() {
    // Id 1 stands still in front of the wall in every frame; id 2 is in front of it in frames
    // 0–3 only; id 3 moves behind the wall (never visible from the front).
    let card = quad(1.0, 1.0);
    let at = |z: f32| Affine3A::from_translation(Vec3::new(0.0, 0.0, z));
    let frames: Vec<Vec<DynamicInstance>> = (0..6)
        .map(|f| {
            let mut v = vec![
                DynamicInstance {
                    id: 3,
                    blas: card.clone(),
                    world_from_object: at(-6.0 - f as f32),
                },
                DynamicInstance {
                    id: 1,
                    blas: card.clone(),
                    world_from_object: at(1.0),
                },
            ];
            if f < 4 {
                v.push(DynamicInstance {
                    id: 2,
                    blas: card.clone(),
                    world_from_object: at(2.0),
                });
            }
            v
        })
        .collect();
    let mf = Mfvds::build(wall(), &frames).unwrap();
    let ray = Ray::new(Vec3::new(0.3, 0.2, 5.0), -Vec3::Z, f32::INFINITY, 0.0);

    // Frame 0 sees id 2; frames 4 and 5 lack it and see id 1 behind: they differ.
    let a = mf.intersect(&ray, 0);
    assert!(matches!(
        a.hit.unwrap().surface,
        Surface::Dynamic { id: 2, .. }
    ));
    assert_eq!(a.changed, mask(&[4, 5]));
    // Frame 5 sees id 1, the same placement as in every frame, but id 2 is in front in 0–3.
    let b = mf.intersect(&ray, 5);
    assert!(matches!(
        b.hit.unwrap().surface,
        Surface::Dynamic { id: 1, .. }
    ));
    assert_eq!(b.changed, mask(&[0, 1, 2, 3]));
    // Id 3 moves every frame but only behind the wall: the wall's answer holds everywhere.
    let back = Ray::new(Vec3::new(0.3, 0.2, -5.5), -Vec3::Z, f32::INFINITY, 0.0);
    let c = mf.intersect(&back, 2);
    assert!(matches!(
        c.hit.unwrap().surface,
        Surface::Dynamic { id: 3, .. }
    ));
    assert_eq!(c.changed, mf.window_mask() & !mask(&[2]));
    let front = Ray::new(Vec3::new(3.0, 0.2, 5.0), -Vec3::Z, f32::INFINITY, 0.0);
    assert_eq!(mf.intersect(&front, 2).changed, 0);

    // Which instances exist where.
    assert_eq!(mf.frame_instances(0).collect::<Vec<_>>(), [1, 2, 3]);
    assert_eq!(mf.frame_instances(5).collect::<Vec<_>>(), [1, 3]);
    assert_eq!(mf.frame_instances(6).count(), 0);
    assert_eq!(mf.frames_of(2), mask(&[0, 1, 2, 3]));
    assert_eq!(mf.frames_of(9), 0);
    assert!(mf.is_unchanging(1) && !mf.is_unchanging(2) && !mf.is_unchanging(3));
    let p = mf.placement_in(3, 4).unwrap();
    assert_eq!(p.frames, mask(&[4]));
    assert_eq!(p.world_from_object, at(-10.0));
    // One placement for id 1 in all six frames, one for id 2 in four, six for id 3.
    assert_eq!(mf.placements().len(), 8);
}

#[test]
fn grazing_rays_along_the_swept_boxes_agree_with_brute_force() {
    // Axis-aligned cards (flat boxes) that creep by a fraction of their size per frame, and rays
    // aimed at their edges and corners or lying in the planes of their boxes' faces.
    let card = quad(0.5, 0.5);
    let frames: Vec<Vec<DynamicInstance>> = (0..16)
        .map(|f| {
            (0..4)
                .map(|k| DynamicInstance {
                    id: k,
                    blas: card.clone(),
                    world_from_object: Affine3A::from_translation(Vec3::new(
                        2.0 * k as f32 + 0.05 * f as f32,
                        0.03 * f as f32,
                        0.0,
                    )),
                })
                .collect()
        })
        .collect();
    let scene = Scene {
        static_blas: vec![quad(50.0, 50.0)],
        static_instances: vec![Instance {
            blas: 0,
            motion: Motion::new(
                vec![0.0],
                vec![Affine3A::from_translation(Vec3::new(0.0, 0.0, -5.0))],
            ),
        }],
        frames,
        static_triangles: 2,
        dynamic_triangles: 8,
    };
    let mut rng = Rng::new(3);
    let mut rays = Vec::new();
    for _ in 0..3000 {
        let k = (rng.next_u64() % 4) as f32;
        let f = (rng.next_u64() % 16) as f32;
        let (x0, y0) = (2.0 * k + 0.05 * f, 0.03 * f);
        // A point on an edge or a corner of the card in some frame.
        let s = rng.range(-0.5, 0.5);
        let e = [
            Vec3::new(x0 + 0.5, y0 + s, 0.0),
            Vec3::new(x0 - 0.5, y0 + s, 0.0),
            Vec3::new(x0 + s, y0 + 0.5, 0.0),
            Vec3::new(x0 + 0.5, y0 + 0.5, 0.0),
        ][(rng.next_u64() % 4) as usize];
        let o = if rng.f32() < 0.3 {
            // In the plane of the card (z = 0: the flat box's both faces) or of a box side.
            Vec3::new(e.x - 3.0, e.y + rng.range(-1.0, 1.0), 0.0)
        } else {
            e + rng.direction() * 4.0
        };
        let d = (e - o).normalize();
        rays.push(Ray::new(o, d, f32::INFINITY, 0.0));
        rays.push(Ray::new(o, d, (e - o).length() * rng.range(0.9, 1.1), 0.0));
    }
    let mf = Mfvds::build(Arc::new(scene.static_accel()), &scene.frames).unwrap();
    let seen = compare(&mf, &scene, &rays, &rays, 9);
    assert_eq!(seen.mismatches, 0, "{seen:?}");
    assert!(seen.partial_changed > 100, "{seen:?}");
}

#[test]
fn the_structure_can_be_shared_between_threads() {
    fn shared<T: Send + Sync>() {}
    shared::<Mfvds>();
}

#[test]
fn bad_windows_are_errors() {
    let card = quad(1.0, 1.0);
    let inst = |id, m| DynamicInstance {
        id,
        blas: card.clone(),
        world_from_object: m,
    };
    assert_eq!(
        Mfvds::build(wall(), &[]).unwrap_err(),
        MfvdsError::WindowSize { found: 0 }
    );
    assert_eq!(
        Mfvds::build(wall(), &vec![Vec::new(); 65]).unwrap_err(),
        MfvdsError::WindowSize { found: 65 }
    );
    assert!(Mfvds::build(wall(), &vec![Vec::new(); 64]).is_ok());
    let twice = vec![
        vec![inst(1, Affine3A::IDENTITY)],
        vec![
            inst(1, Affine3A::IDENTITY),
            inst(1, Affine3A::from_translation(Vec3::X)),
        ],
    ];
    assert_eq!(
        Mfvds::build(wall(), &twice).unwrap_err(),
        MfvdsError::DuplicateId { frame: 1, id: 1 }
    );
    let flat = vec![vec![inst(
        4,
        Affine3A::from_scale(Vec3::new(1.0, 0.0, 1.0)),
    )]];
    assert_eq!(
        Mfvds::build(wall(), &flat).unwrap_err(),
        MfvdsError::BadTransform { frame: 0, id: 4 }
    );
    let nan = vec![vec![inst(5, Affine3A::from_translation(Vec3::NAN))]];
    assert!(matches!(
        Mfvds::build(wall(), &nan),
        Err(MfvdsError::BadTransform { .. })
    ));
}

/// A grid of `n` × `n` squares in z = 0 (half-size 1), its points lifted by `lift(x, y)`;
/// `drop` leaves out the last `drop` triangles.
fn bent_grid(n: u32, lift: impl Fn(f32, f32) -> f32, drop: usize) -> Arc<Blas> {
    let mut p = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            let (x, y) = (
                2.0 * i as f32 / n as f32 - 1.0,
                2.0 * j as f32 / n as f32 - 1.0,
            );
            p.push([x, y, lift(x, y)]);
        }
    }
    let mut t = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let a = j * (n + 1) + i;
            t.push([a, a + 1, a + n + 2]);
            t.push([a, a + n + 2, a + n + 1]);
        }
    }
    t.truncate(t.len() - drop);
    Arc::new(Blas::build(&p, &t))
}

#[test]
fn swept_lanes_holding_several_frames_and_refused_sweeps_answer_as_brute_force() {
    // Object 1: a grid that holds still over frames 0–3 (one placement, four frames), then
    // bends a little more each frame; object 2: a grid losing triangles from frame to frame
    // (different triangle sets: no sweep). Both under one scaled, translated transform.
    let w: usize = 12;
    let still = bent_grid(6, |_, _| 0.0, 0);
    let m = Affine3A::from_scale_rotation_translation(
        Vec3::splat(1.3),
        glam::Quat::from_rotation_y(0.2),
        Vec3::new(0.1, 0.0, -2.0),
    );
    let frames: Vec<Vec<DynamicInstance>> = (0..w)
        .map(|f| {
            let bend = f.saturating_sub(3) as f32 * 0.04;
            vec![
                DynamicInstance {
                    id: 1,
                    blas: if f <= 3 {
                        still.clone()
                    } else {
                        bent_grid(6, |x, y| bend * (3.0 * x + 2.0 * y).sin(), 0)
                    },
                    world_from_object: m,
                },
                DynamicInstance {
                    id: 2,
                    blas: bent_grid(4, |x, _| 0.1 * x * f as f32, f % 3),
                    world_from_object: Affine3A::from_translation(Vec3::new(0.5, 0.2, -3.0)),
                },
            ]
        })
        .collect();
    let mf = Mfvds::build(Arc::new(Accel::default()), &frames).unwrap();
    assert_eq!(
        mf.swept_cluster_count(),
        1,
        "object 1 swept, object 2 refused"
    );
    let per_frame: Vec<Accel> = (0..w)
        .map(|f| {
            let (blas, instances): (Vec<_>, Vec<_>) = frames[f]
                .iter()
                .enumerate()
                .map(|(k, d)| {
                    let inst = Instance {
                        blas: k as u32,
                        motion: Motion::new(vec![0.0], vec![d.world_from_object]),
                    };
                    (d.blas.clone(), inst)
                })
                .unzip();
            Accel::build(blas, instances)
        })
        .collect();
    let mut rng = super::synthetic::Rng::new(5);
    let (mut partial, mut mismatches) = (0, 0);
    for _ in 0..4000 {
        let o = Vec3::new(rng.range(-2.0, 2.0), rng.range(-2.0, 2.0), 2.0);
        let end = Vec3::new(
            rng.range(-2.0, 2.0),
            rng.range(-2.0, 2.0),
            rng.range(-4.5, -1.0),
        );
        let seg = Ray::new(o, end - o, 1.0, 0.0);
        let expected = (0..w)
            .filter(|&f| per_frame[f].occluded(&seg))
            .fold(0u64, |b, f| b | 1 << f);
        mismatches += usize::from(mf.dynamic_occluded_mask(&seg) != expected);
        partial += usize::from(expected != 0 && expected != window_mask(w));
        // The closest hit and the frames whose closest hit differs (its own placement left
        // out of the blocking test: the still frames share it).
        let ray = Ray::new(o, end - o, f32::INFINITY, 0.0);
        let key = |h: Option<Hit>| h.map(|h| (h.instance, h.prim, h.t.to_bits()));
        let keys: Vec<_> = (0..w).map(|f| key(per_frame[f].intersect(&ray))).collect();
        for q in [0, 2, 7, w - 1] {
            let got = mf.intersect(&ray, q);
            let want = (0..w)
                .filter(|&f| keys[f] != keys[q])
                .fold(0u64, |b, f| b | 1 << f);
            let hit = got.hit.map(|h| match h.surface {
                Surface::Dynamic { id, .. } => (id - 1, h.prim, h.t.to_bits()),
                Surface::Static { .. } => (u32::MAX, 0, 0),
            });
            mismatches += usize::from(got.changed != want || hit != keys[q]);
        }
    }
    assert_eq!(mismatches, 0);
    assert!(
        partial > 100,
        "{partial} segments blocked in some frames only"
    );
}
