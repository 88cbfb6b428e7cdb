//! ArduPilot dataflash (.BIN) logs: a stream of messages, each
//! `0xA3 0x95 <type> <payload>`, whose layouts the log itself declares in FMT
//! messages (type 128: type, length, name, format characters, column labels).
//!
//! Layouts and scalings follow ArduPilot's `libraries/AP_Logger/LogStructure.h`
//! (the format-character table at its top). A log cut by a crash or power loss
//! is normal: a truncated last message ends the stream quietly (counted in
//! [`Reader::truncated_bytes`]), and bytes that do not start a known message
//! are skipped until the next header (counted in [`Reader::skipped_bytes`]).
//! Memory is bounded: one message at a time, at most 256 formats.

use std::io::{BufRead, ErrorKind};

/// The two bytes that start every message.
pub const HEAD: [u8; 2] = [0xA3, 0x95];
/// The type of the FMT message, which describes every type (itself included).
pub const FMT_TYPE: u8 = 128;
/// FMT's own layout: 3-byte header, type, length, name[4], format[16], columns[64].
pub const FMT_LEN: usize = 89;

/// Errors reading a log. Each names the file.
#[derive(Debug, thiserror::Error)]
pub enum DataflashError {
    #[error("cannot read the flight log {path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{path} is not an ArduPilot dataflash log (.BIN): {msg}")]
    NotDataflash { path: String, msg: String },
}

/// One decoded field.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Int(i64),
    /// A float, or an integer with its scaling applied (c, C, e, E, L).
    Float(f64),
    Text(String),
    /// Format `a`: 32 int16.
    Array(Vec<i16>),
}

impl Value {
    /// The value as a number (None for text and arrays).
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Value::Int(i) => Some(*i as f64),
            Value::Float(f) => Some(*f),
            _ => None,
        }
    }

    pub fn as_str(&self) -> Option<&str> {
        match self {
            Value::Text(s) => Some(s),
            _ => None,
        }
    }
}

/// A decoded message's fields: (column label, value), in layout order.
pub type Fields = Vec<(String, Value)>;

/// The payload size of a format character, None if it is not one.
pub fn char_size(c: u8) -> Option<usize> {
    Some(match c {
        b'b' | b'B' | b'M' => 1,
        b'h' | b'H' | b'c' | b'C' => 2,
        b'i' | b'I' | b'f' | b'e' | b'E' | b'L' | b'n' => 4,
        b'd' | b'q' | b'Q' => 8,
        b'N' => 16,
        b'Z' | b'a' => 64,
        _ => return None,
    })
}

/// A message layout from an FMT message.
#[derive(Debug, Clone, PartialEq)]
pub struct Format {
    pub type_id: u8,
    /// Whole message length, header included.
    pub len: usize,
    pub name: String,
    pub chars: Vec<u8>,
    pub columns: Vec<String>,
}

impl Format {
    /// Whether the format characters are all known and add up to the length
    /// (a layout that does not is skipped by its length, never decoded).
    pub fn decodable(&self) -> bool {
        let sum: Option<usize> = self.chars.iter().map(|&c| char_size(c)).sum();
        sum == Some(self.len.saturating_sub(3)) && self.columns.len() == self.chars.len()
    }

    /// Decodes a payload (the message less its 3-byte header). None when the
    /// layout is not decodable or the payload is too short.
    pub fn decode(&self, payload: &[u8]) -> Option<Vec<Value>> {
        if !self.decodable() || payload.len() < self.len.saturating_sub(3) {
            return None;
        }
        let mut out = Vec::with_capacity(self.chars.len());
        let mut at = 0;
        for &c in &self.chars {
            let n = char_size(c)?;
            let b = &payload[at..at + n];
            at += n;
            out.push(decode_one(c, b));
        }
        Some(out)
    }

    /// The index of a column by label.
    pub fn column(&self, label: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == label)
    }
}

fn arr<const N: usize>(b: &[u8]) -> [u8; N] {
    let mut a = [0u8; N];
    a.copy_from_slice(&b[..N]);
    a
}

/// Text fields are NUL-padded; stop at the first NUL, replace invalid UTF-8.
fn text(b: &[u8]) -> String {
    let end = b.iter().position(|&x| x == 0).unwrap_or(b.len());
    String::from_utf8_lossy(&b[..end]).into_owned()
}

fn decode_one(c: u8, b: &[u8]) -> Value {
    use Value::{Float, Int};
    match c {
        b'b' => Int(i8::from_le_bytes(arr(b)) as i64),
        b'B' | b'M' => Int(b[0] as i64),
        b'h' => Int(i16::from_le_bytes(arr(b)) as i64),
        b'H' => Int(u16::from_le_bytes(arr(b)) as i64),
        b'i' => Int(i32::from_le_bytes(arr(b)) as i64),
        b'I' => Int(u32::from_le_bytes(arr(b)) as i64),
        b'q' => Int(i64::from_le_bytes(arr(b))),
        // u64 beyond i64 (never a real timestamp) saturates rather than wraps.
        b'Q' => Int(i64::try_from(u64::from_le_bytes(arr(b))).unwrap_or(i64::MAX)),
        b'f' => Float(f32::from_le_bytes(arr(b)) as f64),
        b'd' => Float(f64::from_le_bytes(arr(b))),
        b'c' => Float(i16::from_le_bytes(arr(b)) as f64 * 0.01),
        b'C' => Float(u16::from_le_bytes(arr(b)) as f64 * 0.01),
        b'e' => Float(i32::from_le_bytes(arr(b)) as f64 * 0.01),
        b'E' => Float(u32::from_le_bytes(arr(b)) as f64 * 0.01),
        b'L' => Float(i32::from_le_bytes(arr(b)) as f64 * 1e-7),
        b'a' => Value::Array(
            b.chunks_exact(2)
                .map(|p| i16::from_le_bytes([p[0], p[1]]))
                .collect(),
        ),
        // n, N, Z
        _ => Value::Text(text(b)),
    }
}

/// FMT's layout, known before any FMT is read.
fn fmt_format() -> Format {
    Format {
        type_id: FMT_TYPE,
        len: FMT_LEN,
        name: "FMT".into(),
        chars: b"BBnNZ".to_vec(),
        columns: ["Type", "Length", "Name", "Format", "Columns"]
            .map(String::from)
            .to_vec(),
    }
}

/// A raw message: its type and payload (header stripped).
#[derive(Debug, Clone, Copy)]
pub struct Raw<'a> {
    pub type_id: u8,
    pub payload: &'a [u8],
}

/// Reads messages one at a time from a byte stream.
pub struct Reader<R> {
    src: R,
    path: String,
    formats: Vec<Option<Format>>,
    buf: Vec<u8>,
    /// Bytes skipped while looking for a header (garbage, unknown types).
    pub skipped_bytes: u64,
    /// Bytes of an incomplete last message.
    pub truncated_bytes: u64,
    /// Messages read (FMT included).
    pub messages: u64,
    eof: bool,
}

impl<R: BufRead> Reader<R> {
    /// `path` only names the log in errors.
    pub fn new(src: R, path: &str) -> Self {
        let mut formats = vec![None; 256];
        formats[FMT_TYPE as usize] = Some(fmt_format());
        Reader {
            src,
            path: path.to_string(),
            formats,
            buf: Vec::with_capacity(256),
            skipped_bytes: 0,
            truncated_bytes: 0,
            messages: 0,
            eof: false,
        }
    }

    /// The layout of a message type, once its FMT has been read.
    pub fn format(&self, type_id: u8) -> Option<&Format> {
        self.formats[type_id as usize].as_ref()
    }

    /// The layout named `name` (e.g. "CAM"), once its FMT has been read.
    pub fn format_named(&self, name: &str) -> Option<&Format> {
        self.formats.iter().flatten().find(|f| f.name == name)
    }

    fn io(&self, e: std::io::Error) -> DataflashError {
        DataflashError::Io {
            path: self.path.clone(),
            source: e,
        }
    }

    /// Fills `self.buf` to `n` bytes; false at end of file.
    fn fill(&mut self, n: usize) -> Result<bool, DataflashError> {
        while self.buf.len() < n {
            let chunk = match self.src.fill_buf() {
                Ok(c) => c,
                Err(e) if e.kind() == ErrorKind::Interrupted => continue,
                Err(e) => return Err(self.io(e)),
            };
            if chunk.is_empty() {
                return Ok(false);
            }
            let take = chunk.len().min(n - self.buf.len());
            self.buf.extend_from_slice(&chunk[..take]);
            self.src.consume(take);
        }
        Ok(true)
    }

    /// The next message, None at the end of the log. FMT messages are
    /// returned too, after their layout has been learnt.
    pub fn next_raw(&mut self) -> Result<Option<Raw<'_>>, DataflashError> {
        Ok(self.advance()?.map(|t| Raw {
            type_id: t,
            payload: &self.buf[3..],
        }))
    }

    /// Reads the next message into `self.buf` (header included); its type.
    fn advance(&mut self) -> Result<Option<u8>, DataflashError> {
        if self.eof {
            return Ok(None);
        }
        self.buf.clear();
        loop {
            // Look for the header and a type with a known layout.
            if !self.fill(3)? {
                self.finish_partial();
                return Ok(None);
            }
            let known = self.buf[..2] == HEAD && self.formats[self.buf[2] as usize].is_some();
            if !known {
                self.buf.remove(0);
                self.skipped_bytes += 1;
                continue;
            }
            let type_id = self.buf[2];
            let len = self.formats[type_id as usize].as_ref().map_or(3, |f| f.len);
            if len < 3 {
                self.buf.remove(0);
                self.skipped_bytes += 1;
                continue;
            }
            if !self.fill(len)? {
                self.finish_partial();
                return Ok(None);
            }
            if type_id == FMT_TYPE {
                self.learn_format();
            }
            self.messages += 1;
            return Ok(Some(type_id));
        }
    }

    fn finish_partial(&mut self) {
        self.truncated_bytes += self.buf.len() as u64;
        self.buf.clear();
        self.eof = true;
    }

    /// Records the layout an FMT message declares. A layout for FMT itself
    /// is ignored (its layout is fixed), as is one with a zero length.
    fn learn_format(&mut self) {
        let Some(v) = fmt_format().decode(&self.buf[3..FMT_LEN]) else {
            return;
        };
        let (Some(t), Some(len)) = (v[0].as_f64(), v[1].as_f64()) else {
            return;
        };
        let (t, len) = (t as u8, len as usize);
        if t == FMT_TYPE || len < 3 {
            return;
        }
        let name = v[2].as_str().unwrap_or_default().to_string();
        let chars = v[3].as_str().unwrap_or_default().as_bytes().to_vec();
        let columns = v[4]
            .as_str()
            .unwrap_or_default()
            .split(',')
            .filter(|s| !s.is_empty())
            .map(String::from)
            .collect();
        self.formats[t as usize] = Some(Format {
            type_id: t,
            len,
            name,
            chars,
            columns,
        });
    }

    /// The next message whose type is named in `names` (a hit on a type is a
    /// cheap table lookup), decoded, with its layout. None at the end.
    pub fn next_named(
        &mut self,
        names: &[&str],
    ) -> Result<Option<(String, Fields)>, DataflashError> {
        loop {
            let Some(t) = self.advance()? else {
                return Ok(None);
            };
            let Some(fmt) = self.formats[t as usize].as_ref() else {
                continue;
            };
            if !names.contains(&fmt.name.as_str()) {
                continue;
            }
            let Some(values) = fmt.decode(&self.buf[3..]) else {
                continue;
            };
            let fields = fmt.columns.iter().cloned().zip(values).collect();
            return Ok(Some((fmt.name.clone(), fields)));
        }
    }

    /// Checks that the log starts like a dataflash log: an FMT message within
    /// the first `window` bytes.
    pub fn expect_dataflash(&mut self, window: u64) -> Result<(), DataflashError> {
        let before = self.skipped_bytes;
        match self.advance()? {
            Some(FMT_TYPE) if self.skipped_bytes - before <= window => Ok(()),
            Some(_) => Err(DataflashError::NotDataflash {
                path: self.path.clone(),
                msg: format!("no FMT message in its first {window} bytes"),
            }),
            None => Err(DataflashError::NotDataflash {
                path: self.path.clone(),
                msg: if self.skipped_bytes + self.truncated_bytes == 0 {
                    "the file is empty".into()
                } else {
                    "no message header (0xA3 0x95) with a known type was found".into()
                },
            }),
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Builds synthetic logs: FMT messages and messages by their layout.
    pub struct LogBuilder {
        pub bytes: Vec<u8>,
    }

    fn padded(s: &str, n: usize) -> Vec<u8> {
        let mut v = s.as_bytes().to_vec();
        v.resize(n, 0);
        v
    }

    impl LogBuilder {
        pub fn new() -> Self {
            let mut b = LogBuilder { bytes: Vec::new() };
            b.fmt(
                FMT_TYPE,
                FMT_LEN,
                "FMT",
                "BBnNZ",
                "Type,Length,Name,Format,Columns",
            );
            b
        }

        pub fn fmt(&mut self, t: u8, len: usize, name: &str, chars: &str, cols: &str) {
            self.bytes.extend_from_slice(&HEAD);
            self.bytes.push(FMT_TYPE);
            self.bytes.push(t);
            self.bytes.push(len as u8);
            self.bytes.extend(padded(name, 4));
            self.bytes.extend(padded(chars, 16));
            self.bytes.extend(padded(cols, 64));
        }

        /// A message of type `t` with the payload `p`.
        pub fn msg(&mut self, t: u8, p: &[u8]) {
            self.bytes.extend_from_slice(&HEAD);
            self.bytes.push(t);
            self.bytes.extend_from_slice(p);
        }
    }

    fn read_all(bytes: &[u8]) -> (Vec<(String, Fields)>, u64, u64) {
        let mut r = Reader::new(bytes, "test.BIN");
        let mut out = Vec::new();
        while let Some(m) = r
            .next_named(&["ALL", "AL2", "TST", "CAM", "FMT"])
            .expect("no I/O error")
        {
            out.push(m);
        }
        (out, r.skipped_bytes, r.truncated_bytes)
    }

    /// One message with every format character, each with a value whose
    /// decoding (sign, width, scaling) would show a mistake.
    fn all_types() -> (LogBuilder, Vec<Value>) {
        let mut b = LogBuilder::new();
        // FMT holds at most 16 format characters: two layouts cover all 20.
        let (c1, c2) = ("bBhHiIfdnNZcCeEL", "MqQa");
        let size = |c: &str| c.bytes().map(|c| char_size(c).unwrap()).sum::<usize>();
        b.fmt(
            200,
            3 + size(c1),
            "ALL",
            c1,
            "b,B,h,H,i,I,f,d,n,N,Z,c,C,e,E,L",
        );
        b.fmt(203, 3 + size(c2), "AL2", c2, "M,q,Q,a");
        let mut p = Vec::new();
        p.extend((-5i8).to_le_bytes());
        p.push(250);
        p.extend((-30000i16).to_le_bytes());
        p.extend(60000u16.to_le_bytes());
        p.extend((-2_000_000_000i32).to_le_bytes());
        p.extend(4_000_000_000u32.to_le_bytes());
        p.extend(1.5f32.to_le_bytes());
        p.extend((-2.25f64).to_le_bytes());
        p.extend(padded("ab", 4));
        p.extend(padded("sixteen chars!!!", 16));
        p.extend(padded("a long label", 64));
        p.extend((-1234i16).to_le_bytes());
        p.extend(65000u16.to_le_bytes());
        p.extend((-123456i32).to_le_bytes());
        p.extend(3_000_000_000u32.to_le_bytes());
        p.extend((-1_182_000_000i32).to_le_bytes());
        p.push(4);
        p.extend((-9_000_000_000i64).to_le_bytes());
        p.extend(12_345_678_901u64.to_le_bytes());
        for k in 0..32i16 {
            p.extend((k * 1000 - 16000).to_le_bytes());
        }
        assert_eq!(p.len(), size(c1) + size(c2));
        b.msg(200, &p[..size(c1)]);
        b.msg(203, &p[size(c1)..]);
        let want = vec![
            Value::Int(-5),
            Value::Int(250),
            Value::Int(-30000),
            Value::Int(60000),
            Value::Int(-2_000_000_000),
            Value::Int(4_000_000_000),
            Value::Float(1.5),
            Value::Float(-2.25),
            Value::Text("ab".into()),
            Value::Text("sixteen chars!!!".into()),
            Value::Text("a long label".into()),
            Value::Float(-12.34),
            Value::Float(650.0),
            Value::Float(-1234.56),
            Value::Float(30_000_000.0),
            Value::Float(-118.2),
            Value::Int(4),
            Value::Int(-9_000_000_000),
            Value::Int(12_345_678_901),
            Value::Array((0..32).map(|k| k * 1000 - 16000).collect()),
        ];
        (b, want)
    }

    fn close(a: &Value, b: &Value) -> bool {
        match (a, b) {
            (Value::Float(x), Value::Float(y)) => (x - y).abs() <= 1e-9 * y.abs().max(1.0),
            _ => a == b,
        }
    }

    #[test]
    fn every_format_character_decodes_with_its_scaling() {
        let (b, want) = all_types();
        let (msgs, skipped, truncated) = read_all(&b.bytes);
        let all: Vec<_> = msgs
            .iter()
            .filter(|m| m.0 == "ALL" || m.0 == "AL2")
            .collect();
        assert_eq!(all.len(), 2);
        let got: Vec<&Value> = all
            .iter()
            .flat_map(|m| m.1.iter().map(|(_, v)| v))
            .collect();
        assert_eq!(got.len(), want.len());
        for (k, (g, w)) in got.iter().zip(&want).enumerate() {
            assert!(close(g, w), "column {k}: got {g:?}, want {w:?}");
        }
        assert_eq!(all[0].1[15].0, "L");
        assert_eq!((skipped, truncated), (0, 0));
    }

    fn tst_log(n: u16) -> LogBuilder {
        let mut b = LogBuilder::new();
        b.fmt(201, 3 + 8 + 2, "TST", "QH", "TimeUS,V");
        for k in 0..n {
            let mut p = (u64::from(k) * 1000).to_le_bytes().to_vec();
            p.extend(k.to_le_bytes());
            b.msg(201, &p);
        }
        b
    }

    fn values_of(msgs: &[(String, Fields)]) -> Vec<i64> {
        msgs.iter()
            .filter(|m| m.0 == "TST")
            .map(|m| match m.1[1].1 {
                Value::Int(v) => v,
                _ => panic!("not an int"),
            })
            .collect()
    }

    #[test]
    fn a_log_cut_anywhere_reads_its_whole_messages_and_counts_the_rest() {
        let b = tst_log(20);
        let full = b.bytes.len();
        for cut in 0..full {
            let (msgs, skipped, truncated) = read_all(&b.bytes[..cut]);
            let vals = values_of(&msgs);
            let whole_tst = cut.saturating_sub(2 * FMT_LEN) / 13;
            assert_eq!(vals.len(), whole_tst, "cut at {cut}");
            assert_eq!(vals, (0..whole_tst as i64).collect::<Vec<_>>());
            // Every byte is in a whole message or the truncated tail; none skipped.
            let fmts = msgs.iter().filter(|m| m.0 == "FMT").count();
            let whole = fmts * FMT_LEN + whole_tst * 13;
            assert_eq!(skipped, 0, "cut at {cut}");
            assert_eq!(whole as u64 + truncated, cut as u64, "cut at {cut}");
        }
    }

    #[test]
    fn garbage_between_messages_is_skipped_and_the_stream_resyncs() {
        let b = tst_log(5);
        let head = 2 * FMT_LEN;
        let mut bytes = b.bytes[..head + 13 * 2].to_vec();
        // Garbage, including a false header with an unknown type and a lone 0xA3.
        let garbage = [0x00, 0xA3, 0x95, 0x07, 0xA3, 0xFF, 0x12, 0x95];
        bytes.extend_from_slice(&garbage);
        bytes.extend_from_slice(&b.bytes[head + 13 * 2..]);
        let (msgs, skipped, truncated) = read_all(&bytes);
        assert_eq!(values_of(&msgs), vec![0, 1, 2, 3, 4]);
        assert_eq!(skipped, garbage.len() as u64);
        assert_eq!(truncated, 0);
    }

    #[test]
    fn random_bytes_never_panic_and_stay_bounded() {
        // A fixed xorshift stream: random garbage with some headers sprinkled in.
        let mut x = 0x9E37_79B9_7F4A_7C15u64;
        let mut bytes = LogBuilder::new().bytes;
        for k in 0..200_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let byte = if k % 97 == 0 {
                0xA3
            } else if k % 97 == 1 {
                0x95
            } else if k % 97 == 2 {
                128
            } else {
                x as u8
            };
            bytes.push(byte);
        }
        let mut r = Reader::new(&bytes[..], "random.BIN");
        let mut n = 0u64;
        while let Some(raw) = r.next_raw().expect("no I/O error") {
            assert!(raw.payload.len() < 256);
            n += 1;
        }
        assert!(n >= 1);
        assert!(r.skipped_bytes > 0);
    }

    #[test]
    fn a_layout_that_does_not_add_up_is_skipped_by_its_length() {
        let mut b = LogBuilder::new();
        // Declared 10 bytes, but "QH" needs 13: never decoded, still skipped whole.
        b.fmt(202, 10, "BAD", "QH", "TimeUS,V");
        b.msg(202, &[0xA3, 0x95, 201, 1, 2, 3, 4]);
        let mut t = tst_log(2);
        t.bytes.drain(..FMT_LEN);
        b.bytes.extend(t.bytes);
        let (msgs, skipped, _) = read_all(&b.bytes);
        assert_eq!(values_of(&msgs), vec![0, 1]);
        assert_eq!(skipped, 0);
        let mut r = Reader::new(&b.bytes[..], "x");
        while r.next_raw().unwrap().is_some() {}
        assert!(!r.format_named("BAD").unwrap().decodable());
        assert!(r.format_named("TST").unwrap().decodable());
    }

    #[test]
    fn not_a_log_is_refused_with_the_file_named() {
        for (bytes, what) in [
            (&b""[..], "empty"),
            (&b"hello, this is a text file\n"[..], "no message header"),
        ] {
            let mut r = Reader::new(bytes, "notes.txt");
            let e = r.expect_dataflash(64).unwrap_err().to_string();
            assert!(e.contains("notes.txt") && e.contains(what), "{e}");
        }
        let ok = tst_log(1);
        let mut r = Reader::new(&ok.bytes[..], "ok.BIN");
        r.expect_dataflash(64).expect("a log");
    }
}
