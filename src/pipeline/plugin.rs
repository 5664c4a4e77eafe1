//! Render plugins, bevy-style: each effect registers its systems (as timed stages) and its
//! radiance columns in one [`RenderPlugin::build`], and the standard render is the list of
//! plugins in [`RenderBuilder::standard`]. Adding an effect is one file that implements
//! [`RenderPlugin`] and one [`RenderBuilder::add`] line; `render_tiles` and `composite`
//! iterate the registered columns and never name an effect.

use bevy_ecs::prelude::*;
use bevy_ecs::schedule::SingleThreadedExecutor;

use crate::photon::estimate::PhotonFilter;
use crate::photon::roulette::InteractionRule;
use crate::pipeline::effects::{Base, Caustics, GlobalIllumination, Media, Translucency};
use crate::pipeline::sets::{RenderSet, TileSet};
use crate::pipeline::stage::stage;
use crate::render::columns::{Column, RadianceColumns};
use crate::systems::render_tiles::render_tiles;

/// What plugins build into: the render schedule, the render stage's schedule (run once per
/// camera tile) and the columns its shading systems fill.
pub struct RenderBuilder {
    /// The render schedule, sets [`RenderSet`] in order.
    pub schedule: Schedule,
    /// The render stage, sets [`TileSet`] in order, run per camera tile by `render_tiles`.
    pub tiles: Schedule,
    /// The radiance columns of the render stage.
    pub columns: RadianceColumns,
}

/// An effect (or the render's skeleton): its systems and columns, added in one place.
pub trait RenderPlugin {
    /// Adds the plugin's stages to `r.schedule` and `r.tiles` (each through
    /// [`stage`], so it is timed) and registers its columns.
    fn build(&self, r: &mut RenderBuilder);
}

impl Default for RenderBuilder {
    fn default() -> Self {
        Self::new()
    }
}

impl RenderBuilder {
    /// Empty schedules with the sets configured: [`RenderSet`] chained, every set after
    /// `BuildScene` only for a valid scene, and [`TileSet`] chained.
    pub fn new() -> Self {
        use RenderSet::*;
        let mut schedule = Schedule::default();
        schedule.set_executor(SingleThreadedExecutor::new());
        schedule.configure_sets((BuildScene, Emit, Bounce, BuildMaps, Render, Write).chain());
        // An invalid scene stops after validation (`run` returns the error).
        schedule.configure_sets(
            (Emit, Bounce, BuildMaps, Render, Write).run_if(crate::systems::validate_scene::scene_is_valid),
        );
        let mut tiles = Schedule::default();
        tiles.set_executor(SingleThreadedExecutor::new());
        tiles.configure_sets((TileSet::TraceCameraPaths, TileSet::Shade, TileSet::Composite).chain());
        Self {
            schedule,
            tiles,
            columns: RadianceColumns::default(),
        }
    }

    /// The photon mapper's plugins, with the roulette rule `R` and the caustic filter `F`:
    /// [`Base`] (scene, camera paths, direct light, composite, files),
    /// [`GlobalIllumination`] (global map, final gathering), [`Caustics`] (caustic map and
    /// its estimate), [`Media`] (volume map, the march) and [`Translucency`] (the dipole's
    /// samples). Dispersion has no stage of its own: every pass carries wavelengths where
    /// the effects analysis turns it on.
    pub fn standard<R: InteractionRule, F: PhotonFilter>() -> Self {
        let mut r = Self::new();
        r.add(Base)
            .add(GlobalIllumination::<R>::default())
            .add(Caustics::<R, F>::default())
            .add(Media)
            .add(Translucency);
        r
    }

    /// Adds `plugin`.
    pub fn add(&mut self, plugin: impl RenderPlugin) -> &mut Self {
        plugin.build(self);
        self
    }

    /// Registers column `C` of the render stage.
    pub fn column<C: Column>(&mut self) -> &mut Self {
        self.columns.register::<C>();
        self
    }

    /// The render schedule: when columns are registered (a photon-mapped render), the tile
    /// schedule runs per camera tile in `Render` (a timed stage, `render_tiles`); without
    /// any (the oracle, which renders in `Render` itself) it is left out.
    pub fn finish(self) -> Schedule {
        let Self {
            mut schedule,
            tiles,
            columns,
        } = self;
        if !columns.entries.is_empty() {
            schedule.add_systems(stage(RenderSet::Render, render_tiles(tiles, columns)));
        }
        schedule
    }

    /// [`Self::finish`] with only the sets from `first` to `last` running (the others
    /// disabled by a run condition).
    pub fn finish_sets(self, first: RenderSet, last: RenderSet) -> Schedule {
        let mut s = self.finish();
        for set in RenderSet::ALL {
            if (set as u8) < first as u8 || (set as u8) > last as u8 {
                s.configure_sets(set.run_if(|| false));
            }
        }
        s
    }
}
