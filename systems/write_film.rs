//! Stage `Write`: the film to disk (EXR with its layers, and PNG, each atomically).
//!
//! Reads: [`Film`], [`Aovs`] (layers, if rendered), [`OutputPaths`]. Writes: files; errors into [`WriteErrors`].

use bevy_ecs::prelude::*;

use crate::render::aov::Aovs;
use crate::render::film::{Film, OutputPaths};

/// Errors of the write stage, for the caller to report (a system cannot return them).
#[derive(Resource, Default, Debug)]
pub struct WriteErrors(pub Vec<crate::util::error::Error>);

/// Writes the film to the requested paths.
pub fn write_film(
    film: Res<Film>,
    aovs: Option<Res<Aovs>>,
    paths: Res<OutputPaths>,
    mut errors: ResMut<WriteErrors>,
) {
    if let Some(Err(e)) = paths
        .exr
        .as_ref()
        .map(|p| crate::render::exr::write_exr(p, &film, aovs.as_deref()))
    {
        errors.0.push(e);
    }
    if let Some(Err(e)) = paths.png.as_ref().map(|p| film.write_png(p)) {
        errors.0.push(e);
    }
}
