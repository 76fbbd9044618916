#![allow(clippy::unwrap_used, clippy::expect_used)]
//! End-to-end tests of the `tactile` binary: outputs, JSON, exit codes and error lines.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn tactile(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tactile"))
        .args(args)
        .output()
        .expect("run tactile")
}

fn ok(args: &[&str]) -> String {
    let out = tactile(args);
    assert!(
        out.status.success(),
        "tactile {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// Runs a command that must fail with status 2 and one stderr line; returns that line.
fn fails(args: &[&str]) -> String {
    let out = tactile(args);
    assert_eq!(
        out.status.code(),
        Some(2),
        "tactile {args:?}: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "one line expected: {err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    err
}

fn shared(rel: &str) -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/data")
        .join(rel);
    if p.exists() {
        Some(p)
    } else {
        println!("skipping: {} not found", p.display());
        None
    }
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn demo_extract_json_and_labelled_ply() {
    let dir = tempfile::tempdir().unwrap();
    let demo = dir.path().join("demo.ply");
    ok(&["demo", "--out", s(&demo)]);
    let info: serde_json::Value = serde_json::from_str(&ok(&["info", s(&demo), "--json"])).unwrap();
    let n = info["points"].as_u64().unwrap();
    assert!(n > 20_000);
    assert_eq!(info["grey_source"], "grey");

    let out = dir.path().join("labelled.ply");
    let json: serde_json::Value =
        serde_json::from_str(&ok(&["extract", s(&demo), "--out", s(&out), "--json"])).unwrap();
    assert_eq!(json["points"].as_u64(), Some(n));
    assert!(json["texture_points"].as_u64().unwrap() > 1000);
    for key in [
        "degenerate_points",
        "nonfinite_dropped",
        "radius_m",
        "normal_threshold",
        "variance_threshold",
        "leaf_size",
        "up",
    ] {
        assert!(!json[key].is_null(), "missing {key}: {json}");
    }
    for key in ["load", "tree", "features", "classify"] {
        assert!(json["seconds"][key].as_f64().unwrap() >= 0.0);
    }
    assert_eq!(json["radius_m"], 0.05);
    assert_eq!(json["leaf_size"], 32);

    // The PLY has the documented properties, in order, and the input's points in input order.
    let bytes = std::fs::read(&out).unwrap();
    let text = String::from_utf8_lossy(&bytes[..600]);
    let header: Vec<&str> = text
        .split("end_header")
        .next()
        .unwrap()
        .lines()
        .filter(|l| l.starts_with("property"))
        .collect();
    assert_eq!(
        header,
        [
            "property float x",
            "property float y",
            "property float z",
            "property uchar red",
            "property uchar green",
            "property uchar blue",
            "property float nx",
            "property float ny",
            "property float nz",
            "property float abs_ny",
            "property float variance",
            "property uint neighbors",
            "property uchar degenerate",
            "property uchar texture",
        ]
    );
    assert!(text.contains("format binary_little_endian 1.0"));
    let input = tactile_core::io::load(&demo).unwrap();
    let labelled = tactile_core::io::load(&out).unwrap();
    assert_eq!(labelled.positions(), input.positions());
    let texture = labelled
        .scalar("texture")
        .unwrap()
        .values
        .iter()
        .filter(|&&t| t == 1.0)
        .count();
    assert_eq!(texture as u64, json["texture_points"].as_u64().unwrap());
}

#[test]
fn shared_cup_matches_the_paper_count() {
    let Some(cup) = shared("seed-clouds/cup_1.pcd") else {
        return;
    };
    let json: serde_json::Value =
        serde_json::from_str(&ok(&["extract", s(&cup), "--json"])).unwrap();
    assert_eq!(json["points"], 11585);
    assert_eq!(json["texture_points"], 2485);
    assert_eq!(json["degenerate_points"], 0);
}

#[test]
fn truncated_file_names_file_and_counts() {
    let Some(cup) = shared("seed-clouds/cup_1.pcd") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let bytes = std::fs::read(cup).unwrap();
    let cut = dir.path().join("cut.pcd");
    std::fs::write(&cut, &bytes[..bytes.len() - 16 * 2585]).unwrap();
    let err = fails(&["extract", s(&cut)]);
    assert!(err.contains(s(&cut)), "{err}");
    assert!(
        err.contains("truncated: header says 11585 points, data holds 9000"),
        "{err}"
    );
}

#[test]
fn bad_parameters_and_files_exit_2_with_a_reason() {
    let dir = tempfile::tempdir().unwrap();
    let demo = dir.path().join("demo.pcd");
    ok(&["demo", "--out", s(&demo)]);
    assert!(
        fails(&["extract", s(&demo), "--leaf-size", "10"])
            .contains("allowed: 8, 16, 32, 64, 128, 256")
    );
    assert!(fails(&["extract", s(&demo), "--radius", "-1"]).contains("radius_m"));
    assert!(
        fails(&["extract", s(&demo), "--normal-threshold", "1.5"]).contains("normal threshold")
    );
    let missing = dir.path().join("nope.pcd");
    assert!(fails(&["info", s(&missing)]).contains(s(&missing)));
    let junk = dir.path().join("junk.xyz");
    std::fs::write(&junk, "1 2 3\n").unwrap();
    assert!(fails(&["info", s(&junk)]).contains("unrecognised file type"));
    let empty = dir.path().join("empty.ply");
    std::fs::write(&empty, "").unwrap();
    assert!(fails(&["info", s(&empty)]).contains("empty file"));
    // Usage errors are status 2 too (clap).
    assert_eq!(tactile(&["extract"]).status.code(), Some(2));
}

#[test]
fn cloud_without_colour_needs_variance_threshold_zero() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("plain.pcd");
    let mut text =
        String::from("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 100\nHEIGHT 1\nDATA ascii\n");
    for k in 0..100 {
        text.push_str(&format!(
            "{} 0 {}\n",
            (k % 10) as f32 * 0.01,
            (k / 10) as f32 * 0.01
        ));
    }
    std::fs::write(&p, text).unwrap();
    let err = fails(&["extract", s(&p)]);
    assert!(
        err.contains("no colour or intensity") && err.contains(s(&p)),
        "{err}"
    );
    let json: serde_json::Value = serde_json::from_str(&ok(&[
        "extract",
        s(&p),
        "--variance-threshold",
        "0",
        "--json",
    ]))
    .unwrap();
    assert_eq!(json["texture_points"], 100);
}

#[test]
fn crop_translate_and_remove_background_of_the_raw_scene() {
    let Some(raw) = shared("seed-clouds/cup0226_raw.pcd") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("object.ply");
    let text = ok(&[
        "crop",
        s(&raw),
        "--translate-to-origin",
        "--remove-planes",
        "2",
        "--remove-outliers",
        "20,2",
        "--out",
        s(&out),
    ]);
    assert!(text.contains("plane removal: removed"), "{text}");
    let object = tactile_core::io::load(&out).unwrap();
    assert!(object.len() < 155_784 / 2, "{} points left", object.len());
    assert!(object.len() > 1000);
    let b = object.bounds().unwrap();
    assert!(b.min.iter().all(|&m| m >= 0.0));

    let boxed = dir.path().join("boxed.pcd");
    ok(&[
        "crop",
        s(&raw),
        "--translate-to-origin",
        "--min",
        "0,0,0",
        "--max",
        "1,1,inf",
        "--out",
        s(&boxed),
    ]);
    let c = tactile_core::io::load(&boxed).unwrap();
    let b = c.bounds().unwrap();
    assert!(b.max[0] <= 1.0 && b.max[1] <= 1.0 && b.min[0] >= 0.0);
    assert!(
        fails(&[
            "crop",
            s(&raw),
            "--min",
            "1,1,1",
            "--max",
            "0,0,0",
            "--out",
            s(&boxed)
        ])
        .contains("min <= max")
    );
}

#[test]
fn empty_cloud_and_millimetre_units_are_reported() {
    let dir = tempfile::tempdir().unwrap();
    let empty = dir.path().join("zero.pcd");
    std::fs::write(
        &empty,
        "FIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F F\nWIDTH 0\nPOINTS 0\nDATA binary\n",
    )
    .unwrap();
    assert!(ok(&["info", s(&empty)]).contains("points:    0"));
    let err = fails(&["extract", s(&empty)]);
    assert!(
        err.contains(s(&empty)) && err.contains("no points"),
        "{err}"
    );

    let mm = dir.path().join("mm.pcd");
    let mut text =
        String::from("FIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nWIDTH 100\nDATA ascii\n");
    for k in 0..100 {
        text.push_str(&format!(
            "{} 0 {} {}\n",
            (k % 10) * 30,
            (k / 10) * 30,
            k % 7
        ));
    }
    std::fs::write(&mm, text).unwrap();
    let out = tactile(&["extract", s(&mm), "--json"]);
    assert!(out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("expects metres"), "{err}");
}

#[test]
fn fk_prints_links_and_fingertips_in_the_wrist_frame() {
    let urdf = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/rh8d/rh8d_right.urdf");
    let zero: serde_json::Value =
        serde_json::from_str(&ok(&["fk", "--urdf", s(&urdf), "--json"])).unwrap();
    assert_eq!(zero["base_link"], "base_link");
    assert_eq!(
        zero["links"]["r_palm_axis"]["xyz"],
        serde_json::json!([0.0, 0.0, 0.184])
    );
    let quat = zero["links"]["base_link"]["quat_xyzw"].as_array().unwrap();
    assert_eq!(quat.len(), 4);
    for finger in ["thumb", "index", "middle", "ring", "little"] {
        assert_eq!(
            zero["fingertips"][finger].as_array().unwrap().len(),
            3,
            "{finger}"
        );
    }
    // Flexing the index by its actuator (ticks) moves only the index tip.
    let at = |ticks: &str| -> serde_json::Value {
        let actuators = format!("2048,2048,2048,0,0,{ticks},0,0");
        serde_json::from_str(&ok(&[
            "fk",
            "--urdf",
            s(&urdf),
            "--actuators",
            &actuators,
            "--units",
            "ticks",
            "--json",
        ]))
        .unwrap()
    };
    let (open, flexed) = (at("0"), at("4095"));
    let moved = |f: &str| flexed["fingertips"][f] != open["fingertips"][f];
    assert!(moved("index") && !moved("middle"));
    let by_joint: serde_json::Value = serde_json::from_str(&ok(&[
        "fk",
        "--urdf",
        s(&urdf),
        "--joint",
        "r_index_proximal_joint=1.0",
        "--json",
    ]))
    .unwrap();
    assert_ne!(by_joint["fingertips"]["index"], zero["fingertips"]["index"]);

    let err = fails(&[
        "fk",
        "--urdf",
        s(&urdf),
        "--joint",
        "r_index_medial_joint=0.3",
    ]);
    assert!(
        err.contains("rh8d_right") && err.contains("mimics"),
        "{err}"
    );
    let err = fails(&[
        "fk",
        "--urdf",
        s(&urdf),
        "--actuators",
        "0,0,0,0,0,9000,0,0",
        "--units",
        "ticks",
    ]);
    assert!(
        err.contains("index_flexion") && err.contains("outside 0..4095"),
        "{err}"
    );
    let err = fails(&["fk", "--urdf", "/nonexistent/hand.urdf"]);
    assert!(err.contains("/nonexistent/hand.urdf"), "{err}");
}

#[test]
fn contacts_of_the_sample_grasps_on_the_demo_scene() {
    let dir = tempfile::tempdir().unwrap();
    let demo = dir.path().join("demo.ply");
    ok(&["demo", "--out", s(&demo)]);
    let assets = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/recordings");
    let tactile_dir = dir.path().join("tactile");
    let out: serde_json::Value = serde_json::from_str(&ok(&[
        "contacts",
        "--cloud",
        s(&demo),
        "--recording",
        s(&assets.join("demo_3_fingers.csv")),
        "--json",
        "--tactile-dir",
        s(&tactile_dir),
    ]))
    .unwrap();
    let contacts = out["contacts"].as_array().unwrap();
    let fingers: Vec<&str> = contacts
        .iter()
        .map(|c| c["finger"].as_str().unwrap())
        .collect();
    assert!(
        fingers.contains(&"index") && fingers.contains(&"middle"),
        "{fingers:?}"
    );
    for c in contacts {
        assert!(c["distance_m"].as_f64().unwrap() <= 0.001);
        // The fingertips land on the lid (y ≈ 0.45) of the demo cup.
        let y = c["point_cloud"][1].as_f64().unwrap();
        assert!((0.44..0.47).contains(&y), "{c}");
        let f = c["finger"].as_str().unwrap();
        assert!(
            tactile_dir.join(format!("{f}.png")).is_file()
                && tactile_dir.join(format!("{f}.json")).is_file()
        );
    }
    assert!(
        out["localization"].is_null(),
        "the sample grasps carry no measurements"
    );

    // Auto-grasp writes a recording that `contacts` then reads.
    let rec = dir.path().join("g.json");
    ok(&[
        "grasp",
        "--cloud",
        s(&demo),
        "--wrist=-0.235,0.49,0,0,0.7071067811865476,0,0.7071067811865476",
        "--fingers",
        "thumb,index",
        "--out",
        s(&rec),
    ]);
    let again: serde_json::Value = serde_json::from_str(&ok(&[
        "contacts",
        "--cloud",
        s(&demo),
        "--recording",
        s(&rec),
        "--json",
    ]))
    .unwrap();
    assert!(!again["contacts"].as_array().unwrap().is_empty());

    // An out-of-range value is refused with its place, or clamped on request.
    let bad = dir.path().join("bad.csv");
    let text = std::fs::read_to_string(assets.join("demo_2_fingers.csv"))
        .unwrap()
        .replacen("\n0,0,0,0,0,-0.05,", "\n0,0,0,0,0,-0.5,", 1);
    std::fs::write(&bad, text).unwrap();
    let err = fails(&["contacts", "--cloud", s(&demo), "--recording", s(&bad)]);
    assert!(
        err.contains("bad.csv") && err.contains("sample 1") && err.contains("thumb_flexion"),
        "{err}"
    );
    let out = tactile(&[
        "contacts",
        "--cloud",
        s(&demo),
        "--recording",
        s(&bad),
        "--clamp",
        "--json",
    ]);
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("clamped to -0.05"));
}
