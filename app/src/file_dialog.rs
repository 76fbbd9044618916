//! File dialogs: the desktop's own (through rfd and the XDG portal) where one answers, else
//! the workbench's in-app browser, so that File ▸ Open and the exports work everywhere — also
//! on a machine with no desktop portal, where rfd returns at once with nothing.

use std::path::PathBuf;
use std::sync::mpsc::{Receiver, TryRecvError};
use std::time::{Duration, Instant};

use crate::save::SaveKind;

/// A native dialog that closes faster than this with nothing chosen did not show at all.
const NO_DIALOG_WITHIN: Duration = Duration::from_millis(400);

/// What the dialog is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Purpose {
    /// Open clouds, recordings, robot models or presets.
    Open,
    /// Open a dataset folder.
    OpenFolder,
    /// Save a result.
    Save(SaveKind),
}

/// Extensions File ▸ Open offers.
const OPENABLE: &[&str] = &["pcd", "ply", "csv", "json", "urdf", "toml"];

/// The dialog in use, if any.
pub struct FileDialogs {
    /// Try the desktop's dialog first (off where no D-Bus session exists, or once it failed).
    pub native: bool,
    running_native: Option<(Purpose, Instant, Receiver<Vec<PathBuf>>)>,
    in_app: Option<(Purpose, egui_file::FileDialog)>,
    /// Where the last dialog ended, for the next one.
    pub last_dir: Option<PathBuf>,
}

impl Default for FileDialogs {
    fn default() -> Self {
        FileDialogs {
            native: std::env::var_os("DBUS_SESSION_BUS_ADDRESS").is_some(),
            running_native: None,
            in_app: None,
            last_dir: None,
        }
    }
}

/// What a dialog gave back.
pub struct Chosen {
    /// What it was for.
    pub purpose: Purpose,
    /// The paths chosen (one for folders and saves).
    pub paths: Vec<PathBuf>,
}

impl FileDialogs {
    /// Whether a dialog is open.
    pub fn is_open(&self) -> bool {
        self.running_native.is_some() || self.in_app.is_some()
    }

    /// Opens a dialog for `purpose`; `default_name` is the file name a save proposes.
    pub fn start(
        &mut self,
        purpose: Purpose,
        default_name: &str,
        waker: impl FnOnce() + Send + 'static,
    ) {
        if self.native {
            self.start_native(purpose, default_name, waker);
        } else {
            self.start_in_app(purpose, default_name);
        }
    }

    fn start_native(
        &mut self,
        purpose: Purpose,
        default_name: &str,
        waker: impl FnOnce() + Send + 'static,
    ) {
        let (sender, receiver) = std::sync::mpsc::channel();
        let dir = self.last_dir.clone();
        let name = default_name.to_owned();
        let spawned = std::thread::Builder::new()
            .name("file dialog".to_owned())
            .spawn(move || {
                let mut dialog = rfd::FileDialog::new();
                if let Some(dir) = dir {
                    dialog = dialog.set_directory(dir);
                }
                let picked: Vec<PathBuf> = match purpose {
                    Purpose::Open => dialog
                        .add_filter("Point clouds", &["pcd", "ply"])
                        .add_filter("Grasp recordings", &["csv", "json"])
                        .add_filter("Robot models", &["urdf"])
                        .add_filter("Presets and dataset manifests", &["toml"])
                        .add_filter("All files", &["*"])
                        .pick_files()
                        .unwrap_or_default(),
                    Purpose::OpenFolder => dialog
                        .set_title("Open a dataset folder (with dataset.toml)")
                        .pick_folder()
                        .into_iter()
                        .collect(),
                    Purpose::Save(_) => {
                        dialog.set_file_name(name).save_file().into_iter().collect()
                    }
                };
                let _ = sender.send(picked);
                waker();
            });
        match spawned {
            Ok(_) => self.running_native = Some((purpose, Instant::now(), receiver)),
            Err(_) => {
                self.native = false;
                self.start_in_app(purpose, default_name);
            }
        }
    }

    fn start_in_app(&mut self, purpose: Purpose, default_name: &str) {
        let dir = self
            .last_dir
            .clone()
            .or_else(|| std::env::current_dir().ok())
            .unwrap_or_default();
        let mut dialog = match purpose {
            Purpose::Open => egui_file::FileDialog::open_file()
                .title("Open a cloud, recording, robot model or preset")
                .multi_select(true)
                .show_files_filter(Box::new(|p| {
                    p.extension()
                        .and_then(|e| e.to_str())
                        .is_some_and(|e| OPENABLE.contains(&e.to_ascii_lowercase().as_str()))
                })),
            Purpose::OpenFolder => {
                egui_file::FileDialog::select_folder().title("Open a dataset folder")
            }
            Purpose::Save(kind) => egui_file::FileDialog::save_file()
                .title(&format!("Save the {}", kind.label()))
                .default_filename(default_name),
        }
        .id(egui::Id::unique("workbench file dialog"))
        .anchor(egui::Align2::CENTER_CENTER, [0.0, 0.0])
        .initial_path(dir)
        .default_size([640.0, 460.0])
        .show_new_folder(matches!(purpose, Purpose::Save(_)))
        .show_rename(false);
        dialog.open();
        self.in_app = Some((purpose, dialog));
    }

    /// Shows the in-app dialog and collects what either kind chose. The second value is a
    /// note to show when the desktop dialog could not be used.
    pub fn show(&mut self, ctx: &egui::Context) -> (Option<Chosen>, Option<String>) {
        let mut note = None;
        if let Some((purpose, started, receiver)) = &self.running_native {
            match receiver.try_recv() {
                Ok(paths) => {
                    let (purpose, quick) = (*purpose, started.elapsed() < NO_DIALOG_WITHIN);
                    self.running_native = None;
                    if paths.is_empty() && quick {
                        // Nothing showed: no portal answers here. The in-app browser from now on.
                        self.native = false;
                        note = Some(
                            "no desktop file dialog is available here: using the workbench's own"
                                .to_owned(),
                        );
                        let name = match purpose {
                            Purpose::Save(kind) => kind.default_name("result"),
                            _ => String::new(),
                        };
                        self.start_in_app(purpose, &name);
                    } else if !paths.is_empty() {
                        self.remember(&paths);
                        return (Some(Chosen { purpose, paths }), None);
                    }
                }
                Err(TryRecvError::Empty) => {}
                Err(TryRecvError::Disconnected) => self.running_native = None,
            }
        }
        let Some((purpose, dialog)) = self.in_app.as_mut() else {
            return (None, note);
        };
        let purpose = *purpose;
        dialog.show(ctx);
        let chosen = match dialog.state() {
            egui_file::State::Open => return (None, note),
            egui_file::State::Selected => {
                let paths: Vec<PathBuf> = if dialog.has_multi_select() {
                    dialog.selection().into_iter().map(PathBuf::from).collect()
                } else {
                    dialog.path().map(PathBuf::from).into_iter().collect()
                };
                Some(paths)
            }
            egui_file::State::Closed | egui_file::State::Cancelled => None,
        };
        self.last_dir = self
            .in_app
            .as_ref()
            .map(|(_, d)| d.directory().to_path_buf());
        self.in_app = None;
        match chosen {
            Some(paths) if !paths.is_empty() => (Some(Chosen { purpose, paths }), note),
            _ => (None, note),
        }
    }

    fn remember(&mut self, paths: &[PathBuf]) {
        self.last_dir = paths
            .first()
            .and_then(|p| {
                if p.is_dir() {
                    Some(p.as_path())
                } else {
                    p.parent()
                }
            })
            .map(PathBuf::from);
    }
}
