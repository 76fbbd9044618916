//! Headless core of the Pseudo-Tactile Workbench.
//!
//! Everything that computes lives here, with no GUI or GPU dependency: point clouds and their
//! file formats ([`io`]), preprocessing ([`preprocess`]), the paper's texture extraction
//! ([`texture`]) and the embedded demo scene ([`demo`]). The `tactile` CLI and the workbench app
//! are thin layers over this crate.
//!
//! Frames and axes: clouds are in the paper's world frame, metres, with **Y vertical** unless an
//! [`texture::UpAxis`] says otherwise.
//!
//! ```
//! use tactile_core::texture::{Control, FeatureParams, Thresholds, classify, compute_features};
//!
//! let cloud = tactile_core::demo::demo_cloud(); // or tactile_core::io::load(path)?
//! let features = compute_features(&cloud, &FeatureParams::default(), Control::default())?;
//! let labels = classify(&features, &Thresholds::default())?; // O(N): re-run per threshold change
//! assert!(labels.texture_count > 0);
//! # Ok::<(), tactile_core::Error>(())
//! ```

pub mod cloud;
pub mod dataset;
pub mod demo;
pub mod error;
pub mod hand;
pub mod io;
#[cfg(feature = "live")]
pub mod live;
pub mod preprocess;
pub mod texture;

pub use cloud::{Aabb, CloudOrigin, GreySource, PointCloud, ScalarField};
pub use error::{Error, FormatProblem, ParamError};
