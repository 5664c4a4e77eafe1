//! Participating media: the volume map (global photons after their first flight, L S+ M
//! from the caustic pass) and the camera segments' ray march: single scattering by shadow
//! rays, multiple scattering from the volume map (columns `medium` at visible points and
//! `in-scattered` along segments, class volume).

use bevy_ecs::prelude::*;

use crate::pipeline::plugin::{RenderBuilder, RenderPlugin};
use crate::pipeline::sets::{RenderSet, TileSet};
use crate::pipeline::stage::stage;
use crate::render::visible::{InScattered, Media as MediaColumn, Radiance};
use crate::scene::effects::media_enabled;
use crate::systems::build_maps::build_volume_map;
use crate::systems::march_media::march_media;

/// The volume map and the march.
pub struct Media;

impl RenderPlugin for Media {
    fn build(&self, r: &mut RenderBuilder) {
        r.schedule
            .add_systems(stage(RenderSet::BuildMaps, build_volume_map).run_if(media_enabled));
        r.tiles.add_systems(
            stage(TileSet::Shade, march_media)
                .after(crate::systems::final_gather::final_gather)
                .run_if(media_enabled),
        );
        r.column::<Radiance<MediaColumn>>().column::<InScattered>();
    }
}
