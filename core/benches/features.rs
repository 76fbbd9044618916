//! Feature-computation throughput (points per second) on the shared RealSense clouds and on a
//! synthetic 1M-point surface. `cargo bench -p tactile-core`; criterion prints elem/s.
#![allow(clippy::expect_used)] // a benchmark that cannot run should stop loudly

use std::path::Path;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use tactile_core::cloud::PointCloud;
use tactile_core::texture::{
    Control, FeatureParams, Thresholds, UpAxis, classify, compute_features,
};

/// A 1000 × 1000 wavy sheet with 1 mm spacing and a grey pattern: 1M points.
fn synthetic_million() -> PointCloud {
    tactile_core::demo::wavy_sheet(1000, 0.001)
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("features");
    group.sample_size(10);
    let shared = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/seed-clouds");
    let cases = [
        ("cup_1.pcd", 0.05),
        ("cup0226_raw.pcd", 0.01),
        ("cup0226_raw.pcd", 0.02),
    ];
    for (file, radius_m) in cases {
        let path = shared.join(file);
        let Ok(cloud) = tactile_core::io::load(&path) else {
            println!("skipping {file}: {} not readable", path.display());
            continue;
        };
        group.throughput(Throughput::Elements(cloud.len() as u64));
        let params = FeatureParams {
            radius_m,
            leaf_size: 32,
            up: UpAxis::Y,
        };
        group.bench_function(format!("{file} r={radius_m}"), |b| {
            b.iter(|| compute_features(&cloud, &params, Control::default()).expect("features"))
        });
    }
    let million = synthetic_million();
    group.throughput(Throughput::Elements(million.len() as u64));
    let params = FeatureParams {
        radius_m: 0.004,
        leaf_size: 32,
        up: UpAxis::Y,
    };
    group.bench_function("synthetic 1M r=0.004", |b| {
        b.iter(|| compute_features(&million, &params, Control::default()).expect("features"))
    });
    let features = compute_features(&million, &params, Control::default()).expect("features");
    group.bench_function("classify 1M", |b| {
        b.iter(|| classify(&features, &Thresholds::default()).expect("classify"))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
