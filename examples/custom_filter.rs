//! A density-estimation filter of your own, swapped in for the caustic estimate by one
//! schedule call: the Epanechnikov kernel w = 1 − d²/r², whose disk integral is half the
//! disk's area. Renders the embedded Cornell box with it and with the built-in cone filter;
//! both are normalised to estimate a constant density without bias, so the caustic under
//! the glass sphere carries the same power and the images' means agree.
//!
//! `cargo run --release --example custom_filter`

use bevy_ecs::prelude::*;
use photonmap::prelude::*;

/// w = 1 − d²/r²: (1/πr²) ∫ w dA = 1/2.
struct Epanechnikov;

impl PhotonFilter for Epanechnikov {
    fn weight(&self, d2: f32, r2: f32) -> f32 {
        (1.0 - d2 / r2).max(0.0)
    }
    fn normalisation(&self) -> f32 {
        0.5
    }
}

fn render<F: PhotonFilter>(filter: F) -> Result<Film, photonmap::util::error::Error> {
    let mut world = World::new();
    photonmap::scenes::cornell_box(&mut world);
    photonmap::pipeline::driver::set_camera_size(&mut world, 48, 48);
    let settings = RenderSettings {
        spp: 4,
        gather_rays: 4,
        ..RenderSettings::default()
    };
    // The swap: the filter's type in the schedule, its value in the world.
    let mut schedule = render_schedule_with::<MaxPower, F>(&settings);
    world.insert_resource(CausticFilter(filter));
    prepare_world(&mut world, settings, OutputPaths::default(), Progress::default());
    run(&mut world, &mut schedule, None)?;
    Ok(world.resource::<Film>().clone())
}

fn main() -> Result<(), photonmap::util::error::Error> {
    let ours = render(Epanechnikov)?.mean();
    let cone = render(Filter::Cone)?.mean();
    println!("image mean: Epanechnikov {ours}, cone {cone}");
    let rel = ((ours - cone).abs() / cone).max_element();
    // Only the caustic part differs, by noise and blur; 1% is far above both.
    assert!(rel < 0.01, "the means differ by {:.2}%", rel * 100.0);
    Ok(())
}
