//! What a flight did, from the autopilot's own log: the camera triggers with
//! the vehicle's position and attitude, the mount angles and servo outputs at
//! each, the parameters, modes and errors. [`check`] compares it with a plan.
//!
//! Message layouts are read from the log (its FMT messages); the fields used
//! are ArduCopter 4.7's (ArduPilot `libraries/AP_Camera/LogStructure.h`:
//! `CAM` TimeUS, I, Img, Lat, Lng, Alt (AMSL), RelAlt, R, P, Y;
//! `libraries/AP_Mount/LogStructure.h`: `MNT` I, Roll, Pitch, YawB, the
//! mount's actual angles; `RCOU` C1…C14; `PARM` Name, Value). docs/mission.md
//! has the details.

pub mod check;
pub mod dataflash;

use std::collections::BTreeMap;
use std::io::BufReader;
use std::path::Path;

pub use dataflash::DataflashError;

/// Bytes of junk allowed before the first FMT message.
const LEADING_JUNK: u64 = 4096;
/// Mount samples further than this from a trigger are not its mount.
const SAMPLE_WINDOW_US: i64 = 200_000;

/// Whether two time stamps lie within [`SAMPLE_WINDOW_US`] of each other.
/// Without overflow: a log's times are whatever its formats decode to (a
/// fuzzed log had one near i64::MIN, and `t - s` panicked).
fn within_window(a: i64, b: i64) -> bool {
    a.abs_diff(b) <= SAMPLE_WINDOW_US.unsigned_abs()
}
/// At most this many MSG texts, mode changes and ERR messages are kept
/// (bounded memory on a corrupt or endless log).
const MAX_TEXTS: usize = 2000;
/// At most this many triggers are kept (far beyond any survey: bounded memory).
pub const MAX_TRIGGERS: usize = 200_000;

/// Vehicle attitude, degrees: roll, pitch, yaw (clockwise from true north).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Attitude {
    pub roll_deg: f64,
    pub pitch_deg: f64,
    pub yaw_deg: f64,
}

/// A mount's logged angles (`MNT` actual roll and pitch), degrees. On a
/// servo mount these are the angles sent to the servos: the earth-frame
/// target less the vehicle's attitude (a body-frame joint angle).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MountSample {
    pub time_us: i64,
    pub roll_deg: f64,
    pub pitch_deg: f64,
}

/// One camera trigger.
#[derive(Debug, Clone, PartialEq)]
pub struct Trigger {
    pub time_us: i64,
    /// The camera's image counter.
    pub image: i64,
    pub lat: f64,
    pub lon: f64,
    /// Altitude above mean sea level (the autopilot's estimate), metres.
    pub alt_amsl_m: f64,
    /// Altitude above home, metres.
    pub rel_alt_m: f64,
    pub attitude: Attitude,
    /// The mount sample logged with the trigger (or the nearest in time).
    pub mount: Option<MountSample>,
    /// Servo outputs (RCOU C1…) at the trigger, microseconds.
    pub servos: Option<Vec<f64>>,
}

/// What [`read`] keeps of a log.
#[derive(Debug, Clone, Default)]
pub struct FlightLog {
    pub path: String,
    pub triggers: Vec<Trigger>,
    /// The last value of each parameter (`PARM`).
    pub params: BTreeMap<String, f64>,
    /// Flight mode changes: (time, mode number).
    pub modes: Vec<(i64, i64)>,
    /// `ERR` messages: (time, subsystem, code); failsafes are among them.
    pub errors: Vec<(i64, i64, i64)>,
    /// `MSG` texts (the first [`MAX_TEXTS`], as for modes and errors).
    pub texts: Vec<String>,
    pub skipped_bytes: u64,
    pub truncated_bytes: u64,
    pub messages: u64,
    /// Triggers beyond [`MAX_TRIGGERS`], not kept.
    pub dropped_triggers: u64,
}

fn field(fields: &dataflash::Fields, name: &str) -> Option<f64> {
    fields
        .iter()
        .find(|(n, _)| n == name)
        .and_then(|(_, v)| v.as_f64())
}

fn text_field(fields: &dataflash::Fields, name: &str) -> Option<String> {
    fields
        .iter()
        .find(|(n, _)| n == name)
        .and_then(|(_, v)| v.as_str().map(String::from))
}

/// Reads the log at `path`.
pub fn read(path: &Path) -> Result<FlightLog, DataflashError> {
    let name = path.display().to_string();
    let file = std::fs::File::open(path).map_err(|e| DataflashError::Io {
        path: name.clone(),
        source: e,
    })?;
    read_from(BufReader::with_capacity(1 << 16, file), &name)
}

/// Reads a log from any byte stream; `name` names it in errors.
pub fn read_from<R: std::io::BufRead>(src: R, name: &str) -> Result<FlightLog, DataflashError> {
    let mut r = dataflash::Reader::new(src, name);
    // Real logs start with FMT; a little junk before it (a recovered card) is allowed.
    r.expect_dataflash(LEADING_JUNK)?;
    let mut log = FlightLog {
        path: name.to_string(),
        ..Default::default()
    };
    // Triggers come as CAM (with feedback or a servo/relay camera) or TRIG
    // (without feedback): kept apart, CAM preferred.
    let mut trig: Vec<Trigger> = Vec::new();
    let mut last_mount: Option<MountSample> = None;
    let mut last_servo: Option<(i64, Vec<f64>)> = None;
    // Triggers still waiting for the first mount / servo sample at or after them.
    // (in the CAM list, index) of each.
    let mut wait_mount: Vec<(bool, usize)> = Vec::new();
    let mut wait_servo: Vec<(bool, usize)> = Vec::new();
    let names = [
        "CAM", "TRIG", "MNT", "MOUN", "RCOU", "PARM", "MODE", "ERR", "MSG",
    ];
    while let Some((kind, f)) = r.next_named(&names)? {
        let t = field(&f, "TimeUS").unwrap_or(0.0) as i64;
        match kind.as_str() {
            "CAM" | "TRIG" => {
                if field(&f, "I").unwrap_or(0.0) != 0.0 {
                    continue; // the first camera only
                }
                let list_is_cam = kind == "CAM";
                let list = if list_is_cam {
                    &mut log.triggers
                } else {
                    &mut trig
                };
                if list.len() >= MAX_TRIGGERS {
                    log.dropped_triggers += 1;
                    continue;
                }
                let near = |s: i64| within_window(s, t);
                list.push(Trigger {
                    time_us: t,
                    image: field(&f, "Img").unwrap_or(-1.0) as i64,
                    lat: field(&f, "Lat").unwrap_or(f64::NAN),
                    lon: field(&f, "Lng").unwrap_or(f64::NAN),
                    alt_amsl_m: field(&f, "Alt").unwrap_or(f64::NAN),
                    rel_alt_m: field(&f, "RelAlt").unwrap_or(f64::NAN),
                    attitude: Attitude {
                        roll_deg: field(&f, "R").unwrap_or(f64::NAN),
                        pitch_deg: field(&f, "P").unwrap_or(f64::NAN),
                        yaw_deg: field(&f, "Y").unwrap_or(f64::NAN),
                    },
                    mount: last_mount.filter(|m| near(m.time_us)),
                    servos: last_servo
                        .as_ref()
                        .filter(|(s, _)| near(*s))
                        .map(|(_, v)| v.clone()),
                });
                let k = list.len() - 1;
                wait_mount.push((list_is_cam, k));
                wait_servo.push((list_is_cam, k));
            }
            "MNT" | "MOUN" => {
                if field(&f, "I").unwrap_or(0.0) != 0.0 {
                    continue;
                }
                let m = MountSample {
                    time_us: t,
                    roll_deg: field(&f, "Roll").unwrap_or(f64::NAN),
                    pitch_deg: field(&f, "Pitch").unwrap_or(f64::NAN),
                };
                for (is_cam, k) in wait_mount.drain(..) {
                    let tr = if is_cam {
                        &mut log.triggers[k]
                    } else {
                        &mut trig[k]
                    };
                    // The camera logs its mount with the trigger's own time
                    // stamp. A later sample is only a fallback: the next
                    // photo's DO_MOUNT_CONTROL runs as soon as this waypoint
                    // completes, so a sample after the shutter can already
                    // hold the next photo's angles (seen in SITL).
                    if t >= tr.time_us && within_window(tr.time_us, t) {
                        let take = t == tr.time_us || tr.mount.is_none();
                        if take {
                            tr.mount = Some(m);
                        }
                    }
                }
                last_mount = Some(m);
            }
            "RCOU" => {
                let v: Vec<f64> = (1..=32)
                    .map_while(|c| field(&f, &format!("C{c}")))
                    .collect();
                for (is_cam, k) in wait_servo.drain(..) {
                    let tr = if is_cam {
                        &mut log.triggers[k]
                    } else {
                        &mut trig[k]
                    };
                    // As for the mount: the outputs at the shutter, a later
                    // sample only when none was logged before it.
                    if t >= tr.time_us
                        && within_window(tr.time_us, t)
                        && (t == tr.time_us || tr.servos.is_none())
                    {
                        tr.servos = Some(v.clone());
                    }
                }
                last_servo = Some((t, v));
            }
            "PARM" => {
                if let (Some(n), Some(v)) = (text_field(&f, "Name"), field(&f, "Value")) {
                    log.params.insert(n, v);
                }
            }
            "MODE" if log.modes.len() < MAX_TEXTS => {
                if let Some(m) = field(&f, "ModeNum").or_else(|| field(&f, "Mode")) {
                    log.modes.push((t, m as i64));
                }
            }
            "ERR" if log.errors.len() < MAX_TEXTS => {
                let (s, c) = (field(&f, "Subsys"), field(&f, "ECode"));
                log.errors
                    .push((t, s.unwrap_or(-1.0) as i64, c.unwrap_or(-1.0) as i64));
            }
            "MSG" if log.texts.len() < MAX_TEXTS => {
                if let Some(s) = text_field(&f, "Message") {
                    log.texts.push(s);
                }
            }
            _ => {}
        }
    }
    if log.triggers.is_empty() {
        log.triggers = trig;
    }
    log.skipped_bytes = r.skipped_bytes;
    log.truncated_bytes = r.truncated_bytes;
    log.messages = r.messages;
    Ok(log)
}

impl FlightLog {
    /// The servo mount's roll and pitch at a trigger, degrees, from the servo
    /// outputs: the inverse of ArduPilot's `SRV_Channels::move_servo` (angle
    /// range `MNT1_ROLL_MIN/MAX`, `MNT1_PITCH_MIN/MAX` onto `SERVOn_MIN…MAX`,
    /// `SERVOn_REVERSED`), on the channels whose `SERVOn_FUNCTION` is mount
    /// roll (8) and mount tilt (7). None without a servo mount (`MNT1_TYPE` 1)
    /// or its parameters. Unlike `MNT`'s Euler angles these stay meaningful at
    /// pitch −90°.
    pub fn servo_mount_angles(&self, tr: &Trigger) -> Option<(f64, f64)> {
        let p = |n: &str| self.params.get(n).copied();
        if p("MNT1_TYPE")? != 1.0 {
            return None;
        }
        let servos = tr.servos.as_ref()?;
        let angle = |function: f64, lo: &str, hi: &str| -> Option<f64> {
            let ch =
                (1..=servos.len()).find(|c| p(&format!("SERVO{c}_FUNCTION")) == Some(function))?;
            let pwm = servos[ch - 1];
            let smin = p(&format!("SERVO{ch}_MIN")).unwrap_or(1100.0);
            let smax = p(&format!("SERVO{ch}_MAX")).unwrap_or(1900.0);
            let rev = p(&format!("SERVO{ch}_REVERSED")).unwrap_or(0.0) != 0.0;
            let (amin, amax) = (p(lo)?, p(hi)?);
            if smax <= smin || amax <= amin || pwm <= 0.0 {
                return None;
            }
            let v = ((pwm - smin) / (smax - smin)).clamp(0.0, 1.0);
            let v = if rev { 1.0 - v } else { v };
            Some(amin + v * (amax - amin))
        };
        let roll = angle(8.0, "MNT1_ROLL_MIN", "MNT1_ROLL_MAX")?;
        let pitch = angle(7.0, "MNT1_PITCH_MIN", "MNT1_PITCH_MAX")?;
        Some((roll, pitch))
    }

    /// The mode changes named where known (ArduCopter's mode numbers).
    pub fn mode_names(&self) -> Vec<String> {
        self.modes
            .iter()
            .map(|&(_, m)| copter_mode(m).map_or_else(|| format!("mode {m}"), String::from))
            .collect()
    }
}

/// ArduCopter's flight mode names (ArduCopter/mode.h `Mode::Number`).
pub fn copter_mode(n: i64) -> Option<&'static str> {
    Some(match n {
        0 => "STABILIZE",
        2 => "ALT_HOLD",
        3 => "AUTO",
        4 => "GUIDED",
        5 => "LOITER",
        6 => "RTL",
        9 => "LAND",
        16 => "POSHOLD",
        17 => "BRAKE",
        21 => "SMART_RTL",
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::dataflash::tests::LogBuilder;
    use super::*;

    fn cam_fmt(b: &mut LogBuilder) {
        b.fmt(
            81,
            46,
            "CAM",
            "QBHIHLLeeeccC",
            "TimeUS,I,Img,GPSTime,GPSWeek,Lat,Lng,Alt,RelAlt,GPSAlt,R,P,Y",
        );
        b.fmt(
            83,
            48,
            "MNT",
            "QBfffffffff",
            "TimeUS,I,DRoll,Roll,DPitch,Pitch,DYawB,YawB,DYawE,YawE,Dist",
        );
    }

    fn cam(b: &mut LogBuilder, t: u64, img: u16, lat: f64, lon: f64, alt: f64, yaw: f64) {
        let mut p = t.to_le_bytes().to_vec();
        p.push(0);
        p.extend(img.to_le_bytes());
        p.extend(0u32.to_le_bytes());
        p.extend(0u16.to_le_bytes());
        p.extend(((lat * 1e7).round() as i32).to_le_bytes());
        p.extend(((lon * 1e7).round() as i32).to_le_bytes());
        p.extend(((alt * 100.0).round() as i32).to_le_bytes());
        p.extend(((alt * 100.0 - 50000.0).round() as i32).to_le_bytes());
        p.extend(0i32.to_le_bytes());
        p.extend(25i16.to_le_bytes());
        p.extend((-10i16).to_le_bytes());
        p.extend(((yaw * 100.0).round() as u16).to_le_bytes());
        b.msg(81, &p);
    }

    fn mnt(b: &mut LogBuilder, t: u64, roll: f32, pitch: f32) {
        let mut p = t.to_le_bytes().to_vec();
        p.push(0);
        for v in [0.0, roll, 0.0, pitch, 0.0, 0.0, 0.0, 0.0, 0.0f32] {
            p.extend(v.to_le_bytes());
        }
        b.msg(83, &p);
    }

    #[test]
    fn triggers_take_the_mount_sample_logged_with_them() {
        let mut b = LogBuilder::new();
        cam_fmt(&mut b);
        mnt(&mut b, 900_000, 1.0, -10.0);
        cam(&mut b, 1_000_000, 1, 34.28, -118.2, 520.25, 359.99);
        mnt(&mut b, 1_000_000, 4.5, -80.25);
        mnt(&mut b, 1_100_000, 9.0, -9.0);
        // A trigger with no sample of its own keeps the one just before.
        mnt(&mut b, 1_950_000, 2.0, -70.0);
        cam(&mut b, 2_000_000, 2, 34.2801, -118.2, 519.5, 10.0);
        // A later sample, nearer in time, already holds the next photo's
        // angles (its DO_MOUNT_CONTROL ran as the waypoint completed): the
        // one before the shutter stands.
        mnt(&mut b, 2_040_000, 3.0, -60.0);
        // And one with none near: no mount.
        cam(&mut b, 5_000_000, 3, 34.2802, -118.2, 519.5, 10.0);
        let log = read_from(&b.bytes[..], "t.BIN").expect("reads");
        assert_eq!(log.triggers.len(), 3);
        let t0 = &log.triggers[0];
        assert_eq!(t0.image, 1);
        assert!((t0.lat - 34.28).abs() < 1e-9 && (t0.lon + 118.2).abs() < 1e-9);
        assert!((t0.alt_amsl_m - 520.25).abs() < 1e-9);
        assert!((t0.rel_alt_m - 20.25).abs() < 1e-9);
        assert!((t0.attitude.roll_deg - 0.25).abs() < 1e-9);
        assert!((t0.attitude.pitch_deg + 0.1).abs() < 1e-9);
        assert!((t0.attitude.yaw_deg - 359.99).abs() < 1e-9);
        let m0 = t0.mount.expect("mount");
        assert_eq!((m0.roll_deg, m0.pitch_deg), (4.5, -80.25));
        assert_eq!(log.triggers[1].mount.unwrap().pitch_deg, -70.0);
        assert!(log.triggers[2].mount.is_none());
    }

    #[test]
    fn a_little_junk_before_the_log_is_allowed_much_is_not() {
        let mut b = LogBuilder::new();
        cam_fmt(&mut b);
        cam(&mut b, 1_000_000, 1, 34.28, -118.2, 520.0, 0.0);
        for (junk, ok) in [(100usize, true), (5000, false)] {
            let mut bytes = vec![0u8; junk];
            bytes.extend_from_slice(&b.bytes);
            let r = read_from(&bytes[..], "junk.BIN");
            match ok {
                true => assert_eq!(r.expect("reads").triggers.len(), 1),
                false => {
                    let e = r.unwrap_err().to_string();
                    assert!(
                        e.contains("junk.BIN") && e.contains("first 4096 bytes"),
                        "{e}"
                    );
                }
            }
        }
    }

    #[test]
    fn time_stamps_at_the_ends_of_i64_do_not_overflow() {
        // Found by the fuzz smoke run (target dataflash): a trigger decoded
        // near i64::MIN, then a mount sample at a large time; `t - s` panicked.
        let bytes = include_bytes!("../../tests/fixtures/dataflash/fuzz-time-overflow.bin");
        let _ = read_from(&bytes[..], "fuzz.BIN");
        assert!(within_window(5, 5 + SAMPLE_WINDOW_US));
        assert!(!within_window(5, 6 + SAMPLE_WINDOW_US));
        assert!(!within_window(i64::MIN, i64::MAX) && !within_window(i64::MAX, i64::MIN));
        assert!(within_window(i64::MIN, i64::MIN + 1));
    }

    #[test]
    fn a_truncated_log_keeps_its_whole_triggers() {
        let mut b = LogBuilder::new();
        cam_fmt(&mut b);
        cam(&mut b, 1_000_000, 1, 34.28, -118.2, 520.0, 0.0);
        cam(&mut b, 2_000_000, 2, 34.28, -118.2, 520.0, 0.0);
        let n = b.bytes.len();
        let log = read_from(&b.bytes[..n - 5], "cut.BIN").expect("reads");
        assert_eq!(log.triggers.len(), 1);
        assert_eq!(log.truncated_bytes, 46 - 5);
    }

    #[test]
    fn servo_angles_invert_the_mount_servo_mapping() {
        let mut log = FlightLog::default();
        for (k, v) in [
            ("MNT1_TYPE", 1.0),
            ("MNT1_ROLL_MIN", -30.0),
            ("MNT1_ROLL_MAX", 30.0),
            ("MNT1_PITCH_MIN", -90.0),
            ("MNT1_PITCH_MAX", 30.0),
            ("SERVO9_FUNCTION", 8.0),
            ("SERVO10_FUNCTION", 7.0),
            ("SERVO10_REVERSED", 1.0),
        ] {
            log.params.insert(k.into(), v);
        }
        let mut servos = vec![0.0; 14];
        servos[8] = 1100.0 + 800.0 * (35.0 / 60.0); // roll +5°
        servos[9] = 1900.0 - 800.0 * (10.0 / 120.0); // pitch −80°, reversed
        let tr = Trigger {
            time_us: 0,
            image: 1,
            lat: 0.0,
            lon: 0.0,
            alt_amsl_m: 0.0,
            rel_alt_m: 0.0,
            attitude: Attitude {
                roll_deg: 0.0,
                pitch_deg: 0.0,
                yaw_deg: 0.0,
            },
            mount: None,
            servos: Some(servos),
        };
        let (r, p) = log.servo_mount_angles(&tr).expect("servo mount");
        assert!((r - 5.0).abs() < 1e-9 && (p + 80.0).abs() < 1e-9, "{r} {p}");
        log.params.insert("MNT1_TYPE".into(), 6.0);
        assert!(log.servo_mount_angles(&tr).is_none());
    }
}
