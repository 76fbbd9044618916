//! The paper's texture extraction (§3.2, equations 5–10).
//!
//! Two separate steps: [`compute_features`] (radius neighbourhoods, PCA normals and grey
//! variance; depends on the radius and the leaf size) and [`classify()`] (thresholds; O(N), reuses
//! the features). See [`Features`] for the exact definitions.

mod classify;
pub mod eigen;
pub mod export;
mod features;
mod moments;
mod neighbourhood;
mod params;

pub use classify::{Classification, classify};
pub use features::{Control, FeatureIndex, Features, compute_features, degenerate_by_eigenvalues};
pub use neighbourhood::{ALLOWED_LEAF_SIZES, Neighbourhoods};
pub use params::{FeatureParams, Thresholds, UpAxis};
