//! Texture classification (equations 9 and 10): O(N) over precomputed features.

use rayon::prelude::*;

use super::features::Features;
use super::params::Thresholds;
use crate::error::Error;

/// Texture labels for one set of thresholds.
#[derive(Debug, Clone, PartialEq)]
pub struct Classification {
    /// Per point: not degenerate, abs_ny >= normal threshold and variance >= variance threshold.
    pub texture: Vec<bool>,
    /// Number of texture points.
    pub texture_count: usize,
    /// Number of degenerate points (never texture).
    pub degenerate_count: usize,
    /// The thresholds used.
    pub thresholds: Thresholds,
}

impl Classification {
    /// Fraction of points that are texture points (0 for an empty cloud).
    pub fn texture_fraction(&self) -> f64 {
        if self.texture.is_empty() {
            0.0
        } else {
            self.texture_count as f64 / self.texture.len() as f64
        }
    }
}

/// Labels texture points. Fails when the variance threshold is positive but the cloud has no
/// grey information (no colour, no intensity): every variance would be 0 and no point could pass.
pub fn classify(features: &Features, thresholds: &Thresholds) -> Result<Classification, Error> {
    thresholds.validate()?;
    if thresholds.variance > 0.0 && !features.grey_informative {
        return Err(Error::Cloud {
            cloud: features.cloud_name.clone(),
            message: format!(
                "the cloud has no colour or intensity, so grey variance is 0 everywhere and a variance threshold of {} selects nothing; use a variance threshold of 0 to classify by normals alone",
                thresholds.variance
            ),
        });
    }
    let (tn, tv) = (thresholds.normal, thresholds.variance);
    let texture: Vec<bool> = (&features.abs_ny, &features.variance, &features.degenerate)
        .into_par_iter()
        .with_min_len(1 << 14)
        .map(|(&a, &v, &d)| !d && f64::from(a) >= tn && f64::from(v) >= tv)
        .collect();
    let texture_count = texture.iter().filter(|&&t| t).count();
    Ok(Classification {
        texture,
        texture_count,
        degenerate_count: features.degenerate_count(),
        thresholds: *thresholds,
    })
}
