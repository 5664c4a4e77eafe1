//! Stages and their clocks: every system added to a render set goes in through [`stage`],
//! which wraps it in [`Timed`], so it reports its wall time to [`StageTimes`] keyed by its
//! identity (the system's type and its set; the name is for display only). A stage a user
//! swaps in with [`Stages::replace_stage`] or adds with [`Stages::add_stage`] is timed the
//! same way, with nothing to write in the report.
//!
//! The wrapper keeps the system's default sets, so ordering (`.after(build_photon_map::<Caustic>)`)
//! and removal (`remove_systems_in_set(direct_light, …)`) still name the system itself.

use std::any::TypeId;
use std::time::{Duration, Instant};

use bevy_ecs::change_detection::{CheckChangeTicks, Tick};
use bevy_ecs::prelude::*;
use bevy_ecs::schedule::{
    InternedSystemSet, ScheduleCleanupPolicy, ScheduleConfigs, ScheduleError, SystemSet,
};
use bevy_ecs::system::{
    IntoSystem, RunSystemError, ScheduleSystem, System, SystemAccess, SystemIn, SystemStateFlags,
};
use bevy_ecs::utils::prelude::DebugName;
use bevy_ecs::world::{DeferredWorld, unsafe_world_cell::UnsafeWorldCell};

use crate::util::report::{StageKey, StageTimes};

/// A system that measures each of its runs and adds the time to [`StageTimes`] when its
/// deferred buffers are applied (at the schedule's next sync point after the run, or its
/// end). Every stage is flagged deferred for that, so the executor puts a sync point after
/// each: a stage's commands apply before the next stage runs.
pub struct Timed<S: System<In = (), Out = ()>> {
    inner: S,
    set: InternedSystemSet,
    name: String,
    /// Time of the runs not yet recorded; `None` when it has not run since.
    pending: Option<Duration>,
}

impl<S: System<In = (), Out = ()>> Timed<S> {
    /// `system`, timed as a stage of `set`, shown as `name`.
    pub fn new(system: S, set: impl SystemSet, name: String) -> Self {
        Self {
            inner: system,
            set: set.intern(),
            name,
            pending: None,
        }
    }

    /// The key its time goes under.
    fn key(&self) -> StageKey {
        StageKey {
            system: self.inner.system_type(),
            set: self.set,
        }
    }
}

impl<S: System<In = (), Out = ()>> System for Timed<S> {
    type In = ();
    type Out = ();

    fn name(&self) -> DebugName {
        self.inner.name()
    }

    fn system_type(&self) -> TypeId {
        self.inner.system_type()
    }

    fn flags(&self) -> SystemStateFlags {
        // Deferred, so the executor hands it the world after the run to record its time.
        self.inner.flags() | SystemStateFlags::DEFERRED
    }

    unsafe fn run_unsafe(
        &mut self,
        input: SystemIn<'_, Self>,
        world: UnsafeWorldCell,
    ) -> Result<(), RunSystemError> {
        let start = Instant::now();
        // SAFETY: the caller upholds `run_unsafe`'s contract for this system's access, which
        // is exactly the inner system's (`initialize` returns it unchanged).
        let out = unsafe { self.inner.run_unsafe(input, world) };
        // A run skipped for its parameters did not run: it is not a stage's time.
        if out.is_ok() {
            *self.pending.get_or_insert(Duration::ZERO) += start.elapsed();
        }
        out
    }

    fn apply_deferred(&mut self, world: &mut World) {
        self.inner.apply_deferred(world);
        if let Some(elapsed) = self.pending.take() {
            let key = self.key();
            world
                .get_resource_or_init::<StageTimes>()
                .record(key, &self.name, elapsed);
        }
    }

    fn queue_deferred(&mut self, mut world: DeferredWorld) {
        self.inner.queue_deferred(world.reborrow());
        if let Some(elapsed) = self.pending.take() {
            let key = self.key();
            if let Some(mut times) = world.get_resource_mut::<StageTimes>() {
                times.record(key, &self.name, elapsed);
            }
        }
    }

    fn initialize(&mut self, world: &mut World) -> SystemAccess {
        world.init_resource::<StageTimes>();
        self.inner.initialize(world)
    }

    fn check_change_tick(&mut self, check: CheckChangeTicks) {
        self.inner.check_change_tick(check);
    }

    fn default_system_sets(&self) -> Vec<InternedSystemSet> {
        self.inner.default_system_sets()
    }

    fn get_last_run(&self) -> Tick {
        self.inner.get_last_run()
    }

    fn set_last_run(&mut self, last_run: Tick) {
        self.inner.set_last_run(last_run);
    }
}

/// `system` as a timed stage of `set`: what every stage is added to a schedule as. The
/// report shows it by its function's name without module paths (`emit_photons<Global>`).
pub fn stage<M, S: IntoSystem<(), (), M>>(
    set: impl SystemSet + Clone,
    system: S,
) -> ScheduleConfigs<ScheduleSystem> {
    let name = short_name(std::any::type_name::<S>());
    Timed::new(IntoSystem::into_system(system), set.clone(), name).in_set(set)
}

/// `type_name` without module paths, and a closure shown by the function that made it:
/// `a::b::f<c::G, H>` is `f<G, H>`, `a::render_tiles::{{closure}}` is `render_tiles`.
pub fn short_name(full: &str) -> String {
    let full = full.replace("::{{closure}}", "");
    let mut out = String::with_capacity(full.len());
    let mut token = String::new();
    let flush = |token: &mut String, out: &mut String| {
        out.push_str(token.rsplit("::").next().unwrap_or(token));
        token.clear();
    };
    for c in full.chars() {
        if c.is_alphanumeric() || c == '_' || c == ':' {
            token.push(c);
        } else {
            flush(&mut token, &mut out);
            out.push(c);
        }
    }
    flush(&mut token, &mut out);
    out
}

/// Adding and swapping stages, each timed ([`stage`]).
pub trait Stages {
    /// Adds `system` as a stage of `set`.
    fn add_stage<M>(&mut self, set: impl SystemSet + Clone, system: impl IntoSystem<(), (), M>) -> &mut Self;

    /// Removes the systems of `old` (a system or a set) and adds `new` as a stage of `set`:
    /// one call swaps a stage for another.
    fn replace_stage<M, N>(
        &mut self,
        world: &mut World,
        old: impl bevy_ecs::schedule::IntoSystemSet<M>,
        set: impl SystemSet + Clone,
        new: impl IntoSystem<(), (), N>,
    ) -> Result<&mut Self, ScheduleError>;
}

impl Stages for Schedule {
    fn add_stage<M>(&mut self, set: impl SystemSet + Clone, system: impl IntoSystem<(), (), M>) -> &mut Self {
        self.add_systems(stage(set, system))
    }

    fn replace_stage<M, N>(
        &mut self,
        world: &mut World,
        old: impl bevy_ecs::schedule::IntoSystemSet<M>,
        set: impl SystemSet + Clone,
        new: impl IntoSystem<(), (), N>,
    ) -> Result<&mut Self, ScheduleError> {
        self.remove_systems_in_set(old, world, ScheduleCleanupPolicy::RemoveSystemsOnly)?;
        Ok(self.add_stage(set, new))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_names_drop_module_paths() {
        assert_eq!(short_name("a::b::f<c::G, H>"), "f<G, H>");
        assert_eq!(short_name("x::render_tiles::{{closure}}"), "render_tiles");
        assert_eq!(short_name("plain"), "plain");
    }
}
