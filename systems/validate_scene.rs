//! Stage `BuildScene`, first: every scene entity checked against the rules of
//! [`crate::scene::validate`], whatever the scene's source, so the stages after it can trust the
//! scene. A violation writes [`InvalidScene`], which stops every later stage (the
//! `scene_is_valid` run condition) and which [`crate::pipeline::driver::run`] returns as the
//! render's error, naming the entity and the reason.
//!
//! Reads: `TriangleMesh`, `Transform`, `Material`, `Emissive`, `Light`, `Camera`, `Label`
//! components, `Medium`. Writes: [`InvalidScene`] on a violation. Cost: one pass over the
//! vertices.

use bevy_ecs::prelude::*;

use crate::lights::light::Light;
use crate::media::medium::Medium;
use crate::scene::components::{Camera, Emissive, Label, Material, Transform, TriangleMesh};
use crate::scene::validate::{self, InvalidScene};
use crate::util::error::Error;

/// Run condition: [`validate_scene`] found nothing wrong.
pub fn scene_is_valid(invalid: Option<Res<InvalidScene>>) -> bool {
    invalid.is_none()
}

/// Checks every mesh, light and camera and the medium; writes [`InvalidScene`] for the
/// first violation.
#[allow(clippy::type_complexity)]
pub fn validate_scene(
    meshes: Query<(
        Entity,
        &TriangleMesh,
        Option<&Transform>,
        &Material,
        Option<&Emissive>,
        Option<&Label>,
    )>,
    lights: Query<(Entity, &Light, Option<&Label>)>,
    cameras: Query<(Entity, &Camera)>,
    medium: Option<Res<Medium>>,
    mut commands: Commands,
) {
    let name = |e: Entity, label: Option<&Label>, kind: &str| match label {
        Some(Label(l)) if !l.is_empty() => format!("{kind} '{l}' ({e})"),
        _ => format!("{kind} {e}"),
    };
    let mut first: Option<Error> = None;
    let mut fail = |what: String, r: Result<(), String>| {
        if let (Err(reason), None) = (r, first.as_ref()) {
            first = Some(Error::InvalidScene { entity: what, reason });
        }
    };
    for (e, mesh, xf, material, emissive, label) in &meshes {
        let what = name(e, label, "mesh");
        fail(what.clone(), validate::mesh(mesh));
        fail(what.clone(), xf.map_or(Ok(()), |t| validate::transform(&t.0)));
        if let Some(t) = xf {
            fail(what.clone(), validate::placed_mesh(mesh, &t.0));
        }
        fail(what.clone(), validate::material(material));
        fail(
            what,
            emissive.map_or(Ok(()), |em| validate::emission(em.radiance)),
        );
    }
    for (e, light, label) in &lights {
        fail(name(e, label, "light"), validate::light(light));
    }
    for (e, camera) in &cameras {
        fail(name(e, None, "camera"), validate::camera(camera));
    }
    if let Some(m) = medium {
        fail("the medium".into(), m.validate());
    }
    if let Some(error) = first {
        commands.insert_resource(InvalidScene(error));
    }
}
