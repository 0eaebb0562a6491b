//! Camera samples per second of the path tracer and the BDPT on the Cornell box at 320×240, all
//! cores (median of 3 renders of 16 samples per pixel).
//!
//!     cargo bench -p renderer --bench throughput [-- pt|bdpt] [rect|quad] [aovs]
//!
//! Arguments pick the integrators and boxes to run (default: all four); useful under `perf`.
//! `aovs` renders the AOVs a typical shot's RenderVars ask for too (albedo, N, Z, primId: those
//! of `bench/cornell/cornell.usda`), as users meet them. `pass` times the multi-frame pass
//! instead: the camera-dolly shot of `scenes::temporal` (17 frames at 64×64, window ±8, 4
//! samples per pixel per frame), its rate in own camera samples per second.
//! Each line ends with a checksum of the image's bits: an optimisation that is pure speed keeps
//! it (compare against the checksum the previous commit prints).

use std::time::Instant;

use renderer::aov::Aov;
use renderer::integrator::{IntegratorKind, RenderSettings, render_frame_with_aovs};
use renderer::scenes;
use renderer::world::{FrameOptions, Scene};

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    let wanted = |names: &[&str], name: &str| {
        !args.iter().any(|a| names.contains(&a.as_str())) || args.iter().any(|a| a == name)
    };
    let aovs: &[Aov] = if args.iter().any(|a| a == "aovs") {
        &[Aov::Albedo, Aov::N, Aov::Z, Aov::PrimId]
    } else {
        &[]
    };
    if args.iter().any(|a| a == "pass") {
        return multi_frame_pass();
    }
    // REEL_THROUGHPUT_RUNS=1 REEL_THROUGHPUT_SPP=4: one short frame (an instruction count
    // under valgrind's callgrind; the checksum then differs from the table's).
    let number = |name: &str, default: u32| {
        std::env::var(name)
            .ok()
            .and_then(|r| r.parse().ok())
            .unwrap_or(default)
            .max(1)
    };
    let spp = number("REEL_THROUGHPUT_SPP", 16);
    let runs = number("REEL_THROUGHPUT_RUNS", 3) as usize;
    let resolution = [320, 240];
    for (rect, name) in [(true, "rect"), (false, "quad")] {
        if !wanted(&["rect", "quad"], name) {
            continue;
        }
        let mut d = scenes::cornell_box(rect);
        d.render.resolution = resolution;
        let scene = Scene::new(d);
        let frame = scene.frame(0, &FrameOptions { resolution });
        for (kind, kind_name) in [(IntegratorKind::Pt, "pt"), (IntegratorKind::Bdpt, "bdpt")] {
            if !wanted(&["pt", "bdpt"], kind_name) {
                continue;
            }
            let settings = RenderSettings {
                spp,
                integrator: kind,
                ..RenderSettings::default()
            };
            let mut checksum = 0u64;
            let mut cpu_times = Vec::new();
            let mut times: Vec<f64> = (0..runs)
                .map(|_| {
                    let (t, cpu) = (Instant::now(), process_cpu_seconds());
                    let image = render_frame_with_aovs(&frame, None, &settings, aovs, &|_, _| {});
                    let elapsed = t.elapsed().as_secs_f64();
                    cpu_times.push(process_cpu_seconds() - cpu);
                    checksum = image_checksum(&image.film.beauty());
                    // And every AOV's accumulated values.
                    for values in &image.aovs.values {
                        let v: Vec<renderer::geometry::Rgb> =
                            values.iter().map(|&c| c.into()).collect();
                        checksum ^= image_checksum(&v).rotate_left(1);
                    }
                    elapsed
                })
                .collect();
            cpu_times.sort_by(f64::total_cmp);
            times.sort_by(f64::total_cmp);
            let samples = (resolution[0] * resolution[1] * spp) as f64;
            println!(
                "cornell ({}{}) {kind:?}: {:.3} M camera samples/s ({:.2} s per frame, {} threads; \
                 {:.3} M samples per CPU second), image {checksum:016x}",
                if rect { "RectLight" } else { "emissive quad" },
                if aovs.is_empty() { "" } else { ", 4 AOVs" },
                samples / times[runs / 2] / 1e6,
                times[runs / 2],
                rayon::current_num_threads(),
                samples / cpu_times[runs / 2] / 1e6,
            );
        }
    }
}

/// User and system time of this process so far (all threads; Linux `/proc/self/stat`, in
/// clock ticks of 1/100 s): a rate per CPU second is what a busy shared machine disturbs least.
fn process_cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // Fields after the command name (which is in parentheses and may hold spaces).
    let rest = stat.rsplit(')').next().unwrap_or("");
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| {
        fields
            .get(i)
            .and_then(|f| f.parse::<f64>().ok())
            .unwrap_or(0.0)
    };
    // utime and stime are fields 14 and 15 of the whole line: 12 and 13 after the name.
    (ticks(11) + ticks(12)) / 100.0
}

/// FNV-1a over the bits of every pixel.
fn image_checksum(pixels: &[renderer::geometry::Rgb]) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for p in pixels {
        for c in p.to_array() {
            for b in c.to_bits().to_le_bytes() {
                h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
            }
        }
    }
    h
}

/// The multi-frame pass on the dolly shot: own camera samples per second and the checksum of
/// every frame.
fn multi_frame_pass() {
    use renderer::temporal::{Range, Reuse, render_range};
    let mut d = renderer::scenes::temporal::dolly_box(17, 0.6);
    let resolution = [64, 64];
    d.render.resolution = resolution;
    let scene = Scene::new(d);
    let frames: Vec<usize> = (0..scene.desc.time.frames.len()).collect();
    let next = vec![None; frames.len()];
    let range = Range {
        frames: &frames,
        write: 0..frames.len(),
        next: &next,
    };
    let spp = 4;
    let settings = RenderSettings {
        spp,
        integrator: IntegratorKind::Bdpt,
        ..RenderSettings::default()
    };
    let reuse = Reuse {
        window: 8,
        ..Reuse::default()
    };
    let mut checksum = 0u64;
    let mut cpu_times = Vec::new();
    let mut times: Vec<f64> = (0..3)
        .map(|_| {
            let mut images = Vec::new();
            let (t, cpu) = (Instant::now(), process_cpu_seconds());
            render_range::<()>(
                &scene,
                &range,
                &FrameOptions { resolution },
                &settings,
                &[],
                reuse,
                &|_, _| {},
                &mut |_, img, _| {
                    images.push(img.film.beauty());
                    Ok(())
                },
            )
            .expect("the pass renders");
            let elapsed = t.elapsed().as_secs_f64();
            cpu_times.push(process_cpu_seconds() - cpu);
            checksum = images
                .iter()
                .fold(0, |h, im| h.rotate_left(5) ^ image_checksum(im));
            elapsed
        })
        .collect();
    times.sort_by(f64::total_cmp);
    cpu_times.sort_by(f64::total_cmp);
    let samples = (resolution[0] * resolution[1] * spp) as f64 * frames.len() as f64;
    println!(
        "cornell (dolly shot, pass ±8) Bdpt: {:.3} M camera samples/s ({:.2} s per shot, {} threads; \
         {:.3} M samples per CPU second), image {checksum:016x}",
        samples / times[1] / 1e6,
        times[1],
        rayon::current_num_threads(),
        samples / cpu_times[1] / 1e6,
    );
}
