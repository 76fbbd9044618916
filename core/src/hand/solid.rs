//! The object completed where the camera does not see it: an upright cylinder fitted to the
//! cloud, standing on the table's plane.
//!
//! A single depth frame sees the front of an object only; a finger reaching round the back would
//! find no points to stop it and close into the object. Where the object is known to be upright
//! (the auto-grasp fits its circle), the cylinder and the plane below the table stand for the
//! unseen surface: pads and links are kept out of them as they are kept out of the cloud. The
//! cylinder sits one noise margin inside the fitted surface, so that where the cloud does see the
//! object the cloud, not the fit, stops a pad.

use super::auto_pose::Upright;
use crate::cloud::PointCloud;

/// How far inside the fitted surface the solid lies, metres (about the depth noise of the
/// object's points).
pub const INSET_M: f64 = 0.001;

/// An upright cylinder on a horizontal table, cloud frame (Y up).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UprightSolid {
    /// The axis's (x, z).
    pub axis_xz: [f64; 2],
    /// Radius, metres.
    pub radius_m: f64,
    /// Height of the top, metres.
    pub top_y_m: f64,
    /// Height of the table's plane, metres: everything below it is solid.
    pub floor_y_m: f64,
}

impl UprightSolid {
    /// The solid of `upright` in `cloud`: from the table (the cloud's lowest points) up to the
    /// highest point within its radius, both and the radius set [`INSET_M`] inside.
    pub fn around(cloud: &PointCloud, upright: &Upright) -> Self {
        let [cx, _, cz] = upright.centre;
        let floor_y_m = cloud
            .positions()
            .iter()
            .map(|p| f64::from(p[1]))
            .fold(f64::INFINITY, f64::min);
        let top_y_m = cloud
            .positions()
            .iter()
            .filter(|p| (f64::from(p[0]) - cx).hypot(f64::from(p[2]) - cz) <= upright.radius_m)
            .map(|p| f64::from(p[1]))
            .fold(upright.centre[1], f64::max);
        UprightSolid {
            axis_xz: [cx, cz],
            radius_m: (upright.radius_m - INSET_M).max(0.0),
            top_y_m: top_y_m - INSET_M,
            floor_y_m: floor_y_m - INSET_M,
        }
    }

    /// Signed distance from `p` (cloud frame) to the solid's surface, metres: negative inside the
    /// cylinder or below the table.
    pub fn signed_distance_m(&self, p: [f64; 3]) -> f64 {
        let radial = (p[0] - self.axis_xz[0]).hypot(p[2] - self.axis_xz[1]) - self.radius_m;
        let vertical = (p[1] - self.top_y_m).max(self.floor_y_m - p[1]);
        let cylinder = if radial > 0.0 && vertical > 0.0 {
            radial.hypot(vertical)
        } else {
            radial.max(vertical)
        };
        cylinder.min(p[1] - self.floor_y_m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn solid() -> UprightSolid {
        UprightSolid {
            axis_xz: [0.0, 0.0],
            radius_m: 0.04,
            top_y_m: 0.1,
            floor_y_m: 0.0,
        }
    }

    #[test]
    fn distances_are_signed_and_exact_outside_and_in() {
        let s = solid();
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
        // Beside the wall, above the top, past the rim's edge, inside, below the table.
        assert!(close(s.signed_distance_m([0.05, 0.05, 0.0]), 0.01));
        assert!(close(s.signed_distance_m([0.0, 0.13, 0.0]), 0.03));
        assert!(close(s.signed_distance_m([0.043, 0.104, 0.0]), 0.005));
        assert!(close(s.signed_distance_m([0.0, 0.05, 0.035]), -0.005));
        assert!(close(s.signed_distance_m([0.0, 0.098, 0.0]), -0.002));
        assert!(close(s.signed_distance_m([0.3, -0.004, 0.0]), -0.004));
        // Above the table away from the cup: the table is the nearest.
        assert!(close(s.signed_distance_m([0.3, 0.02, 0.0]), 0.02));
    }

    #[test]
    fn the_solid_of_a_cloud_sits_just_inside_its_points() {
        // A ring of points 40 mm round at every height up to 0.1 m, on a table at 0.
        let mut points = Vec::new();
        for i in 0..=20 {
            let y = 0.005 * f64::from(i);
            for k in 0..36 {
                let t = f64::from(k) * std::f64::consts::TAU / 36.0;
                points.push([(0.04 * t.cos()) as f32, y as f32, (0.04 * t.sin()) as f32]);
            }
        }
        points.push([0.2, 0.0, 0.2]);
        let cloud =
            PointCloud::from_positions(points, crate::cloud::CloudOrigin::default()).unwrap();
        let upright = Upright {
            centre: [0.0, 0.05, 0.0],
            radius_m: 0.04,
        };
        let s = UprightSolid::around(&cloud, &upright);
        assert!((s.radius_m - (0.04 - INSET_M)).abs() < 1e-9);
        assert!((s.top_y_m - (0.1 - INSET_M)).abs() < 1e-6);
        assert!((s.floor_y_m + INSET_M).abs() < 1e-6);
        // Every point of the cloud is outside it, by the inset.
        for p in cloud.positions() {
            assert!(s.signed_distance_m(p.map(f64::from)) >= INSET_M - 1e-6);
        }
    }
}
