//! Statistical outlier removal, as PCL's `StatisticalOutlierRemoval` defines it.
//!
//! For each point, the mean distance to its `k` nearest neighbours (itself excluded); a point is
//! an outlier when that mean exceeds `μ + std_ratio · σ` over all points (σ the sample standard
//! deviation).

use rayon::prelude::*;

use super::Report;
use crate::cloud::PointCloud;
use crate::error::ParamError;
use crate::texture::Neighbourhoods;

/// Parameters of statistical outlier removal.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct OutlierParams {
    /// Neighbours per point (PCL's `meanK`).
    pub k: usize,
    /// Multiplier of the standard deviation (PCL's `stddevMulThresh`).
    pub std_ratio: f64,
}

impl Default for OutlierParams {
    fn default() -> Self {
        OutlierParams {
            k: 20,
            std_ratio: 2.0,
        }
    }
}

/// Removes statistical outliers.
pub fn remove_statistical_outliers(
    cloud: &PointCloud,
    params: &OutlierParams,
) -> Result<(PointCloud, Report), ParamError> {
    if params.k == 0 || params.k > 10_000 {
        return Err(ParamError::OutOfRange {
            name: "outlier k",
            range: "in 1..=10000",
            value: params.k as f64,
        });
    }
    if !(params.std_ratio.is_finite() && params.std_ratio >= 0.0) {
        return Err(ParamError::OutOfRange {
            name: "outlier std ratio",
            range: "a finite number >= 0",
            value: params.std_ratio,
        });
    }
    let n = cloud.len();
    let report = |removed: usize, detail: String| Report {
        step: "statistical outlier removal".into(),
        before: n,
        removed,
        detail,
    };
    if n <= params.k {
        return Ok((
            cloud.clone(),
            report(0, format!("{n} points: too few for k = {}", params.k)),
        ));
    }
    let index = Neighbourhoods::build(cloud.positions(), 32)?;
    let mean_dist: Vec<f64> = cloud
        .positions()
        .par_iter()
        .map(|&p| {
            let nn = index.nearest(p, params.k + 1);
            let sum: f64 = nn.iter().skip(1).map(|&(_, d)| d).sum();
            sum / params.k as f64
        })
        .collect();
    let mean = mean_dist.iter().sum::<f64>() / n as f64;
    let var = mean_dist.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    let limit = mean + params.std_ratio * var.sqrt();
    let keep: Vec<bool> = mean_dist.iter().map(|&d| d <= limit).collect();
    let out = cloud.select(&keep);
    let removed = n - out.len();
    Ok((
        out,
        report(
            removed,
            format!("mean neighbour distance {mean:.5} m, limit {limit:.5} m"),
        ),
    ))
}
