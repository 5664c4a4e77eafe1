//! What a caller asks of the loader beyond the file: the units of its lamps, the camera to
//! render through and the image size, and what the loader then chose (the report's
//! `scene_file`).
//!
//! The image size: `--resolution W×H`, else `--width W` with the height from the camera's
//! aspect ratio, else the file's `scenes[0].extras.render` (`width`, `height`), else
//! [`DEFAULT_LONG_SIDE`] pixels on the long side at the camera's aspect ratio (square
//! without one). The vertical extent of the view (`yfov`, or `ymag`) is kept as glTF states
//! it and the horizontal one follows the image (never stretched): when the image's aspect
//! differs from the camera's, the frame is widened or narrowed and [`Frame::note`] says so.

use serde::Serialize;

/// Long side of the image when neither the caller nor the file gives a size, pixels.
pub const DEFAULT_LONG_SIDE: u32 = 512;

/// Units of a file's `KHR_lights_punctual` intensities.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum LightUnits {
    /// Candela (point, spot) and lux (directional), as the extension states: divided by
    /// [`crate::lights::light::LUMENS_PER_WATT`] (what Blender's exporter writes).
    #[default]
    Photometric,
    /// W/sr and W/m² as written (files from tools that ignore the extension's units).
    Radiometric,
}

/// Which of the file's cameras to render through.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CameraChoice {
    /// The n-th camera node in the scene's node order (0-based, as the report lists them).
    Index(usize),
    /// The camera node of this name (or, failing that, the camera of this name).
    Name(String),
}

impl std::str::FromStr for CameraChoice {
    type Err = std::convert::Infallible;
    /// A number is an index, anything else a name.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Ok(s.parse()
            .map_or_else(|_| CameraChoice::Name(s.to_string()), CameraChoice::Index))
    }
}

/// An image size the caller asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ImageSize {
    /// Exactly this many pixels (`--resolution W×H`).
    Exact {
        /// Pixels.
        width: u32,
        /// Pixels.
        height: u32,
    },
    /// This width, the height from the camera's aspect ratio (`--width W`).
    Width(u32),
}

/// Where an environment's radiance comes from.
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EnvironmentSource {
    /// One colour, W/(m² sr), linear Rec.709 (`--env-color`).
    Colour([f32; 3]),
    /// An equirectangular map: OpenEXR or Radiance `.hdr`, linear Rec.709 (`--env FILE`).
    File(std::path::PathBuf),
}

/// An environment the caller or the file asks for: what it is, its strength, its turn
/// about +Y and whether the camera sees it directly.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EnvironmentSpec {
    /// The radiance.
    pub source: EnvironmentSource,
    /// Multiplier of the radiance.
    pub strength: f32,
    /// Turn about +Y, degrees, counter-clockwise seen from above (minus the Z rotation of
    /// Blender's default Point-type Mapping node, plus that of a Texture-type one).
    pub rotation_degrees: f32,
    /// Rays from the camera that leave the scene see it (else black, for compositing;
    /// mirrors and glass still show it).
    pub visible: bool,
}

/// What the caller asks of the loader; the default reads the file as it states itself.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct LoadOptions {
    /// Units of the punctual lights; `None`: the file's `extras.render.light_units`, else
    /// photometric.
    pub light_units: Option<LightUnits>,
    /// The camera; `None`: the first camera in the scene's node order.
    pub camera: Option<CameraChoice>,
    /// The image size; `None`: the file's, else [`DEFAULT_LONG_SIDE`] at the camera's aspect.
    pub size: Option<ImageSize>,
    /// The environment, overriding the file's `extras.render.environment`; `None`: the
    /// file's, else black.
    pub environment: Option<EnvironmentSpec>,
}

/// One camera of the file, as the report lists it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CameraEntry {
    /// Position in the scene's node order (what `--camera INDEX` picks).
    pub index: usize,
    /// The node's name (else the camera's).
    pub name: String,
    /// "perspective" or "orthographic".
    pub projection: &'static str,
    /// The camera's own aspect ratio (`aspectRatio`, or `xmag / ymag`), if it states one.
    pub aspect_ratio: Option<f32>,
    /// Whether this is the camera rendered through.
    pub chosen: bool,
}

/// The image the chosen camera makes.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Frame {
    /// Pixels.
    pub width: u32,
    /// Pixels.
    pub height: u32,
    /// Where the size came from: "--resolution", "--width", "extras.render" or "default".
    pub size_from: &'static str,
    /// Full horizontal field of view at the image's aspect, degrees (perspective cameras).
    pub horizontal_fov_degrees: Option<f32>,
    /// Set when the image's aspect ratio differs from the camera's: what was kept and what
    /// was widened or narrowed.
    pub note: Option<String>,
}

/// The size of the image for a camera of aspect ratio `aspect` (width / height, if known),
/// a size the file proposes, and the caller's request; and where it came from.
pub fn image_size(
    request: Option<ImageSize>,
    file: Option<(u32, u32)>,
    aspect: Option<f32>,
) -> (u32, u32, &'static str) {
    let aspect_or_file = aspect.or(file.map(|(w, h)| w as f32 / h.max(1) as f32));
    match request {
        Some(ImageSize::Exact { width, height }) => (width, height, "--resolution"),
        Some(ImageSize::Width(w)) => {
            let a = aspect_or_file.unwrap_or(1.0);
            (w, ((w as f32 / a).round() as u32).max(1), "--width")
        }
        None => match file {
            Some((w, h)) => (w, h, "extras.render"),
            None => {
                let a = aspect.unwrap_or(1.0);
                let long = DEFAULT_LONG_SIDE as f32;
                if a >= 1.0 {
                    (DEFAULT_LONG_SIDE, ((long / a).round() as u32).max(1), "default")
                } else {
                    (((long * a).round() as u32).max(1), DEFAULT_LONG_SIDE, "default")
                }
            }
        },
    }
}

/// The note for an image of `width` x `height` through a camera of aspect ratio `aspect`
/// and vertical extent `vertical` (e.g. "yfov 39.6°"), if the two aspects differ by more
/// than a pixel of width.
pub fn aspect_note(width: u32, height: u32, aspect: Option<f32>, vertical: &str) -> Option<String> {
    let a = aspect?;
    let image = width as f32 / height as f32;
    ((width as f32 - a * height as f32).abs() > 1.0).then(|| {
        let how = if image > a { "widened" } else { "narrowed" };
        format!(
            "the image's aspect ratio {image:.4} ({width}x{height}) differs from the camera's \
             {a:.4}: {vertical} kept vertical, the horizontal field {how} (not stretched)"
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_follow_the_request_then_the_file_then_the_camera() {
        let wide = Some(16.0 / 9.0);
        assert_eq!(image_size(None, None, wide), (512, 288, "default"));
        assert_eq!(image_size(None, None, Some(0.5)), (256, 512, "default"));
        assert_eq!(image_size(None, None, None), (512, 512, "default"));
        assert_eq!(
            image_size(None, Some((384, 216)), Some(1.0)),
            (384, 216, "extras.render")
        );
        assert_eq!(
            image_size(Some(ImageSize::Width(384)), None, wide),
            (384, 216, "--width")
        );
        let exact = Some(ImageSize::Exact {
            width: 10,
            height: 20,
        });
        assert_eq!(
            image_size(exact, Some((384, 216)), wide),
            (10, 20, "--resolution")
        );
        assert!(aspect_note(384, 216, wide, "yfov").is_none());
        assert!(aspect_note(256, 256, wide, "yfov").unwrap().contains("narrowed"));
        assert_eq!("2".parse::<CameraChoice>().unwrap(), CameraChoice::Index(2));
        assert_eq!(
            "Cam".parse::<CameraChoice>().unwrap(),
            CameraChoice::Name("Cam".into())
        );
    }
}
