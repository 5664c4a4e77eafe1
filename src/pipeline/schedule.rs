//! The render schedules, built from the plugins ([`crate::pipeline::plugin`]) for a
//! render's settings, and the stage times they report, read by set.

use bevy_ecs::prelude::*;

use crate::photon::estimate::{Filter, PhotonFilter};
use crate::photon::roulette::Interaction;
use crate::photon::roulette::{InteractionRule, MaxPower, TotalPower};
use crate::pipeline::effects::Oracle;
use crate::pipeline::plugin::RenderBuilder;
use crate::pipeline::sets::RenderSet;
use crate::pipeline::settings::{Method, RenderSettings};
use crate::util::report::StageTimes;

/// The render schedule for `settings`: build the scene, both photon passes, render, write
/// ([`RenderBuilder::standard`]'s plugins; the oracle's for `--method path`). Choices made
/// at build time (the method, the interaction rule) pick which systems go in. The caustic
/// filter is `settings.filter` (the world's `CausticFilter<Filter>`, which
/// [`crate::pipeline::driver::prepare_world`] inserts).
pub fn render_schedule(settings: &RenderSettings) -> Schedule {
    schedule_until(settings, RenderSet::Write)
}

/// [`render_schedule`] with only the sets up to and including `last` running: for benches
/// and tests that stop after the photon maps (`BuildMaps`) and run one stage on their own.
pub fn schedule_until(settings: &RenderSettings, last: RenderSet) -> Schedule {
    schedule_sets(settings, RenderSet::BuildScene, last)
}

/// [`render_schedule`] with only the sets from `first` to `last` running, inclusive: a
/// progressive pass runs `Emit` to `Render` on a scene built once.
pub fn schedule_sets(settings: &RenderSettings, first: RenderSet, last: RenderSet) -> Schedule {
    builder(settings).finish_sets(first, last)
}

/// The plugins of `settings`' render, not yet finished into a schedule: to swap a stage of
/// the render stage (`builder.tiles`) or add a plugin before [`RenderBuilder::finish`].
pub fn builder(settings: &RenderSettings) -> RenderBuilder {
    if settings.method == Method::Path {
        let mut r = RenderBuilder::new();
        r.add(Oracle);
        return r;
    }
    match settings.interaction {
        Interaction::Max => RenderBuilder::standard::<MaxPower, Filter>(),
        Interaction::Total => RenderBuilder::standard::<TotalPower, Filter>(),
    }
}

/// [`render_schedule`] with the photon bounce's Russian-roulette rule `R` and the caustic
/// estimate's filter `F` given as types: a user's rule or filter goes in here, with its
/// value inserted as `CausticFilter(f)` (see `examples/custom_filter.rs`). The command line
/// maps to the same call; `settings.interaction` and `settings.filter` are not read (the
/// oracle, `--method path`, takes neither).
pub fn render_schedule_with<R: InteractionRule, F: PhotonFilter>(settings: &RenderSettings) -> Schedule {
    if settings.method == Method::Path {
        return builder(settings).finish();
    }
    RenderBuilder::standard::<R, F>().finish()
}

/// Seconds of the photon pass (sets `Emit`, `Bounce`, `BuildMaps`): the time that scales
/// with the photon count.
pub fn photon_pass_seconds(times: &StageTimes) -> f64 {
    times.in_set(RenderSet::Emit) + times.in_set(RenderSet::Bounce) + times.in_set(RenderSet::BuildMaps)
}

/// Seconds of the render stage (set `Render`: every tile, or the oracle).
pub fn render_seconds(times: &StageTimes) -> f64 {
    times.in_set(RenderSet::Render)
}

/// Seconds of every stage of the render sets (the render stage's own systems are inside
/// `Render`'s time, not added again).
pub fn total_seconds(times: &StageTimes) -> f64 {
    RenderSet::ALL.into_iter().map(|s| times.in_set(s)).sum()
}
