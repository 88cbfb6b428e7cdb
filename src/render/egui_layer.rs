//! egui drawn into a render target with egui-wgpu, with no window: the
//! overlay (north arrow, scale bar, legend) and, with `--ui`, the viewer's
//! panels, so a screenshot of the whole application can be made in CI.

use super::target::RenderTarget;

/// An egui context and its wgpu renderer, kept across frames.
pub struct EguiLayer {
    pub ctx: egui::Context,
    renderer: egui_wgpu::Renderer,
}

impl EguiLayer {
    /// Predictable options (no MSAA, no dithering, fixed filtering) so that
    /// reruns are byte-identical and snapshots hold.
    pub fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> EguiLayer {
        let ctx = egui::Context::default();
        ctx.set_visuals(egui::Visuals::dark());
        EguiLayer {
            ctx,
            renderer: egui_wgpu::Renderer::new(
                device,
                format,
                egui_wgpu::RendererOptions::PREDICTABLE,
            ),
        }
    }

    /// A texture of this device for `ui`'s images (sampled texel for pixel).
    pub fn register_native_texture(
        &mut self,
        device: &wgpu::Device,
        view: &wgpu::TextureView,
    ) -> egui::TextureId {
        self.renderer
            .register_native_texture(device, view, wgpu::FilterMode::Nearest)
    }

    /// Runs `ui` a few passes so the layout settles, then paints the last
    /// pass over `target`'s current contents.
    pub fn draw(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        target: &RenderTarget,
        pixels_per_point: f32,
        mut ui: impl FnMut(&mut egui::Ui),
    ) {
        let ppp = pixels_per_point.max(0.25);
        let size = egui::vec2(target.width as f32 / ppp, target.height as f32 / ppp);
        // Deltas of every pass are applied (the font atlas comes with the first).
        let mut delta = egui::TexturesDelta::default();
        let mut shapes = Vec::new();
        for _ in 0..3 {
            let input = egui::RawInput {
                screen_rect: Some(egui::Rect::from_min_size(egui::Pos2::ZERO, size)),
                max_texture_side: Some(device.limits().max_texture_dimension_2d as usize),
                // A fixed clock: nothing animates between snapshots.
                time: Some(0.0),
                predicted_dt: 1.0 / 60.0,
                ..Default::default()
            };
            self.ctx.set_pixels_per_point(ppp);
            let mut out = self.ctx.run_ui(input, &mut ui);
            delta.append(std::mem::take(&mut out.textures_delta));
            shapes = std::mem::take(&mut out.shapes);
        }
        for (id, deltas) in &delta.set {
            for d in deltas {
                self.renderer.update_texture(device, queue, *id, d);
            }
        }
        let jobs = self.ctx.tessellate(shapes, ppp);
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [target.width, target.height],
            pixels_per_point: ppp,
        };
        let mut enc = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("egui"),
        });
        let extra = self
            .renderer
            .update_buffers(device, queue, &mut enc, &jobs, &screen);
        {
            let pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("egui"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &target.color_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Load,
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            let mut pass = pass.forget_lifetime();
            self.renderer.render(&mut pass, &jobs, &screen);
        }
        queue.submit(extra.into_iter().chain([enc.finish()]));
        for id in &delta.free {
            self.renderer.free_texture(id);
        }
        delta.clear();
    }
}
