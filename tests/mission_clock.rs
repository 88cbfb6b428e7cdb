//! The ground station's timeouts run on the link's clock (`Link::now`): an
//! in-memory link keeping virtual time sees the production timings (1.5 s
//! item timeout, 5 retries, 10 s heartbeat wait, a heartbeat a second) to the
//! millisecond, in virtual time. This is what lets the mission_upload fuzz
//! target run its timeout paths without waiting; real links keep the wall
//! clock (the default `now`), which tests/mission_upload.rs exercises.

use std::time::{Duration, Instant};

use terracover::mission::items::MissionItem;
use terracover::mission::mavlink::frame::{encode_v2, Frame, Message, Parser};
use terracover::mission::mavlink::transport::Link;
use terracover::mission::mavlink::upload::{Gcs, UploadOptions};
use terracover::mission::MissionError;

/// A vehicle that heartbeats once a (virtual) second, or never, and answers
/// nothing. Time moves only in `recv`: to the next heartbeat when it falls
/// within the wait, else by the whole wait.
struct VirtualMute {
    start: Instant,
    t: Duration,
    heartbeats: bool,
    next_hb: Duration,
    from_gcs: Parser,
    /// What the ground station sent, with the virtual time.
    sent: Vec<(Duration, Message)>,
}

impl VirtualMute {
    fn new(heartbeats: bool) -> VirtualMute {
        VirtualMute {
            start: Instant::now(),
            t: Duration::ZERO,
            heartbeats,
            next_hb: Duration::from_millis(50),
            from_gcs: Parser::new(),
            sent: Vec::new(),
        }
    }

    fn sent_at(&self, want: impl Fn(&Message) -> bool) -> Vec<f64> {
        self.sent
            .iter()
            .filter(|(_, m)| want(m))
            .map(|(t, _)| t.as_secs_f64())
            .collect()
    }
}

impl Link for VirtualMute {
    fn send(&mut self, bytes: &[u8]) -> std::io::Result<()> {
        self.from_gcs.push(bytes);
        while let Some(f) = self.from_gcs.next_frame() {
            self.sent.push((self.t, f.msg));
        }
        Ok(())
    }

    fn recv(&mut self, timeout: Duration) -> std::io::Result<Vec<Frame>> {
        if self.heartbeats && self.next_hb <= self.t + timeout {
            self.t = self.t.max(self.next_hb);
            self.next_hb += Duration::from_secs(1);
            let hb = Message::Heartbeat {
                custom_mode: 0,
                mav_type: 2,
                autopilot: 3,
                base_mode: 0,
                system_status: 4,
                mavlink_version: 3,
            };
            let mut p = Parser::new();
            p.push(&encode_v2(0, 1, 1, &hb));
            return Ok(std::iter::from_fn(|| p.next_frame()).collect());
        }
        self.t += timeout;
        Ok(Vec::new())
    }

    fn now(&self) -> Instant {
        self.start + self.t
    }
}

fn near(a: f64, b: f64) -> bool {
    (a - b).abs() < 0.11
}

#[test]
fn no_heartbeat_gives_up_after_the_heartbeat_wait_in_link_time() {
    let mut link = VirtualMute::new(false);
    let opt = UploadOptions::default();
    let wait = opt.heartbeat_timeout.as_secs_f64();
    let r = Gcs::new(&mut link, "virtual", opt).find_vehicle();
    assert!(matches!(r, Err(MissionError::NoVehicle { .. })), "{r:?}");
    let t = link.t.as_secs_f64();
    assert!(
        t >= wait && t < wait + 0.11,
        "gave up at {t} s, not {wait} s"
    );
    // The ground station heartbeats once a second meanwhile, at 0 s to 10 s
    // (it speaks before each look, so a udpout vehicle can learn its address).
    let hb = link.sent_at(|m| matches!(m, Message::Heartbeat { .. }));
    assert_eq!(hb.len(), wait as usize + 1, "{hb:?}");
    for (k, t) in hb.iter().enumerate() {
        assert!(near(*t, k as f64), "heartbeat {k} at {t} s");
    }
}

#[test]
fn a_mute_vehicle_times_out_on_the_production_timings_in_link_time() {
    let mut link = VirtualMute::new(true);
    let opt = UploadOptions::default();
    let (timeout, tries) = (opt.item_timeout.as_secs_f64(), opt.retries + 1);
    let items: Vec<MissionItem> = (0..3)
        .map(|seq| MissionItem {
            seq,
            frame: 3,
            command: 16,
            current: 0,
            autocontinue: 1,
            params: [0.0; 4],
            x: 343_733_000,
            y: -1_182_766_000,
            z: 60.0,
        })
        .collect();
    let mut gcs = Gcs::new(&mut link, "virtual", opt);
    let v = gcs.find_vehicle().expect("the heartbeat");
    let t_found = 0.05;
    let r = gcs.upload(&v, &items, &mut |_, _, _| {});
    drop(gcs);
    match r {
        Err(MissionError::Timeout {
            tries: t,
            timeout_ms,
            ref phase,
            ..
        }) => {
            assert_eq!((t, timeout_ms), (tries, 1500), "{r:?}");
            assert!(phase.contains("request item 0"), "{phase}");
        }
        other => panic!("expected a timeout, got {other:?}"),
    }
    // MISSION_COUNT went out `tries` times, one item timeout apart, and the
    // upload ended one timeout after the last.
    let counts = link.sent_at(|m| matches!(m, Message::MissionCount { .. }));
    assert_eq!(counts.len(), tries as usize, "{counts:?}");
    for (k, t) in counts.iter().enumerate() {
        let want = t_found + k as f64 * timeout;
        assert!(near(*t, want), "MISSION_COUNT {k} at {t} s, not {want} s");
    }
    let end = link.t.as_secs_f64();
    let want = t_found + f64::from(tries) * timeout;
    assert!(near(end, want), "ended at {end} s, not {want} s");
    // And a heartbeat a second throughout.
    let hb = link.sent_at(|m| matches!(m, Message::Heartbeat { .. }));
    assert_eq!(hb.len(), end.ceil() as usize, "{hb:?}");
}
