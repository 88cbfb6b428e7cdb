//! The point pipeline: instanced screen-space discs with a diameter in pixels,
//! for footprint centres (red) and air points (blue).

use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

use super::shaders;
use crate::scene::Point;

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Instance {
    pos: [f32; 3],
    diameter_px: f32,
    colour: [f32; 4],
}

pub struct PointRenderer {
    pipeline: wgpu::RenderPipeline,
}

pub struct PointDrawData {
    instances: Option<wgpu::Buffer>,
    count: u32,
}

impl PointRenderer {
    pub fn new(
        device: &wgpu::Device,
        layout: &wgpu::PipelineLayout,
        format: wgpu::TextureFormat,
    ) -> Self {
        let module = shaders::create(device, "points.wgsl");
        let attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32, 2 => Float32x4];
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("points"),
            layout: Some(layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_point"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<Instance>() as u64,
                    step_mode: wgpu::VertexStepMode::Instance,
                    attributes: &attrs,
                })],
            },
            primitive: wgpu::PrimitiveState {
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(super::depth_state(true)),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_point"),
                compilation_options: Default::default(),
                targets: &[Some(format.into())],
            }),
            multiview_mask: None,
            cache: None,
        });
        PointRenderer { pipeline }
    }

    pub fn prepare<'a>(
        &self,
        device: &wgpu::Device,
        points: impl Iterator<Item = &'a Point>,
    ) -> PointDrawData {
        let inst: Vec<Instance> = points
            .map(|p| Instance {
                pos: p.pos,
                diameter_px: p.diameter_px,
                colour: p.colour,
            })
            .collect();
        PointDrawData {
            count: inst.len() as u32,
            instances: (!inst.is_empty()).then(|| {
                device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("point instances"),
                    contents: bytemuck::cast_slice(&inst),
                    usage: wgpu::BufferUsages::VERTEX,
                })
            }),
        }
    }

    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>, data: &PointDrawData) {
        let Some(buf) = &data.instances else { return };
        pass.set_pipeline(&self.pipeline);
        pass.set_vertex_buffer(0, buf.slice(..));
        pass.draw(0..6, 0..data.count);
    }
}
