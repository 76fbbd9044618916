//! The live hand: a bus reader mirrored into the hand each frame, the contacts of its pose found
//! by a worker thread that keeps the active cloud's KD tree, and recording what it reads.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, Sender};
use std::time::Instant;

use tactile_core::PointCloud;
use tactile_core::hand::Tip;
use tactile_core::hand::contacts::{self, Object, Pad};
use tactile_core::hand::recording::{Metadata, Recording, WristPose};
use tactile_core::hand::{ActuatorMap, ActuatorUnits, RobotModel};
use tactile_core::live::TicksRecorder;
use tactile_core::live::{BusConfig, BusReader, BusSample, LinkEvent, LinkState, LinkStatus};
use tactile_core::texture::Neighbourhoods;

use crate::hand_view::{ContactSearch, contacts_of};

/// Seconds of samples kept for the live plot.
const HISTORY_S: f64 = 10.0;

/// How long after it was read each sample was put into a frame.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Latency {
    /// The last frame's, milliseconds.
    pub last_ms: f64,
    /// Mean over every frame so far, milliseconds.
    pub mean_ms: f64,
    /// Largest so far, milliseconds.
    pub max_ms: f64,
    /// Frames that showed a new sample.
    pub frames: u64,
}

impl Latency {
    fn add(&mut self, ms: f64) {
        self.frames += 1;
        self.last_ms = ms;
        self.mean_ms += (ms - self.mean_ms) / self.frames as f64;
        self.max_ms = self.max_ms.max(ms);
    }
}

/// A connection to the hand.
pub struct LiveSession {
    /// The port it reads.
    pub port: String,
    reader: BusReader,
    /// The link's last status.
    pub status: LinkStatus,
    /// The newest sample.
    pub latest: Option<BusSample>,
    /// The last ten seconds of samples, for the plot.
    pub history: VecDeque<(f64, [u32; 8])>,
    /// The recording being written, if any.
    pub recording: Option<TicksRecorder>,
    /// Read-to-frame latency.
    pub latency: Latency,
    /// Samples taken into frames (the newest of each frame).
    shown: Option<Instant>,
    worker: Option<ContactWorker>,
}

impl LiveSession {
    /// Starts reading the RH8D's bus at `port` (protocol 1.0, 1 Mbaud, IDs 30, 31..38).
    pub fn connect(port: &str) -> LiveSession {
        LiveSession {
            port: port.to_owned(),
            reader: BusReader::start(BusConfig::rh8d(port), None),
            status: LinkStatus::connecting(),
            latest: None,
            history: VecDeque::new(),
            recording: None,
            latency: Latency::default(),
            shown: None,
            worker: None,
        }
    }

    /// Takes the events that arrived; every sample goes to the recording. `Err` when the
    /// recording could not be written (it is then stopped, what was flushed kept).
    pub fn poll(&mut self) -> Result<(), String> {
        let mut failed = None;
        for event in self.reader.try_events() {
            match event {
                LinkEvent::Status(s) => self.status = s,
                LinkEvent::Sample(s) => {
                    if let Some(r) = self.recording.as_mut()
                        && let Err(e) = r.push(s.time_s, &s.ticks)
                    {
                        failed = Some(e.to_string());
                    }
                    self.history.push_back((s.time_s, s.ticks));
                    self.latest = Some(s);
                }
            }
        }
        while self
            .history
            .front()
            .zip(self.history.back())
            .is_some_and(|(a, b)| b.0 - a.0 > HISTORY_S)
        {
            self.history.pop_front();
        }
        // The newest sample goes into this frame: how long after it was read.
        if let Some(s) = &self.latest
            && self.shown != Some(s.at)
        {
            self.shown = Some(s.at);
            self.latency.add(s.at.elapsed().as_secs_f64() * 1e3);
        }
        match failed {
            Some(e) => {
                self.recording = None;
                Err(e)
            }
            None => Ok(()),
        }
    }

    /// Starts recording to `path` with `metadata` (units ticks; flushed as it goes).
    pub fn start_recording(&mut self, path: &Path, metadata: Metadata) -> Result<(), String> {
        let r = TicksRecorder::create(path, metadata).map_err(|e| e.to_string())?;
        self.recording = Some(r);
        Ok(())
    }

    /// Finishes the recording: its path, renamed from the partial file.
    pub fn stop_recording(&mut self) -> Option<Result<PathBuf, String>> {
        let r = self.recording.take()?;
        Some(r.finish().map_err(|e| e.to_string()))
    }

    /// True while the first sample, or the contacts of the newest pose, are still to come (and
    /// the link is not known to be down).
    pub fn waiting(&self) -> bool {
        let down = matches!(self.status.state, LinkState::Lost | LinkState::Stopped);
        !down && (self.latest.is_none() || self.worker.as_ref().is_some_and(|w| w.pending))
    }

    /// Where the recording is being written, if one is.
    pub fn recording_partial(&self) -> Option<&Path> {
        self.recording.as_ref().map(|r| r.partial())
    }

    /// The newest values as actuator values in radians, each clamped into its range for
    /// drawing, with the indices of those that were outside it.
    pub fn actuators_rad(&self, map: &ActuatorMap) -> Option<([f64; 8], Vec<usize>)> {
        let s = self.latest?;
        let mut outside = Vec::new();
        let rad = std::array::from_fn(|k| {
            let raw = f64::from(s.ticks[k]);
            match map.to_joint(k, raw, ActuatorUnits::Ticks) {
                Ok(q) => q,
                Err(_) => {
                    outside.push(k);
                    let clamped = map.clamp(k, raw, ActuatorUnits::Ticks);
                    map.to_joint(k, clamped, ActuatorUnits::Ticks)
                        .unwrap_or(0.0)
                }
            }
        });
        Some((rad, outside))
    }

    /// Asks for the contacts of the newest pose against `cloud` (`cloud_id` names it) at
    /// `wrist`, and returns any result that arrived. The worker keeps the cloud's KD tree and
    /// always answers the newest request.
    #[allow(clippy::too_many_arguments)]
    pub fn contacts(
        &mut self,
        model: &RobotModel,
        map: &ActuatorMap,
        tips: &[Tip],
        cloud: &Arc<PointCloud>,
        cloud_id: u64,
        wrist: WristPose,
        waker: impl Fn() + Send + 'static,
    ) -> Option<Result<ContactSearch, String>> {
        if self.worker.as_ref().is_none_or(|w| w.cloud_id != cloud_id) {
            self.worker = Some(ContactWorker::start(
                model.clone(),
                contacts::pads_for(model, tips),
                cloud.clone(),
                cloud_id,
                waker,
            ));
        }
        let worker = self.worker.as_mut()?;
        if let Some(s) = &self.latest {
            // Values outside their range are placed at the limit (and said so in the panel).
            let ticks = std::array::from_fn(|k| {
                map.clamp(k, f64::from(s.ticks[k]), ActuatorUnits::Ticks)
                    .round()
                    .max(0.0) as u32
            });
            let request = (ticks, wrist);
            if worker.asked != Some(request) {
                worker.asked = Some(request);
                worker.pending = worker.requests.send(request).is_ok();
            }
        }
        let result = worker.results.try_iter().last();
        if result.is_some() {
            // The worker answers the newest request it has; a newer one is still on its way
            // only when asked after this result was made, which the next frame collects.
            worker.pending = false;
        }
        result
    }
}

impl Drop for LiveSession {
    /// A session dropped while recording still finishes its file.
    fn drop(&mut self) {
        if let Some(r) = self.recording.take() {
            let _ = r.finish();
        }
    }
}

/// A pose to place: raw ticks and the wrist.
type Request = ([u32; 8], WristPose);

/// A thread with the active cloud's KD tree, finding the contacts of the newest pose it is sent.
struct ContactWorker {
    cloud_id: u64,
    requests: Sender<Request>,
    results: Receiver<Result<ContactSearch, String>>,
    asked: Option<Request>,
    /// A request is out and its answer has not come back.
    pending: bool,
}

impl ContactWorker {
    fn start(
        model: RobotModel,
        pads: Vec<Pad>,
        cloud: Arc<PointCloud>,
        cloud_id: u64,
        waker: impl Fn() + Send + 'static,
    ) -> ContactWorker {
        let (requests, inbox) = std::sync::mpsc::channel::<Request>();
        let (outbox, results) = std::sync::mpsc::channel();
        // The thread ends when the session drops its sender.
        let _ = std::thread::Builder::new()
            .name("live-contacts".to_owned())
            .spawn(move || {
                let search = match Neighbourhoods::build(cloud.positions(), 32) {
                    Ok(s) => s,
                    Err(e) => {
                        let _ = outbox.send(Err(e.to_string()));
                        return;
                    }
                };
                let object = Object::geometric(&cloud, &search);
                while let Ok(mut request) = inbox.recv() {
                    // Only the newest pose matters.
                    while let Ok(newer) = inbox.try_recv() {
                        request = newer;
                    }
                    let recording = pose_recording(&request);
                    let found = contacts_of(&model, &pads, &cloud, &search, &object, &recording);
                    if outbox.send(found).is_err() {
                        return;
                    }
                    waker();
                }
            });
        ContactWorker {
            cloud_id,
            requests,
            results,
            asked: None,
            pending: false,
        }
    }
}

/// A one-sample recording in ticks of a live pose.
fn pose_recording((ticks, wrist): &Request) -> Recording {
    Recording::one_pose(
        Metadata {
            version: tactile_core::hand::recording::FORMAT_VERSION,
            units: ActuatorUnits::Ticks,
            hand: tactile_core::hand::recording::HandSide::Right,
            cloud: String::new(),
            fingers: 5,
            t_cloud_wrist: *wrist,
            joints: Vec::new(),
        },
        ticks.map(f64::from),
    )
}
