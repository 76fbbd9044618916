//! Replay export from the app: the same offscreen frames as `--record`, rendered on a
//! device of their own in a background job, written as an animated GIF and, if asked, a PNG
//! frame sequence.

use std::path::PathBuf;
use std::time::Duration;

use crate::app::Workbench;
use crate::jobs::Job;
use crate::settings::Settings;
use crate::viewport::OrbitCamera;

/// What to export.
#[derive(Debug, Clone)]
pub struct ExportRequest {
    /// The cloud file; `None` for the demo scene.
    pub cloud: Option<PathBuf>,
    /// Parameters it is processed with.
    pub settings: Settings,
    /// The grasp recording replayed.
    pub recording: PathBuf,
    /// A URDF to use instead of the bundled hand.
    pub model: Option<PathBuf>,
    /// Draw the hand see-through.
    pub translucent: bool,
    /// The view.
    pub camera: OrbitCamera,
    /// Frame size, logical pixels.
    pub size: [u32; 2],
    /// Number of frames over the recording.
    pub frames: usize,
    /// The animated GIF written.
    pub gif: PathBuf,
    /// A folder for `frame_0000.png`, … (created if missing).
    pub frames_dir: Option<PathBuf>,
    /// Draw the panels around the view; off, the 3D view alone (never its buttons).
    pub with_panels: bool,
}

/// Starts an export; `waker` is called when it ends. The job's value is the number of frames
/// written.
pub fn start(request: ExportRequest, waker: impl FnOnce() + Send + 'static) -> Job<usize> {
    Job::spawn(
        format!("exporting {}", request.gif.display()),
        move |cx| {
            run(&request, &|done, total| {
                cx.set_progress(done, total);
                !cx.cancelled()
            })
            .map_err(|e| format!("{e:#}"))
        },
        waker,
    )
}

/// Renders and writes the replay; `progress(done, total)` returning false cancels.
pub fn run(
    request: &ExportRequest,
    progress: &dyn Fn(usize, usize) -> bool,
) -> anyhow::Result<usize> {
    let state = crate::screenshot::headless_render_state()?;
    let adapter = crate::screenshot::adapter_description(&state);
    let mut bench = Workbench::new(request.settings.clone(), adapter);
    bench.chrome = request.with_panels;
    match &request.cloud {
        Some(path) => bench.open_path(path),
        None => bench.open_demo(),
    }
    if let Some(model) = &request.model {
        bench.open_model(model);
    }
    // The model first, so that the recording is checked against it.
    bench.wait_for_jobs(Duration::from_secs(600));
    bench.open_recording(&request.recording);
    if let Some(hand) = bench.hand.as_mut() {
        hand.display.translucent = request.translucent;
    }
    let camera = request.camera;
    let frames = crate::screenshot::render_replay(
        &mut bench,
        &state,
        request.size,
        1.0,
        Duration::from_secs(600),
        request.frames,
        |bench| {
            if let Some(doc) = bench.active.and_then(|i| bench.documents.get_mut(i)) {
                doc.camera = camera;
                doc.needs_fit = false;
            }
            Ok(())
        },
        progress,
    )?;
    if let Some(error) = bench.errors.first() {
        anyhow::bail!("{}: {}", error.source, error.message);
    }
    let duration_s = bench.hand.as_ref().map_or(1.0, |h| h.duration_s());
    crate::screenshot::write_replay(
        &frames,
        request.size,
        duration_s,
        &request.gif,
        request.frames_dir.as_deref(),
    )?;
    Ok(frames.len())
}
