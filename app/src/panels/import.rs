//! File ▸ Import RGB-D…: deproject aligned depth and colour images into a cloud (core's
//! `io::rgbd`), in the background, then open the result. Several frames of one object: give
//! several paths separated by `;` in the depth, colour and extrinsics fields.

use std::path::PathBuf;

use tactile_core::io::rgbd;

use crate::app::Workbench;
use crate::jobs::{Job, JobOutcome};
use crate::theme;

/// The import form.
#[derive(Default)]
pub struct ImportForm {
    /// Depth PNG(s), `;`-separated.
    pub depth: String,
    /// Colour PNG(s), `;`-separated.
    pub colour: String,
    /// Intrinsics JSON.
    pub intrinsics: String,
    /// Extrinsics JSON(s), `;`-separated; empty for the paper's.
    pub extrinsics: String,
    /// Voxel size for merging, metres; empty for the default.
    pub voxel: String,
    /// Where the cloud is written.
    pub out: String,
    /// The import running.
    pub job: Option<Job<PathBuf>>,
    /// Why the last attempt failed.
    pub error: Option<String>,
}

fn paths(s: &str) -> Vec<PathBuf> {
    s.split(';')
        .map(str::trim)
        .filter(|p| !p.is_empty())
        .map(PathBuf::from)
        .collect()
}

impl ImportForm {
    /// Checks the form and starts the import.
    pub fn start(&mut self, waker: impl FnOnce() + Send + 'static) -> Result<(), String> {
        let depth = paths(&self.depth);
        let colour = paths(&self.colour);
        let extrinsics = paths(&self.extrinsics);
        let voxel = match self.voxel.trim() {
            "" => None,
            v => Some(
                v.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite() && *v > 0.0 && *v < 1.0)
                    .ok_or_else(|| {
                        format!("voxel size '{v}' must be a number of metres in (0, 1)")
                    })?,
            ),
        };
        let intrinsics = PathBuf::from(self.intrinsics.trim());
        let out = PathBuf::from(self.out.trim());
        if out.as_os_str().is_empty() {
            return Err("give an output file (.ply or .pcd)".to_owned());
        }
        self.error = None;
        self.job = Some(Job::spawn(
            format!("importing {}", out.display()),
            move |_| {
                let frames =
                    rgbd::frames(&depth, &colour, &extrinsics).map_err(|e| e.to_string())?;
                let k = rgbd::Intrinsics::load(&intrinsics).map_err(|e| e.to_string())?;
                let cloud = rgbd::import(&frames, &k, voxel).map_err(|e| e.to_string())?;
                tactile_core::io::save(&cloud, &out).map_err(|e| e.to_string())?;
                Ok(out)
            },
            waker,
        ));
        Ok(())
    }
}

/// Shows the import window while it is open; opens the imported cloud when done.
pub fn show(ui: &mut egui::Ui, bench: &mut Workbench) {
    let mut open = bench.import.is_some();
    let mut start = false;
    if let Some(form) = bench.import.as_mut() {
        egui::Window::new("Import RGB-D")
            .open(&mut open)
            .resizable(false)
            .show(ui.ctx(), |ui| {
                egui::Grid::new("import form")
                    .num_columns(2)
                    .show(ui, |ui| {
                        for (label, value, hint) in [
                            (
                                "Depth PNG(s)",
                                &mut form.depth,
                                "16-bit; several: a.png; b.png",
                            ),
                            (
                                "Colour PNG(s)",
                                &mut form.colour,
                                "aligned to the depth images",
                            ),
                            (
                                "Intrinsics JSON",
                                &mut form.intrinsics,
                                "RealSense field names",
                            ),
                            (
                                "Extrinsics JSON(s)",
                                &mut form.extrinsics,
                                "empty: R = diag(1, -1, -1), T = 0",
                            ),
                            (
                                "Voxel (m)",
                                &mut form.voxel,
                                "empty: 0.001 with several frames",
                            ),
                            ("Output", &mut form.out, "cloud.ply"),
                        ] {
                            let l = ui.label(label);
                            ui.add(
                                egui::TextEdit::singleline(value)
                                    .hint_text(hint)
                                    .desired_width(320.0),
                            )
                            .labelled_by(l.id);
                            ui.end_row();
                        }
                    });
                if let Some(e) = &form.error {
                    ui.colored_label(theme::INVALID_ENTRY, e);
                }
                ui.horizontal(|ui| {
                    if form.job.is_some() {
                        ui.spinner();
                        ui.label("importing…");
                    } else if ui.button("Import").clicked() {
                        start = true;
                    }
                });
            });
    }
    if start {
        let waker = bench.waker_for_jobs();
        if let Some(form) = bench.import.as_mut()
            && let Err(e) = form.start(waker)
        {
            form.error = Some(e);
        }
    }
    if !open {
        bench.import = None;
    }
}

/// Collects a finished import (from the job bookkeeping, so that it lands without frames):
/// the cloud opens and the form closes, or the form shows why it failed.
pub fn take_finished(bench: &mut Workbench) {
    let Some(form) = bench.import.as_mut() else {
        return;
    };
    let Some(outcome) = form.job.as_ref().and_then(|j| j.poll()) else {
        return;
    };
    form.job = None;
    match outcome {
        JobOutcome::Done(path) => {
            bench.import = None;
            bench.notes.push(format!("imported {}", path.display()));
            bench.open_path(&path);
        }
        JobOutcome::Failed(m) | JobOutcome::Panicked(m) => form.error = Some(m),
    }
}
