//! One file per panel; panels format and edit state, they do not compute.

pub mod errors;
pub mod hand;
pub mod histograms;
pub mod inspector;
pub mod menu;
pub mod numeric;
pub mod params;
pub mod status;
pub mod view;
