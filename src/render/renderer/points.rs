//! The points renderer: instanced screen-space discs with a diameter in
//! pixels, for every points layer (footprint centres, air points).

use bytemuck::{Pod, Zeroable};

use super::PrimitiveRenderer;
use crate::render::pipeline::{self, Instances};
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

pub struct PointDrawData(Instances);

impl PointRenderer {
    pub fn new(
        device: &wgpu::Device,
        layout: &wgpu::PipelineLayout,
        format: wgpu::TextureFormat,
    ) -> Self {
        let attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32, 2 => Float32x4];
        let pipeline = pipeline::create(
            device,
            layout,
            format,
            &pipeline::Spec {
                label: "points",
                shader: "points.wgsl",
                vertex_entry: "vs_point",
                fragment_entry: "fs_point",
                stride: std::mem::size_of::<Instance>(),
                step_mode: wgpu::VertexStepMode::Instance,
                attributes: &attrs,
                blend: None,
                constants: &[],
            },
        );
        PointRenderer { pipeline }
    }
}

impl PrimitiveRenderer for PointRenderer {
    type Items = [Point];
    type DrawData = PointDrawData;

    fn prepare(&self, device: &wgpu::Device, points: &[Point]) -> PointDrawData {
        let inst: Vec<Instance> = points
            .iter()
            .map(|p| Instance {
                pos: p.pos,
                diameter_px: p.diameter_px,
                colour: p.colour,
            })
            .collect();
        PointDrawData(Instances::new(device, "point instances", &inst))
    }

    fn draw(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        data: &PointDrawData,
        ranges: Option<&[std::ops::Range<u32>]>,
    ) {
        data.0.draw(pass, &self.pipeline, ranges);
    }
}
