//! Error banners over the top of the 3D view: each names its file once and wraps its whole
//! reason; beyond two they collapse into a counted list. They float over the view, so the view
//! never moves when one appears or goes.

use crate::app::Workbench;
use crate::command::{Command, Commands};
use crate::theme;

/// Banners shown one by one before the rest collapse into a list.
const SHOWN: usize = 2;

/// Shows the banners over `view_rect`.
pub fn show(ui: &mut egui::Ui, bench: &Workbench, commands: &mut Commands, view_rect: egui::Rect) {
    if bench.errors.is_empty() {
        return;
    }
    let mut dismiss = None;
    let mut dismiss_all = false;
    let width = (view_rect.width() - 16.0).clamp(120.0, 900.0);
    egui::Area::new(egui::Id::unique("error banners"))
        .order(egui::Order::Foreground)
        .fixed_pos(view_rect.min + egui::vec2(8.0, 40.0))
        .show(ui.ctx(), |ui| {
            ui.set_max_width(width);
            let newest_first: Vec<usize> = (0..bench.errors.len()).rev().collect();
            for &k in newest_first.iter().take(SHOWN) {
                banner(ui, &bench.errors[k], width, || dismiss = Some(k));
            }
            let rest = &newest_first[SHOWN.min(newest_first.len())..];
            if !rest.is_empty() || bench.errors.len() > 1 {
                frame().show(ui, |ui| {
                    ui.set_width(width - 12.0);
                    ui.horizontal(|ui| {
                        ui.colored_label(
                            theme::ERROR_TEXT,
                            format!("{} errors", bench.errors.len()),
                        );
                        if ui.button("Dismiss all").clicked() {
                            dismiss_all = true;
                        }
                    });
                    if !rest.is_empty() {
                        egui::CollapsingHeader::new(format!("{} older", rest.len()))
                            .id_salt("older errors")
                            .show(ui, |ui| {
                                egui::ScrollArea::vertical()
                                    .max_height(220.0)
                                    .show(ui, |ui| {
                                        for &k in rest {
                                            let e = &bench.errors[k];
                                            ui.horizontal(|ui| {
                                                if ui.small_button("Dismiss").clicked() {
                                                    dismiss = Some(k);
                                                }
                                                ui.add(
                                                    egui::Label::new(
                                                        egui::RichText::new(e.text())
                                                            .color(theme::ERROR_TEXT),
                                                    )
                                                    .wrap(),
                                                );
                                            });
                                        }
                                    });
                            });
                    }
                });
            }
        });
    if dismiss_all {
        commands.send(Command::DismissErrors);
    } else if let Some(k) = dismiss {
        commands.send(Command::DismissError(k));
    }
}

fn banner(ui: &mut egui::Ui, error: &crate::app::UiError, width: f32, dismiss: impl FnOnce()) {
    frame().show(ui, |ui| {
        ui.set_width(width - 12.0);
        ui.horizontal_top(|ui| {
            if ui.button("Dismiss").clicked() {
                dismiss();
            }
            if ui
                .small_button("Copy")
                .on_hover_text("Copy the message")
                .clicked()
            {
                ui.ctx().copy_text(error.text());
            }
            ui.add(
                egui::Label::new(egui::RichText::new(error.text()).color(theme::ERROR_TEXT)).wrap(),
            )
            .on_hover_text(error.text());
        });
    });
}

fn frame() -> egui::Frame {
    egui::Frame::new()
        .fill(theme::ERROR_FILL)
        .inner_margin(6.0)
        .corner_radius(4.0)
}
