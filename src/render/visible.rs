//! Visible points: where camera paths, after any mirrors and glass, meet a diffuse surface.
//! The render stage works on one [`CameraTile`] at a time: `trace_camera_paths` fills
//! [`VisiblePoints`] (structure of arrays, one row a visible point, plus the camera
//! samples and the medium segments the paths crossed), each shading system writes its own
//! [`Radiance`] column, and `composite` sums them into the film. A tile holds about
//! [`crate::render::camera_path::CameraParams::tile_samples`] camera samples, so memory does not grow with the image
//! (a 4K frame at 64 spp held at once would need about 40 GB).

use std::marker::PhantomData;

use bevy_ecs::prelude::Resource;
use glam::Vec3;

use crate::Spectrum;
use crate::geometry::bvh::Origin;
use crate::materials::bsdf::Material;
use crate::media::medium::Medium;
use crate::media::nested::MediumStack;
use crate::render::aov::PathClass;
use crate::render::columns::{Column, ColumnKind, ColumnRole, Rows};
use crate::util::spectral::Wavelength;

/// The pixels the render stage works on now: `count` pixels from index `first`
/// (row-major, `y · width + x`), each with `spp` camera samples.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CameraTile {
    /// Index of the tile's first pixel within the window rendered.
    pub first: u32,
    /// Pixels in the tile.
    pub count: u32,
    /// Frame width, pixels.
    pub width: u32,
    /// The window of the frame rendered (the film's pixels).
    pub window: crate::render::window::PixelWindow,
    /// Camera samples per pixel.
    pub spp: u32,
    /// The stretch of each pixel's sample sequences these samples take.
    pub sequence: crate::util::sampler::SampleSequence,
}

impl CameraTile {
    /// Pixels a tile of about `samples` camera samples holds at `spp` samples a pixel (at
    /// least one).
    pub fn pixels_for(samples: u32, spp: u32) -> u32 {
        (samples / spp.max(1)).max(1)
    }

    /// Pixel (x, y) of frame index `index`.
    pub fn xy(&self, index: u32) -> (u32, u32) {
        (index % self.width, index / self.width)
    }

    /// The frame index of the window's pixel `local`.
    pub fn frame_index(&self, local: u32) -> u32 {
        self.window.frame_index(local, self.width)
    }

    /// The film's index (in the window) of frame index `index`.
    pub fn film_index(&self, index: u32) -> usize {
        self.window.local_index(index, self.width) as usize
    }
}

/// One tile's camera samples, visible points and medium segments, in columns.
///
/// Units: positions in m, directions unit vectors, radiance W/(m² sr sample).
/// A visible point's radiance reaches the camera multiplied by its `weight`; the film's
/// pixel is the mean over its samples of `emitted + Σ weight · (direct + caustic +
/// indirect + media) + Σ segment weight · in-scattered`.
#[derive(Resource, Default, Debug)]
pub struct VisiblePoints {
    /// Per camera sample: its pixel's index in the frame.
    pub sample_pixel: Vec<u32>,
    /// Per camera sample: its number within the pixel, 0..spp.
    pub sample_number: Vec<u32>,
    /// Per camera sample: emission seen along the path (emitters hit directly or through
    /// mirrors and glass), already weighted by the path throughput.
    pub emitted: Vec<Spectrum>,
    /// Per camera sample: distance (m) from the camera to the first surface its ray meets,
    /// infinite if none.
    pub first_depth: Vec<f32>,
    /// Per camera sample: shading normal of that surface, facing the camera (zero if none).
    pub first_normal: Vec<Vec3>,
    /// Per visible point: the camera sample it belongs to (index into the sample columns).
    pub sample: Vec<u32>,
    /// Per visible point: a key unique in the frame, `(pixel · spp + sample) · 2¹⁶ + n`
    /// for the point's number n within its sample, that seeds each shading system's random
    /// stream (so results do not depend on the tiling or the thread count).
    pub key: Vec<u64>,
    /// Per visible point: the path throughput from the camera (specular weights, the
    /// probabilities of split glass branches, transmittance of glass and medium).
    pub weight: Vec<Spectrum>,
    /// Per visible point: position with its rounding-error bound, for spawning rays.
    pub origin: Vec<Origin>,
    /// Per visible point: geometric normal, on the side the camera path arrives from.
    pub ng: Vec<Vec3>,
    /// Per visible point: shading normal, on the same side as `ng`.
    pub ns: Vec<Vec3>,
    /// Per visible point: the surface's normal before any normal map, on the same side:
    /// what photon estimates compare stored photons with.
    pub n_surface: Vec<Vec3>,
    /// Per visible point: direction towards the camera (the outgoing direction).
    pub wo: Vec<Vec3>,
    /// Per visible point: the relative index η_t / η_i of its interface seen from the
    /// camera's side (rough glass; 1 elsewhere).
    pub eta: Vec<f32>,
    /// Per visible point: the volumes the camera's side is inside ([`crate::media::nested`]), and
    /// those past the interface (rough glass; the same elsewhere), where gather rays go.
    pub stack: Vec<[MediumStack; 2]>,
    /// Per visible point: the surface's material (diffuse, mixed or glossy).
    pub material: Vec<Material>,
    /// Per visible point: what its path carries; for one wavelength, `weight` holds the
    /// path's throughput at it over its density (every channel), and the point's RGB
    /// estimates reach the film through [`Wavelength::weigh`].
    pub wavelength: Vec<Wavelength>,
    /// Medium segments the camera paths crossed through scattering media.
    pub segments: MediumSegments,
}

impl VisiblePoints {
    /// Visible point `i` as a glossy estimate's query, if its material is glossy.
    #[inline]
    pub fn glossy_point(&self, i: usize) -> Option<crate::photon::estimate::GlossyPoint> {
        let material = self.material[i];
        material
            .is_glossy()
            .then(|| crate::photon::estimate::GlossyPoint {
                p: self.origin[i].p,
                ns: self.ns[i],
                n_surface: self.n_surface[i],
                wo: self.wo[i],
                eta: self.eta[i],
                material,
            })
    }
}

/// Straight pieces of camera paths through scattering media, in columns.
#[derive(Default, Debug)]
pub struct MediumSegments {
    /// The camera sample each segment belongs to.
    pub sample: Vec<u32>,
    /// Random-stream key, as [`VisiblePoints::key`].
    pub key: Vec<u64>,
    /// Path throughput at the segment's start.
    pub weight: Vec<Spectrum>,
    /// Start, m.
    pub origin: Vec<Vec3>,
    /// Unit direction.
    pub dir: Vec<Vec3>,
    /// Length, m (infinite for a ray that leaves the scene).
    pub length: Vec<f32>,
    /// The medium it crosses: the scene's, or a volume's ([`crate::media::nested`]).
    pub medium: Vec<Medium>,
    /// The volumes it lies in (empty: the scene's medium), where its shadow rays start.
    pub stack: Vec<MediumStack>,
    /// Geometric normals of the medium boundaries it starts and ends on (zero where it
    /// starts at the camera, leaves the scene, or meets a false hit): the volume estimate
    /// counts photons on the segment's side of them only (past a boundary they are another
    /// medium's, past a floor or a lamp in the same medium they are not seen from here).
    pub planes: Vec<[Vec3; 2]>,
    /// What its path carries (see [`VisiblePoints::wavelength`]).
    pub wavelength: Vec<Wavelength>,
}

impl VisiblePoints {
    /// Empties every column, keeping the allocations for the next tile.
    pub fn clear(&mut self) {
        self.sample_pixel.clear();
        self.sample_number.clear();
        self.emitted.clear();
        self.first_depth.clear();
        self.first_normal.clear();
        self.sample.clear();
        self.key.clear();
        self.weight.clear();
        self.origin.clear();
        self.ng.clear();
        self.ns.clear();
        self.n_surface.clear();
        self.wo.clear();
        self.eta.clear();
        self.stack.clear();
        self.material.clear();
        self.wavelength.clear();
        let s = &mut self.segments;
        s.sample.clear();
        s.key.clear();
        s.weight.clear();
        s.origin.clear();
        s.dir.clear();
        s.length.clear();
        s.medium.clear();
        s.stack.clear();
        s.planes.clear();
        s.wavelength.clear();
    }

    /// Visible points in the tile.
    pub fn len(&self) -> usize {
        self.sample.len()
    }

    /// No visible point in the tile.
    pub fn is_empty(&self) -> bool {
        self.sample.is_empty()
    }

    /// Camera samples in the tile.
    pub fn samples(&self) -> usize {
        self.sample_pixel.len()
    }

    /// Appends `other` (a later range of the same tile's samples), renumbering its sample
    /// indices.
    pub fn append(&mut self, other: &mut VisiblePoints) {
        let base = self.samples() as u32;
        self.sample_pixel.append(&mut other.sample_pixel);
        self.sample_number.append(&mut other.sample_number);
        self.emitted.append(&mut other.emitted);
        self.first_depth.append(&mut other.first_depth);
        self.first_normal.append(&mut other.first_normal);
        self.sample.extend(other.sample.drain(..).map(|s| s + base));
        self.key.append(&mut other.key);
        self.weight.append(&mut other.weight);
        self.origin.append(&mut other.origin);
        self.ng.append(&mut other.ng);
        self.ns.append(&mut other.ns);
        self.n_surface.append(&mut other.n_surface);
        self.wo.append(&mut other.wo);
        self.eta.append(&mut other.eta);
        self.stack.append(&mut other.stack);
        self.material.append(&mut other.material);
        self.wavelength.append(&mut other.wavelength);
        let (s, o) = (&mut self.segments, &mut other.segments);
        s.sample.extend(o.sample.drain(..).map(|x| x + base));
        s.key.append(&mut o.key);
        s.weight.append(&mut o.weight);
        s.origin.append(&mut o.origin);
        s.dir.append(&mut o.dir);
        s.length.append(&mut o.length);
        s.medium.append(&mut o.medium);
        s.stack.append(&mut o.stack);
        s.planes.append(&mut o.planes);
        s.wavelength.append(&mut o.wavelength);
    }
}

/// Marker of the direct-light column (shadow rays to every emitter).
#[derive(Debug, Default)]
pub struct Direct;
/// Marker of the caustic column (the caustic map's filtered estimate).
#[derive(Debug, Default)]
pub struct Caustics;
/// Marker of the indirect column (final gathering against the global map).
#[derive(Debug, Default)]
pub struct Indirect;
/// Marker of the media column: light the medium scatters onto the visible point.
#[derive(Debug, Default)]
pub struct Media;

/// One shading system's output: the radiance a visible point sends towards the camera
/// (row `i` for visible point `i`), W/(m² sr), before the point's weight. A system that
/// has nothing to add leaves the column empty (read as zero).
#[derive(Resource, Debug)]
pub struct Radiance<T: Send + Sync + 'static> {
    /// Radiance per visible point (or empty: all zero).
    pub values: Vec<Spectrum>,
    _column: PhantomData<T>,
}

impl<T: Send + Sync + 'static> Default for Radiance<T> {
    fn default() -> Self {
        Self {
            values: Vec::new(),
            _column: PhantomData,
        }
    }
}

impl<T: Send + Sync + 'static> Radiance<T> {
    /// Row `i`, zero for an empty column.
    #[inline]
    pub fn get(&self, i: usize) -> Spectrum {
        self.values.get(i).copied().unwrap_or(Spectrum::ZERO)
    }
}

impl ColumnKind for Direct {
    const NAME: &'static str = "direct";
    const ROLE: ColumnRole = ColumnRole::Beauty(PathClass::Direct);
}
impl ColumnKind for Caustics {
    const NAME: &'static str = "caustic";
    const ROLE: ColumnRole = ColumnRole::Beauty(PathClass::Caustic);
}
impl ColumnKind for Indirect {
    const NAME: &'static str = "indirect";
    const ROLE: ColumnRole = ColumnRole::Beauty(PathClass::Indirect);
}
impl ColumnKind for Media {
    const NAME: &'static str = "medium";
    const ROLE: ColumnRole = ColumnRole::Beauty(PathClass::Volume);
}

impl<T: ColumnKind> Column for Radiance<T> {
    const NAME: &'static str = T::NAME;
    const ROLE: ColumnRole = T::ROLE;
    const ROWS: Rows = Rows::VisiblePoints;
    fn values(&self) -> &[Spectrum] {
        &self.values
    }
    fn values_mut(&mut self) -> &mut Vec<Spectrum> {
        &mut self.values
    }
}

/// Radiance the medium scatters towards the camera along each of the tile's medium
/// segments (row `i` for segment `i`), W/(m² sr), before the segment's weight; empty
/// without a medium.
#[derive(Resource, Debug, Default)]
pub struct InScattered {
    /// In-scattered radiance per segment.
    pub values: Vec<Spectrum>,
}

impl Column for InScattered {
    const NAME: &'static str = "in-scattered";
    const ROLE: ColumnRole = ColumnRole::Beauty(PathClass::Volume);
    const ROWS: Rows = Rows::Segments;
    fn values(&self) -> &[Spectrum] {
        &self.values
    }
    fn values_mut(&mut self) -> &mut Vec<Spectrum> {
        &mut self.values
    }
}
