//! One loaded cloud and everything computed from it.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use tactile_core::PointCloud;
use tactile_core::preprocess::{CropBox, Selection};
use tactile_core::texture::{
    Classification, Control, FeatureIndex, FeatureParams, Features, Thresholds, classify,
};

use crate::colouring::EXCLUDED;
use crate::histogram::Histogram;
use crate::jobs::{Job, JobContext};
use crate::viewport::{ColoursHandle, OrbitCamera, PositionsHandle};

/// What a feature computation depends on (the up axis is applied afterwards, in O(N)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ComputeKey {
    /// Radius, metres.
    pub radius_m: f64,
    /// KD-tree leaf size.
    pub leaf_size: usize,
    /// Pass-through crop, if any.
    pub crop: Option<CropBox>,
    /// Generation of the manually excluded points (0: none excluded).
    pub exclusions: u64,
}

/// What a feature index depends on: everything in [`ComputeKey`] but the radius.
#[derive(Debug, Clone, Copy, PartialEq)]
struct IndexKey {
    leaf_size: usize,
    crop: Option<CropBox>,
    exclusions: u64,
}

impl IndexKey {
    fn of(key: &ComputeKey) -> IndexKey {
        IndexKey {
            leaf_size: key.leaf_size,
            crop: key.crop,
            exclusions: key.exclusions,
        }
    }
}

/// A document's latest feature index, shared with its computations, so that a radius change
/// skips the tree build.
#[derive(Default)]
pub struct IndexCache(Mutex<Option<(IndexKey, Arc<FeatureIndex>)>>);

impl IndexCache {
    fn get(&self, key: IndexKey) -> Option<Arc<FeatureIndex>> {
        let slot = self
            .0
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        slot.as_ref()
            .filter(|(k, _)| *k == key)
            .map(|(_, index)| index.clone())
    }

    fn put(&self, key: IndexKey, index: Arc<FeatureIndex>) {
        let mut slot = self
            .0
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        *slot = Some((key, index));
    }
}

/// Features of the points inside the crop box.
pub struct Computed {
    /// What they were computed with.
    pub key: ComputeKey,
    /// Per kept point.
    pub features: Features,
    /// Cloud index → feature index ([`EXCLUDED`] outside the crop box or excluded; the
    /// core's [`Selection::subset_map`]); `None` when every point takes part.
    pub kept: Option<Arc<[u32]>>,
    /// Feature index → cloud index ([`Selection::cloud_indices`]); `None` when every point
    /// takes part.
    pub kept_indices: Option<Vec<u32>>,
    /// Histogram of abs_ny.
    pub abs_ny_histogram: Histogram,
    /// Histogram of log10 variance.
    pub variance_histogram: Histogram,
    /// The variance colormap's range (see [`crate::colouring::variance_range`]).
    pub variance_range: Option<(f32, f32)>,
    /// Wall-clock seconds of the whole job (crop, tree, features, histograms).
    pub total_s: f64,
}

impl Computed {
    /// Feature index of cloud point `i`, if it is inside the crop box.
    pub fn feature_index(&self, i: usize) -> Option<usize> {
        match &self.kept {
            Some(kept) => kept.get(i).filter(|&&j| j != EXCLUDED).map(|&j| j as usize),
            None => (i < self.features.len()).then_some(i),
        }
    }

    /// Re-measures abs_ny against the up axis of `params`.
    pub fn set_up(&mut self, params: &FeatureParams) {
        self.features.set_up(params.up);
        self.abs_ny_histogram = Histogram::abs_ny(&self.features);
    }
}

/// Runs the feature computation (in a background job), reusing the cached index when only
/// the radius changed.
pub fn compute(
    cloud: &PointCloud,
    key: ComputeKey,
    params: FeatureParams,
    excluded: &[u32],
    cache: &IndexCache,
    cx: &JobContext,
) -> Result<Computed, String> {
    let started = Instant::now();
    let index_key = IndexKey::of(&key);
    let cached = cache.get(index_key);
    let selection =
        Selection::new(cloud, key.crop.as_ref(), excluded).map_err(|e| e.to_string())?;
    // The subset itself is only needed to build a new index.
    let subset = selection
        .as_ref()
        .filter(|_| cached.is_none())
        .map(|s| s.subset(cloud));
    let kept = selection.as_ref().map(|s| s.subset_map().clone());
    let kept_indices = selection.as_ref().map(|s| s.cloud_indices().to_vec());
    let progress = |done: usize, total: usize| cx.set_progress(done, total);
    let control = Control {
        cancel: Some(cx.cancel_flag()),
        progress: Some(&progress),
    };
    let params = FeatureParams {
        radius_m: key.radius_m,
        leaf_size: key.leaf_size,
        ..params
    };
    let (index, built) = match cached {
        Some(index) => (index, false),
        None => {
            let target = subset.as_ref().unwrap_or(cloud);
            let index = FeatureIndex::build(target, key.leaf_size).map_err(|e| e.to_string())?;
            (Arc::new(index), true)
        }
    };
    let mut features = index
        .features(&params, control)
        .map_err(|e| e.to_string())?;
    if built {
        cache.put(index_key, index);
    } else {
        features.tree_s = 0.0;
    }
    // The colour range (two selections) and the abs_ny histogram on the second core, beside
    // the variance histogram (a logarithm a point): all three are on the path from a radius
    // change to the frame that shows it, and this split takes about as long on each core
    // (`cargo bench -p tactile-workbench --bench latency`).
    let (abs_ny_histogram, variance_histogram, variance_range) = std::thread::scope(|s| {
        let other = s.spawn(|| {
            (
                crate::colouring::variance_range(&features),
                Histogram::abs_ny(&features),
            )
        });
        let variance = Histogram::log_variance(&features);
        other
            .join()
            .map(|(range, abs_ny)| (abs_ny, variance, range))
            .map_err(|_| {
                format!(
                    "{}: the colour range or the abs_ny histogram failed",
                    features.cloud_name
                )
            })
    })?;
    Ok(Computed {
        key,
        features,
        kept,
        kept_indices,
        abs_ny_histogram,
        variance_histogram,
        variance_range,
        total_s: started.elapsed().as_secs_f64(),
    })
}

/// How a document's colours were made, counted (as the renderer counts its uploads), so that
/// tests and benches can tell a whole recolour from an update of the changed labels.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct Recolours {
    /// Every point coloured.
    pub whole: u64,
    /// Only the points whose label changed coloured again.
    pub changed_labels: u64,
}

/// A loaded cloud, its latest results and its view.
pub struct Document {
    /// Unique within the session.
    pub id: u64,
    /// Short name for tabs and the status bar.
    pub name: String,
    /// Where it came from (`None` for a demo scene).
    pub path: Option<PathBuf>,
    /// The demo scene it is, if it is one.
    pub demo: Option<tactile_core::demo::DemoKind>,
    /// The cloud as loaded.
    pub cloud: Arc<PointCloud>,
    /// Positions for the viewport (uploaded once).
    pub positions: PositionsHandle,
    /// Seconds it took to load.
    pub load_s: f64,
    /// Latest features (stay visible while a newer computation runs).
    pub computed: Option<Computed>,
    /// Generation of `computed`, for caches.
    pub computed_generation: u64,
    /// Labels for the current thresholds.
    pub labels: Option<Classification>,
    /// Why there are no labels, if classification failed.
    pub labels_error: Option<String>,
    /// Seconds the last classification took.
    pub classify_s: f64,
    /// Thresholds of the last classification attempt (successful or not).
    pub classified_with: Option<Thresholds>,
    /// The latest feature index, reused while only the radius changes.
    pub index: Arc<IndexCache>,
    /// The running computation and its key.
    pub job: Option<(Job<Computed>, ComputeKey)>,
    /// A key whose computation failed (not retried until the parameters change).
    pub failed_key: Option<ComputeKey>,
    /// Colours for the viewport and what they were made from.
    pub colours: Option<(ColoursHandle, u64)>,
    /// In a mode that shows the labels: the labels the colours show, with the key of the
    /// colours' other inputs, so that a threshold change colours again only the points whose
    /// label changed (see [`crate::colouring::recolour_changed_labels`]).
    pub coloured_labels: Option<(u64, Vec<bool>)>,
    /// How the colours were made so far.
    pub recolours: Recolours,
    /// This cloud's camera.
    pub camera: OrbitCamera,
    /// The camera has not been fitted to the cloud yet.
    pub needs_fit: bool,
}

impl Document {
    /// The cloud's file name, as recordings name it (a demo scene by its file name).
    pub fn file_name(&self) -> String {
        match &self.path {
            Some(p) => p
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
            None => self
                .demo
                .map_or(tactile_core::demo::DEMO_FILE_NAME, |k| k.file_name())
                .to_owned(),
        }
    }

    /// Wraps a loaded cloud.
    pub fn new(
        id: u64,
        name: String,
        path: Option<PathBuf>,
        cloud: PointCloud,
        load_s: f64,
        generation: u64,
    ) -> Self {
        let positions: Arc<[[f32; 3]]> = Arc::from(cloud.positions());
        Document {
            id,
            name,
            path,
            demo: None,
            cloud: Arc::new(cloud),
            positions: PositionsHandle {
                generation,
                positions,
            },
            load_s,
            computed: None,
            index: Arc::default(),
            computed_generation: 0,
            labels: None,
            labels_error: None,
            classify_s: 0.0,
            classified_with: None,
            job: None,
            failed_key: None,
            colours: None,
            coloured_labels: None,
            recolours: Recolours::default(),
            camera: OrbitCamera::default(),
            needs_fit: true,
        }
    }

    /// Classifies with `thresholds` (O(N), in the calling frame).
    pub fn reclassify(&mut self, thresholds: &Thresholds) {
        let Some(computed) = &self.computed else {
            return;
        };
        let started = Instant::now();
        match classify(&computed.features, thresholds) {
            Ok(labels) => {
                self.labels = Some(labels);
                self.labels_error = None;
            }
            Err(e) => {
                self.labels = None;
                self.labels_error = Some(e.to_string());
            }
        }
        self.classify_s = started.elapsed().as_secs_f64();
        self.classified_with = Some(*thresholds);
    }

    /// True when the labels are missing or were made with other thresholds.
    pub fn labels_stale(&self, thresholds: &Thresholds) -> bool {
        self.computed.is_some() && self.classified_with != Some(*thresholds)
    }
}
