//! The point-by-point reference: each point's neighbours found by a KD-tree radius query
//! ([`Neighbourhoods::for_each_within`], the same float64 test `|p − q|² ≤ r²`) and their sums
//! accumulated one by one in float64, then the definitions of the module header of
//! [`crate::texture`] applied as written. Nothing is shared between queries.
//!
//! Every kernel the extraction has is tested against it, and the speed benchmark times the
//! extraction against it: it is what the extraction computes, written the plain way.

use rayon::prelude::*;

use super::eigen::sym3_eigen;
use super::features::degenerate_by_eigenvalues;
use super::neighbourhood::Neighbourhoods;
use super::params::{FeatureParams, UpAxis};
use crate::cloud::PointCloud;
use crate::error::Error;

/// One point's features by the reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferencePoint {
    /// Points within the radius, the point itself included.
    pub neighbours: u32,
    /// The unit normal (smallest eigenvector of the covariance, sign arbitrary); `None` where
    /// the neighbourhood is degenerate.
    pub normal: Option<[f64; 3]>,
    /// |n · up|; 0 where degenerate.
    pub abs_n_up: f64,
    /// Population variance of the neighbours' grey values.
    pub variance: f64,
}

impl ReferencePoint {
    /// True where the normal is undefined.
    pub fn degenerate(&self) -> bool {
        self.normal.is_none()
    }
}

/// Every point's features by the reference (parallel over points). The parameters are checked
/// as [`super::compute_features`] checks them.
pub fn reference_features(
    cloud: &PointCloud,
    params: &FeatureParams,
) -> Result<Vec<ReferencePoint>, Error> {
    params.validate()?;
    let positions = cloud.positions();
    let index = Neighbourhoods::build(positions, params.leaf_size)?;
    let grey: Vec<f64> = (0..cloud.len()).map(|i| cloud.grey_f64(i)).collect();
    Ok((0..positions.len())
        .into_par_iter()
        .map(|i| {
            let sums = neighbour_sums(&index, positions, &grey, i, params.radius_m);
            features_from_sums(&sums, params.up)
        })
        .collect())
}

/// The sums over one point's neighbourhood, as offsets from the point: d = p − q and
/// δg = g − g_q, so that they stay small wherever the cloud lies.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NeighbourSums {
    /// Points within the radius.
    pub count: u32,
    /// Σd.
    pub d: [f64; 3],
    /// Σddᵀ, upper triangle row by row (xx, xy, xz, yy, yz, zz).
    pub dd: [f64; 6],
    /// Σδg.
    pub g: f64,
    /// Σδg².
    pub gg: f64,
}

/// The sums over the neighbours of point `i` of `positions` within `radius_m`, one neighbour at
/// a time in the order `index` visits them.
pub fn neighbour_sums(
    index: &Neighbourhoods,
    positions: &[[f32; 3]],
    grey: &[f64],
    i: usize,
    radius_m: f64,
) -> NeighbourSums {
    let mut s = NeighbourSums::default();
    index.for_each_within(positions[i], radius_m, |j, d| {
        s.count += 1;
        for a in 0..3 {
            s.d[a] += d[a];
        }
        s.dd[0] += d[0] * d[0];
        s.dd[1] += d[0] * d[1];
        s.dd[2] += d[0] * d[2];
        s.dd[3] += d[1] * d[1];
        s.dd[4] += d[1] * d[2];
        s.dd[5] += d[2] * d[2];
        let dg = grey[j] - grey[i];
        s.g += dg;
        s.gg += dg * dg;
    });
    s
}

/// A point's features from its sums: the covariance and the grey variance as population
/// moments, the normal the covariance's smallest eigenvector unless degenerate.
pub fn features_from_sums(s: &NeighbourSums, up: UpAxis) -> ReferencePoint {
    let inv = 1.0 / f64::from(s.count.max(1));
    let m = s.d.map(|v| v * inv);
    let covariance = [
        s.dd[0] * inv - m[0] * m[0],
        s.dd[1] * inv - m[0] * m[1],
        s.dd[2] * inv - m[0] * m[2],
        s.dd[3] * inv - m[1] * m[1],
        s.dd[4] * inv - m[1] * m[2],
        s.dd[5] * inv - m[2] * m[2],
    ];
    let e = sym3_eigen(&covariance);
    let normal = (s.count >= 3 && !degenerate_by_eigenvalues(e.values)).then_some(e.vectors[0]);
    ReferencePoint {
        neighbours: s.count,
        normal,
        abs_n_up: normal.map_or(0.0, |v| v[up.index()].abs()),
        variance: (s.gg * inv - (s.g * inv).powi(2)).max(0.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloud::CloudParts;

    /// The reference's neighbours are every point within the radius (checked by brute force),
    /// and a plane's normal is its axis.
    #[test]
    fn neighbours_are_every_point_within_the_radius_and_a_plane_faces_up() {
        let mut next = crate::texture::xorshift(7);
        let positions: Vec<[f32; 3]> = (0..400)
            .map(|_| {
                let mut u = || (next() % 10_000) as f32 * 1e-5;
                [u(), 0.0, u()]
            })
            .collect();
        let n = positions.len();
        let cloud = PointCloud::from_parts(CloudParts {
            grey: (0..n).map(|i| (i % 7) as f32 / 7.0).collect(),
            positions: positions.clone(),
            ..CloudParts::default()
        })
        .unwrap();
        let params = FeatureParams {
            radius_m: 0.01,
            ..FeatureParams::default()
        };
        let points = reference_features(&cloud, &params).unwrap();
        for (i, r) in points.iter().enumerate() {
            let within = positions
                .iter()
                .filter(|p| {
                    let d2: f64 = (0..3)
                        .map(|a| (f64::from(p[a]) - f64::from(positions[i][a])).powi(2))
                        .sum();
                    d2 <= 0.01f64 * 0.01
                })
                .count();
            assert_eq!(r.neighbours as usize, within, "point {i}");
            if let Some(normal) = r.normal {
                assert!(
                    (normal[1].abs() - 1.0).abs() < 1e-9,
                    "point {i}: {normal:?}"
                );
                assert!((r.abs_n_up - 1.0).abs() < 1e-9);
            }
        }
        assert!(points.iter().filter(|p| !p.degenerate()).count() > n / 2);
    }
}
