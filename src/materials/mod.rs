//! Materials: the scattering functions every pass uses (one per rule, with the transport
//! mode), the microfacet distributions of glossy lobes, textures, and the optics all of
//! them share (reflection, refraction, Fresnel, the shading-normal adjoint).

pub mod bsdf;
pub mod glossy;
pub mod microfacet;
pub mod optics;
pub mod texture;
