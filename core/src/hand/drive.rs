//! What moves a robot along a recording: the RH8D's eight actuators, or any robot's independent
//! joints by name (see [`super::recording`]).

use super::actuators::{ActuatorMap, ActuatorUnits};
use super::error::HandError;
use super::kinematics::JointValues;
use super::model::{Joint, JointKind, RobotModel};
use super::recording::Recording;

/// How a recording's values become joint values.
#[derive(Debug, Clone, PartialEq)]
pub enum Drive {
    /// The RH8D's eight actuators, couplings included.
    Actuators(ActuatorMap),
    /// Independent joints (model indices), in the recording's column order.
    Joints(Vec<usize>),
}

impl Drive {
    /// The drive of `recording` on `model`: its joints by name for a joint recording, else the
    /// RH8D's actuators (an error when `model` is not an RH8D).
    pub fn for_recording(model: &RobotModel, recording: &Recording) -> Result<Drive, HandError> {
        if recording.is_joint_recording() {
            Ok(Drive::Joints(Drive::joints_named(
                model,
                &recording.metadata.joints,
            )?))
        } else {
            Ok(Drive::Actuators(ActuatorMap::for_model(model)?))
        }
    }

    /// The independent joints of `model` with these names, in order; a name that is not one is
    /// an error naming it (and the leader of a mimic joint).
    pub fn joints_named(model: &RobotModel, names: &[String]) -> Result<Vec<usize>, HandError> {
        names
            .iter()
            .map(|name| {
                let k = model
                    .joint_index(name)
                    .ok_or_else(|| HandError::UnknownJoint {
                        joint: name.clone(),
                    })?;
                let joint = &model.joints[k];
                if joint.kind == JointKind::Fixed {
                    return Err(HandError::FixedJoint {
                        joint: name.clone(),
                    });
                }
                if let Some(m) = joint.mimic {
                    return Err(HandError::MimicJoint {
                        joint: name.clone(),
                        leader: model.joints[m.source].name.clone(),
                    });
                }
                Ok(k)
            })
            .collect()
    }

    /// How many values a sample holds for this drive.
    pub fn channels(&self) -> usize {
        match self {
            Drive::Actuators(map) => map.actuators.len(),
            Drive::Joints(joints) => joints.len(),
        }
    }

    /// Joint values from one sample's values in `units`; values outside their limits are errors.
    pub fn joint_values(
        &self,
        model: &RobotModel,
        values: &[f64],
        units: ActuatorUnits,
    ) -> Result<JointValues, HandError> {
        match self {
            Drive::Actuators(map) => map.joint_values(model, values, units),
            Drive::Joints(joints) => {
                if values.len() != joints.len() {
                    return Err(HandError::JointCount {
                        given: values.len(),
                        expected: joints.len(),
                    });
                }
                let mut out = JointValues::zero();
                for (&j, &v) in joints.iter().zip(values) {
                    let joint = &model.joints[j];
                    out.set(model, &joint.name, joint_value(joint, v, units))?;
                }
                Ok(out)
            }
        }
    }

    /// Joint values like [`Drive::joint_values`], each value first brought within its limits
    /// (for playback between checked samples, where rounding may step just past a limit).
    pub fn joint_values_clamped(
        &self,
        model: &RobotModel,
        values: &[f64],
        units: ActuatorUnits,
    ) -> Result<JointValues, HandError> {
        match self {
            Drive::Actuators(map) => {
                let clamped: Vec<f64> = values
                    .iter()
                    .enumerate()
                    .map(|(k, &v)| map.clamp(k, v, units))
                    .collect();
                map.joint_values(model, &clamped, units)
            }
            Drive::Joints(joints) => {
                let clamped: Vec<f64> = joints
                    .iter()
                    .zip(values)
                    .map(|(&j, &v)| {
                        let joint = &model.joints[j];
                        let q = joint_value(joint, v, units);
                        let q = joint.limits.map_or(q, |(lo, hi)| q.clamp(lo, hi));
                        joint_value_in(joint, q, units)
                    })
                    .collect();
                self.joint_values(model, &clamped, units)
            }
        }
    }
}

/// A joint recording's value as the joint's own (radians or metres): degrees are converted for
/// revolute and continuous joints; a prismatic joint is always in metres.
pub fn joint_value(joint: &Joint, value: f64, units: ActuatorUnits) -> f64 {
    match (units, joint.kind) {
        (ActuatorUnits::Deg, JointKind::Revolute | JointKind::Continuous) => value.to_radians(),
        _ => value,
    }
}

/// The inverse of [`joint_value`]: a joint's own value in the recording's units.
pub fn joint_value_in(joint: &Joint, q: f64, units: ActuatorUnits) -> f64 {
    match (units, joint.kind) {
        (ActuatorUnits::Deg, JointKind::Revolute | JointKind::Continuous) => q.to_degrees(),
        _ => q,
    }
}
