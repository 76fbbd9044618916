//! A numeric entry that validates: out-of-range or unparsable input is reported beside the field
//! and not applied (never silently clamped).

use crate::theme;

#[derive(Clone, Default)]
struct EntryState {
    text: String,
    error: Option<String>,
    editing: bool,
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
    let id = ui.make_persistent_id(id_salt);
    let mut state: EntryState = ui.data_mut(|d| d.get_temp(id)).unwrap_or_default();
    if !state.editing && state.error.is_none() {
        state.text = format_value(*value);
    }
    let response = ui
        .add(
            egui::TextEdit::singleline(&mut state.text)
                .id(id.with("text"))
                .desired_width(width)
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
                }
                Err(message) => state.error = Some(message),
            },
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

/// Shortest text that reads back as the same value.
fn format_value(v: f64) -> String {
    format!("{v}")
}
