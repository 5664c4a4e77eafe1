//! Dispersion and spectral transport ([`photonmap::util::spectral`]): the prism's rainbow against
//! Snell's law per wavelength, white light through a parallel slab, and spectral against
//! RGB transport on a grey scene.

mod common;

use bevy_ecs::prelude::*;
use glam::{DVec3, Vec3};
use photonmap::photon::store::{Caustic, StoredPhotons};
use photonmap::pipeline::driver::{prepare_world, run};
use photonmap::pipeline::schedule::schedule_until;
use photonmap::pipeline::sets::RenderSet;
use photonmap::pipeline::settings::RenderSettings;
use photonmap::render::aov::PathClass;
use photonmap::render::film::OutputPaths;
use photonmap::scene::effects::{EffectName, EffectOverrides};
use photonmap::scenes::prism;
use photonmap::util::report::Progress;
use photonmap::util::spectral::{Wavelength, dispersive_ior};

/// Fraunhofer lines: F (hydrogen, 486.13 nm), d (helium, 587.56 nm), C (hydrogen, 656.27 nm).
const LINES: [(&str, f32); 3] = [("F", 486.13), ("d", 587.56), ("C", 656.27)];
/// Half-width of the band a line's centroid is taken over, nm.
const BAND: f32 = 2.0;

/// Refraction of unit `d` at a surface of unit normal `n` (facing `d`'s origin side) from
/// index `n1` into `n2`; `None` at total internal reflection.
fn refract(d: DVec3, n: DVec3, n1: f64, n2: f64) -> Option<DVec3> {
    let eta = n1 / n2;
    let cos_i = -d.dot(n);
    let k = 1.0 - eta * eta * (1.0 - cos_i * cos_i);
    (k >= 0.0).then(|| eta * d + (eta * cos_i - k.sqrt()) * n)
}

/// Where a ray hits the plane through `p` with normal `n`.
fn hit_plane(o: DVec3, d: DVec3, p: DVec3, n: DVec3) -> DVec3 {
    o + d * ((p - o).dot(n) / d.dot(n))
}

/// The beam's axis through the prism at index `n` by Snell's law, in f64 and independent
/// of the renderer: (exit point, direction out, landing point on the screen).
fn snell_axis(n: f64) -> (DVec3, DVec3, DVec3) {
    let [a, l, r] = prism::corners().map(|(x, z)| DVec3::new(x as f64, 0.0, z as f64));
    let outward = |p: DVec3, q: DVec3| {
        // Face p→q of the triangle (clockwise seen from above): its outward normal.
        let e = q - p;
        DVec3::new(-e.z, 0.0, e.x).normalize()
    };
    let (n_in, n_out) = (outward(l, a), outward(a, r));
    let d0 = prism::beam_direction().as_dvec3();
    let (entry, _) = prism::face_centres();
    let light = entry.as_dvec3() - d0 * prism::LIGHT_DISTANCE as f64;
    let p1 = hit_plane(light, d0, l, n_in);
    let d1 = refract(d0, n_in, 1.0, n).expect("enters");
    let p2 = hit_plane(p1, d1, a, n_out);
    let d2 = refract(d1, -n_out, n, 1.0).expect("leaves");
    let (sc, sn) = prism::screen();
    (p2, d2, hit_plane(p2, d2, sc.as_dvec3(), sn.as_dvec3()))
}

/// The prism scene without its ceiling lamp (only the beam makes caustics).
fn prism_world() -> World {
    let mut world = World::new();
    prism::prism(&mut world);
    for e in labelled(&mut world, "ceiling lamp") {
        world.despawn(e);
    }
    world
}

/// [`prism_world`], photon pass only.
fn prism_photons(overrides: EffectOverrides) -> World {
    let mut world = prism_world();
    world.insert_resource(overrides);
    let settings = RenderSettings {
        global_photons: 0,
        caustic_photons: 500_000,
        ..RenderSettings::default()
    };
    photon_pass(&mut world, settings);
    world
}

/// Runs the schedule on `world` up to its photons' storage.
fn photon_pass(world: &mut World, settings: RenderSettings) {
    run_until(world, settings, RenderSet::Bounce);
}

/// Runs the schedule on `world` up to the set `last`.
fn run_until(world: &mut World, settings: RenderSettings, last: RenderSet) {
    let mut schedule = schedule_until(&settings, last);
    prepare_world(world, settings, OutputPaths::default(), Progress::default());
    run(world, &mut schedule, None).expect("schedule");
}

/// The entities labelled `name`.
fn labelled(world: &mut World, name: &str) -> Vec<Entity> {
    world
        .query::<(Entity, &photonmap::scene::components::Label)>()
        .iter(world)
        .filter(|(_, l)| l.0 == name)
        .map(|(e, _)| e)
        .collect()
}

/// The Cornell box with its glass sphere made of dense flint (F2: dispersion 20 / 36.37).
fn flint_sphere_box() -> World {
    let mut world = World::new();
    photonmap::scenes::cornell_box(&mut world);
    for e in labelled(&mut world, "glass_sphere") {
        world.entity_mut(e).insert(photonmap::media::nested::Interior {
            dispersion: 20.0 / 36.37,
            ..Default::default()
        });
    }
    world
}

/// Per line: the centroid of the caustic photons on the screen whose wavelength lies within
/// [`BAND`] of it, and how many there are; an RGB photon carries every wavelength, so it
/// counts in every band.
fn band_centroids(caustic: &StoredPhotons<Caustic>) -> Vec<(DVec3, usize)> {
    let (sc, sn) = prism::screen();
    LINES
        .iter()
        .map(|&(_, line)| {
            let (mut sum, mut count) = (DVec3::ZERO, 0usize);
            for i in 0..caustic.len() {
                let p = caustic.position[i];
                if (p - sc).dot(sn).abs() > 1e-3 {
                    continue;
                }
                let in_band = match caustic.wavelength(i) {
                    Wavelength::Nm(l) => (l - line).abs() <= BAND,
                    Wavelength::Rgb => true,
                };
                if in_band {
                    sum += p.as_dvec3();
                    count += 1;
                }
            }
            assert!(count > 0, "no caustic photon on the screen near {line} nm");
            (sum / count as f64, count)
        })
        .collect()
}

/// The angle between two unit directions, degrees.
fn angle(a: DVec3, b: DVec3) -> f64 {
    a.normalize()
        .dot(b.normalize())
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees()
}

/// Per line (measured, Snell's) deviations, then the measured and Snell's F–C spread,
/// degrees.
type Deviations = (Vec<(f64, f64)>, f64, f64);

/// The deviation (degrees) of each line measured from the photons, against Snell's law's,
/// and the F–C spread of both.
fn measured_deviations(world: &World) -> Deviations {
    let caustic = world.resource::<StoredPhotons<Caustic>>();
    let d0 = prism::beam_direction().as_dvec3();
    let mut out = Vec::new();
    for ((name, line), c) in LINES.iter().zip(band_centroids(caustic)) {
        let (centroid, count) = c;
        let n = dispersive_ior(prism::N_D, prism::ABBE, *line) as f64;
        let (exit, out_dir, landing) = snell_axis(n);
        let measured = angle(d0, centroid - exit);
        let predicted = angle(d0, out_dir);
        let off = (centroid - landing).length();
        println!(
            "{name} {line} nm: n {n:.5}, {count} photons, deviation {measured:.4}° (Snell {predicted:.4}°), \
             centroid {:.2} mm from Snell's landing point",
            off * 1e3
        );
        out.push((measured, predicted));
    }
    let spread = out[0].0 - out[2].0;
    let predicted = out[0].1 - out[2].1;
    (out, spread, predicted)
}

/// The criteria on measured deviations: every line within 0.1° of Snell's law, red
/// deviated least, the F–C spread within 10% of Snell's (the tolerances are the issue's;
/// the centroids' own noise, ~0.001°, is far below them).
fn snell_check((lines, spread, predicted): &Deviations) -> Result<(), String> {
    for ((m, p), (name, _)) in lines.iter().zip(LINES) {
        if (m - p).abs() >= 0.1 {
            return Err(format!("{name}: deviation {m}° against Snell's {p}°"));
        }
    }
    if !(lines[0].0 > lines[1].0 && lines[1].0 > lines[2].0) {
        return Err(format!("red must deviate least: {lines:?}"));
    }
    if (spread / predicted - 1.0).abs() >= 0.1 {
        return Err(format!("F-C spread {spread}° against {predicted}°"));
    }
    Ok(())
}

/// The rainbow: per Fraunhofer line, the centroid of the caustic photons of that wavelength
/// on the screen is where Snell's law sends the beam's axis at that wavelength's index
/// (within 0.1°), red deviated least, and the F–C spread is Snell's within 10%. A photon
/// pass without dispersion fails it (its photons carry no wavelength).
#[test]
fn rainbow_angles_follow_snell_per_wavelength() {
    let world = prism_photons(EffectOverrides::default());
    let measured = measured_deviations(&world);
    println!("F-C spread {:.4}° (Snell {:.4}°)", measured.1, measured.2);
    snell_check(&measured).unwrap();
    // Snell's spread is the textbook one for this glass at minimum deviation,
    // dδ/dn = 2 sin(A/2) / cos θ_i times n_F − n_C = (n_d − 1)/V_d (checks the f64 tracer).
    let theta_i = (prism::N_D as f64 * 0.5).asin();
    let textbook = (1.0 / theta_i.cos() * (prism::N_D as f64 - 1.0) / prism::ABBE as f64).to_degrees();
    assert!(
        (measured.2 / textbook - 1.0).abs() < 0.03,
        "{} vs {textbook}",
        measured.2
    );

    // Without dispersion every band's photons are all of them, landing where n_d sends
    // them: the F and C lines are 1.2° and 0.5° off, and the check fails.
    let rgb = prism_photons(EffectOverrides {
        disable: vec![EffectName::Dispersion],
        ..Default::default()
    });
    let err = snell_check(&measured_deviations(&rgb)).expect_err("a render without dispersion must fail");
    println!("without dispersion: {err}");
}

/// Channel means of `film`'s pixels.
fn channel_means(film: &photonmap::render::film::Film) -> DVec3 {
    film.pixels.iter().map(|p| p.as_dvec3()).sum::<DVec3>() / film.pixels.len() as f64
}

/// White light through a dispersive slab with parallel faces stays white: every wavelength
/// leaves parallel to how it arrived, so the floor under a thick BK7 slab, lit by a white
/// point light through it and seen through it, has equal channels within 2% (the index's
/// spread changes the slab's Fresnel transmittance by 0.4% from blue to red).
#[test]
fn white_light_through_a_parallel_slab_stays_white() {
    use photonmap::lights::light::Light;
    use photonmap::media::nested::Interior;
    use photonmap::scene::components::{Camera, Material, SurfaceBundle};
    let mut world = World::new();
    world.spawn(SurfaceBundle::new(
        "floor",
        common::square(1.0, 0.0, true),
        Material::Diffuse {
            albedo: photonmap::Spectrum::splat(0.7),
        },
    ));
    world.spawn((
        SurfaceBundle::new(
            "slab",
            photonmap::scenes::cuboid(
                glam::Vec3::new(-0.3, 0.3, -0.3),
                glam::Vec3::new(0.3, 0.34, 0.3),
                false,
            ),
            Material::Glass {
                ior: 1.5168,
                absorption: photonmap::Spectrum::ZERO,
            },
        ),
        Interior {
            dispersion: 20.0 / 64.17,
            ..Default::default()
        },
    ));
    world.spawn(Light::Point {
        position: glam::Vec3::new(0.0, 1.0, 0.0),
        intensity: photonmap::Spectrum::splat(1.0),
    });
    world.spawn(Camera::look_at(
        glam::Vec3::new(0.0, 0.8, 0.001),
        glam::Vec3::ZERO,
        0.25,
        32,
        32,
    ));
    let settings = RenderSettings {
        global_photons: 50_000,
        caustic_photons: 400_000,
        spp: 16,
        gather_rays: 4,
        ..RenderSettings::default()
    };
    let film = common::render(&mut world, settings);
    let effects = world.resource::<photonmap::scene::effects::Effects>();
    assert!(effects.dispersion.on, "{:?}", effects.dispersion);
    let m = channel_means(&film);
    let grey = (m.x + m.y + m.z) / 3.0;
    println!("floor through the slab: {m} (channels / mean {})", m / grey);
    assert!(grey > 0.0);
    assert!((m / grey - DVec3::ONE).abs().max_element() < 0.02, "{m}");
}

/// Mean over seeds of per-seed colours, and the variance of that mean.
fn seed_stats(v: &[DVec3]) -> (DVec3, DVec3) {
    let n = v.len() as f64;
    let mean = v.iter().copied().sum::<DVec3>() / n;
    let var = v.iter().map(|x| (*x - mean) * (*x - mean)).sum::<DVec3>() / (n - 1.0);
    (mean, var / n)
}

/// Asserts that two seed means agree per channel within 3σ of their difference.
fn assert_within_noise(what: &str, (mr, vr): (DVec3, DVec3), (ms, vs): (DVec3, DVec3)) {
    let sigma = (vr + vs).map(f64::sqrt);
    println!("{what}: RGB {mr}, spectral {ms}, σ {sigma}");
    for c in 0..3 {
        assert!(
            (ms[c] - mr[c]).abs() <= 3.0 * sigma[c],
            "{what} channel {c}: spectral {} against RGB {} (σ {})",
            ms[c],
            mr[c],
            sigma[c]
        );
    }
}

/// A spectral render of a grey scene under a white light matches the RGB render within
/// noise: upsampled grey is flat and D65 is the film's white, so only the noise differs.
/// Four seeds each; the bound is 3σ of the difference of the two means from the seeds'
/// spread. The spectral image is grey too (its channels equal within the same noise).
/// Compared: the light the surfaces reflect (the lamp seen directly is left out: its few
/// pixels' single-wavelength samples are the spectral render's largest noise, and no
/// transport is tested there).
#[test]
fn grey_scene_spectral_matches_rgb_within_noise() {
    let classes = [PathClass::Direct, PathClass::Caustic, PathClass::Indirect];
    let run = |spectral: bool| {
        let v: Vec<DVec3> = [1u64, 2, 3, 4]
            .iter()
            .map(|&s| white_lit_box(true, spectral, s, &classes))
            .collect();
        seed_stats(&v)
    };
    let (rgb, spectral) = (run(false), run(true));
    assert_within_noise("grey box", rgb, spectral);
    let (ms, vs) = spectral;
    let g = (ms.x + ms.y + ms.z) / 3.0;
    assert!(
        (ms - DVec3::splat(g)).abs().max_element() <= 3.0 * vs.max_element().sqrt() + 1e-3 * g,
        "{ms}"
    );
}

/// Where world point `p` appears in `camera`'s image, pixels.
fn project(camera: &photonmap::scene::components::Camera, p: DVec3) -> (f64, f64) {
    let local = camera
        .world_from_camera
        .inverse()
        .transform_point3(p.as_vec3())
        .as_dvec3();
    let photonmap::scene::components::Projection::Perspective { yfov } = camera.projection else {
        panic!("the prism's camera is a pinhole");
    };
    let tan_half = (0.5 * yfov as f64).tan();
    let aspect = camera.width as f64 / camera.height as f64;
    let (u, v) = (
        local.x / -local.z / (tan_half * aspect),
        local.y / -local.z / tan_half,
    );
    (
        (u + 1.0) / 2.0 * camera.width as f64,
        (1.0 - v) / 2.0 * camera.height as f64,
    )
}

/// The shipped prism scene rendered small: on the film, the centroid of the red that
/// exceeds the other channels is nearer C's landing point than F's, and that of the blue
/// nearer F's (the film's conversion puts the colours where their wavelengths land).
#[test]
fn rainbow_colours_on_the_film() {
    let mut world = World::new();
    prism::prism(&mut world);
    common::set_resolution(&mut world, 96, 96);
    let camera = *world
        .query::<&photonmap::scene::components::Camera>()
        .iter(&world)
        .next()
        .expect("camera");
    let settings = RenderSettings {
        global_photons: 20_000,
        caustic_photons: 200_000,
        k_caustic: 80,
        max_radius: 0.02,
        spp: 4,
        gather_rays: 4,
        ..RenderSettings::default()
    };
    let film = common::render(&mut world, settings);
    let centroid = |excess: fn(Vec3) -> f32| {
        let (mut sum, mut w) = ((0.0, 0.0), 0.0);
        for (i, p) in film.pixels.iter().enumerate() {
            let e = excess(*p).max(0.0) as f64;
            let (x, y) = ((i % 96) as f64 + 0.5, (i / 96) as f64 + 0.5);
            sum = (sum.0 + e * x, sum.1 + e * y);
            w += e;
        }
        (sum.0 / w, sum.1 / w)
    };
    let red = centroid(|p| p.x - p.y.max(p.z));
    let blue = centroid(|p| p.z - p.x.max(p.y));
    let line = |l: f32| {
        project(
            &camera,
            snell_axis(dispersive_ior(prism::N_D, prism::ABBE, l) as f64).2,
        )
    };
    let (c, f) = (line(656.27), line(486.13));
    let dist = |a: (f64, f64), b: (f64, f64)| ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt();
    println!("film: red at {red:.1?} (C lands at {c:.1?}), blue at {blue:.1?} (F at {f:.1?})");
    assert!(
        dist(red, c) < dist(red, f),
        "red {red:?} is nearer F {f:?} than C {c:?}"
    );
    assert!(
        dist(blue, f) < dist(blue, c),
        "blue {blue:?} is nearer C {c:?} than F {f:?}"
    );
}

/// [`flint_sphere_box`], photon mapping against the oracle (both take one wavelength per path at the sphere):
/// image and every 8 x 8 block within 3σ in luminance, the image per channel too
/// ([`common::agrees_per_channel`]). The caustic under the
/// sphere and the sphere itself are where the spectral paths are.
#[test]
fn a_dispersive_sphere_in_the_cornell_box_agrees_with_the_oracle() {
    // 64 samples a pixel: the lamp seen through the sphere is a highlight of a tenth of a
    // pixel at 32 x 32, which 16 samples miss often enough to fail any block test.
    let settings = RenderSettings {
        global_photons: 100_000,
        caustic_photons: 200_000,
        spp: 64,
        gather_rays: 8,
        ..RenderSettings::default()
    };
    common::agrees_per_channel("dispersive sphere", flint_sphere_box, settings, 1024);
}

/// Scenes without a dispersive material run no spectral code: the effect is off and says
/// why, and no stored photon carries a wavelength (their maps keep no wavelength column).
#[test]
fn rgb_scenes_run_no_spectral_code() {
    use photonmap::photon::store::Global;
    let mut world = World::new();
    photonmap::scenes::cornell_box(&mut world);
    let settings = RenderSettings {
        global_photons: 20_000,
        caustic_photons: 20_000,
        ..RenderSettings::default()
    };
    photon_pass(&mut world, settings);
    let effects = world.resource::<photonmap::scene::effects::Effects>();
    assert!(!effects.dispersion.on);
    assert!(
        effects.dispersion.reason.contains("no dispersive material"),
        "{:?}",
        effects.dispersion
    );
    assert!(world.resource::<StoredPhotons<Global>>().lambda.is_empty());
    assert!(world.resource::<StoredPhotons<Caustic>>().lambda.is_empty());
    // The prism's photons do carry wavelengths (the same check can fail).
    let prism = prism_photons(EffectOverrides::default());
    assert!(!prism.resource::<StoredPhotons<Caustic>>().lambda.is_empty());
}

/// Photons that scatter in a medium keep their wavelength into the volume map: in fog
/// with a dense-flint sphere, the map's photons carry the same film RGB as the stored
/// photons it was built from (within the 1/256 encoding's dithering), and some are spectral.
#[test]
fn volume_photons_keep_their_wavelength_in_the_map() {
    use photonmap::media::medium::Medium;
    use photonmap::photon::kdtree::PhotonMap;
    use photonmap::photon::store::{Volume, flags};
    let mut world = flint_sphere_box();
    world.insert_resource(Medium {
        sigma_a: photonmap::Spectrum::splat(0.1),
        sigma_s: photonmap::Spectrum::splat(0.5),
        g: 0.0,
    });
    let settings = RenderSettings {
        global_photons: 50_000,
        caustic_photons: 50_000,
        ..RenderSettings::default()
    };
    run_until(&mut world, settings, RenderSet::BuildMaps);
    let stored = world.resource::<StoredPhotons<Volume>>();
    let expected: DVec3 = (0..stored.len())
        .map(|i| match stored.wavelength(i) {
            Wavelength::Nm(l) => (photonmap::util::spectral::film_rgb(l) * stored.power[i].x).as_dvec3(),
            Wavelength::Rgb => stored.power[i].as_dvec3(),
        })
        .sum();
    let map = world.resource::<PhotonMap<Volume>>();
    let got: DVec3 = (0..map.len() as u32).map(|i| map.power(i).as_dvec3()).sum();
    let spectral = (0..map.len() as u32)
        .filter(|&i| map.photon_flags(i) & flags::SPECTRAL != 0)
        .count();
    println!(
        "volume map: {got} against stored {expected}, {spectral} of {} spectral",
        map.len()
    );
    assert!(spectral > 100, "{spectral}");
    assert!(
        ((got - expected).abs() / expected.abs()).max_element() < 0.01,
        "{got} vs {expected}"
    );
}

/// A global map holding single-wavelength photons is read photon by photon (each reflected
/// at its wavelength by the gather hit): no irradiance is cached from it, and the report
/// says so; an RGB scene keeps its cache.
#[test]
fn no_irradiance_is_cached_from_single_wavelength_photons() {
    use photonmap::photon::kdtree::PhotonMap;
    use photonmap::photon::store::Irradiance;
    let maps = |build: fn(&mut World)| {
        let mut world = World::new();
        build(&mut world);
        let settings = RenderSettings {
            global_photons: 20_000,
            caustic_photons: 20_000,
            ..RenderSettings::default()
        };
        run_until(&mut world, settings, RenderSet::BuildMaps);
        world
    };
    let prism = maps(prism::prism);
    assert!(
        prism
            .resource::<PhotonMap<photonmap::photon::store::Global>>()
            .has_spectral()
    );
    assert!(
        prism
            .get_resource::<PhotonMap<Irradiance>>()
            .is_none_or(|m| m.is_empty())
    );
    let stats = prism.resource::<photonmap::util::report::RenderStats>();
    assert!(
        stats
            .effects
            .iter()
            .any(|(n, r)| n == "irradiance cache" && r.starts_with("off")),
        "{:?}",
        stats.effects
    );
    let rgb = maps(photonmap::scenes::cornell_box);
    assert!(!rgb.resource::<PhotonMap<Irradiance>>().is_empty());
}

/// Per-channel means of the `classes` layers of the Cornell box (its walls red and green,
/// or grey with `grey_walls`) under a white light, spectral everywhere or not, `seed`.
fn white_lit_box(grey_walls: bool, spectral_everywhere: bool, seed: u64, classes: &[PathClass]) -> DVec3 {
    use photonmap::scene::components::{Emissive, Material};
    let mut world = World::new();
    photonmap::scenes::cornell_box(&mut world);
    let grey =
        |c: photonmap::Spectrum| photonmap::Spectrum::splat(c.dot(glam::Vec3::new(0.2126, 0.7152, 0.0722)));
    if grey_walls {
        for mut m in world.query::<&mut Material>().iter_mut(&mut world) {
            if let Material::Diffuse { albedo } = *m {
                *m = Material::Diffuse { albedo: grey(albedo) };
            }
        }
    }
    for mut e in world.query::<&mut Emissive>().iter_mut(&mut world) {
        e.radiance = grey(e.radiance);
    }
    common::set_resolution(&mut world, 32, 32);
    let settings = RenderSettings {
        global_photons: 40_000,
        caustic_photons: 100_000,
        spp: 16,
        gather_rays: 4,
        seed,
        spectral_everywhere,
        ..RenderSettings::default()
    };
    common::render(&mut world, settings);
    let a = world.resource::<photonmap::render::aov::Aovs>();
    classes.iter().map(|c| channel_means(&a.class(*c))).sum()
}

/// Under a white light, light reflected once by a coloured surface is exact in expectation
/// under the linear upsampling (∫ c D s_ρ dλ = ρ), so the coloured box's direct and caustic
/// layers rendered spectral everywhere match RGB per channel within 3σ of four seeds; the
/// caustic photons apply the floor's reflectance at their own wavelengths. Indirect light,
/// reflected twice or more, differs by the spectra's products (printed, not asserted).
#[test]
fn once_reflected_light_is_the_same_spectral_or_rgb_per_channel() {
    let run = |spectral: bool, classes: &[PathClass]| {
        let v: Vec<DVec3> = [1u64, 2, 3, 4]
            .iter()
            .map(|&s| white_lit_box(false, spectral, s, classes))
            .collect();
        seed_stats(&v)
    };
    for class in [PathClass::Direct, PathClass::Caustic] {
        assert_within_noise(&format!("{class:?}"), run(false, &[class]), run(true, &[class]));
    }
    let (mr, ms) = (
        white_lit_box(false, false, 1, &[PathClass::Indirect]),
        white_lit_box(false, true, 1, &[PathClass::Indirect]),
    );
    println!("indirect: RGB {mr}, spectral {ms} (ratio {})", ms / mr);
}

/// The deviation (degrees) of the caustic on the screen in a monochromatic render of the
/// lamp-less prism at `lambda` (`--wavelength`): the centroid, weighted by the caustic
/// layer's luminance, of the screen points the pixels see, measured from where Snell's law
/// has that wavelength leave the prism.
fn rendered_deviation(lambda: f32, overrides: EffectOverrides) -> f64 {
    let mut world = prism_world();
    world.insert_resource(overrides);
    common::set_resolution(&mut world, 128, 128);
    let camera = *world
        .query::<&photonmap::scene::components::Camera>()
        .iter(&world)
        .next()
        .expect("camera");
    let settings = RenderSettings {
        global_photons: 0,
        caustic_photons: 200_000,
        k_caustic: 80,
        max_radius: 0.02,
        spp: 4,
        gather_rays: 0,
        wavelengths: photonmap::util::spectral::WavelengthSampling::Fixed(lambda),
        ..RenderSettings::default()
    };
    common::render(&mut world, settings);
    let caustic = world
        .resource::<photonmap::render::aov::Aovs>()
        .class(PathClass::Caustic);
    let (sc, sn) = prism::screen();
    let (mut sum, mut weight) = (DVec3::ZERO, 0.0);
    for (i, p) in caustic.pixels.iter().enumerate() {
        let (x, y) = ((i % 128) as f32 + 0.5, (i / 128) as f32 + 0.5);
        let (o, d) = camera.ray(x, y);
        let at = hit_plane(o.as_dvec3(), d.as_dvec3(), sc.as_dvec3(), sn.as_dvec3());
        let w = common::luminance(p.as_dvec3()).max(0.0);
        sum += at * w;
        weight += w;
    }
    assert!(weight > 0.0, "no caustic at {lambda} nm");
    let n = dispersive_ior(prism::N_D, prism::ABBE, lambda) as f64;
    let (exit, _, _) = snell_axis(n);
    angle(prism::beam_direction().as_dvec3(), sum / weight - exit)
}

/// Monochromatic renders (the alternative to narrow bands): at each Fraunhofer line
/// the rendered caustic's centroid on the screen deviates as Snell's law says within 0.1°,
/// and the F–C spread is Snell's within 10%; without dispersion the three renders coincide
/// and the check fails.
#[test]
fn monochromatic_renders_put_each_line_where_snell_sends_it() {
    let d0 = prism::beam_direction().as_dvec3();
    let deviations = |overrides: fn() -> EffectOverrides| -> Deviations {
        let lines: Vec<(f64, f64)> = LINES
            .iter()
            .map(|&(name, l)| {
                let measured = rendered_deviation(l, overrides());
                let predicted = angle(
                    d0,
                    snell_axis(dispersive_ior(prism::N_D, prism::ABBE, l) as f64).1,
                );
                println!("{name} {l} nm: rendered deviation {measured:.4}°, Snell {predicted:.4}°");
                (measured, predicted)
            })
            .collect();
        let (spread, predicted) = (lines[0].0 - lines[2].0, lines[0].1 - lines[2].1);
        (lines, spread, predicted)
    };
    let dispersive = deviations(EffectOverrides::default);
    println!(
        "rendered F-C spread {:.4}° (Snell {:.4}°)",
        dispersive.1, dispersive.2
    );
    snell_check(&dispersive).unwrap();
    let rgb = deviations(|| EffectOverrides {
        disable: vec![EffectName::Dispersion],
        ..Default::default()
    });
    let err = snell_check(&rgb).expect_err("a render without dispersion must fail");
    println!("without dispersion: {err}");
}
