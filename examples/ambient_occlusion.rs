//! An effect of your own in one plugin: ambient occlusion at each visible point (the share
//! of cosine-weighted hemisphere rays that meet nothing within a reach), written as an AOV
//! layer `ao` beside the beauty. The plugin adds one stage to the render stage's `Shade`
//! set and registers one column as AOV-only, so the beauty's partition of light paths is
//! untouched: the image is bit for bit the one rendered without it. Its stage is timed and
//! reported like the shipped ones.
//!
//! `cargo run --release --example ambient_occlusion`

use bevy_ecs::prelude::*;
use glam::Vec2;
use photonmap::geometry::bvh::SceneGeometry;
use photonmap::prelude::*;
use photonmap::render::aov::Aovs;
use photonmap::render::columns::{ColumnKind, ColumnRole};
use photonmap::render::visible::{Radiance, VisiblePoints};
use photonmap::util::math::Frame;
use photonmap::util::rng::kronecker;
use photonmap::util::sampling::cosine_hemisphere;

/// Marker of the `ao` column: an AOV only.
#[derive(Default)]
struct AmbientOcclusion;

impl ColumnKind for AmbientOcclusion {
    const NAME: &'static str = "ao";
    const ROLE: ColumnRole = ColumnRole::Aov;
}

/// Rays per visible point, and their reach as a share of the scene's bounding radius.
const RAYS: u64 = 16;
const REACH: f32 = 0.2;

/// The stage: per visible point, the unoccluded share of `RAYS` cosine-weighted rays.
fn ambient_occlusion(
    points: Res<VisiblePoints>,
    geom: Res<SceneGeometry>,
    mut column: ResMut<Radiance<AmbientOcclusion>>,
) {
    let reach = REACH * geom.bounds.radius;
    column.values = (0..points.len())
        .map(|i| {
            let n = points.ng[i] * points.ng[i].dot(points.wo[i]).signum();
            let frame = Frame::from_normal(n);
            let open = (0..RAYS)
                .filter(|&j| {
                    let u = Vec2::new(kronecker(j, 0, 0.5), kronecker(j, 1, 0.5));
                    let d = frame.to_world(cosine_hemisphere(u));
                    geom.intersect(geom.spawn(points.origin[i], n, d), d, reach)
                        .is_none()
                })
                .count();
            Spectrum::splat(open as f32 / RAYS as f32)
        })
        .collect();
}

/// The plugin: one stage and one column.
struct AmbientOcclusionPlugin;

impl RenderPlugin for AmbientOcclusionPlugin {
    fn build(&self, r: &mut RenderBuilder) {
        r.tiles.add_systems(stage(TileSet::Shade, ambient_occlusion));
        r.column::<Radiance<AmbientOcclusion>>();
    }
}

fn render(with_ao: bool) -> Result<World, photonmap::util::error::Error> {
    let mut world = World::new();
    photonmap::scenes::cornell_box(&mut world);
    photonmap::pipeline::driver::set_camera_size(&mut world, 32, 32);
    let settings = RenderSettings {
        global_photons: 20_000,
        caustic_photons: 20_000,
        spp: 2,
        gather_rays: 4,
        ..RenderSettings::default()
    };
    let mut plugins = builder(&settings);
    if with_ao {
        plugins.add(AmbientOcclusionPlugin); // the one registration line
    }
    let mut schedule = plugins.finish();
    prepare_world(&mut world, settings, OutputPaths::default(), Progress::default());
    run(&mut world, &mut schedule, None)?;
    Ok(world)
}

fn main() -> Result<(), photonmap::util::error::Error> {
    let with = render(true)?;
    let without = render(false)?;
    let seconds = with.resource::<StageTimes>().named("ambient_occlusion");
    println!("ambient_occlusion stage: {seconds:?} s");
    assert!(seconds.is_some_and(|s| s > 0.0), "the stage is timed");
    let aovs = with.resource::<Aovs>();
    let (_, ao) = aovs.extra.iter().find(|(n, _)| n == "ao").expect("an ao layer");
    let mean = ao.iter().map(|v| v.x).sum::<f32>() / ao.len() as f32;
    println!("mean ambient occlusion over the image: {mean:.3}");
    // Every pixel sees a surface; its value is a share of rays, between 0 and 1 (times the
    // camera path's weight through mirrors and glass).
    assert!(
        ao.iter()
            .all(|v| v.is_finite() && v.min_element() >= 0.0 && v.max_element() <= 1.0 + 1e-6)
    );
    assert!((0.3..=1.0).contains(&mean), "mean {mean}");
    assert_eq!(
        with.resource::<Film>().pixels,
        without.resource::<Film>().pixels,
        "an AOV-only column leaves the beauty as it is"
    );
    // Written as channels of the EXR beside the beauty.
    let dir = std::env::temp_dir().join(format!("photonmap-ao-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a temporary folder");
    let exr = dir.join("ao.exr");
    photonmap::render::exr::write_exr(&exr, with.resource::<Film>(), Some(aovs))?;
    let (_, _, channels) = photonmap::render::exr::read_channels(&exr)?;
    assert!(channels.iter().any(|(n, _)| n == "ao.R"), "ao.R in the EXR");
    std::fs::remove_dir_all(&dir).ok();
    Ok(())
}
