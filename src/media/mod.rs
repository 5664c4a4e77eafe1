//! Participating media: homogeneous media (extinction, albedo, Henyey-Greenstein phase),
//! the nested dielectric volumes closed meshes bound (a medium stack per path, priorities,
//! null interfaces) and the dipole diffusion profile for translucent volumes.

pub mod dipole;
pub mod medium;
pub mod nested;
