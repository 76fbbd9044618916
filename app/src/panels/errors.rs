//! Dismissable error banners and informational notes, at the top of the view.

use crate::app::Workbench;
use crate::theme;

/// Shows the banners.
pub fn show(ui: &mut egui::Ui, bench: &mut Workbench) {
    let mut dismiss = None;
    for (k, error) in bench.errors.iter().enumerate() {
        egui::Frame::new()
            .fill(theme::ERROR_FILL)
            .inner_margin(6.0)
            .show(ui, |ui| {
                ui.horizontal(|ui| {
                    if ui.button("Dismiss").clicked() {
                        dismiss = Some(k);
                    }
                    ui.colored_label(
                        theme::ERROR_TEXT,
                        format!("Error: {}: {}", error.source, error.message),
                    );
                });
            });
    }
    if let Some(k) = dismiss {
        bench.errors.remove(k);
    }
    if let Some(note) = bench.notes.last().cloned() {
        ui.horizontal(|ui| {
            if ui.small_button("Dismiss").clicked() {
                bench.notes.clear();
            }
            ui.label(note);
        });
    }
}
