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

use super::clearance::ClearanceReport;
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
    (0..3).all(|i| (a[i] - b[i]).abs() < 1e-6)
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
        let len3 = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt();
        let horiz = (b[0] - a[0]).hypot(b[1] - a[1]);
        let n = ((len3 / step).ceil() as usize).max(1);
        let d0 = dist;
        mark_photo(seg.from, a, d0);
        for k in 0..=n {
            let t = k as f64 / n as f64;
            let p = [
                a[0] + t * (b[0] - a[0]),
                a[1] + t * (b[1] - a[1]),
                a[2] + t * (b[2] - a[2]),
            ];
            samples.push(ProfileSample {
                distance_m: d0 + t * horiz,
                x: p[0],
                y: p[1],
                altitude_m: p[2],
                surface_m: terrain.surface.height_at(p[0], p[1]),
                dem_m: terrain.dem_height_at(p[0], p[1]),
                obstacle_m: terrain
                    .obstacles
                    .as_ref()
                    .and_then(|o| o.height_at(p[0], p[1])),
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
