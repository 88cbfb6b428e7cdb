//! A background thread where the newest request wins: before each job it
//! drains its queue and does only the last request, so a slider dragged
//! faster than jobs finish never builds a backlog.

use std::sync::mpsc::{self, Receiver, Sender};

/// One worker thread taking `Req`s and answering `Out`s; it ends when this
/// is dropped.
pub struct Latest<Req, Out> {
    tx: Sender<Req>,
    rx: Receiver<Out>,
}

impl<Req: Send + 'static, Out: Send + 'static> Latest<Req, Out> {
    /// Starts the thread `name` running `job` (which may keep state between
    /// jobs, such as a cache).
    pub fn spawn(
        name: &str,
        mut job: impl FnMut(Req) -> Out + Send + 'static,
    ) -> std::io::Result<Latest<Req, Out>> {
        let (tx, jobs) = mpsc::channel::<Req>();
        let (done, rx) = mpsc::channel();
        std::thread::Builder::new()
            .name(name.into())
            .spawn(move || {
                while let Ok(mut req) = jobs.recv() {
                    while let Ok(newer) = jobs.try_recv() {
                        req = newer;
                    }
                    if done.send(job(req)).is_err() {
                        break;
                    }
                }
            })?;
        Ok(Latest { tx, rx })
    }

    pub fn send(&self, req: Req) {
        // The worker only stops when we are dropped, so this cannot fail
        // while we hold it; a failed send would only mean no answer.
        let _ = self.tx.send(req);
    }

    /// Blocks up to `timeout` for an answer; then as [`Latest::newest`].
    pub fn wait(&self, timeout: std::time::Duration) -> Option<Out> {
        let first = self.rx.recv_timeout(timeout).ok()?;
        Some(self.newest().unwrap_or(first))
    }

    /// The newest finished answer, skipping older ones.
    pub fn newest(&self) -> Option<Out> {
        let mut last = None;
        while let Ok(out) = self.rx.try_recv() {
            last = Some(out);
        }
        last
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn answers_and_skips_queued_requests() {
        let w = Latest::spawn("test-worker", |x: u32| {
            std::thread::sleep(std::time::Duration::from_millis(20));
            x * 2
        })
        .expect("spawn");
        for x in 0..10 {
            w.send(x);
        }
        // The last request is always answered; the ones queued behind a
        // running job are skipped, so fewer than 10 answers come back.
        let mut seen = Vec::new();
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(10);
        while seen.last() != Some(&18) && std::time::Instant::now() < deadline {
            while let Ok(v) = w.rx.try_recv() {
                seen.push(v);
            }
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        assert_eq!(seen.last(), Some(&18), "answers: {seen:?}");
        assert!(seen.len() < 10, "nothing was skipped: {seen:?}");
        assert!(
            seen.windows(2).all(|p| p[0] < p[1]),
            "out of order: {seen:?}"
        );
    }
}
