//! Per-point features: neighbour count, PCA normal, abs_ny, grey variance, degeneracy.
//!
//! For each point `p_i` with neighbourhood `N = {p_j : |p_j − p_i| <= r}` (itself included):
//! - covariance `C = (1/|N|) Σ (p_j − μ)(p_j − μ)ᵀ`, accumulated in f64 on offsets from `p_i`
//!   (so no precision is lost to large coordinates), as `Σdd ᵀ/|N| − d̄ d̄ᵀ`;
//! - normal = unit eigenvector of the smallest eigenvalue of `C` (Jacobi, f64);
//! - variance = population variance of grey over `N`, also centred on the query's grey;
//! - degenerate ⇔ `|N| < 3`, or `λ1 − λ0 < 1e-3 · λ2`, or `λ2 = 0`: the normal is undefined,
//!   stored as `[0, 0, 0]` with abs_ny 0.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

use rayon::prelude::*;

use super::eigen::{sym3_eigen, sym3_smallest};
use super::moments::{MomentTree, Sums};
use super::params::{FeatureParams, UpAxis};
use crate::cloud::PointCloud;
use crate::error::Error;

/// Points per unit of parallel work (and per cancellation check).
const CHUNK: usize = 2048;

/// Per-point features of a cloud, structure of arrays, in the cloud's point order.
#[derive(Debug, Clone)]
pub struct Features {
    /// Unit normals (sign arbitrary); `[0, 0, 0]` where degenerate.
    pub normals: Vec<[f32; 3]>,
    /// |n · up|; 0 where degenerate.
    pub abs_ny: Vec<f32>,
    /// Population variance of grey (0..1 scale) over the neighbourhood.
    pub variance: Vec<f32>,
    /// Neighbour count, the point itself included.
    pub neighbours: Vec<u32>,
    /// Normal undefined (see the module header).
    pub degenerate: Vec<bool>,
    /// The parameters these were computed with.
    pub params: FeatureParams,
    /// Whether the cloud's grey values carry information (else variance is meaningless).
    pub grey_informative: bool,
    /// Name of the cloud, for messages.
    pub cloud_name: String,
    /// Seconds spent building the KD tree.
    pub tree_s: f64,
    /// Seconds spent computing the features.
    pub features_s: f64,
}

impl Features {
    /// Mean neighbour count (0 for no points).
    pub fn mean_neighbors(&self) -> f64 {
        if self.neighbours.is_empty() {
            return 0.0;
        }
        self.neighbours.iter().map(|&c| f64::from(c)).sum::<f64>() / self.neighbours.len() as f64
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.normals.len()
    }

    /// True for an empty cloud.
    pub fn is_empty(&self) -> bool {
        self.normals.is_empty()
    }

    /// Number of degenerate points.
    pub fn degenerate_count(&self) -> usize {
        self.degenerate.iter().filter(|&&d| d).count()
    }

    /// Re-measures abs_ny against another up axis (O(N), no neighbourhood search).
    pub fn set_up(&mut self, up: UpAxis) {
        let a = up.index();
        self.abs_ny = self.normals.iter().map(|n| n[a].abs()).collect();
        self.params.up = up;
    }
}

/// Cancellation and progress for long computations.
#[derive(Default, Clone, Copy)]
pub struct Control<'a> {
    /// Set to true to stop; the computation then returns [`Error::Cancelled`].
    pub cancel: Option<&'a AtomicBool>,
    /// Called with (points done, points total) from worker threads.
    pub progress: Option<&'a (dyn Fn(usize, usize) + Sync)>,
}

impl Control<'_> {
    fn cancelled(&self) -> bool {
        self.cancel.is_some_and(|c| c.load(Ordering::Relaxed))
    }
}

/// The degeneracy rule on ascending eigenvalues (see the module header).
pub fn degenerate_by_eigenvalues(values: [f64; 3]) -> bool {
    let [l0, l1, l2] = values;
    // Written so that NaN eigenvalues count as degenerate too.
    let defined = l2 > 0.0 && l1 - l0 >= 1e-3 * l2;
    !defined
}

/// Computes every point's features. Parallel over points (rayon), cancellable.
pub fn compute_features(
    cloud: &PointCloud,
    params: &FeatureParams,
    control: Control<'_>,
) -> Result<Features, Error> {
    params.validate()?;
    let n = cloud.len();
    if n == 0 {
        let dropped = cloud.nonfinite_dropped();
        let why = if dropped > 0 {
            format!(" (all {dropped} had non-finite coordinates)")
        } else {
            String::new()
        };
        return Err(Error::Cloud {
            cloud: cloud.display_name(),
            message: format!("the cloud has no points{why}"),
        });
    }
    crate::texture::neighbourhood::check_leaf_size(params.leaf_size)?;
    if u32::try_from(n).is_err() {
        return Err(Error::Cloud {
            cloud: cloud.display_name(),
            message: format!("{n} points exceed the 2^32 limit"),
        });
    }
    let t0 = Instant::now();
    let tree = {
        let grey: Vec<f64> = (0..n).map(|i| cloud.grey_f64(i)).collect();
        MomentTree::build(cloud.positions(), &grey, params.leaf_size)
    };
    let tree_s = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let mut normals = vec![[0.0f32; 3]; n];
    let mut abs_ny = vec![0.0f32; n];
    let mut variance = vec![0.0f32; n];
    let mut neighbours = vec![0u32; n];
    let mut degenerate = vec![false; n];
    let done = AtomicUsize::new(0);
    let stopped = AtomicBool::new(false);
    let up = params.up.index();
    let radius_m = params.radius_m;
    let pts = cloud.positions();

    (
        normals.par_chunks_mut(CHUNK),
        abs_ny.par_chunks_mut(CHUNK),
        variance.par_chunks_mut(CHUNK),
        neighbours.par_chunks_mut(CHUNK),
        degenerate.par_chunks_mut(CHUNK),
    )
        .into_par_iter()
        .enumerate()
        .for_each(|(c, (nrm, any, var, cnt, deg))| {
            if stopped.load(Ordering::Relaxed) || control.cancelled() {
                stopped.store(true, Ordering::Relaxed);
                return;
            }
            let base = c * CHUNK;
            for k in 0..nrm.len() {
                let i = base + k;
                let s = tree.ball_sums(pts[i], cloud.grey_f64(i), radius_m);
                let (normal, v, is_deg) = finish(&s);
                cnt[k] = s.n;
                var[k] = v as f32;
                deg[k] = is_deg;
                if !is_deg {
                    nrm[k] = [normal[0] as f32, normal[1] as f32, normal[2] as f32];
                    any[k] = normal[up].abs() as f32;
                }
            }
            if let Some(p) = control.progress {
                let d = done.fetch_add(nrm.len(), Ordering::Relaxed) + nrm.len();
                p(d, n);
            }
        });
    if stopped.load(Ordering::Relaxed) {
        return Err(Error::Cancelled);
    }
    Ok(Features {
        normals,
        abs_ny,
        variance,
        neighbours,
        degenerate,
        params: *params,
        grey_informative: cloud.grey_source().is_informative(),
        cloud_name: cloud.display_name(),
        tree_s,
        features_s: t1.elapsed().as_secs_f64(),
    })
}

/// Normal, variance and degeneracy from the neighbourhood sums.
fn finish(s: &Sums) -> ([f64; 3], f64, bool) {
    if s.n == 0 {
        return ([0.0; 3], 0.0, true);
    }
    let inv = 1.0 / f64::from(s.n);
    let m = [s.d[0] * inv, s.d[1] * inv, s.d[2] * inv];
    let c = [
        s.dd[0] * inv - m[0] * m[0],
        s.dd[1] * inv - m[0] * m[1],
        s.dd[2] * inv - m[0] * m[2],
        s.dd[3] * inv - m[1] * m[1],
        s.dd[4] * inv - m[1] * m[2],
        s.dd[5] * inv - m[2] * m[2],
    ];
    let mg = s.g * inv;
    let variance = (s.gg * inv - mg * mg).max(0.0);
    if s.n < 3 {
        return ([0.0; 3], variance, true);
    }
    // The closed form where the smallest eigenvalue is well separated (it is then never
    // degenerate); Jacobi, slower and accurate to a few ulps, everywhere else.
    if let Some((_, normal)) = sym3_smallest(&c) {
        return (normal, variance, false);
    }
    let e = sym3_eigen(&c);
    if degenerate_by_eigenvalues(e.values) {
        return ([0.0; 3], variance, true);
    }
    (e.vectors[0], variance, false)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloud::{CloudOrigin, CloudParts, GreySource};
    use crate::texture::{ALLOWED_LEAF_SIZES, Thresholds, classify};
    use proptest::prelude::*;

    fn cloud(points: Vec<[f32; 3]>, grey: Vec<u8>) -> PointCloud {
        let rgb: Vec<[u8; 3]> = grey.iter().map(|&g| [g, g, g]).collect();
        PointCloud::from_parts(CloudParts {
            grey: grey.iter().map(|&g| f32::from(g) / 255.0).collect(),
            positions: points,
            rgb: Some(rgb),
            grey_source: GreySource::Grey,
            origin: CloudOrigin::default(),
            ..CloudParts::default()
        })
        .unwrap()
    }

    /// O(N²) reference: the definitions, written as plainly as possible (two-pass, f64).
    fn brute(c: &PointCloud, r: f64) -> Vec<(u32, Option<[f64; 3]>, f64)> {
        let p = c.positions();
        (0..c.len())
            .map(|i| {
                let nb: Vec<usize> = (0..c.len())
                    .filter(|&j| {
                        let d: f64 = (0..3)
                            .map(|a| (f64::from(p[j][a]) - f64::from(p[i][a])).powi(2))
                            .sum();
                        d <= r * r
                    })
                    .collect();
                let n = nb.len() as f64;
                let mut mu = [0.0; 3];
                let mut mg = 0.0;
                for &j in &nb {
                    for a in 0..3 {
                        mu[a] += f64::from(p[j][a]) / n;
                    }
                    mg += c.grey_f64(j) / n;
                }
                let mut cov = [0.0; 6];
                let mut var = 0.0;
                for &j in &nb {
                    let d = [
                        f64::from(p[j][0]) - mu[0],
                        f64::from(p[j][1]) - mu[1],
                        f64::from(p[j][2]) - mu[2],
                    ];
                    cov[0] += d[0] * d[0] / n;
                    cov[1] += d[0] * d[1] / n;
                    cov[2] += d[0] * d[2] / n;
                    cov[3] += d[1] * d[1] / n;
                    cov[4] += d[1] * d[2] / n;
                    cov[5] += d[2] * d[2] / n;
                    var += (c.grey_f64(j) - mg).powi(2) / n;
                }
                let e = sym3_eigen(&cov);
                let normal =
                    (nb.len() >= 3 && !degenerate_by_eigenvalues(e.values)).then_some(e.vectors[0]);
                (nb.len() as u32, normal, var)
            })
            .collect()
    }

    fn check_against_brute(c: &PointCloud, r: f64, leaf: usize) {
        let params = FeatureParams {
            radius_m: r,
            leaf_size: leaf,
            up: UpAxis::Y,
        };
        let f = compute_features(c, &params, Control::default()).unwrap();
        for (i, (n, normal, var)) in brute(c, r).into_iter().enumerate() {
            assert_eq!(f.neighbours[i], n, "point {i}");
            assert!(
                (f64::from(f.variance[i]) - var).abs() <= 1e-6 * var.max(1e-9),
                "point {i}: {} vs {var}",
                f.variance[i]
            );
            // Near-threshold degeneracy may differ by rounding; elsewhere both agree.
            if let (Some(nr), false) = (normal, f.degenerate[i]) {
                let dot: f64 = (0..3).map(|a| f64::from(f.normals[i][a]) * nr[a]).sum();
                assert!(dot.abs() >= 1.0 - 1e-5, "point {i}: dot {dot}");
                assert!((f64::from(f.abs_ny[i]) - nr[1].abs()).abs() < 1e-5);
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        #[test]
        fn matches_brute_force_on_random_clouds(
            pts in proptest::collection::vec((0.0f32..1.0, 0.0f32..1.0, 0.0f32..0.3, any::<u8>()), 1..300),
            r in 0.05f64..0.5,
            leaf_pick in 0usize..6,
        ) {
            let points = pts.iter().map(|&(x, y, z, _)| [x, y, z]).collect();
            let grey = pts.iter().map(|&(_, _, _, g)| g).collect();
            check_against_brute(&cloud(points, grey), r, ALLOWED_LEAF_SIZES[leaf_pick]);
        }
    }

    #[test]
    fn every_leaf_size_gives_identical_results() {
        let c = crate::demo::demo_cloud();
        let run = |leaf| {
            compute_features(
                &c,
                &FeatureParams {
                    radius_m: 0.03,
                    leaf_size: leaf,
                    up: UpAxis::Y,
                },
                Control::default(),
            )
            .unwrap()
        };
        let base = run(32);
        for &leaf in ALLOWED_LEAF_SIZES {
            let f = run(leaf);
            assert_eq!(f.neighbours, base.neighbours, "leaf {leaf}");
            assert_eq!(f.normals, base.normals, "leaf {leaf}");
            assert_eq!(f.variance, base.variance, "leaf {leaf}");
            assert_eq!(f.degenerate, base.degenerate, "leaf {leaf}");
        }
    }

    #[test]
    fn rejects_other_leaf_sizes_and_bad_radius() {
        let c = cloud(vec![[0.0; 3]], vec![0]);
        let e = compute_features(
            &c,
            &FeatureParams {
                leaf_size: 10,
                ..FeatureParams::default()
            },
            Control::default(),
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "leaf size 10 is not supported; allowed: 8, 16, 32, 64, 128, 256"
        );
        for r in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(
                compute_features(
                    &c,
                    &FeatureParams {
                        radius_m: r,
                        ..FeatureParams::default()
                    },
                    Control::default()
                )
                .is_err()
            );
        }
    }

    #[test]
    fn degenerate_points_are_flagged_and_never_texture() {
        // Isolated points, a pair, collinear points and identical points: no normal.
        let mut pts = vec![[0.0, 0.0, 0.0], [5.0, 5.0, 5.0], [5.01, 5.0, 5.0]];
        pts.extend((0..5).map(|k| [10.0 + 0.01 * k as f32, 0.0, 0.0]));
        pts.extend((0..4).map(|_| [20.0, 0.0, 0.0]));
        let grey = (0..pts.len()).map(|k| (k * 40 % 256) as u8).collect();
        let c = cloud(pts, grey);
        let f = compute_features(
            &c,
            &FeatureParams {
                radius_m: 0.1,
                ..FeatureParams::default()
            },
            Control::default(),
        )
        .unwrap();
        assert!(f.degenerate.iter().all(|&d| d));
        assert!(f.normals.iter().all(|n| *n == [0.0; 3]));
        let labels = classify(
            &f,
            &Thresholds {
                normal: 0.0,
                variance: 0.0,
            },
        )
        .unwrap();
        assert_eq!(
            (labels.texture_count, labels.degenerate_count),
            (0, c.len())
        );
    }

    #[test]
    fn plane_normal_and_up_axis() {
        let pts: Vec<[f32; 3]> = (0..400)
            .map(|k| [(k % 20) as f32 * 0.01, 0.3, (k / 20) as f32 * 0.01])
            .collect();
        let grey = (0..400)
            .map(|k| if k % 2 == 0 { 50 } else { 200 })
            .collect();
        let c = cloud(pts, grey);
        let mut f = compute_features(
            &c,
            &FeatureParams {
                radius_m: 0.05,
                ..FeatureParams::default()
            },
            Control::default(),
        )
        .unwrap();
        assert!(f.abs_ny.iter().all(|&a| (a - 1.0).abs() < 1e-6));
        assert!(classify(&f, &Thresholds::default()).unwrap().texture_count == 400);
        f.set_up(UpAxis::Z);
        assert!(f.abs_ny.iter().all(|&a| a < 1e-6));
        assert_eq!(
            classify(&f, &Thresholds::default()).unwrap().texture_count,
            0
        );
    }

    #[test]
    fn cloud_without_colour_needs_zero_variance_threshold() {
        let pts: Vec<[f32; 3]> = (0..100)
            .map(|k| [(k % 10) as f32 * 0.01, 0.0, (k / 10) as f32 * 0.01])
            .collect();
        let c = PointCloud::from_positions(pts, CloudOrigin::default()).unwrap();
        let f = compute_features(&c, &FeatureParams::default(), Control::default()).unwrap();
        let e = classify(&f, &Thresholds::default())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("no colour or intensity") && e.contains("variance threshold of 0"),
            "{e}"
        );
        let ok = classify(
            &f,
            &Thresholds {
                normal: 0.15,
                variance: 0.0,
            },
        )
        .unwrap();
        assert_eq!(ok.texture_count, 100);
    }

    #[test]
    fn threshold_out_of_range_is_reported_not_clamped() {
        let c = crate::demo::demo_cloud();
        let f = compute_features(
            &c,
            &FeatureParams {
                radius_m: 0.02,
                ..FeatureParams::default()
            },
            Control::default(),
        )
        .unwrap();
        for t in [
            Thresholds {
                normal: 1.5,
                variance: 0.0,
            },
            Thresholds {
                normal: 0.1,
                variance: -1.0,
            },
            Thresholds {
                normal: f64::NAN,
                variance: 0.0,
            },
        ] {
            assert!(classify(&f, &t).is_err(), "{t:?}");
        }
    }

    #[test]
    fn cancellation_stops_and_progress_reports() {
        let c = crate::demo::demo_cloud();
        let cancel = AtomicBool::new(true);
        let r = compute_features(
            &c,
            &FeatureParams::default(),
            Control {
                cancel: Some(&cancel),
                progress: None,
            },
        );
        assert!(matches!(r, Err(Error::Cancelled)));
        let last = AtomicUsize::new(0);
        let progress = |done: usize, total: usize| {
            assert!(done <= total);
            last.fetch_max(done, Ordering::Relaxed);
        };
        compute_features(
            &c,
            &FeatureParams {
                radius_m: 0.01,
                ..FeatureParams::default()
            },
            Control {
                cancel: None,
                progress: Some(&progress),
            },
        )
        .unwrap();
        assert_eq!(last.load(Ordering::Relaxed), c.len());
    }

    #[test]
    fn empty_cloud_is_an_error() {
        let c = PointCloud::empty(CloudOrigin::default());
        let e = compute_features(&c, &FeatureParams::default(), Control::default()).unwrap_err();
        assert_eq!(e.to_string(), "in-memory cloud: the cloud has no points");
    }
}
