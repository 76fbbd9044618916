//! Contacts, auto-grasp and the tactile readout on synthetic geometry with known answers.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;

mod common;

use tactile_core::PointCloud;
use tactile_core::hand::auto_pose;
use tactile_core::hand::contacts::{self, ContactParams, Object};
use tactile_core::hand::recording::{HandSide, Metadata, Recording, Sample, WristPose};
use tactile_core::hand::solid::UprightSolid;
use tactile_core::hand::{ActuatorMap, ActuatorUnits, Finger, RobotModel, SearchPath, forward};
use tactile_core::texture::{
    Control, FeatureParams, Neighbourhoods, Thresholds, classify, compute_features,
};

fn right_hand() -> RobotModel {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/rh8d/rh8d_right.urdf");
    RobotModel::load(&path, &SearchPath::default()).unwrap()
}

fn metadata(fingers: u8) -> Metadata {
    Metadata {
        version: 1,
        units: ActuatorUnits::Rad,
        hand: HandSide::Right,
        cloud: "synthetic".to_owned(),
        fingers,
        t_cloud_wrist: WristPose::default(),
        joints: Vec::new(),
    }
}

/// Points on a sphere, about `spacing_m` apart (Fibonacci lattice).
fn sphere(centre: [f64; 3], radius_m: f64, spacing_m: f64) -> PointCloud {
    let n = (4.0 * std::f64::consts::PI * radius_m * radius_m / (spacing_m * spacing_m)) as usize;
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let points = (0..n)
        .map(|i| {
            let y = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - y * y).sqrt();
            let t = golden * i as f64;
            [
                centre[0] + radius_m * r * t.cos(),
                centre[1] + radius_m * y,
                centre[2] + radius_m * r * t.sin(),
            ]
            .map(|c| c as f32)
        })
        .collect();
    PointCloud::from_positions(points, Default::default()).unwrap()
}

fn index_pad(model: &RobotModel) -> contacts::Pad {
    contacts::pads(model)
        .into_iter()
        .find(|p| p.finger == Some(Finger::Index))
        .unwrap()
}

/// Actuators with every finger open and the index at `q`.
fn index_at(map: &ActuatorMap, q: f64) -> [f64; 8] {
    std::array::from_fn(|k| {
        if k == 5 {
            q
        } else if k < 3 {
            0.0
        } else {
            map.actuators[k].limits.0
        }
    })
}

#[test]
fn the_index_pad_touches_a_sphere_placed_where_it_will_be() {
    let model = right_hand();
    let map = ActuatorMap::for_model(&model).unwrap();
    let pad = index_pad(&model);
    assert_eq!(
        pad.radius_m, 0.0075,
        "the bundled fingertips carry a pad sphere"
    );
    let centre_at = |q: f64| {
        let v = map
            .joint_values(&model, &index_at(&map, q), ActuatorUnits::Rad)
            .unwrap();
        forward(&model, &v)[pad.link].transform_point(pad.centre_link)
    };
    // Put a sphere of radius 2 cm where the pad will arrive at q* = 0.9, ahead of its motion.
    let q_star = 0.9;
    let (a, b) = (centre_at(q_star - 1e-4), centre_at(q_star + 1e-4));
    let dir: Vec<f64> = (0..3).map(|k| b[k] - a[k]).collect();
    let norm = dir.iter().map(|d| d * d).sum::<f64>().sqrt();
    let c = centre_at(q_star);
    let radius = 0.02;
    let centre: [f64; 3] = std::array::from_fn(|k| c[k] + dir[k] / norm * (radius + pad.radius_m));
    let cloud = sphere(centre, radius, 0.0005);
    let search = Neighbourhoods::build(cloud.positions(), 32).unwrap();
    let object = Object::geometric(&cloud, &search);
    let params = ContactParams::default();

    // Auto-grasp closes the index until it touches: it stops within the tolerance.
    let start = index_at(&map, -0.05);
    let grasp = contacts::auto_grasp(
        &model,
        &object,
        metadata(2),
        start,
        &[Finger::Index],
        &params,
        40,
        2.0,
    )
    .unwrap();
    let q_stop = grasp.samples.last().unwrap().actuators[5];
    assert!(
        (q_stop - q_star).abs() < 0.05,
        "stopped at {q_stop}, expected about {q_star}"
    );
    let p = centre_at(q_stop);
    let gap = (0..3)
        .map(|k| (p[k] - centre[k]).powi(2))
        .sum::<f64>()
        .sqrt()
        - radius
        - pad.radius_m;
    assert!(
        (-1e-4..=params.tolerance_m + 1e-4).contains(&gap),
        "gap at the stop {gap}"
    );

    // Replaying it finds the contact, on the sphere, at the end, in both frames.
    let found = contacts::find_contacts(&model, &grasp, &object, &params).unwrap();
    assert_eq!(found.len(), 1, "{found:?}");
    let contact = &found[0];
    assert_eq!(contact.finger, Some(Finger::Index));
    assert_eq!(contact.tip, "index");
    assert!(contact.distance_m <= params.tolerance_m);
    let on_sphere = (0..3)
        .map(|k| (contact.point_cloud[k] - centre[k]).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!((on_sphere - radius).abs() < 1e-5);
    assert_eq!(
        contact.point_wrist, contact.point_cloud,
        "identity T_cloud_wrist"
    );
    assert!(
        contact.time_s > 1.5 && contact.time_s <= 2.0,
        "first contact at {}",
        contact.time_s
    );

    // A hand pose moved away by 10 cm never touches.
    let mut far = grasp.clone();
    far.metadata.t_cloud_wrist.xyz = [0.1, 0.0, 0.0];
    assert!(
        contacts::find_contacts(&model, &far, &object, &params)
            .unwrap()
            .is_empty()
    );

    // Every finger is accounted for: the index touches, the others report how close they
    // came, no nearer than brute force finds at the samples, and no farther than a step.
    let search_result =
        contacts::search_contacts(&model, &grasp, &object, &params, &contacts::pads(&model))
            .unwrap();
    assert_eq!(search_result.contacts.len(), 1);
    assert_eq!(search_result.misses.len(), 4);
    let pads = contacts::pads(&model);
    for miss in &search_result.misses {
        assert_ne!(miss.finger, Some(Finger::Index));
        let pad = pads.iter().find(|p| p.finger == miss.finger).unwrap();
        let brute = grasp
            .samples
            .iter()
            .map(|sample| {
                let v = map
                    .joint_values(&model, &sample.actuators, ActuatorUnits::Rad)
                    .unwrap();
                let c = forward(&model, &v)[pad.link].transform_point(pad.centre_link);
                cloud
                    .positions()
                    .iter()
                    .map(|p| {
                        (0..3)
                            .map(|k| (f64::from(p[k]) - c[k]).powi(2))
                            .sum::<f64>()
                            .sqrt()
                    })
                    .fold(f64::INFINITY, f64::min)
                    - pad.radius_m
            })
            .fold(f64::INFINITY, f64::min);
        assert!(miss.closest_gap_m > params.tolerance_m, "{miss:?}");
        assert!(
            miss.closest_gap_m <= brute + 1e-9 && miss.closest_gap_m >= brute - params.tolerance_m,
            "{miss:?} against {brute}"
        );
        assert!((0.0..=2.0).contains(&miss.time_s));
    }
    let far_result =
        contacts::search_contacts(&model, &far, &object, &params, &contacts::pads(&model)).unwrap();
    assert!(far_result.contacts.is_empty());
    assert_eq!(far_result.misses.len(), 5);
}

#[test]
fn first_contact_is_found_between_samples() {
    // Two samples only: fully open, then fully closed; the contact happens in between.
    let model = right_hand();
    let map = ActuatorMap::for_model(&model).unwrap();
    let pad = index_pad(&model);
    let v = map
        .joint_values(&model, &index_at(&map, 0.6), ActuatorUnits::Rad)
        .unwrap();
    let c = forward(&model, &v)[pad.link].transform_point(pad.centre_link);
    let cloud = sphere(c, pad.radius_m + 0.0005, 0.0004);
    let search = Neighbourhoods::build(cloud.positions(), 32).unwrap();
    let object = Object::geometric(&cloud, &search);
    let recording = Recording {
        metadata: metadata(2),
        samples: vec![
            Sample {
                time_s: 0.0,
                actuators: index_at(&map, -0.05),
                joints: Vec::new(),
                measured: Default::default(),
                wrist: None,
            },
            Sample {
                time_s: 1.0,
                actuators: index_at(&map, 1.57),
                joints: Vec::new(),
                measured: Default::default(),
                wrist: None,
            },
        ],
    };
    let found =
        contacts::find_contacts(&model, &recording, &object, &ContactParams::default()).unwrap();
    assert_eq!(found.len(), 1);
    // q = 0.6 is reached at t = (0.6 + 0.05) / 1.62 ≈ 0.40 s; contact comes a little before.
    assert!(
        found[0].time_s > 0.2 && found[0].time_s < 0.45,
        "{}",
        found[0].time_s
    );
}

/// A plane y = 0 with a 2 mm ridge along z at |x| < 2 mm, brighter, on a grid every 0.5 mm
/// of `2 half + 1` points a side.
fn ridge_plane(half: i32) -> PointCloud {
    let mut points = Vec::new();
    let mut rgb = Vec::new();
    for i in -half..=half {
        for j in -half..=half {
            let (x, z) = (f64::from(i) * 0.0005, f64::from(j) * 0.0005);
            let ridge = x.abs() < 0.002;
            points.push([x as f32, if ridge { 0.002 } else { 0.0 }, z as f32]);
            rgb.push(if ridge { [230, 230, 230] } else { [40, 40, 40] });
        }
    }
    PointCloud::from_rgb(points, rgb, Default::default()).unwrap()
}

#[test]
fn the_tactile_image_of_a_ridge_shows_the_ridge() {
    let cloud = ridge_plane(40);
    let features = compute_features(
        &cloud,
        &FeatureParams {
            radius_m: 0.003,
            ..Default::default()
        },
        Control::default(),
    )
    .unwrap();
    let labels = classify(
        &features,
        &Thresholds {
            normal: 0.5,
            variance: 0.01,
        },
    )
    .unwrap();
    let search = Neighbourhoods::build(cloud.positions(), 32).unwrap();
    let object = Object {
        cloud: &cloud,
        search: &search,
        features: Some(&features),
        labels: Some(&labels),
        solid: None,
    };
    // A flat-plane point as the contact, so that the normal is the plane's (+y, towards the pad).
    let contact = cloud
        .positions()
        .iter()
        .position(|p| p[0] == 0.005 && p[2] == 0.0)
        .unwrap();
    let r = contacts::readout(
        &object,
        contact,
        [0.005, 0.01, 0.0],
        &ContactParams::default(),
    );
    assert!(r.normal[1] > 0.99, "normal towards the pad: {:?}", r.normal);
    let img = &r.image;
    assert_eq!((img.cells, img.height_m.len()), (32, 1024));
    // Cells higher than 1 mm form a band: few distinct columns (or rows), spanning the other axis.
    let high: Vec<(usize, usize)> = (0..1024)
        .filter(|&k| img.height_m[k] > 0.001)
        .map(|k| (k % 32, k / 32))
        .collect();
    assert!(!high.is_empty(), "the ridge is visible");
    let distinct = |f: &dyn Fn(&(usize, usize)) -> usize| {
        let mut v: Vec<usize> = high.iter().map(f).collect();
        v.sort_unstable();
        v.dedup();
        v.len()
    };
    let (cols, rows) = (distinct(&|c| c.0), distinct(&|c| c.1));
    assert!(
        (cols <= 8 && rows >= 25) || (rows <= 8 && cols >= 25),
        "ridge band: {cols} columns, {rows} rows"
    );
    // The ridge's edges are texture points and show in the mask; the PNG encodes.
    assert!(img.texture.iter().any(|&t| t));
    assert!(r.texture_fraction.is_some() && r.mean_abs_ny.unwrap() > 0.5);
    let png = img.to_png(4).unwrap();
    assert_eq!(&png[1..4], b"PNG");
}

#[test]
fn localization_error_against_measured_fingertips() {
    let model = right_hand();
    let map = ActuatorMap::for_model(&model).unwrap();
    let acts = index_at(&map, 0.5);
    let v = map.joint_values(&model, &acts, ActuatorUnits::Rad).unwrap();
    let poses = forward(&model, &v);
    let tip = |f: Finger| poses[f.fingertip_link(&model).unwrap()].translation;
    let mut measured = std::collections::BTreeMap::new();
    let t = tip(Finger::Thumb);
    measured.insert(Finger::Thumb, [t[0] + 0.003, t[1], t[2]]);
    let i = tip(Finger::Index);
    measured.insert(Finger::Index, [i[0], i[1] - 0.004, i[2]]);
    let recording = Recording {
        metadata: metadata(2),
        samples: vec![Sample {
            time_s: 0.0,
            actuators: acts,
            joints: Vec::new(),
            measured,
            wrist: None,
        }],
    };
    let l = contacts::localization(&model, &recording).unwrap().unwrap();
    assert_eq!(l.finger_count, 2);
    let err = |f: Finger| l.errors_m.iter().find(|(g, _)| *g == f).unwrap().1;
    assert!(
        (err(Finger::Thumb) - 0.003).abs() < 1e-12 && (err(Finger::Index) - 0.004).abs() < 1e-12
    );
    assert!((l.rmse_m - ((0.003f64.powi(2) + 0.004f64.powi(2)) / 2.0).sqrt()).abs() < 1e-12);
}

#[test]
fn a_readout_over_a_cropped_cloud_uses_the_features_of_the_points_that_took_part() {
    // The ridge plane; only the points with z >= 0 take part in the extraction.
    let cloud = ridge_plane(30);
    let keep: Vec<bool> = cloud.positions().iter().map(|p| p[2] >= 0.0).collect();
    let part = cloud.select(&keep);
    let params = FeatureParams {
        radius_m: 0.003,
        ..Default::default()
    };
    let features = compute_features(&part, &params, Control::default()).unwrap();
    let labels = classify(
        &features,
        &Thresholds {
            normal: 0.5,
            variance: 0.01,
        },
    )
    .unwrap();
    let mut feature_of = vec![contacts::NOT_MEASURED; cloud.len()];
    let mut k = 0;
    for (i, kept) in keep.iter().enumerate() {
        if *kept {
            feature_of[i] = k;
            k += 1;
        }
    }
    // A contact on the boundary: half its patch took part.
    let index = cloud
        .positions()
        .iter()
        .position(|p| p[0] == 0.0 && p[2] == 0.0)
        .unwrap();
    let pad = [0.0, 0.01, 0.0];
    let cparams = ContactParams::default();
    let search = Neighbourhoods::build(cloud.positions(), 32).unwrap();
    let mut near = Vec::new();
    search.for_each_within(
        cloud.positions()[index],
        contacts::readout_reach_m(&cparams),
        |j, _| near.push(j),
    );
    let mapped = contacts::readout_mapped(
        &cloud,
        contacts::Measured {
            features: Some(&features),
            labels: Some(&labels),
            feature_of: Some(&feature_of),
        },
        index,
        pad,
        &cparams,
        &near,
    );
    // The same figures from the part alone.
    let part_index = feature_of[index] as usize;
    let part_near: Vec<usize> = near
        .iter()
        .filter(|&&j| feature_of[j] != contacts::NOT_MEASURED)
        .map(|&j| feature_of[j] as usize)
        .collect();
    let alone = contacts::readout_from(
        &part,
        Some(&features),
        Some(&labels),
        part_index,
        pad,
        &cparams,
        &part_near,
    );
    assert!(
        mapped.patch_points > alone.patch_points,
        "the patch is the whole cloud's"
    );
    assert_eq!(mapped.texture_fraction, alone.texture_fraction);
    assert_eq!(mapped.mean_abs_ny, alone.mean_abs_ny);
    assert_eq!(mapped.mean_variance, alone.mean_variance);
    assert!(mapped.texture_fraction.unwrap() > 0.0);
    // A patch wholly outside the points that took part has no texture figures.
    let outside = cloud
        .positions()
        .iter()
        .position(|p| p[0] == 0.0 && p[2] < -0.012)
        .unwrap();
    let mut near = Vec::new();
    search.for_each_within(cloud.positions()[outside], 0.0015, |j, _| near.push(j));
    let none = contacts::readout_mapped(
        &cloud,
        contacts::Measured {
            features: Some(&features),
            labels: Some(&labels),
            feature_of: Some(&feature_of),
        },
        outside,
        pad,
        &cparams,
        &near,
    );
    assert_eq!(none.texture_fraction, None);
    assert_eq!(none.mean_abs_ny, None);
}

fn parallel_gripper() -> RobotModel {
    let urdf = common::parallel_gripper_urdf();
    RobotModel::parse(&urdf, "gripper.urdf", None, &SearchPath::default()).unwrap()
}

#[test]
fn a_gripper_recorded_by_joint_touches_with_both_pads_found_automatically() {
    let model = parallel_gripper();
    let pads = contacts::pads(&model);
    let labels: Vec<&str> = pads.iter().map(|p| p.label.as_str()).collect();
    assert_eq!(labels, ["left_pad", "right_pad"]);
    assert!(
        pads.iter()
            .all(|p| p.finger.is_none() && p.radius_m == 0.005)
    );
    let text = "# tactile-recording: 1\n# units: rad\ntime_s,left_joint\n0,0\n1,0.04\n";
    let recording = Recording::parse_csv(text, "close.csv", None).unwrap();
    // A ball 20 mm in radius between the pads: each touches once the gap closes to 1 mm, at
    // q = 0.05 − 0.02 − 0.005 − 0.001 = 0.024 m, t = 0.6 s.
    let cloud = sphere([0.0, 0.0, 0.05], 0.02, 0.0005);
    let search = Neighbourhoods::build(cloud.positions(), 32).unwrap();
    let object = Object::geometric(&cloud, &search);
    let params = ContactParams::default();
    let found = contacts::find_contacts(&model, &recording, &object, &params).unwrap();
    assert_eq!(found.len(), 2, "{found:?}");
    for (c, side) in found.iter().zip([1.0, -1.0]) {
        assert!(c.finger.is_none());
        assert!(
            (c.time_s - 0.6).abs() < 0.03,
            "{}: first contact at {} s",
            c.tip,
            c.time_s
        );
        assert!(
            c.distance_m <= params.tolerance_m + 1e-9,
            "{}",
            c.distance_m
        );
        assert!(
            (c.point_cloud[0] - side * 0.02).abs() < 0.002,
            "{:?}",
            c.point_cloud
        );
    }
    // Naming one pad as the only tip leaves the other out.
    let left = tactile_core::hand::tips(&model, &["left_pad".to_owned()]).unwrap();
    let only = contacts::search_contacts(
        &model,
        &recording,
        &object,
        &params,
        &contacts::pads_for(&model, &left),
    )
    .unwrap();
    assert_eq!(only.contacts.len(), 1);
    assert_eq!(only.contacts[0].tip, "left_pad");
}

#[test]
fn the_joint_grasp_closes_a_gripper_until_both_pads_touch_without_sinking_in() {
    let model = parallel_gripper();
    let pads = contacts::pads(&model);
    let cloud = sphere([0.0, 0.0, 0.05], 0.02, 0.0005);
    let search = Neighbourhoods::build(cloud.positions(), 32).unwrap();
    let object = Object::geometric(&cloud, &search);
    let params = ContactParams::default();
    let recording = tactile_core::hand::joint_grasp::joint_grasp(
        &model,
        &object,
        Metadata {
            joints: Vec::new(),
            ..metadata(2)
        },
        &[0.0],
        &pads,
        &params,
        20,
        1.0,
    )
    .unwrap();
    assert_eq!(recording.metadata.joints, ["left_joint"]);
    assert_eq!(recording.samples.len(), 20);
    let drive = tactile_core::hand::Drive::for_recording(&model, &recording).unwrap();
    let gap_at = |sample: &Sample, pad: &contacts::Pad| {
        let v = drive
            .joint_values(&model, &sample.joints, recording.metadata.units)
            .unwrap();
        let c = forward(&model, &v)[pad.link].transform_point(pad.centre_link);
        let (i, _) = search.nearest(c.map(|x| x as f32), 1)[0];
        let p = cloud.positions()[i];
        (0..3)
            .map(|k| (f64::from(p[k]) - c[k]).powi(2))
            .sum::<f64>()
            .sqrt()
            - pad.radius_m
    };
    for sample in &recording.samples {
        for pad in &pads {
            assert!(
                gap_at(sample, pad) >= -params.tolerance_m,
                "{} sinks in at {} s",
                pad.label,
                sample.time_s
            );
        }
    }
    let last = recording.samples.last().unwrap();
    for pad in &pads {
        let g = gap_at(last, pad);
        assert!(g <= params.tolerance_m, "{} ends {g} m away", pad.label);
    }
    // 50 mm − 20 mm ball − 5 mm pad − 1 mm tolerance: the finger closes about 24 mm.
    assert!((last.joints[0] - 0.024).abs() < 0.001, "{}", last.joints[0]);
}

#[test]
fn the_tactile_image_of_a_sparse_cloud_is_a_height_field_not_empty_cells() {
    // A plane 5 mm between points, as the sparse demo cloud: about 16 points under the 20 mm
    // image of 32 × 32 cells, tilted so that its height rises along x.
    let mut points = Vec::new();
    for i in -8..=8 {
        for j in -8..=8 {
            let (x, z) = (f64::from(i) * 0.005, f64::from(j) * 0.005);
            points.push([x as f32, (0.1 * x) as f32, z as f32]);
        }
    }
    let cloud = PointCloud::from_positions(points, Default::default()).unwrap();
    let search = Neighbourhoods::build(cloud.positions(), 32).unwrap();
    let object = Object::geometric(&cloud, &search);
    let centre = cloud
        .positions()
        .iter()
        .position(|p| p[0] == 0.0 && p[2] == 0.0)
        .unwrap();
    let r = contacts::readout(&object, centre, [0.0, 0.01, 0.0], &ContactParams::default());
    let img = &r.image;
    let filled = img.height_m.iter().filter(|h| h.is_finite()).count();
    assert!(filled >= 1000, "{filled} of 1024 cells have a height");
    // Between the points the heights are interpolated: they span the patch's tilt smoothly,
    // within what the points under the image span.
    let finite: Vec<f64> = img
        .height_m
        .iter()
        .copied()
        .filter(|h| h.is_finite())
        .collect();
    let (lo, hi) = finite
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &h| {
            (a.min(h), b.max(h))
        });
    assert!(
        hi - lo > 0.0005 && hi - lo < 0.003,
        "heights span {lo}..{hi}"
    );
    let distinct: std::collections::BTreeSet<i64> =
        finite.iter().map(|h| (h * 1e7).round() as i64).collect();
    assert!(distinct.len() > 50, "{} distinct heights", distinct.len());
}

#[test]
fn the_sample_grasps_of_the_hand_sized_cup_touch_with_every_finger_they_close() {
    let cloud = tactile_core::demo::DemoKind::HandCup.cloud();
    let search = Neighbourhoods::build(cloud.positions(), 32).unwrap();
    // The cup as a solid too, so that a pad inside it counts as sinking in.
    let upright = auto_pose::find_upright(&cloud, None).unwrap();
    let object = Object {
        solid: Some(UprightSolid::around(&cloud, &upright)),
        ..Object::geometric(&cloud, &search)
    };
    let model = right_hand();
    let params = ContactParams::default();
    for n in 2..=5 {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join(format!("../assets/recordings/hand_cup_{n}_fingers.csv"));
        let recording = Recording::load(&path).unwrap();
        assert_eq!(recording.metadata.cloud, "hand-cup.ply");
        let found = contacts::find_contacts(&model, &recording, &object, &params).unwrap();
        for finger in &tactile_core::hand::FINGERS[..n] {
            let c = found
                .iter()
                .find(|c| c.finger == Some(*finger))
                .unwrap_or_else(|| panic!("{n} fingers: {finger:?} touches"));
            assert!(
                c.distance_m <= params.tolerance_m,
                "{n}: {finger:?} {}",
                c.distance_m
            );
        }
        assert!(
            found
                .iter()
                .all(|c| c.max_penetration_m <= params.tolerance_m)
        );
    }
}

/// Distance from `p` to the hand-sized cup as generated (wall 40 mm, lid 42 mm round, 0.1 m
/// tall), negative inside.
fn cup_distance_m(p: [f64; 3]) -> f64 {
    let scene = tactile_core::demo::hand_cup::HandCupScene::default();
    let rho = p[0].hypot(p[2]);
    let top = scene.wall_height_m + scene.lid_height_m;
    let part = |radius: f64, lo: f64, hi: f64| {
        let r = rho - radius;
        let v = (lo - p[1]).max(p[1] - hi);
        if r > 0.0 && v > 0.0 {
            r.hypot(v)
        } else {
            r.max(v)
        }
    };
    part(scene.cup_radius_m, 0.0, scene.wall_height_m).min(part(
        scene.lid_radius_m,
        scene.wall_height_m,
        top,
    ))
}

#[test]
fn seen_from_one_side_the_cup_is_grasped_from_outside_its_unseen_back() {
    // One camera sees the front of the cup only: the fitted solid stands for its back.
    let scene = tactile_core::demo::hand_cup::HandCupScene {
        views: 1,
        ..Default::default()
    };
    let cloud = scene.generate();
    let search = Neighbourhoods::build(cloud.positions(), 32).unwrap();
    let normals = compute_features(
        &cloud,
        &FeatureParams {
            radius_m: 0.004,
            ..FeatureParams::default()
        },
        Control::default(),
    )
    .unwrap();
    let object = Object {
        features: Some(&normals),
        ..Object::geometric(&cloud, &search)
    };
    let model = right_hand();
    let params = ContactParams::default();
    let fingers = [Finger::Thumb, Finger::Index, Finger::Middle];
    let grasp =
        auto_pose::auto_grasp_pose(&model, &object, metadata(3), &fingers, None, 0.12, &params)
            .unwrap();
    assert!(
        (grasp.solid.radius_m - 0.039).abs() < 0.002,
        "{:?}",
        grasp.solid
    );
    assert!(grasp.phalanx_overlap_m <= params.tolerance_m);
    // Every pad, at every sample and between samples, stays out of the real cup.
    let map = ActuatorMap::for_model(&model).unwrap();
    let pads = contacts::pads(&model);
    let samples = &grasp.recording.samples;
    for pair in samples.windows(2) {
        for k in 0..=10 {
            let f = f64::from(k) / 10.0;
            let acts: [f64; 8] = std::array::from_fn(|i| {
                pair[0].actuators[i] + (pair[1].actuators[i] - pair[0].actuators[i]) * f
            });
            let wrist = grasp
                .recording
                .wrist_of(&pair[0])
                .lerp(&grasp.recording.wrist_of(&pair[1]), f)
                .pose();
            let values = map.joint_values(&model, &acts, ActuatorUnits::Rad).unwrap();
            let poses = forward(&model, &values);
            for pad in &pads {
                let c = wrist.transform_point(poses[pad.link].transform_point(pad.centre_link));
                let gap = cup_distance_m(c) - pad.radius_m;
                assert!(
                    gap >= -params.tolerance_m,
                    "{:?} {gap} m from the cup at {:.3} s",
                    pad.finger,
                    pair[0].time_s
                );
            }
        }
    }
    // Each requested finger touches seen points of the cup's surface.
    let found = contacts::find_contacts(&model, &grasp.recording, &object, &params).unwrap();
    for finger in fingers {
        let c = found
            .iter()
            .find(|c| c.finger == Some(finger))
            .unwrap_or_else(|| panic!("{finger:?} touches: {:?}", grasp.fingers));
        let p = c.point_cloud;
        assert!(cup_distance_m(p).abs() < 0.003, "{finger:?} at {p:?}");
    }
    let opposition = grasp.opposition.unwrap();
    assert!(opposition < -0.8, "thumb against the others: {opposition}");
}
