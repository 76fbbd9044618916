//! The dataset manifest: `dataset.toml` at the root of a dataset folder.
//!
//! ```toml
//! schema_version = 1
//! name = "seed clouds"
//!
//! [[object]]
//! id = "cup"                      # unique, used for output and annotation file names
//! name = "Cup"
//! material = "plastic"
//! shape = "cup"
//! size_m = [0.08, 0.10, 0.08]     # bounding size, metres (optional)
//! finger_count = 5                # fingers used to grasp it (2–5, optional)
//! recordings = ["recordings/cup_5.csv"]
//! status = "todo"                 # todo | in-progress | done | rejected
//! notes = ""
//! modified = "2026-12-14T22:00:00Z"
//! preset = { leaf_size = 32, radius_m = 0.05, normal_threshold = 0.15, variance_threshold = 0.002 }
//! capture = { brightness_lux = 300.0, colour_temperature_k = 5000.0 }
//!
//! [[object.cloud]]
//! path = "clouds/cup_1.pcd"       # relative to the dataset folder
//! view = "front"
//! # preset = { … }                # a view of its own may override the object's preset
//! ```
//!
//! Paths are relative to the dataset folder. A preset may carry a pass-through `crop`
//! (`{ min_m = [x, y, z], max_m = [x, y, z] }`). Keys this version does not know are kept,
//! untouched, when the manifest is rewritten; a manifest with a newer `schema_version` is
//! refused. Writes are atomic.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::error::{DatasetError, ManifestProblem};
use crate::error::{Error, ParamError};
use crate::preprocess::CropBox;
use crate::texture::{FeatureParams, Thresholds, UpAxis};

/// The schema version this build reads and writes.
pub const SCHEMA_VERSION: u32 = 1;

/// The manifest's file name in a dataset folder.
pub const MANIFEST_NAME: &str = "dataset.toml";

/// Annotation progress of an object.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum Status {
    /// Not looked at yet.
    #[default]
    Todo,
    /// Being annotated.
    InProgress,
    /// Annotated and checked.
    Done,
    /// Unusable (bad capture, …).
    Rejected,
}

impl Status {
    /// All statuses, in workflow order.
    pub const ALL: [Status; 4] = [
        Status::Todo,
        Status::InProgress,
        Status::Done,
        Status::Rejected,
    ];

    /// The name written in the manifest.
    pub fn name(self) -> &'static str {
        match self {
            Status::Todo => "todo",
            Status::InProgress => "in-progress",
            Status::Done => "done",
            Status::Rejected => "rejected",
        }
    }
}

/// A pass-through crop, metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Crop {
    /// Minimum corner.
    pub min_m: [f32; 3],
    /// Maximum corner.
    pub max_m: [f32; 3],
}

/// Processing parameters of an object or view (the paper's Table 3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Preset {
    /// KD-tree leaf size (A1).
    pub leaf_size: usize,
    /// Neighbourhood radius, metres (A2).
    pub radius_m: f64,
    /// Threshold on |n_y| (A3).
    pub normal_threshold: f64,
    /// Threshold on the grey variance (A4).
    pub variance_threshold: f64,
    /// Pass-through crop before extraction.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub crop: Option<Crop>,
    /// The vertical axis, when it is not the paper's Y.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub up: Option<UpAxis>,
    /// The cloud file's units, when they are not metres (`m`, `cm`, `mm`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub units: Option<crate::io::Units>,
    /// Metres per unit of the cloud file, instead of `units`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale: Option<f64>,
    /// Keys this version does not know.
    #[serde(flatten)]
    pub extra: toml::Table,
}

impl Default for Preset {
    /// The paper's defaults.
    fn default() -> Self {
        let p = FeatureParams::default();
        let t = Thresholds::default();
        Preset {
            leaf_size: p.leaf_size,
            radius_m: p.radius_m,
            normal_threshold: t.normal,
            variance_threshold: t.variance,
            crop: None,
            up: None,
            units: None,
            scale: None,
            extra: toml::Table::new(),
        }
    }
}

impl Preset {
    /// Metres per unit of the cloud it is for, when the preset says (`units` or `scale`).
    pub fn scale_to_metres(&self) -> Result<Option<f64>, ParamError> {
        if self.units.is_none() && self.scale.is_none() {
            return Ok(None);
        }
        crate::io::scale_to_metres(self.units, self.scale).map(Some)
    }

    /// Feature parameters (Y up unless the preset says otherwise).
    pub fn feature_params(&self) -> FeatureParams {
        FeatureParams {
            radius_m: self.radius_m,
            leaf_size: self.leaf_size,
            up: self.up.unwrap_or_default(),
        }
    }

    /// Reads a preset file: the keys of a manifest's `preset` table at the top level of a
    /// TOML file (`leaf_size`, `radius_m`, `normal_threshold`, `variance_threshold`, optional
    /// `up` and `[crop]` with `min_m`, `max_m`), every value checked.
    pub fn load(path: &std::path::Path) -> Result<Preset, Error> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let problem = |message: String| {
            Error::format(
                path,
                crate::FormatProblem::Data {
                    line: None,
                    message,
                },
            )
        };
        let preset: Preset = toml::from_str(&text).map_err(|e| problem(e.message().to_owned()))?;
        if let Some(key) = preset.extra.keys().next() {
            return Err(problem(format!("unknown key '{key}' in a preset")));
        }
        preset.validate().map_err(|e| problem(e.to_string()))?;
        Ok(preset)
    }

    /// The preset as the TOML text [`Preset::load`] reads.
    pub fn to_toml(&self) -> Result<String, toml::ser::Error> {
        let body = toml::to_string(self)?;
        Ok(format!(
            "# Pseudo-Tactile Workbench parameters: tactile extract --preset FILE, or open it in the app\n{body}"
        ))
    }

    /// Classification thresholds.
    pub fn thresholds(&self) -> Thresholds {
        Thresholds {
            normal: self.normal_threshold,
            variance: self.variance_threshold,
        }
    }

    /// The crop as the preprocessing type.
    pub fn crop_box(&self) -> Option<CropBox> {
        self.crop.map(|c| CropBox {
            min: c.min_m,
            max: c.max_m,
        })
    }

    /// Checks every value; the message names the offending key.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.feature_params().validate()?;
        self.scale_to_metres()?;
        self.thresholds().validate()?;
        if let Some(c) = self.crop_box() {
            c.validate()?;
        }
        Ok(())
    }
}

/// Capture conditions (the paper varied lighting).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Capture {
    /// Lighting brightness, lux.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub brightness_lux: Option<f64>,
    /// Lighting colour temperature, kelvin.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub colour_temperature_k: Option<f64>,
    /// Keys this version does not know.
    #[serde(flatten)]
    pub extra: toml::Table,
}

/// One cloud file of an object (a view).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CloudRef {
    /// Path relative to the dataset folder.
    pub path: PathBuf,
    /// View name (`front`, `back`, …); unique within the object.
    #[serde(default)]
    pub view: String,
    /// Parameters for this view, when they differ from the object's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<Preset>,
    /// Keys this version does not know.
    #[serde(flatten)]
    pub extra: toml::Table,
}

/// One object of the dataset.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Object {
    /// Unique identifier (letters, digits, `-`, `_`, `.`).
    pub id: String,
    /// Display name.
    #[serde(default)]
    pub name: String,
    /// Material (glass, plastic, metal, …).
    #[serde(default)]
    pub material: String,
    /// Shape (cup, can, …).
    #[serde(default)]
    pub shape: String,
    /// Bounding size, metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size_m: Option<[f64; 3]>,
    /// Fingers used to grasp it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub finger_count: Option<u8>,
    /// The object's parameters (views may override them).
    #[serde(default)]
    pub preset: Preset,
    /// Its clouds.
    #[serde(default, rename = "cloud")]
    pub clouds: Vec<CloudRef>,
    /// Grasp recordings, relative to the dataset folder.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub recordings: Vec<PathBuf>,
    /// Capture conditions.
    #[serde(default)]
    pub capture: Capture,
    /// Free text.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub notes: String,
    /// Annotation status.
    #[serde(default)]
    pub status: Status,
    /// Last change, RFC 3339 (UTC).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub modified: String,
    /// Keys this version does not know.
    #[serde(flatten)]
    pub extra: toml::Table,
}

impl Object {
    /// A new object with the paper's default preset.
    pub fn new(id: &str) -> Object {
        Object {
            id: id.to_owned(),
            name: id.to_owned(),
            material: String::new(),
            shape: String::new(),
            size_m: None,
            finger_count: None,
            preset: Preset::default(),
            clouds: Vec::new(),
            recordings: Vec::new(),
            capture: Capture::default(),
            notes: String::new(),
            status: Status::Todo,
            modified: String::new(),
            extra: toml::Table::new(),
        }
    }

    /// The preset that applies to view `k`.
    pub fn preset_for(&self, k: usize) -> &Preset {
        self.clouds
            .get(k)
            .and_then(|c| c.preset.as_ref())
            .unwrap_or(&self.preset)
    }

    /// Records a change now.
    pub fn touch(&mut self) {
        self.modified = now_rfc3339();
    }
}

/// The whole manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Format version; see [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// Dataset name.
    #[serde(default)]
    pub name: String,
    /// Objects, in the order shown.
    #[serde(default, rename = "object")]
    pub objects: Vec<Object>,
    /// Keys this version does not know.
    #[serde(flatten)]
    pub extra: toml::Table,
}

fn problem(source: &Path, problem: ManifestProblem) -> Error {
    Error::Dataset(DatasetError::Manifest {
        path: source.to_path_buf(),
        problem,
    })
}

impl Manifest {
    /// An empty manifest of this schema version.
    pub fn new(name: &str) -> Manifest {
        Manifest {
            schema_version: SCHEMA_VERSION,
            name: name.to_owned(),
            objects: Vec::new(),
            extra: toml::Table::new(),
        }
    }

    /// Reads `dir/dataset.toml`.
    pub fn load(dir: &Path) -> Result<Manifest, Error> {
        let path = dir.join(MANIFEST_NAME);
        let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
        Manifest::parse(&text, &path)
    }

    /// Parses manifest text; `source` names it in errors.
    pub fn parse(text: &str, source: &Path) -> Result<Manifest, Error> {
        // The version first, so that a newer file is refused for what it is, not for a key
        // this version happens not to understand.
        let table: toml::Table = toml::from_str(text).map_err(|e| {
            problem(
                source,
                ManifestProblem::Invalid(format!("not a valid TOML manifest: {e}")),
            )
        })?;
        match table.get("schema_version") {
            None => return Err(problem(source, ManifestProblem::SchemaMissing)),
            Some(toml::Value::Integer(v)) if *v > i64::from(SCHEMA_VERSION) => {
                return Err(problem(
                    source,
                    ManifestProblem::SchemaTooNew {
                        version: *v,
                        supported: SCHEMA_VERSION,
                    },
                ));
            }
            Some(toml::Value::Integer(v)) if *v < 1 => {
                return Err(problem(
                    source,
                    ManifestProblem::SchemaInvalid {
                        found: v.to_string(),
                    },
                ));
            }
            Some(toml::Value::Integer(_)) => {}
            Some(other) => {
                return Err(problem(
                    source,
                    ManifestProblem::SchemaInvalid {
                        found: format!("a {}", other.type_str()),
                    },
                ));
            }
        }
        let manifest: Manifest = toml::from_str(text)
            .map_err(|e| problem(source, ManifestProblem::Invalid(e.to_string())))?;
        manifest.check().map_err(|m| problem(source, m))?;
        Ok(manifest)
    }

    /// Checks identifiers, presets and paths.
    pub fn check(&self) -> Result<(), ManifestProblem> {
        let mut ids = std::collections::HashSet::new();
        for o in &self.objects {
            if o.id.is_empty()
                || !o
                    .id
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
                || o.id.starts_with('.')
            {
                return Err(ManifestProblem::BadObjectId { id: o.id.clone() });
            }
            if !ids.insert(&o.id) {
                return Err(ManifestProblem::DuplicateObjectId { id: o.id.clone() });
            }
            o.preset
                .validate()
                .map_err(|problem| ManifestProblem::Preset {
                    object: o.id.clone(),
                    view: None,
                    problem,
                })?;
            if let Some(n) = o.finger_count
                && !(1..=5).contains(&n)
            {
                return Err(ManifestProblem::FingerCount {
                    object: o.id.clone(),
                    count: n,
                });
            }
            let mut views = std::collections::HashSet::new();
            for (k, c) in o.clouds.iter().enumerate() {
                if c.path.is_absolute()
                    || c.path
                        .components()
                        .any(|p| matches!(p, std::path::Component::ParentDir))
                {
                    return Err(ManifestProblem::CloudOutside {
                        object: o.id.clone(),
                        number: k + 1,
                        path: c.path.clone(),
                    });
                }
                if !views.insert(view_name(o, k)) {
                    return Err(ManifestProblem::DuplicateView {
                        object: o.id.clone(),
                        view: view_name(o, k),
                    });
                }
                if let Some(p) = &c.preset {
                    p.validate().map_err(|problem| ManifestProblem::Preset {
                        object: o.id.clone(),
                        view: Some(view_name(o, k)),
                        problem,
                    })?;
                }
            }
        }
        Ok(())
    }

    /// The manifest as TOML text.
    pub fn to_toml(&self) -> Result<String, toml::ser::Error> {
        toml::to_string_pretty(self)
    }

    /// Writes `dir/dataset.toml` atomically.
    pub fn save(&self, dir: &Path) -> Result<(), Error> {
        let path = dir.join(MANIFEST_NAME);
        self.check().map_err(|m| problem(&path, m))?;
        let text = self.to_toml().map_err(|e| {
            Error::Dataset(DatasetError::Encode {
                path: path.clone(),
                message: e.to_string(),
            })
        })?;
        crate::io::atomic::write(&path, text.as_bytes())
    }

    /// The object with this id.
    pub fn object(&self, id: &str) -> Option<&Object> {
        self.objects.iter().find(|o| o.id == id)
    }
}

/// The name of view `k` of `object`: its `view`, else `view<k+1>`.
pub fn view_name(object: &Object, k: usize) -> String {
    match object.clouds.get(k) {
        Some(c) if !c.view.is_empty() => c.view.clone(),
        _ => format!("view{}", k + 1),
    }
}

/// Now, as RFC 3339 UTC with seconds (`2026-12-14T22:00:00Z`).
pub fn now_rfc3339() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    rfc3339(secs)
}

/// Seconds since the Unix epoch as RFC 3339 UTC.
pub fn rfc3339(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem / 60 % 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = r#"
schema_version = 1
name = "t"
lab = "somewhere"          # unknown at the top

[[object]]
id = "cup"
material = "plastic"
finger_count = 5
colour = "red"             # unknown in an object
preset = { leaf_size = 32, radius_m = 0.05, normal_threshold = 0.15, variance_threshold = 0.002, method = "x" }
capture = { brightness_lux = 300.0, camera = "D435" }

[[object.cloud]]
path = "clouds/cup_1.pcd"
view = "front"
frame = 12                 # unknown in a cloud

[[object.cloud]]
path = "clouds/cup_2.pcd"
view = "back"
preset = { leaf_size = 32, radius_m = 0.05, normal_threshold = 0.2, variance_threshold = 0.01 }
"#;

    #[test]
    fn round_trip_keeps_unknown_keys_everywhere() {
        let src = Path::new("dataset.toml");
        let m = Manifest::parse(TEXT, src).unwrap();
        assert_eq!(m.objects[0].clouds.len(), 2);
        assert_eq!(m.objects[0].preset_for(1).normal_threshold, 0.2);
        assert_eq!(m.objects[0].preset_for(0).normal_threshold, 0.15);
        let again = Manifest::parse(&m.to_toml().unwrap(), src).unwrap();
        assert_eq!(again, m);
        let text = again.to_toml().unwrap();
        for key in ["lab", "colour", "method", "camera", "frame"] {
            assert!(text.contains(key), "{key} lost:\n{text}");
        }
    }

    #[test]
    fn a_newer_schema_is_refused_clearly() {
        let newer = TEXT.replace("schema_version = 1", "schema_version = 2\nnew_thing = 1");
        let e = Manifest::parse(&newer, Path::new("d/dataset.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("d/dataset.toml") && e.contains("schema_version 2 is newer"),
            "{e}"
        );
        let e = Manifest::parse("name = 'x'", Path::new("m.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("schema_version is missing"), "{e}");
    }

    #[test]
    fn bad_content_is_reported_with_the_object() {
        let src = Path::new("m.toml");
        let dup = format!("{TEXT}\n[[object]]\nid = \"cup\"\n");
        assert!(
            Manifest::parse(&dup, src)
                .unwrap_err()
                .to_string()
                .contains("appears twice")
        );
        let bad = TEXT.replace(
            "radius_m = 0.05, normal_threshold = 0.15",
            "radius_m = -1, normal_threshold = 0.15",
        );
        let e = Manifest::parse(&bad, src).unwrap_err().to_string();
        assert!(e.contains("object 'cup': preset"), "{e}");
        let escape = TEXT.replace("clouds/cup_1.pcd", "../outside.pcd");
        let e = Manifest::parse(&escape, src).unwrap_err().to_string();
        assert!(e.contains("inside the dataset folder"), "{e}");
        let e = Manifest::parse("schema_version = 1\n[[object]]\nid = 3\n", src)
            .unwrap_err()
            .to_string();
        assert!(e.contains("m.toml"), "{e}");
    }

    #[test]
    fn dates_are_rfc3339() {
        assert_eq!(rfc3339(0), "1970-01-01T00:00:00Z");
        assert_eq!(rfc3339(1_797_288_000), "2026-12-14T22:40:00Z");
        assert_eq!(rfc3339(951_782_400), "2000-02-29T00:00:00Z");
    }
}
