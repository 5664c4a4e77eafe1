//! Progressive photon mapping (Knaus & Zwicker 2011): the passes' parameters, seeds and
//! shrinking radii, their sums in fixed point (passes merge bit for bit in any order), and
//! part files. The driver that runs the passes is in [`crate::pipeline::driver`].

pub mod part;
pub mod schedule;
pub mod sums;
