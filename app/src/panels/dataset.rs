//! The dataset browser (left, when a dataset is open): filters, the object list with status,
//! next/previous (PageDown/PageUp), the current object's metadata and views, presets, the
//! annotation tools with undo/redo, save, and the recovery offer.

use tactile_core::dataset::{Override, Status};

use super::annotate::Tool;
use crate::app::Workbench;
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
pub fn show(ui: &mut egui::Ui, bench: &mut Workbench) {
    if bench.dataset.is_none() {
        return;
    }
    let mut open_object = None;
    let mut save = false;
    let mut preset_from_settings = false;
    let mut apply_checked = false;
    let mut recover = None;
    let mut metadata_edited = false;
    let in_view = bench.active_is_dataset_view();
    // Keyboard first: the list's scroll area would take PageUp/PageDown for itself.
    // Next/previous object, undo/redo (not while typing).
    let typing = ui.ctx().memory(|m| m.focused().is_some());
    if !typing && let Some(d) = bench.dataset.as_mut() {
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
            d.undo();
        }
        if redo {
            d.redo();
        }
    }
    egui::Panel::left("dataset")
        .resizable(true)
        .default_size(250.0)
        .show(ui, |ui| {
            let Some(d) = bench.dataset.as_mut() else {
                return;
            };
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
                                recover = Some(true);
                            }
                            if ui.button("Discard").clicked() {
                                recover = Some(false);
                            }
                        });
                    }
                    if ui
                        .add_enabled(d.dirty(), egui::Button::new("Save dataset"))
                        .on_hover_text("Write the manifest and annotations (atomically)")
                        .clicked()
                    {
                        save = true;
                    }
                    ui.separator();
                    ui.strong("Annotate");
                    let a = &mut bench.annotate;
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
                                d.undo();
                            }
                            if ui
                                .add_enabled(d.can_redo(), egui::Button::new("Redo"))
                                .on_hover_text("Ctrl+Shift+Z")
                                .clicked()
                            {
                                d.redo();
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
                            filter_combo(
                                ui,
                                "Material",
                                &mut d.filter.material,
                                &named(&materials),
                            );
                            filter_combo(ui, "Shape", &mut d.filter.shape, &named(&shapes));
                            let counts: Vec<(u8, String)> = counts
                                .iter()
                                .map(|n| (*n, format!("{n} fingers")))
                                .collect();
                            filter_combo(ui, "Fingers", &mut d.filter.finger_count, &counts);
                            let statuses: Vec<(Status, String)> = Status::ALL
                                .iter()
                                .map(|s| (*s, s.name().to_owned()))
                                .collect();
                            filter_combo(ui, "Status", &mut d.filter.status, &statuses);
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
                                if ticked {
                                    d.checked.insert(i);
                                } else {
                                    d.checked.remove(&i);
                                }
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
                    let o = &mut d.manifest.objects[index];
                    let before = o.clone();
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
                    if *o != before {
                        o.touch();
                        metadata_edited = true;
                    }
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
                        preset_from_settings = true;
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
                        apply_checked = true;
                    }
                });
        });
    if metadata_edited && let Some(d) = bench.dataset.as_mut() {
        d.edited();
    }
    match recover {
        Some(true) => {
            if let Some(Err(e)) = bench.dataset.as_mut().map(|d| d.recover()) {
                bench.report_error("dataset recovery".to_owned(), e);
            }
        }
        Some(false) => {
            if let Some(d) = bench.dataset.as_mut() {
                d.discard_recovery();
            }
        }
        None => {}
    }
    if save {
        bench.save_dataset();
    }
    if preset_from_settings {
        let preset = bench.preset_from_settings();
        if let Some(d) = bench.dataset.as_mut() {
            d.set_current_preset(preset);
        }
    }
    if apply_checked
        && let Some(d) = bench.dataset.as_mut()
        && let Some(p) = d.current_preset().cloned()
    {
        let n = d.apply_preset_to_checked(&p);
        bench
            .notes
            .push(format!("applied the preset to {n} object(s)"));
    }
    if let Some((i, view)) = open_object {
        bench.show_object(i, view);
    }
}
