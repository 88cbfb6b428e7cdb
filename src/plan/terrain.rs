//! The terrain of a plan: the DEM brought into a metric frame, cropped around
//! the survey area, checked for nodata under the area, and modelled as the
//! B-spline surface; plus the area's convex cells.
//!
//! Built once per DEM and area: changing overlaps, distance, camera or flight
//! parameters re-runs only [`super::run`], never this.

use std::borrow::Cow;

use super::obstacles::Obstacles;
use super::{DemInfo, PlanError, Waypoint};
use crate::dem::{Dem, Grid, NodeRange};
use crate::geo::{self, Crs, Polygon, Region};
use crate::surface::{Surface, SurfaceError, SurfaceOptions};

/// Nodes kept around the area's bounding box, on top of [`MARGIN_M`]: the
/// cubic basis reaches two nodes, and lines may reach half a footprint out.
const MARGIN_NODES: usize = 6;
/// Metres kept around the area, so footprints up to this size need no rebuild
/// (the DEM layer's, which sizes its windowed reads by it).
pub use crate::dem::MARGIN_M;

/// A DEM ready for planning.
#[derive(Debug, Clone)]
pub struct Terrain {
    /// The cropped, planar, hole-free DEM the surface was built from.
    pub dem: Dem,
    pub dem_info: DemInfo,
    pub surface: Surface,
    /// The survey area in the planning CRS: the first part's outer ring,
    /// which is the whole area when `region` is simple.
    pub area: Polygon,
    /// The whole survey region: its parts with their holes.
    pub region: Region,
    /// Its convex cells (the area itself when convex), around the holes.
    pub cells: Vec<Polygon>,
    /// With holes: convex cells of the outer rings, to plan flying over the
    /// holes (see [`Region::fly_over_cells`]); empty without holes.
    pub fly_over_cells: Vec<Polygon>,
    /// The vertical datum of the DEM's heights.
    pub vertical_datum: String,
    /// Trees and buildings (`--obstacles`): clearance and the AGL limit are
    /// measured from the higher of them and the ground; None: bare terrain.
    pub obstacles: Option<Obstacles>,
}

/// The metric CRS a DEM is planned in: its own if projected, else the UTM zone
/// of its centre.
pub fn planning_crs(dem: &Dem) -> Crs {
    if dem.crs.is_geographic() {
        let b = dem.bounds();
        Crs::Epsg(geo::crs::utm_epsg_for(
            0.5 * (b[0] + b[2]),
            0.5 * (b[1] + b[3]),
        ))
    } else {
        dem.crs.clone()
    }
}

impl Terrain {
    /// Builds the terrain for `area` (given in [`planning_crs`] of `dem`).
    pub fn build(dem: &Dem, area: Polygon, options: SurfaceOptions) -> Result<Terrain, PlanError> {
        Terrain::build_region_with_cell(dem, Region::single(area), options, None)
    }

    /// Builds the terrain for a region with holes or several parts (given
    /// in [`planning_crs`] of `dem`).
    pub fn build_region(
        dem: &Dem,
        region: Region,
        options: SurfaceOptions,
    ) -> Result<Terrain, PlanError> {
        Terrain::build_region_with_cell(dem, region, options, None)
    }

    /// [`Terrain::build`] with the surface fitted on a grid of about
    /// `surface_cell` metres ([`Terrain::build_region_with_cell`]).
    pub fn build_with_cell(
        dem: &Dem,
        area: Polygon,
        options: SurfaceOptions,
        surface_cell: Option<f64>,
    ) -> Result<Terrain, PlanError> {
        Terrain::build_region_with_cell(dem, Region::single(area), options, surface_cell)
    }

    /// [`Terrain::build_region`] with the B-spline surface fitted on a grid of about
    /// `surface_cell` metres or finer: the DEM's nodes block-averaged by the
    /// largest whole number of cells not coarser than it (none below 2). The kept DEM stays at
    /// full resolution, so clearance is still measured against the real
    /// ground: the higher of the surface and the fine DEM ([`Terrain::ground_range`]);
    /// a block mean lies below a ridge's samples, so it must never be the
    /// clearance ground on its own.
    pub fn build_region_with_cell(
        dem: &Dem,
        region: Region,
        options: SurfaceOptions,
        surface_cell: Option<f64>,
    ) -> Result<Terrain, PlanError> {
        let area = region.first_outer().clone();
        let crs = planning_crs(dem);
        // Borrowed where nothing changes: a 10⁸-cell window is hundreds of MB
        // a copy, and only the filled grid is kept.
        let planar: Cow<Dem> = if dem.crs.is_geographic() {
            let c = area_centre(region.bbox());
            let ll = geo::crs::to_lonlat(&crs, c[0], c[1])?;
            // Into the planning CRS, which the area is in, even when the
            // area's centre lies in the next zone.
            Cow::Owned(crate::dem::reproject::to_planar_in(dem, &crs, ll)?)
        } else {
            Cow::Borrowed(dem)
        };
        let (cropped, offset) = crop_around(&planar, region.bbox())?;
        let filled = check_and_fill_nodata(cropped, &region, offset)?;
        let k = surface_cell.map_or(1, |c| block_factor(c, &filled));
        let surface = if k > 1 {
            surface_of(&block_average(&filled, k)?, options)?
        } else {
            surface_of(&filled, options)?
        };
        let dom = surface.domain_xy();
        if let Some(p) = region
            .parts
            .iter()
            .flat_map(|q| &q.outer.pts)
            .find(|p| !(p[0] >= dom[0] && p[0] <= dom[2] && p[1] >= dom[1] && p[1] <= dom[3]))
        {
            return Err(PlanError::OutsideDem {
                dem: dem.source.clone(),
                msg: format!(
                    "vertex ({:.1}, {:.1}) lies outside the DEM's extent {}",
                    p[0],
                    p[1],
                    extent_text(&planar)
                ),
            });
        }
        let cells = region.cells();
        let fly_over_cells = region.fly_over_cells();
        let vertical_datum = if dem.source.to_ascii_lowercase().contains("srtm") {
            "EGM96 geoid (SRTM heights)".to_string()
        } else {
            "the DEM's heights (mean sea level)".to_string()
        };
        Ok(Terrain {
            dem_info: DemInfo {
                path: dem.source.clone(),
                crs: dem.crs.clone(),
                size: dem.window.map_or([dem.cols, dem.rows], |w| w.file_size),
                cell_m: [filled.dx, filled.dy],
                window: dem
                    .window
                    .map(|w| [w.offset[0], w.offset[1], dem.cols, dem.rows]),
                surface_cell_m: (k > 1).then_some([k as f64 * filled.dx, k as f64 * filled.dy]),
            },
            dem: filled,
            surface,
            area,
            region,
            cells,
            fly_over_cells,
            vertical_datum,
            obstacles: None,
        })
    }

    /// Adds the obstacle surface `dsm` (any CRS the DEM readers take), over
    /// the terrain's window.
    pub fn with_obstacles(mut self, dsm: &Dem) -> Result<Terrain, PlanError> {
        let window = self.dem.bounds();
        self.obstacles = Some(Obstacles::build(dsm, self.crs(), window)?);
        Ok(self)
    }

    /// The step clearance is sampled at: half a cell of the kept DEM (which
    /// stays at full resolution under a block-averaged surface, so the
    /// surface's own half cell would step over the DEM's nodes), at most 5 m,
    /// and at most one obstacle cell, so no DSM cell under the path is skipped.
    pub fn clearance_step(&self) -> f64 {
        let s = march_step(self)
            .min(0.5 * self.dem.dx.min(self.dem.dy))
            .min(5.0);
        self.obstacles.as_ref().map_or(s, |o| s.min(o.cell()))
    }

    /// The planning CRS.
    pub fn crs(&self) -> &Crs {
        &self.dem.crs
    }

    /// The convex cells to plan.
    pub fn cells(&self) -> &[Polygon] {
        &self.cells
    }

    /// The DEM's own height at planar (x, y): bilinear between the four nodes
    /// of the kept (cropped, planar, filled) grid; None outside it.
    pub fn dem_height_at(&self, x: f64, y: f64) -> Option<f64> {
        let d = &self.dem;
        let fc = (x - d.x0) / d.dx;
        let fr = (d.y0 - y) / d.dy;
        let (cmax, rmax) = ((d.cols - 1) as f64, (d.rows - 1) as f64);
        if !(fc >= 0.0 && fr >= 0.0 && fc <= cmax && fr <= rmax) {
            return None;
        }
        let (c0, r0) = (
            (fc.floor() as usize).min(d.cols.saturating_sub(2)),
            (fr.floor() as usize).min(d.rows.saturating_sub(2)),
        );
        let (c1, r1) = ((c0 + 1).min(d.cols - 1), (r0 + 1).min(d.rows - 1));
        let (tx, ty) = (fc - c0 as f64, fr - r0 as f64);
        let top = d.at(c0, r0) * (1.0 - tx) + d.at(c1, r0) * tx;
        let bottom = d.at(c0, r1) * (1.0 - tx) + d.at(c1, r1) * tx;
        let z = top * (1.0 - ty) + bottom * ty;
        z.is_finite().then_some(z)
    }

    /// The ground that clearance is measured against: the higher of the
    /// B-spline surface and the DEM's own bilinear height (the control-net
    /// surface smooths the DEM, so it can lie below a ridge's samples). None
    /// outside the surface.
    pub fn ground_at(&self, x: f64, y: f64) -> Option<f64> {
        self.ground_range(x, y).map(|g| g[1])
    }

    /// The lower and the higher of the surface and the DEM at (x, y): the
    /// clearance is measured from the higher, the height above ground for the
    /// AGL limit from the lower, so each limit holds over both.
    ///
    /// With obstacles, the higher is raised to the obstacle surface where it
    /// is higher, so clearance counts from a tree's top; the lower stays the
    /// bare terrain, since the AGL limit is a height above the surface of the
    /// earth (EU 2019/947 UAS.OPEN.010, US 14 CFR 107.51), which a canopy is
    /// not. Where the obstacle height is unknown (outside the DSM, or at its
    /// nodata) there is no ground: None, which the clearance check refuses
    /// rather than fall back on the bare terrain.
    pub fn ground_range(&self, x: f64, y: f64) -> Option<[f64; 2]> {
        let s = self.surface.height_at(x, y)?;
        let [lo, hi] = self
            .dem_height_at(x, y)
            .map_or([s, s], |d| [d.min(s), d.max(s)]);
        match &self.obstacles {
            None => Some([lo, hi]),
            Some(o) => {
                let h = o.height_at(x, y)?;
                Some([lo, hi.max(h)])
            }
        }
    }

    /// Whether the obstacle height is known at (x, y) (always, without obstacles).
    pub fn obstacle_known(&self, x: f64, y: f64) -> bool {
        self.obstacles
            .as_ref()
            .is_none_or(|o| o.height_at(x, y).is_some())
    }

    /// Fills latitude/longitude of each air point, when the CRS is known.
    pub fn add_lonlat(&self, waypoints: &mut [Waypoint]) -> Result<(), PlanError> {
        if *self.crs() == Crs::Local {
            return Ok(());
        }
        let to_ll = geo::crs::Transformer::new(self.crs(), &Crs::Epsg(4326))?;
        for w in waypoints {
            let [lon, lat] = to_ll.convert(w.air[0], w.air[1])?;
            w.lat = Some(lat);
            w.lon = Some(lon);
        }
        Ok(())
    }
}

/// The largest surface cell `--dem-resolution` may ask for, metres: a fifth
/// of [`MARGIN_M`], so the block-averaged grid still covers the area with
/// margin to spare.
pub const MAX_SURFACE_CELL_M: f64 = MARGIN_M / 5.0;

/// Cells of `dem` averaged into one surface node for a surface cell of
/// `cell` metres: the most whose block is not coarser than `cell` (1: the
/// DEM as it is).
fn block_factor(cell: f64, dem: &Dem) -> usize {
    let k = (cell / dem.dx.max(dem.dy) + 1e-9).floor();
    if k >= 2.0 {
        k as usize
    } else {
        1
    }
}

/// The mean of each `k × k` block of nodes, placed at the block's centre.
fn block_average(dem: &Dem, k: usize) -> Result<Dem, PlanError> {
    let (cols, rows) = (dem.cols / k, dem.rows / k);
    let mut z = Vec::with_capacity(cols * rows);
    for r in 0..rows {
        for c in 0..cols {
            let mut sum = 0.0;
            for rr in r * k..(r + 1) * k {
                sum += dem.z[rr * dem.cols + c * k..rr * dem.cols + (c + 1) * k]
                    .iter()
                    .sum::<f64>();
            }
            z.push(sum / (k * k) as f64);
        }
    }
    let half = (k - 1) as f64 / 2.0;
    Dem::new(
        dem.source.clone(),
        dem.crs.clone(),
        cols,
        rows,
        dem.x0 + half * dem.dx,
        dem.y0 - half * dem.dy,
        k as f64 * dem.dx,
        k as f64 * dem.dy,
        z,
    )
    .map_err(|e| PlanError::OutsideDem {
        dem: dem.source.clone(),
        msg: format!("--dem-resolution of {k} cells: {e}"),
    })
}

/// The DEM's extent as every message states it: its node bounds in the
/// planning CRS (the one the area is in), one decimal, and the CRS. One
/// function so two messages never give the same DEM two extents.
pub fn extent_text(dem: &Dem) -> String {
    let mut b = dem.bounds();
    if let Some(w) = dem.window {
        // The file's extent, not the window's.
        let (x0, y0) = (
            dem.x0 - w.offset[0] as f64 * dem.dx,
            dem.y0 + w.offset[1] as f64 * dem.dy,
        );
        b = [
            x0,
            y0 - (w.file_size[1] - 1) as f64 * dem.dy,
            x0 + (w.file_size[0] - 1) as f64 * dem.dx,
            y0,
        ];
    }
    bounds_text(b, &dem.crs)
}

pub(super) fn bounds_text(b: [f64; 4], crs: &Crs) -> String {
    format!(
        "[{:.1}, {:.1}]–[{:.1}, {:.1}] ({crs})",
        b[0], b[1], b[2], b[3]
    )
}

/// The error for an area whose box `b` does not meet the DEM `dem` (a
/// name) of extent `extent` (as [`extent_text`] gives it).
pub(super) fn area_misses(dem: &str, b: [f64; 4], extent: &str) -> PlanError {
    PlanError::OutsideDem {
        dem: dem.to_string(),
        msg: format!(
            "the area's extent [{:.1}, {:.1}]–[{:.1}, {:.1}] does not meet the DEM's extent {extent}",
            b[0], b[1], b[2], b[3]
        ),
    }
}

fn area_centre(b: [f64; 4]) -> [f64; 2] {
    [0.5 * (b[0] + b[2]), 0.5 * (b[1] + b[3])]
}

/// The nodes of `grid` the terrain keeps around an area of bounding box `b`
/// (`[xmin, ymin, xmax, ymax]`, in the grid's CRS): the box plus [`MARGIN_M`]
/// and [`MARGIN_NODES`], clamped to the grid. A DEM read by this window
/// ([`crate::dem::load_window`]) holds exactly the nodes a whole read would
/// be cropped to.
pub fn crop_range(grid: &Grid, b: [f64; 4]) -> NodeRange {
    let col = |x: f64| ((x - grid.x0) / grid.dx).floor();
    let row = |y: f64| ((grid.y0 - y) / grid.dy).floor();
    let mx = MARGIN_M / grid.dx + MARGIN_NODES as f64;
    let my = MARGIN_M / grid.dy + MARGIN_NODES as f64;
    let clamp_c = |v: f64| v.clamp(0.0, grid.cols as f64) as usize;
    let clamp_r = |v: f64| v.clamp(0.0, grid.rows as f64) as usize;
    let (c0, c1) = (clamp_c(col(b[0]) - mx), clamp_c(col(b[2]) + mx + 2.0));
    let (r0, r1) = (clamp_r(row(b[3]) - my), clamp_r(row(b[1]) + my + 2.0));
    NodeRange { c0, r0, c1, r1 }
}

/// The window to read of a DEM of geometry `grid` for an area whose box is `b` (in the grid's
/// CRS, which must be the planning CRS): None where the area's box is not
/// inside the grid's nodes, so that the whole read and its messages about an
/// area leaving the DEM stay as they are.
pub fn read_window_for(grid: &Grid, b: [f64; 4]) -> Option<NodeRange> {
    if grid.crs.is_geographic() {
        return None;
    }
    box_inside(b, grid.bounds()).then(|| crop_range(grid, b))
}

/// Whether box `inner` lies within box `outer` (`[xmin, ymin, xmax, ymax]`).
pub fn box_inside(inner: [f64; 4], outer: [f64; 4]) -> bool {
    inner[0] >= outer[0] && inner[1] >= outer[1] && inner[2] <= outer[2] && inner[3] <= outer[3]
}

/// Whether boxes `a` and `b` (`[xmin, ymin, xmax, ymax]`) share a point.
pub fn boxes_meet(a: [f64; 4], b: [f64; 4]) -> bool {
    a[0] <= b[2] && b[0] <= a[2] && a[1] <= b[3] && b[1] <= a[3]
}

/// The DEM's nodes within the area's bounding box plus the margins, and the
/// (col, row) of the crop's first node in the file. A DEM read by window is
/// that crop already.
fn crop_around(dem: &Dem, b: [f64; 4]) -> Result<(Cow<'_, Dem>, [usize; 2]), PlanError> {
    if let Some(w) = dem.window {
        return Ok((Cow::Borrowed(dem), w.offset));
    }
    if !boxes_meet(dem.bounds(), b) {
        return Err(area_misses(&dem.source, b, &extent_text(dem)));
    }
    let NodeRange { c0, r0, c1, r1 } = crop_range(&dem.grid(), b);
    let crop = dem
        .crop(c0, r0, c1, r1)
        .map_err(|e| PlanError::OutsideDem {
            dem: dem.source.clone(),
            msg: e.to_string(),
        })?;
    Ok((Cow::Owned(crop), [c0, r0]))
}

/// Refuses nodata near the area (within two nodes, the reach of a cubic
/// basis), then fills the rest by repeated averaging of valid neighbours so the
/// surface is defined everywhere; filled nodes never shape the surface over the
/// area.
fn check_and_fill_nodata(
    dem: Cow<'_, Dem>,
    region: &Region,
    offset: [usize; 2],
) -> Result<Dem, PlanError> {
    let reach = 2.0 * dem.dx.max(dem.dy) * std::f64::consts::SQRT_2;
    let mut bad = Vec::new();
    for r in 0..dem.rows {
        for c in 0..dem.cols {
            if dem.at(c, r).is_nan() {
                let p = dem.node_xy(c, r);
                // Under the outer rings, holes included: lines may fly over a
                // hole and photos see into it.
                let near = |a: &Polygon| a.contains(p) || a.distance_to_boundary(p) <= reach;
                if region.parts.iter().any(|q| near(&q.outer)) {
                    bad.push((c, r));
                }
            }
        }
    }
    if !bad.is_empty() {
        let examples = bad
            .iter()
            .take(5)
            .map(|&(c, r)| {
                let [x, y] = dem.node_xy(c, r);
                format!("({}, {}) at ({x:.1}, {y:.1})", c + offset[0], r + offset[1])
            })
            .collect::<Vec<_>>()
            .join(", ");
        return Err(PlanError::NodataInArea {
            dem: dem.source.clone(),
            count: bad.len(),
            examples,
        });
    }
    if !dem.z.iter().any(|z| z.is_nan()) {
        return Ok(dem.into_owned());
    }
    let mut out = dem.into_owned();
    // Only its shape is needed beside `out`, not a copy of the grid.
    let (cols, rows) = (out.cols, out.rows);
    for _ in 0..(cols + rows) {
        let prev = out.z.clone();
        let mut left = false;
        for r in 0..rows {
            for c in 0..cols {
                if !prev[r * cols + c].is_nan() {
                    continue;
                }
                let mut sum = 0.0;
                let mut n = 0;
                for (dc, dr) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)] {
                    let (cc, rr) = (c as i64 + dc, r as i64 + dr);
                    if cc >= 0 && rr >= 0 && (cc as usize) < cols && (rr as usize) < rows {
                        let v = prev[rr as usize * cols + cc as usize];
                        if !v.is_nan() {
                            sum += v;
                            n += 1;
                        }
                    }
                }
                if n > 0 {
                    out.z[r * cols + c] = sum / n as f64;
                } else {
                    left = true;
                }
            }
        }
        if !left {
            break;
        }
    }
    if out.z.iter().any(|z| z.is_nan()) {
        return Err(PlanError::NodataInArea {
            dem: out.source.clone(),
            count: out.z.iter().filter(|z| z.is_nan()).count(),
            examples: "(the whole crop)".into(),
        });
    }
    Ok(out)
}
/// The surface of a planar DEM: its nodes as the plain grid
/// [`Surface::from_grid`] takes (columns west to east, rows turned south to
/// north so that y increases and the normal points up). Every node must be
/// finite: the terrain builder fills or rejects nodata first.
pub fn surface_of(dem: &Dem, options: SurfaceOptions) -> Result<Surface, SurfaceError> {
    let xs: Vec<f64> = (0..dem.cols).map(|c| dem.node_xy(c, 0)[0]).collect();
    let ys: Vec<f64> = (0..dem.rows).rev().map(|r| dem.node_xy(0, r)[1]).collect();
    let nv = dem.rows;
    let mut z = vec![0.0; dem.cols * nv];
    for i in 0..dem.cols {
        for j in 0..nv {
            z[i * nv + j] = dem.at(i, dem.rows - 1 - j);
        }
    }
    Surface::from_grid(xs, ys, z, options)
}

/// Half the DEM's (surface's) node spacing: the ray-marching step.
pub fn march_step(terrain: &Terrain) -> f64 {
    let s = &terrain.surface;
    let dx = (s.xs[s.xs.len() - 1] - s.xs[0]) / (s.xs.len() - 1).max(1) as f64;
    let dy = (s.ys[s.ys.len() - 1] - s.ys[0]) / (s.ys.len() - 1).max(1) as f64;
    0.5 * dx.min(dy)
}
