//! Tests of the preprocessing steps on synthetic clouds with known answers.

use super::*;
use crate::cloud::{CloudOrigin, CloudParts, GreySource, PointCloud};

fn cloud(points: Vec<[f32; 3]>) -> PointCloud {
    PointCloud::from_positions(points, CloudOrigin::default()).unwrap()
}

#[test]
fn translate_moves_min_corner_to_origin() {
    let c = cloud(vec![[1.0, 2.0, 3.0], [2.0, 5.0, 4.0]]);
    let (t, report, offset) = translate_to_origin(&c);
    assert_eq!(offset, [-1.0, -2.0, -3.0]);
    assert_eq!(t.bounds().unwrap().min, [0.0; 3]);
    assert_eq!(t.bounds().unwrap().max, [1.0, 3.0, 1.0]);
    assert_eq!(report.removed, 0);
}

#[test]
fn crop_is_inclusive_and_validates() {
    let c = cloud(vec![[0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [2.0, 2.0, 2.0]]);
    let b = CropBox {
        min: [0.0, 0.0, 0.0],
        max: [1.0, 1.0, 1.0],
    };
    let (out, report) = crop(&c, &b).unwrap();
    assert_eq!(out.len(), 2);
    assert_eq!(report.removed, 1);
    assert!(
        crop(
            &c,
            &CropBox {
                min: [2.0, 0.0, 0.0],
                max: [1.0, 1.0, 1.0]
            }
        )
        .is_err()
    );
    assert!(
        crop(
            &c,
            &CropBox {
                min: [f32::NAN, 0.0, 0.0],
                max: [1.0; 3]
            }
        )
        .is_err()
    );
}

#[test]
fn nonfinite_removal_keeps_attributes_aligned() {
    let parts = CloudParts {
        positions: vec![
            [0.0; 3],
            [f32::NAN, 0.0, 0.0],
            [1.0, f32::INFINITY, 0.0],
            [2.0; 3],
        ],
        grey: vec![0.1, 0.2, 0.3, 0.4],
        rgb: Some(vec![[1, 1, 1], [2, 2, 2], [3, 3, 3], [4, 4, 4]]),
        grey_source: GreySource::Grey,
        ..CloudParts::default()
    };
    let (c, report) = remove_nonfinite(parts).unwrap();
    assert_eq!(report.removed, 2);
    assert_eq!(c.nonfinite_dropped(), 2);
    assert_eq!(c.grey(), &[0.1, 0.4]);
    assert_eq!(c.rgb().unwrap(), &[[1, 1, 1], [4, 4, 4]]);
}

/// A 1 cm grid patch with a few far-away points.
fn grid_with_outliers() -> (PointCloud, usize) {
    let mut pts: Vec<[f32; 3]> = (0..900)
        .map(|k| [(k % 30) as f32 * 0.01, (k / 30) as f32 * 0.01, 0.0])
        .collect();
    let outliers = [[0.15, 0.15, 0.5], [1.0, 1.0, 1.0], [-0.5, 0.1, 0.2]];
    pts.extend(outliers);
    (cloud(pts), outliers.len())
}

#[test]
fn statistical_outliers_are_removed() {
    let (c, n_out) = grid_with_outliers();
    let (out, report) = remove_statistical_outliers(
        &c,
        &OutlierParams {
            k: 8,
            std_ratio: 2.0,
        },
    )
    .unwrap();
    assert_eq!(report.removed, n_out);
    assert!(out.positions().iter().all(|p| p[2] == 0.0));
    assert!(
        remove_statistical_outliers(
            &c,
            &OutlierParams {
                k: 0,
                std_ratio: 1.0
            }
        )
        .is_err()
    );
    assert!(
        remove_statistical_outliers(
            &c,
            &OutlierParams {
                k: 5,
                std_ratio: f64::NAN
            }
        )
        .is_err()
    );
}

#[test]
fn planes_are_removed_and_the_object_kept() {
    // A floor (y = 0), a wall (z = -0.5) and a small box-shaped object above the floor.
    let mut pts = Vec::new();
    for i in 0..60 {
        for j in 0..60 {
            pts.push([i as f32 * 0.02 - 0.6, 0.0, j as f32 * 0.02 - 0.5]);
            pts.push([i as f32 * 0.02 - 0.6, j as f32 * 0.02, -0.5]);
        }
    }
    let object: Vec<[f32; 3]> = (0..500)
        .map(|k| {
            let t = k as f32 / 500.0;
            [
                0.05 * (t * 40.0).sin(),
                0.05 + 0.1 * t,
                0.05 * (t * 40.0).cos(),
            ]
        })
        .collect();
    pts.extend(&object);
    let c = cloud(pts);
    let (out, report, planes) = remove_planes(
        &c,
        &PlaneParams {
            max_planes: 2,
            min_inliers: 500,
            ..PlaneParams::default()
        },
    )
    .unwrap();
    assert_eq!(planes.len(), 2);
    assert_eq!(report.removed, 7200);
    assert_eq!(out.len(), object.len());
    // The planes found are the floor (normal ±Y) and the wall (normal ±Z).
    let mut axes: Vec<usize> = planes
        .iter()
        .map(|p| {
            (0..3)
                .max_by(|&a, &b| p.normal[a].abs().total_cmp(&p.normal[b].abs()))
                .unwrap()
        })
        .collect();
    axes.sort();
    assert_eq!(axes, vec![1, 2]);
    assert!(
        remove_planes(
            &c,
            &PlaneParams {
                distance_m: 0.0,
                ..PlaneParams::default()
            }
        )
        .is_err()
    );
}

#[test]
fn planes_on_the_demo_scene_leave_the_cup() {
    let scene = crate::demo::DemoScene::default();
    let c = scene.generate();
    let (out, _, planes) = remove_planes(
        &c,
        &PlaneParams {
            max_planes: 1,
            ..PlaneParams::default()
        },
    )
    .unwrap();
    assert_eq!(planes.len(), 1);
    assert!(planes[0].normal[1].abs() > 0.999, "{:?}", planes[0]);
    let table_left = out
        .positions()
        .iter()
        .filter(|p| scene.surface_at(**p) == crate::demo::Surface::Table)
        .count();
    assert!(
        table_left * 100 < out.len(),
        "{table_left} table points of {} left",
        out.len()
    );
}

#[test]
fn clusters_split_separated_blobs() {
    let mut pts: Vec<[f32; 3]> = (0..300)
        .map(|k| [(k % 10) as f32 * 0.005, (k / 10) as f32 * 0.005, 0.0])
        .collect();
    pts.extend((0..50).map(|k| [1.0 + (k % 5) as f32 * 0.005, (k / 5) as f32 * 0.005, 0.0]));
    pts.push([5.0, 5.0, 5.0]);
    let c = cloud(pts);
    let clusters = euclidean_clusters(&c, 0.01).unwrap();
    assert_eq!(
        clusters.iter().map(Vec::len).collect::<Vec<_>>(),
        vec![300, 50, 1]
    );
    let (largest, report) = keep_largest_cluster(&c, 0.01).unwrap();
    assert_eq!((largest.len(), report.removed), (300, 51));
    assert!(euclidean_clusters(&c, -1.0).is_err());
}
