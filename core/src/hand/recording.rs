//! Grasp recordings: actuator values over time, optional measured fingertip positions, metadata.
//!
//! CSV form (metadata in `# key: value` header comments, then one header row):
//! ```text
//! # tactile-recording: 1
//! # units: rad            (rad, deg or ticks: the actuator columns)
//! # hand: right           (right or left)
//! # cloud: demo scene     (the cloud it belongs to, free text)
//! # fingers: 3            (how many fingers the grasp uses, 2..5)
//! # T_cloud_wrist: 0.1 0.4 -0.05 0 0 0 1   (xyz metres, quaternion x y z w)
//! time_s,wrist_rotation,wrist_adduction,…,ring_little_flexion,thumb_x,thumb_y,thumb_z,…
//! 0.0,0,0,…
//! ```
//! Actuator columns are named by actuator name or bus ID (`31`…`38`); every actuator column is
//! required and every cell must hold a finite number, so nothing is guessed. Measured
//! fingertip columns (`<finger>_x/_y/_z`, wrist frame, metres) are optional, per finger, all three
//! or none. The JSON form holds the same fields (see [`Recording`]); a CSV may instead have its
//! metadata in a JSON sidecar `<name>.json` with the same keys.

use std::collections::BTreeMap;
use std::path::Path;

use super::actuators::{ACTUATOR_NAMES, ActuatorMap, ActuatorUnits, FINGERS, FIRST_BUS_ID, Finger};
use super::error::HandError;
use super::model::RobotModel;
use crate::error::Error;

/// Current version of the format.
pub const FORMAT_VERSION: u32 = 1;

/// Which hand.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum HandSide {
    /// Right hand.
    Right,
    /// Left hand.
    Left,
}

/// Pose of the wrist in the cloud's frame: xyz (metres) and a unit quaternion (x, y, z, w).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WristPose {
    /// Position, metres.
    pub xyz: [f64; 3],
    /// Orientation, unit quaternion x y z w.
    pub quat_xyzw: [f64; 4],
}

impl WristPose {
    /// As a transform, `T_cloud_wrist`.
    pub fn pose(&self) -> super::pose::Pose {
        super::pose::Pose::from_quat_xyzw(self.quat_xyzw, self.xyz)
    }
}

impl Default for WristPose {
    fn default() -> Self {
        WristPose {
            xyz: [0.0; 3],
            quat_xyzw: [0.0, 0.0, 0.0, 1.0],
        }
    }
}

/// Recording metadata.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Metadata {
    /// Format version.
    pub version: u32,
    /// Units of the actuator values.
    pub units: ActuatorUnits,
    /// Which hand.
    pub hand: HandSide,
    /// The cloud this grasp belongs to.
    pub cloud: String,
    /// Fingers used by the grasp (2..5).
    pub fingers: u8,
    /// `T_cloud_wrist`.
    #[serde(rename = "T_cloud_wrist")]
    pub t_cloud_wrist: WristPose,
}

/// One sample.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Sample {
    /// Seconds since the start.
    pub time_s: f64,
    /// The eight actuator values, bus IDs 31..38, in the recording's units.
    pub actuators: [f64; 8],
    /// Measured fingertip positions (wrist frame, metres), where recorded.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub measured: BTreeMap<Finger, [f64; 3]>,
}

/// A grasp recording.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Recording {
    /// Metadata.
    pub metadata: Metadata,
    /// Samples, time strictly increasing.
    pub samples: Vec<Sample>,
}

/// What to do with actuator values outside their joint's limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum OutOfRange {
    /// Refuse the recording (the default).
    #[default]
    Error,
    /// Clamp to the limit and report each clamped value as a warning.
    Clamp,
}

fn model_err(source: &str, message: String) -> Error {
    Error::Model {
        source_name: source.to_owned(),
        message,
    }
}

fn parse_meta_line(meta: &mut BTreeMap<String, String>, line: &str) {
    if let Some((k, v)) = line.trim_start_matches('#').split_once(':') {
        meta.insert(k.trim().to_owned(), v.trim().to_owned());
    }
}

fn metadata_from(map: &BTreeMap<String, String>, source: &str) -> Result<Metadata, Error> {
    let get = |k: &str| {
        map.get(k)
            .ok_or_else(|| model_err(source, format!("metadata: '{k}' is missing")))
    };
    let version: u32 = get("tactile-recording")?.parse().map_err(|_| {
        model_err(
            source,
            "metadata: 'tactile-recording' must be a version number".to_owned(),
        )
    })?;
    if version > FORMAT_VERSION {
        return Err(model_err(
            source,
            format!(
                "recording format version {version} is newer than this tool's ({FORMAT_VERSION})"
            ),
        ));
    }
    let units = get("units")?
        .parse::<ActuatorUnits>()
        .map_err(|e| model_err(source, format!("metadata: {e}")))?;
    let hand = match get("hand")?.as_str() {
        "right" => HandSide::Right,
        "left" => HandSide::Left,
        other => {
            return Err(model_err(
                source,
                format!("metadata: hand '{other}' is not right or left"),
            ));
        }
    };
    let fingers: u8 = get("fingers")?
        .parse()
        .ok()
        .filter(|f| (2..=5).contains(f))
        .ok_or_else(|| {
            model_err(
                source,
                "metadata: 'fingers' must be 2, 3, 4 or 5".to_owned(),
            )
        })?;
    let t = match map.get("T_cloud_wrist") {
        None => WristPose::default(),
        Some(text) => {
            let v: Vec<f64> = text
                .split_whitespace()
                .map(|x| {
                    x.parse::<f64>().map_err(|_| {
                        model_err(
                            source,
                            format!("metadata: T_cloud_wrist: '{x}' is not a number"),
                        )
                    })
                })
                .collect::<Result<_, _>>()?;
            if v.len() != 7 || v.iter().any(|x| !x.is_finite()) {
                return Err(model_err(
                    source,
                    "metadata: T_cloud_wrist needs 7 finite numbers: x y z qx qy qz qw".to_owned(),
                ));
            }
            let q = [v[3], v[4], v[5], v[6]];
            let n = q.iter().map(|c| c * c).sum::<f64>().sqrt();
            if (n - 1.0).abs() > 1e-3 {
                return Err(model_err(
                    source,
                    format!("metadata: T_cloud_wrist quaternion has norm {n:.4}, not 1"),
                ));
            }
            WristPose {
                xyz: [v[0], v[1], v[2]],
                quat_xyzw: q.map(|c| c / n),
            }
        }
    };
    Ok(Metadata {
        version,
        units,
        hand,
        cloud: map.get("cloud").cloned().unwrap_or_default(),
        fingers,
        t_cloud_wrist: t,
    })
}

enum Column {
    Time,
    Actuator(usize),
    Measured(Finger, usize),
}

fn column_of(name: &str) -> Option<Column> {
    if name == "time_s" {
        return Some(Column::Time);
    }
    if let Some(k) = ACTUATOR_NAMES.iter().position(|a| *a == name) {
        return Some(Column::Actuator(k));
    }
    if let Ok(id) = name.parse::<u8>()
        && (FIRST_BUS_ID..FIRST_BUS_ID + 8).contains(&id)
    {
        return Some(Column::Actuator(usize::from(id - FIRST_BUS_ID)));
    }
    for f in FINGERS {
        for (axis, suffix) in ["_x", "_y", "_z"].iter().enumerate() {
            if name.strip_suffix(suffix) == Some(f.name()) {
                return Some(Column::Measured(f, axis));
            }
        }
    }
    None
}

impl Recording {
    /// Reads a recording (`.csv`, or `.json`), with its sidecar `<stem>.json` for a CSV
    /// without header metadata.
    pub fn load(path: &Path) -> Result<Recording, Error> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let source = path.display().to_string();
        if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("json"))
        {
            let r: Recording = serde_json::from_str(&text)
                .map_err(|e| model_err(&source, format!("not a recording: {e}")))?;
            r.check(&source)?;
            return Ok(r);
        }
        let sidecar = path.with_extension("json");
        let sidecar = if sidecar.is_file() {
            let t = std::fs::read_to_string(&sidecar).map_err(|e| Error::io(&sidecar, e))?;
            let m: Metadata = serde_json::from_str(&t).map_err(|e| {
                model_err(
                    &sidecar.display().to_string(),
                    format!("not recording metadata: {e}"),
                )
            })?;
            Some(m)
        } else {
            None
        };
        Recording::parse_csv(&text, &source, sidecar)
    }

    /// Parses the CSV form; `metadata` stands in for missing header comments.
    pub fn parse_csv(
        text: &str,
        source: &str,
        metadata: Option<Metadata>,
    ) -> Result<Recording, Error> {
        let mut meta = BTreeMap::new();
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty());
        let mut header = None;
        for (n, line) in lines.by_ref() {
            if line.trim_start().starts_with('#') {
                parse_meta_line(&mut meta, line);
            } else {
                header = Some((n, line));
                break;
            }
        }
        let metadata = match metadata {
            Some(m) if meta.is_empty() => m,
            _ => metadata_from(&meta, source)?,
        };
        let (header_line, header) = header
            .ok_or_else(|| model_err(source, "no header row (time_s, actuators…)".to_owned()))?;
        let mut columns = Vec::new();
        let mut seen_actuator = [false; 8];
        let mut seen_time = false;
        let mut measured_axes: BTreeMap<Finger, [bool; 3]> = BTreeMap::new();
        for (c, name) in header.split(',').map(str::trim).enumerate() {
            let col = column_of(name).ok_or_else(|| {
                model_err(
                    source,
                    format!(
                        "line {}, column {}: unknown column '{name}'",
                        header_line + 1,
                        c + 1
                    ),
                )
            })?;
            let duplicate = match &col {
                Column::Time => std::mem::replace(&mut seen_time, true),
                Column::Actuator(k) => std::mem::replace(&mut seen_actuator[*k], true),
                Column::Measured(f, a) => {
                    std::mem::replace(&mut measured_axes.entry(*f).or_default()[*a], true)
                }
            };
            if duplicate {
                return Err(model_err(
                    source,
                    format!(
                        "line {}, column {}: column '{name}' appears twice",
                        header_line + 1,
                        c + 1
                    ),
                ));
            }
            columns.push(col);
        }
        if !seen_time {
            return Err(model_err(
                source,
                "the header has no time_s column".to_owned(),
            ));
        }
        if let Some(k) = seen_actuator.iter().position(|s| !s) {
            return Err(model_err(
                source,
                format!(
                    "the header has no column for actuator {} (bus {})",
                    ACTUATOR_NAMES[k],
                    FIRST_BUS_ID + k as u8
                ),
            ));
        }
        for (f, axes) in &measured_axes {
            if axes.iter().any(|a| !a) {
                return Err(model_err(
                    source,
                    format!("measured {} needs all of {0}_x, {0}_y, {0}_z", f.name()),
                ));
            }
        }
        let mut samples = Vec::new();
        for (n, line) in lines {
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            if fields.len() != columns.len() {
                return Err(model_err(
                    source,
                    format!(
                        "line {}: {} values, the header has {} columns",
                        n + 1,
                        fields.len(),
                        columns.len()
                    ),
                ));
            }
            let mut sample = Sample {
                time_s: 0.0,
                actuators: [0.0; 8],
                measured: BTreeMap::new(),
            };
            for (c, (col, text)) in columns.iter().zip(&fields).enumerate() {
                let at = || format!("line {}, column {}", n + 1, c + 1);
                if text.is_empty() {
                    return Err(model_err(source, format!("{}: missing value", at())));
                }
                let v: f64 = text.parse().map_err(|_| {
                    model_err(source, format!("{}: '{text}' is not a number", at()))
                })?;
                if !v.is_finite() {
                    return Err(model_err(
                        source,
                        format!("{}: {v} is not a finite number", at()),
                    ));
                }
                match col {
                    Column::Time => sample.time_s = v,
                    Column::Actuator(k) => sample.actuators[*k] = v,
                    Column::Measured(f, a) => sample.measured.entry(*f).or_insert([0.0; 3])[*a] = v,
                }
            }
            samples.push(sample);
        }
        let r = Recording { metadata, samples };
        r.check(source)?;
        Ok(r)
    }

    /// Structural checks: samples present, time finite, non-negative and strictly increasing,
    /// every value finite.
    pub fn check(&self, source: &str) -> Result<(), Error> {
        if self.samples.is_empty() {
            return Err(model_err(source, "the recording has no samples".to_owned()));
        }
        if self.metadata.version > FORMAT_VERSION {
            return Err(model_err(
                source,
                format!(
                    "recording format version {} is newer than this tool's",
                    self.metadata.version
                ),
            ));
        }
        let mut previous = f64::NEG_INFINITY;
        for (i, s) in self.samples.iter().enumerate() {
            if !s.time_s.is_finite()
                || s.actuators.iter().any(|v| !v.is_finite())
                || s.measured.values().flatten().any(|v| !v.is_finite())
            {
                return Err(model_err(
                    source,
                    format!("sample {}: a value is not finite", i + 1),
                ));
            }
            if s.time_s <= previous {
                return Err(model_err(
                    source,
                    format!(
                        "sample {}: time {} s does not increase (previous {} s)",
                        i + 1,
                        s.time_s,
                        previous
                    ),
                ));
            }
            previous = s.time_s;
        }
        Ok(())
    }

    /// Checks every actuator value against `model`'s limits; with [`OutOfRange::Clamp`] the
    /// values are clamped and each clamp is returned as a warning.
    pub fn check_limits(
        &mut self,
        model: &RobotModel,
        policy: OutOfRange,
        source: &str,
    ) -> Result<Vec<String>, Error> {
        let hand_err = |problem| Error::Hand {
            source_name: source.to_owned(),
            problem,
        };
        let map = ActuatorMap::for_model(model).map_err(hand_err)?;
        let units = self.metadata.units;
        let mut warnings = Vec::new();
        for (i, s) in self.samples.iter_mut().enumerate() {
            for k in 0..8 {
                if let Err(problem) = map.to_joint(k, s.actuators[k], units) {
                    let new = map.clamp(k, s.actuators[k], units);
                    match policy {
                        OutOfRange::Error => {
                            return Err(hand_err(HandError::AtSample {
                                sample: i + 1,
                                time_s: s.time_s,
                                problem: Box::new(problem),
                            }));
                        }
                        OutOfRange::Clamp => {
                            warnings.push(format!(
                                "sample {} (t = {} s): {problem}; clamped to {new}",
                                i + 1,
                                s.time_s
                            ));
                            s.actuators[k] = new;
                        }
                    }
                }
            }
        }
        Ok(warnings)
    }

    /// The CSV form, metadata in header comments.
    pub fn to_csv(&self) -> String {
        let m = &self.metadata;
        let units = match m.units {
            ActuatorUnits::Rad => "rad",
            ActuatorUnits::Deg => "deg",
            ActuatorUnits::Ticks => "ticks",
        };
        let hand = match m.hand {
            HandSide::Right => "right",
            HandSide::Left => "left",
        };
        let t = &m.t_cloud_wrist;
        let mut out = format!(
            "# tactile-recording: {}\n# units: {units}\n# hand: {hand}\n# cloud: {}\n# fingers: {}\n# T_cloud_wrist: {} {} {} {} {} {} {}\n",
            m.version,
            m.cloud,
            m.fingers,
            t.xyz[0],
            t.xyz[1],
            t.xyz[2],
            t.quat_xyzw[0],
            t.quat_xyzw[1],
            t.quat_xyzw[2],
            t.quat_xyzw[3]
        );
        let measured: Vec<Finger> = FINGERS
            .iter()
            .copied()
            .filter(|f| self.samples.iter().all(|s| s.measured.contains_key(f)))
            .collect();
        let mut header = vec!["time_s".to_owned()];
        header.extend(ACTUATOR_NAMES.iter().map(|s| (*s).to_owned()));
        for f in &measured {
            header.extend(["x", "y", "z"].iter().map(|a| format!("{}_{a}", f.name())));
        }
        out.push_str(&header.join(","));
        out.push('\n');
        for s in &self.samples {
            let mut row = vec![format!("{}", s.time_s)];
            row.extend(s.actuators.iter().map(|v| format!("{v}")));
            for f in &measured {
                row.extend(s.measured[f].iter().map(|v| format!("{v}")));
            }
            out.push_str(&row.join(","));
            out.push('\n');
        }
        out
    }

    /// Writes the recording atomically, as JSON for `.json` and CSV otherwise.
    pub fn save(&self, path: &Path) -> Result<(), Error> {
        let text = if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("json"))
        {
            serde_json::to_string_pretty(self)
                .map_err(|e| model_err(&path.display().to_string(), e.to_string()))?
        } else {
            self.to_csv()
        };
        crate::io::atomic::write(path, text.as_bytes())
    }

    /// The sample interval containing `time_s` and the interpolated actuator values.
    pub fn actuators_at(&self, time_s: f64) -> [f64; 8] {
        let s = &self.samples;
        let Some(first) = s.first() else {
            return [0.0; 8];
        };
        if time_s <= first.time_s {
            return first.actuators;
        }
        let i = s.partition_point(|x| x.time_s <= time_s);
        if i >= s.len() {
            return s[s.len() - 1].actuators;
        }
        let (a, b) = (&s[i - 1], &s[i]);
        let t = (time_s - a.time_s) / (b.time_s - a.time_s);
        std::array::from_fn(|k| a.actuators[k] + (b.actuators[k] - a.actuators[k]) * t)
    }
}
