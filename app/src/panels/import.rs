//! File ▸ Import RGB-D…: deproject aligned depth and colour images into a cloud (core's
//! `io::rgbd`), in the background, then open the result. Several frames of one object: give
//! several paths separated by `;` in the depth, colour and extrinsics fields.

use std::path::PathBuf;

use tactile_core::io::rgbd;

use super::Context;
use crate::command::Command;
use crate::jobs::JobKind;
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
    /// Why the last attempt failed.
    pub error: Option<String>,
}

/// A checked import, ready to run in the background.
pub struct ImportRequest {
    depth: Vec<PathBuf>,
    colour: Vec<PathBuf>,
    extrinsics: Vec<PathBuf>,
    intrinsics: PathBuf,
    voxel_m: Option<f64>,
    /// Where the cloud is written.
    pub out: PathBuf,
}

impl ImportRequest {
    /// Reads the frames, deprojects and merges them, writes the cloud; returns its path.
    pub fn run(self) -> Result<PathBuf, String> {
        let frames =
            rgbd::frames(&self.depth, &self.colour, &self.extrinsics).map_err(|e| e.to_string())?;
        let k = rgbd::Intrinsics::load(&self.intrinsics).map_err(|e| e.to_string())?;
        let cloud = rgbd::import(&frames, &k, self.voxel_m).map_err(|e| e.to_string())?;
        tactile_core::io::save(&cloud, &self.out).map_err(|e| e.to_string())?;
        Ok(self.out)
    }
}

fn paths(s: &str) -> Vec<PathBuf> {
    s.split(';')
        .map(str::trim)
        .filter(|p| !p.is_empty())
        .map(PathBuf::from)
        .collect()
}

impl ImportForm {
    /// Checks the form: the import it describes, or why it cannot run.
    pub fn request(&self) -> Result<ImportRequest, String> {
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
        Ok(ImportRequest {
            depth,
            colour,
            extrinsics,
            intrinsics,
            voxel_m: voxel,
            out,
        })
    }
}

/// Shows the import window while it is open; opens the imported cloud when done.
pub fn show(ui: &mut egui::Ui, cx: &mut Context<'_>, form: &mut Option<ImportForm>) {
    let mut open = form.is_some();
    let mut start = false;
    let running = cx.bench.jobs.runs(JobKind::Import);
    if let Some(form) = form.as_mut() {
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
                                "Colour image(s)",
                                &mut form.colour,
                                "PNG or JPEG, aligned to the depth images",
                            ),
                            (
                                "Intrinsics JSON",
                                &mut form.intrinsics,
                                "RealSense, per-stream or Open3D layout",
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
                    if running {
                        ui.spinner();
                        ui.label("importing…");
                    } else if ui.button("Import").clicked() {
                        start = true;
                    }
                });
            });
    }
    if start && let Some(f) = form.as_mut() {
        match f.request() {
            Ok(request) => cx.send(Command::Import(request)),
            Err(e) => f.error = Some(e),
        }
    }
    if !open {
        *form = None;
    }
}
