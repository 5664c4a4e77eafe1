//! Stage `Render` of `--method path`: the path-tracing oracle ([`crate::render::path`]) renders the
//! film directly, with no photon pass. `spp` stratified camera samples a pixel (box filter,
//! the same stratification as the photon mapper's camera); the pixel's value is their mean,
//! split by path class into the [`Aovs`] layers with its variance (the sample variance
//! over the count). A sample with a NaN,
//! infinite or negative channel is dropped and counted in
//! [`RenderStats::non_finite_samples`], the first one located in `first_invalid`.
//!
//! Reads: [`Camera`], [`SceneGeometry`], [`LightSet`], [`Medium`], [`CameraParams`], [`SpectralParams`], [`OutputParams`], [`Seed`].
//! Writes: [`Film`], [`Aovs`] (unless `--aov none`), [`RenderStats`]. Cost: pixels · spp · path length
//! rays (two a vertex: the bounce and the shadow ray).

use bevy_ecs::prelude::*;
use glam::Vec2;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};

use crate::Spectrum;
use crate::geometry::bvh::SceneGeometry;
use crate::lights::emitter::LightSet;
use crate::media::medium::Medium;
use crate::render::aov::OutputParams;
use crate::render::aov::{AovMode, AovPixel, Aovs, PixelSums};
use crate::render::camera_path::CameraParams;
use crate::render::film::Film;
use crate::render::path::PathTracer;
use crate::render::window::PixelWindow;
use crate::scene::components::Camera;
use crate::util::math::is_valid_film_sample;
use crate::util::report::{InvalidValue, Progress, RenderStats};
use crate::util::rng::Seed;
use crate::util::rng::{Domain, Rng};
use crate::util::spectral::SpectralParams;

/// Renders the film from the first camera by path tracing.
#[allow(clippy::too_many_arguments)]
pub fn render_path_traced(
    cameras: Query<&Camera>,
    geom: Res<SceneGeometry>,
    lights: Res<LightSet>,
    medium: Option<Res<Medium>>,
    output: Res<OutputParams>,
    cam: Res<CameraParams>,
    seed: Res<Seed>,
    spectral: Res<SpectralParams>,
    progress: Res<Progress>,
    mut stats: ResMut<RenderStats>,
    mut commands: Commands,
) {
    stats.effects.push((
        "method".into(),
        "path: unidirectional path tracing with NEE and MIS; no photon maps".into(),
    ));
    let Some(camera) = cameras.iter().next().copied() else {
        commands.insert_resource(Film::default());
        return;
    };
    let eye = camera
        .ray(0.5 * camera.width as f32, 0.5 * camera.height as f32)
        .0;
    // The oracle disperses wherever the scene does (it runs no effect analysis).
    let (everywhere, wavelengths) = (spectral.everywhere, spectral.wavelengths);
    let spectral = everywhere || geom.volumes.any_dispersive();
    let tracer = PathTracer::new(&geom, &lights, medium.as_deref(), cam.max_depth)
        .starting_in(geom.volumes_at(eye))
        .spectral(spectral, everywhere, wavelengths);
    let (w, h) = (camera.width, camera.height);
    // A crop renders its window's pixels with the seeds they have in the frame.
    let window = cam.crop.unwrap_or(PixelWindow::full(w, h));
    let spp = cam.spp;
    let side = (spp as f32).sqrt().floor().max(1.0) as u32;
    let bar = progress.bar(window.height() as u64, "path tracing");
    let mut film = Film::new(window.width(), window.height());
    let non_finite = AtomicU64::new(0);
    // The first invalid sample: (pixel index, sample, value), lowest pixel first.
    let first_invalid = std::sync::Mutex::new(None::<(u64, u32, Spectrum)>);
    let pixels: Vec<AovPixel> = (0..window.len())
        .into_par_iter()
        .map(|local| {
            let index = window.frame_index(local, w);
            let (x, y) = (index % w, index / w);
            let mut rng = Rng::new(seed.0, Domain::PathPixel, index as u64);
            let mut sums = PixelSums::default();
            for s in 0..spp {
                let j = rng.uniform2();
                let u = if s < side * side {
                    (Vec2::new((s % side) as f32, (s / side) as f32) + j) / side as f32
                } else {
                    j
                };
                let (o, d) = camera.ray(x as f32 + u.x, y as f32 + u.y);
                let v = tracer.radiance(o, d, &mut rng);
                let l = v.total();
                if !is_valid_film_sample(l, spectral) {
                    non_finite.fetch_add(1, Ordering::Relaxed);
                    let mut g = first_invalid.lock().expect("no panics while held");
                    let f = (index as u64, s, l);
                    *g = Some(g.map_or(f, |a| if a.0 <= f.0 { a } else { f }));
                    continue;
                }
                sums.add(&v, l);
            }
            if x + 1 == window.x1 {
                bar.inc(1);
            }
            sums.finish(spp)
        })
        .collect();
    bar.finish_and_clear();
    stats.non_finite_samples += non_finite.into_inner();
    stats.capped_camera_paths += tracer.capped();
    if let Some((index, s, l)) = first_invalid.into_inner().expect("no panics while held") {
        let (x, y) = (index % w as u64, index / w as u64);
        stats.note_invalid(Some(InvalidValue {
            kind: "camera sample".to_string(),
            at: [x, y],
            sample: s,
            path: vec![format!(
                "path-traced camera ray, pixel ({x}, {y}), sample {s}, seed {}",
                seed.0
            )],
            value: l.to_array(),
        }));
    }
    let mut aovs = Aovs::new(window.width(), window.height());
    for (i, px) in pixels.iter().enumerate() {
        film.pixels[i] = px.beauty;
        film.alpha[i] = px.coverage;
        aovs.set(i, px);
    }
    commands.insert_resource(film);
    if output.aov == AovMode::All {
        commands.insert_resource(aovs);
    }
}
