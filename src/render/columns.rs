//! The render stage's radiance columns, registered by the effects that write them: each
//! shading system fills one column (a row per visible point, or per medium segment), and
//! the tile driver and `composite` iterate whatever is registered, never naming an effect.
//!
//! A column either adds to the beauty, under one [`PathClass`] (so the classes still
//! partition the light paths, each counted by one term), or is an AOV only: written as a
//! layer of its own (`name.R`, `name.G`, `name.B`), the beauty untouched.

use bevy_ecs::component::Mutable;
use bevy_ecs::prelude::*;

use crate::Spectrum;
use crate::render::aov::PathClass;

/// Where a column's values go.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColumnRole {
    /// Into the beauty, counted under this class.
    Beauty(PathClass),
    /// Into a layer of its own, not the beauty.
    Aov,
}

/// What a column's rows belong to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rows {
    /// Row i for visible point i, weighted by the point's path weight.
    VisiblePoints,
    /// Row i for medium segment i, weighted by the segment's weight.
    Segments,
}

/// A resource that is one radiance column, W/(m² sr) before its row's weight; empty reads
/// as zero (its system did not run this tile).
pub trait Column: Resource + Component<Mutability = Mutable> + Default {
    /// The column's name: its layer's, and the report's.
    const NAME: &'static str;
    /// Where its values go.
    const ROLE: ColumnRole;
    /// What its rows belong to.
    const ROWS: Rows;
    /// The values.
    fn values(&self) -> &[Spectrum];
    /// The values, to fill or clear.
    fn values_mut(&mut self) -> &mut Vec<Spectrum>;
}

/// What a [`Radiance`](crate::render::visible::Radiance) column of visible points is: its
/// marker type names it and says where its light goes.
pub trait ColumnKind: Send + Sync + 'static {
    /// The column's name.
    const NAME: &'static str;
    /// Where its values go.
    const ROLE: ColumnRole;
}

/// One registered column: its description, and how to reach its resource.
#[derive(Clone, Copy, Debug)]
pub struct ColumnEntry {
    /// [`Column::NAME`].
    pub name: &'static str,
    /// [`Column::ROLE`].
    pub role: ColumnRole,
    /// [`Column::ROWS`].
    pub rows: Rows,
    read: fn(&World) -> &[Spectrum],
    reset: fn(&mut World),
}

impl ColumnEntry {
    /// The column's values in `world` (empty if it is not there).
    pub fn values<'w>(&self, world: &'w World) -> &'w [Spectrum] {
        (self.read)(world)
    }

    /// Empties the column in `world`, inserting it if absent.
    pub fn reset(&self, world: &mut World) {
        (self.reset)(world);
    }
}

/// Every column of the render, in registration order. A resource, built with the schedule
/// by the effects' plugins and inserted by the tile driver.
#[derive(Resource, Clone, Debug, Default)]
pub struct RadianceColumns {
    /// The columns.
    pub entries: Vec<ColumnEntry>,
}

impl RadianceColumns {
    /// Registers column `C` (once; a second registration is ignored).
    pub fn register<C: Column>(&mut self) {
        if self.entries.iter().any(|e| e.name == C::NAME) {
            return;
        }
        self.entries.push(ColumnEntry {
            name: C::NAME,
            role: C::ROLE,
            rows: C::ROWS,
            read: |w| w.get_resource::<C>().map_or(&[], |c| c.values()),
            reset: |w| match w.get_resource_mut::<C>() {
                Some(mut c) => c.values_mut().clear(),
                None => w.insert_resource(C::default()),
            },
        });
    }

    /// The AOV-only columns, in order: the extra layers a render writes.
    pub fn aov_names(&self) -> Vec<&'static str> {
        self.entries
            .iter()
            .filter(|e| e.role == ColumnRole::Aov)
            .map(|e| e.name)
            .collect()
    }
}
