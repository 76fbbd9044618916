//! Pseudo-Tactile Workbench: an egui/eframe + wgpu app over `tactile-core`.
//!
//! Data flows one way: files → core types → background jobs ([`jobs`]) → results in a
//! [`document::Document`] → colours and lines → the [`viewport`] renderer, which knows nothing
//! of texture extraction. [`app::Workbench::ui`] draws a whole frame and is what the window,
//! the egui_kittest tests and the headless `--screenshot` mode all run.

pub mod app;
pub mod automation;
pub mod colouring;
pub mod dataset_view;
pub mod document;
pub mod export;
pub mod file_dialog;
pub mod hand_view;
pub mod histogram;
pub mod jobs;
pub mod panels;
pub mod save;
pub mod screenshot;
pub mod settings;
pub mod theme;
pub mod viewport;

pub use app::Workbench;
