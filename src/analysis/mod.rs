//! Checking a plan against the photogrammetric constraints on the terrain:
//! what each photo sees (coverage, overlap count, GSD, view angle), the
//! achieved front and side overlaps, terrain clearance and the AGL limit, and
//! folding of the normal offset. docs/analysis.md says what is measured and how.
//!
//! [`analyze`] runs everything; it is kept out of [`crate::plan::run`] so that
//! re-planning after each slider change stays fast (the viewer runs the
//! analysis once a drag has settled).

pub mod clearance;
pub mod coverage;
pub mod fold;
pub mod ground;
pub mod no_fly;
pub mod overlap;
pub mod plan_file;
pub mod profile;
pub mod raster;
pub mod reconstruction;
pub mod seams;

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

pub use clearance::{ClearanceOptions, ClearanceReport, ViaPoint};
pub use coverage::{CoverageGrid, CoverageOptions, GridGeom};
pub use fold::FoldReport;
pub use ground::{DistanceToDem, SurfaceDeviation};
pub use overlap::{OverlapStat, Overlaps};
pub use plan_file::PlanFile;
pub use raster::{colour_for, overlay_values, value_range, OverlayKind};
pub use reconstruction::SuggestedOverlaps;

use crate::geo::GeoError;
use crate::plan::{Plan, Terrain};

/// Errors from the analysis. Messages name the option by its field (`cell_m`;
/// the CLI names its flag instead) or the file.
#[derive(Debug, thiserror::Error)]
pub enum AnalysisError {
    #[error("{param}: {msg}")]
    Option { param: &'static str, msg: String },
    #[error("the plan has no waypoints to analyse")]
    Empty,
    #[error("cannot write {path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("encoding {what}: {msg}")]
    Encode { what: String, msg: String },
    #[error(transparent)]
    Geo(#[from] GeoError),
}

/// Every option of the analysis.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AnalysisOptions {
    pub coverage: CoverageOptions,
    pub clearance: ClearanceOptions,
}

/// GSD over the survey area (best photo per cell), cm/px.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct GsdStat {
    pub min: f64,
    pub mean: f64,
    pub max: f64,
    /// max / min: how uniform the resolution is (1 = perfectly).
    pub ratio: f64,
}

/// Per cell, the smallest angle between a view ray that sees it and the
/// surface normal (the most frontal view), degrees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct AngleStat {
    pub mean: f64,
    pub max: f64,
}

/// The cells of the area no photo sees.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Uncovered {
    pub cells: usize,
    pub area_m2: f64,
    /// Up to 20 cell centres (planning CRS).
    pub examples: Vec<[f64; 2]>,
}

/// Photos that see each point of the area (cells inside it), over the area.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct ViewsStat {
    pub min: u16,
    pub median: f64,
    pub mean: f64,
}

/// Which checks passed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Checks {
    /// Every cell of the area is seen by at least one photo.
    pub coverage: bool,
    /// Every segment clears the terrain by the minimum.
    pub clearance: bool,
    /// No point of the path is above the maximum height above ground.
    pub agl: bool,
    /// The normal offset does not fold.
    pub no_fold: bool,
    /// No flown segment enters a no-fly zone (true without zones).
    #[serde(default = "yes")]
    pub no_fly: bool,
}

fn yes() -> bool {
    true
}

/// The analysis of a plan, as written into the plan file ([`PlanFile`], `"coverage"`) and
/// by `terracover analyze -o`. Fractions of the area are in [0, 1].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CoverageReport {
    /// Fraction of the area's cells seen by at least 1, 2, 3, 4 photos.
    pub seen_by_at_least: BTreeMap<String, f64>,
    pub gsd_cm: GsdStat,
    /// The smallest clearance above the terrain along the whole path.
    pub min_clearance_m: f64,
    /// The largest height above ground along the path.
    pub max_agl_m: f64,
    /// Grid cell size and number of cells inside the area.
    pub cell_m: f64,
    pub cells: usize,
    /// The share of a footprint one cell spans (cell / the footprint's shorter side): the
    /// measured overlaps are good to about this much (0 in reports written before it).
    #[serde(default)]
    pub overlap_resolution: f64,
    /// Photos that see nothing of the terrain (e.g. all occluded).
    pub blind_photos: usize,
    /// The GSD the plan was made for (flat ground at distance d).
    pub planned_gsd_cm: f64,
    pub view_angle_deg: AngleStat,
    pub front_overlap: OverlapStat,
    /// Side overlap over the photos a neighbouring line covers
    /// (`excepted` counts the others: line ends past the neighbour's end).
    pub side_overlap: OverlapStat,
    /// The strip both cells' photos see across each seam, as a fraction of w.
    #[serde(default)]
    pub seam_overlap: seams::SeamOverlap,
    pub planned_front_overlap: f64,
    pub planned_side_overlap: f64,
    pub uncovered: Uncovered,
    pub checks: Checks,
    pub clearance: ClearanceReport,
    pub fold: FoldReport,
    /// Photos per point over the area.
    #[serde(default)]
    pub views_per_point: ViewsStat,
    /// The share seen by ≥ 3 photos: the predicted share of the area a
    /// structure-from-motion reconstruction covers (docs/analysis.md).
    #[serde(default)]
    pub reconstruction_estimate: f64,
    /// Overlaps that would raise it (present when it is under 90 %).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub suggested_overlaps: Option<SuggestedOverlaps>,
    /// The B-spline surface against the DEM's own samples over the area.
    #[serde(default)]
    pub surface_vs_dem: SurfaceDeviation,
    /// d as achieved to the DEM along each photo's optical axis.
    #[serde(default)]
    pub distance_to_dem_m: DistanceToDem,
    /// Photos added by each placement rule (rule name → photos).
    #[serde(default)]
    pub added_photos: BTreeMap<String, i64>,
    #[serde(default)]
    pub warnings: Vec<String>,
    /// The path against the no-fly zones (absent without zones).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub no_fly: Option<no_fly::NoFlyReport>,
}

/// The photos each coverage rule added (negative: saved), from the plan's
/// `stats.added_by_rules` ([`crate::plan::rules::added_by_rules`], which
/// `terracover plan` fills); empty when the plan does not carry them.
pub fn added_photos(plan: &Plan) -> BTreeMap<String, i64> {
    let mut out = BTreeMap::new();
    if let Some(r) = &plan.stats.added_by_rules {
        out.insert("min_views".to_string(), r.min_views.photos);
        out.insert("seams".to_string(), r.seams.photos);
    }
    out
}

fn views_stat(grid: &CoverageGrid, cells: &[usize]) -> ViewsStat {
    let mut v: Vec<u16> = cells.iter().map(|&c| grid.count[c]).collect();
    if v.is_empty() {
        return ViewsStat::default();
    }
    v.sort_unstable();
    let n = v.len();
    let median = if n % 2 == 1 {
        v[n / 2] as f64
    } else {
        0.5 * (v[n / 2 - 1] as f64 + v[n / 2] as f64)
    };
    ViewsStat {
        min: v[0],
        median,
        mean: v.iter().map(|&c| c as f64).sum::<f64>() / n as f64,
    }
}

/// The result of [`analyze`]: the per-cell grid, per-photo overlaps, the report.
#[derive(Debug, Clone)]
pub struct Analysis {
    pub grid: CoverageGrid,
    pub overlaps: Overlaps,
    pub report: CoverageReport,
}

/// Analyses `plan` over `terrain`. With `opts.clearance.insert`, via points
/// are added to `plan.via` where the path is too low; the report describes the
/// path after insertion.
///
/// # Examples
///
/// Plan over the bundled DEM and area, then measure what the photos see:
///
/// ```
/// use terracover::analysis::{self, AnalysisOptions};
/// use terracover::plan::{self, PlanParams, Terrain};
/// use terracover::surface::SurfaceOptions;
///
/// let dem = terracover::assets::dem()?;
/// let area = terracover::assets::area(&dem.crs)?;
/// let terrain = Terrain::build(&dem, area, SurfaceOptions::default())?;
/// let mut plan = plan::run(&terrain, &PlanParams::default())?;
///
/// let a = analysis::analyze(&terrain, &mut plan, &AnalysisOptions::default())?;
/// // Every cell of the area is seen by at least one photo, and the path passes
/// // the safety checks (vias are inserted where it would fly too low).
/// assert_eq!(a.report.seen_by_at_least["1"], 1.0);
/// assert!(a.report.safe(), "{}", a.report.summary());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Errors
///
/// - [`AnalysisError::Option`] when `opts.coverage.cell_m` is not a positive
///   number, or makes a grid of more than [`coverage::MAX_GRID_CELLS`] cells;
/// - [`AnalysisError::Empty`] when the plan has no waypoints;
/// - [`AnalysisError::Geo`] ([`GeoError::ObstaclesUncovered`]) when the plan's
///   obstacle surface does not cover the flown path, so its clearance cannot
///   be checked.
pub fn analyze(
    terrain: &Terrain,
    plan: &mut Plan,
    opts: &AnalysisOptions,
) -> Result<Analysis, AnalysisError> {
    use crate::progress::Stage;
    let mut grid = coverage::compute(terrain, plan, &opts.coverage)?;
    let not_coverable_m2 = no_fly::mask(&mut grid, plan);
    let overlaps = {
        let _s = Stage::new("overlaps", 0);
        overlap::measure(plan, &grid)
    };
    let clearance = {
        let _s = Stage::new("clearance", 0);
        clearance::check(terrain, plan, &opts.clearance)?
    };
    let fold = {
        let _s = Stage::new("folding", 0);
        fold::check(terrain, plan)
    };
    let _rest = Stage::new("analysis rest", 0);
    let mut no_fly =
        (!plan.no_fly.is_empty()).then(|| no_fly::check(plan, &clearance, not_coverable_m2));

    let cells: Vec<usize> = (0..grid.geom.len()).filter(|&k| grid.inside[k]).collect();
    let total = cells.len().max(1) as f64;
    if let Some(r) = &mut no_fly {
        // The zone cells are masked out above: this is area − zones.
        let k = plan.params.min_views.max(1) as u16;
        let short: Vec<usize> = cells
            .iter()
            .copied()
            .filter(|&c| grid.count[c] < k)
            .collect();
        let g = grid.geom;
        r.short_examples = short
            .iter()
            .take(10)
            .map(|&c| g.centre(c % g.cols, c / g.cols))
            .collect();
        let short = short.len();
        r.short_of_min_views_m2 = short as f64 * g.cell_m * g.cell_m;
        r.seen_by_min_views = 1.0 - short as f64 / total;
    }
    let mut seen_by_at_least = BTreeMap::new();
    for k in 1..=4u16 {
        let n = cells.iter().filter(|&&c| grid.count[c] >= k).count();
        seen_by_at_least.insert(k.to_string(), n as f64 / total);
    }
    let gs: Vec<f64> = cells
        .iter()
        .map(|&c| grid.gsd_cm[c] as f64)
        .filter(|g| g.is_finite())
        .collect();
    let gsd_cm = if gs.is_empty() {
        GsdStat::default()
    } else {
        let (lo, hi) = gs
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &g| {
                (a.min(g), b.max(g))
            });
        GsdStat {
            min: lo,
            mean: gs.iter().sum::<f64>() / gs.len() as f64,
            max: hi,
            ratio: hi / lo,
        }
    };
    let angles: Vec<f64> = cells
        .iter()
        .map(|&c| grid.view_angle_deg[c] as f64)
        .filter(|a| a.is_finite())
        .collect();
    let view_angle_deg = AngleStat {
        mean: angles.iter().sum::<f64>() / angles.len().max(1) as f64,
        max: angles.iter().copied().fold(0.0, f64::max),
    };
    let missed: Vec<usize> = cells
        .iter()
        .copied()
        .filter(|&c| grid.count[c] == 0)
        .collect();
    let cell_area = grid.geom.cell_m * grid.geom.cell_m;
    let uncovered = Uncovered {
        cells: missed.len(),
        area_m2: missed.len() as f64 * cell_area,
        examples: missed
            .iter()
            .take(20)
            .map(|&k| grid.geom.centre(k % grid.geom.cols, k / grid.geom.cols))
            .collect(),
    };
    let checks = Checks {
        coverage: missed.is_empty() && !cells.is_empty(),
        clearance: clearance.too_low.is_empty(),
        agl: clearance.too_high.is_empty(),
        no_fold: !fold.folds(),
        no_fly: no_fly.as_ref().is_none_or(|r| r.ok),
    };
    let mut warnings = Vec::new();
    if !checks.coverage {
        warnings.push(format!(
            "{} cell(s) of the area ({:.1} m²) are seen by no photo, e.g. at ({:.1}, {:.1})",
            uncovered.cells,
            uncovered.area_m2,
            uncovered.examples.first().map_or(f64::NAN, |p| p[0]),
            uncovered.examples.first().map_or(f64::NAN, |p| p[1]),
        ));
    }
    if opts.coverage.cell_m.is_none() && grid.geom.cell_m > coverage::default_cell(plan) * 1.000_001
    {
        warnings.push(format!(
            "coverage measured on {:.2} m cells, coarser than the default {:.2} m (a tenth of the footprint), to keep the grid under {} cells on this area; --cell sets the size",
            grid.geom.cell_m,
            coverage::default_cell(plan),
            opts.coverage.max_default_cells
        ));
    }
    warnings.extend(clearance.failures());
    warnings.extend(no_fly.iter().flat_map(|r| r.failures()));
    warnings.extend(no_fly.iter().filter_map(|r| r.margin_note()));
    warnings.extend(no_fly.iter().filter(|r| r.short_of_min_views_m2 > 0.0).map(|r| {
        format!(
            "{:.0} m² outside the no-fly zones are seen by fewer than --min-views {} photos, e.g. at ({:.1}, {:.1}): not coverable from outside the margin within the gimbal's reach",
            r.short_of_min_views_m2,
            r.min_views,
            r.short_examples.first().map_or(f64::NAN, |p| p[0]),
            r.short_examples.first().map_or(f64::NAN, |p| p[1]),
        )
    }));
    if clearance.unchecked_samples > 0 {
        warnings.push(format!(
            "{} path sample(s) lie outside the terrain model; their clearance is unknown",
            clearance.unchecked_samples
        ));
    }
    warnings.extend(clearance.advice());
    warnings.extend(fold.suggestion.clone());
    let surface_vs_dem = ground::deviation(terrain, &grid);
    let distance_to_dem_m = ground::distance_to_dem(terrain, plan);
    let interpolating = plan.surface.mode == crate::surface::SurfaceMode::Interpolate;
    warnings.extend(ground::warning(
        &surface_vs_dem,
        &distance_to_dem_m,
        interpolating,
    ));
    let reconstruction_estimate = seen_by_at_least
        .get(reconstruction::RECONSTRUCTION_VIEWS)
        .copied()
        .unwrap_or(0.0);
    let (front_overlap, side_overlap) = (overlaps.front_stat(), overlaps.side_stat());
    let suggested_overlaps = (reconstruction_estimate < reconstruction::RECONSTRUCTION_WARN)
        .then(|| {
            reconstruction::suggest(
                plan.params.front_overlap,
                plan.params.side_overlap,
                front_overlap.min,
                side_overlap.min,
            )
        })
        .flatten();
    warnings.extend(reconstruction::warning(
        reconstruction_estimate,
        suggested_overlaps.as_ref(),
    ));
    let blind_photos = grid.seen.iter().filter(|s| s.is_empty()).count();
    if blind_photos > 0 {
        warnings.push(format!("{blind_photos} photo(s) see no terrain cell"));
    }
    let params = plan.params();
    let report = CoverageReport {
        seen_by_at_least,
        gsd_cm,
        min_clearance_m: clearance.min_clearance_m,
        max_agl_m: clearance.max_agl_m,
        cell_m: grid.geom.cell_m,
        cells: cells.len(),
        overlap_resolution: grid.geom.cell_m
            / params
                .camera
                .footprint_width(params.distance_m)
                .min(params.camera.footprint_length(params.distance_m)),
        blind_photos,
        planned_gsd_cm: params.camera.gsd_cm(params.distance_m),
        view_angle_deg,
        front_overlap,
        side_overlap,
        seam_overlap: seams::measure(plan, &grid, &terrain.region),
        planned_front_overlap: params.overlap.front,
        planned_side_overlap: params.overlap.side,
        uncovered,
        checks,
        clearance,
        fold,
        views_per_point: views_stat(&grid, &cells),
        reconstruction_estimate,
        suggested_overlaps,
        surface_vs_dem,
        distance_to_dem_m,
        added_photos: added_photos(plan),
        warnings,
        no_fly,
    };
    Ok(Analysis {
        grid,
        overlaps,
        report,
    })
}

/// The overlap resolution under which the summary gives the overlaps without a caveat.
pub const OVERLAP_RESOLUTION_GOAL: f64 = 0.02;

impl CoverageReport {
    /// Whether the safety checks (clearance and AGL) pass: a plan that fails
    /// them must not be flown.
    pub fn safe(&self) -> bool {
        self.checks.clearance && self.checks.agl && self.checks.no_fly
    }

    /// The human summary, a few lines.
    pub fn summary(&self) -> String {
        use std::fmt::Write as _;
        let mut o = String::new();
        let f = |k: &str| self.seen_by_at_least.get(k).copied().unwrap_or(0.0) * 100.0;
        let _ = writeln!(
            o,
            "coverage  seen by ≥1 {:.2} %, ≥2 {:.2} %, ≥3 {:.2} %, ≥4 {:.2} % of the {} grid cells of {:.2} m inside the area (occlusion tested)",
            f("1"),
            f("2"),
            f("3"),
            f("4"),
            self.cells,
            self.cell_m
        );
        let v = &self.views_per_point;
        let _ = writeln!(
            o,
            "views     per point min {} / median {:.1} / mean {:.2}; reconstruction estimate {:.1} % (seen by ≥ 3){}",
            v.min,
            v.median,
            v.mean,
            self.reconstruction_estimate * 100.0,
            self.suggested_overlaps.map_or(String::new(), |s| format!(
                "; --front-overlap {:.2} --side-overlap {:.2} would raise it",
                s.front, s.side
            ))
        );
        let _ = writeln!(
            o,
            "photos    added by rule: {}",
            if self.added_photos.is_empty() {
                "none reported by the planner".to_string()
            } else {
                self.added_photos
                    .iter()
                    .map(|(k, n)| format!("{k} {n}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            }
        );
        let _ = writeln!(
            o,
            "overlap   front min {:.3} / median {:.3} (planned {:.3}), side min {:.3} / median {:.3} (planned {:.3})",
            self.front_overlap.min,
            self.front_overlap.median,
            self.planned_front_overlap,
            self.side_overlap.min,
            self.side_overlap.median,
            self.planned_side_overlap
        );
        if self.overlap_resolution > OVERLAP_RESOLUTION_GOAL {
            // Coarse cells can read an overlap several hundredths low or high.
            let fine = OVERLAP_RESOLUTION_GOAL * self.cell_m / self.overlap_resolution;
            let _ = writeln!(
                o,
                "          (a {:.2} m cell is {:.3} of the footprint, so these overlaps are good to about ±{:.2}; \
                 cells of {:.2} m or less measure them to {OVERLAP_RESOLUTION_GOAL})",
                self.cell_m, self.overlap_resolution, self.overlap_resolution, fine
            );
        }
        if let (Some(min), Some(median)) = (self.seam_overlap.min, self.seam_overlap.median) {
            let _ = writeln!(
                o,
                "seams     {} seam(s): strip both cells' photos see, min {:.2} / median {:.2} of w (planned ≥ {:.3}); side overlap left out {} end photo(s)",
                self.seam_overlap.seams,
                min,
                median,
                self.planned_side_overlap,
                self.side_overlap.excepted
            );
        }
        let _ = writeln!(
            o,
            "GSD       {:.3} / {:.3} / {:.3} cm/px min/mean/max (ratio {:.3}; planned {:.3}); view angle to the normal mean {:.1}°, max {:.1}°",
            self.gsd_cm.min,
            self.gsd_cm.mean,
            self.gsd_cm.max,
            self.gsd_cm.ratio,
            self.planned_gsd_cm,
            self.view_angle_deg.mean,
            self.view_angle_deg.max
        );
        let _ = writeln!(
            o,
            "clearance min {:.1} m above the ground (limit {:.1} m), max {:.1} m above ground (limit {:.1} m), {} segments{}{}",
            self.min_clearance_m,
            self.clearance.min_clearance_limit_m,
            self.max_agl_m,
            self.clearance.max_agl_limit_m,
            self.clearance.segments.len(),
            if self.safe() { ", OK" } else { ", FAILED" },
            if self.clearance.inserted.is_empty() {
                String::new()
            } else {
                format!(", {} via point(s) inserted", self.clearance.inserted.len())
            }
        );
        if let Some(u) = &self.clearance.obstacles {
            let _ = writeln!(
                o,
                "obstacles {} ({}, {:.2} m posts{}), standing up to {:.1} m above the terrain under the path: clearance from {}; AGL from {}; d and the normal from {}",
                u.dsm.path,
                u.dsm.crs,
                u.dsm.cell_m[0].min(u.dsm.cell_m[1]),
                if u.dsm.resampled { ", resampled into the planning CRS" } else { "" },
                u.max_above_terrain_m,
                u.clearance_from,
                u.agl_from,
                u.distance_and_normal_from
            );
        }
        if let Some(nf) = &self.no_fly {
            let _ = writeln!(
                o,
                "no-fly    {} zone(s), {} reaching the flown altitudes; {} segments checked in 3D, {}; closest approach {}; {:.0} m² of the area under zones not coverable",
                nf.zones,
                nf.reaching_flown_altitudes,
                nf.segments_checked,
                if nf.ok {
                    "none enters a zone, OK".to_string()
                } else {
                    format!("{} enter a zone, FAILED", nf.violations.len())
                },
                nf.min_distance_m.map_or("—".to_string(), |d| format!("{d:.1} m")),
                nf.not_coverable_m2
            );
            let _ = writeln!(
                o,
                "          outside the zones: {:.2} % seen by ≥ {} photo(s) (--min-views), {:.0} m² seen by fewer",
                100.0 * nf.seen_by_min_views,
                nf.min_views,
                nf.short_of_min_views_m2
            );
        }
        let (dv, dd) = (&self.surface_vs_dem, &self.distance_to_dem_m);
        let _ = writeln!(
            o,
            "ground    surface − DEM {:+.2} to {:+.2} m (|median| {:.2}, |max| {:.2}) over the {} grid cells inside the area; d to the DEM along the axis {:.2} / {:.2} / {:.2} m min/median/max (planned {:.2}); clearance from the higher of the two, AGL from the lower",
            dv.min_m,
            dv.max_m,
            dv.median_abs_m,
            dv.max_abs_m,
            dv.cells,
            dd.min,
            dd.median,
            dd.max,
            dd.planned
        );
        let _ = writeln!(
            o,
            "folding   {}",
            if self.fold.folds() {
                format!(
                    "at {} waypoint(s): {:?}",
                    self.fold.affected_waypoints.len(),
                    &self.fold.affected_waypoints[..self.fold.affected_waypoints.len().min(12)]
                )
            } else {
                format!(
                    "none (smallest concave radius {})",
                    self.fold
                        .min_concave_radius_m
                        .map_or("—".to_string(), |r| format!("{r:.1} m"))
                )
            }
        );
        for w in &self.warnings {
            let _ = writeln!(o, "warning   {w}");
        }
        o
    }
}
