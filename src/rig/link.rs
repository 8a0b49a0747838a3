//! The in-process link: a thread that owns a [`SimRig`] and answers the engine's messages
//! through the engine's [`RigSink`], exactly as a network rig would (hello, arm, accepted,
//! result, stopped). A `stop` is seen at once: [`RigLink::send`] raises a flag the running
//! motion's pacer reads, before queueing the message.

use super::protocol::ToRig;
use super::sim::{Pace, SimRig};
use super::{RigEvent, RigLink, RigSink};
use crate::bat::SensorSettings;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Sender, channel};

enum Job {
    Msg(ToRig),
    Sensor(SensorSettings),
}

/// The simulated rig, in process. See the module docs.
pub struct SimLink {
    tx: Option<Sender<Job>>,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl SimLink {
    /// Greets and arms the rig in the caller's thread (in process there is nothing to wait
    /// for), then starts its thread; returns the link and the rig's `hello`.
    pub fn spawn_greeted(
        mut rig: SimRig,
        sink: RigSink,
    ) -> Result<(Self, super::protocol::RigHello), String> {
        let hello = rig.greet();
        Ok((Self::spawn(rig, sink)?, hello))
    }

    /// Starts the rig's thread; its replies go to `sink`.
    pub fn spawn(mut rig: SimRig, sink: RigSink) -> Result<Self, String> {
        let (tx, rx) = channel::<Job>();
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let thread = crate::compute::spawn("sim-rig", move || {
            while let Ok(job) = rx.recv() {
                match job {
                    Job::Sensor(s) => rig.set_sensor(s),
                    Job::Msg(msg) => {
                        if matches!(msg, ToRig::Stop(_)) {
                            flag.store(false, Ordering::SeqCst);
                        }
                        // In process the modelled time passes at once; a stop raised while
                        // the motion is computed halts it at its next stretch.
                        let mut pace = |_secs: f64| {
                            if flag.load(Ordering::SeqCst) {
                                Pace::Stopped(0.0)
                            } else {
                                Pace::Elapsed
                            }
                        };
                        rig.handle(&msg, &mut |f| sink(RigEvent::Frame(f)), &mut pace);
                    }
                }
            }
        })
        .map_err(|e| format!("cannot start the simulated rig's thread: {e}"))?;
        Ok(Self {
            tx: Some(tx),
            stop,
            thread: Some(thread),
        })
    }

    /// Follow the console's sensor settings (`set rate/noise/angle_noise`).
    pub fn set_sensor(&mut self, s: SensorSettings) -> Result<(), String> {
        self.tx
            .as_ref()
            .ok_or("the simulated rig is closed")?
            .send(Job::Sensor(s))
            .map_err(|_| "the simulated rig's thread has ended".to_string())
    }
}

impl RigLink for SimLink {
    fn send(&mut self, msg: ToRig) -> Result<(), String> {
        if matches!(msg, ToRig::Stop(_)) {
            self.stop.store(true, Ordering::SeqCst);
        }
        self.tx
            .as_ref()
            .ok_or("the simulated rig is closed")?
            .send(Job::Msg(msg))
            .map_err(|_| "the simulated rig's thread has ended".to_string())
    }

    fn address(&self) -> String {
        "in process".into()
    }

    fn close(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        self.tx = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for SimLink {
    fn drop(&mut self) {
        self.close();
    }
}
