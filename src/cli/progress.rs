//! The binary's listener for the library's long stages ([`terracover::progress`]):
//! progress bars (indicatif) when stderr is a terminal, nothing otherwise, so
//! scripts and logs see the same output as before. `TERRACOVER_PROGRESS=never`
//! turns the bars off on a terminal too.
//!
//! `TERRACOVER_TIMINGS=1` prints one line per stage to stderr when it ends,
//! terminal or not: `timing <stage> wall <s> cpu <s> rss <MB>` (cpu: user +
//! system seconds of the whole process during the stage, all threads; rss: the
//! process's peak resident set so far). scripts/bench-scale reads these lines.

use std::collections::HashMap;
use std::io::{IsTerminal, Write};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use terracover::progress::{set_sink, Sink};

/// Installs the listener for this process, if it has anything to do.
pub fn install() {
    let bars = std::io::stderr().is_terminal()
        && std::env::var("TERRACOVER_PROGRESS").map_or(true, |v| v != "never");
    let timings = std::env::var("TERRACOVER_TIMINGS").is_ok_and(|v| !v.is_empty() && v != "0");
    if bars || timings {
        set_sink(Some(Arc::new(Listener {
            multi: bars.then(|| MultiProgress::with_draw_target(ProgressDrawTarget::stderr())),
            timings,
            open: Mutex::new(HashMap::new()),
        })));
    }
}

struct Open {
    name: String,
    bar: Option<ProgressBar>,
    t0: Instant,
    cpu0: Duration,
}

struct Listener {
    multi: Option<MultiProgress>,
    timings: bool,
    open: Mutex<HashMap<u64, Open>>,
}

impl Sink for Listener {
    fn start(&self, id: u64, name: &str, total: u64) {
        let bar = self.multi.as_ref().map(|m| {
            let b = if total > 0 {
                ProgressBar::new(total).with_style(
                    ProgressStyle::with_template(
                        "{msg:>18} [{bar:30}] {pos}/{len} ({elapsed}, ~{eta} left)",
                    )
                    .unwrap_or_else(|_| ProgressStyle::default_bar())
                    .progress_chars("#> "),
                )
            } else {
                let b = ProgressBar::new_spinner().with_style(
                    ProgressStyle::with_template("{msg:>18} {spinner} {elapsed}")
                        .unwrap_or_else(|_| ProgressStyle::default_spinner()),
                );
                b.enable_steady_tick(Duration::from_millis(120));
                b
            };
            let b = m.add(b);
            b.set_message(name.to_string());
            b
        });
        let mut open = self.open.lock().unwrap_or_else(|e| e.into_inner());
        open.insert(
            id,
            Open {
                name: name.to_string(),
                bar,
                t0: Instant::now(),
                cpu0: usage().0,
            },
        );
    }

    fn advance(&self, id: u64, done: u64) {
        let open = self.open.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(b) = open.get(&id).and_then(|o| o.bar.as_ref()) {
            b.set_position(done);
        }
    }

    fn finish(&self, id: u64) {
        let Some(o) = self
            .open
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .remove(&id)
        else {
            return;
        };
        if let Some(b) = &o.bar {
            b.finish_and_clear();
        }
        if self.timings {
            let (cpu, rss) = usage();
            let line = format!(
                "timing {} wall {:.3} cpu {:.3} rss {:.0}\n",
                o.name.replace(' ', "_"),
                o.t0.elapsed().as_secs_f64(),
                cpu.saturating_sub(o.cpu0).as_secs_f64(),
                rss as f64 / 1e6
            );
            match &self.multi {
                Some(m) => m.suspend(|| eprint!("{line}")),
                None => {
                    let _ = std::io::stderr().write_all(line.as_bytes());
                }
            }
        }
    }
}

/// CPU time (user + system) of the process so far, and its peak RSS in bytes.
#[cfg(unix)]
fn usage() -> (Duration, u64) {
    // SAFETY: getrusage only writes the struct we pass.
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    if unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut ru) } != 0 {
        return (Duration::ZERO, 0);
    }
    let tv = |t: libc::timeval| Duration::new(t.tv_sec as u64, t.tv_usec as u32 * 1000);
    (
        tv(ru.ru_utime) + tv(ru.ru_stime),
        ru.ru_maxrss as u64 * 1024, // kilobytes on Linux
    )
}

#[cfg(not(unix))]
fn usage() -> (Duration, u64) {
    (Duration::ZERO, 0)
}
