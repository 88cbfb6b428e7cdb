//! The mission upload and read-back state machine against a fuzzed vehicle:
//! each recv() on the in-memory link plays the next step of the script
//! (a heartbeat, a request, an ACK, a count, an item echoed or altered, a
//! status text, raw bytes, silence), encoded as real MAVLink 2 frames and
//! decoded by the same parser a serial link uses.
//!
//! Time is virtual (`Link::now`): silence moves it on by the wait asked for
//! (op 9) or a little of it (ops 10–15), a delivered step by 10 µs on the
//! wire, so the timeout paths cost no real waiting.
//!
//! Checked: no panic, no hang (the script bounds every run), and an upload
//! that reports success has had MISSION_COUNT(n) and n items from the vehicle.
#![no_main]
use std::time::{Duration, Instant};

use libfuzzer_sys::fuzz_target;
use terracover::mission::items::MissionItem;
use terracover::mission::mavlink::frame::Frame;
use terracover::mission::mavlink::frame::{encode_v2, ItemInt, Message, Parser};
use terracover::mission::mavlink::transport::Link;
use terracover::mission::mavlink::upload::{Gcs, UploadOptions};

struct Script<'a> {
    s: &'a [u8],
    i: usize,
    /// What the ground station sent, by seq.
    sent: Vec<Option<ItemInt>>,
    from_gcs: Parser,
    to_gcs: Parser,
    seq: u8,
    counts: Vec<u16>,
    items_back: usize,
    /// Virtual time: `start` + `t`.
    start: Instant,
    t: Duration,
}

impl Script<'_> {
    fn byte(&mut self) -> u8 {
        let b = self.s.get(self.i).copied().unwrap_or(0);
        self.i += 1;
        b
    }
    fn u16(&mut self) -> u16 {
        u16::from_le_bytes([self.byte(), self.byte()])
    }
}

impl Link for Script<'_> {
    fn send(&mut self, bytes: &[u8]) -> std::io::Result<()> {
        self.from_gcs.push(bytes);
        while let Some(f) = self.from_gcs.next_frame() {
            if let Message::MissionItemInt(it) = f.msg {
                let k = it.seq as usize;
                if self.sent.len() <= k {
                    self.sent.resize(k + 1, None);
                }
                self.sent[k] = Some(it);
            }
        }
        Ok(())
    }

    fn now(&self) -> Instant {
        self.start + self.t
    }

    fn recv(&mut self, timeout: Duration) -> std::io::Result<Vec<Frame>> {
        // Every step takes some time, so no sequence of steps stops the clock.
        self.t += Duration::from_micros(10).min(timeout);
        if self.i >= self.s.len() {
            return Err(std::io::Error::new(
                std::io::ErrorKind::BrokenPipe,
                "the script is over",
            ));
        }
        let op = self.byte();
        // High bit: the frame comes from another system or component.
        let (sysid, compid) = if op & 0x80 != 0 {
            (self.byte(), self.byte())
        } else {
            (1, 1)
        };
        let msg = match op & 0x0F {
            0 => Message::Heartbeat {
                custom_mode: 0,
                mav_type: 2,
                autopilot: if self.byte() & 1 == 0 { 3 } else { 12 },
                base_mode: 0,
                system_status: 4,
                mavlink_version: 3,
            },
            1 => Message::MissionRequestInt {
                target_system: 255,
                target_component: 190,
                seq: self.u16(),
                mission_type: 0,
            },
            2 => Message::MissionRequest {
                target_system: 255,
                target_component: 190,
                seq: self.u16(),
                mission_type: 0,
            },
            3 => Message::MissionAck {
                target_system: 255,
                target_component: 190,
                result: self.byte(),
                mission_type: 0,
            },
            4 => {
                let count = self.u16();
                self.counts.push(count);
                Message::MissionCount {
                    target_system: 255,
                    target_component: 190,
                    count,
                    mission_type: 0,
                }
            }
            5 | 6 => {
                let seq = self.u16() % 16;
                let mut it = self
                    .sent
                    .get(seq as usize)
                    .copied()
                    .flatten()
                    .unwrap_or(ItemInt {
                        target_system: 255,
                        target_component: 190,
                        seq,
                        frame: 3,
                        command: 16,
                        current: 0,
                        autocontinue: 1,
                        params: [0.0; 4],
                        x: 0,
                        y: 0,
                        z: 0.0,
                        mission_type: 0,
                    });
                it.target_system = 255;
                it.target_component = 190;
                if op & 0x0F == 6 {
                    // One field altered.
                    match self.byte() % 4 {
                        0 => it.x ^= 1 << (self.byte() % 31),
                        1 => it.z += 0.5,
                        2 => it.command ^= 1,
                        _ => it.params[0] += 1.0,
                    }
                }
                self.items_back += 1;
                Message::MissionItemInt(it)
            }
            7 => Message::StatusText {
                severity: self.byte() % 8,
                text: "fuzz says no".into(),
            },
            8 => {
                // Raw bytes straight into the parser.
                let n = self.byte() as usize;
                let start = self.i.min(self.s.len());
                let end = (start + n).min(self.s.len());
                self.to_gcs.push(&self.s[start..end]);
                self.i = end;
                let mut out = Vec::new();
                while let Some(f) = self.to_gcs.next_frame() {
                    out.push(f);
                }
                return Ok(out);
            }
            9 => {
                // Silence for the whole wait.
                self.t += timeout;
                return Ok(Vec::new());
            }
            _ => {
                // Silence for a little of the wait (100 µs at most).
                self.t += timeout.min(Duration::from_micros(100));
                return Ok(Vec::new());
            }
        };
        self.seq = self.seq.wrapping_add(1);
        self.to_gcs.push(&encode_v2(self.seq, sysid, compid, &msg));
        let mut out = Vec::new();
        while let Some(f) = self.to_gcs.next_frame() {
            out.push(f);
        }
        Ok(out)
    }
}

fuzz_target!(|data: &[u8]| {
    let Some((&k, script)) = data.split_first() else {
        return;
    };
    let n = 1 + (k % 8) as u16;
    let items: Vec<MissionItem> = (0..n)
        .map(|seq| MissionItem {
            seq,
            frame: 3,
            command: 16,
            current: 0,
            autocontinue: 1,
            params: [0.0; 4],
            x: 343_733_000 + seq as i32 * 100,
            y: -1_182_766_000,
            z: 60.0,
        })
        .collect();
    let mut link = Script {
        s: script,
        i: 0,
        sent: Vec::new(),
        from_gcs: Parser::new(),
        to_gcs: Parser::new(),
        seq: 0,
        counts: Vec::new(),
        items_back: 0,
        start: Instant::now(),
        t: Duration::ZERO,
    };
    let opt = UploadOptions {
        item_timeout: Duration::from_micros(400),
        retries: 2,
        heartbeat_timeout: Duration::from_millis(5),
        ..UploadOptions::default()
    };
    let mut gcs = Gcs::new(&mut link, "fuzz", opt);
    let Ok(v) = gcs.find_vehicle() else {
        return;
    };
    let ok = gcs.upload(&v, &items, &mut |_, _, _| {}).is_ok();
    drop(gcs);
    if ok {
        assert!(
            link.counts.contains(&n),
            "success without MISSION_COUNT({n})"
        );
        assert!(
            link.items_back >= n as usize,
            "success without {n} items read back"
        );
    }
});
