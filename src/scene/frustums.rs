//! The photos' frustums and footprints: the corner rays of each photo on the
//! terrain, the regular subset built for a big plan, and the thinning the
//! renderer applies per view ([`thin_frustums`]).

use super::drape::mesh_ring;
use super::picking::ray_hit;
use super::{LayerId, Mesh, SceneOptions, Segment};
use crate::plan::gimbal::camera_frame;
use crate::plan::{Plan, Waypoint};
use crate::surface::Surface;

/// One built frustum: its photo, its place on the lines (for a regular
/// subset) and its segments.
#[derive(Debug, Clone, PartialEq)]
pub struct FrustumGroup {
    pub waypoint: usize,
    /// Rank of the photo's line among the plan's lines (0, 1, ...).
    pub line: usize,
    /// Position along its line, counted from the line's west (or south) end
    /// so neighbouring lines, flown in opposite directions, keep the same
    /// columns.
    pub along: usize,
    /// Its ranges of the frustums' and footprints' layers' segments.
    pub frustum: std::ops::Range<usize>,
    pub footprint: std::ops::Range<usize>,
    /// Footprint centre and air point (local): where it shows on screen.
    pub ground: [f32; 3],
    pub apex: [f32; 3],
}

/// Each waypoint's line rank and position along its line, counted from the
/// line's west end (south end for a line running more north–south), so the
/// columns of a regular subset line up across back-and-forth lines.
pub(crate) fn line_slots(wps: &[Waypoint]) -> Vec<(usize, usize)> {
    let mut out = vec![(0, 0); wps.len()];
    for (rank, run) in line_runs(wps).enumerate() {
        let (start, end) = (run.start, run.end - 1);
        let (a, b) = (wps[start].air, wps[end].air);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let reversed = if dx.abs() >= dy.abs() {
            dx < 0.0
        } else {
            dy < 0.0
        };
        for (k, slot) in out.iter_mut().enumerate().take(end + 1).skip(start) {
            *slot = (rank, if reversed { end - k } else { k - start });
        }
    }
    out
}

/// The index ranges of `wps`' scan lines: runs of consecutive photos on one line.
pub(crate) fn line_runs(wps: &[Waypoint]) -> impl Iterator<Item = std::ops::Range<usize>> + '_ {
    let mut start = 0;
    std::iter::from_fn(move || {
        if start >= wps.len() {
            return None;
        }
        let line = wps[start].line;
        let len = wps[start..].iter().take_while(|w| w.line == line).count();
        let run = start..start + len;
        start += len;
        Some(run)
    })
}

/// The strides of the photos' points the renderer can thin to: 1, 2, ... 2^POINT_LEVELS.
pub const POINT_LEVELS: usize = 4;

/// The photos in the order their points are uploaded when the renderer thins
/// them per view: every 16th photo of every 16th line first, then the
/// 8th ones not yet listed, and so on down to all, each level in flight order.
/// So the points kept at stride 2^m, every 2^m-th photo of every 2^m-th line
/// (in the columns [`FrustumGroup::along`] counts), are one leading range.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PhotoOrder {
    /// Waypoint indices, coarsest level first.
    pub order: Vec<u32>,
    /// `prefix[m]`: how many of `order` stride 2^m keeps (m = 0..=POINT_LEVELS; `prefix[0]` is all).
    pub prefix: Vec<u32>,
    /// Each waypoint's place in `order`.
    pub rank: Vec<u32>,
}

impl PhotoOrder {
    pub fn of(wps: &[Waypoint]) -> PhotoOrder {
        let tz = |x: usize| {
            if x == 0 {
                POINT_LEVELS
            } else {
                (x.trailing_zeros() as usize).min(POINT_LEVELS)
            }
        };
        let level: Vec<usize> = line_slots(wps)
            .into_iter()
            .map(|(line, along)| tz(line).min(tz(along)))
            .collect();
        let mut order: Vec<u32> = (0..wps.len() as u32).collect();
        // Stable: each level stays in flight order.
        order.sort_by_key(|&i| std::cmp::Reverse(level[i as usize]));
        let prefix = (0..=POINT_LEVELS)
            .map(|m| level.iter().filter(|&&l| l >= m).count() as u32)
            .collect();
        let mut rank = vec![0; wps.len()];
        for (r, &i) in order.iter().enumerate() {
            rank[i as usize] = r as u32;
        }
        PhotoOrder {
            order,
            prefix,
            rank,
        }
    }

    /// The ranges of `order` to draw at stride 2^`m`: the leading range,
    /// and the photos in `keep` with their neighbours in flight order (the
    /// one selected or looked through) wherever they are.
    pub fn ranges(&self, m: usize, keep: &[usize]) -> Vec<std::ops::Range<u32>> {
        let n = self.order.len();
        let lead = self
            .prefix
            .get(m.min(POINT_LEVELS))
            .copied()
            .unwrap_or(n as u32);
        let mut out = Vec::with_capacity(1 + 3 * keep.len());
        out.push(0..lead);
        let mut extra: Vec<u32> = keep
            .iter()
            .flat_map(|&k| k.saturating_sub(1)..(k + 2).min(n))
            .map(|w| self.rank[w])
            .filter(|&r| r >= lead)
            .collect();
        extra.sort_unstable();
        extra.dedup();
        out.extend(extra.into_iter().map(|r| r..r + 1));
        out
    }
}

/// The level of stride for points `gap_px` apart on screen: the smallest m
/// that puts kept neighbours `min_px` apart, at most [`POINT_LEVELS`]; 0
/// (all) when the gap is unknown.
pub fn point_level(gap_px: f32, min_px: f32) -> usize {
    if !gap_px.is_finite() || gap_px <= 0.0 {
        return 0;
    }
    (0..POINT_LEVELS)
        .find(|&m| gap_px * (1u32 << m) as f32 >= min_px)
        .unwrap_or(POINT_LEVELS)
}

/// Frustums and footprints of neighbouring photos overlap by design (that is
/// the overlap), so from afar they pile into a hatch where no single one can
/// be told apart. This picks what the screen can show: a regular subset,
/// every `k_along`-th photo of every `k_across`-th line, with the strides the
/// smallest that put kept neighbours at least `min_px` apart on screen
/// (median spacing of the footprint centres and of the air points, whichever
/// is closer); all of them once zoomed in that far. The photos in `keep` and
/// their neighbours in flight order are always drawn (the one looked
/// through). `project` maps a local point to screen pixels (None behind the
/// eye). Deterministic: the same view gives the same subset, so snapshots
/// are stable. Returns indices into `groups`, ascending.
pub fn thin_frustums(
    groups: &[FrustumGroup],
    project: impl Fn([f32; 3]) -> Option<[f32; 2]>,
    min_px: f32,
    keep: &[usize],
) -> Vec<usize> {
    let screen: Vec<Option<[[f32; 2]; 2]>> = groups
        .iter()
        .map(|g| Some([project(g.ground)?, project(g.apex)?]))
        .collect();
    let dist = |i: usize, j: usize| -> Option<f32> {
        let (a, b) = (screen[i]?, screen[j]?);
        let d = |p: [f32; 2], q: [f32; 2]| (p[0] - q[0]).hypot(p[1] - q[1]);
        Some(d(a[0], b[0]).min(d(a[1], b[1])))
    };
    let median = |mut v: Vec<f32>| -> Option<f32> {
        v.retain(|x| x.is_finite());
        if v.is_empty() {
            return None;
        }
        v.sort_by(f32::total_cmp);
        Some(v[v.len() / 2])
    };
    // Along: consecutive photos of one line.
    let mut along = Vec::new();
    for i in 1..groups.len() {
        let (a, b) = (&groups[i - 1], &groups[i]);
        if a.line == b.line && a.along.abs_diff(b.along) == 1 {
            along.extend(dist(i - 1, i));
        }
    }
    // Across: each photo's nearest on the next line.
    let mut across = Vec::new();
    let mut line_start = 0;
    while line_start < groups.len() {
        let l = groups[line_start].line;
        let line_end = (line_start..groups.len())
            .find(|&k| groups[k].line != l)
            .unwrap_or(groups.len());
        let next_end = (line_end..groups.len())
            .find(|&k| groups[k].line != l + 1)
            .unwrap_or(groups.len());
        for i in line_start..line_end {
            let nearest = (line_end..next_end)
                .filter_map(|j| dist(i, j))
                .fold(f32::INFINITY, f32::min);
            if nearest.is_finite() {
                across.push(nearest);
            }
        }
        line_start = line_end;
    }
    let stride = |s: Option<f32>| -> usize {
        match s {
            Some(s) if s > 1e-3 => ((min_px / s).ceil() as usize).clamp(1, 1 << 16),
            Some(_) => 1 << 16,
            None => 1,
        }
    };
    let (ka, kc) = (stride(median(along)), stride(median(across)));
    let kept = |w: usize| keep.iter().any(|&k| w.abs_diff(k) <= 1);
    (0..groups.len())
        .filter(|&i| {
            let g = &groups[i];
            (g.line.is_multiple_of(kc) && g.along.is_multiple_of(ka)) || kept(g.waypoint)
        })
        .collect()
}

/// Where the rays through the image's corners meet the terrain (front-right,
/// front-left, back-left, back-right, as in
/// [`crate::plan::pinhole::footprint_corners`]); the tangent-plane
/// corner where a ray leaves the surface's domain.
pub fn ground_corners(
    surface: &Surface,
    w: &Waypoint,
    tx: f64,
    ty: f64,
    distance_m: f64,
) -> [[f64; 3]; 4] {
    let f = camera_frame(w.heading_deg, w.gimbal_pitch_deg, w.gimbal_roll_deg);
    let signs = [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)];
    signs.map(|(sx, sy)| {
        let v = f.axis + sx * tx * f.right + sy * ty * f.up;
        // Divided by the length, not multiplied by its reciprocal: the same
        // bits as before.
        let d = (v / v.length()).to_array();
        ray_hit(surface, w.air, d, 20.0 * distance_m).unwrap_or_else(|| {
            // Tangent plane at the centre: (p − C)·n = 0.
            let r = 1.0 + tx * tx + ty * ty;
            let t = distance_m * r.sqrt();
            [0, 1, 2].map(|k| w.air[k] + t * d[k])
        })
    })
}

const FRUSTUM_COLOUR: [f32; 4] = [0.85, 0.87, 0.92, 1.0];
const FOOTPRINT_COLOUR: [f32; 4] = [1.0, 0.93, 0.55, 1.0];

/// How the footprints follow the drawn mesh: in steps of at most `step_m`,
/// `drape_m` above it along the normal.
pub(super) struct Lift {
    pub step_m: f32,
    pub drape_m: f32,
}

/// The frustums and footprints of a scene, with what the renderer thins by.
pub(super) struct Built {
    pub frustums: Vec<Segment>,
    pub footprints: Vec<Segment>,
    pub waypoints: Vec<usize>,
    pub corners: Vec<[[f32; 3]; 4]>,
    pub groups: Vec<FrustumGroup>,
}

/// The frustums and footprints `opts` asks for (none of either when both
/// are hidden).
pub(super) fn build(
    plan: &Plan,
    surface: &Surface,
    terrain_mesh: &Mesh,
    opts: &SceneOptions,
    local: &impl Fn([f64; 3]) -> [f32; 3],
    lift: Lift,
) -> Built {
    let mut out = Built {
        frustums: Vec::new(),
        footprints: Vec::new(),
        waypoints: Vec::new(),
        corners: Vec::new(),
        groups: Vec::new(),
    };
    let (show_frustums, show_footprints) = (
        opts.visible.shows(LayerId::Frustums),
        opts.visible.shows(LayerId::Footprints),
    );
    if !(show_frustums || show_footprints) {
        return out;
    }
    let n = plan.waypoints.len();
    let slots = line_slots(&plan.waypoints);
    // A fixed stride in flight order; or every photo, unless there are
    // more than `max_frustums`: then every k-th of every k-th line (a
    // regular grid the renderer thins further), in grid units.
    let k_grid = if opts.frustum_every > 0 {
        1
    } else {
        ((n as f64 / opts.max_frustums.max(1) as f64).sqrt().ceil() as usize).max(1)
    };
    let chosen: Vec<usize> = if opts.frustum_every > 0 {
        (0..n).step_by(opts.frustum_every).collect()
    } else {
        (0..n)
            .filter(|&i| slots[i].0.is_multiple_of(k_grid) && slots[i].1.is_multiple_of(k_grid))
            .collect()
    };
    let [tx, ty] = plan.params.camera.half_fov_tan();
    for (k, w) in chosen.iter().map(|&i| (i, &plan.waypoints[i])) {
        let corners = ground_corners(surface, w, tx, ty, plan.params.distance_m);
        out.waypoints.push(w.index);
        out.corners.push(corners.map(local));
        let (f0, p0) = (out.frustums.len(), out.footprints.len());
        if show_frustums {
            let o = local(w.air);
            for k in 0..4 {
                let c = local(corners[k]);
                let c2 = local(corners[(k + 1) % 4]);
                for (a, b) in [(o, c), (c, c2)] {
                    out.frustums.push(Segment {
                        a,
                        b,
                        colour_a: FRUSTUM_COLOUR,
                        colour_b: FRUSTUM_COLOUR,
                        width_px: opts.frustum_px,
                    });
                }
            }
        }
        if show_footprints {
            // On the drawn mesh, not the surface: every photo has one, so
            // this must be cheap (the viewer rebuilds them per re-plan).
            let ring: Vec<[f32; 2]> = corners
                .iter()
                .map(|&c| {
                    let l = local(c);
                    [l[0], l[1]]
                })
                .collect();
            mesh_ring(
                terrain_mesh,
                &ring,
                lift.step_m,
                lift.drape_m,
                FOOTPRINT_COLOUR,
                opts.frustum_px,
                &mut out.footprints,
            );
        }
        out.groups.push(FrustumGroup {
            waypoint: w.index,
            line: slots[k].0 / k_grid,
            along: slots[k].1 / k_grid,
            frustum: f0..out.frustums.len(),
            footprint: p0..out.footprints.len(),
            ground: local(w.footprint),
            apex: local(w.air),
        });
    }
    // A fixed stride is drawn as asked: nothing for the renderer to thin.
    if opts.frustum_every > 0 {
        out.groups.clear();
    }
    out
}

#[cfg(test)]
pub(crate) mod photo_order_tests {
    use super::*;

    /// `lines` lines of `per_line` photos, flown back and forth along x.
    pub(crate) fn lawnmower(lines: usize, per_line: usize) -> Vec<Waypoint> {
        let mut v = Vec::new();
        for l in 0..lines {
            for k in 0..per_line {
                let x = if l % 2 == 0 { k } else { per_line - 1 - k } as f64;
                v.push(Waypoint {
                    cell: 0,
                    line: l,
                    index: v.len(),
                    footprint: [10.0 * x, 30.0 * l as f64, 0.0],
                    normal: [0.0, 0.0, 1.0],
                    air: [10.0 * x, 30.0 * l as f64, 100.0],
                    course_deg: 0.0,
                    heading_deg: 0.0,
                    gimbal_pitch_deg: -90.0,
                    gimbal_roll_deg: 0.0,
                    optical_axis: [0.0, 0.0, -1.0],
                    lat: None,
                    lon: None,
                    alt_amsl_m: 100.0,
                    agl_m: 100.0,
                });
            }
        }
        v
    }

    #[test]
    fn each_stride_is_a_leading_range_of_a_regular_subset() {
        let wps = lawnmower(9, 21);
        let o = PhotoOrder::of(&wps);
        assert_eq!(o.prefix[0] as usize, wps.len());
        let mut sorted = o.order.clone();
        sorted.sort_unstable();
        assert!(
            sorted.iter().enumerate().all(|(i, &w)| i == w as usize),
            "a permutation"
        );
        let slots = line_slots(&wps);
        for m in 0..=POINT_LEVELS {
            let s = 1 << m;
            let want: Vec<u32> = (0..wps.len() as u32)
                .filter(|&i| {
                    slots[i as usize].0.is_multiple_of(s) && slots[i as usize].1.is_multiple_of(s)
                })
                .collect();
            let mut got = o.order[..o.prefix[m] as usize].to_vec();
            got.sort_unstable();
            assert_eq!(got, want, "stride {s}");
        }
        // Columns line up across back-and-forth lines: the kept photos of
        // lines 0 and 1 at stride 2 sit at the same x.
        let xs = |line: usize| -> Vec<f64> {
            let mut v: Vec<f64> = o.order[..o.prefix[1] as usize]
                .iter()
                .map(|&i| &wps[i as usize])
                .filter(|w| w.line == line)
                .map(|w| w.air[0])
                .collect();
            v.sort_by(f64::total_cmp);
            v
        };
        assert_eq!(xs(0), xs(2));
        for (i, &w) in o.order.iter().enumerate() {
            assert_eq!(o.rank[w as usize] as usize, i);
        }
    }

    #[test]
    fn kept_photos_are_drawn_at_any_stride() {
        let wps = lawnmower(5, 9);
        let o = PhotoOrder::of(&wps);
        let k = 12; // line 1, not on the coarse grid
        let r = o.ranges(POINT_LEVELS, &[k]);
        let drawn: Vec<u32> = r
            .iter()
            .flat_map(|r| r.clone())
            .map(|i| o.order[i as usize])
            .collect();
        for w in [k - 1, k, k + 1] {
            assert!(drawn.contains(&(w as u32)), "{w} in {drawn:?}");
        }
        assert_eq!(o.ranges(0, &[]), vec![0..wps.len() as u32]);
    }

    #[test]
    fn the_level_keeps_points_apart() {
        assert_eq!(point_level(5.0, 4.0), 0);
        assert_eq!(point_level(3.0, 4.0), 1);
        assert_eq!(point_level(1.1, 4.0), 2);
        assert_eq!(point_level(0.01, 4.0), POINT_LEVELS);
        assert_eq!(point_level(0.0, 4.0), 0);
        assert_eq!(point_level(f32::NAN, 4.0), 0);
    }
}
