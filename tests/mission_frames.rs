//! Our MAVLink codec against pymavlink: the committed fixture (frames encoded
//! by pymavlink, made by tests/fixtures/mavlink/make_frames.py) through our
//! parser, and our frames through pymavlink.

mod peers;

use std::path::Path;

use terracover::mission::mavlink::frame::{self, encode_v2, id, ItemInt, Message};

fn fixture() -> (Vec<u8>, serde_json::Value) {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/mavlink");
    let bin = std::fs::read(d.join("pymavlink_frames.bin")).unwrap();
    let json =
        serde_json::from_str(&std::fs::read_to_string(d.join("pymavlink_frames.json")).unwrap())
            .unwrap();
    (bin, json)
}

#[test]
fn pymavlink_frames_parse_with_the_same_fields() {
    let (bin, expect) = fixture();
    let frames = frame::parse_all(&bin);
    let expect = expect.as_array().unwrap();
    assert_eq!(
        frames.len(),
        expect.len(),
        "every pymavlink frame parses (CRC_EXTRA right)"
    );
    for (f, e) in frames.iter().zip(expect) {
        let fl = &e["fields"];
        let g = |k: &str| fl[k].as_f64().unwrap();
        assert_eq!(f.msg.msgid() as u64, e["id"].as_u64().unwrap());
        match &f.msg {
            Message::Heartbeat {
                custom_mode,
                mav_type,
                autopilot,
                ..
            } => {
                assert_eq!(
                    (*custom_mode as f64, *mav_type as f64, *autopilot as f64),
                    (g("custom_mode"), g("type"), g("autopilot"))
                );
            }
            Message::MissionCount {
                count,
                target_system,
                ..
            } => {
                assert_eq!(
                    (*count as f64, *target_system as f64),
                    (g("count"), g("target_system"))
                )
            }
            Message::MissionRequestInt { seq, .. } | Message::MissionRequest { seq, .. } => {
                assert_eq!(*seq as f64, g("seq"))
            }
            Message::MissionItemInt(it) => {
                assert_eq!(
                    (it.seq as f64, it.command as f64, it.x as f64, it.y as f64),
                    (g("seq"), g("command"), g("x"), g("y"))
                );
                assert_eq!(it.z, g("z") as f32);
                assert_eq!(it.params[3], g("param4") as f32);
            }
            Message::MissionItem { item, x, .. } => {
                assert_eq!(
                    (item.seq as f64, item.command as f64),
                    (g("seq"), g("command"))
                );
                assert_eq!(*x, g("x") as f32);
                assert_eq!(item.z, g("z") as f32);
            }
            Message::MissionAck { result, .. } => assert_eq!(*result as f64, g("type")),
            Message::MissionRequestList { target_system, .. }
            | Message::MissionClearAll { target_system, .. } => {
                assert_eq!(*target_system as f64, g("target_system"))
            }
            Message::StatusText { text, severity } => {
                assert_eq!(text, fl["text"].as_str().unwrap());
                assert_eq!(*severity as f64, g("severity"));
            }
            Message::ParamRequestRead { .. } | Message::ParamValue { .. } => {
                panic!("the fixture has no parameter messages")
            }
            Message::Other(m) => panic!("unexpected id {m}"),
        }
    }
    assert_eq!(frames.last().unwrap().version, 1);
}

#[test]
fn our_frames_parse_in_pymavlink() {
    let Some(py) = peers::python() else { return };
    let item = ItemInt {
        target_system: 1,
        target_component: 1,
        seq: 300,
        frame: 0,
        command: 16,
        current: 0,
        autocontinue: 1,
        params: [1.0, 0.0, 0.0, 93.36422],
        x: 343_728_796,
        y: -1_182_776_688,
        z: 1051.596,
        mission_type: 0,
    };
    let msgs = [
        Message::Heartbeat {
            custom_mode: 0,
            mav_type: 6,
            autopilot: 8,
            base_mode: 0,
            system_status: 4,
            mavlink_version: 3,
        },
        Message::MissionCount {
            target_system: 1,
            target_component: 1,
            count: 517,
            mission_type: 0,
        },
        Message::MissionItemInt(item),
        Message::MissionItemInt(ItemInt {
            params: [0.0; 4],
            x: 0,
            y: 0,
            z: 0.0,
            ..item
        }),
        Message::MissionRequestList {
            target_system: 1,
            target_component: 1,
            mission_type: 0,
        },
        Message::MissionRequestInt {
            target_system: 1,
            target_component: 1,
            seq: 5,
            mission_type: 0,
        },
        Message::MissionAck {
            target_system: 1,
            target_component: 1,
            result: 0,
            mission_type: 0,
        },
    ];
    let mut bytes = Vec::new();
    for (i, m) in msgs.iter().enumerate() {
        bytes.extend(encode_v2(i as u8, 255, 190, m));
    }
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("ours.bin");
    std::fs::write(&p, &bytes).unwrap();
    let v = peers::run_json(
        &py,
        &peers::script("parse_frames.py"),
        &[p.to_str().unwrap()],
    );
    let got = v["messages"].as_array().unwrap();
    assert_eq!(got.len(), msgs.len(), "{v}");
    assert_eq!(got[1]["count"], 517);
    assert_eq!(got[2]["x"], 343_728_796);
    assert_eq!(got[2]["y"], -1_182_776_688);
    assert_eq!(got[2]["seq"], 300);
    assert!((got[2]["z"].as_f64().unwrap() - 1051.596).abs() < 1e-3);
    assert_eq!(
        got[3]["command"], 16,
        "a heavily truncated payload still parses"
    );
    assert_eq!(got[5]["seq"], 5);
    assert_eq!(id::MISSION_ACK, 47);
}

/// A false start byte with an unknown message id used to make the parser skip
/// the whole length it claimed, and with it a real frame (seen reading the
/// parser for issue 16; the fuzz target mavlink_frame, which checks that no
/// noise hides a valid frame, then found that a first fix, skipping when a
/// start byte or the datagram's end follows, was not enough).
#[test]
fn noise_with_an_unknown_message_id_does_not_hide_the_next_frame() {
    use terracover::mission::mavlink::frame::{encode_v2, parse_all, Message, Parser};
    let hb = Message::Heartbeat {
        custom_mode: 0,
        mav_type: 2,
        autopilot: 3,
        base_mode: 0,
        system_status: 4,
        mavlink_version: 3,
    };
    // 0xFD, length 5, flags, seq, sys, comp, msgid 0x999999: claims 17 bytes.
    let mut bytes = vec![0xFD, 5, 0, 0, 0, 1, 1, 0x99, 0x99, 0x99];
    bytes.extend(encode_v2(9, 1, 1, &hb));
    let all = parse_all(&bytes);
    assert!(all.iter().any(|f| f.msg == hb && f.seq == 9), "{all:?}");
    // The same arriving byte by byte, as on a serial link.
    let mut p = Parser::new();
    let mut got = Vec::new();
    for b in &bytes {
        p.push(std::slice::from_ref(b));
        while let Some(f) = p.next_frame() {
            got.push(f);
        }
    }
    assert!(got.iter().any(|f| f.msg == hb && f.seq == 9), "{got:?}");
    // The noise the fuzz target found: a MAVLink 1 start with unknown id 146
    // whose claimed 30 bytes end exactly where the datagram does.
    let mut bytes = vec![0xFE, 0x16, 0xFE, 0x7D, 0xBD, 0x92, 0x0E, 0xFE, 0x03];
    bytes.extend(encode_v2(0x44, 0x42, 0x43, &hb));
    assert!(parse_all(&bytes).iter().any(|f| f.msg == hb), "{bytes:?}");
    // A real unknown frame before a known one: the known one comes out.
    let mut two = vec![0xFD, 1, 0, 0, 3, 1, 1, 0x99, 0x99, 0x99, 0x00, 0xAB, 0xCD];
    two.extend(encode_v2(4, 1, 1, &hb));
    let f = parse_all(&two);
    assert_eq!(f.len(), 1, "{f:?}");
    assert_eq!(f[0].msg, hb);
}
