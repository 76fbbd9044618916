//! The status bar: file, counts, compute times, progress, adapter.

use crate::app::Workbench;

/// Shows the status bar.
pub fn show(ui: &mut egui::Ui, bench: &mut Workbench) {
    egui::Panel::bottom("status").show(ui, |ui| {
        ui.horizontal_wrapped(|ui| {
            match bench.active_document() {
                Some(doc) => {
                    ui.strong(&doc.name);
                    ui.separator();
                    ui.label(format!("{} points", doc.cloud.len()));
                    if let Some(count) = bench.texture_count() {
                        ui.separator();
                        ui.label(count.text());
                    }
                    if let Some(c) = &doc.computed {
                        ui.separator();
                        ui.label(format!(
                            "features {:.3} s (tree {:.3} s), classify {:.2} ms, load {:.2} s",
                            c.total_s,
                            c.features.tree_s,
                            doc.classify_s * 1e3,
                            doc.load_s
                        ));
                    }
                    if let Some((job, _)) = &doc.job {
                        ui.separator();
                        ui.add(
                            egui::ProgressBar::new(job.progress())
                                .desired_width(140.0)
                                .show_percentage()
                                .text(format!("computing {:.1} s", job.elapsed_s())),
                        );
                    }
                }
                None => {
                    ui.label("no cloud loaded");
                }
            }
            for load in &bench.loads {
                ui.separator();
                ui.spinner();
                ui.label(&load.job.label);
            }
            for (_, job) in &bench.model_loads {
                ui.separator();
                ui.spinner();
                ui.label(&job.label);
            }
            let mut cancel = None;
            for (i, export) in bench.exports.iter().enumerate() {
                ui.separator();
                ui.add(
                    egui::ProgressBar::new(export.job.progress())
                        .desired_width(140.0)
                        .show_percentage()
                        .text(&export.job.label),
                );
                if ui.small_button("Cancel").clicked() {
                    cancel = Some(i);
                }
            }
            if let Some(i) = cancel {
                bench.exports[i].job.cancel();
            }
            let mut dismiss_note = false;
            ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                ui.weak(format!("wgpu: {}", bench.adapter));
                if let Some(note) = bench.notes.last() {
                    ui.separator();
                    if ui
                        .small_button("Dismiss")
                        .on_hover_text("Dismiss the note")
                        .clicked()
                    {
                        dismiss_note = true;
                    }
                    ui.add(egui::Label::new(note.as_str()).truncate())
                        .on_hover_text(note.as_str());
                }
            });
            if dismiss_note {
                bench.notes.clear();
            }
        });
    });
}
