//! The mesh renderer: indexed triangles with normal, height colour and grid
//! coordinates, lit in the shader, with the ground texture and the draped
//! map; draws the terrain layer.

use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

use super::PrimitiveRenderer;
use crate::render::pipeline;
use crate::scene::{LodView, Mesh, TerrainLod, TerrainVertex};

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Vertex {
    pos: [f32; 3],
    normal: [f32; 3],
    colour: [f32; 4],
    grid: [f32; 2],
}

/// Made once per device: the pipeline.
pub struct TerrainRenderer {
    pipeline: wgpu::RenderPipeline,
}

/// Made per terrain mesh: its buffers (the mesh's vertices then its skirts'
/// for the level of detail; the mesh's own triangles, then the LOD's tiles),
/// and the tiles to pick from per view.
pub struct TerrainDrawData {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    count: u32,
    lod: TerrainLod,
}

impl TerrainDrawData {
    /// The index ranges of the tiles `view` shows at their level (see
    /// [`TerrainLod::levels`]), in this buffer; None (the whole mesh) when
    /// it was prepared without its level of detail.
    pub fn lod_ranges(&self, view: &LodView) -> Option<Vec<std::ops::Range<u32>>> {
        if self.lod.tiles.is_empty() {
            return None;
        }
        let levels = self.lod.levels(view);
        Some(
            self.lod
                .ranges(&levels)
                .into_iter()
                .map(|r| r.start + self.count..r.end + self.count)
                .collect(),
        )
    }

    pub fn has_lod(&self) -> bool {
        !self.lod.tiles.is_empty()
    }
}

impl TerrainRenderer {
    pub fn new(
        device: &wgpu::Device,
        layout: &wgpu::PipelineLayout,
        format: wgpu::TextureFormat,
    ) -> Self {
        let attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x4, 3 => Float32x2];
        let pipeline = pipeline::create(
            device,
            layout,
            format,
            &pipeline::Spec {
                label: "terrain",
                shader: "terrain.wgsl",
                vertex_entry: "vs_terrain",
                fragment_entry: "fs_terrain",
                stride: std::mem::size_of::<Vertex>(),
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &attrs,
                blend: None,
            },
        );
        TerrainRenderer { pipeline }
    }

    /// The mesh's buffers; with `lod` also its level of detail's tiles (some
    /// milliseconds once per mesh, which the PNG paths need not pay).
    pub fn prepare_with(&self, device: &wgpu::Device, mesh: &Mesh, lod: bool) -> TerrainDrawData {
        let mut lod = if lod {
            TerrainLod::build(mesh)
        } else {
            TerrainLod::default()
        };
        let vertex = |v: &TerrainVertex| Vertex {
            pos: v.pos,
            normal: v.normal,
            colour: v.colour,
            grid: v.grid,
        };
        let verts: Vec<Vertex> = mesh
            .vertices
            .iter()
            .chain(&lod.skirt_vertices)
            .map(vertex)
            .collect();
        let mut indices = mesh.indices.clone();
        indices.extend_from_slice(&lod.indices);
        // The tiles' ranges are all a frame needs of it.
        lod.skirt_vertices = Vec::new();
        lod.indices = Vec::new();
        TerrainDrawData {
            vertices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("terrain vertices"),
                contents: bytemuck::cast_slice(&verts),
                usage: wgpu::BufferUsages::VERTEX,
            }),
            indices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("terrain indices"),
                contents: bytemuck::cast_slice(&indices),
                usage: wgpu::BufferUsages::INDEX,
            }),
            count: mesh.indices.len() as u32,
            lod,
        }
    }
}

impl PrimitiveRenderer for TerrainRenderer {
    type Items = Mesh;
    type DrawData = TerrainDrawData;

    /// The whole mesh ([`TerrainRenderer::prepare_with`] adds its level of detail).
    fn prepare(&self, device: &wgpu::Device, mesh: &Mesh) -> TerrainDrawData {
        self.prepare_with(device, mesh, false)
    }

    /// The whole mesh, or the index `ranges` of its level of detail
    /// ([`TerrainDrawData::lod_ranges`]).
    fn draw(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        data: &TerrainDrawData,
        ranges: Option<&[std::ops::Range<u32>]>,
    ) {
        if data.count == 0 {
            return;
        }
        pass.set_pipeline(&self.pipeline);
        pass.set_vertex_buffer(0, data.vertices.slice(..));
        pass.set_index_buffer(data.indices.slice(..), wgpu::IndexFormat::Uint32);
        match ranges {
            Some(rs) => {
                for r in rs {
                    pass.draw_indexed(r.clone(), 0, 0..1);
                }
            }
            None => pass.draw_indexed(0..data.count, 0, 0..1),
        }
    }
}
