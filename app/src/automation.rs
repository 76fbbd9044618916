//! Scripted driving of the real window: with `--automation-file F`, the window writes F (JSON,
//! atomically, at most ten times a second) with the widgets on screen — role, label or value,
//! rectangle in window pixels, enabled — taken from egui's AccessKit tree, and a summary of the
//! workbench's state. A test drives the window with xdotool by finding widgets there, as an
//! assistive tool would, and checks what each step did.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::app::Workbench;

/// Writes at most this often.
const EVERY: Duration = Duration::from_millis(100);

/// The workbench's state as the automation file reports it.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct StateSummary {
    /// Names of the open clouds, in tab order.
    pub documents: Vec<String>,
    /// The active cloud's name.
    pub active: Option<String>,
    /// Whether the active cloud has labels for the current parameters.
    pub labelled: bool,
    /// Texture points shown (overrides included).
    pub texture_points: Option<usize>,
    /// Labels the dataset's overrides changed.
    pub overridden: usize,
    /// The 3D view, x0, y0, x1, y1 in window points.
    pub view_rect: Option<[f32; 4]>,
    /// Neighbourhood radius, metres.
    pub radius_m: f64,
    /// Normal threshold.
    pub normal_threshold: f64,
    /// Variance threshold.
    pub variance_threshold: f64,
    /// The recording played, if any.
    pub recording: Option<String>,
    /// Playing or paused.
    pub playing: bool,
    /// Playback time, seconds.
    pub time_s: f64,
    /// The open dataset's folder.
    pub dataset: Option<String>,
    /// Error banners, as shown.
    pub errors: Vec<String>,
    /// The latest note of the status bar.
    pub note: Option<String>,
    /// Whether background work is running.
    pub busy: bool,
    /// The background work running, by label.
    pub running: Vec<String>,
}

impl StateSummary {
    /// The summary of `bench` now.
    pub fn of(bench: &Workbench) -> Self {
        let hand = bench.hand.as_ref();
        StateSummary {
            documents: bench.documents.iter().map(|d| d.name.clone()).collect(),
            active: bench.active_document().map(|d| d.name.clone()),
            labelled: bench.active_document().is_some_and(|d| d.labels.is_some()),
            texture_points: bench.texture_count().map(|c| c.texture),
            overridden: bench.texture_count().map_or(0, |c| c.overridden),
            view_rect: bench
                .panels
                .view
                .view_rect
                .map(|r| [r.min.x, r.min.y, r.max.x, r.max.y]),
            radius_m: bench.settings.radius_m,
            normal_threshold: bench.settings.normal_threshold,
            variance_threshold: bench.settings.variance_threshold,
            recording: hand
                .and_then(|h| h.playback.recording.as_ref())
                .map(|(p, _)| p.display().to_string()),
            playing: hand.is_some_and(|h| h.playback.playing),
            time_s: hand.map_or(0.0, |h| h.playback.time_s),
            dataset: bench.dataset.as_ref().map(|d| d.dir.display().to_string()),
            errors: bench.errors.iter().map(|e| e.text()).collect(),
            note: bench.notes.last().cloned(),
            busy: bench.busy(),
            running: bench.running().into_iter().map(str::to_owned).collect(),
        }
    }
}

/// One widget on screen.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
struct Widget {
    role: String,
    /// Its name: a button's or label's text, an entry's label.
    label: Option<String>,
    /// Its value: an entry's text, a slider's number as text.
    value: Option<String>,
    /// x0, y0, x1, y1 in window pixels.
    rect: [f64; 4],
    enabled: bool,
}

#[derive(serde::Serialize)]
struct File<'a> {
    state: &'a StateSummary,
    widgets: &'a [Widget],
}

/// The egui plugin that writes the automation file; the window updates the state handle
/// [`Automation::new`] returns every frame.
pub struct Automation {
    path: PathBuf,
    state: Arc<Mutex<StateSummary>>,
    written: Option<Instant>,
}

impl Automation {
    /// A plugin writing to `path`; the returned handle takes the state each frame.
    pub fn new(path: PathBuf) -> (Self, Arc<Mutex<StateSummary>>) {
        let state = Arc::new(Mutex::new(StateSummary::default()));
        (
            Automation {
                path,
                state: state.clone(),
                written: None,
            },
            state,
        )
    }
}

impl egui::Plugin for Automation {
    fn debug_name(&self) -> &'static str {
        "automation file"
    }

    fn setup(&mut self, ctx: &egui::Context) {
        ctx.enable_accesskit();
    }

    fn output_hook(&mut self, ctx: &egui::Context, output: &mut egui::FullOutput) {
        if self.written.is_some_and(|t| t.elapsed() < EVERY) {
            // Come back soon, so that the last change is written too.
            ctx.request_repaint_after(EVERY);
            return;
        }
        let Some(update) = &output.platform_output.accesskit_update else {
            return;
        };
        // An entry's name is the text of the label it is labelled by.
        let text_of: std::collections::HashMap<_, &str> = update
            .nodes
            .iter()
            .filter_map(|(id, node)| Some((*id, node.value().or(node.label())?)))
            .collect();
        let widgets: Vec<Widget> = update
            .nodes
            .iter()
            .filter_map(|(_, node)| {
                let named_by = || {
                    let names: Vec<&str> = node
                        .labelled_by()
                        .iter()
                        .filter_map(|id| text_of.get(id).copied())
                        .collect();
                    (!names.is_empty()).then(|| names.join(" "))
                };
                let label = node.label().map(str::to_owned).or_else(named_by);
                let value = node.value().map(str::to_owned);
                if label.is_none() && value.is_none() {
                    return None;
                }
                let b = node.bounds()?;
                Some(Widget {
                    role: format!("{:?}", node.role()),
                    label,
                    value,
                    rect: [b.x0, b.y0, b.x1, b.y1],
                    enabled: !node.is_disabled(),
                })
            })
            .collect();
        let state = self.state.lock().map(|s| s.clone()).unwrap_or_default();
        let file = File {
            state: &state,
            widgets: &widgets,
        };
        if let Ok(json) = serde_json::to_vec_pretty(&file) {
            // A failed write is retried on the next frame; the window is unaffected.
            let _ = tactile_core::io::atomic::write(&self.path, &json);
        }
        self.written = Some(Instant::now());
    }
}
