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
//! The joints are found by name (the maker's suffixes, either hand, or the NICOL description's
//! `jointN` names) or, for any other naming, by structure: 19 revolute joints, a serial wrist
//! chain of three from the base, then a palm with a thumb of four joints and four fingers of
//! three, ordered index to little by their distance from the thumb's base. Couplings the
//! description leaves independent follow the maker's ratios.
//!
//! Ticks (0–4095 by default, configurable per actuator) map linearly onto the joint's limits:
//! the low tick is the lower limit, the high tick the upper one.

use super::error::{BindProblem, HandError};
use super::kinematics::{JointValues, forward};
use super::model::{JointKind, RobotModel};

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
    /// Each finger's fingertip link, thumb first, for the fingers the model has.
    pub fingertips: Vec<(Finger, usize)>,
}

/// Shown in errors for the structural binding.
const BY_STRUCTURE: &str = "by structure (wrist chain of 3, thumb of 4, four fingers of 3)";

impl ActuatorMap {
    /// Binds the eight actuators to `model`'s joints: by name suffix (either hand) in the
    /// maker's naming or the NICOL description's, else by the hand's structure.
    pub fn for_model(model: &RobotModel) -> Result<ActuatorMap, HandError> {
        let mut attempts = Vec::new();
        for scheme in &SCHEMES {
            match ActuatorMap::bind(model, scheme) {
                Ok(mut map) => {
                    map.fingertips = FINGERS
                        .iter()
                        .filter_map(|&f| Some((f, f.fingertip_link(model)?)))
                        .collect();
                    return Ok(map);
                }
                Err(e) => attempts.push((scheme.name, e)),
            }
        }
        match ActuatorMap::bind_by_structure(model) {
            Ok(map) => Ok(map),
            Err(e) => {
                attempts.push((BY_STRUCTURE, e));
                Err(HandError::NotRh8d { attempts })
            }
        }
    }

    /// Binds by the kinematic tree alone, whatever the joints are called (see the module
    /// documentation).
    fn bind_by_structure(model: &RobotModel) -> Result<ActuatorMap, BindProblem> {
        let structure = |m: String| BindProblem::Structure(m);
        let revolute = model
            .joints
            .iter()
            .filter(|j| matches!(j.kind, JointKind::Revolute | JointKind::Continuous))
            .count();
        let prismatic = model
            .joints
            .iter()
            .filter(|j| j.kind == JointKind::Prismatic)
            .count();
        if revolute != 19 || prismatic != 0 {
            return Err(structure(format!(
                "19 revolute joints expected, the model has {revolute} (and {prismatic} prismatic)"
            )));
        }
        let tree = Tree::new(model);
        // The wrist: the serial chain from the base up to the first link where motion branches.
        let mut wrist = Vec::new();
        let mut link = model.root;
        let palm = loop {
            match tree.moving_children(link).as_slice() {
                [j] => {
                    if tree.moves(*j) {
                        wrist.push(*j);
                    }
                    link = model.joints[*j].child;
                }
                [] => return Err(structure("nothing moves beyond the wrist".to_owned())),
                _ => break link,
            }
        };
        if wrist.len() != 3 {
            return Err(structure(format!(
                "the wrist chain up to link '{}' has {} joints, 3 expected",
                model.links[palm].name,
                wrist.len()
            )));
        }
        let branches = tree
            .moving_children(palm)
            .into_iter()
            .map(|j| tree.serial_branch(j))
            .collect::<Result<Vec<_>, _>>()
            .map_err(structure)?;
        let lengths: Vec<usize> = branches.iter().map(|b| b.joints.len()).collect();
        let mut sorted = lengths.clone();
        sorted.sort_unstable();
        if sorted != [3, 3, 3, 3, 4] {
            return Err(structure(format!(
                "link '{}' carries branches of {lengths:?} joints; a thumb of 4 and four fingers of 3 expected",
                model.links[palm].name
            )));
        }
        let (thumb, mut fingers): (Vec<Branch>, Vec<Branch>) =
            branches.into_iter().partition(|b| b.joints.len() == 4);
        // Index to little: ordered by the distance of each finger's base from the thumb's.
        let poses = forward(model, &JointValues::zero());
        let base = |b: &Branch| poses[model.joints[b.joints[0]].child].translation;
        let thumb_base = base(&thumb[0]);
        let distance = |b: &Branch| {
            let p = base(b);
            (0..3).map(|k| (p[k] - thumb_base[k]).powi(2)).sum::<f64>()
        };
        fingers.sort_by(|a, b| distance(a).total_cmp(&distance(b)));
        let thumb = &thumb[0];
        let (index, middle, ring, little) = (&fingers[0], &fingers[1], &fingers[2], &fingers[3]);

        let primary = [
            wrist[0],
            wrist[1],
            wrist[2],
            thumb.joints[0],
            thumb.joints[1],
            index.joints[0],
            middle.joints[0],
            ring.joints[0],
        ];
        // Couplings spelled out as independent joints follow their actuator at the maker's ratio.
        let coupled = |pairs: &[(usize, f64)]| -> Vec<(usize, f64)> {
            pairs
                .iter()
                .copied()
                .filter(|&(j, _)| model.joints[j].is_independent())
                .collect()
        };
        let finger_followers =
            |b: &Branch| coupled(&[(b.joints[1], 1.0), (b.joints[2], FINGER_DISTAL)]);
        let mut ring_followers = finger_followers(ring);
        ring_followers.extend(coupled(&[
            (little.joints[0], 1.0),
            (little.joints[1], 1.0),
            (little.joints[2], FINGER_DISTAL),
        ]));
        let followers = [
            Vec::new(),
            Vec::new(),
            Vec::new(),
            Vec::new(),
            coupled(&[
                (thumb.joints[2], THUMB_MEDIAL),
                (thumb.joints[3], THUMB_DISTAL),
            ]),
            finger_followers(index),
            finger_followers(middle),
            ring_followers,
        ];
        let mut actuators = Vec::with_capacity(8);
        for (k, (&joint, followers)) in primary.iter().zip(followers).enumerate() {
            if !model.joints[joint].is_independent() {
                return Err(BindProblem::NotIndependent {
                    joint: model.joints[joint].name.clone(),
                });
            }
            actuators.push(Actuator {
                bus_id: FIRST_BUS_ID + k as u8,
                name: ACTUATOR_NAMES[k],
                joint: Some(joint),
                followers,
                limits: model.joints[joint]
                    .limits
                    .unwrap_or((-std::f64::consts::PI, std::f64::consts::PI)),
                ticks: (0.0, 4095.0),
            });
        }
        let fingertips = [thumb, index, middle, ring, little]
            .iter()
            .zip(FINGERS)
            .map(|(b, f)| (f, b.end_link))
            .collect();
        Ok(ActuatorMap {
            actuators,
            fingertips,
        })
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
        Ok(ActuatorMap {
            actuators,
            fingertips: Vec::new(),
        })
    }

    /// The fingertip link of `finger`, if the model has that finger.
    pub fn fingertip(&self, finger: Finger) -> Option<usize> {
        self.fingertips
            .iter()
            .find(|(f, _)| *f == finger)
            .map(|&(_, l)| l)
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

/// A serial branch of the tree: its moving joints from the base outwards and the link it ends in.
struct Branch {
    joints: Vec<usize>,
    end_link: usize,
}

/// The kinematic tree seen from its links: child joints and how much moves below each link.
struct Tree<'a> {
    model: &'a RobotModel,
    children: Vec<Vec<usize>>,
    moving_below: Vec<usize>,
}

impl<'a> Tree<'a> {
    fn new(model: &'a RobotModel) -> Self {
        let mut children = vec![Vec::new(); model.links.len()];
        let mut moving_below = vec![0; model.links.len()];
        // Joints are ordered root outwards: walking them backwards sees children first.
        for (k, j) in model.joints.iter().enumerate().rev() {
            children[j.parent].push(k);
            moving_below[j.parent] +=
                moving_below[j.child] + usize::from(j.kind != JointKind::Fixed);
        }
        for c in &mut children {
            c.reverse();
        }
        Tree {
            model,
            children,
            moving_below,
        }
    }

    fn moves(&self, joint: usize) -> bool {
        self.model.joints[joint].kind != JointKind::Fixed
    }

    /// Child joints of `link` that move or have motion beyond them.
    fn moving_children(&self, link: usize) -> Vec<usize> {
        self.children[link]
            .iter()
            .copied()
            .filter(|&j| self.moves(j) || self.moving_below[self.model.joints[j].child] > 0)
            .collect()
    }

    /// Follows a branch from `first` to its end; the end link is the last moving link, or a
    /// link fixed beyond it (the one named like a tip when there are several).
    fn serial_branch(&self, first: usize) -> Result<Branch, String> {
        let mut joints = Vec::new();
        let mut joint = first;
        loop {
            if self.moves(joint) {
                joints.push(joint);
            }
            let link = self.model.joints[joint].child;
            match self.moving_children(link).as_slice() {
                [] => {
                    return Ok(Branch {
                        joints,
                        end_link: self.fixed_end(link),
                    });
                }
                [next] => joint = *next,
                _ => {
                    return Err(format!(
                        "the branch splits again at link '{}'",
                        self.model.links[link].name
                    ));
                }
            }
        }
    }

    /// The link a fixed sub-tree under `link` ends in: its only child, or the child named like
    /// a tip, followed down; `link` itself when neither exists.
    fn fixed_end(&self, mut link: usize) -> usize {
        loop {
            let kids = &self.children[link];
            let next = match kids.as_slice() {
                [] => return link,
                [only] => *only,
                many => match many.iter().find(|&&j| {
                    super::tips::is_tip_name(&self.model.links[self.model.joints[j].child].name)
                }) {
                    Some(&j) => j,
                    None => return link,
                },
            };
            link = self.model.joints[next].child;
        }
    }
}
