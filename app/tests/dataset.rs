//! The dataset browser and manual annotation, driven through the real UI.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;

use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT, Queryable, by};
use tactile_core::dataset::{Annotations, Manifest, Object, Status};
use tactile_workbench::Workbench;

mod common;
use common::settle;

/// A dataset of three objects (the demo scene saved under three names), with an unknown key.
fn make_dataset(dir: &Path) {
    let cloud = tactile_core::demo::demo_cloud();
    let mut m = Manifest::new("demo set");
    for (id, material, status) in [
        ("cup", "glass", Status::Todo),
        ("can", "metal", Status::Done),
        ("vial", "glass", Status::InProgress),
    ] {
        let path = format!("clouds/{id}.ply");
        std::fs::create_dir_all(dir.join("clouds")).unwrap();
        tactile_core::io::save(&cloud, &dir.join(&path)).unwrap();
        let mut o = Object::new(id);
        o.material = material.to_owned();
        o.status = status;
        o.clouds.push(tactile_core::dataset::manifest::CloudRef {
            path: path.into(),
            view: "front".into(),
            preset: None,
            extra: Default::default(),
        });
        m.objects.push(o);
    }
    m.objects[1].preset.normal_threshold = 0.3;
    m.save(dir).unwrap();
    let text = std::fs::read_to_string(dir.join("dataset.toml")).unwrap();
    std::fs::write(
        dir.join("dataset.toml"),
        format!("lab = \"somewhere\"\n{text}"),
    )
    .unwrap();
}

fn harness(dir: &Path) -> Harness<'static, Workbench> {
    let dir = dir.to_path_buf();
    common::harness(move |bench| bench.open_any(&dir), false).0
}

/// Drags a lasso around the square of half side `half` (points) centred on `c`; returns its
/// outline.
fn lasso_square(h: &mut Harness<'static, Workbench>, c: egui::Pos2, half: f32) -> [egui::Pos2; 4] {
    let outline = [
        c + egui::vec2(-half, -half),
        c + egui::vec2(half, -half),
        c + egui::vec2(half, half),
        c + egui::vec2(-half, half),
    ];
    h.drag_at(outline[0]);
    h.step();
    for p in &outline[1..] {
        h.hover_at(*p);
        h.step();
    }
    h.drop_at(outline[3]);
    h.run_steps(2);
    outline
}

fn active_path(h: &Harness<'static, Workbench>) -> String {
    h.state()
        .active_document()
        .and_then(|d| d.path.as_ref())
        .map(|p| p.display().to_string())
        .unwrap_or_default()
}

#[test]
fn the_browser_lists_filters_steps_edits_and_saves() {
    let dir = tempfile::tempdir().unwrap();
    make_dataset(dir.path());
    let mut h = harness(dir.path());
    assert!(h.state().errors.is_empty(), "{:?}", h.state().errors);
    // The first object is shown with its preset.
    assert!(active_path(&h).ends_with("cup.ply"), "{}", active_path(&h));
    h.get_by_label("cup · todo");
    h.get_by_label("can · done");
    h.get_by_label("vial · in-progress");

    // Next by keyboard: the can, with its own preset.
    h.key_press(egui::Key::PageDown);
    settle(&mut h);
    assert!(active_path(&h).ends_with("can.ply"), "{}", active_path(&h));
    assert_eq!(h.state().settings.normal_threshold, 0.3);

    // Filter by material: the metal can disappears from the list.
    h.get(by().role(Role::ComboBox).label("Material")).click();
    h.run_steps(2);
    h.get_by_label("glass").click();
    h.run_steps(2);
    assert!(h.query_by_label("can · done").is_none());
    assert_eq!(h.state().dataset.as_ref().unwrap().visible(), vec![0, 2]);
    h.key_press(egui::Key::PageDown);
    settle(&mut h);
    assert!(active_path(&h).ends_with("vial.ply"), "{}", active_path(&h));

    // Edit the notes: unsaved until Save; then on disk, with the unknown key kept.
    h.get(by().role(Role::MultilineTextInput).label("Notes"))
        .click();
    h.run_steps(1);
    h.get(by().role(Role::MultilineTextInput).label("Notes"))
        .type_text("chipped rim");
    h.run_steps(2);
    // Leave the field, so that keys go to the app again.
    h.key_press(egui::Key::Escape);
    h.run_steps(1);
    h.get_by_label("unsaved");
    h.get_by_label("Save dataset").click();
    h.run_steps(2);
    let text = std::fs::read_to_string(dir.path().join("dataset.toml")).unwrap();
    assert!(
        text.contains("chipped rim") && text.contains("lab = \"somewhere\""),
        "{text}"
    );
    let m = Manifest::load(dir.path()).unwrap();
    assert_eq!(m.objects[2].notes, "chipped rim");
    assert!(!m.objects[2].modified.is_empty());
    assert!(h.query_by_label("unsaved").is_none());

    // Save current parameters as the vial's preset.
    h.state_mut().settings.variance_threshold = 0.004;
    h.run_steps(1);
    h.get_by_label("Save current parameters as this object's preset")
        .click();
    h.run_steps(1);
    assert_eq!(
        h.state().dataset.as_ref().unwrap().manifest.objects[2]
            .preset
            .variance_threshold,
        0.004
    );
}

#[test]
fn a_lasso_marks_points_undo_redo_and_the_overrides_survive_a_parameter_change() {
    let dir = tempfile::tempdir().unwrap();
    make_dataset(dir.path());
    let mut h = harness(dir.path());
    h.get_by_label("Lasso").click();
    h.run_steps(1);
    let rect = h.state().panels.view.view_rect.unwrap();
    let c = rect.center();
    let camera_before = h.state().active_document().unwrap().camera;
    let outline = lasso_square(&mut h, c, 60.0);
    let bench = h.state();
    assert_eq!(
        bench.active_document().unwrap().camera,
        camera_before,
        "the lasso does not orbit"
    );
    let marked = bench
        .dataset
        .as_ref()
        .unwrap()
        .current_overrides()
        .unwrap()
        .texture
        .len();
    // What the lasso covers, computed independently from the same outline (the recorded
    // outline starts where the drag was recognised, so allow the first corner's few pixels).
    let doc = bench.active_document().unwrap();
    let expected = tactile_workbench::panels::annotate::lasso_hits(
        &doc.camera,
        rect,
        doc.cloud.positions(),
        &outline,
    )
    .len();
    assert!(marked > 100, "{marked} points marked");
    assert!(
        marked.abs_diff(expected) * 50 <= expected,
        "{marked} marked, {expected} inside the outline"
    );
    // Shown distinctly.
    let [r, g, b] = tactile_workbench::theme::OVERRIDE_TEXTURE;
    let colours = &doc.colours.as_ref().unwrap().0.colours;
    assert_eq!(
        colours.iter().filter(|c| **c == [r, g, b, 255]).count(),
        marked
    );

    h.get_by_label("Undo").click();
    h.run_steps(2);
    assert!(
        h.state()
            .dataset
            .as_ref()
            .unwrap()
            .current_overrides()
            .unwrap()
            .is_empty()
    );
    h.get_by_label("Redo").click();
    h.run_steps(2);
    let d = h.state().dataset.as_ref().unwrap();
    assert_eq!(d.current_overrides().unwrap().texture.len(), marked);

    // A new radius recomputes the labels; the overrides stay and are still drawn.
    h.state_mut().settings.radius_m = 0.03;
    settle(&mut h);
    let bench = h.state();
    let doc = bench.active_document().unwrap();
    assert_eq!(doc.computed.as_ref().unwrap().key.radius_m, 0.03);
    let colours = &doc.colours.as_ref().unwrap().0.colours;
    assert_eq!(
        colours.iter().filter(|c| **c == [r, g, b, 255]).count(),
        marked
    );

    // Excluding points leaves them out of the features (as the batch does); undo brings
    // them back.
    h.state_mut().panels.annotate.value = Some(tactile_core::dataset::Override::Excluded);
    lasso_square(&mut h, c, 20.0);
    settle(&mut h);
    let excluded = h
        .state()
        .dataset
        .as_ref()
        .unwrap()
        .current_overrides()
        .unwrap()
        .excluded
        .len();
    assert!(excluded > 10, "{excluded} excluded");
    let doc = h.state().active_document().unwrap();
    let total = doc.cloud.len();
    assert_eq!(
        doc.computed.as_ref().unwrap().features.len(),
        total - excluded
    );
    h.get_by_label("Undo").click();
    settle(&mut h);
    let doc = h.state().active_document().unwrap();
    assert_eq!(doc.computed.as_ref().unwrap().features.len(), total);
    h.get_by_label("Redo").click();
    settle(&mut h);

    // Saved beside the clouds, which are untouched.
    let cloud_before = std::fs::read(dir.path().join("clouds/cup.ply")).unwrap();
    h.get_by_label("Save dataset").click();
    h.run_steps(2);
    let a = Annotations::load(dir.path(), "cup").unwrap().unwrap();
    // The excluded points inside the texture region are excluded now, the rest still texture.
    assert_eq!(a.views["front"].excluded.len(), excluded);
    assert_eq!(a.views["front"].texture.len() + excluded, marked);
    assert_eq!(
        std::fs::read(dir.path().join("clouds/cup.ply")).unwrap(),
        cloud_before
    );
}

#[test]
fn rgbd_import_from_the_app_opens_the_cloud_and_reports_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A 40 × 30 plane at 0.5 m with a colour gradient.
    let depth = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(40, 30, |_, _| {
        image::Luma([500u16])
    });
    depth.save(d.join("d.png")).unwrap();
    let colour = image::RgbImage::from_fn(40, 30, |x, y| {
        image::Rgb([(x * 6) as u8, (y * 8) as u8, 90])
    });
    colour.save(d.join("c.png")).unwrap();
    std::fs::write(
        d.join("i.json"),
        r#"{"width": 40, "height": 30, "ppx": 20, "ppy": 15, "fx": 50, "fy": 50}"#,
    )
    .unwrap();
    let (mut h, _) = common::harness(Workbench::open_demo, false);
    // (File ▸ Import RGB-D… opens the form.)
    h.state_mut().panels.import = Some(Default::default());
    h.run_steps(2);
    {
        let form = h.state_mut().panels.import.as_mut().unwrap();
        form.depth = d.join("d.png").display().to_string();
        form.colour = d.join("c.png").display().to_string();
        form.intrinsics = d.join("missing.json").display().to_string();
        form.out = d.join("imported.ply").display().to_string();
    }
    h.run_steps(1);
    h.get_by_label("Import").click();
    settle(&mut h);
    // A missing file: the window stays, with the reason.
    let error = h
        .state()
        .panels
        .import
        .as_ref()
        .unwrap()
        .error
        .clone()
        .unwrap();
    assert!(error.contains("missing.json"), "{error}");
    h.state_mut().panels.import.as_mut().unwrap().intrinsics =
        d.join("i.json").display().to_string();
    h.run_steps(1);
    h.get_by_label("Import").click();
    settle(&mut h);
    assert!(
        h.state().panels.import.is_none(),
        "the window closes on success"
    );
    let doc = h.state().active_document().unwrap();
    assert!(doc.path.as_ref().unwrap().ends_with("imported.ply"));
    assert_eq!(doc.cloud.len(), 1200);
    assert!(
        doc.cloud
            .positions()
            .iter()
            .all(|p| (p[2] + 0.5).abs() < 1e-4)
    );
}

#[test]
fn every_hostile_file_opens_to_an_error_and_the_app_keeps_working() {
    let corpus = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/hostile/bad");
    let mut paths = Vec::new();
    for kind in std::fs::read_dir(&corpus).unwrap() {
        let kind = kind.unwrap().path();
        if kind.ends_with("mesh") {
            continue; // meshes open through a URDF, tested in hand_models.rs
        }
        for e in std::fs::read_dir(&kind).unwrap() {
            paths.push(e.unwrap().path());
        }
    }
    paths.sort();
    assert!(paths.len() >= 50, "{} files", paths.len());
    let (mut h, _) = common::harness(Workbench::open_demo, false);
    for path in &paths {
        h.state_mut().open_any(path);
        settle(&mut h);
        let bench = h.state_mut();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        assert!(
            bench
                .errors
                .iter()
                .any(|e| e.source.contains(&name) || e.message.contains(&name)),
            "{}: {:?}",
            path.display(),
            bench.errors
        );
        bench.errors.clear();
        // The demo scene is still there and still reacts.
        assert!(bench.documents.iter().any(|d| d.path.is_none()));
    }
    let before = h
        .state()
        .active_document()
        .unwrap()
        .labels
        .as_ref()
        .map(|l| l.texture_count);
    let demo = h
        .state()
        .documents
        .iter()
        .position(|d| d.path.is_none())
        .unwrap();
    h.state_mut().active = Some(demo);
    h.state_mut().settings.normal_threshold = 0.9;
    h.run_steps(2);
    let after = h
        .state()
        .active_document()
        .unwrap()
        .labels
        .as_ref()
        .map(|l| l.texture_count);
    assert!(after.is_some() && (before.is_none() || after != before || after == Some(0)));
}

/// Pixels of the annotation outline's colour in `image` inside `rect` (points = pixels here).
fn outline_pixels(image: &image::RgbaImage, rect: egui::Rect) -> usize {
    let [r, g, b, _] = tactile_workbench::theme::ANNOTATION_OUTLINE.to_array();
    let mut n = 0;
    for y in rect.min.y.max(0.0) as u32..(rect.max.y as u32).min(image.height()) {
        for x in rect.min.x.max(0.0) as u32..(rect.max.x as u32).min(image.width()) {
            let p = image.get_pixel(x, y).0;
            let close = |a: u8, b: u8| a.abs_diff(b) <= 40;
            if close(p[0], r) && close(p[1], g) && close(p[2], b) {
                n += 1;
            }
        }
    }
    n
}

#[test]
fn the_lasso_and_brush_draw_over_the_scene_and_counts_include_the_overrides() {
    let dir = tempfile::tempdir().unwrap();
    make_dataset(dir.path());
    let mut h = harness(dir.path());
    h.set_render_every_step(true);
    let view = h.state().panels.view.view_rect.unwrap();
    let c = view.center() + egui::vec2(0.0, -60.0);
    h.get_by_label("Lasso").click();
    h.run_steps(2);
    // Mid-drag: the outline so far is drawn.
    h.drag_at(c);
    h.step();
    for p in [c + egui::vec2(60.0, 0.0), c + egui::vec2(60.0, 60.0)] {
        h.hover_at(p);
        h.step();
    }
    let image = h.render().unwrap();
    let around = egui::Rect::from_min_max(c - egui::vec2(5.0, 5.0), c + egui::vec2(65.0, 65.0));
    assert!(
        outline_pixels(&image, around) > 60,
        "the lasso's outline shows while drawing"
    );
    h.hover_at(c + egui::vec2(0.0, 60.0));
    h.step();
    h.drop_at(c + egui::vec2(0.0, 60.0));
    h.run_steps(3);
    settle(&mut h);
    // The status bar counts the overrides in, and says so.
    let count = h.state().texture_count().unwrap();
    assert!(count.overridden > 0, "{count:?}");
    let labels = h
        .state()
        .active_document()
        .unwrap()
        .labels
        .as_ref()
        .unwrap()
        .texture_count;
    assert_eq!(count.texture, labels + count.overridden);
    h.get_by_label(&count.text());
    assert!(count.text().contains("set by annotation"));

    // The brush shows its circle, of its radius, under the pointer.
    h.get_by_label("Brush").click();
    h.run_steps(2);
    let at = view.center() + egui::vec2(-150.0, 120.0);
    h.hover_at(at);
    h.run_steps(2);
    let image = h.render().unwrap();
    let r = h.state().panels.annotate.brush_px;
    let ring = egui::Rect::from_center_size(at, egui::vec2(2.0 * r + 6.0, 2.0 * r + 6.0));
    let inner = egui::Rect::from_center_size(at, egui::vec2(r, r));
    assert!(outline_pixels(&image, ring) > 40, "the brush circle shows");
    assert_eq!(outline_pixels(&image, inner), 0, "a circle, not a disc");
}

#[test]
fn browsing_reuses_the_tab_and_annotation_needs_the_datasets_view() {
    let dir = tempfile::tempdir().unwrap();
    make_dataset(dir.path());
    let mut h = harness(dir.path());
    assert_eq!(h.state().documents.len(), 1);
    for _ in 0..2 {
        h.get_by_label("Next").click();
        settle(&mut h);
    }
    assert!(active_path(&h).ends_with("vial.ply"), "{}", active_path(&h));
    assert_eq!(h.state().documents.len(), 1, "one tab for the dataset");

    // Another cloud in front: the tools say why they are off, and a drag orbits.
    h.state_mut().open_demo();
    settle(&mut h);
    assert_eq!(h.state().documents.len(), 2);
    h.get_by_label_contains("is not this dataset's view");
    assert!(h.get_by_label("Lasso").accesskit_node().is_disabled());
    let camera = h.state().active_document().unwrap().camera;
    let view = h.state().panels.view.view_rect.unwrap();
    h.drag_at(view.center());
    h.step();
    h.hover_at(view.center() + egui::vec2(40.0, 10.0));
    h.step();
    h.drop_at(view.center() + egui::vec2(40.0, 10.0));
    h.step();
    assert_ne!(h.state().active_document().unwrap().camera, camera);
}

#[test]
fn excluded_points_are_counted_as_excluded_not_as_cropped() {
    let dir = tempfile::tempdir().unwrap();
    make_dataset(dir.path());
    let mut h = harness(dir.path());
    h.state_mut().panels.annotate.tool = tactile_workbench::panels::annotate::Tool::Lasso;
    h.get_by_label("Exclude").click();
    h.run_steps(2);
    let c = h.state().panels.view.view_rect.unwrap().center();
    lasso_square(&mut h, c, 30.0);
    settle(&mut h);
    assert!(!h.state().settings.crop.enabled);
    let excluded = h
        .state()
        .dataset
        .as_ref()
        .unwrap()
        .current_overrides()
        .unwrap()
        .excluded
        .len();
    assert!(excluded > 0);
    h.get_by_label("Excluded by annotation");
    h.get_by_label(&excluded.to_string());
    assert!(h.query_by_label("Inside the crop box").is_none());
}

#[test]
fn annotating_does_not_move_the_view() {
    let dir = tempfile::tempdir().unwrap();
    make_dataset(dir.path());
    let mut h = harness(dir.path());
    let view = h.state().panels.view.view_rect.unwrap();
    h.get_by_label("Lasso").click();
    h.run_steps(2);
    lasso_square(&mut h, view.center(), 60.0);
    settle(&mut h);
    assert!(h.state().texture_count().unwrap().overridden > 0);
    assert_eq!(h.state().panels.view.view_rect.unwrap(), view);
}
