//! Saving results from the app: the labelled cloud (PLY or PCD, the properties and order of
//! `tactile extract --out`), the texture points alone, and the parameters as a preset that
//! `tactile extract --preset` and the app read again. As in the dataset batch, the overrides of
//! the dataset view shown are applied and cropped or excluded points are left out.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use tactile_core::PointCloud;
use tactile_core::texture::export::{labelled_bytes, select_labelled};
use tactile_core::texture::{Classification, Features};

use crate::jobs::Job;

/// What to save.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SaveKind {
    /// Every point that took part, with its features and label.
    Labelled,
    /// The texture points alone, with the same properties.
    TexturePoints,
    /// The current parameters as a preset (TOML).
    Parameters,
}

impl SaveKind {
    /// The file name the save dialog proposes.
    pub fn default_name(self, cloud_stem: &str) -> String {
        match self {
            SaveKind::Labelled => format!("{cloud_stem}_labelled.ply"),
            SaveKind::TexturePoints => format!("{cloud_stem}_texture.ply"),
            SaveKind::Parameters => format!("{cloud_stem}_preset.toml"),
        }
    }

    /// What the menu calls it.
    pub fn label(self) -> &'static str {
        match self {
            SaveKind::Labelled => "labelled cloud",
            SaveKind::TexturePoints => "texture points",
            SaveKind::Parameters => "parameters",
        }
    }
}

/// The labelled result to write, copied out of the document.
pub struct Labelled {
    /// The whole cloud.
    pub cloud: Arc<PointCloud>,
    /// Cloud index of each feature, when only part of the cloud took part.
    pub kept_indices: Option<Vec<u32>>,
    /// Features of the points that took part.
    pub features: Features,
    /// Their labels, overrides applied.
    pub labels: Classification,
}

/// Writes the labelled cloud (or its texture points) in the background; the job's value is
/// the note for the status bar.
pub fn start(
    kind: SaveKind,
    path: PathBuf,
    labelled: Labelled,
    waker: impl FnOnce() + Send + 'static,
) -> Job<String> {
    Job::spawn(
        format!("saving {}", path.display()),
        move |_| write_labelled(kind, &path, labelled),
        waker,
    )
}

fn write_labelled(kind: SaveKind, path: &Path, l: Labelled) -> Result<String, String> {
    let subset;
    let cloud: &PointCloud = match &l.kept_indices {
        Some(kept) => {
            let mut keep = vec![false; l.cloud.len()];
            for &i in kept {
                if let Some(k) = keep.get_mut(i as usize) {
                    *k = true;
                }
            }
            subset = l.cloud.select(&keep);
            &subset
        }
        None => &l.cloud,
    };
    let (bytes, points) = if kind == SaveKind::TexturePoints {
        let (c, f, t) = select_labelled(cloud, &l.features, &l.labels, &l.labels.texture)
            .map_err(|p| p.to_string())?;
        (labelled_bytes(path, &c, &f, &t), c.len())
    } else {
        (
            labelled_bytes(path, cloud, &l.features, &l.labels),
            cloud.len(),
        )
    };
    let bytes = bytes.map_err(|e| e.to_string())?;
    tactile_core::io::atomic::write(path, &bytes).map_err(|e| e.to_string())?;
    Ok(format!(
        "saved the {} to {} ({points} points)",
        kind.label(),
        path.display()
    ))
}
