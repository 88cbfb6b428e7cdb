//! The no-fly fence in the real ArduPilot firmware (ArduCopter SITL,
//! ../shared/peers/sitl; issue 17): a small plan on the bundled DEM with two
//! zones written into its JSON is uploaded with `terracover upload` (mission,
//! then fence, both verified by read-back), and the fence is then downloaded
//! independently with pymavlink (tests/peers/fence_download.py) and its
//! vertices compared with the zones converted by pyproj; the banded zone the
//! plan flies under stays off the 2D fence, with a note, and without its
//! band the upload is refused. A second upload of
//! the plan without zones warns about the fence left on the vehicle; a third,
//! with --clear-fence, removes it. No flight: about 20 s.
//!
//! SITL instance 56 (tcp 6320–6323), used by no other test.

mod peers;

use std::time::Duration;

use peers::sitl::{Sitl, SitlOptions};
use serde_json::{json, Value};

const INSTANCE: u32 = 56;

fn s(v: &Value, k: &str) -> f64 {
    v[k].as_f64()
        .unwrap_or_else(|| panic!("no number {k} in {v}"))
}

/// (lon, lat) of UTM 11N points, by pyproj: the check does not use our CRS code.
fn pyproj_lonlat(py: &std::path::Path, pts: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let code = "import json,sys\nfrom pyproj import Transformer\nt=Transformer.from_crs('EPSG:32611','EPSG:4326',always_xy=True)\nprint(json.dumps([t.transform(x,y) for x,y in json.loads(sys.argv[1])]))";
    let o = std::process::Command::new(py)
        .args(["-c", code, &serde_json::to_string(pts).unwrap()])
        .output()
        .expect("python");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).expect("pyproj JSON")
}

#[test]
fn fence_uploads_beside_the_mission_and_the_firmware_gives_it_back() {
    let Some(_) = peers::sitl::firmware() else {
        return;
    };
    let Some(py) = peers::python() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    // A 60 m × 50 m area on a slope of the bundled DEM (as tests/sitl_flight.rs).
    let (x, y) = (382_600.0, 3_804_270.0);
    let area_csv = dir.join("area.csv");
    std::fs::write(
        &area_csv,
        format!(
            "x,y\n{x},{y}\n{},{y}\n{},{}\n{x},{}\n",
            x + 60.0,
            x + 60.0,
            y + 50.0,
            y + 50.0
        ),
    )
    .unwrap();
    let plain = dir.join("plan.json");
    let (code, out, err) = peers::run(&[
        "plan",
        "--area",
        area_csv.to_str().unwrap(),
        "--distance",
        "30",
        "-o",
        plain.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{out}{err}");
    // A zone beside the area, and one over its middle whose band starts
    // above the flight (about 1080 m AMSL): the plan may pass under it, a 2D
    // fence cannot tell.
    let square = [
        [x + 90.0, y],
        [x + 130.0, y],
        [x + 130.0, y + 40.0],
        [x + 90.0, y + 40.0],
    ];
    let pentagon = [
        [x + 10.0, y + 15.0],
        [x + 40.0, y + 10.0],
        [x + 55.0, y + 35.0],
        [x + 30.0, y + 55.0],
        [x + 5.0, y + 35.0],
    ];
    // And a banded zone off the path: fenced as its whole column.
    let kite = [
        [x + 90.0, y + 60.0],
        [x + 130.0, y + 60.0],
        [x + 130.0, y + 100.0],
        [x + 90.0, y + 100.0],
    ];
    let mut p: Value = serde_json::from_str(&std::fs::read_to_string(&plain).unwrap()).unwrap();
    p["no_fly"] = json!([
        {"name": "barn", "ring": square},
        {"name": "nest", "ring": pentagon,
         "band": {"floor_amsl_m": 1200.0, "ceiling_amsl_m": 1400.0}},
        {"name": "kite", "ring": kite,
         "band": {"floor_amsl_m": 1200.0, "ceiling_amsl_m": 1400.0}},
    ]);
    let zoned = dir.join("zoned.json");
    std::fs::write(&zoned, serde_json::to_string(&p).unwrap()).unwrap();

    let w = &p["waypoints"][0];
    let home = (s(w, "lat"), s(w, "lon"), s(w, "alt_amsl_m") - s(w, "agl_m"));
    let Some(sitl) = Sitl::start(&SitlOptions::new(&dir.join("sitl"), INSTANCE, home)) else {
        return;
    };
    let home_arg = format!("{:.8},{:.8},{:.3}", home.0, home.1, home.2);
    let upload = |plan: &std::path::Path, extra: &[&str]| {
        let mut args = vec![
            "upload",
            "--connect",
            &sitl.connect,
            "--plan",
            plan.to_str().unwrap(),
            "--home",
            &home_arg,
        ];
        args.extend_from_slice(extra);
        let (code, out, err) = peers::run_limited(&args, Duration::from_secs(90));
        assert_eq!(code, 0, "{out}{err}");
        assert!(out.contains("verified them by read-back"), "{out}");
        out
    };
    let download = || {
        peers::run_json(
            &py,
            &peers::script("fence_download.py"),
            &[&sitl.connect, "30"],
        )
    };

    // 1. Mission, then fence: both verified. The plan flies under the nest's
    // band, so the nest stays off the 2D fence (it would be breached on a
    // planned leg), with a note; the FENCE_* parameters are read back
    // (SITL's defaults: stored, not enforced).
    let out = upload(&zoned, &[]);
    eprintln!("{out}");
    assert!(
        out.contains("fence            2 no-fly zone(s) as exclusion polygons, 8 vertices: \"barn\" (4), \"kite\" (4)"),
        "{out}"
    );
    assert!(out.contains("verified it by read-back"), "{out}");
    assert!(
        out.contains("\"nest\" (1200–1400 m AMSL) is not in the fence")
            && out.contains("flies under or over its band")
            && out.contains("\"kite\" (1200–1400 m AMSL) is fenced as its whole column"),
        "{out}"
    );
    assert!(out.contains("fence params     FENCE_ENABLE 0"), "{out}");
    assert!(out.contains("stored, NOT enforced"), "{out}");

    // 2. The firmware's fence, read by pymavlink, against pyproj's lat/lon.
    let d = download();
    eprintln!("{d}");
    assert_eq!(d["count"], 8, "{d}");
    assert_eq!(d["params"]["FENCE_ENABLE"], 0.0, "{d}");
    assert!(
        d["mission_count"].as_u64().unwrap() > 5,
        "the mission stays: {d}"
    );
    let mut want: Vec<[f64; 2]> = pyproj_lonlat(&py, &square);
    want.extend(pyproj_lonlat(&py, &kite));
    assert_eq!(d["items"].as_array().unwrap().len(), want.len(), "{d}");
    let items = d["items"].as_array().unwrap();
    for (k, (it, ll)) in items.iter().zip(&want).enumerate() {
        assert_eq!(it["command"], 5002, "item {k}: {it}");
        assert_eq!(it["mission_type"], 1, "item {k}: {it}");
        assert_eq!(it["param1"], 4.0, "item {k}: {it}");
        // 1e-7° is 1.1 cm: pyproj and our CRS code agree to that.
        let (lat, lon) = (s(it, "x") / 1e7, s(it, "y") / 1e7);
        assert!(
            (lat - ll[1]).abs() <= 1.5e-7 && (lon - ll[0]).abs() <= 1.5e-7,
            "item {k}: {lat},{lon} vs pyproj {},{}",
            ll[1],
            ll[0]
        );
    }

    // 3. A plan without zones: the fence stays, with a warning.
    let out = upload(&plain, &[]);
    assert!(
        out.contains("the vehicle holds a fence of 8 item(s) from an earlier upload"),
        "{out}"
    );
    assert_eq!(download()["count"], 8);

    // 4. --clear-fence removes it; the firmware reports none.
    let out = upload(&plain, &["--clear-fence"]);
    assert!(out.contains("fence            cleared"), "{out}");
    let d = download();
    assert_eq!(d["count"], 0, "{d}");
    assert!(d["mission_count"].as_u64().unwrap() > 5, "{d}");

    // 5. The nest without its band: the plan flies into a no-fly zone, and
    // the upload is refused before anything is sent (the fence stays empty).
    p["no_fly"][1]["band"] = Value::Null;
    std::fs::write(&zoned, serde_json::to_string(&p).unwrap()).unwrap();
    let (code, out, err) = peers::run_limited(
        &[
            "upload",
            "--connect",
            &sitl.connect,
            "--plan",
            zoned.to_str().unwrap(),
            "--home",
            &home_arg,
        ],
        Duration::from_secs(90),
    );
    assert_eq!(code, 1, "{out}{err}");
    assert!(
        // The mission's own check refuses it: its takeoff leg has no way
        // round the nest, now closed at every altitude.
        err.contains("not safe to fly") && err.contains("no-fly zone"),
        "{err}"
    );
    assert!(!out.contains("uploaded"), "{out}");
    assert_eq!(download()["count"], 0);
    assert!(sitl.stop()["ok"] == Value::Bool(true));
}
