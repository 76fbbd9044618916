//! The RH8D models bundled in `assets/rh8d/`, compiled in so that no file lookup can fail.

use super::model::{RobotModel, SearchPath};
use super::recording::HandSide;
use crate::error::Error;

const RIGHT: &str = include_str!("../../../assets/rh8d/rh8d_right.urdf");
const LEFT: &str = include_str!("../../../assets/rh8d/rh8d_left.urdf");

/// The bundled RH8D model of one hand (primitive geometry only, so nothing to resolve).
pub fn rh8d(side: HandSide) -> Result<RobotModel, Error> {
    let (text, name) = match side {
        HandSide::Right => (RIGHT, "bundled rh8d_right.urdf"),
        HandSide::Left => (LEFT, "bundled rh8d_left.urdf"),
    };
    RobotModel::parse(text, name, None, &SearchPath::default())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_bundled_hands_parse_without_missing_meshes() {
        for side in [HandSide::Right, HandSide::Left] {
            let model = rh8d(side).unwrap();
            assert!(model.missing_meshes.is_empty());
            assert_eq!(model.independent_joints().len(), 8);
        }
    }
}
