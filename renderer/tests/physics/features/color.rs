//! `colorTemperature`: the black body against Planck over the CIE 1931 observer.

use super::*;

/// CIE 1931 2° colour-matching functions (x̄, ȳ, z̄) at 380, 390, …, 780 nm (CIE 15 tables).
#[rustfmt::skip]
const CIE_1931_10NM: [[f64; 3]; 41] = [
    [0.001368, 0.000039, 0.006450], [0.004243, 0.000120, 0.020050], [0.014310, 0.000396, 0.067850],
    [0.043510, 0.001210, 0.207400], [0.134380, 0.004000, 0.645600], [0.283900, 0.011600, 1.385600],
    [0.348280, 0.023000, 1.747060], [0.336200, 0.038000, 1.772110], [0.290800, 0.060000, 1.669200],
    [0.195360, 0.090980, 1.287640], [0.095640, 0.139020, 0.812950], [0.032010, 0.208020, 0.465180],
    [0.004900, 0.323000, 0.272000], [0.009300, 0.503000, 0.158200], [0.063270, 0.710000, 0.078250],
    [0.165500, 0.862000, 0.042160], [0.290400, 0.954000, 0.020300], [0.433450, 0.994950, 0.008750],
    [0.594500, 0.995000, 0.003900], [0.762100, 0.952000, 0.002100], [0.916300, 0.870000, 0.001650],
    [1.026300, 0.757000, 0.001100], [1.062200, 0.631000, 0.000800], [1.002600, 0.503000, 0.000340],
    [0.854450, 0.381000, 0.000190], [0.642400, 0.265000, 0.000050], [0.447900, 0.175000, 0.000020],
    [0.283500, 0.107000, 0.000000], [0.164900, 0.061000, 0.000000], [0.087400, 0.032000, 0.000000],
    [0.046770, 0.017000, 0.000000], [0.022700, 0.008210, 0.000000], [0.011359, 0.004102, 0.000000],
    [0.005790, 0.002091, 0.000000], [0.002899, 0.001047, 0.000000], [0.001440, 0.000520, 0.000000],
    [0.000690, 0.000249, 0.000000], [0.000332, 0.000120, 0.000000], [0.000166, 0.000060, 0.000000],
    [0.000083, 0.000030, 0.000000], [0.000042, 0.000015, 0.000000],
];

/// The second radiation constant h·c/k_B (m·K, CODATA 2018).
const C2: f64 = 1.438_776_877e-2;

/// XYZ of a black body at `kelvin` (up to a constant): Planck's law summed over the table.
fn blackbody_xyz(kelvin: f64) -> DVec3 {
    CIE_1931_10NM
        .iter()
        .enumerate()
        .map(|(i, cmf)| {
            let l = (380.0 + 10.0 * i as f64) * 1e-9;
            DVec3::from_array(*cmf) * (l.powi(-5) / ((C2 / (l * kelvin)).exp() - 1.0))
        })
        .sum()
}

/// Linear Rec.709 from XYZ, derived from the BT.709 primaries and the D65 white point.
fn rec709_from_xyz() -> glam::DMat3 {
    let xyz = |x: f64, y: f64| DVec3::new(x / y, 1.0, (1.0 - x - y) / y);
    let p = glam::DMat3::from_cols(xyz(0.64, 0.33), xyz(0.30, 0.60), xyz(0.15, 0.06));
    // Scale each primary so that RGB = 1 is the white point.
    let s = p.inverse() * xyz(0.3127, 0.3290);
    (p * glam::DMat3::from_diagonal(s)).inverse()
}

/// The black body's linear Rec.709 colour at luminance 1, computed here.
fn reference_blackbody(kelvin: f64) -> DVec3 {
    let xyz = blackbody_xyz(kelvin);
    rec709_from_xyz() * (xyz / xyz.y)
}

/// Largest channel difference relative to the largest channel.
fn colour_error(got: Vec3, want: DVec3) -> f64 {
    (got.as_dvec3() - want).abs().max_element() / want.max_element()
}

/// `blackbody_rgb` (normalised to Rec.709 luminance 1, the renderer's colour for UsdLux
/// `colorTemperature`) agrees within 2 % of its largest channel, from 2000 K to 10000 K, with
/// Planck's law integrated here against the CIE 1931 2° observer tabulated every 10 nm and taken
/// to linear Rec.709 through the BT.709 primaries. The table is checked first: an equal-energy
/// spectrum is white (x̄, ȳ and z̄ sum alike) and a 2856 K black body is CIE illuminant A,
/// (x, y) = (0.44757, 0.40745). Negative control: the reference 5 % hotter fails at every
/// temperature.
#[test]
fn blackbody_colour_matches_planck_over_the_cie_1931_observer() {
    let sums: DVec3 = CIE_1931_10NM.iter().map(|c| DVec3::from_array(*c)).sum();
    assert!(
        (sums.max_element() / sums.min_element() - 1.0) < 2e-3,
        "{sums}"
    );
    let a = blackbody_xyz(2856.0);
    let (x, y) = (a.x / a.element_sum(), a.y / a.element_sum());
    assert!(
        (x - 0.44757).abs() < 2e-4 && (y - 0.40745).abs() < 2e-4,
        "A: ({x}, {y})"
    );
    let luminance = rec709_from_xyz().inverse().row(1);
    let mut report = Vec::new();
    for t in [2000.0, 2700.0, 3000.0, 4000.0, 5000.0, 6500.0, 10000.0] {
        let got = blackbody_rgb(t as f32);
        let err = colour_error(got, reference_blackbody(t));
        assert!(err < 0.02, "{t} K: {got} vs {}", reference_blackbody(t));
        let hotter = colour_error(got, reference_blackbody(1.05 * t));
        assert!(hotter > 0.02, "{t} K: 5 % hotter passes too ({hotter})");
        let y = luminance.dot(got.as_dvec3());
        assert!((y - 1.0).abs() < 1e-3, "{t} K: luminance {y}");
        report.push(format!("{t} K {got} ({:.2} %)", 100.0 * err));
    }
    eprintln!("blackbody_rgb vs Planck × CIE 1931: {}", report.join("; "));
}

/// A Lambertian plane under a distant light with `enableColorTemperature` renders
/// `blackbody_rgb(T)`·E·ρ/π (to 10⁻⁴: the light is a delta), which is within 2 % of the
/// reference black body computed here; at 6500 K it is within 5 % of neutral (the Planckian
/// locus passes near D65), at 3000 K strongly warm. Negative control: the same light without its
/// temperature fails the 3000 K check.
#[test]
fn color_temperature_renders_the_black_body_colour() {
    let (rho, e) = (0.5f32, 2.0f32);
    let scale = rho * e / std::f32::consts::PI;
    let shot = |kelvin: Option<f32>| {
        let mut d = scenes::lambert_plane(rho, 0.0, 0.0, e, false);
        if let Animated::Static(em) = &mut d.lights[0].emission {
            em.color_temperature = kelvin;
        }
        mean_radiance(&film_at(&d, 0, &pt(4))) / scale
    };
    let mut report = Vec::new();
    for t in [3000.0f32, 6500.0] {
        let got = shot(Some(t));
        let bb = blackbody_rgb(t);
        assert!(
            (got - bb).abs().max_element() < 1e-4 * bb.max_element(),
            "{t} K: {got} vs {bb}"
        );
        let err = colour_error(got, reference_blackbody(t as f64));
        assert!(
            err < 0.02,
            "{t} K: {got} vs the reference {}",
            reference_blackbody(t as f64)
        );
        report.push(format!(
            "{t} K: {got} ({:.2} % from the reference)",
            100.0 * err
        ));
    }
    let neutral = shot(Some(6500.0));
    assert!(
        (neutral - Vec3::ONE).abs().max_element() < 0.05,
        "6500 K: {neutral}"
    );
    let warm = shot(Some(3000.0));
    assert!(warm.x > 6.0 * warm.z, "3000 K: {warm}");
    let white = shot(None);
    assert!(colour_error(white, reference_blackbody(3000.0)) > 0.02);
    eprintln!("colorTemperature rendered / (E·ρ/π): {}", report.join("; "));
}

// ---------------------------------------------------------------------------------------------
// 5. Normalized disk and sphere lights
