//! Per-point features: neighbour count, PCA normal, abs_ny, grey variance, degeneracy.
//!
//! For each point `p_i` with neighbourhood `N = {p_j : |p_j − p_i| <= r}` (itself included):
//! - covariance `C = (1/|N|) Σ (p_j − μ)(p_j − μ)ᵀ`, accumulated in f64 on offsets from `p_i`
//!   (so no precision is lost to large coordinates), as `Σdd ᵀ/|N| − d̄ d̄ᵀ`;
//! - normal = unit eigenvector of the smallest eigenvalue of `C` (Jacobi, f64);
//! - variance = population variance of grey over `N`, also centred on the query's grey;
//! - degenerate ⇔ `|N| < 3`, or `λ1 − λ0 < 1e-3 · λ2`, or `λ2 = 0`: the normal is undefined,
//!   stored as `[0, 0, 0]` with abs_ny 0.

use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::time::Instant;

use rayon::prelude::*;

use super::eigen::{Sym3, sym3_eigen, sym3_smallest_many};
use super::moments::{MomentTree, Scratch, Sums};
use super::params::{FeatureParams, UpAxis};
use crate::cloud::PointCloud;
use crate::error::Error;

/// Most queries sharing one descent of the tree (groups are the highest nodes up to this
/// size: ~76 points on cup0226_raw). 128 against 64 (half as many descents, a few more crossed
/// leaves each): two threads, r = 0.02 −3 %, r = 0.05 −4 %, elsewhere the same.
const GROUP: usize = 128;

/// Points per batch (and per cancellation check and progress report).
const BATCH: usize = 1 << 15;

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
///
/// Builds a [`FeatureIndex`] and drops it; keep the index instead when the same cloud is
/// processed at several radii (the index depends only on the cloud and the leaf size).
pub fn compute_features(
    cloud: &PointCloud,
    params: &FeatureParams,
    control: Control<'_>,
) -> Result<Features, Error> {
    params.validate()?;
    FeatureIndex::build(cloud, params.leaf_size)?.features(params, control)
}

/// A cloud's moment KD tree, reusable for any radius (and up axis) at its leaf size.
pub struct FeatureIndex {
    tree: MomentTree,
    leaf_size: usize,
    len: usize,
    cloud_name: String,
    grey_informative: bool,
    build_s: f64,
    /// The cloud's bounding-box diagonal, which bounds the radius.
    diagonal_m: f64,
}

impl std::fmt::Debug for FeatureIndex {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FeatureIndex")
            .field("cloud", &self.cloud_name)
            .field("points", &self.len)
            .field("leaf_size", &self.leaf_size)
            .finish_non_exhaustive()
    }
}

impl FeatureIndex {
    /// Builds the index of `cloud` with KD-tree leaves of `leaf_size` points (one of
    /// [`crate::texture::ALLOWED_LEAF_SIZES`]). Fails on an empty cloud, a leaf size not
    /// allowed, or more than 2³² points.
    pub fn build(cloud: &PointCloud, leaf_size: usize) -> Result<FeatureIndex, Error> {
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
        crate::texture::neighbourhood::check_leaf_size(leaf_size)?;
        if u32::try_from(n).is_err() {
            return Err(Error::Cloud {
                cloud: cloud.display_name(),
                message: format!("{n} points exceed the 2^32 limit"),
            });
        }
        let t0 = Instant::now();
        let grey: Vec<f64> = (0..n).into_par_iter().map(|i| cloud.grey_f64(i)).collect();
        let tree = MomentTree::build(cloud.positions(), &grey, leaf_size);
        Ok(FeatureIndex {
            tree,
            leaf_size,
            len: n,
            cloud_name: cloud.display_name(),
            grey_informative: cloud.grey_source().is_informative(),
            build_s: t0.elapsed().as_secs_f64(),
            diagonal_m: cloud.bounds().map_or(0.0, |b| b.diagonal()),
        })
    }

    /// The leaf size it was built with.
    pub fn leaf_size(&self) -> usize {
        self.leaf_size
    }

    /// Number of points indexed.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Never true: an index is built from at least one point.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Seconds the build took.
    pub fn build_s(&self) -> f64 {
        self.build_s
    }

    /// Every point's features at `params` (whose leaf size must be the index's).
    /// Parallel over groups of nearby points (rayon), cancellable between batches.
    pub fn features(
        &self,
        params: &FeatureParams,
        control: Control<'_>,
    ) -> Result<Features, Error> {
        params.validate_for(self.diagonal_m)?;
        if params.leaf_size != self.leaf_size {
            return Err(Error::Cloud {
                cloud: self.cloud_name.clone(),
                message: format!(
                    "the index was built with leaf size {}, not {}",
                    self.leaf_size, params.leaf_size
                ),
            });
        }
        let tree = &self.tree;
        let n = self.len;
        let tree_s = self.build_s;
        let t1 = Instant::now();
        let out = SharedOutputs::new(n);
        let up = params.up.index();
        let radius_m = params.radius_m;

        // Queries go in tree order, a group of nearby points per shared descent, a batch of
        // groups at a time (cancellable between batches); each thread puts its results in
        // cloud order as it goes.
        let groups = tree.groups(GROUP);
        let mut done = 0usize;
        let mut g0 = 0usize;
        while g0 < groups.len() {
            if control.cancelled() {
                return Err(Error::Cancelled);
            }
            let mut g1 = g0;
            let mut len = 0usize;
            while g1 < groups.len() && (len < BATCH || g1 == g0) {
                len += groups[g1].len as usize;
                g1 += 1;
            }
            groups[g0..g1].par_iter().for_each_init(
                || (Scratch::default(), Vec::new(), Vec::new(), Vec::new()),
                |(scratch, sums, covariances, closed), &group| {
                    // The group's sums first, then their eigen-solutions, several at a time
                    // (see [`sym3_smallest_many`]).
                    sums.clear();
                    tree.group_sums(group, radius_m, scratch, |index, s| {
                        sums.push((index as u32, *s));
                    });
                    covariances.clear();
                    covariances.extend(sums.iter().map(|(_, s)| covariance(s)));
                    sym3_smallest_many(covariances, closed);
                    let each = sums.iter().zip(covariances.iter()).zip(closed.iter());
                    for (((index, s), c), closed) in each {
                        let normal = unit_normal(s.n, c, closed);
                        out.put(
                            *index as usize,
                            s.n,
                            grey_variance(s) as f32,
                            normal.map(|n| n.map(|v| v as f32)),
                            up,
                        );
                    }
                },
            );
            done += len;
            if let Some(p) = control.progress {
                p(done, n);
            }
            g0 = g1;
        }
        let SharedOutputs {
            normals,
            abs_ny,
            variance,
            neighbours,
            degenerate,
        } = out;
        Ok(Features {
            normals: normals
                .into_iter()
                .map(|n| n.map(|a| f32::from_bits(a.into_inner())))
                .collect(),
            abs_ny: floats(abs_ny),
            variance: floats(variance),
            neighbours: neighbours.into_iter().map(AtomicU32::into_inner).collect(),
            degenerate: degenerate.into_iter().map(AtomicBool::into_inner).collect(),
            params: *params,
            grey_informative: self.grey_informative,
            cloud_name: self.cloud_name.clone(),
            tree_s,
            features_s: t1.elapsed().as_secs_f64(),
        })
    }
}

/// The outputs of [`FeatureIndex::features`] as the threads fill them, in cloud order: every
/// point's slots are written once, by the thread that computed it (relaxed atomic stores,
/// plain stores on x86), while its results are still in that thread's cache.
struct SharedOutputs {
    normals: Vec<[AtomicU32; 3]>,
    abs_ny: Vec<AtomicU32>,
    variance: Vec<AtomicU32>,
    neighbours: Vec<AtomicU32>,
    degenerate: Vec<AtomicBool>,
}

impl SharedOutputs {
    /// Zeroed outputs for `n` points (allocated zeroed and converted in place, see
    /// [`floats`]).
    fn new(n: usize) -> SharedOutputs {
        let zeros = || vec![0u32; n].into_iter().map(AtomicU32::new).collect();
        SharedOutputs {
            normals: vec![[0u32; 3]; n]
                .into_iter()
                .map(|v| v.map(AtomicU32::new))
                .collect(),
            abs_ny: zeros(),
            variance: zeros(),
            neighbours: zeros(),
            degenerate: vec![false; n].into_iter().map(AtomicBool::new).collect(),
        }
    }

    /// One point's results (`normal` `None` where degenerate).
    #[inline]
    fn put(&self, i: usize, neighbours: u32, variance: f32, normal: Option<[f32; 3]>, up: usize) {
        let store = |slot: &AtomicU32, v: u32| slot.store(v, Ordering::Relaxed);
        store(&self.neighbours[i], neighbours);
        store(&self.variance[i], variance.to_bits());
        match normal {
            Some(n) => {
                for (slot, v) in self.normals[i].iter().zip(n) {
                    store(slot, v.to_bits());
                }
                store(&self.abs_ny[i], n[up].abs().to_bits());
            }
            None => self.degenerate[i].store(true, Ordering::Relaxed),
        }
    }
}

/// Atomic slots as the floats they hold. (`Vec`'s in-place collection reuses the allocation,
/// as for every conversion here: no second copy of the outputs, and no pass left after
/// optimisation.)
fn floats(v: Vec<AtomicU32>) -> Vec<f32> {
    v.into_iter()
        .map(|a| f32::from_bits(a.into_inner()))
        .collect()
}

/// The covariance of a neighbourhood from its sums (zero for an empty one).
fn covariance(s: &Sums) -> Sym3 {
    let inv = 1.0 / f64::from(s.n.max(1));
    let m = [s.d[0] * inv, s.d[1] * inv, s.d[2] * inv];
    [
        s.dd[0] * inv - m[0] * m[0],
        s.dd[1] * inv - m[0] * m[1],
        s.dd[2] * inv - m[0] * m[2],
        s.dd[3] * inv - m[1] * m[1],
        s.dd[4] * inv - m[1] * m[2],
        s.dd[5] * inv - m[2] * m[2],
    ]
}

/// The grey variance of a neighbourhood from its sums (zero for an empty one).
fn grey_variance(s: &Sums) -> f64 {
    let inv = 1.0 / f64::from(s.n.max(1));
    let mg = s.g * inv;
    (s.gg * inv - mg * mg).max(0.0)
}

/// The unit normal of a neighbourhood of `n` points with covariance `c`, given the closed
/// form's answer for `c` ([`sym3_smallest_many`]); `None` when it is degenerate.
fn unit_normal(n: u32, c: &Sym3, closed: &Option<([f64; 3], [f64; 3])>) -> Option<[f64; 3]> {
    if n < 3 {
        return None;
    }
    // The closed form where the smallest eigenvalue is well separated (it is then never
    // degenerate); Jacobi, slower and accurate to a few ulps, everywhere else.
    if let Some((_, normal)) = closed {
        return Some(*normal);
    }
    let e = sym3_eigen(c);
    (!degenerate_by_eigenvalues(e.values)).then_some(e.vectors[0])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloud::{CloudOrigin, CloudParts, GreySource};
    use crate::texture::{ALLOWED_LEAF_SIZES, Thresholds, classify};
    use proptest::prelude::*;
    use std::sync::atomic::AtomicUsize;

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

    /// Every point against the point-by-point reference ([`crate::texture::reference`]).
    fn check_against_reference(c: &PointCloud, r: f64, leaf: usize) {
        let params = FeatureParams {
            radius_m: r,
            leaf_size: leaf,
            up: UpAxis::Y,
        };
        let f = compute_features(c, &params, Control::default()).unwrap();
        let reference = crate::texture::reference::reference_features(c, &params).unwrap();
        for (i, p) in reference.into_iter().enumerate() {
            assert_eq!(f.neighbours[i], p.neighbours, "point {i}");
            let var = p.variance;
            assert!(
                (f64::from(f.variance[i]) - var).abs() <= 1e-6 * var.max(1e-9),
                "point {i}: {} vs {var}",
                f.variance[i]
            );
            // Near-threshold degeneracy may differ by rounding; elsewhere both agree.
            if let (Some(nr), false) = (p.normal, f.degenerate[i]) {
                let dot: f64 = (0..3).map(|a| f64::from(f.normals[i][a]) * nr[a]).sum();
                assert!(dot.abs() >= 1.0 - 1e-5, "point {i}: dot {dot}");
                assert!((f64::from(f.abs_ny[i]) - p.abs_n_up).abs() < 1e-5);
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        #[test]
        fn matches_the_reference_on_random_clouds(
            pts in proptest::collection::vec((0.0f32..1.0, 0.0f32..1.0, 0.0f32..0.3, any::<u8>()), 1..300),
            r in 0.05f64..0.5,
            leaf_pick in 0usize..6,
        ) {
            let points = pts.iter().map(|&(x, y, z, _)| [x, y, z]).collect();
            let grey = pts.iter().map(|&(_, _, _, g)| g).collect();
            check_against_reference(&cloud(points, grey), r, ALLOWED_LEAF_SIZES[leaf_pick]);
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
    fn one_index_serves_every_radius_and_refuses_another_leaf_size() {
        let c = crate::demo::demo_cloud();
        let index = FeatureIndex::build(&c, 32).unwrap();
        assert_eq!((index.len(), index.leaf_size()), (c.len(), 32));
        for r in [0.004, 0.02, 0.05] {
            let params = FeatureParams {
                radius_m: r,
                leaf_size: 32,
                up: UpAxis::Y,
            };
            let reused = index.features(&params, Control::default()).unwrap();
            let fresh = compute_features(&c, &params, Control::default()).unwrap();
            assert_eq!(reused.neighbours, fresh.neighbours, "r {r}");
            assert_eq!(reused.normals, fresh.normals, "r {r}");
            assert_eq!(reused.variance, fresh.variance, "r {r}");
            assert_eq!(reused.degenerate, fresh.degenerate, "r {r}");
        }
        let other = FeatureParams {
            leaf_size: 64,
            ..FeatureParams::default()
        };
        let err = index.features(&other, Control::default()).unwrap_err();
        assert!(err.to_string().contains("leaf size 32, not 64"), "{err}");
        let bad = FeatureParams {
            radius_m: -1.0,
            leaf_size: 32,
            ..FeatureParams::default()
        };
        assert!(index.features(&bad, Control::default()).is_err());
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
