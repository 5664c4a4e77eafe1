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
//! Reads: [`CameraTile`], [`VisiblePoints`], every column of [`RadianceColumns`], [`Seed`],
//! `Effects`. Writes: the tile's pixels of [`Film`] and [`Aovs`] (if present),
//! [`RenderStats`].
//! Cost: one pass over the tile's columns.

use bevy_ecs::prelude::*;

use crate::Spectrum;
use crate::render::aov::{Aovs, PathClass, PixelSums, SampleValue};
use crate::render::columns::{ColumnRole, RadianceColumns, Rows};
use crate::render::film::Film;
use crate::render::visible::{CameraTile, VisiblePoints};
use crate::util::math::is_valid_film_sample;
use crate::util::report::{InvalidValue, RenderStats};
use crate::util::rng::Seed;

/// Sums the tile's registered columns ([`RadianceColumns`]) into its pixels of the film
/// and, when written, of the layers (the AOV-only columns as layers of their own). An
/// exclusive system: it reads whichever column resources are registered.
pub fn composite(world: &mut World) {
    let columns = world.resource::<RadianceColumns>().clone();
    // The AOV-only columns, when layers are written: `Aovs::extra` holds them in this order.
    let n_extra = match world.get_resource::<Aovs>() {
        Some(a) => {
            debug_assert!(a.extra.iter().map(|e| e.0.as_str()).eq(columns.aov_names()));
            a.extra.len()
        }
        None => 0,
    };
    // ---- Read: every sample's value by class, the AOV-only columns beside ----
    let w: &World = world;
    let (tile, p) = (w.resource::<CameraTile>(), w.resource::<VisiblePoints>());
    let seed = w.resource::<Seed>().0;
    let spectral =
        crate::scene::effects::spectral_enabled(w.get_resource::<crate::scene::effects::Effects>());
    let mut noted = w.resource::<RenderStats>().first_invalid.is_some();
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
    let mut extra = vec![Spectrum::ZERO; samples.len() * n_extra];
    for i in 0..p.len() {
        // RGB: w · L; one wavelength: the RGB estimate upsampled at it, onto the film.
        let v = &mut samples[p.sample[i] as usize];
        v.albedo += p.wavelength[i].weigh(p.weight[i], p.material[i].albedo(p.wo[i].dot(p.ns[i])));
    }
    // Columns in registration order: a class's additions keep the order they always had
    // (the media column before the segments' in-scattered light).
    let mut k = 0;
    for entry in &columns.entries {
        let values = entry.values(w);
        let (rows, weight, wavelength, sample) = match entry.rows {
            Rows::VisiblePoints => (p.len(), &p.weight, &p.wavelength, &p.sample),
            Rows::Segments => {
                let s = &p.segments;
                (s.sample.len(), &s.weight, &s.wavelength, &s.sample)
            }
        };
        // Every row adds, an empty column's as zero: a non-finite weight is caught
        // whichever columns ran.
        let at = |i: usize| wavelength[i].weigh(weight[i], values.get(i).copied().unwrap_or(Spectrum::ZERO));
        match entry.role {
            ColumnRole::Beauty(class) => {
                for i in 0..rows {
                    samples[sample[i] as usize].light[class as usize] += at(i);
                }
            }
            ColumnRole::Aov if k < n_extra => {
                for i in 0..rows {
                    extra[sample[i] as usize * n_extra + k] += at(i);
                }
                k += 1;
            }
            ColumnRole::Aov => {}
        }
    }
    let spp = tile.spp.max(1) as usize;
    let mut invalid = 0;
    let mut first = None;
    let mut pixels = Vec::with_capacity(samples.len() / spp);
    let mut layers = vec![Spectrum::ZERO; samples.len() / spp * n_extra];
    for (n, pixel) in samples.chunks(spp).enumerate() {
        let mut sums = PixelSums::default();
        for (j, v) in pixel.iter().enumerate() {
            let l = v.total();
            if is_valid_film_sample(l, spectral) {
                sums.add(v, l);
                for e in 0..n_extra {
                    layers[n * n_extra + e] += extra[(n * spp + j) * n_extra + e];
                }
            } else {
                invalid += 1;
                if !noted {
                    first = Some(describe_invalid(w, tile, p, &columns, n * spp + j, l, seed));
                    noted = true;
                }
            }
        }
        pixels.push((tile.film_index(p.sample_pixel[n * spp]), sums.finish(spp as u32)));
    }
    // ---- Write: the tile's pixels, layers and counters ----
    let mut film = world.resource_mut::<Film>();
    for (index, px) in &pixels {
        film.pixels[*index] = px.beauty;
        film.alpha[*index] = px.coverage;
    }
    if let Some(mut a) = world.get_resource_mut::<Aovs>() {
        for (n, (index, px)) in pixels.iter().enumerate() {
            a.set(*index, px);
            for (e, layer) in a.extra.iter_mut().enumerate().take(n_extra) {
                layer.1[*index] = layers[n * n_extra + e] / spp as f32;
            }
        }
    }
    let mut stats = world.resource_mut::<RenderStats>();
    stats.note_invalid(first);
    stats.non_finite_samples += invalid;
}

/// The report's account of invalid camera sample `sample`: where it is, and each
/// visible point and segment of its path with its columns.
fn describe_invalid(
    world: &World,
    tile: &CameraTile,
    p: &VisiblePoints,
    columns: &RadianceColumns,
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
    let of = |rows: Rows, i: usize| -> String {
        let list: Vec<String> = columns
            .entries
            .iter()
            .filter(|e| e.rows == rows)
            .map(|e| {
                format!(
                    "{} {}",
                    e.name,
                    e.values(world).get(i).copied().unwrap_or_default()
                )
            })
            .collect();
        list.join(", ")
    };
    for i in (0..p.len()).filter(|i| p.sample[*i] as usize == sample) {
        path.push(format!(
            "visible point {:?} at {}, weight {}: {}",
            p.material[i],
            p.origin[i].p,
            p.weight[i],
            of(Rows::VisiblePoints, i)
        ));
    }
    let seg = &p.segments;
    for i in (0..seg.sample.len()).filter(|i| seg.sample[*i] as usize == sample) {
        path.push(format!(
            "medium segment from {} along {} for {} m, weight {}: {}",
            seg.origin[i],
            seg.dir[i],
            seg.length[i],
            seg.weight[i],
            of(Rows::Segments, i)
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
