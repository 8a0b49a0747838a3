//! Is anyone still reading stdout? `swinglab pitch table dlr-pitcher | head -3` gets its row
//! after a second, then `head` exits; the table would only find out at its next write, after
//! solving the next row (seconds, in exact mode tens of seconds). On Unix, poll(2) reports
//! POLLERR on the write end of a pipe whose read end is closed, so a watcher thread can stop
//! the work as soon as the reader has gone.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

/// How often the watcher looks at stdout.
const POLL_INTERVAL: Duration = Duration::from_millis(100);

/// A thread that sets `cancel` when stdout's reader has gone; it ends when dropped.
pub struct ReaderWatch {
    stop: Arc<AtomicBool>,
    gone: Arc<AtomicBool>,
    handle: Option<JoinHandle<()>>,
}

impl ReaderWatch {
    /// Watch stdout; when its reader goes away, set `cancel` (and [`ReaderWatch::gone`]).
    pub fn start(cancel: Arc<AtomicBool>) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let gone = Arc::new(AtomicBool::new(false));
        let (s, g) = (stop.clone(), gone.clone());
        let handle = std::thread::Builder::new()
            .name("stdout-reader-watch".into())
            .spawn(move || {
                while !s.load(Ordering::Relaxed) {
                    if reader_gone(POLL_INTERVAL) {
                        g.store(true, Ordering::Relaxed);
                        cancel.store(true, Ordering::Relaxed);
                        return;
                    }
                }
            })
            .ok();
        Self { stop, gone, handle }
    }

    /// Has the reader of stdout gone away?
    pub fn gone(&self) -> bool {
        self.gone.load(Ordering::Relaxed)
    }
}

impl Drop for ReaderWatch {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// Wait up to `timeout` for stdout to report an error or hang-up (its reader gone); a regular
/// file or a terminal that is still there reports neither.
#[cfg(unix)]
fn reader_gone(timeout: Duration) -> bool {
    let mut fd = libc::pollfd {
        fd: libc::STDOUT_FILENO,
        events: 0, // POLLERR and POLLHUP are always reported
        revents: 0,
    };
    let ms = timeout.as_millis().min(i32::MAX as u128) as libc::c_int;
    // SAFETY: one valid pollfd, count 1
    let n = unsafe { libc::poll(&mut fd, 1, ms) };
    if n < 0 {
        // interrupted or refused: look again after the interval, without spinning
        std::thread::sleep(timeout);
        return false;
    }
    // POLLNVAL: stdout closed altogether, no write can succeed either
    n > 0 && fd.revents & (libc::POLLERR | libc::POLLHUP | libc::POLLNVAL) != 0
}

/// Elsewhere the work goes on until its next write fails.
#[cfg(not(unix))]
fn reader_gone(timeout: Duration) -> bool {
    std::thread::sleep(timeout);
    false
}
