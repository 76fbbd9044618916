//! A numeric entry that validates: out-of-range or unparsable input is reported beside the field
//! and not applied (never silently clamped).

use crate::theme;

#[derive(Clone, Default)]
struct EntryState {
    text: String,
    error: Option<String>,
    editing: bool,
    /// The value in effect when the text was last shown: a change from elsewhere (a slider, a
    /// reset, a preset) replaces the text and clears a stale error.
    shown_value: Option<u64>,
}

/// Shows an entry for `value`; returns true when a valid new value was applied.
pub fn entry(
    ui: &mut egui::Ui,
    id_salt: &str,
    label: egui::Id,
    value: &mut f64,
    width: f32,
    validate: impl Fn(f64) -> Result<(), String>,
) -> bool {
    let id = egui::Id::unique(("numeric entry", id_salt));
    let mut state: EntryState = ui.data_mut(|d| d.get_temp(id)).unwrap_or_default();
    if state.shown_value != Some(value.to_bits()) {
        state.error = None;
        state.editing = false;
        state.shown_value = Some(value.to_bits());
    }
    if !state.editing && state.error.is_none() {
        state.text = format_value(*value);
    }
    let response = ui
        .add(
            egui::TextEdit::singleline(&mut state.text)
                .id(id.with("text"))
                .desired_width(width)
                .min_size(egui::vec2(width, 0.0))
                .text_color_opt(state.error.as_ref().map(|_| theme::INVALID_ENTRY)),
        )
        .labelled_by(label);
    let mut applied = false;
    if response.gained_focus() || response.changed() {
        state.editing = true;
    }
    if response.lost_focus() {
        state.editing = false;
        let text = state.text.trim().to_owned();
        match text.parse::<f64>() {
            Ok(v) => match validate(v) {
                Ok(()) => {
                    applied = v != *value;
                    *value = v;
                    state.error = None;
                    state.text = format_value(v);
                    state.shown_value = Some(v.to_bits());
                }
                Err(message) => state.error = Some(message),
            },
            Err(_) if text.is_empty() => state.error = Some("enter a number".to_owned()),
            Err(_) => state.error = Some(format!("'{text}' is not a number")),
        }
    }
    if let Some(error) = &state.error {
        response.on_hover_text(error.clone());
        ui.colored_label(theme::INVALID_ENTRY, error);
    }
    ui.data_mut(|d| d.insert_temp(id, state));
    applied
}

/// Forgets every entry's text and error, so that each shows the value in effect (after a
/// reset or a preset replaced the values).
pub fn reset_all(ctx: &egui::Context) {
    ctx.data_mut(|d| d.remove_by_type::<EntryState>());
}

/// Shortest text that reads back as the same value.
fn format_value(v: f64) -> String {
    format!("{v}")
}

/// `v` rounded to `digits` significant digits, for values picked by pointer (a histogram drag
/// lands on 0.248288662; the user meant 0.248).
pub fn round_significant(v: f64, digits: i32) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let scale = 10f64.powi(digits - 1 - v.abs().log10().floor() as i32);
    let rounded = (v * scale).round() / scale;
    // Printing and parsing again removes the binary residue of the division.
    format!("{rounded:.12}").parse().unwrap_or(rounded)
}

/// A slider that changes `value` only when the user moves it (pointer or keys): its range and
/// rounding never rewrite a value set elsewhere — typed, reset or advanced by playback.
/// Returns the response and whether the user changed the value.
pub fn slider(
    ui: &mut egui::Ui,
    value: &mut f64,
    build: impl FnOnce(&mut f64) -> egui::Slider<'_>,
) -> (egui::Response, bool) {
    let mut shown = *value;
    let response = ui.add(build(&mut shown).clamping(egui::SliderClamping::Never));
    let keys = response.has_focus()
        && ui.input(|i| {
            i.events
                .iter()
                .any(|e| matches!(e, egui::Event::Key { pressed: true, .. }))
        });
    // Assistive technology (and the UI tests) set a slider's value through AccessKit.
    let assisted = ui.input(|i| {
        i.has_accesskit_action_request(response.id, egui::accesskit::Action::SetValue)
            || i.has_accesskit_action_request(response.id, egui::accesskit::Action::Increment)
            || i.has_accesskit_action_request(response.id, egui::accesskit::Action::Decrement)
    });
    let touched = response.interact_pointer_pos().is_some()
        || response.is_pointer_button_down_on()
        || keys
        || assisted;
    let changed = touched && shown != *value;
    if changed {
        *value = shown;
    }
    (response, changed)
}
