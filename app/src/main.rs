//! `tactile-workbench`: the window, or one headless frame with `--screenshot`.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context as _, bail};
use clap::Parser;
use tactile_core::texture::{FeatureParams, Thresholds, UpAxis};
use tactile_workbench::Workbench;
use tactile_workbench::automation::{Automation, StateSummary};
use tactile_workbench::colouring::ColourMode;
use tactile_workbench::settings::Settings;

/// Pseudo-tactile texture extraction on point clouds, with a live 3D preview.
#[derive(Parser, Debug)]
#[command(name = "tactile-workbench", version)]
struct Args {
    /// Files to open: clouds (PCD or PLY; the demo scene when none is given), a robot model
    /// (.urdf, instead of the bundled RH8D) and grasp recordings (.csv, .json).
    files: Vec<PathBuf>,
    /// Open this demo scene with its parameters instead of the default one: lid-cup or hand-cup
    /// (when no cloud is given).
    #[arg(long, value_name = "SCENE")]
    demo: Option<tactile_core::demo::DemoKind>,
    /// Neighbourhood radius in metres.
    #[arg(long)]
    radius: Option<f64>,
    /// KD-tree leaf size (8, 16, 32, 64, 128 or 256).
    #[arg(long)]
    leaf_size: Option<usize>,
    /// Normal threshold, 0..1.
    #[arg(long)]
    normal_threshold: Option<f64>,
    /// Variance threshold, >= 0.
    #[arg(long)]
    variance_threshold: Option<f64>,
    /// Up axis for abs_ny: x, y or z.
    #[arg(long)]
    up: Option<UpAxis>,
    /// Units of the clouds' coordinates: m, cm or mm.
    #[arg(long = "units", value_name = "m|cm|mm")]
    units: Option<tactile_core::io::Units>,
    /// Metres per unit of the clouds' coordinates, e.g. 0.001 (instead of --units; --scale is
    /// the headless frame's pixel scale).
    #[arg(long = "cloud-scale", value_name = "S")]
    cloud_scale: Option<f64>,
    /// Colour mode: paper, original, abs-ny, variance, label or degenerate.
    #[arg(long, value_parser = parse_mode)]
    colour_mode: Option<ColourMode>,
    /// Draw normal glyphs.
    #[arg(long)]
    show_normals: bool,
    /// Shade the view by eye-dome lighting.
    #[arg(long)]
    eye_dome: bool,
    /// Pin this point (index in the cloud) in the inspector, with its neighbourhood sphere.
    #[arg(long, value_name = "INDEX")]
    select_point: Option<u32>,
    /// A grasp recording (CSV or JSON) to replay with the hand.
    #[arg(long, value_name = "R")]
    recording: Option<PathBuf>,
    /// Playback time to show, seconds (headless default: the end of the recording).
    #[arg(long, value_name = "SECONDS")]
    time: Option<f64>,
    /// Frame the hand instead of the whole cloud.
    #[arg(long)]
    fit_hand: bool,
    /// With --fit-hand, look from this direction: yaw about the up axis and pitch above the
    /// horizon, degrees (pitch −89..89).
    #[arg(long, value_name = "YAW,PITCH", value_parser = parse_view, allow_hyphen_values = true)]
    camera: Option<(f32, f32)>,
    /// Pose the hand by hand (no recording) with the wrist at X,Y,Z,QX,QY,QZ,QW in the cloud
    /// frame; the wrist gizmo is shown.
    #[arg(
        long,
        value_name = "X,Y,Z,QX,QY,QZ,QW",
        value_parser = parse_pose,
        allow_hyphen_values = true,
        conflicts_with = "recording"
    )]
    hand_pose: Option<[f64; 7]>,
    /// Mirror the real hand live from its serial bus at this port (a `tactile sim-hand` link
    /// too); place the hand with --hand-pose.
    #[arg(long, value_name = "PORT", conflicts_with = "recording")]
    live: Option<String>,
    /// Draw the hand see-through.
    #[arg(long)]
    see_through: bool,
    /// A tip link of the robot, repeatable: replaces the tips found automatically.
    #[arg(long = "tip", value_name = "LINK")]
    tips: Vec<String>,
    /// Render one frame offscreen (no window, no X server) to this PNG and exit.
    #[arg(long, value_name = "OUT.png")]
    screenshot: Option<PathBuf>,
    /// Render a replay of --recording offscreen to this animated GIF and exit.
    #[arg(long, value_name = "OUT.gif")]
    record: Option<PathBuf>,
    /// Also write the replay's frames as PNGs (frame_0000.png, …) into this folder.
    #[arg(long, value_name = "DIR")]
    frames_dir: Option<PathBuf>,
    /// Draw only the 3D view, without panels (for demo images and replays).
    #[arg(long)]
    view_only: bool,
    /// Frames in a replay.
    #[arg(long, default_value_t = 30)]
    record_frames: usize,
    /// Size of the headless frame in logical pixels, WxH.
    #[arg(long, default_value = "1400x860", value_parser = parse_size)]
    size: [u32; 2],
    /// Pixels per logical pixel of the headless frame.
    #[arg(long, default_value_t = 1.0)]
    scale: f32,
    /// Start from the paper's defaults instead of the settings saved by the last run.
    #[arg(long)]
    fresh: bool,
    /// In the window: once the first result is shown, save a screenshot here and quit (smoke tests).
    #[arg(long, hide = true, value_name = "OUT.png")]
    window_screenshot_and_exit: Option<PathBuf>,
    /// In the window: keep this JSON file current with the widgets on screen and the state, for
    /// scripted driving (see the `automation` module).
    #[arg(long, hide = true, value_name = "FILE.json")]
    automation_file: Option<PathBuf>,
}

fn parse_mode(s: &str) -> Result<ColourMode, String> {
    Ok(match s {
        "paper" => ColourMode::Paper,
        "original" => ColourMode::Original,
        "abs-ny" => ColourMode::AbsNy,
        "variance" => ColourMode::Variance,
        "label" => ColourMode::Label,
        "degenerate" => ColourMode::Degenerate,
        other => return Err(format!("unknown colour mode '{other}'")),
    })
}

fn parse_pose(s: &str) -> Result<[f64; 7], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("pose '{s}' is not seven numbers"))?;
    let Ok(pose) = <[f64; 7]>::try_from(v) else {
        return Err(format!("pose '{s}' needs seven numbers: x,y,z,qx,qy,qz,qw"));
    };
    if pose.iter().any(|x| !x.is_finite()) {
        return Err(format!("pose '{s}' has a non-finite number"));
    }
    let norm = pose[3..].iter().map(|q| q * q).sum::<f64>().sqrt();
    if (norm - 1.0).abs() > 1e-3 {
        return Err(format!(
            "the quaternion of '{s}' has length {norm:.4}, not 1"
        ));
    }
    Ok(pose)
}

fn parse_view(s: &str) -> Result<(f32, f32), String> {
    let parts: Vec<f32> = s
        .split(',')
        .map(|p| p.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("view '{s}' is not two numbers: yaw,pitch in degrees"))?;
    let [yaw, pitch] = parts[..] else {
        return Err(format!(
            "view '{s}' needs two numbers: yaw,pitch in degrees"
        ));
    };
    if !yaw.is_finite() || !(-89.0..=89.0).contains(&pitch) {
        return Err(format!(
            "view '{s}': the yaw must be finite and the pitch within -89..89 degrees"
        ));
    }
    Ok((yaw, pitch))
}

fn parse_size(s: &str) -> Result<[u32; 2], String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("size '{s}' is not WxH"))?;
    let parse = |v: &str| {
        v.trim()
            .parse::<u32>()
            .map_err(|_| format!("size '{s}' is not WxH"))
    };
    let (w, h) = (parse(w)?, parse(h)?);
    if !(64..=8192).contains(&w) || !(64..=8192).contains(&h) {
        return Err(format!("size {w}x{h} is outside 64..8192 on a side"));
    }
    Ok([w, h])
}

impl Args {
    /// Applies command-line parameters over `settings`, validating them.
    fn apply(&self, settings: &mut Settings) -> anyhow::Result<()> {
        if let Some(r) = self.radius {
            settings.radius_m = r;
        }
        if let Some(l) = self.leaf_size {
            settings.leaf_size = l;
        }
        if let Some(t) = self.normal_threshold {
            settings.normal_threshold = t;
        }
        if let Some(v) = self.variance_threshold {
            settings.variance_threshold = v;
        }
        if let Some(up) = self.up {
            settings.up = up;
        }
        if let Some(mode) = self.colour_mode {
            settings.colour_mode = mode;
        }
        if self.show_normals {
            settings.show_normals = true;
        }
        if self.eye_dome {
            settings.eye_dome_lighting = true;
        }
        if self.units.is_some() || self.cloud_scale.is_some() {
            settings.open_scale = tactile_core::io::scale_to_metres(self.units, self.cloud_scale)?;
        }
        FeatureParams {
            ..settings.feature_params()
        }
        .validate()?;
        Thresholds {
            ..settings.thresholds()
        }
        .validate()?;
        Ok(())
    }

    fn open(&self, bench: &mut Workbench) {
        bench.chrome = !self.view_only;
        bench.hand_view_rad = self
            .camera
            .map(|(yaw, pitch)| (yaw.to_radians(), pitch.to_radians()));
        let is_cloud = |p: &PathBuf| {
            !p.extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| ["urdf", "csv", "json"].contains(&e.to_ascii_lowercase().as_str()))
        };
        if !self.files.iter().any(is_cloud) {
            match self.demo {
                Some(kind) => {
                    bench.open_demo_scene(kind);
                    // Parameters given on the command line win over the scene's; they were
                    // checked when the settings were made.
                    let _ = self.apply(&mut bench.settings);
                }
                None => bench.open_demo(),
            }
        }
        if let Some(hand) = bench.hand.as_mut() {
            hand.model.tip_names = self.tips.clone();
        }
        for file in &self.files {
            bench.open_any(file);
        }
        if let Some(r) = &self.recording {
            bench.open_recording(r);
        }
        if let Some(hand) = bench.hand.as_mut() {
            hand.display.translucent |= self.see_through;
            if let Some(p) = self.hand_pose {
                hand.display.visible = true;
                hand.posing.wrist.xyz = [p[0], p[1], p[2]];
                hand.posing.wrist.quat_xyzw = [p[3], p[4], p[5], p[6]];
            }
            if let Some(port) = &self.live {
                hand.apply(tactile_workbench::command::HandCommand::LiveConnect(
                    port.clone(),
                ));
            }
        }
    }

    /// Size of headless frames in physical pixels.
    fn size_px(&self) -> [u32; 2] {
        self.size.map(|v| (v as f32 * self.scale).round() as u32)
    }

    /// Sets the playback time; headless frames show the end of the grasp unless told otherwise.
    fn seek(&self, bench: &mut Workbench, headless: bool) -> anyhow::Result<()> {
        if let Some(hand) = bench
            .hand
            .as_mut()
            .filter(|h| h.playback.recording.is_some())
        {
            let end = hand.duration_s();
            match self.time {
                Some(t) if !(t.is_finite() && (0.0..=end).contains(&t)) => {
                    bail!("--time {t} is outside the recording (0..{end} s)")
                }
                Some(t) => hand.playback.time_s = t,
                None if headless => hand.playback.time_s = end,
                None => {}
            }
            if headless {
                hand.playback.playing = false;
            }
        }
        if self.fit_hand {
            bench.fit_to_hand();
        }
        Ok(())
    }
}

/// A workbench with the command line's settings and files, on a window-less wgpu device.
fn headless_workbench(args: &Args) -> anyhow::Result<(Workbench, eframe::egui_wgpu::RenderState)> {
    let mut settings = Settings::default();
    args.apply(&mut settings)?;
    let state = tactile_workbench::screenshot::headless_render_state()?;
    let adapter = tactile_workbench::screenshot::adapter_description(&state);
    let mut bench = Workbench::new(settings, adapter);
    args.open(&mut bench);
    Ok((bench, state))
}

fn record(args: &Args, out: &std::path::Path) -> anyhow::Result<()> {
    if !(2..=1000).contains(&args.record_frames) {
        bail!(
            "--record-frames must be 2..1000, got {}",
            args.record_frames
        );
    }
    let (mut bench, state) = headless_workbench(args)?;
    let frames = tactile_workbench::screenshot::render_replay(
        &mut bench,
        &state,
        args.size,
        args.scale,
        Duration::from_secs(600),
        args.record_frames,
        |bench| {
            if args.fit_hand {
                bench.fit_to_hand();
            }
            Ok(())
        },
        &|_, _| true,
    )?;
    if let Some(error) = bench.errors.first() {
        bail!("{}: {}", error.source, error.message);
    }
    let duration_s = bench.hand.as_ref().map_or(1.0, |h| h.duration_s());
    tactile_workbench::screenshot::write_replay(
        &frames,
        args.size_px(),
        duration_s,
        out,
        args.frames_dir.as_deref(),
    )
}

fn headless(args: &Args, out: &std::path::Path) -> anyhow::Result<()> {
    let (mut bench, state) = headless_workbench(args)?;
    let rgba = tactile_workbench::screenshot::render_frames(
        &mut bench,
        &state,
        args.size,
        args.scale,
        Duration::from_secs(600),
        |bench| {
            args.seek(bench, true)?;
            match args.select_point {
                Some(i) => bench.select_point(i).map_err(anyhow::Error::msg),
                None => Ok(()),
            }
        },
    )?;
    if let Some(error) = bench.errors.first() {
        bail!("{}: {}", error.source, error.message);
    }
    let size = args.size_px();
    tactile_workbench::screenshot::save_rgba_png(&rgba, size, out).map_err(anyhow::Error::msg)?;
    Ok(())
}

/// The eframe shell around the workbench: storage, window screenshot, nothing else.
struct WindowApp {
    bench: Workbench,
    screenshot_and_exit: Option<PathBuf>,
    screenshot_requested: bool,
    automation: Option<std::sync::Arc<std::sync::Mutex<StateSummary>>>,
}

impl eframe::App for WindowApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.bench.ui(ui);
        if let Some(state) = &self.automation
            && let Ok(mut s) = state.lock()
        {
            *s = StateSummary::of(&self.bench);
        }
        if let Some(path) = &self.screenshot_and_exit {
            let ready = self
                .bench
                .active_document()
                .is_some_and(|d| d.labels.is_some())
                && !self.bench.busy();
            if ready && !self.screenshot_requested {
                self.screenshot_requested = true;
                self.bench.request_screenshot(path.clone());
            }
            let failed = !self.bench.errors.is_empty();
            let saved = self
                .bench
                .notes
                .iter()
                .any(|n| n.starts_with("saved screenshot"));
            if failed || saved {
                ui.ctx().send_viewport_cmd(egui::ViewportCommand::Close);
            }
            ui.ctx().request_repaint_after(Duration::from_millis(50));
        }
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        eframe::set_value(storage, eframe::APP_KEY, &self.bench.settings);
    }
}

fn window(args: Args) -> anyhow::Result<()> {
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("Pseudo-Tactile Workbench")
            .with_inner_size([1400.0, 880.0])
            .with_drag_and_drop(true),
        renderer: eframe::Renderer::Wgpu,
        ..Default::default()
    };
    let result = eframe::run_native(
        "tactile-workbench",
        options,
        Box::new(move |cc| {
            let state = cc
                .wgpu_render_state
                .as_ref()
                .context("the window has no wgpu renderer")?;
            tactile_workbench::viewport::install(state);
            let adapter = tactile_workbench::screenshot::adapter_description(state);
            let mut settings = match (&cc.storage, args.fresh) {
                (Some(storage), false) => {
                    eframe::get_value(*storage, eframe::APP_KEY).unwrap_or_default()
                }
                _ => Settings::default(),
            };
            args.apply(&mut settings)?;
            let mut bench = Workbench::new(settings, adapter);
            args.open(&mut bench);
            args.seek(&mut bench, false)?;
            let screenshot_and_exit = args.window_screenshot_and_exit.clone();
            let automation = args.automation_file.clone().map(|path| {
                let (plugin, state) = Automation::new(path);
                cc.egui_ctx.add_plugin(plugin);
                state
            });
            Ok(Box::new(WindowApp {
                bench,
                screenshot_and_exit,
                screenshot_requested: false,
                automation,
            }))
        }),
    );
    result.map_err(|e| anyhow::anyhow!("{e}"))
}

fn main() -> ExitCode {
    let args = Args::parse();
    if let Err(e) = tactile_core::texture::kernel::selected() {
        eprintln!("tactile-workbench: {e}");
        return ExitCode::from(2);
    }
    let result = match (args.record.clone(), args.screenshot.clone()) {
        (Some(_), Some(_)) => Err(anyhow::anyhow!(
            "give either --screenshot or --record, not both"
        )),
        (Some(out), None) => record(&args, &out),
        (None, Some(out)) => headless(&args, &out),
        (None, None) => window(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("tactile-workbench: {e:#}");
            ExitCode::from(2)
        }
    }
}
