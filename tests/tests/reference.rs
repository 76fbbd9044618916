#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Agreement with the independent float64 reference implementation in `../shared/data/reference`.
//!
//! On points that are neither degenerate (in either implementation) nor `radius_tie` with a
//! differing count (ties whose counts agree are checked like the rest): neighbour
//! counts equal, |dot(n, n_ref)| >= 1 − 1e-6, variance relative error <= 1e-6 (with a 1e-15
//! absolute floor for zero variance), and texture labels identical except where abs_ny or the
//! variance lies within 1e-6 (relative) of its threshold. Every exception is counted and printed.

use tactile_core::io;
use tactile_core::texture::{
    Control, FeatureParams, Thresholds, UpAxis, classify, compute_features,
};
use tactile_tests::{read_cases, read_reference, shared_data};

fn near(value: f64, threshold: f64) -> bool {
    (value - threshold).abs() <= 1e-6 * threshold.abs().max(1e-12)
}

#[test]
fn agrees_with_reference_on_every_case() {
    let Some(data) = shared_data() else { return };
    let cases = read_cases(&data);
    assert!(
        cases.len() >= 9,
        "expected the 9 shared cases, found {}",
        cases.len()
    );
    for case in &cases {
        let cloud = io::load(&data.join("seed-clouds").join(&case.cloud)).unwrap();
        let reference = read_reference(&data.join("reference").join(&case.reference));
        assert_eq!(cloud.len(), case.points, "{}", case.cloud);
        assert_eq!(reference.len(), cloud.len(), "{}", case.reference);
        let params = FeatureParams {
            radius_m: case.radius_m,
            leaf_size: 32,
            up: UpAxis::Y,
        };
        let thresholds = Thresholds {
            normal: case.normal_threshold,
            variance: case.variance_threshold,
        };
        let f = compute_features(&cloud, &params, Control::default()).unwrap();
        let labels = classify(&f, &thresholds).unwrap();

        let (
            mut ties,
            mut degenerate_skipped,
            mut degenerate_flag_differs,
            mut near_threshold_label_diff,
        ) = (0, 0, 0, 0);
        let (mut tie_count_diff, mut checked) = (0, 0);
        for (i, r) in reference.iter().enumerate() {
            if r.degenerate != f.degenerate[i] {
                degenerate_flag_differs += 1;
            }
            if r.degenerate || f.degenerate[i] {
                degenerate_skipped += 1;
                continue;
            }
            if r.radius_tie {
                ties += 1;
                // f32 arithmetic may legitimately include or drop a tie; where the counts agree
                // (we decide membership in f64, so they usually do) everything else must too.
                if r.neighbors != f.neighbours[i] {
                    tie_count_diff += 1;
                    continue;
                }
            }
            checked += 1;
            assert_eq!(
                f.neighbours[i], r.neighbors,
                "{} point {i}: neighbour count",
                case.cloud
            );
            let n = f.normals[i];
            let dot = (0..3)
                .map(|a| f64::from(n[a]) * r.normal[a])
                .sum::<f64>()
                .abs();
            assert!(dot >= 1.0 - 1e-6, "{} point {i}: |dot| = {dot}", case.cloud);
            let v = f64::from(f.variance[i]);
            assert!(
                (v - r.variance).abs() <= 1e-6 * r.variance + 1e-15,
                "{} point {i}: variance {v} vs {}",
                case.cloud,
                r.variance
            );
            if labels.texture[i] != r.texture {
                let excused =
                    near(r.abs_ny, thresholds.normal) || near(r.variance, thresholds.variance);
                assert!(
                    excused,
                    "{} point {i}: label {} vs reference {} (abs_ny {}, variance {})",
                    case.cloud, labels.texture[i], r.texture, r.abs_ny, r.variance
                );
                near_threshold_label_diff += 1;
            }
        }
        let ref_texture = reference.iter().filter(|r| r.texture).count();
        assert_eq!(
            ref_texture, case.texture_points,
            "{}: cases.csv and the per-point file disagree",
            case.cloud
        );
        println!(
            "{} r={}: {checked} points checked; texture {} (reference {}); exceptions: {ties} radius ties ({tie_count_diff} with a different count), {degenerate_skipped} degenerate skipped (flag differs on {degenerate_flag_differs}; reference says {}), {near_threshold_label_diff} labels differ within 1e-6 of a threshold",
            case.cloud,
            case.radius_m,
            labels.texture_count,
            case.texture_points,
            case.degenerate_points
        );
        assert!(
            degenerate_flag_differs <= reference.len() / 1000,
            "{}: degeneracy differs on {degenerate_flag_differs} points",
            case.cloud
        );
    }
}
