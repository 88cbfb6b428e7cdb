//! The ground station's side of the link, and one request/answer exchange.
//!
//! [`Gcs`] frames and sends messages, keeps the heartbeat going, and polls
//! the link for the vehicle's answers, every timeout on the link's own clock
//! ([`Link::now`]). `Gcs::exchange` is the request/answer step that the
//! read-back's MISSION_REQUEST_LIST and items, MISSION_CLEAR_ALL and
//! PARAM_REQUEST_READ share: send, poll until an answer or the per-try
//! timeout, resend, give up. The upload itself is driven by the vehicle's
//! requests and keeps its own loop ([`super::upload`]).

use std::time::{Duration, Instant};

use super::frame::{encode_v2, Message};
use super::transport::Link;
use super::upload::{UploadOptions, Vehicle};
use crate::mission::MissionError;

/// MAV_TYPE_GCS: what this ground station's heartbeat says it is.
const MAV_TYPE_GCS: u8 = 6;
/// MAV_AUTOPILOT_INVALID: a component that is not a flight controller.
const MAV_AUTOPILOT_INVALID: u8 = 8;

/// A ground station on a link.
pub struct Gcs<'l> {
    link: &'l mut dyn Link,
    pub(super) opt: UploadOptions,
    seq: u8,
    last_heartbeat: Option<Instant>,
    pub link_name: String,
    /// The vehicle's STATUSTEXTs of severity WARNING or worse, as heard.
    pub(super) status_texts: Vec<String>,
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
    pub(super) fn now(&self) -> Instant {
        self.link.now()
    }

    pub(super) fn since(&self, t: Instant) -> Duration {
        self.now().saturating_duration_since(t)
    }

    pub(super) fn io(&self, e: std::io::Error) -> MissionError {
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
    pub(super) fn poll(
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

    pub(super) fn for_us(&self, target_system: u8) -> bool {
        target_system == self.opt.sysid || target_system == 0
    }

    pub(super) fn timeout_err(&self, v: &Vehicle, phase: String) -> MissionError {
        MissionError::Timeout {
            phase,
            sysid: v.sysid,
            tries: self.opt.retries + 1,
            timeout_ms: self.opt.item_timeout.as_millis() as u64,
        }
    }

    /// Whether the vehicle was heard (any frame from its system) within `window`.
    pub(super) fn heard_within(&self, window: Duration) -> bool {
        self.last_heard.is_some_and(|t| self.since(t) < window)
    }

    /// No request (upload) or item (read-back) for this long ends an attempt:
    /// a restart when the vehicle is still heard, an error when it is not.
    pub(super) fn stall_window(&self) -> Duration {
        self.opt.item_timeout * (self.opt.retries + 1)
    }

    /// One exchange: `ask` goes out, and the vehicle's messages go to
    /// `answer` until it takes one (`Ok(Some(..))`; an `Err` ends the
    /// exchange with it). When a try's [`UploadOptions::item_timeout`] passes
    /// on the link's clock with nothing from the vehicle, `ask` is sent again
    /// (counted in `resent`) until `patience` runs out: then `Ok(None)`, and
    /// the caller says what silence means (see [`Gcs::ask`]). Messages that
    /// `answer` passes over do not restart a try's timeout.
    pub(super) fn exchange<T>(
        &mut self,
        v: &Vehicle,
        ask: &Message,
        patience: Patience,
        resent: &mut u32,
        mut answer: impl FnMut(&Self, Message) -> Result<Option<T>, MissionError>,
    ) -> Result<Option<T>, MissionError> {
        self.send(ask)?;
        let asked = self.now();
        let mut deadline = asked + self.opt.item_timeout;
        let mut tries = 0u32;
        loop {
            let msgs = self.poll(Some(v), deadline)?;
            if msgs.is_empty() {
                tries += 1;
                let spent = match patience {
                    Patience::Retries(n) => tries > n,
                    Patience::Window(w) => self.since(asked) >= w,
                };
                if spent {
                    return Ok(None);
                }
                self.send(ask)?;
                *resent += 1;
                deadline = self.now() + self.opt.item_timeout;
                continue;
            }
            for m in msgs {
                if let Some(t) = answer(self, m)? {
                    return Ok(Some(t));
                }
            }
        }
    }

    /// [`Gcs::exchange`] with the options' retries; silence is a
    /// [`MissionError::Timeout`] that names what was asked (`what`).
    pub(super) fn ask<T>(
        &mut self,
        v: &Vehicle,
        ask: &Message,
        what: &str,
        resent: &mut u32,
        answer: impl FnMut(&Self, Message) -> Result<Option<T>, MissionError>,
    ) -> Result<T, MissionError> {
        let patience = Patience::Retries(self.opt.retries);
        match self.exchange(v, ask, patience, resent, answer)? {
            Some(t) => Ok(t),
            None => Err(self.timeout_err(v, what.to_string())),
        }
    }
}

/// When an exchange stops resending.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Patience {
    /// After this many resends: `n + 1` tries of one item timeout each.
    Retries(u32),
    /// At the first silent try that ends this long after the first send.
    Window(Duration),
}
