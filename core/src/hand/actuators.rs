//! The RH8D's eight actuators (Dynamixel bus IDs 31–38) and how they map onto the URDF's eight
//! independent joints; values in radians, degrees or position ticks.
//!
//! | bus ID | actuator | URDF joint (suffix; `r_`/`l_` prefix) |
//! |---|---|---|
//! | 31 | wrist_rotation | `wrist_rotation_joint` |
//! | 32 | wrist_adduction | `wrist_adduction_joint` |
//! | 33 | wrist_flexion | `wrist_flexion_joint` |
//! | 34 | thumb_adduction | `thumb_adduction_joint` |
//! | 35 | thumb_flexion | `thumb_proximal_joint` (medial and distal mimic it) |
//! | 36 | index_flexion | `index_proximal_joint` |
//! | 37 | middle_flexion | `middle_proximal_joint` |
//! | 38 | ring_little_flexion | `ring_proximal_joint` (the little finger mimics it) |
//!
//! Ticks (0–4095 by default, configurable per actuator) map linearly onto the joint's limits:
//! the low tick is the lower limit, the high tick the upper one.

use super::error::{BindProblem, HandError};
use super::kinematics::JointValues;
use super::model::RobotModel;

/// Units of actuator values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ActuatorUnits {
    /// Radians: the joint value itself.
    Rad,
    /// Degrees.
    Deg,
    /// Dynamixel position ticks, mapped linearly onto the joint's limits.
    Ticks,
}

impl std::str::FromStr for ActuatorUnits {
    type Err = HandError;
    fn from_str(s: &str) -> Result<Self, HandError> {
        match s {
            "rad" => Ok(ActuatorUnits::Rad),
            "deg" => Ok(ActuatorUnits::Deg),
            "ticks" => Ok(ActuatorUnits::Ticks),
            other => Err(HandError::UnknownUnits {
                units: other.to_owned(),
            }),
        }
    }
}

/// The five fingers, thumb first.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum Finger {
    /// Thumb.
    Thumb,
    /// Index finger.
    Index,
    /// Middle finger.
    Middle,
    /// Ring finger.
    Ring,
    /// Little finger.
    Little,
}

/// All fingers, thumb first.
pub const FINGERS: [Finger; 5] = [
    Finger::Thumb,
    Finger::Index,
    Finger::Middle,
    Finger::Ring,
    Finger::Little,
];

impl Finger {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Finger::Thumb => "thumb",
            Finger::Index => "index",
            Finger::Middle => "middle",
            Finger::Ring => "ring",
            Finger::Little => "little",
        }
    }

    /// The fingertip link of this finger in `model`: `…<finger>_fingertip` (the maker's
    /// names), else `…<T|I|M|R|L>bumper` (the NICOL description's pads).
    pub fn fingertip_link(self, model: &RobotModel) -> Option<usize> {
        let suffix = format!("{}_fingertip", self.name());
        let letter = self.name()[..1].to_ascii_uppercase();
        let pad = format!("_{letter}bumper");
        model
            .links
            .iter()
            .position(|l| l.name.ends_with(&suffix))
            .or_else(|| model.links.iter().position(|l| l.name.ends_with(&pad)))
    }
}

/// Actuator names, in bus-ID order (31 first).
pub const ACTUATOR_NAMES: [&str; 8] = [
    "wrist_rotation",
    "wrist_adduction",
    "wrist_flexion",
    "thumb_adduction",
    "thumb_flexion",
    "index_flexion",
    "middle_flexion",
    "ring_little_flexion",
];

/// Bus ID of the first actuator.
pub const FIRST_BUS_ID: u8 = 31;

/// How one naming of the RH8D's joints binds the eight actuators.
struct Scheme {
    /// Shown in errors.
    name: &'static str,
    /// Per actuator: the joint it drives (by name suffix), `None` when the description leaves
    /// that joint out.
    primary: [Option<&'static str>; 8],
    /// Per actuator: joints that follow it, with their ratio, for descriptions that spell the
    /// tendon coupling out as separate joints instead of `<mimic>`.
    followers: [&'static [(&'static str, f64)]; 8],
    /// Limits of an actuator without a joint (the maker's, so recordings check the same).
    unbound_limits: [(f64, f64); 8],
}

const HALF_PI: f64 = std::f64::consts::FRAC_PI_2;
const QUARTER_PI: f64 = std::f64::consts::FRAC_PI_4;
/// The maker's actuator limits, from `rh8d_right.urdf`.
const MAKER_LIMITS: [(f64, f64); 8] = [
    (-HALF_PI, HALF_PI),
    (-QUARTER_PI, QUARTER_PI),
    (-QUARTER_PI, QUARTER_PI),
    (-0.6, QUARTER_PI),
    (-0.05, 0.8),
    (-0.05, 1.57),
    (-0.05, 1.57),
    (-0.05, 1.57),
];
/// The maker's distal-to-proximal coupling ratios (its `<mimic>` multipliers).
const THUMB_MEDIAL: f64 = 1.9625;
const THUMB_DISTAL: f64 = 0.5;
const FINGER_DISTAL: f64 = 0.6369426751592356;

const SCHEMES: [Scheme; 2] = [
    // The maker's description (and ours): couplings are <mimic> joints.
    Scheme {
        name: "Seed Robotics (…_wrist_rotation_joint, …)",
        primary: [
            Some("wrist_rotation_joint"),
            Some("wrist_adduction_joint"),
            Some("wrist_flexion_joint"),
            Some("thumb_adduction_joint"),
            Some("thumb_proximal_joint"),
            Some("index_proximal_joint"),
            Some("middle_proximal_joint"),
            Some("ring_proximal_joint"),
        ],
        followers: [&[]; 8],
        unbound_limits: MAKER_LIMITS,
    },
    // The NICOL robot's description: jointN names, every finger joint independent, and the
    // wrist rotation left to the arm.
    Scheme {
        name: "NICOL (joint7, joint8, jointT0, …)",
        primary: [
            None,
            Some("joint7"),
            Some("joint8"),
            Some("jointT0"),
            Some("jointT1"),
            Some("jointI1"),
            Some("jointM1"),
            Some("jointR1"),
        ],
        followers: [
            &[],
            &[],
            &[],
            &[],
            &[("jointT2", THUMB_MEDIAL), ("jointT3", THUMB_DISTAL)],
            &[("jointI2", 1.0), ("jointI3", FINGER_DISTAL)],
            &[("jointM2", 1.0), ("jointM3", FINGER_DISTAL)],
            &[
                ("jointR2", 1.0),
                ("jointR3", FINGER_DISTAL),
                ("jointL1", 1.0),
                ("jointL2", 1.0),
                ("jointL3", FINGER_DISTAL),
            ],
        ],
        unbound_limits: MAKER_LIMITS,
    },
];

fn unique_joint(model: &RobotModel, suffix: &'static str) -> Result<usize, BindProblem> {
    let matches: Vec<usize> = (0..model.joints.len())
        .filter(|&j| model.joints[j].name.ends_with(suffix))
        .collect();
    let joint = match matches.as_slice() {
        [j] => *j,
        [] => return Err(BindProblem::NoJoint { suffix }),
        _ => return Err(BindProblem::SeveralJoints { suffix }),
    };
    if !model.joints[joint].is_independent() {
        return Err(BindProblem::NotIndependent {
            joint: model.joints[joint].name.clone(),
        });
    }
    Ok(joint)
}

/// One actuator bound to its joint.
#[derive(Debug, Clone, PartialEq)]
pub struct Actuator {
    /// Dynamixel bus ID (31–38).
    pub bus_id: u8,
    /// Name, e.g. `index_flexion`.
    pub name: &'static str,
    /// Index of the joint it drives; `None` when the model has no such joint (the value is
    /// then checked but moves nothing).
    pub joint: Option<usize>,
    /// Joints that follow it (index, ratio), clamped to their own limits.
    pub followers: Vec<(usize, f64)>,
    /// Joint limits (radians).
    pub limits: (f64, f64),
    /// Ticks at the lower and upper limit.
    pub ticks: (f64, f64),
}

/// The eight actuators of an RH8D model.
#[derive(Debug, Clone, PartialEq)]
pub struct ActuatorMap {
    /// In bus-ID order.
    pub actuators: Vec<Actuator>,
}

impl ActuatorMap {
    /// Binds the eight actuators to `model`'s joints (by name suffix, either hand), in the
    /// maker's naming or the NICOL description's.
    pub fn for_model(model: &RobotModel) -> Result<ActuatorMap, HandError> {
        let mut attempts = Vec::new();
        for scheme in &SCHEMES {
            match ActuatorMap::bind(model, scheme) {
                Ok(map) => return Ok(map),
                Err(e) => attempts.push((scheme.name, e)),
            }
        }
        Err(HandError::NotRh8d { attempts })
    }

    fn bind(model: &RobotModel, scheme: &Scheme) -> Result<ActuatorMap, BindProblem> {
        let mut actuators = Vec::with_capacity(8);
        for k in 0..8 {
            let joint = scheme.primary[k]
                .map(|suffix| unique_joint(model, suffix))
                .transpose()?;
            let followers = scheme.followers[k]
                .iter()
                .map(|(suffix, ratio)| unique_joint(model, suffix).map(|j| (j, *ratio)))
                .collect::<Result<Vec<_>, _>>()?;
            let limits = match joint {
                Some(j) => model.joints[j]
                    .limits
                    .unwrap_or((-std::f64::consts::PI, std::f64::consts::PI)),
                None => scheme.unbound_limits[k],
            };
            actuators.push(Actuator {
                bus_id: FIRST_BUS_ID + k as u8,
                name: ACTUATOR_NAMES[k],
                joint,
                followers,
                limits,
                ticks: (0.0, 4095.0),
            });
        }
        Ok(ActuatorMap { actuators })
    }

    /// The actuator with this name or bus ID (`"index_flexion"` or `"36"`).
    pub fn find(&self, key: &str) -> Option<usize> {
        self.actuators
            .iter()
            .position(|a| a.name == key || key.parse::<u8>().is_ok_and(|id| id == a.bus_id))
    }

    /// Converts a value of actuator `k` to its joint value in radians; errors when the value is
    /// not finite or out of range.
    pub fn to_joint(&self, k: usize, value: f64, units: ActuatorUnits) -> Result<f64, HandError> {
        let a = &self.actuators[k];
        if !value.is_finite() {
            return Err(HandError::ActuatorNotFinite {
                actuator: a.name,
                bus_id: a.bus_id,
                value,
            });
        }
        let (lo, hi) = a.limits;
        let q = match units {
            ActuatorUnits::Rad => value,
            ActuatorUnits::Deg => value.to_radians(),
            ActuatorUnits::Ticks => {
                let (t0, t1) = a.ticks;
                let (tmin, tmax) = (t0.min(t1), t0.max(t1));
                if !(tmin..=tmax).contains(&value) {
                    return Err(HandError::TicksOutOfRange {
                        actuator: a.name,
                        bus_id: a.bus_id,
                        ticks: value,
                        min: tmin,
                        max: tmax,
                    });
                }
                lo + (value - t0) / (t1 - t0) * (hi - lo)
            }
        };
        if !(lo - 1e-9..=hi + 1e-9).contains(&q) {
            return Err(HandError::ActuatorOutOfLimits {
                actuator: a.name,
                bus_id: a.bus_id,
                angle_rad: q,
                lower_rad: lo,
                upper_rad: hi,
            });
        }
        Ok(q.clamp(lo, hi))
    }

    /// The nearest value of actuator `k` within its joint's limits, in the same units.
    pub fn clamp(&self, k: usize, value: f64, units: ActuatorUnits) -> f64 {
        let a = &self.actuators[k];
        let (lo, hi) = a.limits;
        let q = match units {
            ActuatorUnits::Rad => value,
            ActuatorUnits::Deg => value.to_radians(),
            ActuatorUnits::Ticks => lo + (value - a.ticks.0) / (a.ticks.1 - a.ticks.0) * (hi - lo),
        };
        self.from_joint(k, q.clamp(lo, hi), units)
    }

    /// Converts a joint value (radians) back to actuator units.
    pub fn from_joint(&self, k: usize, q: f64, units: ActuatorUnits) -> f64 {
        let a = &self.actuators[k];
        match units {
            ActuatorUnits::Rad => q,
            ActuatorUnits::Deg => q.to_degrees(),
            ActuatorUnits::Ticks => {
                let (lo, hi) = a.limits;
                a.ticks.0 + (q - lo) / (hi - lo) * (a.ticks.1 - a.ticks.0)
            }
        }
    }

    /// Joint values from the eight actuator values.
    pub fn joint_values(
        &self,
        model: &RobotModel,
        values: &[f64],
        units: ActuatorUnits,
    ) -> Result<JointValues, HandError> {
        if values.len() != self.actuators.len() {
            return Err(HandError::ActuatorCount {
                given: values.len(),
                expected: self.actuators.len(),
            });
        }
        let mut out = JointValues::zero();
        for (k, &v) in values.iter().enumerate() {
            let q = self.to_joint(k, v, units)?;
            let a = &self.actuators[k];
            if let Some(j) = a.joint {
                out.set(model, &model.joints[j].name, q)?;
            }
            for &(j, ratio) in &a.followers {
                let f = ratio * q;
                let f = match model.joints[j].limits {
                    Some((lo, hi)) => f.clamp(lo.min(hi), hi.max(lo)),
                    None => f,
                };
                out.set(model, &model.joints[j].name, f)?;
            }
        }
        Ok(out)
    }
}
