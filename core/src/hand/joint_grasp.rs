//! Auto-grasp for a robot that is not an RH8D: close the chosen tips by their joints until each
//! touches the object, written as a recording by joint name.
//!
//! Each independent joint that moves a chosen tip (directly or through its mimic joints) closes
//! it. A tip's own joints (those that move no other chosen tip) close together, from the start
//! pose towards the limits that bring the tip nearer the object, until it touches; tips that
//! only have joints shared with other tips (a gripper's one driven knuckle) close together by
//! those until every one of them touches, unless one would then sink into the object by more
//! than the tolerance: they stop there. Joints that move no chosen tip, such as a wrist, stay
//! where they start.

use super::contacts::{ContactParams, Object, Pad};
use super::error::HandError;
use super::kinematics::{JointValues, forward};
use super::model::RobotModel;
use super::recording::{Metadata, Recording, Sample};

/// Steps of the march towards the limits before the bisection.
const MARCH_STEPS: usize = 200;
/// Bisection rounds after the march (far below any tolerance).
const BISECTION_ROUNDS: usize = 60;

/// The independent joints (indices into `joints`) that move `link`: those on its chain from
/// the root, a mimic joint counting as its leader.
fn joints_moving(model: &RobotModel, joints: &[usize], link: usize) -> Vec<usize> {
    let mut out = Vec::new();
    let mut at = link;
    while let Some(k) = model.joints.iter().position(|j| j.child == at) {
        let driver = model.joints[k].mimic.map_or(k, |m| m.source);
        if let Some(c) = joints.iter().position(|&j| j == driver)
            && !out.contains(&c)
        {
            out.push(c);
        }
        at = model.joints[k].parent;
    }
    out
}

/// Closes `pads` from `start` (values of `model.independent_joints()`, radians or metres) until
/// each touches the object, and returns the motion as a joint recording of `samples` steps over
/// `duration_s`.
#[allow(clippy::too_many_arguments)]
pub fn joint_grasp(
    model: &RobotModel,
    object: &Object<'_>,
    metadata: Metadata,
    start: &[f64],
    pads: &[Pad],
    params: &ContactParams,
    samples: usize,
    duration_s: f64,
) -> Result<Recording, HandError> {
    let joints = model.independent_joints();
    if start.len() != joints.len() {
        return Err(HandError::JointCount {
            given: start.len(),
            expected: joints.len(),
        });
    }
    let t_cloud_root = metadata.t_cloud_wrist.pose();
    let moving: Vec<Vec<usize>> = pads
        .iter()
        .map(|p| joints_moving(model, &joints, p.link))
        .collect();
    // A tip's own joints move no other chosen tip.
    let own: Vec<Vec<usize>> = moving
        .iter()
        .enumerate()
        .map(|(t, js)| {
            js.iter()
                .copied()
                .filter(|j| {
                    moving
                        .iter()
                        .enumerate()
                        .all(|(u, other)| u == t || !other.contains(j))
                })
                .collect()
        })
        .collect();
    // Groups of (joints, tips) that close together.
    let mut groups: Vec<(Vec<usize>, Vec<usize>)> = Vec::new();
    let mut shared = (Vec::new(), Vec::new());
    for t in 0..pads.len() {
        if own[t].is_empty() {
            for &j in &moving[t] {
                if !shared.0.contains(&j) {
                    shared.0.push(j);
                }
            }
            shared.1.push(t);
        } else {
            groups.push((own[t].clone(), vec![t]));
        }
    }
    if !shared.1.is_empty() && !shared.0.is_empty() {
        groups.push(shared);
    }

    let values_of = |q: &[f64]| -> Result<JointValues, HandError> {
        let mut v = JointValues::zero();
        for (&j, &x) in joints.iter().zip(q) {
            v.set(model, &model.joints[j].name, x)?;
        }
        Ok(v)
    };
    let limits = |c: usize| -> (f64, f64) {
        model.joints[joints[c]]
            .limits
            .map(|(lo, hi)| (lo.min(hi), hi.max(lo)))
            .unwrap_or((-std::f64::consts::PI, std::f64::consts::PI))
    };
    // The smallest and the largest gap of these tips at joint values `q`.
    let gaps = |q: &[f64], tips: &[usize]| -> Result<(f64, f64), HandError> {
        let poses = forward(model, &values_of(q)?);
        let (mut min, mut max) = (f64::INFINITY, f64::NEG_INFINITY);
        for &t in tips {
            let pad = &pads[t];
            let c = t_cloud_root.transform_point(poses[pad.link].transform_point(pad.centre_link));
            let Some(d) = object.distance_m(c) else {
                return Err(HandError::EmptyCloud);
            };
            min = min.min(d - pad.radius_m);
            max = max.max(d - pad.radius_m);
        }
        Ok((min, max))
    };
    let gap = |q: &[f64], tips: &[usize]| gaps(q, tips).map(|(min, _)| min);
    let tolerance = params.tolerance_m;
    // Where the march stops: every tip touching, or the first about to sink too deep.
    let done = |g: (f64, f64)| g.1 <= tolerance || g.0 < -tolerance;

    let mut stop: Vec<f64> = start
        .iter()
        .enumerate()
        .map(|(c, &q)| {
            let (lo, hi) = limits(c);
            q.clamp(lo, hi)
        })
        .collect();
    let from = stop.clone();
    for (group_joints, tips) in &groups {
        // Each joint goes towards the limit on the side where the tips come nearer.
        let mut target = from.clone();
        for &c in group_joints {
            let (lo, hi) = limits(c);
            let step = (hi - lo) * 1e-3;
            let probe = |q: f64| -> Result<f64, HandError> {
                let mut v = from.clone();
                v[c] = q.clamp(lo, hi);
                gap(&v, tips)
            };
            let up = probe(from[c] + step)?;
            let down = probe(from[c] - step)?;
            target[c] = if up <= down { hi } else { lo };
        }
        let at = |s: f64| -> Vec<f64> {
            let mut v = from.clone();
            for &c in group_joints {
                v[c] = from[c] + (target[c] - from[c]) * s;
            }
            v
        };
        if gap(&at(0.0), tips)? <= tolerance {
            continue;
        }
        let mut a = 0.0;
        let mut hit = None;
        for k in 1..=MARCH_STEPS {
            let s = k as f64 / MARCH_STEPS as f64;
            if done(gaps(&at(s), tips)?) {
                hit = Some(s);
                break;
            }
            a = s;
        }
        let s = match hit {
            None => 1.0,
            Some(mut b) => {
                // The first place along the way where the march would stop, and none sinks in.
                for _ in 0..BISECTION_ROUNDS {
                    let m = (a + b) / 2.0;
                    if done(gaps(&at(m), tips)?) {
                        b = m;
                    } else {
                        a = m;
                    }
                }
                if gaps(&at(b), tips)?.0 < -tolerance {
                    a
                } else {
                    b
                }
            }
        };
        for &c in group_joints {
            stop[c] = at(s)[c];
        }
    }

    let samples = samples.max(2);
    let out = (0..samples)
        .map(|i| {
            let f = i as f64 / (samples - 1) as f64;
            Sample {
                time_s: duration_s * f,
                actuators: [0.0; 8],
                joints: from
                    .iter()
                    .zip(&stop)
                    .map(|(a, b)| a + (b - a) * f)
                    .collect(),
                measured: Default::default(),
                wrist: None,
            }
        })
        .collect();
    Ok(Recording {
        metadata: Metadata {
            units: super::actuators::ActuatorUnits::Rad,
            fingers: 0,
            joints: joints
                .iter()
                .map(|&j| model.joints[j].name.clone())
                .collect(),
            ..metadata
        },
        samples: out,
    })
}
