//! The upload and read-back against a simulated vehicle on an in-memory link
//! that misbehaves on purpose: requests out of order, repeated and past the
//! count; every MAV_MISSION_RESULT as a NACK; a reboot mid-upload; answers from
//! another system or component; endless requests; a read-back claiming 65 535
//! items; silence. The rule checked everywhere: the upload either verifies
//! (and then the vehicle holds exactly what was sent) or fails with the
//! vehicle's reason, within the time bound of docs/reliability.md.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use terracover::mission::items::MissionItem;
use terracover::mission::mavlink::frame::{encode_v2, Frame, ItemInt, Message, Parser};
use terracover::mission::mavlink::transport::Link;
use terracover::mission::mavlink::upload::{
    request_budget, Gcs, UploadOptions, UploadReport, Vehicle, MAX_RESTARTS,
};
use terracover::mission::MissionError;

const SYS: u8 = 1;
const COMP: u8 = 1;
const PX4: u8 = 12;

/// How the simulated vehicle misbehaves.
#[derive(Clone, Debug)]
enum Hostile {
    None,
    /// Requests in this order of seqs (which may repeat, skip back, or go past the count).
    Order(Vec<u16>),
    /// Answers the request for this item with MISSION_ACK `code` and then stops asking.
    NackAt {
        seq: u16,
        code: u8,
    },
    /// Reboots (forgets everything, silent for `off`) on receiving item `seq`.
    Reboot {
        seq: u16,
        off: Duration,
    },
    /// Requests item 0 again after every item, for ever.
    Endless,
    /// Answers MISSION_REQUEST_LIST with this count.
    ClaimCount(u16),
    /// Stores item `seq` with its altitude 1 m off.
    Corrupt {
        seq: u16,
    },
    /// Heartbeats only: never answers a mission message.
    Mute,
}

/// Frames from others on the link.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Impostor {
    None,
    /// Another system (2, 1) answering every mission message wrongly.
    OtherSystem,
    /// Another component of the vehicle's own system (1, 99).
    OtherComponent,
}

struct Receiving {
    count: u16,
    got: Vec<Option<ItemInt>>,
    /// Index into the request order.
    k: usize,
    order: Vec<u16>,
}

struct SimVehicle {
    hostile: Hostile,
    impostor: Impostor,
    from_gcs: Parser,
    to_gcs: Parser,
    out: VecDeque<(u8, u8, Message)>,
    seq: u8,
    last_hb: Option<Instant>,
    /// Off the air until then (a reboot).
    off_until: Option<Instant>,
    rebooted: bool,
    rx: Option<Receiving>,
    /// The mission the vehicle holds.
    stored: Vec<ItemInt>,
    /// Random drops and duplicates: (state, drop ‰, duplicate ‰).
    loss: Option<(u64, u32, u32)>,
    requests_sent: usize,
}

impl SimVehicle {
    fn new(hostile: Hostile) -> SimVehicle {
        SimVehicle {
            hostile,
            impostor: Impostor::None,
            from_gcs: Parser::new(),
            to_gcs: Parser::new(),
            out: VecDeque::new(),
            seq: 0,
            last_hb: None,
            off_until: None,
            rebooted: false,
            rx: None,
            stored: Vec::new(),
            loss: None,
            requests_sent: 0,
        }
    }

    fn rand(&mut self) -> u32 {
        let (s, ..) = self.loss.as_mut().expect("loss set");
        *s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*s >> 33) % 1000) as u32
    }

    fn off(&self) -> bool {
        self.off_until.is_some_and(|t| Instant::now() < t)
    }

    fn say(&mut self, m: Message) {
        self.out.push_back((SYS, COMP, m));
    }

    fn request(&mut self, seq: u16) {
        self.requests_sent += 1;
        self.say(Message::MissionRequestInt {
            target_system: 255,
            target_component: 190,
            seq,
            mission_type: 0,
        });
    }

    fn ack(&mut self, result: u8) {
        self.say(Message::MissionAck {
            target_system: 255,
            target_component: 190,
            result,
            mission_type: 0,
        });
    }

    fn ask_next(&mut self) {
        let Some(rx) = &self.rx else { return };
        if let Hostile::Endless = self.hostile {
            self.request(0);
            return;
        }
        if rx.k < rx.order.len() {
            let seq = rx.order[rx.k];
            if let Hostile::NackAt { seq: at, code } = self.hostile {
                if seq == at {
                    self.rx = None;
                    self.ack(code);
                    return;
                }
            }
            self.request(seq);
        } else if rx.got.iter().all(Option::is_some) {
            let rx = self.rx.take().expect("receiving");
            self.stored = rx.got.into_iter().map(|i| i.expect("all got")).collect();
            self.ack(0);
        } else {
            // The order is done but items are missing: ask for the first.
            let first = rx
                .got
                .iter()
                .position(Option::is_none)
                .expect("one missing");
            self.request(first as u16);
        }
    }

    fn impostor_answer(&mut self, m: &Message) {
        let (sys, comp) = match self.impostor {
            Impostor::None => return,
            Impostor::OtherSystem => (2, 1),
            Impostor::OtherComponent => (SYS, 99),
        };
        let bogus = match m {
            Message::MissionCount { .. } => Message::MissionAck {
                target_system: 255,
                target_component: 190,
                result: 0,
                mission_type: 0,
            },
            Message::MissionRequestList { .. } => Message::MissionCount {
                target_system: 255,
                target_component: 190,
                count: 1,
                mission_type: 0,
            },
            Message::MissionRequestInt { seq, .. } => Message::MissionItemInt(ItemInt {
                target_system: 255,
                target_component: 190,
                seq: *seq,
                frame: 3,
                command: 16,
                current: 0,
                autocontinue: 1,
                params: [0.0; 4],
                x: 0,
                y: 0,
                z: -500.0,
                mission_type: 0,
            }),
            Message::MissionItemInt(_) => Message::MissionRequestInt {
                target_system: 255,
                target_component: 190,
                seq: 60_000,
                mission_type: 0,
            },
            _ => return,
        };
        self.out.push_back((sys, comp, bogus));
    }

    fn handle(&mut self, m: Message) {
        self.impostor_answer(&m);
        if matches!(self.hostile, Hostile::Mute) {
            return;
        }
        match m {
            Message::MissionCount { count, .. } => {
                let order = match &self.hostile {
                    Hostile::Order(o) => o.clone(),
                    _ => (0..count).collect(),
                };
                self.rx = Some(Receiving {
                    count,
                    got: vec![None; count as usize],
                    k: 0,
                    order,
                });
                self.ask_next();
            }
            Message::MissionItemInt(it) => {
                if let Hostile::Reboot { seq, off } = self.hostile {
                    if it.seq == seq && !self.rebooted {
                        self.rebooted = true;
                        self.rx = None;
                        self.stored.clear();
                        self.out.clear();
                        self.seq = 0;
                        self.off_until = Some(Instant::now() + off);
                        return;
                    }
                }
                let Some(rx) = &mut self.rx else {
                    // No transfer open: ArduPilot answers a late item with ERROR.
                    self.ack(1);
                    return;
                };
                if it.seq >= rx.count {
                    return;
                }
                let mut it = it;
                if let Hostile::Corrupt { seq } = self.hostile {
                    if it.seq == seq {
                        it.z += 1.0;
                    }
                }
                rx.got[it.seq as usize] = Some(it);
                // Advance only on the item asked for; a pushed one is kept.
                if rx.order.get(rx.k) == Some(&it.seq) {
                    rx.k += 1;
                    self.ask_next();
                } else if matches!(self.hostile, Hostile::Endless) {
                    self.ask_next();
                }
            }
            Message::MissionRequestList { .. } => {
                let count = match self.hostile {
                    Hostile::ClaimCount(c) => c,
                    _ => self.stored.len() as u16,
                };
                self.say(Message::MissionCount {
                    target_system: 255,
                    target_component: 190,
                    count,
                    mission_type: 0,
                });
            }
            Message::MissionRequestInt { seq, .. } => {
                if let Some(it) = self.stored.get(seq as usize).copied() {
                    self.say(Message::MissionItemInt(ItemInt {
                        target_system: 255,
                        target_component: 190,
                        ..it
                    }));
                }
            }
            _ => {}
        }
    }
}

impl Link for SimVehicle {
    fn send(&mut self, bytes: &[u8]) -> std::io::Result<()> {
        if self.loss.is_some() && self.rand() < self.loss.unwrap().1 {
            return Ok(());
        }
        self.from_gcs.push(bytes);
        while let Some(f) = self.from_gcs.next_frame() {
            if !self.off() {
                self.handle(f.msg);
            }
        }
        Ok(())
    }

    fn recv(&mut self, timeout: Duration) -> std::io::Result<Vec<Frame>> {
        if self.off() {
            std::thread::sleep(timeout.min(Duration::from_millis(2)));
            return Ok(Vec::new());
        }
        if self
            .last_hb
            .is_none_or(|t| t.elapsed() >= Duration::from_millis(20))
        {
            self.last_hb = Some(Instant::now());
            self.out.push_front((
                SYS,
                COMP,
                Message::Heartbeat {
                    custom_mode: 0,
                    mav_type: 2,
                    autopilot: PX4,
                    base_mode: 0,
                    system_status: 4,
                    mavlink_version: 3,
                },
            ));
        }
        if self.out.is_empty() {
            std::thread::sleep(timeout.min(Duration::from_millis(2)));
            return Ok(Vec::new());
        }
        while let Some((sys, comp, m)) = self.out.pop_front() {
            let mut copies = 1;
            if let Some((_, drop, dup)) = self.loss {
                let r = self.rand();
                if r < drop {
                    copies = 0;
                } else if self.rand() < dup {
                    copies = 2;
                }
            }
            for _ in 0..copies {
                self.seq = self.seq.wrapping_add(1);
                self.to_gcs.push(&encode_v2(self.seq, sys, comp, &m));
            }
        }
        let mut frames = Vec::new();
        while let Some(f) = self.to_gcs.next_frame() {
            frames.push(f);
        }
        Ok(frames)
    }
}

fn opts() -> UploadOptions {
    UploadOptions {
        item_timeout: Duration::from_millis(20),
        retries: 2,
        heartbeat_timeout: Duration::from_millis(300),
        ..UploadOptions::default()
    }
}

/// The stated bound on one upload with read-back (docs/reliability.md):
/// each of at most MAX_RESTARTS + 1 upload attempts answers at most
/// `request_budget` requests, each within an item timeout, and waits at most a
/// stall window (plus the MISSION_COUNT retries) for the vehicle; each read-back
/// attempt waits at most the count retries plus a stall window per item.
fn bound(n: usize, o: &UploadOptions) -> Duration {
    let t = o.item_timeout;
    let tries = o.retries + 1;
    let stall = t * tries;
    let attempts = MAX_RESTARTS + 1;
    let upload = (t * request_budget(n, o.retries) as u32 + stall + t * tries) * attempts;
    let readback = (t * tries + stall * n as u32) * attempts;
    // Slack for the scheduler of a loaded CI machine.
    (upload + readback) * 2 + Duration::from_secs(1)
}

fn mission(n: u16) -> Vec<MissionItem> {
    (0..n)
        .map(|seq| MissionItem {
            seq,
            frame: 3,
            command: 16,
            current: 0,
            autocontinue: 1,
            params: [0.0, 0.0, 0.0, f32::NAN],
            x: 343_733_000 + seq as i32 * 1000,
            y: -1_182_766_000,
            z: 60.0 + seq as f32,
        })
        .collect()
}

fn same(sent: &[MissionItem], held: &[ItemInt]) -> bool {
    sent.len() == held.len()
        && sent.iter().zip(held).all(|(a, b)| {
            a.seq == b.seq
                && a.command == b.command
                && a.frame == b.frame
                && a.x == b.x
                && a.y == b.y
                && a.z == b.z
        })
}

/// Runs one upload of `n` items; checks the time bound and that success means
/// the vehicle holds the mission.
fn run(mut v: SimVehicle, n: u16) -> (Result<UploadReport, MissionError>, SimVehicle) {
    let items = mission(n);
    let o = opts();
    let t0 = Instant::now();
    let res = {
        let mut gcs = Gcs::new(&mut v, "sim", o.clone());
        match gcs.find_vehicle() {
            Ok(found) => {
                assert_eq!((found.sysid, found.compid), (SYS, COMP));
                gcs.upload(&found, &items, &mut |_, _, _| {})
            }
            Err(e) => Err(e),
        }
    };
    let took = t0.elapsed();
    assert!(
        took <= bound(n as usize, &o),
        "took {took:?}, over the bound {:?} ({res:?})",
        bound(n as usize, &o)
    );
    if res.is_ok() {
        assert!(
            same(&items, &v.stored),
            "upload reported success but the vehicle holds {:?}",
            v.stored
        );
    }
    (res, v)
}

#[test]
fn honest_vehicle_verifies() {
    let (res, _) = run(SimVehicle::new(Hostile::None), 12);
    let rep = res.expect("an honest vehicle takes the mission");
    assert_eq!(rep.items, 12);
    assert_eq!(rep.upload_restarts, 0);
}

#[test]
fn out_of_order_and_repeated_requests_verify() {
    // Pairs swapped, then every item asked twice, then a jump back to 0.
    let swapped: Vec<u16> = (0..10u16).map(|s| s ^ 1).collect();
    let twice: Vec<u16> = (0..10u16).flat_map(|s| [s, s]).collect();
    let back: Vec<u16> = (0..5u16).chain(0..10).collect();
    for order in [swapped, twice, back] {
        let (res, v) = run(SimVehicle::new(Hostile::Order(order.clone())), 10);
        res.unwrap_or_else(|e| panic!("order {order:?}: {e}"));
        assert!(v.requests_sent >= order.len());
    }
}

#[test]
fn request_past_the_count_fails_naming_it() {
    let (res, _) = run(SimVehicle::new(Hostile::Order(vec![0, 1, 7])), 5);
    let e = res
        .expect_err("a request past the count cannot verify")
        .to_string();
    assert!(e.contains("requested item 7 of a 5-item mission"), "{e}");
}

#[test]
fn every_mission_result_as_a_nack_fails_with_its_reason() {
    // 0..=15 are MAV_MISSION_RESULT; 200 is none of them.
    for code in (0u8..=15).chain([200]) {
        let (res, _) = run(SimVehicle::new(Hostile::NackAt { seq: 2, code }), 6);
        let e = res.expect_err("a NACK mid-upload cannot verify");
        match (code, &e) {
            // ACCEPTED too early, ERROR, INVALID_SEQUENCE, CANCELLED: the
            // vehicle's side ended; retried, then given up.
            (0 | 1 | 13 | 15, MissionError::GaveUp { attempts, .. }) => {
                assert_eq!(*attempts, MAX_RESTARTS + 1, "code {code}: {e}")
            }
            (_, MissionError::Nack { code: c, name, .. }) => {
                assert_eq!(*c, code);
                assert!(e.to_string().contains(name), "{e}");
                assert!(e.to_string().contains("after 2 of 6 items"), "{e}");
            }
            _ => panic!("code {code}: unexpected {e}"),
        }
    }
}

#[test]
fn vehicle_rebooting_mid_upload_gets_the_mission_again_or_fails_clearly() {
    let stall = opts().item_timeout * (opts().retries + 1);
    // Back within the stall window: heard again, so the upload starts over.
    let (res, v) = run(
        SimVehicle::new(Hostile::Reboot {
            seq: 4,
            off: stall * 2 / 3,
        }),
        8,
    );
    let rep = res.expect("after a short reboot the upload starts again and verifies");
    assert!(v.rebooted);
    assert!(rep.upload_restarts >= 1, "{rep:?}");
    // Off for longer: the link counts as lost, with the item it stopped at.
    let (res, v) = run(
        SimVehicle::new(Hostile::Reboot {
            seq: 4,
            off: stall * 3,
        }),
        8,
    );
    let e = res.expect_err("silent longer than the stall window");
    assert!(v.rebooted);
    assert!(
        matches!(e, MissionError::Timeout { .. }) && e.to_string().contains("after item 4 of 8"),
        "{e}"
    );
}

#[test]
fn answers_from_another_system_or_component_are_ignored() {
    for imp in [Impostor::OtherSystem, Impostor::OtherComponent] {
        let mut v = SimVehicle::new(Hostile::None);
        v.impostor = imp;
        let (res, _) = run(v, 6);
        res.unwrap_or_else(|e| panic!("{imp:?}: {e}"));
    }
}

#[test]
fn only_an_impostor_answering_never_succeeds() {
    for imp in [Impostor::OtherSystem, Impostor::OtherComponent] {
        let mut v = SimVehicle::new(Hostile::Mute);
        v.impostor = imp;
        let (res, v) = run(v, 4);
        let e = res.expect_err("the vehicle itself never answered");
        assert!(
            matches!(
                e,
                MissionError::Timeout { .. } | MissionError::GaveUp { .. }
            ),
            "{imp:?}: {e}"
        );
        assert!(v.stored.is_empty());
    }
}

#[test]
fn endless_requests_end_within_the_bound() {
    let (res, v) = run(SimVehicle::new(Hostile::Endless), 5);
    let e = res.expect_err("a vehicle asking for ever cannot verify");
    assert!(matches!(e, MissionError::GaveUp { .. }), "{e}");
    assert!(
        e.to_string().contains("requests for a 5-item mission"),
        "{e}"
    );
    let per_attempt = request_budget(5, opts().retries);
    assert!(v.requests_sent <= (per_attempt + 1) * (MAX_RESTARTS as usize + 1));
}

#[test]
fn read_back_claiming_65535_items_is_refused_at_once() {
    let t0 = Instant::now();
    let (res, _) = run(SimVehicle::new(Hostile::ClaimCount(u16::MAX)), 5);
    let e = res.expect_err("the read-back count differs").to_string();
    assert!(e.contains("sent 5 items, the vehicle reports 65535"), "{e}");
    // Not downloaded item by item: well under one stall window per item.
    assert!(t0.elapsed() < Duration::from_secs(2), "{:?}", t0.elapsed());
}

#[test]
fn corrupted_item_fails_the_read_back() {
    let (res, _) = run(SimVehicle::new(Hostile::Corrupt { seq: 3 }), 6);
    let e = res
        .expect_err("the vehicle holds a different item 3")
        .to_string();
    assert!(e.contains("item 3") && e.contains("z 63"), "{e}");
}

#[test]
fn mute_vehicle_times_out_and_absent_vehicle_is_not_found() {
    let (res, _) = run(SimVehicle::new(Hostile::Mute), 4);
    let e = res.expect_err("no answer");
    assert!(matches!(e, MissionError::Timeout { .. }), "{e}");
    assert!(e.to_string().contains("MISSION_COUNT(4)"), "{e}");

    // No heartbeat at all: off the air for longer than the heartbeat timeout.
    let mut v = SimVehicle::new(Hostile::None);
    v.off_until = Some(Instant::now() + Duration::from_secs(5));
    let t0 = Instant::now();
    let e = Gcs::new(&mut v, "sim", opts())
        .find_vehicle()
        .expect_err("nothing on the link");
    assert!(matches!(e, MissionError::NoVehicle { .. }), "{e}");
    assert!(t0.elapsed() < opts().heartbeat_timeout + Duration::from_millis(500));
}

#[test]
fn lossy_duplicating_link_verifies_or_fails_never_lies() {
    let (mut ok, mut failed) = (0, 0);
    for seed in 0..24u64 {
        let mut v = SimVehicle::new(Hostile::None);
        // 15 % of frames lost each way, 10 % duplicated.
        v.loss = Some((seed * 7919 + 1, 150, 100));
        if seed % 3 == 1 {
            v.impostor = Impostor::OtherComponent;
        }
        let (res, _) = run(v, 8);
        match res {
            Ok(_) => ok += 1,
            Err(e) => {
                failed += 1;
                assert!(
                    matches!(
                        e,
                        MissionError::Timeout { .. } | MissionError::GaveUp { .. }
                    ),
                    "seed {seed}: {e}"
                );
            }
        }
    }
    eprintln!("lossy link: {ok} verified, {failed} failed");
    // The protocol's retries repair most of this loss.
    assert!(ok >= 12, "{ok} verified, {failed} failed");
}

#[test]
fn vehicle_struct_is_what_find_vehicle_reports() {
    let mut v = SimVehicle::new(Hostile::None);
    let found = Gcs::new(&mut v, "sim", opts()).find_vehicle().unwrap();
    assert_eq!(
        found,
        Vehicle {
            sysid: SYS,
            compid: COMP,
            autopilot: PX4,
            mav_type: 2
        }
    );
}
