//! Dominant-plane removal by RANSAC: drops the table and the wall of a raw scene.
//!
//! Each round samples planes through three random points (deterministic seed), scores them on a
//! subsample, refits the best by least squares (PCA) on its inliers, and removes the inliers of
//! the refined plane when there are at least `min_inliers` of them.

use super::Report;
use crate::cloud::PointCloud;
use crate::error::ParamError;
use crate::texture::eigen::sym3_eigen;

/// Parameters of plane removal.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PlaneParams {
    /// How many planes to remove at most.
    pub max_planes: usize,
    /// Inlier distance from the plane, metres.
    pub distance_m: f64,
    /// RANSAC hypotheses per plane.
    pub iterations: usize,
    /// A plane with fewer inliers is not removed (and the search stops).
    pub min_inliers: usize,
    /// Random seed (results are deterministic for a seed).
    pub seed: u64,
}

impl Default for PlaneParams {
    fn default() -> Self {
        PlaneParams {
            max_planes: 2,
            distance_m: 0.02,
            iterations: 500,
            min_inliers: 1000,
            seed: 1,
        }
    }
}

/// One removed plane: `normal · p + offset = 0`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct RemovedPlane {
    /// Unit normal.
    pub normal: [f64; 3],
    /// Offset (metres).
    pub offset_m: f64,
    /// Points removed with it.
    pub inliers: usize,
}

/// SplitMix64: small, deterministic, good enough for sampling.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

fn p64(p: [f32; 3]) -> [f64; 3] {
    [f64::from(p[0]), f64::from(p[1]), f64::from(p[2])]
}

fn plane_through(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> Option<([f64; 3], f64)> {
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let n = [
        u[1] * v[2] - u[2] * v[1],
        u[2] * v[0] - u[0] * v[2],
        u[0] * v[1] - u[1] * v[0],
    ];
    let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    if len.is_nan() || len <= 1e-12 {
        return None;
    }
    let n = [n[0] / len, n[1] / len, n[2] / len];
    Some((n, -(n[0] * a[0] + n[1] * a[1] + n[2] * a[2])))
}

fn distance(n: &[f64; 3], d: f64, p: [f32; 3]) -> f64 {
    let p = p64(p);
    (n[0] * p[0] + n[1] * p[1] + n[2] * p[2] + d).abs()
}

/// Least-squares plane through points (PCA).
fn refit(points: &[[f32; 3]], idx: &[usize]) -> Option<([f64; 3], f64)> {
    if idx.len() < 3 {
        return None;
    }
    let inv = 1.0 / idx.len() as f64;
    let mut m = [0.0; 3];
    for &i in idx {
        let p = p64(points[i]);
        for a in 0..3 {
            m[a] += p[a] * inv;
        }
    }
    let mut c = [0.0; 6];
    for &i in idx {
        let p = p64(points[i]);
        let d = [p[0] - m[0], p[1] - m[1], p[2] - m[2]];
        c[0] += d[0] * d[0];
        c[1] += d[0] * d[1];
        c[2] += d[0] * d[2];
        c[3] += d[1] * d[1];
        c[4] += d[1] * d[2];
        c[5] += d[2] * d[2];
    }
    let n = sym3_eigen(&c).vectors[0];
    n.iter()
        .all(|v| v.is_finite())
        .then(|| (n, -(n[0] * m[0] + n[1] * m[1] + n[2] * m[2])))
}

/// Removes up to `max_planes` dominant planes.
pub fn remove_planes(
    cloud: &PointCloud,
    params: &PlaneParams,
) -> Result<(PointCloud, Report, Vec<RemovedPlane>), ParamError> {
    if !(params.distance_m.is_finite() && params.distance_m > 0.0) {
        return Err(ParamError::OutOfRange {
            name: "plane distance_m",
            range: "a finite number > 0",
            value: params.distance_m,
        });
    }
    if params.iterations == 0 || params.iterations > 1_000_000 {
        return Err(ParamError::OutOfRange {
            name: "plane iterations",
            range: "in 1..=1000000",
            value: params.iterations as f64,
        });
    }
    let pts = cloud.positions();
    let mut alive: Vec<usize> = (0..pts.len()).collect();
    let mut rng = Rng(params.seed ^ 0x5EED);
    let mut planes = Vec::new();
    const SCORE_SAMPLE: usize = 20_000;
    for _ in 0..params.max_planes {
        if alive.len() < params.min_inliers.max(3) {
            break;
        }
        let sample: Vec<usize> = if alive.len() <= SCORE_SAMPLE {
            alive.clone()
        } else {
            (0..SCORE_SAMPLE)
                .map(|_| alive[rng.below(alive.len())])
                .collect()
        };
        let mut best: Option<(([f64; 3], f64), usize)> = None;
        for _ in 0..params.iterations {
            let a = p64(pts[alive[rng.below(alive.len())]]);
            let b = p64(pts[alive[rng.below(alive.len())]]);
            let c = p64(pts[alive[rng.below(alive.len())]]);
            let Some((n, d)) = plane_through(a, b, c) else {
                continue;
            };
            let score = sample
                .iter()
                .filter(|&&i| distance(&n, d, pts[i]) <= params.distance_m)
                .count();
            if best.is_none_or(|(_, s)| score > s) {
                best = Some(((n, d), score));
            }
        }
        let Some(((n, d), _)) = best else { break };
        let inliers: Vec<usize> = alive
            .iter()
            .copied()
            .filter(|&i| distance(&n, d, pts[i]) <= params.distance_m)
            .collect();
        let (n, d) = refit(pts, &inliers).unwrap_or((n, d));
        let inliers: Vec<usize> = alive
            .iter()
            .copied()
            .filter(|&i| distance(&n, d, pts[i]) <= params.distance_m)
            .collect();
        if inliers.len() < params.min_inliers {
            break;
        }
        let mut is_in = vec![false; pts.len()];
        for &i in &inliers {
            is_in[i] = true;
        }
        alive.retain(|&i| !is_in[i]);
        planes.push(RemovedPlane {
            normal: n,
            offset_m: d,
            inliers: inliers.len(),
        });
    }
    let mut keep = vec![false; pts.len()];
    for &i in &alive {
        keep[i] = true;
    }
    let out = cloud.select(&keep);
    let detail = planes
        .iter()
        .map(|p| {
            format!(
                "plane n=({:.3}, {:.3}, {:.3}) d={:.4} m: {} points",
                p.normal[0], p.normal[1], p.normal[2], p.offset_m, p.inliers
            )
        })
        .collect::<Vec<_>>()
        .join("; ");
    let report = Report {
        step: "plane removal".into(),
        before: pts.len(),
        removed: pts.len() - out.len(),
        detail,
    };
    Ok((out, report, planes))
}
