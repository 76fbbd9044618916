//! Crash-safe recording of live samples: raw ticks, exactly as the hand reported them.
//!
//! Rows go to `<out>.part` (a valid recording from its first sample on: header comments, the
//! header row, whole rows) and are flushed to disk at least once a second, so a killed recorder
//! loses at most the last second; [`TicksRecorder::finish`] renames the file to `<out>` in one
//! step.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use super::LiveError;
use crate::hand::actuators::ActuatorUnits;
use crate::hand::recording::{Metadata, Recording};

/// How often rows reach the disk.
pub const FLUSH_EVERY: Duration = Duration::from_millis(500);

/// A recording being written.
pub struct TicksRecorder {
    out: PathBuf,
    part: PathBuf,
    file: File,
    pending: String,
    last_flush: Instant,
    previous_time_s: f64,
    first_time_s: Option<f64>,
    samples: usize,
}

/// The path a recording to `out` is written to until it is finished.
pub fn partial_path(out: &Path) -> PathBuf {
    let mut name = out.file_name().unwrap_or_default().to_os_string();
    name.push(".part");
    out.with_file_name(name)
}

impl TicksRecorder {
    /// Starts a recording to `out` with `metadata` (its units become ticks).
    pub fn create(out: &Path, metadata: Metadata) -> Result<TicksRecorder, LiveError> {
        let part = partial_path(out);
        let io = |e| LiveError::Io(part.clone(), e);
        let mut file = File::create(&part).map_err(io)?;
        let header = Recording {
            metadata: Metadata {
                units: ActuatorUnits::Ticks,
                joints: Vec::new(),
                ..metadata
            },
            samples: Vec::new(),
        }
        .to_csv();
        file.write_all(header.as_bytes()).map_err(io)?;
        file.sync_data().map_err(io)?;
        Ok(TicksRecorder {
            out: out.to_path_buf(),
            part,
            file,
            pending: String::new(),
            last_flush: Instant::now(),
            previous_time_s: f64::NEG_INFINITY,
            first_time_s: None,
            samples: 0,
        })
    }

    /// Appends a sample; times are made relative to the first sample and must increase.
    pub fn push(&mut self, time_s: f64, ticks: &[u32; 8]) -> Result<(), LiveError> {
        if time_s <= self.previous_time_s || !time_s.is_finite() {
            return Err(LiveError::TimeNotIncreasing {
                time_s,
                previous_s: self.previous_time_s,
            });
        }
        self.previous_time_s = time_s;
        let t0 = *self.first_time_s.get_or_insert(time_s);
        let row: Vec<String> = std::iter::once(format!("{}", time_s - t0))
            .chain(ticks.iter().map(u32::to_string))
            .collect();
        self.pending.push_str(&row.join(","));
        self.pending.push('\n');
        self.samples += 1;
        if self.last_flush.elapsed() >= FLUSH_EVERY {
            self.flush()?;
        }
        Ok(())
    }

    /// Writes the pending rows in one write and syncs them to disk.
    pub fn flush(&mut self) -> Result<(), LiveError> {
        self.last_flush = Instant::now();
        if self.pending.is_empty() {
            return Ok(());
        }
        let io = |e| LiveError::Io(self.part.clone(), e);
        self.file.write_all(self.pending.as_bytes()).map_err(io)?;
        self.file.sync_data().map_err(io)?;
        self.pending.clear();
        Ok(())
    }

    /// Samples so far.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// The file being written.
    pub fn partial(&self) -> &Path {
        &self.part
    }

    /// Flushes, then renames the file to its name: the finished recording's path. A recording
    /// without samples is removed and refused.
    pub fn finish(mut self) -> Result<PathBuf, LiveError> {
        if self.samples == 0 {
            let _ = std::fs::remove_file(&self.part);
            return Err(LiveError::NothingRecorded(self.out));
        }
        self.flush()?;
        self.file
            .sync_all()
            .map_err(|e| LiveError::Io(self.part.clone(), e))?;
        std::fs::rename(&self.part, &self.out).map_err(|e| LiveError::Io(self.out.clone(), e))?;
        if let Some(dir) = self.out.parent().filter(|d| !d.as_os_str().is_empty())
            && let Ok(d) = File::open(dir)
        {
            // Not every filesystem allows syncing a folder; the rename is done either way.
            let _ = d.sync_all();
        }
        Ok(self.out)
    }
}
