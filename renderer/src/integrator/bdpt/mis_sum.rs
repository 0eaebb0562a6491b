//! The strongest check a BDPT has: for every path it produces, the MIS weights of all the
//! strategies that could have produced the same path add up to one (Veach 1997, eq. 9.3).
//!
//! Real paths are sampled with the integrator's own walks; each contributing strategy's path is
//! then split at every other (s, t), its subpaths rebuilt with the densities each side would have
//! stored, and the integrator's own `mis_weight` evaluated for each split. A weight given to an
//! impossible strategy (light tracing into an orthographic camera, hitting a point light), or one
//! missing from a denominator, makes the sum differ from one.

use glam::{UVec2, Vec3};

use super::Bdpt;
use super::vertex::{Vertex, VertexKind, infinite_light_density};
use crate::geometry::Rgb;
use crate::integrator::RenderSettings;
use crate::sampling::Sampler;
use crate::scene::SceneDesc;
use crate::world::{FrameOptions, FrameScene, Scene};

impl Bdpt<'_> {
    /// The full paths (camera end first) of every strategy with a non-zero contribution in one
    /// sample, with the strategy's (s, t) and the integrator's weight for it.
    fn contributing_paths(
        &mut self,
        pixel: UVec2,
        sampler: &mut Sampler,
    ) -> Vec<(usize, usize, Vec<Vertex>, f32)> {
        let (time, _) = self.camera_subpath(pixel, sampler);
        self.light_subpath(time, sampler);
        let mut out = Vec::new();
        for (s, t) in self.strategies() {
            let c = self.connect(s, t, time, sampler);
            if c.value == Rgb::ZERO {
                continue;
            }
            let mut full: Vec<Vertex> = self.camera[..t].to_vec();
            if t == 1 {
                full[0] = c.sampled.clone().expect("t = 1 samples a lens point");
            }
            let mut light: Vec<Vertex> = self.light[..s].to_vec();
            if s == 1 {
                light[0] = c.sampled.clone().expect("s = 1 samples a light point");
            }
            // The connected vertices' own delta flags describe the scatter each subpath went
            // on with, which is not part of this path.
            if s >= 1 && t >= 1 {
                full[t - 1].delta = false;
                light[s - 1].delta = false;
            }
            full.extend(light.into_iter().rev());
            let w = self.mis_weight(s, t, c.sampled.as_ref());
            out.push((s, t, full, w));
        }
        out
    }
}

/// The path's vertices as the integrator would hold them with the camera subpath ending at
/// `t` vertices, and its density in both directions at each vertex.
struct Rebuilt {
    camera: Vec<Vertex>,
    light: Vec<Vertex>,
    sampled: Option<Vertex>,
}

/// Endpoint forms: the last vertex as a light subpath's origin, and as the vertex a camera
/// subpath reaches.
fn as_light_origin(frame: &FrameScene, v: &Vertex) -> Vertex {
    let mut v = v.clone();
    if let VertexKind::Light { light: None } = v.kind {
        // An escaped camera path ends on a light at infinity that rays can reach.
        let l = *frame
            .infinite_lights
            .iter()
            .find(|&&l| !frame.lights[l as usize].is_delta())
            .expect("an escaped path implies a reachable light at infinity");
        v.kind = VertexKind::Light { light: Some(l) };
    } else if v.kind == VertexKind::Surface {
        v.kind = VertexKind::Light { light: v.light };
        v.bsdf = None;
    }
    v
}

fn as_reached(frame: &FrameScene, v: &Vertex) -> Vertex {
    let mut v = v.clone();
    if let VertexKind::Light { light: Some(l) } = v.kind {
        if frame.lights[l as usize].is_infinite() {
            v.kind = VertexKind::Light { light: None };
        } else {
            v.kind = VertexKind::Surface;
            v.light = Some(l);
        }
    }
    v
}

/// Forward densities (area measure) of each vertex as the camera side and as the light side
/// would sample it.
fn densities(frame: &FrameScene, full: &[Vertex]) -> (Vec<f32>, Vec<f32>) {
    let n = full.len();
    let reached = as_reached(frame, &full[n - 1]);
    let origin = as_light_origin(frame, &full[n - 1]);
    let cam_v = |i: usize| -> &Vertex { if i == n - 1 { &reached } else { &full[i] } };
    let light_v = |i: usize| -> &Vertex { if i == n - 1 { &origin } else { &full[i] } };
    let mut from_camera = vec![0.0; n];
    let mut from_light = vec![0.0; n];
    // A delta event at a vertex leaves densities of 0 on both sides (what the walks store).
    for (i, density) in from_camera.iter_mut().enumerate().skip(1) {
        let prev = (i >= 2).then(|| cam_v(i - 2));
        *density = if cam_v(i - 1).delta {
            0.0
        } else {
            cam_v(i - 1).pdf(frame, prev, cam_v(i))
        };
    }
    for i in (0..n - 1).rev() {
        from_light[i] = if i + 1 < n - 1 && light_v(i + 1).delta {
            0.0
        } else if i == n - 2 {
            origin.pdf_light(frame, light_v(i))
        } else {
            light_v(i + 1).pdf(frame, Some(light_v(i + 2)), light_v(i))
        };
    }
    from_light[n - 1] = if origin.is_infinite_light(frame) {
        let w = (full[n - 2].p - origin.p).normalize_or_zero();
        infinite_light_density(frame, -w)
    } else {
        origin.pdf_light_origin(frame, &full[n - 2])
    };
    (from_camera, from_light)
}

fn rebuild(frame: &FrameScene, full: &[Vertex], t: usize) -> Rebuilt {
    let n = full.len();
    let s = n - t;
    let (from_camera, from_light) = densities(frame, full);
    let forward = frame
        .camera
        .world_from_camera(full[0].time)
        .transform_vector3(-Vec3::Z)
        .normalize();
    let mut camera = Vec::with_capacity(t);
    for (i, v) in full[..t].iter().enumerate() {
        let mut v = if i == n - 1 {
            as_reached(frame, v)
        } else {
            v.clone()
        };
        if i == 0 {
            v.kind = VertexKind::Camera;
            v.ng = Vec3::ZERO;
            v.ns = Vec3::ZERO;
            v.delta = !frame.camera.connectible();
        }
        v.pdf_fwd = from_camera[i];
        v.pdf_rev = from_light[i];
        camera.push(v);
    }
    let mut light = Vec::with_capacity(s);
    for i in (t..n).rev() {
        let mut v = if i == n - 1 {
            as_light_origin(frame, &full[i])
        } else {
            full[i].clone()
        };
        v.pdf_fwd = from_light[i];
        v.pdf_rev = from_camera[i];
        light.push(v);
    }
    let sampled = if t == 1 {
        let mut c = camera[0].clone();
        c.ng = forward;
        c.ns = forward;
        Some(c)
    } else if s == 1 {
        Some(light[0].clone())
    } else {
        None
    };
    Rebuilt {
        camera,
        light,
        sampled,
    }
}

/// Whether strategy (s, t) can produce `full` at all.
fn possible(frame: &FrameScene, full: &[Vertex], t: usize) -> bool {
    let n = full.len();
    let s = n - t;
    if t == 0 || (s == 1 && t == 1) {
        return false;
    }
    let end = &full[n - 1];
    let end_light = match end.kind {
        VertexKind::Light { light: Some(l) } => Some(&frame.lights[l as usize]),
        _ => end.light.map(|l| &frame.lights[l as usize]),
    };
    let surface = |v: &Vertex| v.bsdf.is_some_and(|b| b.has_non_delta()) && !v.delta;
    match (s, t) {
        // The camera path must hit the light: not a point or a delta direction.
        (0, _) => end_light.is_none_or(|l| !l.is_delta()) && end.is_light(),
        // Light tracing: a lens the path can reach, a surface next to it.
        (_, 1) => frame.camera.connectible() && surface(&full[1]),
        // Next-event estimation from a surface.
        (1, _) => surface(&full[t - 1]),
        _ => surface(&full[t - 1]) && surface(&full[t]),
    }
}

/// Σ of the integrator's weights over every strategy that could have produced `full`.
fn weight_sum(
    frame: &FrameScene,
    settings: &RenderSettings,
    full: &[Vertex],
    tamper: &dyn Fn(&mut Rebuilt),
) -> f32 {
    (1..=full.len())
        .filter(|&t| possible(frame, full, t))
        .map(|t| {
            let mut r = rebuild(frame, full, t);
            tamper(&mut r);
            let b = Bdpt {
                camera: r.camera,
                light: r.light,
                ..Bdpt::new(frame, settings)
            };
            b.mis_weight(full.len() - t, t, r.sampled.as_ref())
        })
        .sum()
}

struct Report {
    paths: usize,
    worst: f32,
    /// How many sampled strategies got a weight more than 0.01 away from the weight of the same
    /// split of the rebuilt path: the walks' stored densities checked. They differ by a little
    /// where vertices are millimetres apart (near corners, the offset ray origin changes the
    /// direction a density is taken along), by a lot when the bookkeeping is wrong.
    stored_off: usize,
}

/// Frame 0 of `desc` and a tracer for it (default settings), handed to `each` with the pixel
/// and a fresh sampler of each of `samples` camera samples (pixels in scanline order, then
/// again with the next sample index).
fn for_each_sample(
    desc: &SceneDesc,
    samples: u32,
    mut each: impl FnMut(&FrameScene, &mut Bdpt, UVec2, &mut Sampler),
) {
    let scene = Scene::new(desc.clone());
    let frame = scene.frame(
        0,
        &FrameOptions {
            resolution: desc.render.resolution,
        },
    );
    let settings = RenderSettings::default();
    let [w, h] = frame.camera.resolution();
    let mut bdpt = Bdpt::new(&frame, &settings);
    for i in 0..samples {
        let pixel = UVec2::new(i % w, (i / w) % h);
        let mut sampler = Sampler::new(pixel.x, pixel.y, i / (w * h), 17, 0);
        each(&frame, &mut bdpt, pixel, &mut sampler);
    }
}

/// Samples `samples` camera samples of `desc` and checks every contributing path; `tamper`
/// changes the rebuilt subpaths before they are weighed (for the negative control).
fn check_scene(desc: &SceneDesc, samples: u32, tamper: &dyn Fn(&mut Rebuilt)) -> Report {
    let settings = RenderSettings::default();
    let mut report = Report {
        paths: 0,
        worst: 0.0,
        stored_off: 0,
    };
    for_each_sample(desc, samples, |frame, bdpt, pixel, sampler| {
        for (s, t, full, w_sampled) in bdpt.contributing_paths(pixel, sampler) {
            let sum = weight_sum(frame, &settings, &full, tamper);
            report.paths += 1;
            report.worst = report.worst.max((sum - 1.0).abs());
            let r = rebuild(frame, &full, t);
            let b = Bdpt {
                camera: r.camera,
                light: r.light,
                ..Bdpt::new(frame, &settings)
            };
            let w_rebuilt = b.mis_weight(s, t, r.sampled.as_ref());
            if (w_rebuilt - w_sampled).abs() > 1e-2 {
                report.stored_off += 1;
            }
        }
    });
    report
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenes::{self, transport};

    fn assert_sums_to_one(name: &str, desc: &SceneDesc) {
        let r = check_scene(desc, 3000, &|_| {});
        eprintln!(
            "{name}: {} paths, worst |Σw − 1| = {:e}, {} stored weights off",
            r.paths, r.worst, r.stored_off
        );
        assert!(r.paths > 500, "{name}: only {} paths", r.paths);
        assert!(r.worst < 1e-4, "{name}: Σw − 1 up to {}", r.worst);
        assert!(
            r.stored_off * 200 < r.paths,
            "{name}: {} of {} weights differ from the rebuilt path's",
            r.stored_off,
            r.paths
        );
    }

    #[test]
    fn mis_weights_sum_to_one_on_every_path() {
        let dir = tempfile::tempdir().unwrap();
        let checker = dir.path().join("checker.png");
        #[rustfmt::skip]
        let texels = [255, 255, 255, 255, 0, 0, 0, 255, 0, 0, 0, 255, 255, 255, 255, 255];
        crate::material::texture::write_png_rgba8(&checker, 2, 2, &texels).unwrap();
        for (name, d) in [
            (
                "cut-out sieve",
                transport::cutout_box(&checker.to_string_lossy()),
            ),
            ("glass", transport::glass_box()),
            ("glass furnace", transport::glass_furnace(1.5)),
            ("cornell rect", scenes::cornell_box(true)),
            ("cornell emissive", scenes::cornell_box(false)),
            ("glossy 0.1", transport::glossy_box(0.1)),
            ("smooth sphere", transport::smooth_sphere_box()),
            ("mixed lights", transport::mixed_lights()),
            ("thin lens", transport::thin_lens_box()),
            ("orthographic", transport::orthographic_box()),
            ("moving emitter", transport::moving_emitter_box()),
            (
                "distant cone",
                scenes::lambert_plane(0.5, 0.3, 4.0, 3.0, true),
            ),
            ("furnace", scenes::furnace(0.8)),
            ("closed furnace", transport::closed_furnace(0.8, 1.0)),
            (
                "tiny sphere light",
                transport::tiny_sphere_light(0.5, 0.01, 40.0, 4.0e7),
            ),
            (
                "near sphere light",
                transport::tiny_sphere_light(0.5, 0.3, 1.5, 10.0),
            ),
        ] {
            assert_sums_to_one(name, &d);
        }
    }

    /// On `samples` camera samples of `desc`: how many light-tracing (t = 1) paths contribute,
    /// and at how many the weight of light tracing onto any lens ([`super::super::traced`])
    /// differs from light tracing's own weight for the lens it was traced onto by more than
    /// 1e-3 (relative); `wrong`: the terms' two sums swapped (the negative control).
    fn traced_weights_off(desc: &SceneDesc, samples: u32, wrong: bool) -> (usize, usize) {
        let power = RenderSettings::default().heuristic == crate::integrator::Heuristic::Power;
        let (mut paths, mut off) = (0, 0);
        for_each_sample(desc, samples, |frame, bdpt, pixel, sampler| {
            let (time, _) = bdpt.camera_subpath(pixel, sampler);
            bdpt.light_subpath(time, sampler);
            for (s, t) in bdpt.strategies().filter(|&(_, t)| t == 1) {
                let c = bdpt.connect(s, t, time, sampler);
                if c.value == Rgb::ZERO {
                    continue;
                }
                let own = bdpt.mis_weight(s, t, c.sampled.as_ref());
                let mut tracing = bdpt.traced_terms(s);
                if wrong {
                    std::mem::swap(&mut tracing.at_x1, &mut tracing.beyond);
                }
                let traced = super::super::Traced {
                    vertex: bdpt.light[s - 1].clone(),
                    u_lens: glam::Vec2::splat(0.5),
                    time,
                    chain: (s - 1) as u8,
                    before: (bdpt.light[s - 2].p - bdpt.light[s - 1].p).normalize_or_zero(),
                    tracing,
                };
                let any = traced
                    .onto(&frame.camera, frame, (1.0, power))
                    .map_or(0.0, |v| v.weight);
                paths += 1;
                if (any - own).abs() > 1e-3 * own.max(1e-3) {
                    off += 1;
                }
            }
        });
        (paths, off)
    }

    #[test]
    fn light_tracing_onto_any_lens_weighs_as_onto_its_own() {
        // The terms the pass keeps for light tracing onto the window's lenses, evaluated for
        // the lens a path was traced onto, give light tracing's own MIS weight there (pinhole
        // cameras: any lens sample is the same lens point).
        for (name, d) in [
            ("cornell rect", scenes::cornell_box(true)),
            ("glossy 0.1", transport::glossy_box(0.1)),
            ("glass", transport::glass_box()),
            ("mixed lights", transport::mixed_lights()),
            ("smooth sphere", transport::smooth_sphere_box()),
        ] {
            let (paths, off) = traced_weights_off(&d, 3000, false);
            eprintln!("{name}: {paths} light-tracing paths, {off} weights off");
            assert!(paths > 200, "{name}: only {paths} paths");
            assert!(off * 200 < paths, "{name}: {off} of {paths} off");
            // Negative control: the two sums swapped.
            let (paths, off) = traced_weights_off(&d, 3000, true);
            assert!(
                off * 4 > paths,
                "{name}: swapped sums went unseen ({off} of {paths})"
            );
        }
    }

    /// On `samples` camera samples of `desc`: how many strategies with t ≥ 2 contribute, and
    /// at how many [`MisParts::share`] differs by more than 1e-3 from the share of the
    /// strategies with t ≥ 3 among those with t ≥ 2 in the balance heuristic's weights of the
    /// rebuilt path (each strategy's weight its plain density over the sum: an independent
    /// reading of the same densities). `heuristic`: the weights read (the power heuristic's
    /// squares are the negative control).
    ///
    /// [`MisParts::share`]: super::super::MisParts::share
    fn shares_off(
        desc: &SceneDesc,
        samples: u32,
        heuristic: crate::integrator::Heuristic,
    ) -> (usize, usize) {
        let settings = RenderSettings::default();
        let reading = RenderSettings {
            heuristic,
            ..RenderSettings::default()
        };
        let (mut paths, mut off) = (0, 0);
        for_each_sample(desc, samples, |frame, bdpt, pixel, sampler| {
            for (s, t, full, _) in bdpt.contributing_paths(pixel, sampler) {
                if t < 2 {
                    continue;
                }
                let r = rebuild(frame, &full, t);
                let b = Bdpt {
                    camera: r.camera,
                    light: r.light,
                    ..Bdpt::for_reuse(frame, &settings)
                };
                let share = b.mis_parts(s, t, r.sampled.as_ref()).share;
                let weights: Vec<(usize, f32)> = (2..=full.len())
                    .filter(|&t| possible(frame, &full, t))
                    .map(|t| {
                        let r = rebuild(frame, &full, t);
                        let b = Bdpt {
                            camera: r.camera,
                            light: r.light,
                            ..Bdpt::new(frame, &reading)
                        };
                        (t, b.mis_weight(full.len() - t, t, r.sampled.as_ref()))
                    })
                    .collect();
                let all: f32 = weights.iter().map(|&(_, w)| w).sum();
                let beyond: f32 = weights
                    .iter()
                    .filter(|&&(t, _)| t >= 3)
                    .map(|&(_, w)| w)
                    .sum();
                let expected = if all > 0.0 { beyond / all } else { 0.0 };
                paths += 1;
                if (share - expected).abs() > 1e-3 {
                    off += 1;
                }
            }
        });
        (paths, off)
    }

    #[test]
    fn the_share_of_strategies_through_x1s_bsdf_reads_the_path_densities() {
        // What the pass's weights over frames scale by each frame's BSDF density at x1: the
        // share of the path's density (light tracing left out) from strategies that sample
        // the direction out of x1 by its BSDF.
        use crate::integrator::Heuristic;
        for (name, d) in [
            ("cornell rect", scenes::cornell_box(true)),
            ("glossy 0.1", transport::glossy_box(0.1)),
            ("mixed lights", transport::mixed_lights()),
        ] {
            let (paths, off) = shares_off(&d, 2000, Heuristic::Balance);
            eprintln!("{name}: {paths} paths, {off} shares off");
            assert!(paths > 300, "{name}: only {paths} paths");
            assert!(off * 100 < paths, "{name}: {off} of {paths} off");
        }
        // Negative control: read from the power heuristic's weights (squared densities).
        let (paths, off) = shares_off(&transport::glossy_box(0.1), 2000, Heuristic::Power);
        assert!(
            off * 5 > paths,
            "power weights went unseen ({off} of {paths})"
        );
    }

    #[test]
    fn a_connection_s_ends_weigh_as_its_vertices_densities_do() {
        // `connect` hands the MIS weights the BSDF directions its ends found (`link_end`): the
        // weights, and the ends' values, must be those of the vertices' own densities to the
        // bit, frame by frame and in reuse mode (light tracing's terms, the share).
        use super::super::MisParts;
        use super::super::mis::Ends;
        let (mut compared, mut swapped_off) = (0, 0);
        for d in [
            scenes::cornell_box(true),
            transport::glossy_box(0.1),
            transport::mixed_lights(),
            transport::glass_box(),
            transport::thin_lens_box(),
            transport::smooth_sphere_box(),
        ] {
            for reuse in [false, true] {
                for_each_sample(&d, 600, |frame, _, pixel, sampler| {
                    let settings = RenderSettings::default();
                    let mut tracer = if reuse {
                        Bdpt::for_reuse(frame, &settings)
                    } else {
                        Bdpt::new(frame, &settings)
                    };
                    let bdpt = &mut tracer;
                    let (time, _) = bdpt.camera_subpath(pixel, sampler);
                    bdpt.light_subpath(time, sampler);
                    for (s, t) in bdpt.strategies() {
                        let c = bdpt.connect(s, t, time, sampler);
                        if c.value == Rgb::ZERO && c.inner == Rgb::ZERO {
                            continue;
                        }
                        let own = bdpt.mis_parts(s, t, c.sampled.as_ref());
                        let bits = |m: &MisParts| {
                            [m.sum1, m.share, m.own_factor].map(f32::to_bits).to_vec()
                        };
                        assert_eq!(bits(&c.mis), bits(&own), "({s}, {t})");
                        assert_eq!(c.mis.tracing, own.tracing, "({s}, {t})");
                        // A copy of the subpaths finds x1's density toward x2 itself (the
                        // tracer keeps it per sample for its own): the same weights.
                        let copy = Bdpt {
                            camera: bdpt.camera.clone(),
                            light: bdpt.light.clone(),
                            ..if reuse {
                                Bdpt::for_reuse(frame, &settings)
                            } else {
                                Bdpt::new(frame, &settings)
                            }
                        };
                        let (cam, light) = (&copy.camera, &copy.light);
                        let found = copy.mis_parts_of(
                            cam,
                            light,
                            s,
                            t,
                            c.sampled.as_ref(),
                            Ends::default(),
                        );
                        assert_eq!(bits(&found), bits(&own), "({s}, {t}), copied");
                        assert_eq!(found.tracing, own.tracing, "({s}, {t}), copied");
                        compared += 1;
                        if s >= 2 && t >= 2 {
                            let (qs, pt) = (&bdpt.light[s - 1], &bdpt.camera[t - 1]);
                            let (fq, q) = qs.link_end(Some(&bdpt.light[s - 2]), pt, true);
                            let (fp, p) = pt.link_end(Some(&bdpt.camera[t - 2]), qs, false);
                            let rgb = |v: Rgb| v.to_array().map(f32::to_bits);
                            assert_eq!(rgb(fq), rgb(qs.f(pt, true)));
                            assert_eq!(rgb(fp), rgb(pt.f(qs, false)));
                            // Negative control: each end's two directions exchanged.
                            let ends = Ends {
                                q: q.map(|e| e.swapped()),
                                p: p.map(|e| e.swapped()),
                            };
                            let (cam, light) = (&bdpt.camera, &bdpt.light);
                            let wrong = bdpt.mis_parts_of(cam, light, s, t, None, ends);
                            if (wrong.sum1 - own.sum1).abs() > 1e-3 * own.sum1 {
                                swapped_off += 1;
                            }
                        }
                    }
                });
            }
        }
        eprintln!("{compared} weights compared, {swapped_off} off with the ends swapped");
        assert!(compared > 5000, "only {compared} weights compared");
        assert!(
            swapped_off > 300,
            "swapped ends went unseen ({swapped_off})"
        );
    }

    #[test]
    fn the_sum_check_catches_missing_delta_flags() {
        // Negative control: an orthographic lens that is not marked as a delta endpoint (the
        // bug this check was written for) leaves the t = 1 strategy in every denominator.
        let r = check_scene(&transport::orthographic_box(), 1000, &|r| {
            if let Some(c) = r.camera.first_mut() {
                c.delta = false;
            }
        });
        assert!(
            r.worst > 0.05,
            "the missing weight went unseen: {}",
            r.worst
        );
    }
}
