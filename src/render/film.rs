//! The film: per-pixel radiance, and its two files: a linear float EXR (exact radiance,
//! W/(m² sr)) and an sRGB PNG preview through a view transform ([`crate::render::view`]; by
//! default clamp to [0, 1] and the sRGB curve, as `../shared/tools/compare.py` does). Files are written to a temporary sibling and renamed,
//! so an existing output is never left truncated.

use std::path::{Path, PathBuf};

use bevy_ecs::prelude::Resource;

use crate::Spectrum;
use crate::render::view::View;
use crate::util::error::{Error, Result};

/// Pixel radiance, row 0 at the top of the image.
#[derive(Resource, Clone, Debug, Default, PartialEq)]
pub struct Film {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Radiance per pixel, W/(m² sr), row-major.
    pub pixels: Vec<Spectrum>,
    /// Coverage per pixel, the EXR's `A`: the share of its camera samples whose ray met a
    /// surface (0 where the camera sees only the background, the environment or nothing;
    /// glass and media in front of a surface count as covering, as Cycles' film
    /// transparency without transparent glass).
    pub alpha: Vec<f32>,
}

/// Where the film goes; `None` fields are not written.
#[derive(Resource, Clone, Debug, Default)]
pub struct OutputPaths {
    /// Linear EXR.
    pub exr: Option<PathBuf>,
    /// sRGB PNG preview.
    pub png: Option<PathBuf>,
    /// How the preview maps radiance to the display.
    pub view: View,
    /// Text attributes the EXR's header carries besides the stage times (the command line
    /// gives its version, command, scene, seed, method, samples).
    pub exr_attributes: Vec<(String, String)>,
    /// With `--only`: continue the passes already in the part file (`OUTPUT.sums`) if it is
    /// of this render, rather than start over (`--resume`).
    pub resume: bool,
}

/// Runs `write` on a temporary path next to `path`, then renames it over `path`.
pub(crate) fn write_atomically(
    path: &Path,
    write: impl FnOnce(&Path) -> std::result::Result<(), String>,
) -> Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if !dir.is_dir() {
        return Err(Error::output(
            path,
            format!("folder {} does not exist", dir.display()),
        ));
    }
    let name = path
        .file_name()
        .ok_or_else(|| Error::output(path, "not a file name"))?;
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_string())
        .unwrap_or_default();
    let tmp = dir.join(format!(
        ".{}.{}.tmp.{ext}",
        name.to_string_lossy(),
        std::process::id()
    ));
    if let Err(e) = write(&tmp) {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::output(path, e));
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::output(path, e)
    })
}

impl Film {
    /// A black, opaque film.
    pub fn new(width: u32, height: u32) -> Self {
        let n = (width * height) as usize;
        Self {
            width,
            height,
            pixels: vec![Spectrum::ZERO; n],
            alpha: vec![1.0; n],
        }
    }

    /// Pixel (x, y), y = 0 at the top.
    pub fn at(&self, x: u32, y: u32) -> Spectrum {
        self.pixels[(y * self.width + x) as usize]
    }

    /// Mean radiance over the image.
    pub fn mean(&self) -> Spectrum {
        self.pixels.iter().copied().sum::<Spectrum>() / self.pixels.len().max(1) as f32
    }

    /// Writes the 8-bit sRGB PNG preview through `view` (exposure, then its curve).
    pub fn write_png(&self, path: &Path, view: &View) -> Result<()> {
        let img = image::RgbImage::from_fn(self.width, self.height, |x, y| {
            image::Rgb(view.encode(self.at(x, y)))
        });
        write_atomically(path, |tmp| {
            img.save_with_format(tmp, image::ImageFormat::Png)
                .map_err(|e| e.to_string())
        })
    }

    /// Reads an RGB(A) EXR into a film (used by tests and `sweep`-style comparisons).
    pub fn read_exr(path: &Path) -> Result<Film> {
        use exr::prelude::{Vec2, read_first_rgba_layer_from_file};
        let img = read_first_rgba_layer_from_file(
            path,
            |res, _| {
                let n = res.width() * res.height();
                (res.width(), vec![Spectrum::ZERO; n], vec![1.0; n])
            },
            |(w, px, alpha): &mut (usize, Vec<Spectrum>, Vec<f32>),
             p: Vec2<usize>,
             (r, g, b, a): (f32, f32, f32, f32)| {
                px[p.y() * *w + p.x()] = Spectrum::new(r, g, b);
                alpha[p.y() * *w + p.x()] = a;
            },
        )
        .map_err(|e| crate::util::error::Error::scene(path, e.to_string()))?;
        let size = img.layer_data.size;
        let (_, pixels, alpha) = img.layer_data.channel_data.pixels;
        Ok(Film {
            width: size.x() as u32,
            height: size.y() as u32,
            pixels,
            alpha,
        })
    }

    /// Box-filters the film down by an integer `factor` (exact for box-filtered pixels).
    pub fn downsample(&self, factor: u32) -> Film {
        let (w, h) = (self.width / factor, self.height / factor);
        let mut out = Film::new(w, h);
        for y in 0..h {
            for x in 0..w {
                let (mut s, mut a) = (Spectrum::ZERO, 0.0);
                for dy in 0..factor {
                    for dx in 0..factor {
                        s += self.at(x * factor + dx, y * factor + dy);
                        a += self.alpha[((y * factor + dy) * self.width + x * factor + dx) as usize];
                    }
                }
                out.pixels[(y * w + x) as usize] = s / (factor * factor) as f32;
                out.alpha[(y * w + x) as usize] = a / (factor * factor) as f32;
            }
        }
        out
    }

    /// relMSE = mean((x - ref)² / (ref² + 0.01)) over pixels and channels, and RMSE, as
    /// `compare.py` defines them (non-finite pixels excluded).
    pub fn error_against(&self, reference: &Film) -> Option<(f64, f64)> {
        if self.width != reference.width || self.height != reference.height {
            return None;
        }
        let (mut rel, mut sq, mut n) = (0.0f64, 0.0f64, 0usize);
        for (t, r) in self.pixels.iter().zip(&reference.pixels) {
            if !(t.is_finite() && r.is_finite()) {
                continue;
            }
            for c in 0..3 {
                let (t, r) = (t[c] as f64, r[c] as f64);
                rel += (t - r).powi(2) / (r * r + 0.01);
                sq += (t - r).powi(2);
            }
            n += 3;
        }
        (n > 0).then(|| (rel / n as f64, (sq / n as f64).sqrt()))
    }

    /// Count of pixels with a NaN or infinite channel.
    pub fn non_finite_pixels(&self) -> usize {
        self.pixels.iter().filter(|c| !c.is_finite()).count()
    }
}
