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

/// The smallest f32 that is `>= t` (thresholds are finite and non-negative once validated).
fn ceil_f32(t: f64) -> f32 {
    let r = t as f32;
    if f64::from(r) >= t { r } else { r.next_up() }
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
    // The smallest f32 at or above each threshold: `a >= t32` in f32 is then exactly
    // `f64::from(a) >= t` (and vectorises).
    let (tn, tv) = (ceil_f32(thresholds.normal), ceil_f32(thresholds.variance));
    let n = features.len();
    let mut texture = vec![false; n];
    const CHUNK: usize = 1 << 16;
    let (texture_count, degenerate_count) = texture
        .par_chunks_mut(CHUNK)
        .zip(features.abs_ny.par_chunks(CHUNK))
        .zip(features.variance.par_chunks(CHUNK))
        .zip(features.degenerate.par_chunks(CHUNK))
        .map(|(((t, a), v), d)| {
            let (mut tc, mut dc) = (0usize, 0usize);
            for k in 0..t.len() {
                let x = !d[k] & (a[k] >= tn) & (v[k] >= tv);
                t[k] = x;
                tc += usize::from(x);
                dc += usize::from(d[k]);
            }
            (tc, dc)
        })
        .reduce(|| (0, 0), |x, y| (x.0 + y.0, x.1 + y.1));
    Ok(Classification {
        texture,
        texture_count,
        degenerate_count,
        thresholds: *thresholds,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn f32_thresholds_decide_exactly_as_f64() {
        for t in [0.15, 0.002, 0.1 + 1e-12, 1.0 / 3.0, 0.0, 1e-30, 0.7] {
            let c = ceil_f32(t);
            assert!(f64::from(c) >= t);
            let below = c.next_down();
            assert!(f64::from(below) < t, "{t}: {below} would also pass");
        }
    }
}
