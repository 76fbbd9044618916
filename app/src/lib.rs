//! Pseudo-Tactile Workbench: an egui/eframe + wgpu app over `tactile-core`.
//!
//! Data flows one way: a file → a [`tactile_core::PointCloud`] (a load job) → features (a
//! compute job, [`document::compute`], on the points [`tactile_core::preprocess::Selection`]
//! keeps) → labels (classified on the UI thread, O(N)) → colours ([`colouring`]) → the
//! [`viewport`] renderer, which knows nothing of texture extraction. Each stage is cached in
//! the [`document::Document`] and redone only when its inputs change.
//!
//! State changes one way too: panels ([`panels`]) read the [`Workbench`] and send
//! [`command::Command`]s; [`Workbench::apply`] carries them out after the frame. Background
//! jobs sit in one [`jobs::JobQueue`] and deliver their outcomes as commands as well.
//! [`app::Workbench::ui`] draws a whole frame and is what the window, the egui_kittest tests
//! and the headless `--screenshot` mode all run.

pub mod app;
pub mod automation;
pub mod colouring;
pub mod command;
pub mod dataset_view;
pub mod document;
pub mod export;
pub mod file_dialog;
pub mod hand_view;
pub mod histogram;
pub mod jobs;
pub mod live;
pub mod panels;
pub mod save;
pub mod screenshot;
pub mod settings;
pub mod theme;
pub mod viewport;

pub use app::Workbench;
