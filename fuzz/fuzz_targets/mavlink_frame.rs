//! The MAVLink v1/v2 frame decoder, fed in arbitrary pieces, and the encoder
//! on what it decodes (re-encoding a decoded message must decode the same).
#![no_main]
use libfuzzer_sys::fuzz_target;
use terracover::mission::mavlink::frame::{encode_v2, parse_all, Message, Parser};

fuzz_target!(|data: &[u8]| {
    // First byte: the piece size the stream arrives in.
    let Some((&k, rest)) = data.split_first() else {
        return;
    };
    let piece = 1 + k as usize % 64;
    let mut p = Parser::new();
    let mut frames = Vec::new();
    for chunk in rest.chunks(piece) {
        p.push(chunk);
        while let Some(f) = p.next_frame() {
            frames.push(f);
        }
    }
    // A stream cut anywhere gives (a prefix of) the frames of the whole, in
    // order: the incremental parser only waits longer on a false start.
    let whole = parse_all(rest);
    assert!(frames.len() <= whole.len());
    for (a, b) in frames.iter().zip(&whole) {
        assert_eq!((a.sysid, a.compid, a.seq), (b.sysid, b.compid, b.seq));
        assert_eq!(a.msg.payload(), b.msg.payload());
    }
    // Noise never hides a valid frame after it: a false start's claimed
    // length may cover the frame, but its CRC gives it away, and a start with
    // an unknown message id is never skipped whole. The one exception is a
    // false start whose CRC matches by chance (2⁻¹⁶ per try, which a fuzzer
    // finds within a million runs): it parses as a frame that the noise alone
    // does not give, and MAVLink 2 without signing cannot tell it from a real one.
    let hb = Message::Heartbeat {
        custom_mode: 7,
        mav_type: 2,
        autopilot: 3,
        base_mode: 0,
        system_status: 4,
        mavlink_version: 3,
    };
    let mut noisy = rest.to_vec();
    noisy.extend(encode_v2(0x44, 0x42, 0x43, &hb));
    let with_hb = parse_all(&noisy);
    let found = with_hb
        .iter()
        .any(|f| (f.seq, f.sysid, f.compid) == (0x44, 0x42, 0x43) && f.msg == hb);
    if !found {
        let key = |f: &terracover::mission::mavlink::frame::Frame| {
            (f.seq, f.sysid, f.compid, f.msg.msgid(), f.msg.payload())
        };
        let alone: Vec<_> = whole.iter().map(key).collect();
        assert!(
            with_hb.iter().any(|f| !alone.contains(&key(f))),
            "a heartbeat after {} bytes of noise was lost, and no frame covers it",
            rest.len()
        );
    }
    for f in &frames {
        if matches!(f.msg, Message::Other(_)) {
            continue;
        }
        let again = parse_all(&encode_v2(f.seq, f.sysid, f.compid, &f.msg));
        assert_eq!(again.len(), 1, "{:?} does not survive re-encoding", f.msg);
        assert_eq!(again[0].msg.payload(), f.msg.payload());
    }
});
