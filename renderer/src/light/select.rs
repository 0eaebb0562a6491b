//! Choosing a light in proportion to its power, in constant time: Walker's alias method, with
//! Vose's construction ("A Linear Algorithm for Generating Random Numbers with a Given
//! Distribution", IEEE TSE 1991).
//!
//! The table has one column per light. Column `i` keeps itself with probability `prob`, else it
//! gives its alias, a light with more than its share: every column holds exactly `1/n` of the
//! probability. One uniform number picks both the column (`⌊u·n⌋`) and the coin (the fraction
//! left), `u·n` formed exactly in `f64`.

use crate::geometry::luminance;

use super::{Light, SceneSphere};

/// One column of the alias table.
#[derive(Clone, Copy, Debug)]
struct Column {
    /// Chance that the column keeps its own light (the coin is below it).
    prob: f32,
    /// The light it gives otherwise (its own index when `prob` is 1).
    alias: u32,
}

/// A discrete distribution over the frame's lights by emitted power.
#[derive(Clone, Debug, Default)]
pub struct LightSelector {
    table: Vec<Column>,
    pmf: Vec<f32>,
}

impl LightSelector {
    pub fn new(lights: &[Light], sphere: &SceneSphere) -> Self {
        Self::from_powers(lights.iter().map(|l| luminance(l.power(sphere))).collect())
    }

    /// Picks lights in proportion to `power` (one luminance per light; negative, NaN and
    /// infinite powers count as 0).
    pub fn from_powers(power: Vec<f32>) -> Self {
        let power: Vec<f32> = power
            .into_iter()
            .map(|p| if p.is_finite() { p.max(0.0) } else { 0.0 })
            .collect();
        let total: f32 = power.iter().sum();
        let pmf: Vec<f32> = if total.is_infinite() {
            // Finite powers whose f32 sum overflows: normalise in f64.
            let total: f64 = power.iter().map(|&p| f64::from(p)).sum();
            power
                .iter()
                .map(|&p| (f64::from(p) / total) as f32)
                .collect()
        } else if !(total > 0.0) {
            // All black (or no lights): uniform, so every light can still be chosen.
            let n = power.len().max(1) as f32;
            vec![1.0 / n; power.len()]
        } else {
            power.iter().map(|p| p / total).collect()
        };
        let table = alias_table(&pmf);
        Self { table, pmf }
    }

    /// Picks a light with `u` in [0, 1): its index and probability. Lights of zero probability
    /// are never picked, whatever `u` (NaN and values outside [0, 1) included).
    pub fn sample(&self, u: f32) -> Option<(usize, f32)> {
        let n = self.table.len();
        if n == 0 {
            return None;
        }
        // u·n is exact in f64 (a 24-bit mantissa times an index), so the coin is the exact
        // fraction of u's position within its column: u stays one stratified number.
        let x = f64::from(u.max(0.0)) * n as f64;
        // The cast saturates; u ≥ 1 lands in the last column with a coin ≥ 1 (its alias).
        // (Through u32, which x86-64 converts to in a few instructions, usize in a dozen: the
        // same column for any table of fewer than 2³² lights.)
        let col = (x as u32 as usize).min(n - 1);
        let c = self.table[col];
        let i = if x - (col as f64) < f64::from(c.prob) {
            col
        } else {
            c.alias as usize
        };
        Some((i, self.pmf[i]))
    }

    /// Probability of choosing light `i`.
    pub fn pmf(&self, i: usize) -> f32 {
        self.pmf.get(i).copied().unwrap_or(0.0)
    }
}

/// Vose's alias table for `pmf` (normalised here, in f64); empty when nothing has probability.
fn alias_table(pmf: &[f32]) -> Vec<Column> {
    let n = pmf.len();
    let sum: f64 = pmf.iter().map(|&p| f64::from(p)).sum();
    if n == 0 || !(sum > 0.0) {
        return Vec::new();
    }
    // Each light's probability in units of one column.
    let mut scaled: Vec<f64> = pmf.iter().map(|&p| f64::from(p) * n as f64 / sum).collect();
    let mut table = vec![
        Column {
            prob: 1.0,
            alias: 0,
        };
        n
    ];
    let (mut small, mut large): (Vec<u32>, Vec<u32>) =
        (0..n as u32).partition(|&i| scaled[i as usize] < 1.0);
    while let (Some(&s), Some(&l)) = (small.last(), large.last()) {
        small.pop();
        table[s as usize] = Column {
            prob: scaled[s as usize].clamp(0.0, 1.0) as f32,
            alias: l,
        };
        // The large light fills the rest of column s.
        scaled[l as usize] = (scaled[l as usize] + scaled[s as usize]) - 1.0;
        if scaled[l as usize] < 1.0 {
            large.pop();
            small.push(l);
        }
    }
    // What is left holds a whole column up to rounding. A light of zero probability can only be
    // left by a rounding error of a whole column; it would give its column to the likeliest.
    let likeliest = (0..n)
        .max_by(|&a, &b| pmf[a].total_cmp(&pmf[b]))
        .unwrap_or(0) as u32;
    for i in small.into_iter().chain(large) {
        table[i as usize] = if pmf[i as usize] > 0.0 {
            Column {
                prob: 1.0,
                alias: i,
            }
        } else {
            Column {
                prob: 0.0,
                alias: likeliest,
            }
        };
    }
    table
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::light::LightShapeKind;
    use glam::Vec3;

    const SPHERE: SceneSphere = SceneSphere {
        center: Vec3::ZERO,
        radius: 1.0,
    };

    /// A point light of luminous power `p` (radiance is intensity: power = 4π · I).
    fn light_of_power(p: f32) -> Light {
        Light {
            shape: LightShapeKind::Point {
                position: Vec3::ZERO,
            },
            radiance: Vec3::splat(p / (4.0 * std::f32::consts::PI)),
            path: String::new(),
        }
    }

    /// Powers like a lit set's: a dominant sun, a few area lights, black lights (zero, and two
    /// broken ones whose power is not finite) and a mesh of 200 emissive triangles whose sizes
    /// span three decades.
    fn scene_like() -> Vec<Light> {
        let mut lights = vec![light_of_power(5000.0)];
        lights.extend([30.0, 12.0, 0.0, 45.0, 0.0, 7.5].map(light_of_power));
        let mut nan = light_of_power(1.0);
        nan.radiance = Vec3::splat(f32::NAN);
        let mut inf = light_of_power(1.0);
        inf.radiance = Vec3::splat(f32::INFINITY);
        lights.extend([nan, inf]);
        lights.extend((0..200).map(|k| light_of_power(0.01 * 1000f32.powf(k as f32 / 199.0))));
        lights.extend([0.0, 0.0].map(light_of_power));
        lights
    }

    /// Wilson–Hilferty z-score of Pearson's χ² of `counts` against `pmf` (bins expected below
    /// 5 pooled): about N(0, 1) when the counts follow `pmf`. A count where `pmf` is 0 is an
    /// infinite statistic.
    fn chi2_z(counts: &[u64], pmf: &[f64]) -> f64 {
        let draws: u64 = counts.iter().sum();
        let (mut chi2, mut dof, mut pooled_c, mut pooled_e) = (0.0, -1.0, 0.0, 0.0);
        for (&c, &p) in counts.iter().zip(pmf) {
            let e = p * draws as f64;
            if p == 0.0 {
                if c > 0 {
                    return f64::INFINITY;
                }
                continue;
            }
            if e < 5.0 {
                (pooled_c, pooled_e) = (pooled_c + c as f64, pooled_e + e);
                continue;
            }
            chi2 += (c as f64 - e).powi(2) / e;
            dof += 1.0;
        }
        if pooled_e > 0.0 {
            chi2 += (pooled_c - pooled_e).powi(2) / pooled_e;
            dof += 1.0;
        }
        let k: f64 = dof;
        let v = 2.0 / (9.0 * k);
        ((chi2 / k).cbrt() - (1.0 - v)) / v.sqrt()
    }

    /// SplitMix64's uniform f32s in [0, 1).
    fn uniforms(seed: u64) -> impl Iterator<Item = f32> {
        let mut s = seed;
        std::iter::repeat_with(move || {
            s = s.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = s;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            ((z ^ (z >> 31)) >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
        })
    }

    fn draw_counts(sel: &LightSelector, n: usize, draws: usize, seed: u64) -> Vec<u64> {
        let mut counts = vec![0u64; n];
        for u in uniforms(seed).take(draws) {
            let (i, p) = sel.sample(u).expect("a light");
            assert_eq!(p, sel.pmf(i));
            counts[i] += 1;
        }
        counts
    }

    /// The probability of each light that the table gives, exactly (in f64).
    fn table_probabilities(sel: &LightSelector) -> Vec<f64> {
        let n = sel.table.len();
        let mut p = vec![0.0; n];
        for (i, c) in sel.table.iter().enumerate() {
            p[i] += f64::from(c.prob) / n as f64;
            p[c.alias as usize] += (1.0 - f64::from(c.prob)) / n as f64;
        }
        p
    }

    #[test]
    fn pmf_by_power_and_sums_to_one() {
        let lights = scene_like();
        let sel = LightSelector::new(&lights, &SPHERE);
        let total: f64 = lights
            .iter()
            .map(|l| f64::from(luminance(l.power(&SPHERE))))
            .filter(|p| p.is_finite())
            .sum();
        let mut sum = 0.0;
        for (i, l) in lights.iter().enumerate() {
            let p = f64::from(luminance(l.power(&SPHERE)));
            let want = if p.is_finite() { p / total } else { 0.0 };
            assert!(
                (f64::from(sel.pmf(i)) - want).abs() <= 1e-6 * want,
                "light {i}"
            );
            sum += f64::from(sel.pmf(i));
        }
        assert!((sum - 1.0).abs() < 1e-6, "pmf sums to {sum}");
        assert_eq!(sel.pmf(lights.len()), 0.0);
        // The table gives each light its pmf, and a black light nothing.
        for (i, p) in table_probabilities(&sel).into_iter().enumerate() {
            let want = f64::from(sel.pmf(i));
            assert!(
                (p - want).abs() <= 1e-6 * want,
                "light {i}: table {p}, pmf {want}"
            );
            if want == 0.0 {
                assert_eq!(p, 0.0, "black light {i}");
            }
        }
    }

    #[test]
    fn draws_follow_the_pmf_chi2() {
        let lights = scene_like();
        let sel = LightSelector::new(&lights, &SPHERE);
        let pmf: Vec<f64> = (0..lights.len()).map(|i| f64::from(sel.pmf(i))).collect();
        let counts = draw_counts(&sel, lights.len(), 2_000_000, 7);
        for (i, &c) in counts.iter().enumerate() {
            if pmf[i] == 0.0 {
                assert_eq!(c, 0, "black light {i} was chosen");
            }
        }
        let z = chi2_z(&counts, &pmf);
        assert!(z < 4.0, "χ² z-score {z} (p < 3e-5)");

        // Negative controls: the same test must reject a wrong distribution.
        let uniform = vec![1.0 / lights.len() as f64; lights.len()];
        let z = chi2_z(&counts, &uniform);
        assert!(z > 4.0, "χ² accepts the uniform pmf: z {z}");
        // A corrupted table: the coins of two columns of very different odds swapped.
        let mut bad = sel.clone();
        let (lo, hi) = {
            let by_prob = |a: &usize, b: &usize| bad.table[*a].prob.total_cmp(&bad.table[*b].prob);
            let mid = (0..bad.table.len()).filter(|&i| bad.table[i].alias as usize != i);
            let lo = mid
                .clone()
                .filter(|&i| bad.table[i].prob > 0.0)
                .min_by(by_prob);
            (lo.unwrap(), mid.max_by(by_prob).unwrap())
        };
        assert!(bad.table[hi].prob - bad.table[lo].prob > 0.3);
        let (a, b) = (bad.table[lo].prob, bad.table[hi].prob);
        (bad.table[lo].prob, bad.table[hi].prob) = (b, a);
        let z = chi2_z(&draw_counts(&bad, lights.len(), 2_000_000, 7), &pmf);
        assert!(z > 4.0, "χ² accepts a corrupted table: z {z}");
        // Two triangles' pmf swapped (of powers 1.3 and 2.7).
        let mut swapped = pmf.clone();
        swapped.swap(150, 170);
        let z = chi2_z(&counts, &swapped);
        assert!(z > 4.0, "χ² accepts two pmf entries swapped: z {z}");
    }

    #[test]
    fn a_uniform_grid_of_u_reproduces_the_pmf() {
        // Each light's share of [0, 1) is its own column's kept part plus the parts of the
        // columns it is the alias of: a grid of G midpoints counts each piece to within 1/G.
        let lights = scene_like();
        let sel = LightSelector::new(&lights, &SPHERE);
        let grid = 1u32 << 20;
        let mut counts = vec![0u64; lights.len()];
        for k in 0..grid {
            let u = (k as f32 + 0.5) / grid as f32;
            counts[sel.sample(u).unwrap().0] += 1;
        }
        for (i, &c) in counts.iter().enumerate() {
            let pieces = usize::from(sel.table[i].prob > 0.0)
                + sel
                    .table
                    .iter()
                    .enumerate()
                    .filter(|&(k, col)| col.alias as usize == i && k != i && col.prob < 1.0)
                    .count();
            let err = (c as f64 / grid as f64 - f64::from(sel.pmf(i))).abs();
            assert!(
                err <= pieces as f64 / grid as f64 + 1e-6 * f64::from(sel.pmf(i)),
                "light {i}: {c} of {grid} for pmf {}, {pieces} pieces",
                sel.pmf(i)
            );
            if sel.pmf(i) == 0.0 {
                assert_eq!(c, 0);
            } else {
                assert!(pieces >= 1);
            }
        }
        // Most lights own one piece: the stratification of u carries over to them.
        let one = (0..lights.len())
            .filter(|&i| {
                sel.table
                    .iter()
                    .enumerate()
                    .all(|(k, c)| k == i || c.alias as usize != i || c.prob >= 1.0)
            })
            .count();
        assert!(one > lights.len() * 3 / 4, "{one} lights of one piece");
    }

    #[test]
    fn edge_values_of_u_and_degenerate_sets() {
        let lights = scene_like();
        let sel = LightSelector::new(&lights, &SPHERE);
        let below_one = 1.0 - f32::EPSILON / 2.0;
        for u in [
            0.0,
            -0.0,
            1e-30,
            below_one,
            1.0,
            2.0,
            -1.0,
            f32::NAN,
            f32::INFINITY,
        ] {
            let (i, p) = sel.sample(u).expect("a light");
            assert!(p > 0.0 && p == sel.pmf(i), "u = {u}: light {i}, pmf {p}");
        }
        // No lights.
        let none = LightSelector::new(&[], &SPHERE);
        assert!(none.sample(0.5).is_none() && none.pmf(0) == 0.0);
        assert!(LightSelector::default().sample(0.5).is_none());
        // One light: always it, with probability 1.
        let one = LightSelector::new(&[light_of_power(3.0)], &SPHERE);
        for u in uniforms(1).take(1000) {
            assert_eq!(one.sample(u), Some((0, 1.0)));
        }
        // All black: uniform, every light reachable.
        let black = LightSelector::new(&[0.0, 0.0, 0.0].map(light_of_power), &SPHERE);
        let got: Vec<usize> = [0.1, 0.5, 0.9].map(|u| black.sample(u).unwrap().0).to_vec();
        assert_eq!(got, [0, 1, 2]);
        assert_eq!(black.pmf(1), 1.0 / 3.0);
        // Powers whose f32 sum overflows still give a distribution.
        let huge = LightSelector::new(&[3e38, 3e38, 0.0].map(light_of_power), &SPHERE);
        assert!((huge.pmf(0) - 0.5).abs() < 1e-6 && huge.pmf(2) == 0.0);
        assert!(huge.sample(0.99).is_some_and(|(i, _)| i < 2));
        // One light with all the power among many black ones.
        let mut lone = vec![light_of_power(0.0); 999];
        lone.push(light_of_power(1.0));
        let lone = LightSelector::new(&lone, &SPHERE);
        for u in uniforms(2).take(10_000) {
            assert_eq!(lone.sample(u), Some((999, 1.0)));
        }
    }
}

/// The path tracer on a scene of many lights, for the selector's share of its time (ignored:
/// a measurement, run with `cargo test -p renderer --release --lib many_lights -- --ignored
/// --nocapture`).
#[cfg(test)]
mod many_lights {
    use glam::DAffine3;

    use crate::integrator::{IntegratorKind, RenderSettings, render_frame};
    use crate::scene::{Animated, Input, SceneDesc};
    use crate::scenes;
    use crate::world::{FrameOptions, Scene};

    /// The Cornell box with its emissive panel (2 triangle lights), a RectLight, and a glowing
    /// UV ball of 6,240 emissive triangles (their areas, so their powers, span ~60×) hanging
    /// in it: 6,243 lights.
    pub(crate) fn many_lights_box() -> SceneDesc {
        let mut s = scenes::cornell_box(false);
        let mut rect = scenes::cornell_box(true);
        s.lights.append(&mut rect.lights);
        let mut glow = scenes::lambert("/Looks/Glow", [0.0; 3]);
        glow.emissive_color = Input::Constant([0.4, 0.3, 0.2]);
        s.materials.push(glow);
        let m = s.materials.len() as u32 - 1;
        scenes::add(
            &mut s,
            scenes::sphere("/Lights/Ball", 0.12, 40, 80),
            Some(m),
        );
        s.objects.last_mut().unwrap().transform =
            Animated::Static(DAffine3::from_translation([0.3, 0.7, 0.6].into()));
        s
    }

    fn cpu_seconds() -> f64 {
        let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
        let rest = stat.rsplit(')').next().unwrap_or("");
        let f: Vec<f64> = rest
            .split_whitespace()
            .map(|x| x.parse().unwrap_or(0.0))
            .collect();
        (f[11] + f[12]) / 100.0
    }

    #[test]
    #[ignore]
    fn many_lights_throughput() {
        let resolution = [320, 240];
        let spp = 16;
        let mut d = many_lights_box();
        d.render.resolution = resolution;
        let scene = Scene::new(d);
        let frame = scene.frame(0, &FrameOptions { resolution });
        let settings = RenderSettings {
            spp,
            integrator: IntegratorKind::Pt,
            ..RenderSettings::default()
        };
        let samples = f64::from(resolution[0] * resolution[1] * spp);
        let (mut rates, mut cpu_rates) = (Vec::new(), Vec::new());
        let (mut checksum, mut mean) = (0u64, 0.0);
        for _ in 0..3 {
            let (t, c) = (std::time::Instant::now(), cpu_seconds());
            let image = render_frame(&frame, &settings, &|_, _| {});
            cpu_rates.push(samples / (cpu_seconds() - c) / 1e6);
            rates.push(samples / t.elapsed().as_secs_f64() / 1e6);
            let beauty = image.film.beauty();
            mean = beauty
                .iter()
                .map(|p| f64::from(p.x + p.y + p.z))
                .sum::<f64>()
                / (3 * beauty.len()) as f64;
            checksum = 0xcbf2_9ce4_8422_2325;
            for p in beauty {
                for b in p.to_array().iter().flat_map(|c| c.to_bits().to_le_bytes()) {
                    checksum = (checksum ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
                }
            }
        }
        rates.sort_by(f64::total_cmp);
        cpu_rates.sort_by(f64::total_cmp);
        println!(
            "many lights ({} lights) PT 320x240 16 spp: {:.3} M samples/s, {:.3} M samples per \
             CPU second (medians of 3), image mean {mean:.5}, image {checksum:016x}",
            frame.lights.len(),
            rates[1],
            cpu_rates[1]
        );
    }

    /// Nanoseconds per `LightSelector::sample` on the scene's 6,243 lights, against a binary
    /// search of their CDF (the selector before the alias table).
    #[test]
    #[ignore]
    fn selector_sample_timing() {
        let d = many_lights_box();
        let scene = Scene::new(d);
        let frame = scene.frame(
            0,
            &FrameOptions {
                resolution: [16, 16],
            },
        );
        let sel = &frame.selector;
        let n = frame.lights.len();
        let mut acc = 0.0;
        let cdf: Vec<f32> = (0..n)
            .map(|i| {
                acc += sel.pmf(i);
                acc
            })
            .collect();
        let cdf_sample = |u: f32| {
            let total = cdf[n - 1];
            let i = cdf.partition_point(|&c| c <= u * total).min(n - 1);
            (i, sel.pmf(i))
        };
        let draws = 20_000_000u32;
        let us: Vec<f32> = (0..draws)
            .map(|k| ((k.wrapping_mul(0x9e37_79b9) >> 8) as f32) / (1u32 << 24) as f32)
            .collect();
        for _ in 0..2 {
            let t = std::time::Instant::now();
            let mut sum = 0usize;
            for &u in &us {
                sum += sel.sample(u).unwrap().0;
            }
            let selector = t.elapsed().as_secs_f64() * 1e9 / f64::from(draws);
            let t = std::time::Instant::now();
            let mut sum2 = 0usize;
            for &u in &us {
                sum2 += cdf_sample(u).0;
            }
            let search = t.elapsed().as_secs_f64() * 1e9 / f64::from(draws);
            println!(
                "{n} lights: LightSelector::sample {selector:.2} ns, CDF binary search \
                 {search:.2} ns ({sum} {sum2})"
            );
        }
    }
}
