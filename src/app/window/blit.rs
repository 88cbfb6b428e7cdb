//! Shows the 3D view's target in the window with a plain copy, drawn through
//! an egui paint callback into egui's own pass. As an egui image its pixels
//! went through egui-wgpu's fragment shader, whose software-filtering, wrap
//! and dithering branches a CPU rasteriser such as llvmpipe runs for every
//! pixel, used or not; on top of the central panel's fill beneath it. The copy
//! samples once (nearest, texel for pixel, at full resolution; bilinear, so a
//! motion frame at half resolution is enlarged smoothly) and writes the
//! target's bytes as they are (docs/benchmarks.md,
//! *Issue 14, session 8*).

use egui_wgpu::{CallbackResources, CallbackTrait, RenderState};

const SHADER: &str = r#"
// The target's colours are display values (sRGB-encoded, as egui's are); an
// sRGB surface wants them linear.
override SRGB_SURFACE: bool = false;

@group(0) @binding(0) var view: texture_2d<f32>;
@group(0) @binding(1) var view_sampler: sampler;

struct Out {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
};

// One triangle over the whole viewport (egui sets it to the callback's rect).
@vertex
fn vs_blit(@builtin(vertex_index) i: u32) -> Out {
    let uv = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    var o: Out;
    o.clip = vec4<f32>(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0, 0.0, 1.0);
    o.uv = uv;
    return o;
}

@fragment
fn fs_blit(i: Out) -> @location(0) vec4<f32> {
    let c = textureSample(view, view_sampler, i.uv);
    if SRGB_SURFACE {
        let lo = c.rgb / 12.92;
        let hi = pow((c.rgb + 0.055) / 1.055, vec3<f32>(2.4));
        return vec4<f32>(select(hi, lo, c.rgb <= vec3<f32>(0.04045)), 1.0);
    }
    return vec4<f32>(c.rgb, 1.0);
}
"#;

/// The copy's pipeline, made once per window and kept in egui's callback resources.
struct BlitPipeline {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    /// Bilinear, for a motion frame enlarged to the view.
    linear: wgpu::Sampler,
    /// Nearest, for a full-resolution frame, texel for pixel: the same
    /// picture, one texel fetched a pixel instead of four (no change in the
    /// window's frame time was measured on llvmpipe).
    nearest: wgpu::Sampler,
}

/// Makes the pipeline for the window's surface format.
pub(super) fn install(rs: &RenderState) {
    let device = &rs.device;
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("view blit"),
        source: wgpu::ShaderSource::Wgsl(SHADER.into()),
    });
    let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("view blit"),
        entries: &crate::render::sampled_texture(0),
    });
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("view blit"),
        bind_group_layouts: &[Some(&layout)],
        immediate_size: 0,
    });
    let srgb = [("SRGB_SURFACE", rs.target_format.is_srgb() as u32 as f64)];
    let options = wgpu::PipelineCompilationOptions {
        constants: &srgb,
        ..Default::default()
    };
    let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("view blit"),
        layout: Some(&pipeline_layout),
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs_blit"),
            compilation_options: options.clone(),
            buffers: &[],
        },
        primitive: wgpu::PrimitiveState::default(),
        depth_stencil: None,
        multisample: wgpu::MultisampleState::default(),
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some("fs_blit"),
            compilation_options: options,
            targets: &[Some(wgpu::ColorTargetState {
                format: rs.target_format,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    });
    let linear = device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some("view blit, enlarged"),
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        ..Default::default()
    });
    let nearest = device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some("view blit, texel for pixel"),
        ..Default::default()
    });
    rs.renderer.write().callback_resources.insert(BlitPipeline {
        pipeline,
        layout,
        linear,
        nearest,
    });
}

/// One target's copy onto the window: its bind group.
#[derive(Clone)]
pub(super) struct Blit {
    group: wgpu::BindGroup,
}

impl Blit {
    /// The copy of `view` (a [`crate::render::RenderTarget`]'s colour view),
    /// `enlarged` when it is smaller than the view it is shown in; None
    /// before [`install`].
    pub fn of(rs: &RenderState, view: &wgpu::TextureView, enlarged: bool) -> Option<Blit> {
        let r = rs.renderer.read();
        let p = r.callback_resources.get::<BlitPipeline>()?;
        let group = rs.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("view blit"),
            layout: &p.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(view),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Sampler(if enlarged {
                        &p.linear
                    } else {
                        &p.nearest
                    }),
                },
            ],
        });
        Some(Blit { group })
    }
}

impl CallbackTrait for Blit {
    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        pass: &mut wgpu::RenderPass<'static>,
        resources: &CallbackResources,
    ) {
        let Some(p) = resources.get::<BlitPipeline>() else {
            return;
        };
        pass.set_pipeline(&p.pipeline);
        pass.set_bind_group(0, &self.group, &[]);
        pass.draw(0..3, 0..1);
    }
}
