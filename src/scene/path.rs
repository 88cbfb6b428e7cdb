//! The flight path as segments: photo to photo through the via points, with a
//! chevron per line; and the same path drawn coarser for views that thin the
//! photos' points ([`PhotoOrder`](super::PhotoOrder)), where its 10⁴ segments
//! are more than the screen can show and each costs a CPU rasteriser its
//! triangle set-up (docs/benchmarks.md, *Issue 14, session 8*).

use std::ops::Range;

use super::frustums::{line_runs, line_slots};
use super::{lerp4, Segment, PATH_END, PATH_START, POINT_LEVELS};
use crate::analysis::ViaPoint;
use crate::plan::Waypoint;

/// The path at strides 2, 4, …, 2^[`POINT_LEVELS`]: at level m (1-based),
/// through the photos of each line in the columns the points keep at that
/// stride (every 2^m-th, counted as [`PhotoOrder`](super::PhotoOrder)
/// counts), the first and last photo of every line and every via point, so
/// it stays one connected path that flies every line and every detour; the
/// chevrons follow each level's path.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PathLevels {
    /// Every level's segments, level 1 first.
    pub segments: Vec<Segment>,
    /// `ranges[m - 1]`: level m's segments.
    pub ranges: Vec<Range<u32>>,
    /// How many segments the whole path (with its chevrons) has: the path
    /// layer these levels belong to.
    pub full: usize,
}

impl PathLevels {
    /// The range of `segments` for level `m` (1..=POINT_LEVELS; clamped).
    pub fn range(&self, m: usize) -> Option<Range<u32>> {
        let m = m.clamp(1, POINT_LEVELS);
        self.ranges.get(m - 1).cloned()
    }
}

/// One point of the flown path: a photo (its waypoint index) or a via.
struct Stop {
    pos: [f64; 3],
    /// Where it is along the flight, 0 (first photo) to 1 (last): its colour.
    t: f32,
    /// The photo's column on its line, None for a via (always kept).
    column: Option<usize>,
    /// The first or last photo of its line (always kept).
    line_end: bool,
}

/// Every stop in flight order: each photo, preceded by the vias flown between
/// it and the photo before.
fn stops(wps: &[Waypoint], via: &[ViaPoint]) -> Vec<Stop> {
    let n = wps.len();
    let t = |i: usize| i as f32 / (n.max(2) - 1) as f32;
    let slots = line_slots(wps);
    // The vias after each photo, in their order, gathered once (not a scan
    // of every via for every photo).
    let mut after: Vec<Vec<&ViaPoint>> = vec![Vec::new(); n];
    for v in via {
        if let Some(slot) = v.after_index.and_then(|i| after.get_mut(i)) {
            slot.push(v);
        }
    }
    let mut out = Vec::with_capacity(n + via.len());
    for i in 0..n {
        if i > 0 {
            let vs = std::mem::take(&mut after[i - 1]);
            let m = (vs.len() + 1) as f32;
            for (k, v) in vs.into_iter().enumerate() {
                out.push(Stop {
                    pos: v.position,
                    t: t(i - 1) + (t(i) - t(i - 1)) * (k + 1) as f32 / m,
                    column: None,
                    line_end: false,
                });
            }
        }
        let first = i == 0 || wps[i - 1].line != wps[i].line;
        let last = i + 1 == n || wps[i + 1].line != wps[i].line;
        out.push(Stop {
            pos: wps[i].air,
            t: t(i),
            column: Some(slots[i].1),
            line_end: first || last,
        });
    }
    out
}

/// The segments joining `stops` (kept by `keep`) in order.
fn joined(
    stops: &[Stop],
    keep: impl Fn(&Stop) -> bool,
    width: f32,
    local: &impl Fn([f64; 3]) -> [f32; 3],
    out: &mut Vec<Segment>,
) {
    let mut last: Option<&Stop> = None;
    for s in stops.iter().filter(|s| keep(s)) {
        if let Some(p) = last {
            out.push(Segment {
                a: local(p.pos),
                b: local(s.pos),
                colour_a: lerp4(PATH_START, PATH_END, p.t),
                colour_b: lerp4(PATH_START, PATH_END, s.t),
                width_px: width,
            });
        }
        last = Some(s);
    }
}

/// The path's segments, photo to photo through the vias flown between
/// (clearance, no-fly detours), then two per line for its chevron; and the
/// path's coarser levels.
pub fn path_segments(
    wps: &[Waypoint],
    via: &[ViaPoint],
    width: f32,
    local: &impl Fn([f64; 3]) -> [f32; 3],
    footprint_w: f64,
) -> (Vec<Segment>, PathLevels) {
    let n = wps.len();
    let stops = stops(wps, via);
    let mut out = Vec::with_capacity(n + 2 * n / 4);
    joined(&stops, |_| true, width, local, &mut out);
    let chevrons = chevrons(wps, width, local, footprint_w);
    out.extend_from_slice(&chevrons);
    let mut levels = PathLevels {
        full: out.len(),
        ..PathLevels::default()
    };
    for m in 1..=POINT_LEVELS {
        let start = levels.segments.len() as u32;
        let stride = 1usize << m;
        let keep = |s: &Stop| s.line_end || s.column.is_none_or(|c| c % stride == 0);
        joined(&stops, keep, width, local, &mut levels.segments);
        levels.segments.extend_from_slice(&chevrons);
        levels.ranges.push(start..levels.segments.len() as u32);
    }
    (out, levels)
}

/// Chevrons: one per line, at its middle waypoint, pointing along the flight.
fn chevrons(
    wps: &[Waypoint],
    width: f32,
    local: &impl Fn([f64; 3]) -> [f32; 3],
    footprint_w: f64,
) -> Vec<Segment> {
    let n = wps.len();
    let t = |i: usize| i as f32 / (n.max(2) - 1) as f32;
    let mut out = Vec::new();
    for run in line_runs(wps) {
        let mid = (run.start + run.end - 1) / 2;
        let w = &wps[mid];
        // The course, not the heading: the vehicle may fly a line with its
        // nose the other way (a gimbal that cannot tilt back, a fixed yaw),
        // and the chevron shows where it goes.
        let (s, c) = w.course_deg.to_radians().sin_cos();
        let fwd = [s, c];
        let right = [c, -s];
        let arm = 0.35 * footprint_w.max(0.1);
        let tip = [
            w.air[0] + 0.5 * arm * fwd[0],
            w.air[1] + 0.5 * arm * fwd[1],
            w.air[2],
        ];
        let colour = lerp4(PATH_START, PATH_END, t(mid));
        for side in [-1.0, 1.0] {
            let tail = [
                tip[0] - arm * fwd[0] + side * 0.6 * arm * right[0],
                tip[1] - arm * fwd[1] + side * 0.6 * arm * right[1],
                tip[2],
            ];
            out.push(Segment {
                a: local(tail),
                b: local(tip),
                colour_a: colour,
                colour_b: colour,
                width_px: width,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::frustums::photo_order_tests::lawnmower;

    fn local(p: [f64; 3]) -> [f32; 3] {
        p.map(|v| v as f32)
    }

    /// Found by looking at a render (session 11): the bundled plan's lines
    /// alternate east and west, but its vehicle keeps its nose east (94°)
    /// on nearly all of them, and the chevrons, which followed the heading,
    /// all pointed east.
    #[test]
    fn chevrons_point_along_each_lines_course_not_the_heading() {
        let mut wps = lawnmower(4, 5);
        for w in &mut wps {
            // Lines flown east and west along x, the nose always east.
            w.course_deg = if w.line % 2 == 0 { 90.0 } else { 270.0 };
            w.heading_deg = 90.0;
        }
        let chev = chevrons(&wps, 2.0, &local, 20.0);
        assert_eq!(chev.len(), 2 * 4);
        for (l, pair) in chev.chunks(2).enumerate() {
            let (first, last) = (wps[l * 5].air, wps[l * 5 + 4].air);
            let travel = (last[0] - first[0]).signum() as f32;
            for seg in pair {
                // Both arms end at the tip, which lies ahead of their tails.
                assert_eq!(seg.b, pair[0].b, "line {l}: one tip");
                assert!(
                    (seg.b[0] - seg.a[0]) * travel > 0.0,
                    "line {l}: tip {:?} not ahead of tail {:?} flying {travel}",
                    seg.b,
                    seg.a
                );
            }
        }
    }

    #[test]
    fn each_level_is_one_connected_path_through_every_line_end_and_via() {
        let (lines, per_line) = (9, 21);
        let wps = lawnmower(lines, per_line);
        let n = wps.len();
        // A detour between photos 30 and 31 (line 1).
        let via = vec![ViaPoint {
            after_index: Some(30),
            position: [55.0, 45.0, 140.0],
            agl_m: 140.0,
            lat: None,
            lon: None,
            reason: "test".into(),
        }];
        let (full, levels) = path_segments(&wps, &via, 2.5, &local, 20.0);
        let chevrons = 2 * lines;
        // The whole path: every photo to the next, one more through the via.
        assert_eq!(full.len(), n - 1 + 1 + chevrons);
        assert_eq!(levels.full, full.len());
        assert_eq!(levels.ranges.len(), POINT_LEVELS);
        let full_vertices: Vec<[f32; 3]> = full[..n].iter().map(|s| s.a).collect();
        let mut last_len = usize::MAX;
        for m in 1..=POINT_LEVELS {
            let r = levels.range(m).expect("a range per level");
            let segs = &levels.segments[r.start as usize..r.end as usize];
            let (path, chev) = segs.split_at(segs.len() - chevrons);
            assert_eq!(chev, &full[full.len() - chevrons..], "level {m}: chevrons");
            assert_eq!(
                path[0].a,
                local(wps[0].air),
                "level {m} starts at the first photo"
            );
            assert_eq!(path[path.len() - 1].b, local(wps[n - 1].air));
            for w in path.windows(2) {
                assert_eq!(w[0].b, w[1].a, "level {m}: connected");
            }
            let vertices: Vec<[f32; 3]> = path.iter().map(|s| s.a).collect();
            for p in &vertices {
                assert!(full_vertices.contains(p), "level {m}: {p:?} is on the path");
            }
            assert!(
                vertices.contains(&local(via[0].position)),
                "level {m}: the via"
            );
            for l in 0..lines {
                let (a, b) = (l * per_line, (l + 1) * per_line - 1);
                for i in [a, b] {
                    let p = local(wps[i].air);
                    assert!(
                        vertices.contains(&p) || path[path.len() - 1].b == p,
                        "level {m}: photo {i} ends line {l}"
                    );
                }
            }
            // Stops: every 2^m-th column of each line and its last one, and
            // the via; a segment fewer.
            let stride = 1usize << m;
            let per = (per_line - 1) / stride + 1 + usize::from((per_line - 1) % stride != 0);
            assert_eq!(path.len(), lines * per + 1 - 1, "level {m}");
            assert!(path.len() < last_len, "level {m} is coarser");
            last_len = path.len();
        }
    }
}
