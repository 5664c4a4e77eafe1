//! Render stage, set `TraceCameraPaths`: each camera sample of the tile is traced through
//! mirrors and glass, rough glass and glossy-specular lobes (with their shadow rays) to its
//! visible points ([`crate::render::camera_path`]).
//!
//! Reads: [`CameraTile`], [`Camera`] (the first), [`SceneGeometry`], `LightSet`, [`Medium`] (if
//! simulated), [`CameraParams`], [`SpectralParams`], [`Seed`]. Writes: [`VisiblePoints`] (the tile's samples, visible
//! points and medium segments), the depth cap's and the glossy vertices' counts in
//! `RenderStats`. Cost: one ray a specular vertex, and the shadow rays of a glossy one.

use bevy_ecs::prelude::*;
use rayon::prelude::*;

use crate::geometry::bvh::SceneGeometry;
use crate::media::medium::Medium;
use crate::render::camera_path::CameraParams;
use crate::render::camera_path::ShowMap;
use crate::render::camera_path::{CameraPaths, PathStack};
use crate::render::visible::{CameraTile, VisiblePoints};
use crate::scene::components::Camera;
use crate::scene::effects::{Effects, active_medium};
use crate::util::rng::Seed;
use crate::util::rng::{Domain, Rng};
use crate::util::spectral::SpectralParams;

/// Pixels a thread traces at a time.
const CHUNK: u32 = 64;

/// Fills [`VisiblePoints`] with the tile's camera paths.
#[allow(clippy::too_many_arguments)]
pub fn trace_camera_paths(
    tile: Res<CameraTile>,
    cameras: Query<&Camera>,
    geom: Res<SceneGeometry>,
    lights: Option<Res<crate::lights::emitter::LightSet>>,
    medium: Option<Res<Medium>>,
    effects: Option<Res<Effects>>,
    cam: Res<CameraParams>,
    seed: Res<Seed>,
    spectral: Res<SpectralParams>,
    mut points: ResMut<VisiblePoints>,
    subsurface: Option<Res<crate::render::subsurface::Subsurface>>,
    mut stats: ResMut<crate::util::report::RenderStats>,
) {
    points.clear();
    let Some(camera) = cameras.iter().next() else {
        return;
    };
    let paths = CameraPaths {
        geom: &geom,
        lights: lights.as_deref(),
        shadow_rays: cam.shadow_rays,
        medium: active_medium(medium.as_deref(), effects.as_deref()),
        max_depth: cam.max_depth,
        media_only: cam.show == Some(ShowMap::Volume),
        start: geom.volumes_at(
            camera
                .ray(0.5 * camera.width as f32, 0.5 * camera.height as f32)
                .0,
        ),
        spectral: crate::scene::effects::spectral_enabled(effects.as_deref()),
        everywhere: spectral.everywhere,
        lambda_shift: crate::util::spectral::sequence_shift(seed.0, Domain::Pixel),
        wavelengths: spectral.wavelengths,
        subsurface: subsurface.as_deref(),
        sequence: tile.sequence,
        capped: Default::default(),
        glossy_vertices: Default::default(),
    };
    let spp = tile.spp;
    let chunks: Vec<VisiblePoints> = (0..tile.count.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let (mut out, mut stack) = (VisiblePoints::default(), PathStack::default());
            let end = ((c + 1) * CHUNK).min(tile.count);
            for local in tile.first + c * CHUNK..tile.first + end {
                // The pixel's seed and sequence are its frame index's, cropped or not.
                let index = tile.frame_index(local);
                let mut rng = Rng::new(seed.0, Domain::Pixel, index as u64);
                for s in 0..spp {
                    let key = index as u64 * spp as u64 + s as u64;
                    paths.trace_sample(
                        camera,
                        tile.xy(index),
                        s,
                        spp,
                        key,
                        &mut rng,
                        &mut stack,
                        &mut out,
                    );
                }
            }
            out
        })
        .collect();
    for mut c in chunks {
        points.append(&mut c);
    }
    stats.capped_camera_paths += paths.capped.into_inner();
    stats.glossy.camera_vertices += paths.glossy_vertices.into_inner();
}
