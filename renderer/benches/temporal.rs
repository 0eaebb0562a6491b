//! The multi-frame pass against frame by frame at equal error, and its flicker.
//!
//!     cargo bench -p renderer --bench temporal [-- quick|medium|long] [dolly ball bigball card suncard flap deform still light glossy flicker sky skybox fence flickerball sunball dimball caustic glowcard glow glowmetal plastic room] [k=N] [short-fbf]
//!     cargo bench -p renderer --bench temporal -- bias
//!
//! For each shot: a converged frame-by-frame BDPT reference per frame; then frame-by-frame BDPT
//! (`--reuse off`) and the pass at several sample counts, each timed as a whole shot. Error is
//! the RMSE against the reference over the frames' pixels below 1 (the light seen directly is
//! coverage noise every frame samples on its own), mean over the frames. Efficiency is
//! 1 / (error² × time). The speed-up at equal error: frame by frame's seconds to reach each of
//! the pass's errors over the pass's seconds, read between the two of its runs whose errors
//! bracket it (in the full-size modes frame by frame runs to 128 samples, 256 on the dolly,
//! past the pass's lowest error); outside its runs, along a power-law fit of its error against time, marked
//! as extrapolated. The ratio of best efficiencies is printed too
//! (it compares different errors, and since both converge faster than 1/√t at these counts it
//! flatters whichever reaches the lower error). Flicker: the mean absolute frame-to-frame difference
//! minus the reference's, on the still shot (nothing moves, so every pixel counts).
//!
//! `bias`: the error of the pass as samples double, against a far more converged reference, on
//! the camera-dolly shot: an unbiased pass keeps falling like 1/√samples (RMSE·√spp stays
//! level); a bias shows as a plateau (RMSE·√spp growing).

use std::time::Instant;

use cpu_time::ProcessTime;

use renderer::geometry::Rgb;
use renderer::integrator::{IntegratorKind, RenderSettings};
use renderer::scene::SceneDesc;
use renderer::scenes::temporal as shots;
use renderer::temporal::{Range, Reuse, render_range};
use renderer::world::{FrameOptions, Scene};

fn render(
    scene: &Scene,
    res: [u32; 2],
    spp: u32,
    seed: u32,
    window: u32,
) -> (Vec<Vec<Rgb>>, Seconds) {
    let frames: Vec<usize> = (0..scene.desc.time.frames.len()).collect();
    let next = vec![None; frames.len()];
    let range = Range {
        frames: &frames,
        write: 0..frames.len(),
        next: &next,
    };
    let s = RenderSettings {
        spp,
        seed,
        integrator: IntegratorKind::Bdpt,
        ..RenderSettings::default()
    };
    let reuse = Reuse {
        window,
        // `REEL_NO_SHIFT=1`: paths through moving objects serve their own frame alone (the
        // pass before the shift), for a side-by-side run.
        no_shift: std::env::var_os("REEL_NO_SHIFT").is_some(),
        // `REEL_FIRST_KEPT=1`: first vertices on moving objects serve their own frame alone
        // (the pass before they were carried with their object).
        first_kept: std::env::var_os("REEL_FIRST_KEPT").is_some(),
        // `REEL_DEFORMING_CARRIED=1`: first vertices on deforming meshes carried too (the pass
        // before they were kept to their frame).
        deforming_carried: std::env::var_os("REEL_DEFORMING_CARRIED").is_some(),
        // `REEL_BLOCKED_DROPPED=1`: connections blocked in their frame by something that moves
        // are dropped there (the pass before they went to the frames that find them clear).
        blocked_dropped: std::env::var_os("REEL_BLOCKED_DROPPED").is_some(),
        // `REEL_OWN_LENS=1`: light tracing onto each source's own lens alone (the pass before
        // it reached the window's lenses).
        own_lens_tracing: std::env::var_os("REEL_OWN_LENS").is_some(),
        // `REEL_NO_LIGHT_SCALING=1`: paths from a light whose emission changes serve their own
        // frame alone (the pass before they were reused scaled).
        no_light_scaling: std::env::var_os("REEL_NO_LIGHT_SCALING").is_some(),
        // `REEL_BACKGROUND_KEPT=1`: camera rays that escape to the background serve their own
        // frame alone (the pass before it recorded them).
        background_kept: std::env::var_os("REEL_BACKGROUND_KEPT").is_some(),
        // `REEL_NO_LIGHT_TRACING=1`: no light tracing in the pass (with `REEL_NO_SHIFT=1`, the
        // pass before emissive surfaces beside moving geometry kept light sampling stable).
        no_light_tracing: std::env::var_os("REEL_NO_LIGHT_TRACING").is_some(),
        // `REEL_LIGHT_TRACING_ALWAYS=1`: light tracing onto the lenses even where nothing can
        // focus light (the pass before it left such shots to the camera side).
        light_tracing_always: std::env::var_os("REEL_LIGHT_TRACING_ALWAYS").is_some(),
        // `REEL_WEIGHTS_BY_X1=1`: weights over frames by each frame's density of x1 alone,
        // narrow lobes kept to their frame (the pass before the weights by the whole path).
        weights_by_x1: std::env::var_os("REEL_WEIGHTS_BY_X1").is_some(),
        // `REEL_UNNORMALISED=1`: reused estimates added as they are, pixels not divided by
        // what their samples weigh together (the pass before it, but for the order light traced
        // onto other frames' lenses is summed in).
        unnormalised: std::env::var_os("REEL_UNNORMALISED").is_some(),
        ..Reuse::default()
    };
    let mut out = Vec::new();
    let t = Instant::now();
    let cpu = ProcessTime::now();
    render_range::<()>(
        scene,
        &range,
        &FrameOptions { resolution: res },
        &s,
        &[],
        reuse,
        &|_, _| {},
        &mut |_, img, _| {
            out.push(img.film.beauty());
            Ok(())
        },
    )
    .unwrap();
    let seconds = Seconds {
        wall: t.elapsed().as_secs_f64(),
        cpu: cpu.elapsed().as_secs_f64(),
    };
    (out, seconds)
}

/// A render's wall-clock and process CPU seconds (all threads): the machine is shared, and CPU
/// seconds are what another process's load disturbs least.
#[derive(Clone, Copy, Debug)]
struct Seconds {
    wall: f64,
    cpu: f64,
}

/// Mean squared error per frame (per channel) over the pixels below 1, averaged over frames.
fn mse(frames: &[Vec<Rgb>], reference: &[Vec<Rgb>]) -> f64 {
    let e = rmse_parts(frames, reference);
    e.iter().sum::<f64>() / e.len() as f64
}

fn rmse_parts(frames: &[Vec<Rgb>], reference: &[Vec<Rgb>]) -> Vec<f64> {
    frames
        .iter()
        .zip(reference)
        .map(|(a, b)| {
            let (s, n) = a
                .iter()
                .zip(b)
                .filter(|(_, y)| y.max_element() < 1.0)
                .fold((0.0, 0), |(s, n), (x, y)| {
                    (s + ((*x - *y).length_squared() / 3.0) as f64, n + 1)
                });
            s / n.max(1) as f64
        })
        .collect()
}

fn flicker(frames: &[Vec<Rgb>]) -> f64 {
    let mut sum = 0.0;
    let mut n = 0;
    for w in frames.windows(2) {
        for (a, b) in w[0].iter().zip(&w[1]) {
            if b.max_element() < 1.0 {
                sum += ((*a - *b).abs().element_sum() / 3.0) as f64;
                n += 1;
            }
        }
    }
    sum / n.max(1) as f64
}

/// A frame-by-frame reference at `spp`, in two independent halves: their mean, the variance of
/// that mean (from their difference: against a noisy reference, MSE = true MSE + its
/// variance, so it is taken off every error) and the seconds it took. Kept in the system's
/// temporary folder under a hash of the shot, resolution and samples (it is the slow part of a
/// run; `REEL_BENCH_FRESH=1` renders it again).
fn reference(scene: &Scene, res: [u32; 2], spp: u32) -> (Vec<Vec<Rgb>>, f64, f64) {
    let key = {
        let mut h = crc32fast::Hasher::new();
        h.update(&scene.desc.to_bytes());
        h.update(
            &[
                res[0].to_le_bytes(),
                res[1].to_le_bytes(),
                spp.to_le_bytes(),
            ]
            .concat(),
        );
        h.finalize()
    };
    let path = std::env::temp_dir().join(format!("reel-temporal-reference-{key:08x}.bin"));
    let pixels = (res[0] * res[1]) as usize;
    if std::env::var_os("REEL_BENCH_FRESH").is_none()
        && let Ok(bytes) = std::fs::read(&path)
    {
        let floats: Vec<f32> = bytes
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        let frames = scene.desc.time.frames.len();
        if floats.len() == 2 + frames * pixels * 3 {
            let images = floats[2..]
                .chunks_exact(pixels * 3)
                .map(|f| {
                    f.chunks_exact(3)
                        .map(|c| Rgb::new(c[0], c[1], c[2]))
                        .collect()
                })
                .collect();
            println!("(reference from {})", path.display());
            return (images, f64::from(floats[0]), f64::from(floats[1]));
        }
    }
    let (a, t_a) = render(scene, res, spp / 2, 4242, 0);
    let (b, t_b) = render(scene, res, spp / 2, 4343, 0);
    let mean: Vec<Vec<Rgb>> = a
        .iter()
        .zip(&b)
        .map(|(x, y)| x.iter().zip(y).map(|(p, q)| (*p + *q) * 0.5).collect())
        .collect();
    let (var, seconds) = (mse(&a, &b) / 4.0, t_a.wall + t_b.wall);
    let mut bytes = Vec::new();
    for v in [var as f32, seconds as f32]
        .into_iter()
        .chain(mean.iter().flatten().flat_map(|p| p.to_array()))
    {
        bytes.extend(v.to_le_bytes());
    }
    let _ = std::fs::write(&path, bytes);
    (mean, var, seconds)
}

fn shot(name: &str, d: SceneDesc, res: [u32; 2], window: u32, ref_spp: u32, fbf_spp: &[u32]) {
    let scene = Scene::new(d);
    let (reference, ref_var, t_ref) = reference(&scene, res, ref_spp);
    let rmse = |frames: &[Vec<Rgb>], reference: &[Vec<Rgb>]| {
        (mse(frames, reference) - ref_var).max(0.0).sqrt()
    };
    println!(
        "\n## {name}: {} frames at {}×{}, reference {ref_spp} spp frame by frame ({t_ref:.1} s)",
        reference.len(),
        res[0],
        res[1]
    );
    println!(
        "reference noise (RMSE) {:.4}, taken off every error below",
        ref_var.sqrt()
    );
    println!(
        "| pass | spp | seconds | CPU s | RMSE | efficiency 1/(RMSE²·s) | per CPU s | flicker − reference's |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let ref_flicker = flicker(&reference);
    // Frame by frame at `fbf_spp` samples (up to where its error is below the pass's lowest,
    // so equal error is read between two of its own runs, not extrapolated), the pass at 1 … 8;
    // three rounds, each running every configuration once, alternating the two, so a change in
    // the machine's load falls on both alike. Times are medians of the three, errors and
    // flicker their means.
    let pass_spp = [1u32, 2, 4, 8];
    let configs: Vec<(u32, u32)> = fbf_spp
        .iter()
        .map(|&spp| (0, spp))
        .chain(pass_spp.iter().map(|&spp| (window, spp)))
        .collect();
    let nf = fbf_spp.len();
    let order: Vec<usize> = (0..nf.max(pass_spp.len()))
        .flat_map(|i| {
            [
                (i < nf).then_some(i),
                (i < pass_spp.len()).then_some(nf + i),
            ]
        })
        .flatten()
        .collect();
    let mut runs: Vec<Vec<(f64, f64, Seconds)>> = vec![Vec::new(); configs.len()];
    for round in 0..3 {
        for &c in &order {
            let (k, spp) = configs[c];
            let (frames, t) = render(&scene, res, spp, 11 + round, k);
            runs[c].push((rmse(&frames, &reference), flicker(&frames) - ref_flicker, t));
        }
    }
    let mut best = [[0.0f64; 2]; 2];
    let mut summary = Vec::new();
    for (c, &(k, spp)) in configs.iter().enumerate() {
        let r = &runs[c];
        let median = |f: fn(&Seconds) -> f64| {
            let mut v: Vec<f64> = r.iter().map(|x| f(&x.2)).collect();
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        let (wall, cpu) = (median(|t| t.wall), median(|t| t.cpu));
        let e = r.iter().map(|x| x.0).sum::<f64>() / r.len() as f64;
        let fl = r.iter().map(|x| x.1).sum::<f64>() / r.len() as f64;
        summary.push((k, e, wall, cpu));
        let (eff, eff_cpu) = (1.0 / (e * e * wall), 1.0 / (e * e * cpu));
        let i = usize::from(k > 0);
        best[i][0] = best[i][0].max(eff);
        best[i][1] = best[i][1].max(eff_cpu);
        let pass = if k > 0 {
            format!("multi-frame ±{k}")
        } else {
            "frame by frame".to_string()
        };
        println!(
            "| {pass} | {spp} | {wall:.2} | {cpu:.2} | {e:.4} | {eff:.0} | {eff_cpu:.0} | {fl:.4} |"
        );
    }
    println!(
        "best efficiency ratio: {:.1}× by wall-clock seconds, {:.1}× by CPU seconds",
        best[1][0] / best[0][0],
        best[1][1] / best[0][1]
    );
    equal_error(&summary);
}

/// The speed-up at equal error: frame by frame's seconds to reach each of the pass's errors,
/// from a least-squares fit of log error against log seconds over its own runs (error falls
/// like a power of time: 1/√t for plain Monte Carlo, a little faster for Sobol samples), over
/// the pass's seconds. A pass error below frame by frame's lowest is an extrapolation along
/// the fit, and says so.
fn equal_error(runs: &[(u32, f64, f64, f64)]) {
    let fit = |seconds: fn(&(u32, f64, f64, f64)) -> f64| {
        let pts: Vec<(f64, f64)> = runs
            .iter()
            .filter(|r| r.0 == 0 && r.1 > 0.0)
            .map(|r| (seconds(r).ln(), r.1.ln()))
            .collect();
        let n = pts.len() as f64;
        let (mx, my) = (
            pts.iter().map(|p| p.0).sum::<f64>() / n,
            pts.iter().map(|p| p.1).sum::<f64>() / n,
        );
        let slope = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>()
            / pts.iter().map(|p| (p.0 - mx).powi(2)).sum::<f64>();
        move |e: f64| ((e.ln() - (my - slope * mx)) / slope).exp()
    };
    let (fit_wall, fit_cpu) = (fit(|r| r.2), fit(|r| r.3));
    // Frame by frame's runs by falling error: an error between two of them is read between
    // those two (log error against log seconds, a straight line between them); outside them,
    // along the fit over all of them, and marked.
    let mut own: Vec<&(u32, f64, f64, f64)> =
        runs.iter().filter(|r| r.0 == 0 && r.1 > 0.0).collect();
    own.sort_by(|a, b| b.1.total_cmp(&a.1));
    let between = |e: f64, seconds: fn(&(u32, f64, f64, f64)) -> f64| {
        own.windows(2)
            .find(|w| w[0].1 >= e && e >= w[1].1)
            .map(|w| {
                let u = (e.ln() - w[0].1.ln()) / (w[1].1.ln() - w[0].1.ln());
                (seconds(w[0]).ln() * (1.0 - u) + seconds(w[1]).ln() * u).exp()
            })
    };
    println!(
        "| pass's RMSE | frame by frame's seconds there | speed-up at equal error (wall) | (CPU) |"
    );
    println!("|---|---|---|---|");
    for r in runs.iter().filter(|r| r.0 > 0 && r.1 > 0.0) {
        let (wall, cpu, note) = match (between(r.1, |r| r.2), between(r.1, |r| r.3)) {
            (Some(w), Some(c)) => (w, c, " (between its runs)"),
            _ => (fit_wall(r.1), fit_cpu(r.1), " (extrapolated along the fit)"),
        };
        println!(
            "| {:.4} | {wall:.2}{note} | {:.1}× | {:.1}× |",
            r.1,
            wall / r.2,
            cpu / r.3
        );
    }
}

/// The error curve of the pass and of frame by frame as samples double (see the module notes).
fn bias_curve() {
    let (res, frames, k) = ([32, 32], 9, 4);
    let scene = Scene::new(shots::dolly_box(frames, 0.6));
    let ref_spp = 8192;
    let (reference, ref_var, t_ref) = reference(&scene, res, ref_spp);
    println!(
        "\n## bias: camera dolly, {frames} frames at {}×{}, window ±{k}; reference {ref_spp} spp \
         frame by frame ({:.0} s), its own noise (RMSE {:.5}) taken off",
        res[0],
        res[1],
        t_ref,
        ref_var.sqrt()
    );
    println!("| spp | frame by frame RMSE | × √spp | multi-frame RMSE | × √spp | seconds (pass) |");
    println!("|---|---|---|---|---|---|");
    for spp in [1u32, 2, 4, 8, 16, 32, 64, 128, 256] {
        // Two seeds each: the error of their mean squared errors.
        let err = |k: u32| -> (f64, f64) {
            let runs: Vec<(Vec<Vec<Rgb>>, Seconds)> = (0..2)
                .map(|r| render(&scene, res, spp, 21 + r, k))
                .collect();
            let m = runs.iter().map(|r| mse(&r.0, &reference)).sum::<f64>() / 2.0;
            ((m - ref_var).max(0.0).sqrt(), runs[0].1.wall)
        };
        let (e0, _) = err(0);
        let (e1, t1) = err(k);
        let root = f64::from(spp).sqrt();
        println!(
            "| {spp} | {e0:.5} | {:.4} | {e1:.5} | {:.4} | {t1:.2} |",
            e0 * root,
            e1 * root
        );
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let has = |a: &str| args.iter().any(|x| x == a);
    if has("bias") {
        return bias_curve();
    }
    // quick: 32×32, 9 frames, ±4; medium: 48×48, 17 frames, ±8; long: 64×64, 61 frames, ±15
    // (most frames with a whole window, as in a shot of a few seconds); else 64×64, 31 frames,
    // ±15 (one frame with a whole window).
    let (res, frames, k, ref_spp) = if has("quick") {
        ([32, 32], 9, 4, 256)
    } else if has("medium") {
        ([48, 48], 17, 8, 256)
    } else if has("long") {
        ([64, 64], 61, 15, 512)
    } else {
        ([64, 64], 31, 15, 1024)
    };
    // Frame by frame's sample counts: past the pass's lowest error in the full-size modes
    // (`short-fbf`: 4 … 32 only, extrapolating there, as before 2026-12-21).
    let fbf_spp: &[u32] = if has("quick") || has("medium") || has("short-fbf") {
        &[4, 8, 16, 32]
    } else {
        &[4, 8, 16, 32, 64, 128]
    };
    // `k=N` overrides the window of every shot picked (at most `temporal::MAX_WINDOW`).
    let k_override = args
        .iter()
        .find_map(|a| a.strip_prefix("k=").and_then(|v| v.parse::<u32>().ok()));
    // Shot names after the mode pick a subset: dolly, ball, card, flap, deform, still, light,
    // glossy, flicker, sky, skybox, fence, caustic, glowcard, glow, glowmetal, plastic, room, bigball.
    let picks: Vec<&str> = args.iter().skip(1).map(String::as_str).collect();
    type Shot = (&'static str, &'static str, fn(usize) -> SceneDesc, u32);
    let table: [Shot; 23] = [
        (
            "dolly",
            "camera dolly, static box",
            // 0.6 m over 31 frames; a longer shot keeps the speed (2 cm a frame).
            |n| shots::dolly_box(n, 0.02 * (n.max(31) - 1) as f64),
            k,
        ),
        (
            "ball",
            "ball crossing the box",
            |n| shots::ball_box(n, 0.6),
            k.min(8),
        ),
        (
            "bigball",
            "a big ball sliding and turning in the box",
            |n| shots::big_ball_box(n, 0.3),
            k.min(8),
        ),
        (
            "card",
            "wall lit by a sliding card",
            |n| shots::bounce_card(n, 0.6),
            k.min(8),
        ),
        (
            "suncard",
            "wall lit by a sliding card bouncing an upward sun of zero angle",
            |n| shots::sunlit_card(n, 0.6, 0.0),
            k.min(8),
        ),
        (
            "flap",
            "wall lit by a card sliding and bending",
            |n| shots::flapping_card(n, 0.6, 0.15, 6),
            k.min(8),
        ),
        (
            "deform",
            "deforming blob in the box",
            |n| shots::deforming_box(n, 0.15),
            k,
        ),
        (
            "still",
            "still box (flicker)",
            |n| shots::dolly_box(n, 0.0),
            k,
        ),
        (
            "light",
            "light sliding on the ceiling",
            |n| shots::moving_light_box(n, 0.4),
            k.min(8),
        ),
        (
            "glossy",
            "glossy box, panning camera",
            |n| shots::glossy_pan(n, 0.2),
            k,
        ),
        (
            "flicker",
            "camera dolly, a practical flickering in the box",
            |n| shots::flicker_box(n, 0.25),
            k,
        ),
        (
            "sky",
            "outdoors, camera dolly, the sky dimming and brightening, a steady sun",
            |n| shots::dimming_sky(n, 0.02 * (n.max(31) - 1) as f64, 5.0),
            k,
        ),
        (
            "skybox",
            "camera dolly, the box under a sky dimming and brightening through its open side",
            |n| shots::dimming_sky_box(n, 0.02 * (n.max(31) - 1) as f64),
            k,
        ),
        (
            "fence",
            "a fence of thin slats against the sky, camera dolly",
            |n| shots::fence_sky(n, 0.02 * (n.max(31) - 1) as f64, false),
            k,
        ),
        (
            "flickerball",
            "a large ball sliding across the box under its ceiling light flickering",
            |n| shots::flicker_ball_box(n, 0.3),
            k.min(8),
        ),
        (
            "sunball",
            "a ball flying over the ground under a sun of zero angle and a steady sky, still camera",
            |n| shots::sunlit_ball(n, 0.6, 0.0),
            k.min(8),
        ),
        (
            "dimball",
            "a ball flying over the ground under a sun of zero angle and a sky dimming and brightening, still camera",
            |n| shots::dimming_sunlit_ball(n, 0.6),
            k.min(8),
        ),
        (
            "caustic",
            "a glass ball's caustic, close-up dolly",
            |n| shots::caustic_closeup(n, 0.01 * (n.max(31) - 1) as f64, false),
            k,
        ),
        (
            "glowcard",
            "wall lit by a sliding card, the key a glowing panel",
            |n| shots::bounce_card_glowing(n, 0.6),
            k.min(8),
        ),
        (
            "glow",
            "glowing panel, glossy plastic wall, ball crossing the box",
            |n| shots::glowing_panel_ball(n, 0.6, 0.2, 0.0),
            k.min(8),
        ),
        (
            "glowmetal",
            "glowing panel, glossy metal wall, ball crossing the box",
            |n| shots::glowing_panel_ball(n, 0.6, 0.2, 1.0),
            k.min(8),
        ),
        (
            "plastic",
            "glossy plastic wall and block (roughness 0.15), panning camera",
            |n| shots::plastic_pan(n, 0.15),
            k,
        ),
        (
            "room",
            "a room of glossy plastic (roughness 0.15), panning camera",
            |n| shots::plastic_room(n, 0.15),
            k,
        ),
    ];
    // The camera-only shot's pass reaches below frame by frame's 128-sample error in the
    // full-size modes: frame by frame runs one doubling more there, so equal error is read
    // between two of its runs.
    let longer: Vec<u32> = fbf_spp
        .iter()
        .copied()
        .chain((fbf_spp.len() == 6).then_some(256))
        .collect();
    let any_named = table.iter().any(|(key, ..)| picks.contains(key));
    for (key, title, build, window) in table {
        if !any_named || picks.contains(&key) {
            shot(
                title,
                build(frames),
                res,
                k_override.unwrap_or(window),
                ref_spp,
                if key == "dolly" { &longer } else { fbf_spp },
            );
        }
    }
}
