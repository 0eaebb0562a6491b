//! Image textures: 8- and 16-bit PNG through `png`, JPEG through `jpeg-decoder`, OpenEXR through
//! `exr`, sampled bilinearly with UsdUVTexture's wrap modes.
//!
//! [`Texture::load`] reads a file; [`Texture::decode`] takes the image's bytes, for images that
//! are not files of their own (a texture inside a `.usdz` package, read by the bridge through
//! USD's asset resolver). Both go through the same decoder, which tells the format by the
//! file's signature (by the name's extension when the signature is unknown).

use std::io::Cursor;

use glam::{Vec2, Vec4};

use crate::scene::Wrap;

/// An RGBA float image, linear unless loaded raw.
#[derive(Debug)]
pub struct Texture {
    width: usize,
    height: usize,
    texels: Vec<Vec4>,
}

/// Why a texture could not be read.
#[derive(Debug, thiserror::Error)]
#[error("texture {path}: {reason}")]
pub struct TextureError {
    pub path: String,
    pub reason: String,
}

/// The image formats Reel decodes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Format {
    Png,
    Jpeg,
    Exr,
}

impl Format {
    /// The format of `bytes` by its signature, else by the extension of `name` (for a packaged
    /// image, `char.usdz[0/albedo.jpg]`, the packaged file's extension).
    fn of(bytes: &[u8], name: &str) -> Option<Self> {
        if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
            return Some(Format::Png);
        }
        if bytes.starts_with(&[0xFF, 0xD8, 0xFF]) {
            return Some(Format::Jpeg);
        }
        if bytes.starts_with(&[0x76, 0x2F, 0x31, 0x01]) {
            return Some(Format::Exr);
        }
        let name = name.trim_end_matches(']').to_ascii_lowercase();
        let ext = name.rsplit('.').next().unwrap_or("");
        match ext {
            "png" => Some(Format::Png),
            "jpg" | "jpeg" => Some(Format::Jpeg),
            "exr" => Some(Format::Exr),
            _ => None,
        }
    }
}

/// Decodes a PNG or JPEG into values in [0, 1]: (width, height, channels, 8-bit?, values).
fn decode_8_or_16(
    bytes: &[u8],
    format: Format,
) -> Result<(usize, usize, usize, bool, Vec<f32>), String> {
    if format == Format::Jpeg {
        let mut d = jpeg_decoder::Decoder::new(Cursor::new(bytes));
        let bytes = d.decode().map_err(|e| e.to_string())?;
        let info = d.info().ok_or("no image in the JPEG")?;
        let (w, h) = (info.width as usize, info.height as usize);
        return match info.pixel_format {
            jpeg_decoder::PixelFormat::L8 => Ok((
                w,
                h,
                1,
                true,
                bytes.iter().map(|&b| b as f32 / 255.0).collect(),
            )),
            jpeg_decoder::PixelFormat::L16 => Ok((
                w,
                h,
                1,
                false,
                bytes
                    .chunks_exact(2)
                    .map(|c| u16::from_be_bytes([c[0], c[1]]) as f32 / 65535.0)
                    .collect(),
            )),
            jpeg_decoder::PixelFormat::RGB24 => Ok((
                w,
                h,
                3,
                true,
                bytes.iter().map(|&b| b as f32 / 255.0).collect(),
            )),
            jpeg_decoder::PixelFormat::CMYK32 => Err("CMYK JPEGs are not supported".into()),
        };
    }
    let mut decoder = png::Decoder::new(Cursor::new(bytes));
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder.read_info().map_err(|e| e.to_string())?;
    let mut buf = vec![0; reader.output_buffer_size().ok_or("PNG too large")?];
    let info = reader.next_frame(&mut buf).map_err(|e| e.to_string())?;
    let channels = match info.color_type {
        png::ColorType::Grayscale => 1,
        png::ColorType::GrayscaleAlpha => 2,
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        png::ColorType::Indexed => return Err("indexed PNG was not expanded".into()),
    };
    let (w, h) = (info.width as usize, info.height as usize);
    let bytes = &buf[..info.line_size * h];
    let values: Vec<f32> = match info.bit_depth {
        png::BitDepth::Sixteen => bytes
            .chunks_exact(2)
            .map(|c| u16::from_be_bytes([c[0], c[1]]) as f32 / 65535.0)
            .collect(),
        _ => bytes.iter().map(|&b| b as f32 / 255.0).collect(),
    };
    let eight = info.bit_depth != png::BitDepth::Sixteen;
    Ok((w, h, channels, eight, values))
}

/// Writes an 8-bit RGBA PNG (row 0 at the top), for tests and generated textures.
pub fn write_png_rgba8(
    path: &std::path::Path,
    width: u32,
    height: u32,
    rgba: &[u8],
) -> Result<(), String> {
    let file = std::fs::File::create(path).map_err(|e| e.to_string())?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), width, height);
    enc.set_color(png::ColorType::Rgba);
    enc.set_depth(png::BitDepth::Eight);
    let mut w = enc.write_header().map_err(|e| e.to_string())?;
    w.write_image_data(rgba).map_err(|e| e.to_string())
}

fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

impl Texture {
    /// Loads the image file `path`. `color_space` is UsdUVTexture's `sourceColorSpace`: `sRGB`
    /// decodes the colour channels, `raw` keeps the values, `auto` decodes 8-bit images only.
    pub fn load(path: &str, color_space: &str) -> Result<Self, TextureError> {
        let bytes = std::fs::read(path).map_err(|e| TextureError {
            path: path.to_string(),
            reason: e.to_string(),
        })?;
        Self::decode(&bytes, path, color_space)
    }

    /// Decodes an image from its bytes (PNG, JPEG or OpenEXR, told by its signature); `name`
    /// (its resolved path) names it in errors and gives the format when the signature does not.
    /// `color_space` as for [`Texture::load`].
    pub fn decode(bytes: &[u8], name: &str, color_space: &str) -> Result<Self, TextureError> {
        let err = |reason: String| TextureError {
            path: name.to_string(),
            reason,
        };
        let format = Format::of(bytes, name)
            .ok_or_else(|| err("not a PNG, JPEG or OpenEXR image".into()))?;
        if format == Format::Exr {
            return Self::decode_exr(bytes).map_err(|e| err(e.to_string()));
        }
        let (width, height, channels, eight_bit, values) =
            decode_8_or_16(bytes, format).map_err(err)?;
        let decode = match color_space {
            "sRGB" => true,
            "raw" => false,
            _ => eight_bit,
        };
        let texels = values
            .chunks_exact(channels)
            .map(|c| {
                // Grey, grey + alpha, RGB or RGBA.
                let (rgb, a) = match channels {
                    1 => ([c[0]; 3], 1.0),
                    2 => ([c[0]; 3], c[1]),
                    3 => ([c[0], c[1], c[2]], 1.0),
                    _ => ([c[0], c[1], c[2]], c[3]),
                };
                let rgb = if decode { rgb.map(srgb_to_linear) } else { rgb };
                Vec4::new(rgb[0], rgb[1], rgb[2], a)
            })
            .collect();
        Ok(Self {
            width,
            height,
            texels,
        })
    }

    fn decode_exr(bytes: &[u8]) -> Result<Self, exr::error::Error> {
        use exr::prelude::*;
        let image = read()
            .no_deep_data()
            .largest_resolution_level()
            .rgba_channels(
                |res, _| {
                    (
                        res.width(),
                        res.height(),
                        vec![Vec4::ZERO; res.width() * res.height()],
                    )
                },
                |(w, _, px), pos, (r, g, b, a): (f32, f32, f32, f32)| {
                    px[pos.y() * *w + pos.x()] = Vec4::new(r, g, b, a);
                },
            )
            .first_valid_layer()
            .all_attributes()
            .from_buffered(Cursor::new(bytes))?;
        let (width, height, texels) = image.layer_data.channel_data.pixels;
        Ok(Self {
            width,
            height,
            texels,
        })
    }

    /// A texture from texels (row 0 at the top), for tests and generated images.
    pub fn from_texels(width: usize, height: usize, texels: Vec<Vec4>) -> Self {
        assert_eq!(texels.len(), width * height);
        Self {
            width,
            height,
            texels,
        }
    }

    fn texel(&self, x: i64, y: i64, wrap: (Wrap, Wrap)) -> Vec4 {
        let fix = |i: i64, n: usize, w: Wrap| -> Option<usize> {
            let n = n as i64;
            match w {
                Wrap::Black => (0..n).contains(&i).then_some(i as usize),
                Wrap::Clamp => Some(i.clamp(0, n - 1) as usize),
                Wrap::Repeat => Some(i.rem_euclid(n) as usize),
                Wrap::Mirror => {
                    let p = i.rem_euclid(2 * n);
                    Some(if p < n { p } else { 2 * n - 1 - p } as usize)
                }
            }
        };
        match (fix(x, self.width, wrap.0), fix(y, self.height, wrap.1)) {
            (Some(x), Some(y)) => self.texels[y * self.width + x],
            _ => Vec4::ZERO,
        }
    }

    /// Bilinear lookup at texture coordinate `st` (USD: t = 0 is the bottom row).
    pub fn sample(&self, st: Vec2, wrap_s: Wrap, wrap_t: Wrap) -> Vec4 {
        if self.texels.is_empty() || !st.is_finite() {
            return Vec4::ZERO;
        }
        let x = st.x * self.width as f32 - 0.5;
        let y = (1.0 - st.y) * self.height as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let w = (wrap_s, wrap_t);
        let a = self.texel(x0, y0, w).lerp(self.texel(x0 + 1, y0, w), fx);
        let b = self
            .texel(x0, y0 + 1, w)
            .lerp(self.texel(x0 + 1, y0 + 1, w), fx);
        a.lerp(b, fy)
    }

    /// Mean of all texels (for light power estimates).
    pub fn mean(&self) -> Vec4 {
        if self.texels.is_empty() {
            return Vec4::ZERO;
        }
        self.texels.iter().copied().sum::<Vec4>() / self.texels.len() as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_and_wrap_modes() {
        // 2x1: left black, right white.
        let t = Texture::from_texels(2, 1, vec![Vec4::ZERO, Vec4::ONE]);
        let mid = t.sample(Vec2::new(0.5, 0.5), Wrap::Clamp, Wrap::Clamp);
        assert!((mid.x - 0.5).abs() < 1e-6);
        assert_eq!(
            t.sample(Vec2::new(0.25, 0.5), Wrap::Clamp, Wrap::Clamp).x,
            0.0
        );
        // Repeat: s = 1.25 is s = 0.25.
        assert_eq!(
            t.sample(Vec2::new(1.25, 0.5), Wrap::Repeat, Wrap::Clamp),
            t.sample(Vec2::new(0.25, 0.5), Wrap::Repeat, Wrap::Clamp)
        );
        // Black outside.
        assert_eq!(
            t.sample(Vec2::new(-1.0, 0.5), Wrap::Black, Wrap::Clamp),
            Vec4::ZERO
        );
        // Mirror: s = -0.25 mirrors to s = 0.25.
        assert_eq!(
            t.sample(Vec2::new(-0.25, 0.5), Wrap::Mirror, Wrap::Clamp),
            t.sample(Vec2::new(0.25, 0.5), Wrap::Mirror, Wrap::Clamp)
        );
    }

    #[test]
    fn png_round_trip_decodes_srgb() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.png");
        write_png_rgba8(&p, 1, 1, &[188, 188, 188, 255]).unwrap();
        let srgb = Texture::load(p.to_str().unwrap(), "auto").unwrap();
        let raw = Texture::load(p.to_str().unwrap(), "raw").unwrap();
        assert!((srgb.mean().x - 0.5).abs() < 0.01, "{}", srgb.mean().x);
        assert!((raw.mean().x - 188.0 / 255.0).abs() < 1e-6);
        assert!(Texture::load("/nonexistent.png", "auto").is_err());
    }

    #[test]
    fn decodes_from_bytes_as_from_files() {
        // A PNG named as a packaged image: the bytes decode like the file does.
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.png");
        write_png_rgba8(&p, 2, 1, &[200, 80, 30, 255, 10, 20, 30, 128]).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        let from_file = Texture::load(p.to_str().unwrap(), "auto").unwrap();
        let from_bytes = Texture::decode(&bytes, "/shots/char.usdz[0/albedo.png]", "auto").unwrap();
        assert_eq!(from_file.texels, from_bytes.texels);
        assert_eq!((from_bytes.width, from_bytes.height), (2, 1));

        // A JPEG whose name says nothing: told by its signature.
        let mut jpeg = Vec::new();
        let mut enc = jpeg_encoder::Encoder::new(&mut jpeg, 100);
        enc.set_sampling_factor(jpeg_encoder::SamplingFactor::R_4_4_4);
        enc.encode(
            &[200, 80, 30].repeat(64),
            8,
            8,
            jpeg_encoder::ColorType::Rgb,
        )
        .unwrap();
        let t = Texture::decode(&jpeg, "asset://char/albedo", "raw").unwrap();
        let m = t.mean();
        for (got, want) in [m.x, m.y, m.z].into_iter().zip([200.0, 80.0, 30.0]) {
            assert!((got * 255.0 - want).abs() <= 2.0, "{m}");
        }

        // An OpenEXR from bytes.
        let exr_path = dir.path().join("t.exr");
        exr::prelude::write_rgba_file(&exr_path, 2, 2, |x, y| (x as f32, y as f32, 0.5f32, 1.0f32))
            .unwrap();
        let t = Texture::decode(
            &std::fs::read(&exr_path).unwrap(),
            "pkg.usdz[t.exr]",
            "auto",
        )
        .unwrap();
        assert_eq!(t.mean(), Vec4::new(0.5, 0.5, 0.5, 1.0));

        // Neither a known signature nor a known extension: an error naming the image.
        let e = Texture::decode(b"GIF89a", "pkg.usdz[t.gif]", "auto").unwrap_err();
        assert!(e.to_string().contains("pkg.usdz[t.gif]"), "{e}");
    }
}
