//! The hand panel: recording, timeline (play, pause, scrub, speed, loop), actuator curves,
//! manual actuators and the wrist pose; and the contacts' pseudo-tactile readout.

use std::path::PathBuf;

use egui_plot::{Line, Plot, PlotPoints, VLine};
use tactile_core::hand::actuators::ACTUATOR_NAMES;
use tactile_core::hand::recording::WristPose;
use tactile_core::hand::{ActuatorUnits, Finger};

use super::Context;
use crate::app::Workbench;
use crate::command::{Command, HandCommand};
use crate::hand_view::HandState;
use crate::theme;

/// Smallest height of the actuator plot; the panel is resizable above it.
const MIN_PLOT_HEIGHT: f32 = 120.0;

/// The hand panel's own fields.
pub struct HandPanel {
    /// Text of the recording path field.
    pub path_entry: String,
    /// Where "Export GIF" writes.
    pub export_path: String,
    /// Frames in an exported replay.
    pub export_frames: usize,
    /// Also write the frames as PNG files (in `<gif name>_frames/`).
    pub export_pngs: bool,
    /// Export the whole window (panels and view) rather than the 3D view alone.
    pub export_with_panels: bool,
    /// Where "Save keyed recording" writes.
    pub save_path: String,
    /// The live link's serial port.
    pub live_port: String,
    /// Where the live recording writes.
    pub live_record_path: String,
}

impl Default for HandPanel {
    fn default() -> Self {
        HandPanel {
            path_entry: String::new(),
            export_path: "replay.gif".to_owned(),
            export_frames: 30,
            export_pngs: false,
            export_with_panels: false,
            save_path: "keyed-grasp.csv".to_owned(),
            live_port: default_port(),
            live_record_path: "live-grasp.csv".to_owned(),
        }
    }
}

/// What the panel's widgets edit: copies of the hand's state, sent as commands when changed.
struct Edited {
    display: crate::hand_view::HandDisplay,
    playing: bool,
    time_s: f64,
    speed: f64,
    looping: bool,
    actuators_rad: [f64; 8],
    joints: Vec<f64>,
    wrist: WristPose,
    key_interval_s: f64,
}

impl Edited {
    fn of(hand: &HandState) -> Edited {
        Edited {
            display: hand.display,
            playing: hand.playback.playing,
            time_s: hand.playback.time_s,
            speed: hand.playback.speed,
            looping: hand.playback.looping,
            actuators_rad: hand.posing.actuators_rad,
            joints: hand.posing.joints.clone(),
            wrist: hand.posing.wrist,
            key_interval_s: hand.posing.key_interval_s,
        }
    }

    /// The commands that make `hand` match these copies.
    fn send_changes(&self, hand: &HandState, cx: &mut Context<'_>) {
        let before = Edited::of(hand);
        let mut send = |c| cx.send(Command::Hand(c));
        if self.display != before.display {
            send(HandCommand::Display(self.display));
        }
        // A scrub pauses; Play at the end starts again (see `HandCommand::Play`).
        if self.time_s != before.time_s {
            send(HandCommand::Seek(self.time_s));
        }
        if self.playing != before.playing {
            send(HandCommand::Play(self.playing));
        }
        if self.speed != before.speed {
            send(HandCommand::Speed(self.speed));
        }
        if self.looping != before.looping {
            send(HandCommand::Looping(self.looping));
        }
        if self.actuators_rad != before.actuators_rad {
            send(HandCommand::Actuators(self.actuators_rad));
        }
        if self.joints != before.joints {
            send(HandCommand::Joints(self.joints.clone()));
        }
        if self.wrist != before.wrist {
            send(HandCommand::Wrist(self.wrist));
        }
        if self.key_interval_s != before.key_interval_s {
            send(HandCommand::KeyInterval(self.key_interval_s));
        }
    }
}

/// Shows the bottom hand panel.
pub fn show(ui: &mut egui::Ui, cx: &mut Context<'_>, panel: &mut HandPanel) {
    let bench = cx.bench;
    let shown_cloud = bench.active_document().map(|d| d.file_name());
    egui::Panel::bottom("hand")
        .resizable(true)
        .default_size(300.0)
        .show(ui, |ui| {
            let Some(hand) = bench.hand.as_ref() else {
                ui.label("The hand model could not be loaded");
                return;
            };
            let mut edited = Edited::of(hand);
            ui.horizontal_wrapped(|ui| {
                if ui.checkbox(&mut edited.display.visible, "Hand").changed()
                    && edited.display.visible
                    && hand.playback.recording.is_none()
                    && hand.posing.wrist == Default::default()
                {
                    cx.send(Command::Hand(HandCommand::PlaceInFront));
                }
                ui.checkbox(&mut edited.display.translucent, "See-through")
                    .on_hover_text("Draw the hand translucent over the cloud");
                ui.checkbox(&mut edited.display.gizmo, "Gizmo").on_hover_text(
                    "Drag the arrows to move the wrist, the rings to turn it (manual posing)",
                );
                let model = match &hand.model.path {
                    Some(p) => p
                        .file_name()
                        .map(|n| n.to_string_lossy().into_owned())
                        .unwrap_or_default(),
                    None => "bundled RH8D".to_owned(),
                };
                ui.weak(format!("model: {model} ({})", hand.model.robot.name))
                    .on_hover_text("Open a .urdf file (File ▸ Open, the path field or drag and drop) to use another model");
                let label = ui.label("Recording:");
                let response = ui
                    .add(
                        egui::TextEdit::singleline(&mut panel.path_entry)
                            .hint_text("a .csv or .json grasp recording, Enter")
                            .desired_width(260.0),
                    )
                    .labelled_by(label.id);
                let enter = response.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
                if enter || ui.button("Open recording").clicked() {
                    let path = PathBuf::from(panel.path_entry.trim());
                    cx.send(Command::Hand(HandCommand::OpenRecording(path)));
                }
                if let Some((path, r)) = &hand.playback.recording {
                    let name = path
                        .file_name()
                        .map(|n| n.to_string_lossy().into_owned())
                        .unwrap_or_default();
                    let what = if r.is_joint_recording() {
                        let n = r.metadata.joints.len();
                        format!("{n} joint{}", if n == 1 { "" } else { "s" })
                    } else {
                        let side = match r.metadata.hand {
                            tactile_core::hand::recording::HandSide::Right => "right",
                            tactile_core::hand::recording::HandSide::Left => "left",
                        };
                        format!("{side} hand · {} fingers", r.metadata.fingers)
                    };
                    ui.weak(format!("{name} · {what} · {} samples", r.samples.len()));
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
            if hand.model.map.is_some() {
                live_row(ui, hand, cx, panel);
            }
            if let Some(live) = &hand.live {
                live_values(ui, hand, live);
                wrist_row(ui, &mut edited);
            } else if hand.playback.recording.is_some() {
                ui.horizontal_wrapped(|ui| {
                    if ui
                        .button(if edited.playing { "Pause" } else { "Play" })
                        .clicked()
                    {
                        edited.playing = !edited.playing;
                    }
                    let end = hand.duration_s();
                    let label = ui.label("Time (s)");
                    let (scrub, scrubbed) = super::numeric::slider(ui, &mut edited.time_s, |t| {
                        egui::Slider::new(t, 0.0..=end).max_decimals(3)
                    });
                    scrub.labelled_by(label.id);
                    if scrubbed {
                        edited.playing = false;
                    }
                    let label = ui.label("Speed");
                    egui::ComboBox::from_id_salt("speed")
                        .selected_text(format!("{}×", edited.speed))
                        .show_ui(ui, |ui| {
                            for s in [0.1, 0.25, 0.5, 1.0, 2.0, 4.0] {
                                ui.selectable_value(&mut edited.speed, s, format!("{s}×"));
                            }
                        })
                        .response
                        .labelled_by(label.id);
                    ui.checkbox(&mut edited.looping, "Loop");
                    if ui.button("Frame hand").clicked() {
                        cx.send(Command::Hand(HandCommand::Frame));
                    }
                    if ui
                        .button("Manual")
                        .on_hover_text("Leave the recording and drive the actuators by hand")
                        .clicked()
                    {
                        cx.send(Command::Hand(HandCommand::ToManual));
                    }
                });
                ui.horizontal_wrapped(|ui| {
                    let label = ui.label("Export replay to");
                    ui.add(
                        egui::TextEdit::singleline(&mut panel.export_path).desired_width(180.0),
                    )
                    .labelled_by(label.id);
                    let label = ui.label("frames");
                    let mut frames = panel.export_frames as f64;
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
                        panel.export_frames = frames as usize;
                    }
                    ui.checkbox(&mut panel.export_pngs, "PNG frames too");
                    ui.checkbox(&mut panel.export_with_panels, "with the panels")
                        .on_hover_text("Off: the 3D view alone, without its buttons");
                    if ui
                        .button("Export GIF")
                        .on_hover_text(
                            "Render the recording from this view as an animated GIF, in the background",
                        )
                        .clicked()
                    {
                        cx.send(Command::Hand(export_command(panel)));
                    }
                });
                curves(ui, hand);
            } else {
                manual(ui, hand, &mut edited);
                if let Some(reason) = &hand.model.not_rh8d {
                    let n = hand.model.joints.len();
                    ui.weak(format!(
                        "Not an RH8D: posed, keyed and recorded by its {n} independent joint{}",
                        if n == 1 { "" } else { "s" }
                    ))
                    .on_hover_text(reason);
                }
                ui.horizontal(|ui| {
                    if ui
                        .button("Key pose")
                        .on_hover_text("Append the sliders' pose to a new recording")
                        .clicked()
                    {
                        cx.send(Command::Hand(HandCommand::KeyPose));
                    }
                    let label = ui.label("every (s)");
                    super::numeric::entry(
                        ui,
                        "key interval",
                        label.id,
                        &mut edited.key_interval_s,
                        50.0,
                        |v| {
                            if (0.01..=60.0).contains(&v) {
                                Ok(())
                            } else {
                                Err(format!("keys are 0.01 to 60 s apart, not {v}"))
                            }
                        },
                    );
                    ui.label(format!("{} keyed", hand.posing.keyed.len()));
                    if !hand.posing.keyed.is_empty() && ui.button("Clear keys").clicked() {
                        cx.send(Command::Hand(HandCommand::ClearKeys));
                    }
                    let label = ui.label("Save to");
                    ui.add(egui::TextEdit::singleline(&mut panel.save_path).desired_width(180.0))
                        .labelled_by(label.id);
                    if ui.button("Save keyed recording").clicked() {
                        let path = PathBuf::from(panel.save_path.trim());
                        cx.send(Command::Hand(HandCommand::SaveKeyed(path)));
                    }
                });
            }
            edited.send_changes(hand, cx);
        });
}

/// The first serial port the system lists, else the usual USB adapter's path.
fn default_port() -> String {
    tactile_core::live::available_ports()
        .into_iter()
        .find(|p| p.contains("USB") || p.contains("ACM") || p.contains("usbserial"))
        .unwrap_or_else(|| {
            if cfg!(windows) {
                "COM3".to_owned()
            } else {
                "/dev/ttyUSB0".to_owned()
            }
        })
}

/// The live link: port, connect and disconnect, status, recording.
fn live_row(ui: &mut egui::Ui, hand: &HandState, cx: &mut Context<'_>, panel: &mut HandPanel) {
    use tactile_core::live::{LinkState, ReadMode};
    ui.horizontal_wrapped(|ui| {
        let label = ui.label("Live hand:");
        let Some(live) = &hand.live else {
            ui.add(
                egui::TextEdit::singleline(&mut panel.live_port)
                    .hint_text("serial port, e.g. /dev/ttyUSB0")
                    .desired_width(200.0),
            )
            .labelled_by(label.id)
            .on_hover_text(
                "The hand's USB serial adapter (protocol 1.0, 1 Mbaud, IDs 30 and 31..38)",
            );
            egui::ComboBox::from_id_salt("live ports")
                .selected_text("ports")
                .show_ui(ui, |ui| {
                    let ports = tactile_core::live::available_ports();
                    if ports.is_empty() {
                        ui.weak("no serial port found");
                    }
                    for p in ports {
                        if ui.selectable_label(panel.live_port == p, &p).clicked() {
                            panel.live_port = p;
                        }
                    }
                })
                .response
                .on_hover_text("The serial ports the system lists");
            if ui
                .button("Connect")
                .on_hover_text("Mirror the real hand: its actuators drive the model")
                .clicked()
            {
                let port = panel.live_port.trim().to_owned();
                cx.send(Command::Hand(HandCommand::LiveConnect(port)));
            }
            return;
        };
        ui.label(&live.port);
        if ui.button("Disconnect").clicked() {
            cx.send(Command::Hand(HandCommand::LiveDisconnect));
        }
        let s = &live.status;
        let (colour, state) = match &s.state {
            LinkState::Connecting => (theme::WARNING, "connecting".to_owned()),
            LinkState::Connected(ReadMode::Sync) => (theme::OK, "connected (sync read)".to_owned()),
            LinkState::Connected(ReadMode::OneByOne) => {
                (theme::OK, "connected (one ID at a time)".to_owned())
            }
            LinkState::Lost => (theme::WARNING, "lost, connecting again".to_owned()),
            LinkState::Stopped => (theme::WARNING, "stopped".to_owned()),
        };
        ui.colored_label(colour, state);
        ui.label(format!("{:.0} samples/s", s.rate_hz));
        ui.label(format!("{} errors", s.errors));
        if live.latency.frames > 0 {
            ui.label(format!(
                "shown {:.0} ms after read (mean {:.0})",
                live.latency.last_ms, live.latency.mean_ms
            ))
            .on_hover_text("From the last answer of a sample to the frame that draws it");
        }
        if let Some(e) = &s.last_error {
            ui.colored_label(theme::WARNING, format!("last error: {e}"));
        }
    });
    let Some(live) = &hand.live else {
        return;
    };
    ui.horizontal_wrapped(|ui| match (&live.recording, live.recording_partial()) {
        (Some(r), Some(partial)) => {
            ui.colored_label(
                theme::WARNING,
                format!("Recording {} samples to {}", r.samples(), partial.display()),
            );
            if ui
                .button("Stop and play")
                .on_hover_text("Finish the recording, close the link and play what was recorded")
                .clicked()
            {
                cx.send(Command::Hand(HandCommand::LiveStopRecord));
            }
        }
        _ => {
            let label = ui.label("Record to");
            ui.add(egui::TextEdit::singleline(&mut panel.live_record_path).desired_width(200.0))
                .labelled_by(label.id);
            if ui
                .button("Record")
                .on_hover_text(
                    "Write every sample as the hand reports it (ticks), flushed as it goes",
                )
                .clicked()
            {
                let path = PathBuf::from(panel.live_record_path.trim());
                cx.send(Command::Hand(HandCommand::LiveRecord(path)));
            }
        }
    });
}

/// The live actuator values: raw ticks and radians, those outside their range marked; and
/// the last seconds as curves.
fn live_values(ui: &mut egui::Ui, hand: &HandState, live: &crate::live::LiveSession) {
    let Some(map) = &hand.model.map else {
        return;
    };
    let Some(sample) = &live.latest else {
        ui.weak("no sample yet");
        return;
    };
    let (rad, outside) = live.actuators_rad(map).unwrap_or(([0.0; 8], Vec::new()));
    egui::Grid::new("live actuators")
        .num_columns(8)
        .show(ui, |ui| {
            for k in 0..8 {
                let a = &map.actuators[k];
                ui.label(format!("{} ({})", ACTUATOR_NAMES[k], a.bus_id));
                let text = format!("{} ticks · {:.3} rad", sample.ticks[k], rad[k]);
                if outside.contains(&k) {
                    ui.colored_label(theme::WARNING, format!("{text} · out of range"))
                        .on_hover_text(format!(
                            "Outside {:.0}..{:.0} ticks: drawn at the limit, recorded as reported",
                            a.ticks.0, a.ticks.1
                        ));
                } else {
                    ui.label(text);
                }
                if k % 4 == 3 {
                    ui.end_row();
                }
            }
        });
    let colour = |k: usize| theme::ACTUATORS[k % theme::ACTUATORS.len()];
    Plot::new("live curves")
        .height(ui.available_height().clamp(MIN_PLOT_HEIGHT, 240.0))
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .y_axis_label("ticks")
        .x_axis_label("s")
        .show(ui, |plot_ui| {
            for (k, name) in ACTUATOR_NAMES.iter().enumerate() {
                let points: PlotPoints = live
                    .history
                    .iter()
                    .map(|(t, v)| [*t, f64::from(v[k])])
                    .collect();
                plot_ui.line(Line::new(*name, points).color(colour(k)));
            }
        });
}

/// The export the panel's fields describe.
fn export_command(panel: &HandPanel) -> HandCommand {
    let gif = PathBuf::from(panel.export_path.trim());
    let frames_dir = panel.export_pngs.then(|| {
        let stem = gif
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "replay".to_owned());
        gif.with_file_name(format!("{stem}_frames"))
    });
    HandCommand::Export {
        gif,
        frames_dir,
        frames: panel.export_frames,
        with_panels: panel.export_with_panels,
    }
}

fn curves(ui: &mut egui::Ui, hand: &crate::hand_view::HandState) {
    let Some((_, r)) = &hand.playback.recording else {
        return;
    };
    let units = match r.metadata.units {
        ActuatorUnits::Rad => "rad",
        ActuatorUnits::Deg => "deg",
        ActuatorUnits::Ticks => "ticks",
    };
    // The legend sits above the curves, never over them; drag the panel's top edge to give
    // the plot more height.
    let names = r.channel_names();
    let colour = |k: usize| theme::ACTUATORS[k % theme::ACTUATORS.len()];
    ui.horizontal_wrapped(|ui| {
        for (k, name) in names.iter().enumerate() {
            let (rect, _) = ui.allocate_exact_size(egui::vec2(16.0, 10.0), egui::Sense::hover());
            ui.painter().line_segment(
                [rect.left_center(), rect.right_center()],
                egui::Stroke::new(3.0, colour(k)),
            );
            ui.label(name);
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
            for (k, name) in names.iter().enumerate() {
                let points: PlotPoints = r
                    .samples
                    .iter()
                    .map(|s| [s.time_s, r.channels(s)[k]])
                    .collect();
                plot_ui.line(Line::new(name.as_str(), points).color(colour(k)));
            }
            plot_ui.vline(VLine::new("now", hand.playback.time_s).color(theme::THRESHOLD_LINE));
        });
}

/// Joint sliders per row of the manual grid.
const JOINTS_PER_ROW: usize = 4;

/// A slider and an entry per independent joint, for a robot without the RH8D's actuators.
fn joint_sliders(ui: &mut egui::Ui, hand: &HandState, edited: &mut Edited) {
    use tactile_core::hand::JointKind;
    egui::ScrollArea::vertical()
        .id_salt("joint sliders")
        .max_height(160.0)
        .show(ui, |ui| {
            egui::Grid::new("manual joints")
                .num_columns(2 * JOINTS_PER_ROW)
                .show(ui, |ui| {
                    for (k, &j) in hand.model.joints.iter().enumerate() {
                        let joint = &hand.model.robot.joints[j];
                        let unit = if joint.kind == JointKind::Prismatic {
                            "m"
                        } else {
                            "rad"
                        };
                        let (lo, hi) = hand.model.joint_limits(j);
                        let label = ui.label(format!("{} ({unit})", joint.name));
                        let Some(value) = edited.joints.get_mut(k) else {
                            continue;
                        };
                        ui.horizontal(|ui| {
                            let (response, _) = super::numeric::slider(ui, value, |v| {
                                egui::Slider::new(v, lo..=hi)
                                    .max_decimals(4)
                                    .show_value(false)
                            });
                            response.labelled_by(label.id);
                            super::numeric::entry(
                                ui,
                                &format!("joint {}", joint.name),
                                label.id,
                                value,
                                72.0,
                                |v| {
                                    if (lo..=hi).contains(&v) {
                                        Ok(())
                                    } else {
                                        Err(format!(
                                            "outside the joint's limits {lo:.4}..{hi:.4} {unit}"
                                        ))
                                    }
                                },
                            );
                        });
                        if k % JOINTS_PER_ROW == JOINTS_PER_ROW - 1 {
                            ui.end_row();
                        }
                    }
                });
        });
}

fn manual(ui: &mut egui::Ui, hand: &HandState, edited: &mut Edited) {
    match &hand.model.map {
        Some(map) => actuator_sliders(ui, map, edited),
        None => joint_sliders(ui, hand, edited),
    }
    wrist_row(ui, edited);
}

/// The RH8D's eight actuators, by name and bus ID.
fn actuator_sliders(ui: &mut egui::Ui, map: &tactile_core::hand::ActuatorMap, edited: &mut Edited) {
    egui::Grid::new("manual actuators")
        .num_columns(8)
        .show(ui, |ui| {
            for k in 0..8 {
                let (lo, hi) = map.actuators[k].limits;
                let label = ui.label(format!(
                    "{} ({})",
                    ACTUATOR_NAMES[k], map.actuators[k].bus_id
                ));
                ui.horizontal(|ui| {
                    let (response, _) =
                        super::numeric::slider(ui, &mut edited.actuators_rad[k], |v| {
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
                        &mut edited.actuators_rad[k],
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
}

/// The manual wrist pose, in the cloud frame.
fn wrist_row(ui: &mut egui::Ui, edited: &mut Edited) {
    ui.horizontal(|ui| {
        let w = &mut edited.wrist;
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
#[derive(Default)]
pub struct ReadoutCache {
    /// The readouts shown and the key they were made for.
    shown: Option<(u64, Vec<crate::hand_view::ShownReadout>)>,
    /// The tip whose tactile image is shown enlarged, if any.
    pub enlarged: Option<String>,
}

/// Every finger's contact and tactile readout (or its closest gap), and the localization
/// error when the recording carries measurements.
pub fn readouts(ui: &mut egui::Ui, bench: &Workbench, cache: &mut ReadoutCache) {
    let Some(hand) = bench.hand.as_ref() else {
        return;
    };
    let recording = hand.playback.recording.as_ref().map(|(_, r)| r);
    if recording.is_none() && hand.live.is_none() {
        return;
    }
    // Localization error (the paper's Table 5 layout) when the recording carries measurements.
    let localization = recording.map_or(Ok(None), |r| {
        tactile_core::hand::contacts::localization(&hand.model.robot, r)
    });
    match localization {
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
    if hand.contacts.job.is_some() {
        ui.horizontal(|ui| {
            ui.spinner();
            ui.label("finding contacts…");
        });
        return;
    }
    if hand.contacts.found.is_empty() && hand.contacts.misses.is_empty() {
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
        hand.contacts.generation.hash(&mut h);
        doc.id.hash(&mut h);
        doc.computed_generation.hash(&mut h);
        doc.classified_with
            .map(|t| (t.normal.to_bits(), t.variance.to_bits()))
            .hash(&mut h);
        h.finish()
    };
    if cache.shown.as_ref().is_none_or(|(k, _)| *k != key) {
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
            .map(|(tip, time_s, r)| {
                let (rgb, side) = r.image.to_rgb(1);
                let image = egui::ColorImage::from_rgb([side, side], &rgb);
                let texture = ui.ctx().load_texture(
                    format!("tactile {tip}"),
                    image,
                    egui::TextureOptions::NEAREST,
                );
                (tip, time_s, r, texture)
            })
            .collect();
        cache.shown = Some((key, shown));
    }
    let Some((_, shown)) = cache.shown.as_ref() else {
        return;
    };
    let mut enlarged = cache.enlarged.clone();
    // Every tip, in the hand's order: its readout when it touches, else its closest gap.
    for tip in &hand.model.tips {
        let label = tip.label(&hand.model.robot);
        let [cr, cg, cb, _] = hand.tip_colour(&label);
        let colour = egui::Color32::from_rgb(cr, cg, cb);
        if let Some((_, time_s, r, texture)) = shown.iter().find(|s| s.0 == label) {
            let when = if hand.live.is_some() {
                "touching".to_owned()
            } else if *time_s <= hand.playback.time_s + 1e-9 {
                format!("touching since {time_s:.2} s")
            } else {
                format!("touches at {time_s:.2} s")
            };
            ui.colored_label(colour, format!("{label}: {when}"));
            ui.horizontal(|ui| {
                let image = ui
                    .add(
                        egui::Image::new((texture.id(), egui::vec2(64.0, 64.0)))
                            .sense(egui::Sense::click()),
                    )
                    .on_hover_text("Click to enlarge");
                if image.clicked() {
                    enlarged = Some(label.clone());
                }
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
                    let [nx, ny, nz] = r.normal;
                    ui.label(format!("normal ({nx:.2}, {ny:.2}, {nz:.2})"))
                        .on_hover_text(
                            "Surface normal at the contact, cloud frame, towards the finger",
                        );
                    if let Some(c) = hand.contacts.found.iter().find(|c| c.contact.tip == label) {
                        ui.label(format!(
                            "deepest {:.2} mm",
                            c.contact.max_penetration_m * 1e3
                        ))
                        .on_hover_text(
                            "The deepest the pad reaches past the cloud over the whole recording",
                        );
                    }
                });
            });
        } else if let Some(miss) = hand.contacts.misses.iter().find(|m| m.tip == label) {
            let text = if hand.live.is_some() {
                format!(
                    "{label}: no contact, {:.1} mm away",
                    miss.closest_gap_m * 1e3
                )
            } else {
                format!(
                    "{label}: no contact, closest gap {:.1} mm at {:.2} s",
                    miss.closest_gap_m * 1e3,
                    miss.time_s
                )
            };
            ui.colored_label(colour, text);
        }
    }
    if let Some(label) = &enlarged {
        let readout = shown.iter().find(|s| s.0 == *label);
        let mut open = readout.is_some();
        if let Some((_, _, r, texture)) = readout {
            egui::Window::new(format!("Tactile image: {label}"))
                .open(&mut open)
                .resizable(false)
                .collapsible(false)
                .show(ui.ctx(), |ui| enlarged_image(ui, r, texture));
        }
        if !open {
            enlarged = None;
        }
    }
    cache.enlarged = enlarged;
}

/// Side of the enlarged tactile image, points.
const ENLARGED_SIDE: f32 = 320.0;

/// The tactile image large, with its colour bar in millimetres and what the colours mean.
fn enlarged_image(
    ui: &mut egui::Ui,
    r: &tactile_core::hand::contacts::Readout,
    texture: &egui::TextureHandle,
) {
    let img = &r.image;
    ui.horizontal(|ui| {
        ui.image((texture.id(), egui::vec2(ENLARGED_SIDE, ENLARGED_SIDE)));
        // The colour bar: the image's grey ramp, highest at the top, labelled in mm.
        let Some((lo, hi)) = img.height_range_m() else {
            ui.label("no points under the image");
            return;
        };
        ui.vertical(|ui| {
            let end = |ui: &mut egui::Ui, h_m: f64| {
                ui.add(
                    egui::Label::new(format!("{:.2} mm", h_m * 1e3))
                        .wrap_mode(egui::TextWrapMode::Extend),
                );
            };
            end(ui, hi);
            let (rect, _) = ui
                .allocate_exact_size(egui::vec2(18.0, ENLARGED_SIDE - 40.0), egui::Sense::hover());
            let steps = 48;
            for k in 0..steps {
                let f = k as f64 / (steps - 1) as f64;
                let g = img.grey_of(hi - f * (hi - lo));
                let y0 = rect.top() + rect.height() * k as f32 / steps as f32;
                let y1 = rect.top() + rect.height() * (k + 1) as f32 / steps as f32;
                ui.painter().rect_filled(
                    egui::Rect::from_x_y_ranges(rect.x_range(), y0..=y1),
                    0.0,
                    egui::Color32::from_gray(g),
                );
            }
            end(ui, lo);
        });
    });
    ui.label(format!(
        "{:.0} × {:.0} mm seen from the finger, {} × {} cells; height along the normal, \
         bright high; blue cells are texture points; black, no points.",
        img.side_m * 1e3,
        img.side_m * 1e3,
        img.cells,
        img.cells
    ));
}

/// Index of a finger in [`theme::FINGERS`].
pub fn finger_index(f: Finger) -> usize {
    tactile_core::hand::FINGERS
        .iter()
        .position(|g| *g == f)
        .unwrap_or(0)
}
