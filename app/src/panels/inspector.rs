//! The right panel: the legend of the colour mode and the picked point's features.

use super::Context;
use super::hand::ReadoutCache;
use crate::app::Workbench;
use crate::colouring;
use crate::theme;

/// Shows the right panel.
pub fn show(
    ui: &mut egui::Ui,
    cx: &mut Context<'_>,
    readouts: &mut ReadoutCache,
    view: &super::view::ViewState,
) {
    // The content wraps to the panel's width, and scrolls sideways where it cannot: nothing in
    // it may widen the panel (the view would jump as colour modes or picked points change).
    egui::Panel::right("inspector")
        .default_size(270.0)
        .size_range(200.0..=600.0)
        .resizable(true)
        .show(ui, |ui| {
            egui::ScrollArea::both()
                .auto_shrink([false, false])
                .show(ui, |ui| contents(ui, cx, readouts, view));
        });
}

fn contents(
    ui: &mut egui::Ui,
    cx: &mut Context<'_>,
    readouts: &mut ReadoutCache,
    view: &super::view::ViewState,
) {
    let bench = cx.bench;
    {
        let label = ui.heading("Colours");
        egui::ComboBox::from_id_salt("colour mode")
            .selected_text(cx.settings.colour_mode.label())
            .width(ui.available_width() - 8.0)
            .show_ui(ui, |ui| {
                for mode in colouring::ColourMode::ALL {
                    ui.selectable_value(&mut cx.settings.colour_mode, mode, mode.label());
                }
            })
            .response
            .labelled_by(label.id);
        let range = bench
            .active_document()
            .and_then(|d| d.computed.as_ref())
            .and_then(|c| c.variance_range);
        for entry in colouring::legend(cx.settings.colour_mode, range) {
            ui.horizontal(|ui| {
                swatch(ui, &entry.colours);
                ui.add(egui::Label::new(&entry.text).wrap());
            });
        }
        if cx.settings.crop.enabled && cx.settings.show_excluded {
            ui.horizontal(|ui| {
                swatch(ui, &[theme::EXCLUDED]);
                ui.label("outside the crop box");
            });
        }
        ui.separator();
        ui.heading("Point");
        point(ui, bench, view);
        super::hand::readouts(ui, bench, readouts);
        ui.separator();
        ui.weak("Left drag orbits, right/middle or shift drag pans, wheel zooms to the cursor, F fits, click picks");
    }
}

fn swatch(ui: &mut egui::Ui, colours: &[[u8; 3]]) {
    let (rect, _) = ui.allocate_exact_size(egui::vec2(36.0, 14.0), egui::Sense::hover());
    let n = colours.len().max(1);
    let w = rect.width() / n as f32;
    for (k, c) in colours.iter().enumerate() {
        let r = egui::Rect::from_min_size(
            rect.min + egui::vec2(w * k as f32, 0.0),
            egui::vec2(w + 0.5, rect.height()),
        );
        ui.painter().rect_filled(r, 0.0, theme::color32(*c));
    }
}

fn point(ui: &mut egui::Ui, bench: &Workbench, view: &super::view::ViewState) {
    let Some(doc) = bench.active_document() else {
        ui.label("no cloud");
        return;
    };
    let Some(i) = view.shown_point() else {
        ui.label("hover or click a point");
        return;
    };
    let i = i as usize;
    let Some(p) = doc.cloud.positions().get(i) else {
        return;
    };
    let pinned = view.selected.is_some();
    egui::Grid::new("point").num_columns(2).show(ui, |ui| {
        let mut row = |k: &str, v: String| {
            ui.label(k);
            ui.monospace(v);
            ui.end_row();
        };
        row(
            "index",
            format!("{i}{}", if pinned { " (pinned)" } else { "" }),
        );
        for (axis, v) in ["x (m)", "y (m)", "z (m)"].iter().zip(p) {
            row(axis, format!("{v:.4}"));
        }
        row("grey", format!("{:.4}", doc.cloud.grey()[i]));
        let Some(computed) = &doc.computed else {
            row("features", "computing…".to_owned());
            return;
        };
        let Some(j) = computed.feature_index(i) else {
            row("features", "none: cropped or excluded".to_owned());
            return;
        };
        let f = &computed.features;
        row("abs_ny", format!("{:.4}", f.abs_ny[j]));
        row("variance", format!("{:.3e}", f.variance[j]));
        row("neighbours", f.neighbours[j].to_string());
        row("degenerate", yes_no(f.degenerate[j]));
        let texture = doc
            .labels
            .as_ref()
            .map_or("—".to_owned(), |l| yes_no(l.texture[j]));
        row("texture", texture);
        row("radius (m)", format!("{}", computed.key.radius_m));
    });
}

fn yes_no(b: bool) -> String {
    if b { "yes".to_owned() } else { "no".to_owned() }
}
