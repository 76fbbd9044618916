//! `tactile`: the headless command line over `tactile_core`.
//!
//! Exit status: 0 on success, 2 on bad usage or bad input, with one line on stderr that names the
//! file and the problem.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use tactile_core::hand::contacts::ContactParams;
use tactile_core::io;

mod dataset_cli;
mod hand_cli;
mod live_cli;
use tactile_core::preprocess::{self, CropBox, OutlierParams, PlaneParams};
use tactile_core::texture::{self, Control, FeatureParams, Thresholds, UpAxis, export};

#[derive(Parser)]
#[command(
    name = "tactile",
    version,
    about = "Pseudo-tactile texture extraction from point clouds (PCD, PLY)"
)]
struct Cli {
    /// Without a command: extract texture from the embedded demo scene and print the summary
    #[command(subcommand)]
    command: Option<Command>,
}

/// How the coordinates of the cloud read are turned into metres.
#[derive(clap::Args, Clone, Copy, Debug, Default)]
pub(crate) struct CloudUnits {
    /// Units of the cloud's coordinates: m, cm or mm [default: m]
    #[arg(long = "units", value_name = "m|cm|mm")]
    units: Option<io::Units>,
    /// Metres per unit of the cloud's coordinates, e.g. 0.001 (instead of --units)
    #[arg(long = "scale", value_name = "S")]
    scale: Option<f64>,
}

impl CloudUnits {
    /// Metres per file unit: these flags', else `fallback`'s (a preset's), else 1.
    fn scale(&self, fallback: Option<f64>) -> Result<f64> {
        if self.units.is_none() && self.scale.is_none() {
            return Ok(fallback.unwrap_or(1.0));
        }
        Ok(io::scale_to_metres(self.units, self.scale)?)
    }
}

/// The texture extraction's radius and thresholds, as every command that extracts takes them.
#[derive(clap::Args, Clone, Copy, Debug, Default)]
pub(crate) struct TextureFlags {
    /// Neighbourhood radius in metres [default: 0.05, the paper's]
    #[arg(long)]
    radius: Option<f64>,
    /// Threshold on |n · up| (0..1) [default: 0.15]
    #[arg(long)]
    normal_threshold: Option<f64>,
    /// Threshold on the grey variance (>= 0) [default: 0.002]
    #[arg(long)]
    variance_threshold: Option<f64>,
}

impl TextureFlags {
    /// The radius given, else `default`.
    fn radius_m(&self, default: f64) -> f64 {
        self.radius.unwrap_or(default)
    }

    /// The thresholds given, each else `defaults`'.
    fn thresholds(&self, defaults: Thresholds) -> Thresholds {
        Thresholds {
            normal: self.normal_threshold.unwrap_or(defaults.normal),
            variance: self.variance_threshold.unwrap_or(defaults.variance),
        }
    }
}

#[derive(Subcommand)]
enum DatasetCommand {
    /// Write a manifest (dataset.toml) for the clouds under DIR: numbered files (cup_1, cup_2)
    /// become views of one object; every object gets the paper's default preset
    Init {
        /// The dataset folder
        dir: PathBuf,
        /// Dataset name (default: the folder's name)
        #[arg(long)]
        name: Option<String>,
    },
}

#[derive(Subcommand)]
enum Command {
    /// Process every object of a dataset with its preset, in parallel, skipping objects whose
    /// outputs are up to date; exits non-zero if any object failed
    Batch {
        /// The dataset folder (with dataset.toml)
        dir: PathBuf,
        /// Objects processed at once (0: one per core)
        #[arg(long, default_value_t = 0)]
        jobs: usize,
        /// Output folder (default: DIR/out)
        #[arg(long)]
        out: Option<PathBuf>,
        /// Redo objects even when their outputs are up to date
        #[arg(long)]
        force: bool,
        /// Print JSON instead of a table
        #[arg(long)]
        json: bool,
    },
    /// Deproject aligned depth and colour images into a coloured world-frame cloud (paper
    /// §3.1.1); several frames (repeat --depth, --color and --extrinsics) merge on a voxel grid
    ImportRgbd {
        /// 16-bit depth PNG (repeat for several frames)
        #[arg(long, required = true)]
        depth: Vec<PathBuf>,
        /// Colour PNG or JPEG aligned to the depth image (one per --depth)
        #[arg(long = "color", alias = "colour", required = true)]
        color: Vec<PathBuf>,
        /// Intrinsics JSON: the RealSense layout (width, height, ppx, ppy, fx, fy, model,
        /// coeffs, depth_scale), the same with cx/cy, nested per stream, or Open3D's
        /// PinholeCameraIntrinsic (width, height, intrinsic_matrix)
        #[arg(long)]
        intrinsics: PathBuf,
        /// Extrinsics JSON ({"R": rows, "T": [..]}, world → camera): none for the paper's
        /// R = diag(1, -1, -1), T = 0; one for every frame; or one per frame
        #[arg(long)]
        extrinsics: Vec<PathBuf>,
        /// Voxel size for merging, metres (default 0.001 with several frames, none with one)
        #[arg(long)]
        voxel: Option<f64>,
        /// Output cloud (.ply or .pcd)
        #[arg(long)]
        out: PathBuf,
    },
    /// Dataset manifests
    Dataset {
        #[command(subcommand)]
        command: DatasetCommand,
    },
    /// Describe a cloud: format, points, fields, bounds, colour
    Info {
        /// PCD or PLY file
        file: PathBuf,
        #[command(flatten)]
        units: CloudUnits,
        /// Print one JSON object
        #[arg(long)]
        json: bool,
    },
    /// Compute normals and grey variance, and label texture points (paper §3.2)
    #[command(allow_negative_numbers = true)]
    Extract {
        /// PCD or PLY file
        file: PathBuf,
        #[command(flatten)]
        units: CloudUnits,
        /// Parameters and units from a preset file (TOML, as the app's File ▸ Export parameters
        /// writes it); the other options override its values
        #[arg(long, value_name = "PRESET.toml")]
        preset: Option<PathBuf>,
        #[command(flatten)]
        texture: TextureFlags,
        /// KD-tree leaf size (8, 16, 32, 64, 128 or 256) [default: 32]
        #[arg(long)]
        leaf_size: Option<usize>,
        /// Vertical axis: x, y or z [default: y]
        #[arg(long)]
        up: Option<UpAxis>,
        /// Write the labelled cloud as binary PLY (.ply) or PCD (.pcd); with a preset's crop
        /// box, the points inside it
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print one JSON object
        #[arg(long)]
        json: bool,
        /// Run the extraction (tree and features) N times in this process and report the
        /// fastest run's seconds, and the mean and median of all: for benchmarks, measured
        /// warm like a peer timed in one process
        #[arg(long, value_name = "N", default_value_t = 1)]
        repeat: usize,
    },
    /// Preprocess (paper §3.1.2): translate, pass-through crop, plane and outlier removal
    Crop {
        /// PCD or PLY file
        file: PathBuf,
        #[command(flatten)]
        units: CloudUnits,
        /// Move the minimum corner to the origin (done first)
        #[arg(long)]
        translate_to_origin: bool,
        /// Minimum corner X,Y,Z (inclusive; "-inf" leaves an axis open)
        #[arg(long, value_parser = parse_triple, allow_hyphen_values = true)]
        min: Option<[f32; 3]>,
        /// Maximum corner X,Y,Z (inclusive; "inf" leaves an axis open)
        #[arg(long, value_parser = parse_triple, allow_hyphen_values = true)]
        max: Option<[f32; 3]>,
        /// Remove the N most dominant planes (table, wall) by RANSAC
        #[arg(long, value_name = "N")]
        remove_planes: Option<usize>,
        /// Inlier distance of plane removal, metres (RealSense depth noise grows with range)
        #[arg(long, value_name = "M", default_value_t = PlaneParams::default().distance_m)]
        plane_distance: f64,
        /// Statistical outlier removal: K neighbours, STD ratio
        #[arg(long, value_name = "K,STD", value_parser = parse_outliers)]
        remove_outliers: Option<OutlierParams>,
        /// Keep only the largest Euclidean cluster, points closer than TOL metres joined (done last)
        #[arg(long, value_name = "TOL")]
        keep_largest_cluster: Option<f64>,
        /// Output file (.pcd or .ply)
        #[arg(long)]
        out: PathBuf,
    },
    /// Write the embedded demo scene (a lidded cup on a table)
    Demo {
        /// The scene: lid-cup (the paper's units and parameters) or hand-cup (a hand-sized cup in
        /// metres, with its own parameters)
        #[arg(long, default_value = "lid-cup")]
        scene: tactile_core::demo::DemoKind,
        /// Output file (.pcd or .ply)
        #[arg(long)]
        out: PathBuf,
    },
    /// Localization error of recordings with measured fingertips, pooled by finger count (the
    /// paper's Table 5)
    Localization {
        /// Grasp recordings (CSV or JSON); those without measured fingertips are listed and skipped
        #[arg(long = "recording", required = true, num_args = 1..)]
        recordings: Vec<PathBuf>,
        /// The hand model; by default the bundled RH8D for each recording's hand
        #[arg(long)]
        urdf: Option<PathBuf>,
        /// Print JSON instead of a table
        #[arg(long)]
        json: bool,
    },
    /// Fingertip contacts of a grasp recording against a cloud, with the pseudo-tactile readout
    Contacts {
        /// The object's cloud (PCD or PLY), in the frame T_cloud_wrist refers to
        #[arg(long)]
        cloud: PathBuf,
        #[command(flatten)]
        units: CloudUnits,
        /// The grasp recording (CSV or JSON)
        #[arg(long)]
        recording: PathBuf,
        /// The hand model; by default the bundled RH8D for the recording's hand
        #[arg(long)]
        urdf: Option<PathBuf>,
        /// Contact tolerance, metres [default: 0.001]
        #[arg(long)]
        tolerance: Option<f64>,
        /// Radius of the contact patch, metres [default: 0.005]
        #[arg(long)]
        patch_radius: Option<f64>,
        #[command(flatten)]
        texture: TextureFlags,
        /// Clamp out-of-range actuator or joint values (with a warning) instead of refusing the recording
        #[arg(long)]
        clamp: bool,
        /// Write each contact's tactile image here (PNG and JSON)
        #[arg(long)]
        tactile_dir: Option<PathBuf>,
        /// A tip link, repeatable; replaces the tips found automatically
        #[arg(long = "tip", value_name = "LINK")]
        tips: Vec<String>,
        /// Complete the side of an upright object the camera did not see with the cylinder
        /// fitted to it (as `grasp --auto` does), so that a pad inside it counts in
        /// max_penetration_m
        #[arg(long)]
        upright: bool,
        /// Print JSON (the only output format)
        #[arg(long)]
        json: bool,
    },
    /// Auto-grasp: close the chosen fingers from a hand pose until each touches the cloud
    Grasp {
        /// The object's cloud
        #[arg(long)]
        cloud: PathBuf,
        #[command(flatten)]
        units: CloudUnits,
        /// right or left
        #[arg(long, default_value = "right")]
        hand: String,
        /// The hand model; by default the bundled RH8D for --hand
        #[arg(long)]
        urdf: Option<PathBuf>,
        /// T_cloud_wrist: x,y,z,qx,qy,qz,qw
        #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
        wrist: Vec<f64>,
        /// Choose the wrist pose: approach the upright object from the side, palm towards it
        /// (an RH8D; instead of --wrist)
        #[arg(long, conflicts_with = "wrist")]
        auto: bool,
        /// With --auto: the grasp's height and place, X,Y,Z in the cloud frame (default: the
        /// middle of what stands on the table)
        #[arg(
            long,
            value_name = "X,Y,Z",
            value_delimiter = ',',
            allow_negative_numbers = true,
            requires = "auto"
        )]
        target: Option<Vec<f64>>,
        /// With --auto: the hand approaches from this far out along its palm's normal before it
        /// closes, metres (0: it starts at the grasp pose)
        #[arg(long, default_value_t = 0.12, requires = "auto")]
        approach_m: f64,
        /// RH8D fingers to close, e.g. thumb,index,middle
        #[arg(long, value_delimiter = ',', default_value = "thumb,index")]
        fingers: Vec<String>,
        /// A tip link to close, repeatable, for a robot that is not an RH8D (default: its tips
        /// found automatically)
        #[arg(long = "tip", value_name = "LINK")]
        tips: Vec<String>,
        /// Starting values: an RH8D's eight actuators in radians (bus 31..38; default all at their
        /// lower limit except the wrist at 0), or another robot's independent joints in `fk`'s
        /// order (default 0, within the limits)
        #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
        start: Option<Vec<f64>>,
        /// Contact tolerance, metres [default: 0.001]
        #[arg(long)]
        tolerance: Option<f64>,
        /// Samples in the written recording
        #[arg(long, default_value_t = 50)]
        samples: usize,
        /// Duration of the written recording, seconds
        #[arg(long, default_value_t = 2.0)]
        duration: f64,
        /// Output recording (.csv or .json)
        #[arg(long)]
        out: PathBuf,
    },
    /// Read the real hand live over its serial bus: print its actuator values (and, with a
    /// cloud, its contacts) and record them losslessly in ticks
    Live {
        /// Serial port of the hand's bus (e.g. /dev/ttyUSB0, COM3, or a sim-hand link)
        #[arg(long)]
        port: String,
        /// Baud rate
        #[arg(long, default_value_t = 1_000_000)]
        baud: u32,
        /// Dynamixel protocol version: 1 or 2
        #[arg(long, default_value_t = 1)]
        protocol: u8,
        /// Bus IDs of the eight actuators, in actuator order
        #[arg(long, value_delimiter = ',', default_value = "31,32,33,34,35,36,37,38")]
        ids: Vec<u8>,
        /// Samples a second to read
        #[arg(long, default_value_t = 100.0)]
        rate: f64,
        /// Stop after this many seconds (default: on Ctrl+C)
        #[arg(long)]
        seconds: Option<f64>,
        /// Write a recording in ticks here (crash-safe: OUT.part until stopped)
        #[arg(long, value_name = "OUT.csv")]
        record: Option<PathBuf>,
        /// A cloud to report the fingertips' contacts against
        #[arg(long)]
        cloud: Option<PathBuf>,
        #[command(flatten)]
        units: CloudUnits,
        /// T_cloud_wrist: x,y,z,qx,qy,qz,qw
        #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
        wrist: Vec<f64>,
        /// right or left
        #[arg(long, default_value = "right")]
        hand: String,
        /// The hand model; by default the bundled RH8D for --hand
        #[arg(long)]
        urdf: Option<PathBuf>,
    },
    /// A simulated RH8D on a pseudo-terminal, answering protocol 1.0 like the hand, for trying
    /// `live` and the app's live mode without hardware
    SimHand {
        /// Where to link the pseudo-terminal (pass it to --port)
        #[arg(long)]
        link: PathBuf,
        /// Dynamixel protocol version it speaks: 1 (the RH8D's) or 2
        #[arg(long, default_value_t = 1)]
        protocol: u8,
        /// Play this recording (default: a built-in grasp, over and over)
        #[arg(long)]
        recording: Option<PathBuf>,
        /// Play the recording once and hold its last pose
        #[arg(long)]
        once: bool,
        /// Stop after this many seconds (default: on Ctrl+C)
        #[arg(long)]
        seconds: Option<f64>,
        /// Fault: stop answering at this time, seconds
        #[arg(long)]
        silent_from: Option<f64>,
        /// Fault: stay silent this long (default: for good)
        #[arg(long, requires = "silent_from")]
        silent_for: Option<f64>,
        /// Fault: send every N-th status packet with a wrong checksum
        #[arg(long, value_name = "N")]
        corrupt_every: Option<u64>,
        /// Fault: this ID does not answer
        #[arg(long, value_name = "ID")]
        missing_id: Option<u8>,
        /// Fault: ignore SYNC READ and BULK READ
        #[arg(long)]
        no_sync_read: bool,
    },
    /// Forward kinematics of a URDF: every link's pose and the fingertips, in the base frame
    Fk {
        /// The robot model
        #[arg(long)]
        urdf: PathBuf,
        /// An independent joint's value (radians or metres), repeatable: NAME=VALUE
        #[arg(long = "joint", value_name = "NAME=VALUE", value_parser = parse_joint)]
        joints: Vec<(String, f64)>,
        /// The RH8D's eight actuator values, bus IDs 31..38 in order
        #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
        actuators: Option<Vec<f64>>,
        /// Units of --actuators: rad, deg or ticks
        #[arg(long, default_value = "rad")]
        units: tactile_core::hand::ActuatorUnits,
        /// A tip link, repeatable; replaces the tips found automatically
        #[arg(long = "tip", value_name = "LINK")]
        tips: Vec<String>,
        /// Print JSON (the only output format)
        #[arg(long)]
        json: bool,
    },
}

fn parse_joint(s: &str) -> Result<(String, f64), String> {
    let (name, value) = s
        .split_once('=')
        .ok_or_else(|| format!("expected NAME=VALUE, got '{s}'"))?;
    let v: f64 = value
        .trim()
        .parse()
        .map_err(|_| format!("'{value}' is not a number"))?;
    Ok((name.trim().to_owned(), v))
}

fn parse_triple(s: &str) -> Result<[f32; 3], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!("expected X,Y,Z, got '{s}'"));
    }
    let mut out = [0.0f32; 3];
    for (o, p) in out.iter_mut().zip(&parts) {
        let v: f32 = p.parse().map_err(|_| format!("'{p}' is not a number"))?;
        if v.is_nan() {
            return Err("NaN is not a bound".into());
        }
        *o = v;
    }
    Ok(out)
}

fn parse_outliers(s: &str) -> Result<OutlierParams, String> {
    let (k, std) = s
        .split_once(',')
        .ok_or_else(|| format!("expected K,STD, got '{s}'"))?;
    let k: usize = k
        .trim()
        .parse()
        .map_err(|_| format!("'{k}' is not a whole number"))?;
    let std_ratio: f64 = std
        .trim()
        .parse()
        .map_err(|_| format!("'{std}' is not a number"))?;
    Ok(OutlierParams { k, std_ratio })
}

/// Prints, once per file, every mesh of `model` that is missing or cannot be read.
pub(crate) fn report_meshes(model: &tactile_core::hand::RobotModel, urdf: &Path) {
    if let Some(warning) = model.mesh_warning() {
        eprintln!("tactile: {}: {warning}", urdf.display());
    }
    let library = tactile_core::hand::MeshLibrary::load(model);
    if let Some(warning) = library.warning() {
        eprintln!("tactile: {}: {warning}", urdf.display());
    }
}

fn fk(
    urdf: &Path,
    joints: &[(String, f64)],
    actuators: Option<&[f64]>,
    units: tactile_core::hand::ActuatorUnits,
    tip_names: &[String],
) -> Result<()> {
    use tactile_core::hand::{ActuatorMap, JointValues, RobotModel, SearchPath};
    let model = RobotModel::load(urdf, &SearchPath::default())?;
    report_meshes(&model, urdf);
    let bad = |problem| tactile_core::Error::Hand {
        source_name: urdf.display().to_string(),
        problem,
    };
    let mut values = match actuators {
        Some(a) => {
            let map = ActuatorMap::for_model(&model).map_err(bad)?;
            map.joint_values(&model, a, units).map_err(bad)?
        }
        None => JointValues::zero(),
    };
    for (name, value) in joints {
        values.set(&model, name, *value).map_err(bad)?;
    }
    let tips = tactile_core::hand::tips(&model, tip_names).map_err(bad)?;
    let poses = tactile_core::hand::forward(&model, &values);
    let mut links = serde_json::Map::new();
    for (link, pose) in model.links.iter().zip(&poses) {
        links.insert(
            link.name.clone(),
            serde_json::json!({ "xyz": pose.translation, "quat_xyzw": pose.quat_xyzw() }),
        );
    }
    let tip_list: Vec<serde_json::Value> = tips
        .iter()
        .map(|t| {
            serde_json::json!({
                "link": model.links[t.link].name,
                "finger": t.finger.map(|f| f.name()),
                "xyz": poses[t.link].translation,
            })
        })
        .collect();
    let fingertips: serde_json::Map<String, serde_json::Value> = tips
        .iter()
        .filter_map(|t| {
            let f = t.finger?;
            Some((
                f.name().to_owned(),
                serde_json::json!(poses[t.link].translation),
            ))
        })
        .collect();
    let independent: Vec<&str> = model
        .independent_joints()
        .into_iter()
        .map(|k| model.joints[k].name.as_str())
        .collect();
    print_json(&serde_json::json!({
        "robot": model.name,
        "base_link": model.links[model.root].name,
        "independent_joints": independent,
        "links": links,
        "tips": tip_list,
        "fingertips": fingertips,
    }))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // Causes already spelled out by the error above them are not repeated.
            let mut message = String::new();
            for cause in e.chain().map(ToString::to_string) {
                if !message.contains(&cause) {
                    if !message.is_empty() {
                        message.push_str(": ");
                    }
                    message.push_str(&cause);
                }
            }
            eprintln!("tactile: {message}");
            ExitCode::from(2)
        }
    }
}

/// Reads a cloud, its coordinates multiplied by `scale` into metres, and warns when they
/// still look like millimetres.
pub(crate) fn load(path: &Path, scale: f64) -> Result<(tactile_core::PointCloud, f64)> {
    let t = Instant::now();
    let cloud = io::load_scaled(path, scale)?;
    if let Some(warning) = cloud.units_warning() {
        eprintln!("tactile: warning: {warning}");
    }
    Ok((cloud, t.elapsed().as_secs_f64()))
}

fn print_json(value: &impl serde::Serialize) -> Result<()> {
    println!(
        "{}",
        serde_json::to_string_pretty(value).context("encoding JSON")?
    );
    Ok(())
}

/// No command: the demo scene with the paper's defaults, so a fresh checkout shows something.
fn run_demo_summary() -> Result<()> {
    let t = Instant::now();
    let cloud = tactile_core::demo::demo_cloud();
    let load_s = t.elapsed().as_secs_f64();
    let features =
        texture::compute_features(&cloud, &FeatureParams::default(), Control::default())?;
    let t = Instant::now();
    let labels = texture::classify(&features, &Thresholds::default())?;
    let summary = export::Summary::new(
        &cloud,
        &features,
        &labels,
        load_s,
        t.elapsed().as_secs_f64(),
    );
    println!(
        "demo scene (a lidded cup on a table): {} points, {} texture points ({:.1} %) on the lid's ridge band, {} degenerate",
        summary.points,
        summary.texture_points,
        100.0 * summary.texture_fraction,
        summary.degenerate_points
    );
    println!(
        "parameters: radius 0.05 m, leaf size 32, |n_y| >= 0.15, variance >= 0.002 (the paper's)"
    );
    println!(
        "try: tactile demo --out demo.ply && tactile extract demo.ply --out labelled.ply; tactile --help"
    );
    Ok(())
}

fn run(cli: Cli) -> Result<()> {
    // A kernel forced by TACTILE_KERNEL that is unknown or beyond this CPU is refused up front.
    tactile_core::texture::kernel::selected()?;
    let Some(command) = cli.command else {
        return run_demo_summary();
    };
    match command {
        Command::Info { file, units, json } => {
            let (cloud, _) = load(&file, units.scale(None)?)?;
            let info = cloud.info();
            if json {
                return print_json(&info);
            }
            println!("file:      {}", info.file);
            println!("format:    {}", info.format);
            println!("points:    {}", info.points);
            println!("fields:    {}", info.fields.join(" "));
            if !info.skipped_fields.is_empty() {
                println!("skipped:   {}", info.skipped_fields.join(", "));
            }
            match info.bounds {
                Some(b) => println!(
                    "bounds:    min {:?} max {:?} (size {:?})",
                    b.min,
                    b.max,
                    b.size()
                ),
                None => println!("bounds:    (empty cloud)"),
            }
            println!("non-finite dropped: {}", info.nonfinite_dropped);
            println!("grey:      {:?}", info.grey_source);
            if let Some(v) = info.viewpoint {
                println!("viewpoint: {v:?}");
            }
            if let Some((w, h)) = info.organized {
                println!("organized: {w} × {h}");
            }
            Ok(())
        }
        Command::Extract {
            file,
            units,
            preset,
            texture,
            leaf_size,
            up,
            out,
            json,
            repeat,
        } => {
            if repeat == 0 {
                bail!("--repeat must be at least 1 (got 0)");
            }
            let preset = match &preset {
                Some(path) => tactile_core::dataset::Preset::load(path)?,
                None => tactile_core::dataset::Preset::default(),
            };
            let defaults = preset.feature_params();
            let params = FeatureParams {
                radius_m: texture.radius_m(defaults.radius_m),
                leaf_size: leaf_size.unwrap_or(defaults.leaf_size),
                up: up.unwrap_or(defaults.up),
            };
            let thresholds = texture.thresholds(preset.thresholds());
            params.validate()?;
            thresholds.validate()?;
            if let Some(out) = &out
                && io::CloudFormat::from_extension(out).is_none()
            {
                bail!(
                    "{}: the labelled output is PLY or PCD; use a .ply or .pcd name",
                    out.display()
                );
            }
            let (cloud, load_s) = load(&file, units.scale(preset.scale_to_metres()?)?)?;
            let cloud = match preset.crop_box() {
                Some(crop) => {
                    let keep: Vec<bool> = cloud
                        .positions()
                        .iter()
                        .map(|p| crop.contains(*p))
                        .collect();
                    let inside = cloud.select(&keep);
                    if inside.is_empty() {
                        bail!(
                            "{}: no point lies inside the preset's crop box",
                            file.display()
                        );
                    }
                    inside
                }
                None => cloud,
            };
            let mut features = texture::compute_features(&cloud, &params, Control::default())?;
            let mut extraction_s = Vec::with_capacity(repeat);
            extraction_s.push(features.tree_s + features.features_s);
            for _ in 1..repeat {
                // The same input gives the same features; only the timings differ.
                let again = texture::compute_features(&cloud, &params, Control::default())?;
                let again_s = again.tree_s + again.features_s;
                extraction_s.push(again_s);
                if again_s < features.tree_s + features.features_s {
                    features = again;
                }
            }
            let t = Instant::now();
            let labels = texture::classify(&features, &thresholds)?;
            let classify_s = t.elapsed().as_secs_f64();
            if let Some(out) = &out {
                let bytes = export::labelled_bytes(out, &cloud, &features, &labels)?;
                io::atomic::write(out, &bytes)?;
            }
            let mut summary = export::Summary::new(&cloud, &features, &labels, load_s, classify_s);
            summary.set_runs(&extraction_s);
            if json {
                return print_json(&summary);
            }
            println!(
                "{}: {} points, {} texture points ({:.1} %), {} degenerate, {} non-finite dropped",
                summary.file,
                summary.points,
                summary.texture_points,
                100.0 * summary.texture_fraction,
                summary.degenerate_points,
                summary.nonfinite_dropped
            );
            println!(
                "radius {} m, leaf size {}, up {}, thresholds |n_{}| >= {}, variance >= {}; mean {:.1} neighbours",
                summary.radius_m,
                summary.leaf_size,
                summary.up,
                summary.up,
                summary.normal_threshold,
                summary.variance_threshold,
                summary.mean_neighbors
            );
            let s = summary.seconds;
            let fastest = if repeat > 1 {
                format!(
                    " (the fastest of {repeat} runs; tree and features mean {:.3}, median {:.3})",
                    summary.extraction_mean_s, summary.extraction_median_s
                )
            } else {
                String::new()
            };
            println!(
                "seconds: load {:.3}, tree {:.3}, features {:.3}{fastest}, classify {:.4}",
                s.load, s.tree, s.features, s.classify
            );
            if let Some(out) = out {
                println!("wrote {}", out.display());
            }
            Ok(())
        }
        Command::Crop {
            file,
            units,
            translate_to_origin,
            min,
            max,
            remove_planes,
            plane_distance,
            remove_outliers,
            keep_largest_cluster,
            out,
        } => {
            if io::CloudFormat::from_extension(&out).is_none() {
                bail!("{}: output must end in .pcd or .ply", out.display());
            }
            let (mut cloud, _) = load(&file, units.scale(None)?)?;
            let mut reports = Vec::new();
            if translate_to_origin {
                let (c, r, _) = preprocess::translate_to_origin(&cloud);
                cloud = c;
                reports.push(r);
            }
            if min.is_some() || max.is_some() {
                let bounds = CropBox {
                    min: min.unwrap_or([f32::NEG_INFINITY; 3]),
                    max: max.unwrap_or([f32::INFINITY; 3]),
                };
                let (c, r) = preprocess::crop(&cloud, &bounds)?;
                cloud = c;
                reports.push(r);
            }
            if let Some(n) = remove_planes {
                let params = PlaneParams {
                    max_planes: n,
                    distance_m: plane_distance,
                    ..PlaneParams::default()
                };
                let (c, r, _) = preprocess::remove_planes(&cloud, &params)?;
                cloud = c;
                reports.push(r);
            }
            if let Some(params) = remove_outliers {
                let (c, r) = preprocess::remove_statistical_outliers(&cloud, &params)?;
                cloud = c;
                reports.push(r);
            }
            if let Some(tol) = keep_largest_cluster {
                let (c, r) = preprocess::keep_largest_cluster(&cloud, tol)?;
                cloud = c;
                reports.push(r);
            }
            io::save(&cloud, &out)?;
            for r in &reports {
                let detail = if r.detail.is_empty() {
                    String::new()
                } else {
                    format!(" ({})", r.detail)
                };
                println!("{}: removed {} of {}{detail}", r.step, r.removed, r.before);
            }
            println!("wrote {} points to {}", cloud.len(), out.display());
            Ok(())
        }
        Command::Fk {
            urdf,
            joints,
            actuators,
            units,
            tips,
            json: _,
        } => fk(&urdf, &joints, actuators.as_deref(), units, &tips),
        Command::Contacts {
            cloud,
            units,
            recording,
            urdf,
            tolerance,
            patch_radius,
            texture,
            clamp,
            tactile_dir,
            tips,
            upright,
            json: _,
        } => hand_cli::contacts(hand_cli::ContactsArgs {
            cloud: &cloud,
            scale: units.scale(None)?,
            recording: &recording,
            urdf: urdf.as_deref(),
            tolerance: tolerance.unwrap_or(ContactParams::default().tolerance_m),
            patch_radius: patch_radius.unwrap_or(ContactParams::default().patch_radius_m),
            radius: texture.radius_m(FeatureParams::default().radius_m),
            thresholds: texture.thresholds(Thresholds::default()),
            clamp,
            tactile_dir: tactile_dir.as_deref(),
            tips: &tips,
            upright,
        }),
        Command::Batch {
            dir,
            jobs,
            out,
            force,
            json,
        } => dataset_cli::batch(&dir, jobs, out.as_deref(), force, json),
        Command::ImportRgbd {
            depth,
            color,
            intrinsics,
            extrinsics,
            voxel,
            out,
        } => {
            use tactile_core::io::rgbd;
            let frames = rgbd::frames(&depth, &color, &extrinsics)?;
            let k = rgbd::Intrinsics::load(&intrinsics)?;
            let cloud = rgbd::import(&frames, &k, voxel)?;
            io::save(&cloud, &out)?;
            println!(
                "wrote {} points from {} frame(s) to {}",
                cloud.len(),
                frames.len(),
                out.display()
            );
            Ok(())
        }
        Command::Dataset {
            command: DatasetCommand::Init { dir, name },
        } => dataset_cli::dataset_init(&dir, name.as_deref()),
        Command::Localization {
            recordings,
            urdf,
            json,
        } => hand_cli::localization(&recordings, urdf.as_deref(), json),
        Command::Grasp {
            cloud,
            units,
            hand,
            urdf,
            wrist,
            auto,
            target,
            approach_m,
            fingers,
            tips,
            start,
            tolerance,
            samples,
            duration,
            out,
        } => hand_cli::grasp(hand_cli::GraspArgs {
            cloud: &cloud,
            scale: units.scale(None)?,
            hand: &hand,
            urdf: urdf.as_deref(),
            wrist: &wrist,
            auto,
            target: target.as_deref(),
            approach_m,
            fingers: &fingers,
            tips: &tips,
            start: start.as_deref(),
            tolerance: tolerance.unwrap_or(ContactParams::default().tolerance_m),
            samples,
            duration,
            out: &out,
        }),
        Command::Live {
            port,
            baud,
            protocol,
            ids,
            rate,
            seconds,
            record,
            cloud,
            units,
            wrist,
            hand,
            urdf,
        } => live_cli::live(live_cli::LiveArgs {
            port: &port,
            baud,
            protocol,
            ids: &ids,
            rate_hz: rate,
            seconds,
            record: record.as_deref(),
            cloud: cloud.as_deref(),
            scale: units.scale(None)?,
            wrist: &wrist,
            hand: &hand,
            urdf: urdf.as_deref(),
        }),
        Command::SimHand {
            link,
            protocol,
            recording,
            once,
            seconds,
            silent_from,
            silent_for,
            corrupt_every,
            missing_id,
            no_sync_read,
        } => live_cli::sim_hand(live_cli::SimArgs {
            link: &link,
            protocol,
            recording: recording.as_deref(),
            once,
            seconds,
            silent_from,
            silent_for,
            corrupt_every,
            missing_id,
            no_sync_read,
        }),
        Command::Demo { scene, out } => {
            let cloud = scene.cloud();
            io::save(&cloud, &out)?;
            let (params, thresholds) = scene.preset();
            println!(
                "wrote the {} scene ({} points) to {}; its parameters: --radius {} --normal-threshold {} --variance-threshold {}",
                scene.name(),
                cloud.len(),
                out.display(),
                params.radius_m,
                thresholds.normal,
                thresholds.variance
            );
            Ok(())
        }
    }
}
