//! The environment a scene asks for (`--env`, `--env-color`, or the file's
//! `extras.render.environment`), read into an [`EnvironmentMap`]: one colour, or an
//! equirectangular OpenEXR (the `exr` crate) or Radiance `.hdr` (the `image` crate) map,
//! linear Rec.709.

use std::path::Path;

use crate::Spectrum;
use crate::lights::environment::{Environment, EnvironmentMap};
use crate::scene::loader::options::{EnvironmentSource, EnvironmentSpec};

/// The file's `extras.render.environment`: `uri` (relative to the file) or `color`, with
/// `strength`, `rotation` (degrees about +Y) and `visible`.
#[derive(serde::Deserialize, Clone, Debug, Default)]
pub struct EnvironmentExtras {
    uri: Option<String>,
    color: Option<[f32; 3]>,
    strength: Option<f32>,
    rotation: Option<f32>,
    visible: Option<bool>,
}

impl EnvironmentExtras {
    /// The spec it states, its `uri` taken relative to `base` (the file's folder).
    pub fn spec(&self, base: Option<&Path>) -> Result<EnvironmentSpec, String> {
        let source = match (&self.uri, self.color) {
            (Some(uri), None) => EnvironmentSource::File(base.map_or_else(|| uri.into(), |b| b.join(uri))),
            (None, Some(c)) => EnvironmentSource::Colour(c),
            _ => return Err("extras.render.environment needs one of uri and color".into()),
        };
        Ok(EnvironmentSpec {
            source,
            strength: self.strength.unwrap_or(1.0),
            rotation_degrees: self.rotation.unwrap_or(0.0),
            visible: self.visible.unwrap_or(true),
        })
    }
}

/// The environment `spec` describes, or why it cannot be read.
pub fn read_environment(spec: &EnvironmentSpec) -> Result<Environment, String> {
    if !(spec.strength.is_finite() && spec.strength >= 0.0) {
        return Err(format!(
            "environment strength {} must be finite and non-negative",
            spec.strength
        ));
    }
    if !spec.rotation_degrees.is_finite() {
        return Err(format!(
            "environment rotation {} must be a number",
            spec.rotation_degrees
        ));
    }
    let rotation = spec.rotation_degrees.to_radians();
    let (width, height, texels) = match &spec.source {
        EnvironmentSource::Colour(c) => (1, 1, vec![Spectrum::from(*c)]),
        EnvironmentSource::File(path) => read_map(path).map_err(|e| format!("{}: {e}", path.display()))?,
    };
    if let Some(bad) = texels.iter().find(|t| !t.is_finite() || t.min_element() < 0.0) {
        return Err(format!(
            "environment radiance {bad} must be finite and non-negative"
        ));
    }
    let mut map = EnvironmentMap::new(width, height, texels, spec.strength, rotation);
    map.visible = spec.visible;
    Ok(Environment(map))
}

/// An equirectangular map's size and texels (row-major from the top-left).
fn read_map(path: &Path) -> Result<(u32, u32, Vec<Spectrum>), String> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("exr") => {
            use exr::prelude::{Vec2, read_first_rgba_layer_from_file};
            let img = read_first_rgba_layer_from_file(
                path,
                |res, _| (res.width(), vec![Spectrum::ZERO; res.width() * res.height()]),
                |(w, px): &mut (usize, Vec<Spectrum>),
                 p: Vec2<usize>,
                 (r, g, b, _a): (f32, f32, f32, f32)| {
                    px[p.y() * *w + p.x()] = Spectrum::new(r, g, b)
                },
            )
            .map_err(|e| e.to_string())?;
            let size = img.layer_data.size;
            Ok((
                size.x() as u32,
                size.y() as u32,
                img.layer_data.channel_data.pixels.1,
            ))
        }
        Some("hdr") => {
            let img = image::open(path).map_err(|e| e.to_string())?.into_rgb32f();
            let (w, h) = img.dimensions();
            Ok((w, h, img.pixels().map(|p| Spectrum::from(p.0)).collect()))
        }
        _ => Err("an environment map must be OpenEXR (.exr) or Radiance (.hdr)".into()),
    }
}
