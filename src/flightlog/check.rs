//! A flight against its plan: which photos were taken, how far each trigger
//! was from its air point, mount and heading errors, and the plan of the
//! photos to take again.
//!
//! Matching: triggers are taken in log order; each is the photo of the
//! nearest planned air point (horizontally) among those after the last
//! matched one, within [`Tolerances::match_radius_m`] (at most half the
//! smallest spacing of neighbouring photos). A trigger with none is an extra
//! (a duplicate, or one on the way). Photos no trigger matched are missed.
//!
//! Angles: the plan's heading is from grid north and its pitch and roll are
//! the gimbal's relative to a level frame at that heading (docs/conventions.md).
//! The log has the true yaw and the vehicle's roll and pitch (`CAM` R, P, Y)
//! and the mount's joint angles in the body frame (`MNT`, or at nadir, where
//! its Euler roll is degenerate, the servo outputs). The camera axis is
//! rebuilt from both, and its pitch and roll are solved again in the level
//! frame at the logged heading, so they compare with the plan's.

use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};

use super::{FlightLog, Trigger};
use crate::geo::{self, GeoError};
use crate::mission::items::enu;
use crate::plan::gimbal::{self, angle_deg};
use crate::plan::{stats, Plan, Waypoint};

/// Errors comparing a flight with its plan (bad input: exit 2).
#[derive(Debug, thiserror::Error)]
pub enum CheckError {
    #[error("{0}")]
    Input(String),
    /// A tolerance that is not a positive number; `param` is its field in
    /// [`Tolerances`] (the CLI names its flag instead).
    #[error("{param}: {msg}")]
    Tolerance { param: &'static str, msg: String },
    #[error(transparent)]
    Geo(#[from] GeoError),
}

/// What counts as taken as planned.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Tolerances {
    /// Horizontal distance of the trigger from the air point, metres.
    pub position_m: f64,
    /// Altitude difference, metres.
    pub altitude_m: f64,
    /// Gimbal pitch and roll difference, degrees.
    pub mount_deg: f64,
    /// True heading difference, degrees.
    pub heading_deg: f64,
    /// A trigger further than this from every remaining air point matches none.
    pub match_radius_m: f64,
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances {
            position_m: 0.5,
            altitude_m: 0.5,
            mount_deg: 1.0,
            heading_deg: 3.0,
            match_radius_m: 5.0,
        }
    }
}

impl Tolerances {
    /// Each must be a positive number (the message names its field).
    pub fn validate(&self) -> Result<(), CheckError> {
        for (param, v) in [
            ("position_m", self.position_m),
            ("altitude_m", self.altitude_m),
            ("mount_deg", self.mount_deg),
            ("heading_deg", self.heading_deg),
            ("match_radius_m", self.match_radius_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(CheckError::Tolerance {
                    param,
                    msg: format!("must be a positive number, got {v}"),
                });
            }
        }
        Ok(())
    }
}

/// Pitch within this of −90° reads the servo outputs where it can: there the
/// Euler roll of `MNT` is degenerate (the roll and yaw axes line up).
const NADIR_DEG: f64 = 2.0;

/// The check of one planned photo.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhotoCheck {
    /// The photo's index in the plan.
    pub index: usize,
    pub taken: bool,
    /// The camera's image number and the trigger time (s since boot).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub image: Option<i64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_s: Option<f64>,
    /// The logged position: WGS 84 and AMSL (the autopilot's estimate).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub logged: Option<[f64; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub horizontal_error_m: Option<f64>,
    /// Logged AMSL altitude minus the planned one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub altitude_error_m: Option<f64>,
    /// Achieved minus planned, degrees.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pitch_error_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub roll_error_deg: Option<f64>,
    /// Logged true yaw minus the planned true heading, in (−180, 180].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub heading_error_deg: Option<f64>,
    /// Angle between the achieved and the planned optical axis.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub axis_error_deg: Option<f64>,
    /// Where the mount angles came from: "MNT" or "RCOU".
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mount_source: Option<String>,
    pub within_tolerance: bool,
    /// Why not, one line each.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub problems: Vec<String>,
}

/// Largest absolute errors over the photos taken.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct MaxErrors {
    pub horizontal_m: f64,
    pub altitude_m: f64,
    pub pitch_deg: f64,
    pub roll_deg: f64,
    pub heading_deg: f64,
    pub axis_deg: f64,
}

/// The whole comparison.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FlightCheck {
    pub tolerances: Tolerances,
    pub planned: usize,
    pub taken: usize,
    pub missed: usize,
    pub out_of_tolerance: usize,
    /// Triggers that matched no planned photo.
    pub extra_triggers: usize,
    pub max_errors: MaxErrors,
    pub photos: Vec<PhotoCheck>,
    /// Flight modes in the order entered, and the log's ERR messages.
    pub modes: Vec<String>,
    pub errors: usize,
    /// Bytes of the log skipped as garbage or cut off at its end.
    pub log_skipped_bytes: u64,
    pub log_truncated_bytes: u64,
}

impl FlightCheck {
    /// Every photo taken within tolerance.
    pub fn ok(&self) -> bool {
        self.missed == 0 && self.out_of_tolerance == 0
    }

    /// The indices of the photos to take again, in plan order.
    pub fn reshoot_indices(&self) -> Vec<usize> {
        self.photos
            .iter()
            .filter(|p| !p.within_tolerance)
            .map(|p| p.index)
            .collect()
    }

    /// A few lines for people.
    pub fn summary(&self) -> String {
        let m = &self.max_errors;
        let t = &self.tolerances;
        let mut s = format!(
            "photos: {} planned, {} taken, {} missed, {} out of tolerance, {} extra trigger(s)\n",
            self.planned, self.taken, self.missed, self.out_of_tolerance, self.extra_triggers
        );
        if self.taken > 0 {
            s += &format!(
                "largest errors: horizontal {:.2} m (tol {}), altitude {:.2} m (tol {}), pitch {:.2}° roll {:.2}° (tol {}), heading {:.2}° (tol {}), optical axis {:.2}°\n",
                m.horizontal_m, t.position_m, m.altitude_m, t.altitude_m, m.pitch_deg, m.roll_deg,
                t.mount_deg, m.heading_deg, t.heading_deg, m.axis_deg
            );
        }
        if !self.modes.is_empty() {
            s += &format!("modes: {}\n", self.modes.join(" → "));
        }
        if self.errors > 0 {
            s += &format!(
                "the log has {} ERR message(s) (failsafes among them)\n",
                self.errors
            );
        }
        if self.log_truncated_bytes > 0 || self.log_skipped_bytes > 0 {
            s += &format!(
                "log: {} byte(s) cut off at the end, {} skipped as garbage\n",
                self.log_truncated_bytes, self.log_skipped_bytes
            );
        }
        for p in self.photos.iter().filter(|p| !p.within_tolerance).take(20) {
            s += &format!("  photo {}: {}\n", p.index, p.problems.join("; "));
        }
        let bad = self.photos.iter().filter(|p| !p.within_tolerance).count();
        if bad > 20 {
            s += &format!("  … and {} more\n", bad - 20);
        }
        s
    }
}

/// |v| ≤ tol; false for NaN (not measured is not within).
fn within(v: f64, tol: f64) -> bool {
    v.abs() <= tol
}

/// An angle wrapped into (−180, 180].
fn wrap(a: f64) -> f64 {
    let d = a.rem_euclid(360.0);
    if d > 180.0 {
        d - 360.0
    } else {
        d
    }
}

/// True minus grid north at a waypoint: the true bearing of a point 10 m
/// ahead along the grid heading (as mission export sets the yaw).
fn convergence_deg(plan: &Plan, w: &Waypoint, lat: f64, lon: f64) -> Result<f64, GeoError> {
    let h = crate::mission::items::true_heading(&plan.crs, w, lat, lon)?;
    Ok(wrap(h - w.heading_deg))
}

/// The camera axis (world ENU, grid-aligned) of a vehicle at grid yaw ψ,
/// pitch θ and roll φ (ArduPilot's Z-Y-X Euler angles) with the gimbal at
/// body-frame roll and pitch (the roll-then-pitch order of docs/conventions.md).
pub fn camera_axis(att: [f64; 3], mount_roll_deg: f64, mount_pitch_deg: f64) -> DVec3 {
    let [yaw, pitch, roll] = att.map(f64::to_radians);
    let (sy, cy) = yaw.sin_cos();
    let (sp, cp) = pitch.sin_cos();
    let (sr, cr) = roll.sin_cos();
    // Body axes in NED: the columns of Rz(ψ)·Ry(θ)·Rx(φ), written out rather
    // than composed so that the axis stays the same to the last bit.
    let body_to_ned = DMat3::from_cols(
        DVec3::new(cy * cp, sy * cp, -sp),
        DVec3::new(cy * sp * sr - sy * cr, sy * sp * sr + cy * cr, cp * sr),
        DVec3::new(cy * sp * cr + sy * sr, sy * sp * cr - cy * sr, cp * cr),
    );
    let (st, ct) = mount_pitch_deg.to_radians().sin_cos();
    let (sf, cf) = mount_roll_deg.to_radians().sin_cos();
    let ned = body_to_ned * DVec3::new(ct, sf * st, -cf * st);
    let enu = DVec3::new(ned.y, ned.x, -ned.z);
    enu / enu.length()
}

/// The achieved pose of one trigger: the waypoint as flown.
struct Achieved {
    waypoint: Waypoint,
    mount_source: Option<&'static str>,
    true_yaw: f64,
    planned_true_heading: f64,
}

fn achieved(
    plan: &Plan,
    log: &FlightLog,
    w: &Waypoint,
    tr: &Trigger,
) -> Result<Achieved, CheckError> {
    let (lat, lon) = w.lat.zip(w.lon).ok_or_else(|| {
        CheckError::Input(format!(
            "photo {} of the plan has no latitude/longitude (the plan's CRS {} has no transform to WGS 84), so no log can be matched to it",
            w.index, plan.crs
        ))
    })?;
    let conv = convergence_deg(plan, w, lat, lon)?;
    let [x, y] = geo::crs::from_lonlat(&plan.crs, tr.lon, tr.lat)?;
    let yaw_grid = (tr.attitude.yaw_deg - conv).rem_euclid(360.0);
    let servo = log.servo_mount_angles(tr);
    let mnt = tr.mount.map(|m| (m.roll_deg, m.pitch_deg));
    let near_nadir = |p: f64| (p + 90.0).abs() <= NADIR_DEG;
    let (mount, source) = match (mnt, servo) {
        (Some(m), Some(s)) if near_nadir(m.1) || near_nadir(s.1) => (Some(s), Some("RCOU")),
        (Some(m), _) if m.0.is_finite() && m.1.is_finite() => (Some(m), Some("MNT")),
        (_, Some(s)) => (Some(s), Some("RCOU")),
        _ => (None, None),
    };
    let mut wp = w.clone();
    wp.air = [x, y, tr.alt_amsl_m];
    wp.lat = Some(tr.lat);
    wp.lon = Some(tr.lon);
    wp.alt_amsl_m = tr.alt_amsl_m;
    wp.heading_deg = yaw_grid;
    if let Some((roll, pitch)) = mount {
        let att = [yaw_grid, tr.attitude.pitch_deg, tr.attitude.roll_deg];
        let axis = camera_axis(att, roll, pitch);
        // Level-frame pitch and roll at the logged heading (−axis as the "normal").
        if let Ok(g) = gimbal::solve(-axis, yaw_grid) {
            wp.gimbal_pitch_deg = g.pitch_deg;
            wp.gimbal_roll_deg = g.roll_deg;
            wp.optical_axis = g.optical_axis.to_array();
        } else {
            // The camera looked at or above the horizon.
            wp.gimbal_pitch_deg = f64::NAN;
            wp.gimbal_roll_deg = f64::NAN;
            wp.optical_axis = axis.to_array();
        }
    }
    Ok(Achieved {
        waypoint: wp,
        mount_source: source,
        true_yaw: tr.attitude.yaw_deg,
        planned_true_heading: (w.heading_deg + conv).rem_euclid(360.0),
    })
}

/// Which trigger took which photo: `out[k]` is the trigger of photo k.
fn match_triggers(
    plan: &Plan,
    log: &FlightLog,
    radius_m: f64,
) -> Result<(Vec<Option<usize>>, usize), CheckError> {
    let wps = &plan.waypoints;
    let ll: Vec<(f64, f64)> = wps
        .iter()
        .map(|w| {
            w.lat.zip(w.lon).ok_or_else(|| {
                CheckError::Input(format!(
                    "photo {} of the plan has no latitude/longitude; re-plan on a DEM with a CRS",
                    w.index
                ))
            })
        })
        .collect::<Result<_, _>>()?;
    // A radius over half the spacing of neighbouring photos would let a
    // duplicate trigger take the next photo (and shift every match after it).
    let spacing = ll
        .windows(2)
        .map(|p| {
            let d = enu(p[0].0, p[0].1, p[1].0, p[1].1);
            d[0].hypot(d[1])
        })
        .fold(f64::INFINITY, f64::min);
    let radius_m = radius_m.min(0.5 * spacing);
    let mut out = vec![None; wps.len()];
    let mut next = 0usize;
    let mut extra = 0usize;
    for (t, tr) in log.triggers.iter().enumerate() {
        if !(tr.lat.is_finite() && tr.lon.is_finite()) {
            extra += 1;
            continue;
        }
        let best = (next..wps.len())
            .map(|k| {
                let d = enu(ll[k].0, ll[k].1, tr.lat, tr.lon);
                (k, d[0].hypot(d[1]))
            })
            .filter(|&(_, d)| d <= radius_m)
            .min_by(|a, b| a.1.total_cmp(&b.1));
        match best {
            Some((k, _)) => {
                out[k] = Some(t);
                next = k + 1;
            }
            None => extra += 1,
        }
    }
    Ok((out, extra))
}

/// Compares the flight in `log` with `plan`. Also returns the plan as flown:
/// the photos taken, at their logged poses (for the coverage analysis).
pub fn compare(
    plan: &Plan,
    log: &FlightLog,
    tol: &Tolerances,
) -> Result<(FlightCheck, Plan), CheckError> {
    tol.validate()?;
    if plan.waypoints.is_empty() {
        return Err(CheckError::Input("the plan has no photos to check".into()));
    }
    let (matched, extra) = match_triggers(plan, log, tol.match_radius_m)?;
    let mut photos = Vec::with_capacity(plan.waypoints.len());
    let mut flown = Vec::new();
    let mut mx = MaxErrors::default();
    for (w, m) in plan.waypoints.iter().zip(&matched) {
        let Some(t) = *m else {
            photos.push(PhotoCheck {
                index: w.index,
                taken: false,
                image: None,
                time_s: None,
                logged: None,
                horizontal_error_m: None,
                altitude_error_m: None,
                pitch_error_deg: None,
                roll_error_deg: None,
                heading_error_deg: None,
                axis_error_deg: None,
                mount_source: None,
                within_tolerance: false,
                problems: vec!["not taken".into()],
            });
            continue;
        };
        let tr = &log.triggers[t];
        let a = achieved(plan, log, w, tr)?;
        let (lat, lon) = (w.lat.unwrap_or(0.0), w.lon.unwrap_or(0.0));
        let d = enu(lat, lon, tr.lat, tr.lon);
        let h = d[0].hypot(d[1]);
        let dz = tr.alt_amsl_m - w.alt_amsl_m;
        let dh = wrap(a.true_yaw - a.planned_true_heading);
        let mut problems = Vec::new();
        if !within(h, tol.position_m) {
            problems.push(format!(
                "{h:.2} m from its air point (tol {} m)",
                tol.position_m
            ));
        }
        if !within(dz, tol.altitude_m) {
            problems.push(format!(
                "altitude off by {dz:+.2} m (tol {} m)",
                tol.altitude_m
            ));
        }
        if !within(dh, tol.heading_deg) {
            problems.push(format!(
                "heading off by {dh:+.2}° (tol {}°)",
                tol.heading_deg
            ));
        }
        let (dp, dr, dax) = if a.mount_source.is_some() {
            let g = &a.waypoint;
            let (dp, dr) = (
                g.gimbal_pitch_deg - w.gimbal_pitch_deg,
                g.gimbal_roll_deg - w.gimbal_roll_deg,
            );
            if !within(dp, tol.mount_deg) {
                problems.push(format!(
                    "gimbal pitch off by {dp:+.2}° (tol {}°)",
                    tol.mount_deg
                ));
            }
            if !within(dr, tol.mount_deg) {
                problems.push(format!(
                    "gimbal roll off by {dr:+.2}° (tol {}°)",
                    tol.mount_deg
                ));
            }
            (
                Some(dp),
                Some(dr),
                Some(angle_deg(g.optical_axis.into(), w.optical_axis.into())),
            )
        } else {
            problems.push("the mount angles are not in the log (no MNT, no servo mount)".into());
            (None, None, None)
        };
        for (slot, v) in [
            (&mut mx.horizontal_m, Some(h)),
            (&mut mx.altitude_m, Some(dz)),
            (&mut mx.heading_deg, Some(dh)),
            (&mut mx.pitch_deg, dp),
            (&mut mx.roll_deg, dr),
            (&mut mx.axis_deg, dax),
        ] {
            if let Some(v) = v {
                // NaN (a camera above the horizon) counts as the worst.
                *slot = if v.is_nan() {
                    f64::INFINITY
                } else {
                    slot.max(v.abs())
                };
            }
        }
        photos.push(PhotoCheck {
            index: w.index,
            taken: true,
            image: Some(tr.image),
            time_s: Some(tr.time_us as f64 * 1e-6),
            logged: Some([tr.lat, tr.lon, tr.alt_amsl_m]),
            horizontal_error_m: Some(h),
            altitude_error_m: Some(dz),
            pitch_error_deg: dp,
            roll_error_deg: dr,
            heading_error_deg: Some(dh),
            axis_error_deg: dax,
            mount_source: a.mount_source.map(String::from),
            within_tolerance: problems.is_empty(),
            problems,
        });
        flown.push(a.waypoint);
    }
    let taken = photos.iter().filter(|p| p.taken).count();
    let check = FlightCheck {
        tolerances: *tol,
        planned: photos.len(),
        taken,
        missed: photos.len() - taken,
        out_of_tolerance: photos
            .iter()
            .filter(|p| p.taken && !p.within_tolerance)
            .count(),
        extra_triggers: extra,
        max_errors: mx,
        photos,
        modes: log.mode_names(),
        errors: log.errors.len(),
        log_skipped_bytes: log.skipped_bytes,
        log_truncated_bytes: log.truncated_bytes,
    };
    let as_flown = subset(plan, flown);
    Ok((check, as_flown))
}

/// `plan` with only `waypoints` (in the order given), re-indexed, with its
/// stats recomputed and no via points or analysis (they were for the whole
/// path; rerun the analysis on the result).
pub fn subset(plan: &Plan, mut waypoints: Vec<Waypoint>) -> Plan {
    for (k, w) in waypoints.iter_mut().enumerate() {
        w.index = k;
    }
    // One leg per run of photos on the same line (stats counts lines and turns).
    let mut legs: Vec<crate::plan::path::Leg> = Vec::new();
    for w in &waypoints {
        if legs.last().is_none_or(|l| l.global_line != w.line) {
            legs.push(crate::plan::path::Leg {
                cell: w.cell,
                line_in_cell: 0,
                global_line: w.line,
                reversed: false,
                heading_deg: w.course_deg,
            });
        }
    }
    let mut out = plan.clone();
    out.stats = stats::compute(&waypoints, &legs, &plan.params(), plan.stats.area_m2);
    out.waypoints = waypoints;
    out.via.clear();
    out
}

/// The plan of the photos to take again (missed or out of tolerance), in
/// their original order; None when there are none.
pub fn reshoot(plan: &Plan, check: &FlightCheck) -> Option<Plan> {
    let idx = check.reshoot_indices();
    if idx.is_empty() {
        return None;
    }
    let wps: Vec<Waypoint> = idx
        .iter()
        .filter_map(|&i| plan.waypoints.iter().find(|w| w.index == i).cloned())
        .collect();
    let mut out = subset(plan, wps);
    out.warnings.push(format!(
        "reshoot of {} photo(s) of the original plan (original indices {}); its path was not flown before: run the analysis (terracover analyze --plan … --insert-waypoints) before flying",
        idx.len(),
        compact_ranges(&idx)
    ));
    Some(out)
}

/// "0-3, 7, 9-10" from sorted indices.
fn compact_ranges(idx: &[usize]) -> String {
    let mut parts = Vec::new();
    let mut k = 0;
    while k < idx.len() {
        let mut j = k;
        while j + 1 < idx.len() && idx[j + 1] == idx[j] + 1 {
            j += 1;
        }
        parts.push(if j == k {
            idx[k].to_string()
        } else {
            format!("{}-{}", idx[k], idx[j])
        });
        k = j + 1;
    }
    parts.join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_level_vehicle_gives_the_gimbal_frame_of_the_plan() {
        for (h, p, r) in [
            (0.0, -90.0, 0.0),
            (37.0, -70.0, 12.0),
            (250.0, -85.0, -20.0),
        ] {
            let a = camera_axis([h, 0.0, 0.0], r, p);
            let want = gimbal::camera_frame(h, p, r).axis;
            assert!(angle_deg(a, want) < 1e-9, "{h} {p} {r}: {a:?} vs {want:?}");
        }
    }

    #[test]
    fn a_stabilised_servo_mount_cancels_the_vehicle_attitude() {
        // A servo mount sends target − attitude: for small angles the camera
        // axis is then (nearly) the target's; without that it would be off by
        // the attitude.
        let (h, p, r) = (10.0, -80.0, 5.0);
        let (vr, vp) = (0.3, -0.4);
        let a = camera_axis([h, vp, vr], r - vr, p - vp);
        let want = gimbal::camera_frame(h, p, r).axis;
        assert!(angle_deg(a, want) < 0.05, "{}", angle_deg(a, want));
        let raw = camera_axis([h, vp, vr], r, p);
        assert!(angle_deg(raw, want) > 0.3);
    }

    use crate::flightlog::{Attitude, MountSample};
    use crate::plan::{PlanParams, Terrain};

    /// A 15-photo plan on the bundled DEM (real terrain, UTM 11N).
    fn real_plan() -> Plan {
        let dem = crate::assets::dem().unwrap();
        let area = crate::geo::Polygon::new(vec![
            [382500.0, 3804200.0],
            [382545.0, 3804200.0],
            [382545.0, 3804240.0],
            [382500.0, 3804240.0],
        ])
        .unwrap();
        let t = Terrain::build(&dem, area, Default::default()).unwrap();
        crate::plan::run(&t, &PlanParams::default()).unwrap()
    }

    /// A trigger exactly as planned for photo `w` (level vehicle, mount on target).
    fn trigger_at(plan: &Plan, w: &Waypoint, t_us: i64) -> Trigger {
        let (lat, lon) = (w.lat.unwrap(), w.lon.unwrap());
        let conv = convergence_deg(plan, w, lat, lon).unwrap();
        Trigger {
            time_us: t_us,
            image: t_us / 1_000_000,
            lat,
            lon,
            alt_amsl_m: w.alt_amsl_m,
            rel_alt_m: 0.0,
            attitude: Attitude {
                roll_deg: 0.0,
                pitch_deg: 0.0,
                yaw_deg: (w.heading_deg + conv).rem_euclid(360.0),
            },
            mount: Some(MountSample {
                time_us: t_us,
                roll_deg: w.gimbal_roll_deg,
                pitch_deg: w.gimbal_pitch_deg,
            }),
            servos: None,
        }
    }

    #[test]
    fn duplicates_and_backtracks_are_extras_and_order_is_kept() {
        let plan = real_plan();
        let n = plan.waypoints.len();
        assert!(n >= 8, "{n}");
        let w = &plan.waypoints;
        let mut log = FlightLog::default();
        // 0, 1, 1 again (duplicate), 3, then 2 (behind the last match), 4…
        let order = [0usize, 1, 1, 3, 2]
            .into_iter()
            .chain(4..n)
            .collect::<Vec<_>>();
        for (t, &k) in order.iter().enumerate() {
            log.triggers
                .push(trigger_at(&plan, &w[k], (t as i64 + 1) * 1_000_000));
        }
        let (fc, flown) = compare(&plan, &log, &Tolerances::default()).unwrap();
        assert_eq!(fc.extra_triggers, 2);
        assert_eq!(fc.missed, 1);
        assert_eq!(fc.out_of_tolerance, 0, "{}", fc.summary());
        assert_eq!(fc.reshoot_indices(), vec![2]);
        assert!(fc.max_errors.horizontal_m < 1e-6 && fc.max_errors.axis_deg < 1e-6);
        assert!(
            fc.max_errors.heading_deg < 1e-6,
            "{}",
            fc.max_errors.heading_deg
        );
        // The plan as flown: every photo but 2, re-indexed, at the logged poses.
        assert_eq!(flown.waypoints.len(), n - 1);
        assert!(flown
            .waypoints
            .iter()
            .enumerate()
            .all(|(j, w)| w.index == j));
        let rs = reshoot(&plan, &fc).unwrap();
        assert_eq!(rs.waypoints.len(), 1);
        assert_eq!(rs.waypoints[0].air, w[2].air);
        assert_eq!(rs.stats.photos, 1);
        assert!(rs.via.is_empty());
    }

    #[test]
    fn a_vehicle_roll_uncorrected_by_the_mount_is_a_roll_error() {
        let plan = real_plan();
        let w = &plan.waypoints;
        let mut log = FlightLog::default();
        for (k, wp) in w.iter().enumerate() {
            let mut tr = trigger_at(&plan, wp, (k as i64 + 1) * 1_000_000);
            if k == 3 {
                tr.attitude.roll_deg = 2.0; // the mount did not take it out
            }
            log.triggers.push(tr);
        }
        let (fc, _) = compare(&plan, &log, &Tolerances::default()).unwrap();
        assert_eq!(fc.reshoot_indices(), vec![3]);
        let p = &fc.photos[3];
        assert!((p.roll_error_deg.unwrap() - 2.0).abs() < 0.1, "{p:?}");
        // A roll of the body about its forward axis turns the optical axis by
        // 2° times the axis's share perpendicular to that axis.
        let (sh, ch) = w[3].heading_deg.to_radians().sin_cos();
        let a = w[3].optical_axis;
        let fwd = a[0] * sh + a[1] * ch;
        let want = 2.0 * (1.0 - fwd * fwd).sqrt();
        assert!(
            (p.axis_error_deg.unwrap() - want).abs() < 0.1,
            "{want} {p:?}"
        );
        assert!(reshoot(
            &plan,
            &FlightCheck {
                photos: vec![],
                ..fc
            }
        )
        .is_none());
    }

    #[test]
    fn headings_wrap_and_ranges_compact() {
        assert_eq!(wrap(359.0 - 1.0), -2.0);
        assert_eq!(wrap(1.0 - 359.0), 2.0);
        assert_eq!(wrap(180.0), 180.0);
        assert_eq!(compact_ranges(&[0, 1, 2, 3, 7, 9, 10]), "0-3, 7, 9-10");
    }
}
