//! The workbench state and its frame: jobs in, panels out. Independent of eframe so that tests
//! and headless screenshots drive exactly the code the window runs.

use std::path::{Path, PathBuf};
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

use tactile_core::PointCloud;
use tactile_core::hand::{MeshLibrary, RobotModel, SearchPath};

use crate::colouring::{self, ColourInputs};
use crate::document::{self, ComputeKey, Document};
use crate::jobs::{Job, JobOutcome};
use crate::panels;
use crate::settings::Settings;
use crate::viewport::ColoursHandle;

/// A load or compute failure shown to the user until dismissed.
#[derive(Debug, Clone, PartialEq)]
pub struct UiError {
    /// The file (or "demo scene") it concerns.
    pub source: String,
    /// What went wrong, in words.
    pub message: String,
}

/// A cloud being loaded.
pub struct PendingLoad {
    /// The file, or `None` for the demo scene.
    pub path: Option<PathBuf>,
    /// The job.
    pub job: Job<(PointCloud, f64)>,
}

/// The whole workbench.
pub struct Workbench {
    /// Persistent settings.
    pub settings: Settings,
    /// Loaded clouds.
    pub documents: Vec<Document>,
    /// Index of the active one.
    pub active: Option<usize>,
    /// Loads in flight.
    pub loads: Vec<PendingLoad>,
    /// Errors not yet dismissed, oldest first.
    pub errors: Vec<UiError>,
    /// Informational notes (saved screenshots, warnings), newest last.
    pub notes: Vec<String>,
    /// The wgpu adapter in use, for the status bar.
    pub adapter: String,
    /// Text of the "open by path" field.
    pub path_entry: String,
    /// Path for "Save screenshot".
    pub screenshot_path: String,
    /// State of the 3D view.
    pub view: panels::view::ViewState,
    /// A file dialog running on another thread.
    pub dialog: Option<Receiver<Vec<PathBuf>>>,
    /// Screenshot saves reporting back.
    pub screenshot_results: Vec<Receiver<Result<PathBuf, String>>>,
    /// The hand: model, recording playback, contacts (`None` if the bundled model failed).
    pub hand: Option<crate::hand_view::HandState>,
    /// A recording to open at the start of the next frame.
    pub pending_recording: Option<PathBuf>,
    /// Robot models (URDF and meshes) being read.
    pub model_loads: Vec<(PathBuf, Job<(RobotModel, MeshLibrary)>)>,
    /// Replay exports running.
    pub exports: Vec<crate::export::ExportJob>,
    /// The dataset open, if any.
    pub dataset: Option<crate::dataset_view::DatasetState>,
    /// Annotation tool settings and the drag in progress.
    pub annotate: panels::annotate::AnnotateState,
    /// The RGB-D import window, while open.
    pub import: Option<panels::import::ImportForm>,
    /// Show the panels; off, only the 3D view is drawn (replays for demos).
    pub chrome: bool,
    ctx: Option<egui::Context>,
    next_generation: u64,
}

impl Workbench {
    /// A workbench with these settings and nothing loaded.
    pub fn new(settings: Settings, adapter: String) -> Self {
        Workbench {
            settings,
            documents: Vec::new(),
            active: None,
            loads: Vec::new(),
            errors: Vec::new(),
            notes: Vec::new(),
            adapter,
            path_entry: String::new(),
            screenshot_path: "workbench-screenshot.png".to_owned(),
            view: panels::view::ViewState::default(),
            dialog: None,
            screenshot_results: Vec::new(),
            hand: crate::hand_view::HandState::new().ok(),
            pending_recording: None,
            model_loads: Vec::new(),
            exports: Vec::new(),
            dataset: None,
            annotate: panels::annotate::AnnotateState::new(),
            import: None,
            chrome: true,
            ctx: None,
            next_generation: 1,
        }
    }

    /// Opens a grasp recording for the hand; problems are reported like any load failure.
    pub fn open_recording(&mut self, path: &Path) {
        let result = match self.hand.as_mut() {
            Some(hand) => hand.open_recording(path.to_path_buf()),
            None => Err("the hand model is not available".to_owned()),
        };
        if let Err(message) = result {
            self.report(path.display().to_string(), message);
        }
    }

    /// Opens a file of any kind the workbench knows, chosen by extension: `.urdf` robot
    /// models, `.csv`/`.json` grasp recordings, anything else as a cloud (PCD or PLY).
    pub fn open_any(&mut self, path: &Path) {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .unwrap_or_default();
        if path.is_dir() {
            self.open_dataset(path);
            return;
        }
        match ext.as_str() {
            "toml" if path.file_name().is_some_and(|n| n == "dataset.toml") => {
                if let Some(dir) = path.parent() {
                    self.open_dataset(dir);
                }
            }
            "csv" | "json" => self.open_recording(path),
            "urdf" => self.open_model(path),
            _ => self.open_path(path),
        }
    }

    /// Opens the dataset in `dir` (a folder with `dataset.toml`) in the browser panel, and its
    /// first object. Unsaved changes of a dataset already open are autosaved first.
    pub fn open_dataset(&mut self, dir: &Path) {
        if let Some(d) = self.dataset.as_mut()
            && d.dirty()
            && let Err(e) = d.autosave()
        {
            let source = d.dir.display().to_string();
            self.report(source, e);
        }
        match crate::dataset_view::DatasetState::open(dir) {
            Ok(d) => {
                let first = d.visible().first().copied();
                self.dataset = Some(d);
                if let Some(i) = first {
                    self.show_object(i, 0);
                }
            }
            Err(message) => self.report(dir.display().to_string(), message),
        }
    }

    /// Shows view `view` of dataset object `index`: its preset becomes the parameters and its
    /// cloud the active document (opened if needed).
    pub fn show_object(&mut self, index: usize, view: usize) {
        let Some(d) = self.dataset.as_mut() else {
            return;
        };
        if index >= d.manifest.objects.len() {
            return;
        }
        d.current = Some(index);
        d.view = view.min(d.manifest.objects[index].clouds.len().saturating_sub(1));
        if let Err(e) = d.ensure_annotations(index) {
            let source = d.dir.display().to_string();
            self.report(source, e);
        }
        let Some(d) = self.dataset.as_ref() else {
            return;
        };
        if let Some(p) = d.current_preset().cloned() {
            self.settings.leaf_size = p.leaf_size;
            self.settings.radius_m = p.radius_m;
            self.settings.normal_threshold = p.normal_threshold;
            self.settings.variance_threshold = p.variance_threshold;
            self.settings.crop.enabled = p.crop.is_some();
            if let Some(c) = p.crop {
                self.settings.crop.min_m = c.min_m;
                self.settings.crop.max_m = c.max_m;
            }
        }
        let Some(cloud) = d.current_cloud() else {
            let id = d.manifest.objects[index].id.clone();
            self.report(id, "the object has no cloud".to_owned());
            return;
        };
        match self
            .documents
            .iter()
            .position(|doc| doc.path.as_deref() == Some(cloud.as_path()))
        {
            Some(i) => {
                self.active = Some(i);
                self.view.clear_pick();
            }
            None => self.open_path(&cloud),
        }
    }

    /// The current parameters as a dataset preset.
    pub fn preset_from_settings(&self) -> tactile_core::dataset::Preset {
        let s = &self.settings;
        tactile_core::dataset::Preset {
            leaf_size: s.leaf_size,
            radius_m: s.radius_m,
            normal_threshold: s.normal_threshold,
            variance_threshold: s.variance_threshold,
            crop: s
                .crop
                .enabled
                .then_some(tactile_core::dataset::manifest::Crop {
                    min_m: s.crop.min_m,
                    max_m: s.crop.max_m,
                }),
            ..Default::default()
        }
    }

    /// Saves the open dataset (manifest and annotations), reporting problems.
    pub fn save_dataset(&mut self) {
        let Some(d) = self.dataset.as_mut() else {
            return;
        };
        match d.save() {
            Ok(()) => self
                .notes
                .push(format!("saved the dataset {}", d.dir.display())),
            Err(e) => {
                let source = d.dir.display().to_string();
                self.report(source, e);
            }
        }
    }

    /// Shows an error banner.
    pub fn report_error(&mut self, source: String, message: String) {
        self.report(source, message);
    }

    /// The dataset view shown in the active document, if the active cloud is it.
    pub fn active_is_dataset_view(&self) -> bool {
        let (Some(d), Some(doc)) = (self.dataset.as_ref(), self.active_document()) else {
            return false;
        };
        d.current_cloud().as_deref() == doc.path.as_deref() && doc.path.is_some()
    }

    /// Starts reading a URDF and its meshes; the hand switches to it when done.
    pub fn open_model(&mut self, path: &Path) {
        let for_job = path.to_path_buf();
        let job = Job::spawn(
            format!("loading {}", path.display()),
            move |_| {
                let model = RobotModel::load(&for_job, &SearchPath::default())
                    .map_err(|e| e.to_string())?;
                let meshes = MeshLibrary::load(&model);
                Ok((model, meshes))
            },
            self.waker(),
        );
        self.model_loads.push((path.to_path_buf(), job));
    }

    /// Starts exporting the playing recording over the active cloud, seen from the current
    /// camera, as an animated GIF (and PNG frames in `frames_dir`), in the background.
    pub fn start_export(
        &mut self,
        gif: PathBuf,
        frames_dir: Option<PathBuf>,
        frames: usize,
    ) -> Result<(), String> {
        if !(2..=1000).contains(&frames) {
            return Err(format!("the frame count must be 2..1000, got {frames}"));
        }
        if gif.as_os_str().is_empty() {
            return Err("give a file name for the GIF".to_owned());
        }
        let doc = self.active_document().ok_or("open a cloud first")?;
        let hand = self.hand.as_ref().ok_or("the hand view is not available")?;
        let (recording, _) = hand
            .recording
            .as_ref()
            .ok_or("open a recording first: the export replays it")?;
        let size = self.view.view_rect.map_or([800, 600], |r| {
            [r.width().max(64.0) as u32, r.height().max(64.0) as u32]
        });
        let request = crate::export::ExportRequest {
            cloud: doc.path.clone(),
            settings: self.settings.clone(),
            recording: recording.clone(),
            model: hand.model_path.clone(),
            translucent: hand.translucent,
            camera: doc.camera,
            size,
            frames,
            gif,
            frames_dir,
        };
        let job = crate::export::start(request, self.waker());
        self.exports.push(job);
        Ok(())
    }

    fn take_exports(&mut self) {
        let mut finished = Vec::new();
        self.exports.retain(|e| match e.job.poll() {
            Some(outcome) => {
                finished.push((e.gif.clone(), outcome));
                false
            }
            None => true,
        });
        for (gif, outcome) in finished {
            match outcome {
                JobOutcome::Done(n) => self
                    .notes
                    .push(format!("exported {n} frames to {}", gif.display())),
                JobOutcome::Failed(m) | JobOutcome::Panicked(m) => {
                    self.report(gif.display().to_string(), format!("export failed: {m}"))
                }
            }
        }
    }

    fn take_model_loads(&mut self) {
        let mut finished = Vec::new();
        self.model_loads.retain(|(path, job)| match job.poll() {
            Some(outcome) => {
                finished.push((path.clone(), outcome));
                false
            }
            None => true,
        });
        for (path, outcome) in finished {
            let source = path.display().to_string();
            match outcome {
                JobOutcome::Done((model, meshes)) => {
                    let warnings: Vec<String> = [model.mesh_warning(), meshes.warning()]
                        .into_iter()
                        .flatten()
                        .collect();
                    let result = match self.hand.as_mut() {
                        Some(hand) => hand.set_model(path.clone(), model, meshes),
                        None => Err("the hand view is not available".to_owned()),
                    };
                    match result {
                        Ok(()) => {
                            self.settings.remember(&path);
                            for w in warnings {
                                self.notes.push(format!("{source}: {w}"));
                            }
                        }
                        Err(message) => self.report(source, message),
                    }
                }
                JobOutcome::Failed(message) => self.report(source, message),
                JobOutcome::Panicked(message) => {
                    self.report(source, format!("reading the model failed: {message}"))
                }
            }
        }
    }

    fn generation(&mut self) -> u64 {
        self.next_generation += 1;
        self.next_generation
    }

    /// A callback that repaints the UI, for jobs started by panels.
    pub fn waker_for_jobs(&self) -> impl FnOnce() + Send + 'static {
        self.waker()
    }

    fn waker(&self) -> impl FnOnce() + Send + 'static {
        let ctx = self.ctx.clone();
        move || {
            if let Some(ctx) = ctx {
                ctx.request_repaint();
            }
        }
    }

    /// Starts loading the embedded demo scene.
    pub fn open_demo(&mut self) {
        let job = Job::spawn(
            "generating the demo scene",
            |_| {
                let started = Instant::now();
                Ok((
                    tactile_core::demo::demo_cloud(),
                    started.elapsed().as_secs_f64(),
                ))
            },
            self.waker(),
        );
        self.loads.push(PendingLoad { path: None, job });
    }

    /// Starts loading a cloud file (PCD or PLY).
    pub fn open_path(&mut self, path: &Path) {
        let path = path.to_path_buf();
        let for_job = path.clone();
        let job = Job::spawn(
            format!("loading {}", path.display()),
            move |_| {
                let started = Instant::now();
                let cloud = tactile_core::io::load(&for_job).map_err(|e| e.to_string())?;
                Ok((cloud, started.elapsed().as_secs_f64()))
            },
            self.waker(),
        );
        self.loads.push(PendingLoad {
            path: Some(path),
            job,
        });
    }

    /// The active document.
    pub fn active_document(&self) -> Option<&Document> {
        self.active.and_then(|i| self.documents.get(i))
    }

    /// Pins point `index` of the active cloud in the inspector.
    pub fn select_point(&mut self, index: u32) -> Result<(), String> {
        let doc = self.active_document().ok_or("no cloud is open")?;
        if index as usize >= doc.cloud.len() {
            return Err(format!(
                "point {index} does not exist: {} has {} points",
                doc.name,
                doc.cloud.len()
            ));
        }
        self.view.selected = Some(index);
        Ok(())
    }

    /// Frames the hand (and what it touches) in the active view.
    pub fn fit_to_hand(&mut self) {
        let Some(hand) = self.hand.as_ref() else {
            return;
        };
        let poses = hand.link_poses();
        let mut min = [f32::INFINITY; 3];
        let mut max = [f32::NEG_INFINITY; 3];
        for p in &poses {
            for k in 0..3 {
                min[k] = min[k].min(p.translation[k] as f32 - 0.03);
                max[k] = max[k].max(p.translation[k] as f32 + 0.03);
            }
        }
        if let Some(doc) = self.active.and_then(|i| self.documents.get_mut(i)) {
            doc.camera.fit(min, max, 1.6);
            doc.needs_fit = false;
        }
    }

    /// Whether any load or computation is running.
    pub fn busy(&self) -> bool {
        !self.loads.is_empty()
            || self.documents.iter().any(|d| d.job.is_some())
            || self.hand.as_ref().is_some_and(|h| h.contacts_job.is_some())
            || !self.model_loads.is_empty()
            || !self.exports.is_empty()
            || self.import.as_ref().is_some_and(|f| f.job.is_some())
    }

    /// Runs the job bookkeeping until nothing is pending (headless rendering and tests).
    pub fn wait_for_jobs(&mut self, timeout: Duration) -> bool {
        let started = Instant::now();
        loop {
            self.process_jobs();
            if !self.busy() {
                return true;
            }
            if started.elapsed() > timeout {
                return false;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    fn report(&mut self, source: String, message: String) {
        let error = UiError { source, message };
        if !self.errors.contains(&error) {
            self.errors.push(error);
        }
    }

    /// Collects finished loads, starts or collects computations, and reclassifies: everything
    /// that moves data forward without drawing.
    pub fn process_jobs(&mut self) {
        self.take_model_loads();
        self.take_exports();
        panels::import::take_finished(self);
        let mut finished = Vec::new();
        self.loads.retain(|load| match load.job.poll() {
            Some(outcome) => {
                finished.push((load.path.clone(), outcome));
                false
            }
            None => true,
        });
        for (path, outcome) in finished {
            let source = path
                .as_ref()
                .map_or("demo scene".to_owned(), |p| p.display().to_string());
            match outcome {
                JobOutcome::Done((cloud, load_s)) => {
                    if let Some(warning) = cloud.units_warning() {
                        self.notes.push(format!("{source}: {warning}"));
                    }
                    if cloud.is_empty() {
                        self.report(source, "the cloud has no points".to_owned());
                        continue;
                    }
                    let name = path
                        .as_ref()
                        .and_then(|p| p.file_name())
                        .map_or("demo scene".to_owned(), |n| {
                            n.to_string_lossy().into_owned()
                        });
                    if let Some(p) = &path {
                        self.settings.remember(p);
                    }
                    let id = self.generation();
                    let generation = self.generation();
                    self.documents
                        .push(Document::new(id, name, path, cloud, load_s, generation));
                    self.active = Some(self.documents.len() - 1);
                    self.view.clear_pick();
                }
                JobOutcome::Failed(message) => self.report(source, message),
                JobOutcome::Panicked(message) => self.report(
                    source,
                    format!("the loader crashed ({message}); the app carries on"),
                ),
            }
        }
        self.update_active_computation();
        let waker = self.waker();
        if let (Some(hand), Some(doc)) = (
            self.hand.as_mut(),
            self.active.and_then(|i| self.documents.get(i)),
        ) {
            hand.update_contacts(&doc.cloud, doc.id, waker);
        }
    }

    fn desired_key(&self) -> ComputeKey {
        ComputeKey {
            radius_m: self.settings.radius_m,
            leaf_size: self.settings.leaf_size,
            crop: self.settings.crop.crop_box(),
            exclusions: self.active_exclusions().map_or(0, |(_, g)| g),
        }
    }

    /// The points excluded by annotation in the active document (when it is the dataset's
    /// current view and some are), with their generation.
    fn active_exclusions(&self) -> Option<(&std::collections::BTreeSet<u32>, u64)> {
        if !self.active_is_dataset_view() {
            return None;
        }
        let d = self.dataset.as_ref()?;
        let o = d.current_overrides()?;
        (!o.excluded.is_empty()).then_some((&o.excluded, d.exclusions_generation))
    }

    fn update_active_computation(&mut self) {
        let key = self.desired_key();
        // The excluded points, copied only when a computation is about to start.
        let needs_start = self
            .active
            .and_then(|i| self.documents.get(i))
            .is_some_and(|doc| {
                doc.computed.as_ref().map(|c| c.key) != Some(key)
                    && doc.job.as_ref().map(|(_, k)| *k) != Some(key)
                    && doc.failed_key != Some(key)
            });
        let excluded: Vec<u32> = if needs_start {
            self.active_exclusions()
                .map(|(set, _)| set.iter().copied().collect())
                .unwrap_or_default()
        } else {
            Vec::new()
        };
        let params = self.settings.feature_params();
        let thresholds = self.settings.thresholds();
        let waker = self.waker();
        let generation = self.generation();
        let Some(doc) = self.active.and_then(|i| self.documents.get_mut(i)) else {
            return;
        };
        // Collect a finished job.
        if let Some((job, job_key)) = &doc.job
            && let Some(outcome) = job.poll()
        {
            let job_key = *job_key;
            doc.job = None;
            match outcome {
                JobOutcome::Done(mut computed) => {
                    if computed.features.params.up != params.up {
                        computed.set_up(&params);
                    }
                    doc.computed = Some(computed);
                    doc.computed_generation = generation;
                    doc.classified_with = None;
                    doc.failed_key = None;
                }
                JobOutcome::Failed(message) => {
                    // A cancelled job was superseded; only real failures are shown.
                    if job_key == key {
                        doc.failed_key = Some(job_key);
                        let source = doc.name.clone();
                        self.errors.push(UiError { source, message });
                    }
                }
                JobOutcome::Panicked(message) => {
                    doc.failed_key = Some(job_key);
                    let source = doc.name.clone();
                    self.errors.push(UiError {
                        source,
                        message: format!("the computation crashed ({message}); the app carries on"),
                    });
                }
            }
        }
        // Start (or restart) the computation the parameters ask for.
        let have = doc.computed.as_ref().map(|c| c.key);
        let running = doc.job.as_ref().map(|(_, k)| *k);
        if have != Some(key) && running != Some(key) && doc.failed_key != Some(key) {
            // The superseded job is abandoned: its result would be stale.
            if let Some((job, _)) = doc.job.take() {
                job.cancel();
            }
            let cloud = doc.cloud.clone();
            let cache = doc.index.clone();
            let job = Job::spawn(
                format!("features of {} at r = {} m", doc.name, key.radius_m),
                move |cx| document::compute(&cloud, key, params, &excluded, &cache, cx),
                waker,
            );
            doc.job = Some((job, key));
        }
        // Up-axis changes are O(N): applied here, like the thresholds.
        if let Some(computed) = &mut doc.computed
            && computed.features.params.up != params.up
        {
            computed.set_up(&params);
            doc.computed_generation = generation;
            doc.classified_with = None;
        }
        if doc.labels_stale(&thresholds) {
            doc.reclassify(&thresholds);
        }
    }

    /// Recomputes the active document's colours when their inputs changed (O(N), only then).
    fn update_colours(&mut self) {
        let mode = self.settings.colour_mode;
        let uses_labels = mode.uses_labels();
        let thresholds = self.settings.thresholds();
        let show_excluded = self.settings.show_excluded;
        // Overrides of the dataset view shown, by reference (nothing is copied per frame).
        let overrides = if self.active_is_dataset_view() {
            self.dataset
                .as_ref()
                .and_then(|d| d.current_overrides().map(|o| (o, d.overrides_generation)))
        } else {
            None
        };
        let Some(doc) = self.active.and_then(|i| self.documents.get_mut(i)) else {
            return;
        };
        // Every input but the thresholds, then with them where the mode shows labels.
        let (base, key) = {
            use std::hash::{Hash, Hasher};
            let mut h = std::collections::hash_map::DefaultHasher::new();
            mode.hash(&mut h);
            show_excluded.hash(&mut h);
            doc.computed_generation.hash(&mut h);
            doc.labels.is_some().hash(&mut h);
            overrides.as_ref().map(|(_, g)| *g).hash(&mut h);
            let base = h.finish();
            if uses_labels {
                thresholds.normal.to_bits().hash(&mut h);
                thresholds.variance.to_bits().hash(&mut h);
            }
            (base, h.finish())
        };
        if doc.colours.as_ref().is_some_and(|(_, k)| *k == key) {
            return;
        }
        let computed = doc.computed.as_ref();
        let inputs = ColourInputs {
            cloud: &doc.cloud,
            features: computed.map(|c| &c.features),
            labels: doc.labels.as_ref(),
            kept: computed.and_then(|c| c.kept.as_deref()),
            show_excluded,
            variance_range: computed.and_then(|c| c.variance_range),
        };
        // Only the thresholds changed: the points whose label changed are coloured again
        // (overrides, painted over the colours, are left to a whole recolour).
        let before = doc
            .coloured_labels
            .as_ref()
            .filter(|(b, _)| *b == base && overrides.is_none())
            .map(|(_, labels)| &labels[..]);
        if let (Some(before), Some((handle, made_with)), Some(labels)) =
            (before, doc.colours.as_mut(), doc.labels.as_ref())
        {
            let colours = std::sync::Arc::make_mut(&mut handle.colours);
            if colouring::recolour_changed_labels(mode, &inputs, before, colours).is_some() {
                self.next_generation += 1;
                handle.generation = self.next_generation;
                *made_with = key;
                doc.recolours.changed_labels += 1;
                if let Some((_, shown)) = doc.coloured_labels.as_mut() {
                    shown.copy_from_slice(&labels.texture);
                }
                return;
            }
        }
        let mut colours = colouring::colours(mode, &inputs);
        if let Some((o, _)) = overrides {
            colouring::overlay_overrides(&mut colours, o);
        }
        self.next_generation += 1;
        let handle = ColoursHandle {
            generation: self.next_generation,
            colours: colours.into(),
        };
        doc.colours = Some((handle, key));
        doc.recolours.whole += 1;
        doc.coloured_labels = match &doc.labels {
            Some(labels) if uses_labels => Some((base, labels.texture.clone())),
            _ => None,
        };
    }

    /// Draws one frame of the workbench into `ui`.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        if self.ctx.is_none() {
            self.ctx = Some(ui.ctx().clone());
        }
        self.take_dropped_files(ui);
        self.take_dialog_result();
        self.take_screenshot_results();
        if let Some(d) = self.dataset.as_mut()
            && let Err(e) = d.autosave_if_due()
        {
            let source = d.dir.display().to_string();
            self.report(source, format!("autosave failed: {e}"));
        }
        if let Some(path) = self.pending_recording.take() {
            self.open_recording(&path);
        }
        let dt_s = f64::from(ui.input(|i| i.stable_dt)).min(0.1);
        if let Some(hand) = self.hand.as_mut() {
            hand.advance(dt_s);
            if hand.playing {
                ui.ctx().request_repaint();
            }
        }
        self.process_jobs();
        self.update_colours();

        if self.chrome {
            panels::menu::show(ui, self);
            panels::status::show(ui, self);
            panels::hand::show(ui, self);
            panels::dataset::show(ui, self);
            panels::import::show(ui, self);
            panels::params::show(ui, self);
            panels::inspector::show(ui, self);
        }
        egui::CentralPanel::default()
            .frame(egui::Frame::NONE)
            .show(ui, |ui| {
                panels::errors::show(ui, self);
                panels::view::show(ui, self);
            });

        // Changes made by the panels this frame take effect in this frame.
        self.process_jobs();
        self.update_colours();
        if self.busy() {
            ui.ctx().request_repaint_after(Duration::from_millis(30));
        }
    }

    fn take_dropped_files(&mut self, ui: &egui::Ui) {
        let dropped: Vec<PathBuf> = ui.ctx().input(|i| {
            i.raw
                .dropped_files
                .iter()
                .map(|f| f.path().to_path_buf())
                .filter(|p| !p.as_os_str().is_empty())
                .collect()
        });
        for path in dropped {
            self.open_any(&path);
        }
    }

    /// Opens the platform file dialog on its own thread (it may be unavailable: then nothing
    /// happens and the path field, drag and drop and recent files remain).
    pub fn start_dialog(&mut self) {
        self.start_file_dialog(false);
    }

    /// Like [`Workbench::start_dialog`], for a dataset folder (or files, `folder` false).
    pub fn start_file_dialog(&mut self, folder: bool) {
        let (sender, receiver) = std::sync::mpsc::channel();
        let waker = self.waker();
        let spawned = std::thread::Builder::new()
            .name("file dialog".to_owned())
            .spawn(move || {
                let picked = if folder {
                    rfd::FileDialog::new()
                        .set_title("Open a dataset folder (with dataset.toml)")
                        .pick_folder()
                        .into_iter()
                        .collect()
                } else {
                    rfd::FileDialog::new()
                        .add_filter("Point clouds", &["pcd", "ply"])
                        .add_filter("Grasp recordings", &["csv", "json"])
                        .add_filter("Robot models", &["urdf"])
                        .add_filter("Dataset manifests", &["toml"])
                        .add_filter("All files", &["*"])
                        .pick_files()
                        .unwrap_or_default()
                };
                let _ = sender.send(picked);
                waker();
            });
        match spawned {
            Ok(_) => self.dialog = Some(receiver),
            Err(e) => self.report("file dialog".to_owned(), e.to_string()),
        }
    }

    fn take_dialog_result(&mut self) {
        let Some(receiver) = &self.dialog else { return };
        match receiver.try_recv() {
            Ok(paths) => {
                self.dialog = None;
                for path in paths {
                    self.open_any(&path);
                }
            }
            Err(std::sync::mpsc::TryRecvError::Empty) => {}
            Err(std::sync::mpsc::TryRecvError::Disconnected) => self.dialog = None,
        }
    }

    /// Asks the integration for a screenshot of the next frame and saves it as PNG.
    pub fn request_screenshot(&mut self, ctx: &egui::Context, path: PathBuf) {
        let (sender, receiver) = std::sync::mpsc::channel();
        let waker = self.waker();
        ctx.request_screenshot(move |image| {
            // Encoding takes a moment: off the UI thread.
            std::thread::spawn(move || {
                let result = crate::screenshot::save_png(&image, &path).map(|()| path);
                let _ = sender.send(result);
                waker();
            });
        });
        ctx.request_repaint();
        self.screenshot_results.push(receiver);
    }

    fn take_screenshot_results(&mut self) {
        let mut results = Vec::new();
        self.screenshot_results.retain(|r| match r.try_recv() {
            Ok(result) => {
                results.push(result);
                false
            }
            Err(std::sync::mpsc::TryRecvError::Empty) => true,
            Err(std::sync::mpsc::TryRecvError::Disconnected) => false,
        });
        for result in results {
            match result {
                Ok(path) => self
                    .notes
                    .push(format!("saved screenshot {}", path.display())),
                Err(message) => self.report("screenshot".to_owned(), message),
            }
        }
    }
}
