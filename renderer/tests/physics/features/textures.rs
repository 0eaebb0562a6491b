//! 16-bit PNG and JPEG textures, decoded and rendered.

use super::*;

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
