//! Effects as plugins: a plugin that adds one stage and one AOV-only column is timed in the
//! report, written as a layer of its own, and leaves the beauty bit for bit as it was.

use bevy_ecs::prelude::*;
use photonmap::prelude::*;
use photonmap::render::aov::Aovs;
use photonmap::render::columns::{ColumnKind, ColumnRole};
use photonmap::render::visible::{Radiance, VisiblePoints};

/// A column that is 0.25 at every visible point, written as the layer `quarter`.
#[derive(Default)]
struct Quarter;

impl ColumnKind for Quarter {
    const NAME: &'static str = "quarter";
    const ROLE: ColumnRole = ColumnRole::Aov;
}

fn fill_quarter(points: Res<VisiblePoints>, mut column: ResMut<Radiance<Quarter>>) {
    column.values = vec![Spectrum::splat(0.25); points.len()];
}

struct QuarterPlugin;

impl RenderPlugin for QuarterPlugin {
    fn build(&self, r: &mut RenderBuilder) {
        r.tiles.add_systems(stage(TileSet::Shade, fill_quarter));
        r.column::<Radiance<Quarter>>();
    }
}

fn render(plugin: bool) -> World {
    let mut world = World::new();
    photonmap::scenes::cornell_box(&mut world);
    photonmap::pipeline::driver::set_camera_size(&mut world, 12, 12);
    let settings = RenderSettings {
        global_photons: 2_000,
        caustic_photons: 2_000,
        spp: 2,
        gather_rays: 2,
        ..RenderSettings::default()
    };
    let mut plugins = builder(&settings);
    if plugin {
        plugins.add(QuarterPlugin);
    }
    let mut schedule = plugins.finish();
    prepare_world(&mut world, settings, OutputPaths::default(), Progress::default());
    run(&mut world, &mut schedule, Some(1)).unwrap();
    world
}

#[test]
fn an_added_effect_is_timed_and_written_as_a_layer_without_touching_the_beauty() {
    let with = render(true);
    let without = render(false);
    let times = with.resource::<StageTimes>();
    assert!(
        times.named("fill_quarter").is_some_and(|t| t > 0.0),
        "{:?}",
        times.stages
    );
    assert!(without.resource::<StageTimes>().named("fill_quarter").is_none());
    assert_eq!(with.resource::<Film>().pixels, without.resource::<Film>().pixels);
    // The layer is the mean over a pixel's samples of 0.25 times each visible point's path
    // weight: exactly 0.25 where the camera sees a diffuse wall directly (weight 1), at
    // most 0.25 where it first crosses a mirror or glass (weight ≤ 1 in this scene).
    let aovs = with.resource::<Aovs>();
    let (_, layer) = aovs
        .extra
        .iter()
        .find(|(n, _)| n == "quarter")
        .expect("the layer");
    let exact = layer.iter().filter(|v| (v.x - 0.25).abs() < 1e-6).count();
    assert!(
        exact * 2 > layer.len(),
        "{exact} of {} pixels at exactly 0.25",
        layer.len()
    );
    assert!(layer.iter().all(|v| v.x >= 0.0 && v.x <= 0.25 + 1e-6));
    assert!(without.resource::<Aovs>().extra.is_empty());
    let dir = std::env::temp_dir().join(format!("photonmap-plugin-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let exr = dir.join("q.exr");
    photonmap::render::exr::write_exr(&exr, with.resource::<Film>(), Some(aovs)).unwrap();
    let (_, _, channels) = photonmap::render::exr::read_channels(&exr).unwrap();
    let g = channels
        .iter()
        .find(|(n, _)| n == "quarter.G")
        .expect("quarter.G in the EXR");
    assert_eq!(g.1, layer.iter().map(|v| v.y).collect::<Vec<_>>());
    std::fs::remove_dir_all(&dir).ok();
}
