//! Nested dielectrics and the media inside closed meshes (Schmidt & Budge 2002, "Simple
//! nested dielectrics in ray traced images").
//!
//! Every closed mesh with a transmissive material (glass, rough glass) bounds a *volume*:
//! the material's index of refraction, the medium inside (the material's absorption plus
//! the scattering of an optional [`Interior`] component), and a priority. Surfaces with the
//! same material and interior bound one volume, so a solid may be made of several meshes.
//! A ray carries the volumes it is inside ([`MediumStack`], a multiset: overlapping copies
//! of one volume count as their union); the volume it travels in, the *owner*, is the
//! highest-priority entry (among equals, the one entered last); outside every volume it
//! travels in the scene's medium, index 1.
//!
//! Where volumes overlap (a liquid a few mm into its glass, water into the floor) the owner
//! fills the overlap: a hit that does not change the owner is a *false* hit, crossed without
//! interacting ([`Boundary::Pass`]); at a true interface the index ratio η = n_beyond /
//! n_here drives Fresnel, Snell and the radiance's 1/η² ([`Boundary::Interface`]). An
//! interface of equal indices (a box of fog of index 1 in air) is a *null* interface,
//! crossed like a false hit: every pass goes straight on, shadow rays included
//! ([`crate::geometry::bvh::SceneGeometry::transmittance`]), and a photon through it has met no
//! specular surface (its light is direct, by shadow rays, not a caustic).
//!
//! A ray that meets the back of a volume it does not carry (it started inside, or the mesh
//! is open) is taken to leave it. Camera rays start in the volumes around the camera, and
//! photons in those around their light ([`crate::geometry::bvh::SceneGeometry::volumes_at`]).

use bevy_ecs::prelude::Component;

use crate::Spectrum;
use crate::materials::bsdf::Material;
use crate::media::medium::Medium;
use crate::util::spectral::{Wavelength, dispersive_ior};

/// What fills a closed transmissive mesh besides its material's index and absorption
/// (optional component: without it the inside only absorbs, at priority 0, and its index
/// does not vary with wavelength). glTF: the material's `extras` and
/// `KHR_materials_dispersion` (see the loader).
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct Interior {
    /// Scattering coefficient σ_s inside, 1/m per channel (σ_a is the material's
    /// `absorption`).
    pub scattering: Spectrum,
    /// Henyey-Greenstein asymmetry g of the scattering, in (−1, 1).
    pub g: f32,
    /// Where volumes overlap, the higher priority fills the overlap (equal: the one the
    /// ray entered last).
    pub priority: i32,
    /// `KHR_materials_dispersion`'s dispersion, 20 / V_d (V_d the Abbe number; 0: the index
    /// is the same at every wavelength). The material's ior is n_d; the index at λ is
    /// [`crate::util::spectral::dispersive_ior`].
    pub dispersion: f32,
    /// Isotropic emission ε inside, W/(m³ sr) per channel (radiance emitted per metre of
    /// path): the volume is a light, its power 4π ε V ([`crate::lights::volume::VolumeLight`]).
    pub emission: Spectrum,
}

impl Default for Interior {
    fn default() -> Self {
        Self {
            scattering: Spectrum::ZERO,
            g: 0.0,
            priority: 0,
            dispersion: 0.0,
            emission: Spectrum::ZERO,
        }
    }
}

/// One volume: what a ray inside it travels through.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Volume {
    /// Index of refraction inside.
    pub ior: f32,
    /// The medium inside (`None`: clear, nothing absorbs or scatters).
    pub medium: Option<Medium>,
    /// See [`Interior::priority`].
    pub priority: i32,
    /// Abbe number V_d of the index (infinite: no dispersion).
    pub abbe: f32,
    /// See [`Interior::emission`], W/(m³ sr).
    pub emission: Spectrum,
}

impl Volume {
    /// True when the index varies with wavelength.
    #[inline]
    pub fn disperses(&self) -> bool {
        self.abbe.is_finite()
    }

    /// Index of refraction for a path carrying `w`: the index at its wavelength, n_d for RGB.
    #[inline]
    pub fn ior_at(&self, w: Wavelength) -> f32 {
        match w.nm() {
            Some(l) if self.disperses() => dispersive_ior(self.ior, self.abbe, l),
            _ => self.ior,
        }
    }
}

/// Most volumes a ray can be inside at once; a deeper nesting keeps the outer ones.
pub const MAX_NESTING: usize = 6;

/// Index of a volume in [`Volumes::list`].
pub type VolumeId = u16;

/// The volumes a ray is inside, in the order it entered them (a multiset).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MediumStack {
    ids: [VolumeId; MAX_NESTING],
    len: u8,
}

impl MediumStack {
    /// Outside every volume.
    pub const OUTSIDE: MediumStack = MediumStack {
        ids: [0; MAX_NESTING],
        len: 0,
    };

    /// True outside every volume.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The volumes entered, oldest first.
    #[inline]
    pub fn entries(&self) -> &[VolumeId] {
        &self.ids[..self.len as usize]
    }

    #[inline]
    fn contains(&self, v: VolumeId) -> bool {
        self.entries().contains(&v)
    }

    /// The stack after entering `v` (unchanged when full).
    #[inline]
    pub fn entered(mut self, v: VolumeId) -> Self {
        if (self.len as usize) < MAX_NESTING {
            self.ids[self.len as usize] = v;
            self.len += 1;
        }
        self
    }

    /// The stack after leaving `v`: its last entry removed.
    #[inline]
    fn without(mut self, v: VolumeId) -> Self {
        if let Some(i) = self.entries().iter().rposition(|&e| e == v) {
            self.ids.copy_within(i + 1..self.len as usize, i);
            self.len -= 1;
        }
        self
    }
}

/// What a ray carrying a [`MediumStack`] meets at a volume's boundary.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Boundary {
    /// An interface between two media: `eta` = n_beyond / n_here, `beyond` the stack of a
    /// ray that crosses it (a reflected ray keeps its own).
    Interface {
        /// Relative index of refraction η_t / η_i.
        eta: f32,
        /// The stack past the interface.
        beyond: MediumStack,
    },
    /// A false hit (the boundary of a volume that owns neither side) or a null interface
    /// (equal, non-dispersive indices on both sides: an ior-1 box of fog in air); the ray goes on
    /// straight with this stack, without interacting.
    Pass(MediumStack),
}

/// Every volume of a scene and the volume each surface bounds.
#[derive(Clone, Debug, Default)]
pub struct Volumes {
    /// The volumes.
    pub list: Vec<Volume>,
    /// Per surface record: the volume it bounds (transmissive materials only).
    pub of_surface: Vec<Option<VolumeId>>,
    /// The material and interior of each volume.
    keys: Vec<(Material, Interior)>,
}

impl Volumes {
    /// Adds surface record `surface` (the next one) with its material and interior: a
    /// transmissive material bounds the volume of its material and interior, a new one
    /// unless an earlier surface has the same.
    pub fn add_surface(&mut self, material: &Material, interior: Option<&Interior>) {
        let ior = match *material {
            Material::Glass { ior, .. }
            | Material::RoughGlass { ior, .. }
            | Material::Transmission { ior, .. }
                if material.bounds_volume() =>
            {
                ior
            }
            _ => {
                self.of_surface.push(None);
                return;
            }
        };
        let interior = interior.copied().unwrap_or_default();
        let key = (*material, interior);
        let id = match self.keys.iter().position(|k| *k == key) {
            Some(i) => i,
            None => {
                let absorption = match *material {
                    Material::Glass { absorption, .. }
                    | Material::RoughGlass { absorption, .. }
                    | Material::Transmission { absorption, .. } => absorption,
                    _ => Spectrum::ZERO,
                };
                let medium = Medium {
                    sigma_a: absorption,
                    sigma_s: interior.scattering,
                    g: interior.g,
                };
                self.keys.push(key);
                self.list.push(Volume {
                    ior,
                    medium: (medium.sigma_t().max_element() > 0.0).then_some(medium),
                    priority: interior.priority,
                    abbe: if interior.dispersion > 0.0 {
                        20.0 / interior.dispersion
                    } else {
                        f32::INFINITY
                    },
                    emission: interior.emission,
                });
                self.list.len() - 1
            }
        };
        self.of_surface.push(Some(id as VolumeId));
    }

    /// True when some volume's inside scatters (its segments are marched, its photons
    /// stored in the volume map).
    pub fn scatters(&self) -> bool {
        self.list
            .iter()
            .any(|v| v.medium.is_some_and(|m| m.sigma_s.max_element() > 0.0))
    }

    /// The volume a ray with stack `s` travels in: the highest priority, the latest among
    /// equals; `None` outside every volume.
    #[inline]
    pub fn owner(&self, s: &MediumStack) -> Option<VolumeId> {
        let mut best: Option<VolumeId> = None;
        for &v in s.entries() {
            if best.is_none_or(|b| self.list[v as usize].priority >= self.list[b as usize].priority) {
                best = Some(v);
            }
        }
        best
    }

    /// Radiance emitted along `d` metres of a ray with stack `s` carrying `w`, towards the
    /// ray's origin, W/(m² sr): ∫₀ᵈ e^(−σ_t t) ε dt = ε (1 − e^(−σ_t d)) / σ_t per channel
    /// (ε d where σ_t = 0) in the owner's medium; zero outside every volume and in volumes
    /// that do not emit. RGB: the caller weighs it by the wavelength ([`Wavelength::weigh`]).
    #[inline]
    pub fn emitted_along(&self, s: &MediumStack, d: f32, w: Wavelength) -> Spectrum {
        let Some(v) = self.owner(s).map(|v| &self.list[v as usize]) else {
            return Spectrum::ZERO;
        };
        if v.emission.max_element() <= 0.0 || !d.is_finite() {
            return Spectrum::ZERO;
        }
        let sigma = v.medium.map_or(Spectrum::ZERO, |m| m.seen_by(w).sigma_t());
        // (1 − e^(−σ_t d)) / σ_t by expm1: no cancellation where σ_t d is small.
        let reach = Spectrum::from_array(
            sigma
                .to_array()
                .map(|st| if st > 0.0 { -(-st * d).exp_m1() / st } else { d }),
        );
        v.emission * reach
    }

    /// True when some volume emits light.
    #[inline]
    pub fn any_emissive(&self) -> bool {
        self.list.iter().any(|v| v.emission.max_element() > 0.0)
    }

    /// True when some volume's index varies with wavelength.
    #[inline]
    pub fn any_dispersive(&self) -> bool {
        self.list.iter().any(Volume::disperses)
    }

    /// True when the hit on `surface` from side `front` by a ray with stack `s` is an
    /// interface with a dispersive volume on either side: an RGB path takes one wavelength
    /// there before [`Self::crossing`].
    #[inline]
    pub fn disperses_at(&self, s: &MediumStack, surface: u32, front: bool) -> bool {
        let Some(Some(v)) = self.of_surface.get(surface as usize) else {
            return false;
        };
        let disperses = |o: Option<VolumeId>| o.is_some_and(|o| self.list[o as usize].disperses());
        match self.boundary(s, surface, front, Wavelength::Rgb) {
            Some(Boundary::Interface { beyond, .. }) => {
                disperses(Some(*v)) || disperses(self.owner(s)) || disperses(self.owner(&beyond))
            }
            _ => false,
        }
    }

    /// The medium a ray with stack `s` travels through: its owner's (`None` if clear), or
    /// `outside` (the scene's medium) outside every volume.
    #[inline]
    pub fn medium<'a>(&'a self, s: &MediumStack, outside: Option<&'a Medium>) -> Option<&'a Medium> {
        match self.owner(s) {
            Some(v) => self.list[v as usize].medium.as_ref(),
            None => outside,
        }
    }

    /// [`Self::boundary`] as the passes use it: the relative index η_t / η_i of the surface
    /// seen from the side `front` by a path carrying `w` and the stack past it, or `Err`
    /// with the stack to go on straight with (a false hit). A surface that bounds no volume
    /// is not transmissive (every glass bounds one): η = 1 there, unused.
    #[inline]
    pub fn crossing(
        &self,
        s: &MediumStack,
        surface: u32,
        front: bool,
        w: Wavelength,
    ) -> Result<(f32, MediumStack), MediumStack> {
        match self.boundary(s, surface, front, w) {
            Some(Boundary::Interface { eta, beyond }) => Ok((eta, beyond)),
            Some(Boundary::Pass(beyond)) => Err(beyond),
            None => Ok((1.0, *s)),
        }
    }

    /// What a ray with stack `s` carrying `w` meets at a hit on surface record `surface`
    /// from its front (`front`: the normal's side, the outside) or back; `None` when the
    /// surface bounds no volume.
    #[inline]
    pub fn boundary(&self, s: &MediumStack, surface: u32, front: bool, w: Wavelength) -> Option<Boundary> {
        let v = (*self.of_surface.get(surface as usize)?)?;
        let here = self.owner(s);
        let carried = s.contains(v);
        let beyond = if front { s.entered(v) } else { s.without(v) };
        let there = self.owner(&beyond);
        let ior = |o: Option<VolumeId>| o.map_or(1.0, |o| self.list[o as usize].ior_at(w));
        let disperses = |o: Option<VolumeId>| o.is_some_and(|o| self.list[o as usize].disperses());
        // An interface of equal indices on both sides at every wavelength is a null
        // interface: it neither reflects nor refracts, so it is crossed like a false hit
        // (shadow rays too), and a photon crossing it has met no specular surface; unless
        // the surface also scatters otherwise (a partial transmission's base).
        let interface = |eta: f32, beyond: MediumStack| {
            if eta == 1.0
                && !matches!(self.keys[v as usize].0, Material::Transmission { transmission, .. } if transmission < 1.0)
                && !disperses(Some(v))
                && !disperses(here)
                && !disperses(self.owner(&beyond))
            {
                Boundary::Pass(beyond)
            } else {
                Boundary::Interface { eta, beyond }
            }
        };
        if !front && !carried {
            // Leaving a volume the ray did not know it was in: an interface unless a
            // higher-priority volume owns the ray's place.
            let mine = self.list[v as usize].priority;
            return Some(match here {
                Some(h) if self.list[h as usize].priority > mine => Boundary::Pass(beyond),
                _ => interface(ior(here) / self.list[v as usize].ior_at(w), beyond),
            });
        }
        if there == here {
            return Some(Boundary::Pass(beyond));
        }
        Some(interface(ior(there) / ior(here), beyond))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const W: Wavelength = Wavelength::Rgb;

    fn glass(ior: f32) -> Material {
        Material::Glass {
            ior,
            absorption: Spectrum::ZERO,
        }
    }

    /// Surfaces: 0 = a glass (1.5, priority `pg`), 1 = a liquid (1.33, priority 0).
    fn glass_and_liquid(pg: i32) -> Volumes {
        let mut v = Volumes::default();
        let gi = Interior {
            priority: pg,
            ..Default::default()
        };
        v.add_surface(&glass(1.5), Some(&gi));
        v.add_surface(&glass(1.33), None);
        v
    }

    fn interface(b: Option<Boundary>) -> (f32, MediumStack) {
        match b {
            Some(Boundary::Interface { eta, beyond }) => (eta, beyond),
            other => panic!("expected an interface, got {other:?}"),
        }
    }

    #[test]
    fn a_liquid_overlapping_its_higher_priority_glass_meets_it_where_the_glass_ends() {
        let v = glass_and_liquid(1);
        // Air -> glass wall: 1.5 / 1.
        let (eta, s) = interface(v.boundary(&MediumStack::OUTSIDE, 0, true, W));
        assert!((eta - 1.5).abs() < 1e-6);
        // Inside the wall the liquid's surface is a false hit (the glass owns the overlap).
        let Some(Boundary::Pass(s)) = v.boundary(&s, 1, true, W) else {
            panic!("the liquid's surface inside the glass must be a false hit")
        };
        // The glass's inner wall: glass -> liquid, 1.33 / 1.5; the ray is in the liquid.
        let (eta, s) = interface(v.boundary(&s, 0, false, W));
        assert!((eta - 1.33 / 1.5).abs() < 1e-6);
        assert_eq!(v.owner(&s), Some(1));
        // Its free surface: liquid -> air.
        let (eta, s) = interface(v.boundary(&s, 1, false, W));
        assert!((eta - 1.0 / 1.33).abs() < 1e-6);
        assert!(s.is_empty());
    }

    #[test]
    fn equal_priorities_give_the_overlap_to_the_volume_entered_last() {
        let v = glass_and_liquid(0);
        let (_, s) = interface(v.boundary(&MediumStack::OUTSIDE, 0, true, W));
        let (eta, s) = interface(v.boundary(&s, 1, true, W));
        assert!((eta - 1.33 / 1.5).abs() < 1e-6);
        assert!(matches!(v.boundary(&s, 0, false, W), Some(Boundary::Pass(_))));
    }

    #[test]
    fn overlapping_copies_of_one_volume_are_their_union_and_unknown_backs_are_exits() {
        let v = glass_and_liquid(0);
        let (_, s) = interface(v.boundary(&MediumStack::OUTSIDE, 0, true, W));
        // A second copy of the glass entered from inside the first: no interface.
        let Some(Boundary::Pass(s2)) = v.boundary(&s, 0, true, W) else {
            panic!("entering an overlapping copy must pass")
        };
        let Some(Boundary::Pass(s3)) = v.boundary(&s2, 0, false, W) else {
            panic!("leaving one copy inside the other must pass")
        };
        assert_eq!(s3, s);
        // A ray that starts inside (empty stack) and meets the back leaves the glass.
        let (eta, s) = interface(v.boundary(&MediumStack::OUTSIDE, 0, false, W));
        assert!((eta - 1.0 / 1.5).abs() < 1e-6 && s.is_empty());
    }
}
