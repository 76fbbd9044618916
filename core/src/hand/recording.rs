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
//!
//! A wrist that moves during the grasp (an approach) is recorded by seven optional columns,
//! all or none: `wrist_pose_x, wrist_pose_y, wrist_pose_z` (metres) and `wrist_pose_qx,
//! wrist_pose_qy, wrist_pose_qz, wrist_pose_qw` (a unit quaternion), `T_cloud_wrist` at that
//! sample; without them the wrist stays at the metadata's `T_cloud_wrist`.
//!
//! A robot that is not an RH8D is recorded by its joints instead: every column after `time_s` is
//! an independent joint's name (radians, or metres for a prismatic joint; `units: deg` turns the
//! revolute ones into degrees), `hand` and `fingers` are optional, and the joints are checked
//! against the model when the recording is played on it:
//! ```text
//! # tactile-recording: 1
//! # units: rad
//! time_s,finger_joint,wrist_joint
//! 0.0,0.0,0.1
//! ```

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

    /// The pose a fraction `t` (0..1) of the way from `self` to `to`: position linear,
    /// orientation along the shorter great arc (spherical interpolation).
    pub fn lerp(&self, to: &WristPose, t: f64) -> WristPose {
        let xyz = std::array::from_fn(|k| self.xyz[k] + (to.xyz[k] - self.xyz[k]) * t);
        let a = self.quat_xyzw;
        let mut b = to.quat_xyzw;
        let mut cos = (0..4).map(|k| a[k] * b[k]).sum::<f64>();
        if cos < 0.0 {
            b = b.map(|c| -c);
            cos = -cos;
        }
        let (wa, wb) = if cos > 0.9995 {
            (1.0 - t, t)
        } else {
            let angle = cos.clamp(-1.0, 1.0).acos();
            let sin = angle.sin();
            (((1.0 - t) * angle).sin() / sin, (t * angle).sin() / sin)
        };
        let q: [f64; 4] = std::array::from_fn(|k| a[k] * wa + b[k] * wb);
        let n = q.iter().map(|c| c * c).sum::<f64>().sqrt();
        WristPose {
            xyz,
            quat_xyzw: q.map(|c| c / n),
        }
    }
}

/// The names of the per-sample wrist columns, in the order of [`WristPose`]'s `xyz` then
/// `quat_xyzw`.
pub const WRIST_COLUMNS: [&str; 7] = [
    "wrist_pose_x",
    "wrist_pose_y",
    "wrist_pose_z",
    "wrist_pose_qx",
    "wrist_pose_qy",
    "wrist_pose_qz",
    "wrist_pose_qw",
];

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
    /// The joints a joint recording drives, by name, in the order of [`Sample::joints`];
    /// empty for an RH8D recording, which drives the eight actuators.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub joints: Vec<String>,
}

/// One sample.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Sample {
    /// Seconds since the start.
    pub time_s: f64,
    /// The eight actuator values, bus IDs 31..38, in the recording's units (zeros in a joint
    /// recording).
    #[serde(default)]
    pub actuators: [f64; 8],
    /// A joint recording's joint values, in the order of [`Metadata::joints`].
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub joints: Vec<f64>,
    /// Measured fingertip positions (wrist frame, metres), where recorded.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub measured: BTreeMap<Finger, [f64; 3]>,
    /// `T_cloud_wrist` at this sample when the wrist moves (every sample or none has one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wrist: Option<WristPose>,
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

fn metadata_from(
    map: &BTreeMap<String, String>,
    source: &str,
    joints: Vec<String>,
) -> Result<Metadata, Error> {
    let by_joints = !joints.is_empty();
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
    if by_joints && units == ActuatorUnits::Ticks {
        return Err(model_err(
            source,
            "metadata: a joint recording is in rad or deg; ticks belong to the RH8D's actuators"
                .to_owned(),
        ));
    }
    let hand = match map.get("hand").map(String::as_str) {
        None if by_joints => HandSide::Right,
        None => return Err(model_err(source, "metadata: 'hand' is missing".to_owned())),
        Some("right") => HandSide::Right,
        Some("left") => HandSide::Left,
        Some(other) => {
            return Err(model_err(
                source,
                format!("metadata: hand '{other}' is not right or left"),
            ));
        }
    };
    let fingers: u8 = match map.get("fingers") {
        None if by_joints => 0,
        _ => get("fingers")?
            .parse()
            .ok()
            .filter(|f| (2..=5).contains(f))
            .ok_or_else(|| {
                model_err(
                    source,
                    "metadata: 'fingers' must be 2, 3, 4 or 5".to_owned(),
                )
            })?,
    };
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
        joints,
    })
}

/// What `policy` makes of an out-of-range value of sample `index` (0-based): an error, or a
/// warning saying it becomes `clamped` (which the caller then stores).
fn out_of_range(
    policy: OutOfRange,
    index: usize,
    time_s: f64,
    problem: HandError,
    clamped: f64,
    warnings: &mut Vec<String>,
) -> Result<(), HandError> {
    match policy {
        OutOfRange::Error => Err(HandError::AtSample {
            sample: index + 1,
            time_s,
            problem: Box::new(problem),
        }),
        OutOfRange::Clamp => {
            warnings.push(format!(
                "sample {} (t = {time_s} s): {problem}; clamped to {clamped}",
                index + 1
            ));
            Ok(())
        }
    }
}

enum Column {
    Time,
    Actuator(usize),
    Measured(Finger, usize),
    /// A joint recording's joint, by position among the joint columns.
    Joint(usize),
    /// A per-sample wrist pose component, by position in [`WRIST_COLUMNS`].
    Wrist(usize),
}

fn column_of(name: &str) -> Option<Column> {
    if name == "time_s" {
        return Some(Column::Time);
    }
    if let Some(k) = ACTUATOR_NAMES.iter().position(|a| *a == name) {
        return Some(Column::Actuator(k));
    }
    if let Some(k) = WRIST_COLUMNS.iter().position(|a| *a == name) {
        return Some(Column::Wrist(k));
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
        let (header_line, header) = header
            .ok_or_else(|| model_err(source, "no header row (time_s, actuators…)".to_owned()))?;
        let mut columns = Vec::new();
        let mut seen_actuator = [false; 8];
        let mut seen_time = false;
        let mut measured_axes: BTreeMap<Finger, [bool; 3]> = BTreeMap::new();
        let mut joint_names: Vec<String> = Vec::new();
        let mut seen_wrist = [false; 7];
        for (c, name) in header.split(',').map(str::trim).enumerate() {
            if name.is_empty() {
                return Err(model_err(
                    source,
                    format!(
                        "line {}, column {}: empty column name",
                        header_line + 1,
                        c + 1
                    ),
                ));
            }
            // Any other name is a joint of a joint recording, checked against the model later.
            let col = column_of(name).unwrap_or_else(|| {
                if let Some(k) = joint_names.iter().position(|j| j == name) {
                    Column::Joint(k)
                } else {
                    joint_names.push(name.to_owned());
                    Column::Joint(joint_names.len() - 1)
                }
            });
            let duplicate = match &col {
                Column::Time => std::mem::replace(&mut seen_time, true),
                Column::Actuator(k) => std::mem::replace(&mut seen_actuator[*k], true),
                Column::Measured(f, a) => {
                    std::mem::replace(&mut measured_axes.entry(*f).or_default()[*a], true)
                }
                Column::Joint(k) => columns
                    .iter()
                    .any(|c| matches!(c, Column::Joint(j) if j == k)),
                Column::Wrist(k) => std::mem::replace(&mut seen_wrist[*k], true),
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
        let any_actuator = seen_actuator.iter().any(|s| *s);
        if !joint_names.is_empty() && (any_actuator || !measured_axes.is_empty()) {
            return Err(model_err(
                source,
                format!(
                    "the header mixes the RH8D's actuator columns with columns that are not \
                     actuators ({}); a recording drives either the eight actuators or a robot's \
                     joints by name",
                    joint_names.join(", ")
                ),
            ));
        }
        let by_joints = !joint_names.is_empty();
        if let Some(k) = seen_actuator.iter().position(|s| !s)
            && !by_joints
        {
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
        let has_wrist = seen_wrist.iter().any(|s| *s);
        if has_wrist && seen_wrist.iter().any(|s| !s) {
            return Err(model_err(
                source,
                format!(
                    "a moving wrist needs all seven columns {}",
                    WRIST_COLUMNS.join(", ")
                ),
            ));
        }
        let metadata = match metadata {
            Some(m) if meta.is_empty() => Metadata {
                joints: joint_names.clone(),
                ..m
            },
            _ => metadata_from(&meta, source, joint_names.clone())?,
        };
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
                joints: vec![0.0; joint_names.len()],
                measured: BTreeMap::new(),
                wrist: None,
            };
            let mut wrist = [0.0f64; 7];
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
                    Column::Joint(k) => sample.joints[*k] = v,
                    Column::Wrist(k) => wrist[*k] = v,
                }
            }
            if has_wrist {
                let q = [wrist[3], wrist[4], wrist[5], wrist[6]];
                let norm = q.iter().map(|c| c * c).sum::<f64>().sqrt();
                if (norm - 1.0).abs() > 1e-3 {
                    return Err(model_err(
                        source,
                        format!(
                            "line {}: the wrist quaternion has norm {norm:.4}, not 1",
                            n + 1
                        ),
                    ));
                }
                sample.wrist = Some(WristPose {
                    xyz: [wrist[0], wrist[1], wrist[2]],
                    quat_xyzw: q.map(|c| c / norm),
                });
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
        let moving = self.samples[0].wrist.is_some();
        let mut previous = f64::NEG_INFINITY;
        for (i, s) in self.samples.iter().enumerate() {
            if s.wrist.is_some() != moving {
                return Err(model_err(
                    source,
                    format!(
                        "sample {}: a wrist pose is given for some samples and not others",
                        i + 1
                    ),
                ));
            }
            if let Some(w) = &s.wrist {
                let norm = w.quat_xyzw.iter().map(|c| c * c).sum::<f64>().sqrt();
                if w.xyz.iter().chain(&w.quat_xyzw).any(|v| !v.is_finite())
                    || (norm - 1.0).abs() > 1e-3
                {
                    return Err(model_err(
                        source,
                        format!(
                            "sample {}: the wrist pose needs finite numbers and a unit quaternion",
                            i + 1
                        ),
                    ));
                }
            }
            if s.joints.len() != self.metadata.joints.len() {
                return Err(model_err(
                    source,
                    format!(
                        "sample {}: {} joint values for the {} joints named",
                        i + 1,
                        s.joints.len(),
                        self.metadata.joints.len()
                    ),
                ));
            }
            if !s.time_s.is_finite()
                || s.actuators.iter().chain(&s.joints).any(|v| !v.is_finite())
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
        if self.is_joint_recording() {
            return self.check_joint_limits(model, policy, source);
        }
        let map = ActuatorMap::for_model(model).map_err(hand_err)?;
        let units = self.metadata.units;
        let mut warnings = Vec::new();
        for (i, s) in self.samples.iter_mut().enumerate() {
            for k in 0..8 {
                if let Err(problem) = map.to_joint(k, s.actuators[k], units) {
                    let new = map.clamp(k, s.actuators[k], units);
                    out_of_range(policy, i, s.time_s, problem, new, &mut warnings)
                        .map_err(hand_err)?;
                    s.actuators[k] = new;
                }
            }
        }
        Ok(warnings)
    }

    /// [`Recording::check_limits`] for a joint recording: every joint named is an independent
    /// joint of `model`, every value within its limits (degrees converted for revolute joints).
    fn check_joint_limits(
        &mut self,
        model: &RobotModel,
        policy: OutOfRange,
        source: &str,
    ) -> Result<Vec<String>, Error> {
        let hand_err = |problem| Error::Hand {
            source_name: source.to_owned(),
            problem,
        };
        let joints =
            super::drive::Drive::joints_named(model, &self.metadata.joints).map_err(hand_err)?;
        let units = self.metadata.units;
        let mut warnings = Vec::new();
        for (i, s) in self.samples.iter_mut().enumerate() {
            for (c, &j) in joints.iter().enumerate() {
                let joint = &model.joints[j];
                let q = super::drive::joint_value(joint, s.joints[c], units);
                let Some((lo, hi)) = joint.limits else {
                    continue;
                };
                if (lo - 1e-9..=hi + 1e-9).contains(&q) {
                    continue;
                }
                let problem = HandError::JointOutOfLimits {
                    joint: joint.name.clone(),
                    value: q,
                    lower: lo,
                    upper: hi,
                };
                let new = super::drive::joint_value_in(joint, q.clamp(lo, hi), units);
                out_of_range(policy, i, s.time_s, problem, new, &mut warnings).map_err(hand_err)?;
                s.joints[c] = new;
            }
        }
        Ok(warnings)
    }

    /// True when the recording drives a robot's joints by name, not the RH8D's actuators.
    pub fn is_joint_recording(&self) -> bool {
        !self.metadata.joints.is_empty()
    }

    /// The names of the recorded channels: the actuators, or the joints of a joint recording.
    pub fn channel_names(&self) -> Vec<String> {
        if self.is_joint_recording() {
            self.metadata.joints.clone()
        } else {
            ACTUATOR_NAMES.iter().map(|s| (*s).to_owned()).collect()
        }
    }

    /// A sample's recorded values: its actuators, or its joints in a joint recording.
    pub fn channels<'a>(&self, sample: &'a Sample) -> &'a [f64] {
        if self.is_joint_recording() {
            &sample.joints
        } else {
            &sample.actuators
        }
    }

    /// Where `time_s` falls: the samples before and after it and the fraction between them
    /// (the first or last sample twice outside the recording); `None` without samples.
    fn bracket(&self, time_s: f64) -> Option<(&Sample, &Sample, f64)> {
        let s = &self.samples;
        let first = s.first()?;
        if time_s <= first.time_s {
            return Some((first, first, 0.0));
        }
        let i = s.partition_point(|x| x.time_s <= time_s);
        if i >= s.len() {
            let last = &s[s.len() - 1];
            return Some((last, last, 0.0));
        }
        let (a, b) = (&s[i - 1], &s[i]);
        Some((a, b, (time_s - a.time_s) / (b.time_s - a.time_s)))
    }

    /// The recorded values at `time_s`, interpolated between samples (see
    /// [`Recording::channels`]).
    pub fn channels_at(&self, time_s: f64) -> Vec<f64> {
        let Some((a, b, t)) = self.bracket(time_s) else {
            return Vec::new();
        };
        let (a, b) = (self.channels(a), self.channels(b));
        a.iter().zip(b).map(|(a, b)| a + (b - a) * t).collect()
    }

    /// A recording of one pose of the eight actuators at time 0 (the contacts of a live pose).
    pub fn one_pose(metadata: Metadata, actuators: [f64; 8]) -> Recording {
        Recording {
            metadata,
            samples: vec![Sample {
                time_s: 0.0,
                actuators,
                joints: Vec::new(),
                measured: BTreeMap::new(),
                wrist: None,
            }],
        }
    }

    /// True when the samples carry their own wrist pose (the wrist moves).
    pub fn has_moving_wrist(&self) -> bool {
        self.samples.first().is_some_and(|s| s.wrist.is_some())
    }

    /// `T_cloud_wrist` at a sample: its own pose, or the metadata's.
    pub fn wrist_of(&self, sample: &Sample) -> WristPose {
        sample.wrist.unwrap_or(self.metadata.t_cloud_wrist)
    }

    /// `T_cloud_wrist` at `time_s`, interpolated between samples when the wrist moves.
    pub fn wrist_at(&self, time_s: f64) -> WristPose {
        match self.bracket(time_s) {
            Some((a, b, t)) if self.has_moving_wrist() => {
                self.wrist_of(a).lerp(&self.wrist_of(b), t)
            }
            _ => self.metadata.t_cloud_wrist,
        }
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
        let fingers = if self.is_joint_recording() && m.fingers == 0 {
            String::new()
        } else {
            format!("# fingers: {}\n", m.fingers)
        };
        let mut out = format!(
            "# tactile-recording: {}\n# units: {units}\n# hand: {hand}\n# cloud: {}\n{fingers}# T_cloud_wrist: {} {} {} {} {} {} {}\n",
            m.version,
            m.cloud,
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
            .filter(|f| {
                !self.samples.is_empty() && self.samples.iter().all(|s| s.measured.contains_key(f))
            })
            .collect();
        let mut header = vec!["time_s".to_owned()];
        header.extend(self.channel_names());
        for f in &measured {
            header.extend(["x", "y", "z"].iter().map(|a| format!("{}_{a}", f.name())));
        }
        let moving = self.has_moving_wrist();
        if moving {
            header.extend(WRIST_COLUMNS.iter().map(|c| (*c).to_owned()));
        }
        out.push_str(&header.join(","));
        out.push('\n');
        for s in &self.samples {
            let mut row = vec![format!("{}", s.time_s)];
            row.extend(self.channels(s).iter().map(|v| format!("{v}")));
            for f in &measured {
                row.extend(s.measured[f].iter().map(|v| format!("{v}")));
            }
            if moving {
                let w = self.wrist_of(s);
                row.extend(w.xyz.iter().chain(&w.quat_xyzw).map(|v| format!("{v}")));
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

    /// The actuator values at `time_s`, interpolated between samples.
    pub fn actuators_at(&self, time_s: f64) -> [f64; 8] {
        let Some((a, b, t)) = self.bracket(time_s) else {
            return [0.0; 8];
        };
        std::array::from_fn(|k| a.actuators[k] + (b.actuators[k] - a.actuators[k]) * t)
    }
}
