//! Rigid transforms in f64: `T_a_b` maps coordinates in frame b to frame a.

use std::ops::Mul;

/// A rotation matrix and a translation: `p_a = R · p_b + t`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Rotation, row major.
    pub rotation: [[f64; 3]; 3],
    /// Translation, metres.
    pub translation: [f64; 3],
}

impl Default for Pose {
    fn default() -> Self {
        Pose::IDENTITY
    }
}

impl Pose {
    /// No rotation, no translation.
    pub const IDENTITY: Pose = Pose {
        rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        translation: [0.0; 3],
    };

    /// URDF's `<origin xyz rpy>`: fixed-axis roll about X, then pitch about Y, then yaw about Z
    /// (R = Rz(yaw) · Ry(pitch) · Rx(roll)).
    pub fn from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Pose {
        let (sr, cr) = rpy[0].sin_cos();
        let (sp, cp) = rpy[1].sin_cos();
        let (sy, cy) = rpy[2].sin_cos();
        let rotation = [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ];
        Pose {
            rotation,
            translation: xyz,
        }
    }

    /// A rotation of `angle_rad` about the unit `axis` (Rodrigues).
    pub fn from_axis_angle(axis: [f64; 3], angle_rad: f64) -> Pose {
        let [x, y, z] = axis;
        let (s, c) = angle_rad.sin_cos();
        let t = 1.0 - c;
        let rotation = [
            [t * x * x + c, t * x * y - s * z, t * x * z + s * y],
            [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
            [t * x * z - s * y, t * y * z + s * x, t * z * z + c],
        ];
        Pose {
            rotation,
            translation: [0.0; 3],
        }
    }

    /// A pure translation.
    pub fn from_translation(t: [f64; 3]) -> Pose {
        Pose {
            translation: t,
            ..Pose::IDENTITY
        }
    }

    /// A rotation from a unit quaternion (x, y, z, w).
    pub fn from_quat_xyzw(q: [f64; 4], translation: [f64; 3]) -> Pose {
        let [x, y, z, w] = q;
        let rotation = [
            [
                1.0 - 2.0 * (y * y + z * z),
                2.0 * (x * y - z * w),
                2.0 * (x * z + y * w),
            ],
            [
                2.0 * (x * y + z * w),
                1.0 - 2.0 * (x * x + z * z),
                2.0 * (y * z - x * w),
            ],
            [
                2.0 * (x * z - y * w),
                2.0 * (y * z + x * w),
                1.0 - 2.0 * (x * x + y * y),
            ],
        ];
        Pose {
            rotation,
            translation,
        }
    }

    /// Roll, pitch, yaw in URDF's convention (the inverse of [`Pose::from_xyz_rpy`]).
    pub fn rpy(&self) -> [f64; 3] {
        let r = &self.rotation;
        let pitch = (-r[2][0]).clamp(-1.0, 1.0).asin();
        [r[2][1].atan2(r[2][2]), pitch, r[1][0].atan2(r[0][0])]
    }

    /// Applies the transform to a point.
    pub fn transform_point(&self, p: [f64; 3]) -> [f64; 3] {
        let r = &self.rotation;
        std::array::from_fn(|i| {
            r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2] + self.translation[i]
        })
    }

    /// Applies the rotation to a direction.
    pub fn transform_vector(&self, v: [f64; 3]) -> [f64; 3] {
        let r = &self.rotation;
        std::array::from_fn(|i| r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2])
    }

    /// The inverse transform.
    pub fn inverse(&self) -> Pose {
        let r = &self.rotation;
        let rt: [[f64; 3]; 3] = std::array::from_fn(|i| std::array::from_fn(|j| r[j][i]));
        let t = self.translation;
        let translation =
            std::array::from_fn(|i| -(rt[i][0] * t[0] + rt[i][1] * t[1] + rt[i][2] * t[2]));
        Pose {
            rotation: rt,
            translation,
        }
    }

    /// The rotation as a unit quaternion (x, y, z, w), w >= 0.
    pub fn quat_xyzw(&self) -> [f64; 4] {
        let m = &self.rotation;
        let trace = m[0][0] + m[1][1] + m[2][2];
        let q = if trace > 0.0 {
            let s = (trace + 1.0).sqrt() * 2.0;
            [
                (m[2][1] - m[1][2]) / s,
                (m[0][2] - m[2][0]) / s,
                (m[1][0] - m[0][1]) / s,
                0.25 * s,
            ]
        } else if m[0][0] > m[1][1] && m[0][0] > m[2][2] {
            let s = (1.0 + m[0][0] - m[1][1] - m[2][2]).sqrt() * 2.0;
            [
                0.25 * s,
                (m[0][1] + m[1][0]) / s,
                (m[0][2] + m[2][0]) / s,
                (m[2][1] - m[1][2]) / s,
            ]
        } else if m[1][1] > m[2][2] {
            let s = (1.0 + m[1][1] - m[0][0] - m[2][2]).sqrt() * 2.0;
            [
                (m[0][1] + m[1][0]) / s,
                0.25 * s,
                (m[1][2] + m[2][1]) / s,
                (m[0][2] - m[2][0]) / s,
            ]
        } else {
            let s = (1.0 + m[2][2] - m[0][0] - m[1][1]).sqrt() * 2.0;
            [
                (m[0][2] + m[2][0]) / s,
                (m[1][2] + m[2][1]) / s,
                0.25 * s,
                (m[1][0] - m[0][1]) / s,
            ]
        };
        let n = q.iter().map(|c| c * c).sum::<f64>().sqrt();
        let sign = if q[3] < 0.0 { -1.0 } else { 1.0 };
        q.map(|c| c / n * sign)
    }
}

impl Mul for Pose {
    type Output = Pose;

    /// `T_a_b * T_b_c = T_a_c`.
    fn mul(self, rhs: Pose) -> Pose {
        let a = &self.rotation;
        let b = &rhs.rotation;
        let rotation = std::array::from_fn(|i| {
            std::array::from_fn(|j| a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j])
        });
        let translation = self.transform_point(rhs.translation);
        Pose {
            rotation,
            translation,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        (0..3).all(|k| (a[k] - b[k]).abs() < 1e-12)
    }

    #[test]
    fn rpy_follows_the_urdf_convention() {
        // Yaw 90°: x goes to y.
        let yaw = Pose::from_xyz_rpy([0.0; 3], [0.0, 0.0, std::f64::consts::FRAC_PI_2]);
        assert!(close(
            yaw.transform_vector([1.0, 0.0, 0.0]),
            [0.0, 1.0, 0.0]
        ));
        // Roll 90° then yaw 90°: z → −y (roll) → x (yaw).
        let rpy = Pose::from_xyz_rpy(
            [0.0; 3],
            [
                std::f64::consts::FRAC_PI_2,
                0.0,
                std::f64::consts::FRAC_PI_2,
            ],
        );
        assert!(close(
            rpy.transform_vector([0.0, 0.0, 1.0]),
            [1.0, 0.0, 0.0]
        ));
    }

    #[test]
    fn inverse_quaternion_and_axis_angle_agree() {
        let p = Pose::from_xyz_rpy([0.1, -0.2, 0.3], [0.3, -1.1, 2.5]);
        let id = p * p.inverse();
        assert!(close(id.transform_point([1.0, 2.0, 3.0]), [1.0, 2.0, 3.0]));
        let q = p.quat_xyzw();
        let back = Pose::from_quat_xyzw(q, p.translation);
        for i in 0..3 {
            assert!(close(back.rotation[i], p.rotation[i]));
        }
        let r = Pose::from_axis_angle([0.0, 0.0, 1.0], 0.7);
        let z = Pose::from_xyz_rpy([0.0; 3], [0.0, 0.0, 0.7]);
        for i in 0..3 {
            assert!(close(r.rotation[i], z.rotation[i]));
        }
    }
}
