//! Preprocessing (paper §3.1.2): pure functions from a cloud to a new cloud and a report.

mod clusters;
mod crop;
mod outliers;
mod plane;
mod selection;

pub use clusters::{euclidean_clusters, keep_largest_cluster};
pub use crop::{CropBox, crop, remove_nonfinite, translate_to_origin};
pub use outliers::{OutlierParams, remove_statistical_outliers};
pub use plane::{PlaneParams, RemovedPlane, remove_planes};
pub use selection::{NOT_KEPT, Selection};

/// What a preprocessing step did.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Report {
    /// Step name.
    pub step: String,
    /// Points before.
    pub before: usize,
    /// Points removed.
    pub removed: usize,
    /// Extra detail (offset applied, planes found, …).
    pub detail: String,
}

#[cfg(test)]
mod tests;
