//! Links a ground station talks over: UDP (in/out) and TCP, std only.
//!
//! `udpout:HOST:PORT` sends to the vehicle from an ephemeral port (the
//! vehicle learns our address from our first packet); `udpin:HOST:PORT`
//! listens and replies to whoever spoke last; `tcp:HOST:PORT` connects;
//! `serial:DEVICE:BAUD` opens a serial port (8N1, no flow control), e.g. a
//! telemetry radio or the autopilot's USB port.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream, ToSocketAddrs, UdpSocket};
use std::time::{Duration, Instant};

use super::frame::{parse_all, Frame, Parser};
use crate::mission::MissionError;

/// Where to connect, parsed from `--connect`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Endpoint {
    UdpOut(String),
    UdpIn(String),
    Tcp(String),
    Serial { device: String, baud: u32 },
}

impl Endpoint {
    /// Parses `udpout:HOST:PORT`, `udpin:HOST:PORT`, `tcp:HOST:PORT` or
    /// `serial:DEVICE:BAUD` (also accepting MAVSDK-style `udpout://`).
    pub fn parse(s: &str) -> Result<Endpoint, MissionError> {
        let bad = |why: &str| MissionError::BadConnect {
            spec: s.to_string(),
            why: why.to_string(),
        };
        let (scheme, rest) = s
            .split_once(':')
            .ok_or_else(|| bad("expected SCHEME:ADDRESS"))?;
        let rest = rest.trim_start_matches("//");
        let host_port = |r: &str| -> Result<String, MissionError> {
            let (h, p) = r
                .rsplit_once(':')
                .ok_or_else(|| bad("expected HOST:PORT"))?;
            if h.is_empty() {
                return Err(bad("empty host"));
            }
            p.parse::<u16>()
                .map_err(|_| bad("the port must be a number 0–65535"))?;
            Ok(r.to_string())
        };
        match scheme {
            "udpout" | "udp-out" => Ok(Endpoint::UdpOut(host_port(rest)?)),
            "udpin" | "udp" | "udp-in" => Ok(Endpoint::UdpIn(host_port(rest)?)),
            "tcp" => Ok(Endpoint::Tcp(host_port(rest)?)),
            "serial" => {
                let (dev, baud) = rest
                    .rsplit_once(':')
                    .ok_or_else(|| bad("expected serial:DEVICE:BAUD"))?;
                let baud = baud
                    .parse()
                    .map_err(|_| bad("the baud rate must be a number"))?;
                Ok(Endpoint::Serial {
                    device: dev.to_string(),
                    baud,
                })
            }
            _ => Err(bad("the scheme must be udpout, udpin, tcp or serial")),
        }
    }
}

impl std::fmt::Display for Endpoint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Endpoint::UdpOut(a) => write!(f, "udpout:{a}"),
            Endpoint::UdpIn(a) => write!(f, "udpin:{a}"),
            Endpoint::Tcp(a) => write!(f, "tcp:{a}"),
            Endpoint::Serial { device, baud } => write!(f, "serial:{device}:{baud}"),
        }
    }
}

/// A byte link that yields MAVLink frames.
pub trait Link {
    fn send(&mut self, bytes: &[u8]) -> std::io::Result<()>;
    /// Waits up to `timeout` for frames; returns what arrived (maybe none).
    fn recv(&mut self, timeout: Duration) -> std::io::Result<Vec<Frame>>;
    /// The clock the ground station's timeouts run on. Real links keep the
    /// wall clock. An in-memory link (a test, a fuzz target) may keep virtual
    /// time instead, which its `recv` moves on by the timeout when it has
    /// nothing to deliver, so timeouts cost no real waiting; `recv` must then
    /// never return empty without moving it on.
    fn now(&self) -> Instant {
        Instant::now()
    }
}

/// UDP: one datagram is parsed on its own (a broken one cannot stall the next).
pub struct UdpLink {
    sock: UdpSocket,
    peer: Option<SocketAddr>,
    /// udpin: follow the address of whoever sends to us.
    learn_peer: bool,
}

/// TCP: a stream, parsed incrementally.
pub struct TcpLink {
    stream: TcpStream,
    parser: Parser,
}

fn resolve(addr: &str, ep: &Endpoint) -> Result<SocketAddr, MissionError> {
    addr.to_socket_addrs()
        .ok()
        .and_then(|mut a| a.next())
        .ok_or_else(|| MissionError::BadConnect {
            spec: ep.to_string(),
            why: format!("cannot resolve {addr}"),
        })
}

/// Serial: a byte stream like TCP, parsed incrementally.
pub struct SerialLink {
    port: Box<dyn serialport::SerialPort>,
    parser: Parser,
}

fn open_serial(ep: &Endpoint, device: &str, baud: u32) -> Result<Box<dyn Link>, MissionError> {
    if baud == 0 {
        return Err(MissionError::BadConnect {
            spec: ep.to_string(),
            why: "the baud rate must be positive (57600 for most telemetry radios, 115200 for USB)"
                .into(),
        });
    }
    if !std::path::Path::new(device).exists() {
        return Err(MissionError::BadConnect {
            spec: ep.to_string(),
            why: format!("no such serial device {device} (is the radio or autopilot plugged in? ls /dev/ttyUSB* /dev/ttyACM*)"),
        });
    }
    let port = serialport::new(device, baud)
        .data_bits(serialport::DataBits::Eight)
        .parity(serialport::Parity::None)
        .stop_bits(serialport::StopBits::One)
        .flow_control(serialport::FlowControl::None)
        .timeout(Duration::from_millis(100))
        .open()
        .map_err(|e| {
            let source = match e.kind() {
                serialport::ErrorKind::Io(kind) => std::io::Error::new(kind, e.description),
                _ => std::io::Error::other(e.description),
            };
            MissionError::Io {
                what: format!("opening serial device {device} at {baud} baud (in use by another program, or no permission? add yourself to the dialout group)"),
                source,
            }
        })?;
    Ok(Box::new(SerialLink {
        port,
        parser: Parser::new(),
    }))
}

/// Opens the link named by `ep`.
pub fn open(ep: &Endpoint) -> Result<Box<dyn Link>, MissionError> {
    let io = |e: std::io::Error| MissionError::Io {
        what: format!("opening {ep}"),
        source: e,
    };
    match ep {
        Endpoint::UdpOut(a) => {
            let peer = resolve(a, ep)?;
            let local = if peer.is_ipv4() {
                "0.0.0.0:0"
            } else {
                "[::]:0"
            };
            let sock = UdpSocket::bind(local).map_err(io)?;
            Ok(Box::new(UdpLink {
                sock,
                peer: Some(peer),
                learn_peer: false,
            }))
        }
        Endpoint::UdpIn(a) => {
            let addr = resolve(a, ep)?;
            let sock = UdpSocket::bind(addr).map_err(io)?;
            Ok(Box::new(UdpLink {
                sock,
                peer: None,
                learn_peer: true,
            }))
        }
        Endpoint::Tcp(a) => {
            let addr = resolve(a, ep)?;
            let stream = TcpStream::connect_timeout(&addr, Duration::from_secs(5)).map_err(io)?;
            stream.set_nodelay(true).map_err(io)?;
            Ok(Box::new(TcpLink {
                stream,
                parser: Parser::new(),
            }))
        }
        Endpoint::Serial { device, baud } => open_serial(ep, device, *baud),
    }
}

impl Link for UdpLink {
    fn send(&mut self, bytes: &[u8]) -> std::io::Result<()> {
        match self.peer {
            Some(p) => self.sock.send_to(bytes, p).map(|_| ()),
            // udpin before anyone spoke: nothing to send to yet.
            None => Ok(()),
        }
    }

    fn recv(&mut self, timeout: Duration) -> std::io::Result<Vec<Frame>> {
        self.sock
            .set_read_timeout(Some(timeout.max(Duration::from_millis(1))))?;
        let mut buf = [0u8; 2048];
        let mut out = Vec::new();
        loop {
            match self.sock.recv_from(&mut buf) {
                Ok((n, from)) => {
                    if self.learn_peer {
                        self.peer = Some(from);
                    }
                    out.extend(parse_all(&buf[..n]));
                    // Drain whatever else is already queued, without waiting.
                    self.sock.set_nonblocking(true)?;
                    let more = self.sock.recv_from(&mut buf);
                    self.sock.set_nonblocking(false)?;
                    match more {
                        Ok((n, from)) => {
                            if self.learn_peer {
                                self.peer = Some(from);
                            }
                            out.extend(parse_all(&buf[..n]));
                            continue;
                        }
                        Err(_) => return Ok(out),
                    }
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) =>
                {
                    return Ok(out)
                }
                // ICMP port unreachable on a connected-ish socket: the peer
                // is not (yet) there; treat as silence.
                Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused => return Ok(out),
                Err(e) => return Err(e),
            }
        }
    }
}

impl Link for TcpLink {
    fn send(&mut self, bytes: &[u8]) -> std::io::Result<()> {
        self.stream.write_all(bytes)
    }

    fn recv(&mut self, timeout: Duration) -> std::io::Result<Vec<Frame>> {
        self.stream
            .set_read_timeout(Some(timeout.max(Duration::from_millis(1))))?;
        let mut buf = [0u8; 4096];
        match self.stream.read(&mut buf) {
            Ok(0) => {
                return Err(std::io::Error::new(
                    std::io::ErrorKind::UnexpectedEof,
                    "the TCP peer closed the connection",
                ))
            }
            Ok(n) => self.parser.push(&buf[..n]),
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) => {}
            Err(e) => return Err(e),
        }
        Ok(std::iter::from_fn(|| self.parser.next_frame()).collect())
    }
}

impl Link for SerialLink {
    fn send(&mut self, bytes: &[u8]) -> std::io::Result<()> {
        // Into the kernel's tty buffer; no tcdrain, which would wait for the
        // bytes to leave the wire.
        self.port.write_all(bytes)
    }

    fn recv(&mut self, timeout: Duration) -> std::io::Result<Vec<Frame>> {
        self.port
            .set_timeout(timeout.max(Duration::from_millis(1)))
            .map_err(std::io::Error::other)?;
        let mut buf = [0u8; 4096];
        match self.port.read(&mut buf) {
            // A tty read of 0 bytes is a timeout, not an end of stream.
            Ok(n) => self.parser.push(&buf[..n]),
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock
                        | std::io::ErrorKind::TimedOut
                        | std::io::ErrorKind::Interrupted
                ) => {}
            Err(e) => return Err(e),
        }
        Ok(std::iter::from_fn(|| self.parser.next_frame()).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_endpoints() {
        assert_eq!(
            Endpoint::parse("udpout:127.0.0.1:14551").unwrap(),
            Endpoint::UdpOut("127.0.0.1:14551".into())
        );
        assert_eq!(
            Endpoint::parse("udpin://0.0.0.0:14550").unwrap(),
            Endpoint::UdpIn("0.0.0.0:14550".into())
        );
        assert_eq!(
            Endpoint::parse("serial:/dev/ttyACM0:57600").unwrap(),
            Endpoint::Serial {
                device: "/dev/ttyACM0".into(),
                baud: 57600
            }
        );
        for bad in [
            "udpout:host",
            "ftp:a:1",
            "tcp:a:99999",
            "nothing",
            "serial:/dev/ttyUSB0",
            "serial:/dev/ttyUSB0:fast",
        ] {
            assert!(Endpoint::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn a_missing_serial_device_is_bad_input_naming_it() {
        let ep = Endpoint::parse("serial:/dev/terracover-no-such-tty:57600").unwrap();
        let err = open(&ep).err().expect("no such device");
        assert!(err.is_input(), "{err}");
        let msg = err.to_string();
        assert!(msg.contains("/dev/terracover-no-such-tty"), "{msg}");
        assert!(msg.contains("no such serial device"), "{msg}");
    }

    #[test]
    fn a_zero_baud_rate_is_bad_input() {
        let ep = Endpoint::parse("serial:/dev/null:0").unwrap();
        assert!(open(&ep).err().expect("bad baud").is_input());
    }
}
