//! The primitive renderers, one file each, after rerun's `re_renderer`
//! (`renderer/mod.rs`): a renderer owns its pipeline (made once per device),
//! turns one layer's primitives into draw data (its buffers, made per
//! scene) and draws that data in a pass. A layer's `scene::LayerKind` picks the
//! renderer, so a new layer of a kind there is draws with no renderer code.

mod lines;
mod points;
mod terrain;

use std::ops::Range;
use std::sync::Arc;

pub(crate) use lines::{LineDrawData, LineRenderer};
pub(crate) use points::{PointDrawData, PointRenderer};
pub(crate) use terrain::{TerrainDrawData, TerrainRenderer, TerrainVariant};

use crate::scene::{Mesh, Point, Segment};

/// What every primitive renderer does.
pub(crate) trait PrimitiveRenderer {
    /// One layer's primitives on the CPU.
    type Items: ?Sized;
    /// Their buffers on the GPU.
    type DrawData;

    fn prepare(&self, device: &wgpu::Device, items: &Self::Items) -> Self::DrawData;

    /// Draws `data`: all of it, or only the instance `ranges` given.
    fn draw(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        data: &Self::DrawData,
        ranges: Option<&[Range<u32>]>,
    );
}

/// One prepared layer's draw data, by its kind.
pub(crate) enum DrawData {
    /// Shared with the next scene on the same terrain (see `scene::MeshCache`).
    Mesh(Arc<TerrainDrawData>),
    Segments(LineDrawData),
    Points(PointDrawData),
}

/// The registry: one renderer per `scene::LayerKind`.
pub(crate) struct Renderers {
    pub mesh: TerrainRenderer,
    pub segments: LineRenderer,
    pub points: PointRenderer,
}

impl Renderers {
    /// The pipelines: the terrain's with its texture groups (`terrain_layout`),
    /// the others with the frame uniform only (`layout`).
    pub fn new(
        device: &wgpu::Device,
        layout: &wgpu::PipelineLayout,
        terrain_layout: &wgpu::PipelineLayout,
        format: wgpu::TextureFormat,
    ) -> Renderers {
        Renderers {
            mesh: TerrainRenderer::new(device, terrain_layout, format),
            segments: LineRenderer::new(device, layout, format),
            points: PointRenderer::new(device, layout, format),
        }
    }

    /// The mesh's buffers, with its level of detail's tiles when `lod`.
    pub fn prepare_mesh(&self, device: &wgpu::Device, mesh: &Mesh, lod: bool) -> DrawData {
        DrawData::Mesh(Arc::new(self.mesh.prepare_with(device, mesh, lod)))
    }

    pub fn prepare_segments(&self, device: &wgpu::Device, segments: &[Segment]) -> DrawData {
        DrawData::Segments(self.segments.prepare(device, segments))
    }

    pub fn prepare_points(&self, device: &wgpu::Device, points: &[Point]) -> DrawData {
        DrawData::Points(self.points.prepare(device, points))
    }

    /// Draws `data` with the renderer of its kind.
    pub fn draw(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        data: &DrawData,
        ranges: Option<&[Range<u32>]>,
    ) {
        match data {
            DrawData::Mesh(d) => self.mesh.draw(pass, d, ranges),
            DrawData::Segments(d) => self.segments.draw(pass, d, ranges),
            DrawData::Points(d) => self.points.draw(pass, d, ranges),
        }
    }
}
