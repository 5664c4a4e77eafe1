//! Render stage, set `Composite`: each camera sample's radiance is the emission its path
//! saw, plus every visible point's columns times the point's weight, plus every medium
//! segment's in-scattered radiance times its weight; a pixel is the mean of its samples
//! (box filter). Each sample's radiance is also split by path class ([`PathClass`]: the
//! emission, the direct, caustic and indirect columns, the media column plus the segments)
//! into the [`Aovs`] layers, with the albedo of its visible points and its first hit. A
//! sample with a NaN, infinite or negative channel is dropped from the film and the layers
//! and counted in [`RenderStats::non_finite_samples`]; the first one is described in
//! [`RenderStats::first_invalid`] with its visible points' columns.
//!
//! Reads: [`CameraTile`], [`VisiblePoints`], the four [`Radiance`] columns, [`InScattered`],
//! [`RenderSettings`]. Writes: the tile's pixels of [`Film`] and [`Aovs`] (if present),
//! [`RenderStats`].
//! Cost: one pass over the tile's columns.

use std::time::Instant;

use bevy_ecs::prelude::*;

use crate::Spectrum;
use crate::render::aov::{Aovs, PathClass, PixelSums, SampleValue};
use crate::render::film::Film;
use crate::render::visible::{
    CameraTile, Caustics, Direct, InScattered, Indirect, Media, Radiance, VisiblePoints,
};
use crate::util::math::is_valid_film_sample;
use crate::util::report::{InvalidValue, RenderStats, Stage, StageTimes};
use crate::util::rng::Seed;

/// The render stage's radiance columns, as one parameter.
#[derive(bevy_ecs::system::SystemParam)]
pub struct Columns<'w> {
    /// Direct light.
    pub direct: Res<'w, Radiance<Direct>>,
    /// Caustics.
    pub caustic: Res<'w, Radiance<Caustics>>,
    /// Final gathering.
    pub indirect: Res<'w, Radiance<Indirect>>,
    /// Light the medium scattered onto visible points.
    pub media: Res<'w, Radiance<Media>>,
    /// Light the medium scattered along camera segments.
    pub in_scattered: Res<'w, InScattered>,
}

/// Sums the tile's columns into its pixels of the film and, when written, of the layers.
#[allow(clippy::too_many_arguments)]
pub fn composite(
    tile: Res<CameraTile>,
    points: Res<VisiblePoints>,
    columns: Columns,
    seed: Res<Seed>,
    effects: Option<Res<crate::scene::effects::Effects>>,
    mut film: ResMut<Film>,
    mut aovs: Option<ResMut<Aovs>>,
    mut stats: ResMut<RenderStats>,
    mut times: ResMut<StageTimes>,
) {
    let start = Instant::now();
    let p = &*points;
    let mut samples: Vec<SampleValue> = (0..p.samples())
        .map(|s| {
            let mut v = SampleValue {
                first_hit: p.first_depth[s]
                    .is_finite()
                    .then(|| (p.first_depth[s], p.first_normal[s])),
                ..SampleValue::default()
            };
            v.light[PathClass::Emission as usize] = p.emitted[s];
            v
        })
        .collect();
    for i in 0..p.len() {
        let (w, v) = (p.weight[i], &mut samples[p.sample[i] as usize]);
        // RGB: w · L; one wavelength: the RGB estimate upsampled at it, onto the film.
        let weigh = |l: Spectrum| p.wavelength[i].weigh(w, l);
        v.light[PathClass::Direct as usize] += weigh(columns.direct.get(i));
        v.light[PathClass::Caustic as usize] += weigh(columns.caustic.get(i));
        v.light[PathClass::Indirect as usize] += weigh(columns.indirect.get(i));
        v.light[PathClass::Volume as usize] += weigh(columns.media.get(i));
        v.albedo += weigh(p.material[i].albedo(p.wo[i].dot(p.ns[i])));
    }
    let s = &p.segments;
    for i in 0..s.sample.len() {
        let l = columns.in_scattered.values.get(i).copied().unwrap_or_default();
        samples[s.sample[i] as usize].light[PathClass::Volume as usize] +=
            s.wavelength[i].weigh(s.weight[i], l);
    }
    let spp = tile.spp.max(1) as usize;
    let spectral = crate::scene::effects::spectral_enabled(effects.as_deref());
    let mut invalid = 0;
    for (n, pixel) in samples.chunks(spp).enumerate() {
        let index = p.sample_pixel[n * spp] as usize;
        let mut sums = PixelSums::default();
        for (j, v) in pixel.iter().enumerate() {
            let l = v.total();
            if is_valid_film_sample(l, spectral) {
                sums.add(v, l);
            } else {
                invalid += 1;
                if stats.first_invalid.is_none() {
                    let v = describe_invalid(&tile, p, &columns, n * spp + j, l, seed.0);
                    stats.note_invalid(Some(v));
                }
            }
        }
        let px = sums.finish(spp as u32);
        film.pixels[index] = px.beauty;
        if let Some(a) = aovs.as_deref_mut() {
            a.set(index, &px);
        }
    }
    stats.non_finite_samples += invalid;
    times.record(Stage::Composite, start.elapsed());
}

/// The report's account of invalid camera sample `sample`: where it is, and each
/// visible point and segment of its path with its columns.
fn describe_invalid(
    tile: &CameraTile,
    p: &VisiblePoints,
    columns: &Columns,
    sample: usize,
    value: Spectrum,
    seed: u64,
) -> InvalidValue {
    let (x, y) = tile.xy(p.sample_pixel[sample]);
    let s = p.sample_number[sample];
    let mut path = vec![format!(
        "camera ray, pixel ({x}, {y}), sample {s}, seed {seed}; emission seen {}",
        p.emitted[sample]
    )];
    for i in (0..p.len()).filter(|i| p.sample[*i] as usize == sample) {
        path.push(format!(
            "visible point {:?} at {}, weight {}: direct {}, caustic {}, indirect {}, medium {}",
            p.material[i],
            p.origin[i].p,
            p.weight[i],
            columns.direct.get(i),
            columns.caustic.get(i),
            columns.indirect.get(i),
            columns.media.get(i)
        ));
    }
    let seg = &p.segments;
    for i in (0..seg.sample.len()).filter(|i| seg.sample[*i] as usize == sample) {
        path.push(format!(
            "medium segment from {} along {} for {} m, weight {}: in-scattered {}",
            seg.origin[i],
            seg.dir[i],
            seg.length[i],
            seg.weight[i],
            columns.in_scattered.values.get(i).copied().unwrap_or_default()
        ));
    }
    InvalidValue {
        kind: "camera sample".to_string(),
        at: [x as u64, y as u64],
        sample: s,
        path,
        value: value.to_array(),
    }
}
