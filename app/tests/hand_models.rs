//! The hand in the app beyond the bundled model: URDFs from disk with their meshes, the
//! wrist gizmo, the see-through hand and replay export from the app.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::{Queryable, by};
use tactile_workbench::Workbench;

mod common;
use common::settle;

fn harness(open: impl FnOnce(&mut Workbench)) -> Harness<'static, Workbench> {
    common::harness(open, false).0
}

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path)
}

fn shared(path: &str) -> Option<PathBuf> {
    let p = repo("../shared/data").join(path);
    if p.is_file() {
        Some(p)
    } else {
        eprintln!("skipped: {} is not available", p.display());
        None
    }
}

/// A binary STL of a 10 × 10 × 10 cube (in the file's units), 12 triangles.
fn cube_stl() -> Vec<u8> {
    let v = |i: usize| -> [f32; 3] {
        [
            (i & 1) as f32 * 10.0,
            ((i >> 1) & 1) as f32 * 10.0,
            ((i >> 2) & 1) as f32 * 10.0,
        ]
    };
    let faces = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let mut b = vec![0u8; 80];
    b.extend(12u32.to_le_bytes());
    for f in faces {
        for t in [[f[0], f[1], f[2]], [f[0], f[2], f[3]]] {
            b.extend([0u8; 12]);
            for i in t {
                for c in v(i) {
                    b.extend(c.to_le_bytes());
                }
            }
            b.extend([0u8; 2]);
        }
    }
    b
}

/// The maker's URDF inside a package folder, with every mesh it names written as a cube; one
/// mesh is an OBJ and one is truncated. Returns the URDF's path and the number of visuals.
fn official_package(dir: &Path, official: &Path) -> (PathBuf, usize) {
    let text = std::fs::read_to_string(official).unwrap();
    let text = text.replace("meshes/thumb_base_refac.stl", "meshes/thumb_base_refac.obj");
    let package = dir.join("seed_rh8d_description");
    let mut files: Vec<String> = text
        .split("filename=\"package://seed_rh8d_description/")
        .skip(1)
        .map(|s| s.split('"').next().unwrap().to_owned())
        .collect();
    files.sort();
    files.dedup();
    for f in &files {
        let path = package.join(f);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        if f.ends_with(".obj") {
            let mut obj = String::new();
            for i in 0..8 {
                obj += &format!(
                    "v {} {} {}\n",
                    (i & 1) * 10,
                    ((i >> 1) & 1) * 10,
                    ((i >> 2) & 1) * 10
                );
            }
            obj += "f 1 3 4 2\nf 5 6 8 7\nf 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n";
            std::fs::write(&path, obj).unwrap();
        } else if f.ends_with("right_palm_refac.stl") {
            // A lying triangle count.
            let mut b = cube_stl();
            b.truncate(200);
            std::fs::write(&path, b).unwrap();
        } else {
            std::fs::write(&path, cube_stl()).unwrap();
        }
    }
    let urdf_dir = package.join("urdf");
    std::fs::create_dir_all(&urdf_dir).unwrap();
    let urdf = urdf_dir.join("rh8d_right.urdf");
    std::fs::write(&urdf, &text).unwrap();
    let visuals = text.matches("<visual>").count();
    (urdf, visuals)
}

#[test]
fn the_makers_urdf_loads_with_its_meshes_and_a_broken_mesh_falls_back_with_a_warning() {
    let Some(official) = shared("rh8d-official/rh8d_right.urdf") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let (urdf, visuals) = official_package(dir.path(), &official);
    let mut h = harness(|bench| {
        bench.open_demo();
        bench.open_any(&urdf);
    });
    let bench = h.state_mut();
    assert!(bench.errors.is_empty(), "{:?}", bench.errors);
    let note = bench.notes.join("\n");
    assert!(
        note.contains("right_palm_refac.stl") && note.contains("could not be read"),
        "one warning lists the unreadable mesh: {note}"
    );
    let hand = bench.hand.as_ref().unwrap();
    assert_eq!(hand.model.path.as_deref(), Some(urdf.as_path()));
    assert!(hand.model.robot.missing_meshes.is_empty());
    assert_eq!(hand.model.meshes.failed.len(), 1);
    // Every visual is a 12-triangle cube, except the palm's, drawn with its collision mesh
    // (also a cube) instead.
    let set = tactile_workbench::hand_view::HandMeshCache::default().get(hand);
    assert_eq!(set.vertices.len(), visuals * 36, "{visuals} visuals");
    // Scaled by the URDF's 0.001: every cube is 10 mm on a side.
    for cube in set.vertices.chunks(36) {
        // The longest distance between two corners is the space diagonal, however placed.
        let mut longest = 0f32;
        for a in cube {
            for b in cube {
                let d = (0..3)
                    .map(|k| (a.position[k] - b.position[k]).powi(2))
                    .sum::<f32>();
                longest = longest.max(d.sqrt());
            }
        }
        assert!(
            (longest - 0.01 * 3f32.sqrt()).abs() < 1e-5,
            "a cube's diagonal {longest}"
        );
    }
}

#[test]
fn the_nicol_urdf_opens_in_the_app_and_scrubbing_animates_it() {
    let Some(nicol) = shared("rh8d-nicol/rh8d.urdf") else {
        return;
    };
    let mut h = harness(|bench| {
        bench.open_demo();
        bench.open_any(&nicol);
    });
    // The demo grasps start at −0.05 rad, below NICOL's 0 limit: refused, not clamped.
    h.state_mut()
        .open_any(&repo("assets/recordings/demo_5_fingers.csv"));
    settle(&mut h);
    let errors = std::mem::take(&mut h.state_mut().errors);
    assert_eq!(errors.len(), 1, "{errors:?}");
    assert!(
        errors[0].message.contains("outside the joint's limits"),
        "{errors:?}"
    );
    // A grasp within its limits plays.
    let dir = tempfile::tempdir().unwrap();
    let recording = dir.path().join("nicol.csv");
    std::fs::write(
        &recording,
        "# tactile-recording: 1\n# units: rad\n# hand: right\n# fingers: 5\n\
         time_s,wrist_rotation,wrist_adduction,wrist_flexion,thumb_adduction,thumb_flexion,index_flexion,middle_flexion,ring_little_flexion\n\
         0,0,0,0,0,0,0,0,0\n2,0,0.1,0.2,0.5,0.7,1.2,1.2,1.2\n",
    )
    .unwrap();
    h.state_mut().open_any(&recording);
    settle(&mut h);
    assert!(h.state().errors.is_empty(), "{:?}", h.state().errors);
    let hand = h.state().hand.as_ref().unwrap();
    assert_eq!(hand.model.path.as_deref(), Some(nicol.as_path()));
    assert!(hand.playback.recording.is_some());
    let tips = |h: &Harness<'static, Workbench>| h.state().hand.as_ref().unwrap().tips_cloud();
    h.get(by().role(Role::Slider).label("Time (s)"))
        .set_value_accesskit(0.0);
    h.step();
    let open = tips(&h);
    h.get(by().role(Role::Slider).label("Time (s)"))
        .set_value_accesskit(2.0);
    h.step();
    let closed = tips(&h);
    assert_eq!(open.len(), 5);
    let moved = open
        .iter()
        .zip(&closed)
        .filter(|((_, a), (_, b))| (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>() > 1e-6)
        .count();
    assert!(moved >= 4, "{moved} fingertips moved");
}

#[test]
fn a_robot_that_is_not_an_rh8d_loads_with_a_slider_per_joint_and_its_tips() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = dir.path().join("gripper.urdf");
    // A parallel gripper: one driven finger, the other mimicking it, a fixed camera frame.
    std::fs::write(
        &urdf,
        r#"<robot name="gripper"><link name="base"><visual><geometry><box size="0.06 0.02 0.03"/></geometry></visual></link>
        <link name="camera"/><link name="left_finger"><visual><geometry><box size="0.01 0.01 0.04"/></geometry></visual></link>
        <link name="right_finger"><visual><geometry><box size="0.01 0.01 0.04"/></geometry></visual></link>
        <joint name="camera_joint" type="fixed"><parent link="base"/><child link="camera"/></joint>
        <joint name="left_joint" type="prismatic"><parent link="base"/><child link="left_finger"/>
          <origin xyz="0 0 0.03"/><axis xyz="1 0 0"/><limit lower="0" upper="0.04" effort="1" velocity="1"/></joint>
        <joint name="right_joint" type="prismatic"><parent link="base"/><child link="right_finger"/>
          <origin xyz="0 0 0.03"/><axis xyz="1 0 0"/><limit lower="-0.04" upper="0" effort="1" velocity="1"/>
          <mimic joint="left_joint" multiplier="-1"/></joint></robot>"#,
    )
    .unwrap();
    let mut h = harness(|bench| {
        bench.open_demo();
        bench.open_any(&urdf);
    });
    settle(&mut h);
    assert!(h.state().errors.is_empty(), "{:?}", h.state().errors);
    let hand = h.state().hand.as_ref().unwrap();
    assert_eq!(hand.model.path.as_deref(), Some(urdf.as_path()));
    assert!(hand.model.map.is_none());
    assert!(hand.display.visible);
    let tips = |h: &Harness<'static, Workbench>| h.state().hand.as_ref().unwrap().tips_cloud();
    let open = tips(&h);
    let names: Vec<&str> = open.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["left_finger", "right_finger"]);
    // One slider, for the independent joint; the mimic finger follows it the other way.
    h.get(by().role(Role::Slider).label("left_joint (m)"))
        .set_value_accesskit(0.03);
    h.run_steps(2);
    assert!(
        h.query(by().role(Role::Slider).label("right_joint (m)"))
            .is_none(),
        "a mimic joint has no slider"
    );
    let moved = tips(&h);
    let dx = |k: usize| moved[k].1[0] - open[k].1[0];
    assert!(
        (dx(0) - 0.03).abs() < 1e-9 && (dx(1) + 0.03).abs() < 1e-9,
        "{moved:?}"
    );
    // Keyed poses of this robot save as a recording by joint name, which then plays.
    h.get_by_label("Key pose").click();
    h.step();
    h.get(by().role(Role::Slider).label("left_joint (m)"))
        .set_value_accesskit(0.0);
    h.step();
    h.get_by_label("Key pose").click();
    h.step();
    let keyed = dir.path().join("keyed.csv");
    h.state_mut().panels.hand.save_path = keyed.display().to_string();
    h.get_by_label("Save keyed recording").click();
    settle(&mut h);
    assert!(h.state().errors.is_empty(), "{:?}", h.state().errors);
    let saved = tactile_core::hand::recording::Recording::load(&keyed).unwrap();
    assert_eq!(saved.metadata.joints, ["left_joint"]);
    assert_eq!(saved.samples[0].joints, [0.03]);
    assert!(
        h.state()
            .hand
            .as_ref()
            .unwrap()
            .playback
            .recording
            .is_some()
    );
    h.get(by().role(Role::Slider).label("Time (s)"))
        .set_value_accesskit(0.0);
    h.step();
    let at_start = tips(&h);
    assert!(
        (at_start[0].1[0] - moved[0].1[0]).abs() < 1e-9,
        "{at_start:?}"
    );
    h.get(by().role(Role::Slider).label("Time (s)"))
        .set_value_accesskit(0.5);
    h.step();
    let at_end = tips(&h);
    assert!((at_end[0].1[0] - open[0].1[0]).abs() < 1e-9, "{at_end:?}");
    // The curves are named by joint.
    h.get_by_label("left_joint");
    h.get_by_label("Manual").click();
    h.step();
    // A recording of the RH8D's actuators is refused with the reason, the robot stays.
    let recording = repo("assets/recordings/demo_3_fingers.csv");
    h.state_mut().open_any(&recording);
    settle(&mut h);
    let errors = &h.state().errors;
    assert_eq!(errors.len(), 1, "{errors:?}");
    assert!(
        errors[0].message.contains("actuators"),
        "{}",
        errors[0].message
    );
    assert_eq!(
        h.state().hand.as_ref().unwrap().model.path.as_deref(),
        Some(urdf.as_path())
    );
}

#[test]
fn dragging_the_gizmo_arrow_moves_the_wrist_and_not_the_camera() {
    let mut h = harness(Workbench::open_demo);
    {
        let hand = h.state_mut().hand.as_mut().unwrap();
        hand.display.visible = true;
        hand.posing.wrist.xyz = [0.0, 0.05, 0.0];
    }
    h.run_steps(2);
    let bench = h.state();
    let rect = bench.panels.view.view_rect.unwrap();
    let camera = bench.active_document().unwrap().camera;
    let size = glam::Vec2::new(rect.width(), rect.height());
    let at = |p: glam::Vec3| {
        let v = camera.project(p, size).unwrap();
        egui::pos2(rect.min.x + v.x, rect.min.y + v.y)
    };
    let origin = at(glam::Vec3::new(0.0, 0.05, 0.0));
    // Grab the Y arrow a little way up its shaft and drag it 40 points up the screen.
    let up = at(glam::Vec3::new(0.0, 0.051, 0.0));
    let dir = (up - origin).normalized();
    let grab = origin + dir * 30.0;
    let before_camera = camera;
    h.drag_at(grab);
    h.step();
    h.hover_at(grab + dir * 20.0);
    h.step();
    h.drop_at(grab + dir * 40.0);
    h.step();
    let bench = h.state();
    let w = bench.hand.as_ref().unwrap().posing.wrist.xyz;
    assert!(w[1] > 0.05 + 1e-4, "the wrist moved up: {w:?}");
    assert!(
        w[0].abs() < 1e-9 && w[2].abs() < 1e-9,
        "only along Y: {w:?}"
    );
    assert_eq!(
        bench.active_document().unwrap().camera,
        before_camera,
        "the camera did not orbit"
    );
}

#[test]
fn the_see_through_hand_lets_the_cloud_show_through() {
    let mut h = harness(Workbench::open_demo);
    {
        let bench = h.state_mut();
        bench.chrome = false;
        let hand = bench.hand.as_mut().unwrap();
        hand.display.visible = true;
        // The gizmo is drawn over the scene whether the hand is see-through or not.
        hand.display.gizmo = false;
        hand.posing.wrist.xyz = [0.0, 0.05, 0.0];
    }
    h.run_steps(3);
    let opaque = h.render().unwrap();
    h.state_mut().hand.as_mut().unwrap().display.visible = false;
    h.run_steps(3);
    let hidden = h.render().unwrap();
    {
        let hand = h.state_mut().hand.as_mut().unwrap();
        hand.display.visible = true;
        hand.display.translucent = true;
    }
    h.run_steps(3);
    let translucent = h.render().unwrap();
    // Where the opaque hand covers the scene, the see-through hand mixes in what is behind:
    // neither the opaque picture nor the hand-less one.
    let differ = |a: &image::Rgba<u8>, b: &image::Rgba<u8>| {
        (0..3).any(|k| (a[k] as i32 - b[k] as i32).abs() > 12)
    };
    let mut hand_pixels = 0;
    let mut mixed = 0;
    for ((o, n), t) in opaque
        .pixels()
        .zip(hidden.pixels())
        .zip(translucent.pixels())
    {
        if differ(o, n) {
            hand_pixels += 1;
            if differ(t, o) && differ(t, n) {
                mixed += 1;
            }
        }
    }
    assert!(hand_pixels > 500, "the hand covers {hand_pixels} pixels");
    assert!(
        mixed * 10 > hand_pixels * 8,
        "{mixed} of {hand_pixels} hand pixels are mixed when see-through"
    );
}

#[test]
fn a_replay_exports_from_the_app_as_gif_and_png_frames() {
    let recording = repo("assets/recordings/demo_3_fingers.csv");
    let mut h = harness(|bench| {
        bench.open_demo();
        bench.open_recording(&recording);
    });
    let dir = tempfile::tempdir().unwrap();
    let gif = dir.path().join("replay.gif");
    {
        let panel = &mut h.state_mut().panels.hand;
        panel.export_path = gif.display().to_string();
        panel.export_frames = 4;
        panel.export_pngs = true;
    }
    h.step();
    h.get_by_label("Export GIF").click();
    h.step();
    assert_eq!(
        h.state()
            .jobs
            .count(tactile_workbench::jobs::JobKind::ExportReplay),
        1,
        "{:?}",
        h.state().errors
    );
    settle(&mut h);
    assert!(h.state().errors.is_empty(), "{:?}", h.state().errors);
    assert!(
        h.state()
            .notes
            .iter()
            .any(|n| n.contains("exported 4 frames")),
        "{:?}",
        h.state().notes
    );
    let bytes = std::fs::read(&gif).unwrap();
    assert_eq!(&bytes[..6], b"GIF89a");
    let frames = dir.path().join("replay_frames");
    for i in 0..4 {
        assert!(frames.join(format!("frame_{i:04}.png")).is_file());
    }
    // Exporting with nothing to replay is refused, not started.
    h.state_mut().hand.as_mut().unwrap().playback.recording = None;
    assert!(
        h.state_mut()
            .start_export(dir.path().join("x.gif"), None, 4, false)
            .unwrap_err()
            .contains("open a recording")
    );
}

#[test]
fn the_sample_gripper_plays_its_joint_recording_on_the_ball_and_both_pads_touch() {
    let g = repo("assets/robots/gripper");
    let mut h = harness(|bench| {
        bench.open_any(&g.join("gripper.urdf"));
        bench.open_any(&g.join("ball.ply"));
        // Given while the model still loads: it plays on that model once it is in.
        bench.open_any(&g.join("close.csv"));
    });
    settle(&mut h);
    let bench = h.state();
    assert!(bench.errors.is_empty(), "{:?}", bench.errors);
    assert!(
        bench.notes.iter().all(|n| !n.contains("mesh")),
        "{:?}",
        bench.notes
    );
    let hand = bench.hand.as_ref().unwrap();
    assert_eq!(hand.model.meshes.len(), 1, "the GLB base is read");
    assert!(hand.playback.recording.is_some());
    let mut tips: Vec<&str> = hand
        .contacts
        .found
        .iter()
        .map(|c| c.contact.tip.as_str())
        .collect();
    tips.sort_unstable();
    assert_eq!(tips, ["left_inner_finger_pad", "right_inner_finger_pad"]);
    for c in &hand.contacts.found {
        assert!(
            (c.contact.time_s - 1.18).abs() < 0.02,
            "{}",
            c.contact.time_s
        );
    }
    // Each readout shows the contact's normal and the deepest the pad goes.
    h.run_steps(2);
    for tip in ["left_inner_finger_pad", "right_inner_finger_pad"] {
        h.get_by_label_contains(&format!("{tip}: touches at"));
    }
    assert_eq!(h.query_all_by_label_contains("normal (").count(), 2);
    assert_eq!(h.query_all_by_label_contains("deepest ").count(), 2);
    // A click on a tactile image enlarges it, with its colour bar in millimetres.
    h.get_all(by().role(Role::Image)).next().unwrap().click();
    h.run_steps(3);
    h.get_by_label_contains("Tactile image: ");
    assert!(
        h.query_all_by_label_contains(" mm").count() >= 2,
        "the colour bar's ends"
    );
    assert!(h.state().panels.readouts.enlarged.is_some());
}

#[test]
fn eye_dome_lighting_darkens_depth_edges_and_leaves_the_background() {
    let mut h = harness(Workbench::open_demo);
    settle(&mut h);
    h.state_mut().chrome = false;
    h.state_mut().settings.show_grid = false;
    h.run_steps(3);
    let flat = h.render().unwrap();
    // Switched on from the View menu, as a user would.
    h.state_mut().chrome = true;
    h.run_steps(2);
    h.get_by_label("View").click();
    h.run_steps(2);
    h.get_by_label("Eye-dome lighting").click();
    h.run_steps(2);
    assert!(h.state().settings.eye_dome_lighting);
    h.state_mut().chrome = false;
    h.run_steps(3);
    let shaded = h.render().unwrap();
    let luma = |p: &image::Rgba<u8>| p[0] as i32 + p[1] as i32 + p[2] as i32;
    let (mut darker, mut brighter, mut same) = (0, 0, 0);
    for (a, b) in flat.pixels().zip(shaded.pixels()) {
        match luma(b) - luma(a) {
            d if d < -30 => darker += 1,
            d if d > 3 => brighter += 1,
            _ => same += 1,
        }
    }
    assert!(darker > 2000, "{darker} pixels shaded darker");
    assert_eq!(brighter, 0, "eye-dome lighting only darkens");
    assert!(
        same > darker,
        "the background and flat areas stay: {same} unchanged"
    );
}
