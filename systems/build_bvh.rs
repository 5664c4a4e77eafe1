//! Stage `BuildScene`: flattens every mesh entity into world-space triangles in BVH order,
//! builds the CWBVH (obvhs, medium preset) and collects the emitters.
//!
//! Reads: [`LobeParams`] (default if absent), `TriangleMesh`, `Transform`, `Material`, `Emissive`, `Light`, `SurfaceTextures`,
//! `VertexAttributes` and `Interior` components, [`Textures`].
//! Writes: [`SceneGeometry`], [`LightSet`]. Cost: O(T log T) for T triangles; ~10 ms at 20k.
//! Zero-area triangles are dropped here (they cannot be hit and have no normal), and so
//! are exact duplicates.

use std::time::Duration;

use bevy_ecs::prelude::*;
use glam::{Mat3, Vec3, Vec3A, Vec4};
use obvhs::BvhBuildParams;
use obvhs::cwbvh::builder::build_cwbvh_from_tris;
use obvhs::triangle::Triangle;

use crate::geometry::bvh::{
    BVH_RADIUS, MAX_GLOBAL_TARGETS, SceneGeometry, Sphere, SurfaceRecord, TriangleShading,
};
use crate::lights::area::AreaLight;
use crate::lights::emitter::{Emitter, LightSet};
use crate::lights::environment::Environment;
use crate::lights::light::Light;
use crate::lights::volume::VolumeLight;
use crate::materials::bsdf::LobeParams;
use crate::materials::texture::{SurfaceTextures, Textures};
use crate::media::nested::Interior;
use crate::scene::components::{Emissive, Material, Transform, TriangleMesh, VertexAttributes};

/// Builds [`SceneGeometry`] and [`LightSet`] from the scene's entities.
#[allow(clippy::type_complexity)]
pub fn build_scene_bvh(
    meshes: Query<(
        &TriangleMesh,
        Option<&Transform>,
        &Material,
        Option<&Emissive>,
        Option<(&SurfaceTextures, &VertexAttributes)>,
        Option<&Interior>,
    )>,
    lights: Query<&Light>,
    textures: Option<Res<Textures>>,
    environment: Option<Res<Environment>>,
    lobes: Option<Res<LobeParams>>,
    mut commands: Commands,
) {
    let mut geom = SceneGeometry {
        glossy_specular_alpha: lobes.map(|l| *l).unwrap_or_default().glossy_specular_alpha,
        ..Default::default()
    };
    let mut verts = Vec::new();
    let mut ns = Vec::new();
    let mut surface_of = Vec::new();
    let textured = meshes.iter().any(|m| m.4.is_some());
    let mut shading = Vec::new();
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    let mut seen = std::collections::HashSet::new();
    for (surface, (mesh, xf, material, emissive, tex, interior)) in meshes.iter().enumerate() {
        let m = xf.copied().unwrap_or_default().0;
        let normal_m = Mat3::from_mat4(m).inverse().transpose();
        let world: Vec<Vec3> = mesh.positions.iter().map(|p| m.transform_point3(*p)).collect();
        let wn: Vec<Vec3> = mesh
            .normals
            .iter()
            .map(|n| (normal_m * *n).normalize_or_zero())
            .collect();
        let (mut mlo, mut mhi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for [a, b, c] in &mesh.indices {
            let v = [world[*a as usize], world[*b as usize], world[*c as usize]];
            let ng = (v[1] - v[0]).cross(v[2] - v[0]);
            if !ng.is_finite() || ng.length_squared() <= 0.0 {
                continue;
            }
            // An exact duplicate (same vertices, either winding) adds nothing but would
            // chain the BVH: obvhs's converter recurses once per duplicate.
            let mut key = v.map(|p| p.to_array().map(f32::to_bits));
            key.sort_unstable();
            if !seen.insert(key) {
                continue;
            }
            let ng = ng.normalize();
            let n = if wn.len() == world.len() {
                [wn[*a as usize], wn[*b as usize], wn[*c as usize]]
                    .map(|x| if x == Vec3::ZERO { ng } else { x })
            } else {
                [ng; 3]
            };
            for p in v {
                mlo = mlo.min(p);
                mhi = mhi.max(p);
            }
            if textured {
                shading.push(triangle_shading(v, [*a, *b, *c], tex));
            }
            verts.push(v);
            ns.push(n);
            surface_of.push(surface as u32);
        }
        lo = lo.min(mlo);
        hi = hi.max(mhi);
        geom.surfaces.push(SurfaceRecord {
            material: *material,
            emission: emissive.map(|e| e.radiance).filter(|r| r.max_element() > 0.0),
            two_sided: emissive.is_some_and(|e| e.two_sided),
        });
        geom.surface_textures.push(tex.map(|t| *t.0));
        geom.volumes.add_surface(material, interior);
        if mlo.x <= mhi.x {
            geom.global_targets.push(Sphere::around(mlo, mhi));
            // A metallic-roughness texture can make a rough-factor metal smooth at some
            // texels: a caustic target too.
            let textured_specular =
                tex.is_some_and(|(t, _)| t.metallic_roughness.is_some() && t.params.metallic > 0.0);
            // A boundary of index 1 (a box of fog) is a null interface in air: no target.
            let null = matches!(*material, Material::Glass { ior, .. } | Material::RoughGlass { ior, .. } if ior == 1.0)
                && interior.is_none_or(|i| i.dispersion == 0.0);
            if ((material.has_specular() || material.glossy_specular(geom.glossy_specular_alpha)) && !null)
                || textured_specular
            {
                geom.specular_bounds.push(Sphere::around(mlo, mhi));
            }
        }
    }
    if !verts.is_empty() {
        // The BVH works in a normalised frame (see `SceneGeometry::bvh_center`).
        geom.bounds = Sphere::around(lo, hi);
        if geom.global_targets.len() > MAX_GLOBAL_TARGETS {
            geom.global_targets = vec![geom.bounds];
        }
        // A power of two and no translation: the mapping is exact, so no two distinct
        // vertices merge (a far outlier vertex must not collapse the rest of the scene).
        let extent = lo.abs().max(hi.abs()).max_element().max(f32::MIN_POSITIVE);
        geom.bvh_center = Vec3::ZERO;
        geom.bvh_scale = (BVH_RADIUS / extent).log2().floor().clamp(-120.0, 120.0).exp2();
        let to_bvh = |v: Vec3| Vec3A::from((v - geom.bvh_center) * geom.bvh_scale);
        let tris: Vec<Triangle> = verts
            .iter()
            .map(|[a, b, c]| Triangle {
                v0: to_bvh(*a),
                v1: to_bvh(*b),
                v2: to_bvh(*c),
            })
            .collect();
        let bvh = build_cwbvh_from_tris(&tris, BvhBuildParams::medium_build(), &mut Duration::default());
        let order: Vec<usize> = bvh.primitive_indices.iter().map(|&i| i as usize).collect();
        geom.tris = order
            .iter()
            .map(|&i| [tris[i].v0, tris[i].v1, tris[i].v2])
            .collect();
        geom.verts = order.iter().map(|&i| verts[i]).collect();
        geom.ns = order.iter().map(|&i| ns[i]).collect();
        geom.surface_of = order.iter().map(|&i| surface_of[i]).collect();
        if textured {
            geom.shading = order.iter().map(|&i| shading[i]).collect();
            geom.textures = textures.map(|t| t.0.clone()).unwrap_or_default();
            geom.alpha_masked = geom
                .surface_textures
                .iter()
                .flatten()
                .any(|t| t.alpha_cutoff.is_some());
        }
        geom.ng = geom
            .verts
            .iter()
            .map(|[a, b, c]| (*b - *a).cross(*c - *a).normalize())
            .collect();
        geom.area = geom
            .verts
            .iter()
            .map(|[a, b, c]| 0.5 * (*b - *a).cross(*c - *a).length())
            .collect();
        geom.bvh = Some(bvh);
    }

    // ---- Emitters: one area light per emissive mesh, volume lights, then the punctual lights ----
    let mut set = LightSet::default();
    for (surface, rec) in geom.surfaces.iter().enumerate() {
        let Some(radiance) = rec.emission else {
            continue;
        };
        let tris: Vec<u32> = (0..geom.len() as u32)
            .filter(|&t| geom.surface_of[t as usize] == surface as u32)
            .collect();
        // An emissive texture: points sampled by the texels' power.
        let textured = matches!(geom.surface_textures.get(surface), Some(Some(t)) if t.emissive.is_some());
        let light = if textured {
            AreaLight::textured(&geom, tris, radiance, rec.two_sided)
        } else {
            AreaLight::uniform(&geom, tris, radiance, rec.two_sided)
        };
        set.emitters.extend(light.map(Emitter::Area));
    }
    // ---- Then one volume light per glowing volume ----
    for (v, volume) in geom.volumes.list.iter().enumerate() {
        if volume.emission.max_element() <= 0.0 {
            continue;
        }
        let tris = geom.boundary_of(v as u16);
        let Some(light) = VolumeLight::new(&geom, v as u16, &tris, volume.emission) else {
            continue;
        };
        // A caustic-map target: its photons reach its boundary, past which the caustic map
        // takes their first diffuse hits.
        geom.specular_bounds.push(Sphere::around(light.lo, light.hi));
        set.emitters.push(Emitter::Volume(light));
    }
    set.emitters.extend(lights.iter().map(|l| Emitter::Punctual(*l)));
    // ---- And the environment, last ----
    if let Some(e) = environment.filter(|e| e.0.integral().max_element() > 0.0) {
        set.emitters.push(Emitter::Environment(e.0.clone()));
    }
    set.power = set.emitters.iter().map(|e| e.power(&geom)).collect();
    set.index_triangles(geom.len());

    commands.insert_resource(geom);
    commands.insert_resource(set);
}

/// A triangle's texture coordinates and colours at vertices `idx` of its mesh (white,
/// zero coordinates where the mesh has none), and the tangent of its normal map's set
/// from the world-space vertices `v`.
fn triangle_shading(
    v: [Vec3; 3],
    idx: [u32; 3],
    tex: Option<(&SurfaceTextures, &VertexAttributes)>,
) -> TriangleShading {
    let Some((t, attr)) = tex else {
        return TriangleShading {
            color: [Vec4::ONE; 3],
            ..TriangleShading::default()
        };
    };
    let get = |set: &Vec<glam::Vec2>| idx.map(|i| set.get(i as usize).copied().unwrap_or_default());
    let uv = [get(&attr.uv[0]), get(&attr.uv[1])];
    let color = idx.map(|i| attr.colors.get(i as usize).copied().unwrap_or(Vec4::ONE));
    let tangent = t.normal.map_or(Vec4::ZERO, |(n, _)| {
        let c = uv[n.texcoord.min(1) as usize];
        let (e1, e2) = (v[1] - v[0], v[2] - v[0]);
        let (d1, d2) = (c[1] - c[0], c[2] - c[0]);
        let det = d1.x * d2.y - d2.x * d1.y;
        if det.abs() <= f32::MIN_POSITIVE || !det.is_finite() {
            return Vec4::ZERO;
        }
        let dpdu = (e1 * d2.y - e2 * d1.y) / det;
        let dpdv = (e2 * d1.x - e1 * d2.x) / det;
        let ng = e1.cross(e2);
        let w = if ng.cross(dpdu).dot(-dpdv) >= 0.0 {
            1.0
        } else {
            -1.0
        };
        dpdu.extend(w)
    });
    TriangleShading { uv, color, tangent }
}
