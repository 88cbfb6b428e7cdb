//! Synthetic photos of a plan: every planned photo rendered headless as the
//! plan's pinhole exactly ([`ViewCamera::through_photo`] at
//! [`Pinhole::for_photo`]'s size), over the terrain alone (no overlays), with
//! a procedural ground texture a feature detector can match.
//!
//! The terrain mesh is the B-spline surface sampled over the photos' ground
//! (all footprints and a margin) finely enough that the drawn triangles stay
//! within [`MESH_TOLERANCE_M`] of the surface the plan aimed at; it is
//! uploaded once and every photo is drawn with the same renderer and target.

use std::sync::Arc;
use std::time::Instant;

use glam::{DVec2, DVec3};

use crate::colmap::Pinhole;
use crate::dem::geotiff::RgbRaster;
use crate::geo::crs::Transformer;
use crate::geo::{Crs, GeoError};
use crate::plan::{Plan, Terrain};
use crate::render::camera::ViewCamera;
use crate::render::target::RenderTarget;
use crate::render::{
    BackendChoice, FrameOptions, GpuContext, RenderError, Renderer, TerrainColour,
};
use crate::scene::{self, LayerId, Mesh, Scene, SceneOptions, TerrainVertex, Visibility};
use crate::surface::Surface;

/// The largest gap the mesh may leave between its triangles and the surface
/// (measured at every cell's centre), metres.
pub const MESH_TOLERANCE_M: f64 = 0.005;
/// The most vertices the photo mesh may have (about 150 MB of vertex data).
const MAX_VERTICES: usize = 4_000_000;
/// The coarsest mesh cell tried first, metres.
const START_CELL_M: f64 = 1.0;

/// How the photo mesh came out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshInfo {
    /// Planar x0, y0, x1, y1 the mesh covers (planning CRS).
    pub region: [f64; 4],
    pub cell_m: f64,
    pub vertices: usize,
    /// Largest height gap between the mesh and the surface at cell centres, metres.
    pub max_error_m: f64,
}

/// The ground the photos see: the bounding box of every footprint's corners
/// (where the rays through the image corners meet the surface), grown by half
/// the larger footprint side for rays that meet rising ground beyond a corner,
/// within the surface's domain.
pub fn photo_region(plan: &Plan, terrain: &Terrain) -> [f64; 4] {
    let s = &terrain.surface;
    let [tx, ty] = plan.params.camera.half_fov_tan();
    let mut r = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    for w in &plan.waypoints {
        for c in scene::ground_corners(s, w, tx, ty, plan.params.distance_m) {
            r = [
                r[0].min(c[0]),
                r[1].min(c[1]),
                r[2].max(c[0]),
                r[3].max(c[1]),
            ];
        }
    }
    let dom = s.domain_xy();
    if !r.iter().all(|v| v.is_finite()) {
        return dom;
    }
    let m = 0.5
        * plan
            .params
            .footprint_width_m
            .max(plan.params.footprint_length_m);
    [
        (r[0] - m).max(dom[0]),
        (r[1] - m).max(dom[1]),
        (r[2] + m).min(dom[2]),
        (r[3] + m).min(dom[3]),
    ]
}

/// The surface sampled on a regular grid of `cell_m` over `region`, vertices
/// relative to `origin`; with the largest gap at the cell centres.
pub fn region_mesh(
    surface: &Surface,
    region: [f64; 4],
    cell_m: f64,
    origin: [f64; 3],
) -> (Mesh, f64) {
    let [x0, y0, x1, y1] = region;
    let n = |a: f64, b: f64| (((b - a) / cell_m).ceil() as usize + 1).max(2);
    let (nx, ny) = (n(x0, x1), n(y0, y1));
    let xs: Vec<f64> = (0..nx)
        .map(|i| x0 + (x1 - x0) * i as f64 / (nx - 1) as f64)
        .collect();
    let ys: Vec<f64> = (0..ny)
        .map(|j| y0 + (y1 - y0) * j as f64 / (ny - 1) as f64)
        .collect();
    // u depends on x alone and v on y alone (the surface is a tensor product
    // over a regular grid), so each is inverted once per column or row.
    let (ym, xm) = (0.5 * (y0 + y1), 0.5 * (x0 + x1));
    let us: Vec<f64> = xs
        .iter()
        .map(|&x| surface.uv_at(x, ym).map_or(0.0, |p| p.0))
        .collect();
    let vs: Vec<f64> = ys
        .iter()
        .map(|&y| surface.uv_at(xm, y).map_or(0.0, |p| p.1))
        .collect();
    let mut vertices = Vec::with_capacity(nx * ny);
    for (j, &v) in vs.iter().enumerate() {
        for (i, &u) in us.iter().enumerate() {
            let sp = surface.eval(u, v);
            let nrm = sp.normal();
            vertices.push(TerrainVertex {
                pos: (sp.p - DVec3::from(origin)).as_vec3().to_array(),
                normal: nrm.as_vec3().to_array(),
                colour: [0.5, 0.5, 0.5, 1.0],
                grid: [i as f32, j as f32],
            });
        }
    }
    let mut indices = Vec::with_capacity((nx - 1) * (ny - 1) * 6);
    let mut max_err: f64 = 0.0;
    for j in 0..ny - 1 {
        let vc = 0.5 * (vs[j] + vs[j + 1]);
        for i in 0..nx - 1 {
            let a = (j * nx + i) as u32;
            let (b, c) = (a + 1, a + nx as u32);
            let d = c + 1;
            // Counter-clockwise seen from above; both triangles share the
            // diagonal a–d, on which the cell's centre lies.
            indices.extend_from_slice(&[a, b, d, a, d, c]);
            let uc = 0.5 * (us[i] + us[i + 1]);
            let centre = surface.eval(uc, vc).p[2] - origin[2];
            let mesh_z =
                0.5 * (vertices[a as usize].pos[2] as f64 + vertices[d as usize].pos[2] as f64);
            max_err = max_err.max((centre - mesh_z).abs());
        }
    }
    (
        Mesh {
            vertices,
            indices,
            size: [nx, ny],
            drape: None,
        },
        max_err,
    )
}

/// The scene of the photos: the fine mesh over [`photo_region`] and nothing
/// else drawn. The mesh is halved in cell size until it is within
/// [`MESH_TOLERANCE_M`] of the surface or reaches [`MAX_VERTICES`].
pub fn photo_scene(plan: &Plan, terrain: &Terrain) -> (Scene, MeshInfo) {
    let region = photo_region(plan, terrain);
    let origin = scene::mesh_origin(terrain);
    let area = (region[2] - region[0]).max(0.0) * (region[3] - region[1]).max(0.0);
    let mut cell = START_CELL_M;
    let (mut mesh, mut err) = region_mesh(&terrain.surface, region, cell, origin);
    while err > MESH_TOLERANCE_M && area / (0.25 * cell * cell) <= MAX_VERTICES as f64 {
        cell *= 0.5;
        (mesh, err) = region_mesh(&terrain.surface, region, cell, origin);
    }
    let info = MeshInfo {
        region,
        cell_m: cell,
        vertices: mesh.vertices.len(),
        max_error_m: err,
    };
    let opts = SceneOptions {
        visible: Visibility::only(&[LayerId::Terrain, LayerId::Obstacles]),
        wireframe: false,
        ..SceneOptions::default()
    };
    (
        scene::build_with_mesh(plan, terrain, &opts, Arc::new(mesh)),
        info,
    )
}

/// Draws photos of one scene: one device, one upload of the mesh, one target.
pub struct PhotoRenderer {
    pub gpu: GpuContext,
    renderer: Renderer,
    target: RenderTarget,
    pub pinhole: Pinhole,
}

/// The background where a photo sees no terrain (the sky, or off the mesh):
/// pure black, which the textured ground never is.
pub const BACKGROUND: [u8; 4] = [0, 0, 0, 255];

impl PhotoRenderer {
    pub fn new(
        backend: BackendChoice,
        scene: &Scene,
        pinhole: Pinhole,
        colour: TerrainColour,
    ) -> Result<PhotoRenderer, RenderError> {
        let gpu = GpuContext::new(backend, false)?;
        let format = crate::render::target::COLOR_FORMAT;
        let mut renderer = Renderer::new(&gpu.device, &gpu.queue, format);
        renderer.options = FrameOptions {
            deterministic: false,
            clear: [0.0, 0.0, 0.0, 1.0],
            contours: false,
            terrain_colour: colour,
        };
        renderer.prepare(scene);
        let target = RenderTarget::new(&gpu.device, pinhole.width, pinhole.height)?;
        Ok(PhotoRenderer {
            gpu,
            renderer,
            target,
            pinhole,
        })
    }

    pub fn set_colour(&mut self, colour: TerrainColour) {
        self.renderer.options.terrain_colour = colour;
    }

    /// Drapes `tex` (its planar rectangle placed through `scene`'s origin)
    /// and draws it from now on ([`TerrainColour::Map`]).
    pub fn set_ground_texture(&mut self, scene: &Scene, tex: &GroundTexture) {
        let o = scene.origin;
        self.renderer.set_ground_texture(
            &tex.rgba,
            tex.width,
            tex.height,
            (tex.x0 - o[0]) as f32,
            (tex.y1 - o[1]) as f32,
            tex.size_m.map(|v| v as f32),
        );
        self.renderer.options.terrain_colour = TerrainColour::Map;
    }

    /// The RGBA pixels (rows top first) of the photo taken from `camera`.
    pub fn render(&self, camera: &ViewCamera) -> Result<Vec<u8>, RenderError> {
        self.renderer.render(&self.target, camera);
        self.target.read_rgba(&self.gpu.device, &self.gpu.queue)
    }

    /// Draws the photo from `camera` and waits for it (no readback).
    fn draw(&self, camera: &ViewCamera) -> Result<(), RenderError> {
        self.renderer.render(&self.target, camera);
        self.gpu
            .device
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
            .map_err(|e| RenderError::Readback(e.to_string()))
    }

    /// Renders every photo of `plan` (drawn over `scene`, the one this
    /// renderer was made for) in flight order, hands each PNG to `write` with
    /// its file name ([`crate::colmap::image_name`]) on a second thread, so
    /// encoding and writing overlap the next photo's drawing, and calls
    /// `progress` with the photos drawn so far.
    pub fn render_all(
        &self,
        scene: &Scene,
        plan: &Plan,
        mut progress: impl FnMut(usize),
        mut write: impl FnMut(&str, &[u8]) -> std::io::Result<()> + Send,
    ) -> Result<PhotoTiming, PhotoError> {
        let t0 = Instant::now();
        let mut timing = PhotoTiming::default();
        let (w, h) = (self.pinhole.width, self.pinhole.height);
        std::thread::scope(|s| {
            let (tx, rx) = std::sync::mpsc::sync_channel::<(String, Vec<u8>)>(2);
            let writer = s.spawn(move || -> Result<(f64, f64), PhotoError> {
                let (mut enc_s, mut write_s) = (0.0, 0.0);
                for (name, rgba) in rx {
                    let t = Instant::now();
                    let png = encode_rgb_png(w, h, &rgba)?;
                    enc_s += t.elapsed().as_secs_f64();
                    let t = Instant::now();
                    write(&name, &png).map_err(|source| PhotoError::Io {
                        name: name.clone(),
                        source,
                    })?;
                    write_s += t.elapsed().as_secs_f64();
                }
                Ok((enc_s, write_s))
            });
            let drawn = (|| -> Result<(), PhotoError> {
                for (k, wp) in plan.waypoints.iter().enumerate() {
                    let cam = ViewCamera::through_photo(scene, wp, &plan.params.camera);
                    let t = Instant::now();
                    self.draw(&cam)?;
                    timing.draw_s += t.elapsed().as_secs_f64();
                    let t = Instant::now();
                    let rgba = self.target.read_rgba(&self.gpu.device, &self.gpu.queue)?;
                    timing.readback_s += t.elapsed().as_secs_f64();
                    timing.worst_background = timing.worst_background.max(background_share(&rgba));
                    if tx
                        .send((crate::colmap::image_name(wp.index), rgba))
                        .is_err()
                    {
                        // The writer stopped on an error; it is reported below.
                        break;
                    }
                    progress(k + 1);
                }
                Ok(())
            })();
            drop(tx);
            let written = writer.join().map_err(|_| PhotoError::Writer)?;
            drawn?;
            let (enc, wr) = written?;
            timing.encode_s = enc;
            timing.write_s = wr;
            Ok::<(), PhotoError>(())
        })?;
        timing.photos = plan.waypoints.len();
        timing.total_s = t0.elapsed().as_secs_f64();
        Ok(timing)
    }
}

/// Where the time of [`PhotoRenderer::render_all`] went, seconds.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PhotoTiming {
    pub photos: usize,
    /// Drawing (submit and wait), on the main thread.
    pub draw_s: f64,
    /// Copying the pixels back, on the main thread.
    pub readback_s: f64,
    /// PNG encoding and writing, on the writer thread (overlapping the above).
    pub encode_s: f64,
    pub write_s: f64,
    pub total_s: f64,
    /// The largest share of a photo showing no terrain.
    pub worst_background: f64,
}

/// Errors of [`PhotoRenderer::render_all`].
#[derive(Debug, thiserror::Error)]
pub enum PhotoError {
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error("writing {name}: {source}")]
    Io {
        name: String,
        #[source]
        source: std::io::Error,
    },
    #[error("the PNG writer thread panicked")]
    Writer,
}

/// An RGB PNG (the alpha of a photo is always opaque) of RGBA rows.
pub fn encode_rgb_png(width: u32, height: u32, rgba: &[u8]) -> Result<Vec<u8>, RenderError> {
    // image's encoder asserts the buffer's size; a wrong one is an error here.
    if rgba.len() as u64 != u64::from(width) * u64::from(height) * 4 {
        return Err(RenderError::Png(format!(
            "{} bytes for a {width}×{height} RGBA image",
            rgba.len()
        )));
    }
    let mut rgb = Vec::with_capacity(rgba.len() / 4 * 3);
    for p in rgba.chunks_exact(4) {
        rgb.extend_from_slice(&p[..3]);
    }
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    use image::{ExtendedColorType, ImageEncoder};
    let mut out = Vec::with_capacity(rgb.len() / 2);
    PngEncoder::new_with_quality(&mut out, CompressionType::Fast, FilterType::Sub)
        .write_image(&rgb, width, height, ExtendedColorType::Rgb8)
        .map_err(|e| RenderError::Png(e.to_string()))?;
    Ok(out)
}

/// The share of `rgba`'s pixels that show no terrain.
pub fn background_share(rgba: &[u8]) -> f64 {
    let n = rgba.len() / 4;
    let bg = rgba.chunks_exact(4).filter(|p| *p == BACKGROUND).count();
    bg as f64 / n.max(1) as f64
}

/// The most texels along a side of the ground texture (64 MB of RGBA).
const MAX_TEXTURE_SIDE: u32 = 4096;
/// Texels between exact CRS transforms; bilinear in between.
const TRANSFORM_STEP: usize = 16;

/// A ground texture resampled into the planning CRS over a region.
#[derive(Debug, Clone, PartialEq)]
pub struct GroundTexture {
    /// RGBA rows, north first; alpha 0 outside the source image.
    pub rgba: Vec<u8>,
    pub width: u32,
    pub height: u32,
    /// Planar west and north edges (planning CRS) and the size in metres.
    pub x0: f64,
    pub y1: f64,
    pub size_m: [f64; 2],
    /// Share of the texels the source image covers.
    pub covered: f64,
}

/// The orthophoto `ortho` resampled (bilinear) into the planning CRS
/// `planning` over `region`: at the orthophoto's own resolution, or coarser
/// where [`MAX_TEXTURE_SIDE`] texels would not span the region. A different
/// CRS is reprojected through [`Transformer`] (exactly every
/// [`TRANSFORM_STEP`] texels, bilinear between), as the DEM readers do.
pub fn ortho_texture(
    ortho: &RgbRaster,
    planning: &Crs,
    region: [f64; 4],
) -> Result<GroundTexture, GeoError> {
    let tf = if &ortho.crs == planning {
        None
    } else {
        Some(Transformer::new(planning, &ortho.crs)?)
    };
    let to_ortho = |x: f64, y: f64| -> Result<[f64; 2], GeoError> {
        match &tf {
            None => Ok([x, y]),
            Some(t) => t.convert(x, y),
        }
    };
    let (w_m, h_m) = (region[2] - region[0], region[3] - region[1]);
    // The orthophoto's pixel in planning metres, at the region's centre.
    let (cx, cy) = (0.5 * (region[0] + region[2]), 0.5 * (region[1] + region[3]));
    let a = to_ortho(cx, cy)?;
    let b = to_ortho(cx + 1.0, cy)?;
    let units_per_m = DVec2::from(b).distance(DVec2::from(a)).max(1e-12);
    let native_m = ortho.dx.min(ortho.dy) / units_per_m;
    let texel = native_m
        .max(w_m.max(h_m) / MAX_TEXTURE_SIDE as f64)
        .max(1e-3);
    let width = ((w_m / texel).ceil() as u32).clamp(1, MAX_TEXTURE_SIDE);
    let height = ((h_m / texel).ceil() as u32).clamp(1, MAX_TEXTURE_SIDE);
    let size_m = [width as f64 * texel, height as f64 * texel];
    let (x0, y1) = (region[0], region[3]);
    // Exact transforms on a coarse lattice of texel centres.
    let (gw, gh) = (
        (width as usize).div_ceil(TRANSFORM_STEP) + 1,
        (height as usize).div_ceil(TRANSFORM_STEP) + 1,
    );
    let mut lattice = Vec::with_capacity(gw * gh);
    for j in 0..gh {
        for i in 0..gw {
            let x = x0 + ((i * TRANSFORM_STEP) as f64 + 0.5) * texel;
            let y = y1 - ((j * TRANSFORM_STEP) as f64 + 0.5) * texel;
            lattice.push(to_ortho(x, y)?);
        }
    }
    let mut rgba = vec![0u8; (width * height * 4) as usize];
    let mut covered = 0usize;
    for r in 0..height as usize {
        let (gj, fy) = (
            r / TRANSFORM_STEP,
            (r % TRANSFORM_STEP) as f64 / TRANSFORM_STEP as f64,
        );
        for c in 0..width as usize {
            let (gi, fx) = (
                c / TRANSFORM_STEP,
                (c % TRANSFORM_STEP) as f64 / TRANSFORM_STEP as f64,
            );
            let at = |i: usize, j: usize| lattice[j * gw + i];
            let (p00, p10, p01, p11) = (
                at(gi, gj),
                at(gi + 1, gj),
                at(gi, gj + 1),
                at(gi + 1, gj + 1),
            );
            let q = [0, 1].map(|k| {
                let top = p00[k] * (1.0 - fx) + p10[k] * fx;
                let bottom = p01[k] * (1.0 - fx) + p11[k] * fx;
                top * (1.0 - fy) + bottom * fy
            });
            if let Some(rgb) = ortho.sample(q[0], q[1]) {
                let o = (r * width as usize + c) * 4;
                for k in 0..3 {
                    rgba[o + k] = (rgb[k] * 255.0).round() as u8;
                }
                rgba[o + 3] = 255;
                covered += 1;
            }
        }
    }
    Ok(GroundTexture {
        rgba,
        width,
        height,
        x0,
        y1,
        size_m,
        covered: covered as f64 / (width as f64 * height as f64),
    })
}
