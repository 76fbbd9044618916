//! The paper's texture extraction (§3.2, equations 5–10).
//!
//! Two separate steps: [`compute_features`] (radius neighbourhoods, PCA normals and grey
//! variance; depends on the radius and the leaf size) and [`classify()`] (thresholds; O(N), reuses
//! the features). See [`Features`] for the exact definitions.

mod classify;
pub mod eigen;
pub mod export;
mod features;
pub mod kernel;
mod moments;
mod neighbourhood;
mod params;
pub mod reference;

pub use classify::{Classification, classify};
pub use features::{Control, FeatureIndex, Features, compute_features, degenerate_by_eigenvalues};
pub use neighbourhood::{ALLOWED_LEAF_SIZES, Neighbourhoods};
pub use params::{FeatureParams, MAX_RADIUS_OVER_CLOUD, Thresholds, UpAxis};

/// A xorshift64 stream for the tests: the same pseudo-random words from the same `seed`.
#[cfg(test)]
fn xorshift(mut state: u64) -> impl FnMut() -> u64 {
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    }
}
