//! The top bar: File menu (open by dialog, by path, recent files, screenshot), clouds, view.

use std::path::PathBuf;

use crate::app::Workbench;
use crate::colouring::ColourMode;

/// Ctrl+O: File ▸ Open…
const OPEN: egui::KeyboardShortcut =
    egui::KeyboardShortcut::new(egui::Modifiers::COMMAND, egui::Key::O);
/// Ctrl+S: save the dataset.
const SAVE: egui::KeyboardShortcut =
    egui::KeyboardShortcut::new(egui::Modifiers::COMMAND, egui::Key::S);
/// Ctrl+Shift+E: File ▸ Export ▸ Labelled cloud…
const EXPORT: egui::KeyboardShortcut = egui::KeyboardShortcut::new(
    egui::Modifiers::COMMAND.plus(egui::Modifiers::SHIFT),
    egui::Key::E,
);

/// Shows the menu bar.
pub fn show(ui: &mut egui::Ui, bench: &mut Workbench) {
    shortcuts(ui, bench);
    egui::Panel::top("menu").show(ui, |ui| {
        egui::MenuBar::new().ui(ui, |ui| {
            ui.menu_button("File", |ui| file_menu(ui, bench));
            ui.menu_button("View", |ui| {
                ui.label("Colour mode");
                for mode in ColourMode::ALL {
                    ui.radio_value(&mut bench.settings.colour_mode, mode, mode.label());
                }
                ui.separator();
                ui.checkbox(&mut bench.settings.show_grid, "Ground grid and axes");
                ui.checkbox(
                    &mut bench.settings.show_normals,
                    "Normal glyphs (subsample)",
                );
                ui.checkbox(
                    &mut bench.settings.show_excluded,
                    "Points outside the crop box",
                );
            });
            ui.separator();
            let label = ui.label("Open:");
            let response = ui
                .add(
                    egui::TextEdit::singleline(&mut bench.path_entry)
                        .hint_text("a cloud (.pcd, .ply), recording (.csv, .json) or model (.urdf) path, Enter")
                        .desired_width(280.0),
                )
                .labelled_by(label.id);
            if response.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter)) {
                open_entry(bench);
            }
            if ui.button("Open path").clicked() {
                open_entry(bench);
            }
            if bench.documents.len() > 1 {
                ui.separator();
                let mut chosen = bench.active;
                for (i, doc) in bench.documents.iter().enumerate() {
                    ui.selectable_value(&mut chosen, Some(i), &doc.name);
                }
                if chosen != bench.active {
                    bench.active = chosen;
                    bench.view.clear_pick();
                }
            }
        });
    });
}

fn shortcuts(ui: &mut egui::Ui, bench: &mut Workbench) {
    use crate::file_dialog::Purpose;
    if bench.dialogs.is_open() {
        return;
    }
    let (open, save, export) = ui.input_mut(|i| {
        (
            i.consume_shortcut(&OPEN),
            i.consume_shortcut(&SAVE),
            i.consume_shortcut(&EXPORT),
        )
    });
    if open {
        bench.start_dialog(Purpose::Open);
    }
    if save && bench.dataset.is_some() {
        bench.save_dataset();
    }
    if export && bench.active_document().is_some_and(|d| d.labels.is_some()) {
        bench.start_dialog(Purpose::Save(crate::save::SaveKind::Labelled));
    }
}

fn open_entry(bench: &mut Workbench) {
    let text = bench.path_entry.trim().trim_matches('"').trim_matches('\'');
    if text.is_empty() {
        return;
    }
    let path = PathBuf::from(text);
    bench.open_any(&path);
    bench.path_entry.clear();
}

fn file_menu(ui: &mut egui::Ui, bench: &mut Workbench) {
    use crate::file_dialog::Purpose;
    use crate::save::SaveKind;
    let ctx = ui.ctx().clone();
    if ui
        .add(egui::Button::new("Open…").shortcut_text(ctx.format_shortcut(&OPEN)))
        .on_hover_text(
            "Clouds (.pcd, .ply), recordings (.csv, .json), robot models (.urdf), presets (.toml)",
        )
        .clicked()
    {
        bench.start_dialog(Purpose::Open);
        ui.close();
    }
    if ui
        .button("Open dataset folder…")
        .on_hover_text("A folder with dataset.toml; or type its path in Open:")
        .clicked()
    {
        bench.start_dialog(Purpose::OpenFolder);
        ui.close();
    }
    let labelled = bench.active_document().is_some_and(|d| d.labels.is_some());
    ui.menu_button("Export", |ui| {
        let why = "Open a cloud and wait for its labels";
        for (kind, text, hover, shortcut) in [
            (
                SaveKind::Labelled,
                "Labelled cloud…",
                "Every point with its normal, abs_ny, variance, neighbours and label, as tactile extract --out writes it (.ply or .pcd)",
                ctx.format_shortcut(&EXPORT),
            ),
            (
                SaveKind::TexturePoints,
                "Texture points…",
                "Only the texture points, with the same properties (.ply or .pcd)",
                String::new(),
            ),
        ] {
            let response = ui
                .add_enabled(labelled, egui::Button::new(text).shortcut_text(shortcut))
                .on_hover_text(hover)
                .on_disabled_hover_text(why);
            if response.clicked() {
                bench.start_dialog(Purpose::Save(kind));
                ui.close();
            }
        }
        if ui
            .button("Parameters…")
            .on_hover_text("The current parameters as a preset (.toml) for tactile extract --preset or File ▸ Open")
            .clicked()
        {
            bench.start_dialog(Purpose::Save(SaveKind::Parameters));
            ui.close();
        }
        if bench.active_is_dataset_view() {
            ui.weak("The dataset's overrides are applied, excluded points left out");
        }
    });
    if bench.dataset.is_some()
        && ui
            .add(egui::Button::new("Save dataset").shortcut_text(ctx.format_shortcut(&SAVE)))
            .clicked()
    {
        bench.save_dataset();
        ui.close();
    }
    if ui.button("Import RGB-D…").clicked() {
        bench.import = Some(Default::default());
        ui.close();
    }
    if ui.button("Open demo scene").clicked() {
        bench.open_demo();
        ui.close();
    }
    ui.menu_button("Recent files", |ui| {
        if bench.settings.recent_files.is_empty() {
            ui.label("none yet");
        }
        let mut open = None;
        for path in &bench.settings.recent_files {
            if ui.button(path.display().to_string()).clicked() {
                open = Some(path.clone());
            }
        }
        if let Some(path) = open {
            bench.open_any(&path);
            ui.close();
        }
        if !bench.settings.recent_files.is_empty() && ui.button("Clear list").clicked() {
            bench.settings.recent_files.clear();
        }
    });
    ui.separator();
    ui.horizontal(|ui| {
        ui.label("Screenshot to");
        ui.add(egui::TextEdit::singleline(&mut bench.screenshot_path).desired_width(200.0));
    });
    if ui.button("Save screenshot").clicked() {
        let path = PathBuf::from(bench.screenshot_path.trim());
        bench.request_screenshot(ui.ctx(), path);
        ui.close();
    }
    if let Some(i) = bench.active
        && ui.button("Close cloud").clicked()
    {
        bench.documents.remove(i);
        bench.active = if bench.documents.is_empty() {
            None
        } else {
            Some(i.saturating_sub(1))
        };
        bench.view.clear_pick();
        ui.close();
    }
}
