//! Progress and timing of long work, reported to whoever listens.
//!
//! The library never prints: its long stages (DEM reading, the XYZ fit,
//! planning, the analysis) open a [`Stage`] and count units of work on it.
//! A binary installs a [`Sink`] once ([`set_sink`]) to draw a progress bar or
//! log timings; with none installed, every call is a cheap no-op (one atomic
//! load). A global sink, rather than a parameter on every function, keeps the
//! planning and analysis signatures unchanged for their many callers.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, RwLock};

/// What listens to the stages. Called from any thread, hence `Send + Sync`.
pub trait Sink: Send + Sync {
    /// A stage begins; `total` units of work are expected (0: unknown).
    fn start(&self, id: u64, name: &str, total: u64);
    /// `done` of the stage's units are complete (monotonic, may skip).
    fn advance(&self, id: u64, done: u64);
    /// The stage ended (also on an early return or an error).
    fn finish(&self, id: u64);
}

static INSTALLED: AtomicBool = AtomicBool::new(false);
static SINK: RwLock<Option<Arc<dyn Sink>>> = RwLock::new(None);
static NEXT_ID: AtomicU64 = AtomicU64::new(1);

/// Installs `sink` for the whole process (None removes it).
pub fn set_sink(sink: Option<Arc<dyn Sink>>) {
    let mut g = SINK.write().unwrap_or_else(|e| e.into_inner());
    INSTALLED.store(sink.is_some(), Ordering::Release);
    *g = sink;
}

fn sink() -> Option<Arc<dyn Sink>> {
    if !INSTALLED.load(Ordering::Acquire) {
        return None;
    }
    SINK.read().unwrap_or_else(|e| e.into_inner()).clone()
}

/// One stage of long work; reports its end when dropped.
pub struct Stage {
    id: u64,
    sink: Option<Arc<dyn Sink>>,
    done: AtomicU64,
}

impl Stage {
    /// Opens a stage of `total` units (0: a span without a count).
    pub fn new(name: &str, total: u64) -> Stage {
        let sink = sink();
        let id = NEXT_ID.fetch_add(1, Ordering::Relaxed);
        if let Some(s) = &sink {
            s.start(id, name, total);
        }
        Stage {
            id,
            sink,
            done: AtomicU64::new(0),
        }
    }

    /// `n` more units are complete (callable from worker threads).
    pub fn inc(&self, n: u64) {
        if let Some(s) = &self.sink {
            let d = self.done.fetch_add(n, Ordering::Relaxed) + n;
            s.advance(self.id, d);
        }
    }

    /// The stage's count is now `done` (for work counted by a callback of its own).
    pub fn set(&self, done: u64) {
        if let Some(s) = &self.sink {
            self.done.store(done, Ordering::Relaxed);
            s.advance(self.id, done);
        }
    }

    /// Whether anyone listens (to skip counting work that costs something).
    pub fn observed(&self) -> bool {
        self.sink.is_some()
    }
}

impl Drop for Stage {
    fn drop(&mut self) {
        if let Some(s) = &self.sink {
            s.finish(self.id);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    #[derive(Default)]
    struct Log(Mutex<Vec<String>>);

    impl Sink for Log {
        fn start(&self, id: u64, name: &str, total: u64) {
            self.0
                .lock()
                .unwrap()
                .push(format!("{id} start {name} {total}"));
        }
        fn advance(&self, id: u64, done: u64) {
            self.0.lock().unwrap().push(format!("{id} at {done}"));
        }
        fn finish(&self, id: u64) {
            self.0.lock().unwrap().push(format!("{id} end"));
        }
    }

    #[test]
    fn a_stage_reports_start_counts_and_end_to_the_sink() {
        let log = Arc::new(Log::default());
        set_sink(Some(log.clone()));
        {
            let s = Stage::new("unit-test stage", 3);
            assert!(s.observed());
            s.inc(1);
            s.inc(2);
        }
        set_sink(None);
        // Other tests may open stages meanwhile: keep only this one's events.
        let got = log.0.lock().unwrap().clone();
        let start = got
            .iter()
            .find(|e| e.ends_with(" start unit-test stage 3"))
            .expect("start seen");
        let id = start.split(' ').next().unwrap().to_string();
        let mine: Vec<&str> = got
            .iter()
            .filter_map(|e| e.strip_prefix(&format!("{id} ")))
            .collect();
        assert_eq!(mine, ["start unit-test stage 3", "at 1", "at 3", "end"]);
        assert!(!Stage::new("after removal", 1).observed());
    }
}
