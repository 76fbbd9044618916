//! The workbench state and its frame: jobs in, panels out. Independent of eframe so that tests
//! and headless screenshots drive exactly the code the window runs.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use tactile_core::hand::{MeshLibrary, RobotModel, SearchPath};

use crate::colouring::{self, ColourInputs};
use crate::command::{Command, Commands, DatasetCommand, Finished, HandCommand, LoadedCloud};
use crate::document::{self, ComputeKey, Document};
use crate::jobs::{Job, JobKind, JobOutcome, JobQueue};
use crate::panels;
use crate::settings::Settings;
use crate::viewport::ColoursHandle;
use tactile_core::demo::DemoKind;

/// The tab name of a demo scene.
fn demo_title(kind: DemoKind) -> &'static str {
    match kind {
        DemoKind::LidCup => "demo scene",
        DemoKind::HandCup => "hand-sized cup",
    }
}

/// A load or compute failure shown to the user until dismissed.
#[derive(Debug, Clone, PartialEq)]
pub struct UiError {
    /// The file (or "demo scene") it concerns.
    pub source: String,
    /// What went wrong, in words.
    pub message: String,
}

impl UiError {
    /// The banner's text: the file once, then the reason (a reason that already starts with
    /// the file is not prefixed again).
    pub fn text(&self) -> String {
        match self
            .message
            .strip_prefix(self.source.as_str())
            .and_then(|m| m.strip_prefix(": "))
        {
            Some(_) => format!("Error: {}", self.message),
            None => format!("Error: {}: {}", self.source, self.message),
        }
    }
}

/// Texture points as shown: computed labels with annotation overrides applied.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TextureCount {
    /// Texture points.
    pub texture: usize,
    /// Points that took part in the extraction.
    pub points: usize,
    /// Labels the overrides changed.
    pub overridden: usize,
}

impl TextureCount {
    /// Texture points as a fraction of the points that took part.
    pub fn fraction(&self) -> f64 {
        if self.points == 0 {
            0.0
        } else {
            self.texture as f64 / self.points as f64
        }
    }

    /// "2485 texture (7.66 %)", with the overrides named when they changed anything.
    pub fn text(&self) -> String {
        format!("{} texture{}", self.texture, self.details())
    }

    /// "2485 (7.66 %)", with the overrides named when they changed anything.
    pub fn figures(&self) -> String {
        format!("{}{}", self.texture, self.details())
    }

    fn details(&self) -> String {
        let mut text = format!(" ({:.2} %)", self.fraction() * 100.0);
        if self.overridden > 0 {
            text.push_str(&format!(", {} set by annotation", self.overridden));
        }
        text
    }
}

/// The whole workbench.
pub struct Workbench {
    /// Persistent settings.
    pub settings: Settings,
    /// Loaded clouds.
    pub documents: Vec<Document>,
    /// Index of the active one.
    pub active: Option<usize>,
    /// Background jobs (loads, saves, exports, imports, screenshots): one queue, polled in
    /// one place, each outcome applied as a [`Command`].
    pub jobs: JobQueue<Command>,
    /// Commands sent and not yet applied (by the panels this frame, or by the caller).
    pub commands: Commands,
    /// The panels' own state (text fields, open forms).
    pub panels: panels::PanelStates,
    /// Errors not yet dismissed, oldest first.
    pub errors: Vec<UiError>,
    /// Informational notes (saved screenshots, warnings), newest last.
    pub notes: Vec<String>,
    /// The wgpu adapter in use, for the status bar.
    pub adapter: String,
    /// File dialogs: the desktop's where it answers, else the in-app browser.
    pub dialogs: crate::file_dialog::FileDialogs,
    /// The hand: model, recording playback, contacts (`None` if the bundled model failed).
    pub hand: Option<crate::hand_view::HandState>,
    /// The dataset open, if any.
    pub dataset: Option<crate::dataset_view::DatasetState>,
    /// Show the panels; off, only the 3D view is drawn (replays for demos).
    pub chrome: bool,
    /// Frame the hand once a cloud is shown (`--fit-hand` before the cloud has loaded).
    pub fit_hand_pending: bool,
    /// The direction framing the hand looks from, yaw about +Y and pitch above the horizon,
    /// radians (`--camera`); `None` keeps the view's own.
    pub hand_view_rad: Option<(f32, f32)>,
    /// The whole window's area last frame, for exports with the panels.
    pub window_rect: Option<egui::Rect>,
    /// Recordings opened while a robot model was loading: they play on that model once it is
    /// in, since a recording is checked against the model it plays on.
    recordings_waiting: Vec<PathBuf>,
    /// The newest cloud load asked for: the newest requested cloud becomes the active one,
    /// whichever finishes loading first.
    latest_request: u64,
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
            jobs: JobQueue::default(),
            commands: Commands::default(),
            panels: panels::PanelStates::default(),
            errors: Vec::new(),
            notes: Vec::new(),
            adapter,
            dialogs: Default::default(),
            hand: crate::hand_view::HandState::new().ok(),
            dataset: None,
            chrome: true,
            fit_hand_pending: false,
            hand_view_rad: None,
            window_rect: None,
            recordings_waiting: Vec::new(),
            latest_request: 0,
            ctx: None,
            next_generation: 1,
        }
    }

    /// Opens a grasp recording for the hand; problems are reported like any load failure.
    pub fn open_recording(&mut self, path: &Path) {
        if self.jobs.runs(JobKind::LoadModel) {
            self.recordings_waiting.push(path.to_path_buf());
            return;
        }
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
            "toml" => self.open_preset(path),
            "csv" | "json" => self.open_recording(path),
            "urdf" => self.open_model(path),
            _ => self.open_path(path),
        }
    }

    /// Applies a preset file's parameters (as File ▸ Export ▸ Parameters writes them).
    pub fn open_preset(&mut self, path: &Path) {
        match tactile_core::dataset::Preset::load(path) {
            Ok(p) => {
                self.settings.apply_preset(&p);
                self.notes
                    .push(format!("applied the parameters of {}", path.display()));
            }
            Err(e) => self.report(path.display().to_string(), e.to_string()),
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
        if let Some(p) = d.current_preset() {
            self.settings.apply_preset(p);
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
                self.panels.view.clear_pick();
            }
            None => {
                // Browsing reuses the dataset's tab rather than opening one per object.
                let tab = self
                    .documents
                    .iter()
                    .find(|doc| doc.path.as_ref().is_some_and(|p| p.starts_with(&d.dir)))
                    .map(|doc| doc.id);
                let scale = d
                    .current_preset()
                    .and_then(|p| p.scale_to_metres().ok().flatten())
                    .unwrap_or(1.0);
                self.start_load(&cloud, tab, scale);
            }
        }
    }

    /// The current parameters as a dataset preset.
    pub fn preset_from_settings(&self) -> tactile_core::dataset::Preset {
        self.settings.preset()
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
        let path = path.to_path_buf();
        self.jobs
            .push(JobKind::LoadModel, job, false, move |outcome| {
                Command::finished(Finished::ModelLoaded { path, outcome })
            });
    }

    /// Starts exporting the playing recording over the active cloud, seen from the current
    /// camera, as an animated GIF (and PNG frames in `frames_dir`), in the background.
    pub fn start_export(
        &mut self,
        gif: PathBuf,
        frames_dir: Option<PathBuf>,
        frames: usize,
        with_panels: bool,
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
            .playback
            .recording
            .as_ref()
            .ok_or("open a recording first: the export replays it")?;
        let rect = if with_panels {
            self.window_rect
        } else {
            self.panels.view.view_rect
        };
        let size = rect.map_or([800, 600], |r| {
            [r.width().max(64.0) as u32, r.height().max(64.0) as u32]
        });
        let request = crate::export::ExportRequest {
            cloud: doc.path.clone(),
            settings: self.settings.clone(),
            recording: recording.clone(),
            model: hand.model.path.clone(),
            translucent: hand.display.translucent,
            camera: doc.camera,
            size,
            frames,
            gif,
            frames_dir,
            with_panels,
        };
        let gif = request.gif.clone();
        let job = crate::export::start(request, self.waker());
        self.jobs
            .push(JobKind::ExportReplay, job, true, move |outcome| {
                Command::finished(Finished::Exported { gif, outcome })
            });
        Ok(())
    }

    fn exported(&mut self, gif: &Path, outcome: JobOutcome<usize>) {
        match outcome {
            JobOutcome::Done(n) => self
                .notes
                .push(format!("exported {n} frames to {}", gif.display())),
            JobOutcome::Failed(m) | JobOutcome::Panicked(m) => {
                self.report(gif.display().to_string(), format!("export failed: {m}"))
            }
        }
    }

    fn model_loaded(&mut self, path: PathBuf, outcome: JobOutcome<(RobotModel, MeshLibrary)>) {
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
        if !self.jobs.runs(JobKind::LoadModel) {
            for recording in std::mem::take(&mut self.recordings_waiting) {
                self.open_recording(&recording);
            }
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
        self.queue_demo(DemoKind::LidCup);
    }

    /// Opens a demo scene from the menu, with the parameters that find its band.
    pub fn open_demo_scene(&mut self, kind: DemoKind) {
        let (params, thresholds) = kind.preset();
        self.settings.apply_preset(&tactile_core::dataset::Preset {
            leaf_size: params.leaf_size,
            radius_m: params.radius_m,
            normal_threshold: thresholds.normal,
            variance_threshold: thresholds.variance,
            ..Default::default()
        });
        self.queue_demo(kind);
    }

    /// Starts generating a demo scene into a new tab.
    fn queue_demo(&mut self, kind: DemoKind) {
        let job = Job::spawn(
            format!("generating the {} scene", kind.name()),
            move |_| {
                let started = Instant::now();
                let cloud = kind.cloud();
                Ok(LoadedCloud {
                    demo: Some(kind),
                    ..LoadedCloud::new(cloud, started.elapsed().as_secs_f64())
                })
            },
            self.waker(),
        );
        self.queue_load(None, job, None);
    }

    /// Starts loading a cloud file (PCD or PLY) into a new tab, in the units of the settings.
    pub fn open_path(&mut self, path: &Path) {
        self.start_load(path, None, self.settings.open_scale);
    }

    /// Starts loading `path`, its coordinates times `scale` into metres.
    fn start_load(&mut self, path: &Path, replaces: Option<u64>, scale: f64) {
        let path = path.to_path_buf();
        let for_job = path.clone();
        let job = Job::spawn(
            format!("loading {}", path.display()),
            move |_| {
                let started = Instant::now();
                let cloud =
                    tactile_core::io::load_scaled(&for_job, scale).map_err(|e| e.to_string())?;
                Ok(LoadedCloud::new(cloud, started.elapsed().as_secs_f64()))
            },
            self.waker(),
        );
        self.queue_load(Some(path), job, replaces);
    }

    /// Queues a cloud load; `replaces` names the tab (document id) it replaces when it
    /// arrives, e.g. the dataset's tab when the browser moves to another object.
    fn queue_load(&mut self, path: Option<PathBuf>, job: Job<LoadedCloud>, replaces: Option<u64>) {
        let requested = self.generation();
        self.latest_request = requested;
        self.jobs
            .push(JobKind::LoadCloud, job, false, move |outcome| {
                Command::finished(Finished::CloudLoaded {
                    path,
                    replaces,
                    requested,
                    outcome,
                })
            });
    }

    /// Texture points of the active document as the user sees them: the labels with the
    /// dataset's overrides applied (when it shows the dataset's view), and how many labels the
    /// overrides changed. `None` until labels exist.
    pub fn texture_count(&self) -> Option<TextureCount> {
        let doc = self.active_document()?;
        let labels = doc.labels.as_ref()?;
        let computed = doc.computed.as_ref()?;
        let mut count = TextureCount {
            texture: labels.texture_count,
            points: labels.texture.len(),
            overridden: 0,
        };
        let overrides = self
            .active_is_dataset_view()
            .then(|| self.dataset.as_ref()?.current_overrides())
            .flatten();
        if let Some(o) = overrides {
            for (set, forced) in [(&o.texture, true), (&o.not_texture, false)] {
                for &i in set {
                    if let Some(j) = computed.feature_index(i as usize)
                        && labels.texture.get(j).is_some_and(|&t| t != forced)
                    {
                        count.overridden += 1;
                        if forced {
                            count.texture += 1;
                        } else {
                            count.texture -= 1;
                        }
                    }
                }
            }
        }
        Some(count)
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
        self.panels.view.selected = Some(index);
        Ok(())
    }

    /// Frames the hand (and what it touches) in the active view; before any cloud has
    /// arrived, as soon as one does.
    pub fn fit_to_hand(&mut self) {
        let Some((min, max)) = self.hand.as_ref().and_then(|h| h.bounds()) else {
            return;
        };
        let aspect = self.view_aspect();
        let direction = self.hand_view_rad;
        match self.active.and_then(|i| self.documents.get_mut(i)) {
            Some(doc) => {
                if let Some((yaw, pitch)) = direction {
                    doc.camera.yaw_rad = yaw;
                    doc.camera.pitch_rad = pitch;
                }
                doc.camera.fit(min, max, aspect);
                doc.needs_fit = false;
                self.fit_hand_pending = false;
            }
            None => self.fit_hand_pending = true,
        }
    }

    /// Width over height of the 3D view (that of the default window before the first frame).
    fn view_aspect(&self) -> f32 {
        self.panels
            .view
            .view_rect
            .map_or(1.6, |r| r.width() / r.height().max(1.0))
    }

    /// Puts the hand (posed by hand, no recording) beside the active cloud as seen from the
    /// camera, its fingers pointing at the cloud, and frames both.
    pub fn place_hand_in_front(&mut self) {
        let aspect = self.view_aspect();
        let (Some(hand), Some(doc)) = (
            self.hand.as_mut(),
            self.active.and_then(|i| self.documents.get_mut(i)),
        ) else {
            return;
        };
        let Some(b) = doc.cloud.bounds() else {
            return;
        };
        let reach_m = hand.reach_m();
        let centre = glam::Vec3::from(b.center());
        let half = glam::Vec3::from(b.size()) / 2.0;
        // Screen-right in the cloud frame: the hand comes in from the left.
        let right = doc
            .camera
            .view()
            .row(0)
            .truncate()
            .normalize_or(glam::Vec3::X);
        let side = half.dot(right.abs());
        let wrist = centre - right * (side + reach_m as f32 * 0.9);
        let q = glam::Quat::from_rotation_arc(glam::Vec3::Z, right);
        hand.posing.wrist = tactile_core::hand::recording::WristPose {
            xyz: wrist.to_array().map(f64::from),
            quat_xyzw: q.to_array().map(f64::from),
        };
        if let Some((hmin, hmax)) = hand.bounds() {
            let min: [f32; 3] = std::array::from_fn(|k| hmin[k].min(b.min[k]));
            let max: [f32; 3] = std::array::from_fn(|k| hmax[k].max(b.max[k]));
            doc.camera.fit(min, max, aspect);
            doc.needs_fit = false;
        }
    }

    /// Whether any load or computation is running.
    pub fn busy(&self) -> bool {
        !self.running().is_empty()
    }

    /// What runs in the background now, by its label.
    pub fn running(&self) -> Vec<&str> {
        let mut labels: Vec<&str> = self.jobs.iter().map(|j| j.label).collect();
        labels.extend(
            self.documents
                .iter()
                .filter_map(|d| d.job.as_ref().map(|(j, _)| j.label.as_str())),
        );
        labels.extend(
            self.hand
                .as_ref()
                .and_then(|h| h.contacts.job.as_ref())
                .map(|(j, _)| j.label.as_str()),
        );
        if self
            .hand
            .as_ref()
            .and_then(|h| h.live.as_ref())
            .is_some_and(|l| l.waiting())
        {
            labels.push("live: waiting for the hand");
        }
        labels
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
        for command in self.jobs.poll() {
            self.apply(command);
        }
        self.update_active_computation();
        let waker = self.waker();
        if let (Some(hand), Some(doc)) = (
            self.hand.as_mut(),
            self.active.and_then(|i| self.documents.get(i)),
        ) {
            hand.update_contacts(&doc.cloud, doc.id, waker);
        }
        let ctx = self.ctx.clone();
        let waker = move || {
            if let Some(ctx) = &ctx {
                ctx.request_repaint();
            }
        };
        let cloud = self
            .active
            .and_then(|i| self.documents.get(i))
            .map(|d| (d.cloud.clone(), d.id));
        if let Some(hand) = self.hand.as_mut()
            && let Err(message) = hand.update_live(cloud.as_ref().map(|(c, id)| (c, *id)), waker)
        {
            self.report("live recording".to_owned(), message);
        }
    }

    /// Carries out one command: what the panels asked for this frame, or a job's outcome.
    pub fn apply(&mut self, command: Command) {
        match command {
            Command::Open(path) => self.open_any(&path),
            Command::OpenDemo(kind) => self.open_demo_scene(kind),
            Command::Dialog(purpose) => self.start_dialog(purpose),
            Command::Save(kind, path) => self.save_results(kind, &path),
            Command::SaveDataset => self.save_dataset(),
            Command::Screenshot(path) => self.request_screenshot(path),
            Command::Activate(i) => {
                if i < self.documents.len() && self.active != Some(i) {
                    self.active = Some(i);
                    self.panels.view.clear_pick();
                }
            }
            Command::Close(i) => {
                if i < self.documents.len() {
                    self.documents.remove(i);
                    self.active = if self.documents.is_empty() {
                        None
                    } else {
                        Some(i.saturating_sub(1))
                    };
                    self.panels.view.clear_pick();
                }
            }
            Command::Settings(settings) => self.settings = *settings,
            Command::OpenScale(scale) => self.set_open_scale(scale),
            Command::ShowImport => {
                if self.panels.import.is_none() {
                    self.panels.import = Some(Default::default());
                }
            }
            Command::Import(request) => self.start_import(request),
            Command::CancelJob(id) => self.jobs.cancel(id),
            Command::DismissError(k) => {
                if k < self.errors.len() {
                    self.errors.remove(k);
                }
            }
            Command::DismissErrors => self.errors.clear(),
            Command::DismissNote => self.notes.clear(),
            Command::Report { source, message } => self.report(source, message),
            Command::Camera { document, camera } => {
                if let Some(doc) = self.documents.iter_mut().find(|d| d.id == document) {
                    doc.camera = camera;
                    doc.needs_fit = false;
                }
            }
            Command::Mark {
                points,
                value,
                cloud_points,
                extend,
            } => {
                if self.active_is_dataset_view()
                    && let Some(d) = self.dataset.as_mut()
                {
                    d.mark_stroke(&points, value, cloud_points, extend);
                }
            }
            Command::ShowObject { index, view } => self.show_object(index, view),
            Command::Dataset(command) => self.apply_dataset(command),
            Command::Hand(command) => self.apply_hand(command),
            Command::Finished(finished) => self.finished(*finished),
        }
    }

    /// Sets the units of the clouds opened, and reads the active cloud again in them.
    fn set_open_scale(&mut self, scale: f64) {
        if !(scale.is_finite() && scale > 0.0) {
            self.report(
                "units".to_owned(),
                format!("the scale must be a finite number > 0, not {scale}"),
            );
            return;
        }
        self.settings.open_scale = scale;
        let reload = self
            .active_document()
            .and_then(|d| d.path.clone().map(|p| (p, d.id)));
        if let Some((path, id)) = reload {
            self.start_load(&path, Some(id), scale);
        }
    }

    fn apply_dataset(&mut self, command: DatasetCommand) {
        let preset = self.preset_from_settings();
        let Some(d) = self.dataset.as_mut() else {
            return;
        };
        match command {
            DatasetCommand::Undo => {
                d.undo();
            }
            DatasetCommand::Redo => {
                d.redo();
            }
            DatasetCommand::Recover(true) => {
                if let Err(e) = d.recover() {
                    self.report("dataset recovery".to_owned(), e);
                }
            }
            DatasetCommand::Recover(false) => d.discard_recovery(),
            DatasetCommand::Filter(filter) => d.filter = filter,
            DatasetCommand::Tick(i, ticked) => {
                if ticked {
                    d.checked.insert(i);
                } else {
                    d.checked.remove(&i);
                }
            }
            DatasetCommand::EditObject(i, object) => {
                if let Some(o) = d.manifest.objects.get_mut(i) {
                    *o = *object;
                    d.edited();
                }
            }
            DatasetCommand::PresetFromSettings => d.set_current_preset(preset),
            DatasetCommand::ApplyPresetToChecked => {
                if let Some(p) = d.current_preset().cloned() {
                    let n = d.apply_preset_to_checked(&p);
                    self.notes
                        .push(format!("applied the preset to {n} object(s)"));
                }
            }
        }
    }

    fn apply_hand(&mut self, command: HandCommand) {
        match command {
            HandCommand::OpenRecording(path) => self.open_recording(&path),
            HandCommand::Frame => self.fit_to_hand(),
            HandCommand::PlaceInFront => self.place_hand_in_front(),
            HandCommand::Export {
                gif,
                frames_dir,
                frames,
                with_panels,
            } => {
                if let Err(message) =
                    self.start_export(gif.clone(), frames_dir, frames, with_panels)
                {
                    self.report(gif.display().to_string(), message);
                }
            }
            HandCommand::SaveKeyed(path) => self.save_keyed_recording(&path),
            HandCommand::LiveRecord(path) => self.start_live_recording(&path),
            HandCommand::LiveStopRecord => self.stop_live_recording(),
            other => {
                if let Some(hand) = self.hand.as_mut() {
                    hand.apply(other);
                }
            }
        }
    }

    /// Saves the keyed poses (atomically) and opens the result for playback.
    /// Starts recording the live link to `path` (ticks, this cloud, the manual wrist pose).
    fn start_live_recording(&mut self, path: &Path) {
        let cloud = self
            .active_document()
            .map(|d| d.file_name())
            .unwrap_or_default();
        let Some(hand) = self.hand.as_mut() else {
            return;
        };
        let side = if hand.model.robot.name.contains("left") {
            tactile_core::hand::recording::HandSide::Left
        } else {
            tactile_core::hand::recording::HandSide::Right
        };
        let metadata = tactile_core::hand::recording::Metadata {
            version: tactile_core::hand::recording::FORMAT_VERSION,
            units: tactile_core::hand::ActuatorUnits::Ticks,
            hand: side,
            cloud,
            fingers: 5,
            t_cloud_wrist: hand.posing.wrist,
            joints: Vec::new(),
        };
        let result = match hand.live.as_mut() {
            Some(live) => live.start_recording(path, metadata),
            None => Err("connect to the hand first".to_owned()),
        };
        if let Err(message) = result {
            self.report(path.display().to_string(), message);
        }
    }

    /// Finishes the live recording and plays it (which closes the link).
    fn stop_live_recording(&mut self) {
        let Some(result) = self
            .hand
            .as_mut()
            .and_then(|h| h.live.as_mut())
            .and_then(|l| l.stop_recording())
        else {
            return;
        };
        match result {
            Ok(path) => {
                self.notes.push(format!("recorded {}", path.display()));
                if let Some(hand) = self.hand.as_mut() {
                    hand.apply(HandCommand::LiveDisconnect);
                }
                self.open_recording(&path);
            }
            Err(message) => self.report("live recording".to_owned(), message),
        }
    }

    fn save_keyed_recording(&mut self, path: &Path) {
        let cloud = self
            .active_document()
            .map(|d| d.file_name())
            .unwrap_or_default();
        let result = match self.hand.as_ref() {
            Some(hand) => hand
                .keyed_recording(&cloud)
                .and_then(|r| r.save(path).map_err(|e| e.to_string())),
            None => Err("the hand model is not available".to_owned()),
        };
        match result {
            Ok(()) => {
                self.notes
                    .push(format!("saved recording {}", path.display()));
                self.open_recording(path);
            }
            Err(message) => self.report(path.display().to_string(), message),
        }
    }

    /// Applies the commands sent so far, in order (the panels', after the frame has drawn).
    pub fn apply_commands(&mut self) {
        // A command may send more (a dialog's choice opens a file): until none is left.
        loop {
            let commands = self.commands.take();
            if commands.is_empty() {
                return;
            }
            for command in commands {
                self.apply(command);
            }
        }
    }

    fn finished(&mut self, finished: Finished) {
        match finished {
            Finished::CloudLoaded {
                path,
                replaces,
                requested,
                outcome,
            } => self.cloud_loaded(path, replaces, requested, outcome),
            Finished::ModelLoaded { path, outcome } => self.model_loaded(path, outcome),
            Finished::Exported { gif, outcome } => self.exported(&gif, outcome),
            Finished::Saved { label, outcome } => match outcome {
                JobOutcome::Done(note) => self.notes.push(note),
                JobOutcome::Failed(m) => self.report(label, m),
                JobOutcome::Panicked(m) => self.report(label, format!("the save crashed: {m}")),
            },
            Finished::Imported(outcome) => match outcome {
                JobOutcome::Done(path) => {
                    self.panels.import = None;
                    self.notes.push(format!("imported {}", path.display()));
                    self.open_path(&path);
                }
                JobOutcome::Failed(m) | JobOutcome::Panicked(m) => match &mut self.panels.import {
                    Some(form) => form.error = Some(m),
                    None => self.report("RGB-D import".to_owned(), m),
                },
            },
            Finished::Screenshot(outcome) => match outcome {
                JobOutcome::Done(path) => self
                    .notes
                    .push(format!("saved screenshot {}", path.display())),
                JobOutcome::Failed(m) | JobOutcome::Panicked(m) => {
                    self.report("screenshot".to_owned(), m)
                }
            },
        }
    }

    fn cloud_loaded(
        &mut self,
        path: Option<PathBuf>,
        replaces: Option<u64>,
        requested: u64,
        outcome: JobOutcome<LoadedCloud>,
    ) {
        let newer_requested = self.latest_request > requested;
        let demo = match &outcome {
            JobOutcome::Done(loaded) => loaded.demo,
            _ => None,
        };
        let demo_name = demo.map_or("demo scene", demo_title);
        let source = path
            .as_ref()
            .map_or(demo_name.to_owned(), |p| p.display().to_string());
        match outcome {
            JobOutcome::Done(LoadedCloud {
                cloud,
                load_s,
                units_warning,
                ..
            }) => {
                if let Some(warning) = units_warning {
                    self.notes.push(format!("{source}: {warning}"));
                }
                if cloud.is_empty() {
                    self.report(source, "the cloud has no points".to_owned());
                    return;
                }
                let name = path
                    .as_ref()
                    .and_then(|p| p.file_name())
                    .map_or(demo_name.to_owned(), |n| n.to_string_lossy().into_owned());
                if let Some(p) = &path {
                    self.settings.remember(p);
                }
                let id = self.generation();
                let generation = self.generation();
                let mut doc = Document::new(id, name, path, cloud, load_s, generation);
                doc.demo = demo;
                let at = match replaces.and_then(|r| self.documents.iter().position(|d| d.id == r))
                {
                    Some(i) => {
                        self.documents[i] = doc;
                        i
                    }
                    None => {
                        self.documents.push(doc);
                        self.documents.len() - 1
                    }
                };
                // A cloud asked for later comes (or came) too: that one is the active one.
                if !newer_requested || self.active.is_none() {
                    self.active = Some(at);
                    self.panels.view.clear_pick();
                }
            }
            JobOutcome::Failed(message) => self.report(source, message),
            JobOutcome::Panicked(message) => self.report(
                source,
                format!("the loader crashed ({message}); the app carries on"),
            ),
        }
    }

    fn start_import(&mut self, request: crate::panels::import::ImportRequest) {
        let out = request.out.clone();
        let job = Job::spawn(
            format!("importing {}", out.display()),
            move |_| request.run(),
            self.waker(),
        );
        if let Some(form) = &mut self.panels.import {
            form.error = None;
        }
        self.jobs.push(JobKind::Import, job, false, |outcome| {
            Command::finished(Finished::Imported(outcome))
        });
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

    /// Takes the results of finished computations, of every document: one that is not active
    /// any more still gets what it asked for, and nothing is left running unseen.
    fn collect_computations(&mut self, active_key: ComputeKey) {
        let params = self.settings.feature_params();
        let mut failures = Vec::new();
        for (i, doc) in self.documents.iter_mut().enumerate() {
            let Some((job, job_key)) = &doc.job else {
                continue;
            };
            let Some(outcome) = job.poll() else {
                continue;
            };
            let job_key = *job_key;
            doc.job = None;
            match outcome {
                JobOutcome::Done(mut computed) => {
                    if computed.features.params.up != params.up {
                        computed.set_up(&params);
                    }
                    self.next_generation += 1;
                    doc.computed = Some(computed);
                    doc.computed_generation = self.next_generation;
                    doc.classified_with = None;
                    doc.failed_key = None;
                }
                JobOutcome::Failed(message) => {
                    // The active document's job for other parameters was superseded; only
                    // failures of what is asked for now are shown.
                    if self.active != Some(i) || job_key == active_key {
                        doc.failed_key = Some(job_key);
                        failures.push(UiError {
                            source: doc.name.clone(),
                            message,
                        });
                    }
                }
                JobOutcome::Panicked(message) => {
                    doc.failed_key = Some(job_key);
                    failures.push(UiError {
                        source: doc.name.clone(),
                        message: format!("the computation crashed ({message}); the app carries on"),
                    });
                }
            }
        }
        for e in failures {
            self.report(e.source, e.message);
        }
    }

    fn update_active_computation(&mut self) {
        let key = self.desired_key();
        self.collect_computations(key);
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
        self.window_rect = Some(ui.max_rect());
        self.take_dropped_files(ui);
        self.take_dialog_result(ui.ctx());
        if let Some(d) = self.dataset.as_mut()
            && let Err(e) = d.autosave_if_due()
        {
            let source = d.dir.display().to_string();
            self.report(source, format!("autosave failed: {e}"));
        }
        let dt_s = f64::from(ui.input(|i| i.stable_dt)).min(0.1);
        if let Some(hand) = self.hand.as_mut() {
            hand.advance(dt_s);
            if hand.playback.playing {
                ui.ctx().request_repaint();
            }
            // The live hand is shown as it moves: frames at up to 100 a second.
            if hand.live.is_some() {
                ui.ctx().request_repaint_after(Duration::from_millis(10));
            }
        }
        self.process_jobs();
        self.update_colours();
        if self.fit_hand_pending && self.active_document().is_some() {
            self.fit_to_hand();
        }

        // The panels read the workbench and send commands; the parameters they edit are a
        // copy, sent as one command when it differs. Everything is applied after the frame.
        let mut states = std::mem::take(&mut self.panels);
        let mut commands = std::mem::take(&mut self.commands);
        let before = self.settings.clone();
        let mut settings = before.clone();
        {
            let mut cx = panels::Context {
                bench: self,
                settings: &mut settings,
                commands: &mut commands,
            };
            if self.chrome {
                panels::menu::show(ui, &mut cx, &mut states.menu);
                panels::status::show(ui, &mut cx);
                panels::hand::show(ui, &mut cx, &mut states.hand);
                panels::dataset::show(ui, &mut cx, &mut states.annotate);
                panels::import::show(ui, &mut cx, &mut states.import);
                panels::params::show(ui, &mut cx);
                panels::inspector::show(ui, &mut cx, &mut states.readouts, &states.view);
            }
            egui::CentralPanel::default()
                .frame(egui::Frame::NONE)
                .show(ui, |ui| {
                    let rect = ui.available_rect_before_wrap();
                    panels::view::show(ui, &mut cx, &mut states.view, &mut states.annotate);
                    panels::errors::show(ui, cx.bench, cx.commands, rect);
                });
        }
        self.panels = states;
        self.commands = commands;
        if settings != before {
            self.commands.send(Command::Settings(Box::new(settings)));
        }
        // What the commands change shows from the next frame on: ask for it.
        if !self.commands.is_empty() {
            ui.ctx().request_repaint();
        }
        self.apply_commands();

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

    /// Opens a file dialog for `purpose` (the desktop's, or the in-app browser where there is
    /// none); what is chosen is opened or saved when the dialog closes.
    pub fn start_dialog(&mut self, purpose: crate::file_dialog::Purpose) {
        let name = match purpose {
            crate::file_dialog::Purpose::Save(kind) => kind.default_name(&self.active_stem()),
            _ => String::new(),
        };
        // Without a folder of its own yet, the dialog starts beside the active cloud.
        if self.dialogs.last_dir.is_none() {
            self.dialogs.last_dir = self
                .active_document()
                .and_then(|d| d.path.as_ref())
                .and_then(|p| p.parent())
                .filter(|d| !d.as_os_str().is_empty())
                .map(Path::to_path_buf);
        }
        let waker = self.waker();
        self.dialogs.start(purpose, &name, waker);
    }

    /// File stem of the active cloud, for proposed file names.
    fn active_stem(&self) -> String {
        self.active_document()
            .and_then(|d| d.path.as_ref())
            .and_then(|p| p.file_stem())
            .map_or("demo".to_owned(), |s| s.to_string_lossy().into_owned())
    }

    fn take_dialog_result(&mut self, ctx: &egui::Context) {
        use crate::file_dialog::Purpose;
        let (chosen, note) = self.dialogs.show(ctx);
        if let Some(note) = note {
            self.notes.push(note);
        }
        let Some(chosen) = chosen else { return };
        match chosen.purpose {
            Purpose::Open => {
                for path in &chosen.paths {
                    self.open_any(path);
                }
            }
            Purpose::OpenFolder => {
                if let Some(dir) = chosen.paths.first() {
                    self.open_dataset(dir);
                }
            }
            Purpose::Save(kind) => {
                if let Some(path) = chosen.paths.first() {
                    self.save_results(kind, path);
                }
            }
        }
    }

    /// Saves the active result: the labelled cloud or its texture points (in the background;
    /// PLY or PCD by the name) or the parameters as a preset. Problems become a banner, the
    /// saved file a note in the status bar.
    pub fn save_results(&mut self, kind: crate::save::SaveKind, path: &Path) {
        if let Err(message) = self.try_save(kind, path) {
            self.report(path.display().to_string(), message);
        }
    }

    fn try_save(&mut self, kind: crate::save::SaveKind, path: &Path) -> Result<(), String> {
        use crate::save::SaveKind;
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .unwrap_or_default();
        if kind == SaveKind::Parameters {
            if ext != "toml" {
                return Err("parameters are saved as a .toml preset; give a .toml name".into());
            }
            let text = self
                .preset_from_settings()
                .to_toml()
                .map_err(|e| e.to_string())?;
            tactile_core::io::atomic::write(path, text.as_bytes()).map_err(|e| e.to_string())?;
            self.notes
                .push(format!("saved the parameters to {}", path.display()));
            return Ok(());
        }
        if !matches!(ext.as_str(), "ply" | "pcd") {
            return Err("a cloud is saved as .ply or .pcd; give one of those names".into());
        }
        let doc = self.active_document().ok_or("open a cloud first")?;
        let (Some(computed), Some(labels)) = (&doc.computed, &doc.labels) else {
            return Err("the texture labels are not computed yet: wait for them".into());
        };
        let mut labels = labels.clone();
        let kept_indices = computed.kept_indices.clone();
        if self.active_is_dataset_view()
            && let Some(o) = self.dataset.as_ref().and_then(|d| d.current_overrides())
        {
            let identity: Vec<u32>;
            let kept = match &kept_indices {
                Some(k) => k.as_slice(),
                None => {
                    identity = (0..labels.texture.len() as u32).collect();
                    &identity
                }
            };
            o.apply(&mut labels, kept);
        }
        let labelled = crate::save::Labelled {
            cloud: doc.cloud.clone(),
            kept_indices,
            features: computed.features.clone(),
            labels,
        };
        let waker = self.waker();
        let job = crate::save::start(kind, path.to_path_buf(), labelled, waker);
        let label = job.label.clone();
        self.jobs.push(JobKind::Save, job, false, move |outcome| {
            Command::finished(Finished::Saved { label, outcome })
        });
        Ok(())
    }

    /// Asks the integration for a screenshot of the next frame and saves it as PNG (before
    /// the first frame, once there is one).
    pub fn request_screenshot(&mut self, path: PathBuf) {
        let Some(ctx) = self.ctx.clone() else {
            self.report(
                "screenshot".to_owned(),
                "no window to take a screenshot of yet".to_owned(),
            );
            return;
        };
        let (sender, receiver) = std::sync::mpsc::channel();
        let waker = self.waker();
        ctx.request_screenshot(move |image| {
            // Encoding takes a moment: off the UI thread.
            std::thread::spawn(move || {
                let _ = sender.send(crate::screenshot::save_png(&image, &path).map(|()| path));
                waker();
            });
        });
        ctx.request_repaint();
        // The job waits for the encoder; the queue collects it like any other.
        let job = Job::spawn(
            "saving a screenshot",
            move |_| {
                receiver
                    .recv()
                    .map_err(|_| "the screenshot was not taken".to_owned())?
            },
            self.waker(),
        );
        self.jobs.push(JobKind::Screenshot, job, false, |outcome| {
            Command::finished(Finished::Screenshot(outcome))
        });
    }
}
