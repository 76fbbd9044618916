//! The live link to the real hand: a bus reader ([`bus`]), crash-safe recording of what it reads
//! ([`record`]), and a simulated hand to try both without hardware ([`sim`], protocol 1.0
//! packets in [`packet`]).
//!
//! The RH8D's bus: Dynamixel protocol 1.0 at 1 Mbaud, the main board at ID 30 and the eight
//! actuators at 31..38 (the workbench's actuator order), Present Position at control table
//! address 36, two bytes, little-endian, 0..4095.

use std::path::PathBuf;

pub mod bus;
pub mod packet;
pub mod record;
pub mod sim;

pub use bus::{
    BusConfig, BusReader, BusSample, LinkEvent, LinkState, LinkStatus, Protocol, ReadMode,
};
pub use record::TicksRecorder;
pub use sim::{Faults, Motion, SimConfig, SimHand};

/// What can go wrong setting up the live link, a recording or a simulated hand.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// A file could not be written or linked.
    #[error("{}: {}", .0.display(), .1)]
    Io(PathBuf, #[source] std::io::Error),
    /// The pseudo-terminal could not be created.
    #[error("cannot create a pseudo-terminal: {0}")]
    Pty(String),
    /// The link path holds a file that is not a symbolic link.
    #[error("{}: exists and is not a symbolic link; choose another --link", .0.display())]
    LinkTaken(PathBuf),
    /// The simulated hand plays actuator recordings only.
    #[error("the simulated hand plays RH8D actuator recordings, not joint recordings")]
    NotAnActuatorRecording,
    /// A sample's time does not increase.
    #[error("sample time {time_s} s does not increase (previous {previous_s} s)")]
    TimeNotIncreasing {
        /// The refused time.
        time_s: f64,
        /// The previous sample's.
        previous_s: f64,
    },
    /// A recording was stopped before its first sample.
    #[error("{}: no sample was recorded, nothing written", .0.display())]
    NothingRecorded(PathBuf),
}

/// The serial ports the system lists, USB adapters (as the hand's) first.
pub fn available_ports() -> Vec<String> {
    let mut ports = serialport::available_ports().unwrap_or_default();
    ports.sort_by_key(|p| !matches!(p.port_type, serialport::SerialPortType::UsbPort(_)));
    ports.into_iter().map(|p| p.port_name).collect()
}
