//! A Russian-roulette rule of your own for the photon bounce, swapped in by one schedule
//! call: survival with the mean reflectance over the channels, P = (r_r + r_g + r_b) / 3,
//! instead of Jensen's max(r Φ) / max(Φ). Any rule with P > 0 wherever r > 0 keeps the
//! expected power (the survivor carries Φ r / P), so the embedded Cornell box renders to
//! the same mean either way; only the photons' power spread changes, which the report
//! shows.
//!
//! `cargo run --release --example custom_rule`

use bevy_ecs::prelude::*;
use photonmap::prelude::*;

/// P = mean reflectance.
struct MeanReflectance;

impl InteractionRule for MeanReflectance {
    const NAME: &'static str = "mean-reflectance";
    fn probability(r: Spectrum, _phi: Spectrum) -> f32 {
        (r.element_sum() / 3.0).clamp(0.0, 1.0)
    }
}

fn render<R: InteractionRule>() -> Result<(Film, RenderStats), photonmap::util::error::Error> {
    let mut world = World::new();
    photonmap::scenes::cornell_box(&mut world);
    photonmap::pipeline::driver::set_camera_size(&mut world, 48, 48);
    let settings = RenderSettings {
        spp: 4,
        gather_rays: 8,
        ..RenderSettings::default()
    };
    // The swap: the rule's type in the schedule (the default filter's value is inserted by
    // prepare_world).
    let mut schedule = render_schedule_with::<R, Filter>(&settings);
    prepare_world(&mut world, settings, OutputPaths::default(), Progress::default());
    run(&mut world, &mut schedule, None)?;
    Ok((
        world.resource::<Film>().clone(),
        world.resource::<RenderStats>().clone(),
    ))
}

fn main() -> Result<(), photonmap::util::error::Error> {
    let (ours, ours_stats) = render::<MeanReflectance>()?;
    let (max, max_stats) = render::<MaxPower>()?;
    let (a, b) = (ours.mean(), max.mean());
    let spread = |s: &RenderStats| {
        s.photon_power
            .iter()
            .find(|p| p.0 == "global")
            .map(|p| p.2.sqrt() / p.1)
    };
    println!("image mean: mean-reflectance rule {a}, max rule {b}");
    println!(
        "global photon power, std/mean: {:?} vs {:?}",
        spread(&ours_stats),
        spread(&max_stats)
    );
    let rel = ((a - b).abs() / b).max_element();
    // Independent photon sets at 200 000 photons, 48x48: the means agree to well within 2%.
    assert!(rel < 0.02, "the means differ by {:.2}%", rel * 100.0);
    Ok(())
}
