//! What the user asks for, as values. Panels send commands; [`crate::Workbench::apply`]
//! carries them out in one place after the panels have drawn, and background jobs deliver
//! their outcomes the same way (see [`crate::jobs::JobQueue`]). So every change to the
//! workbench's state beyond a panel's own widgets goes through [`Command`].

use std::path::PathBuf;

use tactile_core::PointCloud;
use tactile_core::hand::{MeshLibrary, RobotModel};

use crate::file_dialog::Purpose;
use crate::jobs::JobOutcome;
use crate::save::SaveKind;
use crate::settings::Settings;

/// One thing to do to the workbench.
pub enum Command {
    /// Open a file of any kind the workbench knows, or a dataset folder.
    Open(PathBuf),
    /// Open the embedded demo scene in a new tab.
    OpenDemo(tactile_core::demo::DemoKind),
    /// Open a file dialog for this purpose.
    Dialog(Purpose),
    /// Save the active result (or the parameters) to this file.
    Save(SaveKind, PathBuf),
    /// Save the open dataset's manifest and annotations.
    SaveDataset,
    /// Save a screenshot of the next frame to this PNG file.
    Screenshot(PathBuf),
    /// Show cloud tab `index`.
    Activate(usize),
    /// Close cloud tab `index`.
    Close(usize),
    /// Replace the parameters and view options (the panels edit a copy).
    Settings(Box<Settings>),
    /// Read clouds in these metres per unit from now on, the active one again at once.
    OpenScale(f64),
    /// Show the RGB-D import form.
    ShowImport,
    /// Import RGB-D frames into a cloud file and open it.
    Import(crate::panels::import::ImportRequest),
    /// Cancel the queued job with this id.
    CancelJob(u64),
    /// Dismiss the error banner at this index.
    DismissError(usize),
    /// Dismiss every error banner.
    DismissErrors,
    /// Clear the status bar's note.
    DismissNote,
    /// Show an error banner: where it comes from and what is wrong.
    Report {
        /// The file or object concerned.
        source: String,
        /// What is wrong.
        message: String,
    },
    /// Move the camera of the document with this id (the view edits a copy).
    Camera {
        /// The document's id.
        document: u64,
        /// Its new camera.
        camera: crate::viewport::OrbitCamera,
    },
    /// Mark points of the dataset view shown (annotation: texture, not texture, excluded, or
    /// cleared with `None`).
    Mark {
        /// The cloud indices hit.
        points: Vec<u32>,
        /// What they become.
        value: Option<tactile_core::dataset::Override>,
        /// Points of the cloud marked (checked against the annotations').
        cloud_points: usize,
        /// Join the last stroke (a brush drag is one undo step however many frames it lasts).
        extend: bool,
    },
    /// Show view `view` of dataset object `index` (its preset becomes the parameters).
    ShowObject {
        /// The object's index in the manifest.
        index: usize,
        /// The view's index in the object.
        view: usize,
    },
    /// Something for the open dataset.
    Dataset(DatasetCommand),
    /// Something for the hand.
    Hand(HandCommand),
    /// A background job's outcome.
    Finished(Box<Finished>),
}

/// What the dataset browser asks of the open dataset.
pub enum DatasetCommand {
    /// Undo the last stroke on the view shown.
    Undo,
    /// Redo the last stroke undone on the view shown.
    Redo,
    /// Take the autosaved work back (`true`) or drop it.
    Recover(bool),
    /// What the browser lists.
    Filter(crate::dataset_view::Filter),
    /// Tick or untick object `index` for "apply preset".
    Tick(usize, bool),
    /// Object `index`'s edited metadata.
    EditObject(usize, Box<tactile_core::dataset::Object>),
    /// Store the current parameters as the current view's preset.
    PresetFromSettings,
    /// Apply the current view's preset to every ticked object.
    ApplyPresetToChecked,
}

/// What the hand panel (and the view's gizmo) ask of the hand.
pub enum HandCommand {
    /// Show, see-through, gizmo.
    Display(crate::hand_view::HandDisplay),
    /// Play (from the start when at the end) or pause.
    Play(bool),
    /// Move playback to this time, seconds.
    Seek(f64),
    /// Playback speed factor.
    Speed(f64),
    /// Start again at the end.
    Looping(bool),
    /// Leave the recording and pose the hand by hand, from the recording's pose now.
    ToManual,
    /// The manual pose's actuator values, radians.
    Actuators([f64; 8]),
    /// Sets the independent joints of a robot without the RH8D's actuators, in
    /// [`crate::hand_view::HandModel::joints`]' order.
    Joints(Vec<f64>),
    /// The manual pose's wrist, in the cloud frame.
    Wrist(tactile_core::hand::recording::WristPose),
    /// Append the manual pose to the keyed poses.
    KeyPose,
    /// Seconds between keyed poses.
    KeyInterval(f64),
    /// Forget the keyed poses.
    ClearKeys,
    /// Save the keyed poses as a recording and play it.
    SaveKeyed(PathBuf),
    /// Open a grasp recording.
    OpenRecording(PathBuf),
    /// Connect to the hand's bus at this port: the hand mirrors the real one.
    LiveConnect(String),
    /// Close the live link; the hand stays in its last pose.
    LiveDisconnect,
    /// Record what the live link reads to this file (in ticks, crash-safe).
    LiveRecord(PathBuf),
    /// Finish the live recording, close the link and play what was recorded.
    LiveStopRecord,
    /// Frame the hand in the view.
    Frame,
    /// Put the hand beside the cloud, fingers towards it, and frame both.
    PlaceInFront,
    /// Render the recording to an animated GIF in the background.
    Export {
        /// The GIF.
        gif: PathBuf,
        /// A folder for PNG frames too.
        frames_dir: Option<PathBuf>,
        /// Frames over the recording.
        frames: usize,
        /// Draw the panels around the view.
        with_panels: bool,
    },
}

impl Command {
    /// The command that applies a job's outcome.
    pub fn finished(finished: Finished) -> Command {
        Command::Finished(Box::new(finished))
    }
}

/// A cloud as a load job hands it over: everything that needs the whole cloud (its units
/// check builds a KD tree on large clouds) is done in the job, never on the UI thread.
pub struct LoadedCloud {
    /// The cloud, in metres.
    pub cloud: PointCloud,
    /// Seconds the read took.
    pub load_s: f64,
    /// [`PointCloud::units_warning`]'s finding, if any.
    pub units_warning: Option<String>,
    /// The demo scene it is, if it is one.
    pub demo: Option<tactile_core::demo::DemoKind>,
}

impl LoadedCloud {
    /// Wraps a cloud read in `load_s` seconds and checks its units.
    pub fn new(cloud: PointCloud, load_s: f64) -> Self {
        let units_warning = cloud.units_warning();
        LoadedCloud {
            cloud,
            load_s,
            units_warning,
            demo: None,
        }
    }
}

/// The outcome of a queued job, with what is needed to apply it.
pub enum Finished {
    /// A cloud was read (or the demo scene made).
    CloudLoaded {
        /// Its file; `None` for the demo scene.
        path: Option<PathBuf>,
        /// The tab it replaces (dataset browsing), by document id.
        replaces: Option<u64>,
        /// When it was asked for (see [`crate::app::Workbench`]'s newest-request rule).
        requested: u64,
        /// The cloud, the seconds it took and its units warning.
        outcome: JobOutcome<LoadedCloud>,
    },
    /// A robot model and its meshes were read.
    ModelLoaded {
        /// The URDF.
        path: PathBuf,
        /// The model and its meshes.
        outcome: JobOutcome<(RobotModel, MeshLibrary)>,
    },
    /// A replay export ended.
    Exported {
        /// The GIF.
        gif: PathBuf,
        /// The number of frames written.
        outcome: JobOutcome<usize>,
    },
    /// A save ended.
    Saved {
        /// What was saved, for an error's source.
        label: String,
        /// The note for the status bar.
        outcome: JobOutcome<String>,
    },
    /// An RGB-D import ended.
    Imported(JobOutcome<PathBuf>),
    /// A screenshot was encoded and written.
    Screenshot(JobOutcome<PathBuf>),
}

/// The commands sent in one frame, in order.
#[derive(Default)]
pub struct Commands(Vec<Command>);

impl Commands {
    /// Queues `command` for after the frame.
    pub fn send(&mut self, command: Command) {
        self.0.push(command);
    }

    /// Takes the queued commands, oldest first.
    pub fn take(&mut self) -> Vec<Command> {
        std::mem::take(&mut self.0)
    }

    /// Whether none is queued.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}
