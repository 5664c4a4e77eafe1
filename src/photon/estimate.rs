//! Radiance estimates from a photon map: the k nearest photons within a maximum radius,
//! on the front side of the surface normal, divided by the disk area π r², weighted by a
//! filter whose normalisation keeps a constant photon density unbiased.
//!
//! | filter | weight of a photon at distance d (search radius r) | normalisation (1/πr² ∫ w dA) |
//! |---|---|---|
//! | none (box) | 1 | 1 |
//! | cone (Jensen, k = 1) | 1 - d / r | 1 - 2/3 = 1/3 |
//! | Gaussian (Pavicic: α = 0.918, β = 1.953) | α [1 - (1 - e^(-β d²/2r²)) / (1 - e^(-β))] | α [1 - (1 - (2/β)(1 - e^(-β/2))) / (1 - e^(-β))] ≈ 0.531 |
//! | differential | 1 inside the radius where the estimate starts a monotonic trend, 0 beyond | 1 |
//!
//! | estimate | photons used |
//! |---|---|
//! | sphere | the k nearest in a sphere of radius ≤ max radius |
//! | disk | of those, only photons within `DISK_THICKNESS` · r of the tangent plane |

use std::f32::consts::PI;

use glam::Vec3;
use serde::Serialize;

use crate::Spectrum;
use crate::photon::kdtree::{KnnScratch, PhotonMap};
use crate::photon::store::{Global, Irradiance, MapLayout, flags};

/// Pavicic's Gaussian filter constants.
pub const GAUSS_ALPHA: f32 = 0.918;
/// Pavicic's Gaussian filter constants.
pub const GAUSS_BETA: f32 = 1.953;

/// Smallest cosine between a photon's surface normal (on its arrival side) and the query
/// normal for the photon to count: rejects photons from behind the surface and from
/// surfaces meeting it at a corner, keeps gently curved ones.
pub const NORMAL_AGREEMENT: f32 = 0.5;

/// Cosine between a radiance photon's normal and the query normal above which it may
/// answer a precomputed-irradiance lookup (Christensen uses a similar test to keep
/// corners apart).
pub const IRRADIANCE_NORMAL_AGREEMENT: f32 = 0.9;

/// Half-thickness of the disk estimate, as a fraction of the search radius.
pub const DISK_THICKNESS: f32 = 0.15;

/// Weighting of photons by their distance to the query point.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Filter {
    /// Box: every photon weighs 1.
    None,
    /// Jensen's cone filter with k = 1.
    Cone,
    /// Pavicic's Gaussian.
    Gaussian,
    /// Box weights out to the radius where the estimate starts a monotonic trend (an edge),
    /// zero beyond it: keeps caustic edges sharp.
    Differential,
}

/// Which photons near the query point count.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Estimate {
    /// The k nearest photons in a sphere.
    Sphere,
    /// The k nearest, less those farther than `DISK_THICKNESS` r from the tangent plane.
    Disk,
}

/// A density-estimation filter: how much each photon found counts. Implement it to try a
/// new filter without touching the estimator (`examples/custom_filter.rs`); [`Filter`], the
/// built-in ones, implements it too. The caustic estimate is generic over it
/// (`render_schedule_with`).
pub trait PhotonFilter: Send + Sync + 'static {
    /// Weight of a photon at squared distance `d2` (m²) in a search of squared radius `r2`.
    fn weight(&self, d2: f32, r2: f32) -> f32;

    /// (1 / π r²) ∫ w dA over the disk: what the disk area is multiplied by, so that a
    /// constant photon density is estimated without bias.
    fn normalisation(&self) -> f32;

    /// The irradiance (W/m²) from the photons found, as (squared distance, power), within
    /// squared radius `r2`: Σ w Φ / (norm · π r²). Override it for a filter that is not a
    /// kernel (the differential filter picks its own radius).
    #[inline]
    fn estimate(&self, found: impl Iterator<Item = (f32, Spectrum)>, r2: f32) -> Spectrum
    where
        Self: Sized,
    {
        kernel_estimate(self, found, r2)
    }
}

/// Σ w Φ / (norm · π r²): the estimate of a kernel filter over the photons found, as
/// (squared distance, power), within squared radius `r2`.
#[inline]
pub fn kernel_estimate<F: PhotonFilter>(
    f: &F,
    found: impl Iterator<Item = (f32, Spectrum)>,
    r2: f32,
) -> Spectrum {
    let sum: Spectrum = found.map(|(d2, phi)| phi * f.weight(d2, r2)).sum();
    sum / (f.normalisation() * PI * r2)
}

/// The filter the caustic estimate uses, as a resource: `Filter` (from the settings) for
/// the built-in ones, or a user's type with `render_schedule_with`.
#[derive(bevy_ecs::prelude::Resource, Clone, Debug)]
pub struct CausticFilter<F: PhotonFilter>(pub F);

impl PhotonFilter for Filter {
    #[inline]
    fn weight(&self, d2: f32, r2: f32) -> f32 {
        Filter::weight(*self, d2, r2)
    }
    #[inline]
    fn normalisation(&self) -> f32 {
        Filter::normalisation(*self)
    }
    #[inline]
    fn estimate(&self, found: impl Iterator<Item = (f32, Spectrum)>, r2: f32) -> Spectrum {
        if *self == Filter::Differential {
            return differential(found, r2);
        }
        kernel_estimate(self, found, r2)
    }
}

impl Filter {
    /// Weight of a photon at squared distance `d2` in a search of squared radius `r2`.
    #[inline]
    pub fn weight(self, d2: f32, r2: f32) -> f32 {
        match self {
            Filter::None | Filter::Differential => 1.0,
            Filter::Cone => (1.0 - (d2 / r2).sqrt()).max(0.0),
            Filter::Gaussian => {
                let num = 1.0 - (-GAUSS_BETA * d2 / (2.0 * r2)).exp();
                let den = 1.0 - (-GAUSS_BETA).exp();
                GAUSS_ALPHA * (1.0 - num / den)
            }
        }
    }

    /// (1 / π r²) ∫ w dA over the disk: the factor the disk area is multiplied by.
    #[inline]
    pub fn normalisation(self) -> f32 {
        match self {
            Filter::None | Filter::Differential => 1.0,
            Filter::Cone => 1.0 / 3.0,
            Filter::Gaussian => {
                let (a, b) = (GAUSS_ALPHA, GAUSS_BETA);
                a * (1.0 - (1.0 - 2.0 / b * (1.0 - (-b / 2.0).exp())) / (1.0 - (-b).exp()))
            }
        }
    }
}

/// Irradiance E (W/m²) at `p` from photons arriving on the side of unit normal `n` (on a
/// surface whose normal agrees with `n`, see [`NORMAL_AGREEMENT`]), each photon's power
/// reflected by `albedo` ρ: Σ w_p ρ Φ_p / (norm · π r²), r the distance of the k-th photon
/// (or `max_r2` where fewer than k photons are near). A Lambertian surface of reflectance
/// ρ sends this over π; ρ = 1 gives E. A single-wavelength photon is reflected by ρ at
/// its wavelength ([`PhotonMap::reflected_power`]), so f_r(λ) applies where it landed
/// (as in [`glossy_radiance`] and [`medium_last_irradiance`]).
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn irradiance<M: MapLayout, F: PhotonFilter>(
    map: &PhotonMap<M>,
    p: Vec3,
    n: Vec3,
    k: usize,
    max_r2: f32,
    (estimate, albedo): (Estimate, Spectrum),
    filter: &F,
    scratch: &mut KnnScratch,
) -> Spectrum {
    let r2 = nearest_photons(map, p, n, k, max_r2, scratch);
    filtered_irradiance(map, p, n, r2, (estimate, albedo), filter, scratch)
}

/// The first half of [`irradiance`]: the k nearest photons to `p` whose normal agrees with
/// `n`, into `scratch`; returns the squared search radius, m².
#[inline]
pub fn nearest_photons<M: MapLayout>(
    map: &PhotonMap<M>,
    p: Vec3,
    n: Vec3,
    k: usize,
    max_r2: f32,
    scratch: &mut KnnScratch,
) -> f32 {
    if map.has_incident() {
        map.knn(p, k, max_r2, scratch, |i| faces(map, i, p, n, max_r2))
    } else {
        map.knn(p, k, max_r2, scratch, |i| map.dir(i).dot(n) > NORMAL_AGREEMENT)
    }
}

/// Whether surface photon `i` counts at point `p` of normal `n`: its surface normal agrees
/// with `n` ([`NORMAL_AGREEMENT`]), or, for a photon on a glossy or textured surface (which
/// keeps its incident direction instead of the normal), it arrived from the side of `n`
/// and lies within the disk estimate's slab of the tangent plane at the largest radius,
/// `max_r2` (so an adjacent wall's photons count only in a thin strip along the corner).
#[inline]
fn faces<M: MapLayout>(map: &PhotonMap<M>, i: u32, p: Vec3, n: Vec3, max_r2: f32) -> bool {
    let c = map.dir(i).dot(n);
    if map.photon_flags(i) & flags::surface::INCIDENT != 0 {
        c > 0.0 && in_slab(map, i, p, n, max_r2)
    } else {
        c > NORMAL_AGREEMENT
    }
}

/// Photon `i` lies within `DISK_THICKNESS` · r of the plane through `p` with normal `n`.
#[inline]
fn in_slab<M: MapLayout>(map: &PhotonMap<M>, i: u32, p: Vec3, n: Vec3, r2: f32) -> bool {
    (map.position(i) - p).dot(n).powi(2) <= DISK_THICKNESS * DISK_THICKNESS * r2
}

/// What a glossy point's estimate needs of the surface: position, shading normal (turned
/// to the viewer), the direction to the viewer, the interface's relative index seen from
/// there, and the material.
#[derive(Clone, Copy, Debug)]
pub struct GlossyPoint {
    /// Position, m.
    pub p: Vec3,
    /// Unit shading normal on the viewer's side (the BSDF's frame).
    pub ns: Vec3,
    /// The surface's normal before any normal map, same side (what the photons are
    /// compared with).
    pub n_surface: Vec3,
    /// Unit direction towards the viewer.
    pub wo: Vec3,
    /// Relative index η_t / η_i of the interface seen from the viewer's side (rough glass).
    pub eta: f32,
    /// The glossy material.
    pub material: crate::materials::bsdf::Material,
}

/// Radiance (W/(m² sr)) a glossy surface sends towards `g.wo` from the photons of `map`:
/// Σ w f_r(ω_p, ω_o) Φ_p / (norm π r²) over the k nearest photons stored on glossy
/// surfaces (which keep their incident direction ω_p) whose flags include `required`,
/// arriving on the viewer's side of `g.ns` (either side for rough glass, whose
/// transmission f_r weighs) and lying in the disk estimate's slab of the tangent plane
/// (these photons keep no normal to tell another surface's apart); f_r in radiance mode.
/// The density estimate of Jensen's L_r = Σ f_r Φ_p / ΔA, for any BRDF.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn glossy_radiance<M: MapLayout, F: PhotonFilter>(
    map: &PhotonMap<M>,
    g: &GlossyPoint,
    required: u8,
    k: usize,
    max_r2: f32,
    filter: &F,
    scratch: &mut KnnScratch,
) -> Spectrum {
    if !map.has_incident() {
        return Spectrum::ZERO;
    }
    let both_sides = g.material.transmits_glossy();
    let need = flags::surface::INCIDENT | required;
    // Photons that keep no normal: the slab of the tangent plane keeps other surfaces'
    // photons out, in either estimate (see `faces`).
    let r2 = map.knn(g.p, k, max_r2, scratch, |i| {
        map.photon_flags(i) & need == need
            && (both_sides || map.dir(i).dot(g.n_surface) > 0.0)
            && in_slab(map, i, g.p, g.n_surface, max_r2)
    });
    if scratch.is_empty() || r2.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return Spectrum::ZERO;
    }
    let in_disk = |i: u32| in_slab(map, i, g.p, g.n_surface, r2);
    let mode = crate::materials::optics::TransportMode::Radiance;
    let found = scratch.found().filter(|&(i, _)| in_disk(i)).map(|(i, d2)| {
        let f = g.material.f_glossy(g.wo, map.dir(i), g.ns, g.eta, mode);
        (d2, map.reflected_power(i, f))
    });
    filter.estimate(found, r2)
}

/// The second half of [`irradiance`]: the filtered estimate over the photons in `scratch`
/// found within squared radius `r2`, each reflected by `albedo`, W/m².
#[inline]
pub fn filtered_irradiance<M: MapLayout, F: PhotonFilter>(
    map: &PhotonMap<M>,
    p: Vec3,
    n: Vec3,
    r2: f32,
    (estimate, albedo): (Estimate, Spectrum),
    filter: &F,
    scratch: &mut KnnScratch,
) -> Spectrum {
    if scratch.is_empty() || r2.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return Spectrum::ZERO;
    }
    // Photons that keep no normal take the slab test in either estimate (see `faces`).
    let incident = map.has_incident();
    let in_disk = |i: u32| match estimate {
        Estimate::Disk => in_slab(map, i, p, n, r2),
        Estimate::Sphere => {
            !incident || map.photon_flags(i) & flags::surface::INCIDENT == 0 || in_slab(map, i, p, n, r2)
        }
    };
    let found = scratch
        .found()
        .filter(|&(i, _)| in_disk(i))
        .map(|(i, d2)| (d2, map.reflected_power(i, albedo)));
    filter.estimate(found, r2)
}

/// The photon that set the search radius, if the search stopped at k photons: the farthest
/// one found, lying on the boundary (`d² = r²`); a search that reached the maximum radius
/// first has none. For photons placed independently (Poisson), the k nearest give
/// E[k / (π r_k²)] = k/(k − 1) times the density (+2% at k = 50) and the k − 1 inside the
/// radius give it exactly, so the volume estimate and the medium-last lookup, whose photons
/// have scattered in the medium at random, leave it out (in a dense medium the volume
/// estimate instead takes its radius from other photons than those it counts:
/// `volume_estimate::in_scattered_radiance`). The surface estimates keep it:
/// their photons inherit the low-discrepancy emission's stratification (the direct ones
/// exactly), for which k / (π r_k²) is the better estimate: leaving it (and, in the
/// precomputed irradiance, the photon at the query point) out there made cornell-diffuse
/// 0.95% darker than the reference (luminance 0.9920 against 1.0015), uniformly over the
/// walls. (The cone and Gaussian filters weigh the boundary at 0 anyway.)
#[inline]
pub fn boundary_photon(scratch: &KnnScratch, r2: f32) -> Option<u32> {
    let (i, d2) = scratch.found().max_by(|a, b| a.1.total_cmp(&b.1))?;
    (d2 >= r2).then_some(i)
}

/// The differential filter: grow the radius photon by photon (nearest first) and watch
/// the estimate Σ Φ / π d_j²; once it rises or falls by more than the noise allows over
/// two consecutive checkpoints, the disk has reached an edge: stop at the checkpoint
/// before the trend. `found`: (squared distance, power) within squared radius `r2`.
fn differential(found: impl Iterator<Item = (f32, Spectrum)>, r2: f32) -> Spectrum {
    let mut found: Vec<(f32, Spectrum)> = found.collect();
    found.sort_by(|a, b| a.0.total_cmp(&b.0));
    let n = found.len();
    let first = (n / 4).max(8);
    if n < first + 8 {
        let sum: Spectrum = found.iter().map(|f| f.1).sum();
        return sum / (PI * r2);
    }
    let step = ((n - first) / 6).max(1);
    let mut sum = Spectrum::ZERO;
    let mut checkpoints: Vec<(usize, f32, Spectrum)> = Vec::new(); // (count, r², sum)
    for (j, (d2, phi)) in found.iter().enumerate() {
        sum += *phi;
        let count = j + 1;
        if count >= first && ((count - first).is_multiple_of(step) || count == n) {
            checkpoints.push((count, *d2, sum));
        }
    }
    // Relative change between checkpoints that counts as a trend: well above the Poisson
    // noise of the added photons.
    let est = |c: &(usize, f32, Spectrum)| crate::util::math::luminance(c.2) / c.1.max(1e-30);
    let mut trend = 0i32;
    for w in 1..checkpoints.len() {
        let (a, b) = (est(&checkpoints[w - 1]), est(&checkpoints[w]));
        let tol = 2.0 / (checkpoints[w - 1].0 as f32).sqrt();
        let dir = if b > a * (1.0 + tol) {
            1
        } else if b < a * (1.0 - tol) {
            -1
        } else {
            0
        };
        if dir != 0 && dir == trend.signum() {
            let keep = checkpoints[w.saturating_sub(2)];
            return keep.2 / (PI * keep.1.max(1e-30));
        }
        trend = dir;
    }
    sum / (PI * r2)
}

/// The global map's `MEDIUM_LAST` photons at a surface point `p` of normal `n`: irradiance
/// (W/m²) from light whose last event other than a specular bounce was a scattering in
/// the medium (L M S* D), each photon reflected by `albedo` as in [`irradiance`]:
/// Σ ρ Φ / π r² over the k nearest such photons on the side of `n`, the boundary photon
/// left out (see [`boundary_photon`]).
#[inline]
pub fn medium_last_irradiance(
    map: &PhotonMap<Global>,
    (p, n, albedo): (Vec3, Vec3, Spectrum),
    k: usize,
    max_r2: f32,
    scratch: &mut KnnScratch,
) -> Spectrum {
    let r2 = map.knn(p, k, max_r2, scratch, |i| {
        map.photon_flags(i) & flags::surface::MEDIUM_LAST != 0 && faces(map, i, p, n, max_r2)
    });
    if r2 <= 0.0 {
        return Spectrum::ZERO;
    }
    let skip = boundary_photon(scratch, r2);
    let e: Spectrum = scratch
        .found()
        .filter(|(i, _)| Some(*i) != skip)
        .map(|(i, _)| map.reflected_power(i, albedo))
        .sum();
    e / (PI * r2)
}

/// Precomputed irradiance (W/m²) at `p`: the value of the nearest radiance photon whose
/// normal agrees with `n` ([`IRRADIANCE_NORMAL_AGREEMENT`]) and that lies near the tangent
/// plane (within the disk estimate's slab, so a wall's far side does not answer), or
/// `None` where no radiance photon is that near.
#[inline]
pub fn cached_irradiance(
    cache: &PhotonMap<Irradiance>,
    p: Vec3,
    n: Vec3,
    max_r2: f32,
    scratch: &mut KnnScratch,
) -> Option<Spectrum> {
    cache.knn(p, 1, max_r2, scratch, |i| {
        let off = (cache.position(i) - p).dot(n);
        cache.dir(i).dot(n) > IRRADIANCE_NORMAL_AGREEMENT
            && off * off <= DISK_THICKNESS * DISK_THICKNESS * max_r2
    });
    scratch.found().next().map(|(i, _)| cache.power(i))
}
