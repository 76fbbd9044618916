//! Forward kinematics in f64: every link's pose in the base (root) frame from the independent
//! joint values; mimic joints follow their sources.

use std::collections::HashMap;

use super::error::HandError;
use super::model::{JointKind, RobotModel};
use super::pose::Pose;
use crate::error::Error;

/// Values of the independent joints, by joint index (radians or metres). Joints not given are 0.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct JointValues {
    values: HashMap<usize, f64>,
}

impl JointValues {
    /// All joints at 0.
    pub fn zero() -> Self {
        JointValues::default()
    }

    /// Sets an independent joint by name, checking it exists, moves, is not a mimic, is finite and
    /// lies within its limits.
    pub fn set(&mut self, model: &RobotModel, name: &str, value: f64) -> Result<(), HandError> {
        let k = model
            .joint_index(name)
            .ok_or_else(|| HandError::UnknownJoint {
                joint: name.to_owned(),
            })?;
        let joint = &model.joints[k];
        if joint.kind == JointKind::Fixed {
            return Err(HandError::FixedJoint {
                joint: name.to_owned(),
            });
        }
        if let Some(m) = joint.mimic {
            return Err(HandError::MimicJoint {
                joint: name.to_owned(),
                leader: model.joints[m.source].name.clone(),
            });
        }
        if !value.is_finite() {
            return Err(HandError::JointNotFinite {
                joint: name.to_owned(),
                value,
            });
        }
        if let Some((lo, hi)) = joint.limits
            && !(lo - 1e-12..=hi + 1e-12).contains(&value)
        {
            return Err(HandError::JointOutOfLimits {
                joint: name.to_owned(),
                value,
                lower: lo,
                upper: hi,
            });
        }
        self.values.insert(k, value);
        Ok(())
    }

    /// The value of joint `k` (0 when unset).
    pub fn get(&self, k: usize) -> f64 {
        self.values.get(&k).copied().unwrap_or(0.0)
    }
}

/// Poses of every link in the root frame (`T_root_link`), by link index.
pub fn forward(model: &RobotModel, values: &JointValues) -> Vec<Pose> {
    let mut poses = vec![Pose::IDENTITY; model.links.len()];
    // Joints are ordered root outwards, so a parent's pose is known before its children's.
    for (k, joint) in model.joints.iter().enumerate() {
        let q = match joint.mimic {
            Some(m) => m.multiplier * values.get(m.source) + m.offset,
            None => values.get(k),
        };
        let motion = match joint.kind {
            JointKind::Fixed => Pose::IDENTITY,
            JointKind::Revolute | JointKind::Continuous => Pose::from_axis_angle(joint.axis, q),
            JointKind::Prismatic => Pose::from_translation(joint.axis.map(|a| a * q)),
        };
        poses[joint.child] = poses[joint.parent] * joint.origin * motion;
    }
    poses
}

/// Forward kinematics from `NAME=VALUE` pairs, for the CLI.
pub fn forward_named(model: &RobotModel, pairs: &[(String, f64)]) -> Result<Vec<Pose>, Error> {
    let mut values = JointValues::zero();
    for (name, value) in pairs {
        values
            .set(model, name, *value)
            .map_err(|problem| Error::Hand {
                source_name: model.name.clone(),
                problem,
            })?;
    }
    Ok(forward(model, &values))
}
