//! The parameter panel: leaf size, radius, thresholds, up axis, crop, then histograms and counts.

use tactile_core::texture::{ALLOWED_LEAF_SIZES, FeatureParams, Thresholds, UpAxis};

use super::Context;
use super::{histograms, numeric};
use crate::settings::{CropSettings, Settings};

/// Limits of the radius slider (the entry accepts anything the core accepts).
const RADIUS_SLIDER_M: std::ops::RangeInclusive<f64> = 0.001..=0.5;
/// Limits of the variance slider (grey is 0..1, so variance is at most 0.25).
const VARIANCE_SLIDER: std::ops::RangeInclusive<f64> = 0.0..=0.25;

/// A radius for the cloud whose bounding-box diagonal is `diagonal_m` (0 before one is open).
fn check_radius(v: f64, diagonal_m: f64) -> Result<(), String> {
    FeatureParams {
        radius_m: v,
        ..FeatureParams::default()
    }
    .validate_for(diagonal_m)
    .map_err(|e| e.to_string())
}

fn check_normal(v: f64) -> Result<(), String> {
    Thresholds {
        normal: v,
        ..Thresholds::default()
    }
    .validate()
    .map_err(|e| e.to_string())
}

fn check_variance(v: f64) -> Result<(), String> {
    Thresholds {
        variance: v,
        ..Thresholds::default()
    }
    .validate()
    .map_err(|e| e.to_string())
}

/// Shows the left panel.
pub fn show(ui: &mut egui::Ui, cx: &mut Context<'_>) {
    egui::Panel::left("parameters")
        .default_size(310.0)
        .resizable(true)
        .show(ui, |ui| {
            // Scrolls sideways rather than widen the panel (the view would jump).
            egui::ScrollArea::both()
                .auto_shrink([false, false])
                .show(ui, |ui| {
                    ui.heading("Parameters");
                    let diagonal_m = cx
                        .bench
                        .active_document()
                        .and_then(|d| d.cloud.bounds())
                        .map_or(0.0, |b| b.diagonal());
                    parameters(ui, cx.settings, diagonal_m);
                    ui.separator();
                    crop(ui, &mut cx.settings.crop, cx.bench.active_document());
                    ui.separator();
                    histograms::show(ui, cx);
                });
        });
}

fn parameters(ui: &mut egui::Ui, s: &mut Settings, diagonal_m: f64) {
    egui::Grid::new("params")
        .num_columns(2)
        .spacing([8.0, 6.0])
        .show(ui, |ui| {
            let label = ui.label("Leaf size");
            egui::ComboBox::from_id_salt("leaf size")
                .selected_text(s.leaf_size.to_string())
                .show_ui(ui, |ui| {
                    for &size in ALLOWED_LEAF_SIZES {
                        ui.selectable_value(&mut s.leaf_size, size, size.to_string());
                    }
                })
                .response
                .labelled_by(label.id);
            ui.end_row();

            let label = ui.label("Radius (m)");
            ui.vertical(|ui| {
                let (response, changed) = numeric::slider(ui, &mut s.radius_m, |v| {
                    egui::Slider::new(v, RADIUS_SLIDER_M)
                        .logarithmic(true)
                        .show_value(false)
                });
                if changed {
                    s.radius_m = numeric::round_significant(s.radius_m, 3);
                }
                response.labelled_by(label.id).on_hover_text(
                    "Neighbourhood radius; changing it recomputes in the background. \
                     Type a value beyond the slider's range in the field below",
                );
                numeric::entry(ui, "radius entry", label.id, &mut s.radius_m, 90.0, |v| {
                    check_radius(v, diagonal_m)
                });
            });
            ui.end_row();

            let label = ui.label("Normal threshold");
            ui.vertical(|ui| {
                let (response, _) = numeric::slider(ui, &mut s.normal_threshold, |v| {
                    egui::Slider::new(v, 0.0..=1.0)
                        .max_decimals(3)
                        .show_value(false)
                });
                response
                    .labelled_by(label.id)
                    .on_hover_text("abs_ny must be at least this");
                numeric::entry(
                    ui,
                    "normal entry",
                    label.id,
                    &mut s.normal_threshold,
                    90.0,
                    check_normal,
                );
            });
            ui.end_row();

            let label = ui.label("Variance threshold");
            ui.vertical(|ui| {
                let (response, changed) = numeric::slider(ui, &mut s.variance_threshold, |v| {
                    egui::Slider::new(v, VARIANCE_SLIDER)
                        .logarithmic(true)
                        .smallest_positive(1e-6)
                        .show_value(false)
                });
                if changed {
                    s.variance_threshold = numeric::round_significant(s.variance_threshold, 3);
                }
                response
                    .labelled_by(label.id)
                    .on_hover_text("Grey variance must be at least this");
                numeric::entry(
                    ui,
                    "variance entry",
                    label.id,
                    &mut s.variance_threshold,
                    90.0,
                    check_variance,
                );
            });
            ui.end_row();

            ui.label("Up axis");
            ui.horizontal(|ui| {
                for axis in [UpAxis::X, UpAxis::Y, UpAxis::Z] {
                    ui.radio_value(&mut s.up, axis, axis.name());
                }
            });
            ui.end_row();

            let label = ui.label("Point size (px)");
            ui.add(egui::Slider::new(&mut s.point_size_px, 1.0..=12.0))
                .labelled_by(label.id);
            ui.end_row();
        });
    if ui
        .button("Paper defaults")
        .on_hover_text("Radius 0.05 m, leaf 32, thresholds 0.15 and 0.002")
        .clicked()
    {
        let defaults = Settings::default();
        s.radius_m = defaults.radius_m;
        s.leaf_size = defaults.leaf_size;
        s.up = defaults.up;
        s.normal_threshold = defaults.normal_threshold;
        s.variance_threshold = defaults.variance_threshold;
        numeric::reset_all(ui.ctx());
    }
}

fn crop(ui: &mut egui::Ui, crop: &mut CropSettings, doc: Option<&crate::document::Document>) {
    ui.horizontal(|ui| {
        let before = crop.enabled;
        ui.checkbox(&mut crop.enabled, "Pass-through crop");
        if crop.enabled && !before {
            // Start from the cloud's bounds, so that switching it on keeps every point.
            if let Some(b) = doc.and_then(|d| d.cloud.bounds()) {
                crop.min_m = b.min;
                crop.max_m = b.max;
            }
        }
        if let Some(b) = doc.and_then(|d| d.cloud.bounds())
            && ui.small_button("Reset to bounds").clicked()
        {
            crop.min_m = b.min;
            crop.max_m = b.max;
        }
    });
    if !crop.enabled {
        return;
    }
    let mut edited = *crop;
    egui::Grid::new("crop").num_columns(3).show(ui, |ui| {
        for (a, name) in ["x", "y", "z"].iter().enumerate() {
            let label = ui.label(format!("{name} (m)"));
            ui.add(
                egui::DragValue::new(&mut edited.min_m[a])
                    .speed(0.002)
                    .max_decimals(4)
                    .prefix("min "),
            )
            .labelled_by(label.id);
            ui.add(
                egui::DragValue::new(&mut edited.max_m[a])
                    .speed(0.002)
                    .max_decimals(4)
                    .prefix("max "),
            )
            .labelled_by(label.id);
            ui.end_row();
        }
    });
    match edited.crop_box().map(|b| b.validate()) {
        Some(Err(e)) => {
            ui.colored_label(crate::theme::INVALID_ENTRY, format!("not applied: {e}"));
        }
        _ => *crop = edited,
    }
}
