//! Scenes built in Blender 4.5 and exported by Blender's own glTF exporter
//! (`scripts/blender_refs.py`, committed in `tests/data/blender/` with Cycles' renders of the
//! same scenes), rendered by default with nothing but the file, against Cycles as a second,
//! independent reference: `blender-lamps` (a point, a spot with a hard edge and a sun, in
//! candela and lux) and `blender-area` (an area lamp that `scripts/blender_export.py` turned
//! into a one-sided emissive quad of the same power), and `blender-sky` (boxes on a ground
//! plane lit by nothing but Blender's world: an Environment Texture of a 128 x 64 map with
//! a 3 x 3-texel sun, turned 30° by a Mapping node, which `scripts/blender_export.py` wrote
//! into `extras.render.environment`: the map's orientation, rotation and strength).
//!
//! The bounds are derived from noise and predicted bias, not from earlier output: our
//! renders' spread over several seeds (photon and camera noise together; 8 at a quarter
//! size, 4 at full size: with 3, a block whose seeds agreed by chance looked 10σ off), Cycles' own
//! noise (its `relmse_ref_estimate`, the relMSE between its two independent halves over
//! 4), the k-nearest global estimates' overestimate final gathering reads, up to 4% of
//! the indirect layer (`tests/references.rs` derives it), and, near a crease (a wall
//! meeting the floor, a box standing on it), their boundary bias: an estimate whose disk
//! reaches past the edge of its surface counts the photons of the part inside, down to
//! half of them at the edge, so there the indirect layer may be low by up to half
//! ([`BOUNDARY_BIAS`]; seen as dark lines along the room's corners, 5-7% of those blocks'
//! radiance at default settings).

mod common;

use std::path::PathBuf;

use bevy_ecs::prelude::*;
use glam::DVec3;
use photonmap::pipeline::settings::RenderSettings;
use photonmap::render::aov::{Aovs, PathClass};
use photonmap::render::film::Film;
use photonmap::scene::loader::{ImageSize, LoadOptions, load_gltf_with};

/// Largest overestimate of the global-map estimates final gathering reads.
const GATHER_BIAS: f64 = 0.04;
/// The most a k-nearest estimate at a surface's edge loses: half its disk.
const BOUNDARY_BIAS: f64 = 0.5;
/// Block side, pixels.
const BLOCK: u32 = 8;
/// Standard deviations a block may be off beyond the predicted bias (the seeds' spread is
/// itself uncertain, and 1296 blocks of three channels are scored: measured, the worst is
/// about 3σ).
const Z: f64 = 5.0;

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/blender")
        .join(name)
}

/// What [`renders`] returns: per seed the film and the pixels' variance (camera noise,
/// from the render's variance layer), and the first seed's indirect and emission layers
/// and first-hit normals.
struct Renders {
    films: Vec<Film>,
    variances: Vec<Vec<photonmap::Spectrum>>,
    indirect: Vec<DVec3>,
    emission: Vec<photonmap::Spectrum>,
    normals: Vec<glam::Vec3>,
}

/// Renders `name` with `settings` at `size` (the file's own without one) for seeds 1 to
/// `seeds`.
fn renders(name: &str, size: Option<ImageSize>, settings: &RenderSettings, seeds: u64) -> Renders {
    let (mut indirect, mut normals, mut variances) = (Vec::new(), Vec::new(), Vec::new());
    let mut emission = Vec::new();
    let films = (1..=seeds)
        .map(|seed| {
            let mut world = World::new();
            let options = LoadOptions {
                size,
                ..LoadOptions::default()
            };
            let info = load_gltf_with(&data(&format!("{name}.gltf")), &mut world, &options).expect("loads");
            assert!(info.notes.is_empty(), "{name}: not rendered: {:?}", info.notes);
            let film = common::render(
                &mut world,
                RenderSettings {
                    seed,
                    ..settings.clone()
                },
            );
            variances.push(world.resource::<Aovs>().variance.clone());
            if seed == 1 {
                let aovs = world.resource::<Aovs>();
                indirect = aovs.light[PathClass::Indirect as usize]
                    .iter()
                    .map(|c| c.as_dvec3())
                    .collect();
                normals = aovs.normal.clone();
                emission = aovs.light[PathClass::Emission as usize].clone();
            }
            film
        })
        .collect();
    Renders {
        films,
        variances,
        indirect,
        emission,
        normals,
    }
}

/// For each `block`² block of a `w` x `h` image with first-hit `normals`: whether it lies
/// near a crease, i.e. the pixels of it and of its eight neighbours do not all face within
/// 10° of one direction, or some see the sky and some a surface (a block is about 10 cm of the room at full size; the boundary
/// bias reaches as far as the estimates' radius, about 9 cm at default settings).
fn near_creases(normals: &[glam::Vec3], w: u32, h: u32, block: u32) -> Vec<bool> {
    let (bw, bh) = (w / block, h / block);
    let block_normals = |bx: u32, by: u32| {
        (by * block..(by + 1) * block).flat_map(move |y| (bx * block..(bx + 1) * block).map(move |x| (x, y)))
    };
    (0..bw * bh)
        .map(|b| {
            let (bx, by) = (b % bw, b / bw);
            let around: Vec<glam::Vec3> = (by.saturating_sub(1)..(by + 2).min(bh))
                .flat_map(|y| (bx.saturating_sub(1)..(bx + 2).min(bw)).map(move |x| (x, y)))
                .flat_map(|(x, y)| block_normals(x, y))
                .map(|(x, y)| normals[(y * w + x) as usize].normalize_or_zero())
                .collect();
            // Pixels that see the sky have no normal: a block of sky alone is no crease,
            // sky beside a surface is its edge.
            let first = around[0];
            around.iter().any(|&n| {
                if n == glam::Vec3::ZERO || first == glam::Vec3::ZERO {
                    n != first
                } else {
                    n.dot(first) < 10f32.to_radians().cos()
                }
            })
        })
        .collect()
}

/// Cycles' render of `name`, box-filtered down by `factor`, and its per-pixel relative
/// noise variance at full size (relMSE between its halves / 4).
fn cycles(name: &str, factor: u32) -> (Film, f64) {
    let film = Film::read_exr(&data(&format!("{name}.cycles.exr"))).expect("Cycles' render");
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(data(&format!("{name}.cycles.json"))).unwrap()).unwrap();
    let floor = json["relmse_ref_estimate"].as_f64().expect("noise floor");
    (film.downsample(factor), floor)
}

/// Asserts that `name` rendered `settings` at `factor` times below Blender's resolution
/// (384 x 216; `factor` divides [`BLOCK`]) agrees with Cycles: the image's mean luminance
/// within 1% and every block of 8 x 8 of Blender's pixels within [`Z`] σ of the pooled
/// noise plus the predicted bias.
fn agrees_with_cycles(name: &str, factor: u32, settings: RenderSettings, seeds: u64) {
    let size = (factor > 1).then_some(ImageSize::Width(384 / factor));
    let Renders {
        films,
        variances,
        indirect,
        emission,
        normals,
    } = renders(name, size, &settings, seeds);
    let n = seeds as f64;
    let (reference, floor) = cycles(name, factor);
    let (w, h) = (films[0].width, films[0].height);
    assert_eq!(
        (w * factor, h * factor),
        (384, 216),
        "{name}: Blender's 16:9 frame"
    );
    assert_eq!((reference.width, reference.height), (w, h));
    // ---- The image's mean luminance ----
    let lum = |f: &Film| common::luminance(f.mean().as_dvec3());
    let ours = films.iter().map(lum).sum::<f64>() / n;
    let theirs = lum(&reference);
    assert!(
        (ours / theirs - 1.0).abs() < 0.01,
        "{name}: mean luminance {ours:.5} against Cycles' {theirs:.5}"
    );
    // ---- 8 x 8 blocks ----
    // Blocks of BLOCK x BLOCK pixels at Blender's size: the same part of the scene at any
    // `factor`.
    let block = BLOCK / factor;
    let blocks: Vec<Vec<DVec3>> = films
        .iter()
        .map(|f| common::block_means(&f.pixels, w, h, block))
        .collect();
    let mean: Vec<DVec3> = (0..blocks[0].len())
        .map(|b| blocks.iter().map(|s| s[b]).sum::<DVec3>() / n)
        .collect();
    let ref_blocks = common::block_means(&reference.pixels, w, h, block);
    // The camera noise of each block's mean over the seeds, from the renders' variance
    // layers (each pixel's from its own samples: many degrees of freedom, where the
    // seeds' spread has n − 1 and now and then comes out far too small by chance).
    let camera_var: Vec<DVec3> = {
        let per_seed: Vec<Vec<DVec3>> = variances
            .iter()
            .map(|v| {
                common::block_means(v, w, h, block)
                    .into_iter()
                    .map(|x| x / (block * block) as f64)
                    .collect()
            })
            .collect();
        (0..per_seed[0].len())
            .map(|b| per_seed.iter().map(|s| s[b]).sum::<DVec3>() / (n * n))
            .collect()
    };
    let ind_pixels: Vec<photonmap::Spectrum> = indirect.iter().map(|c| c.as_vec3()).collect();
    let ind_blocks = common::block_means(&ind_pixels, w, h, block);
    // Cycles' pixels at our size average factor² of its own, each of relative variance
    // `floor` (relative to ref² + 0.01, the metric's denominator).
    let pixels_a_block = (BLOCK * BLOCK) as f64;
    let creases = near_creases(&normals, w, h, block);
    let strict = creases.iter().filter(|c| !**c).count();
    assert!(
        strict * 3 > creases.len(),
        "{name}: {strict} of {} blocks away from creases",
        creases.len()
    );
    // Blocks on the silhouette of the scene against the sky or of an emitter: Cycles'
    // 0.01 px box filter samples each of its pixels at the centre, so a pixel the edge
    // crosses is all one side there where ours integrates its area: up to the whole
    // contrast apart, not noise. A pixel is on it when it sees both the sky (emission
    // with no surface) and a surface: it has emission and a mean normal shorter than a
    // surface's (a lamp's own pixels have a whole one), or its block holds pixels of both.
    // Scored by the mean luminance only. And their neighbours: an edge that crosses a sliver of one of our
    // pixels may miss all its samples (then the block holds no edge pixel of ours) while
    // it covers the centre of one of Cycles' pixels there.
    let on_edge: Vec<bool> = (0..creases.len() as u32)
        .map(|b| {
            let (bx, by) = (b % (w / block), b / (w / block));
            let kinds = (by * block..(by + 1) * block)
                .flat_map(|y| (bx * block..(bx + 1) * block).map(move |x| (y * w + x) as usize))
                .map(|i| {
                    let n = normals[i].length();
                    (emission[i].max_element() > 0.0 && n > 0.0 && n < 0.999, n > 0.0)
                })
                .collect::<Vec<(bool, bool)>>();
            kinds.iter().any(|&(partial, _)| partial)
                || (kinds.iter().any(|&(_, s)| s) && kinds.iter().any(|&(_, s)| !s))
        })
        .collect();
    let (bw, bh) = (w / block, h / block);
    let silhouette: Vec<bool> = (0..bw * bh)
        .map(|b| {
            let (bx, by) = (b % bw, b / bw);
            (by.saturating_sub(1)..(by + 2).min(bh))
                .flat_map(|y| (bx.saturating_sub(1)..(bx + 2).min(bw)).map(move |x| (y * bw + x) as usize))
                .any(|n| on_edge[n])
        })
        .collect();
    let edges = silhouette.iter().filter(|s| **s).count();
    assert!(
        edges * 3 < silhouette.len(),
        "{name}: {edges} blocks on or beside the silhouette"
    );
    let (mut worst, mut at) = (0.0f64, 0);
    for (b, (ours, theirs)) in mean.iter().zip(&ref_blocks).enumerate() {
        if silhouette[b] {
            continue;
        }
        for c in 0..3 {
            let spread = (blocks.iter().map(|s| (s[b][c] - ours[c]).powi(2)).sum::<f64>() / (n - 1.0) / n)
                .max(camera_var[b][c]);
            let cycles_var = floor * (theirs[c] * theirs[c] + 0.01) / pixels_a_block;
            let sigma = (spread + cycles_var).sqrt();
            // Either sign: the estimates' blur over an irradiance gradient raises a block on
            // one side of it and lowers it on the other (signed allowances, the gather
            // bias above and the boundary bias below, failed at 5-11σ on both scenes).
            let boundary = if creases[b] { BOUNDARY_BIAS } else { 0.0 };
            let bias = (GATHER_BIAS + boundary) * ind_blocks[b][c];
            let excess = ((ours[c] - theirs[c]).abs() - bias).max(0.0) / sigma;
            if excess > worst {
                (worst, at) = (excess, b);
            }
        }
    }
    assert!(
        worst <= Z,
        "{name}: block ({}, {}) is {worst:.1}σ off beyond the gather bias: ours {:?}, Cycles {:?}",
        at as u32 % bw,
        at as u32 / bw,
        mean[at],
        ref_blocks[at]
    );
    eprintln!(
        "{name}: luminance {:.4} of Cycles', worst block {worst:.2}σ beyond the bias ({strict} of {} blocks away from creases, {edges} on or beside the silhouette)",
        ours / theirs,
        creases.len()
    );
}

/// A quarter of Blender's resolution (96 x 54, Cycles' render box-filtered down by 4,
/// exact for box-filtered pixels) with the default photon maps (whose radii set the
/// bias) and fewer camera samples.
fn reduced() -> RenderSettings {
    RenderSettings {
        spp: 16,
        gather_rays: 8,
        ..RenderSettings::default()
    }
}

#[test]
fn blender_lamps_at_a_quarter_size_agree_with_cycles() {
    agrees_with_cycles("blender-lamps", 4, reduced(), 8);
}

#[test]
fn blender_area_lamp_at_a_quarter_size_agrees_with_cycles() {
    agrees_with_cycles("blender-area", 4, reduced(), 8);
}

#[test]
fn blender_sky_at_a_quarter_size_agrees_with_cycles() {
    agrees_with_cycles("blender-sky", 4, reduced(), 8);
}

#[test]
#[cfg_attr(
    not(feature = "full-tests"),
    ignore = "second tier (25 s in release): cargo test --release --features full-tests"
)]
fn blender_sky_at_blenders_resolution_and_default_settings_agrees_with_cycles() {
    agrees_with_cycles("blender-sky", 1, RenderSettings::default(), 4);
}

#[test]
#[cfg_attr(
    not(feature = "full-tests"),
    ignore = "second tier (25 s in release): cargo test --release --features full-tests"
)]
fn blender_lamps_at_blenders_resolution_and_default_settings_agree_with_cycles() {
    agrees_with_cycles("blender-lamps", 1, RenderSettings::default(), 4);
}

#[test]
#[cfg_attr(
    not(feature = "full-tests"),
    ignore = "second tier (25 s in release): cargo test --release --features full-tests"
)]
fn blender_area_lamp_at_blenders_resolution_and_default_settings_agrees_with_cycles() {
    agrees_with_cycles("blender-area", 1, RenderSettings::default(), 4);
}
