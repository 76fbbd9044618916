#![allow(clippy::unwrap_used, clippy::expect_used)]
//! End-to-end tests of the `tactile` binary: outputs, JSON, exit codes and error lines.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod common;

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
    assert_eq!(json["runs"], 1);

    // Repeated for a benchmark: the same results, and the run count reported.
    let again: serde_json::Value =
        serde_json::from_str(&ok(&["extract", s(&demo), "--repeat", "3", "--json"])).unwrap();
    assert_eq!(again["runs"], 3);
    for key in [
        "points",
        "texture_points",
        "degenerate_points",
        "mean_neighbors",
    ] {
        assert_eq!(again[key], json[key], "{key}");
    }
    for key in ["tree", "features"] {
        assert!(again["seconds"][key].as_f64().unwrap() > 0.0, "{key}");
    }
    // The fastest run's stages, and the mean and median of all three, which no run beats.
    let fastest =
        again["seconds"]["tree"].as_f64().unwrap() + again["seconds"]["features"].as_f64().unwrap();
    for key in ["extraction_mean_s", "extraction_median_s"] {
        let v = again[key].as_f64().unwrap();
        assert!(
            v >= fastest * (1.0 - 1e-12),
            "{key} {v} below the fastest {fastest}"
        );
    }
    let once = json["extraction_mean_s"].as_f64().unwrap();
    let once_stages =
        json["seconds"]["tree"].as_f64().unwrap() + json["seconds"]["features"].as_f64().unwrap();
    assert!((once - once_stages).abs() <= 1e-12, "{once} {once_stages}");
    assert_eq!(json["extraction_median_s"], json["extraction_mean_s"]);
    let text = ok(&["extract", s(&demo), "--repeat", "2"]);
    assert!(
        text.contains("(the fastest of 2 runs; tree and features mean "),
        "{text}"
    );
    let err = fails(&["extract", s(&demo), "--repeat", "0"]);
    assert!(err.contains("--repeat must be at least 1"), "{err}");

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
    assert!(
        err.contains("looks like millimetres") && err.contains("--units mm"),
        "{err}"
    );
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

#[test]
fn localization_pools_recordings_by_finger_count() {
    let dir = tempfile::tempdir().unwrap();
    // The fingertips at a grasp pose, from `tactile fk`, then "measured" with known offsets.
    let acts = "0,0,0,0.3,0.4,0.8,0.9,1.0";
    let fk: serde_json::Value = serde_json::from_str(&ok(&[
        "fk",
        "--urdf",
        s(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/rh8d/rh8d_right.urdf")),
        "--actuators",
        acts,
        "--units",
        "rad",
        "--json",
    ]))
    .unwrap();
    let tip = |f: &str| -> Vec<f64> {
        fk["fingertips"][f]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect()
    };
    let write = |name: &str, fingers: u8, offsets: &[(&str, f64)]| {
        let mut header = "time_s,wrist_rotation,wrist_adduction,wrist_flexion,thumb_adduction,thumb_flexion,index_flexion,middle_flexion,ring_little_flexion".to_owned();
        let mut measured = String::new();
        for (f, dx) in offsets {
            header += &format!(",{f}_x,{f}_y,{f}_z");
            let t = tip(f);
            measured += &format!(",{},{},{}", t[0] + dx, t[1], t[2]);
        }
        // Measured at the grasp (the last row); the first row repeats them.
        let text = format!(
            "# tactile-recording: 1\n# units: rad\n# hand: right\n# fingers: {fingers}\n{header}\n0,0,0,0,0,0,0,0,0{measured}\n1,{acts}{measured}\n"
        );
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let a = write("a.csv", 2, &[("thumb", 0.001), ("index", 0.003)]);
    let b = write(
        "b.csv",
        3,
        &[("thumb", 0.002), ("index", 0.0), ("middle", 0.004)],
    );
    let c = write("c.csv", 2, &[("thumb", 0.002), ("index", 0.002)]);
    let none =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/recordings/demo_2_fingers.csv");
    let out: serde_json::Value = serde_json::from_str(&ok(&[
        "localization",
        "--recording",
        s(&a),
        s(&b),
        s(&c),
        s(&none),
        "--json",
    ]))
    .unwrap();
    assert_eq!(out["without_measurements"].as_array().unwrap().len(), 1);
    let groups = out["by_finger_count"].as_array().unwrap();
    assert_eq!(groups.len(), 2);
    assert_eq!(groups[0]["finger_count"], 2);
    assert_eq!(groups[0]["recordings"], 2);
    assert_eq!(groups[0]["fingertips"], 4);
    let close = |v: &serde_json::Value, x: f64| (v.as_f64().unwrap() - x).abs() < 1e-9;
    assert!(close(&groups[0]["mean_m"], 0.002), "{}", groups[0]);
    let rmse2 = ((1.0 + 9.0 + 4.0 + 4.0) / 4.0f64).sqrt() * 1e-3;
    assert!(close(&groups[0]["rmse_m"], rmse2), "{}", groups[0]);
    assert!(close(&groups[1]["max_m"], 0.004), "{}", groups[1]);
    assert!(
        close(&groups[1]["per_finger_mean_m"]["index"], 0.0),
        "{}",
        groups[1]
    );
    assert!(groups[1]["per_finger_mean_m"]["ring"].is_null());
    // The table form, and a clear failure when nothing is measured.
    let table = ok(&["localization", "--recording", s(&a), s(&b)]);
    assert!(
        table.contains("by finger count") && table.lines().count() == 4,
        "{table}"
    );
    let e = fails(&["localization", "--recording", s(&none)]);
    assert!(e.contains("measured fingertip"), "{e}");
}

#[test]
fn batch_reports_failures_carries_on_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::create_dir(d.join("clouds")).unwrap();
    ok(&["demo", "--out", s(&d.join("clouds/scene_1.ply"))]);
    std::fs::copy(d.join("clouds/scene_1.ply"), d.join("clouds/scene_2.ply")).unwrap();
    std::fs::write(
        d.join("clouds/broken.pcd"),
        b"# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\n",
    )
    .unwrap();
    let out = ok(&["dataset", "init", s(d)]);
    assert!(out.contains("2 objects (3 clouds)"), "{out}");
    // The broken object fails with its file named; the other is processed; exit status 2.
    let run = tactile(&["batch", s(d), "--jobs", "2"]);
    assert_eq!(run.status.code(), Some(2));
    let stdout = String::from_utf8_lossy(&run.stdout);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        stdout.contains("scene") && stdout.contains("processed"),
        "{stdout}"
    );
    assert!(stdout.contains("FAILED"), "{stdout}");
    assert!(
        stderr.contains("object 'broken'") && stderr.contains("broken.pcd"),
        "{stderr}"
    );
    assert!(stderr.contains("1 of 2 objects failed"), "{stderr}");
    assert!(d.join("out/scene/1.ply").is_file() && d.join("out/scene/2.ply").is_file());
    // Fixed, run again: the good object is up to date, the other processed.
    std::fs::remove_file(d.join("clouds/broken.pcd")).unwrap();
    ok(&["demo", "--out", s(&d.join("clouds/broken.pcd"))]);
    let json: serde_json::Value = serde_json::from_str(&ok(&["batch", s(d), "--json"])).unwrap();
    let status: Vec<(&str, &str)> = json["objects"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| (o["id"].as_str().unwrap(), o["status"].as_str().unwrap()))
        .collect();
    assert_eq!(status, [("broken", "processed"), ("scene", "up-to-date")]);
    let texture = json["objects"][1]["summary"]["views"][0]["texture_points"]
        .as_u64()
        .unwrap();
    assert!(texture > 0);
    let csv = std::fs::read_to_string(d.join("out/objects.csv")).unwrap();
    assert_eq!(csv.lines().count(), 4, "{csv}");
    // Overrides and a recording with measured fingertips reach the outputs.
    std::fs::create_dir_all(d.join("annotations")).unwrap();
    let points = json["objects"][1]["summary"]["views"][0]["points"]
        .as_u64()
        .unwrap();
    std::fs::write(
        d.join("annotations/scene.json"),
        format!(
            r#"{{"schema_version": 1, "object": "scene", "views": {{"1": {{"points": {points}, "texture": [0, 1, 2], "excluded": [5, 6]}}}}}}"#
        ),
    )
    .unwrap();
    std::fs::write(
        d.join("grasp.csv"),
        "# tactile-recording: 1\n# units: rad\n# hand: right\n# fingers: 2\n\
         time_s,31,32,33,34,35,36,37,38,thumb_x,thumb_y,thumb_z,index_x,index_y,index_z\n\
         0,0,0,0,0,0,0,0,0,0.01,0,0.2,0,0,0.25\n",
    )
    .unwrap();
    let mut m = std::fs::read_to_string(d.join("dataset.toml")).unwrap();
    let at = m.find("id = \"scene\"").unwrap();
    let rest = m[at..].replacen(
        "material = \"\"",
        "material = \"glass\"\nrecordings = [\"grasp.csv\"]",
        1,
    );
    m = format!("{}{rest}", &m[..at]);
    std::fs::write(d.join("dataset.toml"), &m).unwrap();
    let json: serde_json::Value = serde_json::from_str(&ok(&["batch", s(d), "--json"])).unwrap();
    let scene = &json["objects"][1];
    assert_eq!(scene["status"], "processed", "{scene}");
    let view = &scene["summary"]["views"][0];
    assert_eq!(view["excluded_points"], 2, "{view}");
    assert_eq!(view["points"].as_u64().unwrap(), points - 2, "{view}");
    let by_count = std::fs::read_to_string(d.join("out/localization_by_finger_count.csv")).unwrap();
    assert!(
        by_count.lines().nth(1).unwrap().starts_with("2,1,2,"),
        "{by_count}"
    );
    let by_material = std::fs::read_to_string(d.join("out/localization_by_material.csv")).unwrap();
    assert!(
        by_material
            .lines()
            .nth(1)
            .unwrap()
            .starts_with("glass,1,2,"),
        "{by_material}"
    );
    let labelled = tactile_core::io::load(&d.join("out/scene/1.ply")).unwrap();
    assert_eq!(labelled.len() as u64, points - 2);

    // A manifest from a newer workbench is refused.
    let m = std::fs::read_to_string(d.join("dataset.toml")).unwrap();
    std::fs::write(
        d.join("dataset.toml"),
        m.replace("schema_version = 1", "schema_version = 9"),
    )
    .unwrap();
    let e = fails(&["batch", s(d)]);
    assert!(e.contains("dataset.toml") && e.contains("newer"), "{e}");
}

#[test]
fn import_rgbd_writes_a_world_frame_cloud() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (w, h) = (8u32, 6u32);
    let png = |path: &Path, colour: png::ColorType, depth: png::BitDepth, data: &[u8]| {
        let mut bytes = Vec::new();
        {
            let mut e = png::Encoder::new(&mut bytes, w, h);
            e.set_color(colour);
            e.set_depth(depth);
            e.write_header().unwrap().write_image_data(data).unwrap();
        }
        std::fs::write(path, bytes).unwrap();
    };
    // 500 mm everywhere but one pixel of zero depth.
    let mut depth: Vec<u8> = (0..w * h).flat_map(|_| 500u16.to_be_bytes()).collect();
    depth[0] = 0;
    depth[1] = 0;
    png(
        &d.join("d.png"),
        png::ColorType::Grayscale,
        png::BitDepth::Sixteen,
        &depth,
    );
    png(
        &d.join("c.png"),
        png::ColorType::Rgb,
        png::BitDepth::Eight,
        &vec![200; (w * h * 3) as usize],
    );
    std::fs::write(
        d.join("i.json"),
        r#"{"width": 8, "height": 6, "ppx": 4, "ppy": 3, "fx": 10, "fy": 10, "depth_scale": 0.001}"#,
    )
    .unwrap();
    let out = d.join("cloud.ply");
    let said = ok(&[
        "import-rgbd",
        "--depth",
        s(&d.join("d.png")),
        "--color",
        s(&d.join("c.png")),
        "--intrinsics",
        s(&d.join("i.json")),
        "--out",
        s(&out),
    ]);
    assert!(said.contains("wrote 47 points"), "{said}");
    let info: serde_json::Value = serde_json::from_str(&ok(&["info", s(&out), "--json"])).unwrap();
    assert_eq!(info["points"], 47, "{info}");
    // The paper's R = diag(1, −1, −1): the camera looks down the world's −z.
    let z = info["bounds"]["max"][2].as_f64().unwrap();
    assert!((z + 0.5).abs() < 1e-6, "{info}");
    let e = fails(&[
        "import-rgbd",
        "--depth",
        s(&d.join("d.png")),
        "--depth",
        s(&d.join("d.png")),
        "--color",
        s(&d.join("c.png")),
        "--intrinsics",
        s(&d.join("i.json")),
        "--out",
        s(&out),
    ]);
    assert!(e.contains("one colour image per depth image"), "{e}");
}

#[test]
fn a_writer_killed_in_the_middle_of_a_save_leaves_the_previous_file_intact() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A cloud big enough that writing it takes a while (≈ 60 MB of PLY).
    let n = 2_500_000usize;
    let positions: Vec<[f32; 3]> = (0..n)
        .map(|i| {
            let f = i as f32;
            [f.sin(), (f * 0.5).cos(), f * 1e-6]
        })
        .collect();
    let cloud = tactile_core::PointCloud::from_positions(positions, Default::default()).unwrap();
    let big = d.join("big.ply");
    tactile_core::io::save(&cloud, &big).unwrap();
    let target = d.join("target.ply");
    let mut killed_mid_write = 0;
    for _attempt in 0..5 {
        std::fs::write(&target, b"the previous version").unwrap();
        let mut child = Command::new(env!("CARGO_BIN_EXE_tactile"))
            .args([
                "crop",
                s(&big),
                "--translate-to-origin",
                "--out",
                s(&target),
            ])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        // Wait for the temporary file beside the target, then kill the writer at once.
        let started = std::time::Instant::now();
        let mut seen = false;
        while started.elapsed() < std::time::Duration::from_secs(60) {
            seen = std::fs::read_dir(d).unwrap().any(|e| {
                e.unwrap()
                    .file_name()
                    .to_string_lossy()
                    .starts_with(".target.ply.tmp-")
            });
            if seen || child.try_wait().unwrap().is_some() {
                break;
            }
            std::thread::sleep(std::time::Duration::from_micros(200));
        }
        let finished_first = child.try_wait().unwrap().is_some();
        child.kill().ok();
        child.wait().unwrap();
        let now = std::fs::read(&target).unwrap();
        if seen && !finished_first && now == b"the previous version" {
            killed_mid_write += 1;
        }
        // Whatever the timing, the target is either the previous file or a complete new one.
        if now != b"the previous version" {
            let reread = tactile_core::io::load(&target).unwrap();
            assert_eq!(reread.len(), n);
        }
    }
    assert!(
        killed_mid_write > 0,
        "the writer was never caught in the middle of a save"
    );
}

#[test]
fn a_missing_file_is_named_once_with_its_cause_once() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nowhere.pcd");
    let err = fails(&["extract", s(&missing)]);
    assert!(err.contains("nowhere.pcd"), "{err}");
    let cause = std::io::Error::from(std::io::ErrorKind::NotFound).to_string();
    let os_error = err.matches("os error 2").count();
    assert_eq!(
        os_error, 1,
        "the cause is repeated: {err} (expected one {cause:?})"
    );
}

#[test]
fn extract_reads_a_preset_and_writes_pcd_too() {
    let dir = tempfile::tempdir().unwrap();
    let demo = dir.path().join("demo.ply");
    ok(&["demo", "--out", s(&demo)]);
    let preset = dir.path().join("preset.toml");
    let p = tactile_core::dataset::Preset {
        radius_m: 0.03,
        normal_threshold: 0.25,
        variance_threshold: 0.001,
        leaf_size: 16,
        ..Default::default()
    };
    std::fs::write(&preset, p.to_toml().unwrap()).unwrap();
    let by_preset = dir.path().join("by_preset.ply");
    let by_flags = dir.path().join("by_flags.ply");
    ok(&[
        "extract",
        s(&demo),
        "--preset",
        s(&preset),
        "--out",
        s(&by_preset),
    ]);
    ok(&[
        "extract",
        s(&demo),
        "--radius",
        "0.03",
        "--normal-threshold",
        "0.25",
        "--variance-threshold",
        "0.001",
        "--leaf-size",
        "16",
        "--out",
        s(&by_flags),
    ]);
    assert_eq!(
        std::fs::read(&by_preset).unwrap(),
        std::fs::read(&by_flags).unwrap()
    );
    // A flag overrides the preset's value.
    let json: serde_json::Value = serde_json::from_str(&ok(&[
        "extract",
        s(&demo),
        "--preset",
        s(&preset),
        "--radius",
        "0.04",
        "--json",
    ]))
    .unwrap();
    assert_eq!(json["radius_m"], 0.04);
    assert_eq!(json["normal_threshold"], 0.25);

    // The same labels as PCD, field for field.
    let pcd = dir.path().join("labelled.pcd");
    ok(&[
        "extract",
        s(&demo),
        "--preset",
        s(&preset),
        "--out",
        s(&pcd),
    ]);
    let from_ply = tactile_core::io::load(&by_preset).unwrap();
    let from_pcd = tactile_core::io::load(&pcd).unwrap();
    assert_eq!(from_ply.positions(), from_pcd.positions());
    assert_eq!(from_ply.rgb(), from_pcd.rgb());
    for field in [
        "abs_ny",
        "variance",
        "neighbors",
        "degenerate",
        "texture",
        "nx",
    ] {
        assert_eq!(
            from_ply.scalar(field).unwrap().values,
            from_pcd.scalar(field).unwrap().values,
            "{field}"
        );
    }

    // A preset with a key it does not know, or a bad value, is refused naming the file.
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "radius_m = 0.05\nleaf_size = 32\nnormal_threshold = 0.15\nvariance_threshold = 0.002\nraduis = 3\n").unwrap();
    let err = fails(&["extract", s(&demo), "--preset", s(&bad)]);
    assert!(err.contains("bad.toml") && err.contains("raduis"), "{err}");
    std::fs::write(
        &bad,
        "radius_m = -1\nleaf_size = 32\nnormal_threshold = 0.15\nvariance_threshold = 0.002\n",
    )
    .unwrap();
    let err = fails(&["extract", s(&demo), "--preset", s(&bad)]);
    assert!(err.contains("bad.toml") && err.contains("radius"), "{err}");
    let err = fails(&["extract", s(&demo), "--out", s(&dir.path().join("x.xyz"))]);
    assert!(err.contains(".ply or .pcd"), "{err}");
}

/// A file of `../shared/data`; under CI its absence fails the test, elsewhere it skips.
fn shared_or_fail_in_ci(rel: &str) -> Option<PathBuf> {
    let p = shared(rel);
    if p.is_none() && std::env::var_os("CI").is_some() {
        panic!("../shared/data/{rel} is missing under CI");
    }
    p
}

#[test]
fn every_kernel_the_cpu_runs_agrees_with_the_reference_and_the_default() {
    let Some(raw) = shared_or_fail_in_ci("seed-clouds/cup0226_raw.pcd") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let run = |kernel: Option<&str>, out: &Path| {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_tactile"));
        cmd.args(["extract", s(&raw), "--radius", "0.02", "--out", s(out)]);
        match kernel {
            Some(k) => cmd.env("TACTILE_KERNEL", k),
            None => cmd.env_remove("TACTILE_KERNEL"),
        };
        let o = cmd.output().unwrap();
        assert!(
            o.status.success(),
            "{kernel:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        tactile_core::io::load(out).unwrap()
    };
    let default = run(None, &dir.path().join("default.ply"));
    // The point-by-point reference, in this process, on the cloud as the CLI reads it.
    let cloud = tactile_core::io::load(&raw).unwrap();
    let params = tactile_core::texture::FeatureParams {
        radius_m: 0.02,
        ..Default::default()
    };
    let thresholds = tactile_core::texture::Thresholds::default();
    let reference = tactile_core::texture::reference::reference_features(&cloud, &params).unwrap();
    assert_eq!(reference.len(), default.len());
    let kernels = tactile_core::texture::kernel::available();
    assert!(kernels.contains(&tactile_core::texture::kernel::Kernel::Scalar));
    for kernel in kernels {
        let name = kernel.name();
        let got = run(Some(name), &dir.path().join(format!("{name}.ply")));
        for field in ["neighbors", "texture", "degenerate"] {
            assert_eq!(
                got.scalar(field).unwrap().values,
                default.scalar(field).unwrap().values,
                "{name}: {field}"
            );
        }
        let neighbours = &got.scalar("neighbors").unwrap().values;
        let texture = &got.scalar("texture").unwrap().values;
        let degenerate = &got.scalar("degenerate").unwrap().values;
        let (mut near_threshold, mut degenerate_differs) = (0, 0);
        for (i, r) in reference.iter().enumerate() {
            assert_eq!(neighbours[i] as u32, r.neighbours, "{name}: point {i}");
            if (degenerate[i] != 0.0) != r.degenerate() {
                // Only where the eigenvalue gap sits on the degeneracy rule's edge.
                degenerate_differs += 1;
                continue;
            }
            let label = !r.degenerate()
                && r.abs_n_up >= thresholds.normal
                && r.variance >= thresholds.variance;
            if (texture[i] != 0.0) != label {
                // Only within float32 rounding of a threshold.
                let close = (r.abs_n_up - thresholds.normal).abs() < 1e-6
                    || (r.variance - thresholds.variance).abs() < 1e-6;
                assert!(
                    close,
                    "{name}: point {i}: label differs from the reference's ({r:?})"
                );
                near_threshold += 1;
            }
        }
        eprintln!(
            "{name}: {} points; against the reference {degenerate_differs} degeneracy flags and {near_threshold} labels differ",
            reference.len()
        );
        assert!(
            degenerate_differs <= reference.len() / 10_000 && near_threshold <= 10,
            "{name}: {degenerate_differs} degeneracy flags and {near_threshold} labels differ"
        );
    }
    let err = fails_with_env(&["extract", s(&raw)], "TACTILE_KERNEL", "nonsense");
    assert!(
        err.contains("TACTILE_KERNEL=nonsense") && err.contains("scalar, avx2 or avx512"),
        "{err}"
    );
    // A kernel beyond this CPU is refused too, naming what it runs.
    use tactile_core::texture::kernel::{Kernel, available};
    if !available().contains(&Kernel::Avx512) {
        let err = fails_with_env(&["extract", s(&raw)], "TACTILE_KERNEL", "avx512");
        assert!(err.contains("cannot run it"), "{err}");
    }
}

fn fails_with_env(args: &[&str], key: &str, value: &str) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_tactile"))
        .args(args)
        .env(key, value)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{args:?} with {key}={value}");
    String::from_utf8(o.stderr).unwrap()
}

/// A cloud in millimetres read with --units mm or --scale 0.001 gives the metre cloud's
/// results; the millimetre warning fires only without them; a preset can carry the units.
#[test]
fn clouds_in_millimetres_are_read_with_units_or_scale() {
    let dir = tempfile::tempdir().unwrap();
    let metres = dir.path().join("demo.ply");
    ok(&["demo", "--out", s(&metres)]);
    let cloud = tactile_core::io::load(&metres).unwrap();
    let mm = dir.path().join("demo_mm.ply");
    tactile_core::io::save(&cloud.clone().scaled(1000.0).unwrap(), &mm).unwrap();
    let summary = |args: &[&str]| -> serde_json::Value {
        let o = tactile(args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice(&o.stdout).unwrap()
    };
    let base = summary(&["extract", s(&metres), "--json"]);
    for flags in [["--units", "mm"], ["--scale", "0.001"]] {
        let mut args = vec!["extract", s(&mm), "--json"];
        args.extend(flags);
        let got = summary(&args);
        for key in ["points", "texture_points", "degenerate_points"] {
            assert_eq!(got[key], base[key], "{flags:?}: {key}");
        }
    }
    // Read as metres, the millimetre cloud is flagged (and its radius is absurd for it).
    let o = tactile(&["info", s(&mm)]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("looks like millimetres") && stderr.contains("--units mm"),
        "{stderr}"
    );
    let o = tactile(&["info", s(&mm), "--units", "mm"]);
    assert!(!String::from_utf8_lossy(&o.stderr).contains("millimetres"));
    // Disagreeing or nonsensical units are refused, exit 2.
    let e = fails(&["extract", s(&mm), "--units", "mm", "--scale", "0.01"]);
    assert!(e.contains("give one of the two"), "{e}");
    let e = fails(&["extract", s(&mm), "--scale", "-1"]);
    assert!(e.contains("scale"), "{e}");
    let o = tactile(&["extract", s(&mm), "--units", "inch"]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("m, cm or mm"), "{e}");
    // A preset that says millimetres.
    let preset = dir.path().join("mm.toml");
    std::fs::write(
        &preset,
        "leaf_size = 32\nradius_m = 0.05\nnormal_threshold = 0.15\nvariance_threshold = 0.002\nunits = \"mm\"\n",
    )
    .unwrap();
    let got = summary(&["extract", s(&mm), "--preset", s(&preset), "--json"]);
    assert_eq!(got["texture_points"], base["texture_points"]);
}

/// The radius is bounded by the cloud, not by a constant: a millimetre-sized radius on a
/// millimetre cloud read as such works, a radius far beyond the cloud is refused.
#[test]
fn the_radius_limit_is_relative_to_the_cloud() {
    let dir = tempfile::tempdir().unwrap();
    let metres = dir.path().join("demo.ply");
    ok(&["demo", "--out", s(&metres)]);
    let cloud = tactile_core::io::load(&metres).unwrap();
    let diagonal = cloud.bounds().unwrap().diagonal();
    let e = fails(&["extract", s(&metres), "--radius", "50"]);
    assert!(
        e.contains("radius_m 50") && e.contains("whole cloud"),
        "{e}"
    );
    // Beyond the old constant limit of 1000, on a cloud large enough for it.
    let big = dir.path().join("demo_mm.ply");
    tactile_core::io::save(&cloud.scaled(1000.0).unwrap(), &big).unwrap();
    let radius = format!("{}", (diagonal * 1000.0 * 1.5).round());
    let o = tactile(&["extract", s(&big), "--radius", &radius, "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// A joint of a test robot: revolute about Z within ±1.5 rad unless `kind` says otherwise.
fn urdf_joint(name: &str, kind: &str, parent: &str, child: &str, xyz: &str, extra: &str) -> String {
    format!(
        r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>
        <origin xyz="{xyz}" rpy="0 0 0"/><axis xyz="0 0 1"/>
        <limit lower="-1.5" upper="1.5" effort="1" velocity="1"/>{extra}</joint>"#
    )
}

/// A four-finger hand in the layout of the Allegro description: `link_N_0` links, four joints
/// a finger, and a fixed `link_M_0_tip` at the end of each.
fn four_finger_hand() -> String {
    let mut s = String::from(r#"<robot name="four_fingers"><link name="palm_link"/>"#);
    for finger in 0..4 {
        let mut parent = "palm_link".to_owned();
        for segment in 0..4 {
            let n = finger * 4 + segment;
            let link = format!("link_{n}_0");
            s += &format!(r#"<link name="{link}"/>"#);
            let xyz = if segment == 0 {
                format!("0 {} 0.09", 0.045 * finger as f64 - 0.07)
            } else {
                "0.04 0 0".to_owned()
            };
            s += &urdf_joint(
                &format!("joint_{n}_0"),
                "revolute",
                &parent,
                &link,
                &xyz,
                "",
            );
            parent = link;
        }
        let tip = format!("{parent}_tip");
        s += &format!(r#"<link name="{tip}"/>"#);
        s += &urdf_joint(
            &format!("{tip}_joint"),
            "fixed",
            &parent,
            &tip,
            "0.03 0 0",
            "",
        );
    }
    s + "</robot>"
}

/// A binary glTF (GLB) holding one triangle, written following the glTF 2.0 binary layout.
fn triangle_glb() -> Vec<u8> {
    let mut bin = Vec::new();
    for v in [0f32, 0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 0.01, 0.0] {
        bin.extend_from_slice(&v.to_le_bytes());
    }
    let json = r#"{"asset":{"version":"2.0"},"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],
        "meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],
        "buffers":[{"byteLength":36}],"bufferViews":[{"buffer":0,"byteLength":36}],
        "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3",
        "min":[0,0,0],"max":[0.01,0.01,0]}]}"#;
    // Chunks are 4-byte aligned; JSON pads with spaces.
    let json = format!("{json}{}", " ".repeat((4 - json.len() % 4) % 4));
    let mut out = b"glTF".to_vec();
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&((12 + 8 + json.len() + 8 + bin.len()) as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(json.as_bytes());
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}

/// A parallel gripper in the Robotiq layout: one driven knuckle, the other finger mimicking
/// it, a camera frame on the base, GLB visuals (one of them unreadable).
fn gripper() -> String {
    let visual =
        |file: &str| format!(r#"<visual><geometry><mesh filename="{file}"/></geometry></visual>"#);
    let mut s = String::from(r#"<robot name="gripper">"#);
    s += &format!(r#"<link name="gripper_base">{}</link>"#, visual("base.glb"));
    s += r#"<link name="camera_frame"/>"#;
    for side in ["left", "right"] {
        s += &format!(
            r#"<link name="{side}_knuckle">{}</link>"#,
            visual("knuckle.glb")
        );
        s += &format!(r#"<link name="{side}_finger"/>"#);
    }
    s += &urdf_joint(
        "camera_joint",
        "fixed",
        "gripper_base",
        "camera_frame",
        "0 0 0",
        "",
    );
    s += &urdf_joint(
        "finger_joint",
        "revolute",
        "gripper_base",
        "left_knuckle",
        "0 0.03 0.05",
        "",
    );
    s += &urdf_joint(
        "right_knuckle_joint",
        "revolute",
        "gripper_base",
        "right_knuckle",
        "0 -0.03 0.05",
        r#"<mimic joint="finger_joint" multiplier="-1"/>"#,
    );
    for side in ["left", "right"] {
        s += &urdf_joint(
            &format!("{side}_finger_joint"),
            "fixed",
            &format!("{side}_knuckle"),
            &format!("{side}_finger"),
            "0 0 0.04",
            "",
        );
    }
    s + "</robot>"
}

/// The tip links `fk --json` lists.
fn tip_links(fk: &serde_json::Value) -> Vec<&str> {
    fk["tips"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["link"].as_str().unwrap())
        .collect()
}

#[test]
fn fk_finds_the_tips_of_robots_that_are_not_rh8ds() {
    let dir = tempfile::tempdir().unwrap();
    let hand = dir.path().join("four_fingers.urdf");
    std::fs::write(&hand, four_finger_hand()).unwrap();
    let fk: serde_json::Value =
        serde_json::from_str(&ok(&["fk", "--urdf", s(&hand), "--json"])).unwrap();
    let tips = tip_links(&fk);
    assert_eq!(
        tips,
        [
            "link_3_0_tip",
            "link_7_0_tip",
            "link_11_0_tip",
            "link_15_0_tip"
        ]
    );
    assert_eq!(fk["independent_joints"].as_array().unwrap().len(), 16);
    assert!(fk["tips"][0]["finger"].is_null());
    // Straight fingers: each tip 3 × 0.04 + 0.03 out along X from its base.
    let x = fk["tips"][0]["xyz"][0].as_f64().unwrap();
    assert!((x - 0.15).abs() < 1e-12, "{x}");
    // Bending the first finger's base joint moves its tip and no other.
    let bent: serde_json::Value = serde_json::from_str(&ok(&[
        "fk",
        "--urdf",
        s(&hand),
        "--joint",
        "joint_1_0=1.0",
        "--json",
    ]))
    .unwrap();
    assert_ne!(bent["tips"][0]["xyz"], fk["tips"][0]["xyz"]);
    assert_eq!(bent["tips"][1]["xyz"], fk["tips"][1]["xyz"]);

    std::fs::write(dir.path().join("base.glb"), triangle_glb()).unwrap();
    std::fs::write(dir.path().join("knuckle.glb"), b"glTF\x02\0\0\0 not really").unwrap();
    let gripper_urdf = dir.path().join("gripper.urdf");
    std::fs::write(&gripper_urdf, gripper()).unwrap();
    let out = tactile(&["fk", "--urdf", s(&gripper_urdf), "--json"]);
    assert!(out.status.success());
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert!(
        stderr.contains("1 mesh file(s) could not be read") && stderr.contains("knuckle.glb"),
        "the unreadable mesh is reported: {stderr}"
    );
    assert!(!stderr.contains("base.glb"), "{stderr}");
    let fk: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let tips = tip_links(&fk);
    assert_eq!(
        tips,
        ["left_finger", "right_finger"],
        "the camera frame is no tip"
    );
    assert_eq!(
        fk["independent_joints"],
        serde_json::json!(["finger_joint"])
    );
    // The user's tips replace the guess; an unknown link is named.
    let chosen: serde_json::Value = serde_json::from_str(&ok(&[
        "fk",
        "--urdf",
        s(&gripper_urdf),
        "--tip",
        "left_knuckle",
        "--tip",
        "right_knuckle",
        "--json",
    ]))
    .unwrap();
    assert_eq!(chosen["tips"][1]["link"], "right_knuckle");
    let err = fails(&["fk", "--urdf", s(&hand), "--tip", "nowhere"]);
    assert!(
        err.contains("four_fingers.urdf") && err.contains("'nowhere'"),
        "{err}"
    );
}

#[test]
fn contacts_of_a_gripper_recorded_by_joint_name_with_tips_found_or_chosen() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = dir.path().join("gripper.urdf");
    std::fs::write(&urdf, common::parallel_gripper_urdf()).unwrap();
    let recording = dir.path().join("close.csv");
    std::fs::write(
        &recording,
        "# tactile-recording: 1\n# units: rad\ntime_s,left_joint\n0,0\n1,0.04\n",
    )
    .unwrap();
    // A ball 20 mm in radius between the pads, as a coloured ASCII PLY.
    let n = 4000;
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let mut ply = format!(
        "ply\nformat ascii 1.0\nelement vertex {n}\nproperty float x\nproperty float y\n\
         property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n"
    );
    for i in 0..n {
        let y = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
        let r = (1.0 - y * y).sqrt();
        let t = golden * i as f64;
        let grey = 100 + (i % 50);
        ply += &format!(
            "{} {} {} {grey} {grey} {grey}\n",
            0.02 * r * t.cos(),
            0.02 * y,
            0.05 + 0.02 * r * t.sin()
        );
    }
    let cloud = dir.path().join("ball.ply");
    std::fs::write(&cloud, ply).unwrap();
    let run = |extra: &[&str]| -> serde_json::Value {
        let mut args = vec![
            "contacts",
            "--cloud",
            s(&cloud),
            "--recording",
            s(&recording),
            "--urdf",
            s(&urdf),
            "--radius",
            "0.005",
            "--json",
        ];
        args.extend_from_slice(extra);
        serde_json::from_str(&ok(&args)).unwrap()
    };
    let both = run(&[]);
    let tips: Vec<&str> = both["contacts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["tip"].as_str().unwrap())
        .collect();
    assert_eq!(tips, ["left_pad", "right_pad"], "{both}");
    for c in both["contacts"].as_array().unwrap() {
        assert!(c["finger"].is_null());
        // The recording closes the pads' centres 10 mm into the ball: the overlap with the
        // nearest surface point peaks at the 5 mm pad radius (the centre on the surface).
        let deepest = c["max_penetration_m"].as_f64().unwrap();
        assert!((0.004..=0.005).contains(&deepest), "{deepest}");
        let t = c["first_contact_s"].as_f64().unwrap();
        assert!((t - 0.6).abs() < 0.05, "first contact at {t} s");
        assert!(c["patch_points"].as_u64().unwrap() > 10);
    }
    let chosen = run(&["--tip", "right_pad"]);
    assert_eq!(chosen["contacts"].as_array().unwrap().len(), 1);
    assert_eq!(chosen["contacts"][0]["tip"], "right_pad");
    // A tip far from the ball never touches and is listed.
    let base = run(&["--tip", "left_finger", "--tip", "base"]);
    assert_eq!(base["no_contact"], serde_json::json!(["base"]));
}

#[test]
fn grasp_closes_a_robot_that_is_not_an_rh8d_by_its_joints() {
    let g = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/robots/gripper");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("grasp.csv");
    let (cloud, urdf) = (g.join("ball.ply"), g.join("gripper.urdf"));
    let said = ok(&[
        "grasp",
        "--cloud",
        s(&cloud),
        "--urdf",
        s(&urdf),
        "--start",
        "0.8",
        "--out",
        s(&out),
    ]);
    assert!(said.contains("of 1 joint to"), "{said}");
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.contains("time_s,finger_joint"), "{text}");
    let contacts: serde_json::Value = serde_json::from_str(&ok(&[
        "contacts",
        "--cloud",
        s(&cloud),
        "--recording",
        s(&out),
        "--urdf",
        s(&urdf),
        "--json",
    ]))
    .unwrap();
    let found = contacts["contacts"].as_array().unwrap();
    assert_eq!(found.len(), 2, "both pads touch: {contacts}");
    for c in found {
        let d = c["distance_m"].as_f64().unwrap();
        assert!((-0.001..=0.001).contains(&d), "{d}");
        // The auto-grasp never sinks a pad in past the tolerance.
        let deepest = c["max_penetration_m"].as_f64().unwrap();
        assert!((0.0..=0.001).contains(&deepest), "{deepest}");
        // The normal points out of the ball towards the pad: +x for the left pad, −x for the right.
        let n: Vec<f64> = c["normal"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let side = if c["tip"] == "left_inner_finger_pad" {
            1.0
        } else {
            -1.0
        };
        assert!(
            (n.iter().map(|v| v * v).sum::<f64>() - 1.0).abs() < 1e-9,
            "{n:?}"
        );
        assert!(n[0] * side > 0.9, "{}: normal {n:?}", c["tip"]);
    }
    let err = fails(&[
        "grasp",
        "--cloud",
        s(&cloud),
        "--urdf",
        s(&urdf),
        "--start",
        "0.1,0.2",
        "--out",
        s(&out),
    ]);
    assert!(err.contains("--start needs 1 values"), "{err}");
    let err = fails(&[
        "grasp",
        "--cloud",
        s(&cloud),
        "--tip",
        "r_index_fingertip",
        "--out",
        s(&out),
    ]);
    assert!(
        err.contains("is an RH8D") && err.contains("--fingers"),
        "{err}"
    );
}

#[test]
fn the_hand_sized_demo_cup_comes_with_the_parameters_that_find_its_band() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("hand-cup.ply");
    let said = ok(&["demo", "--scene", "hand-cup", "--out", s(&out)]);
    assert!(
        said.contains("--radius 0.004 --normal-threshold 0 --variance-threshold 0.003"),
        "{said}"
    );
    let extracted: serde_json::Value = serde_json::from_str(&ok(&[
        "extract",
        s(&out),
        "--radius",
        "0.004",
        "--normal-threshold",
        "0",
        "--variance-threshold",
        "0.003",
        "--json",
    ]))
    .unwrap();
    let points = extracted["points"].as_u64().unwrap();
    let texture = extracted["texture_points"].as_u64().unwrap();
    assert!(points > 50_000, "{points}");
    // The band is a few percent of a frame that is mostly table.
    assert!(
        (1000..points / 10).contains(&texture),
        "{texture} of {points}"
    );
    // The default scene is still the lid cup in the paper's units.
    let said = ok(&["demo", "--out", s(&dir.path().join("demo.ply"))]);
    assert!(
        said.contains("lid-cup") && said.contains("--radius 0.05"),
        "{said}"
    );
    let out = tactile(&["demo", "--scene", "mug", "--out", s(&out)]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr)
            .contains("unknown scene 'mug': use lid-cup or hand-cup")
    );
}

#[test]
fn the_auto_grasp_wraps_the_hand_sized_cup_with_every_finger_asked_for() {
    let dir = tempfile::tempdir().unwrap();
    let cloud = dir.path().join("hand-cup.ply");
    ok(&["demo", "--scene", "hand-cup", "--out", s(&cloud)]);
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    for fingers in [
        "thumb,index",
        "thumb,index,middle",
        "thumb,index,middle,ring",
        "thumb,index,middle,ring,little",
    ] {
        let out = dir
            .path()
            .join(format!("{}.csv", fingers.replace(',', "_")));
        let said = ok(&[
            "grasp",
            "--cloud",
            s(&cloud),
            "--auto",
            "--fingers",
            fingers,
            "--out",
            s(&out),
        ]);
        assert!(!said.contains("does not touch"), "{fingers}: {said}");
        // No link of the closed hand, finger or palm, comes into the cup past the tolerance.
        let deepest_mm: f64 = said
            .split("deepest link ")
            .nth(1)
            .and_then(|rest| rest.split(' ').next())
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("{fingers}: {said}"));
        assert!(deepest_mm <= 1.0, "{fingers}: a link {deepest_mm} mm in");
        // The hand approaches from 12 cm out along its palm's normal, then closes.
        let recording = tactile_core::hand::recording::Recording::load(&out).unwrap();
        let first = recording.samples[0].wrist.unwrap();
        let last = recording.samples.last().unwrap().wrist.unwrap();
        assert_eq!(last, recording.metadata.t_cloud_wrist);
        let travel = (0..3)
            .map(|k| (first.xyz[k] - last.xyz[k]).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(
            (travel - 0.12).abs() < 1e-9,
            "{fingers}: approach of {travel} m"
        );
        let found: serde_json::Value = serde_json::from_str(&ok(&[
            "contacts",
            "--cloud",
            s(&cloud),
            "--recording",
            s(&out),
            "--radius",
            "0.004",
            "--json",
        ]))
        .unwrap();
        let contacts = found["contacts"].as_array().unwrap();
        let normal_of = |finger: &str| -> Option<Vec<f64>> {
            contacts.iter().find(|c| c["finger"] == finger).map(|c| {
                c["normal"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|v| v.as_f64().unwrap())
                    .collect()
            })
        };
        let asked: Vec<&str> = fingers.split(',').collect();
        for finger in &asked {
            let c = contacts
                .iter()
                .find(|c| c["finger"] == *finger)
                .unwrap_or_else(|| panic!("{fingers}: {finger} touches: {found}"));
            let gap = c["distance_m"].as_f64().unwrap();
            assert!(gap <= 0.001, "{fingers}: {finger} ends {gap} m away");
            // On the cup's wall or lid, outside it: the pad is farther from the axis, or above.
            let p: Vec<f64> = (0..3)
                .map(|k| c["point_cloud"][k].as_f64().unwrap())
                .collect();
            let rho = p[0].hypot(p[2]);
            assert!(
                (0.037..0.046).contains(&rho) || p[1] > 0.098,
                "{fingers}: {finger} at {p:?}"
            );
            let t = c["first_contact_s"].as_f64().unwrap();
            assert!(
                t > 1.5,
                "{fingers}: {finger} touches during the approach, at {t} s"
            );
        }
        // No pad sinks in by more than the tolerance, asked for or carried by a coupling.
        for c in contacts {
            let deepest = c["max_penetration_m"].as_f64().unwrap();
            assert!(
                deepest <= 0.001,
                "{fingers}: {} sinks {deepest} m",
                c["finger"]
            );
        }
        // The thumb pushes against the other fingers.
        let thumb = normal_of("thumb").unwrap();
        let others: Vec<Vec<f64>> = asked[1..].iter().filter_map(|f| normal_of(f)).collect();
        let mean: Vec<f64> = (0..3)
            .map(|k| others.iter().map(|n| n[k]).sum::<f64>() / others.len() as f64)
            .collect();
        let norm = dot(&mean, &mean).sqrt();
        assert!(
            dot(&thumb, &mean) / norm < -0.8,
            "{fingers}: thumb {thumb:?} against {mean:?}"
        );
    }
}

#[test]
fn contacts_with_upright_measure_a_pad_sinking_through_the_unseen_back() {
    use tactile_core::hand::recording::{HandSide, Metadata, Recording, Sample, WristPose};
    use tactile_core::hand::{ActuatorMap, ActuatorUnits, contacts, forward};
    let dir = tempfile::tempdir().unwrap();
    // One frame of the cup, seen from +Z: its back (−Z) has no points.
    let cloud = dir.path().join("cup-front.ply");
    let scene = tactile_core::demo::hand_cup::HandCupScene {
        views: 1,
        ..Default::default()
    };
    tactile_core::io::save(&scene.generate(), &cloud).unwrap();
    // The open hand moves in along +Z until the index pad is on the cup's axis.
    let model = tactile_core::hand::bundled::rh8d(HandSide::Right).unwrap();
    let map = ActuatorMap::for_model(&model).unwrap();
    let open = [0.0, 0.0, 0.0, 0.0, -0.05, -0.05, -0.05, -0.05];
    let values = map.joint_values(&model, &open, ActuatorUnits::Rad).unwrap();
    let poses = forward(&model, &values);
    let index = contacts::pads(&model)
        .into_iter()
        .find(|p| p.finger == Some(tactile_core::hand::Finger::Index))
        .unwrap();
    let c = poses[index.link].transform_point(index.centre_link);
    let wrist_at = |z: f64| WristPose {
        xyz: [-c[0], 0.05 - c[1], z - c[2]],
        quat_xyzw: [0.0, 0.0, 0.0, 1.0],
    };
    let end = wrist_at(0.0);
    let samples = [(0.0, -0.15), (1.0, 0.0)]
        .map(|(t, z)| Sample {
            time_s: t,
            actuators: open,
            joints: Vec::new(),
            measured: Default::default(),
            wrist: Some(wrist_at(z)),
        })
        .to_vec();
    let recording = Recording {
        metadata: Metadata {
            version: 1,
            units: ActuatorUnits::Rad,
            hand: HandSide::Right,
            cloud: "cup-front.ply".to_owned(),
            fingers: 2,
            t_cloud_wrist: end,
            joints: Vec::new(),
        },
        samples,
    };
    let path = dir.path().join("through.csv");
    recording.save(&path).unwrap();
    let index_miss = |upright: bool| -> (serde_json::Value, serde_json::Value) {
        let mut args = vec![
            "contacts",
            "--cloud",
            s(&cloud),
            "--recording",
            s(&path),
            "--radius",
            "0.004",
            "--json",
        ];
        if upright {
            args.push("--upright");
        }
        let out: serde_json::Value = serde_json::from_str(&ok(&args)).unwrap();
        assert!(
            out["contacts"]
                .as_array()
                .unwrap()
                .iter()
                .all(|c| c["finger"] != "index"),
            "the index meets no seen point: {out}"
        );
        let miss = out["misses"]
            .as_array()
            .unwrap()
            .iter()
            .find(|m| m["finger"] == "index")
            .cloned()
            .unwrap();
        (miss, out["solid"].clone())
    };
    // The cloud alone sees nothing of it; completed by the fitted cylinder, the index is its
    // radius and the pad's deep in.
    let (miss, solid) = index_miss(false);
    assert_eq!(miss["max_penetration_m"].as_f64(), Some(0.0));
    assert!(solid.is_null());
    let (miss, solid) = index_miss(true);
    let radius = solid["radius_m"].as_f64().unwrap();
    assert!((radius - 0.039).abs() < 0.002, "{solid}");
    let depth = miss["max_penetration_m"].as_f64().unwrap();
    assert!(
        (depth - (radius + index.radius_m)).abs() < 0.002,
        "the index sinks {depth} m"
    );
}
