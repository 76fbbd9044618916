//! The hand panel: recording, timeline (play, pause, scrub, speed, loop), actuator curves,
//! manual actuators and the wrist pose; and the contacts' pseudo-tactile readout.

use std::path::PathBuf;

use egui_plot::{Line, Plot, PlotPoints, VLine};
use tactile_core::hand::actuators::ACTUATOR_NAMES;
use tactile_core::hand::{ActuatorUnits, Finger};

use crate::app::Workbench;
use crate::theme;

/// Smallest height of the actuator plot; the panel is resizable above it.
const MIN_PLOT_HEIGHT: f32 = 120.0;

/// Shows the bottom hand panel.
pub fn show(ui: &mut egui::Ui, bench: &mut Workbench) {
    let mut frame_hand = false;
    let mut place_hand = false;
    let shown_cloud = bench.active_document().map(|d| match &d.path {
        Some(p) => p
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        None => tactile_core::demo::DEMO_FILE_NAME.to_owned(),
    });
    let mut save_keyed = false;
    let mut export = false;
    egui::Panel::bottom("hand")
        .resizable(true)
        .default_size(300.0)
        .show(ui, |ui| {
            let Some(hand) = bench.hand.as_mut() else {
                ui.label("The hand model could not be loaded");
                return;
            };
            ui.horizontal_wrapped(|ui| {
                if ui.checkbox(&mut hand.visible, "Hand").changed()
                    && hand.visible
                    && hand.recording.is_none()
                    && hand.manual_wrist == Default::default()
                {
                    place_hand = true;
                }
                ui.checkbox(&mut hand.translucent, "See-through")
                    .on_hover_text("Draw the hand translucent over the cloud");
                ui.checkbox(&mut hand.gizmo, "Gizmo").on_hover_text(
                    "Drag the arrows to move the wrist, the rings to turn it (manual posing)",
                );
                let model = match &hand.model_path {
                    Some(p) => p
                        .file_name()
                        .map(|n| n.to_string_lossy().into_owned())
                        .unwrap_or_default(),
                    None => "bundled RH8D".to_owned(),
                };
                ui.weak(format!("model: {model} ({})", hand.model.name))
                    .on_hover_text("Open a .urdf file (File ▸ Open, the path field or drag and drop) to use another model");
                let label = ui.label("Recording:");
                let response = ui
                    .add(
                        egui::TextEdit::singleline(&mut hand.path_entry)
                            .hint_text("a .csv or .json grasp recording, Enter")
                            .desired_width(260.0),
                    )
                    .labelled_by(label.id);
                let enter = response.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
                if enter || ui.button("Open recording").clicked() {
                    let path = PathBuf::from(hand.path_entry.trim());
                    bench.pending_recording = Some(path);
                }
                if let Some((path, r)) = &hand.recording {
                    ui.weak(format!(
                        "{} · {} hand · {} fingers · {} samples",
                        path.file_name()
                            .map(|n| n.to_string_lossy().into_owned())
                            .unwrap_or_default(),
                        if r.metadata.hand == tactile_core::hand::recording::HandSide::Right {
                            "right"
                        } else {
                            "left"
                        },
                        r.metadata.fingers,
                        r.samples.len()
                    ));
                    let recorded = std::path::Path::new(&r.metadata.cloud)
                        .file_name()
                        .map(|n| n.to_string_lossy().into_owned())
                        .unwrap_or_default();
                    if let Some(shown) = &shown_cloud
                        && !recorded.is_empty()
                        && recorded != *shown
                    {
                        ui.colored_label(
                            theme::WARNING,
                            format!("Warning: recorded over {recorded}, shown over {shown}"),
                        )
                        .on_hover_text(
                            "The recording's wrist pose was chosen for another cloud: \
                             contacts found here may mean nothing",
                        );
                    }
                }
            });
            let Some(hand) = bench.hand.as_mut() else {
                return;
            };
            if hand.recording.is_some() {
                ui.horizontal_wrapped(|ui| {
                    if ui
                        .button(if hand.playing { "Pause" } else { "Play" })
                        .clicked()
                    {
                        hand.playing = !hand.playing;
                        if hand.playing && hand.time_s >= hand.duration_s() {
                            hand.time_s = 0.0;
                        }
                    }
                    let end = hand.duration_s();
                    let label = ui.label("Time (s)");
                    let (scrub, scrubbed) = super::numeric::slider(ui, &mut hand.time_s, |t| {
                        egui::Slider::new(t, 0.0..=end).max_decimals(3)
                    });
                    scrub.labelled_by(label.id);
                    if scrubbed {
                        hand.playing = false;
                    }
                    let label = ui.label("Speed");
                    egui::ComboBox::from_id_salt("speed")
                        .selected_text(format!("{}×", hand.speed))
                        .show_ui(ui, |ui| {
                            for s in [0.1, 0.25, 0.5, 1.0, 2.0, 4.0] {
                                ui.selectable_value(&mut hand.speed, s, format!("{s}×"));
                            }
                        })
                        .response
                        .labelled_by(label.id);
                    ui.checkbox(&mut hand.looping, "Loop");
                    if ui.button("Frame hand").clicked() {
                        frame_hand = true;
                    }
                    if ui
                        .button("Manual")
                        .on_hover_text("Leave the recording and drive the actuators by hand")
                        .clicked()
                    {
                        hand.manual = hand.actuators_rad();
                        hand.manual_wrist = hand
                            .recording
                            .as_ref()
                            .map(|(_, r)| r.metadata.t_cloud_wrist)
                            .unwrap_or_default();
                        hand.recording = None;
                        hand.contacts.clear();
                        hand.misses.clear();
                        hand.contacts_generation += 1;
                    }
                });
                ui.horizontal_wrapped(|ui| {
                    let label = ui.label("Export replay to");
                    ui.add(
                        egui::TextEdit::singleline(&mut hand.export_path).desired_width(180.0),
                    )
                    .labelled_by(label.id);
                    let label = ui.label("frames");
                    let mut frames = hand.export_frames as f64;
                    if super::numeric::entry(
                        ui,
                        "export frames",
                        label.id,
                        &mut frames,
                        50.0,
                        |v| {
                            if v.fract() == 0.0 && (2.0..=1000.0).contains(&v) {
                                Ok(())
                            } else {
                                Err(format!("the frame count is a whole number in 2..1000, not {v}"))
                            }
                        },
                    ) {
                        hand.export_frames = frames as usize;
                    }
                    ui.checkbox(&mut hand.export_pngs, "PNG frames too");
                    ui.checkbox(&mut hand.export_with_panels, "with the panels")
                        .on_hover_text("Off: the 3D view alone, without its buttons");
                    if ui
                        .button("Export GIF")
                        .on_hover_text(
                            "Render the recording from this view as an animated GIF, in the background",
                        )
                        .clicked()
                    {
                        export = true;
                    }
                });
                curves(ui, hand);
            } else {
                manual(ui, hand);
                ui.horizontal(|ui| {
                    if ui
                        .button("Key pose")
                        .on_hover_text("Append the sliders' pose to a new recording")
                        .clicked()
                    {
                        hand.key_pose();
                    }
                    let label = ui.label("every (s)");
                    super::numeric::entry(
                        ui,
                        "key interval",
                        label.id,
                        &mut hand.key_interval_s,
                        50.0,
                        |v| {
                            if (0.01..=60.0).contains(&v) {
                                Ok(())
                            } else {
                                Err(format!("keys are 0.01 to 60 s apart, not {v}"))
                            }
                        },
                    );
                    ui.label(format!("{} keyed", hand.keyed.len()));
                    if !hand.keyed.is_empty() && ui.button("Clear keys").clicked() {
                        hand.keyed.clear();
                    }
                    let label = ui.label("Save to");
                    ui.add(egui::TextEdit::singleline(&mut hand.save_path).desired_width(180.0))
                        .labelled_by(label.id);
                    if ui.button("Save keyed recording").clicked() {
                        save_keyed = true;
                    }
                });
            }
        });
    if frame_hand {
        bench.fit_to_hand();
    }
    if place_hand {
        bench.place_hand_in_front();
    }
    if save_keyed {
        save_keyed_recording(bench);
    }
    if export {
        start_export(bench);
    }
}

fn start_export(bench: &mut Workbench) {
    let Some(hand) = bench.hand.as_ref() else {
        return;
    };
    let gif = PathBuf::from(hand.export_path.trim());
    let frames_dir = hand.export_pngs.then(|| {
        let stem = gif
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "replay".to_owned());
        gif.with_file_name(format!("{stem}_frames"))
    });
    let frames = hand.export_frames;
    if let Err(message) = bench.start_export(gif.clone(), frames_dir, frames) {
        bench.errors.push(crate::app::UiError {
            source: gif.display().to_string(),
            message,
        });
    }
}

/// Saves the keyed poses (atomically) and opens the result for playback.
fn save_keyed_recording(bench: &mut Workbench) {
    let cloud = bench
        .active_document()
        .map(|d| d.name.clone())
        .unwrap_or_default();
    let Some(hand) = bench.hand.as_ref() else {
        return;
    };
    let path = PathBuf::from(hand.save_path.trim());
    let result = hand
        .keyed_recording(&cloud)
        .and_then(|r| r.save(&path).map_err(|e| e.to_string()));
    match result {
        Ok(()) => {
            bench
                .notes
                .push(format!("saved recording {}", path.display()));
            bench.pending_recording = Some(path);
        }
        Err(message) => bench.errors.push(crate::app::UiError {
            source: path.display().to_string(),
            message,
        }),
    }
}

fn curves(ui: &mut egui::Ui, hand: &crate::hand_view::HandState) {
    let Some((_, r)) = &hand.recording else {
        return;
    };
    let units = match r.metadata.units {
        ActuatorUnits::Rad => "rad",
        ActuatorUnits::Deg => "deg",
        ActuatorUnits::Ticks => "ticks",
    };
    // The legend sits above the curves, never over them; drag the panel's top edge to give
    // the plot more height.
    ui.horizontal_wrapped(|ui| {
        for (k, name) in ACTUATOR_NAMES.iter().enumerate() {
            let (rect, _) = ui.allocate_exact_size(egui::vec2(16.0, 10.0), egui::Sense::hover());
            ui.painter().line_segment(
                [rect.left_center(), rect.right_center()],
                egui::Stroke::new(3.0, theme::ACTUATORS[k]),
            );
            ui.label(*name);
        }
    });
    Plot::new("actuator curves")
        .height(ui.available_height().max(MIN_PLOT_HEIGHT))
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .y_axis_label(units)
        .x_axis_label("s")
        .show(ui, |plot_ui| {
            for (k, name) in ACTUATOR_NAMES.iter().enumerate() {
                let points: PlotPoints = r
                    .samples
                    .iter()
                    .map(|s| [s.time_s, s.actuators[k]])
                    .collect();
                plot_ui.line(Line::new(*name, points).color(theme::ACTUATORS[k]));
            }
            plot_ui.vline(VLine::new("now", hand.time_s).color(theme::THRESHOLD_LINE));
        });
}

fn manual(ui: &mut egui::Ui, hand: &mut crate::hand_view::HandState) {
    egui::Grid::new("manual actuators")
        .num_columns(8)
        .show(ui, |ui| {
            for k in 0..8 {
                let (lo, hi) = hand.map.actuators[k].limits;
                let label = ui.label(format!(
                    "{} ({})",
                    ACTUATOR_NAMES[k], hand.map.actuators[k].bus_id
                ));
                ui.horizontal(|ui| {
                    let (response, _) = super::numeric::slider(ui, &mut hand.manual[k], |v| {
                        egui::Slider::new(v, lo..=hi)
                            .max_decimals(3)
                            .show_value(false)
                    });
                    response.labelled_by(label.id);
                    let (lo, hi) = (lo.min(hi), hi.max(lo));
                    super::numeric::entry(
                        ui,
                        &format!("actuator {k}"),
                        label.id,
                        &mut hand.manual[k],
                        52.0,
                        |v| {
                            if (lo..=hi).contains(&v) {
                                Ok(())
                            } else {
                                Err(format!("outside the joint's limits {lo:.3}..{hi:.3} rad"))
                            }
                        },
                    );
                });
                if k % 4 == 3 {
                    ui.end_row();
                }
            }
        });
    ui.horizontal(|ui| {
        let w = &mut hand.manual_wrist;
        let label = ui.label("Wrist in the cloud frame (m)");
        for c in 0..3 {
            ui.add(
                egui::DragValue::new(&mut w.xyz[c])
                    .speed(0.002)
                    .max_decimals(4),
            )
            .labelled_by(label.id);
        }
        let label = ui.label("rpy (rad)");
        let mut rpy = tactile_core::hand::Pose::from_quat_xyzw(w.quat_xyzw, [0.0; 3]).rpy();
        let mut changed = false;
        for a in &mut rpy {
            changed |= ui
                .add(egui::DragValue::new(a).speed(0.01).max_decimals(3))
                .labelled_by(label.id)
                .changed();
        }
        if changed {
            w.quat_xyzw = tactile_core::hand::Pose::from_xyz_rpy([0.0; 3], rpy).quat_xyzw();
        }
    });
}

/// The contacts' readouts, for the right panel.
/// The readouts shown, with their tactile-image textures, and what they were made from: the
/// inspector's own state.
pub type ReadoutCache = Option<(u64, Vec<crate::hand_view::ShownReadout>)>;

/// Every finger's contact and tactile readout (or its closest gap), and the localization
/// error when the recording carries measurements.
pub fn readouts(ui: &mut egui::Ui, bench: &Workbench, cache: &mut ReadoutCache) {
    let Some(hand) = bench.hand.as_ref() else {
        return;
    };
    let Some((_, recording)) = &hand.recording else {
        return;
    };
    // Localization error (the paper's Table 5 layout) when the recording carries measurements.
    match tactile_core::hand::contacts::localization(&hand.model, recording) {
        Ok(Some(l)) => {
            ui.separator();
            ui.heading("Localization error");
            egui::Grid::new("localization")
                .num_columns(2)
                .show(ui, |ui| {
                    ui.label("finger count");
                    ui.label(l.finger_count.to_string());
                    ui.end_row();
                    for (finger, e) in &l.errors_m {
                        ui.label(finger.name());
                        ui.monospace(format!("{:.1} mm", e * 1e3));
                        ui.end_row();
                    }
                    ui.label("RMSE");
                    ui.monospace(format!("{:.1} mm", l.rmse_m * 1e3));
                    ui.end_row();
                });
        }
        Ok(None) => {}
        Err(message) => {
            ui.colored_label(theme::INVALID_ENTRY, message.to_string());
        }
    }
    ui.separator();
    ui.heading("Contacts");
    if hand.contacts_job.is_some() {
        ui.horizontal(|ui| {
            ui.spinner();
            ui.label("finding contacts…");
        });
        return;
    }
    if hand.contacts.is_empty() && hand.misses.is_empty() {
        ui.label("no finger touches the cloud");
        return;
    }
    let Some(doc) = bench.active.and_then(|i| bench.documents.get(i)) else {
        return;
    };
    // Readouts and their textures change only with the contacts, the features or the labels.
    let key = {
        use std::hash::{Hash, Hasher};
        let mut h = std::collections::hash_map::DefaultHasher::new();
        hand.contacts_generation.hash(&mut h);
        doc.id.hash(&mut h);
        doc.computed_generation.hash(&mut h);
        doc.classified_with
            .map(|t| (t.normal.to_bits(), t.variance.to_bits()))
            .hash(&mut h);
        h.finish()
    };
    if cache.as_ref().is_none_or(|(k, _)| *k != key) {
        // With a crop box or exclusions the features cover part of the cloud: mapped.
        let measured = match &doc.computed {
            Some(c) => tactile_core::hand::contacts::Measured {
                features: Some(&c.features),
                labels: doc.labels.as_ref(),
                feature_of: c.kept.as_deref(),
            },
            None => Default::default(),
        };
        let shown = hand
            .readouts(&doc.cloud, measured)
            .into_iter()
            .map(|(finger, time_s, r)| {
                let (rgb, side) = r.image.to_rgb(1);
                let image = egui::ColorImage::from_rgb([side, side], &rgb);
                let texture = ui.ctx().load_texture(
                    format!("tactile {}", finger.name()),
                    image,
                    egui::TextureOptions::NEAREST,
                );
                (finger, time_s, r, texture)
            })
            .collect();
        *cache = Some((key, shown));
    }
    let Some((_, shown)) = cache.as_ref() else {
        return;
    };
    // Every finger, in the hand's order: its readout when it touches, else its closest gap.
    for finger in tactile_core::hand::FINGERS {
        let [cr, cg, cb, _] = theme::FINGERS[finger_index(finger)];
        let colour = egui::Color32::from_rgb(cr, cg, cb);
        if let Some((_, time_s, r, texture)) = shown.iter().find(|s| s.0 == finger) {
            let when = if *time_s <= hand.time_s + 1e-9 {
                format!("touching since {time_s:.2} s")
            } else {
                format!("touches at {time_s:.2} s")
            };
            ui.colored_label(colour, format!("{}: {when}", finger.name()));
            ui.horizontal(|ui| {
                ui.image((texture.id(), egui::vec2(64.0, 64.0)));
                ui.vertical(|ui| {
                    let fmt = |v: Option<f64>, digits: usize| {
                        v.map_or("—".to_owned(), |x| format!("{x:.digits$}"))
                    };
                    ui.label(format!(
                        "texture {} of {} pts",
                        fmt(r.texture_fraction, 2),
                        r.patch_points
                    ));
                    ui.label(format!("abs_ny {}", fmt(r.mean_abs_ny, 3)));
                    ui.label(format!(
                        "variance {}",
                        r.mean_variance
                            .map_or("—".to_owned(), |v| format!("{v:.2e}"))
                    ));
                });
            });
        } else if let Some(miss) = hand.misses.iter().find(|m| m.finger == finger) {
            ui.colored_label(
                colour,
                format!(
                    "{}: no contact, closest gap {:.1} mm at {:.2} s",
                    finger.name(),
                    miss.closest_gap_m * 1e3,
                    miss.time_s
                ),
            );
        }
    }
}

/// Index of a finger in [`theme::FINGERS`].
pub fn finger_index(f: Finger) -> usize {
    tactile_core::hand::FINGERS
        .iter()
        .position(|g| *g == f)
        .unwrap_or(0)
}
