//! Parameters of texture extraction, validated (out-of-range values are errors, never clamped).

use crate::error::ParamError;

/// The world axis that is "up" (the paper's Y). abs_ny is |n · up|.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum UpAxis {
    /// World X.
    X,
    /// World Y (the paper's vertical; default).
    #[default]
    Y,
    /// World Z.
    Z,
}

impl UpAxis {
    /// Index of the axis (0, 1, 2).
    pub fn index(self) -> usize {
        match self {
            UpAxis::X => 0,
            UpAxis::Y => 1,
            UpAxis::Z => 2,
        }
    }

    /// Lower-case name, as on the command line.
    pub fn name(self) -> &'static str {
        match self {
            UpAxis::X => "x",
            UpAxis::Y => "y",
            UpAxis::Z => "z",
        }
    }
}

impl std::str::FromStr for UpAxis {
    type Err = ParamError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "x" => Ok(UpAxis::X),
            "y" => Ok(UpAxis::Y),
            "z" => Ok(UpAxis::Z),
            other => Err(ParamError::Invalid(format!(
                "up axis must be x, y or z, got '{other}'"
            ))),
        }
    }
}

/// What the features depend on: neighbourhood radius and KD-tree leaf size, plus the up axis.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FeatureParams {
    /// Neighbourhood radius in metres (distance `<= radius_m`, the point itself included).
    pub radius_m: f64,
    /// KD-tree bucket size (the paper's scipy `leafsize`); changes speed, never results.
    pub leaf_size: usize,
    /// Which axis abs_ny measures against.
    pub up: UpAxis,
}

impl Default for FeatureParams {
    /// The paper's defaults (Table 3): radius 0.05 m, leaf size 32, Y up.
    fn default() -> Self {
        FeatureParams {
            radius_m: 0.05,
            leaf_size: 32,
            up: UpAxis::Y,
        }
    }
}

impl FeatureParams {
    /// Checks every parameter.
    pub fn validate(&self) -> Result<(), ParamError> {
        if !(self.radius_m.is_finite() && self.radius_m > 0.0) {
            return Err(ParamError::OutOfRange {
                name: "radius_m",
                range: "a finite number of metres > 0",
                value: self.radius_m,
            });
        }
        super::neighbourhood::check_leaf_size(self.leaf_size)
    }

    /// [`FeatureParams::validate`], and the radius against the cloud it is for: one more than
    /// [`MAX_RADIUS_OVER_CLOUD`] times the cloud's bounding-box diagonal is a unit mistake (0.05
    /// typed as 50), not a neighbourhood. The paper's radius is accepted for any cloud (on a
    /// cloud a few millimetres across every neighbourhood is then the whole cloud), and any
    /// radius for a cloud of one point.
    pub fn validate_for(&self, diagonal_m: f64) -> Result<(), ParamError> {
        self.validate()?;
        let limit_m = (MAX_RADIUS_OVER_CLOUD * diagonal_m).max(FeatureParams::default().radius_m);
        if diagonal_m > 0.0 && self.radius_m > limit_m {
            return Err(ParamError::RadiusBeyondCloud {
                radius_m: self.radius_m,
                diagonal_m,
            });
        }
        Ok(())
    }
}

/// The largest radius, as a multiple of the cloud's bounding-box diagonal. Beyond the diagonal
/// every neighbourhood is already the whole cloud; ten times over is a unit mistake.
pub const MAX_RADIUS_OVER_CLOUD: f64 = 10.0;

/// The two thresholds of equations 9 and 10.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Thresholds {
    /// abs_ny must be `>=` this (0..=1).
    pub normal: f64,
    /// Grey variance must be `>=` this (`>= 0`; grey is in 0..1 so variance is at most 0.25).
    pub variance: f64,
}

impl Default for Thresholds {
    /// The paper's cup parameters: 0.15 and 0.002.
    fn default() -> Self {
        Thresholds {
            normal: 0.15,
            variance: 0.002,
        }
    }
}

impl Thresholds {
    /// Checks both thresholds.
    pub fn validate(&self) -> Result<(), ParamError> {
        if !(0.0..=1.0).contains(&self.normal) {
            return Err(ParamError::OutOfRange {
                name: "normal threshold",
                range: "in 0..=1",
                value: self.normal,
            });
        }
        if !(self.variance.is_finite() && self.variance >= 0.0) {
            return Err(ParamError::OutOfRange {
                name: "variance threshold",
                range: "a finite number >= 0",
                value: self.variance,
            });
        }
        Ok(())
    }
}
