//! Materials: UsdPreviewSurface mapped onto a physically based BSDF.
//!
//! - [`Material`]: a [`MaterialDesc`] with its textures loaded, evaluated at a shading point into
//!   [`bsdf::Lobes`] and an emitted radiance.
//! - [`bsdf`]: Lambert + GGX specular (single and multiple scattering) + clearcoat,
//!   energy-coupled and reciprocal.
//! - [`microfacet`]: GGX with Smith height-correlated masking, visible-normal sampling, Fresnel.
//! - [`albedo`]: tabulated GGX albedo for the coupling and the compensation.
//! - [`multiscatter`]: Kulla–Conty multiple-scattering lobe, so rough specular keeps its energy.
//! - [`texture`]: image loading and filtering.
//!
//! UsdPreviewSurface mapping: `roughness` is perceptual (α = roughness²). In the metallic
//! workflow the base is `diffuseColor · (1 − metallic)` and the specular reflectance at normal
//! incidence is `lerp(((ior − 1)/(ior + 1))², diffuseColor, metallic)`; in the specular workflow
//! they are `diffuseColor` and `specularColor`. Both go to 1 at grazing incidence (Schlick).
//! `opacity` below 1 is not rendered yet (surfaces stay opaque; the scene builder warns).

pub mod albedo;
pub mod bsdf;
pub mod dielectric;
pub mod microfacet;
pub mod multiscatter;
pub mod texture;

use std::collections::HashMap;
use std::sync::Arc;

use glam::{Vec2, Vec3, Vec4};

pub use bsdf::{Bsdf, BsdfSample, Lobes, Paired, Side};
use texture::Texture;

use crate::geometry::Rgb;
use crate::scene::{Input, MaterialDesc, TextureDesc, Wrap};

/// What a material input may depend on at a shading point.
#[derive(Clone, Copy, Debug, Default)]
pub struct ShadingContext {
    /// Texture coordinates (`st`).
    pub st: Vec2,
    /// The mesh's `displayColor` at the point, if it has one.
    pub display_color: Option<Rgb>,
}

/// A texture read of one input.
#[derive(Clone, Debug)]
struct TextureRead {
    texture: Option<Arc<Texture>>,
    channel: usize,
    rgb: bool,
    wrap: (Wrap, Wrap),
    scale: Vec4,
    bias: Vec4,
    fallback: Vec4,
}

impl TextureRead {
    fn value(&self, st: Vec2) -> Vec4 {
        match &self.texture {
            Some(t) => t.sample(st, self.wrap.0, self.wrap.1) * self.scale + self.bias,
            None => self.fallback,
        }
    }

    fn rgb(&self, st: Vec2) -> Rgb {
        let v = self.value(st);
        if self.rgb {
            v.truncate()
        } else {
            Rgb::splat(v[self.channel])
        }
    }

    fn scalar(&self, st: Vec2) -> f32 {
        let v = self.value(st);
        if self.rgb { v.x } else { v[self.channel] }
    }

    fn mean_rgb(&self) -> Rgb {
        match &self.texture {
            Some(t) => {
                let v = t.mean() * self.scale + self.bias;
                if self.rgb {
                    v.truncate()
                } else {
                    Rgb::splat(v[self.channel])
                }
            }
            None => self.fallback.truncate(),
        }
    }
}

/// A built material input.
#[derive(Clone, Debug)]
enum Param<T> {
    Constant(T),
    Texture(TextureRead),
    DisplayColor(T),
}

impl Param<Rgb> {
    fn at(&self, ctx: &ShadingContext) -> Rgb {
        match self {
            Param::Constant(c) => *c,
            Param::Texture(t) => t.rgb(ctx.st),
            Param::DisplayColor(fallback) => ctx.display_color.unwrap_or(*fallback),
        }
    }
}

impl Param<f32> {
    fn at(&self, ctx: &ShadingContext) -> f32 {
        match self {
            Param::Constant(c) => *c,
            Param::Texture(t) => t.scalar(ctx.st),
            Param::DisplayColor(fallback) => ctx.display_color.map_or(*fallback, |c| c.x),
        }
    }
}

/// Loads each texture once: decoded from the bytes the scene carries for it (a packaged image,
/// see [`MaterialDesc::embedded_textures`]), else read from its file.
#[derive(Default)]
pub struct TextureCache {
    loaded: HashMap<(String, String), Option<Arc<Texture>>>,
    /// One line per texture that could not be read.
    pub warnings: Vec<String>,
}

impl TextureCache {
    fn get(
        &mut self,
        file: &str,
        color_space: &str,
        material: &str,
        embedded: Option<&[u8]>,
    ) -> Option<Arc<Texture>> {
        let key = (file.to_string(), color_space.to_string());
        if let Some(t) = self.loaded.get(&key) {
            return t.clone();
        }
        let loaded = match embedded {
            Some(bytes) => Texture::decode(bytes, file, color_space),
            None => Texture::load(file, color_space),
        };
        let t = match loaded {
            Ok(t) => Some(Arc::new(t)),
            Err(e) => {
                self.warnings.push(format!(
                    "{material}: {e}; using the texture's fallback value"
                ));
                None
            }
        };
        self.loaded.insert(key, t.clone());
        t
    }

    /// The texture read `d` of material `m`.
    fn read(&mut self, d: &TextureDesc, m: &MaterialDesc) -> TextureRead {
        let embedded = m.embedded_textures.get(&d.file).map(Vec::as_slice);
        let channel = match d.channel.as_str() {
            "g" => 1,
            "b" => 2,
            "a" => 3,
            _ => 0,
        };
        TextureRead {
            texture: self.get(&d.file, &d.source_color_space, &m.path, embedded),
            channel,
            rgb: d.channel == "rgb",
            wrap: (d.wrap_s, d.wrap_t),
            scale: Vec4::from(d.scale),
            bias: Vec4::from(d.bias),
            fallback: Vec4::from(d.fallback),
        }
    }
}

/// A UsdPreviewSurface ready to shade.
#[derive(Clone, Debug)]
pub struct Material {
    pub path: String,
    diffuse: Param<Rgb>,
    emissive: Param<Rgb>,
    metallic: Param<f32>,
    roughness: Param<f32>,
    specular: Param<Rgb>,
    use_specular_workflow: bool,
    ior: f32,
    clearcoat: Param<f32>,
    clearcoat_roughness: Param<f32>,
    opacity: Param<f32>,
    /// `opacityThreshold`; above zero the surface is a cut-out.
    opacity_threshold: f32,
    normal: Option<TextureRead>,
    /// The lobes, where no input they depend on varies over the surface (no texture, no
    /// primvar): found once, not at every hit.
    constant_lobes: Option<Lobes>,
}

impl Material {
    /// Builds `desc`, loading its textures through `cache`.
    pub fn new(desc: &MaterialDesc, cache: &mut TextureCache) -> Self {
        let mut rgb = |i: &Input<[f32; 3]>| match i {
            Input::Constant(c) => Param::Constant(Vec3::from(*c)),
            Input::Texture(t) => Param::Texture(cache.read(t, desc)),
            Input::Primvar { fallback, .. } => Param::DisplayColor(Vec3::from(*fallback)),
        };
        let diffuse = rgb(&desc.diffuse_color);
        let emissive = rgb(&desc.emissive_color);
        let specular = rgb(&desc.specular_color);
        let mut scalar = |i: &Input<f32>| match i {
            Input::Constant(c) => Param::Constant(*c),
            Input::Texture(t) => Param::Texture(cache.read(t, desc)),
            Input::Primvar { fallback, .. } => Param::DisplayColor(*fallback),
        };
        Self {
            path: desc.path.clone(),
            diffuse,
            emissive,
            metallic: scalar(&desc.metallic),
            roughness: scalar(&desc.roughness),
            specular,
            use_specular_workflow: desc.use_specular_workflow,
            ior: desc.ior,
            clearcoat: scalar(&desc.clearcoat),
            clearcoat_roughness: scalar(&desc.clearcoat_roughness),
            opacity: scalar(&desc.opacity),
            opacity_threshold: if desc.opacity_threshold.is_finite() {
                desc.opacity_threshold.max(0.0)
            } else {
                0.0
            },
            normal: desc.normal.as_ref().map(|t| cache.read(t, desc)),
            constant_lobes: None,
        }
        .with_constant_lobes()
    }

    /// Keeps the lobes where they are the same at every point.
    fn with_constant_lobes(mut self) -> Self {
        let constant = |p: &Param<f32>| matches!(p, Param::Constant(_));
        let constant_rgb = |p: &Param<Rgb>| matches!(p, Param::Constant(_));
        let uniform = constant_rgb(&self.diffuse)
            && (if self.use_specular_workflow {
                constant_rgb(&self.specular)
            } else {
                constant(&self.metallic)
            })
            && constant(&self.roughness)
            && constant(&self.clearcoat)
            && constant(&self.clearcoat_roughness);
        self.constant_lobes = uniform.then(|| {
            self.lobes_at(&ShadingContext {
                st: glam::Vec2::ZERO,
                display_color: None,
            })
        });
        self
    }

    /// The material of surfaces with no binding: UsdPreviewSurface defaults with the mesh's
    /// `displayColor` as diffuse colour.
    pub fn fallback() -> Self {
        let mut m = Self::new(
            &MaterialDesc::preview_surface_default("<no material>"),
            &mut TextureCache::default(),
        );
        m.diffuse = Param::DisplayColor(Vec3::splat(0.18));
        m.with_constant_lobes()
    }

    /// The BSDF lobes at a point. Inputs are clamped to their physical ranges, so any authored
    /// value gives a valid BSDF.
    pub fn lobes(&self, ctx: &ShadingContext) -> Lobes {
        self.constant_lobes.unwrap_or_else(|| self.lobes_at(ctx))
    }

    /// [`Self::lobes`] evaluated from the inputs.
    fn lobes_at(&self, ctx: &ShadingContext) -> Lobes {
        let clamp_rgb = |c: Rgb| Rgb::new(clamp01(c.x), clamp01(c.y), clamp01(c.z));
        let base = clamp_rgb(self.diffuse.at(ctx));
        let (diffuse, f0) = if self.use_specular_workflow {
            (base, clamp_rgb(self.specular.at(ctx)))
        } else {
            let m = clamp01(self.metallic.at(ctx));
            let ior = if self.ior.is_finite() && self.ior > 0.0 {
                self.ior
            } else {
                1.5
            };
            let dielectric = Rgb::splat(microfacet::dielectric_f0(ior).min(1.0));
            (base * (1.0 - m), dielectric.lerp(base, m))
        };
        Lobes {
            diffuse,
            f0,
            roughness: clamp01(self.roughness.at(ctx)),
            clearcoat: clamp01(self.clearcoat.at(ctx)),
            clearcoat_roughness: clamp01(self.clearcoat_roughness.at(ctx)),
        }
    }

    /// Emitted radiance at a point (UsdPreviewSurface `emissiveColor`, in radiance units).
    pub fn emission(&self, ctx: &ShadingContext) -> Rgb {
        let e = self.emissive.at(ctx);
        if e.is_finite() {
            e.max(Rgb::ZERO)
        } else {
            Rgb::ZERO
        }
    }

    /// Mean emitted radiance over a surface whose `displayColor` is `display_color` (for light
    /// selection by power, and to tell which triangles emit).
    pub fn mean_emission(&self, display_color: Option<Rgb>) -> Rgb {
        let e = match &self.emissive {
            Param::Constant(c) => *c,
            Param::Texture(t) => t.mean_rgb(),
            Param::DisplayColor(f) => display_color.unwrap_or(*f),
        };
        if e.is_finite() {
            e.max(Rgb::ZERO)
        } else {
            Rgb::ZERO
        }
    }

    /// True when some surface with this material can emit: a non-black constant or texture,
    /// or an emission read from a primvar (whose value only the surface knows).
    pub fn is_emissive(&self) -> bool {
        match &self.emissive {
            Param::DisplayColor(_) => true,
            _ => self.mean_emission(None).max_element() > 0.0,
        }
    }

    /// True when some point of the material may focus light into a caustic bright enough for
    /// light tracing to pay: the smooth dielectric (glass), or a specular lobe narrow and strong
    /// enough. A textured input may take any value.
    ///
    /// On what holds still over the shot (`changing` false) a lobe counts where it is narrower
    /// than perceptual `roughness` and strong: a normal reflectance of 0.15 or more, about four
    /// times a plastic's (a metal, unless its base is darker than that; an ior of about 2.3 or
    /// more; a specularColor of 0.15 or more). A plastic's or a clearcoat's 4 % reflects too
    /// little light there, and a broad lobe blurs what it reflects: camera paths find that
    /// light as well, and the multi-frame pass reuses them across the window.
    ///
    /// On something that moves, deforms or changes (`changing`), paths through the lobe serve
    /// their own frame alone, so without light tracing the pass would do worse there than frame
    /// by frame. A lobe counts there where it focuses as much as a 0.15 lobe at `roughness`
    /// does: the camera side's variance on the light a lobe reflects grows like its reflectance
    /// squared over its solid angle (∝ α², α = roughness²), so a lobe of normal reflectance f0
    /// counts below `roughness · √(f0 / 0.15)` (at most `roughness`): 0.155 for a plastic's or
    /// a clearcoat's 4 % at 0.3, which takes in the demo's clear-coated ball (coat roughness
    /// 0.05), whose reflected image of the key light was fireflies on the floor without it.
    pub fn may_focus_light(&self, roughness: f32, changing: bool) -> bool {
        // The largest value a parameter may take at some point.
        let most = |p: &Param<f32>| match p {
            Param::Constant(v) => clamp01(*v),
            _ => 1.0,
        };
        let most_rgb = |p: &Param<Rgb>| match p {
            Param::Constant(c) => c.max_element().clamp(0.0, 1.0),
            _ => 1.0,
        };
        let f0 = if self.use_specular_workflow {
            most_rgb(&self.specular)
        } else {
            // lerp(f0 of the ior, diffuseColor, metallic) at its largest.
            let m = most(&self.metallic);
            let dielectric = microfacet::dielectric_f0(self.ior);
            match self.metallic {
                Param::Constant(_) => dielectric * (1.0 - m) + most_rgb(&self.diffuse) * m,
                _ => dielectric.max(most_rgb(&self.diffuse)),
            }
        };
        // Whether a lobe of normal reflectance `f0` and perceptual roughness `r` counts.
        let focuses = |f0: f32, r: &Param<f32>| {
            let limit = if changing {
                roughness * (f0 / STRONG_REFLECTANCE).sqrt().min(1.0)
            } else if f0 >= STRONG_REFLECTANCE {
                roughness
            } else {
                return false;
            };
            f0 > 0.0 && !matches!(r, Param::Constant(r) if clamp01(*r) >= limit)
        };
        let coat = bsdf::CLEARCOAT_F0 * most(&self.clearcoat);
        self.may_transmit()
            || focuses(f0, &self.roughness)
            || focuses(coat, &self.clearcoat_roughness)
    }

    /// True when some point of the material can blend in the smooth dielectric (opacity below
    /// 1 without a cut-out threshold): a delta event.
    pub fn may_transmit(&self) -> bool {
        self.opacity_threshold <= 0.0 && !matches!(self.opacity, Param::Constant(o) if o >= 1.0)
    }

    /// Weight of the smooth dielectric (transmission) at a point: `1 − opacity` when opacity is
    /// not a cut-out mask (see [`super::material::dielectric`]), else 0.
    pub fn transmission(&self, ctx: &ShadingContext) -> f32 {
        if self.opacity_threshold > 0.0 {
            return 0.0;
        }
        let o = self.opacity.at(ctx);
        if o.is_finite() {
            (1.0 - o).clamp(0.0, 1.0)
        } else {
            0.0
        }
    }

    /// Index of refraction of the dielectric (UsdPreviewSurface `ior`), at least 1.
    pub fn ior(&self) -> f32 {
        if self.ior.is_finite() {
            self.ior.max(1.0)
        } else {
            1.5
        }
    }

    /// True when the surface is a cut-out: `opacityThreshold` above zero with an opacity that
    /// can fall below it somewhere.
    pub fn is_cutout(&self) -> bool {
        self.opacity_threshold > 0.0
            && !matches!(self.opacity, Param::Constant(o) if o >= self.opacity_threshold)
    }

    /// Whether a cut-out surface is there at a point: opacity at or above the threshold
    /// (UsdPreviewSurface's `opacityThreshold` semantics; always true for other materials).
    pub fn present(&self, ctx: &ShadingContext) -> bool {
        if !self.is_cutout() {
            return true;
        }
        let o = self.opacity.at(ctx);
        o.is_finite() && o >= self.opacity_threshold
    }

    /// The tangent-space normal from the normal map, if any (`+Z` is the unperturbed normal).
    pub fn normal_map(&self, st: Vec2) -> Option<Vec3> {
        let n = self.normal.as_ref()?.value(st).truncate();
        let n = n.normalize_or_zero();
        (n.z > 0.0).then_some(n)
    }
}

/// The normal reflectance from which a specular lobe counts as strong
/// ([`Material::may_focus_light`]).
const STRONG_REFLECTANCE: f32 = 0.15;

/// `v` clamped to [0, 1]; 0 where it is not finite.
fn clamp01(v: f32) -> f32 {
    if v.is_finite() {
        v.clamp(0.0, 1.0)
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Input, MaterialDesc};

    /// A material whose lobes' inputs are constant keeps them, and they are what its inputs
    /// give at every point; one with an input from a primvar evaluates them per point.
    #[test]
    fn constant_lobes_are_the_inputs_lobes_everywhere() {
        let mut desc = MaterialDesc::preview_surface_default("/Looks/Gold");
        desc.diffuse_color = Input::Constant([0.9, 0.6, 0.2]);
        desc.metallic = Input::Constant(0.7);
        desc.roughness = Input::Constant(0.35);
        desc.clearcoat = Input::Constant(0.2);
        let m = Material::new(&desc, &mut TextureCache::default());
        assert!(m.constant_lobes.is_some());
        for (st, display_color) in [
            (Vec2::ZERO, None),
            (Vec2::new(0.3, 0.9), Some(Rgb::new(0.1, 0.5, 0.9))),
        ] {
            let ctx = ShadingContext { st, display_color };
            assert_eq!(m.lobes(&ctx), m.lobes_at(&ctx));
        }
        desc.roughness = Input::Primvar {
            name: "displayColor".into(),
            fallback: 0.5,
        };
        let varying = Material::new(&desc, &mut TextureCache::default());
        assert!(varying.constant_lobes.is_none());
        let ctx = ShadingContext {
            st: Vec2::ZERO,
            display_color: Some(Rgb::splat(0.9)),
        };
        assert_eq!(varying.lobes(&ctx).roughness, 0.9);
        // The fallback material's diffuse colour is the mesh's displayColor.
        assert!(Material::fallback().constant_lobes.is_none());
    }

    /// Which materials may focus light: glass, and strong specular lobes (metals) narrower
    /// than a roughness (a textured roughness may be); never plain Lambert, nor a plastic's or
    /// a clearcoat's 4 % on what holds still.
    #[test]
    fn materials_that_focus_light_are_told_from_the_others() {
        let material = |f: &dyn Fn(&mut MaterialDesc)| {
            let mut d = MaterialDesc::preview_surface_default("/Looks/M");
            f(&mut d);
            Material::new(&d, &mut TextureCache::default())
        };
        let focus = |f: &dyn Fn(&mut MaterialDesc)| material(f).may_focus_light(0.3, false);
        // On something that changes over the shot, a 4 % lobe counts below 0.3 · √(0.04 /
        // 0.15) ≈ 0.155, a metal below 0.3 as anywhere.
        let on_moving = |f: &dyn Fn(&mut MaterialDesc)| material(f).may_focus_light(0.3, true);
        let coat = |r: f32| {
            move |d: &mut MaterialDesc| {
                d.clearcoat = Input::Constant(1.0);
                d.clearcoat_roughness = Input::Constant(r);
            }
        };
        for (r, focuses) in [(0.05, true), (0.15, true), (0.16, false), (0.5, false)] {
            assert_eq!(on_moving(&coat(r)), focuses, "coat {r}");
            assert!(!focus(&coat(r)), "coat {r} on what holds still");
            let plastic = |d: &mut MaterialDesc| d.roughness = Input::Constant(r);
            assert_eq!(on_moving(&plastic), focuses, "plastic {r}");
        }
        // No coat (its weight 0) at the default coat roughness (0.01); the default surface.
        assert!(!on_moving(&|_| {}));
        // A coat of textured weight may be whole.
        assert!(on_moving(&|d| {
            coat(0.05)(d);
            d.clearcoat = Input::Primvar {
                name: "coat".into(),
                fallback: 0.0,
            };
        }));
        // A metal: the same as on what holds still.
        let metal_at = |r: f32| {
            move |d: &mut MaterialDesc| {
                d.metallic = Input::Constant(1.0);
                d.roughness = Input::Constant(r);
            }
        };
        assert!(on_moving(&metal_at(0.29)) && !on_moving(&metal_at(0.3)));
        let metal = |d: &mut MaterialDesc| d.metallic = Input::Constant(1.0);
        assert!(!focus(&|d| {
            d.ior = 1.0;
            d.roughness = Input::Constant(0.0);
        }));
        // The default surface: a 4 % dielectric at roughness 0.5; narrow, still 4 %.
        assert!(!focus(&|_| {}));
        assert!(!focus(&|d| d.roughness = Input::Constant(0.05)));
        assert!(!focus(&|d| {
            d.clearcoat = Input::Constant(1.0);
            d.clearcoat_roughness = Input::Constant(0.0);
        }));
        assert!(focus(&|d| {
            metal(d);
            d.roughness = Input::Constant(0.2);
        }));
        assert!(!focus(&|d| {
            metal(d);
            d.roughness = Input::Constant(0.3);
        }));
        assert!(focus(&|d| {
            metal(d);
            d.roughness = Input::Primvar {
                name: "displayColor".into(),
                fallback: 0.9,
            }
        }));
        assert!(focus(&|d| {
            d.ior = 3.0;
            d.roughness = Input::Constant(0.1);
        }));
        // A metal of textured metallic, and a half metal over a dark base (0.04 · 0.5 + 0.1 · 0.5).
        assert!(focus(&|d| {
            d.metallic = Input::Primvar {
                name: "displayColor".into(),
                fallback: 0.0,
            };
            d.roughness = Input::Constant(0.1);
        }));
        assert!(!focus(&|d| {
            d.diffuse_color = Input::Constant([0.1; 3]);
            d.metallic = Input::Constant(0.5);
            d.roughness = Input::Constant(0.1);
        }));
        for (specular, focuses) in [([0.9, 0.8, 0.5], true), ([0.1; 3], false)] {
            assert_eq!(
                focus(&|d| {
                    d.use_specular_workflow = true;
                    d.specular_color = Input::Constant(specular);
                    d.roughness = Input::Constant(0.1);
                }),
                focuses
            );
        }
        // Half transparent: the smooth dielectric.
        assert!(focus(&|d| d.opacity = Input::Constant(0.5)));
    }
}
