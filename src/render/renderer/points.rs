//! The point pipeline: instanced screen-space discs with a diameter in pixels,
//! for footprint centres (red) and air points (blue).

use bytemuck::{Pod, Zeroable};

use super::pipeline::{self, Instances};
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
            },
        );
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
        PointDrawData(Instances::new(device, "point instances", &inst))
    }

    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>, data: &PointDrawData) {
        data.0.draw(pass, &self.pipeline);
    }
}
