//! What persists between runs: parameters, colour mode, view options and recent files.

use std::path::{Path, PathBuf};

use tactile_core::dataset::Preset;
use tactile_core::dataset::manifest::Crop;
use tactile_core::preprocess::CropBox;
use tactile_core::texture::{FeatureParams, Thresholds, UpAxis};

use crate::colouring::ColourMode;

/// Most recent files remembered.
pub const MAX_RECENT: usize = 12;

/// A pass-through crop box that can be switched off (bounds are finite, metres).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CropSettings {
    /// Whether the crop applies.
    pub enabled: bool,
    /// Minimum corner.
    pub min_m: [f32; 3],
    /// Maximum corner.
    pub max_m: [f32; 3],
}

impl Default for CropSettings {
    fn default() -> Self {
        CropSettings {
            enabled: false,
            min_m: [-1.0; 3],
            max_m: [1.0; 3],
        }
    }
}

impl CropSettings {
    /// The box the core applies, if enabled.
    pub fn crop_box(&self) -> Option<CropBox> {
        self.enabled.then_some(CropBox {
            min: self.min_m,
            max: self.max_m,
        })
    }
}

/// Everything the user set that should survive a restart.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct Settings {
    /// Neighbourhood radius, metres.
    pub radius_m: f64,
    /// KD-tree leaf size.
    pub leaf_size: usize,
    /// Up axis for abs_ny.
    pub up: UpAxis,
    /// Normal threshold (0..1).
    pub normal_threshold: f64,
    /// Variance threshold (>= 0).
    pub variance_threshold: f64,
    /// Pass-through crop.
    pub crop: CropSettings,
    /// Colour mode of the viewport.
    pub colour_mode: ColourMode,
    /// Splat diameter, logical pixels.
    pub point_size_px: f32,
    /// Draw normal glyphs for a subsample of points.
    pub show_normals: bool,
    /// Draw the ground grid and axes.
    pub show_grid: bool,
    /// Shade the view by eye-dome lighting, so that the points read as surfaces.
    pub eye_dome_lighting: bool,
    /// Show points outside the crop box, dimmed.
    pub show_excluded: bool,
    /// Recently opened files, newest first.
    pub recent_files: Vec<PathBuf>,
    /// Metres per unit of the clouds opened (1 for metres, 0.001 for millimetres).
    pub open_scale: f64,
}

impl Default for Settings {
    /// The paper's parameters (Table 3) and the paper's colours.
    fn default() -> Self {
        let f = FeatureParams::default();
        let t = Thresholds::default();
        Settings {
            radius_m: f.radius_m,
            leaf_size: f.leaf_size,
            up: f.up,
            normal_threshold: t.normal,
            variance_threshold: t.variance,
            crop: CropSettings::default(),
            colour_mode: ColourMode::Paper,
            point_size_px: 3.0,
            show_normals: false,
            show_grid: true,
            eye_dome_lighting: false,
            show_excluded: true,
            recent_files: Vec::new(),
            open_scale: 1.0,
        }
    }
}

impl Settings {
    /// Takes a preset's parameters (a dataset view's, or a preset file's); the crop is off
    /// where the preset has none.
    pub fn apply_preset(&mut self, p: &Preset) {
        self.leaf_size = p.leaf_size;
        self.radius_m = p.radius_m;
        self.normal_threshold = p.normal_threshold;
        self.variance_threshold = p.variance_threshold;
        self.up = p.up.unwrap_or_default();
        if let Ok(Some(scale)) = p.scale_to_metres() {
            self.open_scale = scale;
        }
        self.crop.enabled = p.crop.is_some();
        if let Some(c) = p.crop {
            self.crop.min_m = c.min_m;
            self.crop.max_m = c.max_m;
        }
    }

    /// The parameters as a preset ([`Settings::apply_preset`] gives them back).
    pub fn preset(&self) -> Preset {
        Preset {
            leaf_size: self.leaf_size,
            radius_m: self.radius_m,
            normal_threshold: self.normal_threshold,
            variance_threshold: self.variance_threshold,
            crop: self.crop.enabled.then_some(Crop {
                min_m: self.crop.min_m,
                max_m: self.crop.max_m,
            }),
            up: (self.up != UpAxis::default()).then_some(self.up),
            scale: (self.open_scale != 1.0).then_some(self.open_scale),
            ..Default::default()
        }
    }

    /// Parameters of the neighbourhood computation.
    pub fn feature_params(&self) -> FeatureParams {
        FeatureParams {
            radius_m: self.radius_m,
            leaf_size: self.leaf_size,
            up: self.up,
        }
    }

    /// The two thresholds.
    pub fn thresholds(&self) -> Thresholds {
        Thresholds {
            normal: self.normal_threshold,
            variance: self.variance_threshold,
        }
    }

    /// Puts `path` first in the recent list.
    pub fn remember(&mut self, path: &Path) {
        let path = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
        self.recent_files.retain(|p| p != &path);
        self.recent_files.insert(0, path);
        self.recent_files.truncate(MAX_RECENT);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_preset_round_trips_through_the_settings() {
        let mut s = Settings {
            radius_m: 0.03,
            leaf_size: 16,
            normal_threshold: 0.4,
            variance_threshold: 0.0005,
            up: UpAxis::Z,
            ..Settings::default()
        };
        s.crop.enabled = true;
        s.crop.min_m = [-1.0, 0.0, -1.0];
        s.crop.max_m = [1.0, 2.0, 1.0];
        let p = s.preset();
        let mut back = Settings::default();
        back.apply_preset(&p);
        assert_eq!(back.preset(), p);
        assert_eq!(back.up, UpAxis::Z);
        assert!(back.crop.enabled);
        // Without a crop and with Y up, neither is written.
        let plain = Settings::default().preset();
        assert!(plain.crop.is_none() && plain.up.is_none());
    }

    #[test]
    fn recent_files_are_unique_newest_first_and_bounded() {
        let mut s = Settings::default();
        for k in 0..20 {
            s.remember(Path::new(&format!("/nonexistent/{k}.pcd")));
        }
        s.remember(Path::new("/nonexistent/5.pcd"));
        assert_eq!(s.recent_files.len(), MAX_RECENT);
        assert_eq!(s.recent_files[0], Path::new("/nonexistent/5.pcd"));
        assert_eq!(
            s.recent_files
                .iter()
                .filter(|p| p.ends_with("5.pcd"))
                .count(),
            1
        );
    }
}

#[cfg(test)]
mod persistence_tests {
    use super::*;

    /// eframe's storage interface, in memory.
    #[derive(Default)]
    struct Memory(std::collections::HashMap<String, String>);

    impl eframe::Storage for Memory {
        fn get_string(&self, key: &str) -> Option<String> {
            self.0.get(key).cloned()
        }
        fn set_string(&mut self, key: &str, value: String) {
            self.0.insert(key.to_owned(), value);
        }
        fn remove_string(&mut self, key: &str) {
            self.0.remove(key);
        }
        fn flush(&mut self) {}
    }

    #[test]
    fn settings_survive_eframe_storage() {
        let mut s = Settings {
            radius_m: 0.0125,
            leaf_size: 64,
            up: UpAxis::Z,
            normal_threshold: 0.4,
            variance_threshold: 1e-4,
            colour_mode: ColourMode::Variance,
            show_normals: true,
            ..Settings::default()
        };
        s.crop = CropSettings {
            enabled: true,
            min_m: [-0.1, 0.0, -0.2],
            max_m: [0.3, 0.6, 0.2],
        };
        s.remember(Path::new("/nonexistent/cup_1.pcd"));
        let mut storage = Memory::default();
        eframe::set_value(&mut storage, eframe::APP_KEY, &s);
        let back: Settings = eframe::get_value(&storage, eframe::APP_KEY).unwrap();
        assert_eq!(back, s);
        // Settings written by an older version (fewer keys) still load, with defaults.
        eframe::Storage::set_string(&mut storage, eframe::APP_KEY, "(radius_m: 0.02)".to_owned());
        let old: Settings = eframe::get_value(&storage, eframe::APP_KEY).unwrap();
        assert_eq!(old.radius_m, 0.02);
        assert_eq!(old.leaf_size, Settings::default().leaf_size);
    }
}
