//! Ray-casting benchmark: Reel's two-level BVH, and obvhs's CWBVH side by side, on dumped scenes,
//! one core and all cores. Driven by `bench/embree_rays.sh`, which runs Embree on the same files;
//! standalone:
//!
//!     cargo bench -p renderer --bench rays -- [--results FILE] [--engines reel,obvhs,...] \
//!         SCENE_DIR [SCENE_DIR ...]
//!
//! With no folder (plain `cargo bench`) it traces a synthetic 200 k-triangle sphere instead.
//!
//! A scene folder holds `mesh.bin` (u32 point count, u32 triangle count, f32 xyz points, u32
//! triangle indices) and ray files `coherent.bin` / `incoherent.bin` (u32 count, f32 xyz origins,
//! f32 xyz directions), all little-endian (`bench/embree_rays.py dump` writes them). Prints one
//! line per engine, ray file and thread count: rays/s (median of 5 runs), hits, Σt; on one
//! thread also rays per second of the thread's CPU time, which the other processes of a shared
//! machine skew far less than wall time. With `--results`, appends the same numbers as JSON lines
//! for `embree_rays.py report` (`threads: 0` marks the CPU-time rate).
//!
//! obvhs is run twice: with its own (Möller–Trumbore, not watertight) triangle test, and with
//! Reel's watertight test in its leaves, so the traversal is compared on equal triangle work.

use std::io::Write;
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use cpu_time::ThreadTime;
use glam::{Affine3A, Vec3};
use obvhs::cwbvh::builder::build_cwbvh_from_tris;
use obvhs::ray::{Ray as ORay, RayHit};
use obvhs::triangle::Triangle as OTriangle;
use obvhs::{BvhBuildParams, cwbvh::CwBvh};
use obvhs_glam::Vec3A as OVec3A;
use rayon::prelude::*;
use renderer::accel::triangle::{RayPrep, intersect};
use renderer::accel::{Accel, Blas, Instance, Motion};
use renderer::geometry::Ray;

const RUNS: usize = 5;

fn read_u32s(b: &[u8]) -> Vec<u32> {
    b.chunks_exact(4)
        .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

fn read_f32s(b: &[u8]) -> Vec<f32> {
    b.chunks_exact(4)
        .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn load_mesh(path: &Path) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    let mesh = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let np = u32::from_le_bytes(mesh[0..4].try_into().unwrap()) as usize;
    let nt = u32::from_le_bytes(mesh[4..8].try_into().unwrap()) as usize;
    let pts = read_f32s(&mesh[8..8 + 12 * np]);
    let idx = read_u32s(&mesh[8 + 12 * np..8 + 12 * np + 12 * nt]);
    (
        pts.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        idx.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
    )
}

fn load_rays(path: &Path) -> Vec<Ray> {
    let b = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let n = u32::from_le_bytes(b[0..4].try_into().unwrap()) as usize;
    let o = read_f32s(&b[4..4 + 12 * n]);
    let d = read_f32s(&b[4 + 12 * n..4 + 24 * n]);
    (0..n)
        .map(|i| {
            Ray::new(
                Vec3::new(o[3 * i], o[3 * i + 1], o[3 * i + 2]),
                Vec3::new(d[3 * i], d[3 * i + 1], d[3 * i + 2]),
                f32::INFINITY,
                0.0,
            )
        })
        .collect()
}

/// Where the numbers go: stdout, and JSON lines when asked; and which engines run.
struct Report {
    results: Option<std::fs::File>,
    engines: Vec<String>,
}

impl Report {
    fn record(&mut self, engine: &str, scene: &str, kind: &str, threads: usize, value: f64) {
        self.record_hits(engine, scene, kind, threads, value, None);
    }

    fn record_hits(
        &mut self,
        engine: &str,
        scene: &str,
        kind: &str,
        threads: usize,
        value: f64,
        hits: Option<usize>,
    ) {
        if let Some(f) = &mut self.results {
            let hits = hits.map_or(String::new(), |h| format!(", \"hits\": {h}"));
            writeln!(
                f,
                "{{\"engine\": \"{engine}\", \"scene\": \"{scene}\", \"kind\": \"{kind}\", \
                 \"threads\": {threads}, \"value\": {value}{hits}}}"
            )
            .expect("results file");
        }
    }
}

/// Times `trace` over `rays` on one thread and on all, median of [`RUNS`]; prints and records.
fn measure(
    report: &mut Report,
    engine: &str,
    scene: &str,
    kind: &str,
    rays: &[Ray],
    trace: impl Fn(&Ray) -> Option<f32> + Sync,
) {
    if !report.engines.iter().any(|e| e == engine) {
        return;
    }
    let run = |rays: &[Ray]| {
        rays.iter()
            .fold((0usize, 0.0f64), |(n, s), r| match trace(r) {
                Some(t) => (n + 1, s + t as f64),
                None => (n, s),
            })
    };
    let (mut times, mut cpu) = (Vec::new(), Vec::new());
    let mut result = (0, 0.0);
    for _ in 0..RUNS {
        let (t, c) = (Instant::now(), ThreadTime::now());
        result = run(rays);
        cpu.push(c.elapsed().as_secs_f64());
        times.push(t.elapsed().as_secs_f64());
    }
    let rate = rays.len() as f64 / median(times) / 1e6;
    let cpu_rate = rays.len() as f64 / median(cpu) / 1e6;
    println!(
        "{engine} {scene} {kind} 1 thread: {rate:.2} Mrays/s ({cpu_rate:.2} per CPU second), \
         hits {}, sum t {:.1}",
        result.0, result.1
    );
    report.record_hits(engine, scene, kind, 1, rate, Some(result.0));
    report.record(engine, scene, kind, 0, cpu_rate);
    let mut times = Vec::new();
    for _ in 0..RUNS {
        let t = Instant::now();
        result = rays
            .par_chunks(4096)
            .map(run)
            .reduce(|| (0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1));
        times.push(t.elapsed().as_secs_f64());
    }
    let threads = rayon::current_num_threads();
    let rate = rays.len() as f64 / median(times) / 1e6;
    println!(
        "{engine} {scene} {kind} {threads} threads: {rate:.2} Mrays/s, hits {}",
        result.0
    );
    report.record_hits(engine, scene, kind, threads, rate, Some(result.0));
}

fn median_time<T>(mut f: impl FnMut() -> T) -> (T, f64) {
    let mut times = Vec::new();
    let mut out = None;
    for _ in 0..RUNS {
        let t = Instant::now();
        out = Some(f());
        times.push(t.elapsed().as_secs_f64());
    }
    (out.unwrap(), median(times))
}

/// obvhs's tree over the mesh, and the triangles in its leaf order (its own type and Reel's).
fn obvhs_build(
    report: &mut Report,
    scene: &str,
    points: &[[f32; 3]],
    tris: &[[u32; 3]],
) -> (CwBvh, Vec<OTriangle>, Vec<[Vec3; 3]>) {
    let corners: Vec<[Vec3; 3]> = tris
        .iter()
        .map(|t| t.map(|i| Vec3::from(points[i as usize])))
        .collect();
    let otris: Vec<OTriangle> = corners
        .iter()
        .map(|c| {
            let [v0, v1, v2] = c.map(|v| OVec3A::from_array(v.to_array()));
            OTriangle { v0, v1, v2 }
        })
        .collect();
    let ((cw, ordered), build) = median_time(|| {
        let cw: CwBvh = build_cwbvh_from_tris(
            &otris,
            BvhBuildParams::medium_build(),
            &mut Duration::default(),
        );
        let ordered: Vec<OTriangle> = cw
            .primitive_indices
            .iter()
            .map(|&i| otris[i as usize])
            .collect();
        (cw, ordered)
    });
    let threads = rayon::current_num_threads();
    println!(
        "obvhs {scene} build {} triangles: {build:.3} s ({threads} threads)",
        tris.len()
    );
    report.record("obvhs", scene, "build", threads, build);
    let ordered_w = cw
        .primitive_indices
        .iter()
        .map(|&i| corners[i as usize])
        .collect();
    (cw, ordered, ordered_w)
}

/// A scene to trace: its mesh, and ray sets by name.
struct Scene {
    name: String,
    points: Vec<[f32; 3]>,
    tris: Vec<[u32; 3]>,
    rays: Vec<(&'static str, Vec<Ray>)>,
}

impl Scene {
    /// A scene folder written by `bench/embree_rays.py dump`.
    fn load(dir: &Path) -> Self {
        let (points, tris) = load_mesh(&dir.join("mesh.bin"));
        Self {
            name: dir.file_name().unwrap().to_string_lossy().into_owned(),
            points,
            tris,
            rays: ["coherent", "incoherent"]
                .map(|k| (k, load_rays(&dir.join(format!("{k}.bin")))))
                .into(),
        }
    }

    /// With no scene folders (`cargo bench` alone): a 200 k-triangle displaced sphere like the
    /// dump's, camera rays from outside and random rays from inside, 256 k of each.
    fn synthetic() -> Self {
        let (rings, segments) = (224u32, 448u32);
        let mut points = Vec::new();
        for i in 0..=rings {
            let theta = std::f32::consts::PI * i as f32 / rings as f32;
            for j in 0..segments {
                let phi = std::f32::consts::TAU * j as f32 / segments as f32;
                let r = 1.0 + 0.05 * (23.0 * phi).sin() * (17.0 * theta).sin();
                let (st, ct) = theta.sin_cos();
                points.push([r * st * phi.cos(), r * ct, -r * st * phi.sin()]);
            }
        }
        let mut tris = Vec::new();
        for i in 0..rings {
            for j in 0..segments {
                let (a, b) = (i * segments + j, i * segments + (j + 1) % segments);
                let (c, d) = (a + segments, b + segments);
                if i > 0 {
                    tris.push([a, c, b]);
                }
                if i + 1 < rings {
                    tris.push([b, c, d]);
                }
            }
        }
        let mut s = 1u32;
        let mut rnd = move || {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            s as f32 / u32::MAX as f32 * 2.0 - 1.0
        };
        let side = 512;
        let coherent = (0..side * side)
            .map(|k| {
                let (x, y) = (
                    (k % side) as f32 / side as f32,
                    (k / side) as f32 / side as f32,
                );
                let d = Vec3::new(x - 0.5, y - 0.5, -1.0).normalize();
                Ray::new(Vec3::new(0.0, 0.0, 3.0), d, f32::INFINITY, 0.0)
            })
            .collect();
        let incoherent = (0..side * side)
            .map(|_| {
                let o = Vec3::new(rnd(), rnd(), rnd()) * 0.55;
                let d = Vec3::new(rnd(), rnd(), rnd() + 1e-3).normalize();
                Ray::new(o, d, f32::INFINITY, 0.0)
            })
            .collect();
        Self {
            name: "synthetic-sphere".into(),
            points,
            tris,
            rays: vec![("coherent", coherent), ("incoherent", incoherent)],
        }
    }
}

fn bench_scene(report: &mut Report, scene: &Scene) {
    let Scene {
        name: scene,
        points,
        tris,
        rays: sets,
    } = scene;
    let nt = tris.len();
    let threads = rayon::current_num_threads();

    // Reel: one bottom level, one identity instance (the renderer's static world).
    let (blas, build) = median_time(|| Arc::new(Blas::build(points, tris)));
    println!("reel {scene} build {nt} triangles: {build:.3} s ({threads} threads)");
    report.record("reel", scene, "build", threads, build);
    let accel = Accel::build(
        vec![blas],
        vec![Instance {
            blas: 0,
            motion: Motion::new(vec![0.0], vec![Affine3A::IDENTITY]),
        }],
    );

    // obvhs: CWBVH from its medium preset (PLOC, reinsertion, pre-splits), triangles reordered
    // to its leaf order as its examples do.
    let obvhs = report
        .engines
        .iter()
        .any(|e| e.starts_with("obvhs"))
        .then(|| obvhs_build(report, scene, points, tris));
    for &(kind, ref rays) in sets {
        measure(report, "reel", scene, kind, rays, |r| {
            accel.intersect(r).map(|h| h.t)
        });
        let Some((cw, ordered, ordered_w)) = &obvhs else {
            continue;
        };
        let oray = |r: &Ray| {
            ORay::new_inf(
                OVec3A::from_array(r.origin.to_array()),
                OVec3A::from_array(r.dir.to_array()),
            )
        };
        measure(report, "obvhs", scene, kind, rays, |r| {
            let mut hit = RayHit::none();
            cw.ray_traverse(oray(r), &mut hit, |ray, id| ordered[id].intersect(ray))
                .then_some(hit.t)
        });
        measure(report, "obvhs+watertight", scene, kind, rays, |r| {
            let prep = RayPrep::new(r.origin, r.dir);
            let mut hit = RayHit::none();
            cw.ray_traverse(oray(r), &mut hit, |ray, id| {
                intersect(&prep, &ordered_w[id], ray.tmax).map_or(f32::INFINITY, |h| h.t)
            })
            .then_some(hit.t)
        });
    }
}

fn main() {
    let mut args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    let mut report = Report {
        results: None,
        engines: ["reel", "obvhs", "obvhs+watertight"]
            .map(String::from)
            .to_vec(),
    };
    let mut value_of = |flag: &str| {
        let i = args.iter().position(|a| a == flag)?;
        let v = args.get(i + 1).cloned().unwrap_or_else(|| {
            eprintln!("{flag} needs a value");
            std::process::exit(2)
        });
        args.drain(i..i + 2);
        Some(v)
    };
    if let Some(list) = value_of("--engines") {
        report.engines = list.split(',').map(String::from).collect();
    }
    if let Some(path) = value_of("--results") {
        report.results = Some(
            std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(&path)
                .unwrap_or_else(|e| panic!("{path}: {e}")),
        );
    }
    if args.is_empty() {
        println!("no scene folders given (see bench/embree_rays.sh): a synthetic sphere");
        bench_scene(&mut report, &Scene::synthetic());
    }
    for dir in &args {
        bench_scene(&mut report, &Scene::load(Path::new(dir)));
    }
}
