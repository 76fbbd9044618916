//! Auto-grasp that chooses the wrist pose: the RH8D approaches an upright object from the side,
//! palm towards it, and closes the chosen fingers until each touches.
//!
//! The object is found in the cloud at the grasp height (the target's, else the middle of what
//! stands on the table): a circle fitted to the points of a 2 cm slice gives its axis and radius.
//! Candidate poses put the wrist's x axis along the object's axis (the fingers spread along it and
//! curl around it, the palm facing it), from eight directions around it, thumb up or down, with
//! the object at several places in front of the palm, the thumb at several adductions and the
//! palm turned a little about the fingers' direction (so that a coupled finger, ring or little,
//! is not kept off the object by its partner touching first). Each
//! candidate is closed with [`super::contacts::auto_grasp`] and checked with the contact search:
//! a pose where any pad sinks in by more than the tolerance at any sample is dropped; of the rest
//! the one kept is where the most requested fingers touch, then where no phalanx of the closed
//! hand comes into the object, then where the thumb best opposes the other fingers.
//!
//! The recording starts with the approach: the open hand moves in along its palm's normal from
//! `approach_m` away (the samples carry the moving wrist pose), then the fingers close; the
//! contact search checks the whole motion.

use rayon::prelude::*;

use super::actuators::{ActuatorMap, ActuatorUnits, Finger};
use super::contacts::{self, ContactParams, Object};
use super::error::HandError;
use super::kinematics::forward;
use super::model::RobotModel;
use super::pose::Pose;
use super::recording::{Metadata, Recording, Sample, WristPose};

/// Half the height of the slice the object's circle is fitted to, metres.
const SLICE_HALF_M: f64 = 0.01;
/// How far the palm's surface lies in front of the wrist frame's y = 0 plane, metres.
const PALM_HALF_THICKNESS_M: f64 = 0.013;

/// An upright object's axis and radius at the grasp height.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Upright {
    /// A point on the axis at the grasp height, cloud frame.
    pub centre: [f64; 3],
    /// Radius at that height, metres.
    pub radius_m: f64,
}

/// What the auto-grasp chose, and how each requested finger ended.
#[derive(Debug, Clone, PartialEq)]
pub struct AutoGrasp {
    /// The grasp, from the open hand to every finger closed.
    pub recording: Recording,
    /// The object as found in the cloud.
    pub object: Upright,
    /// Per requested finger: its gap at the end, metres (`None`: it never touches).
    pub fingers: Vec<(Finger, Option<f64>)>,
    /// How well the thumb opposes the other fingers: the dot product of its contact normal with
    /// the mean of theirs (−1 is squarely opposite), when the thumb and another finger touch.
    pub opposition: Option<f64>,
}

/// Fits a circle to (x, z) points (Kåsa's algebraic fit): centre and radius.
fn fit_circle(points: &[[f64; 2]]) -> Option<([f64; 2], f64)> {
    if points.len() < 8 {
        return None;
    }
    // Minimise Σ (x² + z² + D x + E z + F)²: the normal equations of a 3 × 3 system.
    let mut a = [[0.0f64; 3]; 3];
    let mut b = [0.0f64; 3];
    for &[x, z] in points {
        let row = [x, z, 1.0];
        let rhs = -(x * x + z * z);
        for i in 0..3 {
            for j in 0..3 {
                a[i][j] += row[i] * row[j];
            }
            b[i] += row[i] * rhs;
        }
    }
    let [d, e, f] = solve3(a, b)?;
    let centre = [-d / 2.0, -e / 2.0];
    let r2 = centre[0] * centre[0] + centre[1] * centre[1] - f;
    (r2 > 0.0).then(|| (centre, r2.sqrt()))
}

/// Solves a 3 × 3 system by Cramer's rule; `None` when it is singular.
fn solve3(a: [[f64; 3]; 3], b: [f64; 3]) -> Option<[f64; 3]> {
    let det = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(a);
    if d.abs() < 1e-18 {
        return None;
    }
    let mut out = [0.0; 3];
    for (k, o) in out.iter_mut().enumerate() {
        let mut m = a;
        for i in 0..3 {
            m[i][k] = b[i];
        }
        *o = det(m) / d;
    }
    Some(out)
}

/// Finds the upright object at the height of `target` (else the middle of what rises more than
/// 1 cm above the cloud's lowest points), near `target` horizontally when given.
pub fn find_upright(cloud: &crate::PointCloud, target: Option<[f64; 3]>) -> Option<Upright> {
    let positions = cloud.positions();
    let floor = positions
        .iter()
        .map(|p| f64::from(p[1]))
        .fold(f64::INFINITY, f64::min);
    let height = match target {
        Some(t) => t[1],
        None => {
            let mut ys: Vec<f64> = positions
                .iter()
                .map(|p| f64::from(p[1]))
                .filter(|&y| y > floor + 0.01)
                .collect();
            if ys.is_empty() {
                return None;
            }
            ys.sort_by(f64::total_cmp);
            (ys[0] + ys[ys.len() - 1]) / 2.0
        }
    };
    let slice: Vec<[f64; 2]> = positions
        .iter()
        .filter(|p| (f64::from(p[1]) - height).abs() <= SLICE_HALF_M)
        .filter(|p| {
            target.is_none_or(|t| (f64::from(p[0]) - t[0]).hypot(f64::from(p[2]) - t[2]) <= 0.15)
        })
        .map(|p| [f64::from(p[0]), f64::from(p[2])])
        .collect();
    let (c, radius_m) = fit_circle(&slice)?;
    Some(Upright {
        centre: [c[0], height, c[1]],
        radius_m,
    })
}

/// One candidate pose.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    yaw_rad: f64,
    thumb_up: bool,
    margin_m: f64,
    along_m: f64,
    adduction_rad: f64,
    /// Turn about the wrist's z axis (along the fingers): brings the index or the little side
    /// of the palm nearer the object.
    roll_rad: f64,
    /// Which of the grasp heights tried.
    height: usize,
}

impl Candidate {
    /// `T_cloud_wrist` for this candidate around `object`.
    fn pose(&self, object: &Upright) -> Pose {
        // Approach direction from the hand towards the axis, horizontal.
        let a = [self.yaw_rad.cos(), 0.0, self.yaw_rad.sin()];
        let x = if self.thumb_up {
            [0.0, 1.0, 0.0]
        } else {
            [0.0, -1.0, 0.0]
        };
        // The palm faces the object: the wrist's −y is the approach direction.
        let y = [-a[0], -a[1], -a[2]];
        let z = [
            x[1] * y[2] - x[2] * y[1],
            x[2] * y[0] - x[0] * y[2],
            x[0] * y[1] - x[1] * y[0],
        ];
        let upright = Pose {
            rotation: [[x[0], y[0], z[0]], [x[1], y[1], z[1]], [x[2], y[2], z[2]]],
            translation: [0.0; 3],
        };
        let rotation = (upright * Pose::from_axis_angle([0.0, 0.0, 1.0], self.roll_rad)).rotation;
        // The object's centre in the wrist frame: in front of the palm, along the fingers.
        let c = [
            0.0,
            -(PALM_HALF_THICKNESS_M + object.radius_m + self.margin_m),
            self.along_m,
        ];
        let rc: [f64; 3] = std::array::from_fn(|i| (0..3).map(|j| rotation[i][j] * c[j]).sum());
        Pose {
            rotation,
            translation: std::array::from_fn(|i| object.centre[i] - rc[i]),
        }
    }
}

/// Per link: moved by a finger's actuator (the thumb's and the fingers', not the wrist's).
fn finger_links(model: &RobotModel, map: &ActuatorMap) -> Vec<bool> {
    let mut moved = vec![false; model.links.len()];
    let finger_joints: Vec<usize> = map.actuators[3..]
        .iter()
        .flat_map(|a| {
            a.joint
                .into_iter()
                .chain(a.followers.iter().map(|&(j, _)| j))
        })
        .collect();
    // Joints are ordered root outwards: a link below a finger joint is marked after its parent.
    for (k, j) in model.joints.iter().enumerate() {
        let by_finger = finger_joints.contains(&k)
            || j.mimic.is_some_and(|m| finger_joints.contains(&m.source));
        moved[j.child] = moved[j.parent] || by_finger;
    }
    moved
}

/// True when no link of the hand, its collision primitives taken as the spheres that bound their
/// cross-sections along their length, comes within `clearance_m` into the cloud with the joint
/// values `values` at `pose`: the forearm and the palm stay out of the table and the object.
fn hand_clear(
    model: &RobotModel,
    object: &Object<'_>,
    pose: &Pose,
    values: &super::kinematics::JointValues,
    clearance_m: f64,
    skip: &[bool],
) -> bool {
    use super::model::Shape;
    let poses = forward(model, values);
    for ((link, link_pose), &skipped) in model.links.iter().zip(&poses).zip(skip) {
        if skipped {
            continue;
        }
        for g in &link.collisions {
            let frame = *pose * *link_pose * g.origin;
            // Sample points along the primitive with the radius of its cross-section.
            let (radius, half, axis) = match g.shape {
                Shape::Sphere { radius_m } => (radius_m, 0.0, [0.0, 0.0, 1.0]),
                Shape::Cylinder { radius_m, length_m } | Shape::Capsule { radius_m, length_m } => {
                    (radius_m, length_m / 2.0, [0.0, 0.0, 1.0])
                }
                Shape::Box { size_m } => {
                    // The box's longest side as its axis, its smaller half-sides as the radius.
                    let mut order = [0, 1, 2];
                    order.sort_by(|&a, &b| size_m[b].total_cmp(&size_m[a]));
                    let mut axis = [0.0; 3];
                    axis[order[0]] = 1.0;
                    (size_m[order[2]] / 2.0, size_m[order[0]] / 2.0, axis)
                }
                Shape::Mesh { .. } => continue,
            };
            let steps = ((2.0 * half / radius.max(1e-3)).ceil() as usize).clamp(1, 16);
            for k in 0..=steps {
                let t = if steps == 0 {
                    0.0
                } else {
                    -half + 2.0 * half * k as f64 / steps as f64
                };
                let p = frame.transform_point(axis.map(|a| a * t));
                if let Some((_, d)) = object.nearest(p)
                    && d < radius - clearance_m
                {
                    return false;
                }
            }
        }
    }
    true
}

/// The outcome of closing one candidate.
struct Tried {
    candidate: Candidate,
    recording: Recording,
    fingers: Vec<(Finger, Option<f64>)>,
    touching: usize,
    /// No phalanx of the closed hand comes into the cloud either.
    phalanges_clear: bool,
    opposition: Option<f64>,
}

/// How long the approach takes, seconds.
const APPROACH_S: f64 = 1.5;
/// Samples of the approach.
const APPROACH_SAMPLES: usize = 30;

/// Puts an approach before `grasp`: the wrist starts `approach_m` back along the palm's normal
/// (the wrist frame's +y) with the hand as at the grasp's first sample, and moves in, easing in
/// and out, over 1.5 s; the grasp follows, its times shifted. The samples carry the
/// wrist pose; `approach_m` = 0 returns the grasp unchanged.
pub fn with_approach(grasp: Recording, approach_m: f64) -> Recording {
    if approach_m <= 0.0 || grasp.samples.is_empty() {
        return grasp;
    }
    let end = grasp.metadata.t_cloud_wrist;
    let back = end.pose().rotation;
    let start = WristPose {
        xyz: std::array::from_fn(|i| end.xyz[i] + back[i][1] * approach_m),
        quat_xyzw: end.quat_xyzw,
    };
    let first = grasp.samples[0].clone();
    let mut samples: Vec<Sample> = (0..APPROACH_SAMPLES)
        .map(|i| {
            let f = i as f64 / APPROACH_SAMPLES as f64;
            let eased = f * f * (3.0 - 2.0 * f);
            Sample {
                time_s: APPROACH_S * f,
                wrist: Some(start.lerp(&end, eased)),
                ..first.clone()
            }
        })
        .collect();
    samples.extend(grasp.samples.into_iter().map(|s| Sample {
        time_s: s.time_s + APPROACH_S,
        wrist: Some(end),
        ..s
    }));
    Recording {
        metadata: grasp.metadata,
        samples,
    }
}

/// Chooses a wrist pose around the upright object and closes `fingers` from it, after an
/// approach from `approach_m` away (see the module documentation). `Err` when the cloud holds no upright object at the height; when no pose
/// makes every finger touch, the best attempt is returned and its `fingers` say which do not.
pub fn auto_grasp_pose(
    model: &RobotModel,
    object: &Object<'_>,
    metadata: Metadata,
    fingers: &[Finger],
    target: Option<[f64; 3]>,
    approach_m: f64,
    params: &ContactParams,
) -> Result<AutoGrasp, HandError> {
    let map = ActuatorMap::for_model(model)?;
    let upright = find_upright(object.cloud, target).ok_or(HandError::NoUprightObject)?;
    // Without a target the grasp may move up or down the object a little, where that lets more
    // fingers touch; a target's height is kept.
    let mut heights = vec![upright];
    if target.is_none() {
        for dy in [0.015, -0.015] {
            let c = upright.centre;
            if let Some(u) = find_upright(object.cloud, Some([c[0], c[1] + dy, c[2]])) {
                heights.push(u);
            }
        }
    }
    let pads = contacts::pads(model);
    let fingers_moved = finger_links(model, &map);
    let none = vec![false; model.links.len()];
    let mut candidates = Vec::new();
    for height in 0..heights.len() {
        for k in 0..8 {
            for thumb_up in [true, false] {
                for margin_m in [0.0, 0.006] {
                    for along_m in [0.21, 0.23, 0.25, 0.27] {
                        for adduction_rad in [-0.6, 0.0, 0.4, 0.785] {
                            for roll_rad in [0.0, -0.15, 0.15, -0.3, 0.3, -0.45, 0.45, -0.6, 0.6] {
                                candidates.push(Candidate {
                                    yaw_rad: f64::from(k) * std::f64::consts::FRAC_PI_4,
                                    thumb_up,
                                    margin_m,
                                    along_m,
                                    adduction_rad,
                                    roll_rad,
                                    height,
                                });
                            }
                        }
                    }
                }
            }
        }
    }
    let tried: Vec<Tried> = candidates
        .par_iter()
        .filter_map(|c| {
            let pose = c.pose(&heights[c.height]);
            let wrist = WristPose {
                xyz: pose.translation,
                quat_xyzw: pose.quat_xyzw(),
            };
            let start: [f64; 8] = std::array::from_fn(|k| match k {
                0..=2 => 0.0,
                3 => c.adduction_rad,
                _ => map.actuators[k].limits.0,
            });
            // The open hand must start clear of the object.
            let values = map.joint_values(model, &start, ActuatorUnits::Rad).ok()?;
            let poses = forward(model, &values);
            for pad in &pads {
                let p = pose.transform_point(poses[pad.link].transform_point(pad.centre_link));
                let (_, d) = object.nearest(p)?;
                if d - pad.radius_m <= params.tolerance_m {
                    return None;
                }
            }
            let meta = Metadata {
                t_cloud_wrist: wrist,
                fingers: fingers.len() as u8,
                ..metadata.clone()
            };
            // The open hand stays out of the table and the object; closed, its forearm, wrist
            // and palm do (the fingers' pads are checked by the contact search).
            let clearance_m = 0.002;
            if !hand_clear(model, object, &pose, &values, clearance_m, &none) {
                return None;
            }
            let closing =
                contacts::auto_grasp(model, object, meta, start, fingers, params, 50, 2.0).ok()?;
            let recording = with_approach(closing, approach_m);
            let last = recording.samples.last()?;
            let closed = map
                .joint_values(model, &last.actuators, ActuatorUnits::Rad)
                .ok()?;
            if !hand_clear(model, object, &pose, &closed, clearance_m, &fingers_moved) {
                return None;
            }
            let phalanges_clear = hand_clear(model, object, &pose, &closed, clearance_m, &none);
            let search =
                contacts::search_contacts(model, &recording, object, params, &pads).ok()?;
            // No pad, requested or carried along by a coupling, may sink in at any sample.
            if search
                .contacts
                .iter()
                .any(|c| c.max_penetration_m > params.tolerance_m)
            {
                return None;
            }
            let mut outcome = Vec::new();
            let mut touching = 0;
            for &f in fingers {
                let c = search.contacts.iter().find(|c| c.finger == Some(f));
                let ok = c.filter(|c| c.max_penetration_m <= params.tolerance_m);
                if ok.is_some() {
                    touching += 1;
                }
                outcome.push((f, ok.map(|c| c.distance_m)));
            }
            let normal_of = |f: Finger| {
                search
                    .contacts
                    .iter()
                    .find(|c| c.finger == Some(f))
                    .map(|c| c.readout.normal)
            };
            let opposition = normal_of(Finger::Thumb).and_then(|t| {
                let others: Vec<[f64; 3]> = fingers
                    .iter()
                    .filter(|&&f| f != Finger::Thumb)
                    .filter_map(|&f| normal_of(f))
                    .collect();
                (!others.is_empty()).then(|| {
                    let mean: [f64; 3] = std::array::from_fn(|k| {
                        others.iter().map(|n| n[k]).sum::<f64>() / others.len() as f64
                    });
                    let norm = (0..3).map(|k| mean[k] * mean[k]).sum::<f64>().sqrt();
                    (0..3).map(|k| t[k] * mean[k]).sum::<f64>() / norm.max(1e-12)
                })
            });
            Some(Tried {
                candidate: *c,
                recording,
                fingers: outcome,
                touching,
                phalanges_clear,
                opposition,
            })
        })
        .collect();
    // Most fingers touching, then phalanges clear, then the thumb most opposed, then the pose the
    // furthest out.
    let best = tried
        .into_iter()
        .max_by(|a, b| {
            a.touching
                .cmp(&b.touching)
                .then_with(|| a.phalanges_clear.cmp(&b.phalanges_clear))
                .then_with(|| {
                    let o = |t: &Tried| -t.opposition.unwrap_or(1.0);
                    o(a).total_cmp(&o(b))
                })
                .then_with(|| a.candidate.margin_m.total_cmp(&b.candidate.margin_m))
                .then_with(|| {
                    b.candidate
                        .roll_rad
                        .abs()
                        .total_cmp(&a.candidate.roll_rad.abs())
                })
                .then_with(|| b.candidate.height.cmp(&a.candidate.height))
        })
        .ok_or(HandError::NoClearPose)?;
    Ok(AutoGrasp {
        recording: best.recording,
        object: heights[best.candidate.height],
        fingers: best.fingers,
        opposition: best.opposition,
    })
}
