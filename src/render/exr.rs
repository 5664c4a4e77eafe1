//! The EXR files a render writes and tests read: the beauty as plain `R G B` with its
//! coverage as `A` ([`Film::alpha`]; the radiance of a pixel half covered is the mean over
//! all its samples, the background's included: premultiplied by `A` when no background is
//! visible), and every AOV
//! layer ([`crate::render::aov`]) as named channels of one part, 32-bit floats, ZIP, with
//! header attributes that say how the image was made ([`ExrHeader`]).

use std::path::Path;

use crate::Spectrum;
use crate::render::aov::{Aovs, PathClass};
use crate::render::film::Film;
use crate::render::window::PixelWindow;
use crate::util::error::Result;

/// Channel names and values of the beauty and (when given) every layer, in file order.
fn channels(film: &Film, aovs: Option<&Aovs>) -> Vec<(String, exr::prelude::FlatSamples)> {
    use exr::prelude::FlatSamples;
    let rgb = |prefix: &str, px: &[Spectrum], names: [&str; 3]| {
        (0..3)
            .map(|c| {
                (
                    format!("{prefix}{}", names[c]),
                    FlatSamples::F32(px.iter().map(|p| p[c]).collect()),
                )
            })
            .collect::<Vec<_>>()
    };
    let mut out = rgb("", &film.pixels, ["R", "G", "B"]);
    out.push(("A".into(), FlatSamples::F32(film.alpha.clone())));
    let Some(a) = aovs else {
        return out;
    };
    for class in PathClass::ALL {
        out.extend(rgb(
            &format!("{}.", class.name()),
            &a.light[class as usize],
            ["R", "G", "B"],
        ));
    }
    out.extend(rgb("albedo.", &a.albedo, ["R", "G", "B"]));
    out.extend(rgb("normal.", &a.normal, ["X", "Y", "Z"]));
    // Cycles' convention for the Z pass: a pixel no camera sample hit is 1e10 m away.
    let depth = a
        .depth
        .iter()
        .zip(&a.hits)
        .map(|(&d, &h)| if h == 0 { MISS_DEPTH } else { d })
        .collect();
    out.push(("depth.Z".into(), FlatSamples::F32(depth)));
    out.extend(rgb("variance.", &a.variance, ["R", "G", "B"]));
    out.push(("samples.N".into(), FlatSamples::U32(a.samples.clone())));
    for (name, layer) in &a.extra {
        out.extend(rgb(&format!("{name}."), layer, ["R", "G", "B"]));
    }
    out
}

/// The depth written where no camera sample hit a surface, m (Cycles' Z pass writes it).
pub const MISS_DEPTH: f32 = 1e10;

/// Header attributes of an EXR: text ones (`photonmap/commandLine`, …) and seconds
/// (`photonmap/renderSeconds`, `photonmap/stage/final_gather`, …), each under the
/// `photonmap/` prefix, with the software name `photonmap VERSION`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ExrHeader {
    /// (name, value) text attributes; characters past ASCII are written as `\u{…}` (Python's
    /// OpenEXR refuses a header holding other bytes).
    pub text: Vec<(String, String)>,
    /// (name, seconds) attributes, written as 32-bit floats.
    pub seconds: Vec<(String, f64)>,
    /// A region render's place: its window (the data window) in a frame of this width and
    /// height (the display window); `None`: the film is the whole frame.
    pub crop: Option<(PixelWindow, u32, u32)>,
}

impl ExrHeader {
    /// The header as the exr crate's layer attributes.
    fn attributes(&self) -> exr::prelude::LayerAttributes {
        use exr::meta::attribute::{AttributeValue, Text};
        let ascii = |s: &str| {
            let escaped: String = s
                .chars()
                .map(|c| {
                    if c.is_ascii() {
                        c.to_string()
                    } else {
                        c.escape_unicode().to_string()
                    }
                })
                .collect();
            Text::new_or_panic(escaped)
        };
        let mut a = exr::prelude::LayerAttributes {
            software_name: Some(ascii(&format!("photonmap {}", env!("CARGO_PKG_VERSION")))),
            ..Default::default()
        };
        for (name, value) in &self.text {
            a.other.insert(
                ascii(&format!("photonmap/{name}")),
                AttributeValue::Text(ascii(value)),
            );
        }
        for (name, seconds) in &self.seconds {
            a.other.insert(
                ascii(&format!("photonmap/{name}")),
                AttributeValue::F32(*seconds as f32),
            );
        }
        a
    }
}

/// Writes the beauty and the layers as one EXR part of 32-bit channels (ZIP), through a
/// temporary file renamed over `path`, with no header attributes of ours.
pub fn write_exr(path: &Path, film: &Film, aovs: Option<&Aovs>) -> Result<()> {
    write_exr_with(path, film, aovs, &ExrHeader::default())
}

/// [`write_exr`] with `header`'s attributes.
pub fn write_exr_with(path: &Path, film: &Film, aovs: Option<&Aovs>, header: &ExrHeader) -> Result<()> {
    use exr::prelude::*;
    if let Some(a) = aovs
        && (a.width, a.height) != (film.width, film.height)
    {
        return Err(crate::util::error::Error::output(
            path,
            "layers of another size than the image",
        ));
    }
    let list: SmallVec<[AnyChannel<FlatSamples>; 4]> = channels(film, aovs)
        .into_iter()
        .map(|(name, samples)| AnyChannel::new(name.as_str(), samples))
        .collect();
    let size = (film.width as usize, film.height as usize);
    let mut attributes = header.attributes();
    if let Some((w, _, _)) = header.crop {
        attributes.layer_position = Vec2(w.x0 as i32, w.y0 as i32);
    }
    let mut image = Image::from_layer(Layer::new(
        size,
        attributes,
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(list),
    ));
    if let Some((_, fw, fh)) = header.crop {
        image.attributes.display_window = IntegerBounds::from_dimensions((fw as usize, fh as usize));
    }
    crate::render::film::write_atomically(path, |tmp| image.write().to_file(tmp).map_err(|e| e.to_string()))
}

/// An EXR's channels: width, height, and each channel's name and values (row-major).
pub type Channels = (u32, u32, Vec<(String, Vec<f32>)>);

/// Every channel of an EXR's first part by name, as f32 (counts converted), and its size:
/// what tests and tools read layers with.
pub fn read_channels(path: &Path) -> Result<Channels> {
    use exr::prelude::*;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .map_err(|e| crate::util::error::Error::scene(path, e.to_string()))?;
    let layer = image.layer_data;
    let list = layer
        .channel_data
        .list
        .iter()
        .map(|c| (c.name.to_string(), c.sample_data.values_as_f32().collect()))
        .collect();
    Ok((layer.size.x() as u32, layer.size.y() as u32, list))
}

/// The `photonmap/` header attributes of an EXR's first part, by name without the prefix,
/// as text (floats printed): what tests and tools read the header with.
pub fn read_header(path: &Path) -> Result<Vec<(String, String)>> {
    use exr::meta::attribute::AttributeValue;
    let meta = exr::meta::MetaData::read_from_file(path, false)
        .map_err(|e| crate::util::error::Error::scene(path, e.to_string()))?;
    let Some(h) = meta.headers.first() else {
        return Ok(Vec::new());
    };
    let mut out: Vec<(String, String)> = h
        .own_attributes
        .other
        .iter()
        .filter_map(|(k, v)| {
            let name = k.to_string().strip_prefix("photonmap/")?.to_string();
            let value = match v {
                AttributeValue::Text(t) => t.to_string(),
                AttributeValue::F32(x) => x.to_string(),
                other => format!("{other:?}"),
            };
            Some((name, value))
        })
        .collect();
    out.sort();
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::aov::*;
    use glam::Vec3;

    #[test]
    fn layers_round_trip_through_the_exr() {
        let (w, h) = (3u32, 2u32);
        let mut film = Film::new(w, h);
        let mut aovs = Aovs::new(w, h);
        for i in 0..(w * h) as usize {
            let v = i as f32 + 0.25;
            film.pixels[i] = Spectrum::new(v, 2.0 * v, 3.0 * v);
            aovs.set(
                i,
                &AovPixel {
                    beauty: Spectrum::ZERO,
                    light: std::array::from_fn(|c| Spectrum::splat(v * (c + 1) as f32)),
                    albedo: Spectrum::splat(0.5),
                    normal: Vec3::new(0.0, 1.0, -v),
                    depth: 10.0 + v,
                    variance: Spectrum::splat(1e-3 * v),
                    samples: 7 + i as u32,
                    hits: 7,
                    coverage: 1.0,
                },
            );
        }
        let path = std::env::temp_dir().join(format!("photonmap-aov-{}.exr", std::process::id()));
        write_exr(&path, &film, Some(&aovs)).unwrap();
        let (rw, rh, list) = read_channels(&path).unwrap();
        let get = |n: &str| {
            &list
                .iter()
                .find(|(name, _)| name == n)
                .unwrap_or_else(|| panic!("{n}"))
                .1
        };
        assert_eq!((rw, rh), (w, h));
        assert_eq!(list.len(), 3 + 1 + 15 + 3 + 3 + 1 + 3 + 1);
        assert_eq!(get("G")[4], film.pixels[4].y);
        assert_eq!(
            get("indirect.B")[5],
            aovs.light[PathClass::Indirect as usize][5].z
        );
        assert_eq!(get("normal.Z")[1], -1.25);
        assert_eq!(get("depth.Z")[2], 12.25);
        assert_eq!(get("samples.N")[5], 12.0);
        // The beauty still reads as the file's image.
        assert_eq!(Film::read_exr(&path).unwrap(), film);
        let _ = std::fs::remove_file(&path);
    }
}
