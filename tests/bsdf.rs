//! Independent statistical and closed-form checks of the glossy BSDFs: the GGX visible-normal
//! sampler ([`Ggx::sample_visible`]), the glTF metallic-roughness BRDF ([`MetalRough`]) and the
//! Walter et al. 2007 rough dielectric ([`RoughDielectric`]), plus the world-space wrappers of
//! [`Material`].
//!
//! * Sampling densities are checked with pbrt-v4's chi-square goodness-of-fit test: sampled
//!   directions are binned in θ × φ, expected counts are N ∫_cell pdf dω by adaptive Simpson
//!   quadrature, cells expecting fewer than 5 are pooled, and samples a sampler rejects
//!   (`None`) go to a "lost" bin expecting N (1 − ∫ pdf). The p-value is the regularised upper
//!   incomplete gamma function; a case fails below 0.01 / (number of cases) (Bonferroni).
//! * Estimators are checked for internal consistency (weight = f |cos θ_i| / pdf), reciprocity
//!   (Helmholtz for reflection, Veach's generalised form f/η² for refraction), energy
//!   (white furnace), the tabulated lobe albedos, and closed forms.
//!
//! Every bound below comes from a sample count (3σ of a Monte Carlo mean, a chi-square
//! significance level) or from a quadrature / f32 rounding error, never from the code under
//! test. Run with `--nocapture` to see the measured numbers.

use std::f64::consts::PI;

use glam::Vec3;
use photonmap::Spectrum;
use photonmap::materials::bsdf::Material;
use photonmap::materials::glossy::{GlossyLobe, GlossySample, MetalRough, RoughDielectric};
use photonmap::materials::microfacet::Ggx;
use photonmap::materials::optics::{TransportMode, fresnel_dielectric};
use photonmap::util::rng::{Domain, Rng};

/// Samples per chi-square case and per Monte Carlo estimate.
const N: usize = 200_000;
/// Family-wise significance of each chi-square test (split over its cases by Bonferroni).
const SIGNIFICANCE: f64 = 0.01;

fn rng(case: u64) -> Rng {
    Rng::new(0x0B5D_F7E5, Domain::Pixel, case)
}

/// Unit direction at polar angle θ (from +Z) and azimuth φ.
fn dir(theta: f64, phi: f64) -> Vec3 {
    let (s, c) = theta.sin_cos();
    Vec3::new((s * phi.cos()) as f32, (s * phi.sin()) as f32, c as f32)
}

/// A viewing direction with cosine `cos_o`, at an azimuth off the x axis so that the
/// samplers' tangent frames are exercised in general position.
fn view(cos_o: f32) -> Vec3 {
    dir((cos_o as f64).acos(), 0.7)
}

/// Uniform direction on the upper hemisphere.
fn upper(r: &mut Rng) -> Vec3 {
    let u = r.uniform2();
    let z = 1.0 - u.x;
    let s = (1.0 - z * z).max(0.0).sqrt();
    let phi = std::f32::consts::TAU * u.y;
    Vec3::new(s * phi.cos(), s * phi.sin(), z).normalize()
}

fn mirror_z(v: Vec3) -> Vec3 {
    Vec3::new(v.x, v.y, -v.z)
}

fn rel_err(a: f32, b: f32) -> f32 {
    (a - b).abs() / a.abs().max(b.abs()).max(f32::MIN_POSITIVE)
}

// ---------------------------------------------------------------------------------------
// Chi-square machinery.

/// One-dimensional adaptive Simpson quadrature (absolute tolerance `eps`, at most `depth`
/// bisections).
fn simpson(f: &dyn Fn(f64) -> f64, a: f64, b: f64, eps: f64, depth: u32) -> f64 {
    let (fa, fm, fb) = (f(a), f(0.5 * (a + b)), f(b));
    let whole = (b - a) / 6.0 * (fa + 4.0 * fm + fb);
    simpson_rec(f, [a, b], [fa, fm, fb], whole, eps, depth)
}

fn simpson_rec(
    f: &dyn Fn(f64) -> f64,
    [a, b]: [f64; 2],
    [fa, fm, fb]: [f64; 3],
    whole: f64,
    eps: f64,
    depth: u32,
) -> f64 {
    let m = 0.5 * (a + b);
    let (lm, rm) = (0.5 * (a + m), 0.5 * (m + b));
    let (flm, frm) = (f(lm), f(rm));
    let left = (m - a) / 6.0 * (fa + 4.0 * flm + fm);
    let right = (b - m) / 6.0 * (fm + 4.0 * frm + fb);
    let delta = left + right - whole;
    if depth == 0 || delta.abs() <= 15.0 * eps {
        return left + right + delta / 15.0;
    }
    simpson_rec(f, [a, m], [fa, flm, fm], left, 0.5 * eps, depth - 1)
        + simpson_rec(f, [m, b], [fm, frm, fb], right, 0.5 * eps, depth - 1)
}

/// A θ × φ histogram over the directions with θ < `theta_max` (π/2: the upper hemisphere,
/// π: the sphere).
struct Grid {
    n_theta: usize,
    n_phi: usize,
    theta_max: f64,
}

impl Grid {
    const HEMISPHERE: Grid = Grid {
        n_theta: 10,
        n_phi: 20,
        theta_max: PI / 2.0,
    };
    const SPHERE: Grid = Grid {
        n_theta: 20,
        n_phi: 20,
        theta_max: PI,
    };

    fn cells(&self) -> usize {
        self.n_theta * self.n_phi
    }

    /// The cell of `w`, or `None` outside the grid (θ > theta_max).
    fn cell(&self, w: Vec3) -> Option<usize> {
        let w = w.as_dvec3().normalize();
        let theta = w.z.clamp(-1.0, 1.0).acos();
        if theta > self.theta_max {
            return None;
        }
        let phi = w.y.atan2(w.x).rem_euclid(2.0 * PI);
        let i = ((theta / self.theta_max * self.n_theta as f64) as usize).min(self.n_theta - 1);
        let j = ((phi / (2.0 * PI) * self.n_phi as f64) as usize).min(self.n_phi - 1);
        Some(i * self.n_phi + j)
    }

    /// ∫_cell pdf dω for every cell: each cell split 4 × 4, then nested adaptive Simpson in
    /// θ and φ (tolerance 1e-9 per sub-cell, i.e. < 1e-4 expected samples per cell at N).
    fn integrate(&self, pdf: &dyn Fn(Vec3) -> f64) -> Vec<f64> {
        const SPLIT: usize = 4;
        const EPS: f64 = 1e-9;
        let dt = self.theta_max / (self.n_theta * SPLIT) as f64;
        let dp = 2.0 * PI / (self.n_phi * SPLIT) as f64;
        let mut out = vec![0.0; self.cells()];
        for i in 0..self.n_theta * SPLIT {
            for j in 0..self.n_phi * SPLIT {
                let (t0, p0) = (i as f64 * dt, j as f64 * dp);
                let inner = |t: f64| simpson(&|p: f64| pdf(dir(t, p)) * t.sin(), p0, p0 + dp, EPS / dt, 10);
                out[(i / SPLIT) * self.n_phi + j / SPLIT] += simpson(&inner, t0, t0 + dt, EPS, 10);
            }
        }
        out
    }
}

/// ln Γ(x), Lanczos (g = 7, 9 terms), |error| < 1e-15 for x > 0.5.
fn ln_gamma(x: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    let x = x - 1.0;
    let t = x + 7.5;
    let s = C[0] + (1..9).map(|k| C[k] / (x + k as f64)).sum::<f64>();
    0.5 * (2.0 * PI).ln() + (x + 0.5) * t.ln() - t + s.ln()
}

/// The regularised upper incomplete gamma function Q(a, x) (Numerical Recipes: the series
/// below a + 1, Lentz's continued fraction above).
fn gamma_q(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 1.0;
    }
    let front = (-x + a * x.ln() - ln_gamma(a)).exp();
    if x < a + 1.0 {
        let (mut ap, mut del, mut sum) = (a, 1.0 / a, 1.0 / a);
        for _ in 0..10_000 {
            ap += 1.0;
            del *= x / ap;
            sum += del;
            if del.abs() < sum.abs() * 1e-15 {
                break;
            }
        }
        1.0 - sum * front
    } else {
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..10_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-15 {
                break;
            }
        }
        front * h
    }
}

/// pbrt-v4's chi-square test of observed against expected counts (cells expecting < 5
/// pooled into one): the p-value, or an error for samples in a cell of zero probability.
fn chi2_p_value(obs: &[f64], exp: &[f64], n: usize) -> Result<(f64, usize), String> {
    let mut order: Vec<usize> = (0..obs.len()).collect();
    order.sort_by(|&a, &b| exp[a].total_cmp(&exp[b]));
    let (mut pooled_exp, mut pooled_obs, mut chsq, mut dof) = (0.0, 0.0, 0.0, 0usize);
    for &k in &order {
        if exp[k] <= 0.0 {
            if obs[k] > n as f64 * 1e-5 {
                return Err(format!("{} samples in cell {k} of zero probability", obs[k]));
            }
        } else if exp[k] < 5.0 || (pooled_exp > 0.0 && pooled_exp < 5.0) {
            pooled_exp += exp[k];
            pooled_obs += obs[k];
        } else {
            chsq += (obs[k] - exp[k]).powi(2) / exp[k];
            dof += 1;
        }
    }
    if pooled_exp > 0.0 || pooled_obs > 0.0 {
        chsq += (pooled_obs - pooled_exp).powi(2) / pooled_exp;
        dof += 1;
    }
    let dof = dof.saturating_sub(1).max(1);
    Ok((gamma_q(dof as f64 / 2.0, chsq / 2.0), dof))
}

/// Runs one chi-square case: `sample` draws a direction (None: lost), `pdf` is its claimed
/// solid-angle density. Returns the p-value.
fn chi2_case(
    name: &str,
    grid: &Grid,
    seed: u64,
    mut sample: impl FnMut(&mut Rng) -> Option<Vec3>,
    pdf: impl Fn(Vec3) -> f64,
) -> Result<f64, String> {
    let cells = grid.cells();
    // Cells, then the "outside the grid" bin (probability 0), then the "lost" bin.
    let mut obs = vec![0.0; cells + 2];
    let mut r = rng(seed);
    for _ in 0..N {
        let k = match sample(&mut r) {
            Some(w) if w.is_finite() => grid.cell(w).unwrap_or(cells),
            Some(_) => return Err(format!("{name}: non-finite sample")),
            None => cells + 1,
        };
        obs[k] += 1.0;
    }
    let mut exp: Vec<f64> = grid.integrate(&pdf).into_iter().map(|p| p * N as f64).collect();
    let total = exp.iter().sum::<f64>() / N as f64;
    exp.push(0.0);
    exp.push(((1.0 - total) * N as f64).max(0.0));
    let (p, dof) = chi2_p_value(&obs, &exp, N).map_err(|e| format!("{name}: {e}"))?;
    println!(
        "chi2 {name}: p = {p:.4} (dof {dof}), ∫pdf = {total:.5}, lost {} (expected {:.1})",
        obs[cells + 1],
        exp[cells + 1]
    );
    Ok(p)
}

/// Runs all cases of one test and fails if any p-value is below the Bonferroni threshold.
fn assert_chi2(results: Vec<Result<f64, String>>) {
    let threshold = SIGNIFICANCE / results.len() as f64;
    for r in &results {
        match r {
            Ok(p) => assert!(*p >= threshold, "p = {p} < {threshold}: {results:?}"),
            Err(e) => panic!("{e}"),
        }
    }
}

/// Sampled visible normals follow D_wo(h) = G1(wo) max(0, wo·h) D(h) / cos θ_o: Heitz 2018's
/// sampler against the density it claims, in h space (the sampled h is binned directly, so
/// the density is d_visible itself). Also a negative control: the same test must reject
/// samples drawn at α 5% off the density's, proving the statistic has the power to fail.
#[test]
fn chi2_ggx_visible_normals() {
    let cases = [
        (0.05f32, 0.9f32),
        (0.05, 0.2),
        (0.3, 0.95),
        (0.3, 0.5),
        (0.8, 0.1),
        (1.0, 1.0),
    ];
    let results = cases
        .iter()
        .enumerate()
        .map(|(k, &(alpha, cos_o))| {
            let g = Ggx { alpha };
            let wo = if cos_o == 1.0 { Vec3::Z } else { view(cos_o) };
            chi2_case(
                &format!("ggx α {alpha} cos_o {cos_o}"),
                &Grid::HEMISPHERE,
                k as u64,
                |r| Some(g.sample_visible(wo, r.uniform2())),
                |h| g.d_visible(wo, h) as f64,
            )
        })
        .collect();
    assert_chi2(results);

    let (g, off) = (Ggx { alpha: 0.3 }, Ggx { alpha: 0.315 });
    let wo = view(0.5);
    let p = chi2_case(
        "negative control (α 0.315 vs 0.3)",
        &Grid::HEMISPHERE,
        100,
        |r| Some(off.sample_visible(wo, r.uniform2())),
        |h| g.d_visible(wo, h) as f64,
    )
    .unwrap();
    assert!(
        p < 1e-6,
        "the chi-square test failed to reject a 5% error in α: p = {p}"
    );
}

fn metal_rough(alpha: f32, metallic: f32) -> MetalRough {
    MetalRough {
        base: Spectrum::new(0.8, 0.5, 0.2),
        metallic,
        alpha,
        f0: Spectrum::splat(0.04),
        f90: 1.0,
    }
}

/// `MetalRough::sample` (lobe roulette by tabulated albedo, then cosine or visible-normal
/// sampling) is distributed as `MetalRough::pdf`, the mixture density it reports, including
/// the mass lost to specular samples reflected below the horizon.
#[test]
fn chi2_metal_rough() {
    let cases = [
        (0.05f32, 0.0f32, 0.8f32),
        (0.05, 1.0, 0.3),
        (0.3, 0.5, 0.6),
        (0.3, 0.0, 0.95),
        (0.8, 0.0, 0.2),
        (0.8, 1.0, 0.9),
        (0.8, 0.5, 0.1),
    ];
    let results = cases
        .iter()
        .enumerate()
        .map(|(k, &(alpha, metallic, cos_o))| {
            let b = metal_rough(alpha, metallic);
            let wo = view(cos_o);
            chi2_case(
                &format!("metal-rough α {alpha} m {metallic} cos_o {cos_o}"),
                &Grid::HEMISPHERE,
                10 + k as u64,
                |r| b.sample(wo, r.uniform(), r.uniform2()).map(|s| s.wi),
                |wi| b.pdf(wo, wi) as f64,
            )
        })
        .collect();
    assert_chi2(results);
}

/// `RoughDielectric::sample` (a visible normal, then reflection with probability F or
/// refraction) is distributed as `RoughDielectric::pdf` over the whole sphere: both lobes,
/// from outside (η 1.5) and inside (η 1/1.5, cos_o 0.3 beyond the critical angle so that
/// most microfacets reflect totally), with lost samples (refractions that leave on the
/// wrong side) in their own bin.
#[test]
fn chi2_rough_dielectric() {
    let mut cases = Vec::new();
    for eta in [1.5f32, 1.0 / 1.5] {
        for alpha in [0.1f32, 0.5] {
            for cos_o in [0.8f32, 0.3] {
                cases.push((eta, alpha, cos_o));
            }
        }
    }
    let results = cases
        .iter()
        .enumerate()
        .map(|(k, &(eta, alpha, cos_o))| {
            let d = RoughDielectric { alpha, eta };
            let wo = view(cos_o);
            chi2_case(
                &format!("rough dielectric η {eta:.3} α {alpha} cos_o {cos_o}"),
                &Grid::SPHERE,
                30 + k as u64,
                |r| {
                    d.sample(wo, r.uniform(), r.uniform2(), TransportMode::Radiance)
                        .map(|s| s.wi)
                },
                |wi| d.pdf(wo, wi) as f64,
            )
        })
        .collect();
    assert_chi2(results);
}

// ---------------------------------------------------------------------------------------
// Consistency and reciprocity.

/// Checks one sample against independently evaluated f and pdf: weight = f |cos θ_i| / pdf
/// (relative 1e-3, f32 rounding of re-derived half vectors is ~1e-6, plus 2e-7 / |cos θ_i|
/// for a cosine recomputed in world space, whose absolute rounding is ~6e-8) and the
/// sample's pdf = pdf(wo, wi) (relative 1e-4). Returns the largest relative deviation.
fn check_sample(what: &str, s: &GlossySample, f: Spectrum, cos_i: f32, pdf: f32) -> f32 {
    assert!(
        pdf > 0.0 && s.pdf > 0.0,
        "{what}: returned sample has pdf {pdf} / {}",
        s.pdf
    );
    assert!(
        (s.wi.length() - 1.0).abs() < 1e-5,
        "{what}: |wi| = {}",
        s.wi.length()
    );
    let expect = f * (cos_i.abs() / pdf);
    let mut worst = rel_err(s.pdf, pdf);
    assert!(worst < 1e-4, "{what}: sample pdf {} vs pdf() {pdf}: {s:?}", s.pdf);
    for c in 0..3 {
        let e = rel_err(s.weight[c], expect[c]);
        assert!(
            e < 1e-3 + 2e-7 / cos_i.abs(),
            "{what}: weight {} vs f|cos|/pdf {}",
            s.weight,
            expect
        );
        worst = worst.max(e);
    }
    worst
}

/// The estimators' weights are what their densities imply: for every sampled direction,
/// weight = f(wo, wi) |cos θ_i| / pdf(wo, wi) and the reported pdf is pdf(wo, wi), for
/// `MetalRough::sample`, `RoughDielectric::sample` in both transport modes, and the
/// world-space `Material::sample_glossy` against `f_glossy` / `pdf_glossy` on a tilted
/// shading frame from both sides of rough glass. Bound: 1e-3 relative, far above f32
/// rounding (~1e-6) and far below any missing factor (η², Fresnel, G1).
#[test]
fn weights_match_f_cos_over_pdf() {
    let mut r = rng(200);
    let mut worst = 0.0f32;
    let mut count = [0usize; 3];
    for k in 0..20_000 {
        let alpha = [0.05f32, 0.3, 0.8][k % 3];
        let wo = upper(&mut r);
        let b = MetalRough {
            base: Spectrum::new(r.uniform(), r.uniform(), r.uniform()),
            metallic: r.uniform(),
            alpha,
            f0: Spectrum::splat(0.04 * r.uniform()),
            f90: r.uniform(),
        };
        if let Some(s) = b.sample(wo, r.uniform(), r.uniform2()) {
            worst = worst.max(check_sample(
                "metal-rough",
                &s,
                b.f(wo, s.wi),
                s.wi.z,
                b.pdf(wo, s.wi),
            ));
            count[0] += 1;
        }
        let eta = [1.5f32, 1.0 / 1.5][k % 2];
        let d = RoughDielectric { alpha, eta };
        for mode in [TransportMode::Radiance, TransportMode::Importance] {
            if let Some(s) = d.sample(wo, r.uniform(), r.uniform2(), mode) {
                assert_eq!(s.transmitted, s.wi.z < 0.0);
                let f = Spectrum::splat(d.f(wo, s.wi, mode));
                worst = worst.max(check_sample("rough dielectric", &s, f, s.wi.z, d.pdf(wo, s.wi)));
                count[1] += s.transmitted as usize;
            }
        }
        // World space: a random shading normal, wo on its side, rough glass from either side.
        let ns = upper(&mut r);
        let ns = if k % 4 == 0 { -ns } else { ns };
        let wo_w = (ns + 0.9 * upper(&mut r) - 0.45 * Vec3::Z).normalize();
        if wo_w.dot(ns) <= 0.05 {
            continue;
        }
        // Seen from outside (η = 1.5) or inside (1/1.5).
        let eta = if k % 2 == 0 { 1.5 } else { 1.0 / 1.5 };
        let mats = [
            Material::Rough(b),
            Material::RoughGlass {
                ior: 1.5,
                alpha,
                absorption: Spectrum::ZERO,
            },
        ];
        for m in mats {
            for mode in [TransportMode::Radiance, TransportMode::Importance] {
                if let Some(s) = m.sample_glossy(None, wo_w, ns, ns, eta, r.uniform(), r.uniform2(), mode) {
                    let f = m.f_glossy(wo_w, s.wi, ns, eta, mode);
                    let pdf = m.pdf_glossy(wo_w, s.wi, ns, eta);
                    let frame = photonmap::util::math::Frame::from_normal(ns);
                    let what = format!(
                        "world {m:?} eta {eta} ns {ns} wo {} wi {}",
                        frame.to_local(wo_w),
                        frame.to_local(s.wi)
                    );
                    worst = worst.max(check_sample(&what, &s, f, s.wi.dot(ns), pdf));
                    count[2] += 1;
                }
            }
        }
    }
    println!(
        "consistency: worst relative deviation {worst:.2e} over {} metal-rough, {} transmitted, {} world samples",
        count[0], count[1], count[2]
    );
    assert!(count.iter().all(|&c| c > 5_000), "{count:?}");
}

/// Helmholtz reciprocity f(wo, wi) = f(wi, wo) of the reflection lobes: `MetalRough` (both
/// lobes; its Fresnel uses wo·h = wi·h) and `RoughDielectric` reflection. Bound: relative
/// 1e-4 (f32 rounding of dot products; the Fresnel slope is finite away from the critical
/// angle, which random pairs essentially never hit to 1e-6).
#[test]
fn reflection_is_reciprocal() {
    let mut r = rng(300);
    let mut worst = 0.0f32;
    for k in 0..20_000 {
        let (wo, wi) = (upper(&mut r), upper(&mut r));
        let alpha = [0.05f32, 0.3, 1.0][k % 3];
        let b = MetalRough {
            base: Spectrum::new(r.uniform(), r.uniform(), r.uniform()),
            metallic: r.uniform(),
            alpha,
            f0: Spectrum::splat(r.uniform() * 0.1),
            f90: r.uniform(),
        };
        let (a, c) = (b.f(wo, wi), b.f(wi, wo));
        for ch in 0..3 {
            let e = rel_err(a[ch], c[ch]);
            assert!(e < 1e-4, "metal-rough {b:?} {wo} {wi}: {a} vs {c}");
            worst = worst.max(e);
        }
        let d = RoughDielectric {
            alpha,
            eta: [1.5f32, 1.0 / 1.5][k % 2],
        };
        for mode in [TransportMode::Radiance, TransportMode::Importance] {
            let (a, c) = (d.f(wo, wi, mode), d.f(wi, wo, mode));
            let e = rel_err(a, c);
            assert!(e < 1e-4, "dielectric {d:?} {wo} {wi}: {a} vs {c}");
            worst = worst.max(e);
        }
    }
    println!("reflection reciprocity: worst relative deviation {worst:.2e}");
}

/// Generalised reciprocity of refraction (Veach 1997, §5.2): with side A (wo's, index n_a)
/// and side B (wi's, n_b), η = n_b / n_a, the radiance BTDF satisfies
/// f(wo ← wi)/n_a² = f(wi ← wo)/n_b². Walter's formula has the form
/// f_rad(wo, wi; η) = n_a² K, f_imp = n_b² K with K symmetric under (wo, n_a) ↔ (wi, n_b)
/// (D, G2, 1 − F along a refraction pair and |wi·h||wo·h| / (n_a wo·h + n_b wi·h)² are), so
/// in the code's terms, with the reverse call made in the z-mirrored frame
/// (wo' = M wi, wi' = M wo, η' = 1/η, the BSDF being isotropic):
///   f_rad(wo', wi'; 1/η) = η² f_rad(wo, wi; η), and
///   f_imp(wo, wi; η) = f_rad(wo', wi'; 1/η) (importance transport uses the adjoint BSDF).
/// Bound: relative 1e-4 (f32 rounding), both sides zero together. Pairs whose microfacet
/// cosine on the dense side lies within 2e-3 of the critical cosine are skipped: there
/// 1 − F ∝ √(cos − cos_c), so a rounding error δ ≈ 2e-7 of the cosine becomes a relative
/// error δ / (2 (cos − cos_c)) of f, up to 1e-3 at 1e-4 from the critical angle.
#[test]
fn refraction_obeys_generalised_reciprocity() {
    let mut r = rng(400);
    let (mut worst, mut nonzero) = (0.0f32, 0usize);
    for k in 0..20_000 {
        let alpha = [0.1f32, 0.5, 1.0][k % 3];
        let eta = [1.5f32, 1.33][(k / 2) % 2];
        let eta = if k % 2 == 0 { eta } else { 1.0 / eta };
        let wo = upper(&mut r);
        let wi = -upper(&mut r);
        let fwd = RoughDielectric { alpha, eta };
        let rev = RoughDielectric {
            alpha,
            eta: 1.0 / eta,
        };
        let (wo2, wi2) = (mirror_z(wi), mirror_z(wo));
        let f_rad = fwd.f(wo, wi, TransportMode::Radiance);
        let f_imp = fwd.f(wo, wi, TransportMode::Importance);
        let g_rad = rev.f(wo2, wi2, TransportMode::Radiance);
        let h = (wo + eta * wi).normalize();
        let (dense, n_rel) = if eta < 1.0 { (wo, eta) } else { (wi, 1.0 / eta) };
        if (dense.dot(h).abs() - (1.0 - n_rel * n_rel).sqrt()).abs() < 2e-3 {
            continue;
        }
        if f_rad == 0.0 || g_rad == 0.0 {
            assert!(
                f_rad == g_rad && f_imp == 0.0,
                "{fwd:?} {wo} {wi}: support differs {f_rad} {g_rad}"
            );
            continue;
        }
        nonzero += 1;
        let e1 = rel_err(g_rad, eta * eta * f_rad);
        let e2 = rel_err(f_imp, g_rad);
        assert!(
            e1 < 1e-4,
            "{fwd:?} {wo} {wi}: f_rad(rev) {g_rad} vs η² f_rad {}",
            eta * eta * f_rad
        );
        assert!(
            e2 < 1e-4,
            "{fwd:?} {wo} {wi}: f_imp {f_imp} vs f_rad(rev) {g_rad}"
        );
        worst = worst.max(e1).max(e2);
    }
    println!("refraction reciprocity: worst relative deviation {worst:.2e} over {nonzero} pairs");
    assert!(nonzero > 2_000, "{nonzero}");
}

// ---------------------------------------------------------------------------------------
// Energy.

/// Mean and standard error of `f` over N draws (`None` scores 0).
fn mc(seed: u64, mut f: impl FnMut(&mut Rng) -> Option<Spectrum>) -> (Spectrum, Spectrum) {
    let mut r = rng(seed);
    let (mut s, mut s2) = (glam::DVec3::ZERO, glam::DVec3::ZERO);
    for _ in 0..N {
        let w = f(&mut r).unwrap_or(Spectrum::ZERO).as_dvec3();
        s += w;
        s2 += w * w;
    }
    let mean = s / N as f64;
    let var = (s2 / N as f64 - mean * mean).max(glam::DVec3::ZERO) / (N - 1) as f64;
    (mean.as_vec3(), var.sqrt().as_vec3())
}

/// Slack for f32 rounding of weights that are exactly 1 in exact arithmetic.
const ROUNDING: f32 = 1e-5;

/// White furnace, conductor: metallic 1, base 1 makes F ≡ 1, so the directional albedo
/// E(wo) = ∫ D G2 / (4 cos θ_o) dω_i is at most 1 (G2 ≤ G1 and ∫ D_wo = 1; the estimate
/// must be ≤ 1 + 3σ), tends to 1 as α → 0 (within 1% at α ≤ 0.01: G2/G1 ≈ 1 − O(α²)), and
/// single scattering loses energy that grows with α at every cos θ_o (printed). Closed
/// form at α = 1, normal incidence: D = 1/π, Λ(wi) = (1/cos θ_i − 1)/2, θ_i = 2θ_h, so
/// E = ∫₀^{π/4} 2 tan θ_h cos 2θ_h dθ_h = 1 − ln 2 (a loss of 69%, not < 30%: GGX at α = 1
/// sends every microfacet tilted past 45° below the horizon); asserted within 3σ.
#[test]
fn furnace_conductor() {
    let cosines = [1.0f32, 0.7, 0.3, 0.1];
    let mut losses = Vec::new();
    for (k, alpha) in [0.001f32, 0.01, 0.25, 0.5, 1.0].into_iter().enumerate() {
        let b = MetalRough {
            base: Spectrum::ONE,
            metallic: 1.0,
            alpha,
            f0: Spectrum::splat(0.04),
            f90: 1.0,
        };
        let mut row = Vec::new();
        for (j, &cos_o) in cosines.iter().enumerate() {
            let wo = if cos_o == 1.0 { Vec3::Z } else { view(cos_o) };
            let (e, se) = mc(500 + (k * 10 + j) as u64, |r| {
                b.sample(wo, r.uniform(), r.uniform2()).map(|s| s.weight)
            });
            let (e, se) = (e.x, se.x);
            assert!(
                e <= 1.0 + 3.0 * se + ROUNDING,
                "α {alpha} cos {cos_o}: albedo {e} ± {se} > 1"
            );
            if alpha <= 0.01 {
                assert!(
                    (e - 1.0).abs() < 0.01,
                    "α {alpha} cos {cos_o}: albedo {e} not → 1"
                );
            }
            row.push((1.0 - e, se));
        }
        println!(
            "furnace conductor α {alpha}: loss at cos_o {cosines:?} = {:?}",
            row.iter()
                .map(|(l, s)| format!("{l:.4}±{s:.4}"))
                .collect::<Vec<_>>()
        );
        losses.push(row);
    }
    for j in 0..cosines.len() {
        for k in 2..losses.len() {
            let (a, b) = (losses[k - 1][j], losses[k][j]);
            assert!(
                b.0 > a.0 + 3.0 * (a.1 + b.1),
                "loss does not grow with α at cos {}",
                cosines[j]
            );
        }
    }
    let (loss, se) = losses[4][0];
    let exact = std::f32::consts::LN_2;
    assert!(
        (loss - exact).abs() <= 3.0 * se + ROUNDING,
        "α 1, normal incidence: loss {loss} ± {se} vs ln 2"
    );
}

/// White furnace, rough dielectric: in importance mode (no η² factor) the reflection plus
/// transmission albedo is at most 1 (≤ 1 + 3σ) and tends to F + (1 − F) = 1 as α → 0
/// (within 1% at α = 0.001, for η 1.5 and 1/1.5, cos_o above and below the critical angle
/// of 1/1.5, cos 0.745); in radiance mode the smooth limit is F + (1 − F)/η² (within 1%).
/// The single-scattering losses at α 0.25, 0.5, 1 are printed.
#[test]
fn furnace_rough_dielectric() {
    for (k, eta) in [1.5f32, 1.0 / 1.5].into_iter().enumerate() {
        for (j, cos_o) in [0.9f32, 0.5, 0.2].into_iter().enumerate() {
            let wo = view(cos_o);
            let mut line = String::new();
            for (i, alpha) in [0.001f32, 0.25, 0.5, 1.0].into_iter().enumerate() {
                let d = RoughDielectric { alpha, eta };
                let seed = 600 + (k * 100 + j * 10 + i) as u64;
                let (e, se) = mc(seed, |r| {
                    d.sample(wo, r.uniform(), r.uniform2(), TransportMode::Importance)
                        .map(|s| s.weight)
                });
                let (e, se) = (e.x, se.x);
                assert!(
                    e <= 1.0 + 3.0 * se + ROUNDING,
                    "η {eta} α {alpha} cos {cos_o}: R+T = {e} ± {se}"
                );
                if alpha < 0.01 {
                    assert!((e - 1.0).abs() < 0.01, "η {eta} α {alpha} cos {cos_o}: R+T = {e}");
                    let (er, _) = mc(seed + 5000, |r| {
                        d.sample(wo, r.uniform(), r.uniform2(), TransportMode::Radiance)
                            .map(|s| s.weight)
                    });
                    let fr = fresnel_dielectric(cos_o, eta);
                    let want = fr + (1.0 - fr) / (eta * eta);
                    assert!(
                        (er.x / want - 1.0).abs() < 0.01,
                        "radiance: {} vs F + (1−F)/η² = {want}",
                        er.x
                    );
                    line += &format!("radiance {:.4} (smooth {want:.4}); ", er.x);
                }
                line += &format!("α {alpha}: loss {:.4}±{se:.4}; ", 1.0 - e);
            }
            println!("furnace dielectric η {eta:.3} cos_o {cos_o}: {line}");
        }
    }
}

/// ∫ g(wo·h) cos θ_i / π dω_i, g = (1 − c)⁵, by midpoint quadrature (smooth integrand;
/// 400 × 800 nodes, error < 1e-6).
fn diffuse_schlick_average(cos_o: f32) -> f32 {
    let wo = view(cos_o);
    let (nt, np) = (400, 800);
    let mut sum = 0.0f64;
    for i in 0..nt {
        let t = (i as f64 + 0.5) / nt as f64 * PI / 2.0;
        for j in 0..np {
            let wi = dir(t, (j as f64 + 0.5) / np as f64 * 2.0 * PI);
            let g = (1.0 - wo.dot((wo + wi).normalize()) as f64)
                .clamp(0.0, 1.0)
                .powi(5);
            sum += g * t.cos() * t.sin() / PI;
        }
    }
    (sum * (PI / 2.0 / nt as f64) * (2.0 * PI / np as f64)) as f32
}

/// White furnace, glTF dielectric layer (metallic 0, base 1, F0 0.04, F90 1). Appendix B's
/// fresnel_mix weights the Lambertian base by 1 − F(wo·h) with h the half vector of each
/// diffuse direction, not by one minus the specular lobe's albedo, so it is *not* energy
/// conserving: as α → 0 the albedo is exactly
///   E₀(μ) = (1 − F0 − (F90 − F0) G_d(μ)) + (F0 + (F90 − F0)(1 − μ)⁵),
///   G_d(μ) = ∫ (1 − wo·h)⁵ cos θ_i / π dω_i (computed here by quadrature),
/// which exceeds 1 wherever (1 − μ)⁵ > G_d(μ), i.e. away from normal incidence (1.55 at
/// μ = 0.1). Asserted: at α = 0.01 the Monte Carlo albedo matches E₀ within 1% + 3σ (the
/// O(α) lobe width changes F(wo·h) by < 1%); at normal incidence, where wo·h ≥ cos 45° for
/// every direction above the surface so F varies only within [F0, F0 + (F90 − F0)(1 −
/// 1/√2)⁵], the albedo is ≤ 1 + (F90 − F0)(1 − 1/√2)⁵ + 3σ for every α. All values printed.
#[test]
fn furnace_metal_rough_dielectric() {
    let (f0, f90) = (0.04f32, 1.0f32);
    for (k, alpha) in [0.01f32, 0.25, 0.5, 1.0].into_iter().enumerate() {
        let b = MetalRough {
            base: Spectrum::ONE,
            metallic: 0.0,
            alpha,
            f0: Spectrum::splat(f0),
            f90,
        };
        let mut line = String::new();
        for (j, cos_o) in [1.0f32, 0.7, 0.3, 0.1].into_iter().enumerate() {
            let wo = if cos_o == 1.0 { Vec3::Z } else { view(cos_o) };
            let (e, se) = mc(800 + (k * 10 + j) as u64, |r| {
                b.sample(wo, r.uniform(), r.uniform2()).map(|s| s.weight)
            });
            let (e, se) = (e.x, se.x);
            if cos_o == 1.0 {
                let bound = 1.0 + (f90 - f0) * (1.0 - std::f32::consts::FRAC_1_SQRT_2).powi(5);
                assert!(
                    e <= bound + 3.0 * se + ROUNDING,
                    "α {alpha} normal incidence: albedo {e} ± {se} > {bound}"
                );
            }
            if alpha <= 0.01 {
                let e0 = 1.0 - f0 - (f90 - f0) * diffuse_schlick_average(cos_o)
                    + f0
                    + (f90 - f0) * (1.0 - cos_o).powi(5);
                assert!(
                    (e - e0).abs() <= 0.01 * e0 + 3.0 * se,
                    "α {alpha} cos {cos_o}: albedo {e} ± {se} vs E₀ {e0}"
                );
                line += &format!("cos {cos_o}: {e:.4}±{se:.4} (E₀ {e0:.4}); ");
            } else {
                line += &format!("cos {cos_o}: {e:.4}±{se:.4}; ");
            }
        }
        println!("furnace glTF dielectric α {alpha}: {line}");
    }
}

/// The tabulated lobe albedos (32 × 32 bilinear over cos θ_o and roughness, 1024 strata per
/// node) agree with Monte Carlo means of `sample_lobe` weights (f_lobe |cos| / pdf_lobe)
/// within 2% + 3σ per channel, at nodes and between them.
#[test]
fn lobe_albedos_match_monte_carlo() {
    let cases = [
        (
            0.09f32,
            0.0f32,
            Spectrum::new(0.8, 0.5, 0.2),
            0.04f32,
            1.0f32,
            0.7f32,
        ),
        (0.25, 1.0, Spectrum::new(0.9, 0.6, 0.3), 0.04, 1.0, 0.4),
        (0.5, 0.5, Spectrum::ONE, 0.08, 0.5, 0.15),
        (0.01, 0.0, Spectrum::splat(0.5), 0.04, 1.0, 0.95),
        (1.0, 0.3, Spectrum::new(0.2, 0.7, 0.9), 0.04, 1.0, 0.05),
        (0.37, 0.0, Spectrum::new(0.6, 0.6, 0.6), 0.16, 0.8, 0.33),
        (0.7, 0.8, Spectrum::new(0.95, 0.64, 0.54), 0.04, 1.0, 0.83),
    ];
    let mut worst: (f32, String) = (0.0, String::new());
    for (k, &(alpha, metallic, base, f0, f90, cos_o)) in cases.iter().enumerate() {
        let b = MetalRough {
            base,
            metallic,
            alpha,
            f0: Spectrum::splat(f0),
            f90,
        };
        let wo = view(cos_o);
        let (tab_d, tab_s) = b.lobe_albedos(cos_o);
        for (l, lobe, tab) in [(0, GlossyLobe::Diffuse, tab_d), (1, GlossyLobe::Specular, tab_s)] {
            let (e, se) = mc(900 + (k * 2 + l) as u64, |r| {
                b.sample_lobe(lobe, wo, r.uniform2()).map(|s| s.weight)
            });
            for c in 0..3 {
                let dev = (tab[c] - e[c]).abs();
                let rel = dev / e[c].max(1e-6);
                let what = format!(
                    "α {alpha} m {metallic} cos {cos_o} {lobe:?}[{c}]: table {} MC {}±{}",
                    tab[c], e[c], se[c]
                );
                assert!(dev <= 0.02 * e[c] + 3.0 * se[c] + 1e-6, "{what}");
                if rel > worst.0 {
                    worst = (rel, what);
                }
            }
        }
        println!("lobe albedos case {k}: table ({tab_d}, {tab_s})");
    }
    println!(
        "lobe albedos: largest relative deviation {:.4} ({})",
        worst.0, worst.1
    );
}

// ---------------------------------------------------------------------------------------
// Closed forms.

/// At α = 1 GGX is D(h) = 1/π for every h above the surface (α²/(π(0·cos² + 1)²)): the
/// microfacet normals are uniform per projected area. Exact up to f32 rounding (1 ulp).
#[test]
fn ggx_at_unit_alpha_is_uniform() {
    let g = Ggx { alpha: 1.0 };
    let mut r = rng(1000);
    for _ in 0..10_000 {
        let h = upper(&mut r);
        if h.z > 0.0 {
            assert!(
                rel_err(g.d(h), std::f32::consts::FRAC_1_PI) < 1e-6,
                "{h}: {}",
                g.d(h)
            );
        }
    }
    assert_eq!(g.d(-Vec3::Z), 0.0);
}

/// GGX's peak and half-width: D(n) = 1/(π α²) and, at tan θ_h = α, D = 1/(4 π α² cos⁴θ_h),
/// for α from the smallest a lobe is evaluated with (1e-4) up. Bound: relative 1e-4, a
/// few hundred f32 ulps; an evaluation through 1 − (1 − α²) cos²θ_h cancels catastrophically
/// (f32 keeps ~6e-8 of the 1, so the result is off by ~6e-8/α² relative, and infinite at
/// α ≤ 2.4e-4 where 1 − α² rounds to 1).
#[test]
fn ggx_peak_matches_closed_form() {
    for alpha in [1e-4f32, 4e-4, 1e-3, 0.01, 0.05, 0.3] {
        let g = Ggx { alpha };
        let a2 = alpha as f64 * alpha as f64;
        let peak = g.d(Vec3::Z) as f64;
        let want = 1.0 / (PI * a2);
        assert!(
            (peak / want - 1.0).abs() < 1e-4,
            "α {alpha}: D(n) = {peak}, want {want}"
        );
        let h = Vec3::new(alpha, 0.0, 1.0).normalize();
        let c2 = 1.0 / (1.0 + a2);
        let want = 1.0 / (4.0 * PI * a2 * c2 * c2);
        let got = g.d(h) as f64;
        assert!(
            (got / want - 1.0).abs() < 1e-4,
            "α {alpha}: D(tan θ = α) = {got}, want {want}"
        );
    }
}

/// Smith's Λ(w) = (√(1 + α² tan²θ) − 1)/2 → α² tan²θ / 4 → 0 as α → 0 for any non-grazing
/// w: exactly 0 at α = 0, and below α² tan²θ / 4 · (1 + 1e-3) + f32 rounding at α = 1e-3.
#[test]
fn smith_lambda_vanishes_for_smooth_surfaces() {
    let mut r = rng(1100);
    for _ in 0..10_000 {
        let w = upper(&mut r);
        if w.z < 0.01 {
            continue;
        }
        assert_eq!(Ggx { alpha: 0.0 }.lambda(w), 0.0, "{w}");
        let alpha = 1e-3f32;
        let tan2 = (1.0 - w.z * w.z) / (w.z * w.z);
        let bound = alpha * alpha * tan2 / 4.0 * 1.001 + 1e-7;
        let l = Ggx { alpha }.lambda(w);
        assert!((0.0..=bound).contains(&l), "{w}: Λ = {l} > {bound}");
    }
}

/// specularFactor 0 (F0 = F90 = 0) at metallic 0 leaves the pure Lambertian base: f = ρ/π
/// exactly (bit for bit, the reference scenes rely on it) for every pair of directions and
/// roughness, including grazing ones; the tabulated albedo is (ρ, 0), so sampling takes the
/// diffuse lobe only and the weight is ρ (to f32 rounding).
#[test]
fn zero_specular_is_exactly_lambertian() {
    let mut r = rng(1200);
    for k in 0..10_000 {
        let base = Spectrum::new(r.uniform(), r.uniform(), r.uniform());
        let b = MetalRough {
            base,
            metallic: 0.0,
            alpha: [1e-4f32, 0.05, 0.5, 1.0][k % 4],
            f0: Spectrum::ZERO,
            f90: 0.0,
        };
        let wo = upper(&mut r);
        let mut wi = upper(&mut r);
        if k % 10 == 0 {
            wi = Vec3::new(wi.x, wi.y, 1e-20).normalize();
        }
        if wo.z <= 0.0 || wi.z <= 0.0 {
            continue;
        }
        let lambert = base / std::f32::consts::PI;
        assert_eq!(b.f(wo, wi), lambert, "{b:?} {wo} {wi}");
        assert_eq!(b.f_lobe(GlossyLobe::Specular, wo, wi), Spectrum::ZERO);
        let (d, s) = b.lobe_albedos(wo.z);
        assert_eq!((d, s), (base, Spectrum::ZERO), "{b:?}");
        assert_eq!(Material::Rough(b).albedo(wo.z), base);
        if let Some(smp) = b.sample(wo, r.uniform(), r.uniform2()) {
            assert!((smp.weight - base).abs().max_element() < 1e-6, "{}", smp.weight);
            assert!(rel_err(smp.pdf, smp.wi.z / std::f32::consts::PI) < 1e-6);
        }
    }
}
