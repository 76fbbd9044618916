//! The top bar: File menu (open by dialog, by path, recent files, screenshot), clouds, view.

use std::path::PathBuf;

use super::Context;
use crate::colouring::ColourMode;
use crate::command::Command;
use crate::file_dialog::Purpose;

/// The top bar's text fields.
pub struct MenuState {
    /// Text of the "open by path" field.
    pub path_entry: String,
    /// Path for "Save screenshot".
    pub screenshot_path: String,
}

impl Default for MenuState {
    fn default() -> Self {
        MenuState {
            path_entry: String::new(),
            screenshot_path: "workbench-screenshot.png".to_owned(),
        }
    }
}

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
pub fn show(ui: &mut egui::Ui, cx: &mut Context<'_>, state: &mut MenuState) {
    shortcuts(ui, cx);
    egui::Panel::top("menu").show(ui, |ui| {
        egui::MenuBar::new().ui(ui, |ui| {
            ui.menu_button("File", |ui| file_menu(ui, cx, state));
            ui.menu_button("View", |ui| {
                let settings = &mut *cx.settings;
                ui.label("Colour mode");
                for mode in ColourMode::ALL {
                    ui.radio_value(&mut settings.colour_mode, mode, mode.label());
                }
                ui.separator();
                ui.checkbox(&mut settings.show_grid, "Ground grid and axes");
                ui.checkbox(&mut settings.show_normals, "Normal glyphs (subsample)");
                ui.checkbox(&mut settings.eye_dome_lighting, "Eye-dome lighting")
                    .on_hover_text(
                        "Shade by depth so that the points read as surfaces (with any colour mode)",
                    );
                ui.checkbox(&mut settings.show_excluded, "Points outside the crop box");
            });
            ui.separator();
            let label = ui.label("Open:");
            let response = ui
                .add(
                    egui::TextEdit::singleline(&mut state.path_entry)
                        .hint_text("a cloud (.pcd, .ply), recording (.csv, .json) or model (.urdf) path, Enter")
                        .desired_width(280.0),
                )
                .labelled_by(label.id);
            if response.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter)) {
                open_entry(cx, state);
            }
            if ui.button("Open path").clicked() {
                open_entry(cx, state);
            }
            let bench = cx.bench;
            if bench.documents.len() > 1 {
                ui.separator();
                let mut chosen = bench.active;
                for (i, doc) in bench.documents.iter().enumerate() {
                    ui.selectable_value(&mut chosen, Some(i), &doc.name);
                }
                if chosen != bench.active
                    && let Some(i) = chosen
                {
                    cx.send(Command::Activate(i));
                }
            }
        });
    });
}

fn shortcuts(ui: &mut egui::Ui, cx: &mut Context<'_>) {
    let bench = cx.bench;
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
        cx.send(Command::Dialog(Purpose::Open));
    }
    if save && bench.dataset.is_some() {
        cx.send(Command::SaveDataset);
    }
    if export && bench.active_document().is_some_and(|d| d.labels.is_some()) {
        cx.send(Command::Dialog(Purpose::Save(
            crate::save::SaveKind::Labelled,
        )));
    }
}

fn open_entry(cx: &mut Context<'_>, state: &mut MenuState) {
    let text = state.path_entry.trim().trim_matches('"').trim_matches('\'');
    if text.is_empty() {
        return;
    }
    cx.send(Command::Open(PathBuf::from(text)));
    state.path_entry.clear();
}

fn file_menu(ui: &mut egui::Ui, cx: &mut Context<'_>, state: &mut MenuState) {
    use crate::save::SaveKind;
    let bench = cx.bench;
    let ctx = ui.ctx().clone();
    if ui
        .add(egui::Button::new("Open…").shortcut_text(ctx.format_shortcut(&OPEN)))
        .on_hover_text(
            "Clouds (.pcd, .ply), recordings (.csv, .json), robot models (.urdf), presets (.toml)",
        )
        .clicked()
    {
        cx.send(Command::Dialog(Purpose::Open));
        ui.close();
    }
    if ui
        .button("Open dataset folder…")
        .on_hover_text("A folder with dataset.toml; or type its path in Open:")
        .clicked()
    {
        cx.send(Command::Dialog(Purpose::OpenFolder));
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
                cx.send(Command::Dialog(Purpose::Save(kind)));
                ui.close();
            }
        }
        if ui
            .button("Parameters…")
            .on_hover_text("The current parameters as a preset (.toml) for tactile extract --preset or File ▸ Open")
            .clicked()
        {
            cx.send(Command::Dialog(Purpose::Save(SaveKind::Parameters)));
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
        cx.send(Command::SaveDataset);
        ui.close();
    }
    if ui.button("Import RGB-D…").clicked() {
        cx.send(Command::ShowImport);
        ui.close();
    }
    ui.menu_button("Demo scenes", |ui| {
        for kind in tactile_core::demo::DemoKind::ALL {
            let (params, thresholds) = kind.preset();
            if ui
                .button(kind.title())
                .on_hover_text(format!(
                    "Opens with its parameters: radius {} m, normal threshold {}, variance threshold {}",
                    params.radius_m, thresholds.normal, thresholds.variance
                ))
                .clicked()
            {
                cx.send(Command::OpenDemo(kind));
                ui.close();
            }
        }
    });
    ui.menu_button("Cloud units", |ui| {
        use tactile_core::io::Units;
        ui.label("The coordinates of the clouds opened are in");
        let scale = bench.settings.open_scale;
        for (units, name) in [
            (Units::M, "metres"),
            (Units::Cm, "centimetres"),
            (Units::Mm, "millimetres"),
        ] {
            if ui.radio(scale == units.metres(), name).clicked() && scale != units.metres() {
                cx.send(Command::OpenScale(units.metres()));
                ui.close();
            }
        }
        ui.horizontal(|ui| {
            let label = ui.label("Metres per unit");
            let mut custom = scale;
            if super::numeric::entry(ui, "open scale", label.id, &mut custom, 90.0, |v| {
                if v.is_finite() && v > 0.0 {
                    Ok(())
                } else {
                    Err(format!("the scale is a number > 0, not {v}"))
                }
            }) && custom != scale
            {
                cx.send(Command::OpenScale(custom));
            }
        });
        ui.weak("The active cloud is read again in the units chosen");
    });
    ui.menu_button("Recent files", |ui| {
        if cx.settings.recent_files.is_empty() {
            ui.label("none yet");
        }
        let mut open = None;
        for path in &cx.settings.recent_files {
            if ui.button(path.display().to_string()).clicked() {
                open = Some(path.clone());
            }
        }
        if let Some(path) = open {
            cx.send(Command::Open(path));
            ui.close();
        }
        if !cx.settings.recent_files.is_empty() && ui.button("Clear list").clicked() {
            cx.settings.recent_files.clear();
        }
    });
    ui.separator();
    ui.horizontal(|ui| {
        ui.label("Screenshot to");
        ui.add(egui::TextEdit::singleline(&mut state.screenshot_path).desired_width(200.0));
    });
    if ui.button("Save screenshot").clicked() {
        cx.send(Command::Screenshot(PathBuf::from(
            state.screenshot_path.trim(),
        )));
        ui.close();
    }
    if let Some(i) = bench.active
        && ui.button("Close cloud").clicked()
    {
        cx.send(Command::Close(i));
        ui.close();
    }
}
