//! The workflows a person runs in the workbench, driven as they drive them: clicks, drags and
//! typing through egui_kittest, with time passing between frames and no input where a person
//! would just watch.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT, Queryable, by};
use tactile_workbench::Workbench;

mod common;
use common::settle;

fn sample(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../assets/recordings")
        .join(name)
}

fn demo_with(recording: &str) -> Harness<'static, Workbench> {
    let recording = sample(recording);
    let (mut h, _) = common::harness(
        move |bench| {
            bench.open_demo();
            bench.open_recording(&recording);
        },
        false,
    );
    assert!(h.state().errors.is_empty(), "{:?}", h.state().errors);
    h.step();
    h
}

fn time_s(h: &Harness<'static, Workbench>) -> f64 {
    h.state().hand.as_ref().unwrap().playback.time_s
}

fn playing(h: &Harness<'static, Workbench>) -> bool {
    h.state().hand.as_ref().unwrap().playback.playing
}

/// Contacts whose first touch lies at or before the playback time: the markers drawn.
fn shown_contacts(h: &Harness<'static, Workbench>) -> usize {
    let hand = h.state().hand.as_ref().unwrap();
    hand.contacts
        .found
        .iter()
        .filter(|c| c.contact.time_s <= hand.playback.time_s + 1e-9)
        .count()
}

/// The demo scene on a machine with no desktop file dialog; the in-app one starts in `dir`.
fn demo_without_desktop_dialogs(dir: &Path) -> Harness<'static, Workbench> {
    let dir = dir.to_path_buf();
    common::harness(
        move |bench| {
            bench.dialogs.native = false;
            bench.dialogs.last_dir = Some(dir);
            bench.open_demo();
        },
        false,
    )
    .0
}

/// The texts on screen (labels and values) that contain `needle`.
fn texts(h: &Harness<'static, Workbench>, needle: &str) -> Vec<String> {
    h.get_all_by_label_contains(needle)
        .filter_map(|n| {
            let node = n.accesskit_node();
            node.value().or(node.label())
        })
        .filter(|t| t.contains(needle))
        .collect()
}

/// Replaces the text of the entry labelled `label` by `text` and presses Enter, as a person
/// does: click, select all, type.
fn type_into(h: &mut Harness<'static, Workbench>, label: &str, text: &str) {
    let field = h.get(by().role(Role::TextInput).label(label));
    field.click();
    h.step();
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    h.step();
    h.get(by().role(Role::TextInput).label(label))
        .type_text(text);
    h.step();
    h.key_press(egui::Key::Enter);
    h.step();
    h.step();
}

#[test]
fn a_recording_plays_by_itself_to_the_end_and_the_hand_and_contacts_follow() {
    let mut h = demo_with("demo_5_fingers.csv");
    // Opened playing: the button offers Pause.
    assert!(playing(&h));
    h.get_by_label("Pause").click();
    h.run_steps(2);
    assert!(!playing(&h));
    h.get_by_label("Play");
    // Back to the start by scrubbing, loop off, then Play and only watch.
    h.get(by().role(Role::Slider).label("Time (s)"))
        .set_value_accesskit(0.0);
    h.step();
    h.get_by_label("Loop").click();
    h.step();
    assert!(!h.state().hand.as_ref().unwrap().playback.looping);
    settle(&mut h);
    assert_eq!(time_s(&h), 0.0, "a paused timeline stays where it is");
    let end = h.state().hand.as_ref().unwrap().duration_s();
    let tips_at_start = h.state().hand.as_ref().unwrap().tips_cloud();
    assert_eq!(shown_contacts(&h), 0);
    h.get_by_label("Play").click();
    h.run_steps(2);
    h.get_by_label("Pause");
    let mut times = vec![time_s(&h)];
    let mut contacts = vec![shown_contacts(&h)];
    for _ in 0..200 {
        h.step();
        times.push(time_s(&h));
        contacts.push(shown_contacts(&h));
        if !playing(&h) {
            break;
        }
    }
    assert!(
        times.windows(2).all(|w| w[1] > w[0] || w[1] == end),
        "time advances every frame: {times:?}"
    );
    assert_eq!(*times.last().unwrap(), end, "it plays to the end");
    assert!(!playing(&h), "and stops there without looping");
    h.step();
    h.get_by_label("Play");
    assert!(
        contacts.windows(2).all(|w| w[1] >= w[0]) && *contacts.last().unwrap() >= 4,
        "contacts appear as the grasp closes: {contacts:?}"
    );
    let tips_at_end = h.state().hand.as_ref().unwrap().tips_cloud();
    let moved = tips_at_start
        .iter()
        .zip(&tips_at_end)
        .filter(|((_, a), (_, b))| (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>() > 1e-5)
        .count();
    assert!(moved >= 4, "the fingers closed: {moved} moved");
}

#[test]
fn playback_goes_on_while_the_view_orbits_and_loops_at_the_end() {
    let mut h = demo_with("demo_2_fingers.csv");
    let view = h.state().panels.view.view_rect.unwrap();
    let camera = h.state().active_document().unwrap().camera;
    let mut times = vec![time_s(&h)];
    h.drag_at(view.center());
    for k in 1..=10 {
        h.step();
        times.push(time_s(&h));
        h.hover_at(view.center() + egui::vec2(8.0 * k as f32, 2.0 * k as f32));
    }
    h.drop_at(view.center() + egui::vec2(90.0, 20.0));
    h.step();
    assert!(playing(&h), "orbiting does not pause");
    assert!(
        times.windows(2).all(|w| w[0] != w[1]),
        "time went on during the orbit: {times:?}"
    );
    assert_ne!(
        h.state().active_document().unwrap().camera,
        camera,
        "the view orbited"
    );
    // Looping (the default): it never stops, and wraps to the start.
    let mut wrapped = false;
    let mut last = time_s(&h);
    for _ in 0..60 {
        h.step();
        let t = time_s(&h);
        wrapped |= t < last;
        last = t;
    }
    assert!(playing(&h) && wrapped, "a looping recording starts again");
}

#[test]
fn dragging_the_timeline_pauses_and_moves_the_hand() {
    let mut h = demo_with("demo_5_fingers.csv");
    let rect = h.get(by().role(Role::Slider).label("Time (s)")).rect();
    h.drag_at(rect.left_center() + egui::vec2(4.0, 0.0));
    h.step();
    h.drop_at(rect.center());
    h.step();
    assert!(!playing(&h));
    let t = time_s(&h);
    let end = h.state().hand.as_ref().unwrap().duration_s();
    assert!(t > 0.2 * end && t < 0.8 * end, "scrubbed to {t} of {end}");
    h.run_steps(5);
    assert_eq!(time_s(&h), t, "paused after the scrub");
}

#[test]
fn every_finger_is_listed_touching_or_not() {
    let mut h = demo_with("demo_5_fingers.csv");
    h.get(by().role(Role::Slider).label("Time (s)"))
        .set_value_accesskit(h.state().hand.as_ref().unwrap().duration_s());
    settle(&mut h);
    let hand = h.state().hand.as_ref().unwrap();
    assert_eq!(
        hand.contacts.found.len() + hand.contacts.misses.len(),
        5,
        "five fingers, each touching or missing"
    );
    for finger in tactile_core::hand::FINGERS {
        let name = finger.name();
        let touching = h
            .query_by_label_contains(&format!("{name}: touching since"))
            .is_some();
        let missing = h
            .query_by_label_contains(&format!("{name}: no contact, closest gap"))
            .is_some();
        assert!(touching ^ missing, "{name} is listed once");
    }
    for miss in &h.state().hand.as_ref().unwrap().contacts.misses {
        assert!(
            miss.closest_gap_m > 0.0,
            "{}: {}",
            miss.tip,
            miss.closest_gap_m
        );
    }
}

#[test]
fn the_crop_box_keeps_the_contact_readouts() {
    let mut h = demo_with("demo_5_fingers.csv");
    h.get(by().role(Role::Slider).label("Time (s)"))
        .set_value_accesskit(h.state().hand.as_ref().unwrap().duration_s());
    settle(&mut h);
    let figures = |h: &Harness<'static, Workbench>| {
        let mut shown = texts(h, " pts");
        shown.extend(texts(h, "abs_ny 0."));
        shown.extend(texts(h, "variance "));
        shown
    };
    let without = figures(&h);
    assert!(!without.is_empty());
    // Switching the crop on starts from the cloud's bounds: every point stays.
    h.get_by_label("Pass-through crop").click();
    h.step();
    settle(&mut h);
    assert!(h.state().settings.crop.enabled);
    let with = figures(&h);
    assert_eq!(
        with, without,
        "the readouts are the same with a crop keeping every point"
    );
    assert!(with.iter().all(|l| !l.contains('—')), "{with:?}");
}

#[test]
fn the_radius_entry_applies_any_valid_value_and_explains_a_bad_one() {
    let (mut h, _) = common::harness(Workbench::open_demo, false);
    type_into(&mut h, "Radius (m)", "2");
    settle(&mut h);
    assert_eq!(
        h.state().settings.radius_m,
        2.0,
        "not clamped to the slider's end"
    );
    let computed = h
        .state()
        .active_document()
        .unwrap()
        .computed
        .as_ref()
        .unwrap();
    assert_eq!(computed.key.radius_m, 2.0);
    // Nonsense is refused with its reason, and nothing changes.
    type_into(&mut h, "Radius (m)", "abc");
    h.step();
    h.get_by_label("'abc' is not a number");
    assert_eq!(h.state().settings.radius_m, 2.0);
    type_into(&mut h, "Normal threshold", "1.5");
    h.step();
    assert!(
        texts(&h, "1.5")
            .iter()
            .any(|t| t.contains("normal threshold must be")),
        "the normal threshold's error is shown: {:?}",
        texts(&h, "1.5")
    );
    assert_eq!(h.state().settings.normal_threshold, 0.15);
    // Paper defaults: the values in effect, and no stale message.
    h.get_by_label("Paper defaults").click();
    h.step();
    h.step();
    assert!(h.query_by_label("'abc' is not a number").is_none());
    assert!(h.query_by_label_contains("1.5").is_none());
    assert_eq!(h.state().settings.radius_m, 0.05);
    let shown = h
        .get(by().role(Role::TextInput).label("Radius (m)"))
        .value()
        .unwrap_or_default();
    assert_eq!(shown, "0.05");
}

#[test]
fn a_histogram_drag_lands_on_a_rounded_threshold() {
    let (mut h, _) = common::harness(Workbench::open_demo, false);
    let label = h
        .get_by_label("abs_ny (drag to set the normal threshold)")
        .rect();
    let y = label.max.y + 50.0;
    h.drag_at(egui::pos2(label.min.x + 133.3, y));
    h.step();
    h.drop_at(egui::pos2(label.min.x + 171.7, y));
    h.step();
    let t = h.state().settings.normal_threshold;
    assert_eq!(t, format!("{t:.3}").parse::<f64>().unwrap(), "{t}");
    let shown = h
        .get(by().role(Role::TextInput).label("Normal threshold"))
        .value()
        .unwrap_or_default();
    assert!(shown.len() <= 5, "the entry shows {shown}");
}

#[test]
fn many_errors_collapse_into_a_counted_list_and_never_move_the_view() {
    let (mut h, _) = common::harness(Workbench::open_demo, false);
    let view = h.state().panels.view.view_rect.unwrap();
    let dir = tempfile::tempdir().unwrap();
    for k in 0..5 {
        let bad = dir.path().join(format!("bad{k}.pcd"));
        std::fs::write(&bad, b"# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\n").unwrap();
        h.state_mut().open_path(&bad);
    }
    settle(&mut h);
    assert_eq!(h.state().errors.len(), 5);
    assert_eq!(
        h.state().panels.view.view_rect.unwrap(),
        view,
        "the view did not move"
    );
    h.get_by_label("5 errors");
    h.get_by_label("3 older");
    // The newest banner names its file once and gives the whole reason.
    let newest = h.state().errors.last().unwrap().clone();
    let text = newest.text();
    assert_eq!(text.matches(&newest.source).count(), 1, "{text}");
    assert!(text.ends_with("no DATA line"), "{text}");
    h.get_by_label(&text);
    h.get_by_label("Dismiss all").click();
    h.step();
    h.step();
    assert!(h.state().errors.is_empty());
    assert_eq!(h.state().panels.view.view_rect.unwrap(), view);
}

#[test]
fn file_open_works_without_a_desktop_dialog() {
    let dir = tempfile::tempdir().unwrap();
    let cloud = dir.path().join("picked.ply");
    tactile_core::io::save(&tactile_core::demo::demo_cloud(), &cloud).unwrap();
    let mut h = demo_without_desktop_dialogs(dir.path());
    h.get_by_label("File").click();
    h.run_steps(2);
    h.get_by_label_contains("Open…").click();
    // The workbench's own browser lists the folder.
    h.run_steps(6);
    assert!(h.state().dialogs.is_open());
    let entry = h.get_by_label_contains("picked.ply");
    entry.click();
    h.step();
    h.get_by_label("Open").click();
    h.step();
    settle(&mut h);
    let bench = h.state();
    assert!(bench.errors.is_empty(), "{:?}", bench.errors);
    assert_eq!(bench.active_document().unwrap().name, "picked.ply");
}

#[test]
fn the_labelled_cloud_exports_from_the_file_menu_equal_to_the_cli() {
    use tactile_core::texture::{FeatureParams, Thresholds, classify, compute_features};
    let dir = tempfile::tempdir().unwrap();
    let mut h = demo_without_desktop_dialogs(dir.path());
    type_into(&mut h, "Normal threshold", "0.2");
    settle(&mut h);
    // The dialog proposes a name after the cloud; saving writes it atomically.
    export(&mut h, "Labelled cloud…");
    let out = dir.path().join("demo_labelled.ply");
    settle(&mut h);
    assert!(h.state().errors.is_empty(), "{:?}", h.state().errors);
    let written = std::fs::read(&out).expect("the labelled cloud was written");
    let cloud = tactile_core::demo::demo_cloud();
    let features = compute_features(&cloud, &FeatureParams::default(), Default::default()).unwrap();
    let labels = classify(
        &features,
        &Thresholds {
            normal: 0.2,
            variance: 0.002,
        },
    )
    .unwrap();
    let expected = tactile_core::texture::export::labelled_ply(&cloud, &features, &labels).unwrap();
    assert_eq!(written, expected, "the same bytes as tactile extract --out");
    let note = h.state().notes.last().cloned().unwrap_or_default();
    assert!(note.contains("demo_labelled.ply"), "{note}");
    h.get_by_label(&note);

    // The texture points alone, with the same properties.
    export(&mut h, "Texture points…");
    settle(&mut h);
    let texture = tactile_core::io::load(&dir.path().join("demo_texture.ply")).unwrap();
    assert_eq!(texture.len(), labels.texture_count);
    assert!(
        texture
            .scalar("texture")
            .unwrap()
            .values
            .iter()
            .all(|&t| t == 1.0)
    );

    // The parameters, as a preset that loads again.
    export(&mut h, "Parameters…");
    settle(&mut h);
    let preset = tactile_core::dataset::Preset::load(&dir.path().join("demo_preset.toml")).unwrap();
    assert_eq!(preset.normal_threshold, 0.2);
    assert_eq!(preset.radius_m, 0.05);
}

/// File ▸ Export ▸ `item`, then Save in the workbench's dialog with the name it proposes.
fn export(h: &mut Harness<'static, Workbench>, item: &str) {
    h.get_by_label("File").click();
    h.run_steps(2);
    h.get_by_label("Export").hover();
    h.run_steps(2);
    h.get_by_label_contains(item).click();
    h.run_steps(4);
    h.get_by_label("Save").click();
    h.step();
}

#[test]
fn the_panels_keep_their_widths_across_colour_modes_and_hovering() {
    let (mut h, _) = common::harness(Workbench::open_demo, true);
    let view = h.state().panels.view.view_rect.unwrap();
    for mode in tactile_workbench::colouring::ColourMode::ALL {
        h.get_by_label("View").click();
        h.run_steps(2);
        h.get_by_label(mode.label()).click();
        h.run_steps(3);
        assert_eq!(h.state().settings.colour_mode, mode);
        assert_eq!(
            h.state().panels.view.view_rect.unwrap(),
            view,
            "{}",
            mode.label()
        );
    }
    // Hovering points fills the inspector; the view stays put.
    let mut hovered = 0;
    for k in 0..8 {
        h.hover_at(view.center() + egui::vec2(-80.0 + 20.0 * k as f32, 40.0));
        h.run_steps(3);
        hovered += usize::from(h.state().panels.view.hovered.is_some());
        assert_eq!(h.state().panels.view.view_rect.unwrap(), view, "hover {k}");
    }
    assert!(hovered > 0, "points were hovered");
}

/// The demo with a point on the cup pinned by a click; the view's rectangle.
fn demo_with_a_pinned_point() -> (Harness<'static, Workbench>, egui::Rect) {
    let (mut h, _) = common::harness(Workbench::open_demo, true);
    let view = h.state().panels.view.view_rect.unwrap();
    let pos = view.center() + egui::vec2(0.0, 40.0);
    h.hover_at(pos);
    h.run_steps(6);
    h.drag_at(pos);
    h.step();
    h.drop_at(pos);
    h.run_steps(3);
    assert!(h.state().panels.view.selected.is_some());
    (h, view)
}

#[test]
fn escape_unpins_a_point() {
    let (mut h, _) = demo_with_a_pinned_point();
    h.key_press(egui::Key::Escape);
    h.run_steps(2);
    assert_eq!(h.state().panels.view.selected, None);
}

#[test]
fn exports_and_view_only_frames_show_no_view_buttons() {
    let (mut h, _) = common::harness(Workbench::open_demo, false);
    h.get_by_label("Fit (F)");
    h.state_mut().chrome = false;
    h.run_steps(2);
    assert!(h.query_by_label("Fit (F)").is_none());
    assert!(h.query_by_label("Front").is_none());
}

#[test]
fn the_hand_enabled_by_hand_appears_beside_the_cloud_and_in_view() {
    let (mut h, _) = common::harness(Workbench::open_demo, false);
    h.get_by_label("Hand").click();
    h.run_steps(3);
    let bench = h.state();
    let hand = bench.hand.as_ref().unwrap();
    assert!(hand.display.visible);
    assert_ne!(
        hand.posing.wrist,
        Default::default(),
        "not left at the origin"
    );
    let doc = bench.active_document().unwrap();
    let b = doc.cloud.bounds().unwrap();
    let (hmin, hmax) = hand.bounds().unwrap();
    // Beside the cloud: the boxes touch or nearly.
    let gap = (0..3)
        .map(|k| (b.min[k] - hmax[k]).max(hmin[k] - b.max[k]).max(0.0))
        .fold(0.0f32, f32::max);
    assert!(gap < 0.05, "the hand is {gap} m from the cloud");
    // And framed with it.
    let view = bench.panels.view.view_rect.unwrap();
    let size = glam::Vec2::new(view.width(), view.height());
    for corner in [hmin, hmax, b.min, b.max] {
        let p = doc.camera.project(glam::Vec3::from(corner), size).unwrap();
        assert!(
            p.x >= -1.0 && p.y >= -1.0 && p.x <= size.x + 1.0 && p.y <= size.y + 1.0,
            "{corner:?} projects to {p}"
        );
    }
}

#[test]
fn a_recording_made_for_another_cloud_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let other = dir.path().join("other.ply");
    tactile_core::io::save(&tactile_core::demo::demo_cloud(), &other).unwrap();
    let mut h = demo_with("demo_2_fingers.csv");
    assert!(h.query_by_label_contains("recorded over").is_none());
    h.state_mut().open_path(&other);
    settle(&mut h);
    h.get_by_label("Warning: recorded over demo.ply, shown over other.ply");
}

#[test]
fn fit_hand_before_the_cloud_arrives_frames_the_hand_once_it_does() {
    let recording = sample("demo_5_fingers.csv");
    let (h, _) = common::harness(
        move |bench| {
            bench.open_demo();
            bench.open_recording(&recording);
            bench.fit_to_hand();
        },
        false,
    );
    let bench = h.state();
    let (min, max) = bench.hand.as_ref().unwrap().bounds().unwrap();
    let camera = bench.active_document().unwrap().camera;
    let centre: [f32; 3] = std::array::from_fn(|k| (min[k] + max[k]) / 2.0);
    let hand_extent = (0..3)
        .map(|k| (max[k] - min[k]).powi(2))
        .sum::<f32>()
        .sqrt();
    let cloud_extent = {
        let b = bench.active_document().unwrap().cloud.bounds().unwrap();
        let s = b.size();
        (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt()
    };
    let off = (0..3)
        .map(|k| (camera.target[k] - centre[k]).powi(2))
        .sum::<f32>()
        .sqrt();
    assert!(
        off < 0.1 * hand_extent,
        "target {off} m from the hand's centre"
    );
    assert!(hand_extent < cloud_extent, "the hand is the smaller frame");
    assert!(!bench.fit_hand_pending);
}

#[test]
fn framing_the_hand_looks_from_the_direction_asked_for() {
    let recording = sample("hand_cup_3_fingers.csv");
    let (h, _) = common::harness(
        move |bench| {
            bench.open_demo_scene(tactile_core::demo::DemoKind::HandCup);
            bench.open_recording(&recording);
            bench.hand_view_rad = Some((180f32.to_radians(), 35f32.to_radians()));
            bench.fit_to_hand();
        },
        false,
    );
    let bench = h.state();
    let camera = bench.active_document().unwrap().camera;
    assert!((camera.yaw_rad - std::f32::consts::PI).abs() < 1e-6);
    assert!((camera.pitch_rad - 35f32.to_radians()).abs() < 1e-6);
    // Framed on the hand: the eye is behind it, looking from −Z and above.
    let eye = camera.eye();
    let (min, max) = bench.hand.as_ref().unwrap().bounds().unwrap();
    let centre = glam::Vec3::from(std::array::from_fn(|k| (min[k] + max[k]) / 2.0));
    let towards_eye = (eye - centre).normalize();
    assert!(towards_eye.z < -0.7 && towards_eye.y > 0.5, "{towards_eye}");
}

#[test]
fn a_computation_finishes_for_a_tab_left_while_it_ran() {
    let dir = tempfile::tempdir().unwrap();
    let other = dir.path().join("other.ply");
    tactile_core::io::save(&tactile_core::demo::demo_cloud(), &other).unwrap();
    let (mut h, _) = common::harness(
        |bench| {
            bench.open_demo();
            bench.open_path(&other);
        },
        false,
    );
    assert_eq!(h.state().active_document().unwrap().name, "other.ply");
    // A new radius starts other.ply's job; the user turns to the demo's tab at once.
    h.state_mut().settings.radius_m = 0.03;
    h.step();
    h.get_by_label("demo scene").click();
    settle(&mut h);
    let bench = h.state();
    assert!(!bench.busy(), "still running: {:?}", bench.running());
    let left = bench
        .documents
        .iter()
        .find(|d| d.name == "other.ply")
        .unwrap();
    assert_eq!(left.computed.as_ref().unwrap().key.radius_m, 0.03);
}

#[test]
fn playback_follows_the_chosen_speed() {
    let mut h = demo_with("demo_5_fingers.csv");
    h.get(by().role(Role::Slider).label("Time (s)"))
        .set_value_accesskit(0.0);
    h.run_steps(2);
    let step_s = |h: &mut Harness<'static, Workbench>| {
        let a = time_s(h);
        h.step();
        time_s(h) - a
    };
    h.get_by_label("Play").click();
    h.run_steps(2);
    let normal = step_s(&mut h);
    h.get(by().role(Role::ComboBox).label("Speed")).click();
    h.run_steps(2);
    h.get_by_label("0.5×").click();
    h.run_steps(2);
    assert!(playing(&h), "changing the speed does not pause");
    let half = step_s(&mut h);
    assert!(normal > 0.0);
    assert!(
        (half / normal - 0.5).abs() < 1e-6,
        "{half} against {normal}"
    );
}

#[test]
fn a_click_on_empty_space_unpins_a_point() {
    let (mut h, view) = demo_with_a_pinned_point();
    // The view's top right corner shows only background.
    let empty = view.right_top() + egui::vec2(-30.0, 60.0);
    h.hover_at(empty);
    h.run_steps(6);
    assert_eq!(h.state().panels.view.hovered, None);
    h.drag_at(empty);
    h.step();
    h.drop_at(empty);
    h.run_steps(3);
    assert_eq!(h.state().panels.view.selected, None);
}

#[test]
fn the_cloud_opened_last_is_the_active_one_whichever_loads_first() {
    let dir = tempfile::tempdir().unwrap();
    let big = dir.path().join("big.ply");
    let small = dir.path().join("small.ply");
    tactile_core::io::save(&tactile_core::demo::wavy_sheet(700, 0.001), &big).unwrap();
    tactile_core::io::save(&tactile_core::demo::demo_cloud(), &small).unwrap();
    let (h, _) = common::harness(
        |bench| {
            bench.open_path(&big);
            bench.open_path(&small);
        },
        false,
    );
    let bench = h.state();
    assert_eq!(bench.documents.len(), 2);
    assert_eq!(bench.active_document().unwrap().name, "small.ply");
}

/// A cloud in millimetres: the status bar says it looks like millimetres; File ▸ Cloud units ▸
/// millimetres reads it again in metres, in the same tab, and the next cloud opens in them too.
#[test]
fn a_millimetre_cloud_is_read_again_in_the_units_chosen() {
    let dir = tempfile::tempdir().unwrap();
    let mm = dir.path().join("demo_mm.ply");
    let demo = tactile_core::demo::demo_cloud();
    let metres_diagonal = demo.bounds().unwrap().diagonal();
    tactile_core::io::save(&demo.scaled(1000.0).unwrap(), &mm).unwrap();
    let open = mm.clone();
    let (mut h, _) = common::harness(move |bench| bench.open_path(&open), false);
    let bench = h.state();
    assert!(
        bench
            .notes
            .iter()
            .any(|n| n.contains("looks like millimetres")),
        "{:?}",
        bench.notes
    );
    let diagonal = |h: &Harness<'static, Workbench>| {
        h.state()
            .active_document()
            .unwrap()
            .cloud
            .bounds()
            .unwrap()
            .diagonal()
    };
    assert!((diagonal(&h) / metres_diagonal - 1000.0).abs() < 1e-3);
    h.get_by_label("File").click();
    h.run_steps(2);
    h.get_by_label("Cloud units").click();
    h.run_steps(3);
    h.get_by_label("millimetres").click();
    h.step();
    settle(&mut h);
    let bench = h.state();
    assert!(bench.errors.is_empty(), "{:?}", bench.errors);
    assert_eq!(bench.settings.open_scale, 0.001);
    assert_eq!(bench.documents.len(), 1, "read again in its own tab");
    assert!((diagonal(&h) / metres_diagonal - 1.0).abs() < 1e-5);
    assert!(
        h.state().active_document().unwrap().labels.is_some(),
        "and processed at the paper's radius"
    );
}

#[test]
fn file_demo_scenes_opens_the_hand_sized_cup_with_its_parameters() {
    let mut h = common::harness(Workbench::open_demo, false).0;
    settle(&mut h);
    h.get_by_label("File").click();
    h.run_steps(2);
    h.get_by_label("Demo scenes").click();
    h.run_steps(3);
    h.get_by_label("Hand-sized cup, knurled wall (metres)")
        .click();
    h.step();
    settle(&mut h);
    let bench = h.state();
    assert!(bench.errors.is_empty(), "{:?}", bench.errors);
    assert_eq!(bench.documents.len(), 2, "in a tab of its own");
    let doc = bench.active_document().unwrap();
    assert_eq!(doc.name, "hand-sized cup");
    assert_eq!(doc.demo, Some(tactile_core::demo::DemoKind::HandCup));
    assert_eq!(bench.settings.radius_m, 0.004);
    assert_eq!(bench.settings.normal_threshold, 0.0);
    assert_eq!(bench.settings.variance_threshold, 0.003);
    let labels = doc
        .labels
        .as_ref()
        .expect("processed with the scene's parameters");
    assert!(labels.texture_count > 3000, "{}", labels.texture_count);
}
