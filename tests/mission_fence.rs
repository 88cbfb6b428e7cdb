//! The no-fly fence (issue 17) over MAVLink: a scripted ArduPilot-like
//! vehicle on an in-memory link that keeps a mission and a fence apart by
//! MAV_MISSION_TYPE, takes the fence after the mission, stores it the way
//! ArduPilot does (`MissionItemProtocol_Fence`), and misbehaves on request:
//! fences unsupported, a vehicle that ignores the mission_type field, a
//! corrupted vertex, a lossy link. And pymavlink, an independent parser,
//! decodes the fence frames we send.

mod peers;

use std::collections::{HashMap, VecDeque};
use std::time::{Duration, Instant};

use terracover::geo::crs::Crs;
use terracover::geo::zone::NoFlyZone;
use terracover::mission::fence::{self, Fence};
use terracover::mission::items::MissionItem;
use terracover::mission::mavlink::frame::{encode_v2, Frame, ItemInt, Message, Parser};
use terracover::mission::mavlink::geofence::{self, FenceParams};
use terracover::mission::mavlink::transport::Link;
use terracover::mission::mavlink::upload::{
    Gcs, UploadOptions, UploadReport, Vehicle, MISSION_TYPE_FENCE,
};
use terracover::mission::no_fly::FencePolygon;
use terracover::mission::MissionError;

const SYS: u8 = 1;
const COMP: u8 = 1;
const ARDUPILOT: u8 = 3;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Quirk {
    None,
    /// Answers a fence MISSION_COUNT with MISSION_ACK UNSUPPORTED (3).
    NoFences,
    /// Knows no mission_type (pre-fence firmware): every transfer is the
    /// mission, and every answer says mission_type 0.
    IgnoresMissionType,
    /// Stores fence vertex 2 with its latitude one unit off.
    CorruptVertex,
    /// Drops every 4th frame from the ground station.
    DropEvery4th,
}

struct Rx {
    ty: u8,
    count: u16,
    got: Vec<Option<ItemInt>>,
}

struct SimVehicle {
    quirk: Quirk,
    from_gcs: Parser,
    out: VecDeque<Message>,
    seq: u8,
    last_hb: Option<Instant>,
    rx: Option<Rx>,
    /// What the vehicle holds, by mission type (0 mission, 1 fence).
    stored: [Vec<ItemInt>; 2],
    params: HashMap<String, f32>,
    /// Every byte the ground station sent, and every byte sent to it.
    sent_by_gcs: Vec<u8>,
    sent_to_gcs: Vec<u8>,
    received: usize,
}

impl SimVehicle {
    fn new(quirk: Quirk) -> SimVehicle {
        SimVehicle {
            quirk,
            from_gcs: Parser::new(),
            out: VecDeque::new(),
            seq: 0,
            last_hb: None,
            rx: None,
            stored: [Vec::new(), Vec::new()],
            // ArduCopter's defaults (AC_Fence::var_info).
            params: [
                ("FENCE_ENABLE", 0.0),
                ("FENCE_TYPE", 7.0),
                ("FENCE_ACTION", 1.0),
            ]
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect(),
            sent_by_gcs: Vec::new(),
            sent_to_gcs: Vec::new(),
            received: 0,
        }
    }

    /// The mission type the vehicle puts in its answers.
    fn answer_ty(&self, ty: u8) -> u8 {
        if self.quirk == Quirk::IgnoresMissionType {
            0
        } else {
            ty
        }
    }

    fn ack(&mut self, result: u8, ty: u8) {
        let mission_type = self.answer_ty(ty);
        self.out.push_back(Message::MissionAck {
            target_system: 255,
            target_component: 190,
            result,
            mission_type,
        });
    }

    fn request(&mut self, seq: u16, ty: u8) {
        let mission_type = self.answer_ty(ty);
        self.out.push_back(Message::MissionRequestInt {
            target_system: 255,
            target_component: 190,
            seq,
            mission_type,
        });
    }

    fn handle(&mut self, m: Message) {
        let ty_of = |mt: u8, q: Quirk| {
            if q == Quirk::IgnoresMissionType {
                0
            } else {
                mt
            }
        };
        match m {
            Message::MissionCount {
                count,
                mission_type,
                ..
            } => {
                let ty = ty_of(mission_type, self.quirk);
                if ty == MISSION_TYPE_FENCE && self.quirk == Quirk::NoFences {
                    self.ack(3, ty);
                    return;
                }
                self.rx = Some(Rx {
                    ty,
                    count,
                    got: vec![None; count as usize],
                });
                self.request(0, ty);
            }
            Message::MissionItemInt(it) => {
                let ty = ty_of(it.mission_type, self.quirk);
                let Some(rx) = self.rx.as_mut().filter(|rx| rx.ty == ty) else {
                    self.ack(1, ty);
                    return;
                };
                if it.seq >= rx.count {
                    return;
                }
                let mut it = it;
                if ty == MISSION_TYPE_FENCE {
                    // What ArduPilot keeps of a fence vertex, and gives back
                    // (MissionItemProtocol_Fence::get_item_as_mission_item).
                    it = ItemInt {
                        frame: 0,
                        autocontinue: 0,
                        current: 0,
                        params: [it.params[0], 0.0, 0.0, 0.0],
                        z: 0.0,
                        ..it
                    };
                    if self.quirk == Quirk::CorruptVertex && it.seq == 2 {
                        it.x += 1;
                    }
                }
                rx.got[it.seq as usize] = Some(it);
                match rx.got.iter().position(Option::is_none) {
                    Some(next) => self.request(next as u16, ty),
                    None => {
                        let rx = self.rx.take().expect("receiving");
                        self.stored[ty as usize] = rx.got.into_iter().map(Option::unwrap).collect();
                        self.ack(0, ty);
                    }
                }
            }
            Message::MissionRequestList { mission_type, .. } => {
                let ty = ty_of(mission_type, self.quirk);
                let count = self.stored[ty as usize].len() as u16;
                let mission_type = self.answer_ty(ty);
                self.out.push_back(Message::MissionCount {
                    target_system: 255,
                    target_component: 190,
                    count,
                    mission_type,
                });
            }
            Message::MissionRequestInt {
                seq, mission_type, ..
            } => {
                let ty = ty_of(mission_type, self.quirk);
                if let Some(it) = self.stored[ty as usize].get(seq as usize).copied() {
                    let mission_type = self.answer_ty(ty);
                    self.out.push_back(Message::MissionItemInt(ItemInt {
                        target_system: 255,
                        target_component: 190,
                        mission_type,
                        ..it
                    }));
                }
            }
            Message::MissionClearAll { mission_type, .. } => {
                let ty = ty_of(mission_type, self.quirk);
                self.stored[ty as usize].clear();
                self.ack(0, ty);
            }
            Message::ParamRequestRead { param_id, .. } => {
                if let Some(&value) = self.params.get(&param_id) {
                    self.out.push_back(Message::ParamValue {
                        param_id,
                        value,
                        param_type: 9,
                        param_count: 3,
                        param_index: 0,
                    });
                }
            }
            _ => {}
        }
    }
}

impl Link for SimVehicle {
    fn send(&mut self, bytes: &[u8]) -> std::io::Result<()> {
        self.sent_by_gcs.extend_from_slice(bytes);
        self.from_gcs.push(bytes);
        while let Some(f) = self.from_gcs.next_frame() {
            self.received += 1;
            if self.quirk == Quirk::DropEvery4th && self.received.is_multiple_of(4) {
                continue;
            }
            self.handle(f.msg);
        }
        Ok(())
    }

    fn recv(&mut self, timeout: Duration) -> std::io::Result<Vec<Frame>> {
        if self
            .last_hb
            .is_none_or(|t| t.elapsed() >= Duration::from_millis(20))
        {
            self.last_hb = Some(Instant::now());
            self.out.push_front(Message::Heartbeat {
                custom_mode: 0,
                mav_type: 2,
                autopilot: ARDUPILOT,
                base_mode: 0,
                system_status: 4,
                mavlink_version: 3,
            });
        }
        if self.out.is_empty() {
            std::thread::sleep(timeout.min(Duration::from_millis(2)));
            return Ok(Vec::new());
        }
        let mut p = Parser::new();
        while let Some(m) = self.out.pop_front() {
            self.seq = self.seq.wrapping_add(1);
            let f = encode_v2(self.seq, SYS, COMP, &m);
            self.sent_to_gcs.extend_from_slice(&f);
            p.push(&f);
        }
        Ok(std::iter::from_fn(|| p.next_frame()).collect())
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

/// A small mission (ArduPilot keeps these items unchanged but for item 0,
/// its home).
fn mission() -> Vec<MissionItem> {
    (0..6u16)
        .map(|seq| MissionItem {
            seq,
            frame: 3,
            command: 16,
            current: 0,
            autocontinue: 1,
            params: [0.0; 4],
            x: 343_733_000 + seq as i32 * 1000,
            y: -1_182_766_000,
            z: 60.0,
        })
        .collect()
}

/// Two zones in UTM 11N, near (34.37°N, −118.28°E): a square and a pentagon.
fn zones() -> Vec<NoFlyZone> {
    let (x, y) = (382_000.0, 3_804_000.0);
    vec![
        NoFlyZone {
            name: "lake".into(),
            ring: vec![[x, y], [x + 80.0, y], [x + 80.0, y + 60.0], [x, y + 60.0]],
            band: None,
        },
        NoFlyZone {
            name: "mast".into(),
            ring: vec![
                [x + 200.0, y],
                [x + 240.0, y + 10.0],
                [x + 250.0, y + 50.0],
                [x + 220.0, y + 70.0],
                [x + 195.0, y + 40.0],
            ],
            band: None,
        },
    ]
}

fn the_fence() -> Fence {
    let crs = Crs::Epsg(32611);
    let polys: Vec<FencePolygon> = zones()
        .into_iter()
        .map(|z| FencePolygon {
            latlon: z
                .ring
                .iter()
                .map(|p| {
                    let [lon, lat] = terracover::geo::crs::to_lonlat(&crs, p[0], p[1]).unwrap();
                    [lat, lon]
                })
                .collect(),
            name: z.name,
            band: z.band,
        })
        .collect();
    fence::build(&polys).expect("the zones make a fence")
}

/// Finds the vehicle, uploads the mission (must verify), then the fence.
fn mission_then_fence(v: &mut SimVehicle) -> (Vehicle, Result<UploadReport, MissionError>, Fence) {
    let f = the_fence();
    let mut gcs = Gcs::new(v, "sim", opts());
    let found = gcs.find_vehicle().expect("vehicle");
    gcs.upload(&found, &mission(), &mut |_, _, _| {})
        .expect("the mission verifies");
    let res = geofence::upload(&mut gcs, &found, &f, &mut |_, _, _| {});
    (found, res, f)
}

fn same(sent: &[MissionItem], held: &[ItemInt]) -> bool {
    sent.len() == held.len()
        && sent.iter().zip(held).all(|(a, b)| {
            (a.seq, a.command, a.frame, a.x, a.y, a.params[0])
                == (b.seq, b.command, b.frame, b.x, b.y, b.params[0])
        })
}

#[test]
fn fence_goes_up_after_the_mission_and_both_read_back() {
    let mut v = SimVehicle::new(Quirk::None);
    let (found, res, f) = mission_then_fence(&mut v);
    let rep = res.expect("an honest vehicle takes the fence");
    assert_eq!(rep.items, 9);
    assert_eq!(f.items.len(), 4 + 5);
    assert!(
        same(&f.items, &v.stored[1]),
        "fence held: {:?}",
        v.stored[1]
    );
    assert!(same(&mission(), &v.stored[0]), "the mission is untouched");
    assert!(v.stored[1].iter().all(|i| i.command == 5002));
    // Our own client reads both lists back, by type, and counts them.
    let mut gcs = Gcs::new(&mut v, "sim", opts());
    let mut r = UploadReport::default();
    let back = gcs
        .read_back_typed(&found, MISSION_TYPE_FENCE, &mut |_, _, _| {}, &mut r)
        .unwrap();
    assert_eq!(back, f.items);
    assert_eq!(
        gcs.read_back(&found, &mut |_, _, _| {}, &mut r)
            .unwrap()
            .len(),
        6
    );
    assert_eq!(
        gcs.count_typed(&found, MISSION_TYPE_FENCE, &mut r).unwrap(),
        9
    );
    // ArduCopter's defaults store the fence without enforcing it.
    let p = FenceParams::read(&mut gcs, &found).unwrap();
    assert_eq!((p.enable, p.fence_type), (0.0, 7.0));
    assert!(!p.enforced());
    assert!(p.warnings()[0].contains("FENCE_ENABLE is 0"));
}

#[test]
fn a_vehicle_without_fences_is_a_clear_error_and_keeps_the_mission() {
    let mut v = SimVehicle::new(Quirk::NoFences);
    let (_, res, _) = mission_then_fence(&mut v);
    let e = res.expect_err("the vehicle refused the fence");
    let s = e.to_string();
    assert!(
        matches!(&e, MissionError::Fence(b) if matches!(**b, MissionError::Nack { code: 3, .. })),
        "{e:?}"
    );
    assert!(s.contains("MAV_MISSION_UNSUPPORTED"), "{s}");
    assert!(s.contains("does not take fences"), "{s}");
    assert!(s.contains("mission, which is on the vehicle"), "{s}");
    assert!(s.contains("keeps the fence it had before"), "{s}");
    assert!(!e.is_input(), "a vehicle's refusal is exit 1");
    assert!(v.stored[1].is_empty());
    assert!(same(&mission(), &v.stored[0]));
}

#[test]
fn a_vehicle_ignoring_mission_type_never_takes_the_fence_for_its_mission() {
    let mut v = SimVehicle::new(Quirk::IgnoresMissionType);
    let (_, res, _) = mission_then_fence(&mut v);
    let e = res.expect_err("answers of mission type 0 are not the fence's");
    assert!(
        matches!(&e, MissionError::Fence(b) if matches!(**b, MissionError::Timeout { .. } | MissionError::GaveUp { .. })),
        "{e:?}"
    );
    // Its transfer of "mission" items never completed: the mission stands.
    assert!(same(&mission(), &v.stored[0]), "{:?}", v.stored[0]);
}

#[test]
fn a_corrupted_vertex_fails_the_fence_read_back() {
    let mut v = SimVehicle::new(Quirk::CorruptVertex);
    let (_, res, _) = mission_then_fence(&mut v);
    let e = res.expect_err("vertex 2 differs").to_string();
    assert!(
        e.contains("read-back differs") && e.contains("item 2: x,y"),
        "{e}"
    );
}

#[test]
fn a_lossy_link_still_verifies_the_fence() {
    let mut v = SimVehicle::new(Quirk::DropEvery4th);
    let f = the_fence();
    let mut gcs = Gcs::new(&mut v, "sim", opts());
    let found = gcs.find_vehicle().unwrap();
    let rep = geofence::upload(&mut gcs, &found, &f, &mut |_, _, _| {})
        .expect("retries repair a 25 % loss");
    assert!(rep.resent > 0, "{rep:?}");
    assert!(same(&f.items, &v.stored[1]));
}

#[test]
fn clearing_removes_the_fence_and_leaves_the_mission() {
    let mut v = SimVehicle::new(Quirk::None);
    let (found, res, _) = mission_then_fence(&mut v);
    res.unwrap();
    let mut gcs = Gcs::new(&mut v, "sim", opts());
    let mut r = UploadReport::default();
    gcs.clear_typed(&found, MISSION_TYPE_FENCE, &mut r).unwrap();
    assert_eq!(
        gcs.count_typed(&found, MISSION_TYPE_FENCE, &mut r).unwrap(),
        0
    );
    drop(gcs);
    assert!(v.stored[1].is_empty());
    assert!(same(&mission(), &v.stored[0]));
}

#[test]
fn pymavlink_decodes_our_fence_frames() {
    let Some(py) = peers::python() else { return };
    let mut v = SimVehicle::new(Quirk::None);
    let (found, res, f) = mission_then_fence(&mut v);
    res.unwrap();
    {
        let mut gcs = Gcs::new(&mut v, "sim", opts());
        FenceParams::read(&mut gcs, &found).unwrap();
        gcs.clear_typed(&found, MISSION_TYPE_FENCE, &mut UploadReport::default())
            .unwrap();
    }
    let dir = tempfile::tempdir().unwrap();
    let mut all = std::mem::take(&mut v.sent_by_gcs);
    all.extend_from_slice(&v.sent_to_gcs);
    let p = dir.path().join("fence.bin");
    std::fs::write(&p, &all).unwrap();
    let out = peers::run_json(
        &py,
        &peers::script("parse_frames.py"),
        &[p.to_str().unwrap()],
    );
    assert_eq!(out["errors"], 0, "pymavlink found bad frames");
    let msgs = out["messages"].as_array().unwrap();
    let of = |t: &str, ty: u64| -> Vec<&serde_json::Value> {
        msgs.iter()
            .filter(|m| m["mavpackettype"] == t && m["mission_type"].as_u64() == Some(ty))
            .collect()
    };
    let counts = of("MISSION_COUNT", 1);
    assert!(counts.iter().any(|m| m["count"] == 9), "{counts:?}");
    // Every fence vertex we sent, as pymavlink reads it.
    let items = of("MISSION_ITEM_INT", 1);
    for it in &f.items {
        let got = items
            .iter()
            .find(|m| m["seq"] == it.seq && m["target_system"] == SYS)
            .unwrap_or_else(|| panic!("vertex {} not decoded", it.seq));
        assert_eq!(got["command"], 5002);
        assert_eq!(got["frame"], 0);
        assert_eq!(got["x"], it.x);
        assert_eq!(got["y"], it.y);
        assert_eq!(got["param1"].as_f64().unwrap(), it.params[0] as f64);
    }
    assert!(!of("MISSION_REQUEST_LIST", 1).is_empty());
    assert!(!of("MISSION_REQUEST_INT", 1).is_empty());
    assert!(!of("MISSION_ACK", 1).is_empty());
    assert_eq!(of("MISSION_CLEAR_ALL", 1).len(), 1);
    // The mission's own transfer is type 0, and the parameter reads decode.
    assert!(of("MISSION_ITEM_INT", 0).len() >= 6);
    let names: Vec<&str> = msgs
        .iter()
        .filter(|m| m["mavpackettype"] == "PARAM_REQUEST_READ")
        .filter_map(|m| m["param_id"].as_str())
        .collect();
    assert_eq!(names, ["FENCE_ENABLE", "FENCE_TYPE", "FENCE_ACTION"]);
    let values: Vec<f64> = msgs
        .iter()
        .filter(|m| m["mavpackettype"] == "PARAM_VALUE")
        .filter_map(|m| m["param_value"].as_f64())
        .collect();
    assert_eq!(values, [0.0, 7.0, 1.0]);
}
