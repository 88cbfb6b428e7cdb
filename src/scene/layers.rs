//! The scene as a list of layers: each drawn thing (terrain, polygon, path,
//! frustums, ...) is a [`Layer`] with an id, a visibility flag and its
//! primitives, and [`LAYERS`] is the one table of what each id is: its UI
//! label, its kind and where it comes in the draw order. The toggles are a
//! [`Visibility`] keyed by id, shared by the UI, the scene options and the
//! renderer.
//!
//! A new drawn layer is a variant here with its row in [`LAYERS`] and its
//! producer in [`super::build_with_mesh`]; the renderer draws it by its kind
//! and the display panel shows its toggle by its label.

use super::{FrustumGroup, Point, Segment};

/// The drawn layers, in the order of the display panel's toggles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum LayerId {
    /// The terrain mesh (built either way: bounds and picking use it).
    Terrain,
    /// The survey polygon, its holes and parts, and the no-fly zones' outlines.
    Polygon,
    /// Footprint centres (red).
    Centres,
    /// Air points (blue).
    Air,
    Path,
    Frustums,
    /// Footprint outlines on the ground, for the waypoints that get a frustum.
    Footprints,
    Cells,
    /// The obstacle surface (`--obstacles`) as green columns where it stands
    /// above the terrain.
    Obstacles,
    /// The no-fly zones' translucent volumes; shown with the polygon.
    Zones,
}

/// What a layer holds, and so which primitive renderer draws it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LayerKind {
    /// Screen-space discs ([`Point`]).
    Points,
    /// Quads of a width in pixels ([`Segment`]).
    Segments,
    /// A lit triangle mesh ([`super::Mesh`]).
    Mesh,
}

/// One row of [`LAYERS`].
#[derive(Debug, Clone, Copy)]
pub struct LayerInfo {
    pub id: LayerId,
    /// The toggle's label in the display panel.
    pub label: &'static str,
    pub kind: LayerKind,
    /// Whose toggle shows it: its own, or (the zones' volumes) another's.
    pub toggle: LayerId,
    /// Its place in the draw order: the terrain, the lines on it, each
    /// footprint over its frustum's ground edge (later draws win depth ties),
    /// the path, the translucent zones after the lines they may cover, and
    /// the points last.
    pub draw_rank: u8,
    /// For the frustums and footprints: each [`FrustumGroup`]'s own range of
    /// the layer's segments, by which the renderer thins them per view.
    pub thinned_by: Option<fn(&FrustumGroup) -> &std::ops::Range<usize>>,
}

const fn row(id: LayerId, label: &'static str, kind: LayerKind, draw_rank: u8) -> LayerInfo {
    LayerInfo {
        id,
        label,
        kind,
        toggle: id,
        draw_rank,
        thinned_by: None,
    }
}

/// Every layer, in [`LayerId`] order (the display panel's).
pub const LAYERS: [LayerInfo; 10] = [
    row(LayerId::Terrain, "terrain", LayerKind::Mesh, 0),
    row(LayerId::Polygon, "polygon", LayerKind::Segments, 1),
    row(LayerId::Centres, "centres", LayerKind::Points, 8),
    row(LayerId::Air, "air points", LayerKind::Points, 9),
    row(LayerId::Path, "path", LayerKind::Segments, 6),
    LayerInfo {
        thinned_by: Some(|g| &g.frustum),
        ..row(LayerId::Frustums, "frustums", LayerKind::Segments, 4)
    },
    LayerInfo {
        thinned_by: Some(|g| &g.footprint),
        ..row(LayerId::Footprints, "footprints", LayerKind::Segments, 5)
    },
    row(LayerId::Cells, "cells", LayerKind::Segments, 2),
    row(LayerId::Obstacles, "obstacles", LayerKind::Segments, 3),
    LayerInfo {
        toggle: LayerId::Polygon,
        // Translucent, so after the lines they may cover; the points still
        // come last, as they always did.
        ..row(LayerId::Zones, "no-fly volumes", LayerKind::Segments, 7)
    },
];

impl LayerId {
    /// Every id, in the table's order.
    pub const ALL: [LayerId; LAYERS.len()] = {
        let mut ids = [LayerId::Terrain; LAYERS.len()];
        let mut k = 0;
        while k < LAYERS.len() {
            ids[k] = LAYERS[k].id;
            k += 1;
        }
        ids
    };

    /// Its row of [`LAYERS`].
    pub fn info(self) -> &'static LayerInfo {
        &LAYERS[self as usize]
    }

    pub fn label(self) -> &'static str {
        self.info().label
    }

    pub fn kind(self) -> LayerKind {
        self.info().kind
    }

    /// The layers with a toggle of their own, in the panel's order.
    pub fn toggles() -> impl Iterator<Item = LayerId> {
        LAYERS.iter().filter(|l| l.toggle == l.id).map(|l| l.id)
    }
}

/// The layer toggles, keyed by [`LayerId`]: all on by default.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Visibility([bool; LAYERS.len()]);

impl Default for Visibility {
    fn default() -> Self {
        Visibility([true; LAYERS.len()])
    }
}

impl Visibility {
    /// Only `ids` on.
    pub fn only(ids: &[LayerId]) -> Visibility {
        let mut v = Visibility([false; LAYERS.len()]);
        for &id in ids {
            v[id] = true;
        }
        v
    }

    /// These toggles with `ids` off.
    pub fn without(mut self, ids: &[LayerId]) -> Visibility {
        for &id in ids {
            self[id] = false;
        }
        self
    }

    /// Whether layer `id` is shown: its toggle's state.
    pub fn shows(&self, id: LayerId) -> bool {
        self[id.info().toggle]
    }
}

impl std::ops::Index<LayerId> for Visibility {
    type Output = bool;
    fn index(&self, id: LayerId) -> &bool {
        &self.0[id as usize]
    }
}

impl std::ops::IndexMut<LayerId> for Visibility {
    fn index_mut(&mut self, id: LayerId) -> &mut bool {
        &mut self.0[id as usize]
    }
}

/// A layer's primitives.
#[derive(Debug, Clone)]
pub enum LayerData {
    Points(Vec<Point>),
    Segments(Vec<Segment>),
    /// The scene's own terrain mesh, [`super::Scene::terrain`]: a fact of
    /// the scene (bounds, picking and the draped map use it, shown or not)
    /// that this layer draws.
    Terrain,
}

impl LayerData {
    pub fn kind(&self) -> LayerKind {
        match self {
            LayerData::Points(_) => LayerKind::Points,
            LayerData::Segments(_) => LayerKind::Segments,
            LayerData::Terrain => LayerKind::Mesh,
        }
    }
}

/// One drawn layer of a scene.
#[derive(Debug, Clone)]
pub struct Layer {
    pub id: LayerId,
    pub visible: bool,
    pub data: LayerData,
}

impl Layer {
    /// Its segments (none for another kind).
    pub fn segments(&self) -> &[Segment] {
        match &self.data {
            LayerData::Segments(s) => s,
            _ => &[],
        }
    }

    /// Its points (none for another kind).
    pub fn points(&self) -> &[Point] {
        match &self.data {
            LayerData::Points(p) => p,
            _ => &[],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_is_in_id_order_and_ranks_are_a_permutation() {
        for (k, l) in LAYERS.iter().enumerate() {
            assert_eq!(l.id as usize, k, "{:?}", l.id);
        }
        let mut ranks: Vec<u8> = LAYERS.iter().map(|l| l.draw_rank).collect();
        ranks.sort();
        assert_eq!(ranks, (0..LAYERS.len() as u8).collect::<Vec<_>>());
        // A toggle belongs to a layer that has its own.
        for l in &LAYERS {
            assert_eq!(l.toggle.info().toggle, l.toggle);
        }
    }

    #[test]
    fn zones_follow_the_polygon_toggle() {
        let v = Visibility::default().without(&[LayerId::Polygon]);
        assert!(!v.shows(LayerId::Zones) && v.shows(LayerId::Path));
        assert!(!LayerId::toggles().any(|id| id == LayerId::Zones));
    }
}
