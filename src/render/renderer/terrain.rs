//! The mesh renderer: indexed triangles with normal, height colour and grid
//! coordinates, lit in the shader, with the ground texture and the draped
//! map; draws the terrain layer.

use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

use super::PrimitiveRenderer;
use crate::render::pipeline;
use crate::scene::Mesh;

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

/// Made per plan: the mesh buffers.
pub struct TerrainDrawData {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    count: u32,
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
}

impl PrimitiveRenderer for TerrainRenderer {
    type Items = Mesh;
    type DrawData = TerrainDrawData;

    fn prepare(&self, device: &wgpu::Device, mesh: &Mesh) -> TerrainDrawData {
        let verts: Vec<Vertex> = mesh
            .vertices
            .iter()
            .map(|v| Vertex {
                pos: v.pos,
                normal: v.normal,
                colour: v.colour,
                grid: v.grid,
            })
            .collect();
        TerrainDrawData {
            vertices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("terrain vertices"),
                contents: bytemuck::cast_slice(&verts),
                usage: wgpu::BufferUsages::VERTEX,
            }),
            indices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("terrain indices"),
                contents: bytemuck::cast_slice(&mesh.indices),
                usage: wgpu::BufferUsages::INDEX,
            }),
            count: mesh.indices.len() as u32,
        }
    }

    /// The whole mesh (it has no instances to pick from).
    fn draw(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        data: &TerrainDrawData,
        _ranges: Option<&[std::ops::Range<u32>]>,
    ) {
        if data.count == 0 {
            return;
        }
        pass.set_pipeline(&self.pipeline);
        pass.set_vertex_buffer(0, data.vertices.slice(..));
        pass.set_index_buffer(data.indices.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..data.count, 0, 0..1);
    }
}
