//! The UsdPreviewSurface BSDF at one shading point: a Lambertian base under a GGX specular lobe
//! with its multiple scattering, optionally under a clearcoat GGX lobe, energy-coupled (see
//! [`super::albedo`]). Reflection only.
//!
//! `f(wo, wi) = c·f_cc + (1 − c·E_cc(μo))(1 − c·E_cc(μi)) · [f_ss + f_ms + f_diff]`:
//!
//! - `f_ss` is single-scattering GGX ([`super::microfacet::Ggx::reflect`]) and `f_ms` the
//!   Kulla–Conty lobe of the light it misses ([`super::multiscatter`]); their albedo is
//!   `E_s(μ) = E_ss(μ) + F_ms (1 − E₁(μ))`, 1 for a white metal (to the table's accuracy).
//! - `f_diff = ρ/π · (1 − E_s(μo))(1 − E_s(μi)) / (1 − E_s,avg)` per channel: the base sees the
//!   energy both specular lobes leave, so a white base under any specular reflects all of it.
//!
//! With `f0 = 0` the specular lobes vanish (see [`super::microfacet::grazing`]) and the base is
//! exactly Lambertian. Every term is symmetric in `wo` and `wi`, so the BSDF is reciprocal; its
//! albedo never exceeds 1. Sampling picks a lobe in proportion to its albedo seen from `wo`
//! (`f_ms` and `f_diff` share the cosine-weighted sampler) and returns the density of the whole
//! mixture, so MIS sees one consistent pdf.

use std::f32::consts::FRAC_1_PI;

use glam::{Vec2, Vec3};

use super::albedo::{average, directional, lobe_albedo, schlick_albedo};
use super::microfacet::{Ggx, grazing};
use super::multiscatter::MultipleScattering;
use crate::geometry::{Frame, Rgb, luminance};
use crate::sampling::warp::{cosine_hemisphere, cosine_hemisphere_pdf};

/// UsdPreviewSurface's clearcoat is a white dielectric coat of IOR 1.5.
pub(crate) const CLEARCOAT_F0: f32 = 0.04;

/// The lobes' parameters at a point, before the frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lobes {
    /// Lambertian reflectance of the base.
    pub diffuse: Rgb,
    /// Specular reflectance at normal incidence (Schlick; 1 at grazing).
    pub f0: Rgb,
    pub roughness: f32,
    /// Clearcoat weight in [0, 1].
    pub clearcoat: f32,
    pub clearcoat_roughness: f32,
}

/// What every evaluation of a BSDF's lobes shares, found once per BSDF ([`Lobes::terms`]):
/// the specular lobe's grazing reflectance, its multiple-scattering lobe and the specular
/// lobes' average albedo (table lookups and a division per channel that each value and density
/// otherwise repeated). The values are the one-call methods' own, bit for bit.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LobeTerms {
    f90: f32,
    ms: MultipleScattering,
    average: Rgb,
}

/// The smooth dielectric blended over the lobes ([`super::dielectric`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Transmission {
    /// Its weight, `1 − opacity`; the lobes get the rest.
    pub weight: f32,
    /// Relative index of refraction seen from the outgoing side.
    pub eta: f32,
}

/// A BSDF placed in a shading frame.
#[derive(Clone, Copy, Debug)]
pub struct Bsdf {
    pub frame: Frame,
    /// The geometric normal on the side of the outgoing direction: only the dielectric's
    /// refraction passes below it.
    pub ng: Vec3,
    pub lobes: Lobes,
    pub transmission: Transmission,
    /// `lobes.terms()`, kept ([`Bsdf::new`]).
    terms: LobeTerms,
}

/// A sampled direction with the BSDF value and the mixture density.
#[derive(Clone, Copy, Debug)]
pub struct BsdfSample {
    pub wi: Vec3,
    pub f: Rgb,
    /// Density of `wi` for the lobes; for a delta event (`delta`), its discrete probability.
    pub pdf: f32,
    /// True when the dielectric reflected or refracted (a direction no other strategy finds).
    pub delta: bool,
    /// The relative index of refraction crossed (1 unless the path refracted): `f` carries the
    /// `1 / eta²` of radiance transport, which importance transport divides out.
    pub eta: f32,
}

impl Lobes {
    fn spec(&self) -> Ggx {
        Ggx::from_roughness(self.roughness)
    }

    fn coat(&self) -> Ggx {
        Ggx::from_roughness(self.clearcoat_roughness)
    }

    fn coat_albedo(&self, mu: f32) -> f32 {
        if self.clearcoat <= 0.0 {
            return 0.0;
        }
        self.clearcoat * lobe_albedo(Vec3::splat(CLEARCOAT_F0), 1.0, mu, self.clearcoat_roughness).x
    }

    /// Local-frame BSDF value (both directions above the surface).
    pub fn eval_local(&self, wo: Vec3, wi: Vec3) -> Rgb {
        let (d, s) = self.eval_split_local(wo, wi);
        d + s
    }

    /// True when there is no specular lobe at all (black `f0`, no clearcoat): plain Lambert.
    fn lambert_only(&self) -> bool {
        self.f0 == Rgb::ZERO && self.clearcoat <= 0.0
    }

    /// The specular lobe's grazing reflectance and its multiple-scattering lobe.
    fn specular(&self) -> (f32, MultipleScattering) {
        let f90 = grazing(self.f0);
        (f90, MultipleScattering::new(self.f0, f90, self.roughness))
    }

    /// What every evaluation of these lobes shares ([`LobeTerms`]).
    pub(crate) fn terms(&self) -> LobeTerms {
        if self.lambert_only() {
            // Nothing reads them for a Lambert base: no table lookups.
            return LobeTerms {
                f90: 0.0,
                ms: MultipleScattering::NONE,
                average: Rgb::ZERO,
            };
        }
        let (f90, ms) = self.specular();
        let average = if self.diffuse.max_element() > 0.0 {
            self.specular_albedo(f90, &ms, average(self.roughness))
        } else {
            Rgb::ZERO
        };
        LobeTerms { f90, ms, average }
    }

    /// Albedo of both specular lobes, `E_ss + F_ms (1 − E₁)`, from a table lookup `(E₁, E₅)`
    /// (directional or average): what the base below does not see.
    fn specular_albedo(&self, f90: f32, ms: &MultipleScattering, e: (f32, f32)) -> Rgb {
        (schlick_albedo(self.f0, f90, e) + ms.albedo(e.0)).min(Rgb::ONE)
    }

    /// The BSDF value split into its diffuse part and its specular part (single- and
    /// multiple-scattering specular and clearcoat lobes), for the light-component AOVs. They add
    /// up to [`Lobes::eval_local`].
    pub fn eval_split_local(&self, wo: Vec3, wi: Vec3) -> (Rgb, Rgb) {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return (Rgb::ZERO, Rgb::ZERO);
        }
        if self.lambert_only() {
            return (self.diffuse * FRAC_1_PI, Rgb::ZERO);
        }
        self.eval_split_with(&self.terms(), wo, wi)
    }

    /// [`Lobes::eval_split_local`] of two directions above the surface (not plain Lambert)
    /// with the lobes' [`LobeTerms`].
    fn eval_split_with(&self, t: &LobeTerms, wo: Vec3, wi: Vec3) -> (Rgb, Rgb) {
        let (f90, ms) = (t.f90, t.ms);
        let (eo, ei) = (
            directional(wo.z, self.roughness),
            directional(wi.z, self.roughness),
        );
        self.split_value(
            f90,
            &ms,
            wo,
            wi,
            (eo.0, ei.0),
            || {
                (
                    self.specular_albedo(f90, &ms, eo),
                    self.specular_albedo(f90, &ms, ei),
                    t.average,
                )
            },
            || (self.coat_albedo(wo.z), self.coat_albedo(wi.z)),
        )
    }

    /// The split value of two directions above the surface (not plain Lambert), from their
    /// directional albedos `e`, the specular lobes' albedos (seen from `wo`, from `wi`, on
    /// average) and the clearcoat's albedos (from `wo`, from `wi`), the last two asked for only
    /// where a diffuse base or a clearcoat needs them: [`Lobes::eval_split_local`] computes
    /// them here, [`Paired`] has them at hand.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn split_value(
        &self,
        f90: f32,
        ms: &MultipleScattering,
        wo: Vec3,
        wi: Vec3,
        e: (f32, f32),
        specular_albedos: impl FnOnce() -> (Rgb, Rgb, Rgb),
        coat_albedos: impl FnOnce() -> (f32, f32),
    ) -> (Rgb, Rgb) {
        // Specular: single and multiple scattering
        let f_spec = self.spec().reflect(self.f0, f90, wo, wi) + ms.eval(e.0, e.1);
        // Diffuse, coupled to what the specular lobes reflect
        let f_diff = if self.diffuse.max_element() > 0.0 {
            let (so, si, sa) = specular_albedos();
            self.diffuse * FRAC_1_PI * (Rgb::ONE - so) * (Rgb::ONE - si)
                / (Rgb::ONE - sa).max(Vec3::splat(1e-4))
        } else {
            Rgb::ZERO
        };
        if self.clearcoat <= 0.0 {
            return (f_diff, f_spec);
        }
        let f_coat = self.clearcoat
            * self
                .coat()
                .reflect(Vec3::splat(CLEARCOAT_F0), 1.0, wo, wi)
                .x;
        let (co, ci) = coat_albedos();
        let under = (1.0 - co) * (1.0 - ci);
        (f_diff * under, Rgb::splat(f_coat) + f_spec * under)
    }

    /// Probabilities of choosing (clearcoat, single-scattering specular, cosine-weighted) seen
    /// from `wo`. The cosine-weighted sampler serves both the multiple-scattering lobe and the
    /// diffuse base, so its weight is their albedos together.
    fn lobe_weights(&self, wo: Vec3) -> [f32; 3] {
        if self.lambert_only() {
            return [
                0.0,
                0.0,
                if self.diffuse.max_element() > 0.0 {
                    1.0
                } else {
                    0.0
                },
            ];
        }
        self.weights_with(&self.terms(), wo)
    }

    /// [`Lobes::lobe_weights`] of lobes that are not plain Lambert, with their [`LobeTerms`].
    fn weights_with(&self, t: &LobeTerms, wo: Vec3) -> [f32; 3] {
        let e = directional(wo.z, self.roughness);
        let specular = self.specular_albedo(t.f90, &t.ms, e);
        self.weights_from(t.f90, &t.ms, e, specular, self.coat_albedo(wo.z))
    }

    /// [`Lobes::lobe_weights`] with the lobes' [`LobeTerms`].
    fn lobe_weights_with(&self, t: &LobeTerms, wo: Vec3) -> [f32; 3] {
        if self.lambert_only() {
            return self.lobe_weights(wo);
        }
        self.weights_with(t, wo)
    }

    /// [`Lobes::lobe_weights`] from `wo`'s directional albedo `e`, the specular lobes' albedo
    /// and the clearcoat's seen from it.
    #[inline(always)]
    fn weights_from(
        &self,
        f90: f32,
        ms: &MultipleScattering,
        e: (f32, f32),
        specular: Rgb,
        coat: f32,
    ) -> [f32; 3] {
        let single = luminance(schlick_albedo(self.f0, f90, e));
        let multiple = luminance(ms.albedo(e.0));
        let base = luminance(self.diffuse * (Rgb::ONE - specular));
        let spec = single * (1.0 - coat);
        let cosine = (multiple + base) * (1.0 - coat);
        let sum = coat + spec + cosine;
        if !(sum > 0.0) {
            return [0.0; 3];
        }
        [coat / sum, spec / sum, cosine / sum]
    }

    /// Local-frame mixture density of `wi`.
    pub fn pdf_local(&self, wo: Vec3, wi: Vec3) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        self.pdf_with(self.lobe_weights(wo), wo, wi)
    }

    /// [`Lobes::pdf_local`] with the lobes' [`LobeTerms`].
    fn pdf_local_terms(&self, t: &LobeTerms, wo: Vec3, wi: Vec3) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        self.pdf_with(self.lobe_weights_with(t, wo), wo, wi)
    }

    /// [`Lobes::eval_split_local`] with the lobes' [`LobeTerms`].
    fn eval_split_terms(&self, t: &LobeTerms, wo: Vec3, wi: Vec3) -> (Rgb, Rgb) {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return (Rgb::ZERO, Rgb::ZERO);
        }
        if self.lambert_only() {
            return (self.diffuse * FRAC_1_PI, Rgb::ZERO);
        }
        self.eval_split_with(t, wo, wi)
    }

    /// [`Lobes::eval_local`] with the lobes' [`LobeTerms`].
    fn eval_local_terms(&self, t: &LobeTerms, wo: Vec3, wi: Vec3) -> Rgb {
        let (d, s) = self.eval_split_terms(t, wo, wi);
        d + s
    }

    /// The mixture density of `wi` with `wo`'s lobe weights (both above the surface).
    #[inline(always)]
    fn pdf_with(&self, [pc, ps, pcos]: [f32; 3], wo: Vec3, wi: Vec3) -> f32 {
        let mut pdf = pcos * cosine_hemisphere_pdf(wi.z);
        if ps > 0.0 {
            pdf += ps * self.spec().pdf_reflect(wo, wi);
        }
        if pc > 0.0 {
            pdf += pc * self.coat().pdf_reflect(wo, wi);
        }
        pdf
    }

    /// Samples a local direction: `u_lobe` picks the lobe, `u` the direction.
    pub fn sample_local(&self, wo: Vec3, u_lobe: f32, u: Vec2) -> Option<(Vec3, Rgb, f32)> {
        self.sample_local_terms(&self.terms(), wo, u_lobe, u)
    }

    /// [`Lobes::sample_local`] with the lobes' [`LobeTerms`]: `wo`'s lobe weights found once
    /// for the choice and the density.
    fn sample_local_terms(
        &self,
        t: &LobeTerms,
        wo: Vec3,
        u_lobe: f32,
        u: Vec2,
    ) -> Option<(Vec3, Rgb, f32)> {
        if wo.z <= 0.0 {
            return None;
        }
        // `wo`'s table lookups once, for the lobe choice, the density and the value.
        let o = self.side_with(t, wo);
        let weights = o.weights;
        let [pc, ps, pcos] = weights;
        if pc + ps + pcos <= 0.0 {
            return None;
        }
        let wi = if u_lobe < pc {
            let h = self.coat().sample_visible_normal(wo, u);
            2.0 * wo.dot(h) * h - wo
        } else if u_lobe < pc + ps {
            let h = self.spec().sample_visible_normal(wo, u);
            2.0 * wo.dot(h) * h - wo
        } else {
            cosine_hemisphere(u)
        };
        if wi.z <= 0.0 {
            return None;
        }
        let pdf = self.pdf_with(weights, wo, wi);
        if !(pdf > 0.0) {
            return None;
        }
        Some((wi, self.eval_local_side(t, wo, &o, wi), pdf))
    }

    /// [`Paired::side`] of `w`, with the lobes' [`LobeTerms`]: the same values.
    #[inline(always)]
    fn side_with(&self, t: &LobeTerms, w: Vec3) -> Side {
        self.side_from(t.f90, &t.ms, w)
    }

    /// The [`Side`] of `w` for these lobes with grazing reflectance `f90` and
    /// multiple-scattering lobe `ms` (their [`LobeTerms`]' or their [`Paired`]'s).
    #[inline(always)]
    fn side_from(&self, f90: f32, ms: &MultipleScattering, w: Vec3) -> Side {
        if self.lambert_only() {
            return Side {
                e: (0.0, 0.0),
                specular: Rgb::ZERO,
                coat: 0.0,
                weights: self.lobe_weights(w),
            };
        }
        let e = directional(w.z, self.roughness);
        let specular = self.specular_albedo(f90, ms, e);
        let coat = self.coat_albedo(w.z);
        let weights = self.weights_from(f90, ms, e, specular, coat);
        Side {
            e,
            specular,
            coat,
            weights,
        }
    }

    /// [`Lobes::eval_local_terms`]`(wo, wi)` with `o` the [`Lobes::side_with`] of `wo`: the
    /// same value, `wo`'s lookups not repeated.
    #[inline(always)]
    fn eval_local_side(&self, t: &LobeTerms, wo: Vec3, o: &Side, wi: Vec3) -> Rgb {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return Rgb::ZERO;
        }
        let (d, s) = if self.lambert_only() {
            (self.diffuse * FRAC_1_PI, Rgb::ZERO)
        } else {
            let ei = directional(wi.z, self.roughness);
            self.split_value(
                t.f90,
                &t.ms,
                wo,
                wi,
                (o.e.0, ei.0),
                || {
                    (
                        o.specular,
                        self.specular_albedo(t.f90, &t.ms, ei),
                        t.average,
                    )
                },
                || (o.coat, self.coat_albedo(wi.z)),
            )
        };
        d + s
    }

    /// Albedo-like reflectance used for the albedo AOV and light-path heuristics.
    pub fn albedo(&self) -> Rgb {
        self.diffuse + self.f0 * (1.0 - self.diffuse.max_element()).max(0.0)
    }
}

/// What the lobes' value and density need of one direction alone: its cosine's table lookups
/// (directional albedo, the specular lobes' albedo, the clearcoat's) and the lobe-choice
/// probabilities seen from it. See [`Paired`].
#[derive(Clone, Copy, Debug)]
pub struct Side {
    e: (f32, f32),
    specular: Rgb,
    coat: f32,
    weights: [f32; 3],
}

/// [`Lobes::eval_local`] and [`Lobes::pdf_local`] for many pairs of few directions (the
/// multi-frame pass pairs every camera's view of a point with every connection through it):
/// what depends on the lobes alone is computed once, what depends on one direction once per
/// direction ([`Paired::side`]), and each pair then costs its microfacet terms. Every value is
/// computed by the same operations in the same order as the one-pair methods, so the answers
/// are theirs bit for bit (tested).
#[derive(Clone, Copy, Debug)]
pub struct Paired {
    lobes: Lobes,
    f90: f32,
    ms: MultipleScattering,
    /// The specular lobes' average albedo.
    average: Rgb,
}

impl Lobes {
    /// The lobes prepared for [`Paired`] evaluation.
    pub fn paired(&self) -> Paired {
        if self.lambert_only() {
            // Neither [`Paired::side`] nor [`Paired::eval_split`] reads the specular terms of a
            // Lambert base: no table lookups for them.
            return Paired {
                lobes: *self,
                f90: 0.0,
                ms: MultipleScattering::NONE,
                average: Rgb::ZERO,
            };
        }
        let (f90, ms) = self.specular();
        Paired {
            lobes: *self,
            f90,
            ms,
            average: self.specular_albedo(f90, &ms, average(self.roughness)),
        }
    }
}

impl Paired {
    /// The terms of local direction `w` (either side of a pair).
    pub fn side(&self, w: Vec3) -> Side {
        self.lobes.side_from(self.f90, &self.ms, w)
    }

    /// [`Lobes::eval_local`]`(wo, wi)`, with `o` and `i` their [`Paired::side`]s.
    pub fn eval(&self, wo: Vec3, o: &Side, wi: Vec3, i: &Side) -> Rgb {
        let (d, s) = self.eval_split(wo, o, wi, i);
        d + s
    }

    /// [`Lobes::eval_split_local`]`(wo, wi)`, with `o` and `i` their [`Paired::side`]s.
    pub fn eval_split(&self, wo: Vec3, o: &Side, wi: Vec3, i: &Side) -> (Rgb, Rgb) {
        let l = &self.lobes;
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return (Rgb::ZERO, Rgb::ZERO);
        }
        if l.lambert_only() {
            return (l.diffuse * FRAC_1_PI, Rgb::ZERO);
        }
        l.split_value(
            self.f90,
            &self.ms,
            wo,
            wi,
            (o.e.0, i.e.0),
            || (o.specular, i.specular, self.average),
            || (o.coat, i.coat),
        )
    }

    /// [`Lobes::pdf_local`]`(wo, wi)`, with `o` the [`Paired::side`] of `wo`.
    pub fn pdf(&self, wo: Vec3, o: &Side, wi: Vec3) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        self.lobes.pdf_with(o.weights, wo, wi)
    }
}

impl Bsdf {
    /// The BSDF of `lobes` and `transmission` in `frame`, `ng` on the outgoing side.
    pub fn new(frame: Frame, ng: Vec3, lobes: Lobes, transmission: Transmission) -> Self {
        Self {
            frame,
            ng,
            lobes,
            transmission,
            terms: lobes.terms(),
        }
    }

    /// The same BSDF on a surface moved by an affine map whose linear part is `linear`
    /// (`normals`: its inverse transpose): tangents go by the map, normals by its inverse
    /// transpose; the lobes (and their kept terms) are the same.
    pub(crate) fn moved(&self, linear: glam::Mat3, normals: glam::Mat3) -> Self {
        let n = (normals * self.frame.n).normalize_or_zero();
        Self {
            frame: Frame::from_normal_tangent(n, linear * self.frame.s),
            ng: (normals * self.ng).normalize_or_zero(),
            ..*self
        }
    }

    /// True when both directions are on the outgoing side of the geometric surface.
    fn same_side(&self, wo: Vec3, wi: Vec3) -> bool {
        wo.dot(self.ng) > 0.0 && wi.dot(self.ng) > 0.0
    }

    /// Weight of the lobes (the non-delta part).
    fn lobes_weight(&self) -> f32 {
        1.0 - self.transmission.weight
    }

    /// False when [`Bsdf::sample`] ignores its `u_lobe` (one lobe only: plain Lambert, no
    /// dielectric): the caller need not draw it.
    pub fn picks_lobe(&self) -> bool {
        self.transmission.weight > 0.0 || !self.lobes.lambert_only()
    }

    /// True when some of the BSDF is not a delta (another vertex can connect to it).
    pub fn has_non_delta(&self) -> bool {
        self.lobes_weight() > 0.0
    }

    /// `w` in the shading frame when it lies on the outgoing side of the geometric surface
    /// (where the lobes can reflect), else `None`: with [`Bsdf::eval_local`], the parts of
    /// [`Bsdf::eval`] for evaluating many pairs of few directions.
    pub fn to_local_above(&self, w: Vec3) -> Option<Vec3> {
        (w.dot(self.ng) > 0.0).then(|| self.frame.to_local(w))
    }

    /// [`Paired`] evaluation of the lobes, and the weight [`Bsdf::eval_local`] and
    /// [`Bsdf::pdf_local`] scale the lobes' answers by.
    pub fn paired(&self) -> (Paired, f32) {
        (self.lobes.paired(), self.lobes_weight())
    }

    /// [`Bsdf::eval`] of directions both [`Bsdf::to_local_above`] gave.
    pub fn eval_local(&self, wo: Vec3, wi: Vec3) -> Rgb {
        self.lobes.eval_local_terms(&self.terms, wo, wi) * self.lobes_weight()
    }

    /// [`Bsdf::pdf`] of directions both [`Bsdf::to_local_above`] gave.
    pub fn pdf_local(&self, wo: Vec3, wi: Vec3) -> f32 {
        self.lobes.pdf_local_terms(&self.terms, wo, wi) * self.lobes_weight()
    }

    /// BSDF value for world directions (the lobes; the dielectric's delta events have none).
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Rgb {
        if !self.same_side(wo, wi) {
            return Rgb::ZERO;
        }
        self.lobes.eval_local_terms(
            &self.terms,
            self.frame.to_local(wo),
            self.frame.to_local(wi),
        ) * self.lobes_weight()
    }

    /// [`Bsdf::eval`] and [`Bsdf::pdf`] of the same pair of directions, taken to the local
    /// frame once.
    pub fn eval_pdf(&self, wo: Vec3, wi: Vec3) -> (Rgb, f32) {
        if !self.same_side(wo, wi) {
            return (Rgb::ZERO, 0.0);
        }
        let (wo, wi) = (self.frame.to_local(wo), self.frame.to_local(wi));
        let w = self.lobes_weight();
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return (Rgb::ZERO * w, 0.0 * w);
        }
        // `wo`'s table lookups once, for the value and the density.
        let (l, t) = (&self.lobes, &self.terms);
        let o = l.side_with(t, wo);
        (
            l.eval_local_side(t, wo, &o, wi) * w,
            l.pdf_with(o.weights, wo, wi) * w,
        )
    }

    /// The diffuse share of the BSDF value for world directions, per channel (0 where the
    /// BSDF is black).
    pub fn diffuse_share(&self, wo: Vec3, wi: Vec3) -> Rgb {
        if !self.same_side(wo, wi) {
            return Rgb::ZERO;
        }
        let (d, s) = self.lobes.eval_split_terms(
            &self.terms,
            self.frame.to_local(wo),
            self.frame.to_local(wi),
        );
        diffuse_share_of(d, s)
    }

    /// Density of sampling world direction `wi` from `wo` (by the lobes).
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if !self.same_side(wo, wi) {
            return 0.0;
        }
        self.lobes.pdf_local_terms(
            &self.terms,
            self.frame.to_local(wo),
            self.frame.to_local(wi),
        ) * self.lobes_weight()
    }

    /// [`Bsdf::pdf`]`(a, b)` and `(b, a)` of two directions [`Bsdf::to_local_above`] gave
    /// (`None`: below the geometric surface, where both are 0), bit for bit.
    pub fn pdfs_local(&self, a: Option<Vec3>, b: Option<Vec3>) -> (f32, f32) {
        let (Some(a), Some(b)) = (a, b) else {
            return (0.0, 0.0);
        };
        let w = self.lobes_weight();
        (
            self.lobes.pdf_local_terms(&self.terms, a, b) * w,
            self.lobes.pdf_local_terms(&self.terms, b, a) * w,
        )
    }

    /// Samples a world direction: the dielectric with its weight, else the lobes.
    pub fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2) -> Option<BsdfSample> {
        let t = self.transmission;
        if t.weight > 0.0 && u_lobe < t.weight {
            // Where wo is above the geometry but below the shading normal (silhouettes of
            // smooth-shaded meshes), the interface is the geometric one.
            let frame = if wo.dot(self.frame.n) > 0.0 {
                self.frame
            } else {
                Frame::from_normal(self.ng)
            };
            let e = super::dielectric::sample(frame.to_local(wo), t.eta, u_lobe / t.weight)?;
            let wi = frame.to_world(e.wi);
            // Reflection stays on wo's side of the geometry, refraction crosses it.
            let side = wi.dot(self.ng);
            if (e.refracted && side >= 0.0) || (!e.refracted && side <= 0.0) {
                return None;
            }
            let pdf = t.weight * e.probability;
            let cos = self.cos(wi);
            if !(cos > 0.0 && pdf > 0.0) {
                return None;
            }
            return Some(BsdfSample {
                wi,
                f: Rgb::splat(e.weight * pdf / cos),
                pdf,
                delta: true,
                eta: e.eta,
            });
        }
        let u_lobe = if t.weight > 0.0 {
            ((u_lobe - t.weight) / (1.0 - t.weight)).clamp(0.0, 0.999_999)
        } else {
            u_lobe
        };
        let (wi_l, f, pdf) =
            self.lobes
                .sample_local_terms(&self.terms, self.frame.to_local(wo), u_lobe, u)?;
        let wi = self.frame.to_world(wi_l);
        if !self.same_side(wo, wi) {
            return None;
        }
        let w = self.lobes_weight();
        Some(BsdfSample {
            wi,
            f: f * w,
            pdf: pdf * w,
            delta: false,
            eta: 1.0,
        })
    }

    /// |cos| of `w` with the shading normal.
    pub fn cos(&self, w: Vec3) -> f32 {
        w.dot(self.frame.n).abs()
    }
}

/// The diffuse share, per channel, of a BSDF value split into its diffuse part `d` and its
/// specular part `s` (0 where the value is black).
pub fn diffuse_share_of(d: Rgb, s: Rgb) -> Rgb {
    let t = d + s;
    let share = |a: f32, b: f32| {
        if b > 0.0 {
            (a / b).clamp(0.0, 1.0)
        } else {
            0.0
        }
    };
    Rgb::new(share(d.x, t.x), share(d.y, t.y), share(d.z, t.z))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paired_evaluation_answers_as_one_pair_at_a_time_to_the_bit() {
        // Plain Lambert, GGX over a base, clearcoat, black base, rough and smooth; directions
        // above, grazing and below the surface.
        let mut s = 3u32;
        let mut r = move || {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            s as f32 / u32::MAX as f32
        };
        let mut compared = 0;
        for m in 0..60 {
            let lobes = Lobes {
                diffuse: if m % 5 == 0 {
                    Rgb::ZERO
                } else {
                    Rgb::new(r(), r(), r())
                },
                f0: if m % 4 == 0 {
                    Rgb::ZERO
                } else {
                    Rgb::splat(0.04 + 0.9 * r())
                },
                roughness: r(),
                clearcoat: if m % 3 == 0 { r() } else { 0.0 },
                clearcoat_roughness: r(),
            };
            let paired = lobes.paired();
            for _ in 0..50 {
                let mut dir = || {
                    let (x, y, z) = (r() - 0.5, r() - 0.5, r() * 1.2 - 0.1);
                    Vec3::new(x, y, z).normalize()
                };
                let (wo, wi) = (dir(), dir());
                let (o, i) = (paired.side(wo), paired.side(wi));
                let (d, sp) = lobes.eval_split_local(wo, wi);
                let (pd, ps) = paired.eval_split(wo, &o, wi, &i);
                assert_eq!(
                    d.to_array().map(f32::to_bits),
                    pd.to_array().map(f32::to_bits)
                );
                assert_eq!(
                    sp.to_array().map(f32::to_bits),
                    ps.to_array().map(f32::to_bits)
                );
                let (e, pe) = (lobes.eval_local(wo, wi), paired.eval(wo, &o, wi, &i));
                assert_eq!(
                    e.to_array().map(f32::to_bits),
                    pe.to_array().map(f32::to_bits)
                );
                assert_eq!(
                    lobes.pdf_local(wo, wi).to_bits(),
                    paired.pdf(wo, &o, wi).to_bits()
                );
                // A BSDF's kept terms (`Bsdf::new`) answer as the one-call methods do.
                let bsdf = Bsdf::new(
                    Frame::from_normal(Vec3::Z),
                    Vec3::Z,
                    lobes,
                    Transmission::default(),
                );
                assert_eq!(
                    bsdf.eval_local(wo, wi).to_array().map(f32::to_bits),
                    e.to_array().map(f32::to_bits)
                );
                assert_eq!(
                    bsdf.pdf_local(wo, wi).to_bits(),
                    lobes.pdf_local(wo, wi).to_bits()
                );
                let (u_lobe, u) = (r(), Vec2::new(r(), r()));
                let ours = bsdf.sample(wo, u_lobe, u).map(|b| (b.wi, b.f, b.pdf));
                let theirs = lobes.sample_local(wo, u_lobe, u);
                assert_eq!(
                    ours.map(|(w, f, p)| (w.to_array(), f.to_array(), p.to_bits())),
                    theirs.map(|(w, f, p)| (w.to_array(), f.to_array(), p.to_bits()))
                );
                // A sample's value and density (which share `wo`'s lookups) are the one-call
                // methods' for its direction; so are next-event estimation's.
                if let Some((wi, f, p)) = theirs {
                    assert_eq!(
                        f.to_array().map(f32::to_bits),
                        lobes.eval_local(wo, wi).to_array().map(f32::to_bits)
                    );
                    assert_eq!(p.to_bits(), lobes.pdf_local(wo, wi).to_bits());
                }
                let (f, p) = bsdf.eval_pdf(wo, wi);
                assert_eq!(
                    f.to_array().map(f32::to_bits),
                    bsdf.eval_local(wo, wi).to_array().map(f32::to_bits)
                );
                assert_eq!(p.to_bits(), bsdf.pdf_local(wo, wi).to_bits());
                compared += (e != Rgb::ZERO) as u32;
            }
        }
        assert!(compared > 1000, "{compared} non-black pairs");
    }
}
