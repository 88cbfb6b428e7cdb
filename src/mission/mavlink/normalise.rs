//! What an autopilot does to a mission item it stores, so the read-back can
//! tell a documented normalisation from corruption.
//!
//! ArduPilot does not keep a MISSION_ITEM_INT as sent: `AP_Mission` packs
//! each command into 15 bytes (`AP_Mission::mavlink_int_to_mission_cmd`) and
//! rebuilds the item on download (`AP_Mission::mission_cmd_to_mavlink_int`),
//! so fields it has no room for come back as 0, integer fields come back
//! truncated, and DO/CONDITION commands come back with frame 0. [`expected`]
//! applies exactly those rules to what was sent; the read-back must then
//! match the result. The rules are listed, with their sources, in
//! docs/mission.md ("What ArduPilot keeps of a mission item"). Other
//! autopilots (PX4, MAVSDK) store the item as sent: no rule applies.

use crate::mission::items::{cmd, MissionItem};

/// One documented normalisation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rule {
    /// What changes, for the user.
    pub what: &'static str,
    /// Where the autopilot does it.
    pub source: &'static str,
}

const TO_CMD: &str = "AP_Mission::mavlink_int_to_mission_cmd";
const FROM_CMD: &str = "AP_Mission::mission_cmd_to_mavlink_int";

pub const FRAME_OF_COMMAND: Rule = Rule {
    what: "commands without a location (DO_*, CONDITION_*, RTL) keep no frame: it reads back as 0",
    source: "AP_Mission::mission_cmd_to_mavlink_int (frame 0 unless stored_in_location)",
};
pub const FRAME_INT: Rule = Rule {
    what: "a location's frame 2 (MISSION) and the _INT frames 5, 6, 11 are stored as 0, 0, 3, 10",
    source: TO_CMD,
};
pub const WAYPOINT_YAW: Rule = Rule {
    what: "NAV_WAYPOINT param2-4 (acceptance radius, pass radius, yaw) are not stored on Copter: they read back as 0",
    source: "AP_Mission::mavlink_int_to_mission_cmd (Copter keeps only param1, the hold, in p1)",
};
pub const HOLD_SECONDS: Rule = Rule {
    what: "NAV_WAYPOINT / NAV_TAKEOFF / NAV_LAND param1 is stored as whole seconds (uint16 p1, truncated)",
    source: TO_CMD,
};
pub const TAKEOFF_PARAMS: Rule = Rule {
    what: "NAV_TAKEOFF param2-4 are not stored: they read back as 0",
    source: TO_CMD,
};
pub const LAND_PARAMS: Rule = Rule {
    what: "NAV_LAND param2-3 are not stored and param4 keeps only its sign (reads back -1 or 1)",
    source: "AP_Mission::mission_cmd_to_mavlink_int (param4 = loiter_ccw ? -1 : 1)",
};
pub const UNUSED_XYZ: Rule = Rule {
    what: "param5-7 of commands without a location are not stored (except where the command keeps them): they read back as 0",
    source: FROM_CMD,
};
pub const UNUSED_PARAM: Rule = Rule {
    what: "params a command does not store read back as 0 (DO_CHANGE_SPEED param4, DO_MOUNT_CONTROL param4, RTL param1-4)",
    source: FROM_CMD,
};
pub const INTEGER_FIELD: Rule = Rule {
    what: "integer fields are truncated (CONDITION_YAW param3-4, DO_CHANGE_SPEED param1, DO_DIGICAM_CONTROL param1-6, IMAGE_START_CAPTURE param1, 3, 4)",
    source: "AP_Mission.h (Yaw_Command, Change_Speed_Command, Digicam_Control: int8/uint8/uint16 fields)",
};
pub const MOUNT_MODE: Rule = Rule {
    what: "DO_MOUNT_CONTROL param7 (mount mode) is not stored: it reads back as 2 (MAV_MOUNT_MODE_MAVLINK_TARGETING), the mode a mission's mount command sets",
    source: "AP_Mission.h Mount_Control (pitch, roll, yaw only); read back as 2 by ArduCopter 4.7-dev SITL",
};
pub const AUTOCONTINUE: Rule = Rule {
    what: "autocontinue is not stored: it reads back as 1",
    source: FROM_CMD,
};

/// Every rule (docs/mission.md lists each with its source).
pub const ALL: [Rule; 12] = [
    FRAME_OF_COMMAND,
    FRAME_INT,
    WAYPOINT_YAW,
    HOLD_SECONDS,
    TAKEOFF_PARAMS,
    LAND_PARAMS,
    UNUSED_XYZ,
    UNUSED_PARAM,
    INTEGER_FIELD,
    MOUNT_MODE,
    AUTOCONTINUE,
    ALTITUDE_CM,
];

/// Altitudes are stored in whole centimetres; the comparison allows 1 cm
/// anyway, so this rule is never reported, only documented.
pub const ALTITUDE_CM: Rule = Rule {
    what: "altitudes are stored as whole centimetres (24-bit)",
    source: TO_CMD,
};

/// How one field is stored.
#[derive(Clone, Copy)]
enum Slot {
    Keep,
    /// Not stored: reads back 0.
    Zero(Rule),
    /// Stored in an integer type of this range, truncated toward zero.
    Int(i64, i64, Rule),
    /// Stored as its sign: -1 if negative, else 1.
    Sign(Rule),
    /// Reads back as this constant.
    Const(f32, Rule),
}

const U8: (i64, i64) = (0, u8::MAX as i64);
const I8: (i64, i64) = (i8::MIN as i64, i8::MAX as i64);
const U16: (i64, i64) = (0, u16::MAX as i64);

fn int(r: (i64, i64), rule: Rule) -> Slot {
    Slot::Int(r.0, r.1, rule)
}

/// param1..4, then x, y, z (positional commands keep x, y, z as a location).
fn ardupilot_slots(command: u16) -> Option<([Slot; 4], Option<[Slot; 3]>)> {
    use Slot::*;
    let z = Zero(UNUSED_XYZ);
    let no_xyz = Some([z, z, z]);
    Some(match command {
        cmd::NAV_WAYPOINT => (
            [
                int(U16, HOLD_SECONDS),
                Zero(WAYPOINT_YAW),
                Zero(WAYPOINT_YAW),
                Zero(WAYPOINT_YAW),
            ],
            None,
        ),
        cmd::NAV_TAKEOFF => (
            [
                int(U16, HOLD_SECONDS),
                Zero(TAKEOFF_PARAMS),
                Zero(TAKEOFF_PARAMS),
                Zero(TAKEOFF_PARAMS),
            ],
            None,
        ),
        cmd::NAV_LAND => (
            [
                int(U16, HOLD_SECONDS),
                Zero(LAND_PARAMS),
                Zero(LAND_PARAMS),
                Sign(LAND_PARAMS),
            ],
            None,
        ),
        cmd::NAV_RETURN_TO_LAUNCH => ([Zero(UNUSED_PARAM); 4], no_xyz),
        cmd::CONDITION_YAW => (
            [Keep, Keep, int(I8, INTEGER_FIELD), int(U8, INTEGER_FIELD)],
            no_xyz,
        ),
        cmd::DO_CHANGE_SPEED => (
            [int(U8, INTEGER_FIELD), Keep, Keep, Zero(UNUSED_PARAM)],
            no_xyz,
        ),
        cmd::DO_DIGICAM_CONTROL => (
            [
                int(U8, INTEGER_FIELD),
                int(U8, INTEGER_FIELD),
                int(I8, INTEGER_FIELD),
                int(U8, INTEGER_FIELD),
            ],
            Some([int(U8, INTEGER_FIELD), int(U8, INTEGER_FIELD), z]),
        ),
        cmd::DO_MOUNT_CONTROL => (
            [Keep, Keep, Keep, Zero(UNUSED_PARAM)],
            Some([z, z, Const(2.0, MOUNT_MODE)]),
        ),
        cmd::IMAGE_START_CAPTURE => (
            [
                int(U8, INTEGER_FIELD),
                Keep,
                int(U16, INTEGER_FIELD),
                int(U16, INTEGER_FIELD),
            ],
            no_xyz,
        ),
        _ => return None,
    })
}

/// The value a slot reads back as, and the rule when it differs from `v`.
/// A value out of an integer field's range cannot be predicted (the C cast
/// is undefined): it is expected as sent, so the comparison fails.
fn apply(slot: Slot, v: f32) -> (f32, Option<Rule>) {
    let (out, rule) = match slot {
        Slot::Keep => return (v, None),
        Slot::Zero(r) => (0.0, r),
        Slot::Int(lo, hi, r) => {
            let t = v.trunc();
            if !t.is_finite() || (t as i64) < lo || (t as i64) > hi {
                return (v, None);
            }
            (t, r)
        }
        Slot::Sign(r) => (if v < 0.0 { -1.0 } else { 1.0 }, r),
        Slot::Const(c, r) => (c, r),
    };
    let same = out == v || (out.is_nan() && v.is_nan());
    (out, (!same).then_some(rule))
}

/// What ArduPilot (Copter) reads back for `sent`, and the rules that changed
/// it. A command without a table entry is expected exactly as sent.
pub fn ardupilot_expected(sent: &MissionItem) -> (MissionItem, Vec<Rule>) {
    let mut e = *sent;
    let mut rules = Vec::new();
    let mut note = |r: Option<Rule>| {
        if let Some(r) = r {
            if !rules.contains(&r) {
                rules.push(r);
            }
        }
    };
    let Some((params, xyz)) = ardupilot_slots(sent.command) else {
        return (e, rules);
    };
    for (k, s) in params.iter().enumerate() {
        let (v, r) = apply(*s, sent.params[k]);
        e.params[k] = v;
        note(r);
    }
    match xyz {
        None => {
            // A location: lat/lon as sent, altitude in cm (within the 1 cm
            // the comparison allows), frame without its _INT variant.
            let f = match sent.frame {
                2 | 5 => 0,
                6 => 3,
                11 => 10,
                f => f,
            };
            if f != sent.frame {
                note(Some(FRAME_INT));
            }
            e.frame = f;
        }
        Some([sx, sy, sz]) => {
            let (x, rx) = apply(sx, sent.x as f32);
            let (y, ry) = apply(sy, sent.y as f32);
            e.x = x as i32;
            e.y = y as i32;
            note(rx);
            note(ry);
            let (z, rz) = apply(sz, sent.z);
            e.z = z;
            note(rz);
            if sent.frame != 0 {
                note(Some(FRAME_OF_COMMAND));
            }
            e.frame = 0;
        }
    }
    if sent.autocontinue != 1 {
        note(Some(AUTOCONTINUE));
    }
    e.autocontinue = 1;
    (e, rules)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn item(command: u16, frame: u8, params: [f32; 4], x: i32, y: i32, z: f32) -> MissionItem {
        MissionItem {
            seq: 1,
            frame,
            command,
            current: 0,
            autocontinue: 1,
            params,
            x,
            y,
            z,
        }
    }

    // Values below are what ArduCopter 4.7-dev SITL read back for these
    // items (probed with pymavlink), not what this module computes.
    #[test]
    fn matches_what_sitl_read_back() {
        let cases = [
            (
                item(22, 0, [3.7, 0.0, 0.0, 45.0], 343733000, -1182766000, 1130.0),
                item(22, 0, [3.0, 0.0, 0.0, 0.0], 343733000, -1182766000, 1130.0),
            ),
            (
                item(178, 2, [1.0, 5.5, -1.0, 7.0], 11, 12, 13.0),
                item(178, 0, [1.0, 5.5, -1.0, 0.0], 0, 0, 0.0),
            ),
            (
                item(205, 2, [-63.25, 12.5, 3.5, 4.0], 5, 6, 3.0),
                item(205, 0, [-63.25, 12.5, 3.5, 0.0], 0, 0, 2.0),
            ),
            (
                item(115, 2, [271.33, 0.0, -1.6, 0.0], 7, 8, 9.0),
                item(115, 0, [271.33, 0.0, -1.0, 0.0], 0, 0, 0.0),
            ),
            (
                item(
                    16,
                    0,
                    [2.7, 1.0, 2.0, 271.3],
                    343734000,
                    -1182767000,
                    1120.12,
                ),
                item(16, 0, [2.0, 0.0, 0.0, 0.0], 343734000, -1182767000, 1120.12),
            ),
            (
                item(203, 2, [1.7, 2.0, -1.0, 3.0], 1, 5, 9.0),
                item(203, 0, [1.0, 2.0, -1.0, 3.0], 1, 5, 0.0),
            ),
            (
                item(2000, 2, [1.6, 2.5, 3.7, 4.2], 5, 6, 7.5),
                item(2000, 0, [1.0, 2.5, 3.0, 4.0], 0, 0, 0.0),
            ),
            (
                item(21, 0, [0.0; 4], 343733000, -1182766000, 1100.0),
                item(21, 0, [0.0, 0.0, 0.0, 1.0], 343733000, -1182766000, 1100.0),
            ),
            (
                item(16, 6, [1.0, 0.0, 0.0, 0.0], 343735000, -1182768000, 30.5),
                item(16, 3, [1.0, 0.0, 0.0, 0.0], 343735000, -1182768000, 30.5),
            ),
            (
                item(20, 2, [0.0; 4], 0, 0, 0.0),
                item(20, 0, [0.0; 4], 0, 0, 0.0),
            ),
        ];
        for (sent, back) in cases {
            let (e, rules) = ardupilot_expected(&sent);
            assert_eq!(e, back, "command {}", sent.command);
            assert!(!rules.is_empty(), "command {}: no rule named", sent.command);
        }
    }

    #[test]
    fn docs_name_every_source() {
        let doc = include_str!("../../../docs/mission.md");
        for r in ALL {
            let names = r
                .source
                .split(|c: char| !(c.is_alphanumeric() || "_.:".contains(c)))
                .map(|t| t.trim_start_matches("AP_Mission::").trim_end_matches(':'))
                .filter(|t| t.contains('_') && t.len() > 3);
            for n in names {
                assert!(
                    doc.contains(n),
                    "docs/mission.md does not name {n} ({})",
                    r.what
                );
            }
        }
    }

    #[test]
    fn kept_values_name_no_rule() {
        let wp = item(16, 3, [1.0, 0.0, 0.0, 0.0], 1, 2, 30.0);
        let (e, rules) = ardupilot_expected(&wp);
        assert_eq!(e, wp);
        assert!(rules.is_empty());
        let mount = item(205, 0, [-45.0, 10.0, 0.0, 0.0], 0, 0, 2.0);
        assert!(ardupilot_expected(&mount).1.is_empty());
    }

    #[test]
    fn out_of_range_integer_is_expected_as_sent() {
        let wp = item(16, 0, [70000.0, 0.0, 0.0, 0.0], 1, 2, 30.0);
        assert_eq!(ardupilot_expected(&wp).0.params[0], 70000.0);
    }

    #[test]
    fn unknown_command_is_strict() {
        let it = item(183, 2, [9.0, 1500.0, 0.5, 0.0], 3, 4, 5.0);
        assert_eq!(ardupilot_expected(&it), (it, vec![]));
    }
}
