//! Stage `Write`: the film to disk (EXR with its layers, and PNG, each atomically).
//!
//! Reads: [`Film`], [`Aovs`] (layers, if rendered), [`OutputPaths`], [`StageTimes`] and
//! [`RenderClock`] (the EXR header's stage times and `renderSeconds`), [`CameraParams`] and
//! the first [`Camera`] (a crop's window and frame: the EXR's data and display windows),
//! [`ProgressiveReport`] (the passes rendered, when the command line could not say).
//! Writes: files; errors into [`WriteErrors`].

use bevy_ecs::prelude::*;

use crate::progressive::schedule::ProgressiveReport;
use crate::render::aov::Aovs;
use crate::render::camera_path::CameraParams;
use crate::render::exr::ExrHeader;
use crate::render::film::{Film, OutputPaths};
use crate::scene::components::Camera;
use crate::util::report::{RenderClock, StageTimes};

/// Errors of the write stage, for the caller to report (a system cannot return them).
#[derive(Resource, Default, Debug)]
pub struct WriteErrors(pub Vec<crate::util::error::Error>);

/// Writes the film to the requested paths.
pub fn write_film(
    film: Res<Film>,
    aovs: Option<Res<Aovs>>,
    paths: Res<OutputPaths>,
    times: Option<Res<StageTimes>>,
    clock: Option<Res<RenderClock>>,
    params: Option<Res<CameraParams>>,
    cameras: Query<&Camera>,
    progressive: Option<Res<ProgressiveReport>>,
    mut errors: ResMut<WriteErrors>,
) {
    let mut text = paths.exr_attributes.clone();
    if let Some(p) = progressive
        && !text.iter().any(|(k, _)| k == "passes")
    {
        text.push(("passes".to_string(), p.passes.len().to_string()));
    }
    let frame = cameras.iter().next().map(|c| (c.width, c.height));
    let crop = params
        .and_then(|p| p.crop)
        .zip(frame)
        .map(|(w, (fw, fh))| (w, fw, fh));
    let stages = times.map_or_else(Vec::new, |t| t.stages.clone());
    let header = ExrHeader {
        text,
        seconds: clock
            .map(|c| ("renderSeconds".to_string(), c.0.elapsed().as_secs_f64()))
            .into_iter()
            .chain(stages.into_iter().map(|(n, t)| (format!("stage/{n}"), t)))
            .collect(),
        crop,
    };
    if let Some(Err(e)) = paths
        .exr
        .as_ref()
        .map(|p| crate::render::exr::write_exr_with(p, &film, aovs.as_deref(), &header))
    {
        errors.0.push(e);
    }
    if let Some(Err(e)) = paths.png.as_ref().map(|p| film.write_png(p, &paths.view)) {
        errors.0.push(e);
    }
}
