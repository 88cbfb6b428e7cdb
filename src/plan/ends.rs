//! Line ends pushed out until the area's boundary is seen by N photos
//! (issue 10, item 5), checked with the analysis' pinhole model.
//!
//! The line layout makes N swaths cover every point by their edges at the
//! middle of each footprint ([`super::per_line`]). At a line's end the end
//! photo's footprint is sheared and tapered by the slope (a camera pitched and
//! rolled at once), so where the area's boundary runs oblique to the lines a
//! corner of it can fall outside the end photos of the lines that should see
//! it (random property runs found single cells seen by N − 1 photos there).
//! So after placement the boundary is sampled, each sample is projected into
//! the photos near it, and where fewer than N see it the ends of the lines
//! whose swath holds it are pushed out by a quarter of the footprint length
//! and their photos placed again, a few rounds at most. Occlusion is not
//! tested here; the analysis measures the result.

use glam::{DVec2, DVec3};

use super::direction::bearing_deg;
use super::footprints::{self, LineCentres};
use super::gimbal::{camera_frame, solve, CameraFrame};
use super::lines::ScanLine;
use super::PlanParams;
use crate::geo::Polygon;
use crate::surface::Surface;

/// Boundary samples this far apart (metres); the analysis' finest test
/// cells are 0.25 m, and a gap at a corner spans several of them.
const SAMPLE_M: f64 = 0.5;
/// A sample counts as seen only this far inside the image (|x|, |y| ≤ 0.99):
/// the analysis tests cell centres, which lie up to half a cell off the sample.
const INSIDE: f64 = 0.99;
/// The 3×3 bins around a sample's, its own first.
const NEIGHBOURS: [(i64, i64); 9] = [
    (0, 0),
    (-1, 0),
    (1, 0),
    (0, -1),
    (0, 1),
    (-1, -1),
    (1, -1),
    (-1, 1),
    (1, 1),
];
/// Rounds of pushing ends out.
const ROUNDS: usize = 4;

/// One photo as the check sees it: its centre and frame.
struct Shot {
    o: DVec3,
    f: CameraFrame,
}

fn shot(c: &footprints::Centre, course_deg: f64, d: f64) -> Shot {
    let n = c.normal;
    let (pitch, roll) = solve(n, course_deg)
        .map(|g| (g.pitch_deg, g.roll_deg))
        .unwrap_or((-90.0, 0.0));
    Shot {
        o: c.point + d * n,
        f: camera_frame(course_deg, pitch, roll),
    }
}

fn course(line: &ScanLine) -> f64 {
    bearing_deg(DVec2::from(line.b) - DVec2::from(line.a))
}

/// Pushes out the ends of `lines` (with their photos `placed`, in the same
/// order) until every boundary sample of `area` is seen by `params.min_views`
/// of the photos, or [`ROUNDS`] have passed. A line that would leave the
/// DEM stays as it is. Returns the number of line ends pushed out.
pub fn extend(
    rings: &[&Polygon],
    surface: &Surface,
    params: &PlanParams,
    lines: &mut [ScanLine],
    placed: &mut [LineCentres],
) -> usize {
    let n_views = params.min_views.max(1) as usize;
    let (w, l) = (params.footprint_width(), params.footprint_length());
    let d = params.distance_m;
    let [tx, ty] = params.camera.half_fov_tan();
    let samples: Vec<DVec3> = rings
        .iter()
        .flat_map(|r| boundary_samples(r, surface, lines, w, l))
        .collect();
    let b = crate::geo::polygon::bbox_union(rings.iter().map(|r| r.bbox()));
    if samples.is_empty() || lines.is_empty() {
        return 0;
    }
    let mut pushed = 0;
    for _ in 0..ROUNDS {
        // Photos binned by their centre, bins a footprint diagonal wide.
        let bin = w.hypot(l);
        let (x0, y0) = (b[0] - 2.0 * bin, b[1] - 2.0 * bin);
        let cols = (((b[2] - x0) / bin).ceil() as usize + 3).max(1);
        let rows = (((b[3] - y0) / bin).ceil() as usize + 3).max(1);
        let mut bins: Vec<Vec<(usize, usize)>> = vec![Vec::new(); cols * rows];
        // The photos' cameras, made when first needed (only those near the
        // boundary are).
        let mut shots: Vec<Vec<Option<Shot>>> = Vec::with_capacity(lines.len());
        let mut courses = Vec::with_capacity(lines.len());
        for (i, (line, lc)) in lines.iter().zip(placed.iter()).enumerate() {
            for (j, c) in lc.centres.iter().enumerate() {
                let cx = ((c.point.x - x0) / bin).floor();
                let cy = ((c.point.y - y0) / bin).floor();
                if cx >= 0.0 && cy >= 0.0 && (cx as usize) < cols && (cy as usize) < rows {
                    bins[cy as usize * cols + cx as usize].push((i, j));
                }
            }
            shots.push((0..lc.centres.len()).map(|_| None).collect());
            courses.push(course(line));
        }
        let sees = |s: &Shot, p: DVec3| {
            s.f.image(p - s.o, [tx, ty])
                .is_some_and(|(_, q)| q.x.abs() <= INSIDE && q.y.abs() <= INSIDE)
        };
        // Line ends to push out: (line, at the start a).
        let mut ends: Vec<(usize, bool)> = Vec::new();
        for &p in &samples {
            let (bx, by) = (((p.x - x0) / bin).floor(), ((p.y - y0) / bin).floor());
            let mut seen = 0;
            // The sample's own bin first: its photos are the likeliest to see it.
            'count: for (dx, dy) in NEIGHBOURS {
                {
                    let (cx, cy) = (bx as i64 + dx, by as i64 + dy);
                    if cx < 0 || cy < 0 || cx as usize >= cols || cy as usize >= rows {
                        continue;
                    }
                    for &(i, j) in &bins[cy as usize * cols + cx as usize] {
                        let s = shots[i][j]
                            .get_or_insert_with(|| shot(&placed[i].centres[j], courses[i], d));
                        if sees(s, p) {
                            seen += 1;
                            if seen >= n_views {
                                break 'count;
                            }
                        }
                    }
                }
            }
            if seen >= n_views {
                continue;
            }
            // The lines whose swath holds the sample and that end within a
            // footprint length of it.
            for (i, line) in lines.iter().enumerate() {
                let len = line.length();
                if len <= 0.0 {
                    continue;
                }
                let t = line.direction();
                let (qx, qy) = (p.x - line.a[0], p.y - line.a[1]);
                let along = qx * t[0] + qy * t[1];
                let across = -qx * t[1] + qy * t[0];
                if across.abs() > 0.5 * w {
                    continue;
                }
                if along < l {
                    ends.push((i, true));
                }
                if along > len - l {
                    ends.push((i, false));
                }
            }
        }
        ends.sort_unstable();
        ends.dedup();
        if ends.is_empty() {
            break;
        }
        let old = lines.to_vec();
        let mut changed = vec![false; lines.len()];
        for &(i, at_a) in &ends {
            let line = &mut lines[i];
            let by = 0.25 * l * line.direction();
            if at_a {
                line.a = (DVec2::from(line.a) - by).to_array();
            } else {
                line.b = (DVec2::from(line.b) + by).to_array();
            }
            changed[i] = true;
        }
        for (i, ch) in changed.iter().enumerate() {
            if *ch {
                match footprints::place(surface, &lines[i], params) {
                    Ok(lc) => {
                        placed[i] = lc;
                        pushed += 1;
                    }
                    // Pushed off the DEM: the line stays as it was.
                    Err(_) => lines[i] = old[i],
                }
            }
        }
    }
    pushed
}

/// Points along the area's boundary every [`SAMPLE_M`] (vertices included),
/// on the surface, that lie within a footprint of a line's end (elsewhere
/// the boundary runs along the lines, where the layout's edge conditions
/// hold); those off the surface are left out.
fn boundary_samples(
    area: &Polygon,
    surface: &Surface,
    lines: &[ScanLine],
    w: f64,
    l: f64,
) -> Vec<DVec3> {
    // Line ends binned by a cell as wide as the reach, so that only the 3×3
    // bins around a sample need a look.
    let reach = l + 0.5 * w;
    let b = area.bbox();
    let (x0, y0) = (b[0] - 2.0 * reach, b[1] - 2.0 * reach);
    let cols = ((b[2] - x0) / reach).ceil() as usize + 3;
    let rows = ((b[3] - y0) / reach).ceil() as usize + 3;
    let bin_of = |p: [f64; 2]| {
        let (cx, cy) = (((p[0] - x0) / reach).floor(), ((p[1] - y0) / reach).floor());
        (cx >= 0.0 && cy >= 0.0 && (cx as usize) < cols && (cy as usize) < rows)
            .then_some((cx as usize, cy as usize))
    };
    let mut bins: Vec<Vec<[f64; 2]>> = vec![Vec::new(); cols * rows];
    for line in lines {
        for e in [line.a, line.b] {
            if let Some((cx, cy)) = bin_of(e) {
                bins[cy * cols + cx].push(e);
            }
        }
    }
    let near_end = |x: f64, y: f64| {
        let Some((cx, cy)) = bin_of([x, y]) else {
            return true;
        };
        (cy.saturating_sub(1)..=(cy + 1).min(rows - 1)).any(|r| {
            (cx.saturating_sub(1)..=(cx + 1).min(cols - 1)).any(|c| {
                bins[r * cols + c]
                    .iter()
                    .any(|e| (e[0] - x).hypot(e[1] - y) <= reach)
            })
        })
    };
    let n = area.pts.len();
    let mut out = Vec::new();
    for i in 0..n {
        let (p, q) = (area.pts[i], area.pts[(i + 1) % n]);
        let len = (q[0] - p[0]).hypot(q[1] - p[1]);
        let k = (len / SAMPLE_M).ceil().max(1.0) as usize;
        for j in 0..k {
            let f = j as f64 / k as f64;
            let (x, y) = (p[0] + f * (q[0] - p[0]), p[1] + f * (q[1] - p[1]));
            if !near_end(x, y) {
                continue;
            }
            if let Some(z) = surface.height_at(x, y) {
                out.push(DVec3::new(x, y, z));
            }
        }
    }
    out
}
