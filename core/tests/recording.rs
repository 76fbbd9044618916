//! Grasp recordings: CSV and JSON round trips, sidecar metadata, and every validation error.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;

use tactile_core::hand::recording::{HandSide, OutOfRange, Recording};
use tactile_core::hand::{ActuatorUnits, Finger, RobotModel, SearchPath};

const HEADER: &str = "# tactile-recording: 1\n# units: rad\n# hand: right\n# cloud: demo scene\n# fingers: 3\n# T_cloud_wrist: 0.1 0.5 -0.2 0 0 0.7071067811865476 0.7071067811865476\n";
const COLUMNS: &str = "time_s,wrist_rotation,wrist_adduction,wrist_flexion,thumb_adduction,thumb_flexion,index_flexion,middle_flexion,ring_little_flexion";

fn csv(rows: &str) -> String {
    format!("{HEADER}{COLUMNS}\n{rows}")
}

fn parse(text: &str) -> Result<Recording, String> {
    Recording::parse_csv(text, "grasp.csv", None).map_err(|e| e.to_string())
}

fn model() -> RobotModel {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/rh8d/rh8d_right.urdf");
    RobotModel::load(&path, &SearchPath::default()).unwrap()
}

#[test]
fn csv_and_json_round_trip_with_measured_fingertips() {
    let text = format!(
        "{HEADER}{COLUMNS},thumb_x,thumb_y,thumb_z\n0,0,0,0,0,0,0,0,0,0.08,-0.05,0.23\n0.5,0,0,0,0.2,0.3,0.8,0.8,0.8,0.07,-0.04,0.24\n"
    );
    let r = parse(&text).unwrap();
    assert_eq!(r.metadata.hand, HandSide::Right);
    assert_eq!(r.metadata.fingers, 3);
    assert_eq!(r.metadata.cloud, "demo scene");
    assert_eq!(r.samples.len(), 2);
    assert_eq!(r.samples[1].measured[&Finger::Thumb], [0.07, -0.04, 0.24]);
    assert_eq!(parse(&r.to_csv()).unwrap(), r);
    let dir = tempfile::tempdir().unwrap();
    for name in ["g.csv", "g.json"] {
        let path = dir.path().join(name);
        r.save(&path).unwrap();
        assert_eq!(Recording::load(&path).unwrap(), r, "{name}");
    }
    // Interpolation between samples.
    let mid = r.actuators_at(0.25);
    assert!((mid[5] - 0.4).abs() < 1e-12);
    assert_eq!(r.actuators_at(9.0), r.samples[1].actuators);
}

#[test]
fn bus_ids_name_columns_and_a_json_sidecar_holds_the_metadata() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ids.csv");
    std::fs::write(
        &path,
        "time_s,31,32,33,34,35,36,37,38\n0,0,0,0,0,0,0,0,0\n1,0,0,0,0,0,45,45,45\n",
    )
    .unwrap();
    std::fs::write(
        dir.path().join("ids.json"),
        r#"{"version":1,"units":"deg","hand":"left","cloud":"cup_1.pcd","fingers":4,"T_cloud_wrist":{"xyz":[0,0,0],"quat_xyzw":[0,0,0,1]}}"#,
    )
    .unwrap();
    let r = Recording::load(&path).unwrap();
    assert_eq!(r.metadata.units, ActuatorUnits::Deg);
    assert_eq!(r.metadata.hand, HandSide::Left);
    assert_eq!(r.samples[1].actuators[5], 45.0);
}

#[test]
fn every_validation_error_names_the_place() {
    let z = "0,0,0,0,0,0,0,0";
    let cases = [
        (
            csv(&format!("0,{z}\n0,{z}\n")),
            "sample 2: time 0 s does not increase",
        ),
        (csv(&format!("1,{z}\n0.5,{z}\n")), "does not increase"),
        (
            format!("{HEADER}{COLUMNS},pinky_x\n0,{z},1\n"),
            "mixes the RH8D's actuator columns with columns that are not actuators (pinky_x)",
        ),
        (
            csv(&format!("0,{z}\n1,0,0,,0,0,0,0,0\n")),
            "line 9, column 4: missing value",
        ),
        (
            csv(&format!("0,{z}\n1,0,0,nan,0,0,0,0,0\n")),
            "line 9, column 4: NaN is not a finite number",
        ),
        (
            csv(&format!("0,{z}\n1,0,0,abc,0,0,0,0,0\n")),
            "line 9, column 4: 'abc' is not a number",
        ),
        (csv("0,0,0\n"), "line 8: 3 values, the header has 9 columns"),
        (
            format!("{HEADER}time_s,31,32\n0,0,0\n"),
            "no column for actuator wrist_flexion (bus 33)",
        ),
        (
            format!("{HEADER}{COLUMNS},index_x,index_y\n0,{z},0,0\n"),
            "needs all of index_x, index_y, index_z",
        ),
        (format!("{HEADER}{COLUMNS},31\n0,{z},0\n"), "appears twice"),
        (csv(""), "no samples"),
        (
            format!("{COLUMNS}\n0,{z}\n"),
            "'tactile-recording' is missing",
        ),
        (
            HEADER.replace("units: rad", "units: furlongs") + COLUMNS,
            "unknown units 'furlongs'",
        ),
        (
            HEADER.replace("fingers: 3", "fingers: 7") + COLUMNS,
            "'fingers' must be 2, 3, 4 or 5",
        ),
        (
            HEADER.replace("tactile-recording: 1", "tactile-recording: 9") + COLUMNS,
            "version 9 is newer",
        ),
        (
            HEADER.replace("0.7071067811865476 0.7071067811865476", "1 1") + COLUMNS,
            "norm 1.4142",
        ),
    ];
    for (text, expected) in cases {
        let err = parse(&text).expect_err(expected);
        assert!(
            err.starts_with("grasp.csv: ") && err.contains(expected),
            "{err}\n(expected '{expected}')"
        );
    }
}

#[test]
fn out_of_range_values_are_errors_or_clamped_with_a_warning() {
    let model = model();
    let text = csv("0,0,0,0,0,0,0,0,0\n1,0,0,0,0,0,2.5,0,0\n");
    let mut r = parse(&text).unwrap();
    let err = r
        .clone()
        .check_limits(&model, OutOfRange::Error, "grasp.csv")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("sample 2 (t = 1 s)") && err.contains("index_flexion"),
        "{err}"
    );
    let warnings = r
        .check_limits(&model, OutOfRange::Clamp, "grasp.csv")
        .unwrap();
    assert_eq!(warnings.len(), 1);
    assert!(warnings[0].contains("clamped to 1.57"), "{}", warnings[0]);
    assert_eq!(r.samples[1].actuators[5], 1.57);
}

/// A gripper: one driven finger (revolute, ±1 rad), one mimicking it, one prismatic slide.
fn gripper() -> RobotModel {
    let urdf = r#"<robot name="gripper"><link name="base"/><link name="left"/><link name="right"/>
        <link name="slide"/>
        <joint name="finger_joint" type="revolute"><parent link="base"/><child link="left"/>
          <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
        <joint name="right_joint" type="revolute"><parent link="base"/><child link="right"/>
          <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>
          <mimic joint="finger_joint" multiplier="-1"/></joint>
        <joint name="slide_joint" type="prismatic"><parent link="base"/><child link="slide"/>
          <axis xyz="1 0 0"/><limit lower="0" upper="0.05" effort="1" velocity="1"/></joint>
        </robot>"#;
    RobotModel::parse(urdf, "gripper.urdf", None, &SearchPath::default()).unwrap()
}

#[test]
fn a_robot_is_recorded_by_joint_name_and_checked_against_its_model() {
    let text = "# tactile-recording: 1\n# units: deg\n# cloud: bench\n\
                time_s,finger_joint,slide_joint\n0,0,0\n1,45,0.04\n";
    let mut r = parse(text).unwrap();
    assert!(r.is_joint_recording());
    assert_eq!(r.metadata.joints, ["finger_joint", "slide_joint"]);
    assert_eq!(r.metadata.hand, HandSide::Right, "hand is optional here");
    assert_eq!(r.samples[1].joints, [45.0, 0.04]);
    assert_eq!(r.channels_at(0.5), [22.5, 0.02]);
    let model = gripper();
    assert!(
        r.check_limits(&model, OutOfRange::Error, "g.csv")
            .unwrap()
            .is_empty()
    );
    // Degrees turn revolute joints into radians; the prismatic joint stays in metres.
    let drive = tactile_core::hand::Drive::for_recording(&model, &r).unwrap();
    let v = drive
        .joint_values(&model, &r.samples[1].joints, r.metadata.units)
        .unwrap();
    assert!((v.get(model.joint_index("finger_joint").unwrap()) - 45f64.to_radians()).abs() < 1e-15);
    assert_eq!(v.get(model.joint_index("slide_joint").unwrap()), 0.04);
    // The CSV form round-trips, JSON too.
    assert_eq!(parse(&r.to_csv()).unwrap(), r);
    let json = serde_json::to_string(&r).unwrap();
    assert_eq!(serde_json::from_str::<Recording>(&json).unwrap(), r);

    // 70° is past the finger's 1 rad: an error naming the joint, or a clamp with a warning.
    let past = parse(&text.replace("1,45,", "1,70,")).unwrap();
    let err = past
        .clone()
        .check_limits(&model, OutOfRange::Error, "g.csv")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("sample 2") && err.contains("finger_joint"),
        "{err}"
    );
    let mut clamped = past;
    let w = clamped
        .check_limits(&model, OutOfRange::Clamp, "g.csv")
        .unwrap();
    assert_eq!(w.len(), 1, "{w:?}");
    assert!((clamped.samples[1].joints[0] - 1f64.to_degrees()).abs() < 1e-9);
}

#[test]
fn joint_recordings_name_what_does_not_fit() {
    let model = gripper();
    let check = |columns: &str, units: &str| -> String {
        let text =
            format!("# tactile-recording: 1\n# units: {units}\ntime_s,{columns}\n0,0\n1,0.1\n");
        match parse(&text) {
            Err(e) => e,
            Ok(mut r) => r
                .check_limits(&model, OutOfRange::Error, "g.csv")
                .unwrap_err()
                .to_string(),
        }
    };
    assert!(check("elbow", "rad").contains("no joint 'elbow'"));
    assert!(check("right_joint", "rad").contains("mimics 'finger_joint'"));
    assert!(check("finger_joint", "ticks").contains("ticks belong to the RH8D"));
    // An RH8D recording still needs every actuator and says which is missing.
    let r = parse(&format!("{HEADER}time_s,31\n0,0\n")).unwrap_err();
    assert!(r.contains("no column for actuator wrist_adduction"), "{r}");
}

#[test]
fn a_moving_wrist_is_recorded_per_sample_and_interpolated() {
    const WRIST: &str = "wrist_pose_x,wrist_pose_y,wrist_pose_z,wrist_pose_qx,wrist_pose_qy,wrist_pose_qz,wrist_pose_qw";
    // A quarter turn about y between the samples, and 0.2 m along x.
    let h = std::f64::consts::FRAC_1_SQRT_2;
    let text = format!(
        "{HEADER}{COLUMNS},{WRIST}\n0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,1\n1,0,0,0,0,0,0,0,0,0.2,0,0,0,{h},0,{h}\n"
    );
    let r = parse(&text).unwrap();
    assert!(r.has_moving_wrist());
    assert_eq!(r.samples[1].wrist.unwrap().xyz, [0.2, 0.0, 0.0]);
    assert_eq!(parse(&r.to_csv()).unwrap(), r);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("moving.json");
    r.save(&path).unwrap();
    assert_eq!(Recording::load(&path).unwrap(), r);
    // Halfway: half the way along x, an eighth of a turn about y (spherical interpolation).
    let mid = r.wrist_at(0.5);
    assert!((mid.xyz[0] - 0.1).abs() < 1e-12);
    let eighth = std::f64::consts::FRAC_PI_8;
    let want = [0.0, eighth.sin(), 0.0, eighth.cos()];
    for k in 0..4 {
        assert!((mid.quat_xyzw[k] - want[k]).abs() < 1e-12, "{mid:?}");
    }
    assert_eq!(r.wrist_at(-1.0).xyz, [0.0; 3]);
    assert_eq!(r.wrist_at(5.0).xyz, [0.2, 0.0, 0.0]);
    // Without the columns the wrist is the metadata's at every time.
    let still = parse(&csv("0,0,0,0,0,0,0,0,0\n1,0,0,0,0,0,0,0,0\n")).unwrap();
    assert!(!still.has_moving_wrist());
    assert_eq!(still.wrist_at(0.5), still.metadata.t_cloud_wrist);
    assert!(!still.to_csv().contains("wrist_pose_x"));

    // Some of the seven columns, or a quaternion that is not a unit one, are refused by name.
    let partial = format!("{HEADER}{COLUMNS},wrist_pose_x,wrist_pose_y\n0,0,0,0,0,0,0,0,0,0,0\n");
    let e = parse(&partial).unwrap_err();
    assert!(
        e.contains("all seven columns") && e.contains("wrist_pose_qw"),
        "{e}"
    );
    let skewed = format!("{HEADER}{COLUMNS},{WRIST}\n0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,2\n");
    let e = parse(&skewed).unwrap_err();
    assert!(e.contains("line 8") && e.contains("norm 2.0000"), "{e}");
    // In JSON every sample has a wrist pose or none does.
    let mut mixed = r.clone();
    mixed.samples[1].wrist = None;
    let e = mixed.check("mixed.json").unwrap_err().to_string();
    assert!(
        e.contains("sample 2") && e.contains("some samples and not others"),
        "{e}"
    );
}
