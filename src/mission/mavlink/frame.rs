//! A hand-written MAVLink codec for just the mission-protocol messages.
//!
//! Sends MAVLink 2 (with trailing-zero payload truncation), parses v1 and v2
//! from a byte stream (UDP datagrams or TCP), checks the X.25 CRC with each
//! message's CRC_EXTRA, and skips v2 signatures. Unknown message ids are
//! framed and skipped, so other traffic on the link does no harm.

/// MAVLink v1 start byte.
pub const STX_V1: u8 = 0xFE;
/// MAVLink v2 start byte.
pub const STX_V2: u8 = 0xFD;
const IFLAG_SIGNED: u8 = 0x01;
const SIGNATURE_LEN: usize = 13;

/// The messages this codec knows: (id, CRC_EXTRA, full payload length).
/// Values checked against pymavlink's `common` dialect (see tests/peers/).
pub mod id {
    pub const HEARTBEAT: u32 = 0;
    pub const PARAM_REQUEST_READ: u32 = 20;
    pub const PARAM_VALUE: u32 = 22;
    pub const MISSION_ITEM: u32 = 39;
    pub const MISSION_REQUEST: u32 = 40;
    pub const MISSION_REQUEST_LIST: u32 = 43;
    pub const MISSION_COUNT: u32 = 44;
    pub const MISSION_CLEAR_ALL: u32 = 45;
    pub const MISSION_ACK: u32 = 47;
    pub const MISSION_REQUEST_INT: u32 = 51;
    pub const MISSION_ITEM_INT: u32 = 73;
    pub const STATUSTEXT: u32 = 253;
}

/// CRC_EXTRA and full (v2, with extensions) payload length of a message id.
pub fn message_info(msgid: u32) -> Option<(u8, usize)> {
    Some(match msgid {
        id::HEARTBEAT => (50, 9),
        id::PARAM_REQUEST_READ => (214, 20),
        id::PARAM_VALUE => (220, 25),
        id::MISSION_ITEM => (254, 38),
        id::MISSION_REQUEST => (230, 5),
        id::MISSION_REQUEST_LIST => (132, 3),
        id::MISSION_COUNT => (221, 5),
        id::MISSION_CLEAR_ALL => (232, 3),
        id::MISSION_ACK => (153, 4),
        id::MISSION_REQUEST_INT => (196, 5),
        id::MISSION_ITEM_INT => (38, 38),
        id::STATUSTEXT => (83, 54),
        _ => return None,
    })
}

/// X.25 (CRC-16/MCRF4XX) accumulate, as MAVLink specifies.
pub fn crc_accumulate(crc: u16, byte: u8) -> u16 {
    let mut tmp = byte ^ (crc as u8);
    tmp ^= tmp << 4;
    (crc >> 8) ^ ((tmp as u16) << 8) ^ ((tmp as u16) << 3) ^ ((tmp as u16) >> 4)
}

/// CRC over `bytes` then `extra`.
pub fn crc(bytes: &[u8], extra: u8) -> u16 {
    let mut c = 0xFFFFu16;
    for &b in bytes {
        c = crc_accumulate(c, b);
    }
    crc_accumulate(c, extra)
}

/// A mission item as carried by MISSION_ITEM_INT (x, y scaled by 1e7 for
/// global frames; raw param5/param6 otherwise).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ItemInt {
    pub target_system: u8,
    pub target_component: u8,
    pub seq: u16,
    pub frame: u8,
    pub command: u16,
    pub current: u8,
    pub autocontinue: u8,
    pub params: [f32; 4],
    pub x: i32,
    pub y: i32,
    pub z: f32,
    pub mission_type: u8,
}

/// The decoded messages. Anything else parses as `Other`.
#[derive(Debug, Clone, PartialEq)]
pub enum Message {
    Heartbeat {
        custom_mode: u32,
        mav_type: u8,
        autopilot: u8,
        base_mode: u8,
        system_status: u8,
        mavlink_version: u8,
    },
    /// Legacy float item (x, y in degrees as f32).
    MissionItem {
        item: ItemInt,
        x: f32,
        y: f32,
    },
    MissionRequest {
        target_system: u8,
        target_component: u8,
        seq: u16,
        mission_type: u8,
    },
    MissionRequestInt {
        target_system: u8,
        target_component: u8,
        seq: u16,
        mission_type: u8,
    },
    MissionRequestList {
        target_system: u8,
        target_component: u8,
        mission_type: u8,
    },
    MissionCount {
        target_system: u8,
        target_component: u8,
        count: u16,
        mission_type: u8,
    },
    MissionClearAll {
        target_system: u8,
        target_component: u8,
        mission_type: u8,
    },
    MissionAck {
        target_system: u8,
        target_component: u8,
        result: u8,
        mission_type: u8,
    },
    MissionItemInt(ItemInt),
    /// Asks for one parameter by name (`param_index` −1) or index.
    ParamRequestRead {
        target_system: u8,
        target_component: u8,
        param_id: String,
        param_index: i16,
    },
    ParamValue {
        param_id: String,
        value: f32,
        param_type: u8,
        param_count: u16,
        param_index: u16,
    },
    StatusText {
        severity: u8,
        text: String,
    },
    Other(u32),
}

impl Message {
    pub fn msgid(&self) -> u32 {
        match self {
            Message::Heartbeat { .. } => id::HEARTBEAT,
            Message::MissionItem { .. } => id::MISSION_ITEM,
            Message::MissionRequest { .. } => id::MISSION_REQUEST,
            Message::MissionRequestInt { .. } => id::MISSION_REQUEST_INT,
            Message::MissionRequestList { .. } => id::MISSION_REQUEST_LIST,
            Message::MissionCount { .. } => id::MISSION_COUNT,
            Message::MissionClearAll { .. } => id::MISSION_CLEAR_ALL,
            Message::MissionAck { .. } => id::MISSION_ACK,
            Message::MissionItemInt(_) => id::MISSION_ITEM_INT,
            Message::ParamRequestRead { .. } => id::PARAM_REQUEST_READ,
            Message::ParamValue { .. } => id::PARAM_VALUE,
            Message::StatusText { .. } => id::STATUSTEXT,
            Message::Other(m) => *m,
        }
    }

    /// The full-length payload (before truncation), in wire field order.
    pub fn payload(&self) -> Vec<u8> {
        let mut p = Vec::with_capacity(40);
        match self {
            Message::Heartbeat {
                custom_mode,
                mav_type,
                autopilot,
                base_mode,
                system_status,
                mavlink_version,
            } => {
                p.extend_from_slice(&custom_mode.to_le_bytes());
                p.extend_from_slice(&[
                    *mav_type,
                    *autopilot,
                    *base_mode,
                    *system_status,
                    *mavlink_version,
                ]);
            }
            Message::MissionItem { item, x, y } => {
                put_item(&mut p, item, &x.to_le_bytes(), &y.to_le_bytes());
            }
            Message::MissionItemInt(item) => {
                put_item(&mut p, item, &item.x.to_le_bytes(), &item.y.to_le_bytes());
            }
            Message::MissionRequest {
                target_system,
                target_component,
                seq,
                mission_type,
            }
            | Message::MissionRequestInt {
                target_system,
                target_component,
                seq,
                mission_type,
            } => {
                p.extend_from_slice(&seq.to_le_bytes());
                p.extend_from_slice(&[*target_system, *target_component, *mission_type]);
            }
            Message::MissionCount {
                target_system,
                target_component,
                count,
                mission_type,
            } => {
                p.extend_from_slice(&count.to_le_bytes());
                p.extend_from_slice(&[*target_system, *target_component, *mission_type]);
            }
            Message::MissionRequestList {
                target_system,
                target_component,
                mission_type,
            }
            | Message::MissionClearAll {
                target_system,
                target_component,
                mission_type,
            } => p.extend_from_slice(&[*target_system, *target_component, *mission_type]),
            Message::MissionAck {
                target_system,
                target_component,
                result,
                mission_type,
            } => p.extend_from_slice(&[*target_system, *target_component, *result, *mission_type]),
            Message::ParamRequestRead {
                target_system,
                target_component,
                param_id,
                param_index,
            } => {
                p.extend_from_slice(&param_index.to_le_bytes());
                p.extend_from_slice(&[*target_system, *target_component]);
                p.extend_from_slice(&param_name(param_id));
            }
            Message::ParamValue {
                param_id,
                value,
                param_type,
                param_count,
                param_index,
            } => {
                p.extend_from_slice(&value.to_le_bytes());
                p.extend_from_slice(&param_count.to_le_bytes());
                p.extend_from_slice(&param_index.to_le_bytes());
                p.extend_from_slice(&param_name(param_id));
                p.push(*param_type);
            }
            Message::StatusText { severity, text } => {
                p.push(*severity);
                let mut t = [0u8; 50];
                for (d, s) in t.iter_mut().zip(text.bytes()) {
                    *d = s;
                }
                p.extend_from_slice(&t);
                p.extend_from_slice(&[0, 0, 0]);
            }
            Message::Other(_) => {}
        }
        p
    }

    /// Decodes a payload (already zero-extended to the full length).
    fn decode(msgid: u32, p: &[u8]) -> Message {
        let u16_at = |i: usize| u16::from_le_bytes([p[i], p[i + 1]]);
        let u32_at = |i: usize| u32::from_le_bytes([p[i], p[i + 1], p[i + 2], p[i + 3]]);
        let f32_at = |i: usize| f32::from_le_bytes([p[i], p[i + 1], p[i + 2], p[i + 3]]);
        match msgid {
            id::HEARTBEAT => Message::Heartbeat {
                custom_mode: u32_at(0),
                mav_type: p[4],
                autopilot: p[5],
                base_mode: p[6],
                system_status: p[7],
                mavlink_version: p[8],
            },
            id::MISSION_ITEM | id::MISSION_ITEM_INT => {
                let item = ItemInt {
                    params: [f32_at(0), f32_at(4), f32_at(8), f32_at(12)],
                    x: u32_at(16) as i32,
                    y: u32_at(20) as i32,
                    z: f32_at(24),
                    seq: u16_at(28),
                    command: u16_at(30),
                    target_system: p[32],
                    target_component: p[33],
                    frame: p[34],
                    current: p[35],
                    autocontinue: p[36],
                    mission_type: p[37],
                };
                if msgid == id::MISSION_ITEM_INT {
                    Message::MissionItemInt(item)
                } else {
                    Message::MissionItem {
                        item,
                        x: f32_at(16),
                        y: f32_at(20),
                    }
                }
            }
            id::MISSION_REQUEST | id::MISSION_REQUEST_INT => {
                let (target_system, target_component, seq, mission_type) =
                    (p[2], p[3], u16_at(0), p[4]);
                if msgid == id::MISSION_REQUEST {
                    Message::MissionRequest {
                        target_system,
                        target_component,
                        seq,
                        mission_type,
                    }
                } else {
                    Message::MissionRequestInt {
                        target_system,
                        target_component,
                        seq,
                        mission_type,
                    }
                }
            }
            id::MISSION_COUNT => Message::MissionCount {
                count: u16_at(0),
                target_system: p[2],
                target_component: p[3],
                mission_type: p[4],
            },
            id::MISSION_REQUEST_LIST => Message::MissionRequestList {
                target_system: p[0],
                target_component: p[1],
                mission_type: p[2],
            },
            id::MISSION_CLEAR_ALL => Message::MissionClearAll {
                target_system: p[0],
                target_component: p[1],
                mission_type: p[2],
            },
            id::MISSION_ACK => Message::MissionAck {
                target_system: p[0],
                target_component: p[1],
                result: p[2],
                mission_type: p[3],
            },
            id::PARAM_REQUEST_READ => Message::ParamRequestRead {
                param_index: u16_at(0) as i16,
                target_system: p[2],
                target_component: p[3],
                param_id: c_string(&p[4..20]),
            },
            id::PARAM_VALUE => Message::ParamValue {
                value: f32_at(0),
                param_count: u16_at(4),
                param_index: u16_at(6),
                param_id: c_string(&p[8..24]),
                param_type: p[24],
            },
            id::STATUSTEXT => {
                let raw = &p[1..51];
                let end = raw.iter().position(|&b| b == 0).unwrap_or(raw.len());
                Message::StatusText {
                    severity: p[0],
                    text: String::from_utf8_lossy(&raw[..end]).into_owned(),
                }
            }
            other => Message::Other(other),
        }
    }
}

/// A parameter name as its 16-byte field (NUL-padded, not terminated at 16).
fn param_name(name: &str) -> [u8; 16] {
    let mut t = [0u8; 16];
    for (d, s) in t.iter_mut().zip(name.bytes()) {
        *d = s;
    }
    t
}

/// A NUL-padded char field as text.
fn c_string(raw: &[u8]) -> String {
    let end = raw.iter().position(|&b| b == 0).unwrap_or(raw.len());
    String::from_utf8_lossy(&raw[..end]).into_owned()
}

fn put_item(p: &mut Vec<u8>, item: &ItemInt, x: &[u8; 4], y: &[u8; 4]) {
    for v in item.params {
        p.extend_from_slice(&v.to_le_bytes());
    }
    p.extend_from_slice(x);
    p.extend_from_slice(y);
    p.extend_from_slice(&item.z.to_le_bytes());
    p.extend_from_slice(&item.seq.to_le_bytes());
    p.extend_from_slice(&item.command.to_le_bytes());
    p.extend_from_slice(&[
        item.target_system,
        item.target_component,
        item.frame,
        item.current,
        item.autocontinue,
        item.mission_type,
    ]);
}

/// A parsed frame with its header.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    pub version: u8,
    pub seq: u8,
    pub sysid: u8,
    pub compid: u8,
    pub msg: Message,
}

/// Encodes `msg` as a MAVLink 2 frame (payload trailing zeros truncated,
/// keeping at least one byte, as the spec requires).
pub fn encode_v2(seq: u8, sysid: u8, compid: u8, msg: &Message) -> Vec<u8> {
    let msgid = msg.msgid();
    let extra = message_info(msgid).map_or(0, |i| i.0);
    let mut payload = msg.payload();
    while payload.len() > 1 && payload.last() == Some(&0) {
        payload.pop();
    }
    let mut f = Vec::with_capacity(12 + payload.len());
    f.extend_from_slice(&[
        STX_V2,
        payload.len() as u8,
        0,
        0,
        seq,
        sysid,
        compid,
        (msgid & 0xFF) as u8,
        ((msgid >> 8) & 0xFF) as u8,
        ((msgid >> 16) & 0xFF) as u8,
    ]);
    f.extend_from_slice(&payload);
    let c = crc(&f[1..], extra);
    f.extend_from_slice(&c.to_le_bytes());
    f
}

/// Encodes `msg` as a MAVLink 1 frame (no extensions: for tests and old peers).
pub fn encode_v1(seq: u8, sysid: u8, compid: u8, msg: &Message) -> Option<Vec<u8>> {
    let msgid = msg.msgid();
    if msgid > 255 {
        return None;
    }
    let (extra, _) = message_info(msgid)?;
    let mut payload = msg.payload();
    payload.truncate(v1_len(msgid));
    let mut f = vec![STX_V1, payload.len() as u8, seq, sysid, compid, msgid as u8];
    f.extend_from_slice(&payload);
    let c = crc(&f[1..], extra);
    f.extend_from_slice(&c.to_le_bytes());
    Some(f)
}

/// The payload length without extension fields (what MAVLink 1 carries).
fn v1_len(msgid: u32) -> usize {
    match msgid {
        id::HEARTBEAT => 9,
        id::MISSION_ITEM | id::MISSION_ITEM_INT => 37,
        id::MISSION_REQUEST | id::MISSION_REQUEST_INT | id::MISSION_COUNT => 4,
        id::MISSION_REQUEST_LIST | id::MISSION_CLEAR_ALL => 2,
        id::MISSION_ACK => 3,
        id::STATUSTEXT => 51,
        id::PARAM_REQUEST_READ => 20,
        id::PARAM_VALUE => 25,
        _ => 0,
    }
}

/// Incremental parser: push bytes, pull frames. Resynchronises on garbage
/// and bad CRCs by dropping one byte and searching for the next start byte.
#[derive(Debug, Default)]
pub struct Parser {
    buf: Vec<u8>,
    /// Frames dropped for a bad checksum (for diagnostics).
    pub bad_crc: u64,
}

impl Parser {
    pub fn new() -> Parser {
        Parser::default()
    }

    pub fn push(&mut self, bytes: &[u8]) {
        self.buf.extend_from_slice(bytes);
    }

    /// The next complete, valid frame, if any (more bytes may follow).
    pub fn next_frame(&mut self) -> Option<Frame> {
        self.next(false)
    }

    /// Like [`Parser::next_frame`], for a buffer known to be complete (one
    /// datagram): a false start byte whose length runs past the end is
    /// skipped instead of waited on.
    pub fn next_frame_final(&mut self) -> Option<Frame> {
        self.next(true)
    }

    fn next(&mut self, complete: bool) -> Option<Frame> {
        loop {
            let start = self.buf.iter().position(|&b| b == STX_V1 || b == STX_V2);
            match start {
                None => {
                    self.buf.clear();
                    return None;
                }
                Some(s) if s > 0 => {
                    self.buf.drain(..s);
                }
                _ => {}
            }
            let (hdr, v2) = if self.buf[0] == STX_V2 {
                (10, true)
            } else {
                (6, false)
            };
            if self.buf.len() < hdr {
                if complete {
                    self.buf.drain(..1);
                    continue;
                }
                return None;
            }
            let len = self.buf[1] as usize;
            let sig = if v2 && self.buf[2] & IFLAG_SIGNED != 0 {
                SIGNATURE_LEN
            } else {
                0
            };
            let total = hdr + len + 2 + sig;
            if self.buf.len() < total {
                if complete {
                    self.buf.drain(..1);
                    continue;
                }
                return None;
            }
            let (seq, sysid, compid, msgid) = if v2 {
                let b = &self.buf;
                (
                    b[4],
                    b[5],
                    b[6],
                    b[7] as u32 | (b[8] as u32) << 8 | (b[9] as u32) << 16,
                )
            } else {
                (self.buf[2], self.buf[3], self.buf[4], self.buf[5] as u32)
            };
            let Some((extra, full_len)) = message_info(msgid) else {
                // Unknown message: its CRC cannot be checked, so it may be a
                // false start (a 0xFD/0xFE byte in noise) whose claimed length
                // covers a real frame. Never skip it whole: drop one byte and
                // search on, as for a bad CRC. A real unknown frame is then
                // scanned through, and any start byte inside it fails its CRC.
                self.buf.drain(..1);
                continue;
            };
            let want = crc(&self.buf[1..hdr + len], extra);
            let got = u16::from_le_bytes([self.buf[hdr + len], self.buf[hdr + len + 1]]);
            if want != got || len > full_len {
                self.bad_crc += 1;
                self.buf.drain(..1);
                continue;
            }
            let mut payload = self.buf[hdr..hdr + len].to_vec();
            payload.resize(full_len, 0);
            self.buf.drain(..total);
            return Some(Frame {
                version: if v2 { 2 } else { 1 },
                seq,
                sysid,
                compid,
                msg: Message::decode(msgid, &payload),
            });
        }
    }
}

/// Parses every frame in `bytes` (a datagram or a test fixture).
pub fn parse_all(bytes: &[u8]) -> Vec<Frame> {
    let mut p = Parser::new();
    p.push(bytes);
    std::iter::from_fn(|| p.next_frame_final()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn item() -> ItemInt {
        ItemInt {
            target_system: 1,
            target_component: 1,
            seq: 7,
            frame: 0,
            command: 16,
            current: 0,
            autocontinue: 1,
            params: [1.5, 0.0, 0.0, 90.0],
            x: 342_913_456,
            y: -1_181_234_567,
            z: 812.25,
            mission_type: 0,
        }
    }

    #[test]
    fn crc_of_known_string() {
        // CRC-16/MCRF4XX check value for "123456789".
        let mut c = 0xFFFFu16;
        for b in b"123456789" {
            c = crc_accumulate(c, *b);
        }
        assert_eq!(c, 0x6F91);
    }

    #[test]
    fn v2_round_trip_with_truncation() {
        let m = Message::MissionItemInt(item());
        let f = encode_v2(3, 255, 190, &m);
        // mission_type = 0 is truncated away.
        assert_eq!(f[1] as usize, 37);
        let frames = parse_all(&f);
        assert_eq!(frames.len(), 1);
        assert_eq!(frames[0].msg, m);
        assert_eq!(
            (frames[0].seq, frames[0].sysid, frames[0].compid),
            (3, 255, 190)
        );
    }

    #[test]
    fn v1_round_trip_and_resync_after_garbage() {
        let m = Message::MissionCount {
            target_system: 1,
            target_component: 1,
            count: 300,
            mission_type: 0,
        };
        let mut bytes = vec![0x00, 0xFD, 0x42, 0xFE];
        bytes.extend(encode_v1(1, 2, 3, &m).unwrap());
        let mut bad = encode_v2(9, 1, 1, &m);
        let n = bad.len();
        bad[n - 1] ^= 0xFF;
        bytes.extend(bad);
        bytes.extend(encode_v2(10, 1, 1, &m));
        let frames = parse_all(&bytes);
        let seqs: Vec<u8> = frames.iter().map(|f| f.seq).collect();
        assert_eq!(seqs, vec![1, 10]);
        assert!(frames.iter().all(|f| f.msg == m));
    }

    #[test]
    fn param_messages_round_trip() {
        for m in [
            Message::ParamRequestRead {
                target_system: 1,
                target_component: 1,
                param_id: "FENCE_ENABLE".into(),
                param_index: -1,
            },
            Message::ParamValue {
                param_id: "FENCE_TYPE_16CHAR".chars().take(16).collect(),
                value: 7.0,
                param_type: 2,
                param_count: 1200,
                param_index: 314,
            },
        ] {
            let f = parse_all(&encode_v2(1, 1, 1, &m));
            assert_eq!(f.len(), 1);
            assert_eq!(f[0].msg, m);
        }
    }

    #[test]
    fn split_stream_is_reassembled() {
        let m = Message::MissionAck {
            target_system: 255,
            target_component: 190,
            result: 0,
            mission_type: 0,
        };
        let f = encode_v2(0, 1, 1, &m);
        let mut p = Parser::new();
        for b in &f {
            assert!(p.next_frame().is_none());
            p.push(&[*b]);
        }
        assert_eq!(p.next_frame().map(|f| f.msg), Some(m));
    }
}
