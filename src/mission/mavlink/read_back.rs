//! Reading a mission (or fence) back from the vehicle
//! (MISSION_REQUEST_LIST → MISSION_COUNT → MISSION_REQUEST_INT … →
//! MISSION_ACK), counting and clearing what it holds, and comparing what
//! came back with what was sent.
//!
//! Each request goes through `Gcs::exchange` ([`super::exchange`]):
//! MISSION_REQUEST_LIST and MISSION_CLEAR_ALL are resent after each silent
//! item timeout, `retries` times, then time out; an item is asked again the
//! same way until `(retries + 1) × timeout` has passed since it was first
//! asked, which ends the attempt (a restart from MISSION_REQUEST_LIST while
//! the vehicle is still heard, at most [`MAX_RESTARTS`] times).

use super::exchange::Patience;
use super::frame::{ItemInt, Message};
use super::normalise;
use super::upload::{
    mission_result_name, result_hint, Gcs, Phase, UploadReport, Vehicle, AUTOPILOT_ARDUPILOT,
    MAV_MISSION_ACCEPTED, MAV_MISSION_ERROR, MAV_MISSION_INVALID_SEQUENCE,
    MAV_MISSION_OPERATION_CANCELLED, MAX_RESTARTS, MISSION_TYPE_MISSION,
};
use crate::mission::items::{frame as mav_frame, MissionItem};
use crate::mission::MissionError;

impl Gcs<'_> {
    /// Downloads the vehicle's mission (MISSION_REQUEST_LIST …), starting
    /// again (at most [`MAX_RESTARTS`] times) when the vehicle's side of the
    /// transfer gives up while it is still heard.
    pub fn read_back(
        &mut self,
        v: &Vehicle,
        progress: &mut dyn FnMut(Phase, usize, usize),
        rep: &mut UploadReport,
    ) -> Result<Vec<MissionItem>, MissionError> {
        self.read_back_expecting(v, MISSION_TYPE_MISSION, None, progress, rep)
    }

    /// [`Gcs::read_back`] of one MAV_MISSION_TYPE (the fence: 1).
    pub fn read_back_typed(
        &mut self,
        v: &Vehicle,
        ty: u8,
        progress: &mut dyn FnMut(Phase, usize, usize),
        rep: &mut UploadReport,
    ) -> Result<Vec<MissionItem>, MissionError> {
        self.read_back_expecting(v, ty, None, progress, rep)
    }

    /// [`Gcs::read_back`]; with `expect`, a MISSION_COUNT other than that is a
    /// [`MissionError::Mismatch`] at once (a vehicle claiming 65 535 items
    /// after a 10-item upload is not downloaded item by item).
    pub(super) fn read_back_expecting(
        &mut self,
        v: &Vehicle,
        ty: u8,
        expect: Option<usize>,
        progress: &mut dyn FnMut(Phase, usize, usize),
        rep: &mut UploadReport,
    ) -> Result<Vec<MissionItem>, MissionError> {
        let mut restarts = 0;
        loop {
            match self.read_back_once(v, ty, expect, progress, rep)? {
                ReadBack::Items(items) => return Ok(items),
                ReadBack::Restart(why) => {
                    if restarts >= MAX_RESTARTS {
                        return Err(MissionError::GaveUp {
                            phase: "read-back",
                            attempts: restarts + 1,
                            why,
                        });
                    }
                    restarts += 1;
                    rep.readback_restarts += 1;
                    rep.notes.push(format!(
                        "{why}; restarted the read-back from MISSION_REQUEST_LIST (attempt {})",
                        restarts + 1
                    ));
                }
            }
        }
    }

    fn read_back_once(
        &mut self,
        v: &Vehicle,
        ty: u8,
        expect: Option<usize>,
        progress: &mut dyn FnMut(Phase, usize, usize),
        rep: &mut UploadReport,
    ) -> Result<ReadBack, MissionError> {
        let (count, mut last_nack) = self.request_count(v, ty, rep)?;
        let stall = self.stall_window();
        if let Some(n) = expect.filter(|&n| n != count) {
            return Err(MissionError::Mismatch(format!(
                "sent {n} items, the vehicle reports {count} (MISSION_COUNT of the read-back)"
            )));
        }
        let mut out = Vec::with_capacity(count);
        for seq in 0..count {
            let req = Message::MissionRequestInt {
                target_system: v.sysid,
                target_component: v.compid,
                seq: seq as u16,
                mission_type: ty,
            };
            let answer = |g: &Self, m: Message| -> Result<Option<ItemInt>, MissionError> {
                match m {
                    Message::MissionItemInt(it)
                        if it.seq as usize == seq
                            && it.mission_type == ty
                            && g.for_us(it.target_system) =>
                    {
                        Ok(Some(it))
                    }
                    // A vehicle answering with the legacy float item.
                    Message::MissionItem { item, x, y }
                        if item.seq as usize == seq
                            && item.mission_type == ty
                            && g.for_us(item.target_system) =>
                    {
                        let mut it = item;
                        if it.frame != mav_frame::MISSION {
                            it.x = (x as f64 * 1e7).round() as i32;
                            it.y = (y as f64 * 1e7).round() as i32;
                        } else {
                            it.x = x as i32;
                            it.y = y as i32;
                        }
                        if !rep.notes.iter().any(|n| n.contains("legacy")) {
                            rep.notes.push("the vehicle answered the read-back with legacy MISSION_ITEM (float lat/lon)".into());
                        }
                        Ok(Some(it))
                    }
                    Message::MissionAck {
                        target_system,
                        result,
                        mission_type: mt,
                        ..
                    } if mt == ty && g.for_us(target_system) => {
                        if let Some(r) =
                            readback_ack(ty, result, format!("read-back at item {seq}"))?
                        {
                            last_nack = Some(r);
                        }
                        Ok(None)
                    }
                    _ => Ok(None),
                }
            };
            // No item for the stall window ends the attempt (not a count of
            // tries: a try can take longer than its timeout on a real link).
            let patience = Patience::Window(stall);
            let Some(item) = self.exchange(v, &req, patience, &mut rep.resent, answer)? else {
                let mut why = format!("the vehicle stopped answering at item {seq} of {count}");
                if let Some(r) = last_nack {
                    why.push_str(&format!(
                        " (it last sent MISSION_ACK {})",
                        mission_result_name(r)
                    ));
                }
                if self.heard_within(stall) {
                    return Ok(ReadBack::Restart(format!("{why} but is still sending")));
                }
                return Err(
                    self.timeout_err(v, format!("read-back: waiting for item {seq} of {count}"))
                );
            };
            out.push(MissionItem {
                seq: item.seq,
                frame: item.frame,
                command: item.command,
                current: item.current,
                autocontinue: item.autocontinue,
                params: item.params,
                x: item.x,
                y: item.y,
                z: item.z,
            });
            progress(Phase::ReadBack, seq + 1, count);
        }
        self.send(&Message::MissionAck {
            target_system: v.sysid,
            target_component: v.compid,
            result: 0,
            mission_type: ty,
        })?;
        Ok(ReadBack::Items(out))
    }

    /// How many items of type `ty` the vehicle holds (MISSION_REQUEST_LIST →
    /// MISSION_COUNT, nothing downloaded).
    pub fn count_typed(
        &mut self,
        v: &Vehicle,
        ty: u8,
        rep: &mut UploadReport,
    ) -> Result<usize, MissionError> {
        let (count, _) = self.request_count(v, ty, rep)?;
        if count > 0 {
            // End the transfer the request opened on the vehicle's side.
            self.send(&Message::MissionAck {
                target_system: v.sysid,
                target_component: v.compid,
                result: MAV_MISSION_ACCEPTED,
                mission_type: ty,
            })?;
        }
        Ok(count)
    }

    /// Removes every item of type `ty` from the vehicle (MISSION_CLEAR_ALL,
    /// resent until the vehicle's MISSION_ACK), then checks that it reports
    /// none (MISSION_COUNT 0).
    pub fn clear_typed(
        &mut self,
        v: &Vehicle,
        ty: u8,
        rep: &mut UploadReport,
    ) -> Result<(), MissionError> {
        let clear = Message::MissionClearAll {
            target_system: v.sysid,
            target_component: v.compid,
            mission_type: ty,
        };
        self.ask(
            v,
            &clear,
            "clear: waiting for MISSION_ACK after MISSION_CLEAR_ALL",
            &mut rep.resent,
            |g, m| match m {
                Message::MissionAck {
                    target_system,
                    result,
                    mission_type: mt,
                    ..
                } if mt == ty && g.for_us(target_system) => {
                    if result == MAV_MISSION_ACCEPTED {
                        return Ok(Some(()));
                    }
                    Err(MissionError::Nack {
                        phase: "clear (MISSION_CLEAR_ALL)".into(),
                        code: result,
                        name: mission_result_name(result),
                        hint: result_hint(result, ty),
                    })
                }
                _ => Ok(None),
            },
        )?;
        match self.request_count(v, ty, rep)? {
            (0, _) => Ok(()),
            (n, _) => Err(MissionError::Mismatch(format!(
                "after MISSION_CLEAR_ALL the vehicle still reports {n} items"
            ))),
        }
    }

    /// MISSION_REQUEST_LIST until MISSION_COUNT: the count, and the last
    /// ignorable NACK seen meanwhile.
    fn request_count(
        &mut self,
        v: &Vehicle,
        ty: u8,
        rep: &mut UploadReport,
    ) -> Result<(usize, Option<u8>), MissionError> {
        let list = Message::MissionRequestList {
            target_system: v.sysid,
            target_component: v.compid,
            mission_type: ty,
        };
        let mut last_nack: Option<u8> = None;
        let count = self.ask(
            v,
            &list,
            "read-back: waiting for MISSION_COUNT after MISSION_REQUEST_LIST",
            &mut rep.resent,
            |g, m| match m {
                Message::MissionCount {
                    target_system,
                    count,
                    mission_type: mt,
                    ..
                } if mt == ty && g.for_us(target_system) => Ok(Some(count as usize)),
                Message::MissionAck {
                    target_system,
                    result,
                    mission_type: mt,
                    ..
                } if mt == ty && g.for_us(target_system) => {
                    if let Some(r) = readback_ack(ty, result, "read-back".into())? {
                        last_nack = Some(r);
                    }
                    Ok(None)
                }
                _ => Ok(None),
            },
        )?;
        Ok((count, last_nack))
    }
}

/// A MISSION_ACK during the read-back: refusals are errors; ERROR,
/// INVALID_SEQUENCE and CANCELLED are noted and otherwise ignored (they
/// are late answers to duplicated upload items, or the vehicle's side
/// giving up, which the stall check turns into a restart).
fn readback_ack(ty: u8, result: u8, at: String) -> Result<Option<u8>, MissionError> {
    match result {
        MAV_MISSION_ACCEPTED => Ok(None),
        MAV_MISSION_ERROR | MAV_MISSION_INVALID_SEQUENCE | MAV_MISSION_OPERATION_CANCELLED => {
            Ok(Some(result))
        }
        _ => Err(MissionError::Nack {
            phase: at,
            code: result,
            name: mission_result_name(result),
            hint: result_hint(result, ty),
        }),
    }
}

/// How one read-back attempt ended, short of an error.
enum ReadBack {
    Items(Vec<MissionItem>),
    Restart(String),
}

fn close_f32(a: f32, b: f32) -> bool {
    a == b
        || (a.is_nan() && b.is_nan())
        || (a - b).abs() <= f32::EPSILON * a.abs().max(b.abs()).max(1.0)
}

/// Compares sent and read-back items: lat/lon ints exact, altitude within
/// 1 cm, params within f32 epsilon, command/frame/autocontinue exact.
///
/// On ArduPilot (heartbeat autopilot 3), item 0 is the vehicle's own home
/// and only noted if different, and each sent item is first put through what
/// ArduPilot is documented to do when it stores an item
/// ([`normalise::ardupilot_expected`]); the read-back must match that
/// exactly, and each rule that changed something is noted once. Any other
/// autopilot must give back what was sent.
pub fn compare(
    sent: &[MissionItem],
    back: &[MissionItem],
    v: &Vehicle,
    notes: &mut Vec<String>,
) -> Result<(), MissionError> {
    if sent.len() != back.len() {
        return Err(MissionError::Mismatch(format!(
            "sent {} items, the vehicle holds {}",
            sent.len(),
            back.len()
        )));
    }
    let ardupilot = v.autopilot == AUTOPILOT_ARDUPILOT;
    // Rules that changed an item, with how many items and the first one.
    let mut applied: Vec<(normalise::Rule, usize, u16)> = Vec::new();
    let mut diffs = Vec::new();
    for (a, b) in sent.iter().zip(back) {
        let home = a.seq == 0 && ardupilot;
        let (e, rules) = if ardupilot && !home {
            normalise::ardupilot_expected(a)
        } else {
            (*a, Vec::new())
        };
        let d = differences(&e, b);
        if d.is_empty() {
            for r in rules {
                match applied.iter_mut().find(|(x, ..)| *x == r) {
                    Some(x) => x.1 += 1,
                    None => applied.push((r, 1, a.seq)),
                }
            }
            continue;
        }
        let line = format!("item {}: {}", a.seq, d.join(", "));
        if home {
            let note = format!("{line} (ArduPilot reports its own home as item 0)");
            if !notes.contains(&note) {
                notes.push(note);
            }
        } else {
            diffs.push(line);
        }
    }
    if !diffs.is_empty() {
        let more = diffs.len().saturating_sub(5);
        let mut s = diffs.into_iter().take(5).collect::<Vec<_>>().join("; ");
        if more > 0 {
            s.push_str(&format!("; and {more} more"));
        }
        return Err(MissionError::Mismatch(s));
    }
    for (r, n, first) in applied {
        let note = format!(
            "ArduPilot normalisation, not an error ({n} item(s), first item {first}): {} [{}]",
            r.what, r.source
        );
        if !notes.contains(&note) {
            notes.push(note);
        }
    }
    Ok(())
}

/// Compares sent and read-back items with no autopilot rule: what a fence
/// (or any item list that is stored as sent) must give back, field by field
/// as [`compare`] does for a non-ArduPilot vehicle.
pub fn compare_exact(sent: &[MissionItem], back: &[MissionItem]) -> Result<(), MissionError> {
    let generic = Vehicle {
        sysid: 0,
        compid: 0,
        autopilot: 0,
        mav_type: 0,
    };
    compare(sent, back, &generic, &mut Vec::new())
}

/// Field-by-field differences between what is expected back and what came.
fn differences(a: &MissionItem, b: &MissionItem) -> Vec<String> {
    let mut d = Vec::new();
    if a.command != b.command {
        d.push(format!("command {} → {}", a.command, b.command));
    }
    if a.frame != b.frame {
        d.push(format!("frame {} → {}", a.frame, b.frame));
    }
    if a.autocontinue != b.autocontinue {
        d.push(format!(
            "autocontinue {} → {}",
            a.autocontinue, b.autocontinue
        ));
    }
    for k in 0..4 {
        if !close_f32(a.params[k], b.params[k]) {
            d.push(format!("param{} {} → {}", k + 1, a.params[k], b.params[k]));
        }
    }
    if a.x != b.x || a.y != b.y {
        d.push(format!("x,y {},{} → {},{}", a.x, a.y, b.x, b.y));
    }
    let dz = (a.z as f64 - b.z as f64).abs();
    if dz.is_nan() || dz > 0.01 {
        d.push(format!("z {} → {}", a.z, b.z));
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::items::cmd;
    use crate::mission::mavlink::upload::AUTOPILOT_PX4;

    fn it(
        seq: u16,
        command: u16,
        frame: u8,
        params: [f32; 4],
        x: i32,
        y: i32,
        z: f32,
    ) -> MissionItem {
        MissionItem {
            seq,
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

    /// An exported mission's item kinds, as sent.
    fn sent() -> Vec<MissionItem> {
        vec![
            it(
                0,
                cmd::NAV_WAYPOINT,
                0,
                [0.0; 4],
                343733000,
                -1182766000,
                1100.0,
            ),
            it(
                1,
                cmd::NAV_TAKEOFF,
                0,
                [0.0; 4],
                343733000,
                -1182766000,
                1160.0,
            ),
            it(2, cmd::DO_CHANGE_SPEED, 2, [1.0, 5.0, -1.0, 0.0], 0, 0, 0.0),
            it(
                3,
                cmd::DO_MOUNT_CONTROL,
                2,
                [-63.5, 12.25, 0.0, 0.0],
                0,
                0,
                2.0,
            ),
            it(
                4,
                cmd::CONDITION_YAW,
                2,
                [271.33514, 0.0, 0.0, 0.0],
                0,
                0,
                0.0,
            ),
            it(
                5,
                cmd::NAV_WAYPOINT,
                0,
                [1.0, 0.0, 0.0, 271.33514],
                343734000,
                -1182767000,
                1140.25,
            ),
            it(6, cmd::DO_DIGICAM_CONTROL, 2, [0.0; 4], 1, 0, 0.0),
            it(
                7,
                cmd::NAV_WAYPOINT,
                3,
                [0.0, 0.0, 0.0, 90.5],
                343734100,
                -1182767100,
                60.0,
            ),
            it(
                8,
                cmd::NAV_LAND,
                0,
                [0.0; 4],
                343733000,
                -1182766000,
                1100.0,
            ),
            it(9, cmd::NAV_RETURN_TO_LAUNCH, 2, [0.0; 4], 0, 0, 0.0),
        ]
    }

    /// What ArduCopter SITL gives back for it (frame 0 on DO commands, no
    /// waypoint yaw, LAND param4 1, its own home as item 0), written out by
    /// hand from a pymavlink read-back.
    fn ardupilot_back() -> Vec<MissionItem> {
        let mut b = sent();
        for i in [2, 3, 4, 6, 9] {
            b[i].frame = 0;
        }
        b[5].params[3] = 0.0;
        b[7].params[3] = 0.0;
        b[8].params[3] = 1.0;
        b[0].y = -1182765999;
        b[0].z = 1100.09;
        b
    }

    fn vehicle(autopilot: u8) -> Vehicle {
        Vehicle {
            sysid: 1,
            compid: 1,
            autopilot,
            mav_type: 2,
        }
    }

    #[test]
    fn ardupilot_normalisation_is_a_note_once_per_rule() {
        let mut notes = Vec::new();
        let v = vehicle(AUTOPILOT_ARDUPILOT);
        compare(&sent(), &ardupilot_back(), &v, &mut notes).expect("normalised read-back accepted");
        let frame = notes.iter().filter(|n| n.contains("keep no frame")).count();
        let yaw = notes
            .iter()
            .filter(|n| n.contains("NAV_WAYPOINT param2-4"))
            .count();
        let land = notes.iter().filter(|n| n.contains("NAV_LAND")).count();
        assert_eq!((frame, yaw, land), (1, 1, 1), "{notes:#?}");
        assert!(
            notes.iter().any(|n| n.contains("5 item(s), first item 2")),
            "{notes:#?}"
        );
        assert!(notes.iter().any(|n| n.contains("own home")), "{notes:#?}");
        // A second comparison (after a restart) adds no duplicate.
        let n = notes.len();
        compare(&sent(), &ardupilot_back(), &v, &mut notes).unwrap();
        assert_eq!(notes.len(), n);
    }

    #[test]
    fn ardupilot_corruption_still_fails() {
        let v = vehicle(AUTOPILOT_ARDUPILOT);
        type Corrupt = fn(&mut Vec<MissionItem>);
        let cases: [(&str, Corrupt); 9] = [
            ("latitude", |b| b[5].x += 1),
            ("altitude", |b| b[5].z += 0.05),
            ("altitude frame", |b| b[7].frame = 0),
            ("gimbal pitch", |b| b[3].params[0] = -63.0),
            ("gimbal roll", |b| b[3].params[1] = 0.0),
            ("mount mode", |b| b[3].z = 0.0),
            ("hold time", |b| b[5].params[0] = 0.0),
            ("trigger", |b| b[6].x = 0),
            ("order", |b| b.swap(5, 7)),
        ];
        for (what, f) in cases {
            let mut back = ardupilot_back();
            f(&mut back);
            let mut notes = Vec::new();
            let r = compare(&sent(), &back, &v, &mut notes);
            assert!(matches!(r, Err(MissionError::Mismatch(_))), "{what}: {r:?}");
        }
        let mut back = ardupilot_back();
        back[4].params[0] = 270.0;
        assert!(compare(&sent(), &back, &v, &mut Vec::new()).is_err(), "yaw");
        back = ardupilot_back();
        back[6].command = cmd::IMAGE_START_CAPTURE;
        assert!(
            compare(&sent(), &back, &v, &mut Vec::new()).is_err(),
            "command"
        );
    }

    #[test]
    fn other_autopilots_compare_strictly() {
        for ap in [AUTOPILOT_PX4, 0] {
            let v = vehicle(ap);
            let mut notes = Vec::new();
            compare(&sent(), &sent(), &v, &mut notes).expect("identical");
            assert!(notes.is_empty());
            let r = compare(&sent(), &ardupilot_back(), &v, &mut notes);
            let Err(MissionError::Mismatch(m)) = r else {
                panic!("autopilot {ap}: {r:?}")
            };
            assert!(m.contains("item 2: frame 2 → 0"), "{m}");
        }
    }
}
