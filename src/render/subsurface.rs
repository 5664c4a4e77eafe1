//! Translucency by diffusion: Jensen and Buhler's (2002) two-pass evaluation of the dipole
//! ([`crate::media::dipole`]) from irradiance samples on a translucent volume's surface.
//!
//! 1. **Which volumes.** A scattering volume behind a smooth dielectric boundary is rendered
//!    by the dipole when its mean chord 4V/S spans at least
//!    [`crate::scene::translucency::TranslucencyParams::dipole_thickness`] reduced mean free paths and its
//!    reduced albedo is at least [`crate::media::dipole::MIN_REDUCED_ALBEDO`] (marble: a 1 cm chord
//!    is 22 reduced mean free paths, α' 0.998 or more); photon tracing inside otherwise
//!    ([`crate::scene::translucency::Translucency`], in the report).
//! 2. **Photons.** A global photon refracted into such a volume leaves its flux as a
//!    [`SubsurfaceDeposits`] entry (unless it comes straight from a light: shadow rays give
//!    that) and is re-emitted at the same point with R_d of its power (Russian roulette),
//!    cosine-distributed with weight F_t/c: the diffusion's light for the rest of the
//!    scene. A caustic photon ends there (the global pass carries its flux).
//! 3. **Irradiance samples.** Points spread over the surface at spacing h = ℓ_d/3 (ℓ_d the
//!    shortest diffusion length; at most an eighth of the chord; at most [`MAX_POINTS`] a
//!    volume), each with the
//!    transmitted irradiance E_t: direct light by shadow rays weighted by F_t(θ_i), plus the
//!    deposits' (the [`DEPOSIT_K`] nearest on the point's side, a photon-map estimate).
//! 4. **Exitance.** M_o(x_i) = Σ_j R_d(√(r_ij² + s²)) E_j h² + E_near(x_i) ∫_{r<s} R_d dA:
//!    the profile softened over s = 2h so that a jittered sum of it is accurate (the bare
//!    point sum is 10-60% off where h is several z_r: the near field goes as 1/r³), and the
//!    mass softening moves inside s given back with the local mean irradiance (exact for
//!    uniform E; E is blurred over about 2s, well under the diffusion length). Summed out to
//!    [`crate::media::dipole::Dipole::reach`] (0.1% of R_d left out) over a grid, not Jensen and
//!    Buhler's octree: the same sums, at the sample counts a figure needs (10⁴-10⁵).
//! 5. **Radiance.** Where a camera path or a gather ray meets the surface from outside, the
//!    refracted branch is replaced by L_o = F_t(θ_o)/(c π) M_o(x), M_o interpolated from
//!    the points within s.
//!
//! Left out: the single-scattering term of Jensen et al. (the dipole's total reflectance
//! already matches all orders within 1% at α' ≥ 0.99), multiple dipoles for thin slabs
//! (a part thinner than about ℓ_d lets too little light through), rough boundaries.

use bevy_ecs::prelude::Resource;
use glam::{Vec2, Vec3};

use crate::Spectrum;
use crate::geometry::bvh::{Origin, SceneGeometry};
use crate::lights::emitter::LightSet;
use crate::media::dipole::Dipole;
use crate::media::medium::Medium;
use crate::media::nested::VolumeId;
use crate::photon::deposits::SubsurfaceDeposits;
use crate::util::rng::{Domain, Rng};

/// Most irradiance sample points a volume gets (the spacing grows past it).
pub const MAX_POINTS: usize = 200_000;

/// Deposits in a point's estimate of the irradiance they carry.
pub const DEPOSIT_K: usize = 16;

/// Shadow rays per area light at each point, times [`crate::render::camera_path::CameraParams::shadow_rays`]: a point's
/// irradiance is read by the ~10 points within s and by every camera path near it, so a
/// one-sample estimate of a large emitter (heavy-tailed: most samples see its far parts)
/// would leave blotches the dipole does not blur away.
pub const POINT_SHADOW_RAYS: u32 = 16;

/// A uniform grid over points: the indices of the points in each cell, cell by cell.
#[derive(Clone, Debug, Default)]
struct Grid {
    lo: Vec3,
    cell: f32,
    dims: [usize; 3],
    /// `start[c]..start[c + 1]` indexes `order` for cell c.
    start: Vec<u32>,
    order: Vec<u32>,
}

impl Grid {
    fn new(points: &[Vec3], cell: f32) -> Self {
        let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for p in points {
            (lo, hi) = (lo.min(*p), hi.max(*p));
        }
        // At most 128 cells an axis: a large object gets larger cells.
        let cell = cell.max((hi - lo).max_element() / 128.0).max(f32::MIN_POSITIVE);
        let dims = ((hi - lo) / cell).floor().as_uvec3() + 1;
        let dims = [dims.x as usize, dims.y as usize, dims.z as usize];
        let mut g = Self {
            lo,
            cell,
            dims,
            start: vec![0; dims[0] * dims[1] * dims[2] + 1],
            order: vec![0; points.len()],
        };
        let cells: Vec<usize> = points.iter().map(|p| g.index(g.coords(*p))).collect();
        for &c in &cells {
            g.start[c + 1] += 1;
        }
        for c in 0..g.start.len() - 1 {
            g.start[c + 1] += g.start[c];
        }
        let mut fill = g.start.clone();
        for (i, &c) in cells.iter().enumerate() {
            g.order[fill[c] as usize] = i as u32;
            fill[c] += 1;
        }
        g
    }

    fn coords(&self, p: Vec3) -> [usize; 3] {
        let c = ((p - self.lo) / self.cell).floor();
        [0, 1, 2].map(|a| (c[a].max(0.0) as usize).min(self.dims[a] - 1))
    }

    fn index(&self, [x, y, z]: [usize; 3]) -> usize {
        (z * self.dims[1] + y) * self.dims[0] + x
    }

    /// Calls `f` with every point index in the cells the ball (`p`, `r`) overlaps.
    fn near(&self, p: Vec3, r: f32, mut f: impl FnMut(usize)) {
        if self.order.is_empty() {
            return;
        }
        let (a, b) = (self.coords(p - r), self.coords(p + r));
        for z in a[2]..=b[2] {
            for y in a[1]..=b[1] {
                let row = self.index([0, y, z]);
                let (s, e) = (self.start[row + a[0]], self.start[row + b[0] + 1]);
                for &i in &self.order[s as usize..e as usize] {
                    f(i as usize);
                }
            }
        }
    }
}

/// The irradiance samples of one diffusion volume and their exitance.
#[derive(Clone, Debug)]
pub struct Cloud {
    /// The volume.
    pub volume: VolumeId,
    /// Its dipole.
    pub dipole: Dipole,
    /// Spacing h of the points (each stands for h² of surface), m.
    pub spacing: f32,
    /// Positions, m.
    pub position: Vec<Vec3>,
    /// Outward unit normals.
    pub normal: Vec<Vec3>,
    /// Transmitted irradiance E_t, W/m².
    pub irradiance: Vec<Spectrum>,
    /// Exitance M_o, W/m².
    pub exitance: Vec<Spectrum>,
    grid: Grid,
}

impl Cloud {
    /// The softening length s = 2h, m.
    #[inline]
    pub fn softening(&self) -> f32 {
        2.0 * self.spacing
    }

    /// M_o at surface point `x` of outward normal `n`: the points within s on the same
    /// side, weighted (1 − r²/s²) n·n_j.
    pub fn exitance_at(&self, x: Vec3, n: Vec3) -> Spectrum {
        let s = self.softening();
        let (mut sum, mut w_sum) = (Spectrum::ZERO, 0.0);
        self.grid.near(x, s, |j| {
            let r2 = (self.position[j] - x).length_squared();
            let w = (1.0 - r2 / (s * s)).max(0.0) * self.normal[j].dot(n).max(0.0);
            sum += self.exitance[j] * w;
            w_sum += w;
        });
        if w_sum > 0.0 { sum / w_sum } else { Spectrum::ZERO }
    }

    /// Radiance leaving surface point `x` (outward normal `n`) at exit cosine `cos_o`
    /// outside: F_t(θ_o)/(c π) M_o(x), W/(m² sr).
    pub fn radiance(&self, x: Vec3, n: Vec3, cos_o: f32) -> Spectrum {
        self.exitance_at(x, n) * self.dipole.exit_lobe(cos_o)
    }
}

/// Every diffusion volume's irradiance samples (written each photon pass, after the
/// global photons are traced).
#[derive(Resource, Clone, Debug, Default)]
pub struct Subsurface {
    /// One cloud per diffusion volume.
    pub clouds: Vec<Cloud>,
}

impl Subsurface {
    /// The cloud of volume `v`.
    #[inline]
    pub fn cloud(&self, v: VolumeId) -> Option<&Cloud> {
        self.clouds.iter().find(|c| c.volume == v)
    }
}

/// The cloud of the diffusion volume a ray from `here` into `beyond` enters, if the
/// clouds are built and it enters one (clouds exist for the plan's diffusion volumes only).
#[inline]
pub fn entered<'a>(
    subsurface: Option<&'a Subsurface>,
    volumes: &crate::media::nested::Volumes,
    here: &crate::media::nested::MediumStack,
    beyond: &crate::media::nested::MediumStack,
) -> Option<&'a Cloud> {
    let v = volumes.owner(beyond)?;
    if volumes.owner(here) == Some(v) {
        return None;
    }
    // Clouds are built for diffusion volumes only.
    subsurface?.cloud(v)
}

/// What building the clouds reads besides the geometry.
pub struct Sources<'a> {
    /// Which volumes the dipole renders.
    pub plan: &'a crate::scene::translucency::TranslucencyPlan,
    /// The emitters, for direct irradiance.
    pub lights: &'a LightSet,
    /// The scene's medium outside volumes, if simulated.
    pub medium: Option<&'a Medium>,
    /// The global pass's deposits.
    pub deposits: &'a SubsurfaceDeposits,
    /// Shadow rays per area light at each point.
    pub shadow_rays: u32,
    /// The pass's seed.
    pub seed: u64,
}

/// Points at spacing `h` over triangles `tris`: per triangle ⌊A/h² + u⌋ of them, laid out
/// by the R2 sequence (Roberts 2018) from a random shift, folded into the triangle; each
/// with its shading normal and the triangle's geometric one (outward).
fn spread_points(
    geom: &SceneGeometry,
    tris: &[u32],
    h: f32,
    rng: &mut Rng,
) -> (Vec<Origin>, Vec<Vec3>, Vec<Vec3>) {
    const A1: f64 = 0.754_877_666_246_693;
    const A2: f64 = 0.569_840_290_998_053;
    let (mut p, mut n, mut g) = (Vec::new(), Vec::new(), Vec::new());
    for &t in tris {
        let t = t as usize;
        let count = (geom.area[t] / (h * h) + rng.uniform()).floor() as u32;
        let shift = rng.uniform2();
        for k in 0..count {
            // In f64: past ~10⁴ points a triangle, f32's k α would fall on a lattice.
            let r2 = |s: f32, a: f64| (s as f64 + a * k as f64).fract() as f32;
            let mut u = Vec2::new(r2(shift.x, A1), r2(shift.y, A2));
            if u.x + u.y > 1.0 {
                u = Vec2::ONE - u;
            }
            p.push(geom.triangle_point(t, [1.0 - u.x - u.y, u.x, u.y]));
            g.push(geom.ng[t]);
            let ns = geom.ns[t];
            let s = (ns[0] * (1.0 - u.x - u.y) + ns[1] * u.x + ns[2] * u.y).normalize_or_zero();
            n.push(if s.dot(geom.ng[t]) > 0.0 { s } else { geom.ng[t] });
        }
    }
    (p, n, g)
}

/// The cloud of volume `v` (dipole `dipole`, mean chord `chord`, bounded by `tris`).
pub fn build_cloud(
    geom: &SceneGeometry,
    (v, dipole, chord): (VolumeId, Dipole, f32),
    tris: &[u32],
    src: &Sources,
) -> Cloud {
    use rayon::prelude::*;
    let mut rng = Rng::new(src.seed, Domain::Subsurface, v as u64);
    let area: f32 = tris.iter().map(|&t| geom.area[t as usize]).sum();
    // A third of the diffusion length, an eighth of the chord at most (a forced dipole on a
    // thin object), and no more than MAX_POINTS points.
    let h = (dipole.diffusion_length() / 3.0)
        .min(chord / 8.0)
        .max((area / MAX_POINTS as f32).sqrt());
    let (origin, normal, ng) = spread_points(geom, tris, h, &mut rng);
    let position: Vec<Vec3> = origin.iter().map(|o| o.p).collect();
    let reach = dipole.reach();
    let grid = Grid::new(&position, reach / 4.0);
    // Direct transmitted irradiance, by shadow rays from just outside, in the volumes
    // there (none when this is the scene's only volume).
    let mut irradiance: Vec<Spectrum> = (0..position.len())
        .into_par_iter()
        .map(|i| {
            let outside = if geom.volumes.list.len() > 1 {
                geom.volumes_at(position[i] + ng[i] * (1e-4 * geom.bounds.radius))
            } else {
                crate::media::nested::MediumStack::OUTSIDE
            };
            let mut rng = Rng::new(
                src.seed ^ 0x5b5b,
                Domain::Subsurface,
                ((v as u64) << 40) + i as u64,
            );
            let n = normal[i];
            let at = (origin[i], ng[i], n);
            crate::render::direct::direct_reflected(
                geom,
                src.lights,
                (&outside, src.medium),
                src.shadow_rays.max(1) * POINT_SHADOW_RAYS,
                at,
                &mut rng,
                |wi| Spectrum::splat(dipole.transmittance(wi.dot(n))),
                crate::render::direct::Companion::None,
            )
        })
        .collect();
    // The deposits' irradiance at each point: the k nearest on its side (k − 1 of them
    // over π r_k², the k-th bounding the disk), within the dipole's reach.
    let mine: Vec<usize> = (0..src.deposits.position.len())
        .filter(|&k| src.deposits.volume[k] == v)
        .collect();
    if !mine.is_empty() {
        let at: Vec<Vec3> = mine.iter().map(|&k| src.deposits.position[k]).collect();
        let deposits = Grid::new(&at, reach / 4.0);
        let r0 = (DEPOSIT_K as f32
            / (std::f32::consts::PI * mine.len() as f32 / area.max(f32::MIN_POSITIVE)))
        .sqrt();
        irradiance.par_iter_mut().enumerate().for_each_init(
            Vec::new,
            |found: &mut Vec<(f32, usize)>, (i, e)| {
                let (x, n) = (position[i], normal[i]);
                let mut r = r0.min(reach);
                loop {
                    found.clear();
                    deposits.near(x, r, |j| {
                        let d2 = (at[j] - x).length_squared();
                        if d2 <= r * r && src.deposits.normal[mine[j]].dot(n) > 0.0 {
                            found.push((d2, j));
                        }
                    });
                    if found.len() >= DEPOSIT_K || r >= reach {
                        break;
                    }
                    r = (2.0 * r).min(reach);
                }
                let (r2, used) = if found.len() >= DEPOSIT_K {
                    found.select_nth_unstable_by(DEPOSIT_K - 1, |a, b| a.0.total_cmp(&b.0));
                    (found[DEPOSIT_K - 1].0, &found[..DEPOSIT_K - 1])
                } else {
                    (r * r, &found[..])
                };
                if r2 > 0.0 {
                    let flux: Spectrum = used.iter().map(|&(_, j)| src.deposits.power[mine[j]]).sum();
                    *e += flux / (std::f32::consts::PI * r2);
                }
            },
        );
    }
    // M_o = Σ R_d(√(r² + s²)) E_j h² + E_near C(s).
    let s = 2.0 * h;
    let near_mass = dipole.within(s);
    let exitance = (0..position.len())
        .into_par_iter()
        .map(|i| {
            let (x, n) = (position[i], normal[i]);
            let (mut far, mut near, mut near_count) = (Spectrum::ZERO, Spectrum::ZERO, 0.0f32);
            grid.near(x, reach, |j| {
                let r2 = (position[j] - x).length_squared();
                if r2 > reach * reach {
                    return;
                }
                far += dipole.profile((r2 + s * s).sqrt()) * irradiance[j];
                if r2 < s * s && normal[j].dot(n) > 0.0 {
                    near += irradiance[j];
                    near_count += 1.0;
                }
            });
            far * (h * h) + near / near_count.max(1.0) * near_mass
        })
        .collect();
    Cloud {
        volume: v,
        dipole,
        spacing: h,
        position,
        normal,
        irradiance,
        exitance,
        grid,
    }
}

/// The clouds of every diffusion volume of `geom`.
pub fn build(geom: &SceneGeometry, src: &Sources) -> Subsurface {
    let clouds = src
        .plan
        .volumes
        .iter()
        .filter_map(|t| Some((t.volume, t.dipole?, t.chord)))
        .map(|(v, dipole, chord)| build_cloud(geom, (v, dipole, chord), &geom.boundary_of(v), src))
        .collect();
    Subsurface { clouds }
}
