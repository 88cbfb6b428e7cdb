//! What the scene's pipelines share: one shader file with a vertex and a
//! fragment entry, one vertex buffer, the frame layout, depth testing and no
//! culling; and the instance buffer of the quad-per-instance primitives.

use wgpu::util::DeviceExt;

use super::shaders;

/// What differs between the terrain, line and point pipelines.
pub struct Spec<'a> {
    pub label: &'static str,
    pub shader: &'static str,
    pub vertex_entry: &'static str,
    pub fragment_entry: &'static str,
    pub stride: usize,
    pub step_mode: wgpu::VertexStepMode,
    pub attributes: &'a [wgpu::VertexAttribute],
    /// Blending of the colour output (None: replace). Opaque colours blend to themselves.
    pub blend: Option<wgpu::BlendState>,
    /// Values of the shader's override constants (by name).
    pub constants: &'a [(&'a str, f64)],
}

/// A filterable 2D float texture at `binding` and its filtering sampler at
/// `binding + 1`, for the fragment stage: the ground texture's, the draped
/// map's (twice) and the window's copy of the 3D view.
pub(crate) fn sampled_texture(binding: u32) -> [wgpu::BindGroupLayoutEntry; 2] {
    [
        wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Texture {
                sample_type: wgpu::TextureSampleType::Float { filterable: true },
                view_dimension: wgpu::TextureViewDimension::D2,
                multisampled: false,
            },
            count: None,
        },
        wgpu::BindGroupLayoutEntry {
            binding: binding + 1,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
            count: None,
        },
    ]
}

/// A triangle-list pipeline for `spec` drawing into `format` with depth.
pub fn create(
    device: &wgpu::Device,
    layout: &wgpu::PipelineLayout,
    format: wgpu::TextureFormat,
    spec: &Spec,
) -> wgpu::RenderPipeline {
    let module = shaders::create(device, spec.shader);
    let options = wgpu::PipelineCompilationOptions {
        constants: spec.constants,
        ..Default::default()
    };
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(spec.label),
        layout: Some(layout),
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some(spec.vertex_entry),
            compilation_options: options.clone(),
            buffers: &[Some(wgpu::VertexBufferLayout {
                array_stride: spec.stride as u64,
                step_mode: spec.step_mode,
                attributes: spec.attributes,
            })],
        },
        primitive: wgpu::PrimitiveState {
            topology: wgpu::PrimitiveTopology::TriangleList,
            // Both faces: quads face the camera by construction, and a view
            // from below the horizon still shows the terrain's underside.
            cull_mode: None,
            ..Default::default()
        },
        depth_stencil: Some(super::depth_state(true)),
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some(spec.fragment_entry),
            compilation_options: options.clone(),
            targets: &[Some(wgpu::ColorTargetState {
                format,
                blend: spec.blend,
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// Per-plan instances of a quad primitive (six vertices each, made in the
/// vertex shader); no buffer when there are none.
pub struct Instances {
    buffer: Option<wgpu::Buffer>,
    count: u32,
}

impl Instances {
    pub fn new<T: bytemuck::Pod>(device: &wgpu::Device, label: &str, items: &[T]) -> Instances {
        Instances {
            count: items.len() as u32,
            buffer: (!items.is_empty()).then(|| {
                device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(label),
                    contents: bytemuck::cast_slice(items),
                    usage: wgpu::BufferUsages::VERTEX,
                })
            }),
        }
    }

    /// Draws the instances as quads with `pipeline`: all, or those in
    /// `ranges` (clipped to those there are).
    pub fn draw(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        pipeline: &wgpu::RenderPipeline,
        ranges: Option<&[std::ops::Range<u32>]>,
    ) {
        let Some(buf) = &self.buffer else { return };
        let all = 0..self.count;
        let ranges = ranges.unwrap_or(std::slice::from_ref(&all));
        let mut set = false;
        for range in ranges {
            let r = range.start.min(self.count)..range.end.min(self.count);
            if r.is_empty() {
                continue;
            }
            if !set {
                pass.set_pipeline(pipeline);
                pass.set_vertex_buffer(0, buf.slice(..));
                set = true;
            }
            pass.draw(0..6, r);
        }
    }
}
