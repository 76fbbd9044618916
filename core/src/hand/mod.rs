//! The RH8D hand (and any URDF robot): model, forward kinematics, actuators.

pub mod actuators;
pub mod bundled;
pub mod contacts;
pub mod error;
pub mod kinematics;
pub mod mesh_file;
pub mod model;
pub mod pose;
pub mod recording;

pub use actuators::{ActuatorMap, ActuatorUnits, FINGERS, Finger};
pub use error::{BindProblem, HandError, UrdfProblem};
pub use kinematics::{JointValues, forward};
pub use mesh_file::{MeshLibrary, TriangleMesh};
pub use model::{JointKind, RobotModel, SearchPath};
pub use pose::Pose;
