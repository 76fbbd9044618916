//! Auto-grasp that chooses the wrist pose: the RH8D approaches an upright object from the side,
//! palm towards it, and closes the chosen fingers until each touches.
//!
//! The object is found in the cloud at the grasp height (the target's, else the middle of what
//! stands on the table): a circle fitted to the points of a 2 cm slice gives its axis and radius.
//! Where the camera did not see it, the fitted cylinder on the table's plane stands for it
//! ([`UprightSolid`]), so that no finger closes through an unseen back. Candidate poses put the
//! wrist's x axis along the object's axis (the fingers spread along it and curl around it, the
//! palm facing it), from eight directions around it, thumb up or down, with the object at several
//! places in front of the palm, the thumb at several adductions and the palm turned a little
//! about the fingers' direction (so that a coupled finger, ring or little, is not kept off the
//! object by its partner touching first). Each candidate is closed with
//! [`super::contacts::auto_grasp`] and checked with the contact search: a pose where any pad
//! sinks in by more than the tolerance at any sample, or touches during the approach, is
//! dropped; the rest are ranked (most requested fingers touching, then no link of the closed
//! hand in the object, then the thumb best opposing the other fingers), and the best few are
//! refined by a pattern search over the pose's continuous parameters.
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
use super::solid::UprightSolid;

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
    /// The solid the hand was kept out of where the cloud does not see the object.
    pub solid: UprightSolid,
    /// Per requested finger: its gap at the end, metres (`None`: it never touches).
    pub fingers: Vec<(Finger, Option<f64>)>,
    /// How well the thumb opposes the other fingers: the dot product of its contact normal with
    /// the mean of theirs (−1 is squarely opposite), when the thumb and another finger touch.
    pub opposition: Option<f64>,
    /// How deep the closed hand's deepest link comes into the object, metres (0 when none does).
    pub phalanx_overlap_m: f64,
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
    /// This candidate with continuous parameter `k` (margin, along, roll, adduction, yaw) moved
    /// by `by`, the pose's within their ranges (an adduction past the joint's limits is refused
    /// when the candidate is tried).
    fn nudged(&self, k: usize, by: f64) -> Candidate {
        let mut c = *self;
        match k {
            0 => c.margin_m = (c.margin_m + by).clamp(0.0, 0.03),
            1 => c.along_m = (c.along_m + by).clamp(0.18, 0.32),
            2 => c.roll_rad = (c.roll_rad + by).clamp(-1.2, 1.2),
            3 => c.adduction_rad += by,
            _ => c.yaw_rad += by,
        }
        c
    }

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

/// How deep any link of the hand, its collision primitives taken as the spheres that bound their
/// cross-sections along their length, comes into the object (the cloud and its solid) with the
/// joint values `values` at `pose`, metres (negative: the nearest stays that far out). Links
/// marked in `skip` are left out; the search ends at the first overlap deeper than `stop_m`.
fn hand_overlap_m(
    model: &RobotModel,
    object: &Object<'_>,
    pose: &Pose,
    values: &super::kinematics::JointValues,
    skip: &[bool],
    stop_m: f64,
) -> f64 {
    use super::model::Shape;
    let poses = forward(model, values);
    let mut deepest = f64::NEG_INFINITY;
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
                let t = -half + 2.0 * half * k as f64 / steps as f64;
                let p = frame.transform_point(axis.map(|a| a * t));
                if let Some(d) = object.distance_m(p) {
                    deepest = deepest.max(radius - d);
                    if deepest > stop_m {
                        return deepest;
                    }
                }
            }
        }
    }
    deepest
}

/// The outcome of closing one candidate.
struct Tried {
    candidate: Candidate,
    recording: Recording,
    fingers: Vec<(Finger, Option<f64>)>,
    touching: usize,
    /// How deep the closed hand's deepest phalanx comes into the object, metres.
    phalanx_overlap_m: f64,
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
    // The back of the object, which the camera does not see, is its fitted cylinder.
    let solid = UprightSolid::around(object.cloud, &upright);
    let object = &Object {
        solid: Some(solid),
        ..*object
    };
    let pads = contacts::pads(model);
    let fingers_moved = finger_links(model, &map);
    let none = vec![false; model.links.len()];
    let mut candidates = Vec::new();
    for height in 0..heights.len() {
        for k in 0..8 {
            for thumb_up in [true, false] {
                for margin_m in [0.0, 0.008, 0.016, 0.024] {
                    for along_m in [0.22, 0.24, 0.26, 0.28] {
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
    // Ranking needs each contact's normal, not its patch or tactile image.
    let ranking = ContactParams {
        patch_radius_m: 0.0,
        image_side_m: 0.0,
        image_cells: 1,
        ..*params
    };
    let evaluate = |c: &Candidate| -> Option<Tried> {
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
            let d = object.distance_m(p)?;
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
        if hand_overlap_m(model, object, &pose, &values, &none, clearance_m) > clearance_m {
            return None;
        }
        let closing =
            contacts::auto_grasp(model, object, meta, start, fingers, params, 50, 2.0).ok()?;
        let recording = with_approach(closing, approach_m);
        let last = recording.samples.last()?;
        let closed = map
            .joint_values(model, &last.actuators, ActuatorUnits::Rad)
            .ok()?;
        if hand_overlap_m(model, object, &pose, &closed, &fingers_moved, clearance_m) > clearance_m
        {
            return None;
        }
        let phalanx_overlap_m = hand_overlap_m(model, object, &pose, &closed, &none, f64::INFINITY);
        let search =
            contacts::search_contacts_with(model, &recording, object, &ranking, &pads, false)
                .ok()?;
        // No pad, requested or carried along by a coupling, may sink in at any sample, nor
        // touch before the approach ends.
        let approach_s = if approach_m > 0.0 { APPROACH_S } else { 0.0 };
        if search
            .contacts
            .iter()
            .any(|c| c.max_penetration_m > params.tolerance_m || c.time_s < approach_s)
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
            phalanx_overlap_m,
            opposition,
        })
    };
    let better = |a: &Tried, b: &Tried| rank(a, b, params.tolerance_m).is_gt();
    let mut tried: Vec<Tried> = candidates.par_iter().filter_map(evaluate).collect();
    tried.sort_by(|a, b| rank(b, a, params.tolerance_m));
    // The best few are refined by a pattern search over the pose's continuous parameters:
    // each step tries every parameter a step up and down, keeps the best if it ranks higher,
    // else halves the steps.
    let refined: Vec<Tried> = tried
        .into_iter()
        .take(REFINED)
        .collect::<Vec<_>>()
        .into_par_iter()
        .map(|mut best| {
            let mut steps = [0.004, 0.01, 0.08, 0.1, 0.08];
            for _ in 0..REFINE_ROUNDS {
                let neighbours: Vec<Candidate> = (0..steps.len())
                    .flat_map(|k| [-1.0, 1.0].map(|sign| best.candidate.nudged(k, sign * steps[k])))
                    .collect();
                let next = neighbours
                    .par_iter()
                    .filter_map(evaluate)
                    .max_by(|a, b| rank(a, b, params.tolerance_m));
                match next {
                    Some(n) if better(&n, &best) => best = n,
                    _ => steps = steps.map(|s| s / 2.0),
                }
            }
            best
        })
        .collect();
    let best = refined
        .into_iter()
        .max_by(|a, b| rank(a, b, params.tolerance_m))
        .ok_or(HandError::NoClearPose)?;
    Ok(AutoGrasp {
        recording: best.recording,
        object: heights[best.candidate.height],
        solid,
        fingers: best.fingers,
        opposition: best.opposition,
        phalanx_overlap_m: best.phalanx_overlap_m.max(0.0),
    })
}

/// Candidates refined after the coarse search.
const REFINED: usize = 4;
/// Steps of the refinement per candidate.
const REFINE_ROUNDS: usize = 12;

/// Orders two outcomes, the better greater: most requested fingers touching, then no phalanx
/// deeper in the object than `tolerance_m` (else the shallowest), then the thumb most opposed to
/// the other fingers (to within 0.05, then the thumb above the fingers as a person holds a cup,
/// then exactly), then the pose furthest out, least turned, at the object's middle height.
fn rank(a: &Tried, b: &Tried, tolerance_m: f64) -> std::cmp::Ordering {
    let excess = |t: &Tried| (t.phalanx_overlap_m - tolerance_m).max(0.0);
    let opposed = |t: &Tried| -t.opposition.unwrap_or(1.0);
    // Oppositions within a twentieth of each other count alike, before the thumb's side.
    let coarse = |t: &Tried| (opposed(t) * 20.0).round();
    a.touching
        .cmp(&b.touching)
        .then_with(|| excess(b).total_cmp(&excess(a)))
        .then_with(|| coarse(a).total_cmp(&coarse(b)))
        .then_with(|| a.candidate.thumb_up.cmp(&b.candidate.thumb_up))
        .then_with(|| opposed(a).total_cmp(&opposed(b)))
        .then_with(|| a.candidate.margin_m.total_cmp(&b.candidate.margin_m))
        .then_with(|| {
            b.candidate
                .roll_rad
                .abs()
                .total_cmp(&a.candidate.roll_rad.abs())
        })
        .then_with(|| b.candidate.height.cmp(&a.candidate.height))
}
