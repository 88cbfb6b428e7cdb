//! The wgpu renderer: one draw path into an offscreen [`RenderTarget`], for
//! the window and for headless PNGs alike, so CI sees the pixels a user sees.
//!
//! One renderer per primitive kind (mesh, segments, points; see `renderer/`),
//! each split into a long-lived part (pipeline) and per-layer draw data
//! (buffers, rebuilt by [`Renderer::prepare`] from the scene's layers); each
//! frame queues the shown layers' draws in the scene's order
//! (`view_builder.rs`). One frame uniform at group 0, binding 0
//! ([`frame::FrameUniform`]), mirrored in `shaders/frame.wgsl`.
//!
//! ```no_run
//! # fn main() -> Result<(), terracover::render::RenderError> {
//! # let scene: terracover::scene::Scene = todo!();
//! use terracover::render::{camera::{ViewCamera, ViewPreset}, context::*, target::*, Renderer};
//! let gpu = GpuContext::new(BackendChoice::Auto, false)?;
//! let mut r = Renderer::new(&gpu.device, &gpu.queue, COLOR_FORMAT);
//! r.prepare(&scene);
//! let target = RenderTarget::new(&gpu.device, 640, 480)?;
//! r.render(&target, &ViewCamera::preset(ViewPreset::Iso, &scene, 640.0 / 480.0));
//! let rgba = target.read_rgba(&gpu.device, &gpu.queue)?;
//! # Ok(()) }
//! ```

pub mod camera;
pub mod context;
mod drape;
pub mod egui_layer;
pub mod frame;
mod ground;
pub mod mask;
pub mod overlay;
mod pipeline;
mod renderer;
pub mod shaders;
pub mod target;
mod view_builder;

use std::ops::Range;
use std::sync::Arc;

pub use camera::{Matrices, ViewCamera, ViewPreset};
pub use context::{BackendChoice, GpuContext};
pub use frame::FrameUniform;
pub use target::RenderTarget;

pub(crate) use pipeline::sampled_texture;

use crate::scene::{Bounds, FrustumGroup, LayerData, LayerId, LodView, Mesh, PhotoOrder, Scene};
use renderer::{DrawData, Renderers, TerrainDrawData, TerrainVariant};
use view_builder::ViewBuilder;

/// Errors of the renderer; each says the cause and what to do.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error("no graphics adapter found for backend {backends}; without a GPU install Mesa's software rasteriser (Debian: apt-get install {packages}), or try another --backend (auto, gl, vulkan)")]
    NoAdapter {
        backends: String,
        packages: &'static str,
    },
    #[error("the adapter {adapter} refused a device: {msg}")]
    Device { adapter: String, msg: String },
    #[error("image size {width}×{height} is not possible: each side must be between 1 and {max} pixels on this adapter")]
    Size { width: u32, height: u32, max: u32 },
    #[error("reading the image back from the GPU failed: {0}")]
    Readback(String),
    #[error("encoding the PNG failed: {0}")]
    Png(String),
    #[error("writing {path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
}

/// What colours the terrain.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TerrainColour {
    /// The mesh's vertex colours: the height ramp or a draped map.
    #[default]
    Vertex,
    /// A procedural ground texture fixed to the ground, with detail down to the
    /// pixel, for synthetic photos that a feature detector can match.
    Texture,
    /// The local ground coordinates, fract(x, y, z in metres) as RGB, unlit:
    /// lets a test read where each pixel's ray meets the drawn terrain.
    Coordinates,
    /// The ground texture ([`Renderer::set_ground_texture`], e.g. an
    /// orthophoto), unlit (a photo has its own shading); the procedural
    /// texture where it is transparent.
    Map,
}

/// Per-frame choices that are not the camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameOptions {
    /// Hard edges and fixed parameters, for snapshots.
    pub deterministic: bool,
    /// Background colour (sRGB).
    pub clear: [f64; 4],
    /// Contour lines on the terrain.
    pub contours: bool,
    pub terrain_colour: TerrainColour,
}

/// The viewer's terrain level of detail: triangles of up to this many
/// pixels on screen (a close-up keeps the whole mesh's; a 10⁷-cell crop
/// seen whole draws under a third of them; docs/benchmarks.md, *Viewer*).
pub const VIEWER_LOD_PX: f32 = 8.0;

/// The viewer's terrain level of detail while the view moves, in the
/// motion target's pixels (half the view's): on the bundled scene's iso view
/// 21 768 triangles instead of 53 306, the 3D pass 10–11 ms instead of
/// 14–20 on llvmpipe, and the half-resolution picture the same but for some
/// 0.1 % of its pixels (docs/benchmarks.md, *Issue 14, session 9*).
pub const VIEWER_MOTION_LOD_PX: f32 = 16.0;

/// The viewer's photo points: every 2^m-th photo of every 2^m-th line, the
/// smallest m that keeps them this many pixels apart at the area's nearest
/// point (a 7 px disc and a gap as wide; the frustums keep 48 px). Farther,
/// and foreshortened, they pile into a carpet where no photo can be told
/// apart, and each still costs a quad on a CPU rasteriser (docs/benchmarks.md,
/// *Viewer*).
pub const VIEWER_POINT_GAP_PX: f32 = 12.0;

impl Default for FrameOptions {
    fn default() -> Self {
        FrameOptions {
            deterministic: true,
            clear: [0.13, 0.15, 0.18, 1.0],
            contours: true,
            terrain_colour: TerrainColour::Vertex,
        }
    }
}

pub(crate) fn depth_state(write: bool) -> wgpu::DepthStencilState {
    wgpu::DepthStencilState {
        format: target::DEPTH_FORMAT,
        depth_write_enabled: Some(write),
        depth_compare: Some(wgpu::CompareFunction::LessEqual),
        stencil: Default::default(),
        bias: Default::default(),
    }
}

/// On screen, kept frustums stand at least this far apart (pixels): closer,
/// their edges merge into a hatch (see [`crate::scene::thin_frustums`]).
pub const FRUSTUM_SPACING_PX: f32 = 48.0;

/// One shown layer, uploaded.
struct PreparedLayer {
    data: DrawData,
    /// For a thinned layer (frustums, footprints): each frustum group's
    /// instance range, so `render` draws the subset the view can show.
    groups: Option<Vec<Range<u32>>>,
    /// A photos' points layer uploaded in [`PhotoOrder`]: `render` draws
    /// the leading range the view's stride keeps.
    photo_points: bool,
    /// The path layer uploaded with its coarser levels after it
    /// ([`crate::scene::PathLevels`]): `levels[m]`, the segments drawn at the
    /// points' stride 2^m (`levels[0]` the whole path).
    path_levels: Option<Vec<Range<u32>>>,
    /// For the photos' points and the path as the window draws them: the
    /// box of each chunk of [`view_builder::CHUNK`] items, so a view skips
    /// the chunks out of its sight.
    chunks: Option<Vec<Bounds>>,
}

struct DrawState {
    layers: Vec<PreparedLayer>,
    /// What the thinned layers are thinned by (empty: nothing thinned).
    groups: Vec<FrustumGroup>,
    bounds: Bounds,
    wireframe: bool,
    contour_m: f32,
    drape_m: f32,
    point_spacing_m: f32,
    /// The order the photos' points were uploaded in (None: as built, all drawn).
    photo_order: Option<PhotoOrder>,
    area_bounds: Bounds,
}

/// The rings of an area (local x, y), as `Scene::area_rings`.
type Rings = Vec<Vec<[f32; 2]>>;

/// Draws scenes into render targets.
pub struct Renderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    frame_buffer: wgpu::Buffer,
    frame_bind_group: wgpu::BindGroup,
    renderers: Renderers,
    data: Option<DrawState>,
    /// The terrain mesh last uploaded and its buffers: a scene sharing it
    /// re-uses them, shown or not.
    terrain: Option<(Arc<Mesh>, Arc<TerrainDrawData>)>,
    pub options: FrameOptions,
    ground_layout: wgpu::BindGroupLayout,
    ground_bind_group: wgpu::BindGroup,
    ground_rect: [f32; 4],
    drape_layout: wgpu::BindGroupLayout,
    drape: drape::Bound,
    /// What `drape` was made from: the map and the area it is clipped to.
    drape_key: Option<(std::sync::Arc<crate::scene::DrapeMap>, Rings)>,
    /// The area's mask, kept while the area stays (a new analysis of the
    /// same area is a new map, not a new mask).
    mask: Option<(Rings, Option<mask::Mask>)>,
    /// Waypoint indices whose frustums are always drawn, with their
    /// neighbours in flight order (the photo selected or looked through).
    pub frustum_keep: Vec<usize>,
    /// The terrain's level of detail ([`crate::scene::TerrainLod`]): each
    /// tile of the mesh at the coarsest stride whose triangles stay under
    /// this many pixels on screen, tiles out of view left out; 0 (the
    /// default: snapshots, photos, PNGs) draws the whole mesh. The viewer
    /// window sets [`VIEWER_LOD_PX`].
    pub terrain_lod_px: f32,
    /// Thins the photos' points per view ([`PhotoOrder`]) to keep them this
    /// many pixels apart; 0 (the default) draws all. The viewer window sets
    /// [`VIEWER_POINT_GAP_PX`]. Takes effect at the next `prepare`.
    pub point_gap_px: f32,
    /// Target pixels per displayed pixel, 1 by default. The viewer renders
    /// frames while the view moves at a reduced resolution and shows them
    /// enlarged: discs, lines and the frustums' spacing keep their displayed
    /// size, while the terrain's level of detail and the points' stride,
    /// reckoned in target pixels, go a level coarser until the view settles.
    pub pixel_scale: f32,
}

impl Renderer {
    /// Pipelines for targets of colour `format` (see [`target::COLOR_FORMAT`]).
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        format: wgpu::TextureFormat,
    ) -> Renderer {
        let frame_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("frame"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: wgpu::BufferSize::new(
                        std::mem::size_of::<FrameUniform>() as u64
                    ),
                },
                count: None,
            }],
        });
        let frame_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("frame uniform"),
            size: std::mem::size_of::<FrameUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let frame_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("frame"),
            layout: &frame_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: frame_buffer.as_entire_binding(),
            }],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("scene"),
            bind_group_layouts: &[Some(&frame_layout)],
            immediate_size: 0,
        });
        // The terrain also samples the ground texture (group 1); a 1×1 one until set.
        let ground_layout = ground::layout(device);
        // And the draped map with its mask (group 2); none until a scene has one.
        let drape_layout = drape::layout(device);
        let terrain_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("terrain"),
            bind_group_layouts: &[
                Some(&frame_layout),
                Some(&ground_layout),
                Some(&drape_layout),
            ],
            immediate_size: 0,
        });
        let drape = drape::bind(device, queue, &drape_layout, None, None);
        let ground_bind_group = ground::bind_group(device, queue, &ground_layout, &[255; 4], 1, 1);
        Renderer {
            renderers: Renderers::new(device, &layout, &terrain_layout, format),
            terrain: None,
            device: device.clone(),
            queue: queue.clone(),
            frame_buffer,
            frame_bind_group,
            data: None,
            options: FrameOptions::default(),
            ground_layout,
            ground_bind_group,
            ground_rect: [0.0, 0.0, 1.0, 1.0],
            drape_layout,
            drape,
            drape_key: None,
            mask: None,
            frustum_keep: Vec::new(),
            terrain_lod_px: 0.0,
            point_gap_px: 0.0,
            pixel_scale: 1.0,
        }
    }

    /// Sets the ground texture [`TerrainColour::Map`] draws: `rgba` rows top
    /// (north) first, `width × height` texels over the local rectangle with
    /// west edge `x0`, north edge `y1`, `size_m` = (width, height) in metres.
    /// Mipmapped, so a distant view does not alias.
    pub fn set_ground_texture(
        &mut self,
        rgba: &[u8],
        width: u32,
        height: u32,
        x0: f32,
        y1: f32,
        size_m: [f32; 2],
    ) {
        self.ground_bind_group = ground::bind_group(
            &self.device,
            &self.queue,
            &self.ground_layout,
            rgba,
            width,
            height,
        );
        self.ground_rect = [x0, y1, 1.0 / size_m[0], 1.0 / size_m[1]];
    }

    /// Uploads the per-plan buffers of `scene`; call again when the plan changes.
    pub fn prepare(&mut self, scene: &Scene) {
        let range = (scene.height_range[1] - scene.height_range[0]) as f32;
        // A re-plan on the same terrain keeps its mesh (see scene::MeshCache):
        // 65 k vertices need not cross the bus again.
        let terrain = match &self.terrain {
            Some((m, d))
                if Arc::ptr_eq(m, &scene.terrain)
                    && (d.has_lod() || self.terrain_lod_px <= 0.0) =>
            {
                d.clone()
            }
            _ => {
                let lod = self.terrain_lod_px > 0.0;
                let DrawData::Mesh(d) =
                    self.renderers
                        .prepare_mesh(&self.device, &scene.terrain, lod)
                else {
                    unreachable!("a mesh prepares as a mesh")
                };
                self.terrain = Some((scene.terrain.clone(), d.clone()));
                d
            }
        };
        // The thinned layers (frustums, footprints) keep one instance range
        // per frustum group, so `render` can draw the subset the view can
        // show; unless they were replaced (the photo view) or built at a
        // fixed stride: then all, as built.
        let groups = &scene.frustum_groups;
        let covers = |total: usize, r: fn(&FrustumGroup) -> &Range<usize>| {
            let mut at = 0;
            groups.iter().all(|g| {
                let ok = r(g).start == at && r(g).end >= at;
                at = r(g).end;
                ok
            }) && at == total
        };
        let thinnable = !groups.is_empty()
            && scene.layers.iter().all(|l| {
                l.id.info()
                    .thinned_by
                    .is_none_or(|r| covers(l.segments().len(), r))
            });
        // The photos' points (one per waypoint, in flight order) go up in
        // the thinning order when they are thinned.
        let order = &scene.photo_order;
        let reorder = self.point_gap_px > 0.0 && !order.order.is_empty();
        let is_photos = |p: &[crate::scene::Point]| reorder && p.len() == order.order.len();
        // The path goes up with its coarser levels when the points are thinned.
        let levels = &scene.path_levels;
        let is_path = |l: &crate::scene::Layer| {
            reorder
                && l.id == LayerId::Path
                && !levels.ranges.is_empty()
                && l.segments().len() == levels.full
        };
        let layers = scene
            .shown()
            .map(|l| PreparedLayer {
                photo_points: matches!(&l.data, LayerData::Points(p) if is_photos(p)),
                chunks: match &l.data {
                    LayerData::Points(p) if is_photos(p) => Some(chunk_boxes(
                        order
                            .order
                            .iter()
                            .map(|&i| [p[i as usize].pos, p[i as usize].pos]),
                    )),
                    LayerData::Segments(s) if is_path(l) => Some(chunk_boxes(
                        s.iter().chain(&levels.segments).map(|g| [g.a, g.b]),
                    )),
                    _ => None,
                },
                path_levels: is_path(l).then(|| {
                    let full = levels.full as u32;
                    std::iter::once(0..full)
                        .chain(levels.ranges.iter().map(|r| full + r.start..full + r.end))
                        .collect()
                }),
                data: match &l.data {
                    LayerData::Terrain => DrawData::Mesh(terrain.clone()),
                    LayerData::Segments(s) if is_path(l) => {
                        let all: Vec<_> = s.iter().chain(&levels.segments).copied().collect();
                        self.renderers.prepare_segments(&self.device, &all)
                    }
                    LayerData::Segments(s) => self.renderers.prepare_segments(&self.device, s),
                    LayerData::Points(p) if is_photos(p) => {
                        let sorted: Vec<_> = order.order.iter().map(|&i| p[i as usize]).collect();
                        self.renderers.prepare_points(&self.device, &sorted)
                    }
                    LayerData::Points(p) => self.renderers.prepare_points(&self.device, p),
                },
                groups: l.id.info().thinned_by.filter(|_| thinnable).map(|r| {
                    groups
                        .iter()
                        .map(|g| r(g).start as u32..r(g).end as u32)
                        .collect()
                }),
            })
            .collect();
        // The draped map and its polygon mask, rebuilt only when either changed.
        let map = scene.terrain.drape.clone();
        let same = match (&self.drape_key, &map) {
            (Some((m, a)), Some(n)) => std::sync::Arc::ptr_eq(m, n) && *a == scene.area_rings,
            (None, None) => true,
            _ => false,
        };
        if !same {
            if map.is_some() && self.mask.as_ref().is_none_or(|m| m.0 != scene.area_rings) {
                // 1024 texels: straight edges are exact at any size (the
                // distance is linear along them), corners round within a
                // texel; about 6 ms in a release build, once per area.
                let side = self.device.limits().max_texture_dimension_2d.min(1024);
                self.mask = Some((
                    scene.area_rings.clone(),
                    mask::area_mask(&scene.area_rings, side),
                ));
            }
            let mask = map
                .as_ref()
                .and(self.mask.as_ref())
                .and_then(|m| m.1.as_ref());
            self.drape = drape::bind(
                &self.device,
                &self.queue,
                &self.drape_layout,
                map.as_deref(),
                mask,
            );
            self.drape_key = map.map(|m| (m, scene.area_rings.clone()));
        }
        self.data = Some(DrawState {
            layers,
            groups: if thinnable {
                groups.clone()
            } else {
                Vec::new()
            },
            bounds: scene.bounds,
            wireframe: scene.wireframe,
            contour_m: nice_step(range / 12.0),
            drape_m: scene.drape_offset_m,
            point_spacing_m: scene.point_spacing_m,
            photo_order: reorder.then(|| order.clone()),
            area_bounds: scene.area_bounds,
        });
    }

    /// The waypoint indices whose frustums `render` draws from `camera` on a
    /// `width × height` target: all built ones, or the subset the screen can
    /// show ([`crate::scene::thin_frustums`]).
    pub fn drawn_frustums(&self, camera: &ViewCamera, width: u32, height: u32) -> Vec<usize> {
        let Some(d) = &self.data else {
            return Vec::new();
        };
        self.thinned(d, camera, width, height)
            .into_iter()
            .map(|i| d.groups[i].waypoint)
            .collect()
    }

    fn thinned(&self, d: &DrawState, camera: &ViewCamera, width: u32, height: u32) -> Vec<usize> {
        if d.groups.is_empty() {
            return Vec::new();
        }
        let m = self.matrices(camera, width, height);
        crate::scene::thin_frustums(
            &d.groups,
            |p| {
                m.project(p, width, height)
                    .filter(|q| q[2] <= 1.0)
                    .map(|q| [q[0], q[1]])
            },
            FRUSTUM_SPACING_PX * self.pixel_scale,
            &self.frustum_keep,
        )
    }

    /// The frame uniform for `camera` on a `width × height` target.
    pub fn frame_uniform(&self, camera: &ViewCamera, width: u32, height: u32) -> FrameUniform {
        let aspect = width as f32 / height.max(1) as f32;
        let bounds = self.data.as_ref().map_or(
            Bounds {
                min: [-1.0; 3],
                max: [1.0; 3],
            },
            |d| d.bounds,
        );
        let m = camera.matrices(aspect, &bounds);
        let d = self.data.as_ref();
        let extent = {
            let s = [0, 1, 2].map(|k| bounds.max[k] - bounds.min[k]);
            s[0].max(s[1]).max(s[2]).max(1.0)
        };
        // Points and lines win the depth test against terrain up to this far
        // behind it: a few drape offsets, and a small part of the view distance.
        let dist = glam::Vec3::from(camera.eye).distance(glam::Vec3::from(camera.target));
        let pull = (d.map_or(0.1, |d| d.drape_m) * 3.0)
            .max(dist * 0.002)
            .min(extent * 0.01);
        // Sun from the north-west, 45° high: the cartographic convention, so
        // hills read as hills and not as valleys.
        let (az, el) = (315f32.to_radians(), 45f32.to_radians());
        FrameUniform {
            clip_from_world: m.clip_from_world.to_cols_array_2d(),
            view_from_world: m.view_from_world.to_cols_array_2d(),
            clip_from_view: m.clip_from_view.to_cols_array_2d(),
            eye: [camera.eye[0], camera.eye[1], camera.eye[2], 1.0],
            sun: [az.sin() * el.cos(), az.cos() * el.cos(), el.sin(), 0.38],
            viewport: [
                width as f32,
                height as f32,
                1.0 / width as f32,
                1.0 / height as f32,
            ],
            deterministic: self.options.deterministic as u32 as f32,
            pull_m: pull,
            px_scale: self.pixel_scale,
            contour_m: if self.options.contours {
                d.map_or(0.0, |d| d.contour_m)
            } else {
                0.0
            },
            near: m.near,
            terrain_min_z: bounds.min[2],
            point_spacing_m: d.map_or(0.0, |d| d.point_spacing_m),
            _pad1: 0.0,
            ground_rect: self.ground_rect,
            drape_rect: self.drape.cells_rect,
            mask_rect: self.drape.mask_rect,
        }
    }

    /// Draws the prepared scene from `camera` into `target`, clearing it first.
    pub fn render(&self, target: &RenderTarget, camera: &ViewCamera) {
        let u = self.frame_uniform(camera, target.width, target.height);
        self.queue
            .write_buffer(&self.frame_buffer, 0, bytemuck::bytes_of(&u));
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("scene"),
            });
        self.renderers.mesh.select(self.terrain_variant());
        let mut view = ViewBuilder::new();
        if let Some(d) = &self.data {
            let kept = self.thinned(d, camera, target.width, target.height);
            let px_per_m_at_1m =
                0.5 * target.height as f32 / (0.5 * camera.fov_y_deg.to_radians()).tan().max(1e-6);
            let clip = glam::Mat4::from_cols_array_2d(&u.clip_from_world);
            let lod = (self.terrain_lod_px > 0.0).then_some(LodView {
                eye: camera.eye,
                clip_from_world: clip,
                px_per_m_at_1m,
                target_px: self.terrain_lod_px,
            });
            // The points' stride, and the path's level with it.
            let level = d.photo_order.as_ref().map(|_| {
                let gap = d.point_spacing_m * px_per_m_at_1m
                    / distance_to(&d.area_bounds, camera.eye).max(1e-3);
                crate::scene::point_level(gap, self.point_gap_px)
            });
            let points = d
                .photo_order
                .as_ref()
                .zip(level)
                .map(|(o, m)| o.ranges(m, &self.frustum_keep));
            // Discs and lines reach past their centres by some pixels.
            let margin = 2.0 * 16.0 / target.width.min(target.height).max(1) as f32;
            for l in &d.layers {
                let ranges = match (&l.data, &lod, &points) {
                    (DrawData::Mesh(m), Some(v), _) => m.lod_ranges(v),
                    (DrawData::Points(_), _, Some(r)) if l.photo_points => Some(r.clone()),
                    (DrawData::Segments(_), _, _) if l.path_levels.is_some() => {
                        let v = l.path_levels.as_deref().unwrap_or_default();
                        let m = level.unwrap_or(0).min(v.len().saturating_sub(1));
                        v.get(m).map(|r| vec![r.clone()])
                    }
                    _ => l.groups.as_ref().map(|g| view_builder::runs(g, &kept)),
                };
                let ranges = match (&l.chunks, ranges) {
                    (Some(boxes), Some(r)) => {
                        let vis: Vec<bool> =
                            boxes.iter().map(|b| in_view(&clip, b, margin)).collect();
                        Some(view_builder::culled(&r, &vis))
                    }
                    (_, r) => r,
                };
                view.queue_draw(&l.data, ranges);
            }
        }
        view.draw(
            &self.renderers,
            &mut enc,
            target,
            self.options.clear,
            [
                &self.frame_bind_group,
                &self.ground_bind_group,
                &self.drape.group,
            ],
        );
        self.queue.submit([enc.finish()]);
    }

    /// The terrain shader's switches for the next frame: the options' colour,
    /// the prepared scene's wireframe and contours, and whether a map is draped.
    fn terrain_variant(&self) -> TerrainVariant {
        let d = self.data.as_ref();
        TerrainVariant {
            colour: match self.options.terrain_colour {
                TerrainColour::Vertex => 0,
                TerrainColour::Texture => 1,
                TerrainColour::Coordinates => 2,
                TerrainColour::Map => 3,
            },
            drape: self.drape.cells_rect[2] > 0.0,
            contours: self.options.contours && d.is_some_and(|d| d.contour_m > 0.0),
            wireframe: d.is_some_and(|d| d.wireframe),
        }
    }

    /// How many terrain pipelines (one per combination of its switches) have
    /// been compiled so far.
    pub fn terrain_pipelines(&self) -> usize {
        self.renderers.mesh.compiled()
    }

    /// The camera matrices `render` uses for `camera` on a `width × height` target.
    pub fn matrices(&self, camera: &ViewCamera, width: u32, height: u32) -> Matrices {
        let bounds = self.data.as_ref().map_or(
            Bounds {
                min: [-1.0; 3],
                max: [1.0; 3],
            },
            |d| d.bounds,
        );
        camera.matrices(width as f32 / height.max(1) as f32, &bounds)
    }
}

/// The box of each run of [`view_builder::CHUNK`] items, from each item's two ends.
fn chunk_boxes(items: impl Iterator<Item = [[f32; 3]; 2]>) -> Vec<Bounds> {
    let mut out = Vec::new();
    for (k, [a, b]) in items.enumerate() {
        if k % view_builder::CHUNK as usize == 0 {
            out.push(Bounds::EMPTY);
        }
        if let Some(last) = out.last_mut() {
            last.add(a);
            last.add(b);
        }
    }
    out
}

/// Whether box `b` may show through `clip` (clip from local): false only when
/// all eight corners lie beyond one side of the view (`margin` in NDC units
/// past its edges), or behind the eye.
fn in_view(clip: &glam::Mat4, b: &Bounds, margin: f32) -> bool {
    if b.is_empty() {
        return false;
    }
    let mut outside = [true; 5];
    for p in b.corners() {
        let c = *clip * glam::Vec3::from(p).extend(1.0);
        let w = c.w * (1.0 + margin);
        outside[0] &= c.x < -w;
        outside[1] &= c.x > w;
        outside[2] &= c.y < -w;
        outside[3] &= c.y > w;
        outside[4] &= c.w <= 0.0;
    }
    !outside.iter().any(|&o| o)
}

/// The distance from `p` to box `b` (0 inside it).
fn distance_to(b: &Bounds, p: [f32; 3]) -> f32 {
    (0..3)
        .map(|k| (b.min[k] - p[k]).max(p[k] - b.max[k]).max(0.0).powi(2))
        .sum::<f32>()
        .sqrt()
}

/// 1, 2 or 5 times a power of ten, at least `x`.
pub fn nice_step(x: f32) -> f32 {
    if !(x.is_finite() && x > 0.0) {
        return 1.0;
    }
    let p = 10f32.powf(x.log10().floor());
    for m in [1.0, 2.0, 5.0, 10.0] {
        if m * p >= x {
            return m * p;
        }
    }
    10.0 * p
}

#[cfg(test)]
mod cull_tests {
    use super::*;

    #[test]
    fn a_box_is_culled_only_when_wholly_outside_the_view() {
        // Looking down −z from the origin, 90° field of view, square.
        let clip =
            glam::camera::rh::proj::directx::perspective(90f32.to_radians(), 1.0, 0.1, 1000.0);
        let cube = |c: [f32; 3], r: f32| Bounds {
            min: [c[0] - r, c[1] - r, c[2] - r],
            max: [c[0] + r, c[1] + r, c[2] + r],
        };
        assert!(in_view(&clip, &cube([0.0, 0.0, -10.0], 1.0), 0.0), "ahead");
        assert!(!in_view(&clip, &cube([0.0, 0.0, 10.0], 1.0), 0.0), "behind");
        assert!(
            !in_view(&clip, &cube([-30.0, 0.0, -10.0], 1.0), 0.0),
            "far left"
        );
        assert!(
            !in_view(&clip, &cube([0.0, 30.0, -10.0], 1.0), 0.0),
            "far up"
        );
        // Straddling the edge, or the eye itself: drawn.
        assert!(
            in_view(&clip, &cube([10.5, 0.0, -10.0], 1.0), 0.0),
            "across the edge"
        );
        assert!(
            in_view(&clip, &cube([0.0, 0.0, 0.0], 1.0), 0.0),
            "around the eye"
        );
        // Just outside, within the margin: drawn (a disc reaches past its centre).
        assert!(!in_view(&clip, &cube([11.2, 0.0, -10.0], 0.1), 0.0));
        assert!(in_view(&clip, &cube([11.2, 0.0, -10.0], 0.1), 0.2));
        assert!(!in_view(&clip, &Bounds::EMPTY, 0.0), "an empty chunk");
    }

    #[test]
    fn chunk_boxes_cover_each_run_of_items() {
        let items = (0..(view_builder::CHUNK + 3)).map(|k| {
            let x = k as f32;
            [[x, 0.0, 0.0], [x, 1.0, 2.0]]
        });
        let boxes = chunk_boxes(items);
        assert_eq!(boxes.len(), 2);
        let c = view_builder::CHUNK as f32;
        assert_eq!(boxes[0].min, [0.0, 0.0, 0.0]);
        assert_eq!(boxes[0].max, [c - 1.0, 1.0, 2.0]);
        assert_eq!(boxes[1].min, [c, 0.0, 0.0]);
        assert_eq!(boxes[1].max, [c + 2.0, 1.0, 2.0]);
    }
}
