//! Transmittance along a shadow ray through the scene's media: Beer-Lambert over the
//! segments between the volumes' boundaries, crossing the surfaces a ray passes (false hits,
//! null interfaces), zero at any other surface. Used by direct light, the march, the
//! subsurface samples and the oracle alike.

use glam::Vec3;

use crate::Spectrum;
use crate::geometry::bvh::SceneGeometry;
use crate::media::medium::Medium;
use crate::media::nested::MediumStack;
use crate::util::spectral::Wavelength;

impl SceneGeometry {
    /// Transmittance of a shadow ray from `o` along unit `d` over `dist` m, starting in the
    /// volumes of `stack` (`outside`: the scene's medium) and carrying `w`: the product of
    /// Beer-Lambert over its segments, crossing false hits and null interfaces
    /// ([`crate::media::nested::Boundary::Pass`]); zero where any other surface blocks it. A ray
    /// nothing blocks costs one occlusion query, as without volumes.
    pub fn transmittance(
        &self,
        (o, d, dist): (Vec3, Vec3, f32),
        stack: &MediumStack,
        outside: Option<&Medium>,
        w: Wavelength,
    ) -> Spectrum {
        let beer = |s: &MediumStack, t: f32| {
            self.volumes
                .medium(s, outside)
                .map_or(Spectrum::ONE, |m| m.seen_by(w).transmittance(t))
        };
        if self.unoccluded(o, d, dist) {
            return beer(stack, dist);
        }
        if self.volumes.list.is_empty() {
            return Spectrum::ZERO;
        }
        let (mut o, mut left, mut stack, mut tr) = (o, dist, *stack, Spectrum::ONE);
        // Each crossing moves on past the surface; a ray through more than this many
        // boundaries (a pathological mesh) counts as blocked.
        for _ in 0..64 {
            let Some(hit) = self.intersect(o, d, left) else {
                return tr * beer(&stack, left);
            };
            let sp = self.surface_point(&hit);
            let front = d.dot(sp.ng) <= 0.0;
            match self.volumes.crossing(&stack, sp.surface, front, w) {
                Err(passed) => {
                    tr *= beer(&stack, hit.t);
                    stack = passed;
                    left -= hit.t;
                    o = self.spawn(sp.origin(), sp.ng, d);
                }
                Ok(_) => return Spectrum::ZERO,
            }
        }
        Spectrum::ZERO
    }
}
