//! The dataset browser (left, when a dataset is open): filters, the object list with status,
//! next/previous (PageDown/PageUp), the current object's metadata and views, presets, the
//! annotation tools with undo/redo, save, and the recovery offer.

use tactile_core::dataset::{Override, Status};

use super::Context;
use super::annotate::{AnnotateState, Tool};
use crate::command::{Command, DatasetCommand};
use crate::theme;

fn distinct(values: impl Iterator<Item = String>) -> Vec<String> {
    let mut v: Vec<String> = values.filter(|s| !s.is_empty()).collect();
    v.sort();
    v.dedup();
    v
}

fn filter_combo<T: Clone + PartialEq>(
    ui: &mut egui::Ui,
    label: &str,
    value: &mut Option<T>,
    options: &[(T, String)],
) {
    let label = ui.label(label);
    let shown = value
        .as_ref()
        .and_then(|v| options.iter().find(|(o, _)| o == v))
        .map_or("any".to_owned(), |(_, name)| name.clone());
    egui::ComboBox::from_id_salt(label.id)
        .selected_text(shown)
        .show_ui(ui, |ui| {
            ui.selectable_value(value, None, "any");
            for (o, name) in options {
                ui.selectable_value(value, Some(o.clone()), name);
            }
        })
        .response
        .labelled_by(label.id);
    ui.end_row();
}

/// Shows the browser panel if a dataset is open.
pub fn show(ui: &mut egui::Ui, cx: &mut Context<'_>, annotate: &mut AnnotateState) {
    let bench = cx.bench;
    let Some(d) = bench.dataset.as_ref() else {
        return;
    };
    // What the panel asks of the dataset, sent after it has drawn.
    let mut out = Vec::new();
    let mut open_object = None;
    let in_view = bench.active_is_dataset_view();
    // Keyboard first: the list's scroll area would take PageUp/PageDown for itself.
    // Next/previous object, undo/redo (not while typing).
    let typing = ui.ctx().memory(|m| m.focused().is_some());
    if !typing {
        let (down, up, undo, redo) = ui.input(|i| {
            (
                i.key_pressed(egui::Key::PageDown),
                i.key_pressed(egui::Key::PageUp),
                i.modifiers.command && !i.modifiers.shift && i.key_pressed(egui::Key::Z),
                i.modifiers.command
                    && (i.key_pressed(egui::Key::Y)
                        || (i.modifiers.shift && i.key_pressed(egui::Key::Z))),
            )
        });
        if down {
            open_object = d.step(1).map(|i| (i, 0));
        }
        if up {
            open_object = d.step(-1).map(|i| (i, 0));
        }
        if undo {
            out.push(DatasetCommand::Undo);
        }
        if redo {
            out.push(DatasetCommand::Redo);
        }
    }
    let mut filter = d.filter.clone();
    egui::Panel::left("dataset")
        .resizable(true)
        .default_size(250.0)
        .show(ui, |ui| {
            // Scrolls sideways rather than widen the panel (the view would jump).
            egui::ScrollArea::both()
                .auto_shrink([false, false])
                .show(ui, |ui| {
                    ui.horizontal(|ui| {
                        ui.heading(if d.manifest.name.is_empty() {
                            "Dataset"
                        } else {
                            &d.manifest.name
                        });
                        if d.dirty() {
                            ui.colored_label(theme::INVALID_ENTRY, "unsaved");
                        }
                    });
                    if let Some(at) = &d.recovery_offer {
                        ui.colored_label(
                            theme::THRESHOLD_LINE,
                            format!(
                                "Unsaved work from a previous session was found (autosaved {at})."
                            ),
                        );
                        ui.horizontal(|ui| {
                            if ui.button("Recover").clicked() {
                                out.push(DatasetCommand::Recover(true));
                            }
                            if ui.button("Discard").clicked() {
                                out.push(DatasetCommand::Recover(false));
                            }
                        });
                    }
                    if ui
                        .add_enabled(d.dirty(), egui::Button::new("Save dataset"))
                        .on_hover_text("Write the manifest and annotations (atomically)")
                        .clicked()
                    {
                        cx.commands.send(Command::SaveDataset);
                    }
                    ui.separator();
                    ui.strong("Annotate");
                    let a = &mut *annotate;
                    if !in_view {
                        ui.weak(
                            "The active cloud is not this dataset's view: pick an object \
                         (or its tab) to annotate",
                        );
                    }
                    ui.add_enabled_ui(in_view, |ui| {
                        ui.horizontal(|ui| {
                            ui.selectable_value(&mut a.tool, Tool::Off, "Off");
                            ui.selectable_value(&mut a.tool, Tool::Brush, "Brush");
                            ui.selectable_value(&mut a.tool, Tool::Lasso, "Lasso");
                        });
                        ui.horizontal_wrapped(|ui| {
                            ui.selectable_value(&mut a.value, Some(Override::Texture), "Texture");
                            ui.selectable_value(
                                &mut a.value,
                                Some(Override::NotTexture),
                                "Not texture",
                            );
                            ui.selectable_value(&mut a.value, Some(Override::Excluded), "Exclude");
                            ui.selectable_value(&mut a.value, None, "Clear");
                        });
                        if a.tool == Tool::Brush {
                            ui.horizontal(|ui| {
                                let l = ui.label("Brush radius (px)");
                                let mut r = f64::from(a.brush_px);
                                let (response, moved) = super::numeric::slider(ui, &mut r, |v| {
                                    egui::Slider::new(v, 2.0..=120.0).show_value(false)
                                });
                                response.labelled_by(l.id);
                                let typed = super::numeric::entry(
                                    ui,
                                    "brush radius",
                                    l.id,
                                    &mut r,
                                    44.0,
                                    |v| {
                                        if (1.0..=500.0).contains(&v) {
                                            Ok(())
                                        } else {
                                            Err(format!("the brush radius is 1 to 500 px, not {v}"))
                                        }
                                    },
                                );
                                if moved || typed {
                                    a.brush_px = r.round() as f32;
                                }
                            });
                        }
                        ui.horizontal(|ui| {
                            if ui
                                .add_enabled(d.can_undo(), egui::Button::new("Undo"))
                                .on_hover_text("Ctrl+Z")
                                .clicked()
                            {
                                out.push(DatasetCommand::Undo);
                            }
                            if ui
                                .add_enabled(d.can_redo(), egui::Button::new("Redo"))
                                .on_hover_text("Ctrl+Shift+Z")
                                .clicked()
                            {
                                out.push(DatasetCommand::Redo);
                            }
                        });
                    });
                    if let Some(v) = d.current_overrides() {
                        ui.weak(format!(
                            "overrides: {} texture, {} not texture, {} excluded",
                            v.texture.len(),
                            v.not_texture.len(),
                            v.excluded.len()
                        ));
                    }
                    ui.separator();
                    let materials = distinct(d.manifest.objects.iter().map(|o| o.material.clone()));
                    let shapes = distinct(d.manifest.objects.iter().map(|o| o.shape.clone()));
                    let mut counts: Vec<u8> = d
                        .manifest
                        .objects
                        .iter()
                        .filter_map(|o| o.finger_count)
                        .collect();
                    counts.sort_unstable();
                    counts.dedup();
                    egui::Grid::new("dataset filters")
                        .num_columns(2)
                        .show(ui, |ui| {
                            let named = |v: &[String]| -> Vec<(String, String)> {
                                v.iter().map(|s| (s.clone(), s.clone())).collect()
                            };
                            filter_combo(ui, "Material", &mut filter.material, &named(&materials));
                            filter_combo(ui, "Shape", &mut filter.shape, &named(&shapes));
                            let counts: Vec<(u8, String)> = counts
                                .iter()
                                .map(|n| (*n, format!("{n} fingers")))
                                .collect();
                            filter_combo(ui, "Fingers", &mut filter.finger_count, &counts);
                            let statuses: Vec<(Status, String)> = Status::ALL
                                .iter()
                                .map(|s| (*s, s.name().to_owned()))
                                .collect();
                            filter_combo(ui, "Status", &mut filter.status, &statuses);
                        });
                    let visible = d.visible();
                    ui.weak(format!(
                        "{} of {} objects · PageUp/PageDown to move",
                        visible.len(),
                        d.manifest.objects.len()
                    ));
                    for &i in &visible {
                        let o = &d.manifest.objects[i];
                        ui.horizontal(|ui| {
                            let mut ticked = d.checked.contains(&i);
                            if ui
                                .checkbox(&mut ticked, "")
                                .on_hover_text("Tick to apply a preset to several objects")
                                .changed()
                            {
                                out.push(DatasetCommand::Tick(i, ticked));
                            }
                            let text = format!("{} · {}", o.id, o.status.name());
                            if ui.selectable_label(d.current == Some(i), text).clicked() {
                                open_object = Some((i, 0));
                            }
                        });
                    }
                    ui.horizontal(|ui| {
                        if ui.button("Previous").clicked() {
                            open_object = d.step(-1).map(|i| (i, 0));
                        }
                        if ui.button("Next").clicked() {
                            open_object = d.step(1).map(|i| (i, 0));
                        }
                    });
                    let Some(index) = d.current else {
                        return;
                    };
                    ui.separator();
                    let before = &d.manifest.objects[index];
                    let mut edited = before.clone();
                    let o = &mut edited;
                    ui.strong(format!("Object {}", o.id));
                    egui::Grid::new("object metadata")
                        .num_columns(2)
                        .show(ui, |ui| {
                            for (label, value) in [
                                ("Name", &mut o.name),
                                ("Material", &mut o.material),
                                ("Shape", &mut o.shape),
                            ] {
                                let l = ui.label(label);
                                ui.text_edit_singleline(value).labelled_by(l.id);
                                ui.end_row();
                            }
                            let l = ui.label("Fingers");
                            let name =
                                |n: Option<u8>| n.map_or("unknown".to_owned(), |n| n.to_string());
                            egui::ComboBox::from_id_salt("finger count")
                                .selected_text(name(o.finger_count))
                                .show_ui(ui, |ui| {
                                    for n in [None, Some(2), Some(3), Some(4), Some(5)] {
                                        ui.selectable_value(&mut o.finger_count, n, name(n));
                                    }
                                })
                                .response
                                .labelled_by(l.id);
                            ui.end_row();
                            let l = ui.label("Status");
                            egui::ComboBox::from_id_salt("object status")
                                .selected_text(o.status.name())
                                .show_ui(ui, |ui| {
                                    for s in Status::ALL {
                                        ui.selectable_value(&mut o.status, s, s.name());
                                    }
                                })
                                .response
                                .labelled_by(l.id);
                            ui.end_row();
                        });
                    let l = ui.label("Notes");
                    ui.add(egui::TextEdit::multiline(&mut o.notes).desired_rows(2))
                        .labelled_by(l.id);
                    if edited != *before {
                        edited.touch();
                        out.push(DatasetCommand::EditObject(index, Box::new(edited.clone())));
                    }
                    let o = &edited;
                    if o.clouds.len() > 1 {
                        ui.horizontal_wrapped(|ui| {
                            ui.label("View:");
                            for k in 0..o.clouds.len() {
                                let name = tactile_core::dataset::manifest::view_name(o, k);
                                if ui.selectable_label(d.view == k, name).clicked() {
                                    open_object = Some((index, k));
                                }
                            }
                        });
                    }
                    if ui
                        .button("Save current parameters as this object's preset")
                        .clicked()
                    {
                        out.push(DatasetCommand::PresetFromSettings);
                    }
                    if ui
                        .add_enabled(
                            !d.checked.is_empty(),
                            egui::Button::new(format!(
                                "Apply this preset to {} ticked object(s)",
                                d.checked.len()
                            )),
                        )
                        .clicked()
                    {
                        out.push(DatasetCommand::ApplyPresetToChecked);
                    }
                });
        });
    if filter != d.filter {
        out.push(DatasetCommand::Filter(filter));
    }
    for c in out {
        cx.send(Command::Dataset(c));
    }
    if let Some((index, view)) = open_object {
        cx.send(Command::ShowObject { index, view });
    }
}
