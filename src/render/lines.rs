//! The line pipeline: one instance per segment, a six-vertex quad of a width
//! in pixels (wgpu's own lines are 1 px). Used for the path, frustum edges,
//! footprint outlines, the survey polygon and its cells.

use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

use super::shaders;
use crate::scene::Segment;

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Instance {
    a: [f32; 3],
    b: [f32; 3],
    colour_a: [f32; 4],
    colour_b: [f32; 4],
    width_px: f32,
}

pub struct LineRenderer {
    pipeline: wgpu::RenderPipeline,
}

pub struct LineDrawData {
    instances: Option<wgpu::Buffer>,
    count: u32,
}

impl LineRenderer {
    pub fn new(
        device: &wgpu::Device,
        layout: &wgpu::PipelineLayout,
        format: wgpu::TextureFormat,
    ) -> Self {
        let module = shaders::create(device, "lines.wgsl");
        let attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x4, 3 => Float32x4, 4 => Float32];
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("lines"),
            layout: Some(layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_line"),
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
                entry_point: Some("fs_line"),
                compilation_options: Default::default(),
                targets: &[Some(format.into())],
            }),
            multiview_mask: None,
            cache: None,
        });
        LineRenderer { pipeline }
    }

    pub fn prepare<'a>(
        &self,
        device: &wgpu::Device,
        segments: impl Iterator<Item = &'a Segment>,
    ) -> LineDrawData {
        let inst: Vec<Instance> = segments
            .map(|s| Instance {
                a: s.a,
                b: s.b,
                colour_a: s.colour_a,
                colour_b: s.colour_b,
                width_px: s.width_px,
            })
            .collect();
        LineDrawData {
            count: inst.len() as u32,
            instances: (!inst.is_empty()).then(|| {
                device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("line instances"),
                    contents: bytemuck::cast_slice(&inst),
                    usage: wgpu::BufferUsages::VERTEX,
                })
            }),
        }
    }

    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>, data: &LineDrawData) {
        let Some(buf) = &data.instances else { return };
        pass.set_pipeline(&self.pipeline);
        pass.set_vertex_buffer(0, buf.slice(..));
        pass.draw(0..6, 0..data.count);
    }
}
