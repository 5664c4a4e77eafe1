//! Render stage, set `Composite`: each camera sample's radiance is the emission its path
//! saw, plus every visible point's columns times the point's weight, plus every medium
//! segment's in-scattered radiance times its weight; a pixel is the mean of its samples
//! (box filter). A sample with a NaN, infinite or negative channel is dropped from the
//! film and counted in [`RenderStats::non_finite_samples`]; the first one is described
//! in [`RenderStats::first_invalid`] with its visible points' columns.
//!
//! Reads: [`CameraTile`], [`VisiblePoints`], the four [`Radiance`] columns, [`InScattered`],
//! [`RenderSettings`]. Writes: the tile's pixels of [`Film`], [`RenderStats`].
//! Cost: one pass over the tile's columns.

use std::time::Instant;

use bevy_ecs::prelude::*;

use crate::Spectrum;
use crate::film::Film;
use crate::math::is_valid_sample;
use crate::report::{InvalidValue, RenderStats, Stage, StageTimes};
use crate::settings::RenderSettings;
use crate::visible::{CameraTile, Caustics, Direct, InScattered, Indirect, Media, Radiance, VisiblePoints};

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

impl Columns<'_> {
    /// Radiance visible point `i` sends towards the camera, before its weight.
    #[inline]
    pub fn point(&self, i: usize) -> Spectrum {
        self.direct.get(i) + self.caustic.get(i) + self.indirect.get(i) + self.media.get(i)
    }
}

/// Sums the tile's columns into its pixels of the film.
pub fn composite(
    tile: Res<CameraTile>,
    points: Res<VisiblePoints>,
    columns: Columns,
    settings: Res<RenderSettings>,
    mut film: ResMut<Film>,
    mut stats: ResMut<RenderStats>,
    mut times: ResMut<StageTimes>,
) {
    let start = Instant::now();
    let p = &*points;
    let mut radiance = p.emitted.clone();
    for i in 0..p.len() {
        radiance[p.sample[i] as usize] += p.weight[i] * columns.point(i);
    }
    let s = &p.segments;
    for i in 0..s.sample.len() {
        radiance[s.sample[i] as usize] +=
            s.weight[i] * columns.in_scattered.values.get(i).copied().unwrap_or_default();
    }
    let spp = tile.spp.max(1) as usize;
    let mut invalid = 0;
    for (n, samples) in radiance.chunks(spp).enumerate() {
        let index = p.sample_pixel[n * spp];
        let mut sum = Spectrum::ZERO;
        for (j, l) in samples.iter().enumerate() {
            if is_valid_sample(*l) {
                sum += *l;
            } else {
                invalid += 1;
                if stats.first_invalid.is_none() {
                    let v = describe_invalid(&tile, p, &columns, n * spp + j, *l, settings.seed);
                    stats.note_invalid(Some(v));
                }
            }
        }
        film.pixels[index as usize] = sum / spp as f32;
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
