//! Photon storage: structure-of-arrays resources, one per map, and the compact encodings
//! used by the balanced map ([`crate::photon::kdtree::PhotonMap`]).
//!
//! A map's kind is a marker type ([`Global`], [`Caustic`], [`Volume`], [`Irradiance`]),
//! so one generic system serves every map and the schedule still names each map's
//! resource apart. Two traits say what a kind is: every map has a [`MapLayout`] (how its
//! photons are stored); the maps photons are traced for are also a [`PhotonPass`] (how
//! they are emitted and which paths they keep).

use std::marker::PhantomData;

use bevy_ecs::prelude::Resource;
use glam::{Vec2, Vec3};

use crate::Spectrum;
use crate::media::nested::MediumStack;
use crate::util::spectral::Wavelength;

/// How a map's photons are stored: its name and what its direction column holds. Flag
/// bits are defined per layout too ([`flags::surface`], [`flags::volume`]).
pub trait MapLayout: Send + Sync + 'static {
    /// Name used in reports ("global", "caustic").
    const NAME: &'static str;
    /// The direction column of the balanced map: the surface normal on the side the photon
    /// arrived from (surface maps: Lambertian estimates need no incident direction, and the
    /// normal keeps photons of an adjacent wall or a wall's far side out of an estimate), or
    /// the incident direction wi (the volume map, for the phase function).
    const KEEPS_NORMAL: bool = true;
}

/// A photon pass: a map whose photons are emitted from the lights and traced.
pub trait PhotonPass: MapLayout {
    /// True for a map that keeps only L S+ D paths: its photons are aimed at specular
    /// objects, discarded if their first hit is diffuse, and end at their first diffuse hit.
    const CAUSTIC_PATHS_ONLY: bool;
}

/// The global map: every photon stored at a diffuse surface by the global pass, including
/// direct (first-hit) photons, since final gathering reads it as the complete incident
/// illumination one bounce away from the camera.
pub struct Global;
impl MapLayout for Global {
    const NAME: &'static str = "global";
}
impl PhotonPass for Global {
    const CAUSTIC_PATHS_ONLY: bool = false;
}

/// The caustic map: photons whose path is L S+ D, stored at their first diffuse hit.
pub struct Caustic;
impl MapLayout for Caustic {
    const NAME: &'static str = "caustic";
}
impl PhotonPass for Caustic {
    const CAUSTIC_PATHS_ONLY: bool = true;
}

/// Not a photon map but built like one: irradiance precomputed at a subset of the global
/// map's photons (Christensen's radiance photons). Its "power" column holds irradiance E
/// (W/m²) and its direction column the surface normal.
pub struct Irradiance;
impl MapLayout for Irradiance {
    const NAME: &'static str = "irradiance";
}

/// The volume map: photons stored at scattering events in the medium, except a photon's
/// first flight from the light (single scattering is ray-marched). Its "normal" column is
/// unused (zero).
pub struct Volume;
impl MapLayout for Volume {
    const NAME: &'static str = "volume";
    const KEEPS_NORMAL: bool = false;
}

/// Volume photons found by the photon pass of map `M`; the volume map merges every pass's.
#[derive(Resource)]
pub struct VolumeScatter<M: PhotonPass> {
    /// The photons, in photon-index order.
    pub photons: StoredPhotons<Volume>,
    _kind: PhantomData<M>,
}

impl<M: PhotonPass> VolumeScatter<M> {
    /// Wraps a pass's volume photons.
    pub fn new(photons: StoredPhotons<Volume>) -> Self {
        Self {
            photons,
            _kind: PhantomData,
        }
    }
}

/// Bit flags of a stored photon, defined per kind of map: a surface map's bits and the
/// volume map's mean different things (and overlap).
pub mod flags {
    /// The photon carries one wavelength (`StoredPhotons::lambda`) and its power in every
    /// channel, in either layout.
    pub const SPECTRAL: u8 = 1 << 0;

    /// Flags of surface photons (the global and caustic maps).
    pub mod surface {
        /// Stored at the first surface hit after leaving the light (direct illumination).
        pub const DIRECT: u8 = 1 << 2;
        /// Its path so far is L S+ D (a caustic photon).
        pub const CAUSTIC: u8 = 1 << 3;
        /// The last event before this hit other than mirror or glass bounces was a
        /// scattering in the medium (L … M S* D).
        pub const MEDIUM_LAST: u8 = 1 << 4;
        /// Stored on a glossy surface: the direction column holds the incident direction
        /// wi (for f_r(x, wi, wo)) instead of the surface normal.
        pub const INCIDENT: u8 = 1 << 5;
    }

    /// Flags of volume photons.
    pub mod volume {
        /// The flags of a volume photon after `order` earlier scatterings in the medium
        /// (saturating at 15), held in the high four bits.
        #[inline]
        pub fn with_order(order: u32) -> u8 {
            (order.min(15) as u8) << 4
        }

        /// The scattering order stored by [`with_order`].
        #[inline]
        pub fn order(f: u8) -> u32 {
            (f >> 4) as u32
        }
    }
}

/// The photons of one emitter: a run of consecutive photon indices.
#[derive(Clone, Copy, Debug)]
pub struct EmitterRun {
    /// Index of the emitter in [`LightSet`].
    pub light: u32,
    /// Index of the run's first photon in [`PhotonRays::attempt`].
    pub first: u32,
    /// The emitter's sample number j of the run's first photon.
    pub sample: u64,
    /// Power of a photon of unit emission weight, W per channel: c Φ / n, with c the
    /// emitter's coverage and n its emission samples.
    pub power: Spectrum,
    /// Shift of the emitter's R_4 sequence.
    pub shift: [f64; 4],
    /// The volumes the photons start in, unless the emitter finds them per photon (a
    /// volume light).
    pub start: MediumStack,
}

/// Photons leaving the lights (output of emission, input of bouncing): per photon only
/// which emission attempt reached the target, 2 bytes; the photon pass regenerates each
/// ray from it ([`crate::photon::emission::Emission::photon`]).
#[derive(Resource)]
pub struct PhotonRays<M: PhotonPass> {
    /// The photons of each emitter, by increasing first photon index.
    pub runs: Vec<crate::photon::store::EmitterRun>,
    /// Per photon: its accepted emission attempt, 1 for point j of its emitter's sequence,
    /// later ones for retries; 0 when none of them reached the target (not traced).
    pub attempt: Vec<u16>,
    /// Emission samples taken, including directions skipped because they missed the
    /// target (the n in P_light / n).
    pub emitted: u64,
    _kind: PhantomData<M>,
}

impl<M: PhotonPass> Default for PhotonRays<M> {
    fn default() -> Self {
        Self {
            runs: Vec::new(),
            attempt: Vec::new(),
            emitted: 0,
            _kind: PhantomData,
        }
    }
}

impl<M: PhotonPass> PhotonRays<M> {
    /// Number of photons emitted, traced or not.
    pub fn len(&self) -> usize {
        self.attempt.len()
    }

    /// True when no photon was emitted.
    pub fn is_empty(&self) -> bool {
        self.attempt.is_empty()
    }
}

/// Bytes a stored photon of [`StoredPhotons`] takes (RGB: no wavelength column).
pub const STORED_BYTES_PER_PHOTON: usize = 2 * size_of::<Vec3>() + size_of::<u16>() + size_of::<u8>();

/// Bytes a photon's emission record takes in [`PhotonRays`] (its accepted attempt).
pub const RAY_BYTES_PER_PHOTON: usize = size_of::<u16>();

/// Photons stored at diffuse hits, in photon-index order (output of bouncing, input of the
/// map build): position and power at full precision, the direction as the map codes it;
/// [`STORED_BYTES_PER_PHOTON`] (27) bytes a photon.
#[derive(Resource)]
pub struct StoredPhotons<M: MapLayout> {
    /// Position, m.
    pub position: Vec<Vec3>,
    /// Power Φ, W per channel.
    pub power: Vec<Spectrum>,
    /// The one direction the map keeps ([`MapLayout::KEEPS_NORMAL`]): the unit shading
    /// normal of the surface (before any normal map) on the side the photon arrived from
    /// (surface maps), or the unit direction towards where it came from, wi (the volume
    /// map, and photons on glossy or textured surfaces, flagged
    /// [`flags::surface::INCIDENT`]), octahedral-coded as the balanced map keeps it
    /// ([`encode_octahedral`], 2 bytes; [`Self::direction`] decodes it).
    pub dir: Vec<u16>,
    /// [`flags`] bits.
    pub flags: Vec<u8>,
    /// Wavelength of each photon, nm (0 for RGB photons); empty while every photon is RGB,
    /// so scenes without spectral transport keep no such column.
    pub lambda: Vec<f32>,
    _kind: PhantomData<M>,
}

impl<M: MapLayout> Default for StoredPhotons<M> {
    fn default() -> Self {
        Self {
            position: Vec::new(),
            power: Vec::new(),
            dir: Vec::new(),
            flags: Vec::new(),
            lambda: Vec::new(),
            _kind: PhantomData,
        }
    }
}

impl<M: MapLayout> StoredPhotons<M> {
    /// Number of stored photons.
    pub fn len(&self) -> usize {
        self.position.len()
    }

    /// True when the map is empty.
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// Appends one RGB photon arriving from `wi` on a surface of normal `normal` (keeping
    /// the one of them the map uses).
    #[inline]
    pub fn push(&mut self, position: Vec3, power: Spectrum, wi: Vec3, normal: Vec3, flag: u8) {
        self.push_carrying(position, power, wi, normal, flag, Wavelength::Rgb);
    }

    /// [`Self::push`] for a photon carrying `w`: one of a single wavelength is flagged
    /// [`flags::SPECTRAL`] and keeps its wavelength.
    #[inline]
    pub fn push_carrying(
        &mut self,
        position: Vec3,
        power: Spectrum,
        wi: Vec3,
        normal: Vec3,
        flag: u8,
        w: Wavelength,
    ) {
        let normal_kept = M::KEEPS_NORMAL && flag & flags::surface::INCIDENT == 0;
        self.dir
            .push(encode_octahedral(if normal_kept { normal } else { wi }));
        match w.nm() {
            Some(l) => {
                self.lambda.resize(self.position.len(), 0.0);
                self.lambda.push(l);
                self.flags.push(flag | flags::SPECTRAL);
            }
            None => {
                if !self.lambda.is_empty() {
                    self.lambda.push(0.0);
                }
                self.flags.push(flag);
            }
        }
        self.position.push(position);
        self.power.push(power);
    }

    /// The unit direction photon `i` keeps (decoded [`Self::dir`]).
    #[inline]
    pub fn direction(&self, i: usize) -> Vec3 {
        decode_octahedral(self.dir[i])
    }

    /// What photon `i` carries.
    #[inline]
    pub fn wavelength(&self, i: usize) -> Wavelength {
        match self.lambda.get(i) {
            Some(&l) if l > 0.0 => Wavelength::Nm(l),
            _ => Wavelength::Rgb,
        }
    }

    /// Copies every photon of `other` to the end of `self`, wavelengths included.
    pub fn extend_from(&mut self, other: &Self) {
        if !other.lambda.is_empty() || !self.lambda.is_empty() {
            self.lambda.resize(self.position.len(), 0.0);
            self.lambda.extend_from_slice(&other.lambda);
            self.lambda.resize(self.position.len() + other.len(), 0.0);
        }
        self.position.extend_from_slice(&other.position);
        self.power.extend_from_slice(&other.power);
        self.dir.extend_from_slice(&other.dir);
        self.flags.extend_from_slice(&other.flags);
    }

    /// Moves every photon of `other` to the end of `self`.
    pub fn append(&mut self, mut other: Self) {
        if !other.lambda.is_empty() || !self.lambda.is_empty() {
            self.lambda.resize(self.position.len(), 0.0);
            other.lambda.resize(other.position.len(), 0.0);
            self.lambda.append(&mut other.lambda);
        }
        self.position.append(&mut other.position);
        self.power.append(&mut other.power);
        self.dir.append(&mut other.dir);
        self.flags.append(&mut other.flags);
    }

    /// An empty set with room for `n` photons.
    pub fn with_capacity(n: usize) -> Self {
        Self {
            position: Vec::with_capacity(n),
            power: Vec::with_capacity(n),
            dir: Vec::with_capacity(n),
            flags: Vec::with_capacity(n),
            lambda: Vec::new(),
            _kind: PhantomData,
        }
    }
}

/// Ward's shared-exponent RGBE: four bytes for a non-negative colour, at most 1/128 of
/// the largest channel off. Each channel's mantissa is rounded up with probability equal
/// to its fractional part (the dither `u` in [0, 1), one uniform number a photon), so the
/// decoded value is exact *in expectation*: photons of equal power (every photon of a
/// light) no longer share one rounding error, which a progressive render would never
/// average away (it was up to 0.4% of every estimate).
#[inline]
pub fn encode_rgbe(c: Spectrum, u: f32) -> u32 {
    let m = c.max_element();
    if !m.is_finite() || m <= 1e-32 {
        return 0;
    }
    let mut e = m.log2().floor() as i32 + 1;
    let mut scale = (-e as f32).exp2() * 256.0;
    // Room to round the largest channel up: its mantissa must stay below 255.
    if m * scale >= 255.0 {
        e += 1;
        scale *= 0.5;
    }
    let q = |x: f32| ((x.max(0.0) * scale + u) as u32).min(255);
    q(c.x) | (q(c.y) << 8) | (q(c.z) << 16) | (((e + 128) as u32 & 0xff) << 24)
}

/// Inverse of [`encode_rgbe`].
#[inline]
pub fn decode_rgbe(v: u32) -> Spectrum {
    let e = (v >> 24) as i32;
    if e == 0 {
        return Spectrum::ZERO;
    }
    let f = ((e - 128 - 8) as f32).exp2();
    Spectrum::new(
        (v & 0xff) as f32 * f,
        ((v >> 8) & 0xff) as f32 * f,
        ((v >> 16) & 0xff) as f32 * f,
    )
}

/// A single-wavelength photon in the four bytes of an RGBE power: its wavelength in the
/// low 16 bits (360-830 nm in steps of 0.0072 nm) and its power with an 8-bit mantissa
/// and exponent above (rounded up with probability of its fraction `u`, as
/// [`encode_rgbe`], so exact in expectation).
#[inline]
pub fn encode_spectral(lambda: f32, power: f32, u: f32) -> u32 {
    use crate::util::spectral::{LAMBDA_MAX, LAMBDA_MIN};
    let t = ((lambda - LAMBDA_MIN) / (LAMBDA_MAX - LAMBDA_MIN)).clamp(0.0, 1.0);
    let l = (t * u16::MAX as f32).round() as u32;
    let e = encode_rgbe(Spectrum::new(power, 0.0, 0.0), u);
    l | ((e & 0xff) << 16) | (e & 0xff00_0000)
}

/// Inverse of [`encode_spectral`]: (wavelength nm, power W).
#[inline]
pub fn decode_spectral(v: u32) -> (f32, f32) {
    use crate::util::spectral::{LAMBDA_MAX, LAMBDA_MIN};
    let lambda = LAMBDA_MIN + (v & 0xffff) as f32 / u16::MAX as f32 * (LAMBDA_MAX - LAMBDA_MIN);
    let power = decode_rgbe(((v >> 16) & 0xff) | (v & 0xff00_0000)).x;
    (lambda, power)
}

/// The dither [`encode_rgbe`] uses for photon `i`: a uniform number in [0, 1) from a hash
/// of the index.
#[inline]
pub fn rgbe_dither(i: u32) -> f32 {
    (crate::util::rng::mix64(i as u64 ^ 0x5247_4245) >> 40) as f32 / (1u64 << 24) as f32
}

/// Octahedral encoding of a unit vector in two bytes (Cigolle et al. 2014).
#[inline]
pub fn encode_octahedral(d: Vec3) -> u16 {
    let l1 = d.x.abs() + d.y.abs() + d.z.abs();
    let mut p = Vec2::new(d.x, d.y) / l1.max(1e-30);
    if d.z < 0.0 {
        p = (Vec2::ONE - Vec2::new(p.y.abs(), p.x.abs())) * Vec2::new(p.x.signum(), p.y.signum());
    }
    let q = |x: f32| (((x.clamp(-1.0, 1.0) * 0.5 + 0.5) * 255.0).round() as u16).min(255);
    q(p.x) | (q(p.y) << 8)
}

/// Inverse of [`encode_octahedral`].
#[inline]
pub fn decode_octahedral(v: u16) -> Vec3 {
    let x = (v & 0xff) as f32 / 255.0 * 2.0 - 1.0;
    let y = (v >> 8) as f32 / 255.0 * 2.0 - 1.0;
    let z = 1.0 - x.abs() - y.abs();
    let t = (-z).max(0.0);
    let xx = x + if x >= 0.0 { -t } else { t };
    let yy = y + if y >= 0.0 { -t } else { t };
    Vec3::new(xx, yy, z).normalize_or(Vec3::Z)
}

/// Present: each map build consumes its [`StoredPhotons<M>`], freeing each column once it
/// is encoded (progressive passes, which read no full-precision photon after the maps).
#[derive(Resource, Debug, Default)]
pub struct ConsumeStoredPhotons;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rgbe_round_trip_within_one_percent_of_the_largest_channel() {
        for c in [
            Spectrum::new(1.0, 0.5, 0.25),
            Spectrum::new(3e-7, 1e-7, 0.0),
            Spectrum::splat(123.0),
        ] {
            for u in [0.0, 0.5, 0.999] {
                let d = decode_rgbe(encode_rgbe(c, u));
                assert!(
                    (d - c).abs().max_element() <= 0.01 * c.max_element(),
                    "{c} -> {d}"
                );
            }
        }
        assert_eq!(decode_rgbe(encode_rgbe(Spectrum::ZERO, 0.5)), Spectrum::ZERO);
        assert_eq!(
            decode_rgbe(encode_rgbe(Spectrum::splat(f32::NAN), 0.5)),
            Spectrum::ZERO
        );
    }

    #[test]
    fn dithered_rgbe_is_exact_on_average() {
        // One power for all photons (as a light gives): the mean of the decoded powers over
        // many dithers converges to it, where one rounding would be off by up to 0.4%.
        let c = Spectrum::new(0.123_456_7, 0.061_7, 0.0);
        let n = 1 << 16;
        let mean = (0..n)
            .map(|i| decode_rgbe(encode_rgbe(c, rgbe_dither(i))))
            .sum::<Spectrum>()
            / n as f32;
        let rel = ((mean - c) / c.max(Spectrum::splat(1e-30))).abs();
        assert!(rel.x < 2e-4 && rel.y < 4e-4, "{mean} vs {c}");
        let fixed = decode_rgbe(encode_rgbe(c, 0.0));
        assert!(
            (fixed.x / c.x - 1.0).abs() > 1e-3,
            "one rounding would be visible: {fixed}"
        );
    }

    #[test]
    fn spectral_photons_keep_their_wavelength_and_power() {
        for (l, p) in [(360.0, 1e-6), (486.13, 0.25), (656.27, 3.0), (830.0, 1e3)] {
            let (dl, dp) = decode_spectral(encode_spectral(l, p, 0.5));
            assert!((dl - l).abs() < 0.01, "{l} -> {dl}");
            assert!((dp / p - 1.0).abs() < 0.01, "{p} -> {dp}");
        }
        // Exact in expectation, as RGBE.
        let n = 1 << 14;
        let mean: f64 = (0..n)
            .map(|i| decode_spectral(encode_spectral(550.0, 0.123_456, rgbe_dither(i))).1 as f64)
            .sum::<f64>()
            / n as f64;
        assert!((mean / 0.123_456 - 1.0).abs() < 3e-4, "{mean}");
    }

    #[test]
    fn octahedral_round_trip_within_a_degree() {
        for d in [
            Vec3::Z,
            -Vec3::Z,
            Vec3::X,
            Vec3::new(0.3, -0.7, -0.2).normalize(),
            Vec3::new(-0.5, 0.5, 0.7).normalize(),
        ] {
            let e = decode_octahedral(encode_octahedral(d));
            assert!(
                e.dot(d) > 0.9998f32.min((1.0f32).to_radians().cos()),
                "{d} -> {e}"
            );
        }
    }
}
