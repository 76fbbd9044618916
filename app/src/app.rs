//! The workbench state and its frame: jobs in, panels out. Independent of eframe so that tests
//! and headless screenshots drive exactly the code the window runs.

use std::path::{Path, PathBuf};
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

use tactile_core::PointCloud;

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

    fn generation(&mut self) -> u64 {
        self.next_generation += 1;
        self.next_generation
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
        }
    }

    fn update_active_computation(&mut self) {
        let key = self.desired_key();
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
            let job = Job::spawn(
                format!("features of {} at r = {} m", doc.name, key.radius_m),
                move |cx| document::compute(&cloud, key, params, cx),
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
        let Some(doc) = self.active.and_then(|i| self.documents.get_mut(i)) else {
            return;
        };
        let key = {
            use std::hash::{Hash, Hasher};
            let mut h = std::collections::hash_map::DefaultHasher::new();
            mode.hash(&mut h);
            show_excluded.hash(&mut h);
            doc.computed_generation.hash(&mut h);
            doc.labels.is_some().hash(&mut h);
            if uses_labels {
                thresholds.normal.to_bits().hash(&mut h);
                thresholds.variance.to_bits().hash(&mut h);
            }
            h.finish()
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
        let colours = colouring::colours(mode, &inputs);
        self.next_generation += 1;
        let handle = ColoursHandle {
            generation: self.next_generation,
            colours: colours.into(),
        };
        doc.colours = Some((handle, key));
    }

    /// Draws one frame of the workbench into `ui`.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        if self.ctx.is_none() {
            self.ctx = Some(ui.ctx().clone());
        }
        self.take_dropped_files(ui);
        self.take_dialog_result();
        self.take_screenshot_results();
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
            let recording = path
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("csv") || e.eq_ignore_ascii_case("json"));
            if recording {
                self.open_recording(&path);
            } else {
                self.open_path(&path);
            }
        }
    }

    /// Opens the platform file dialog on its own thread (it may be unavailable: then nothing
    /// happens and the path field, drag and drop and recent files remain).
    pub fn start_dialog(&mut self) {
        let (sender, receiver) = std::sync::mpsc::channel();
        let waker = self.waker();
        let spawned = std::thread::Builder::new()
            .name("file dialog".to_owned())
            .spawn(move || {
                let picked = rfd::FileDialog::new()
                    .add_filter("Point clouds", &["pcd", "ply"])
                    .add_filter("All files", &["*"])
                    .pick_files()
                    .unwrap_or_default();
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
                    self.open_path(&path);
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
