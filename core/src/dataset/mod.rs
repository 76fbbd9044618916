//! Datasets: a folder with a manifest (`dataset.toml`), its objects' clouds and recordings,
//! annotations stored beside them, batch processing and RGB-D import.
//!
//! Source files are never modified: everything the user adds (presets, metadata, overrides)
//! goes into the manifest or `annotations/`, and every write is atomic.

pub mod annotations;
pub mod batch;
pub mod error;
pub mod init;
pub mod manifest;

pub use annotations::{Annotations, Override, ViewOverrides};
pub use error::{AnnotationProblem, DatasetError, ManifestProblem};
pub use manifest::{Manifest, Object, Preset, Status};
