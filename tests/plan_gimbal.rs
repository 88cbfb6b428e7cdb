//! Pitch-only gimbals on real DEMs: the heading turns the tilt into the pitch
//! plane (roll 0, the axis still −n), and the analysis measures what that does
//! to the footprints, overlaps and coverage against a pitch-roll gimbal.

mod common;

use std::path::Path;

use common::*;
use glam::DVec3;
use terracover::analysis::{self, AnalysisOptions, CoverageReport};
use terracover::plan::gimbal::{self, angle_deg, GimbalMode, GimbalRange, FLAT_TILT_DEG};
use terracover::plan::{self, Camera, Plan, PlanParams, Terrain};
use terracover::surface::SurfaceOptions;

const SHARED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/dem");

fn bundled() -> Terrain {
    let dem = terracover::assets::dem().unwrap();
    let area = terracover::assets::area(&dem.crs).unwrap();
    Terrain::build(&dem, area, SurfaceOptions::default()).unwrap()
}

/// A 300 m square on the steep flanks of the Big Tujunga tile.
fn steep() -> Terrain {
    let dem =
        terracover::dem::load(&Path::new(SHARED).join("srtm_bigtujunga30m_utm11.tif")).unwrap();
    let b = dem.bounds();
    let (cx, cy) = (0.5 * (b[0] + b[2]) + 3000.0, 0.5 * (b[1] + b[3]));
    let area = poly(&[
        [cx - 150.0, cy - 150.0],
        [cx + 150.0, cy - 150.0],
        [cx + 150.0, cy + 150.0],
        [cx - 150.0, cy + 150.0],
    ]);
    Terrain::build(&dem, area, SurfaceOptions::default()).unwrap()
}

fn with_mode(p: &PlanParams, mode: GimbalMode) -> PlanParams {
    PlanParams {
        gimbal: GimbalRange { mode, ..p.gimbal },
        ..p.clone()
    }
}

fn report(t: &Terrain, plan: &Plan) -> CoverageReport {
    let mut plan = plan.clone();
    analysis::analyze(t, &mut plan, &AnalysisOptions::default())
        .unwrap()
        .report
}

/// |rotation| of every photo's footprint against its line, degrees.
fn rotations(plan: &Plan) -> Vec<f64> {
    plan.waypoints
        .iter()
        .map(|w| {
            gimbal::footprint_rotation(w.normal.into(), w.course_deg, &plan.params.gimbal)
                .unwrap()
                .abs()
        })
        .collect()
}

/// The plan with lines spaced for the turned footprints: the planner is
/// given a camera whose footprint width is the smallest
/// [`gimbal::covered_band`] over the rotations of `first` (the same plan
/// without it) at the flat photo step, the length unchanged; the result is
/// analysed with the real camera.
fn with_rotated_spacing(t: &Terrain, p: &PlanParams, first: &Plan) -> Plan {
    let (w, l) = (p.footprint_width(), p.footprint_length());
    let step = (1.0 - p.overlap.front) * l;
    let across = rotations(first)
        .into_iter()
        .map(|r| gimbal::covered_band(w, l, r, step))
        .fold(w, f64::min);
    let cam = &p.camera;
    let spacing_cam = Camera {
        sensor_width_mm: cam.sensor_width_mm * across / w,
        ..cam.clone()
    };
    let q = PlanParams {
        camera: spacing_cam,
        ..p.clone()
    };
    let mut plan = plan::run(t, &q).unwrap();
    plan.params.camera = cam.clone();
    plan.params.footprint_width_m = w;
    plan.params.footprint_length_m = l;
    plan
}

fn figures(name: &str, plan: &Plan, r: &CoverageReport) -> String {
    let rot = rotations(plan);
    let mut sorted = rot.clone();
    sorted.sort_by(f64::total_cmp);
    let mut tilt: Vec<f64> = plan
        .waypoints
        .iter()
        .map(|w| angle_deg(w.normal.into(), DVec3::Z))
        .collect();
    tilt.sort_by(f64::total_cmp);
    format!(
        "{name}: tilt median {:.1}° max {:.1}°; {} photos; seen by ≥1 {:.4} ≥2 {:.4}; front min {:.3} median {:.3}; side min {:.3} median {:.3}; |rotation| median {:.1}° max {:.1}°",
        tilt[tilt.len() / 2],
        tilt[tilt.len() - 1],
        plan.waypoints.len(),
        r.seen_by_at_least["1"],
        r.seen_by_at_least["2"],
        r.front_overlap.min,
        r.front_overlap.median,
        r.side_overlap.min,
        r.side_overlap.median,
        sorted[sorted.len() / 2],
        sorted[sorted.len() - 1],
    )
}

/// Pitch-only invariants: roll 0, the axis on −n (or within the flat
/// threshold at nadir on the course).
fn check_pitch_only(plan: &Plan) {
    assert_eq!(plan.params.gimbal.mode, GimbalMode::PitchOnly);
    for w in &plan.waypoints {
        assert_eq!(w.gimbal_roll_deg, 0.0, "waypoint {}", w.index);
        let minus_n = -DVec3::from(w.normal);
        let rebuilt = gimbal::camera_frame(w.heading_deg, w.gimbal_pitch_deg, 0.0).axis;
        let err = angle_deg(rebuilt, minus_n);
        let tilt = angle_deg(w.normal.into(), DVec3::Z);
        if tilt < FLAT_TILT_DEG {
            assert!(err <= FLAT_TILT_DEG, "waypoint {}: {err}°", w.index);
            assert_eq!(w.gimbal_pitch_deg, -90.0);
        } else {
            assert!(err < 0.01, "waypoint {}: axis off −n by {err}°", w.index);
        }
    }
    check_gimbal_range(plan);
}

fn compare(t: &Terrain, p: &PlanParams) -> [(Plan, CoverageReport); 3] {
    let pr = plan::run(t, &with_mode(p, GimbalMode::PitchRoll)).unwrap();
    let po_params = with_mode(p, GimbalMode::PitchOnly);
    let po = plan::run(t, &po_params).unwrap();
    check_pitch_only(&po);
    let safe = with_rotated_spacing(t, &po_params, &po);
    check_pitch_only(&safe);
    let out = [pr, po, safe].map(|plan| {
        let r = report(t, &plan);
        (plan, r)
    });
    for ((plan, r), name) in
        out.iter()
            .zip(["pitch-roll", "pitch-only", "pitch-only, rotated spacing"])
    {
        println!("{}", figures(name, plan, r));
    }
    out
}

/// The measured figures of each mode (printed; `--nocapture` shows them) and
/// what must hold: the planner's pitch-only plan, whose line spacing counts
/// each footprint as turned (`swath::EdgeModel`), covers the whole area with
/// the views the pitch-roll plan has and at least the planned side overlap,
/// with no more photos than one band for the whole plan (the test's own
/// `with_rotated_spacing`); its footprints do turn.
fn check_modes(out: &[(Plan, CoverageReport); 3], side_min: f64) {
    let [(pr, rpr), (po, rpo), (safe, rs)] = out;
    assert!(rotations(pr).iter().all(|&r| r < 15.0));
    let mut rot = rotations(po);
    rot.sort_by(f64::total_cmp);
    assert!(
        rot[rot.len() / 2] > 30.0,
        "median rotation {}",
        rot[rot.len() / 2]
    );
    assert_eq!(rpr.seen_by_at_least["1"], 1.0);
    assert_eq!(rs.seen_by_at_least["1"], 1.0, "rotated spacing leaves gaps");
    for k in ["1", "2"] {
        assert_eq!(
            rpo.seen_by_at_least[k],
            rpr.seen_by_at_least[k],
            "pitch-only: seen by ≥ {k}\n{}",
            rpo.summary()
        );
    }
    // Front overlap by area does not suffer from the turn (it is smallest
    // unturned); the side overlap holds through the closer lines.
    assert!(rpo.front_overlap.min >= rpr.front_overlap.min - 0.02);
    assert!(rpo.side_overlap.min >= side_min, "{}", rpo.summary());
    assert!(
        po.waypoints.len() <= safe.waypoints.len(),
        "per-line turned spacing {} photos, one band for the plan {}",
        po.waypoints.len(),
        safe.waypoints.len()
    );
    assert!(po.waypoints.len() > pr.waypoints.len());
}

#[test]
fn bundled_dem_pitch_only_against_pitch_roll() {
    let t = bundled();
    let out = compare(&t, &PlanParams::default());
    // Three photos at the end of a line past the next line's end have no
    // side neighbour there (the area's edge), in any mode; the median holds.
    check_modes(&out, PlanParams::default().overlap.side - 0.01);
}

#[test]
fn steep_area_pitch_only_against_pitch_roll() {
    let t = steep();
    let p = PlanParams {
        distance_m: 40.0,
        ..PlanParams::default()
    };
    let out = compare(&t, &p);
    check_modes(&out, p.overlap.side - 0.01);
}

/// On a plane rising to the east, flown north–south, a pitch-only photo faces
/// east (uphill) and its footprint's width w lies along the line; the
/// analysis's projection sees that turned footprint, not the course-aligned one.
#[test]
fn the_analysis_sees_the_turned_footprint() {
    let dem = synthetic_dem(80, 80, 2.0, |x, _| 100.0 + 0.3 * x);
    let area = poly(&[[40.0, 40.0], [120.0, 40.0], [120.0, 120.0], [40.0, 120.0]]);
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let base = PlanParams {
        direction: plan::Direction::Bearing(0.0),
        ..PlanParams::default()
    };
    let cam = base.camera.clone();
    let (w, l) = (base.footprint_width(), base.footprint_length());
    for (mode, sees_far) in [
        (GimbalMode::PitchRoll, false),
        (GimbalMode::PitchOnly, true),
    ] {
        let plan = plan::run(&t, &with_mode(&base, mode)).unwrap();
        let wp = &plan.waypoints[plan.waypoints.len() / 2];
        if mode == GimbalMode::PitchOnly {
            assert!(
                (wp.heading_deg - 90.0).abs() < 0.5,
                "faces uphill: {}",
                wp.heading_deg
            );
            assert_eq!(wp.gimbal_roll_deg, 0.0);
        }
        // 0.45·w along the line (north, level on this plane), past l/2.
        let d = 0.45 * w;
        assert!(d > 0.5 * l);
        let q = [wp.footprint[0], wp.footprint[1] + d];
        let p = DVec3::new(q[0], q[1], t.surface.height_at(q[0], q[1]).unwrap());
        assert_eq!(
            terracover::plan::pinhole::sees(&cam, wp, p),
            sees_far,
            "{mode:?}: heading {}",
            wp.heading_deg
        );
    }
}

fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    d.min(360.0 - d)
}

/// The mission of a pitch-only plan: DO_MOUNT_CONTROL with roll 0, and a
/// CONDITION_YAW to the photo's heading wherever Copter's default (face the
/// next waypoint) would not give it; every export format carries the heading.
#[test]
fn pitch_only_exports_roll_zero_and_a_yaw_per_turned_photo() {
    use terracover::mission::items::{cmd, home_below_first};
    use terracover::mission::{self, MissionOptions};
    let t = bundled();
    let plan = plan::run(
        &t,
        &with_mode(&PlanParams::default(), GimbalMode::PitchOnly),
    )
    .unwrap();
    let mut o = MissionOptions::new(home_below_first(&plan).unwrap());
    o.split = true; // 352 photos are more items than one upload takes
    let m = mission::build(&plan, &o).unwrap();
    let (mut photo, mut yaws) = (0usize, 0usize);
    for part in &m.parts {
        let items = &part.items;
        let mut prev_pos: Option<(f64, f64)> = None;
        let mut i = 0;
        while i < items.len() {
            let it = &items[i];
            if it.command == cmd::DO_MOUNT_CONTROL {
                let w = &plan.waypoints[photo];
                assert_eq!(it.params[1], 0.0, "photo {photo}: roll");
                assert_eq!(it.params[0], w.gimbal_pitch_deg as f32);
                let yaw = items[i + 1].command == cmd::CONDITION_YAW;
                let nav = &items[i + 1 + usize::from(yaw)];
                assert_eq!(nav.command, cmd::NAV_WAYPOINT);
                let heading = nav.params[3] as f64;
                // True heading: the grid heading plus the convergence (< 1.5° here).
                assert!(angle_diff(heading, w.heading_deg) < 1.5, "photo {photo}");
                let (lat, lon) = nav.param5_6();
                let p = prev_pos.expect("a position before the first photo");
                let bearing = terracover::mission::items::enu(p.0, p.1, lat, lon);
                let bearing = bearing[0].atan2(bearing[1]).to_degrees().rem_euclid(360.0);
                if angle_diff(bearing, heading) > 3.0 {
                    assert!(
                        yaw,
                        "photo {photo}: heading {heading} but the leg's bearing {bearing}"
                    );
                }
                if yaw {
                    yaws += 1;
                    let y = &items[i + 1];
                    assert_eq!(
                        (y.params[0], y.params[3]),
                        (nav.params[3], 0.0),
                        "absolute yaw"
                    );
                }
                photo += 1;
            }
            if it.is_positional() {
                prev_pos = Some(it.param5_6());
            }
            i += 1;
        }
    }
    assert_eq!(photo, plan.waypoints.len());
    // Facing up the slope, not along the line: nearly every photo yaws.
    assert!(yaws * 10 >= photo * 8, "{yaws} of {photo}");
    // The other formats.
    let csv = mission::csv::write(&plan, Some(&m));
    let kml = mission::kml::write(&plan, &m).unwrap();
    let gj: serde_json::Value =
        serde_json::from_str(&mission::geojson::write(&plan, &m).unwrap()).unwrap();
    let qgc: serde_json::Value =
        serde_json::from_str(&mission::qgc::write(&m, &m.parts[0], 5.0, "")).unwrap();
    let items = &m.parts[0].items;
    let part_yaws = items
        .iter()
        .filter(|it| it.command == cmd::CONDITION_YAW)
        .count();
    let wpl = mission::wpl::write(items);
    let rows: Vec<&str> = csv
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .collect();
    let air: Vec<&serde_json::Value> = gj["features"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|f| f["properties"]["kind"] == "air_point")
        .collect();
    assert_eq!((rows.len(), air.len()), (photo, photo));
    for (k, w) in plan.waypoints.iter().enumerate() {
        let h: f64 = rows[k].split(',').nth(9).unwrap().parse().unwrap();
        assert!((h - w.heading_deg).abs() < 1e-3, "CSV row {k}");
        assert_eq!(
            air[k]["properties"]["heading_grid_deg"].as_f64(),
            Some(w.heading_deg)
        );
        // Every export says which north: the true heading (what the
        // mission's yaw carries) with the grid heading beside it.
        let truth = mission::items::true_heading_of(&plan, w).expect("lat/lon");
        let t: f64 = rows[k].split(',').nth(10).unwrap().parse().unwrap();
        assert!((t - truth).abs() < 1e-3, "CSV row {k}");
        assert_eq!(
            air[k]["properties"]["heading_true_deg"].as_f64(),
            Some(truth)
        );
        assert!(kml.contains(&format!(
            "heading {:.2}° true ({:.2}° grid) pitch {:.2} roll 0.00",
            truth, w.heading_deg, w.gimbal_pitch_deg
        )));
    }
    let q_yaws = qgc["mission"]["items"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|it| it["command"] == cmd::CONDITION_YAW)
        .count();
    assert!(part_yaws > 0);
    assert_eq!(q_yaws, part_yaws);
    assert_eq!(
        wpl.lines()
            .filter(|l| l.split('\t').nth(3) == Some("115"))
            .count(),
        part_yaws
    );
}

/// `--gimbal` on the command line: a bad mode is a usage error naming the
/// flag; pitch-only reaches the plan JSON, and a plan JSON without the mode
/// (older files) loads as pitch-roll.
#[test]
fn gimbal_flag_and_old_plan_files() {
    let bin = env!("CARGO_BIN_EXE_terracover");
    let o = std::process::Command::new(bin)
        .args(["plan", "--gimbal", "yaw-only"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--gimbal") && err.contains("pitch-only"),
        "{err}"
    );
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("plan.json");
    let o = std::process::Command::new(bin)
        .args(["plan", "--gimbal", "pitch-only", "--gimbal-roll", "0", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let text = std::fs::read_to_string(&out).unwrap();
    let plan = Plan::from_json(&text, "plan.json").unwrap();
    assert_eq!(plan.params.gimbal.mode, GimbalMode::PitchOnly);
    check_pitch_only(&plan);
    // The same file without the mode, as written before it existed.
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["params"]["gimbal"]
        .as_object_mut()
        .unwrap()
        .remove("mode");
    let old = Plan::from_json(&v.to_string(), "old.json").unwrap();
    assert_eq!(old.params.gimbal.mode, GimbalMode::PitchRoll);
    assert_eq!(old.params().gimbal.mode, GimbalMode::PitchRoll);
}
