//! The RH8D hand (and any URDF robot): model, forward kinematics, actuators.

pub mod actuators;
pub mod auto_pose;
pub mod bundled;
pub mod contacts;
pub mod drive;
pub mod error;
pub mod joint_grasp;
pub mod kinematics;
pub mod mesh_file;
pub mod mesh_gltf;
pub mod model;
pub mod pose;
pub mod recording;
pub mod solid;
pub mod tips;

pub use actuators::{ActuatorMap, ActuatorUnits, FINGERS, Finger};
pub use drive::Drive;
pub use error::{BindProblem, HandError, UrdfProblem};
pub use kinematics::{JointValues, forward};
pub use mesh_file::{MeshLibrary, TriangleMesh};
pub use model::{JointKind, RobotModel, SearchPath};
pub use pose::Pose;
pub use tips::{Tip, find_tips, tips};
