//! Things draped on the terrain: a per-cell map as a texture ([`drape_grid`],
//! and the coverage maps through it, [`drape_coverage`]), and rings of
//! segments that follow the drawn mesh or the surface.

use std::sync::Arc;

use super::{mesh_point, Legend, Mesh, Scene, Segment};
use crate::analysis::coverage::CoverageGrid;
use crate::analysis::raster::{colour_for, overlay_values, value_range, OverlayKind};
use crate::surface::Surface;

/// A per-cell map draped on the terrain: RGBA cells, rows from the north,
/// over the local rectangle with west edge `x0` and north edge `y1`.
/// Transparent cells show the terrain's own colour.
#[derive(Debug, Clone, PartialEq)]
pub struct DrapeMap {
    pub x0: f32,
    pub y1: f32,
    pub cell_m: f32,
    pub cols: usize,
    pub rows: usize,
    pub rgba: Vec<u8>,
}

/// Drapes a per-cell map on the terrain as a texture (the renderer samples it
/// per fragment, nearest cell, and clips it to [`Scene::area`]), so cells keep
/// their crisp edges and nothing shows past the polygon. `rgba` holds
/// `cols × rows` cells, rows from the north, with west edge `x_min` and north
/// edge `y_max` (world). A transparent cell next to an opaque one takes its
/// colour: a cell whose centre lies outside the polygon still paints the
/// polygon's part of it. Returns the number of opaque cells.
pub fn drape_grid(
    scene: &mut Scene,
    x_min: f64,
    y_max: f64,
    cell_m: f64,
    cols: usize,
    rows: usize,
    rgba: &[u8],
) -> usize {
    if rgba.len() != cols * rows * 4 || cols == 0 || rows == 0 {
        Arc::make_mut(&mut scene.terrain).drape = None;
        return 0;
    }
    let mut out = rgba.to_vec();
    let opaque = |c: usize, r: usize| rgba[(r * cols + c) * 4 + 3] > 0;
    // Edge neighbours first, then corners: the same choice every time.
    const NB: [(isize, isize); 8] = [
        (-1, 0),
        (1, 0),
        (0, -1),
        (0, 1),
        (-1, -1),
        (1, -1),
        (-1, 1),
        (1, 1),
    ];
    for r in 0..rows {
        for c in 0..cols {
            if opaque(c, r) {
                continue;
            }
            let from = NB.iter().find_map(|&(dc, dr)| {
                let (cc, rr) = (c as isize + dc, r as isize + dr);
                (cc >= 0 && rr >= 0 && (cc as usize) < cols && (rr as usize) < rows)
                    .then_some((cc as usize, rr as usize))
                    .filter(|&(cc, rr)| opaque(cc, rr))
            });
            if let Some((cc, rr)) = from {
                let (i, j) = ((r * cols + c) * 4, (rr * cols + cc) * 4);
                out[i..i + 4].copy_from_slice(&rgba[j..j + 4]);
            }
        }
    }
    let count = rgba.chunks(4).filter(|p| p[3] > 0).count();
    // Copy-on-write: the cached plain mesh other scenes share stays plain.
    Arc::make_mut(&mut scene.terrain).drape = Some(Arc::new(DrapeMap {
        x0: (x_min - scene.origin[0]) as f32,
        y1: (y_max - scene.origin[1]) as f32,
        cell_m: cell_m as f32,
        cols,
        rows,
        rgba: out,
    }));
    count
}

/// The closed ring `ring` (x, y) as segments of one colour: each edge sampled
/// at most `step_m` apart and each sample placed by `at` (None: off the
/// terrain, which leaves a gap). The scene's draped lines, the frustums'
/// footprints and the photo view's neighbours all go through it.
pub(super) fn ring_segments(
    ring: &[[f64; 2]],
    step_m: f64,
    colour: [f32; 4],
    width_px: f32,
    at: impl Fn(f64, f64) -> Option<[f32; 3]>,
    out: &mut Vec<Segment>,
) {
    let n = ring.len();
    for i in 0..n {
        let (a, b) = (ring[i], ring[(i + 1) % n]);
        let len = (b[0] - a[0]).hypot(b[1] - a[1]);
        let steps = ((len / step_m.max(1e-3)).ceil() as usize).clamp(1, 4096);
        let mut prev = None;
        for s in 0..=steps {
            let t = s as f64 / steps as f64;
            let p = at(a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t);
            if let (Some(p0), Some(p1)) = (prev, p) {
                out.push(Segment {
                    a: p0,
                    b: p1,
                    colour_a: colour,
                    colour_b: colour,
                    width_px,
                });
            }
            prev = p;
        }
    }
}

/// The closed ring `ring` (local x, y) on the drawn mesh, in segments of at
/// most `step_m`, lifted `lift` along the normal.
pub(super) fn mesh_ring(
    m: &Mesh,
    ring: &[[f32; 2]],
    step_m: f32,
    lift: f32,
    colour: [f32; 4],
    width_px: f32,
    out: &mut Vec<Segment>,
) {
    let ring: Vec<[f64; 2]> = ring.iter().map(|p| p.map(f64::from)).collect();
    let at = |x: f64, y: f64| mesh_point(m, x as f32, y as f32, lift);
    ring_segments(&ring, step_m.into(), colour, width_px, at, out);
}

/// The closed ring `ring` (world x, y) draped on `surface` as segments of at
/// most `step_m`, floating [`Scene::drape_offset_m`] above it along the
/// normal as the scene's own draped lines do (the photo view's neighbours'
/// footprints use it).
pub fn draped_ring(
    scene: &Scene,
    surface: &Surface,
    ring: &[[f64; 2]],
    step_m: f64,
    colour: [f32; 4],
    width_px: f32,
) -> Vec<Segment> {
    let lift = scene.drape_offset_m as f64;
    let at = |x: f64, y: f64| {
        surface.at_xy(x, y).map(|sp| {
            let n = sp.normal();
            scene.to_local([0, 1, 2].map(|k| sp.p[k] + lift * n[k]))
        })
    };
    let mut out = Vec::new();
    ring_segments(ring, step_m, colour, width_px, at, &mut out);
    out
}

/// Drapes `kind`'s map of `grid` on `scene`'s terrain and sets its legend.
/// Returns the number of cells coloured and the value range.
pub fn drape_coverage(
    scene: &mut Scene,
    grid: &CoverageGrid,
    kind: OverlayKind,
) -> (usize, [f32; 2]) {
    let (geom, vals) = overlay_values(grid, kind);
    let range = value_range(kind, &vals);
    // A texture of cells, sampled nearest and clipped to the polygon by the
    // renderer: vertex colours would blur the cells and bleed past the edge.
    let rgba: Vec<u8> = vals
        .iter()
        .flat_map(|&v| colour_for(kind, v, range))
        .collect();
    let n = drape_grid(
        scene,
        geom.x_min,
        geom.y_max,
        geom.cell_m,
        geom.cols,
        geom.rows,
        &rgba,
    );
    // Overlap starts its ramp at one photo; GSD spans the range.
    let lo = match kind {
        OverlayKind::Overlap => 1.0,
        OverlayKind::Gsd => range[0],
    };
    let steps = 16;
    let ramp = (0..steps)
        .map(|k| {
            let v = lo + (range[1] - lo) * (k as f32 + 0.5) / steps as f32;
            colour_for(kind, v, range)
        })
        .collect();
    scene.legend = Legend::Map {
        title: kind.title().to_string(),
        range: [lo, range[1]],
        ramp,
        below: (kind == OverlayKind::Overlap)
            .then(|| (colour_for(kind, 0.0, range), "unseen".to_string())),
    };
    (n, range)
}
