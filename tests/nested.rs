//! Nested dielectrics and media inside closed meshes ([`photonmap::media::nested`]) against closed
//! forms and the oracle, and the project's two scenes built on them (`water`, `cognac`).

mod common;
#[path = "common/gltf.rs"]
mod gltf_writer;

use bevy_ecs::prelude::*;
use glam::Vec3;
use photonmap::Spectrum;
use photonmap::materials::optics::fresnel_dielectric;
use photonmap::pipeline::settings::RenderSettings;
use photonmap::scene::components::{Camera, Emissive, Interior, Material, SurfaceBundle, TriangleMesh};
use photonmap::scenes::{cuboid, quad};

const N_GLASS: f32 = 1.5;
const N_WATER: f32 = 1.33;
/// The glass plate's bottom (the water's depth over the floor) and top, m.
const PLATE: (f32, f32) = (0.2, 0.23);
/// How far the water reaches up into the plate, m (the plate's priority owns it).
const OVERLAP: f32 = 0.005;

/// A black floor at y = 0 emitting `le` upwards.
fn emitting_floor(world: &mut World, le: f32) {
    world.spawn((
        SurfaceBundle::new(
            "floor",
            common::square(0.9, 0.0, true),
            Material::Diffuse {
                albedo: Spectrum::ZERO,
            },
        ),
        Emissive {
            radiance: Spectrum::splat(le),
            two_sided: false,
        },
    ));
}

fn glass(ior: f32, absorption: Spectrum) -> Material {
    Material::Glass { ior, absorption }
}

/// A liquid (index `n`, absorption `sigma`, 1/m) from under the floor into a glass plate
/// lying on it, the plate at priority 1.
fn liquid_under_plate(world: &mut World, n: f32, sigma: Spectrum) {
    world.spawn(SurfaceBundle::new(
        "liquid",
        cuboid(
            Vec3::new(-1.0, -0.05, -1.0),
            Vec3::new(1.0, PLATE.0 + OVERLAP, 1.0),
            false,
        ),
        glass(n, sigma),
    ));
    world.spawn((
        SurfaceBundle::new(
            "plate",
            cuboid(
                Vec3::new(-1.0, PLATE.0, -1.0),
                Vec3::new(1.0, PLATE.1, 1.0),
                false,
            ),
            glass(N_GLASS, Spectrum::ZERO),
        ),
        Interior {
            priority: 1,
            ..Default::default()
        },
    ));
}

/// Water (absorption `sigma`, 1/m) under the glass plate: [`liquid_under_plate`].
fn water_under_glass(world: &mut World, sigma: Spectrum) {
    liquid_under_plate(world, N_WATER, sigma);
}

/// An 8 x 8 camera looking down at the floor's centre from 39° off the vertical.
fn camera() -> Camera {
    Camera::look_at(Vec3::new(0.2, 1.5, 1.2), Vec3::ZERO, 0.3, 8, 8)
}

/// The closed form for the pixel looking along `d` (unit, downwards): the two interfaces'
/// Fresnel transmittance with their interreflections, T = (1 − R₁)(1 − R₂)/(1 − R₁R₂), the
/// radiance factor 1/n_water² (the glass's n² cancels on the way in and out), and
/// Beer-Lambert over the slanted path through `depth` m of water.
fn expected(d: Vec3, le: f32, sigma: Spectrum, depth: f32) -> Spectrum {
    let cos_air = -d.y;
    let sin_air = (1.0 - cos_air * cos_air).sqrt();
    let cos_glass = (1.0 - (sin_air / N_GLASS).powi(2)).sqrt();
    let cos_water = (1.0 - (sin_air / N_WATER).powi(2)).sqrt();
    let r1 = fresnel_dielectric(cos_air, N_GLASS);
    let r2 = fresnel_dielectric(cos_glass, N_WATER / N_GLASS);
    let t = (1.0 - r1) * (1.0 - r2) / (1.0 - r1 * r2);
    (-sigma * depth / cos_water).map(f32::exp) * t * le / (N_WATER * N_WATER)
}

/// Renders `world` with the photon mapper (few photons: the floor is black, the image is
/// the emission the camera paths see) and the oracle; returns both films' pixels.
fn photon_and_oracle(world: &mut World, oracle_spp: u32) -> (Vec<Spectrum>, Vec<Spectrum>) {
    let settings = RenderSettings {
        global_photons: 1000,
        caustic_photons: 1000,
        spp: 16,
        ..RenderSettings::default()
    };
    let photon = common::render(world, settings).pixels.clone();
    let (oracle, _) = common::path_trace(world, oracle_spp, 7);
    (photon, oracle.pixels)
}

/// Checks both renders pixel by pixel (photon mapper, whose camera paths split both
/// Fresnel branches at the first two glass hits: pixel jitter is its only noise, 1e-4)
/// and on the mean (the oracle samples one branch: its relative standard error over the
/// 64 pixels' 4096 samples is about 0.3% for the 5% of paths reflected).
fn check(photon: &[Spectrum], oracle: &[Spectrum], want: impl Fn(Vec3) -> Spectrum, tol_pixel: f32) {
    let cam = camera();
    let (mut sum_o, mut sum_w) = (glam::DVec3::ZERO, glam::DVec3::ZERO);
    for y in 0..8 {
        for x in 0..8 {
            let (_, d) = cam.ray(x as f32 + 0.5, y as f32 + 0.5);
            let w = want(d);
            let got = photon[(y * 8 + x) as usize];
            let ratio = got / w;
            assert!(
                (ratio - Spectrum::ONE).abs().max_element() < tol_pixel,
                "pixel ({x}, {y}): {got} vs closed form {w} (ratio {ratio})"
            );
            sum_o += oracle[(y * 8 + x) as usize].as_dvec3();
            sum_w += w.as_dvec3();
        }
    }
    let ratio = sum_o / sum_w;
    eprintln!("oracle / closed form, image mean: {ratio:.4}");
    assert!(
        (ratio - glam::DVec3::ONE).abs().max_element() < 0.01,
        "the oracle's mean is {ratio} times the closed form's"
    );
}

#[test]
fn radiance_factor_at_a_glass_water_interface() {
    // An emissive black floor immersed in water under a flat glass plate, seen from the air:
    // L = T L_e / 1.33², T the two interfaces' transmittance. The water reaches 5 mm into
    // the plate: the plate's priority makes that a false hit, so the glass-water interface
    // is at the plate's bottom (η = 1.33/1.5 there; air-water would be 1.33).
    let le = 3.0;
    let mut world = World::new();
    emitting_floor(&mut world, le);
    water_under_glass(&mut world, Spectrum::ZERO);
    world.spawn(camera());
    let (photon, oracle) = photon_and_oracle(&mut world, 64);
    check(
        &photon,
        &oracle,
        |d| expected(d, le, Spectrum::ZERO, PLATE.0),
        1e-3,
    );
}

#[test]
fn beer_lambert_through_a_liquid_column_under_its_glass() {
    // The same with absorbing water (σ = 2, 5, 0 per m): e^(−σ h / cos θ_w) over the water's
    // depth h = 0.2 m under the plate, not over the 0.205 m of its mesh (the 5 mm inside the
    // plate is the plate's, clear): the overlap would cost 1% and 2.9% in the first two
    // channels.
    let (le, sigma) = (3.0, Spectrum::new(2.0, 5.0, 0.0));
    let mut world = World::new();
    emitting_floor(&mut world, le);
    water_under_glass(&mut world, sigma);
    world.spawn(camera());
    let (photon, oracle) = photon_and_oracle(&mut world, 64);
    check(&photon, &oracle, |d| expected(d, le, sigma, PLATE.0), 2e-3);
}

#[test]
fn a_camera_under_water_sees_through_the_water_it_is_in() {
    // The camera 0.15 m above an emitting floor, inside absorbing water (σ = 2, 5, 0 /m)
    // whose top is 0.3 m up: no interface between them, so L = L_e e^(−σ d) with d the
    // slanted distance to the floor (no 1/n²: both ends are in water). A camera taken to
    // be in the air would see L_e, unattenuated.
    let (le, sigma) = (3.0f32, Spectrum::new(2.0, 5.0, 0.0));
    let mut world = World::new();
    emitting_floor(&mut world, le);
    world.spawn(SurfaceBundle::new(
        "water",
        cuboid(Vec3::new(-1.0, -0.05, -1.0), Vec3::new(1.0, 0.3, 1.0), false),
        glass(N_WATER, sigma),
    ));
    let cam = Camera::look_at(Vec3::new(0.02, 0.15, 0.1), Vec3::ZERO, 0.3, 8, 8);
    world.spawn(cam);
    let (photon, oracle) = photon_and_oracle(&mut world, 16);
    for y in 0..8 {
        for x in 0..8 {
            let (o, d) = cam.ray(x as f32 + 0.5, y as f32 + 0.5);
            let want = (-sigma * (o.y / -d.y)).map(f32::exp) * le;
            for (what, got) in [
                ("photon mapper", photon[y * 8 + x]),
                ("oracle", oracle[y * 8 + x]),
            ] {
                assert!(
                    ((got / want) - Spectrum::ONE).abs().max_element() < 2e-3,
                    "{what}, pixel ({x}, {y}): {got} vs L_e e^(−σ d) = {want}"
                );
            }
        }
    }
}

/// A floor of emitting stripes (0.05 m wide, radiance 1 and 4) under `solids`, seen at an
/// angle: what refraction shifts and Fresnel dims shows in the image.
fn striped(solids: impl FnOnce(&mut World)) -> Vec<Spectrum> {
    let mut world = World::new();
    for i in 0..36 {
        let x0 = -0.9 + 0.05 * i as f32;
        world.spawn((
            SurfaceBundle::new(
                "stripe",
                quad([
                    Vec3::new(x0, 0.0, 0.9),
                    Vec3::new(x0 + 0.05, 0.0, 0.9),
                    Vec3::new(x0 + 0.05, 0.0, -0.9),
                    Vec3::new(x0, 0.0, -0.9),
                ]),
                Material::Diffuse {
                    albedo: Spectrum::ZERO,
                },
            ),
            Emissive {
                radiance: Spectrum::splat(if i % 2 == 0 { 1.0 } else { 4.0 }),
                two_sided: false,
            },
        ));
    }
    solids(&mut world);
    world.spawn(Camera::look_at(Vec3::new(0.6, 0.8, 0.5), Vec3::ZERO, 0.4, 24, 24));
    let settings = RenderSettings {
        global_photons: 1000,
        caustic_photons: 1000,
        spp: 16,
        ..RenderSettings::default()
    };
    common::render(&mut world, settings).pixels.clone()
}

#[test]
fn a_glass_liquid_interface_of_equal_indices_is_invisible() {
    // A glass plate (1.5) on a liquid of the same index reaching into it, against one
    // block of that index: the same image (the liquid's top inside the plate is a false
    // hit; at the plate's bottom η = 1 refracts straight and reflects nothing). A stack
    // that forgot the liquid would see glass-air there (η = 1/1.5: refraction and total
    // internal reflection), one that ignored priorities a second interface 5 mm higher.
    let nested = striped(|w| liquid_under_plate(w, N_GLASS, Spectrum::ZERO));
    let alone = striped(|w| {
        w.spawn(SurfaceBundle::new(
            "block",
            cuboid(Vec3::new(-1.0, -0.05, -1.0), Vec3::new(1.0, PLATE.1, 1.0), false),
            glass(N_GLASS, Spectrum::ZERO),
        ));
    });
    // Without the glass-liquid interface the camera paths split the same branches; the
    // nested render's extra (η = 1) hit moves one split later, so paths past the third
    // interface sample differently: noise of the 4% reflected at the top, bounded 1%.
    let (mut worst, mut sum) = (0.0f32, 0.0f64);
    for (a, b) in nested.iter().zip(&alone) {
        let d = ((*a - *b).abs() / b.max(Spectrum::splat(1e-3))).max_element();
        worst = worst.max(d);
        sum += d as f64;
    }
    eprintln!(
        "equal indices: worst pixel {worst:.2e}, mean {:.2e}",
        sum / nested.len() as f64
    );
    assert!(
        worst < 0.01,
        "the nested image differs by up to {worst} from the block alone"
    );
}

/// Every edge of `meshes` (welded by position) shared by exactly two triangles in opposite
/// directions, and the enclosed volume positive (faces outward): a closed solid.
fn assert_closed_outward(what: &str, meshes: &[&TriangleMesh]) -> f64 {
    use std::collections::HashMap;
    let key = |p: Vec3| p.to_array().map(f32::to_bits);
    let mut edges: HashMap<([u32; 3], [u32; 3]), i32> = HashMap::new();
    let mut volume = 0.0f64;
    for m in meshes {
        for t in &m.indices {
            let p = t.map(|i| m.positions[i as usize]);
            volume += p[0].as_dvec3().dot(p[1].as_dvec3().cross(p[2].as_dvec3())) / 6.0;
            for k in 0..3 {
                let (a, b) = (key(p[k]), key(p[(k + 1) % 3]));
                if a == b {
                    continue;
                }
                *edges.entry((a.min(b), a.max(b))).or_default() += if a < b { 1 } else { -1 };
            }
        }
    }
    let open = edges.values().filter(|&&v| v != 0).count();
    assert_eq!(open, 0, "{what}: {open} edges not matched by an opposite edge");
    assert!(volume > 0.0, "{what}: volume {volume} (faces inward?)");
    volume
}

/// The meshes of `world` labelled `labels`.
fn meshes<'a>(world: &'a mut World, labels: &[&str]) -> Vec<&'a TriangleMesh> {
    let mut q = world.query::<(&photonmap::scene::components::Label, &TriangleMesh)>();
    q.iter(world)
        .filter(|(l, _)| labels.contains(&l.0.as_str()))
        .map(|(_, m)| m)
        .collect()
}

#[test]
fn the_water_and_cognac_volumes_are_closed_solids_of_the_stated_size() {
    let mut world = World::new();
    photonmap::scenes::water::water(&mut world);
    let top = meshes(&mut world, &["water_surface"])[0].indices.len();
    assert_eq!(top, 20_000, "the water's displaced top");
    let v = assert_closed_outward("water", &meshes(&mut world, &["water_surface", "water_sides"]));
    // 0.564 x 0.5632 m at a mean depth of 0.164 m (the waves average out to within 1%).
    assert!(
        (v / (0.564 * 0.5632 * 0.164) - 1.0).abs() < 0.01,
        "water volume {v}"
    );
    let mut world = World::new();
    photonmap::scenes::cognac::cognac(&mut world);
    let glass = meshes(&mut world, &["glass"])[0].indices.len();
    assert!(
        (11_000..13_000).contains(&glass),
        "the glass has {glass} triangles"
    );
    let g = assert_closed_outward("glass", &meshes(&mut world, &["glass"]));
    let l = assert_closed_outward("cognac", &meshes(&mut world, &["cognac"]));
    // Estimates from the profile: the glass's 12 mm base under a 37 mm radius (52 cm³)
    // and its 2.5 mm wall over 88 mm at a mean radius of 42 mm (58 cm³); 38 mm of cognac in
    // a bowl of inner radius 34 to 41 mm (π r² h with r̄ = 39.7 mm: 188 cm³), within 10%
    // (the fillets and the bulge's curvature).
    eprintln!("glass {:.1} cm³, cognac {:.1} cm³", g * 1e6, l * 1e6);
    assert!((g / 110e-6 - 1.0).abs() < 0.1, "glass volume {g}");
    assert!((l / 188e-6 - 1.0).abs() < 0.1, "cognac volume {l}");
}

/// A surface's label, triangles, material, interior and emission.
type SurfaceSummary = (String, usize, Material, Option<Interior>, Option<Spectrum>);

/// Each surface's [`SurfaceSummary`], sorted by label.
fn surfaces(w: &mut World) -> Vec<SurfaceSummary> {
    let mut q = w.query::<(
        &photonmap::scene::components::Label,
        &TriangleMesh,
        &Material,
        Option<&Interior>,
        Option<&Emissive>,
    )>();
    let mut v: Vec<_> = q
        .iter(w)
        .map(|(l, m, mat, i, e)| {
            (
                l.0.clone(),
                m.indices.len(),
                *mat,
                i.copied(),
                e.map(|e| e.radiance),
            )
        })
        .collect();
    v.sort_by(|a, b| (&a.0, a.1).cmp(&(&b.0, b.1)));
    v
}

#[test]
fn the_shipped_scene_files_are_their_builders_exported() {
    // `photonmap export --scene NAME` wrote scenes/NAME.gltf and .bin; a builder changed
    // without re-exporting fails here.
    let dir = std::env::temp_dir().join(format!("photonmap-export-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for name in ["water", "cognac", "prism", "fog-sphere", "marble", "sky-glass"] {
        let entry = photonmap::scenes::find(name).unwrap();
        let mut world = World::new();
        (entry.build.unwrap())(&mut world);
        let out = dir.join(format!("{name}.gltf"));
        photonmap::scene::export::write_gltf(&mut world, &out, &entry.defaults).unwrap();
        let shipped = entry.path().unwrap();
        let sky = world
            .get_resource::<photonmap::lights::environment::Environment>()
            .map(|e| e.0.clone());
        let files: &[&str] = if sky.is_some() {
            &["gltf", "bin", "-sky.exr"]
        } else {
            &["gltf", "bin"]
        };
        for ext in files {
            let with = |p: &std::path::Path| match ext.strip_prefix('-') {
                Some(suffix) => p.with_file_name(format!("{name}-{suffix}")),
                None => p.with_extension(ext),
            };
            let a = std::fs::read(with(&out)).unwrap();
            let b = std::fs::read(with(&shipped)).unwrap();
            assert!(
                a == b,
                "scenes/{name}{}{ext} is not what its builder exports: run photonmap export --scene {name} -o scenes/{name}.gltf",
                if ext.starts_with('-') { "" } else { "." }
            );
        }
        // And the file loads back to the builder's triangles, materials, interiors
        // (floats through JSON and exp/ln: to 1e-5) and sky (bit for bit).
        let mut loaded = World::new();
        photonmap::scene::loader::load_gltf(&shipped, &mut loaded).unwrap();
        if let Some(sky) = sky {
            let back = &loaded.resource::<photonmap::lights::environment::Environment>().0;
            assert_eq!(
                (back.width, back.height),
                (sky.width, sky.height),
                "{name}: sky size"
            );
            assert!(back.texels == sky.texels, "{name}: sky texels");
            assert_eq!(back.rotation, sky.rotation, "{name}: sky rotation");
        }
        let (a, b) = (surfaces(&mut world), surfaces(&mut loaded));
        assert_eq!(a.len(), b.len(), "{name}: surfaces");
        for (x, y) in a.iter().zip(&b) {
            assert_eq!((&x.0, x.1), (&y.0, y.1), "{name}: label and triangles");
            let close = |p: Spectrum, q: Spectrum| {
                (p - q).abs().max_element() <= 1e-5 * p.abs().max_element().max(1.0)
            };
            let same_material = match (x.2, y.2) {
                (Material::Diffuse { albedo: p }, Material::Diffuse { albedo: q }) => close(p, q),
                (
                    Material::Glass {
                        ior: n,
                        absorption: p,
                    },
                    Material::Glass {
                        ior: m,
                        absorption: q,
                    },
                ) => {
                    // σ_a comes back as (1 − ρ) σ_t: to f32's precision on σ_t (marble's
                    // σ_a is a thousandth of it).
                    let sigma_t = p + x.3.map_or(Spectrum::ZERO, |i| i.scattering);
                    let near = (p - q).abs().max_element() <= 1e-5 * sigma_t.max_element().max(1.0);
                    (n - m).abs() < 1e-6 && near
                }
                (Material::Mirror { reflectance: p }, Material::Mirror { reflectance: q }) => close(p, q),
                _ => false,
            };
            assert!(same_material, "{name}/{}: {:?} loads as {:?}", x.0, x.2, y.2);
            assert_eq!(
                x.3.map(|i| (i.priority, i.dispersion, i.emission)),
                y.3.map(|i| (i.priority, i.dispersion, i.emission)),
                "{name}/{}: interior",
                x.0
            );
            assert!(
                match (x.4, y.4) {
                    (Some(p), Some(q)) => close(p, q),
                    (p, q) => p == q,
                },
                "{name}/{}: emission {:?} loads as {:?}",
                x.0,
                x.4,
                y.4
            );
        }
        // Punctual lights (the prism's spot, the fog's sun) load back as built: the
        // exported candela and lux over 683 lm/W give back the watts bit for bit.
        use photonmap::lights::light::Light;
        let lights = |w: &mut World| w.query::<&Light>().iter(w).copied().collect::<Vec<_>>();
        let (a, b) = (lights(&mut world), lights(&mut loaded));
        assert_eq!(a.len(), b.len(), "{name}: lights");
        // The loader moves the scene so the camera sits at the origin (`RenderOrigin`).
        let shift = loaded
            .get_resource::<photonmap::scene::components::RenderOrigin>()
            .map_or(Vec3::ZERO, |o| o.0.as_vec3());
        let near = |p: Vec3, q: Vec3| (p - q).abs().max_element() <= 1e-5 * p.abs().max_element().max(1.0);
        for (p, q) in a.iter().zip(&b) {
            let same = match (*p, *q) {
                (
                    Light::Spot {
                        position: p0,
                        direction: d0,
                        intensity: i0,
                        cos_inner: a0,
                        cos_outer: b0,
                    },
                    Light::Spot {
                        position: p1,
                        direction: d1,
                        intensity: i1,
                        cos_inner: a1,
                        cos_outer: b1,
                    },
                ) => {
                    near(p0, p1 + shift)
                        && near(d0, d1)
                        && i0 == i1
                        && (a0 - a1).abs() < 1e-6
                        && (b0 - b1).abs() < 1e-6
                }
                (
                    Light::Point {
                        position: p0,
                        intensity: i0,
                    },
                    Light::Point {
                        position: p1,
                        intensity: i1,
                    },
                ) => near(p0, p1 + shift) && i0 == i1,
                (
                    Light::Directional {
                        direction: d0,
                        irradiance: e0,
                    },
                    Light::Directional {
                        direction: d1,
                        irradiance: e1,
                    },
                ) => near(d0, d1) && e0 == e1,
                _ => false,
            };
            assert!(same, "{name}: light {p:?} loads as {q:?}");
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// A shipped scene's proposed photons and k, 16 spp.
fn scene_settings(entry: &photonmap::scenes::SceneEntry) -> RenderSettings {
    let d = RenderSettings::default();
    RenderSettings {
        global_photons: entry.defaults.photons.unwrap_or(d.global_photons),
        caustic_photons: entry.defaults.caustic_photons.unwrap_or(d.caustic_photons),
        k_global: entry.defaults.k.unwrap_or(d.k_global),
        k_caustic: entry.defaults.k_caustic.unwrap_or(d.k_caustic),
        spp: 16,
        ..d
    }
}

/// Scene `name` (its Rust builder, its default photons and k) against the oracle:
/// [`common::agrees`].
fn agrees_with_the_oracle(name: &str, spp: u32) {
    let entry = photonmap::scenes::find(name).unwrap();
    let settings = scene_settings(entry);
    common::agrees(
        name,
        || {
            let mut world = World::new();
            (entry.build.unwrap())(&mut world);
            world
        },
        settings,
        spp,
    );
}

#[test]
fn the_water_scene_agrees_with_the_oracle() {
    agrees_with_the_oracle("water", 1024);
}

#[test]
fn the_cognac_scene_agrees_with_the_oracle() {
    agrees_with_the_oracle("cognac", 1024);
}

#[test]
fn a_scattering_medium_inside_a_mesh_agrees_with_the_oracle() {
    // A cube of milky water (ior 1.33, σ_s 6, σ_a 1.5 /m, g 0.3) on a grey floor under a
    // small light, in a grey box: its light arrives through the refracting boundary, so the
    // photon mapper reads all of it from the volume map (no shadow rays cross the surface)
    // and marches the camera's segments inside; the oracle samples free flights.
    let build = || {
        let mut world = common::grey_room_with_lamp(0.15, 20.0);
        world.spawn((
            SurfaceBundle::new(
                "milk",
                cuboid(Vec3::new(-0.35, -1.01, -0.35), Vec3::new(0.35, -0.3, 0.35), false),
                glass(N_WATER, Spectrum::splat(1.5)),
            ),
            Interior {
                scattering: Spectrum::new(6.0, 6.0, 4.0),
                g: 0.3,
                priority: 0,
                ..Default::default()
            },
        ));
        world.spawn(Camera::look_at(
            Vec3::new(0.0, 0.2, 0.95),
            Vec3::new(0.0, -0.6, 0.0),
            1.2,
            32,
            32,
        ));
        world
    };
    let settings = RenderSettings {
        global_photons: 400_000,
        caustic_photons: 200_000,
        spp: 16,
        ..RenderSettings::default()
    };
    common::agrees("milk", build, settings, 1024);
}

/// Loads the test scene whose material is water (transmission 1, ior 1.33, attenuation
/// colour 0.5 at 0.1 m: σ_t = 10 ln 2 /m) with `extend` applied to the material's JSON.
fn load_water_material(extend: impl FnOnce(&mut serde_json::Value)) -> (Material, Option<Interior>) {
    use serde_json::json;
    let mut v = gltf_writer::scene(None);
    v["extensionsUsed"] = json!([
        "KHR_materials_transmission",
        "KHR_materials_ior",
        "KHR_materials_volume",
        "KHR_materials_volume_scatter"
    ]);
    let m = &mut v["materials"][0];
    m.as_object_mut().unwrap().remove("emissiveFactor");
    m["pbrMetallicRoughness"]["roughnessFactor"] = json!(0.0);
    // White: a baseColor would tint what crosses the surface.
    m["pbrMetallicRoughness"]["baseColorFactor"] = json!([1.0, 1.0, 1.0, 1.0]);
    m["extensions"] = json!({
        "KHR_materials_transmission": {"transmissionFactor": 1.0},
        "KHR_materials_ior": {"ior": 1.33},
        "KHR_materials_volume": {"thicknessFactor": 1.0, "attenuationColor": [0.5, 0.5, 0.5], "attenuationDistance": 0.1},
    });
    extend(m);
    let path = std::env::temp_dir().join(format!("photonmap-volume-{}-{:p}.gltf", std::process::id(), &v));
    std::fs::write(&path, serde_json::to_vec(&v).unwrap()).unwrap();
    let mut world = World::new();
    let loaded = photonmap::scene::loader::load_gltf(&path, &mut world);
    std::fs::remove_file(&path).ok();
    loaded.unwrap();
    let mut q = world.query::<(&Material, Option<&Interior>)>();
    let (m, i) = q.iter(&world).next().unwrap();
    (*m, i.copied())
}

#[test]
fn photons_of_a_light_under_water_start_in_the_water() {
    // A point light (I = 2 W/sr) 0.5 m above a black floor, both inside absorbing water
    // (σ = 2 /m) so wide and deep that nothing comes back from its walls (e^(−2·10)): the
    // photons stored on the floor within R = 0.25 m of the foot carry the flux
    // Φ(R) = ∫₀ᴿ I h e^(−σ√(ρ² + h²)) / (ρ² + h²)^(3/2) 2πρ dρ. Photons that started
    // outside the water would carry e^(σ r) more: ×2.9 here. The floor (ρ = 0.5) seen by a
    // camera in the water checks the shadow rays too: L = ρ/π · I h e^(−σ r)/r³ · e^(−σ t)
    // at the distance t the camera ray travels (no gather light comes back either).
    let (h, sigma, intensity, r) = (0.5f32, 2.0f32, 2.0f32, 0.25f32);
    let mut world = World::new();
    world.spawn(SurfaceBundle::new(
        "floor",
        common::square(9.0, 0.0, true),
        Material::Diffuse {
            albedo: Spectrum::splat(0.5),
        },
    ));
    world.spawn(SurfaceBundle::new(
        "water",
        cuboid(Vec3::new(-10.0, -0.05, -10.0), Vec3::new(10.0, 10.0, 10.0), false),
        glass(N_WATER, Spectrum::splat(sigma)),
    ));
    world.spawn(photonmap::lights::light::Light::Point {
        position: Vec3::new(0.0, h, 0.0),
        intensity: Spectrum::splat(intensity),
    });
    let cam = Camera::look_at(Vec3::new(0.0, 1.0, 0.3), Vec3::new(0.1, 0.0, 0.0), 0.05, 2, 2);
    world.spawn(cam);
    let settings = RenderSettings {
        global_photons: 400_000,
        caustic_photons: 1000,
        spp: 4,
        ..RenderSettings::default()
    };
    let film = common::render(&mut world, settings);
    for (x, y) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
        let (o, d) = cam.ray(x as f32 + 0.5, y as f32 + 0.5);
        let t = o.y / -d.y;
        let p = o + d * t;
        let rr = (p - Vec3::new(0.0, h, 0.0)).length();
        let want = 0.5 / std::f32::consts::PI * intensity * h * (-sigma * rr).exp() / rr.powi(3)
            * (-sigma * t).exp();
        let got = film.at(x, y).x;
        assert!(
            (got / want - 1.0).abs() < 0.02,
            "pixel ({x}, {y}): {got} vs {want}"
        );
    }
    let map = world.resource::<photonmap::photon::kdtree::PhotonMap<photonmap::photon::store::Global>>();
    let (mut got, mut squares, mut n) = (0.0f64, 0.0f64, 0u32);
    for i in 0..map.len() as u32 {
        let p = map.position(i);
        if p.y.abs() < 1e-3
            && (p.x * p.x + p.z * p.z) < r * r
            && map.photon_flags(i) & photonmap::photon::store::flags::surface::DIRECT != 0
        {
            let w = map.power(i).x as f64;
            (got, squares, n) = (got + w, squares + w * w, n + 1);
        }
    }
    // The closed form by the midpoint rule (10 000 steps: error < 1e-6).
    let steps = 10_000;
    let want: f64 = (0..steps)
        .map(|k| {
            let rho = (k as f64 + 0.5) / steps as f64 * r as f64;
            let d2 = rho * rho + (h * h) as f64;
            let d = d2.sqrt();
            intensity as f64 * h as f64 * (-(sigma as f64) * d).exp() / (d2 * d)
                * 2.0
                * std::f64::consts::PI
                * rho
        })
        .sum::<f64>()
        * r as f64
        / steps as f64;
    // Poisson photons of unequal power (Beer-Lambert): relative standard error √Σw²/Σw.
    let se = squares.sqrt() / got;
    eprintln!(
        "flux on the floor within {r} m: {got:.5} W from {n} photons vs {want:.5} W (±{:.2}%)",
        100.0 * se
    );
    assert!(n > 5000, "{n} photons");
    assert!(
        (got / want - 1.0).abs() < 3.0 * se,
        "photon flux {got} vs closed form {want}"
    );
}

#[test]
fn the_loader_splits_the_volume_s_extinction_by_the_scatter_albedo() {
    use serde_json::json;
    let sigma_t = 10.0 * std::f32::consts::LN_2;
    let close = |a: Spectrum, b: Spectrum| (a - b).abs().max_element() < 1e-4 * sigma_t;
    // No scattering: all absorption, no interior.
    let (m, i) = load_water_material(|_| {});
    assert!(
        matches!(m, Material::Glass { ior, absorption } if ior == 1.33 && close(absorption, Spectrum::splat(sigma_t)))
    );
    assert_eq!(i, None);
    // The draft KHR_materials_volume_scatter: ρ(c) = 1 − (4.09712 + 4.20863 c −
    // √(9.59217 + 41.6808 c + 17.7126 c²))², by hand ρ(0) = 0.0000, ρ(0.5) = 0.9117,
    // ρ(1) = 1.0000; extras give the priority.
    let (m, i) = load_water_material(|m| {
        m["extensions"]["KHR_materials_volume_scatter"] =
            json!({"multiscatterColorFactor": [0.0, 0.5, 1.0], "scatterAnisotropy": 0.4});
        m["extras"] = json!({"priority": 2});
    });
    let rho = Spectrum::new(0.0, 0.9117, 1.0);
    let i = i.expect("an interior");
    assert!(
        close(i.scattering, rho * sigma_t),
        "σ_s {} vs {}",
        i.scattering,
        rho * sigma_t
    );
    assert!(
        matches!(m, Material::Glass { absorption, .. } if close(absorption, (Spectrum::ONE - rho) * sigma_t))
    );
    assert_eq!((i.g, i.priority), (0.4, 2));
    // Without the draft, the material's extras give ρ itself.
    let (_, i) = load_water_material(|m| {
        m["extras"] = json!({"scatter_albedo": [0.25, 0.5, 0.75], "anisotropy": -0.2});
    });
    let i = i.expect("an interior");
    assert!(close(i.scattering, Spectrum::new(0.25, 0.5, 0.75) * sigma_t));
    assert_eq!((i.g, i.priority), (-0.2, 0));
    // extras.volume_emission makes the inside glow, W/(m³ sr).
    let (_, i) = load_water_material(|m| {
        m["extras"] = json!({"volume_emission": [1.0, 2.0, 0.5]});
    });
    assert_eq!(i.expect("an interior").emission, Spectrum::new(1.0, 2.0, 0.5));
}

#[test]
fn shadow_rays_cross_a_null_interface_with_the_media_beyond() {
    // The sun straight down on a grey floor (ρ 0.5) under a hovering box of index 1 (a null
    // interface: no reflection, no refraction) absorbing σ_a = 1, 2, 4 /m over its 0.5 m
    // height: the floor under it, seen from below the box, has L = ρ/π E e^(−σ_a h) by one
    // shadow ray through the box (no photon map: the box is no caustic target), by both
    // methods, within 0.1% (the oracle's next-event estimate is as exact here).
    let (e, h, sigma) = (3.0, 0.5, Spectrum::new(1.0, 2.0, 4.0));
    let build = || {
        let mut world = World::new();
        world.spawn(SurfaceBundle::new(
            "floor",
            common::square(2.0, 0.0, true),
            Material::Diffuse {
                albedo: Spectrum::splat(0.5),
            },
        ));
        world.spawn(SurfaceBundle::new(
            "box",
            cuboid(Vec3::new(-0.5, 1.0, -0.5), Vec3::new(0.5, 1.0 + h, 0.5), false),
            glass(1.0, sigma),
        ));
        world.spawn(photonmap::lights::light::Light::Directional {
            direction: Vec3::NEG_Y,
            irradiance: Spectrum::splat(e),
        });
        world.spawn(Camera::look_at(Vec3::new(0.0, 0.6, 0.8), Vec3::ZERO, 0.1, 8, 8));
        world
    };
    let want = Spectrum::splat(0.5 / std::f32::consts::PI * e) * (-sigma * h).map(f32::exp);
    let settings = RenderSettings {
        global_photons: 1000,
        caustic_photons: 1000,
        spp: 4,
        ..RenderSettings::default()
    };
    let mut world = build();
    let photon = common::render(&mut world, settings).pixels.clone();
    assert!(
        world
            .get_resource::<photonmap::photon::kdtree::PhotonMap<photonmap::photon::store::Caustic>>()
            .is_none_or(|m| m.is_empty()),
        "a caustic map for a null interface"
    );
    let mut world = build();
    let (oracle, _) = common::path_trace(&mut world, 4, 5);
    for (what, film) in [("photon mapping", &photon), ("oracle", &oracle.pixels)] {
        for (i, p) in film.iter().enumerate() {
            let ratio = *p / want;
            assert!(
                (ratio - Spectrum::ONE).abs().max_element() < 1e-3,
                "{what}, pixel {i}: {p} vs the closed form {want} (ratio {ratio})"
            );
        }
    }
}

#[test]
fn the_fog_sphere_scene_without_its_sphere_agrees_with_the_oracle() {
    // The sun through the fog box's null interface: shadow rays for the fog's single
    // scattering and the floor's and wall's direct light, multiple scattering from the
    // volume map, the rest by final gathering. The sphere is taken out: the oracle cannot
    // sample a directional light's caustics (a delta light seen through glass). Every layer
    // but the volume one within noise; the volume layer, its k-nearest ball corrected for
    // the fog's faces, within 2.5% (see `tests/volume_emission.rs`; 3.7% low without the
    // correction).
    use photonmap::render::aov::PathClass;
    let entry = photonmap::scenes::find("fog-sphere").unwrap();
    let settings = scene_settings(entry);
    let build = || {
        let mut world = World::new();
        (entry.build.unwrap())(&mut world);
        let sphere: Vec<Entity> = world
            .query::<(Entity, &photonmap::scene::components::Label)>()
            .iter(&world)
            .filter(|(_, l)| l.0 == "glass sphere")
            .map(|(e, _)| e)
            .collect();
        assert_eq!(sphere.len(), 1);
        world.despawn(sphere[0]);
        world
    };
    let (pm, pt) = common::agrees_less("fog box", build, settings, 1024, &[PathClass::Volume]);
    common::volume_layer_within(&pm, &pt, 0.025);
}
