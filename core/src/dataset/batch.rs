//! Batch processing of a dataset: every object's views with their presets and overrides, in
//! parallel, skipping objects whose inputs have not changed, carrying on past failures.
//!
//! Outputs in the output folder (default `<dataset>/out`):
//! - `<id>/<view>.ply`: the labelled cloud (overrides applied, excluded points left out);
//! - `<id>/summary.json`: the object's figures;
//! - `objects.csv`: one row per object view, with the parameters of the paper's Table 3;
//! - `localization_by_finger_count.csv` and `localization_by_material.csv` (Tables 5 and 6),
//!   when recordings carry measured fingertips;
//! - `batch-state.json`: the content hash of each object's inputs, for resuming.
//!
//! Every file is written atomically.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::annotations::{Annotations, ViewOverrides};
use super::error::DatasetError;
use super::manifest::{Manifest, Object, Preset, view_name};
use crate::error::Error;
use crate::hand::contacts::{Localization, LocalizationGroup, group_localization};
use crate::preprocess::Selection;
use crate::texture::{self, Control, export};

/// Bumped when outputs change for the same inputs, so that old outputs are redone.
const OUTPUT_VERSION: u32 = 1;

/// How to run a batch.
#[derive(Debug, Clone)]
pub struct BatchOptions {
    /// Where outputs go.
    pub out_dir: PathBuf,
    /// Objects processed at once (0: one per core).
    pub jobs: usize,
    /// Redo objects even when their outputs are up to date.
    pub force: bool,
}

/// Figures of one processed view.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ViewResult {
    /// View name.
    pub view: String,
    /// The cloud, relative to the dataset folder.
    pub cloud: PathBuf,
    /// The preset used.
    pub preset: Preset,
    /// Points after exclusions and crop.
    pub points: usize,
    /// Texture points (overrides applied).
    pub texture_points: usize,
    /// texture_points / points.
    pub texture_fraction: f64,
    /// Degenerate points.
    pub degenerate_points: usize,
    /// Points excluded by annotation.
    pub excluded_points: usize,
    /// Labels changed by overrides.
    pub overridden_labels: usize,
    /// Mean neighbour count.
    pub mean_neighbors: f64,
}

/// One recording's localization, with what it is grouped by.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecordingResult {
    /// The recording, relative to the dataset folder.
    pub recording: PathBuf,
    /// Its finger count.
    pub finger_count: u8,
    /// Per finger error (finger name → metres).
    pub errors_m: BTreeMap<String, f64>,
    /// RMSE, metres.
    pub rmse_m: f64,
}

/// The summary of one object (`<id>/summary.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectSummary {
    /// Object id.
    pub id: String,
    /// Name.
    pub name: String,
    /// Material.
    pub material: String,
    /// Shape.
    pub shape: String,
    /// Finger count.
    pub finger_count: Option<u8>,
    /// Per view.
    pub views: Vec<ViewResult>,
    /// Recordings with measured fingertips.
    pub localization: Vec<RecordingResult>,
    /// Content hash of the inputs.
    pub input_hash: String,
}

/// What happened to one object.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Processed now.
    Processed(ObjectSummary),
    /// Outputs were up to date.
    UpToDate(ObjectSummary),
    /// It failed; the message names the file and the problem.
    Failed(String),
}

/// The result of a batch.
#[derive(Debug, Clone)]
pub struct BatchReport {
    /// Per object id, in manifest order.
    pub objects: Vec<(String, Outcome)>,
    /// Pooled by finger count.
    pub by_finger_count: Vec<LocalizationGroup<u8>>,
    /// Pooled by material.
    pub by_material: Vec<LocalizationGroup<String>>,
    /// True if cancelled before every object was done.
    pub cancelled: bool,
}

impl BatchReport {
    /// Objects that failed.
    pub fn failures(&self) -> impl Iterator<Item = (&str, &str)> {
        self.objects.iter().filter_map(|(id, o)| match o {
            Outcome::Failed(m) => Some((id.as_str(), m.as_str())),
            _ => None,
        })
    }
}

#[derive(Debug, Default, Serialize, Deserialize)]
struct State {
    /// Object id → input hash of its last successful run.
    objects: BTreeMap<String, String>,
}

/// SHA-256 of the inputs, fed in length-prefixed pieces so that boundaries matter.
struct Hasher(sha2::Sha256);

impl Hasher {
    fn new() -> Hasher {
        use sha2::Digest;
        Hasher(sha2::Sha256::new())
    }

    fn bytes(&mut self, b: &[u8]) {
        use sha2::Digest;
        self.0.update((b.len() as u64).to_le_bytes());
        self.0.update(b);
    }

    fn finish(self) -> String {
        use sha2::Digest;
        self.0
            .finalize()
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect()
    }
}

fn read(path: &Path) -> Result<Vec<u8>, DatasetError> {
    std::fs::read(path).map_err(|source| DatasetError::Io {
        path: path.to_path_buf(),
        source,
    })
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), DatasetError> {
    Ok(crate::io::atomic::write(path, bytes)?)
}

/// The content hash of an object's inputs: its cloud files, recordings, annotations and
/// parameters, and the output format version.
pub fn input_hash(dir: &Path, object: &Object) -> Result<String, DatasetError> {
    let mut h = Hasher::new();
    h.bytes(&OUTPUT_VERSION.to_le_bytes());
    h.bytes(env!("CARGO_PKG_VERSION").as_bytes());
    for (k, c) in object.clouds.iter().enumerate() {
        h.bytes(view_name(object, k).as_bytes());
        let preset = toml::to_string(object.preset_for(k)).map_err(|e| DatasetError::Encode {
            path: dir.join(&c.path),
            message: e.to_string(),
        })?;
        h.bytes(preset.as_bytes());
        h.bytes(&read(&dir.join(&c.path))?);
    }
    for r in &object.recordings {
        h.bytes(&read(&dir.join(r))?);
    }
    let annotations = Annotations::path(dir, &object.id);
    if annotations.is_file() {
        h.bytes(&read(&annotations)?);
    }
    h.bytes(object.material.as_bytes());
    h.bytes(&[object.finger_count.unwrap_or(0)]);
    Ok(h.finish())
}

fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), DatasetError> {
    let bytes = serde_json::to_vec_pretty(value).map_err(|e| DatasetError::Encode {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    write(path, &bytes)
}

/// Processes one object (no up-to-date check).
pub fn process_object(
    dir: &Path,
    object: &Object,
    out_dir: &Path,
    input_hash: String,
    cancel: Option<&AtomicBool>,
) -> Result<ObjectSummary, DatasetError> {
    if object.clouds.is_empty() {
        return Err(DatasetError::NoCloud {
            object: object.id.clone(),
        });
    }
    let annotations = Annotations::load(dir, &object.id)?;
    let object_out = out_dir.join(&object.id);
    std::fs::create_dir_all(&object_out).map_err(|source| DatasetError::Io {
        path: object_out.clone(),
        source,
    })?;
    let mut views = Vec::new();
    for (k, c) in object.clouds.iter().enumerate() {
        let view = view_name(object, k);
        let path = dir.join(&c.path);
        let preset = object.preset_for(k);
        let scale = preset
            .scale_to_metres()
            .map_err(Error::from)?
            .unwrap_or(1.0);
        let cloud = crate::io::load_scaled(&path, scale)?;
        if cloud.is_empty() {
            return Err(DatasetError::EmptyCloud { path });
        }
        let overrides = annotations.as_ref().and_then(|a| a.views.get(&view));
        if let Some(o) = overrides {
            o.check(cloud.len())
                .map_err(|problem| DatasetError::Annotations {
                    path: Annotations::path(dir, &object.id),
                    view: Some(view.clone()),
                    problem,
                })?;
        }
        let excluded = overrides.map_or_else(Vec::new, ViewOverrides::excluded_indices);
        let selection = Selection::new(&cloud, preset.crop_box().as_ref(), &excluded)?;
        let excluded_points = selection.as_ref().map_or(0, Selection::excluded_points);
        let subset = selection.as_ref().map(|s| s.subset(&cloud));
        let target = subset.as_ref().unwrap_or(&cloud);
        let all: Vec<u32>;
        let kept = match &selection {
            Some(s) => s.cloud_indices(),
            None => {
                all = (0..cloud.len() as u32).collect();
                &all
            }
        };
        let control = Control {
            cancel,
            progress: None,
        };
        let features = texture::compute_features(target, &preset.feature_params(), control)?;
        let mut labels = texture::classify(&features, &preset.thresholds())?;
        let overridden_labels = overrides.map_or(0, |o| o.apply(&mut labels, kept));
        let ply = export::labelled_ply(target, &features, &labels)
            .map_err(|problem| Error::format(&path, problem))?;
        write(&object_out.join(format!("{view}.ply")), &ply)?;
        views.push(ViewResult {
            view,
            cloud: c.path.clone(),
            preset: preset.clone(),
            points: target.len(),
            texture_points: labels.texture_count,
            texture_fraction: labels.texture_fraction(),
            degenerate_points: labels.degenerate_count,
            excluded_points,
            overridden_labels,
            mean_neighbors: features.mean_neighbors(),
        });
    }
    let mut localization = Vec::new();
    for r in &object.recordings {
        let path = dir.join(r);
        let mut recording = crate::hand::recording::Recording::load(&path)?;
        let model = crate::hand::bundled::rh8d(recording.metadata.hand)?;
        recording.check_limits(
            &model,
            crate::hand::recording::OutOfRange::Error,
            &path.display().to_string(),
        )?;
        if let Some(l) =
            crate::hand::contacts::localization(&model, &recording).map_err(|problem| {
                Error::Hand {
                    source_name: path.display().to_string(),
                    problem,
                }
            })?
        {
            localization.push(RecordingResult {
                recording: r.clone(),
                finger_count: l.finger_count,
                errors_m: l
                    .errors_m
                    .iter()
                    .map(|(f, e)| (f.name().to_owned(), *e))
                    .collect(),
                rmse_m: l.rmse_m,
            });
        }
    }
    let summary = ObjectSummary {
        id: object.id.clone(),
        name: object.name.clone(),
        material: object.material.clone(),
        shape: object.shape.clone(),
        finger_count: object.finger_count,
        views,
        localization,
        input_hash,
    };
    write_json(&object_out.join("summary.json"), &summary)?;
    Ok(summary)
}

/// The batch's state lock, poisoned by a panicking worker.
fn poisoned() -> DatasetError {
    DatasetError::Threads("a worker panicked while holding the batch state".to_owned())
}

fn load_summary(out_dir: &Path, id: &str) -> Option<ObjectSummary> {
    let bytes = std::fs::read(out_dir.join(id).join("summary.json")).ok()?;
    serde_json::from_slice(&bytes).ok()
}

/// Runs the batch. `progress(id, done, total)` is called as each object ends.
pub fn run(
    dir: &Path,
    manifest: &Manifest,
    options: &BatchOptions,
    progress: &(dyn Fn(&str, usize, usize) + Sync),
    cancel: Option<&AtomicBool>,
) -> Result<BatchReport, DatasetError> {
    std::fs::create_dir_all(&options.out_dir).map_err(|source| DatasetError::Io {
        path: options.out_dir.clone(),
        source,
    })?;
    let state_path = options.out_dir.join("batch-state.json");
    let state: State = std::fs::read(&state_path)
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok())
        .unwrap_or_default();
    let state = Mutex::new(state);
    let done = std::sync::atomic::AtomicUsize::new(0);
    let total = manifest.objects.len();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(options.jobs)
        .build()
        .map_err(|e| DatasetError::Threads(e.to_string()))?;
    let outcomes: Vec<(String, Outcome)> = pool.install(|| {
        manifest
            .objects
            .par_iter()
            .map(|object| {
                if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                    return (object.id.clone(), Outcome::Failed("cancelled".to_owned()));
                }
                let outcome = (|| -> Result<Outcome, DatasetError> {
                    let hash = input_hash(dir, object)?;
                    let previous = state
                        .lock()
                        .map_err(|_| poisoned())?
                        .objects
                        .get(&object.id)
                        .cloned();
                    if !options.force
                        && previous.as_deref() == Some(hash.as_str())
                        && let Some(summary) = load_summary(&options.out_dir, &object.id)
                        && summary.input_hash == hash
                        && summary.views.iter().all(|v| {
                            options
                                .out_dir
                                .join(&object.id)
                                .join(format!("{}.ply", v.view))
                                .is_file()
                        })
                    {
                        return Ok(Outcome::UpToDate(summary));
                    }
                    let summary =
                        process_object(dir, object, &options.out_dir, hash.clone(), cancel)?;
                    // Record success at once, so that an interrupted batch resumes here.
                    let mut s = state.lock().map_err(|_| poisoned())?;
                    s.objects.insert(object.id.clone(), hash);
                    write_json(&state_path, &*s)?;
                    Ok(Outcome::Processed(summary))
                })()
                .unwrap_or_else(|e| Outcome::Failed(e.to_string()));
                let n = done.fetch_add(1, Ordering::Relaxed) + 1;
                progress(&object.id, n, total);
                (object.id.clone(), outcome)
            })
            .collect()
    });
    let cancelled = cancel.is_some_and(|c| c.load(Ordering::Relaxed));
    let summaries: Vec<&ObjectSummary> = outcomes
        .iter()
        .filter_map(|(_, o)| match o {
            Outcome::Processed(s) | Outcome::UpToDate(s) => Some(s),
            Outcome::Failed(_) => None,
        })
        .collect();
    write_objects_csv(&options.out_dir.join("objects.csv"), &summaries)?;
    let mut by_count = Vec::new();
    let mut by_material = Vec::new();
    for s in &summaries {
        for r in &s.localization {
            let l = Localization {
                finger_count: r.finger_count,
                errors_m: r
                    .errors_m
                    .iter()
                    .filter_map(|(name, e)| {
                        crate::hand::FINGERS
                            .iter()
                            .find(|f| f.name() == name)
                            .map(|f| (*f, *e))
                    })
                    .collect(),
                rmse_m: r.rmse_m,
            };
            by_count.push((r.finger_count, l.clone()));
            let material = if s.material.is_empty() {
                "unknown".to_owned()
            } else {
                s.material.clone()
            };
            by_material.push((material, l));
        }
    }
    let by_finger_count = group_localization(&by_count);
    let by_material = group_localization(&by_material);
    if !by_finger_count.is_empty() {
        write_groups_csv(
            &options.out_dir.join("localization_by_finger_count.csv"),
            "finger_count",
            &by_finger_count,
        )?;
        write_groups_csv(
            &options.out_dir.join("localization_by_material.csv"),
            "material",
            &by_material,
        )?;
    }
    Ok(BatchReport {
        objects: outcomes,
        by_finger_count,
        by_material,
        cancelled,
    })
}

/// A CSV field, quoted when needed.
fn field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_owned()
    }
}

fn write_objects_csv(path: &Path, summaries: &[&ObjectSummary]) -> Result<(), DatasetError> {
    let mut out = String::from(
        "id,name,material,shape,finger_count,view,cloud,leaf_size,radius_m,normal_threshold,variance_threshold,points,texture_points,texture_fraction,degenerate_points,excluded_points,overridden_labels\n",
    );
    for s in summaries {
        for v in &s.views {
            out += &format!(
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{:.6},{},{},{}\n",
                field(&s.id),
                field(&s.name),
                field(&s.material),
                field(&s.shape),
                s.finger_count.map(|n| n.to_string()).unwrap_or_default(),
                field(&v.view),
                field(&v.cloud.display().to_string()),
                v.preset.leaf_size,
                v.preset.radius_m,
                v.preset.normal_threshold,
                v.preset.variance_threshold,
                v.points,
                v.texture_points,
                v.texture_fraction,
                v.degenerate_points,
                v.excluded_points,
                v.overridden_labels,
            );
        }
    }
    write(path, out.as_bytes())
}

fn write_groups_csv<K: std::fmt::Display>(
    path: &Path,
    key: &str,
    groups: &[LocalizationGroup<K>],
) -> Result<(), DatasetError> {
    let mut out = format!(
        "{key},recordings,fingertips,mean_m,rmse_m,max_m,thumb_m,index_m,middle_m,ring_m,little_m\n"
    );
    for g in groups {
        out += &format!(
            "{},{},{},{:.6},{:.6},{:.6}",
            field(&g.key.to_string()),
            g.recordings,
            g.fingertips,
            g.mean_m,
            g.rmse_m,
            g.max_m
        );
        for e in g.per_finger_mean_m {
            out += &format!(",{}", e.map(|e| format!("{e:.6}")).unwrap_or_default());
        }
        out.push('\n');
    }
    write(path, out.as_bytes())
}
