//! Multi-layer OpenEXR output through the `exr` crate.
//!
//! One file per frame: the beauty as `R, G, B, A` (half, linear Rec.709, alpha = coverage), then
//! each AOV with the channel names compositors expect — `<aov>.R/G/B` for colours (half by
//! default), `N.X/Y/Z`, `P.X/Y/Z`, `motion.X/Y` and single `Z`, `primId`, `materialId` channels
//! (float), and Cryptomatte layers `CryptoObject00.R/G/B/A` … with their `cryptomatte/<key>/*`
//! metadata. Display and data windows are the image; the header carries `worldToCamera`,
//! `worldToNDC`, `framesPerSecond`, linear Rec.709 `chromaticities`, the frame and the render
//! settings. Files are written atomically through [`crate::fs::write_atomic`] (a unique
//! temporary name in the same folder, synced, then renamed).

use std::path::{Path, PathBuf};

use exr::prelude::*;

use crate::aov::{AovKind, CRYPTOMATTE_RANKS, cryptomatte};
use crate::film::AovFilm;
use crate::film::Film;

/// Why a frame could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ExrError {
    #[error("writing {path}: {source}")]
    Write {
        path: PathBuf,
        source: exr::error::Error,
    },
    #[error("writing {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// EXR compression choices.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ExrCompression {
    #[default]
    Zip,
    Piz,
    None,
}

/// What goes into a frame's header besides the pixels.
#[derive(Clone, Debug, Default)]
pub struct FrameMeta {
    pub frame: f64,
    pub fps: f64,
    /// World to camera and world to normalized device coordinates, in OpenEXR's (Imath's)
    /// row-vector layout.
    pub world_to_camera: Option<[f32; 16]>,
    pub world_to_ndc: Option<[f32; 16]>,
    pub compression: ExrCompression,
    /// Colour channels (beauty and colour AOVs) as 32-bit floats instead of half.
    pub float_color: bool,
    /// Cryptomatte ranks per pixel (0: the default, [`CRYPTOMATTE_RANKS`]).
    pub crypto_ranks: usize,
    /// Render settings, written as `reel/<key>` string attributes.
    pub settings: Vec<(String, String)>,
}

fn clean(v: f32) -> f32 {
    if v.is_finite() { v } else { 0.0 }
}

/// Writes the beauty of `film` alone (no AOVs) with the default header.
pub fn write_beauty(
    path: &Path,
    film: &Film,
    frame: f64,
    fps: f64,
) -> std::result::Result<(), ExrError> {
    let meta = FrameMeta {
        frame,
        fps,
        ..FrameMeta::default()
    };
    write_frame(path, film, None, &meta)
}

/// Writes a frame: the beauty of `film` and the layers of `aovs`.
pub fn write_frame(
    path: &Path,
    film: &Film,
    aovs: Option<&AovFilm>,
    meta: &FrameMeta,
) -> std::result::Result<(), ExrError> {
    let (w, h) = (film.width as usize, film.height as usize);
    let n = w * h;
    let half = |f: &dyn Fn(usize) -> f32| {
        FlatSamples::F16((0..n).map(|i| f16::from_f32(clean(f(i)))).collect())
    };
    let float = |f: &dyn Fn(usize) -> f32| FlatSamples::F32((0..n).map(f).collect());
    let beauty: Vec<glam::Vec3> = film.beauty();
    let mut crypto_attrs: Vec<(String, String)> = Vec::new();
    let color = |f: &dyn Fn(usize) -> f32| {
        if meta.float_color {
            float(&|i| clean(f(i)))
        } else {
            half(f)
        }
    };
    let mut channels: Vec<AnyChannel<FlatSamples>> = vec![
        AnyChannel::new("R", color(&|i| beauty[i].x.max(0.0))),
        AnyChannel::new("G", color(&|i| beauty[i].y.max(0.0))),
        AnyChannel::new("B", color(&|i| beauty[i].z.max(0.0))),
        AnyChannel::new("A", color(&|i| film.alpha(i))),
    ];
    if let Some(a) = aovs {
        for (k, aov) in a.aovs.iter().enumerate() {
            let name = aov.name();
            let get = |c: usize| move |i: usize| a.pixel(k, i)[c];
            match aov.kind() {
                AovKind::Color => {
                    for (c, suffix) in ["R", "G", "B"].into_iter().enumerate() {
                        let samples = if meta.float_color {
                            float(&|i| clean(get(c)(i)))
                        } else {
                            half(&get(c))
                        };
                        channels.push(AnyChannel::new(
                            format!("{name}.{suffix}").as_str(),
                            samples,
                        ));
                    }
                }
                AovKind::Vector => {
                    for (c, suffix) in ["X", "Y", "Z"].into_iter().enumerate() {
                        channels.push(AnyChannel::new(
                            format!("{name}.{suffix}").as_str(),
                            float(&|i| clean(get(c)(i))),
                        ));
                    }
                }
                AovKind::Vector2 => {
                    for (c, suffix) in ["X", "Y"].into_iter().enumerate() {
                        channels.push(AnyChannel::new(
                            format!("{name}.{suffix}").as_str(),
                            float(&|i| clean(get(c)(i))),
                        ));
                    }
                }
                // Depth keeps ∞ for the background (as renderers write it); ids keep −1.
                AovKind::Scalar => channels.push(AnyChannel::new(name, float(&get(0)))),
                AovKind::Crypto => {
                    let cov = &a.coverage[k];
                    let ranks = if meta.crypto_ranks == 0 {
                        CRYPTOMATTE_RANKS
                    } else {
                        meta.crypto_ranks
                    };
                    let ranked: Vec<Vec<(f32, f32)>> =
                        (0..n).map(|i| cov.ranked(i, a.counts[i], ranks)).collect();
                    for layer in 0..ranks.div_ceil(2) {
                        for (c, suffix) in ["R", "G", "B", "A"].into_iter().enumerate() {
                            let rank = 2 * layer + c / 2;
                            let samples =
                                FlatSamples::F32(
                                    ranked
                                        .iter()
                                        .map(|r| {
                                            r.get(rank).map_or(0.0, |&(id, cv)| {
                                                if c % 2 == 0 { id } else { cv }
                                            })
                                        })
                                        .collect(),
                                );
                            channels.push(AnyChannel::new(
                                format!("{name}{layer:02}.{suffix}").as_str(),
                                samples,
                            ));
                        }
                    }
                    let key = cryptomatte::layer_key(name);
                    let manifest = cryptomatte::manifest(a.names[k].iter().map(String::as_str));
                    for (field, value) in [
                        ("name", name.to_string()),
                        ("hash", "MurmurHash3_32".to_string()),
                        ("conversion", "uint32_to_float32".to_string()),
                        ("manifest", manifest),
                    ] {
                        crypto_attrs.push((format!("cryptomatte/{key}/{field}"), value));
                    }
                }
            }
        }
    }
    let mut attributes = LayerAttributes::default();
    attributes
        .other
        .insert(header_text("frame"), AttributeValue::F32(meta.frame as f32));
    attributes.frames_per_second = Some((meta.fps.round() as i32, 1));
    attributes.software_name = Some(header_text("Reel"));
    attributes.world_to_camera = meta.world_to_camera;
    attributes.world_to_normalized_device = meta.world_to_ndc;
    for (k, v) in &crypto_attrs {
        attributes.other.insert(
            header_text(k.as_str()),
            AttributeValue::Text(header_text(v.as_str())),
        );
    }
    for (k, v) in &meta.settings {
        attributes.other.insert(
            header_text(format!("reel/{k}").as_str()),
            AttributeValue::Text(header_text(v.as_str())),
        );
    }
    let compression = match meta.compression {
        ExrCompression::Zip => Compression::ZIP16,
        ExrCompression::Piz => Compression::PIZ,
        ExrCompression::None => Compression::Uncompressed,
    };
    let layer = Layer::new(
        (w, h),
        attributes,
        Encoding {
            compression,
            blocks: Blocks::ScanLines,
            line_order: LineOrder::Increasing,
        },
        AnyChannels::sort(channels.into()),
    );
    let mut image = Image::from_layer(layer);
    // Linear Rec.709 primaries, D65 white.
    image.attributes.chromaticities = Some(exr::meta::attribute::Chromaticities {
        red: Vec2(0.64, 0.33),
        green: Vec2(0.30, 0.60),
        blue: Vec2(0.15, 0.06),
        white: Vec2(0.3127, 0.3290),
    });
    // Encoding errors are told apart from I/O errors for the message.
    let mut encode_error = None;
    crate::fs::write_atomic(path, |w| {
        image.write().to_buffered(w).map_err(|e| {
            let io = std::io::Error::other(e.to_string());
            encode_error = Some(e);
            io
        })
    })
    .map_err(|source| match encode_error.take() {
        Some(source) => ExrError::Write {
            path: path.to_path_buf(),
            source,
        },
        None => ExrError::Io {
            path: path.to_path_buf(),
            source,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Rgb;

    #[test]
    fn writes_a_readable_rgba_file() {
        let dir = tempfile::tempdir().unwrap();
        let mut film = Film::new(3, 2, 1);
        for i in 0..6 {
            film.sums[i] = Rgb::new(i as f32, 0.5, 2.0);
            film.counts[i] = 1;
            film.alphas[i] = if i % 2 == 0 { 1.0 } else { 0.0 };
        }
        let path = dir.path().join("sub/frame.0001.exr");
        write_beauty(&path, &film, 1.0, 24.0).unwrap();
        let image = read_first_rgba_layer_from_file(
            &path,
            |res, _| vec![(0.0f32, 0.0f32, 0.0f32, 0.0f32); res.width() * res.height()],
            |px, pos, v: (f32, f32, f32, f32)| px[pos.y() * 3 + pos.x()] = v,
        )
        .unwrap();
        let px = &image.layer_data.channel_data.pixels;
        assert_eq!(px[4], (4.0, 0.5, 2.0, 1.0));
        assert_eq!(px[1].3, 0.0);
        // No temporary file is left behind.
        let left: Vec<_> = std::fs::read_dir(path.parent().unwrap()).unwrap().collect();
        assert_eq!(left.len(), 1);
    }
}

/// Header text in OpenEXR's 8-bit strings: characters beyond Latin-1 (a shot path or prim name
/// in another script) are written as `\u{XXXX}` escapes rather than failing the frame (the
/// `exr` crate panics on them).
fn header_text(s: &str) -> Text {
    if let Some(t) = Text::new_or_none(s) {
        return t;
    }
    let escaped: String = s
        .chars()
        .map(|c| {
            if (c as u32) < 256 {
                c.to_string()
            } else {
                format!("\\u{{{:04X}}}", c as u32)
            }
        })
        .collect();
    Text::new_or_none(&escaped).unwrap_or_default()
}

#[cfg(test)]
mod text_tests {
    use super::header_text;

    #[test]
    fn header_text_beyond_latin1_is_escaped_not_a_panic() {
        assert_eq!(header_text("/World/Ball").to_string(), "/World/Ball");
        assert_eq!(header_text("café").to_string(), "café");
        assert_eq!(header_text("/World/球").to_string(), "/World/\\u{7403}");
    }
}
