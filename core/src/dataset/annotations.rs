//! Manual annotations: per-point overrides on top of the computed labels, stored beside the
//! source clouds in `annotations/<object id>.json` (the clouds themselves are never touched).
//!
//! ```json
//! { "schema_version": 1, "object": "cup",
//!   "views": { "front": { "points": 11585, "texture": [12, 13], "not_texture": [40], "excluded": [7] } } }
//! ```
//!
//! Indices are those of the loaded cloud (after points with non-finite coordinates are dropped,
//! as everywhere in the workbench); `points` records the cloud's size so that annotations
//! made on another version of a file are refused rather than misapplied. Excluded points are
//! removed before extraction; texture / not-texture overrides replace the computed label.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::error::{AnnotationProblem, DatasetError};
use crate::error::Error;
use crate::texture::Classification;

/// Schema version of annotation files.
pub const ANNOTATION_VERSION: u32 = 1;

/// What a user says about a point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Override {
    /// A texture point, whatever the thresholds say.
    Texture,
    /// Not a texture point.
    NotTexture,
    /// Not part of the object: removed before extraction.
    Excluded,
}

/// The overrides of one view.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ViewOverrides {
    /// Points in the cloud they were made on.
    pub points: usize,
    /// Forced texture.
    #[serde(default)]
    pub texture: BTreeSet<u32>,
    /// Forced not texture.
    #[serde(default)]
    pub not_texture: BTreeSet<u32>,
    /// Removed.
    #[serde(default)]
    pub excluded: BTreeSet<u32>,
}

impl ViewOverrides {
    /// Empty overrides for a cloud of `points`.
    pub fn new(points: usize) -> ViewOverrides {
        ViewOverrides {
            points,
            ..ViewOverrides::default()
        }
    }

    /// The override of point `i`, if any.
    pub fn get(&self, i: u32) -> Option<Override> {
        if self.excluded.contains(&i) {
            Some(Override::Excluded)
        } else if self.texture.contains(&i) {
            Some(Override::Texture)
        } else if self.not_texture.contains(&i) {
            Some(Override::NotTexture)
        } else {
            None
        }
    }

    /// Sets (or with `None` clears) the override of point `i`.
    pub fn set(&mut self, i: u32, value: Option<Override>) {
        self.texture.remove(&i);
        self.not_texture.remove(&i);
        self.excluded.remove(&i);
        match value {
            Some(Override::Texture) => self.texture.insert(i),
            Some(Override::NotTexture) => self.not_texture.insert(i),
            Some(Override::Excluded) => self.excluded.insert(i),
            None => false,
        };
    }

    /// Number of overridden points.
    pub fn len(&self) -> usize {
        self.texture.len() + self.not_texture.len() + self.excluded.len()
    }

    /// True without overrides.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Checks the overrides against a cloud of `points`.
    pub fn check(&self, points: usize) -> Result<(), AnnotationProblem> {
        if self.points != points {
            return Err(AnnotationProblem::PointCount {
                made_on: self.points,
                points,
            });
        }
        let max = self
            .texture
            .iter()
            .chain(&self.not_texture)
            .chain(&self.excluded)
            .max();
        if let Some(&m) = max
            && m as usize >= points
        {
            return Err(AnnotationProblem::NoSuchPoint { point: m, points });
        }
        Ok(())
    }

    /// The excluded points, ascending (for [`crate::preprocess::Selection::new`]).
    pub fn excluded_indices(&self) -> Vec<u32> {
        self.excluded.iter().copied().collect()
    }

    /// Applies the label overrides to labels computed on the kept points; `kept` maps a kept
    /// point to its cloud index. Returns how many labels changed.
    pub fn apply(&self, labels: &mut Classification, kept: &[u32]) -> usize {
        let mut changed = 0;
        for (j, &i) in kept.iter().enumerate() {
            let forced = match self.get(i) {
                Some(Override::Texture) => true,
                Some(Override::NotTexture) => false,
                _ => continue,
            };
            if labels.texture[j] != forced {
                labels.texture[j] = forced;
                changed += 1;
            }
        }
        labels.texture_count = labels.texture.iter().filter(|&&t| t).count();
        changed
    }
}

/// The annotation file of one object.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Annotations {
    /// See [`ANNOTATION_VERSION`].
    pub schema_version: u32,
    /// The object's id.
    pub object: String,
    /// Per view name.
    #[serde(default)]
    pub views: BTreeMap<String, ViewOverrides>,
}

impl Annotations {
    /// No overrides yet.
    pub fn new(object: &str) -> Annotations {
        Annotations {
            schema_version: ANNOTATION_VERSION,
            object: object.to_owned(),
            views: BTreeMap::new(),
        }
    }

    /// Where the annotations of `object` live in dataset `dir`.
    pub fn path(dir: &Path, object: &str) -> PathBuf {
        dir.join("annotations").join(format!("{object}.json"))
    }

    /// Reads the object's annotations; `Ok(None)` when it has none.
    pub fn load(dir: &Path, object: &str) -> Result<Option<Annotations>, Error> {
        let path = Annotations::path(dir, object);
        let bytes = match std::fs::read(&path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(Error::io(&path, e)),
        };
        let problem = |problem: AnnotationProblem| {
            Error::Dataset(DatasetError::Annotations {
                path: path.clone(),
                view: None,
                problem,
            })
        };
        let a: Annotations = serde_json::from_slice(&bytes)
            .map_err(|e| problem(AnnotationProblem::Invalid(e.to_string())))?;
        if a.schema_version > ANNOTATION_VERSION {
            return Err(problem(AnnotationProblem::TooNew {
                version: a.schema_version,
                supported: ANNOTATION_VERSION,
            }));
        }
        if a.object != object {
            return Err(problem(AnnotationProblem::WrongObject {
                found: a.object.clone(),
                expected: object.to_owned(),
            }));
        }
        Ok(Some(a))
    }

    /// Writes them atomically (creating `annotations/`).
    pub fn save(&self, dir: &Path) -> Result<(), Error> {
        let path = Annotations::path(dir, &self.object);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
        }
        let bytes = serde_json::to_vec_pretty(self).map_err(|e| {
            Error::Dataset(DatasetError::Encode {
                path: path.clone(),
                message: e.to_string(),
            })
        })?;
        crate::io::atomic::write(&path, &bytes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overrides_replace_labels_and_exclusions_drop_points() {
        let mut v = ViewOverrides::new(5);
        v.set(1, Some(Override::Texture));
        v.set(2, Some(Override::NotTexture));
        v.set(4, Some(Override::Excluded));
        v.set(2, Some(Override::Texture));
        v.set(3, Some(Override::Texture));
        v.set(3, None);
        assert_eq!(v.get(2), Some(Override::Texture));
        assert_eq!(v.get(3), None);
        assert_eq!(v.excluded_indices(), vec![4]);
        let mut labels = Classification {
            texture: vec![false, false, true, true],
            texture_count: 2,
            degenerate_count: 0,
            thresholds: Default::default(),
        };
        let changed = v.apply(&mut labels, &[0, 1, 2, 3]);
        assert_eq!(changed, 1);
        assert_eq!(labels.texture, vec![false, true, true, true]);
        assert_eq!(labels.texture_count, 3);
        assert!(v.check(5).is_ok());
        assert!(v.check(6).unwrap_err().to_string().contains("5 points"));
    }

    #[test]
    fn files_round_trip_and_are_checked() {
        let dir = tempfile::tempdir().unwrap();
        assert_eq!(Annotations::load(dir.path(), "cup").unwrap(), None);
        let mut a = Annotations::new("cup");
        let mut v = ViewOverrides::new(10);
        v.set(3, Some(Override::Excluded));
        a.views.insert("front".into(), v);
        a.save(dir.path()).unwrap();
        assert_eq!(Annotations::load(dir.path(), "cup").unwrap(), Some(a));
        std::fs::copy(
            Annotations::path(dir.path(), "cup"),
            Annotations::path(dir.path(), "can"),
        )
        .unwrap();
        let e = Annotations::load(dir.path(), "can")
            .unwrap_err()
            .to_string();
        assert!(e.contains("can.json") && e.contains("not 'can'"), "{e}");
    }
}
