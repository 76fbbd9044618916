//! A dataset built from `../shared/data/seed-clouds` with the paper's Table 3 presets,
//! batched, checked against the reference texture counts, and resumed.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;

use tactile_core::dataset::batch::{self, BatchOptions, Outcome};
use tactile_core::dataset::{Manifest, Preset, init};
use tactile_tests::{read_cases, read_reference, shared_data};

fn link(from: &Path, to: &Path) {
    #[cfg(unix)]
    std::os::unix::fs::symlink(from, to).unwrap();
    #[cfg(not(unix))]
    std::fs::copy(from, to).unwrap();
}

#[test]
fn the_seed_dataset_batches_to_the_reference_counts_and_resumes() {
    let Some(data) = shared_data() else { return };
    let dir = tempfile::tempdir().unwrap();
    let clouds = dir.path().join("clouds");
    std::fs::create_dir(&clouds).unwrap();
    let cases = read_cases(&data);
    for case in &cases {
        link(
            &data.join("seed-clouds").join(&case.cloud),
            &clouds.join(&case.cloud),
        );
    }
    // `dataset init` groups cup_1/cup_2 into one object with two views, as the paper's Table 3
    // pairs an object with its backside (#).
    let mut manifest = init::init(dir.path(), "seed").unwrap();
    let ids: Vec<&str> = manifest.objects.iter().map(|o| o.id.as_str()).collect();
    assert_eq!(ids, ["beverage", "cap", "cup", "cup0226_raw", "vc"]);
    // Table 3: finger counts and, per view, the parameters (cases.csv carries them).
    for o in &mut manifest.objects {
        o.finger_count = match o.id.as_str() {
            "cup" => Some(5),
            "beverage" => Some(4),
            "cap" => Some(3),
            "vc" => Some(2),
            _ => None,
        };
        for c in &mut o.clouds {
            let name = c.path.file_name().unwrap().to_string_lossy().into_owned();
            let case = cases.iter().find(|k| k.cloud == name).unwrap();
            c.preset = Some(Preset {
                leaf_size: 32,
                radius_m: case.radius_m,
                normal_threshold: case.normal_threshold,
                variance_threshold: case.variance_threshold,
                ..Preset::default()
            });
        }
    }
    manifest.save(dir.path()).unwrap();
    let manifest = Manifest::load(dir.path()).unwrap();

    let options = BatchOptions {
        out_dir: dir.path().join("out"),
        jobs: 2,
        force: false,
    };
    let seen = std::sync::atomic::AtomicUsize::new(0);
    let report = batch::run(
        dir.path(),
        &manifest,
        &options,
        &|_, _, _| {
            seen.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        },
        None,
    )
    .unwrap();
    assert_eq!(seen.into_inner(), manifest.objects.len());
    let mut checked = 0;
    for (id, outcome) in &report.objects {
        let Outcome::Processed(summary) = outcome else {
            panic!("{id}: {outcome:?}");
        };
        for v in &summary.views {
            let name = v.cloud.file_name().unwrap().to_string_lossy().into_owned();
            let case = cases.iter().find(|k| k.cloud == name).unwrap();
            // Exact up to points whose value ties a threshold within 1e-6 (see reference.rs).
            let reference = read_reference(&data.join("reference").join(&case.reference));
            let ambiguous = reference
                .iter()
                .filter(|r| {
                    (r.abs_ny - case.normal_threshold).abs() < 1e-6
                        || (r.variance - case.variance_threshold).abs() < 1e-6
                })
                .count();
            assert_eq!(v.points, case.points, "{name}");
            assert!(
                v.texture_points.abs_diff(case.texture_points) <= ambiguous,
                "{name}: {} texture points, reference {} ({ambiguous} ambiguous)",
                v.texture_points,
                case.texture_points
            );
            assert!(
                options
                    .out_dir
                    .join(id)
                    .join(format!("{}.ply", v.view))
                    .is_file()
            );
            checked += 1;
        }
    }
    assert_eq!(checked, cases.len());
    let csv = std::fs::read_to_string(options.out_dir.join("objects.csv")).unwrap();
    assert_eq!(csv.lines().count(), cases.len() + 1, "{csv}");
    assert!(
        csv.contains("cup,cup,,,5,1,clouds/cup_1.pcd,32,0.05,0.15,0.002,11585,"),
        "{csv}"
    );

    // Again: nothing to do.
    let again = batch::run(dir.path(), &manifest, &options, &|_, _, _| {}, None).unwrap();
    assert!(
        again
            .objects
            .iter()
            .all(|(_, o)| matches!(o, Outcome::UpToDate(_))),
        "{:?}",
        again.objects
    );
    // A changed preset redoes that object only.
    let mut changed = manifest.clone();
    changed.objects[1].clouds[0]
        .preset
        .as_mut()
        .unwrap()
        .normal_threshold = 0.3;
    let third = batch::run(dir.path(), &changed, &options, &|_, _, _| {}, None).unwrap();
    let processed: Vec<&str> = third
        .objects
        .iter()
        .filter(|(_, o)| matches!(o, Outcome::Processed(_)))
        .map(|(id, _)| id.as_str())
        .collect();
    assert_eq!(processed, ["cap"]);
}
