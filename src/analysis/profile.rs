//! The elevation and clearance profile along the flown path: distance flown
//! in plan view on one axis, heights on the other. Pure data; the picture is
//! drawn by [`crate::analysis::profile_png`].
//!
//! The path is the clearance check's own ([`ClearanceReport::segments`], in
//! flight order, through every via point), sampled exactly as the check
//! samples it ([`super::clearance::sample`]: n = ⌈3D length / step⌉ steps per
//! segment), so the profile's smallest clearance is the check's, not a
//! second estimate. Vertical moves (the climb from a level takeoff leg down
//! or up to photo 0) add no distance: the x axis never goes back.

use glam::DVec3;

use super::clearance::{segment_samples, ClearanceReport};
use crate::plan::{Plan, Terrain};

/// One sample of the path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProfileSample {
    /// Plan-view distance flown from above home, metres.
    pub distance_m: f64,
    /// Position in the planning CRS.
    pub x: f64,
    pub y: f64,
    /// Flight altitude, metres AMSL (the plan's vertical datum).
    pub altitude_m: f64,
    /// The B-spline surface below (None outside the model).
    pub surface_m: Option<f64>,
    /// The DEM's own bilinear height below (None outside it or on nodata).
    pub dem_m: Option<f64>,
    /// The obstacle surface below (`--obstacles`; None without one, or
    /// where it is unknown).
    pub obstacle_m: Option<f64>,
}

impl ProfileSample {
    /// The ground the clearance is measured from: the higher of the surface,
    /// the DEM and the obstacles (as [`Terrain::ground_range`]).
    pub fn ground_high_m(&self) -> Option<f64> {
        let s = self.surface_m?;
        let g = self.dem_m.map_or(s, |d| d.max(s));
        Some(self.obstacle_m.map_or(g, |o| o.max(g)))
    }

    /// The ground the AGL limit is measured from: the lower of the two.
    pub fn ground_low_m(&self) -> Option<f64> {
        let s = self.surface_m?;
        Some(self.dem_m.map_or(s, |d| d.min(s)))
    }

    /// Height above the higher ground (None where the ground is unknown).
    pub fn clearance_m(&self) -> Option<f64> {
        self.ground_high_m().map(|g| self.altitude_m - g)
    }
}

/// A point marked on the profile: a photo or a via.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProfileMark {
    pub distance_m: f64,
    pub altitude_m: f64,
    /// The photo's waypoint index (for vias, the photo it is flown after;
    /// None on the takeoff leg).
    pub index: Option<usize>,
}

/// The profile of a plan's path.
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    pub samples: Vec<ProfileSample>,
    pub photos: Vec<ProfileMark>,
    pub vias: Vec<ProfileMark>,
    /// Distances where a mission part after the first begins (at its first
    /// photo), for a mission split over batteries.
    pub part_starts_m: Vec<f64>,
    pub min_clearance_limit_m: f64,
    pub max_agl_limit_m: f64,
    /// The smallest clearance over the samples, and where (distance).
    pub min_clearance_m: f64,
    pub min_clearance_at_m: f64,
    /// The largest height above the lower ground over the samples.
    pub max_agl_m: f64,
    /// The whole plan-view length flown.
    pub length_m: f64,
}

fn same(a: [f64; 3], b: [f64; 3]) -> bool {
    DVec3::from(a).abs_diff_eq(b.into(), 1e-6)
}

/// The profile of `plan`'s path as `clearance` checked it (the report of
/// [`super::clearance::check`] on this plan, after any via insertion).
/// `part_first_photos`: the first waypoint index of each mission part (the
/// first part's, 0, marks nothing).
pub fn profile(
    terrain: &Terrain,
    plan: &Plan,
    clearance: &ClearanceReport,
    part_first_photos: &[usize],
) -> Profile {
    let step = clearance.sample_step_m;
    let wps = &plan.waypoints;
    let mut samples: Vec<ProfileSample> = Vec::new();
    let mut photo_at: Vec<Option<ProfileMark>> = vec![None; wps.len()];
    let mut vias: Vec<ProfileMark> = Vec::new();
    let mut via_done = vec![false; plan.via.len()];
    let mut dist = 0.0;
    let mut mark_photo = |k: Option<usize>, p: [f64; 3], d: f64| {
        if let Some(k) = k {
            if k < wps.len() && photo_at[k].is_none() && same(p, wps[k].air) {
                photo_at[k] = Some(ProfileMark {
                    distance_m: d,
                    altitude_m: p[2],
                    index: Some(k),
                });
            }
        }
    };
    for seg in &clearance.segments {
        let (a, b) = (seg.start, seg.end);
        let horiz = (b[0] - a[0]).hypot(b[1] - a[1]);
        let d0 = dist;
        mark_photo(seg.from, a, d0);
        for (t, p) in segment_samples(a, b, step) {
            samples.push(ProfileSample {
                distance_m: d0 + t * horiz,
                x: p.x,
                y: p.y,
                altitude_m: p.z,
                surface_m: terrain.surface.height_at(p.x, p.y),
                dem_m: terrain.dem_height_at(p.x, p.y),
                obstacle_m: terrain
                    .obstacles
                    .as_ref()
                    .and_then(|o| o.height_at(p.x, p.y)),
            });
        }
        dist = d0 + horiz;
        mark_photo(seg.to, b, dist);
        for (i, v) in plan.via.iter().enumerate() {
            if !via_done[i] && same(v.position, b) {
                via_done[i] = true;
                vias.push(ProfileMark {
                    distance_m: dist,
                    altitude_m: b[2],
                    index: v.after_index,
                });
            }
        }
    }
    let photos: Vec<ProfileMark> = photo_at.into_iter().flatten().collect();
    let part_starts_m = part_first_photos
        .iter()
        .filter(|&&k| k > 0)
        .filter_map(|&k| photos.iter().find(|m| m.index == Some(k)))
        .map(|m| m.distance_m)
        .collect();
    let (mut min_c, mut min_at, mut max_agl) = (f64::INFINITY, 0.0, f64::NEG_INFINITY);
    for s in &samples {
        if let Some(c) = s.clearance_m() {
            if c < min_c {
                min_c = c;
                min_at = s.distance_m;
            }
        }
        if let Some(g) = s.ground_low_m() {
            max_agl = max_agl.max(s.altitude_m - g);
        }
    }
    Profile {
        samples,
        photos,
        vias,
        part_starts_m,
        min_clearance_limit_m: clearance.min_clearance_limit_m,
        max_agl_limit_m: clearance.max_agl_limit_m,
        min_clearance_m: min_c,
        min_clearance_at_m: min_at,
        max_agl_m: max_agl,
        length_m: dist,
    }
}

/// The lines of a profile as `(distance, metres AMSL)` points, for a picture
/// (the PNG and the viewer's panel draw these same series).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ProfileSeries {
    /// The higher of the DEM and the surface: what the clearance is measured from.
    pub ground: Vec<[f64; 2]>,
    pub dem: Vec<[f64; 2]>,
    pub surface: Vec<[f64; 2]>,
    pub flight: Vec<[f64; 2]>,
    /// Ground + the minimum clearance: the top of the band the path must stay above.
    pub band_top: Vec<[f64; 2]>,
    /// The lower ground + the AGL limit.
    pub agl_limit: Vec<[f64; 2]>,
    pub photos: Vec<[f64; 2]>,
    pub vias: Vec<[f64; 2]>,
    pub part_starts: Vec<f64>,
    /// The heights shown: the ground, the band and the flight, and the AGL
    /// limit only when it lies near them (see [`ProfileSeries::agl_in_range`]).
    pub y_range: [f64; 2],
    /// False when the AGL limit lies so far above the flight that scaling to
    /// it would flatten the rest: it is then named at the top edge instead.
    pub agl_in_range: bool,
}

/// At most this many points a line of the viewer's profile panel (and of
/// `render --ui`): a lowest and a highest point for about every 2.5 pixels of
/// a 1280 px wide panel. Long surveys sample the path at the DEM's cell:
/// 10⁵–10⁶ samples, which egui tessellated into a 365 MB index buffer and the
/// window failed on; and a dense line's zigzag between the lows and highs
/// is drawn over itself, each pixel paid for again on a CPU rasteriser.
pub const PROFILE_DRAW_POINTS: usize = 1024;

impl ProfileSeries {
    /// The series with each line cut to at most about `max_points`: the
    /// samples in runs, each run's lowest and highest kept in order, so no
    /// dip of the ground band or the flight is lost at the panel's scale;
    /// the photo marks every k-th, at most a quarter as many (at that
    /// density they touch: a marker is a few pixels wide); the vias and
    /// part starts all. The ground
    /// and the band's top stay sample for sample (the panel fills between
    /// them). Unchanged when already that short.
    pub fn thinned(&self, max_points: usize) -> ProfileSeries {
        let runs = (max_points / 2).max(1);
        let band = if self.band_top.len() == self.ground.len() {
            envelope_indices(&self.ground, runs)
        } else {
            Vec::new()
        };
        let pick = |v: &[[f64; 2]], idx: &[usize]| idx.iter().map(|&i| v[i]).collect();
        let line = |v: &[[f64; 2]]| pick(v, &envelope_indices(v, runs));
        let (ground, band_top) = if band.is_empty() {
            (line(&self.ground), line(&self.band_top))
        } else {
            (pick(&self.ground, &band), pick(&self.band_top, &band))
        };
        let every = self.photos.len().div_ceil((max_points / 4).max(1)).max(1);
        ProfileSeries {
            ground,
            band_top,
            dem: line(&self.dem),
            surface: line(&self.surface),
            flight: line(&self.flight),
            agl_limit: line(&self.agl_limit),
            photos: self.photos.iter().step_by(every).copied().collect(),
            ..self.clone()
        }
    }
}

/// Indices of `v` (ascending) keeping at most 2 × `runs`: `v` split into
/// `runs` runs of consecutive points, each run's lowest and highest (by
/// height), the first and last point of `v` too; all of `v` when short enough.
fn envelope_indices(v: &[[f64; 2]], runs: usize) -> Vec<usize> {
    let n = v.len();
    if n <= 2 * runs {
        return (0..n).collect();
    }
    let size = n.div_ceil(runs);
    let mut out = Vec::with_capacity(2 * runs + 2);
    out.push(0);
    for start in (0..n).step_by(size) {
        let end = (start + size).min(n);
        let by_height = |a: &usize, b: &usize| v[*a][1].total_cmp(&v[*b][1]);
        let lo = (start..end).min_by(by_height).unwrap_or(start);
        let hi = (start..end).max_by(by_height).unwrap_or(start);
        out.extend([lo.min(hi), lo.max(hi)]);
    }
    out.push(n - 1);
    out.dedup();
    out
}

/// Where a point of the flown path is, for a cursor on the profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathPoint {
    pub distance_m: f64,
    /// The aircraft, planning CRS, metres AMSL.
    pub air: [f64; 3],
    /// The ground below it (the higher of DEM and surface; the flight
    /// altitude's own position where the ground is unknown).
    pub ground: [f64; 3],
}

impl Profile {
    /// The series drawn, with the y range both pictures use.
    pub fn series(&self) -> ProfileSeries {
        let s = &self.samples;
        let pts = |f: &dyn Fn(&ProfileSample) -> Option<f64>| -> Vec<[f64; 2]> {
            s.iter()
                .filter_map(|q| f(q).map(|v| [q.distance_m, v]))
                .collect()
        };
        let ground = pts(&|q| q.ground_high_m());
        let band_top = pts(&|q| q.ground_high_m().map(|g| g + self.min_clearance_limit_m));
        let agl_limit = pts(&|q| q.ground_low_m().map(|g| g + self.max_agl_limit_m));
        let flight = pts(&|q| Some(q.altitude_m));
        let fold = |v: &[[f64; 2]], f: fn(f64, f64) -> f64, init: f64| {
            v.iter().map(|q| q[1]).fold(init, f)
        };
        let lo = fold(&ground, f64::min, fold(&flight, f64::min, f64::INFINITY));
        let hi = fold(
            &band_top,
            f64::max,
            fold(&flight, f64::max, f64::NEG_INFINITY),
        );
        // The AGL limit joins the range only when that squeezes the rest by
        // at most a half.
        let agl_lo = fold(&agl_limit, f64::min, f64::INFINITY);
        let agl_in_range = agl_lo <= hi + 0.5 * (hi - lo).max(10.0);
        let hi = if agl_in_range {
            fold(&agl_limit, f64::max, hi)
        } else {
            hi
        };
        let span = (hi - lo).max(10.0);
        let mark = |m: &[ProfileMark]| m.iter().map(|m| [m.distance_m, m.altitude_m]).collect();
        ProfileSeries {
            dem: pts(&|q| q.dem_m),
            surface: pts(&|q| q.surface_m),
            ground,
            flight,
            band_top,
            agl_limit,
            photos: mark(&self.photos),
            vias: mark(&self.vias),
            part_starts: self.part_starts_m.clone(),
            // Room below for the ground fill and above for the labels.
            y_range: [lo - 0.06 * span, hi + 0.16 * span],
            agl_in_range,
        }
    }

    /// The path point at plan-view distance `d` (clamped to the path),
    /// linearly between the two samples around it; at a vertical move (two
    /// samples at one distance) the first. None without samples.
    pub fn point_at(&self, d: f64) -> Option<PathPoint> {
        let s = &self.samples;
        let first = s.first()?;
        let d = d.clamp(first.distance_m, s.last()?.distance_m);
        let i = s.partition_point(|q| q.distance_m < d).min(s.len() - 1);
        let (a, b) = if i == 0 {
            (&s[0], &s[0])
        } else {
            (&s[i - 1], &s[i])
        };
        let span = b.distance_m - a.distance_m;
        let t = if span > 0.0 {
            (d - a.distance_m) / span
        } else {
            1.0
        };
        let lerp = |u: f64, v: f64| u + t * (v - u);
        let (x, y, z) = (
            lerp(a.x, b.x),
            lerp(a.y, b.y),
            lerp(a.altitude_m, b.altitude_m),
        );
        let g = match (a.ground_high_m(), b.ground_high_m()) {
            (Some(ga), Some(gb)) => lerp(ga, gb),
            (Some(g), None) | (None, Some(g)) => g,
            (None, None) => z,
        };
        Some(PathPoint {
            distance_m: d,
            air: [x, y, z],
            ground: [x, y, g],
        })
    }

    /// Where photo `k` is taken on the profile.
    pub fn photo(&self, k: usize) -> Option<&ProfileMark> {
        self.photos.iter().find(|m| m.index == Some(k))
    }
}

#[cfg(test)]
mod thinning_tests {
    use super::*;

    fn wave(n: usize, f: impl Fn(f64) -> f64) -> Vec<[f64; 2]> {
        (0..n).map(|i| [i as f64, f(i as f64)]).collect()
    }

    #[test]
    fn a_long_profile_is_cut_to_its_envelope_and_a_short_one_kept() {
        let n = 300_000;
        // A narrow dip in the flight and a spike in the ground, one sample each.
        let mut flight = wave(n, |x| 500.0 + 20.0 * (x / 900.0).sin());
        flight[123_457][1] = 100.0;
        let mut ground = wave(n, |x| 400.0 + 30.0 * (x / 700.0).cos());
        ground[200_001][1] = 480.0;
        let band_top: Vec<[f64; 2]> = ground.iter().map(|q| [q[0], q[1] + 10.0]).collect();
        let s = ProfileSeries {
            ground: ground.clone(),
            dem: ground.clone(),
            surface: ground.clone(),
            flight: flight.clone(),
            band_top,
            agl_limit: flight.clone(),
            photos: wave(20_000, |_| 500.0),
            vias: wave(7, |_| 510.0),
            ..ProfileSeries::default()
        };
        let t = s.thinned(4096);
        for (what, line, full) in [
            ("flight", &t.flight, &flight),
            ("ground", &t.ground, &ground),
            ("dem", &t.dem, &ground),
        ] {
            assert!(line.len() <= 4096 + 2, "{what}: {} points", line.len());
            assert_eq!(line.first(), full.first(), "{what} starts where it did");
            assert_eq!(line.last(), full.last(), "{what} ends where it did");
            assert!(
                line.windows(2).all(|w| w[0][0] < w[1][0]),
                "{what}: in order"
            );
            let lo = |v: &[[f64; 2]]| v.iter().map(|q| q[1]).fold(f64::INFINITY, f64::min);
            let hi = |v: &[[f64; 2]]| v.iter().map(|q| q[1]).fold(f64::NEG_INFINITY, f64::max);
            assert_eq!(
                (lo(line), hi(line)),
                (lo(full), hi(full)),
                "{what}: envelope kept"
            );
        }
        assert!(t.flight.contains(&[123_457.0, 100.0]), "the flight's dip");
        assert!(t.ground.contains(&[200_001.0, 480.0]), "the ground's spike");
        // The fill between ground and band: the same distances.
        assert_eq!(t.ground.len(), t.band_top.len());
        assert!(t.ground.iter().zip(&t.band_top).all(|(g, b)| g[0] == b[0]));
        assert!(t.photos.len() <= 1024 && t.photos.len() >= 512);
        assert_eq!(t.vias, s.vias);
        // Short series come back as they were.
        let short = ProfileSeries {
            flight: wave(100, |x| x),
            ..ProfileSeries::default()
        };
        assert_eq!(short.thinned(4096), short);
    }
}
