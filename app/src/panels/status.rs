//! The status bar: file, counts, compute times, progress, adapter.

use super::Context;
use crate::command::Command;

/// Shows the status bar.
pub fn show(ui: &mut egui::Ui, cx: &mut Context<'_>) {
    let bench = cx.bench;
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
            for job in bench.jobs.iter() {
                ui.separator();
                if job.cancellable {
                    // Jobs that report progress can also be cancelled (replay exports).
                    ui.add(
                        egui::ProgressBar::new(job.progress)
                            .desired_width(140.0)
                            .show_percentage()
                            .text(job.label),
                    );
                    if ui.small_button("Cancel").clicked() {
                        cx.send(Command::CancelJob(job.id));
                    }
                } else {
                    ui.spinner();
                    ui.label(job.label);
                }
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
                cx.send(Command::DismissNote);
            }
        });
    });
}
