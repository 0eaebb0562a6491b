//! Every feature the README promises, rendered once against an expectation computed here,
//! independently of the renderer's own code: PointInstancer per-instance materials, deforming
//! meshes, 16-bit PNG and JPEG textures, `colorTemperature` (against Planck's law integrated over
//! the tabulated CIE 1931 observer), normalized disk and sphere lights (against their closed
//! forms), perceptual roughness (α = roughness²) and the metallic workflow's F0.
//!
//! The scenes are lit by delta lights wherever they can be, so that most estimates are exact
//! per sample and the tolerances are tight; each statistical check comes with a negative control
//! (the same check on a deliberately wrong variant fails), so a loose tolerance would show.

use std::f64::consts::PI;
use std::path::Path;

use glam::{DAffine3, DVec3, Vec2, Vec3};
use renderer::aov::Aov;
use renderer::film::Film;
use renderer::geometry::Rgb;
use renderer::integrator::{IntegratorKind, RenderSettings, render_frame, render_frame_with_aovs};
use renderer::light::blackbody::blackbody_rgb;
use renderer::material::{Lobes, Material, ShadingContext, TextureCache};
use renderer::scene::{
    Animated, CameraDesc, Input, InstancerDesc, Interpolation, LensDesc, LightShape, MaterialDesc,
    Primvar, Projection, PrototypeDesc, PrototypePart, SceneDesc, TextureDesc, TimeDesc, Wrap,
};
use renderer::scenes;
use renderer::scenes::transport::ggx;
use renderer::world::{FrameOptions, Scene};

use crate::util::settings;

// ---------------------------------------------------------------------------------------------
// Shared scene pieces

fn pt(spp: u32) -> RenderSettings {
    settings(IntegratorKind::Pt, spp, 1)
}

/// Renders frame `index` of `desc` (beauty and coverage).
fn film_at(desc: &SceneDesc, index: usize, s: &RenderSettings) -> Film {
    let scene = Scene::new(desc.clone());
    let frame = scene.frame(
        index,
        &FrameOptions {
            resolution: desc.render.resolution,
        },
    );
    render_frame(&frame, s, &|_, _| {}).film
}

/// A camera at `transform` (looking down its −Z) with the given lens and film back.
fn camera(
    transform: DAffine3,
    projection: Projection,
    focal: f32,
    aperture: [f32; 2],
) -> CameraDesc {
    CameraDesc {
        path: "/Camera".into(),
        transform: Animated::Static(transform),
        projection,
        lens: Animated::Static(LensDesc {
            focal_length_mm: focal,
            horizontal_aperture_mm: aperture[0],
            vertical_aperture_mm: aperture[1],
            horizontal_aperture_offset_mm: 0.0,
            vertical_aperture_offset_mm: 0.0,
            clipping_range_m: [0.001, 1e6],
            f_stop: 0.0,
            focus_distance_m: 1.0,
        }),
        shutter: [0.0, 0.0],
    }
}

/// A zero-angle distant light shining along −Z (onto cards facing +Z): irradiance `e` on them.
fn sun_along_minus_z(e: f32) -> renderer::scene::LightDesc {
    let shape = LightShape::Distant { angle: 0.0 };
    scenes::light("/Sun", shape, DAffine3::IDENTITY, e, false)
}

/// A card facing +Z: `x0..x1 × y0..y1` at depth `z`.
fn card(path: &str, x: [f32; 2], y: [f32; 2], z: f32) -> renderer::scene::MeshDesc {
    scenes::quad(
        path,
        [
            [x[0], y[0], z],
            [x[1], y[0], z],
            [x[1], y[1], z],
            [x[0], y[1], z],
        ],
    )
}

/// Raster position of camera-space point `p` for a camera at the origin looking down −Z with a
/// 36 × 36 mm back and a `focal` mm lens on a square image of `n` pixels.
fn raster(p: Vec3, focal: f32, n: u32) -> Vec2 {
    let k = focal / 18.0;
    let ndc = Vec2::new(p.x / -p.z, p.y / -p.z) * k;
    Vec2::new((ndc.x + 1.0) * 0.5, (1.0 - ndc.y) * 0.5) * n as f32
}

/// Coverage-weighted centroid (pixels, y down) and covered area (pixels²) of the pixels that
/// `keep` selects.
fn coverage(film: &Film, keep: impl Fn(usize) -> bool) -> (Vec2, f32) {
    let (mut sum, mut area) = (Vec2::ZERO, 0.0);
    for i in 0..film.counts.len() {
        let a = film.alpha(i);
        if a > 0.0 && keep(i) {
            let (x, y) = (i as u32 % film.width, i as u32 / film.width);
            sum += a * Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
            area += a;
        }
    }
    (sum / area, area)
}

// ---------------------------------------------------------------------------------------------
// 1. PointInstancer with per-instance materials

const CARD_FOCAL: f32 = 35.0;
const CARD_RES: u32 = 64;
const CARD_HALF: f32 = 0.3;

/// Three instances of one card prototype (whose part binds `part_material`) at `positions`,
/// each instance binding `instance_materials[i]`, under a sun of irradiance π: a Lambertian
/// surface then shows radiance ρ·E/π = ρ.
fn instancer_shot(
    materials: Vec<MaterialDesc>,
    positions: &[Vec3],
    instance_materials: Vec<Option<u32>>,
    part_material: Option<u32>,
) -> SceneDesc {
    let mut s = scenes::empty("<instancer materials>");
    s.materials = materials;
    s.meshes.push(card(
        "/World/Cards/Proto/Card",
        [-CARD_HALF, CARD_HALF],
        [-CARD_HALF, CARD_HALF],
        0.0,
    ));
    s.instancers.push(InstancerDesc {
        path: "/World/Cards".into(),
        prototypes: vec![PrototypeDesc {
            path: "/World/Cards/Proto".into(),
            parts: vec![PrototypePart {
                mesh: 0,
                transform: Animated::Static(DAffine3::IDENTITY),
                material: part_material,
                visible: Animated::Static(true),
            }],
        }],
        proto_indices: vec![0; positions.len()],
        transforms: Animated::Static(
            positions
                .iter()
                .map(|p| DAffine3::from_translation(p.as_dvec3()))
                .collect(),
        ),
        visible: Animated::Static(vec![true; positions.len()]),
        instance_paths: vec![],
        instance_materials,
    });
    s.lights.push(sun_along_minus_z(std::f32::consts::PI));
    s.camera = Some(scenes::camera(DVec3::ZERO, DVec3::NEG_Z, CARD_FOCAL));
    s.render.resolution = [CARD_RES; 2];
    s
}

/// Checks each instance of `expected` (position, colour): every covered pixel nearest to its
/// projected centre shows its colour (radiance over coverage, to 0.1 %), and those pixels cover
/// the projected card: centroid within 0.05 px, area within 1 %. Returns the measured (centroid,
/// area) per instance.
fn check_instances(film: &Film, expected: &[(Vec3, Rgb)]) -> Result<Vec<(Vec2, f32)>, String> {
    let centres: Vec<Vec2> = expected
        .iter()
        .map(|(p, _)| raster(*p, CARD_FOCAL, CARD_RES))
        .collect();
    let nearest = |i: usize| {
        let px = Vec2::new(
            (i as u32 % film.width) as f32,
            (i as u32 / film.width) as f32,
        );
        let d = |k: usize| (centres[k] - px - Vec2::splat(0.5)).length();
        (0..centres.len())
            .min_by(|&a, &b| d(a).total_cmp(&d(b)))
            .unwrap()
    };
    for i in 0..film.counts.len() {
        if film.alpha(i) > 0.0 {
            let (c, want) = (film.pixel(i) / film.alpha(i), expected[nearest(i)].1);
            if (c - want).abs().max_element() > 1e-3 * want.max_element() {
                return Err(format!(
                    "pixel {i} shows {c}, its instance's colour is {want}"
                ));
            }
        }
    }
    let px_per_m = CARD_FOCAL / 18.0 * CARD_RES as f32 / 2.0;
    let mut measured = Vec::new();
    for (k, (p, _)) in expected.iter().enumerate() {
        let (centroid, area) = coverage(film, |i| nearest(i) == k);
        let want_area = (2.0 * CARD_HALF * px_per_m / -p.z).powi(2);
        if (centroid - centres[k]).length() > 0.05 || (area - want_area).abs() > 0.01 * want_area {
            return Err(format!(
                "instance {k}: centroid {centroid} area {area}, expected {} and {want_area}",
                centres[k]
            ));
        }
        measured.push((centroid, area));
    }
    Ok(measured)
}

/// PointInstancer instances take the material bound on them (`instance_materials`) when the
/// prototype's part binds none: three cards of one prototype bound to red, green and blue
/// Lambertians show exactly ρ·E/π each (E = π), at their projected positions with their projected
/// areas. A part's own binding wins over the instances'. Negative control: the same check with
/// the materials permuted fails.
#[test]
fn point_instancer_instances_take_their_own_materials() {
    let rho = [
        Rgb::new(0.7, 0.07, 0.035),
        Rgb::new(0.05, 0.6, 0.1),
        Rgb::new(0.1, 0.2, 0.8),
    ];
    let materials: Vec<MaterialDesc> = ["/Looks/Red", "/Looks/Green", "/Looks/Blue", "/Looks/Grey"]
        .iter()
        .zip(rho.iter().copied().chain([Rgb::splat(0.5)]))
        .map(|(p, c)| scenes::lambert(p, c.to_array()))
        .collect();
    let positions = [
        Vec3::new(-0.9, -0.4, -4.0),
        Vec3::new(0.0, 0.3, -4.0),
        Vec3::new(0.9, -0.1, -4.0),
    ];
    let d = instancer_shot(
        materials.clone(),
        &positions,
        vec![Some(0), Some(1), Some(2)],
        None,
    );
    let scene = Scene::new(d.clone());
    let frame = scene.frame(
        0,
        &FrameOptions {
            resolution: d.render.resolution,
        },
    );
    let got: Vec<(&str, Option<u32>)> = frame
        .instances
        .iter()
        .map(|i| (i.path.as_str(), i.material))
        .collect();
    assert_eq!(
        got,
        [
            ("/World/Cards[0]", Some(0)),
            ("/World/Cards[1]", Some(1)),
            ("/World/Cards[2]", Some(2))
        ]
    );
    let film = render_frame(&frame, &pt(16), &|_, _| {}).film;
    let expected: Vec<(Vec3, Rgb)> = positions.iter().copied().zip(rho).collect();
    let measured = check_instances(&film, &expected).unwrap();
    eprintln!("instancer: (centroid, area) per instance {measured:?}");

    // Negative control: the red card is not where the green one is.
    let permuted = [
        (positions[0], rho[1]),
        (positions[1], rho[2]),
        (positions[2], rho[0]),
    ];
    assert!(check_instances(&film, &permuted).is_err());

    // A binding on the prototype's part is stronger than the instances'.
    let d = instancer_shot(
        materials,
        &positions,
        vec![Some(0), Some(1), Some(2)],
        Some(3),
    );
    let film = film_at(&d, 0, &pt(16));
    let grey: Vec<(Vec3, Rgb)> = positions.iter().map(|&p| (p, Rgb::splat(0.5))).collect();
    check_instances(&film, &grey).unwrap();
}

// ---------------------------------------------------------------------------------------------
// 2. Deforming meshes

/// A card at 3 m whose points are sampled at frames 1 and 2 (`frames`: each frame's x range),
/// or stored once (`frames[0]`) when `deforming` is false.
fn deforming_shot(frames: [[f32; 2]; 2], deforming: bool) -> SceneDesc {
    let mut s = scenes::empty("<deforming card>");
    s.time = TimeDesc::from_frames(vec![1.0, 2.0], 24.0);
    s.materials = vec![scenes::lambert("/Looks/Cloth", [0.5; 3])];
    let shapes: Vec<Vec<[f32; 3]>> = frames
        .iter()
        .map(|&x| {
            let Animated::Static(p) = card("/Cloth", x, [-0.4, 0.4], -3.0).points else {
                unreachable!("quads are static")
            };
            p
        })
        .collect();
    let mut mesh = card("/Cloth", frames[0], [-0.4, 0.4], -3.0);
    if deforming {
        mesh.points = Animated::Sampled(shapes);
    }
    s.meshes.push(mesh);
    s.objects.push(scenes::object("/Cloth", 0, Some(0)));
    s.lights.push(sun_along_minus_z(1.0));
    s.camera = Some(scenes::camera(DVec3::ZERO, DVec3::NEG_Z, CARD_FOCAL));
    s.render.resolution = [CARD_RES; 2];
    s
}

/// The coverage in `film` against the projection of a card spanning `x` (y ∈ [−0.4, 0.4], at
/// depth 3): centroid within 0.05 px, area within 1 %.
fn check_card(film: &Film, x: [f32; 2]) -> Result<(Vec2, f32), String> {
    let (centroid, area) = coverage(film, |_| true);
    let want = raster(
        Vec3::new(0.5 * (x[0] + x[1]), 0.0, -3.0),
        CARD_FOCAL,
        CARD_RES,
    );
    let px_per_m = CARD_FOCAL / 18.0 * CARD_RES as f32 / 2.0 / 3.0;
    let want_area = (x[1] - x[0]) * 0.8 * px_per_m * px_per_m;
    if (centroid - want).length() > 0.05 || (area - want_area).abs() > 0.01 * want_area {
        return Err(format!(
            "centroid {centroid} area {area}, expected {want} and {want_area}"
        ));
    }
    Ok((centroid, area))
}

/// A deforming mesh (`MeshDesc::points` sampled per frame) renders each frame's own shape: the
/// card is 1 m wide at frame 1 and 1.2 m wide, its centre 0.4 m to the right, at frame 2, so the
/// coverage centroid moves by 0.4 m · (35/18) · 32 px / 3 m = 8.30 px and the area grows by
/// 1.2×. Negative control: the same card with its points stored once fails frame 2's check.
#[test]
fn deforming_meshes_render_each_frames_shape() {
    let shapes = [[-0.5, 0.5], [-0.2, 1.0]];
    let d = deforming_shot(shapes, true);
    let (c1, a1) = check_card(&film_at(&d, 0, &pt(16)), shapes[0]).unwrap();
    let (c2, a2) = check_card(&film_at(&d, 1, &pt(16)), shapes[1]).unwrap();
    eprintln!(
        "deforming: centroid {c1} → {c2} (moved {} px), area {a1} → {a2} (×{})",
        c2.x - c1.x,
        a2 / a1
    );
    let rigid = deforming_shot(shapes, false);
    assert!(check_card(&film_at(&rigid, 1, &pt(16)), shapes[1]).is_err());
}

// ---------------------------------------------------------------------------------------------
// 3. 16-bit PNG and JPEG textures

/// The sRGB transfer function's inverse (IEC 61966-2-1).
fn srgb_decode(v: f64) -> f64 {
    if v <= 0.04045 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

fn texture(file: &Path, color_space: &str) -> TextureDesc {
    TextureDesc {
        file: file.to_string_lossy().into_owned(),
        channel: "rgb".into(),
        wrap_s: Wrap::Clamp,
        wrap_t: Wrap::Clamp,
        scale: [1.0; 4],
        bias: [0.0; 4],
        fallback: [1.0, 0.0, 1.0, 1.0],
        source_color_space: color_space.into(),
        st_primvar: "st".into(),
    }
}

/// A Lambertian card textured by `tex`, facing an orthographic camera whose `film_m`-metre film
/// it covers (st runs from 0 to 1 across the film), lit by a sun of irradiance `e`.
fn textured_card(tex: TextureDesc, e: f32, res: [u32; 2], film_m: [f32; 2]) -> SceneDesc {
    let mut s = scenes::empty("<textured card>");
    let mut m = scenes::lambert("/Looks/Textured", [1.0; 3]);
    m.diffuse_color = Input::Texture(tex);
    s.materials = vec![m];
    // 2 % larger than the film, so no camera ray grazes its edge; st runs 0..1 across the film.
    let (hx, hy) = (0.51 * film_m[0], 0.51 * film_m[1]);
    let mut mesh = card("/Card", [-hx, hx], [-hy, hy], -1.0);
    let st = |x: f32, y: f32| [x / film_m[0] + 0.5, y / film_m[1] + 0.5];
    mesh.st = Some(Primvar {
        interpolation: Interpolation::Vertex,
        values: Animated::Static(vec![st(-hx, -hy), st(hx, -hy), st(hx, hy), st(-hx, hy)]),
    });
    s.meshes.push(mesh);
    s.objects.push(scenes::object("/Card", 0, Some(0)));
    s.lights.push(sun_along_minus_z(e));
    s.camera = Some(camera(
        DAffine3::IDENTITY,
        Projection::Orthographic,
        50.0,
        [film_m[0] * 1000.0, film_m[1] * 1000.0],
    ));
    s.render.resolution = res;
    s
}

/// Mean rendered radiance over the image.
fn mean_radiance(film: &Film) -> Rgb {
    film.beauty().iter().copied().sum::<Rgb>() / film.counts.len() as f32
}

/// An 8-bit JPEG (quality 100, 4:4:4, a flat colour: JPEG's loss is a rounding) as
/// `diffuseColor` renders albedo·E/π with the texels decoded: the sRGB curve applied for
/// `sourceColorSpace = sRGB` and for `auto` (8-bit images are sRGB), the raw values for `raw`.
/// The texels are read back with `jpeg-decoder` and decoded here. Negative control: each render
/// fails the other colour space's expectation.
#[test]
fn jpeg_textures_render_their_decoded_colour() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("flat.jpg");
    let written = [200u8, 120, 60];
    let (w, h) = (16u16, 16u16);
    let data: Vec<u8> = (0..w as usize * h as usize).flat_map(|_| written).collect();
    let mut enc = jpeg_encoder::Encoder::new_file(&path, 100).unwrap();
    enc.set_sampling_factor(jpeg_encoder::SamplingFactor::R_4_4_4);
    enc.encode(&data, w, h, jpeg_encoder::ColorType::Rgb)
        .unwrap();

    // The texels as a JPEG reader sees them: within 1/255 of what was written.
    let file = std::io::BufReader::new(std::fs::File::open(&path).unwrap());
    let mut dec = jpeg_decoder::Decoder::new(file);
    let texels = dec.decode().unwrap();
    let mut mean = [0f64; 3];
    for px in texels.chunks_exact(3) {
        for c in 0..3 {
            assert!(
                px[c].abs_diff(written[c]) <= 1,
                "JPEG texel {px:?} vs {written:?}"
            );
            mean[c] += px[c] as f64 / 255.0 / (w as f64 * h as f64);
        }
    }
    let e = 2.0f32;
    let expect = |decode: bool| {
        let v = mean.map(|v| (if decode { srgb_decode(v) } else { v }) as f32);
        Rgb::from_array(v) * e / std::f32::consts::PI
    };
    let mut report = Vec::new();
    for (space, decode) in [("sRGB", true), ("auto", true), ("raw", false)] {
        let d = textured_card(texture(&path, space), e, [8, 8], [1.0, 1.0]);
        let got = mean_radiance(&film_at(&d, 0, &pt(4)));
        let ok = |want: Rgb| (got - want).abs().max_element() < 2e-3 * want.max_element();
        assert!(ok(expect(decode)), "{space}: {got} vs {}", expect(decode));
        assert!(
            !ok(expect(!decode)),
            "{space}: the wrong decoding passes too"
        );
        report.push(format!("{space} {got} (expected {})", expect(decode)));
    }
    eprintln!("jpeg: {}", report.join("; "));
}

/// Writes a 16-bit RGB PNG of one row.
fn write_png_rgb16(path: &Path, row: &[[u16; 3]]) {
    let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut enc = png::Encoder::new(file, row.len() as u32, 1);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Sixteen);
    let bytes: Vec<u8> = row.iter().flatten().flat_map(|v| v.to_be_bytes()).collect();
    enc.write_header()
        .unwrap()
        .write_image_data(&bytes)
        .unwrap();
}

const GRADIENT_TEXELS: usize = 8;
const GRADIENT_RES: [u32; 2] = [64, 8];

/// The gradient's texel `i`: steps of 1/1024, 1/2048 and 1/4096 (all finer than 1/255).
fn gradient(i: usize) -> [f64; 3] {
    let i = i as f64;
    [0.30 + i / 1024.0, 0.60 - i / 2048.0, 0.10 + i / 4096.0]
}

/// The expected radiance of column `c` (E = π, so radiance = albedo): the bilinear, clamped
/// interpolant of `texels` at the column's centre (the mean over a pixel of a function linear
/// across it).
fn gradient_column(texels: &[[f64; 3]], c: u32) -> [f64; 3] {
    let s = (c as f64 + 0.5) / GRADIENT_RES[0] as f64;
    let x = s * texels.len() as f64 - 0.5;
    let i0 = x.floor();
    let f = x - i0;
    let at = |i: f64| texels[(i.max(0.0) as usize).min(texels.len() - 1)];
    let (a, b) = (at(i0), at(i0 + 1.0));
    [0, 1, 2].map(|k| a[k] + (b[k] - a[k]) * f)
}

/// Largest difference between the rendered columns (mean over rows) and their expectation.
fn gradient_error(film: &Film, texels: &[[f64; 3]]) -> f64 {
    let [w, h] = GRADIENT_RES;
    let mut worst = 0f64;
    for c in 0..w {
        let got = (0..h)
            .map(|r| film.pixel((r * w + c) as usize))
            .sum::<Rgb>()
            / h as f32;
        let want = gradient_column(texels, c);
        for k in 0..3 {
            worst = worst.max((got[k] as f64 - want[k]).abs());
        }
    }
    worst
}

/// A 16-bit PNG keeps its 16 bits: an 8-texel gradient with steps of 1/1024, 1/2048 and 1/4096
/// per channel (finer than 8 bits can hold), read `raw` and rendered under E = π, matches its
/// bilinear interpolant column by column to 2·10⁻⁵, and the texel steps read back from the image
/// are the written ones; `auto` reads 16-bit images raw, `sRGB` decodes them. Negative control:
/// the same gradient written as an 8-bit PNG fails the same check.
#[test]
fn sixteen_bit_png_textures_keep_their_precision() {
    let dir = tempfile::tempdir().unwrap();
    let path16 = dir.path().join("gradient16.png");
    let quantize = |v: f64, max: f64| (v * max).round();
    let row16: Vec<[u16; 3]> = (0..GRADIENT_TEXELS)
        .map(|i| gradient(i).map(|v| quantize(v, 65535.0) as u16))
        .collect();
    write_png_rgb16(&path16, &row16);
    let texels16: Vec<[f64; 3]> = row16
        .iter()
        .map(|t| t.map(|v| v as f64 / 65535.0))
        .collect();
    let render = |path: &Path, space: &str| {
        film_at(
            &textured_card(
                texture(path, space),
                std::f32::consts::PI,
                GRADIENT_RES,
                [1.0, 0.125],
            ),
            0,
            &pt(16),
        )
    };

    let raw = render(&path16, "raw");
    let err = gradient_error(&raw, &texels16);
    assert!(err < 2e-5, "16-bit raw: off by {err}");
    // Texel centres lie between columns 8i + 3 and 8i + 4: their mean is the texel (interior
    // texels of a linear gradient); successive texels differ by the written steps.
    let [w, h] = GRADIENT_RES;
    let column = |c: u32| (0..h).map(|r| raw.pixel((r * w + c) as usize)).sum::<Rgb>() / h as f32;
    let centre = |i: u32| 0.5 * (column(8 * i + 3) + column(8 * i + 4));
    for i in 1..GRADIENT_TEXELS as u32 - 2 {
        let step = centre(i + 1) - centre(i);
        let want = Vec3::new(1.0 / 1024.0, -1.0 / 2048.0, 1.0 / 4096.0);
        assert!(
            (step - want).abs().max_element() < 2e-5,
            "step {i}: {step} vs {want}"
        );
    }
    eprintln!(
        "16-bit raw: worst column error {err:.2e}; steps {}",
        centre(2) - centre(1)
    );

    let auto = render(&path16, "auto");
    assert_eq!(auto.beauty(), raw.beauty(), "auto reads a 16-bit PNG raw");
    let srgb = render(&path16, "sRGB");
    let decoded: Vec<[f64; 3]> = texels16.iter().map(|t| t.map(srgb_decode)).collect();
    let err_srgb = gradient_error(&srgb, &decoded);
    assert!(err_srgb < 2e-5, "16-bit sRGB: off by {err_srgb}");

    // Negative control: 8 bits cannot hold the gradient.
    let path8 = dir.path().join("gradient8.png");
    let row8: Vec<u8> = (0..GRADIENT_TEXELS)
        .flat_map(|i| {
            let [r, g, b] = gradient(i).map(|v| quantize(v, 255.0) as u8);
            [r, g, b, 255]
        })
        .collect();
    renderer::material::texture::write_png_rgba8(&path8, GRADIENT_TEXELS as u32, 1, &row8).unwrap();
    let err8 = gradient_error(&render(&path8, "raw"), &texels16);
    eprintln!("8-bit raw against the 16-bit gradient: off by {err8:.2e}");
    assert!(err8 > 2e-5, "the 8-bit gradient passes the 16-bit check");
}

// ---------------------------------------------------------------------------------------------
// 4. colorTemperature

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

const LAMP_HEIGHT: f32 = 3.0;

/// A Lambertian plane (ρ = 0.5) at y = 0 under a light 3 m up, facing down, seen from 1 m
/// through a 1000 mm lens: a 3.6 cm patch around the light's axis, where the irradiance varies
/// by under 10⁻⁴. Returns the measured irradiance π·L/ρ.
fn irradiance_under(shape: LightShape, intensity: f32, normalize: bool) -> f32 {
    let mut s = scenes::empty("<plane under a light>");
    s.materials = vec![scenes::lambert("/Looks/Grey", [0.5; 3])];
    let r = 4.0;
    s.meshes.push(scenes::quad(
        "/Plane",
        [[-r, 0., r], [r, 0., r], [r, 0., -r], [-r, 0., -r]],
    ));
    s.objects.push(scenes::object("/Plane", 0, Some(0)));
    let m = DAffine3::from_translation(DVec3::new(0.0, LAMP_HEIGHT as f64, 0.0))
        * DAffine3::from_rotation_x(-std::f64::consts::FRAC_PI_2);
    s.lights
        .push(scenes::light("/Lamp", shape, m, intensity, normalize));
    s.camera = Some(scenes::camera(
        DVec3::new(0.0, 1.0, 0.001),
        DVec3::ZERO,
        1000.0,
    ));
    s.render.resolution = [8, 8];
    mean_radiance(&film_at(&s, 0, &pt(64))).x * std::f32::consts::PI / 0.5
}

/// With `normalize`, a light's radiance is intensity / area (README), so under a disk of radius
/// a at height h, on its axis, E = π·L·a²/(h² + a²) = I/(h² + a²), and under a sphere of radius r
/// at distance d, E = π·L·r²/d² = I/(4d²): the irradiance keeps (the sphere's exactly, the
/// disk's up to a²/h²) while the light grows from r = 0.1 to 0.4 (disk) and 0.05 to 0.3
/// (sphere), each within 0.5 % of its closed form. Without `normalize`, L = I and
/// the irradiance grows with the area as the same closed forms say. Negative controls: the disk
/// at a = 0.4 fails the point-source form I/h² (1.7 % off), and 2 % more intensity fails the
/// sphere's check.
#[test]
fn normalized_disk_and_sphere_lights_match_their_closed_forms() {
    let (i, h) = (10.0f32, LAMP_HEIGHT);
    let ok = |e: f32, want: f32| (e - want).abs() < 5e-3 * want;
    let mut report = Vec::new();
    for a in [0.1f32, 0.4] {
        let e = irradiance_under(LightShape::Disk { radius: a }, i, true);
        let want = i / (h * h + a * a);
        assert!(
            ok(e, want),
            "normalized disk a = {a}: E = {e}, expected {want}"
        );
        let raw = irradiance_under(LightShape::Disk { radius: a }, i, false);
        let want_raw = std::f32::consts::PI * i * a * a / (h * h + a * a);
        assert!(
            ok(raw, want_raw),
            "disk a = {a}: E = {raw}, expected {want_raw}"
        );
        report.push(format!(
            "disk a {a}: E {e} (closed form {want}), unnormalized {raw} ({want_raw})"
        ));
        if a == 0.4 {
            assert!(!ok(e, i / (h * h)), "the a²/h² term is not resolved");
        }
    }
    for r in [0.05f32, 0.3] {
        let shape = LightShape::Sphere {
            radius: r,
            treat_as_point: false,
        };
        let e = irradiance_under(shape.clone(), i, true);
        let want = i / (4.0 * h * h);
        assert!(
            ok(e, want),
            "normalized sphere r = {r}: E = {e}, expected {want}"
        );
        assert!(!ok(e, 1.02 * want), "sphere r = {r}: 2 % more passes too");
        let raw = irradiance_under(shape, i, false);
        let want_raw = std::f32::consts::PI * i * r * r / (h * h);
        assert!(
            ok(raw, want_raw),
            "sphere r = {r}: E = {raw}, expected {want_raw}"
        );
        report.push(format!(
            "sphere r {r}: E {e} (closed form {want}), unnormalized {raw} ({want_raw})"
        ));
    }
    eprintln!("lights: {}", report.join("; "));
}

// ---------------------------------------------------------------------------------------------
// 6. Roughness: α = roughness²

fn lobes_of(m: &MaterialDesc) -> Lobes {
    Material::new(m, &mut TextureCache::default()).lobes(&ShadingContext::default())
}

/// Perceptual roughness: a white metal (metallic 1, diffuseColor 1) evaluated at wo = wi = n is
/// F·D·G2/(4 cos² θ) with F = f0 = 1, G2 = 1 and D = 1/(π α²), so f_ss = 1/(4π α²) with
/// α = roughness²; Kulla–Conty's multiple-scattering lobe adds f_ms = (1 − E(1))²/(π(1 − E_avg))
/// (+0.01 % at roughness 0.3, +1.5 % at 0.5), with the albedos E integrated here. The BSDF
/// matches f_ss + f_ms within 0.2 %; α = roughness would be off by more than 50 %.
#[test]
fn roughness_maps_to_alpha_squared() {
    for r in [0.3f32, 0.5] {
        let lobes = lobes_of(&ggx("/Looks/Metal", [1.0; 3], r, 1.0));
        let (d, s) = lobes.eval_split_local(Vec3::Z, Vec3::Z);
        assert_eq!(d, Rgb::ZERO, "a metal has no diffuse base");
        let alpha = (r * r) as f64;
        let single = 1.0 / (4.0 * PI * alpha * alpha);
        let want = single + ggx_white_multiple(alpha)(1.0, 1.0);
        let rel = s.x as f64 / want - 1.0;
        eprintln!(
            "roughness {r}: f(n, n) = {} vs 1/(4π α²) = {single:.6} + f_ms = {want:.6} ({:+.3} %)",
            s.x,
            100.0 * rel
        );
        assert!(rel.abs() < 2e-3, "roughness {r}: {} vs {want}", s.x);
        let wrong = 1.0 / (4.0 * PI * (r * r) as f64);
        assert!((s.x as f64 / wrong - 1.0).abs() > 0.5);
    }
}

const HL_RES: [u32; 2] = [128, 2];
/// Film half-extents (tan of the half field of view) across and along the row.
const HL_HALF: [f64; 2] = [0.5, 0.5 / 64.0];
const HL_HEIGHT: f64 = 1.0;
/// The point light sits this far above the camera.
const HL_LIGHT_ABOVE: f64 = 0.01;

/// A plane of material `m` at y = 0 seen straight down from 1 m by a 128 × 2 camera whose row
/// spans tan θ ∈ [−0.5, 0.5], lit by a unit point light 1 cm above the camera: the highlight's
/// profile along the row is the BSDF's lobe around the normal.
fn highlight_shot(m: MaterialDesc) -> SceneDesc {
    let mut s = scenes::empty("<highlight>");
    s.materials = vec![m];
    let r = 5.0;
    s.meshes.push(scenes::quad(
        "/Plane",
        [[-r, 0., r], [r, 0., r], [r, 0., -r], [-r, 0., -r]],
    ));
    s.objects.push(scenes::object("/Plane", 0, Some(0)));
    let bulb = LightShape::Sphere {
        radius: 0.0,
        treat_as_point: true,
    };
    let at = DAffine3::from_translation(DVec3::new(0.0, HL_HEIGHT + HL_LIGHT_ABOVE, 0.0));
    s.lights.push(scenes::light("/Bulb", bulb, at, 1.0, false));
    let down = DAffine3::from_translation(DVec3::new(0.0, HL_HEIGHT, 0.0))
        * DAffine3::from_rotation_x(-std::f64::consts::FRAC_PI_2);
    let f = 36.0f32;
    let aperture = [2.0 * HL_HALF[0] as f32 * f, 2.0 * HL_HALF[1] as f32 * f];
    s.camera = Some(camera(down, Projection::Perspective, f, aperture));
    s.render.resolution = HL_RES;
    s
}

/// The single-scattering GGX reflection of a white metal (F = 1), written out: D(h) = α²/(π
/// ((n·h)²(α² − 1) + 1)²), height-correlated G2 = 1/(1 + Λ(wo) + Λ(wi)) with Λ = (√(1 + α² tan²θ)
/// − 1)/2, f = D·G2/(4 cos θo cos θi); n = +Y.
fn ggx_white(alpha: f64, wo: DVec3, wi: DVec3) -> f64 {
    let a2 = alpha * alpha;
    let h = (wo + wi).normalize();
    let d = a2 / (PI * (h.y * h.y * (a2 - 1.0) + 1.0).powi(2));
    let lambda = |w: DVec3| 0.5 * ((1.0 + a2 * (1.0 - w.y * w.y) / (w.y * w.y)).sqrt() - 1.0);
    d / (1.0 + lambda(wo) + lambda(wi)) / (4.0 * wo.y * wi.y)
}

/// GGX's directional albedo with F = 1 (what single scattering keeps) at `mu` = cos θo:
/// E = ∫ D(h) G2 (wo·h)/μo dω_h over the half-vectors that reflect above the surface, by a
/// midpoint rule in the coordinates where D(h) cos θh is uniform (tan² θh = α² u/(1 − u), φ),
/// 128 × 256 cells: accurate at any α.
fn ggx_white_albedo(alpha: f64, mu: f64) -> f64 {
    let (n, m) = (128, 256);
    let a2 = alpha * alpha;
    let lambda = |w: DVec3| 0.5 * ((1.0 + a2 * (1.0 - w.y * w.y) / (w.y * w.y)).sqrt() - 1.0);
    let wo = DVec3::new((1.0 - mu * mu).sqrt(), mu, 0.0);
    let mut sum = 0.0;
    for i in 0..n {
        let u = (i as f64 + 0.5) / n as f64;
        let cos = 1.0 / (1.0 + a2 * u / (1.0 - u)).sqrt();
        let sin = (1.0 - cos * cos).sqrt();
        for j in 0..m {
            let phi = 2.0 * PI * (j as f64 + 0.5) / m as f64;
            let h = DVec3::new(sin * phi.cos(), cos, sin * phi.sin());
            let wi = 2.0 * wo.dot(h) * h - wo;
            if wo.dot(h) > 0.0 && wi.y > 0.0 {
                sum += wo.dot(h) / (mu * cos) / (1.0 + lambda(wo) + lambda(wi));
            }
        }
    }
    sum / (n * m) as f64
}

/// Kulla and Conty's multiple-scattering lobe for F = 1 (the energy single scattering misses,
/// given back): f_ms(μo, μi) = (1 − E(μo))(1 − E(μi)) / (π (1 − E_avg)), E_avg = 2∫E(μ) μ dμ
/// (32 midpoints), with E interpolated between 9 nodes over μ ∈ [0.85, 1] (the highlight's range).
fn ggx_white_multiple(alpha: f64) -> impl Fn(f64, f64) -> f64 {
    let e_avg = (0..32)
        .map(|k| {
            let mu = (k as f64 + 0.5) / 32.0;
            2.0 * ggx_white_albedo(alpha, mu) * mu / 32.0
        })
        .sum::<f64>();
    let node = |k: usize| 0.85 + 0.15 * k as f64 / 8.0;
    let table: Vec<f64> = (0..=8).map(|k| ggx_white_albedo(alpha, node(k))).collect();
    let e = move |mu: f64| {
        let x = ((mu - 0.85) / 0.15 * 8.0).clamp(0.0, 8.0);
        let k = (x as usize).min(7);
        table[k] + (table[k + 1] - table[k]) * (x - k as f64)
    };
    move |mu_o, mu_i| (1.0 - e(mu_o)) * (1.0 - e(mu_i)) / (PI * (1.0 - e_avg))
}

/// The expected profile of [`highlight_shot`] for a white metal of GGX width `alpha`: each
/// pixel's radiance (f_ss + f_ms)·I·cos θi/r² averaged over its footprint (16 × 4 points), then
/// over the two rows.
fn highlight_prediction(alpha: f64) -> Vec<f64> {
    let [w, h] = HL_RES;
    let camera = DVec3::new(0.0, HL_HEIGHT, 0.0);
    let light = DVec3::new(0.0, HL_HEIGHT + HL_LIGHT_ABOVE, 0.0);
    let multiple = ggx_white_multiple(alpha);
    let (nx, ny) = (16, 4);
    (0..w)
        .map(|c| {
            let mut sum = 0.0;
            for r in 0..h {
                for (i, j) in (0..nx).flat_map(|i| (0..ny).map(move |j| (i, j))) {
                    let x = c as f64 + (i as f64 + 0.5) / nx as f64;
                    let y = r as f64 + (j as f64 + 0.5) / ny as f64;
                    let tx = (2.0 * x / w as f64 - 1.0) * HL_HALF[0];
                    let ty = (1.0 - 2.0 * y / h as f64) * HL_HALF[1];
                    // The camera's −Z is world −Y, its +Y world −Z.
                    let p = DVec3::new(tx * HL_HEIGHT, 0.0, -ty * HL_HEIGHT);
                    let (wo, to_light) = ((camera - p).normalize(), light - p);
                    let wi = to_light.normalize();
                    let f = ggx_white(alpha, wo, wi) + multiple(wo.y, wi.y);
                    sum += f * wi.y / to_light.length_squared();
                }
            }
            sum / (h * nx * ny) as f64
        })
        .collect()
}

/// Half-width at half maximum (in tan θ; `None` when wider than the image) and peak of a row
/// profile, folded about its centre.
fn half_width(profile: &[f64]) -> (Option<f64>, f64) {
    let n = profile.len() / 2;
    let q: Vec<f64> = (0..n)
        .map(|k| 0.5 * (profile[n + k] + profile[n - 1 - k]))
        .collect();
    let t = |k: f64| (k + 0.5) / n as f64 * HL_HALF[0];
    let half = 0.5 * q[0];
    let width = q.iter().position(|&v| v < half).map(|k| {
        let f = (q[k - 1] - half) / (q[k - 1] - q[k]);
        t(k as f64 - 1.0 + f)
    });
    (width, q[0])
}

/// The rendered highlight of a white metal under a point light narrows as α = roughness²: its
/// half-width at half maximum along the row and its peak match, within 1 %, the prediction
/// computed here from GGX with α = roughness² (single scattering plus Kulla–Conty's
/// multiple-scattering lobe, from albedos integrated here), and miss α = roughness by more than
/// 20 % (peak 50 %). From roughness 0.3 to 0.6 the width grows 4.5× (the small-angle limit is
/// (0.6/0.3)² = 4; α = roughness would give 2).
#[test]
fn rendered_highlights_narrow_as_alpha_is_roughness_squared() {
    let [w, h] = HL_RES;
    let mut widths = Vec::new();
    for r in [0.3f64, 0.6] {
        let film = film_at(
            &highlight_shot(ggx("/Looks/Metal", [1.0; 3], r as f32, 1.0)),
            0,
            &pt(64),
        );
        let profile: Vec<f64> = (0..w)
            .map(|c| {
                (0..h)
                    .map(|y| film.pixel((y * w + c) as usize).x as f64)
                    .sum::<f64>()
                    / h as f64
            })
            .collect();
        let (width, peak) = half_width(&profile);
        let (want_w, want_peak) = half_width(&highlight_prediction(r * r));
        let (wrong_w, wrong_peak) = half_width(&highlight_prediction(r));
        eprintln!(
            "roughness {r}: half-width {width:.4?} (α = r²: {want_w:.4?}, α = r: {wrong_w:.4?}), \
             peak {peak:.4} (α = r²: {want_peak:.4}, α = r: {wrong_peak:.4})"
        );
        let (width, want_w) = (width.unwrap(), want_w.unwrap());
        assert!(
            (width / want_w - 1.0).abs() < 0.01,
            "roughness {r}: width {width} vs {want_w}"
        );
        assert!(
            (peak / want_peak - 1.0).abs() < 0.01,
            "roughness {r}: peak {peak} vs {want_peak}"
        );
        // α = roughness: a highlight far wider (wider than the image at 0.6) and dimmer.
        assert!(wrong_w.is_none_or(|w| (width / w - 1.0).abs() > 0.2));
        assert!((peak / wrong_peak - 1.0).abs() > 0.5);
        widths.push(width);
    }
    eprintln!(
        "highlight width ratio 0.6 / 0.3: {:.2}",
        widths[1] / widths[0]
    );
}

// ---------------------------------------------------------------------------------------------
// 7. Metallic F0

/// The metallic workflow's specular colour is lerp(((ior − 1)/(ior + 1))², diffuseColor,
/// metallic): the lobes' f0 is exactly that, and the specular part of the BSDF at normal
/// incidence (where Schlick's F is f0) scales with it: metallic 1 over metallic 0 (ior 1.5,
/// F0 = 0.04) is diffuseColor / 0.04 per channel, ior 2.0 over ior 1.5 is (1/9)/0.04, within
/// 1 % (roughness 0.3, where the multiple-scattering lobe, not proportional to F0, is faint).
#[test]
fn metallic_f0_is_the_lerp_of_dielectric_f0_and_base_colour() {
    let colour = Rgb::new(0.9, 0.5, 0.2);
    let material = |metallic: f32, ior: f32| {
        let mut m = ggx("/Looks/M", colour.to_array(), 0.3, metallic);
        m.ior = ior;
        lobes_of(&m)
    };
    let close = |a: Rgb, b: Rgb, tol: f32| (a - b).abs().max_element() <= tol * b.max_element();
    let (metal, d15, d20, half) = (
        material(1.0, 1.5),
        material(0.0, 1.5),
        material(0.0, 2.0),
        material(0.5, 1.5),
    );
    assert!(close(metal.f0, colour, 1e-6), "{}", metal.f0);
    assert!(close(d15.f0, Rgb::splat(0.04), 1e-5), "{}", d15.f0);
    assert!(close(d20.f0, Rgb::splat(1.0 / 9.0), 1e-5), "{}", d20.f0);
    assert!(
        close(half.f0, 0.5 * (Rgb::splat(0.04) + colour), 1e-5),
        "{}",
        half.f0
    );
    let spec = |l: &Lobes| l.eval_split_local(Vec3::Z, Vec3::Z).1;
    let metal_ratio = spec(&metal) / spec(&d15);
    let ior_ratio = spec(&d20) / spec(&d15);
    eprintln!(
        "F0 at normal incidence: metal / ior 1.5 = {metal_ratio}, ior 2 / ior 1.5 = {ior_ratio}"
    );
    assert!(close(metal_ratio, colour / 0.04, 0.01), "{metal_ratio}");
    assert!(
        close(ior_ratio, Rgb::splat(1.0 / 9.0 / 0.04), 0.01),
        "{ior_ratio}"
    );
}

/// The same F0 ratios rendered: the `specular_direct` AOV of the highlight's centre (16 × 2
/// pixels) of a plane under a point light next to the camera, metallic 1 over metallic 0
/// (ior 1.5), is diffuseColor / 0.04 per channel within 2 %, and ior 2.0 over ior 1.5 is
/// (1/9)/0.04. Negative control: ratios 5 % off fail the same check.
#[test]
fn rendered_specular_scales_with_the_metallic_f0() {
    let colour = Rgb::new(0.9, 0.5, 0.2);
    let centre = |metallic: f32, ior: f32| {
        let mut m = ggx("/Looks/M", colour.to_array(), 0.3, metallic);
        m.ior = ior;
        let d = highlight_shot(m);
        let scene = Scene::new(d.clone());
        let frame = scene.frame(0, &FrameOptions { resolution: HL_RES });
        let img = render_frame_with_aovs(&frame, None, &pt(64), &[Aov::SpecularDirect], &|_, _| {});
        let [w, h] = HL_RES;
        (0..h)
            .flat_map(|y| (w / 2 - 8..w / 2 + 8).map(move |x| (y * w + x) as usize))
            .map(|i| Rgb::from_array(img.aovs.pixel(0, i)))
            .sum::<Rgb>()
    };
    let (metal, d15, d20) = (centre(1.0, 1.5), centre(0.0, 1.5), centre(0.0, 2.0));
    let ok = |a: Rgb, b: Rgb| (a / b - Rgb::ONE).abs().max_element() < 0.02;
    let (metal_ratio, ior_ratio) = (metal / d15, d20 / d15);
    eprintln!(
        "rendered specular_direct: metal / ior 1.5 = {metal_ratio}, ior 2 / ior 1.5 = {ior_ratio}"
    );
    assert!(ok(metal_ratio, colour / 0.04), "{metal_ratio}");
    assert!(ok(ior_ratio, Rgb::splat(1.0 / 9.0 / 0.04)), "{ior_ratio}");
    assert!(
        !ok(metal_ratio, 1.05 * colour / 0.04) && !ok(ior_ratio, Rgb::splat(1.05 / 9.0 / 0.04))
    );
}
