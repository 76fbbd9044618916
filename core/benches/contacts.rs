//! Speed of the contact search per recording sample, against a baseline run on the same machine
//! in the same run: for every sample, the pads placed by forward kinematics and each pad's
//! nearest cloud point found by scanning every point, which is what a search without a spatial
//! index does. The recording is dense enough (pads move less than the tolerance between samples)
//! that the search takes no sub-steps, so both do the same work per sample.
//!
//!     cargo bench -p tactile-core --bench contacts
#![allow(clippy::expect_used, clippy::unwrap_used)] // a benchmark that cannot run should stop loudly

use std::path::Path;
use std::time::Instant;

use tactile_core::hand::contacts::{self, ContactParams, Object};
use tactile_core::hand::recording::{HandSide, Metadata, Recording, Sample, WristPose};
use tactile_core::hand::{ActuatorMap, ActuatorUnits, forward};
use tactile_core::texture::Neighbourhoods;

mod common;
use common::time;

/// Samples in the benchmark's recording.
const SAMPLES: usize = 1000;

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let path = root.join("../shared/data/seed-clouds/cup0226_raw.pcd");
    let Ok(cloud) = tactile_core::io::load(&path) else {
        println!("skipped: {} is not available", path.display());
        return;
    };
    let model = tactile_core::hand::bundled::rh8d(HandSide::Right).unwrap();
    let map = ActuatorMap::for_model(&model).unwrap();
    let pads = contacts::pads(&model);
    let bounds = cloud.bounds().unwrap();
    let centre = [0, 1, 2].map(|k| f64::from(bounds.min[k] + bounds.max[k]) / 2.0);
    // Every finger closes from its lower to its upper limit over the recording.
    let samples: Vec<Sample> = (0..SAMPLES)
        .map(|i| {
            let f = i as f64 / (SAMPLES - 1) as f64;
            let actuators = std::array::from_fn(|k| {
                let (a, b) = map.actuators[k].limits;
                if k < 3 { 0.0 } else { a + (b - a) * f }
            });
            Sample {
                time_s: f * 10.0,
                actuators,
                joints: Vec::new(),
                measured: Default::default(),
                wrist: None,
            }
        })
        .collect();
    let metadata = Metadata {
        version: 1,
        units: ActuatorUnits::Rad,
        hand: HandSide::Right,
        cloud: "cup0226_raw.pcd".to_owned(),
        fingers: 5,
        t_cloud_wrist: WristPose {
            xyz: centre,
            ..WristPose::default()
        },
        joints: Vec::new(),
    };
    let recording = Recording { metadata, samples };
    let params = ContactParams::default();
    let t = Instant::now();
    let search = Neighbourhoods::build(cloud.positions(), 32).unwrap();
    let build_s = t.elapsed().as_secs_f64();
    let object = Object::geometric(&cloud, &search);
    let ours = time(5, || {
        contacts::search_contacts(&model, &recording, &object, &params, &pads).unwrap();
    }) / SAMPLES as f64;
    let wrist = recording.metadata.t_cloud_wrist.pose();
    let positions = cloud.positions();
    let baseline = time(3, || {
        let mut nearest = 0.0;
        for s in &recording.samples {
            let values = map
                .joint_values(&model, &s.actuators, ActuatorUnits::Rad)
                .unwrap();
            let poses = forward(&model, &values);
            for pad in &pads {
                let c = wrist.transform_point(poses[pad.link].transform_point(pad.centre_link));
                let best = positions
                    .iter()
                    .map(|p| {
                        (0..3)
                            .map(|k| (f64::from(p[k]) - c[k]).powi(2))
                            .sum::<f64>()
                    })
                    .fold(f64::INFINITY, f64::min);
                nearest += best.sqrt();
            }
        }
        std::hint::black_box(nearest);
    }) / SAMPLES as f64;
    println!(
        "contact search per sample, {} pads, cup0226_raw.pcd ({} points), median of 5 (3 for the baseline):",
        pads.len(),
        cloud.len()
    );
    println!(
        "  ours {:.1} µs, baseline (kinematics + a scan of every point) {:.1} µs: {:.0}× faster; the search structure is built once in {:.0} ms",
        ours * 1e6,
        baseline * 1e6,
        baseline / ours,
        build_s * 1e3
    );
}
