//! The mesh renderer: indexed triangles with normal, height colour and grid
//! coordinates, lit in the shader, with the ground texture and the draped
//! map; draws the terrain layer.

use std::collections::HashMap;
use std::sync::Mutex;

use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

use super::PrimitiveRenderer;
use crate::render::pipeline;
use crate::scene::{LodView, Mesh, TerrainLod, TerrainVertex};

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Vertex {
    pos: [f32; 3],
    normal: [f32; 3],
    colour: [f32; 4],
    grid: [f32; 2],
}

/// The terrain shader's switches, each an override constant of
/// `terrain.wgsl` fixed when a pipeline is made. Branches on them are
/// compiled out: on a CPU rasteriser a branch on a uniform still costs both
/// sides for every pixel, and the viewer's height colours took about twice
/// the fill time with the ground texture's and the map's code in them
/// (docs/benchmarks.md, *Issue 14, session 8*).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub(crate) struct TerrainVariant {
    /// [`crate::render::TerrainColour`] as 0, 1, 2, 3.
    pub colour: u32,
    /// A draped map is bound.
    pub drape: bool,
    pub contours: bool,
    pub wireframe: bool,
}

impl TerrainVariant {
    fn constants(&self) -> [(&'static str, f64); 4] {
        let b = |v: bool| v as u32 as f64;
        [
            ("TERRAIN_COLOUR", self.colour as f64),
            ("DRAPE", b(self.drape)),
            ("CONTOURS", b(self.contours)),
            ("WIREFRAME", b(self.wireframe)),
        ]
    }
}

/// Made once per device: a pipeline per [`TerrainVariant`], compiled when a
/// frame first needs it (a few to some tens of milliseconds on llvmpipe, once
/// per switch turned) and kept.
pub struct TerrainRenderer {
    device: wgpu::Device,
    layout: wgpu::PipelineLayout,
    format: wgpu::TextureFormat,
    pipelines: Mutex<HashMap<TerrainVariant, wgpu::RenderPipeline>>,
    /// The pipeline [`TerrainRenderer::select`] chose for the frame being drawn.
    selected: Mutex<Option<wgpu::RenderPipeline>>,
}

/// Made per terrain mesh: its buffers (the mesh's vertices then its skirts'
/// for the level of detail; the mesh's own triangles, then the LOD's tiles),
/// and the tiles to pick from per view.
pub struct TerrainDrawData {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    count: u32,
    lod: TerrainLod,
}

impl TerrainDrawData {
    /// The index ranges of the tiles `view` shows at their level (see
    /// [`TerrainLod::levels`]), in this buffer; None (the whole mesh) when
    /// it was prepared without its level of detail.
    pub fn lod_ranges(&self, view: &LodView) -> Option<Vec<std::ops::Range<u32>>> {
        if self.lod.tiles.is_empty() {
            return None;
        }
        let levels = self.lod.levels(view);
        Some(
            self.lod
                .ranges(&levels)
                .into_iter()
                .map(|r| r.start + self.count..r.end + self.count)
                .collect(),
        )
    }

    pub fn has_lod(&self) -> bool {
        !self.lod.tiles.is_empty()
    }
}

impl TerrainRenderer {
    pub fn new(
        device: &wgpu::Device,
        layout: &wgpu::PipelineLayout,
        format: wgpu::TextureFormat,
    ) -> Self {
        let r = TerrainRenderer {
            device: device.clone(),
            layout: layout.clone(),
            format,
            pipelines: Mutex::new(HashMap::new()),
            selected: Mutex::new(None),
        };
        // The one the default frame options draw (height colours with
        // contours), now, so a first frame pays no compile.
        r.select(TerrainVariant {
            contours: true,
            ..TerrainVariant::default()
        });
        r
    }

    fn create(&self, v: TerrainVariant) -> wgpu::RenderPipeline {
        let attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x4, 3 => Float32x2];
        pipeline::create(
            &self.device,
            &self.layout,
            self.format,
            &pipeline::Spec {
                label: "terrain",
                shader: "terrain.wgsl",
                vertex_entry: "vs_terrain",
                fragment_entry: "fs_terrain",
                stride: std::mem::size_of::<Vertex>(),
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &attrs,
                blend: None,
                constants: &v.constants(),
            },
        )
    }

    /// Makes `v`'s pipeline the one `draw` uses, compiling it on its first use.
    pub fn select(&self, v: TerrainVariant) {
        // A poisoned lock only means another frame panicked mid-insert; the
        // map itself is still whole.
        let mut map = self.pipelines.lock().unwrap_or_else(|e| e.into_inner());
        let p = map.entry(v).or_insert_with(|| self.create(v)).clone();
        *self.selected.lock().unwrap_or_else(|e| e.into_inner()) = Some(p);
    }

    /// How many variants have been compiled.
    pub fn compiled(&self) -> usize {
        self.pipelines.lock().map_or(0, |m| m.len())
    }

    /// The mesh's buffers; with `lod` also its level of detail's tiles (some
    /// milliseconds once per mesh, which the PNG paths need not pay).
    pub fn prepare_with(&self, device: &wgpu::Device, mesh: &Mesh, lod: bool) -> TerrainDrawData {
        let mut lod = if lod {
            TerrainLod::build(mesh)
        } else {
            TerrainLod::default()
        };
        let vertex = |v: &TerrainVertex| Vertex {
            pos: v.pos,
            normal: v.normal,
            colour: v.colour,
            grid: v.grid,
        };
        let verts: Vec<Vertex> = mesh
            .vertices
            .iter()
            .chain(&lod.skirt_vertices)
            .map(vertex)
            .collect();
        let mut indices = mesh.indices.clone();
        indices.extend_from_slice(&lod.indices);
        // The tiles' ranges are all a frame needs of it.
        lod.skirt_vertices = Vec::new();
        lod.indices = Vec::new();
        TerrainDrawData {
            vertices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("terrain vertices"),
                contents: bytemuck::cast_slice(&verts),
                usage: wgpu::BufferUsages::VERTEX,
            }),
            indices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("terrain indices"),
                contents: bytemuck::cast_slice(&indices),
                usage: wgpu::BufferUsages::INDEX,
            }),
            count: mesh.indices.len() as u32,
            lod,
        }
    }
}

impl PrimitiveRenderer for TerrainRenderer {
    type Items = Mesh;
    type DrawData = TerrainDrawData;

    /// The whole mesh ([`TerrainRenderer::prepare_with`] adds its level of detail).
    fn prepare(&self, device: &wgpu::Device, mesh: &Mesh) -> TerrainDrawData {
        self.prepare_with(device, mesh, false)
    }

    /// The whole mesh, or the index `ranges` of its level of detail
    /// ([`TerrainDrawData::lod_ranges`]).
    fn draw(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        data: &TerrainDrawData,
        ranges: Option<&[std::ops::Range<u32>]>,
    ) {
        if data.count == 0 {
            return;
        }
        let selected = self.selected.lock().unwrap_or_else(|e| e.into_inner());
        let Some(pipeline) = selected.as_ref() else {
            return;
        };
        pass.set_pipeline(pipeline);
        pass.set_vertex_buffer(0, data.vertices.slice(..));
        pass.set_index_buffer(data.indices.slice(..), wgpu::IndexFormat::Uint32);
        match ranges {
            Some(rs) => {
                for r in rs {
                    pass.draw_indexed(r.clone(), 0, 0..1);
                }
            }
            None => pass.draw_indexed(0..data.count, 0, 0..1),
        }
    }
}
