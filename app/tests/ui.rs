//! egui_kittest tests of the whole workbench, rendered headless with wgpu (lavapipe in CI).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use egui::accesskit::Role;
use egui_kittest::kittest::{NodeT, Queryable, by};
use egui_kittest::{Harness, SnapshotOptions};
use tactile_core::texture::{FeatureParams, Thresholds, classify, compute_features};
use tactile_workbench::Workbench;
use tactile_workbench::colouring::{self, ColourInputs};
use tactile_workbench::command::HandCommand;
use tactile_workbench::document::Recolours;
use tactile_workbench::viewport::ViewportRenderer;

mod common;
use common::{SIZE, settle};

struct Setup {
    harness: Harness<'static, Workbench>,
    render_state: eframe::egui_wgpu::RenderState,
}

fn harness_with(open: impl FnOnce(&mut Workbench), render_every_step: bool) -> Setup {
    let (harness, render_state) = common::harness(open, render_every_step);
    Setup {
        harness,
        render_state,
    }
}

fn demo_harness() -> Setup {
    harness_with(Workbench::open_demo, false)
}

/// Presses at `from`, moves to `to` and releases there, a frame for each.
fn drag(h: &mut Harness<'static, Workbench>, from: egui::Pos2, to: egui::Pos2) {
    h.drag_at(from);
    h.step();
    h.drop_at(to);
    h.step();
}

fn core_texture_count(normal: f64, variance: f64) -> usize {
    let cloud = tactile_core::demo::demo_cloud();
    let features = compute_features(&cloud, &FeatureParams::default(), Default::default()).unwrap();
    classify(&features, &Thresholds { normal, variance })
        .unwrap()
        .texture_count
}

fn texture_count(bench: &Workbench) -> usize {
    bench
        .active_document()
        .and_then(|d| d.labels.as_ref())
        .map(|l| l.texture_count)
        .expect("labels")
}

#[test]
fn the_demo_opens_processed_with_the_paper_defaults() {
    let setup = demo_harness();
    let bench = setup.harness.state();
    assert_eq!(bench.documents.len(), 1);
    assert_eq!(texture_count(bench), core_texture_count(0.15, 0.002));
    assert!(bench.errors.is_empty(), "{:?}", bench.errors);
    // The counts are on screen.
    let shown = format!("{} texture", texture_count(bench));
    setup.harness.get(by().label_contains(&shown));
}

#[test]
fn moving_the_normal_threshold_slider_reclassifies_in_the_same_frame() {
    let mut setup = demo_harness();
    let h = &mut setup.harness;
    let before = texture_count(h.state());
    h.get(by().role(Role::Slider).label("Normal threshold"))
        .set_value_accesskit(0.6);
    h.step();
    let bench = h.state();
    assert_eq!(bench.settings.normal_threshold, 0.6);
    // Same frame: no background job was needed.
    assert!(!bench.busy());
    let after = texture_count(bench);
    assert_eq!(after, core_texture_count(0.6, 0.002));
    assert_ne!(after, before);

    // A real mouse drag on the slider moves it too, and the count follows the core.
    let rect = h
        .get(by().role(Role::Slider).label("Normal threshold"))
        .rect();
    drag(
        h,
        rect.left_center() + egui::vec2(rect.width() * 0.6, 0.0),
        rect.left_center() + egui::vec2(rect.width() * 0.3, 0.0),
    );
    let t = h.state().settings.normal_threshold;
    assert!((0.2..0.4).contains(&t), "threshold after the drag: {t}");
    assert_eq!(texture_count(h.state()), core_texture_count(t, 0.002));
}

#[test]
fn dragging_in_a_histogram_moves_the_threshold_and_its_slider() {
    let mut setup = demo_harness();
    let h = &mut setup.harness;
    let label = h
        .get_by_label("abs_ny (drag to set the normal threshold)")
        .rect();
    // The plot sits right under its caption; drag across its middle.
    let y = label.max.y + 50.0;
    drag(
        h,
        egui::pos2(label.min.x + 150.0, y),
        egui::pos2(label.min.x + 200.0, y),
    );
    h.step();
    let t = h.state().settings.normal_threshold;
    assert!(
        t > 0.3 && t < 1.0,
        "threshold after dragging the histogram: {t}"
    );
    let slider = h.get(by().role(Role::Slider).label("Normal threshold"));
    let shown = slider
        .accesskit_node()
        .numeric_value()
        .expect("slider value");
    assert!(
        (shown - t).abs() < 1e-6,
        "slider shows {shown}, threshold is {t}"
    );
    assert_eq!(texture_count(h.state()), core_texture_count(t, 0.002));

    // The variance histogram drives the variance threshold on a log axis.
    let label = h
        .get_by_label("log10 variance (drag to set the variance threshold)")
        .rect();
    let y = label.max.y + 50.0;
    drag(
        h,
        egui::pos2(label.min.x + 60.0, y),
        egui::pos2(label.min.x + 70.0, y),
    );
    let v = h.state().settings.variance_threshold;
    assert!(
        v > 0.0 && v < 0.002,
        "variance threshold after the drag: {v}"
    );
}

#[test]
fn a_radius_change_recomputes_in_the_background_and_keeps_the_old_result_visible() {
    let mut setup = demo_harness();
    let h = &mut setup.harness;
    let old_count = texture_count(h.state());
    h.state_mut().settings.radius_m = 0.03;
    h.step();
    {
        let bench = h.state();
        let doc = bench.active_document().unwrap();
        assert!(doc.job.is_some(), "a background job runs");
        assert_eq!(
            doc.computed.as_ref().unwrap().key.radius_m,
            0.05,
            "old result still shown"
        );
        assert_eq!(texture_count(bench), old_count);
    }
    // A newer change supersedes the running job.
    h.state_mut().settings.radius_m = 0.02;
    h.step();
    settle(h);
    let bench = h.state();
    let doc = bench.active_document().unwrap();
    let computed = doc.computed.as_ref().unwrap();
    assert_eq!(computed.key.radius_m, 0.02);
    // Only the radius changed: the index (tree) was reused, not rebuilt.
    assert_eq!(computed.features.tree_s, 0.0, "the index was rebuilt");
    let cloud = tactile_core::demo::demo_cloud();
    let params = FeatureParams {
        radius_m: 0.02,
        ..FeatureParams::default()
    };
    let f = compute_features(&cloud, &params, Default::default()).unwrap();
    assert_eq!(computed.features.neighbours, f.neighbours);
    assert_eq!(computed.features.normals, f.normals);
    assert_eq!(computed.features.variance, f.variance);
    assert_eq!(
        texture_count(bench),
        classify(&f, &Thresholds::default()).unwrap().texture_count
    );
    assert!(bench.errors.is_empty(), "{:?}", bench.errors);
    // Another leaf size needs another index.
    h.state_mut().settings.leaf_size = 64;
    h.step();
    settle(h);
    let computed = h
        .state()
        .active_document()
        .unwrap()
        .computed
        .as_ref()
        .unwrap();
    assert_eq!(computed.key.leaf_size, 64);
    assert!(computed.features.tree_s > 0.0, "a new index was built");
    assert_eq!(computed.features.neighbours, f.neighbours);
}

#[test]
fn a_cloud_opens_by_typing_its_path() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("typed.ply");
    tactile_core::io::save(&tactile_core::demo::demo_cloud(), &path).unwrap();
    let mut setup = demo_harness();
    let h = &mut setup.harness;
    let field = h.get(by().role(Role::TextInput).label("Open:"));
    field.focus();
    field.type_text(path.to_str().unwrap());
    h.step();
    h.key_press(egui::Key::Enter);
    h.step();
    settle(h);
    let bench = h.state();
    assert!(bench.errors.is_empty(), "{:?}", bench.errors);
    assert_eq!(bench.documents.len(), 2);
    let doc = bench.active_document().unwrap();
    assert_eq!(doc.name, "typed.ply");
    assert_eq!(texture_count(bench), core_texture_count(0.15, 0.002));
    assert_eq!(
        bench
            .settings
            .recent_files
            .first()
            .and_then(|p| p.file_name())
            .unwrap(),
        "typed.ply"
    );
}

#[test]
fn a_corrupt_file_shows_an_error_naming_it_and_the_app_keeps_working() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("broken.pcd");
    std::fs::write(&bad, b"# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1000\nHEIGHT 1\nPOINTS 1000\nDATA binary\n\x01\x02").unwrap();
    let mut setup = demo_harness();
    let h = &mut setup.harness;
    h.state_mut().open_path(&bad);
    settle(h);
    let bench = h.state();
    assert_eq!(bench.errors.len(), 1);
    assert!(
        bench.errors[0].source.contains("broken.pcd"),
        "{:?}",
        bench.errors[0]
    );
    assert!(
        bench.errors[0].message.contains("truncated"),
        "{:?}",
        bench.errors[0]
    );
    h.get_by_label_contains("broken.pcd");
    // The demo is still there and still responds.
    h.get(by().role(Role::Slider).label("Normal threshold"))
        .set_value_accesskit(0.5);
    h.step();
    assert_eq!(texture_count(h.state()), core_texture_count(0.5, 0.002));
    // Dismiss.
    h.get_by_label("Dismiss").click();
    h.step();
    h.step();
    assert!(h.state().errors.is_empty());
}

#[test]
fn hovering_a_point_picks_it_and_shows_its_features() {
    let mut setup = harness_with(Workbench::open_demo, true);
    let h = &mut setup.harness;
    let view = h
        .state()
        .panels
        .view
        .view_rect
        .expect("the view was laid out");
    // Hover the centre of the cloud's bounding box: the cup stands there.
    let pos = view.center() + egui::vec2(0.0, 40.0);
    h.hover_at(pos);
    for _ in 0..6 {
        h.step();
    }
    let bench = h.state();
    let picked = bench.panels.view.hovered.expect("a point under the cursor");
    let doc = bench.active_document().unwrap();
    let p = doc.cloud.positions()[picked as usize];
    let projected = doc
        .camera
        .project(
            glam::Vec3::from(p),
            glam::Vec2::new(view.width(), view.height()),
        )
        .unwrap();
    let d = (egui::pos2(projected.x, projected.y) + view.min.to_vec2() - pos).length();
    assert!(d <= 8.0, "picked point projects {d} px from the cursor");
    h.get_by_label(&picked.to_string());
    h.get_by_label("neighbours");
    // Clicking pins it: moving away keeps it shown.
    h.get(by().role(Role::Slider).label("Normal threshold")); // the panel is alive
    h.drag_at(pos);
    h.step();
    h.drop_at(pos);
    for _ in 0..3 {
        h.step();
    }
    assert_eq!(h.state().panels.view.selected, Some(picked));
    h.hover_at(view.min + egui::vec2(5.0, view.height() - 5.0));
    for _ in 0..4 {
        h.step();
    }
    assert_eq!(h.state().panels.view.shown_point(), Some(picked));
    h.get_by_label(&format!("{picked} (pinned)"));
}

/// Idle frames upload nothing and compute nothing; a threshold change is applied in the frame
/// that makes it (labels equal to the core's, no background job) and uploads colours once.
fn assert_idle_frames_are_free_and_a_threshold_change_is_one_recolour(setup: &mut Setup) {
    let counters = |rs: &eframe::egui_wgpu::RenderState| {
        let renderer = rs.renderer.read();
        let v = renderer
            .callback_resources
            .get::<ViewportRenderer>()
            .unwrap();
        (v.position_uploads, v.colour_uploads)
    };
    let (p0, c0) = counters(&setup.render_state);
    assert_eq!(p0, 1, "positions uploaded once");
    let labels_at = |bench: &Workbench| {
        let doc = bench.active_document().unwrap();
        (
            doc.labels.as_ref().unwrap().texture.as_ptr(),
            doc.colours.as_ref().unwrap().1,
        )
    };
    let before = labels_at(setup.harness.state());
    setup.harness.run_steps(5);
    assert_eq!(
        counters(&setup.render_state),
        (p0, c0),
        "idle frames upload nothing"
    );
    assert_eq!(
        labels_at(setup.harness.state()),
        before,
        "idle frames neither reclassify nor recolour"
    );

    let recolours = setup.harness.state().active_document().unwrap().recolours;
    setup.harness.state_mut().settings.normal_threshold = 0.7;
    setup.harness.step();
    let bench = setup.harness.state();
    assert!(!bench.busy(), "a threshold change needs no background job");
    let doc = bench.active_document().unwrap();
    let features = &doc.computed.as_ref().unwrap().features;
    let expected = classify(
        features,
        &Thresholds {
            normal: 0.7,
            variance: bench.settings.variance_threshold,
        },
    )
    .unwrap();
    assert_eq!(
        doc.labels.as_ref().unwrap().texture_count,
        expected.texture_count
    );
    // Only the points whose label changed were coloured again, and the colours are those a
    // whole recolour gives.
    assert_eq!(
        doc.recolours,
        Recolours {
            changed_labels: recolours.changed_labels + 1,
            ..recolours
        },
        "a threshold change recolours the changed labels only"
    );
    let computed = doc.computed.as_ref().unwrap();
    let inputs = ColourInputs {
        cloud: &doc.cloud,
        features: Some(features),
        labels: doc.labels.as_ref(),
        kept: computed.kept.as_deref(),
        show_excluded: bench.settings.show_excluded,
        variance_range: computed.variance_range,
    };
    let whole = colouring::colours(bench.settings.colour_mode, &inputs);
    assert!(doc.colours.as_ref().unwrap().0.colours[..] == whole[..]);
    assert_eq!(
        doc.coloured_labels.as_ref().map(|(_, shown)| &shown[..]),
        Some(&expected.texture[..]),
        "the labels the colours show"
    );
    // The frame that made the change drew it: its colours went up in that frame, once.
    let (p1, c1) = counters(&setup.render_state);
    assert_eq!(p1, p0, "a recolour does not re-upload positions");
    assert_eq!(c1, c0 + 1, "the new colours are uploaded in the same frame");
    setup.harness.run_steps(3);
    assert_eq!(counters(&setup.render_state), (p1, c1), "and only once");
}

#[test]
fn idle_frames_upload_nothing_and_a_threshold_change_uploads_colours_only() {
    let mut setup = harness_with(Workbench::open_demo, true);
    assert_idle_frames_are_free_and_a_threshold_change_is_one_recolour(&mut setup);
}

#[test]
fn a_million_point_cloud_keeps_idle_frames_free_and_recolours_in_one_frame() {
    // 1000 × 1000 points 1 mm apart, saved as binary PLY and opened like any file.
    let cloud = tactile_core::demo::wavy_sheet(1000, 0.001);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sheet.ply");
    tactile_core::io::save(&cloud, &path).unwrap();
    let mut setup = harness_with(
        |bench| {
            // About ten neighbours a point: the test is about frames, not the features.
            bench.settings.radius_m = 0.0018;
            bench.open_path(&path);
        },
        true,
    );
    let doc = setup.harness.state().active_document().unwrap();
    assert_eq!(doc.cloud.len(), 1_000_000);
    assert!(doc.labels.is_some(), "the sheet was processed");
    assert_idle_frames_are_free_and_a_threshold_change_is_one_recolour(&mut setup);
}

#[test]
fn main_view_snapshot_matches_and_fails_when_the_points_vanish() {
    let mut setup = demo_harness();
    let h = &mut setup.harness;
    // Compute times in the status bar change from run to run.
    h.mask(egui::Rect::from_min_max(
        egui::pos2(0.0, SIZE.y - 30.0),
        egui::pos2(SIZE.x, SIZE.y),
    ));
    // Lavapipe's output moves with the CPU it runs on (which of two splats of equal depth wins
    // a pixel, the grid's anti-aliased edges): the tolerance covers that, and is far below the
    // some 100,000 pixels that change when the points vanish, which the second half checks.
    let max_failed_pixels = 2_500;
    let options = SnapshotOptions::new()
        .threshold(1.0)
        .max_failed_pixels(max_failed_pixels);
    h.snapshot_options("main_view", &options);
    if std::env::var_os("UPDATE_SNAPSHOTS").is_some() {
        return;
    }
    h.state_mut().settings.point_size_px = 0.0;
    h.run_steps(2);
    match h.try_snapshot_options("main_view", &options) {
        Err(egui_kittest::SnapshotError::Diff { diff, .. }) => assert!(
            diff > 4 * max_failed_pixels as i32,
            "the points vanished, yet only {diff} pixels failed: the tolerance hides them"
        ),
        other => panic!("the snapshot must fail by its pixels when the points vanish: {other:?}"),
    }
}

#[test]
fn scrubbing_the_timeline_moves_the_fingertips_and_contacts_appear() {
    let recording = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../assets/recordings/demo_5_fingers.csv");
    let mut setup = harness_with(
        |bench| {
            bench.open_demo();
            bench.open_recording(&recording);
        },
        false,
    );
    let h = &mut setup.harness;
    assert!(h.state().errors.is_empty(), "{:?}", h.state().errors);
    let tips = |h: &Harness<'static, Workbench>| h.state().hand.as_ref().unwrap().tips_cloud();
    let slider = h.get(by().role(Role::Slider).label("Time (s)"));
    slider.set_value_accesskit(0.0);
    h.step();
    let open = tips(h);
    assert_eq!(h.state().hand.as_ref().unwrap().playback.time_s, 0.0);
    h.get(by().role(Role::Slider).label("Time (s)"))
        .set_value_accesskit(2.0);
    h.step();
    let closed = tips(h);
    assert_eq!(open.len(), 5);
    let moved: Vec<f64> = open
        .iter()
        .zip(&closed)
        .map(|((_, a), (_, b))| (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt())
        .collect();
    assert!(
        moved.iter().filter(|d| **d > 0.005).count() >= 4,
        "fingertips moved {moved:?}"
    );
    // The contacts were found in the background and their readouts are shown.
    settle(h);
    let hand = h.state().hand.as_ref().unwrap();
    assert!(
        hand.contacts.found.len() >= 3,
        "{} contacts",
        hand.contacts.found.len()
    );
    h.get_by_label("index: touching since 2.00 s");
    // Scrubbing pauses playback.
    assert!(!h.state().hand.as_ref().unwrap().playback.playing);
}

#[test]
fn a_bad_recording_is_reported_and_the_hand_keeps_its_state() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.csv");
    std::fs::write(
        &bad,
        "# tactile-recording: 1\n# units: rad\n# hand: right\n# fingers: 2\ntime_s,31\n0,0\n",
    )
    .unwrap();
    let mut setup = demo_harness();
    let h = &mut setup.harness;
    h.state_mut().open_recording(&bad);
    h.step();
    let bench = h.state();
    assert_eq!(bench.errors.len(), 1);
    assert!(
        bench.errors[0].source.contains("bad.csv")
            && bench.errors[0].message.contains("wrist_adduction"),
        "{:?}",
        bench.errors
    );
    assert!(bench.hand.as_ref().unwrap().playback.recording.is_none());
}

#[test]
fn manual_poses_key_into_a_new_recording_that_saves_and_replays() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("keyed.csv");
    let mut setup = demo_harness();
    let h = &mut setup.harness;
    h.get_by_label("Key pose").click();
    h.step();
    h.get(by().role(Role::Slider).label("index_flexion (36)"))
        .set_value_accesskit(1.2);
    h.step();
    h.get_by_label("Key pose").click();
    h.step();
    assert_eq!(h.state().hand.as_ref().unwrap().posing.keyed.len(), 2);
    h.state_mut().panels.hand.save_path = out.display().to_string();
    h.get_by_label("Save keyed recording").click();
    h.step();
    h.step();
    let bench = h.state();
    assert!(bench.errors.is_empty(), "{:?}", bench.errors);
    let saved = tactile_core::hand::recording::Recording::load(&out).unwrap();
    assert_eq!(saved.samples.len(), 2);
    assert_eq!(saved.samples[1].actuators[5], 1.2);
    // The wrist did not move between the keys: it is written once, in the metadata.
    assert!(!saved.has_moving_wrist());
    // It is now the recording being played.
    let hand = bench.hand.as_ref().unwrap();
    assert_eq!(
        hand.playback.recording.as_ref().map(|(p, _)| p.clone()),
        Some(out)
    );

    // Keys with the wrist moved between them record its motion, an approach.
    let hand = h.state_mut().hand.as_mut().unwrap();
    hand.apply(HandCommand::ToManual);
    hand.apply(HandCommand::ClearKeys);
    let mut wrist = hand.posing.wrist;
    hand.key_pose();
    wrist.xyz[0] += 0.1;
    hand.apply(HandCommand::Wrist(wrist));
    hand.key_pose();
    let moving = hand.keyed_recording("demo").unwrap();
    assert!(moving.has_moving_wrist());
    assert_eq!(moving.samples[1].wrist, Some(wrist));
    assert_eq!(moving.metadata.t_cloud_wrist, wrist);
    let halfway = moving.wrist_at(moving.samples[1].time_s / 2.0);
    assert!((halfway.xyz[0] - (wrist.xyz[0] - 0.05)).abs() < 1e-12);
}

/// A file dropped on the window, as winit would deliver it.
#[derive(Debug)]
struct Dropped(std::path::PathBuf);

impl egui::DroppedFile for Dropped {
    fn path(&self) -> &std::path::Path {
        &self.0
    }

    fn bytes(&self) -> Result<Vec<u8>, String> {
        std::fs::read(&self.0).map_err(|e| e.to_string())
    }
}

#[test]
fn files_dropped_on_the_window_open_clouds_and_recordings() {
    let dir = tempfile::tempdir().unwrap();
    let cloud = dir.path().join("dropped.ply");
    tactile_core::io::save(&tactile_core::demo::demo_cloud(), &cloud).unwrap();
    let recording = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../assets/recordings/demo_2_fingers.csv");
    let mut setup = demo_harness();
    let h = &mut setup.harness;
    h.input_mut()
        .dropped_files
        .push(std::sync::Arc::new(Dropped(cloud)));
    h.input_mut()
        .dropped_files
        .push(std::sync::Arc::new(Dropped(recording)));
    h.step();
    settle(h);
    let bench = h.state();
    assert!(bench.errors.is_empty(), "{:?}", bench.errors);
    assert_eq!(bench.documents.len(), 2);
    assert_eq!(bench.active_document().unwrap().name, "dropped.ply");
    let hand = bench.hand.as_ref().unwrap();
    assert!(
        hand.playback
            .recording
            .as_ref()
            .is_some_and(|(p, _)| p.ends_with("demo_2_fingers.csv"))
    );
    assert!(!hand.contacts.found.is_empty());
}

#[test]
fn measured_fingertips_show_the_localization_error() {
    use tactile_core::hand::recording::{HandSide, Recording};
    use tactile_core::hand::{ActuatorMap, Finger, forward};
    let source = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../assets/recordings/demo_2_fingers.csv");
    let mut recording = Recording::load(&source).unwrap();
    let model = tactile_core::hand::bundled::rh8d(HandSide::Right).unwrap();
    let map = ActuatorMap::for_model(&model).unwrap();
    // "Measured" tips 3 mm off the model's along x, at every sample.
    for sample in &mut recording.samples {
        let v = map
            .joint_values(&model, &sample.actuators, recording.metadata.units)
            .unwrap();
        let poses = forward(&model, &v);
        for finger in [Finger::Thumb, Finger::Index] {
            let t = poses[finger.fingertip_link(&model).unwrap()].translation;
            sample.measured.insert(finger, [t[0] + 0.003, t[1], t[2]]);
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("measured.csv");
    recording.save(&path).unwrap();
    let mut setup = harness_with(
        |bench| {
            bench.open_demo();
            bench.open_recording(&path);
        },
        false,
    );
    let h = &mut setup.harness;
    assert!(h.state().errors.is_empty(), "{:?}", h.state().errors);
    h.get_by_label("Localization error");
    h.get_by_label("RMSE");
    assert_eq!(
        h.get_all_by_label("3.0 mm").count(),
        3,
        "thumb, index and the RMSE"
    );
}
