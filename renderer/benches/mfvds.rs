//! Multi-frame visibility against frame-by-frame tracing: one MFVDS query for a window of W frames
//! against one and against W single-frame queries (a plain `Accel` per frame over the same static
//! world and that frame's dynamic instances), on the synthetic windows of
//! `renderer::accel::mfvds::synthetic` (a ground and spheres; the dynamic spheres move rigidly,
//! deform, or blink in and out).
//!
//!     cargo bench -p renderer --bench mfvds
//!
//! One thread, timed in thread CPU time (each measurement repeated for at least 0.25 s). Each of
//! 5 runs times the three ways back to back on the same rays, so the ratios are taken within a
//! run (the machine is shared); printed are the medians over the runs. Ray sets: random rays
//! (half aimed at dynamic objects), rays that enter no cluster's swept box, and rays that hit
//! dynamic geometry in no frame of the window (but may cross swept boxes).
//! Prints markdown tables for `bench/README.md`.

use std::sync::Arc;
use std::time::Instant;

use glam::Vec3A;
use renderer::accel::Accel;
use renderer::accel::mfvds::synthetic::{Animation, Scene, SceneSpec};
use renderer::accel::mfvds::{BuildOptions, Mfvds};
use renderer::geometry::{Aabb, Ray};

const RUNS: usize = 5;
const RAYS: usize = 20_000;
const TRIANGLES: usize = 100_000;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Seconds this thread spent on a CPU (Linux `schedstat`, nanoseconds): other processes on the
/// shared machine do not inflate it the way they inflate wall time. The kernel brings it up to
/// date only at scheduler ticks, so [`time`] measures for at least [`MIN_SECONDS`]. `None`
/// where the kernel does not provide it.
fn cpu_seconds() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

/// Long enough that a few milliseconds of tick granularity stay under 2 %.
const MIN_SECONDS: f64 = 0.25;

/// CPU seconds of one call of `f` (wall seconds where the kernel gives no CPU time), from as
/// many calls as take [`MIN_SECONDS`].
fn time(f: impl Fn() -> u64) -> f64 {
    let (c0, t0) = (cpu_seconds(), Instant::now());
    let mut calls = 0;
    loop {
        std::hint::black_box(f());
        calls += 1;
        let spent = match (c0, cpu_seconds()) {
            (Some(a), Some(b)) => b - a,
            _ => t0.elapsed().as_secs_f64(),
        };
        if spent >= MIN_SECONDS {
            return spent / calls as f64;
        }
    }
}

/// Medians over the runs of: one single-frame query per ray (s), the multi-frame query (s),
/// W single-frame queries (s), and the per-run ratios multi / one single and W singles / multi.
struct Timing {
    single: f64,
    multi: f64,
    all_frames: f64,
    multi_over_single: f64,
    speedup: f64,
}

fn measure(
    rays: &[Ray],
    single: impl Fn(&Ray) -> u64,
    multi: impl Fn(&Ray) -> u64,
    frame: impl Fn(usize, &Ray) -> u64,
    window: usize,
) -> Timing {
    let (mut s, mut m, mut a, mut r, mut q) = (vec![], vec![], vec![], vec![], vec![]);
    for _ in 0..RUNS {
        let ts = time(|| rays.iter().map(&single).sum());
        let tm = time(|| rays.iter().map(&multi).sum());
        // Frame by frame: every ray in frame 0, then every ray in frame 1, ... as separate
        // renders would trace them (not one ray through W structures while it is in cache).
        let ta = time(|| {
            (0..window)
                .map(|f| rays.iter().map(|r| frame(f, r)).sum::<u64>())
                .sum()
        });
        s.push(ts);
        m.push(tm);
        a.push(ta);
        r.push(tm / ts);
        q.push(ta / tm);
    }
    Timing {
        single: median(s),
        multi: median(m),
        all_frames: median(a),
        multi_over_single: median(r),
        speedup: median(q),
    }
}

/// Whether `ray` enters box `b` (a plain slab test).
fn enters(b: &Aabb, ray: &Ray) -> bool {
    let inv = Vec3A::ONE / Vec3A::from(ray.dir);
    let t0 = (b.min - Vec3A::from(ray.origin)) * inv;
    let t1 = (b.max - Vec3A::from(ray.origin)) * inv;
    let near = t0.min(t1).max_element().max(0.0);
    let far = t0.max(t1).min_element();
    near <= far * 1.000_001 && near < ray.t_max
}

fn rate(n: usize, seconds: f64) -> String {
    format!("{:.2}", n as f64 / seconds / 1e6)
}

fn spec(window: usize, share: f32, speed: f32) -> SceneSpec {
    SceneSpec {
        window,
        triangles: TRIANGLES,
        dynamic_share: share,
        animations: vec![Animation::Rigid, Animation::Deforming, Animation::Blinking],
        speed,
        seed: 1,
    }
}

fn build(scene: &Scene, options: BuildOptions) -> (Mfvds, f64) {
    let static_world = Arc::new(scene.static_accel());
    let t = Instant::now();
    let mf = Mfvds::build_with(static_world, &scene.frames, options).expect("window");
    (mf, t.elapsed().as_secs_f64())
}

fn row(what: &str, w: usize, share: f32, n: usize, t: &Timing) {
    println!(
        "| {what} | {w} | {:.0} % | {n} | {} | {} | {} | **{:.2}×** | {:.1}× |",
        share * 100.0,
        rate(n, t.single),
        rate(n, t.multi),
        rate(n, t.all_frames),
        t.multi_over_single,
        t.speedup,
    );
}

fn main() {
    // `cargo bench -p renderer --bench mfvds -- W SHARE` runs one configuration (for profiling).
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    let only: Option<(usize, f32)> = match args.as_slice() {
        [w, s] => Some((w.parse().expect("W"), s.parse().expect("share"))),
        _ => None,
    };
    println!(
        "| query | W | dynamic triangles | rays | 1 single-frame query (Mrays/s) | multi-frame (Mrays/s) | W single-frame queries (Mrays/s) | multi / 1 single | W singles / multi |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    let mut builds = Vec::new();
    for window in [1, 8, 32] {
        for share in [0.0, 0.1, 0.5] {
            if only.is_some_and(|o| o != (window, share)) {
                continue;
            }
            let scene = Scene::generate(&spec(window, share, 0.1));
            let (mf, build_s) = build(&scene, BuildOptions::default());
            let t = Instant::now();
            let frames: Vec<Accel> = (0..window).map(|f| scene.frame_accel(f, true)).collect();
            let frames_s = t.elapsed().as_secs_f64();
            builds.push((window, share, build_s, frames_s, mf.cluster_count()));
            let q = window / 2;

            // Closest hits: all rays, then those meeting no dynamic object in any frame.
            let rays = scene.rays(RAYS, false, 2);
            let dynamic_only: Vec<Accel> =
                (0..window).map(|f| scene.frame_accel(f, false)).collect();
            let misses: Vec<Ray> = scene
                .rays(4 * RAYS, false, 3)
                .into_iter()
                .filter(|r| dynamic_only.iter().all(|a| !a.occluded(r)))
                .take(RAYS)
                .collect();
            let swept: Vec<Aabb> = mf.cluster_bounds().map(|(b, _)| b).collect();
            let outside: Vec<Ray> = scene
                .rays(40 * RAYS, false, 5)
                .into_iter()
                .filter(|r| swept.iter().all(|b| !enters(b, r)))
                .take(RAYS)
                .collect();
            let hit = |h: Option<renderer::accel::Hit>| h.map_or(0, |h| h.prim as u64);
            for (what, set) in [
                ("closest hit", &rays),
                ("closest, outside swept boxes", &outside),
                ("closest, no dynamic hit", &misses),
            ] {
                if set.is_empty() {
                    continue;
                }
                let t = measure(
                    set,
                    |r| hit(frames[q].intersect(r)),
                    |r| {
                        let a = mf.intersect(r, q);
                        a.changed ^ a.hit.map_or(0, |h| h.prim as u64)
                    },
                    |f, r| hit(frames[f].intersect(r)),
                    window,
                );
                row(what, window, share, set.len(), &t);
            }

            // Segments: occlusion in every frame.
            let segments = scene.rays(RAYS, true, 4);
            let t = measure(
                &segments,
                |r| frames[q].occluded(r) as u64,
                |r| mf.occluded_mask(r),
                |f, r| frames[f].occluded(r) as u64,
                window,
            );
            row("occluded", window, share, segments.len(), &t);
        }
    }

    println!();
    println!(
        "| W | dynamic triangles | MFVDS build (ms) | W per-frame `Accel` builds (ms) | clusters |"
    );
    println!("|---|---|---|---|---|");
    for (w, share, b, f, c) in builds {
        println!(
            "| {w} | {:.0} % | {:.1} | {:.1} | {c} |",
            share * 100.0,
            b * 1e3,
            f * 1e3
        );
    }

    if only.is_some() {
        return;
    }
    // Clustering: every placement alone (one flat BVH over all placements), the default, and one
    // cluster per object, for slow and fast objects.
    println!();
    println!(
        "| objects move per frame | `max_growth` | clusters | multi-frame closest hit (Mrays/s) | occluded_mask (Mrays/s) |"
    );
    println!("|---|---|---|---|---|");
    for speed in [0.1, 1.0] {
        let scene = Scene::generate(&spec(32, 0.5, speed));
        let rays = scene.rays(RAYS, false, 2);
        let segments = scene.rays(RAYS, true, 4);
        let builds: Vec<(f32, Mfvds)> = [0.0, 2.0, f32::INFINITY]
            .into_iter()
            .map(|g| {
                (
                    g,
                    build(
                        &scene,
                        BuildOptions {
                            max_growth: g,
                            ..Default::default()
                        },
                    )
                    .0,
                )
            })
            .collect();
        let mut closest = vec![Vec::new(); builds.len()];
        let mut occluded = vec![Vec::new(); builds.len()];
        for _ in 0..RUNS {
            for (k, (_, mf)) in builds.iter().enumerate() {
                closest[k].push(time(|| {
                    rays.iter()
                        .map(|r| mf.intersect(r, 16).changed)
                        .fold(0, |a, b| a ^ b)
                }));
                occluded[k].push(time(|| {
                    segments
                        .iter()
                        .map(|r| mf.occluded_mask(r))
                        .fold(0, |a, b| a ^ b)
                }));
            }
        }
        for (k, (g, mf)) in builds.iter().enumerate() {
            println!(
                "| {speed} | {g} | {} | {} | {} |",
                mf.cluster_count(),
                rate(rays.len(), median(closest[k].clone())),
                rate(segments.len(), median(occluded[k].clone())),
            );
        }
    }
}
