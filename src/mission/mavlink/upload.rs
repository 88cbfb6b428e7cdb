//! The ground-station side of the MAVLink mission protocol: find the
//! vehicle, upload (MISSION_COUNT → MISSION_REQUEST[_INT] → MISSION_ITEM_INT
//! … → MISSION_ACK), then read the mission back and compare item by item.
//!
//! Timeouts follow QGC: 1.5 s per exchange and 5 retries by default. The
//! vehicle drives an upload: MISSION_COUNT is resent until the first
//! request, every request (a repeated one too) is answered, and a request not
//! followed by the next within the timeout gets its item and the next one
//! sent once more. When the vehicle's side gives up (no request for
//! `(retries + 1) × timeout`, or a CANCELLED/ERROR ack) while the vehicle is
//! still heard, the whole transfer starts again, at most [`MAX_RESTARTS`]
//! times; the read-back does the same from MISSION_REQUEST_LIST. Stale ACKs
//! (ACCEPTED before the last item, INVALID_SEQUENCE) are ignored. A lost
//! final MISSION_ACK is not fatal: the read-back, which must match, is the
//! proof.

use std::time::{Duration, Instant};

use super::frame::{encode_v2, ItemInt, Message};
use super::normalise;
use super::transport::Link;
use crate::mission::items::{frame as mav_frame, MissionItem};
use crate::mission::MissionError;

/// MAV_MISSION_RESULT names, by code.
pub fn mission_result_name(code: u8) -> &'static str {
    match code {
        0 => "MAV_MISSION_ACCEPTED",
        1 => "MAV_MISSION_ERROR",
        2 => "MAV_MISSION_UNSUPPORTED_FRAME",
        3 => "MAV_MISSION_UNSUPPORTED",
        4 => "MAV_MISSION_NO_SPACE",
        5 => "MAV_MISSION_INVALID",
        6 => "MAV_MISSION_INVALID_PARAM1",
        7 => "MAV_MISSION_INVALID_PARAM2",
        8 => "MAV_MISSION_INVALID_PARAM3",
        9 => "MAV_MISSION_INVALID_PARAM4",
        10 => "MAV_MISSION_INVALID_PARAM5_X",
        11 => "MAV_MISSION_INVALID_PARAM6_Y",
        12 => "MAV_MISSION_INVALID_PARAM7",
        13 => "MAV_MISSION_INVALID_SEQUENCE",
        14 => "MAV_MISSION_DENIED",
        15 => "MAV_MISSION_OPERATION_CANCELLED",
        _ => "unknown MAV_MISSION_RESULT",
    }
}

fn result_hint(code: u8, ty: u8) -> String {
    if ty == MISSION_TYPE_FENCE {
        return match code {
            3 => " — the vehicle does not take fences (MAV_MISSION_TYPE_FENCE) or not this kind (exclusion polygons, MAV_CMD 5002)".into(),
            4 => " — the autopilot has no room for this many fence vertices; simplify the no-fly outlines".into(),
            14 => " — the vehicle denied the upload (armed or busy?)".into(),
            _ => String::new(),
        };
    }
    match code {
        4 => " — the autopilot has no room for this many items; export with --split or a lower --max-items".into(),
        2 => " — the autopilot does not accept this altitude frame; try --frame relative".into(),
        14 => " — the vehicle denied the upload (armed or busy?)".into(),
        _ => String::new(),
    }
}

/// MAV_MISSION_TYPE_MISSION: the flight plan.
pub const MISSION_TYPE_MISSION: u8 = 0;
/// MAV_MISSION_TYPE_FENCE: the geofence items (a MAVLink 2 extension field
/// of the mission messages).
pub const MISSION_TYPE_FENCE: u8 = 1;

/// MAV_AUTOPILOT_ARDUPILOTMEGA.
pub const AUTOPILOT_ARDUPILOT: u8 = 3;
/// MAV_AUTOPILOT_PX4.
pub const AUTOPILOT_PX4: u8 = 12;
const MAV_TYPE_GCS: u8 = 6;
/// Whole-upload (and whole read-back) restarts when the vehicle's side of
/// the transfer gives up but the vehicle is still heard.
pub const MAX_RESTARTS: u32 = 4;
const MAV_MISSION_ACCEPTED: u8 = 0;
const MAV_MISSION_ERROR: u8 = 1;
const MAV_MISSION_INVALID_SEQUENCE: u8 = 13;
const MAV_MISSION_OPERATION_CANCELLED: u8 = 15;
const MAV_AUTOPILOT_INVALID: u8 = 8;

/// Timeouts and identity of this ground station.
#[derive(Debug, Clone)]
pub struct UploadOptions {
    pub item_timeout: Duration,
    pub retries: u32,
    pub heartbeat_timeout: Duration,
    pub sysid: u8,
    pub compid: u8,
}

impl Default for UploadOptions {
    fn default() -> Self {
        UploadOptions {
            item_timeout: Duration::from_millis(1500),
            retries: 5,
            heartbeat_timeout: Duration::from_secs(10),
            sysid: 255,
            compid: 190,
        }
    }
}

/// The vehicle found on the link.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Vehicle {
    pub sysid: u8,
    pub compid: u8,
    pub autopilot: u8,
    pub mav_type: u8,
}

impl Vehicle {
    pub fn autopilot_name(&self) -> &'static str {
        match self.autopilot {
            AUTOPILOT_ARDUPILOT => "ArduPilot",
            AUTOPILOT_PX4 => "PX4",
            0 => "generic",
            _ => "other",
        }
    }
}

/// What happened, for the user.
#[derive(Debug, Clone, Default)]
pub struct UploadReport {
    pub items: usize,
    pub upload_s: f64,
    pub readback_s: f64,
    pub resent: u32,
    /// Whole-transfer restarts after the vehicle's side gave up.
    pub upload_restarts: u32,
    pub readback_restarts: u32,
    pub ack_lost: bool,
    pub notes: Vec<String>,
    pub status_texts: Vec<String>,
}

/// Progress of the two phases.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    Upload,
    ReadBack,
}

/// A ground station on a link.
pub struct Gcs<'l> {
    link: &'l mut dyn Link,
    opt: UploadOptions,
    seq: u8,
    last_heartbeat: Option<Instant>,
    pub link_name: String,
    status_texts: Vec<String>,
    /// When the vehicle was last heard (any frame from its system).
    last_heard: Option<Instant>,
}

impl<'l> Gcs<'l> {
    pub fn new(link: &'l mut dyn Link, link_name: &str, opt: UploadOptions) -> Gcs<'l> {
        Gcs {
            link,
            opt,
            seq: 0,
            last_heartbeat: None,
            link_name: link_name.to_string(),
            status_texts: Vec::new(),
            last_heard: None,
        }
    }

    /// The link's clock: every timeout of the transfer runs on it (the wall
    /// clock for real links; virtual time for an in-memory one).
    fn now(&self) -> Instant {
        self.link.now()
    }

    fn since(&self, t: Instant) -> Duration {
        self.now().saturating_duration_since(t)
    }

    fn io(&self, e: std::io::Error) -> MissionError {
        MissionError::Io {
            what: format!("the link {}", self.link_name),
            source: e,
        }
    }

    pub fn send(&mut self, msg: &Message) -> Result<(), MissionError> {
        let f = encode_v2(self.seq, self.opt.sysid, self.opt.compid, msg);
        self.seq = self.seq.wrapping_add(1);
        self.link.send(&f).map_err(|e| self.io(e))
    }

    fn heartbeat_if_due(&mut self) -> Result<(), MissionError> {
        let due = self
            .last_heartbeat
            .is_none_or(|t| self.since(t) >= Duration::from_secs(1));
        if due {
            self.last_heartbeat = Some(self.now());
            self.send(&Message::Heartbeat {
                custom_mode: 0,
                mav_type: MAV_TYPE_GCS,
                autopilot: MAV_AUTOPILOT_INVALID,
                base_mode: 0,
                system_status: 4,
                mavlink_version: 3,
            })?;
        }
        Ok(())
    }

    /// Frames from `from` (or anyone, for None) until `deadline` or the first
    /// batch that has any; heartbeats go out meanwhile.
    fn poll(
        &mut self,
        from: Option<&Vehicle>,
        deadline: Instant,
    ) -> Result<Vec<Message>, MissionError> {
        loop {
            self.heartbeat_if_due()?;
            let now = self.now();
            if now >= deadline {
                return Ok(Vec::new());
            }
            let slice = (deadline - now).min(Duration::from_millis(100));
            let frames = self.link.recv(slice).map_err(|e| self.io(e))?;
            let mut out = Vec::new();
            for f in frames {
                if let Some(v) = from {
                    if f.sysid != v.sysid {
                        continue;
                    }
                    self.last_heard = Some(self.now());
                }
                if let Message::StatusText { severity, text } = &f.msg {
                    if *severity <= 4 {
                        self.status_texts.push(text.clone());
                    }
                }
                // Another component of the vehicle (a camera, a gimbal, a
                // companion computer) is alive but does not hold its mission:
                // only the autopilot's answers count.
                if from.is_some_and(|v| f.compid != v.compid) {
                    continue;
                }
                out.push(f.msg);
            }
            if !out.is_empty() {
                return Ok(out);
            }
        }
    }

    /// Waits for a vehicle's heartbeat (any non-GCS component with an autopilot).
    pub fn find_vehicle(&mut self) -> Result<Vehicle, MissionError> {
        let deadline = self.now() + self.opt.heartbeat_timeout;
        loop {
            // Speak first: a udpout vehicle learns our address from this.
            self.heartbeat_if_due()?;
            if self.now() >= deadline {
                return Err(MissionError::NoVehicle {
                    link: self.link_name.clone(),
                    secs: self.opt.heartbeat_timeout.as_secs(),
                });
            }
            let frames = self
                .link
                .recv(Duration::from_millis(100))
                .map_err(|e| self.io(e))?;
            for f in frames {
                if let Message::Heartbeat {
                    mav_type,
                    autopilot,
                    ..
                } = f.msg
                {
                    if mav_type != MAV_TYPE_GCS && autopilot != MAV_AUTOPILOT_INVALID {
                        return Ok(Vehicle {
                            sysid: f.sysid,
                            compid: f.compid,
                            autopilot,
                            mav_type,
                        });
                    }
                }
            }
        }
    }

    fn for_us(&self, target_system: u8) -> bool {
        target_system == self.opt.sysid || target_system == 0
    }

    fn item_msg(&self, v: &Vehicle, ty: u8, it: &MissionItem) -> Message {
        Message::MissionItemInt(ItemInt {
            target_system: v.sysid,
            target_component: v.compid,
            seq: it.seq,
            frame: it.frame,
            command: it.command,
            current: it.current,
            autocontinue: it.autocontinue,
            params: it.params,
            x: it.x,
            y: it.y,
            z: it.z,
            mission_type: ty,
        })
    }

    fn timeout_err(&self, v: &Vehicle, phase: String) -> MissionError {
        MissionError::Timeout {
            phase,
            sysid: v.sysid,
            tries: self.opt.retries + 1,
            timeout_ms: self.opt.item_timeout.as_millis() as u64,
        }
    }

    /// Whether the vehicle was heard (any frame from its system) within `window`.
    fn heard_within(&self, window: Duration) -> bool {
        self.last_heard.is_some_and(|t| self.since(t) < window)
    }

    /// No request (upload) or item (read-back) for this long ends an attempt:
    /// a restart when the vehicle is still heard, an error when it is not.
    fn stall_window(&self) -> Duration {
        self.opt.item_timeout * (self.opt.retries + 1)
    }

    /// Uploads `items` (seq 0..n) and reads them back; any difference is an error.
    pub fn upload(
        &mut self,
        v: &Vehicle,
        items: &[MissionItem],
        progress: &mut dyn FnMut(Phase, usize, usize),
    ) -> Result<UploadReport, MissionError> {
        self.upload_typed(v, MISSION_TYPE_MISSION, items, progress)
    }

    /// [`Gcs::upload`] for one MAV_MISSION_TYPE: the mission (0) or the fence
    /// (1, [`MISSION_TYPE_FENCE`]). Every message of the transfer carries
    /// the type, and only answers of that type count, so a vehicle that does
    /// not know the field (and would take a fence for a mission) never
    /// completes it. A fence is compared exactly (no home, no normalisation).
    pub fn upload_typed(
        &mut self,
        v: &Vehicle,
        ty: u8,
        items: &[MissionItem],
        progress: &mut dyn FnMut(Phase, usize, usize),
    ) -> Result<UploadReport, MissionError> {
        let n = items.len();
        if n == 0 || n > u16::MAX as usize {
            return Err(MissionError::Protocol(format!("cannot upload {n} items")));
        }
        for (i, it) in items.iter().enumerate() {
            if it.seq as usize != i {
                return Err(MissionError::Protocol(format!(
                    "item {i} has seq {}",
                    it.seq
                )));
            }
        }
        let mut rep = UploadReport {
            items: n,
            ..Default::default()
        };
        let t0 = self.now();
        let mut restarts = 0;
        loop {
            rep.ack_lost = false;
            match self.send_mission(v, ty, items, progress, &mut rep)? {
                Attempt::Done => {}
                // The vehicle is alive but its side of the transfer ended
                // (its own retries ran out on a lossy link, or it cancelled):
                // a mission transfer cannot be resumed, so start again.
                Attempt::Restart(why) => {
                    self.restart_upload(&mut restarts, why, &mut rep)?;
                    continue;
                }
            }
            rep.upload_s = self.since(t0).as_secs_f64();
            let t1 = self.now();
            let back = self.read_back_expecting(v, ty, Some(n), progress, &mut rep);
            rep.readback_s = self.since(t1).as_secs_f64();
            match back.and_then(|back| {
                if ty == MISSION_TYPE_MISSION {
                    compare(items, &back, v, &mut rep.notes)
                } else {
                    compare_exact(items, &back)
                }
            }) {
                Ok(()) => break,
                // Without the final ACK the vehicle may have given up on the
                // last items: the read-back shows it, so upload again.
                Err(MissionError::Mismatch(why)) if rep.ack_lost => {
                    self.restart_upload(
                        &mut restarts,
                        format!("after the lost final ACK the read-back differs ({why})"),
                        &mut rep,
                    )?;
                }
                Err(e) => return Err(e),
            }
        }
        rep.status_texts = self.status_texts.clone();
        Ok(rep)
    }

    fn restart_upload(
        &mut self,
        restarts: &mut u32,
        why: String,
        rep: &mut UploadReport,
    ) -> Result<(), MissionError> {
        if *restarts >= MAX_RESTARTS {
            return Err(MissionError::GaveUp {
                phase: "upload",
                attempts: *restarts + 1,
                why,
            });
        }
        *restarts += 1;
        rep.upload_restarts += 1;
        rep.notes.push(format!(
            "{why}; restarted the upload from MISSION_COUNT (attempt {})",
            *restarts + 1
        ));
        Ok(())
    }

    /// One upload attempt: MISSION_COUNT, answer every request (a repeated
    /// one too), wait for the ACK.
    ///
    /// The vehicle drives the transfer and re-requests what it lacks; the
    /// ground station only resends MISSION_COUNT until the first request.
    /// When a request is not followed by the next one within the item
    /// timeout, the requested item and the one after it are sent once more,
    /// once per request: that repairs a lost item or a lost request without
    /// waiting for the vehicle's own retry, and sending no more than that
    /// cannot hold off the vehicle's re-request timer (MAVSDK restarts that
    /// timer on every MISSION_ITEM_INT, even one it ignores, so an item resent
    /// faster than its 0.5 s timeout kept it from ever re-requesting).
    fn send_mission(
        &mut self,
        v: &Vehicle,
        ty: u8,
        items: &[MissionItem],
        progress: &mut dyn FnMut(Phase, usize, usize),
        rep: &mut UploadReport,
    ) -> Result<Attempt, MissionError> {
        let n = items.len();
        let count = Message::MissionCount {
            target_system: v.sysid,
            target_component: v.compid,
            count: n as u16,
            mission_type: ty,
        };
        self.send(&count)?;
        let stall = self.stall_window();
        let mut count_tries = 0u32;
        // The latest request: its seq, when it came, whether we pushed since.
        let mut last_req: Option<(u16, Instant)> = None;
        let mut pushed = false;
        let mut done = 0usize; // highest seq requested in this attempt + 1
                               // Item n−1 went out in this attempt (answered or pushed): an ACCEPTED
                               // from now on is the vehicle's final ACK.
        let mut sent_last = false;
        // Requests answered in this attempt: a vehicle that keeps asking (in
        // circles, or for one item forever) ends the attempt, so no vehicle
        // can hold an upload open.
        let mut answered = 0usize;
        let budget = request_budget(n, self.opt.retries);
        let mut deadline = self.now() + self.opt.item_timeout;
        loop {
            let msgs = self.poll(Some(v), deadline)?;
            if msgs.is_empty() {
                deadline = self.now() + self.opt.item_timeout;
                let Some((seq, at)) = last_req else {
                    count_tries += 1;
                    if count_tries > self.opt.retries {
                        return Err(self.timeout_err(
                            v,
                            format!("upload: waiting for the vehicle to request item 0 after MISSION_COUNT({n})"),
                        ));
                    }
                    self.send(&count)?;
                    rep.resent += 1;
                    continue;
                };
                if !pushed {
                    pushed = true;
                    for k in [seq as usize, seq as usize + 1] {
                        if let Some(it) = items.get(k) {
                            let msg = self.item_msg(v, ty, it);
                            self.send(&msg)?;
                            rep.resent += 1;
                            sent_last |= k + 1 == n;
                        }
                    }
                    continue;
                }
                if self.since(at) >= stall {
                    if sent_last && self.heard_within(stall) {
                        // The last item went out and the vehicle asks for
                        // nothing more: its final ACK was lost.
                        rep.ack_lost = true;
                        rep.notes.push(
                            "the vehicle's final MISSION_ACK never arrived; the read-back decides"
                                .into(),
                        );
                        return Ok(Attempt::Done);
                    }
                    if self.heard_within(stall) {
                        return Ok(Attempt::Restart(format!(
                            "the vehicle stopped requesting items after item {seq} of {n} but is still sending"
                        )));
                    }
                    return Err(self.timeout_err(
                        v,
                        format!(
                            "upload: waiting for the vehicle's request after item {seq} of {n}"
                        ),
                    ));
                }
                continue;
            }
            for m in msgs {
                match m {
                    Message::MissionRequestInt {
                        target_system,
                        seq,
                        mission_type: mt,
                        ..
                    }
                    | Message::MissionRequest {
                        target_system,
                        seq,
                        mission_type: mt,
                        ..
                    } if mt == ty && self.for_us(target_system) => {
                        let Some(it) = items.get(seq as usize) else {
                            return Err(MissionError::Protocol(format!(
                                "upload: the vehicle requested item {seq} of a {n}-item mission"
                            )));
                        };
                        answered += 1;
                        if answered > budget {
                            return Ok(Attempt::Restart(format!(
                                "the vehicle made {answered} requests for a {n}-item mission \
                                 without ending the transfer"
                            )));
                        }
                        // A repeated request is answered again: the item
                        // or the request before was lost.
                        let msg = self.item_msg(v, ty, it);
                        self.send(&msg)?;
                        sent_last |= seq as usize + 1 == n;
                        last_req = Some((seq, self.now()));
                        pushed = false;
                        if seq as usize + 1 > done {
                            done = seq as usize + 1;
                            progress(Phase::Upload, done, n);
                        }
                        deadline = self.now() + self.opt.item_timeout;
                    }
                    Message::MissionAck {
                        target_system,
                        result,
                        mission_type: mt,
                        ..
                    } if mt == ty && self.for_us(target_system) => match result {
                        MAV_MISSION_ACCEPTED if sent_last => return Ok(Attempt::Done),
                        // An ACCEPTED before the last item went out is a
                        // stale or duplicated ACK of an earlier transfer.
                        MAV_MISSION_ACCEPTED => {}
                        // The vehicle's answer to a duplicated or resent
                        // item (ArduPilot); its transfer goes on.
                        MAV_MISSION_INVALID_SEQUENCE => {}
                        // After the last item: ArduPilot answers an item that
                        // comes once its transfer is over with ERROR, so the
                        // ACCEPTED before it was lost.
                        MAV_MISSION_ERROR if sent_last => {
                            rep.ack_lost = true;
                            rep.notes.push(
                                "the vehicle's final MISSION_ACK was lost (it answered a late item with MAV_MISSION_ERROR); the read-back decides"
                                    .into(),
                            );
                            return Ok(Attempt::Done);
                        }
                        // The vehicle ended its side of the transfer
                        // (timed out, cancelled, or an item came when none
                        // was expected): start again.
                        MAV_MISSION_ERROR | MAV_MISSION_OPERATION_CANCELLED => {
                            return Ok(Attempt::Restart(format!(
                                "the vehicle ended the transfer with MISSION_ACK {} after {done} of {n} items",
                                mission_result_name(result)
                            )));
                        }
                        _ => {
                            let mut hint = result_hint(result, ty);
                            if let Some(t) = self.status_texts.last() {
                                hint.push_str(&format!(" (vehicle says: {t})"));
                            }
                            return Err(MissionError::Nack {
                                phase: format!("upload after {done} of {n} items"),
                                code: result,
                                name: mission_result_name(result),
                                hint,
                            });
                        }
                    },
                    _ => {}
                }
            }
        }
    }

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
    fn read_back_expecting(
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

    /// A MISSION_ACK during the read-back: refusals are errors; ERROR,
    /// INVALID_SEQUENCE and CANCELLED are noted and otherwise ignored (they
    /// are late answers to duplicated upload items, or the vehicle's side
    /// giving up, which the stall check turns into a restart).
    fn readback_ack(&self, ty: u8, result: u8, at: String) -> Result<Option<u8>, MissionError> {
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
            self.send(&req)?;
            let asked = self.now();
            let mut deadline = asked + self.opt.item_timeout;
            let item = 'item: loop {
                let msgs = self.poll(Some(v), deadline)?;
                if msgs.is_empty() {
                    if self.since(asked) >= stall {
                        let mut why =
                            format!("the vehicle stopped answering at item {seq} of {count}");
                        if let Some(r) = last_nack {
                            why.push_str(&format!(
                                " (it last sent MISSION_ACK {})",
                                mission_result_name(r)
                            ));
                        }
                        if self.heard_within(stall) {
                            return Ok(ReadBack::Restart(format!("{why} but is still sending")));
                        }
                        return Err(self.timeout_err(
                            v,
                            format!("read-back: waiting for item {seq} of {count}"),
                        ));
                    }
                    self.send(&req)?;
                    rep.resent += 1;
                    deadline = self.now() + self.opt.item_timeout;
                    continue;
                }
                for m in msgs {
                    match m {
                        Message::MissionItemInt(it)
                            if it.seq as usize == seq
                                && it.mission_type == ty
                                && self.for_us(it.target_system) =>
                        {
                            break 'item it;
                        }
                        // A vehicle answering with the legacy float item.
                        Message::MissionItem { item, x, y }
                            if item.seq as usize == seq
                                && item.mission_type == ty
                                && self.for_us(item.target_system) =>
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
                            break 'item it;
                        }
                        Message::MissionAck {
                            target_system,
                            result,
                            mission_type: mt,
                            ..
                        } if mt == ty && self.for_us(target_system) => {
                            if let Some(r) =
                                self.readback_ack(ty, result, format!("read-back at item {seq}"))?
                            {
                                last_nack = Some(r);
                            }
                        }
                        _ => {}
                    }
                }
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
        self.send(&clear)?;
        let mut tries = 0;
        let mut deadline = self.now() + self.opt.item_timeout;
        'ack: loop {
            let msgs = self.poll(Some(v), deadline)?;
            if msgs.is_empty() {
                tries += 1;
                if tries > self.opt.retries {
                    return Err(self.timeout_err(
                        v,
                        "clear: waiting for MISSION_ACK after MISSION_CLEAR_ALL".into(),
                    ));
                }
                self.send(&clear)?;
                rep.resent += 1;
                deadline = self.now() + self.opt.item_timeout;
                continue;
            }
            for m in msgs {
                if let Message::MissionAck {
                    target_system,
                    result,
                    mission_type: mt,
                    ..
                } = m
                {
                    if mt != ty || !self.for_us(target_system) {
                        continue;
                    }
                    if result == MAV_MISSION_ACCEPTED {
                        break 'ack;
                    }
                    return Err(MissionError::Nack {
                        phase: "clear (MISSION_CLEAR_ALL)".into(),
                        code: result,
                        name: mission_result_name(result),
                        hint: result_hint(result, ty),
                    });
                }
            }
        }
        match self.request_count(v, ty, rep)? {
            (0, _) => Ok(()),
            (n, _) => Err(MissionError::Mismatch(format!(
                "after MISSION_CLEAR_ALL the vehicle still reports {n} items"
            ))),
        }
    }

    /// One parameter's value by name (PARAM_REQUEST_READ, resent until the
    /// PARAM_VALUE of that name).
    pub fn read_param(&mut self, v: &Vehicle, name: &str) -> Result<f32, MissionError> {
        let req = Message::ParamRequestRead {
            target_system: v.sysid,
            target_component: v.compid,
            param_id: name.to_string(),
            param_index: -1,
        };
        self.send(&req)?;
        let mut tries = 0;
        let mut deadline = self.now() + self.opt.item_timeout;
        loop {
            let msgs = self.poll(Some(v), deadline)?;
            if msgs.is_empty() {
                tries += 1;
                if tries > self.opt.retries {
                    return Err(self.timeout_err(v, format!("reading the parameter {name}")));
                }
                self.send(&req)?;
                deadline = self.now() + self.opt.item_timeout;
                continue;
            }
            for m in msgs {
                if let Message::ParamValue {
                    param_id, value, ..
                } = m
                {
                    if param_id == name {
                        return Ok(value);
                    }
                }
            }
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
        self.send(&list)?;
        let mut tries = 0;
        let mut deadline = self.now() + self.opt.item_timeout;
        let mut last_nack: Option<u8> = None;
        let count = 'count: loop {
            let msgs = self.poll(Some(v), deadline)?;
            if msgs.is_empty() {
                tries += 1;
                if tries > self.opt.retries {
                    return Err(self.timeout_err(
                        v,
                        "read-back: waiting for MISSION_COUNT after MISSION_REQUEST_LIST".into(),
                    ));
                }
                self.send(&list)?;
                rep.resent += 1;
                deadline = self.now() + self.opt.item_timeout;
                continue;
            }
            for m in msgs {
                match m {
                    Message::MissionCount {
                        target_system,
                        count,
                        mission_type: mt,
                        ..
                    } if mt == ty && self.for_us(target_system) => break 'count count as usize,
                    Message::MissionAck {
                        target_system,
                        result,
                        mission_type: mt,
                        ..
                    } if mt == ty && self.for_us(target_system) => {
                        if let Some(r) = self.readback_ack(ty, result, "read-back".into())? {
                            last_nack = Some(r);
                        }
                    }
                    _ => {}
                }
            }
        };
        Ok((count, last_nack))
    }
}

/// The most item requests one upload attempt answers: every item asked
/// `retries + 2` times (a lossy link's re-requests, and one more), plus slack.
pub fn request_budget(n: usize, retries: u32) -> usize {
    (retries as usize + 2) * n + 10
}

/// How one upload attempt ended, short of an error.
enum Attempt {
    Done,
    Restart(String),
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
