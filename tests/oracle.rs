//! The path-tracing oracle (`--method path`) judged before it judges anything: closed forms
//! (furnaces, a point, spot and directional light over a plane, Beer-Lambert through a
//! chromatic medium, radiance through one refractive interface), then the shared
//! references at 64x64. Every bound is a multiple of the oracle's own standard error (from
//! the per-pixel sample variance it reports) plus, where there is one, a stated bias.

mod common;

use std::f32::consts::PI;

use bevy_ecs::prelude::*;
use glam::{DVec3, Vec3};
use photonmap::Spectrum;
use photonmap::lights::light::Light;
use photonmap::materials::optics::fresnel_dielectric;
use photonmap::media::medium::Medium;
use photonmap::render::film::Film;
use photonmap::scene::components::{Camera, Emissive, Material, SurfaceBundle, TriangleMesh};
use photonmap::scene::loader::load_gltf;
use photonmap::scenes::{cuboid, icosphere, quad};

/// Standard errors a closed-form check may be off by (a 4σ event has probability 6e-5).
const Z: f64 = 4.0;

fn diffuse(rho: f32) -> Material {
    Material::Diffuse {
        albedo: Spectrum::splat(rho),
    }
}

/// A closed cube of half-size `s` around the origin, flat, every face's front inside.
fn inward_cube(s: f32) -> TriangleMesh {
    let mesh = cuboid(Vec3::splat(-s), Vec3::splat(s), true);
    for t in &mesh.indices {
        let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
        let centre = (a + b + c) / 3.0;
        assert!(
            (b - a).cross(c - a).dot(-centre) > 0.0,
            "cube face {t:?} faces outwards"
        );
    }
    mesh
}

/// Mean of the film and its standard error, per channel.
fn mean_and_se(film: &Film, var: &photonmap::render::aov::Aovs) -> (DVec3, DVec3) {
    let n = film.pixels.len() as f64;
    let mean = film.pixels.iter().map(|p| p.as_dvec3()).sum::<DVec3>() / n;
    let v = var.variance.iter().map(|p| p.as_dvec3()).sum::<DVec3>() / (n * n);
    (mean, DVec3::new(v.x.sqrt(), v.y.sqrt(), v.z.sqrt()))
}

fn assert_within(what: &str, got: DVec3, expected: DVec3, se: DVec3, bias: f64) {
    eprintln!("{what}: {got:.5} vs {expected:.5} (se {se:.6})");
    for c in 0..3 {
        let tol = Z * se[c] + bias * expected[c].abs();
        assert!(
            (got[c] - expected[c]).abs() <= tol,
            "{what}, channel {c}: {} vs {} (tolerance {tol:.3e} = {Z} se + {bias} relative)",
            got[c],
            expected[c]
        );
    }
}

/// Emitting, reflecting walls (L_e, ρ) around the camera: L = L_e / (1 − ρ) everywhere,
/// less the light of paths longer than the oracle's 64 vertices, ρ^64 L (1e-19 at ρ = 0.5).
fn furnace(rho: f32, le: f32) -> World {
    let mut world = World::new();
    world.spawn((
        SurfaceBundle::new("walls", inward_cube(1.0), diffuse(rho)),
        Emissive {
            radiance: Spectrum::splat(le),
            two_sided: false,
        },
    ));
    world.spawn(Camera::look_at(
        Vec3::new(0.3, -0.2, 0.1),
        Vec3::new(-0.5, 0.4, 1.0),
        1.4,
        16,
        16,
    ));
    world
}

#[test]
fn furnace_radiance_is_emission_over_one_minus_albedo() {
    let mut world = furnace(0.5, 1.0);
    let (film, var) = common::path_trace(&mut world, 256, 1);
    let (mean, se) = mean_and_se(&film, &var);
    assert_within("furnace", mean, DVec3::splat(2.0), se, 0.0);
}

#[test]
fn furnace_stays_uniform_around_glass_a_perfect_mirror_and_a_chromatic_scattering_medium() {
    // Lossless glass, a mirror of reflectance 1 and a purely scattering medium all leave a
    // uniform, isotropic radiance field as it is: every block of the image sees L_e/(1 − ρ).
    // Chromatic σ_s exercises the channel mixture of the free flights.
    let mut world = furnace(0.5, 1.0);
    world.spawn(SurfaceBundle::new(
        "glass",
        icosphere(Vec3::new(-0.3, 0.2, 0.6), 0.25, 3, false),
        Material::Glass {
            ior: 1.5,
            absorption: Spectrum::ZERO,
        },
    ));
    world.spawn(SurfaceBundle::new(
        "mirror",
        icosphere(Vec3::new(0.3, 0.3, 0.7), 0.2, 3, false),
        Material::Mirror {
            reflectance: Spectrum::ONE,
        },
    ));
    world.insert_resource(Medium {
        sigma_a: Spectrum::ZERO,
        sigma_s: Spectrum::new(0.25, 1.0, 3.0),
        g: 0.4,
    });
    let (film, var) = common::path_trace(&mut world, 512, 2);
    let (mean, se) = mean_and_se(&film, &var);
    assert_within(
        "furnace with glass, mirror, medium",
        mean,
        DVec3::splat(2.0),
        se,
        0.0,
    );
    let means = common::block_means(&film.pixels, 16, 16, 4);
    let vars = common::block_variances(&var, 4);
    for (i, (m, v)) in means.iter().zip(&vars).enumerate() {
        let se = DVec3::new(v.x.sqrt(), v.y.sqrt(), v.z.sqrt());
        // 16 blocks x 3 channels: 4.5σ keeps the chance of any false alarm near 3e-4.
        for c in 0..3 {
            assert!(
                (m[c] - 2.0).abs() <= 4.5 * se[c],
                "block {i} channel {c}: {} vs 2 (se {})",
                m[c],
                se[c]
            );
        }
    }
}

/// A 20 x 20 m diffuse plane at y = 0 seen from straight above through a narrow camera.
fn plane_seen_from_above(rho: f32, height: f32) -> World {
    let mut world = World::new();
    world.spawn(SurfaceBundle::new(
        "plane",
        common::square(10.0, 0.0, true),
        diffuse(rho),
    ));
    world.spawn(Camera {
        world_from_camera: glam::Mat4::from_rotation_translation(
            glam::Quat::from_rotation_x(-PI / 2.0),
            Vec3::new(0.3, height, 0.2),
        ),
        projection: photonmap::scene::components::Projection::Perspective { yfov: 0.02 },
        width: 5,
        height: 5,
    });
    world
}

#[test]
fn point_spot_and_directional_lights_over_a_plane_match_closed_forms() {
    // The centre pixel sees the plane around (0.3, 0, 0.2) within 1 mm (2 m away, 0.02 rad
    // field over 5 pixels): L = ρ/π E with E in closed form; the light varies by under 1e-5
    // over the pixel, and next-event estimation is exact for delta lights (no noise).
    let (rho, x) = (0.5f32, Vec3::new(0.3, 0.0, 0.2));
    let i = Spectrum::new(2.0, 1.0, 0.5);
    let light_pos = Vec3::new(0.0, 1.0, 0.0);
    let d = x - light_pos;
    let point_e = i * (-d.normalize()).dot(Vec3::Y) / d.length_squared();
    let dir = Vec3::new(0.3, -1.0, 0.1).normalize();
    let cases = [
        (
            "point",
            Light::Point {
                position: light_pos,
                intensity: i,
            },
            point_e,
        ),
        (
            "spot",
            Light::Spot {
                position: light_pos,
                direction: d.normalize(),
                intensity: i,
                cos_inner: 0.9,
                cos_outer: 0.8,
            },
            point_e,
        ),
        (
            "directional",
            Light::Directional {
                direction: dir,
                irradiance: i,
            },
            i * (-dir).dot(Vec3::Y),
        ),
    ];
    for (name, light, e) in cases {
        let mut world = plane_seen_from_above(rho, 2.0);
        world.spawn(light);
        let (film, _) = common::path_trace(&mut world, 16, 3);
        let got = film.at(2, 2).as_dvec3();
        let expected = (rho / PI * e).as_dvec3();
        eprintln!("{name}: {got} vs {expected}");
        assert!(
            ((got - expected) / expected).abs().max_element() < 1e-3,
            "{name} light over a plane: {got} vs {expected}"
        );
    }
}

#[test]
fn radiance_through_a_chromatic_absorbing_medium_follows_beer_lambert() {
    // The camera is 1 m in front of an emitting wall inside an absorbing medium with one
    // clear channel: L = L_e e^(−σ_a d), d the distance along each pixel's ray (computed
    // at the pixel's centre; over a 0.05 rad pixel it varies by under 1e-3 relative).
    let sigma_a = Spectrum::new(0.0, 1.0, 3.0);
    let le = 2.0f32;
    let mut world = World::new();
    let s = 5.0;
    world.spawn((
        SurfaceBundle::new(
            "wall",
            quad([
                Vec3::new(-s, -s, 0.0),
                Vec3::new(s, -s, 0.0),
                Vec3::new(s, s, 0.0),
                Vec3::new(-s, s, 0.0),
            ]),
            diffuse(0.0),
        ),
        Emissive {
            radiance: Spectrum::splat(le),
            two_sided: false,
        },
    ));
    let camera = Camera::look_at(Vec3::new(0.0, 0.0, 1.0), Vec3::ZERO, 0.4, 8, 8);
    world.spawn(camera);
    world.insert_resource(Medium {
        sigma_a,
        sigma_s: Spectrum::ZERO,
        g: 0.0,
    });
    let (film, var) = common::path_trace(&mut world, 1024, 4);
    let mut expected = DVec3::ZERO;
    for y in 0..8 {
        for x in 0..8 {
            let (_, dir) = camera.ray(x as f32 + 0.5, y as f32 + 0.5);
            let dist = 1.0 / (-dir.z);
            expected += (le * (-sigma_a * dist).exp()).as_dvec3() / 64.0;
        }
    }
    let (mean, se) = mean_and_se(&film, &var);
    assert_within("Beer-Lambert", mean, expected, se, 1e-3);
}

#[test]
fn radiance_seen_through_water_is_divided_by_n_squared() {
    // An emitting black floor (ρ = 0, L_e) immersed in a closed water slab (ior 1.33) that
    // overlaps it, seen from the air through the flat top: a camera sample either reflects
    // off the top (into the black sky) or crosses it and sees L_e, so
    // L = (1 − R(θ)) L_e / n². Radiance over n² is what crosses an interface unchanged.
    let (n, le) = (1.33f32, 3.0f32);
    let mut world = World::new();
    world.spawn((
        SurfaceBundle::new("floor", common::square(0.9, 0.0, true), diffuse(0.0)),
        Emissive {
            radiance: Spectrum::splat(le),
            two_sided: false,
        },
    ));
    let mut slab = inward_cube(1.0);
    slab.indices.iter_mut().for_each(|t| t.swap(1, 2));
    slab.positions
        .iter_mut()
        .for_each(|p| p.y = if p.y > 0.0 { 0.2 } else { -0.05 });
    world.spawn(SurfaceBundle::new(
        "water",
        slab,
        Material::Glass {
            ior: n,
            absorption: Spectrum::ZERO,
        },
    ));
    let camera = Camera::look_at(Vec3::new(0.2, 1.5, 1.2), Vec3::new(0.0, 0.0, 0.0), 0.3, 8, 8);
    world.spawn(camera);
    let (film, var) = common::path_trace(&mut world, 1024, 5);
    let mut expected = 0.0f64;
    for y in 0..8 {
        for x in 0..8 {
            let (_, dir) = camera.ray(x as f32 + 0.5, y as f32 + 0.5);
            let r = fresnel_dielectric(-dir.y, n);
            expected += ((1.0 - r) * le / (n * n)) as f64 / 64.0;
        }
    }
    let (mean, se) = mean_and_se(&film, &var);
    // The pixel-centre evaluation of R(θ) is off by under 1e-4 across a 0.04 rad pixel.
    assert_within("through water", mean, DVec3::splat(expected), se, 1e-3);
}

#[test]
fn direct_light_through_an_absorbing_medium_matches_quadrature() {
    // A 2 x 2 m floor (ρ = 0.8) under a 0.3 x 0.3 m light (L_e = 10) 1 m above it, in a
    // purely absorbing medium (σ_a = 0.44 /m, the shared fog's σ_t), seen from 2.5 m away.
    // The floor's radiance at p is e^(−σ t) ρ/π ∫ L_e cos θ_p cos θ_y e^(−σ s) / s² dA: a
    // 50 x 50 midpoint rule over the light and 4 x 4 points a pixel (the box filter),
    // accurate to 0.1% (checked at 200 x 200 and without the medium). The rows seen lie
    // wholly on the floor; the light's black surface returns nothing.
    let (sigma, rho, le) = (0.44f32, 0.8f32, 10.0f32);
    let mut world = World::new();
    world.spawn(SurfaceBundle::new(
        "floor",
        common::square(1.0, 0.0, true),
        diffuse(rho),
    ));
    let l = 0.15;
    world.spawn((
        SurfaceBundle::new(
            "light",
            quad([
                Vec3::new(-l, 1.0, -l),
                Vec3::new(l, 1.0, -l),
                Vec3::new(l, 1.0, l),
                Vec3::new(-l, 1.0, l),
            ]),
            diffuse(0.0),
        ),
        Emissive {
            radiance: Spectrum::splat(le),
            two_sided: false,
        },
    ));
    let camera = Camera::look_at(Vec3::new(0.0, 0.5, -2.5), Vec3::new(0.0, 0.5, 1.0), 0.7, 64, 64);
    world.spawn(camera);
    world.insert_resource(Medium {
        sigma_a: Spectrum::splat(sigma),
        sigma_s: Spectrum::ZERO,
        g: 0.0,
    });
    let (film, var) = common::path_trace(&mut world, 1024, 6);
    let (n, k) = (50usize, 4usize);
    let radiance = |fx: f32, fy: f32| -> f64 {
        let (o, d) = camera.ray(fx, fy);
        let t = -o.y / d.y;
        let p = o + d * t;
        if d.y >= 0.0 || p.x.abs() > 1.0 || p.z.abs() > 1.0 {
            return 0.0;
        }
        let mut e = 0.0f64;
        for i in 0..n {
            for j in 0..n {
                let y = Vec3::new(
                    -l + 2.0 * l * (i as f32 + 0.5) / n as f32,
                    1.0,
                    -l + 2.0 * l * (j as f32 + 0.5) / n as f32,
                );
                let v = y - p;
                let s2 = v.length_squared();
                let cos = v.y / s2.sqrt();
                e += (le * cos * cos / s2 * (-sigma * s2.sqrt()).exp()) as f64;
            }
        }
        e *= (2.0 * l as f64).powi(2) / (n * n) as f64;
        (-sigma * t).exp() as f64 * rho as f64 / std::f64::consts::PI * e
    };
    let (rows, cols) = (44..58u32, 8..56u32);
    let (mut got, mut expected, mut v) = (0.0f64, 0.0f64, 0.0f64);
    let count = (rows.len() * cols.len()) as f64;
    for y in rows.clone() {
        for x in cols.clone() {
            got += film.at(x, y).x as f64 / count;
            v += var.variance[(y * 64 + x) as usize].x as f64 / (count * count);
            for i in 0..k {
                for j in 0..k {
                    let (fx, fy) = ((i as f32 + 0.5) / k as f32, (j as f32 + 0.5) / k as f32);
                    expected += radiance(x as f32 + fx, y as f32 + fy) / (count * (k * k) as f64);
                }
            }
        }
    }
    assert_within(
        "direct light through an absorbing medium",
        DVec3::splat(got),
        DVec3::splat(expected),
        DVec3::splat(v.sqrt()),
        1e-3,
    );
}

/// The oracle at 64x64 against a shared reference box-filtered down by 4: the image's
/// luminance within 4 standard errors of the difference, and the 8x8 block means no
/// further from the reference than their noise explains (the oracle's noise from two
/// independent halves, the reference's from the spread of its seeds).
fn matches_reference(name: &str, spp: u32) {
    let Some(refs) = common::shared_refs() else {
        return;
    };
    let mut world = World::new();
    load_gltf(&refs.join(format!("scenes/{name}.gltf")), &mut world).expect("load");
    common::set_resolution(&mut world, 64, 64);
    // Two independent halves: their mean is the estimate, and (a − b)²/4 per block is an
    // unbiased estimate of its variance that sees the same fireflies the error does (the
    // per-pixel sample variance is unbiased too, but misses the rare caustic paths the
    // error is made of more often than not).
    let start = std::time::Instant::now();
    let (half_a, var_a) = common::path_trace(&mut world, spp / 2, 7);
    let (half_b, var_b) = common::path_trace(&mut world, spp / 2, 8);
    eprintln!(
        "{name}: {spp} spp at 64x64 in {:.1} s",
        start.elapsed().as_secs_f64()
    );
    let reference = Film::read_exr(&refs.join(format!("{name}.exr")))
        .expect("reference")
        .downsample(4);
    let seeds: Vec<Film> = (1..=8)
        .map(|s| refs.join(format!("seeds/{name}.seed{s}.exr")))
        .filter(|p| p.exists())
        .map(|p| Film::read_exr(&p).expect("seed").downsample(4))
        .collect();
    assert!(
        seeds.len() >= 2,
        "{name}: the reference's seed images are missing"
    );
    let b = 8;
    let a = common::block_means(&half_a.pixels, 64, 64, b);
    let bb = common::block_means(&half_b.pixels, 64, 64, b);
    let ours: Vec<DVec3> = a.iter().zip(&bb).map(|(x, y)| 0.5 * (*x + *y)).collect();
    // Two unbiased estimates of each block mean's variance, averaged: the halves' spread,
    // and the per-pixel sample variances (which estimate the light's edge pixels from
    // their own samples instead of from one difference).
    let (va, vb) = (
        common::block_variances(&var_a, b),
        common::block_variances(&var_b, b),
    );
    let our_var: Vec<DVec3> = (0..a.len())
        .map(|i| 0.5 * (0.25 * (a[i] - bb[i]) * (a[i] - bb[i]) + 0.25 * (va[i] + vb[i])))
        .collect();
    let theirs = common::block_means(&reference.pixels, 64, 64, b);
    let seed_blocks: Vec<Vec<DVec3>> = seeds
        .iter()
        .map(|f| common::block_means(&f.pixels, 64, 64, b))
        .collect();
    let k = seeds.len() as f64;
    // Variance of the reference's block mean: the seeds' sample variance over their count.
    let ref_var: Vec<DVec3> = (0..ours.len())
        .map(|i| {
            let m = seed_blocks.iter().map(|s| s[i]).sum::<DVec3>() / k;
            seed_blocks.iter().map(|s| (s[i] - m) * (s[i] - m)).sum::<DVec3>() / (k - 1.0) / k
        })
        .collect();
    // ---- Luminance of the whole image ----
    let n = ours.len() as f64;
    let lum_ours = ours.iter().map(|m| common::luminance(*m)).sum::<f64>() / n;
    let lum_ref = theirs.iter().map(|m| common::luminance(*m)).sum::<f64>() / n;
    let w = DVec3::new(0.2126, 0.7152, 0.0722);
    let lum_var = our_var
        .iter()
        .zip(&ref_var)
        .map(|(a, r)| (*a + *r).dot(w * w))
        .sum::<f64>()
        / (n * n);
    let ratio = lum_ours / lum_ref;
    eprintln!(
        "{name}: luminance ratio {ratio:.5} ± {:.5} (1σ)",
        lum_var.sqrt() / lum_ref
    );
    assert!(
        (lum_ours - lum_ref).abs() <= Z * lum_var.sqrt(),
        "{name}: luminance {lum_ours} vs reference {lum_ref}: ratio {ratio:.5}, {:.1}σ",
        (lum_ours - lum_ref).abs() / lum_var.sqrt()
    );
    // ---- Block means: no structured bias ----
    // The relMSE of the block means, Σ (ours − ref)² / (ref² + 0.01), against what noise
    // alone gives, Σ (var_ours + var_ref) / (ref² + 0.01). Pooled over all blocks the
    // expectation holds whatever the noise's tails (caustic fireflies make single blocks'
    // z-scores useless); for 192 Gaussian terms the ratio's sd is sqrt(2/192) = 0.10.
    let (mut err, mut noise) = (0.0, 0.0);
    for i in 0..ours.len() {
        for c in 0..3 {
            let w = 1.0 / (theirs[i][c] * theirs[i][c] + 0.01);
            err += w * (ours[i][c] - theirs[i][c]).powi(2);
            noise += w * (our_var[i][c] + ref_var[i][c]);
        }
    }
    let ratio = err / noise;
    eprintln!(
        "{name}: 8x8-block relMSE {:.3e}, noise alone {:.3e}: ratio {ratio:.3}",
        err / (3.0 * n),
        noise / (3.0 * n)
    );
    assert!(
        ratio <= 1.5,
        "{name}: block means differ by {ratio:.2}x what their noise explains (bound 1.5 = 5 sd)"
    );
}

#[test]
fn path_traced_cornell_diffuse_matches_reference() {
    matches_reference("cornell-diffuse", 256);
}

#[test]
fn path_traced_cornell_spheres_matches_reference() {
    matches_reference("cornell-spheres", 512);
}

#[test]
fn path_traced_cornell_fog_matches_reference() {
    matches_reference("cornell-fog", 256);
}
