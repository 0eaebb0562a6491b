//! The per-sample data the multi-frame pass reuses, and the per-strategy images.

use glam::UVec2;
use renderer::film::Tile;
use renderer::geometry::Rgb;
use renderer::integrator::bdpt::{Bdpt, Record};
use renderer::integrator::{Heuristic, IntegratorKind, RenderSettings, render_frame};
use renderer::sampling::Sampler;
use renderer::scenes;
use renderer::world::{FrameOptions, Scene};

use crate::util::*;

#[test]
fn first_vertex_record_reassembles_the_sample() {
    let d = scenes::cornell_box(false);
    let scene = Scene::new(d.clone());
    let frame = scene.frame(
        0,
        &FrameOptions {
            resolution: [32, 32],
        },
    );
    let s = settings(IntegratorKind::Bdpt, 1, 5);
    let mut bdpt = Bdpt::for_reuse(&frame, &s);
    let mut checked = 0;
    let mut with_light_tracing = 0;
    let mut rec = Record::default();
    for y in 0..32 {
        for x in 0..32 {
            let mut sampler = Sampler::new(x, y, 0, 5, 0);
            let mut tile = Tile::new(UVec2::ZERO, UVec2::ONE, [32, 32], &[], &[], false);
            let l = bdpt
                .sample_for_reuse(UVec2::new(x, y), &mut sampler, &mut tile, &mut rec)
                .radiance;
            if !rec.reusable {
                continue;
            }
            let bsdf = rec.bsdf.expect("a valid record has a BSDF");
            let sum: Rgb = rec.emitted
                + rec
                    .connections
                    .iter()
                    .map(|c| {
                        // Taken back to the own camera's weight (light tracing included).
                        let power = s.heuristic == Heuristic::Power;
                        let pdf = bsdf.pdf(rec.wo, c.wi);
                        bsdf.eval(rec.wo, c.wi)
                            * c.rest
                            * c.tracing.factor(rec.p_own, pdf, 1.0, power)
                    })
                    .sum::<Rgb>();
            with_light_tracing += usize::from(rec.connections.iter().any(|c| c.tracing.competes()));
            assert!(
                (sum - l).abs().max_element() <= 1e-4 * l.max_element().max(1e-3),
                "pixel {x},{y}: {sum} vs {l}"
            );
            if !rec.connections.is_empty() {
                checked += 1;
            }
        }
    }
    assert!(checked > 500, "{checked}");
    // Light tracing competes for the records' paths (the lens can be connected to).
    assert!(with_light_tracing > 500, "{with_light_tracing}");
}

#[test]
fn strategy_images_add_up_to_the_image() {
    let d = scenes::cornell_box(true);
    let scene = Scene::new(d.clone());
    let frame = scene.frame(
        0,
        &FrameOptions {
            resolution: [16, 16],
        },
    );
    let s = RenderSettings {
        strategy_images: true,
        max_depth: 4,
        ..settings(IntegratorKind::Bdpt, 8, 1)
    };
    let img = render_frame(&frame, &s, &|_, _| {});
    assert!(img.strategies.iter().any(|((s, t), _)| (*s, *t) == (0, 2)));
    assert!(img.strategies.iter().any(|((s, t), _)| (*s, *t) == (3, 1)));
    let total = img.film.beauty();
    let mut sum = vec![Rgb::ZERO; total.len()];
    for (_, f) in &img.strategies {
        for (a, b) in sum.iter_mut().zip(f.beauty()) {
            *a += b;
        }
    }
    for (a, b) in sum.iter().zip(&total) {
        assert!(
            (*a - *b).abs().max_element() <= 1e-4 * b.max_element().max(1e-3),
            "{a} vs {b}"
        );
    }
}
