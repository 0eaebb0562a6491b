//! Scenes with analytic answers.

use renderer::integrator::IntegratorKind;
use renderer::scenes;

use crate::util::*;

#[test]
fn white_sphere_in_a_uniform_dome_is_invisible() {
    // A convex albedo-1 Lambertian object under a dome of radiance 1 reflects radiance 1 in
    // every direction: the image is uniformly 1.
    let d = scenes::furnace(1.0);
    for k in [IntegratorKind::Pt, IntegratorKind::Bdpt] {
        let px = render(&d, &settings(k, 64, 1));
        let m = mean(&px);
        assert!((m.x - 1.0).abs() < 0.005, "{k:?}: mean {m}");
        let worst = px.iter().map(|p| (p.x - 1.0).abs()).fold(0.0, f32::max);
        let rms = (px.iter().map(|p| (p.x - 1.0).powi(2)).sum::<f32>() / px.len() as f32).sqrt();
        eprintln!("{k:?}: mean {m} worst {worst} rms {rms}");
        assert!(worst < 0.15, "{k:?}: a pixel is off by {worst}");
    }
    // Albedo 0.5: the sphere shows 0.5, the background 1.
    let d = scenes::furnace(0.5);
    let px = render(&d, &settings(IntegratorKind::Pt, 32, 1));
    let centre = px[16 * 32 + 16].x;
    assert!((centre - 0.5).abs() < 0.03, "centre {centre}");
    assert!((px[0].x - 1.0).abs() < 1e-6, "background {}", px[0].x);
}

#[test]
fn lambert_plane_under_a_distant_light_is_e_rho_over_pi() {
    let rho = 0.6;
    let intensity = 3.0;
    for (tilt, angle, normalize) in [
        (0.0, 0.0, false),
        (0.5, 0.0, true),
        (0.3, 4.0, true),
        (0.3, 4.0, false),
    ] {
        let d = scenes::lambert_plane(rho, tilt, angle, intensity, normalize);
        let half = (angle as f64 / 2.0).to_radians();
        // Irradiance: the intensity when the light is a delta or normalised; the cone's radiance
        // times its projected solid angle otherwise.
        let e = if angle == 0.0 || normalize {
            intensity as f64 * tilt.cos()
        } else {
            intensity as f64 * std::f64::consts::PI * half.sin().powi(2) * tilt.cos()
        };
        let expected = (e * rho as f64 / std::f64::consts::PI) as f32;
        for k in [IntegratorKind::Pt, IntegratorKind::Bdpt] {
            let px = render(&d, &settings(k, 64, 2));
            let m = mean(&px).x;
            assert!(
                (m - expected).abs() < 0.01 * expected,
                "{k:?} tilt {tilt} angle {angle} normalize {normalize}: {m} vs {expected}"
            );
        }
    }
}

/// Mean radiance of a closed-furnace render.
fn closed_furnace_mean(rho: f32, emission: f32, k: IntegratorKind, max_depth: u32) -> f64 {
    let d = renderer::scenes::transport::closed_furnace(rho, emission);
    let s = renderer::integrator::RenderSettings {
        max_depth,
        ..settings(k, 64, 3)
    };
    let px = render(&d, &s);
    px.iter().map(|p| p.x as f64).sum::<f64>() / px.len() as f64
}

#[test]
fn closed_furnace_matches_the_truncated_neumann_series() {
    // Inside an emitting sphere of albedo ρ, the radiance after at most D bounces is
    // E · Σ_{k=0..D} ρ^k: Russian roulette and the depth cap checked against a number.
    for (rho, depth) in [(0.5f32, 8u32), (0.8, 8), (0.8, 3), (0.95, 8)] {
        let expected: f64 = (0..=depth).map(|k| (rho as f64).powi(k as i32)).sum();
        for k in [IntegratorKind::Pt, IntegratorKind::Bdpt] {
            let m = closed_furnace_mean(rho, 1.0, k, depth);
            let err = (m - expected).abs() / expected;
            eprintln!("closed furnace ρ {rho} depth {depth} {k:?}: {m:.5} vs {expected:.5}");
            assert!(
                err < 0.005,
                "{k:?} ρ {rho} depth {depth}: {m} vs {expected}"
            );
        }
    }
}

#[test]
fn the_closed_furnace_check_catches_a_two_percent_error() {
    // Negative control: 2 % more emission must fail the same tolerance.
    let expected: f64 = (0..=8).map(|k| 0.8f64.powi(k)).sum();
    for k in [IntegratorKind::Pt, IntegratorKind::Bdpt] {
        let m = closed_furnace_mean(0.8, 1.02, k, 8);
        assert!((m - expected).abs() / expected > 0.005, "{k:?}: {m}");
    }
}

#[test]
fn glass_sphere_in_a_uniform_dome_is_invisible() {
    // Reflection and transmission of a smooth dielectric add up to one: a clear glass ball in a
    // dome of radiance 1 shows radiance 1 through it and in it (entering compresses radiance by
    // η², leaving restores it), whatever its IOR. Total internal reflection traps some paths
    // between the facets for many bounces: the depth cap is raised so that they get out.
    for ior in [1.0f32, 1.33, 1.5, 2.4] {
        let d = renderer::scenes::transport::glass_furnace(ior);
        for k in [IntegratorKind::Pt, IntegratorKind::Bdpt] {
            let s = renderer::integrator::RenderSettings {
                max_depth: 64,
                ..settings(k, 64, 4)
            };
            let px = render(&d, &s);
            let m = mean(&px).x;
            eprintln!("glass furnace ior {ior} {k:?}: {m}");
            assert!((m - 1.0).abs() < 0.005, "{k:?} ior {ior}: mean {m}");
        }
    }
}

#[test]
fn mirrored_glass_still_refracts_the_right_way() {
    // A glass ball placed by a mirroring transform (x ↦ −x) keeps its authored outside: in the
    // uniform dome it is as invisible as the unmirrored one. With the inside and outside
    // swapped, rays would enter with 1/η and the ball would show.
    let mut d = renderer::scenes::transport::glass_furnace(1.5);
    d.objects[0].transform = renderer::scene::Animated::Static(glam::DAffine3::from_scale(
        glam::DVec3::new(-1.0, 1.0, 1.0),
    ));
    for k in [IntegratorKind::Pt, IntegratorKind::Bdpt] {
        let s = renderer::integrator::RenderSettings {
            max_depth: 64,
            ..settings(k, 64, 4)
        };
        let m = mean(&render(&d, &s)).x;
        assert!((m - 1.0).abs() < 0.005, "{k:?}: mean {m}");
    }
}
