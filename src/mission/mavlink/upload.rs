//! The ground-station side of the MAVLink mission protocol: find the
//! vehicle, upload (MISSION_COUNT → MISSION_REQUEST[_INT] → MISSION_ITEM_INT
//! … → MISSION_ACK), then read the mission back and compare item by item
//! ([`super::read_back`]); the link, its clock and the request/answer
//! exchange are [`super::exchange`].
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

use super::frame::{ItemInt, Message};
use crate::mission::items::MissionItem;
use crate::mission::MissionError;

pub use super::exchange::Gcs;
pub use super::read_back::{compare, compare_exact};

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

pub(super) fn result_hint(code: u8, ty: u8) -> String {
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
/// Whole-upload (and whole read-back) restarts when the vehicle's side of
/// the transfer gives up but the vehicle is still heard.
pub const MAX_RESTARTS: u32 = 4;
pub(super) const MAV_MISSION_ACCEPTED: u8 = 0;
pub(super) const MAV_MISSION_ERROR: u8 = 1;
pub(super) const MAV_MISSION_INVALID_SEQUENCE: u8 = 13;
pub(super) const MAV_MISSION_OPERATION_CANCELLED: u8 = 15;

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

impl Gcs<'_> {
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

    /// Uploads `items` (seq 0..n) and reads them back; any difference is an error.
    ///
    /// `progress` hears each phase's items done out of all. The report says
    /// how long each phase took, what was resent or restarted, and the
    /// notes (ArduPilot's documented normalisation, a lost final ACK).
    ///
    /// # Examples
    ///
    /// A mission built from a plan, sent to the vehicle that answers on a UDP
    /// port (here it needs one, so it is not run):
    ///
    /// ```no_run
    /// use terracover::mission::mavlink::transport::{self, Endpoint};
    /// use terracover::mission::mavlink::upload::{Gcs, UploadOptions};
    /// # fn mission_items() -> Vec<terracover::mission::MissionItem> { Vec::new() }
    ///
    /// let spec = "udpin:0.0.0.0:14550";
    /// let mut link = transport::open(&Endpoint::parse(spec)?)?;
    /// let mut gcs = Gcs::new(link.as_mut(), spec, UploadOptions::default());
    /// let vehicle = gcs.find_vehicle()?;
    /// let items = mission_items(); // a part's items, as `mission::build` makes them
    /// let report = gcs.upload(&vehicle, &items, &mut |phase, done, of| {
    ///     eprintln!("{phase:?} {done}/{of}");
    /// })?;
    /// println!("{} items verified, {} resent", report.items, report.resent);
    /// # Ok::<(), terracover::mission::MissionError>(())
    /// ```
    ///
    /// # Errors
    ///
    /// - [`MissionError::Protocol`] for an empty item list, one over 65 535
    ///   items, or items not numbered 0..n; and for a vehicle asking for an
    ///   item the mission does not have.
    /// - [`MissionError::Timeout`] when the vehicle stops answering (no
    ///   answer to `retries + 1` tries of `item_timeout` each).
    /// - [`MissionError::Nack`] when the vehicle refuses the mission
    ///   (MISSION_ACK with a MAV_MISSION_RESULT such as NO_SPACE).
    /// - [`MissionError::GaveUp`] after [`MAX_RESTARTS`] restarts.
    /// - [`MissionError::Mismatch`] when the read-back differs from what was
    ///   sent (see [`compare`]).
    /// - [`MissionError::Io`] when the link fails.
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
