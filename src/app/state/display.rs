//! What the scene shows of the plan: the display options and the heat map
//! draped on the terrain (no re-plan: the mesh and map are re-used).

use crate::analysis::raster::OverlayKind;
use crate::scene::{self, Legend, SceneOptions};

use super::ViewerState;

impl ViewerState {
    /// The heat map draped on the terrain (None: heights).
    pub fn overlay(&self) -> Option<OverlayKind> {
        self.overlay
    }

    /// Chooses the heat map draped on the terrain (None: heights).
    pub fn set_overlay(&mut self, overlay: Option<OverlayKind>) {
        if overlay != self.overlay {
            self.overlay = overlay;
            self.show_overlay();
        }
    }

    /// Sets the display options. A toggle (a layer, the wireframe) only
    /// flags the scene shown, which has every layer built; other options
    /// rebuild it (no re-plan: the mesh comes from the cache, the map is
    /// re-used).
    pub fn set_scene_options(&mut self, opts: SceneOptions) {
        if opts == self.scene_options {
            return;
        }
        let same_build = opts.same_build(&self.scene_options);
        self.scene_options = opts;
        if same_build {
            if let Some(scene) = self.scene.as_mut() {
                scene.show_as(&self.scene_options);
                self.scene_version += 1;
                return;
            }
        }
        let Some(plan) = &self.plan else {
            return;
        };
        let scene = self.scene_of(plan, self.plan_terrain());
        if self
            .map
            .as_ref()
            .is_some_and(|m| m.1.size != scene.terrain.size)
        {
            self.map = None; // another resolution: drape again
        }
        self.scene = Some(scene);
        self.show_overlay();
        self.scene_version += 1;
    }

    /// Puts the chosen map (or the heights) on the scene's terrain: the kept
    /// map if it is the one, else draped now from the kept coverage grid.
    pub(super) fn show_overlay(&mut self) {
        if self.scene.is_none() {
            return;
        }
        let plain = self.mesh_of(self.plan_terrain());
        let Some(scene) = self.scene.as_mut() else {
            return;
        };
        let kept = self
            .map
            .as_ref()
            .filter(|m| Some(m.0) == self.overlay)
            .map(|m| (m.1.clone(), m.2.clone()));
        match (self.overlay, kept, &self.coverage) {
            (Some(_), Some((mesh, legend)), _) => {
                scene.terrain = mesh;
                scene.legend = legend;
            }
            (Some(kind), None, Some(c)) => {
                scene.terrain = plain;
                scene::drape_coverage(scene, &c.grid, kind);
                self.map = Some((kind, scene.terrain.clone(), scene.legend.clone()));
            }
            // No map, or not analysed yet: heights (until the analysis is back).
            _ => {
                scene.terrain = plain;
                scene.legend = Legend::Height;
            }
        }
        self.scene_version += 1;
    }
}
