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
use glam::Vec3;

use crate::Spectrum;
use crate::media::nested::MediumStack;
use crate::photon::encoding::{decode_octahedral, encode_octahedral};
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
        /// The photon's path is odd-numbered: the volume estimate takes its radius from
        /// one half of the paths and counts the other's photons
        /// ([`crate::photon::volume_estimate::in_scattered_radiance`]).
        pub const HALF: u8 = 1 << 1;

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
    /// Index of the emitter in [`crate::lights::emitter::LightSet`].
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

/// Present: each map build consumes its [`StoredPhotons<M>`], freeing each column once it
/// is encoded (progressive passes, which read no full-precision photon after the maps).
#[derive(Resource, Debug, Default)]
pub struct ConsumeStoredPhotons;
