//! One file per panel; panels format and edit state, they do not compute.

pub mod annotate;
pub mod dataset;
pub mod errors;
pub mod gizmo;
pub mod hand;
pub mod histograms;
pub mod import;
pub mod inspector;
pub mod menu;
pub mod numeric;
pub mod params;
pub mod status;
pub mod view;
