//! Histograms of abs_ny and of variance (log axis) with draggable threshold lines, and counts.

use egui_plot::{Bar, BarChart, Plot, VLine};

use super::Context;
use crate::app::Workbench;
use crate::histogram::Histogram;
use crate::theme;

/// Height of each plot.
const PLOT_HEIGHT: f32 = 110.0;

/// Shows both histograms and the counts of the active document.
pub fn show(ui: &mut egui::Ui, cx: &mut Context<'_>) {
    let bench = cx.bench;
    let Some(doc) = bench.active.and_then(|i| bench.documents.get(i)) else {
        ui.label("Open a cloud to see its histograms");
        return;
    };
    let Some(computed) = &doc.computed else {
        ui.label("Computing features…");
        return;
    };
    ui.label("abs_ny (drag to set the normal threshold)");
    if let Some(x) = plot(
        ui,
        "abs_ny histogram",
        &computed.abs_ny_histogram,
        cx.settings.normal_threshold,
    ) {
        cx.settings.normal_threshold = super::numeric::round_significant(x.clamp(0.0, 1.0), 3);
    }
    ui.label("log10 variance (drag to set the variance threshold)");
    let log_threshold = if cx.settings.variance_threshold > 0.0 {
        cx.settings.variance_threshold.log10()
    } else {
        computed.variance_histogram.min_x
    };
    if let Some(x) = plot(
        ui,
        "variance histogram",
        &computed.variance_histogram,
        log_threshold,
    ) {
        cx.settings.variance_threshold =
            super::numeric::round_significant(10f64.powf(x).clamp(0.0, 0.25), 3);
    }
    // The log histogram already counted what it could not place: the zero variances.
    let zero_variance = computed.variance_histogram.left_out;
    if zero_variance > 0 {
        ui.weak(format!(
            "{zero_variance} points with zero variance are off the log axis"
        ));
    }
    ui.separator();
    counts(ui, bench);
}

/// Draws one histogram; returns the x the user clicked or dragged to.
fn plot(ui: &mut egui::Ui, id: &str, histogram: &Histogram, threshold_x: f64) -> Option<f64> {
    let bars: Vec<Bar> = histogram
        .counts
        .iter()
        .enumerate()
        .map(|(k, &c)| {
            Bar::new(
                histogram.min_x + (k as f64 + 0.5) * histogram.bin_width,
                f64::from(c),
            )
            .width(histogram.bin_width)
        })
        .collect();
    let response = Plot::new(id)
        .height(PLOT_HEIGHT)
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .allow_boxed_zoom(false)
        .allow_double_click_reset(false)
        .show_y(false)
        .include_x(histogram.min_x)
        .include_x(histogram.max_x())
        .include_y(0.0)
        .show(ui, |plot_ui| {
            plot_ui.bar_chart(BarChart::new("count", bars).color(theme::HISTOGRAM));
            plot_ui.vline(
                VLine::new("threshold", threshold_x)
                    .color(theme::THRESHOLD_LINE)
                    .width(2.0),
            );
            let response = plot_ui.response();
            if response.dragged() || response.clicked() || response.drag_started() {
                response
                    .interact_pointer_pos()
                    .map(|pos| plot_ui.plot_from_screen(pos).x)
            } else {
                None
            }
        });
    response.inner
}

fn counts(ui: &mut egui::Ui, bench: &Workbench) {
    let Some(doc) = bench.active_document() else {
        return;
    };
    egui::Grid::new("counts").num_columns(2).show(ui, |ui| {
        ui.label("Points");
        ui.label(doc.cloud.len().to_string());
        ui.end_row();
        let excluded = bench
            .active_is_dataset_view()
            .then(|| bench.dataset.as_ref()?.current_overrides())
            .flatten()
            .map_or(0, |o| o.excluded.len());
        if excluded > 0 {
            ui.label("Excluded by annotation");
            ui.label(excluded.to_string());
            ui.end_row();
        }
        if let Some(c) = &doc.computed
            && c.kept.is_some()
        {
            ui.label("Taking part")
                .on_hover_text("Points inside the crop box and not excluded by annotation");
            ui.label(c.features.len().to_string());
            ui.end_row();
        }
        match (&doc.labels, &doc.labels_error) {
            (Some(labels), _) => {
                ui.label("Texture points");
                let text = bench
                    .texture_count()
                    .map_or(labels.texture_count.to_string(), |c| c.figures());
                ui.add(egui::Label::new(text).wrap());
                ui.end_row();
                ui.label("Degenerate points");
                ui.label(labels.degenerate_count.to_string());
                ui.end_row();
            }
            (None, Some(error)) => {
                ui.label("Texture points");
                ui.colored_label(theme::INVALID_ENTRY, error);
                ui.end_row();
            }
            (None, None) => {}
        }
    });
}
