//! The live subcommands of `tactile`: reading the real hand, and a simulated one.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use tactile_core::hand::contacts::{self, ContactParams, Object};
use tactile_core::hand::recording::{FORMAT_VERSION, HandSide, Metadata, Recording};
use tactile_core::hand::{ActuatorMap, ActuatorUnits, RobotModel};
use tactile_core::live::{
    BusConfig, BusReader, Faults, LinkEvent, LinkState, Motion, Protocol, ReadMode, SimConfig,
    SimHand, TicksRecorder,
};
use tactile_core::texture::Neighbourhoods;

/// Lines of actuator values printed per second at most (the recording keeps every sample).
const PRINT_HZ: f64 = 10.0;

/// Stops on Ctrl+C (SIGINT) or SIGTERM: the flag is raised, the loop finishes cleanly.
fn stop_on_signals() -> Result<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, stop.clone())
            .context("cannot install the Ctrl+C handler")?;
    }
    Ok(stop)
}

fn hand_side(hand: &str) -> Result<HandSide> {
    match hand {
        "right" => Ok(HandSide::Right),
        "left" => Ok(HandSide::Left),
        other => bail!("--hand must be right or left, got '{other}'"),
    }
}

/// Arguments of `tactile live`.
pub struct LiveArgs<'a> {
    pub port: &'a str,
    pub baud: u32,
    pub protocol: u8,
    pub ids: &'a [u8],
    pub rate_hz: f64,
    pub seconds: Option<f64>,
    pub record: Option<&'a Path>,
    pub cloud: Option<&'a Path>,
    /// Metres per unit of the cloud's coordinates.
    pub scale: f64,
    pub wrist: &'a [f64],
    pub hand: &'a str,
    pub urdf: Option<&'a Path>,
}

/// Contacts of the hand's pads with a cloud at one pose.
struct Scene<'a> {
    model: RobotModel,
    cloud: &'a tactile_core::PointCloud,
    search: Neighbourhoods<'a>,
    pads: Vec<contacts::Pad>,
    metadata: Metadata,
}

impl Scene<'_> {
    /// Each pad's gap at `ticks`, or why the pose cannot be placed.
    fn gaps(&self, ticks: &[u32; 8]) -> Result<Vec<(String, f64)>, String> {
        let recording = Recording::one_pose(self.metadata.clone(), ticks.map(f64::from));
        let object = Object::geometric(self.cloud, &self.search);
        let found = contacts::search_contacts(
            &self.model,
            &recording,
            &object,
            &ContactParams::default(),
            &self.pads,
        )
        .map_err(|e| e.to_string())?;
        let mut gaps: Vec<(String, f64)> = found
            .contacts
            .iter()
            .map(|c| (c.tip.clone(), c.distance_m))
            .chain(
                found
                    .misses
                    .iter()
                    .map(|m| (m.tip.clone(), m.closest_gap_m)),
            )
            .collect();
        gaps.sort_by(|a, b| a.1.total_cmp(&b.1));
        Ok(gaps)
    }
}

pub fn live(a: LiveArgs<'_>) -> Result<()> {
    let protocol = Protocol::from_number(a.protocol)
        .with_context(|| format!("--protocol must be 1 or 2, got {}", a.protocol))?;
    let ids: [u8; 8] = a
        .ids
        .try_into()
        .map_err(|_| anyhow::anyhow!("--ids needs 8 bus IDs, got {}", a.ids.len()))?;
    if !(a.rate_hz.is_finite() && (1.0..=1000.0).contains(&a.rate_hz)) {
        bail!(
            "--rate must be between 1 and 1000 samples a second, got {}",
            a.rate_hz
        );
    }
    if let Some(s) = a.seconds
        && !(s.is_finite() && s > 0.0)
    {
        bail!("--seconds must be a positive number, got {s}");
    }
    let hand = hand_side(a.hand)?;
    let wrist = crate::hand_cli::parse_wrist(a.wrist)?;
    let (model, _) = crate::hand_cli::load_model(a.urdf, hand)?;
    let map = ActuatorMap::for_model(&model).context("live mode reads an RH8D's actuators")?;
    let metadata = Metadata {
        version: FORMAT_VERSION,
        units: ActuatorUnits::Ticks,
        hand,
        cloud: a
            .cloud
            .and_then(|c| c.file_name())
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "live".to_owned()),
        fingers: 5,
        t_cloud_wrist: wrist,
        joints: Vec::new(),
    };
    let cloud = match a.cloud {
        Some(path) => Some(crate::load(path, a.scale)?.0),
        None => None,
    };
    let scene = match &cloud {
        Some(cloud) => Some(Scene {
            model: model.clone(),
            pads: contacts::pads(&model),
            cloud,
            search: Neighbourhoods::build(cloud.positions(), 32)?,
            metadata: metadata.clone(),
        }),
        None => None,
    };
    let mut recorder = match a.record {
        Some(out) => {
            let r = TicksRecorder::create(out, metadata.clone())?;
            eprintln!(
                "recording to {} (renamed to {} when stopped)",
                r.partial().display(),
                out.display()
            );
            Some(r)
        }
        None => None,
    };
    let stop = stop_on_signals()?;
    let config = BusConfig {
        port: a.port.to_owned(),
        baud: a.baud,
        protocol,
        ids,
        board_id: if ids == BusConfig::rh8d("").ids {
            Some(30)
        } else {
            None
        },
        position: protocol.present_position(),
        rate_hz: a.rate_hz,
        timeout: Duration::from_millis(20),
    };
    eprintln!(
        "reading {} at {} baud, protocol {}, IDs {:?}; Ctrl+C stops",
        a.port, a.baud, a.protocol, ids
    );
    let reader = BusReader::start(config, None);
    let started = Instant::now();
    let mut last_print: Option<Instant> = None;
    let mut last_state: Option<LinkState> = None;
    let mut errors_said = 0u64;
    let mut last_errors_line: Option<Instant> = None;
    let mut first_sample: Option<Instant> = None;
    let mut samples = 0usize;
    while !stop.load(Ordering::Relaxed) {
        if let Some(s) = a.seconds
            && started.elapsed().as_secs_f64() >= s
        {
            break;
        }
        let Some(event) = reader.next_event(Duration::from_millis(50)) else {
            continue;
        };
        match event {
            LinkEvent::Status(status) => {
                if last_state.as_ref() != Some(&status.state) {
                    match &status.state {
                        LinkState::Connecting | LinkState::Stopped => {}
                        LinkState::Connected(mode) => eprintln!(
                            "connected: {}",
                            match mode {
                                ReadMode::Sync => "sync read of the eight actuators",
                                ReadMode::OneByOne =>
                                    "reading the actuators one by one (no sync read)",
                            }
                        ),
                        LinkState::Lost => eprintln!(
                            "link lost ({}); connecting again",
                            status.last_error.as_deref().unwrap_or("no answer")
                        ),
                    }
                    last_state = Some(status.state.clone());
                }
                // Failed reads while connected, said at most every two seconds.
                if matches!(status.state, LinkState::Connected(_))
                    && status.errors > errors_said
                    && last_errors_line.is_none_or(|t| t.elapsed() >= Duration::from_secs(2))
                {
                    eprintln!(
                        "{} failed reads so far (last: {})",
                        status.errors,
                        status.last_error.as_deref().unwrap_or("?")
                    );
                    errors_said = status.errors;
                    last_errors_line = Some(Instant::now());
                }
            }
            LinkEvent::Sample(sample) => {
                samples += 1;
                first_sample.get_or_insert(sample.at);
                if let Some(r) = recorder.as_mut() {
                    r.push(sample.time_s, &sample.ticks)?;
                }
                if last_print.is_none_or(|t| t.elapsed().as_secs_f64() >= 1.0 / PRINT_HZ) {
                    last_print = Some(Instant::now());
                    let mut line = format!("{:8.3} s", sample.time_s);
                    for (id, v) in ids.iter().zip(&sample.ticks) {
                        line.push_str(&format!("  {id}:{v:4}"));
                    }
                    // Values outside the model's range are said, not clamped.
                    for k in 0..8 {
                        if map
                            .to_joint(k, f64::from(sample.ticks[k]), ActuatorUnits::Ticks)
                            .is_err()
                        {
                            line.push_str(&format!("  ({} out of range)", ids[k]));
                        }
                    }
                    if let Some(scene) = &scene {
                        match scene.gaps(&sample.ticks) {
                            Ok(gaps) => {
                                let touching: Vec<String> = gaps
                                    .iter()
                                    .filter(|(_, g)| *g <= ContactParams::default().tolerance_m)
                                    .map(|(t, g)| {
                                        if *g < 0.0 {
                                            format!("{t} ({:.1} mm in)", -g * 1e3)
                                        } else {
                                            format!("{t} ({:.1} mm)", g * 1e3)
                                        }
                                    })
                                    .collect();
                                if touching.is_empty() {
                                    if let Some((t, g)) = gaps.first() {
                                        line.push_str(&format!(
                                            "  | nearest: {t} {:.1} mm",
                                            g * 1e3
                                        ));
                                    }
                                } else {
                                    line.push_str(&format!(
                                        "  | touching: {}",
                                        touching.join(", ")
                                    ));
                                }
                            }
                            Err(e) => line.push_str(&format!("  | {e}")),
                        }
                    }
                    println!("{line}");
                }
            }
        }
    }
    reader.stop();
    let span_s = first_sample.map_or(0.0, |t| t.elapsed().as_secs_f64());
    match recorder {
        Some(r) => {
            let n = r.samples();
            let out = r.finish()?;
            println!(
                "recorded {n} samples ({:.0} a second) to {}",
                n as f64 / span_s.max(1e-9),
                out.display()
            );
        }
        None => println!(
            "read {samples} samples ({:.0} a second)",
            samples as f64 / span_s.max(1e-9)
        ),
    }
    Ok(())
}

/// Arguments of `tactile sim-hand`.
pub struct SimArgs<'a> {
    pub link: &'a Path,
    pub protocol: u8,
    pub recording: Option<&'a Path>,
    pub once: bool,
    pub seconds: Option<f64>,
    pub silent_from: Option<f64>,
    pub silent_for: Option<f64>,
    pub corrupt_every: Option<u64>,
    pub missing_id: Option<u8>,
    pub no_sync_read: bool,
}

pub fn sim_hand(a: SimArgs<'_>) -> Result<()> {
    let motion = match a.recording {
        Some(path) => {
            let recording = Recording::load(path)?;
            let model = tactile_core::hand::bundled::rh8d(recording.metadata.hand)?;
            let map = ActuatorMap::for_model(&model)?;
            Motion::from_recording(&recording, &map, !a.once)
                .with_context(|| path.display().to_string())?
        }
        None => {
            let model = tactile_core::hand::bundled::rh8d(HandSide::Right)?;
            Motion::built_in(&ActuatorMap::for_model(&model)?)
        }
    };
    let protocol = Protocol::from_number(a.protocol)
        .with_context(|| format!("--protocol must be 1 or 2, got {}", a.protocol))?;
    let stop = stop_on_signals()?;
    let link: PathBuf = a.link.to_path_buf();
    let hand = SimHand::start(SimConfig {
        link: link.clone(),
        ids: std::array::from_fn(|k| 31 + k as u8),
        board_id: Some(30),
        protocol,
        motion,
        faults: Faults {
            silent_from_s: a.silent_from,
            silent_for_s: a.silent_for,
            corrupt_every: a.corrupt_every,
            missing_id: a.missing_id,
            no_group_read: a.no_sync_read,
        },
    })?;
    println!(
        "simulated RH8D on {} (linked at {}): protocol {}.0, IDs 30 and 31..38; Ctrl+C stops",
        hand.device(),
        link.display(),
        a.protocol
    );
    let started = Instant::now();
    while !stop.load(Ordering::Relaxed)
        && a.seconds
            .is_none_or(|s| started.elapsed().as_secs_f64() < s)
    {
        std::thread::sleep(Duration::from_millis(50));
    }
    let answered = hand
        .counters()
        .status_packets
        .load(std::sync::atomic::Ordering::Relaxed);
    drop(hand);
    println!("stopped after {answered} status packets");
    Ok(())
}
