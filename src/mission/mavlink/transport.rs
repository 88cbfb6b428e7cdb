//! Links a ground station talks over: UDP (in/out) and TCP, std only.
//!
//! `udpout:HOST:PORT` sends to the vehicle from an ephemeral port (the
//! vehicle learns our address from our first packet); `udpin:HOST:PORT`
//! listens and replies to whoever spoke last; `tcp:HOST:PORT` connects.
//! Serial is not built in: use a MAVLink router's UDP port instead.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream, ToSocketAddrs, UdpSocket};
use std::time::Duration;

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
        Endpoint::Serial { device, .. } => Err(MissionError::SerialUnsupported {
            device: device.clone(),
        }),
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
        for bad in ["udpout:host", "ftp:a:1", "tcp:a:99999", "nothing"] {
            assert!(Endpoint::parse(bad).is_err(), "{bad}");
        }
    }
}
