//! The bus reader: a thread that reads the hand's eight present positions over its serial bus
//! (through `rustypot`) and sends each sample, with its timestamp, and every change of status.
//!
//! It opens the port, pings the main board and the eight actuators, and reads them all with one
//! SYNC READ where the bus answers it, else one READ DATA per ID, paced at the asked rate. A
//! read that fails (timeout, checksum, an ID that does not answer) is counted and named in the
//! status; after a second without a whole sample, or when the port goes away, it closes the
//! port and connects again. Nothing it does blocks its caller: events arrive on a channel.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, Sender, TryIter};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use rustypot::DynamixelProtocolHandler;
use serialport::SerialPort;

/// Dynamixel protocol version.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Protocol {
    /// Protocol 1.0 (the RH8D's).
    V1,
    /// Protocol 2.0.
    V2,
}

impl Protocol {
    /// From `1` or `2`.
    pub fn from_number(n: u8) -> Option<Protocol> {
        match n {
            1 => Some(Protocol::V1),
            2 => Some(Protocol::V2),
            _ => None,
        }
    }

    /// Present Position's control table address and length for this protocol's devices:
    /// 36, 2 bytes on protocol 1.0; 132, 4 bytes on protocol 2.0 (X and MX 2.0 series).
    pub fn present_position(self) -> (u8, u8) {
        match self {
            Protocol::V1 => (36, 2),
            Protocol::V2 => (132, 4),
        }
    }
}

/// How to reach the hand.
#[derive(Debug, Clone, PartialEq)]
pub struct BusConfig {
    /// Serial port path (`/dev/ttyUSB0`, `COM3`, a simulated hand's link).
    pub port: String,
    /// Baud rate (the RH8D: 1 000 000).
    pub baud: u32,
    /// Protocol version.
    pub protocol: Protocol,
    /// Bus IDs of the eight actuators, in the workbench's actuator order (RH8D: 31..38).
    pub ids: [u8; 8],
    /// The main board's ID, pinged at connection when given (RH8D: 30); it is not read.
    pub board_id: Option<u8>,
    /// Present Position's address and length in bytes (1..=4).
    pub position: (u8, u8),
    /// Samples per second to aim for.
    pub rate_hz: f64,
    /// How long to wait for one status packet.
    pub timeout: Duration,
}

impl BusConfig {
    /// The RH8D's bus at `port`: protocol 1.0, 1 Mbaud, IDs 30 and 31..38, 100 samples a second.
    pub fn rh8d(port: &str) -> BusConfig {
        BusConfig {
            port: port.to_owned(),
            baud: 1_000_000,
            protocol: Protocol::V1,
            ids: std::array::from_fn(|k| 31 + k as u8),
            board_id: Some(30),
            position: Protocol::V1.present_position(),
            rate_hz: 100.0,
            timeout: Duration::from_millis(20),
        }
    }
}

/// One reading of the eight actuators.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BusSample {
    /// When the last of the eight answers arrived.
    pub at: Instant,
    /// Seconds since the reader started.
    pub time_s: f64,
    /// The raw present positions, exactly as reported, in actuator order.
    pub ticks: [u32; 8],
}

/// How the positions are read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReadMode {
    /// One SYNC READ for the eight.
    Sync,
    /// One READ DATA per ID.
    OneByOne,
}

/// Where the link is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LinkState {
    /// Opening the port and pinging the IDs.
    Connecting,
    /// Reading.
    Connected(ReadMode),
    /// The link was lost; it connects again shortly.
    Lost,
    /// Stopped by its owner.
    Stopped,
}

/// The link's status.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkStatus {
    /// Where it is.
    pub state: LinkState,
    /// Samples per second over the last second.
    pub rate_hz: f64,
    /// Whole samples read since the start.
    pub samples: u64,
    /// Failed reads since the start.
    pub errors: u64,
    /// The last problem, in words (naming the port or the ID).
    pub last_error: Option<String>,
    /// IDs that did not answer the last ping.
    pub missing_ids: Vec<u8>,
}

impl LinkStatus {
    /// The status before anything happened: connecting, nothing read.
    pub fn connecting() -> LinkStatus {
        LinkStatus {
            state: LinkState::Connecting,
            rate_hz: 0.0,
            samples: 0,
            errors: 0,
            last_error: None,
            missing_ids: Vec::new(),
        }
    }
}

/// What the reader sends.
#[derive(Debug, Clone, PartialEq)]
pub enum LinkEvent {
    /// A sample.
    Sample(BusSample),
    /// A change of status (sent on every change and a few times a second while reading).
    Status(LinkStatus),
}

/// A running bus reader; dropping it stops it.
pub struct BusReader {
    stop: Arc<AtomicBool>,
    events: Receiver<LinkEvent>,
    thread: Option<JoinHandle<()>>,
}

impl BusReader {
    /// Starts reading; `wake` is called after every event is sent (a UI's repaint request).
    pub fn start(config: BusConfig, wake: Option<Box<dyn Fn() + Send>>) -> BusReader {
        let stop = Arc::new(AtomicBool::new(false));
        let (tx, events) = std::sync::mpsc::channel();
        let thread = {
            let stop = stop.clone();
            std::thread::Builder::new()
                .name("bus-reader".to_owned())
                .spawn(move || {
                    let mut link = Link {
                        config,
                        tx,
                        wake,
                        stop,
                        started: Instant::now(),
                        status: LinkStatus::connecting(),
                    };
                    link.run();
                })
                .ok()
        };
        BusReader {
            stop,
            events,
            thread,
        }
    }

    /// The events that have arrived, without waiting.
    pub fn try_events(&self) -> TryIter<'_, LinkEvent> {
        self.events.try_iter()
    }

    /// The next event, waiting at most `timeout`.
    pub fn next_event(&self, timeout: Duration) -> Option<LinkEvent> {
        self.events.recv_timeout(timeout).ok()
    }

    /// Asks the reader to stop; it closes the port within a read's timeout.
    pub fn request_stop(&self) {
        self.stop.store(true, Ordering::Relaxed);
    }

    /// Stops the reader and waits until its thread has closed the port.
    pub fn stop(mut self) {
        self.request_stop();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for BusReader {
    /// Asks the thread to stop without waiting for it (a UI drops the reader and carries on;
    /// the thread closes the port within a read's timeout). [`BusReader::stop`] waits.
    fn drop(&mut self) {
        self.request_stop();
    }
}

struct Link {
    config: BusConfig,
    tx: Sender<LinkEvent>,
    wake: Option<Box<dyn Fn() + Send>>,
    stop: Arc<AtomicBool>,
    started: Instant,
    status: LinkStatus,
}

/// A second without a whole sample loses the link.
const LOST_AFTER: Duration = Duration::from_secs(1);
/// Pause before connecting again.
const RETRY_AFTER: Duration = Duration::from_millis(300);

impl Link {
    fn send(&self, event: LinkEvent) {
        let _ = self.tx.send(event);
        if let Some(w) = &self.wake {
            w();
        }
    }

    fn send_status(&self) {
        self.send(LinkEvent::Status(self.status.clone()));
    }

    fn stopped(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }

    /// Sleeps up to `d`, waking early when asked to stop.
    fn pause(&self, d: Duration) {
        let until = Instant::now() + d;
        while !self.stopped() {
            let left = until.saturating_duration_since(Instant::now());
            if left.is_zero() {
                break;
            }
            std::thread::sleep(left.min(Duration::from_millis(20)));
        }
    }

    fn run(&mut self) {
        while !self.stopped() {
            self.status.state = LinkState::Connecting;
            self.send_status();
            match self.connect() {
                Some((mut port, io, mode)) => {
                    self.status.state = LinkState::Connected(mode);
                    self.status.missing_ids.clear();
                    self.send_status();
                    self.read_until_lost(port.as_mut(), &io, mode);
                }
                None => {
                    self.status.state = LinkState::Lost;
                    self.send_status();
                }
            }
            if self.stopped() {
                break;
            }
            self.pause(RETRY_AFTER);
        }
        self.status.state = LinkState::Stopped;
        self.send_status();
    }

    /// Opens the port, pings every ID and chooses how to read; `None` with the status saying why.
    fn connect(&mut self) -> Option<(Box<dyn SerialPort>, DynamixelProtocolHandler, ReadMode)> {
        let c = &self.config;
        let mut port = match serialport::new(&c.port, c.baud).timeout(c.timeout).open() {
            Ok(p) => p,
            Err(e) => {
                self.status.last_error = Some(format!("cannot open {}: {e}", c.port));
                return None;
            }
        };
        let io = match c.protocol {
            Protocol::V1 => DynamixelProtocolHandler::v1(),
            Protocol::V2 => DynamixelProtocolHandler::v2(),
        };
        let _ = port.clear(serialport::ClearBuffer::All);
        let mut missing = Vec::new();
        for id in c.board_id.iter().chain(&c.ids) {
            if self.stop.load(Ordering::Relaxed) {
                return None;
            }
            // A ping that fails on the way (a garbled answer) is tried once more.
            let answered = (0..2).any(|_| io.ping(port.as_mut(), *id).unwrap_or(false));
            if !answered {
                missing.push(*id);
            }
        }
        if !missing.is_empty() {
            let names: Vec<String> = missing.iter().map(u8::to_string).collect();
            self.status.last_error = Some(format!(
                "no answer on {} from ID {}",
                c.port,
                names.join(", ")
            ));
            self.status.missing_ids = missing;
            return None;
        }
        // SYNC READ where the bus answers it: one whole answer in three tries (a bus without it
        // never answers; a glitch does not make it look so).
        let (address, length) = c.position;
        let sync = (0..3).any(|_| {
            io.sync_read(port.as_mut(), &c.ids, address, length)
                .is_ok_and(|v| v.len() == 8 && v.iter().all(|b| b.len() == usize::from(length)))
        });
        let _ = port.clear(serialport::ClearBuffer::Input);
        let mode = if sync {
            ReadMode::Sync
        } else {
            ReadMode::OneByOne
        };
        Some((port, io, mode))
    }

    fn read_until_lost(
        &mut self,
        port: &mut dyn SerialPort,
        io: &DynamixelProtocolHandler,
        mode: ReadMode,
    ) {
        let period = Duration::from_secs_f64(1.0 / self.config.rate_hz.clamp(1.0, 1000.0));
        let mut next = Instant::now();
        let mut last_whole = Instant::now();
        let mut recent: std::collections::VecDeque<Instant> = Default::default();
        let mut last_status = Instant::now();
        let mut previous_time_s = f64::NEG_INFINITY;
        while !self.stopped() {
            let now = Instant::now();
            if next > now {
                std::thread::sleep(next - now);
            }
            next = (next + period).max(Instant::now());
            match read_positions(port, io, mode, &self.config) {
                Ok(ticks) => {
                    let at = Instant::now();
                    // Strictly increasing times, whatever the clock's resolution.
                    let mut time_s = at.duration_since(self.started).as_secs_f64();
                    if time_s <= previous_time_s {
                        time_s = previous_time_s + 1e-6;
                    }
                    previous_time_s = time_s;
                    last_whole = at;
                    self.status.samples += 1;
                    recent.push_back(at);
                    self.send(LinkEvent::Sample(BusSample { at, time_s, ticks }));
                }
                Err(problem) => {
                    self.status.errors += 1;
                    self.status.last_error = Some(problem.clone());
                    // Answers still on their way belong to the failed read: let them arrive and
                    // drop them, so that the next read takes only its own.
                    std::thread::sleep(self.config.timeout);
                    let _ = port.clear(serialport::ClearBuffer::Input);
                    if problem.contains("No such file")
                        || problem.contains("Input/output")
                        || last_whole.elapsed() > LOST_AFTER
                    {
                        self.status.state = LinkState::Lost;
                        self.status.rate_hz = 0.0;
                        self.send_status();
                        return;
                    }
                }
            }
            while recent
                .front()
                .is_some_and(|t| t.elapsed() > Duration::from_secs(1))
            {
                recent.pop_front();
            }
            if last_status.elapsed() > Duration::from_millis(250) {
                last_status = Instant::now();
                self.status.rate_hz = recent.len() as f64;
                self.send_status();
            }
        }
    }
}

/// Reads the eight positions; `Err` names the ID and the problem.
fn read_positions(
    port: &mut dyn SerialPort,
    io: &DynamixelProtocolHandler,
    mode: ReadMode,
    c: &BusConfig,
) -> Result<[u32; 8], String> {
    let (address, length) = c.position;
    let decode = |id: u8, bytes: &[u8]| -> Result<u32, String> {
        if bytes.len() != usize::from(length) {
            return Err(format!(
                "ID {id}: {} bytes instead of {length}",
                bytes.len()
            ));
        }
        Ok(bytes
            .iter()
            .rev()
            .fold(0u32, |v, b| (v << 8) | u32::from(*b)))
    };
    let mut ticks = [0u32; 8];
    match mode {
        ReadMode::Sync => {
            let all = io
                .sync_read(port, &c.ids, address, length)
                .map_err(|e| describe(e.as_ref(), None))?;
            if all.len() != 8 {
                return Err(format!("{} answers instead of 8", all.len()));
            }
            for (k, bytes) in all.iter().enumerate() {
                ticks[k] = decode(c.ids[k], bytes)?;
            }
        }
        ReadMode::OneByOne => {
            for (k, &id) in c.ids.iter().enumerate() {
                let bytes = io
                    .read(port, id, address, length)
                    .map_err(|e| describe(e.as_ref(), Some(id)))?;
                ticks[k] = decode(id, &bytes)?;
            }
        }
    }
    Ok(ticks)
}

/// A rustypot error in words, naming the ID where known (a sync read's error names its own).
fn describe(e: &(dyn std::error::Error + 'static), id: Option<u8>) -> String {
    let plain = |what: String| {
        if what.contains("timed out") || what.contains("Timeout") {
            "no answer in time".to_owned()
        } else if what.contains("Checksum") {
            "corrupt answer (checksum)".to_owned()
        } else if what.contains("Parsing") {
            "garbled answer".to_owned()
        } else {
            what
        }
    };
    if let Some(sync) = e.downcast_ref::<rustypot::SyncReadError>() {
        return format!("ID {}: {}", sync.id, plain(sync.cause.to_string()));
    }
    let what = plain(e.to_string());
    match id {
        Some(id) => format!("ID {id}: {what}"),
        None => what,
    }
}
