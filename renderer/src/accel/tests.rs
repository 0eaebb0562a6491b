//! Tests of the whole kernel (wide BVH, triangle packets, both levels) against brute force: every
//! query must answer what testing every triangle of every instance with the scalar watertight
//! test answers.

use std::sync::Arc;

use glam::{Affine3A, Quat, Vec3};

use super::triangle::{RayPrep, TriHit, intersect};
use super::{Accel, Blas, Hit, Instance, Motion};
use crate::geometry::Ray;

/// xorshift32 in [0, 1).
struct Rng(u32);

impl Rng {
    fn f(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 17;
        self.0 ^= self.0 << 5;
        (self.0 >> 8) as f32 / (1 << 24) as f32
    }

    fn sym(&mut self) -> f32 {
        self.f() * 2.0 - 1.0
    }

    fn vec(&mut self) -> Vec3 {
        Vec3::new(self.sym(), self.sym(), self.sym())
    }

    fn dir(&mut self) -> Vec3 {
        loop {
            let v = self.vec();
            if v.length_squared() > 1e-2 && v.length_squared() <= 1.0 {
                return v.normalize();
            }
        }
    }
}

struct Mesh {
    points: Vec<[f32; 3]>,
    tris: Vec<[u32; 3]>,
}

impl Mesh {
    fn corners(&self, t: usize) -> [Vec3; 3] {
        self.tris[t].map(|i| Vec3::from(self.points[i as usize]))
    }

    /// Random triangles of assorted sizes, some long and thin, in [-1, 1]³.
    fn soup(rng: &mut Rng, n: usize) -> Self {
        let mut points = Vec::new();
        for k in 0..n {
            let c = rng.vec();
            let size = if k % 7 == 0 { 0.8 } else { 0.08 };
            let thin = if k % 5 == 0 { 0.01 } else { 1.0 };
            let a = c + rng.vec() * size;
            let b = c + rng.vec() * size;
            let d = a.lerp(b, 0.5) + rng.vec() * size * thin;
            points.extend([a, b, d].map(|p| p.to_array()));
        }
        let tris = (0..n as u32)
            .map(|k| [3 * k, 3 * k + 1, 3 * k + 2])
            .collect();
        Self { points, tris }
    }

    /// A closed, bumpy "cube sphere": each cube face an `n × n` grid, vertices shared along every
    /// edge, pushed out to a sphere and displaced.
    fn closed(n: u32) -> Self {
        let mut points = Vec::new();
        let mut index = std::collections::HashMap::new();
        let mut tris = Vec::new();
        let mut vertex = |p: [i32; 3], points: &mut Vec<[f32; 3]>| -> u32 {
            *index.entry(p).or_insert_with(|| {
                let v = Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32) / n as f32;
                let s = v.normalize();
                let r =
                    1.0 + 0.1 * (7.0 * s.x).sin() * (5.0 * s.y).cos() + 0.05 * (11.0 * s.z).sin();
                points.push((s * r).to_array());
                points.len() as u32 - 1
            })
        };
        let n = n as i32;
        for axis in 0..3 {
            for side in [-n, n] {
                let at = |i: i32, j: i32| {
                    let mut p = [0; 3];
                    p[axis] = side;
                    p[(axis + 1) % 3] = i;
                    p[(axis + 2) % 3] = j;
                    p
                };
                for i in (-n..n).step_by(2) {
                    for j in (-n..n).step_by(2) {
                        let q = [at(i, j), at(i + 2, j), at(i + 2, j + 2), at(i, j + 2)]
                            .map(|p| vertex(p, &mut points));
                        let (t0, t1) = if side > 0 {
                            ([q[0], q[1], q[2]], [q[0], q[2], q[3]])
                        } else {
                            ([q[0], q[2], q[1]], [q[0], q[3], q[2]])
                        };
                        tris.extend([t0, t1]);
                    }
                }
            }
        }
        Self { points, tris }
    }
}

/// The closest hit by testing every triangle of every instance (first found among equal `t`).
fn brute(meshes: &[&Mesh], instances: &[Instance], ray: &Ray) -> Option<Hit> {
    let mut best: Option<Hit> = None;
    let mut t_max = ray.t_max;
    for (id, inst) in instances.iter().enumerate() {
        let m = inst.motion.inverse_at(ray.time);
        let prep = RayPrep::new(m.transform_point3(ray.origin), m.transform_vector3(ray.dir));
        let mesh = meshes[inst.blas as usize];
        for k in 0..mesh.tris.len() {
            if let Some(TriHit { t, b1, b2 }) = intersect(&prep, &mesh.corners(k), t_max) {
                t_max = t;
                best = Some(Hit {
                    t,
                    b1,
                    b2,
                    instance: id as u32,
                    prim: k as u32,
                });
            }
        }
    }
    best
}

/// The accelerated answer equals brute force: hit or miss alike, the same triangle at the same
/// distance, or, where several triangles meet the ray within a few ulps of each other (through a
/// shared vertex or edge), one of them: a box whose entry distance rounds to the best distance so
/// far is not entered, as in any BVH, so such near-ties may go either way.
fn check(accel: &Accel, meshes: &[&Mesh], ray: &Ray) -> Option<Hit> {
    let want = brute(meshes, accel.instances(), ray);
    let got = accel.intersect(ray);
    match (got, want) {
        (None, None) => {}
        (Some(g), Some(w)) => {
            let ulps = (g.t.to_bits() as i64 - w.t.to_bits() as i64).abs();
            assert!(ulps <= 4, "ray {ray:?}: t {} against {}", g.t, w.t);
            if (g.instance, g.prim) != (w.instance, w.prim) {
                // A near-tie: the reported triangle must be hit at the reported distance.
                let inst = &accel.instances()[g.instance as usize];
                let m = inst.motion.inverse_at(ray.time);
                let prep =
                    RayPrep::new(m.transform_point3(ray.origin), m.transform_vector3(ray.dir));
                let mesh = meshes[inst.blas as usize];
                let h = intersect(&prep, &mesh.corners(g.prim as usize), f32::INFINITY);
                assert_eq!(h.map(|h| h.t.to_bits()), Some(g.t.to_bits()), "ray {ray:?}");
            }
        }
        _ => panic!("ray {ray:?}: accel {got:?}, brute force {want:?}"),
    }
    // Any-hit agrees with closest-hit.
    assert_eq!(accel.occluded(ray), got.is_some(), "ray {ray:?}");
    got
}

fn one(mesh: &Mesh) -> Accel {
    Accel::build(
        vec![Arc::new(Blas::build(&mesh.points, &mesh.tris))],
        vec![Instance {
            blas: 0,
            motion: Motion::new(vec![0.0], vec![Affine3A::IDENTITY]),
        }],
    )
}

#[test]
fn wide_bvh_matches_brute_force_on_random_rays() {
    let mut rng = Rng(12345);
    let mesh = Mesh::soup(&mut rng, 3000);
    let accel = one(&mesh);
    let mut hits = 0;
    for k in 0..3000 {
        let org = rng.vec() * 1.5;
        let t_max = if k % 3 == 0 {
            rng.f() * 2.0
        } else {
            f32::INFINITY
        };
        let ray = Ray::new(org, rng.dir(), t_max, 0.0);
        hits += check(&accel, &[&mesh], &ray).is_some() as u32;
    }
    assert!(
        hits > 1000 && hits < 2900,
        "{hits} hits: the test needs hits and misses"
    );
}

#[test]
fn closed_mesh_leaks_no_ray_through_its_edges_and_vertices() {
    let mesh = Mesh::closed(24);
    let accel = one(&mesh);
    let mut rng = Rng(99);
    // Aim at every vertex, at edge midpoints and at points along edges, from inside.
    let mut targets: Vec<Vec3> = mesh.points.iter().map(|&p| Vec3::from(p)).collect();
    for (k, t) in mesh.tris.iter().enumerate().step_by(3) {
        let c = t.map(|i| Vec3::from(mesh.points[i as usize]));
        targets.push((c[0] + c[1]) * 0.5);
        targets.push(c[1].lerp(c[2], (k % 97) as f32 / 97.0));
    }
    for (k, target) in targets.iter().enumerate() {
        // Axis-aligned origins too, so edge functions come out exactly zero.
        let org = if k % 4 == 0 {
            Vec3::ZERO
        } else {
            rng.vec() * 0.4
        };
        let ray = Ray::new(org, (*target - org).normalize(), f32::INFINITY, 0.0);
        let hit = check(&accel, &[&mesh], &ray);
        assert!(
            hit.is_some(),
            "ray to {target} leaked out of the closed mesh"
        );
    }
    // Axis-parallel rays through the grid's lattice lines: the exact (double) path.
    for i in -20..=20 {
        let ray = Ray::new(
            Vec3::ZERO,
            Vec3::new(i as f32 / 20.0, 0.0, 1.0),
            f32::INFINITY,
            0.0,
        );
        assert!(check(&accel, &[&mesh], &ray).is_some());
        let ray = Ray::new(
            Vec3::new(0.0, i as f32 / 40.0, 0.0),
            Vec3::X,
            f32::INFINITY,
            0.0,
        );
        assert!(check(&accel, &[&mesh], &ray).is_some());
    }
}

#[test]
fn instanced_and_moving_instances_answer_at_the_ray_time() {
    let mut rng = Rng(7);
    let soup = Mesh::soup(&mut rng, 400);
    let ball = Mesh::closed(6);
    let meshes = [&soup, &ball];
    let blas: Vec<Arc<Blas>> = meshes
        .iter()
        .map(|m| Arc::new(Blas::build(&m.points, &m.tris)))
        .collect();
    let mut instances = Vec::new();
    for k in 0..40 {
        let place = |rng: &mut Rng| {
            Affine3A::from_scale_rotation_translation(
                Vec3::splat(0.3 + rng.f() * 0.5),
                Quat::from_axis_angle(rng.dir(), rng.f() * 6.0),
                rng.vec() * 6.0,
            )
        };
        let motion = if k % 3 == 0 {
            // Moving: three keys across the shutter.
            Motion::new(
                vec![0.0, 0.5, 1.0],
                (0..3).map(|_| place(&mut rng)).collect(),
            )
        } else {
            Motion::new(vec![0.0], vec![place(&mut rng)])
        };
        instances.push(Instance {
            blas: k % 2,
            motion,
        });
    }
    let accel = Accel::build(blas, instances);
    let mut moving_hits = 0;
    for k in 0..2000 {
        let time = [0.0, 0.25, 0.5, 0.9, 1.0][k % 5];
        let ray = Ray::new(rng.vec() * 7.0, rng.dir(), f32::INFINITY, time);
        if let Some(h) = check(&accel, &meshes, &ray) {
            moving_hits += (h.instance % 3 == 0) as u32;
        }
    }
    assert!(
        moving_hits > 50,
        "only {moving_hits} hits on moving instances"
    );
}

#[test]
fn occlusion_agrees_with_the_closest_hit_at_every_distance() {
    let mut rng = Rng(2024);
    let mesh = Mesh::soup(&mut rng, 2000);
    let accel = one(&mesh);
    let (mut blocked, mut clear) = (0, 0);
    for _ in 0..3000 {
        let org = rng.vec() * 1.2;
        let dir = rng.dir();
        let t_max = rng.f() * 3.0;
        let ray = Ray::new(org, dir, t_max, 0.0);
        let closest = accel.intersect(&Ray::new(org, dir, f32::INFINITY, 0.0));
        let want = closest.is_some_and(|h| h.t < t_max);
        assert_eq!(accel.occluded(&ray), want, "ray {ray:?}");
        if want { blocked += 1 } else { clear += 1 }
    }
    assert!(
        blocked > 300 && clear > 300,
        "{blocked} blocked, {clear} clear"
    );
}

#[test]
fn empty_and_tiny_structures_answer_nothing_or_their_one_triangle() {
    let empty = Accel::build(vec![Arc::new(Blas::default())], vec![]);
    let ray = Ray::new(Vec3::ZERO, Vec3::Z, f32::INFINITY, 0.0);
    assert!(empty.intersect(&ray).is_none() && !empty.occluded(&ray));
    // One triangle (the root is a leaf), and a triangle naming a missing point.
    let mesh = Mesh {
        points: vec![[-1.0, -1.0, 2.0], [1.0, -1.0, 2.0], [0.0, 1.0, 2.0]],
        tris: vec![[0, 1, 2], [0, 1, 9]],
    };
    let blas = Blas::build(&mesh.points, &mesh.tris);
    assert_eq!(blas.triangle_count(), 1);
    let accel = Accel::build(
        vec![Arc::new(blas)],
        vec![Instance {
            blas: 0,
            motion: Motion::new(vec![0.0], vec![Affine3A::IDENTITY]),
        }],
    );
    let h = accel.intersect(&ray).expect("hits the triangle");
    assert_eq!((h.t, h.prim), (2.0, 0));
}

#[test]
fn a_degenerate_deep_tree_still_answers_exactly() {
    // Small squares across the x axis at exponentially growing distances: the SAH peels a few
    // off per level, so the tree is deep and a ray along x enters every box (the traversal stack
    // outgrows its fixed part and spills).
    let mut points = Vec::new();
    let mut tris = Vec::new();
    for i in 0..400u32 {
        let x = 1.1f32.powi(i as i32);
        let s = 0.5 + i as f32 * 0.01;
        points.extend([[x, -s, -s], [x, s, -s], [x, 0.0, s]]);
        tris.push([3 * i, 3 * i + 1, 3 * i + 2]);
    }
    let mesh = Mesh { points, tris };
    let accel = one(&mesh);
    for (k, org) in [-1e20f32, 0.5, 1.05, 1.5e3, 3e8].into_iter().enumerate() {
        for dir in [Vec3::X, -Vec3::X, Vec3::new(1.0, 1e-3, -1e-3).normalize()] {
            let ray = Ray::new(Vec3::new(org, 0.0, 0.0), dir, f32::INFINITY, 0.0);
            let hit = check(&accel, &[&mesh], &ray);
            if k == 1 && dir == Vec3::X {
                assert_eq!(hit.map(|h| h.prim), Some(0));
            }
        }
    }
}

#[test]
fn a_closed_room_around_small_triangles_leaks_nothing_and_matches_brute_force() {
    // Six huge wall quads around a cloud of small triangles (boxes of every size): rays from
    // inside always hit something, and the closest hit is brute force's.
    let mut rng = Rng(5);
    let mut mesh = Mesh::soup(&mut rng, 1500);
    for p in &mut mesh.points {
        *p = (Vec3::from(*p) * 0.1).to_array();
    }
    let cube = Mesh::closed(1);
    let base = mesh.points.len() as u32;
    mesh.points.extend(
        cube.points
            .iter()
            .map(|&p| (Vec3::from(p) * 5.0).to_array()),
    );
    mesh.tris
        .extend(cube.tris.iter().map(|t| t.map(|i| i + base)));
    let accel = one(&mesh);
    for k in 0..3000 {
        // Inside the cube: its faces are 5 / √3 from the centre.
        let org = if k % 3 == 0 {
            Vec3::ZERO
        } else {
            rng.vec() * 1.5
        };
        let ray = Ray::new(org, rng.dir(), f32::INFINITY, 0.0);
        assert!(
            check(&accel, &[&mesh], &ray).is_some(),
            "ray {ray:?} left the room"
        );
    }
}

/// Fans of segments as the multi-frame pass tests them: from a point on a surface moved off it
/// (`offset_origin`, to either side; on edges and corners too) or from a point in space, to a row
/// of ends along a path (cameras along their track) or to a cloud of them, the last stretch left
/// out as the pass leaves it. Returns the fans said clear, those with a blocked segment, and
/// those said clear with a blocked segment (each segment's own any-hit test is the truth); with
/// `wrong`, the fan is built over the first and last ends only (a hull that misses the others).
/// Distances are in units of `scale`; a third of the fans from surfaces leave them grazing.
/// Also, of the fans whose touched packets fit ([`Accel::fan_touched`]): how many, the segments
/// whose answer against those packets alone differs from their own test, and the same with the
/// last touched packet left out (the negative control).
fn fans(
    accel: &Accel,
    placed: &[(&Mesh, Affine3A)],
    rng: &mut Rng,
    wrong: bool,
    scale: f32,
) -> [u32; 6] {
    const FANS: usize = 12_000;
    use super::{Fan, Touched};
    use crate::geometry::offset_origin;
    let mut counts = [0u32; 6];
    for k in 0..FANS {
        let mut dir = rng.dir();
        let apex = if k % 10 == 0 {
            placed[0].1.transform_point3(rng.vec() * 1.5)
        } else {
            let (mesh, m) = placed[k % placed.len()];
            let c = mesh.corners((rng.f() * mesh.tris.len() as f32) as usize % mesh.tris.len());
            let c = c.map(|p| m.transform_point3(p));
            let (mut b1, mut b2) = (rng.f(), rng.f());
            if b1 + b2 > 1.0 {
                (b1, b2) = (1.0 - b1, 1.0 - b2);
            }
            match k % 7 {
                0 => b1 = 0.0,
                1 => (b1, b2) = (0.0, 0.0),
                _ => {}
            }
            let p = c[0] + (c[1] - c[0]) * b1 + (c[2] - c[0]) * b2;
            let n = (c[1] - c[0]).cross(c[2] - c[0]).normalize_or_zero();
            let n = if k % 2 == 0 { n } else { -n };
            if k % 3 == 1 {
                // Nearly along the surface, on the side the point was moved to.
                dir = (dir - n * (0.999 * dir.dot(n))).normalize();
                if dir.dot(n) < 0.0 {
                    dir -= n * (2.0 * dir.dot(n));
                }
            }
            offset_origin(p, n)
        };
        let centre = apex + dir * (scale * (0.2 + 2.5 * rng.f()));
        let count = 4 + (rng.f() * 28.0) as usize;
        let spread = [0.01, 0.1, 0.6][k % 3] * scale;
        let along = rng.dir();
        let ends: Vec<Vec3> = (0..count)
            .map(|i| {
                if k % 4 == 3 {
                    centre + rng.vec() * spread
                } else {
                    let t = i as f32 / (count - 1) as f32 * 2.0 - 1.0;
                    centre + along * (t * spread) + rng.vec() * (0.02 * spread)
                }
            })
            .collect();
        let rays: Vec<Ray> = ends
            .iter()
            .map(|e| Ray::new(apex, *e - apex, 1.0 - 1e-5, 0.0))
            .collect();
        let tips: Vec<Vec3> = rays.iter().map(|r| r.at(r.t_max)).collect();
        let blocked = rays.iter().any(|r| accel.occluded(r));
        let hull = if wrong {
            vec![tips[0], tips[count - 1]]
        } else {
            tips
        };
        let fan = Fan::new(apex, &hull);
        let clear = fan.is_some_and(|f| accel.fan_clear(&f, 0.0));
        counts[0] += clear as u32;
        counts[1] += blocked as u32;
        counts[2] += (clear && blocked) as u32;
        let mut touched = Touched::default();
        if let Some(f) = fan
            && accel.fan_touched(&f, 0.0, &mut touched)
        {
            counts[3] += 1;
            let fewer = touched.without_last();
            for r in &rays {
                let own = accel.occluded(r);
                counts[4] += (accel.occluded_among(r, &touched) != own) as u32;
                counts[5] += (accel.occluded_among(r, &fewer) != own) as u32;
            }
        }
    }
    counts
}

#[test]
fn a_fan_said_clear_has_no_blocked_segment() {
    let mut rng = Rng(4242);
    let soup = Mesh::soup(&mut rng, 600);
    let closed = Mesh::closed(6);
    // One mesh (its bottom level traced straight), and instances with rotations, scales and
    // translations (the fan taken into each one's object space).
    let single = one(&closed);
    let placements = [
        (&closed, Affine3A::IDENTITY),
        (
            &soup,
            Affine3A::from_scale_rotation_translation(
                Vec3::splat(0.7),
                Quat::from_rotation_y(0.6) * Quat::from_rotation_x(0.3),
                Vec3::new(1.4, 0.2, -0.3),
            ),
        ),
        (
            &closed,
            Affine3A::from_scale_rotation_translation(
                Vec3::new(0.3, 0.5, 0.4),
                Quat::from_rotation_z(1.1),
                Vec3::new(-1.2, 0.9, 0.4),
            ),
        ),
    ];
    let instanced = Accel::build(
        vec![
            Arc::new(Blas::build(&closed.points, &closed.tris)),
            Arc::new(Blas::build(&soup.points, &soup.tris)),
        ],
        [0, 1, 0]
            .iter()
            .zip(&placements)
            .map(|(&blas, (_, m))| Instance {
                blas,
                motion: Motion::new(vec![0.0], vec![*m]),
            })
            .collect(),
    );
    for (accel, placed) in [(&single, &placements[..1]), (&instanced, &placements[..])] {
        let [clear, blocked, wrong, settled, off, off_fewer] =
            fans(accel, placed, &mut rng, false, 1.0);
        println!(
            "{clear} of 12000 fans clear, {blocked} blocked; {settled} settled by their \
             touched packets, {off} answers off ({off_fewer} with one packet left out)"
        );
        assert_eq!(wrong, 0, "fans said clear with a segment blocked");
        // Each segment tested against the packets its fan touched answers as its own test:
        // on fans that are clear and on fans with blocked segments.
        assert_eq!(off, 0, "segments answered otherwise by their fan's packets");
        assert!(settled > clear + 1200, "settled {settled}, clear {clear}");
        assert!(
            off_fewer > 1000,
            "a packet left out went unseen ({off_fewer})"
        );
        // Both answers are common, so the check means something.
        assert!(
            clear > 1200 && blocked > 2400,
            "clear {clear}, blocked {blocked}"
        );
        // Negative control: a hull over the first and last ends only misses segments between.
        let [_, _, wrong, ..] = fans(accel, placed, &mut rng, true, 1.0);
        println!("the wrong hull: {wrong} fans said clear with a segment blocked");
        assert!(wrong > 0, "the wrong hull was never caught");
    }
}

#[test]
fn fans_stay_exact_at_any_scale_and_far_from_the_origin() {
    // The margins are relative to the coordinates' magnitude: a mesh in world space a hundred
    // times smaller, five hundred times larger, and far from the origin (a ulp of 0.002 there),
    // instanced the same way.
    let closed = Mesh::closed(8);
    let mut rng = Rng(777);
    for (scale, shift) in [(0.01, 50.0), (500.0, 0.0), (200.0, 20_000.0)] {
        let m = Affine3A::from_scale_rotation_translation(
            Vec3::splat(scale),
            Quat::from_rotation_y(0.3),
            Vec3::splat(shift),
        );
        let world = Mesh {
            points: closed
                .points
                .iter()
                .map(|p| m.transform_point3(Vec3::from(*p)).to_array())
                .collect(),
            tris: closed.tris.clone(),
        };
        let baked = one(&world);
        let instanced = Accel::build(
            vec![Arc::new(Blas::build(&closed.points, &closed.tris))],
            vec![
                Instance {
                    blas: 0,
                    motion: Motion::new(vec![0.0], vec![m]),
                },
                Instance {
                    blas: 0,
                    motion: Motion::new(
                        vec![0.0],
                        vec![Affine3A::from_translation(Vec3::X * (2.5 * scale)) * m],
                    ),
                },
            ],
        );
        let [clear, blocked, wrong, _, off, _] = fans(
            &baked,
            &[(&world, Affine3A::IDENTITY)],
            &mut rng,
            false,
            scale,
        );
        assert_eq!(
            wrong, 0,
            "scale {scale}, shift {shift}: said clear with a segment blocked"
        );
        assert!(
            clear > 600 && blocked > 1200,
            "clear {clear}, blocked {blocked}"
        );
        assert_eq!(off, 0, "scale {scale}, shift {shift}: answers off");
        let [clear, _, wrong, _, off, _] =
            fans(&instanced, &[(&closed, m)], &mut rng, false, scale);
        assert_eq!(
            off, 0,
            "scale {scale}, shift {shift}: answers off, instanced"
        );
        assert_eq!(
            wrong, 0,
            "scale {scale}, shift {shift}: said clear with a segment blocked"
        );
        assert!(clear > 600, "clear {clear}");
    }
}
