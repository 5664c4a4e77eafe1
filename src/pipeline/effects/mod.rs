//! The render's plugins, one file each: the skeleton every photon-mapped render has
//! ([`Base`]), the optional effects, each gated by its run condition from the effects
//! analysis, and the path-tracing oracle ([`Oracle`]).

mod base;
mod caustics;
mod global_illumination;
mod media;
mod oracle;
mod translucency;

pub use base::Base;
pub use caustics::Caustics;
pub use global_illumination::GlobalIllumination;
pub use media::Media;
pub use oracle::Oracle;
pub use translucency::Translucency;
