//! The segments renderer: one instance per segment, a six-vertex quad of a
//! width in pixels (wgpu's own lines are 1 px). Draws every segments layer:
//! the path, frustum edges, footprint outlines, the survey polygon, cells,
//! obstacle columns and the zones' volumes.

use bytemuck::{Pod, Zeroable};

use super::PrimitiveRenderer;
use crate::render::pipeline::{self, Instances};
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

pub struct LineDrawData(Instances);

impl LineRenderer {
    pub fn new(
        device: &wgpu::Device,
        layout: &wgpu::PipelineLayout,
        format: wgpu::TextureFormat,
    ) -> Self {
        let attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x4, 3 => Float32x4, 4 => Float32];
        let pipeline = pipeline::create(
            device,
            layout,
            format,
            &pipeline::Spec {
                label: "lines",
                shader: "lines.wgsl",
                vertex_entry: "vs_line",
                fragment_entry: "fs_line",
                stride: std::mem::size_of::<Instance>(),
                step_mode: wgpu::VertexStepMode::Instance,
                attributes: &attrs,
                // Translucent segments (the photo view's neighbours) fade into the scene.
                blend: Some(wgpu::BlendState::ALPHA_BLENDING),
                constants: &[],
            },
        );
        LineRenderer { pipeline }
    }
}

impl PrimitiveRenderer for LineRenderer {
    type Items = [Segment];
    type DrawData = LineDrawData;

    fn prepare(&self, device: &wgpu::Device, segments: &[Segment]) -> LineDrawData {
        let inst: Vec<Instance> = segments
            .iter()
            .map(|s| Instance {
                a: s.a,
                b: s.b,
                colour_a: s.colour_a,
                colour_b: s.colour_b,
                width_px: s.width_px,
            })
            .collect();
        LineDrawData(Instances::new(device, "line instances", &inst))
    }

    fn draw(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        data: &LineDrawData,
        ranges: Option<&[std::ops::Range<u32>]>,
    ) {
        data.0.draw(pass, &self.pipeline, ranges);
    }
}
