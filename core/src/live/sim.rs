//! A simulated RH8D on a pseudo-terminal: it answers Dynamixel protocol 1.0 like the hand (PING,
//! READ DATA, SYNC READ, BULK READ) with the present positions of a motion, so that the live
//! link can be tried and tested without hardware; protocol 2.0 on request, as a bus of 2.0
//! servos (Present Position at 132, four bytes).
//!
//! The pseudo-terminal's device is linked at a path of the user's choice; a reader opens that
//! path as it would `/dev/ttyUSB0`. Each ID has a 256-byte control table whose Present Position
//! (address 36, two bytes, little-endian; 2.0: 132, four bytes) follows the motion; the other
//! bytes read as 0. Faults
//! can be asked for: a silent spell, corrupt status packets, a missing ID, no SYNC READ.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use serialport::{SerialPort, TTYPort};

use super::LiveError;
use super::bus::Protocol;
use super::packet::{self, BULK_READ, Instruction, PING, READ, SYNC_READ};
use crate::hand::actuators::{ActuatorMap, ActuatorUnits};
use crate::hand::recording::Recording;

/// What the simulated actuators do over time: raw positions, one row per step.
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    /// `(time_s, ticks of bus IDs 31..38)`, time increasing; held from one row to the next.
    pub rows: Vec<(f64, [u16; 8])>,
    /// Start again after the last row.
    pub looping: bool,
}

impl Motion {
    /// A built-in grasp on a 4 s cycle: the hand open, the thumb turning in and every finger
    /// closing over 1.5 s, held, then opening; at 100 steps a second.
    pub fn built_in(map: &ActuatorMap) -> Motion {
        let period_s = 4.0;
        let steps = 400;
        // Fraction of each actuator's range at the closed pose.
        let closed = [0.5, 0.5, 0.5, 0.8, 0.45, 0.55, 0.55, 0.55];
        let rows = (0..steps)
            .map(|i| {
                let t = period_s * f64::from(i) / f64::from(steps);
                let f = match t {
                    t if t < 0.5 => 0.0,
                    t if t < 2.0 => {
                        let u = (t - 0.5) / 1.5;
                        u * u * (3.0 - 2.0 * u)
                    }
                    t if t < 3.0 => 1.0,
                    t => {
                        let u = ((t - 3.0) / 1.0).min(1.0);
                        1.0 - u * u * (3.0 - 2.0 * u)
                    }
                };
                let ticks = std::array::from_fn(|k| {
                    let (lo, hi) = map.actuators[k].ticks;
                    let open = if k < 3 { 0.5 } else { 0.0 };
                    let frac = open + (closed[k] - open) * f;
                    (lo + (hi - lo) * frac).round().clamp(0.0, 65535.0) as u16
                });
                (t, ticks)
            })
            .collect();
        Motion {
            rows,
            looping: true,
        }
    }

    /// The actuator values of a recording as raw positions (ticks through `map`), each sample
    /// held until the next; a recording in ticks is played exactly.
    pub fn from_recording(
        recording: &Recording,
        map: &ActuatorMap,
        looping: bool,
    ) -> Result<Motion, LiveError> {
        if recording.is_joint_recording() {
            return Err(LiveError::NotAnActuatorRecording);
        }
        let start = recording.samples.first().map_or(0.0, |s| s.time_s);
        let units = recording.metadata.units;
        let rows = recording
            .samples
            .iter()
            .map(|s| {
                let ticks = std::array::from_fn(|k| {
                    let v = match units {
                        ActuatorUnits::Ticks => s.actuators[k],
                        _ => {
                            let q = map.to_joint(k, s.actuators[k], units).unwrap_or_else(|_| {
                                let clamped = map.clamp(k, s.actuators[k], units);
                                map.to_joint(k, clamped, units).unwrap_or(0.0)
                            });
                            map.from_joint(k, q, ActuatorUnits::Ticks)
                        }
                    };
                    v.round().clamp(0.0, 65535.0) as u16
                });
                (s.time_s - start, ticks)
            })
            .collect();
        Ok(Motion { rows, looping })
    }

    /// Length of one pass, seconds: the last row's time plus one step.
    pub fn duration_s(&self) -> f64 {
        match self.rows.as_slice() {
            [] => 0.0,
            [only] => only.0 + 0.01,
            [.., a, b] => b.0 + (b.0 - a.0),
        }
    }

    /// The positions at `time_s` since the start.
    pub fn at(&self, time_s: f64) -> [u16; 8] {
        let Some(first) = self.rows.first() else {
            return [0; 8];
        };
        let d = self.duration_s();
        let t = if self.looping && d > 0.0 {
            time_s.rem_euclid(d)
        } else {
            time_s
        };
        let i = self.rows.partition_point(|r| r.0 <= t);
        if i == 0 { first.1 } else { self.rows[i - 1].1 }
    }
}

/// Faults the simulated hand can show.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Faults {
    /// Stops answering at this time (seconds since it started) …
    pub silent_from_s: Option<f64>,
    /// … for this long (`None`: for good).
    pub silent_for_s: Option<f64>,
    /// Every n-th status packet is sent with a wrong checksum.
    pub corrupt_every: Option<u64>,
    /// This ID does not answer.
    pub missing_id: Option<u8>,
    /// SYNC READ and BULK READ are ignored, as on a bus without them.
    pub no_group_read: bool,
}

/// The simulated hand's setup.
#[derive(Debug, Clone, PartialEq)]
pub struct SimConfig {
    /// Where the pseudo-terminal is linked.
    pub link: PathBuf,
    /// Bus IDs of the eight actuators (31..38 on the RH8D).
    pub ids: [u8; 8],
    /// The main board's ID, which answers PING (30 on the RH8D).
    pub board_id: Option<u8>,
    /// The protocol it speaks.
    pub protocol: Protocol,
    /// What the actuators do.
    pub motion: Motion,
    /// Faults to show.
    pub faults: Faults,
}

/// What the simulated hand has done so far.
#[derive(Debug, Default)]
pub struct SimCounters {
    /// Instructions received (whole, good checksum).
    pub instructions: AtomicU64,
    /// Status packets sent.
    pub status_packets: AtomicU64,
    /// Instructions dropped for a bad checksum.
    pub bad_instructions: AtomicU64,
}

/// A running simulated hand; dropping it stops it and removes its link.
pub struct SimHand {
    link: PathBuf,
    device: String,
    stop: Arc<AtomicBool>,
    counters: Arc<SimCounters>,
    thread: Option<JoinHandle<()>>,
}

impl SimHand {
    /// Opens a pseudo-terminal, links it at `config.link` and starts answering. An existing
    /// symbolic link there is replaced; any other file is left alone and refused.
    pub fn start(config: SimConfig) -> Result<SimHand, LiveError> {
        let link = config.link.clone();
        if let Ok(meta) = std::fs::symlink_metadata(&link) {
            if !meta.file_type().is_symlink() {
                return Err(LiveError::LinkTaken(link));
            }
            std::fs::remove_file(&link).map_err(|e| LiveError::Io(link.clone(), e))?;
        }
        let (mut master, slave) =
            TTYPort::pair().map_err(|e| LiveError::Pty(e.description.clone()))?;
        let device = slave
            .name()
            .ok_or_else(|| LiveError::Pty("the pseudo-terminal has no name".to_owned()))?;
        std::os::unix::fs::symlink(&device, &link).map_err(|e| LiveError::Io(link.clone(), e))?;
        master
            .set_timeout(Duration::from_millis(20))
            .map_err(|e| LiveError::Pty(e.description.clone()))?;
        let stop = Arc::new(AtomicBool::new(false));
        let counters = Arc::new(SimCounters::default());
        let thread = {
            let stop = stop.clone();
            let counters = counters.clone();
            std::thread::Builder::new()
                .name("sim-hand".to_owned())
                .spawn(move || {
                    // The device side stays open so that the link survives readers coming and
                    // going; only the reader reads it.
                    let _slave = slave;
                    serve(&mut master, &config, &stop, &counters);
                })
                .map_err(|e| LiveError::Io(link.clone(), e))?
        };
        Ok(SimHand {
            link,
            device,
            stop,
            counters,
            thread: Some(thread),
        })
    }

    /// The path it is linked at.
    pub fn link(&self) -> &Path {
        &self.link
    }

    /// The pseudo-terminal's own device path.
    pub fn device(&self) -> &str {
        &self.device
    }

    /// What it has done so far.
    pub fn counters(&self) -> &SimCounters {
        &self.counters
    }
}

impl Drop for SimHand {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        if std::fs::read_link(&self.link).is_ok_and(|d| d == Path::new(&self.device)) {
            let _ = std::fs::remove_file(&self.link);
        }
    }
}

fn serve(master: &mut TTYPort, config: &SimConfig, stop: &AtomicBool, counters: &SimCounters) {
    let started = Instant::now();
    let mut decoder = Decoder::new(config.protocol);
    let mut buf = [0u8; 512];
    let mut sent = 0u64;
    while !stop.load(Ordering::Relaxed) {
        match master.read(&mut buf) {
            Ok(0) => std::thread::sleep(Duration::from_millis(5)),
            Ok(n) => decoder.push(&buf[..n]),
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => continue,
            // No reader has the device open (EIO on Linux): wait for one.
            Err(_) => {
                std::thread::sleep(Duration::from_millis(20));
                continue;
            }
        }
        counters
            .bad_instructions
            .store(decoder.bad_checksums(), Ordering::Relaxed);
        while let Some(ins) = decoder.next_instruction() {
            counters.instructions.fetch_add(1, Ordering::Relaxed);
            let now_s = started.elapsed().as_secs_f64();
            let f = &config.faults;
            let silent = f.silent_from_s.is_some_and(|from| {
                now_s >= from && f.silent_for_s.is_none_or(|d| now_s < from + d)
            });
            if silent {
                continue;
            }
            let positions = config.motion.at(now_s);
            let mut out = Vec::new();
            let replies = answers(config, &ins, &positions);
            let count = replies.len() as u64;
            for (id, params) in replies {
                let mut status = match config.protocol {
                    Protocol::V1 => packet::status_bytes(id, 0, &params),
                    Protocol::V2 => packet::v2::status_bytes(id, 0, &params),
                };
                sent += 1;
                if f.corrupt_every
                    .is_some_and(|n| n > 0 && sent.is_multiple_of(n))
                    && let Some(last) = status.last_mut()
                {
                    *last ^= 0x5A;
                }
                out.extend(status);
            }
            if out.is_empty() {
                continue;
            }
            if master.write_all(&out).is_ok() {
                let _ = master.flush();
                counters.status_packets.fetch_add(count, Ordering::Relaxed);
            }
        }
    }
}

/// Instruction packets of either protocol.
enum Decoder {
    V1(packet::Decoder),
    V2(packet::v2::Decoder),
}

impl Decoder {
    fn new(protocol: Protocol) -> Decoder {
        match protocol {
            Protocol::V1 => Decoder::V1(Default::default()),
            Protocol::V2 => Decoder::V2(Default::default()),
        }
    }

    fn push(&mut self, bytes: &[u8]) {
        match self {
            Decoder::V1(d) => d.push(bytes),
            Decoder::V2(d) => d.push(bytes),
        }
    }

    fn next_instruction(&mut self) -> Option<Instruction> {
        match self {
            Decoder::V1(d) => d.next_instruction(),
            Decoder::V2(d) => d.next_instruction(),
        }
    }

    fn bad_checksums(&self) -> u64 {
        match self {
            Decoder::V1(d) => d.bad_checksums,
            Decoder::V2(d) => d.bad_checksums,
        }
    }
}

/// A READ's address and length, and a group read's IDs with their address and length, as the
/// protocol lays them out.
struct Request {
    /// `(id, address, length)` per device asked, in the order they answer.
    reads: Vec<(u8, usize, usize)>,
}

fn request(protocol: Protocol, ins: &Instruction) -> Option<Request> {
    let p = ins.params.as_slice();
    let w = |lo: u8, hi: u8| usize::from(u16::from_le_bytes([lo, hi]));
    let reads = match (protocol, ins.instruction, p) {
        (Protocol::V1, READ, [a, l]) => vec![(ins.id, usize::from(*a), usize::from(*l))],
        (Protocol::V2, READ, [a0, a1, l0, l1]) => vec![(ins.id, w(*a0, *a1), w(*l0, *l1))],
        (Protocol::V1, SYNC_READ, [a, l, ids @ ..]) => ids
            .iter()
            .map(|&id| (id, usize::from(*a), usize::from(*l)))
            .collect(),
        (Protocol::V2, SYNC_READ, [a0, a1, l0, l1, ids @ ..]) => ids
            .iter()
            .map(|&id| (id, w(*a0, *a1), w(*l0, *l1)))
            .collect(),
        (Protocol::V1, BULK_READ, [0, rest @ ..]) => rest
            .chunks_exact(3)
            .map(|c| (c[1], usize::from(c[2]), usize::from(c[0])))
            .collect(),
        (Protocol::V2, BULK_READ, rest) => rest
            .chunks_exact(5)
            .map(|c| (c[0], w(c[1], c[2]), w(c[3], c[4])))
            .collect(),
        _ => return None,
    };
    Some(Request { reads })
}

/// The status packets an instruction calls for: `(id, params)` in the order the IDs answer.
fn answers(config: &SimConfig, ins: &Instruction, positions: &[u16; 8]) -> Vec<(u8, Vec<u8>)> {
    let present = |id: u8| {
        config.faults.missing_id != Some(id)
            && (config.ids.contains(&id) || config.board_id == Some(id))
    };
    let (position_at, position_len) = config.protocol.present_position();
    let table = |id: u8, address: usize, length: usize| -> Vec<u8> {
        let mut t = vec![0u8; 1024];
        if let Some(k) = config.ids.iter().position(|&i| i == id) {
            let a = usize::from(position_at);
            let bytes = u32::from(positions[k]).to_le_bytes();
            t[a..a + usize::from(position_len)]
                .copy_from_slice(&bytes[..usize::from(position_len)]);
        }
        let end = (address + length).min(t.len());
        t[address.min(end)..end].to_vec()
    };
    let group = ins.id == packet::BROADCAST_ID;
    if ins.instruction == PING && !group {
        return if present(ins.id) {
            match config.protocol {
                Protocol::V1 => vec![(ins.id, Vec::new())],
                // Model number and firmware version.
                Protocol::V2 => vec![(ins.id, vec![0x06, 0x04, 0x2A])],
            }
        } else {
            Vec::new()
        };
    }
    if group && config.faults.no_group_read {
        return Vec::new();
    }
    match request(config.protocol, ins) {
        Some(r) if group == (ins.instruction != READ) => r
            .reads
            .into_iter()
            .filter(|(id, _, _)| present(*id))
            .map(|(id, a, l)| (id, table(id, a, l)))
            .collect(),
        _ => Vec::new(),
    }
}
