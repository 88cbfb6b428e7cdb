//! The PNG path: draw a plan's scene (and optionally the viewer's panels)
//! into an offscreen target with the same renderer as the window, read it
//! back and write a PNG atomically.

use std::path::Path;
use std::time::{Duration, Instant};

use crate::plan::Plan;
use crate::render::camera::{Matrices, ViewCamera, ViewPreset, DEFAULT_FOV_Y_DEG};
use crate::render::context::{BackendChoice, GpuContext};
use crate::render::egui_layer::EguiLayer;
use crate::render::target::{RenderTarget, COLOR_FORMAT};
use crate::render::{overlay, FrameOptions, RenderError, Renderer};
use crate::scene::{Scene, SceneOptions};
use crate::ui::profile::{self as profile_ui, HeadlessProfile, PROFILE_HEIGHT};
use crate::ui::tools::{Tools, ToolsView, TOOLS_WIDTH};
use crate::ui::{Panels, PANEL_WIDTH};

/// Where the camera is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CameraSpec {
    /// A named view framing the survey area.
    Preset(ViewPreset),
    /// Eye and target in world (planning CRS) coordinates, vertical field of view.
    Explicit {
        eye: [f64; 3],
        target: [f64; 3],
        fov_y_deg: f32,
    },
}

impl Default for CameraSpec {
    fn default() -> Self {
        CameraSpec::Preset(ViewPreset::Iso)
    }
}

/// What to render.
#[derive(Debug, Clone, PartialEq)]
pub struct HeadlessOptions {
    pub width: u32,
    pub height: u32,
    pub camera: CameraSpec,
    /// Draw the viewer's panels on the left, the 3D view beside them.
    pub ui: bool,
    /// North arrow, scale bar, legend and caption.
    pub overlay: bool,
    pub frame: FrameOptions,
    pub scene: SceneOptions,
}

impl Default for HeadlessOptions {
    fn default() -> Self {
        HeadlessOptions {
            width: 1280,
            height: 720,
            camera: CameraSpec::default(),
            ui: false,
            overlay: true,
            frame: FrameOptions::default(),
            scene: SceneOptions::default(),
        }
    }
}

/// An RGBA8 image, rows top first.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<u8>,
}

impl Image {
    pub fn pixel(&self, x: u32, y: u32) -> [u8; 4] {
        let i = (y as usize * self.width as usize + x as usize) * 4;
        [
            self.rgba[i],
            self.rgba[i + 1],
            self.rgba[i + 2],
            self.rgba[i + 3],
        ]
    }
}

/// A rendered frame with what is needed to locate things in it.
#[derive(Debug, Clone)]
pub struct Rendered {
    pub image: Image,
    pub camera: ViewCamera,
    /// The matrices of the 3D view.
    pub matrices: Matrices,
    /// The 3D view's pixel rectangle in the image: x, y, width, height.
    pub view_px: [u32; 4],
    /// GPU time of the 3D pass plus egui and readback, as seen from the CPU.
    pub frame_time: Duration,
    /// Waypoint indices whose frustums were drawn (thinned to the view).
    pub frustums_drawn: Vec<usize>,
}

impl Rendered {
    /// Image pixel (x right, y down) of world point `p`, or None off-view.
    pub fn project_world(&self, scene: &Scene, p: [f64; 3]) -> Option<[f32; 2]> {
        let [x0, y0, w, h] = self.view_px;
        let q = self.matrices.project(scene.to_local(p), w, h)?;
        (q[0] >= 0.0 && q[1] >= 0.0 && q[0] < w as f32 && q[1] < h as f32 && q[2] <= 1.0)
            .then(|| [q[0] + x0 as f32, q[1] + y0 as f32])
    }
}

/// A device with its renderer and egui layer, reusable across images.
pub struct Headless {
    pub gpu: GpuContext,
    pub renderer: Renderer,
    egui: EguiLayer,
}

impl Headless {
    pub fn new(backend: BackendChoice, prefer_cpu: bool) -> Result<Headless, RenderError> {
        let gpu = GpuContext::new(backend, prefer_cpu)?;
        let renderer = Renderer::new(&gpu.device, &gpu.queue, COLOR_FORMAT);
        let egui = EguiLayer::new(&gpu.device, COLOR_FORMAT);
        Ok(Headless {
            gpu,
            renderer,
            egui,
        })
    }

    /// Renders `scene` (of `plan`) as `opts` asks.
    pub fn render(
        &mut self,
        plan: &Plan,
        scene: &Scene,
        opts: &HeadlessOptions,
    ) -> Result<Rendered, RenderError> {
        self.render_with_profile(plan, scene, opts, None)
    }

    /// As [`Headless::render`]; with `opts.ui` and a `profile`, the viewer's
    /// profile panel below the 3D view too, its cursor marked in 3D.
    pub fn render_with_profile(
        &mut self,
        plan: &Plan,
        scene: &Scene,
        opts: &HeadlessOptions,
        profile: Option<&HeadlessProfile>,
    ) -> Result<Rendered, RenderError> {
        let (dev, queue) = (&self.gpu.device, &self.gpu.queue);
        let ppp = (opts.height as f32 / 900.0).max(1.0);
        // The viewer's two panels: the left one and the tools on the right.
        let (panel_px, tools_px) = if opts.ui {
            let px = |w: f32| (w * ppp).round() as u32;
            (px(PANEL_WIDTH), px(TOOLS_WIDTH))
        } else {
            (0, 0)
        };
        let profile = profile.filter(|_| opts.ui);
        let profile_px = if profile.is_some() {
            (PROFILE_HEIGHT * ppp).round() as u32
        } else {
            0
        };
        if opts.ui && (opts.width < panel_px + tools_px + 64 || opts.height < profile_px + 64) {
            return Err(RenderError::Size {
                width: opts.width,
                height: opts.height,
                max: dev.limits().max_texture_dimension_2d,
            });
        }
        let view_w = opts.width - panel_px - tools_px;
        let view_h = opts.height - profile_px;
        let aspect = view_w as f32 / view_h.max(1) as f32;
        let camera = match opts.camera {
            CameraSpec::Preset(p) => ViewCamera::preset(p, scene, aspect),
            CameraSpec::Explicit {
                eye,
                target,
                fov_y_deg,
            } => ViewCamera {
                eye: scene.to_local(eye),
                target: scene.to_local(target),
                up: [0.0, 0.0, 1.0],
                fov_y_deg: if fov_y_deg > 0.0 {
                    fov_y_deg
                } else {
                    DEFAULT_FOV_Y_DEG
                },
            },
        };
        let start = Instant::now();
        self.renderer.options = opts.frame;
        self.renderer.prepare(scene);
        let target = RenderTarget::new(dev, opts.width, opts.height)?;
        if opts.ui {
            let view = RenderTarget::new(dev, view_w, view_h)?;
            self.renderer.render(&view, &camera);
            let mut enc = dev.create_command_encoder(&Default::default());
            enc.copy_texture_to_texture(
                view.color.as_image_copy(),
                wgpu::TexelCopyTextureInfo {
                    texture: &target.color,
                    mip_level: 0,
                    origin: wgpu::Origin3d {
                        x: panel_px,
                        y: 0,
                        z: 0,
                    },
                    aspect: wgpu::TextureAspect::All,
                },
                view.color.size(),
            );
            queue.submit([enc.finish()]);
        } else {
            self.renderer.render(&target, &camera);
        }
        let matrices = self.renderer.matrices(&camera, view_w, view_h);
        let frustums_drawn = self.renderer.drawn_frustums(&camera, view_w, view_h);
        if opts.ui || opts.overlay {
            let mut panels = opts.ui.then(|| {
                Panels::new(
                    plan,
                    &opts.scene,
                    opts.frame.contours,
                    match opts.camera {
                        CameraSpec::Preset(p) => p,
                        CameraSpec::Explicit { .. } => ViewPreset::Iso,
                    },
                )
            });
            let mut tools = opts
                .ui
                .then(|| (Tools::new(plan), ToolsView::of_plan(plan)));
            let caption = caption(plan, opts);
            let overlay_on = opts.overlay;
            let series = profile.map(|p| {
                p.profile
                    .series()
                    .thinned(crate::analysis::profile::PROFILE_DRAW_POINTS)
            });
            self.egui.draw(dev, queue, &target, ppp, |ui| {
                let full = ui.max_rect();
                let rect = egui::Rect::from_min_max(
                    egui::pos2(full.min.x + panel_px as f32 / ppp, full.min.y),
                    egui::pos2(
                        full.max.x - tools_px as f32 / ppp,
                        full.max.y - profile_px as f32 / ppp,
                    ),
                );
                if let Some(p) = panels.as_mut() {
                    let _ = p.show(ui);
                }
                if let Some((t, v)) = tools.as_mut() {
                    let _ = t.show_panel(ui, v);
                }
                if let (Some(hp), Some(ser)) = (profile, &series) {
                    let cursor = hp.cursor_m.and_then(|d| hp.profile.point_at(d));
                    let linked = profile_ui::Linked {
                        cursor,
                        photo: None,
                    };
                    egui::Panel::bottom("terracover-profile")
                        .exact_size(PROFILE_HEIGHT)
                        .resizable(false)
                        .show(ui, |ui| {
                            profile_ui::show(ui, &hp.profile, ser, &hp.datum, linked, None);
                        });
                    if let Some(c) = cursor {
                        let to_screen = |p: [f32; 3]| {
                            matrices
                                .project(p, view_w, view_h)
                                .map(|q| rect.min + egui::vec2(q[0], q[1]) / ppp)
                        };
                        profile_ui::paint_marker(ui.painter(), scene, c, to_screen);
                    }
                }
                if overlay_on {
                    overlay::paint(ui.painter(), rect, ppp, scene, &camera, &matrices, &caption);
                }
            });
        }
        let rgba = target.read_rgba(dev, queue)?;
        Ok(Rendered {
            image: Image {
                width: opts.width,
                height: opts.height,
                rgba,
            },
            camera,
            matrices,
            view_px: [panel_px, 0, view_w, view_h],
            frame_time: start.elapsed(),
            frustums_drawn,
        })
    }
}

fn caption(plan: &Plan, opts: &HeadlessOptions) -> String {
    if opts.width < 480 {
        return String::new();
    }
    format!(
        "{} waypoints · {} lines · d = {:.1} m · GSD {:.2} cm/px",
        plan.stats.waypoints, plan.stats.lines, plan.params.distance_m, plan.params.gsd_cm
    )
}

/// PNG bytes of `img` (RGBA, 8 bit).
pub fn encode_png(img: &Image) -> Result<Vec<u8>, RenderError> {
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    use image::{ExtendedColorType, ImageEncoder};
    // image's encoder asserts the buffer's size; a wrong one is an error here.
    if img.rgba.len() as u64 != u64::from(img.width) * u64::from(img.height) * 4 {
        return Err(RenderError::Png(format!(
            "{} bytes for a {}×{} RGBA image",
            img.rgba.len(),
            img.width,
            img.height
        )));
    }
    let mut out = Vec::new();
    // Fast, one filter for all rows: a 1080p PNG should not take longer than the frame.
    PngEncoder::new_with_quality(&mut out, CompressionType::Fast, FilterType::Sub)
        .write_image(&img.rgba, img.width, img.height, ExtendedColorType::Rgba8)
        .map_err(|e| RenderError::Png(e.to_string()))?;
    Ok(out)
}

/// Reads an RGBA (or RGB) 8-bit PNG.
pub fn decode_png(bytes: &[u8]) -> Result<Image, RenderError> {
    use image::DynamicImage;
    let img = image::load_from_memory_with_format(bytes, image::ImageFormat::Png)
        .map_err(|e| RenderError::Png(e.to_string()))?;
    let (width, height) = (img.width(), img.height());
    let rgba = match img {
        DynamicImage::ImageRgba8(b) => b.into_raw(),
        DynamicImage::ImageRgb8(b) => b
            .into_raw()
            .chunks(3)
            .flat_map(|c| [c[0], c[1], c[2], 255])
            .collect(),
        other => {
            return Err(RenderError::Png(format!(
                "unsupported PNG colour type {:?}",
                other.color()
            )))
        }
    };
    Ok(Image {
        width,
        height,
        rgba,
    })
}

/// Writes `img` to `path` as a PNG, atomically (temporary file, then rename).
pub fn write_png(path: &Path, img: &Image) -> Result<(), RenderError> {
    let bytes = encode_png(img)?;
    crate::atomic::write(path, &bytes).map_err(|source| RenderError::Io {
        path: path.display().to_string(),
        source,
    })
}
