//! The hand subcommands of `tactile`: contacts and auto-grasp.

use std::path::Path;

use anyhow::{Context, Result, bail};
use tactile_core::hand::contacts::{self, ContactParams, Object};
use tactile_core::hand::recording::{HandSide, Metadata, OutOfRange, Recording, WristPose};
use tactile_core::hand::solid::UprightSolid;
use tactile_core::hand::{ActuatorMap, FINGERS, Finger, RobotModel, SearchPath};
use tactile_core::texture::{self, Control, FeatureParams, Neighbourhoods, Thresholds};

/// The given URDF, or the bundled RH8D for `hand`; also returns a name for reports.
pub fn load_model(urdf: Option<&Path>, hand: HandSide) -> Result<(RobotModel, String)> {
    let Some(path) = urdf else {
        let model = tactile_core::hand::bundled::rh8d(hand)?;
        return Ok((model, format!("bundled {:?} RH8D", hand).to_lowercase()));
    };
    let model = RobotModel::load(path, &SearchPath::default())?;
    crate::report_meshes(&model, path);
    Ok((model, path.display().to_string()))
}

/// `T_cloud_wrist` from `--wrist x,y,z,qx,qy,qz,qw` (none: the identity).
pub fn parse_wrist(wrist: &[f64]) -> Result<WristPose> {
    Ok(match wrist {
        [x, y, z, qx, qy, qz, qw] => {
            let n = (qx * qx + qy * qy + qz * qz + qw * qw).sqrt();
            if !(n - 1.0).abs().lt(&1e-3) {
                bail!("--wrist quaternion has norm {n:.4}, not 1");
            }
            WristPose {
                xyz: [*x, *y, *z],
                quat_xyzw: [qx / n, qy / n, qz / n, qw / n],
            }
        }
        [] => WristPose::default(),
        other => bail!(
            "--wrist needs 7 numbers x,y,z,qx,qy,qz,qw, got {}",
            other.len()
        ),
    })
}

/// Arguments of `tactile contacts`.
pub struct ContactsArgs<'a> {
    pub cloud: &'a Path,
    /// Metres per unit of the cloud's coordinates.
    pub scale: f64,
    pub recording: &'a Path,
    pub urdf: Option<&'a Path>,
    pub tolerance: f64,
    pub patch_radius: f64,
    pub radius: f64,
    pub thresholds: Thresholds,
    pub clamp: bool,
    pub tactile_dir: Option<&'a Path>,
    /// Tip links named by the user; empty to find them automatically.
    pub tips: &'a [String],
    /// Complete the object's unseen side with the upright cylinder fitted to it.
    pub upright: bool,
}

fn check_length(name: &str, v: f64) -> Result<()> {
    if !(v.is_finite() && v > 0.0 && v < 1.0) {
        bail!("--{name} must be a positive number of metres below 1, got {v}");
    }
    Ok(())
}

pub fn contacts(a: ContactsArgs<'_>) -> Result<()> {
    check_length("tolerance", a.tolerance)?;
    check_length("patch-radius", a.patch_radius)?;
    let mut recording = Recording::load(a.recording)?;
    let (model, urdf) = load_model(a.urdf, recording.metadata.hand)?;
    let policy = if a.clamp {
        OutOfRange::Clamp
    } else {
        OutOfRange::Error
    };
    for w in recording.check_limits(&model, policy, &a.recording.display().to_string())? {
        eprintln!("tactile: {}: {w}", a.recording.display());
    }
    let (cloud, _) = crate::load(a.cloud, a.scale)?;
    let params = FeatureParams {
        radius_m: a.radius,
        ..FeatureParams::default()
    };
    let features = texture::compute_features(&cloud, &params, Control::default())?;
    let labels = texture::classify(&features, &a.thresholds).ok();
    let search = Neighbourhoods::build(cloud.positions(), params.leaf_size)?;
    let solid = if a.upright {
        let upright =
            tactile_core::hand::auto_pose::find_upright(&cloud, None).ok_or_else(|| {
                tactile_core::Error::Hand {
                    source_name: a.cloud.display().to_string(),
                    problem: tactile_core::hand::HandError::NoUprightObject,
                }
            })?;
        Some(UprightSolid::around(&cloud, &upright))
    } else {
        None
    };
    let object = Object {
        cloud: &cloud,
        search: &search,
        features: Some(&features),
        labels: labels.as_ref(),
        solid,
    };
    let cp = ContactParams {
        tolerance_m: a.tolerance,
        patch_radius_m: a.patch_radius,
        ..ContactParams::default()
    };
    let tips =
        tactile_core::hand::tips(&model, a.tips).map_err(|problem| tactile_core::Error::Hand {
            source_name: urdf.clone(),
            problem,
        })?;
    let pads = contacts::pads_for(&model, &tips);
    let search = contacts::search_contacts(&model, &recording, &object, &cp, &pads)
        .map_err(|m| anyhow::anyhow!("{}: {m}", a.recording.display()))?;
    let found = search.contacts;
    if let Some(dir) = a.tactile_dir {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        for c in &found {
            // Tip labels are link names: keep them to one safe file name.
            let name: String = c
                .tip
                .chars()
                .map(|ch| {
                    if ch.is_ascii_alphanumeric() || "-_.".contains(ch) {
                        ch
                    } else {
                        '_'
                    }
                })
                .collect();
            let stem = dir.join(name);
            let png = c.readout.image.to_png(8)?;
            tactile_core::io::atomic::write(&stem.with_extension("png"), &png)?;
            let json = serde_json::to_vec_pretty(
                &serde_json::json!({ "finger": c.finger, "tip": c.tip, "time_s": c.time_s, "readout": c.readout }),
            )?;
            tactile_core::io::atomic::write(&stem.with_extension("json"), &json)?;
        }
    }
    let localization = contacts::localization(&model, &recording)?;
    let out: Vec<serde_json::Value> = found
        .iter()
        .map(|c| {
            serde_json::json!({
                "finger": c.finger,
                "tip": c.tip,
                "first_contact_s": c.time_s,
                "point_index": c.point_index,
                "point_cloud": c.point_cloud,
                "point_wrist": c.point_wrist,
                "distance_m": c.distance_m,
                "normal": c.readout.normal,
                "max_penetration_m": c.max_penetration_m,
                "patch_points": c.readout.patch_points,
                "texture_fraction": c.readout.texture_fraction,
                "mean_abs_ny": c.readout.mean_abs_ny,
                "mean_variance": c.readout.mean_variance,
            })
        })
        .collect();
    let untouched: Vec<&str> = pads
        .iter()
        .filter(|p| !found.iter().any(|c| c.tip == p.label))
        .map(|p| p.label.as_str())
        .collect();
    let json = serde_json::json!({
        "cloud": a.cloud.display().to_string(),
        "recording": a.recording.display().to_string(),
        "urdf": urdf,
        "tolerance_m": a.tolerance,
        "solid": solid.map(|s| serde_json::json!({
            "axis_xz": s.axis_xz,
            "radius_m": s.radius_m,
            "top_y_m": s.top_y_m,
            "floor_y_m": s.floor_y_m,
        })),
        "contacts": out,
        "no_contact": untouched,
        "misses": search.misses.iter().map(|m| serde_json::json!({
            "tip": m.tip,
            "finger": m.finger,
            "closest_gap_m": m.closest_gap_m,
            "closest_s": m.time_s,
            "max_penetration_m": m.max_penetration_m,
        })).collect::<Vec<_>>(),
        "localization": localization.map(|l| serde_json::json!({
            "finger_count": l.finger_count,
            "errors_m": l.errors_m.iter().map(|(f, e)| (f.name().to_owned(), serde_json::json!(e))).collect::<serde_json::Map<_, _>>(),
            "rmse_m": l.rmse_m,
        })),
    });
    println!("{}", serde_json::to_string_pretty(&json)?);
    Ok(())
}

/// `tactile localization`: per-recording errors and the table by finger count.
pub fn localization(
    recordings: &[std::path::PathBuf],
    urdf: Option<&Path>,
    json: bool,
) -> Result<()> {
    let mut pooled = Vec::new();
    let mut rows = Vec::new();
    let mut unmeasured = Vec::new();
    for path in recordings {
        let mut recording = Recording::load(path)?;
        let (model, _) = load_model(urdf, recording.metadata.hand)?;
        recording.check_limits(&model, OutOfRange::Error, &path.display().to_string())?;
        match contacts::localization(&model, &recording)
            .map_err(|m| anyhow::anyhow!("{}: {m}", path.display()))?
        {
            Some(l) => {
                rows.push(serde_json::json!({
                    "recording": path.display().to_string(),
                    "finger_count": l.finger_count,
                    "errors_m": l.errors_m.iter().map(|(f, e)| (f.name().to_owned(), serde_json::json!(e))).collect::<serde_json::Map<_, _>>(),
                    "rmse_m": l.rmse_m,
                }));
                pooled.push((l.finger_count, l));
            }
            None => unmeasured.push(path.display().to_string()),
        }
    }
    let groups = contacts::group_localization(&pooled);
    if json {
        let out = serde_json::json!({
            "recordings": rows,
            "without_measurements": unmeasured,
            "by_finger_count": groups.iter().map(|g| serde_json::json!({
                "finger_count": g.key,
                "recordings": g.recordings,
                "fingertips": g.fingertips,
                "mean_m": g.mean_m,
                "rmse_m": g.rmse_m,
                "max_m": g.max_m,
                "per_finger_mean_m": FINGERS.iter().zip(g.per_finger_mean_m).map(|(f, e)| (f.name().to_owned(), serde_json::json!(e))).collect::<serde_json::Map<_, _>>(),
            })).collect::<Vec<_>>(),
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    if groups.is_empty() {
        bail!(
            "none of the recordings carries measured fingertip coordinates ({})",
            unmeasured.join(", ")
        );
    }
    for u in &unmeasured {
        eprintln!("tactile: {u}: no measured fingertips, skipped");
    }
    println!("Localization error (m) by finger count");
    println!(
        "{:<10} {:>10} {:>10} {:>10} {:>10} {:>10}",
        "fingers", "recordings", "fingertips", "mean", "RMSE", "max"
    );
    for g in &groups {
        println!(
            "{:<10} {:>10} {:>10} {:>10.5} {:>10.5} {:>10.5}",
            g.key, g.recordings, g.fingertips, g.mean_m, g.rmse_m, g.max_m
        );
    }
    Ok(())
}

/// Arguments of `tactile grasp`.
pub struct GraspArgs<'a> {
    pub cloud: &'a Path,
    /// Metres per unit of the cloud's coordinates.
    pub scale: f64,
    pub hand: &'a str,
    pub urdf: Option<&'a Path>,
    pub wrist: &'a [f64],
    /// Choose the wrist pose around the upright object.
    pub auto: bool,
    /// Where to grasp with `auto`: X, Y, Z in the cloud frame.
    pub target: Option<&'a [f64]>,
    /// With `auto`: how far out the approach starts, metres (0: none).
    pub approach_m: f64,
    pub fingers: &'a [String],
    /// Tip links of a robot that is not an RH8D; empty to close its tips found automatically.
    pub tips: &'a [String],
    pub start: Option<&'a [f64]>,
    pub tolerance: f64,
    pub samples: usize,
    pub duration: f64,
    pub out: &'a Path,
}

pub fn grasp(a: GraspArgs<'_>) -> Result<()> {
    check_length("tolerance", a.tolerance)?;
    let hand = match a.hand {
        "right" => HandSide::Right,
        "left" => HandSide::Left,
        other => bail!("--hand must be right or left, got '{other}'"),
    };
    let wrist = parse_wrist(a.wrist)?;
    let (model, urdf) = load_model(a.urdf, hand)?;
    let cp = ContactParams {
        tolerance_m: a.tolerance,
        ..ContactParams::default()
    };
    let metadata = Metadata {
        version: tactile_core::hand::recording::FORMAT_VERSION,
        units: tactile_core::hand::ActuatorUnits::Rad,
        hand,
        cloud: a
            .cloud
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        fingers: 0,
        t_cloud_wrist: wrist,
        joints: Vec::new(),
    };
    let Ok(map) = ActuatorMap::for_model(&model) else {
        return joint_grasp(&a, &model, &urdf, metadata, &cp);
    };
    if !a.tips.is_empty() {
        bail!("{urdf} is an RH8D: choose the fingers it closes with --fingers, not --tip");
    }
    let fingers: Vec<Finger> = a
        .fingers
        .iter()
        .map(|name| {
            FINGERS
                .iter()
                .copied()
                .find(|f| f.name() == name)
                .with_context(|| format!("unknown finger '{name}'"))
        })
        .collect::<Result<_>>()?;
    if !(2..=5).contains(&fingers.len()) {
        bail!("a grasp closes 2 to 5 fingers, got {}", fingers.len());
    }
    let start: [f64; 8] = match a.start {
        Some(s) if s.len() == 8 => std::array::from_fn(|k| s[k]),
        Some(s) => bail!("--start needs 8 values, got {}", s.len()),
        None => std::array::from_fn(|k| {
            if k < 3 {
                0.0
            } else {
                map.actuators[k].limits.0
            }
        }),
    };
    for (k, v) in start.iter().enumerate() {
        map.to_joint(k, *v, tactile_core::hand::ActuatorUnits::Rad)?;
    }
    let (cloud, _) = crate::load(a.cloud, a.scale)?;
    let search = Neighbourhoods::build(cloud.positions(), 32)?;
    let object = Object::geometric(&cloud, &search);
    let metadata = Metadata {
        fingers: fingers.len() as u8,
        ..metadata
    };
    if a.auto {
        return auto_pose_grasp(&a, &model, &object, metadata, &fingers, &cp);
    }
    let recording = contacts::auto_grasp(
        &model, &object, metadata, start, &fingers, &cp, a.samples, a.duration,
    )?;
    recording.save(a.out)?;
    println!(
        "wrote {} samples to {}",
        recording.samples.len(),
        a.out.display()
    );
    Ok(())
}

/// `tactile grasp` for a robot that is not an RH8D: closes its tips by their joints.
fn joint_grasp(
    a: &GraspArgs<'_>,
    model: &RobotModel,
    urdf: &str,
    metadata: Metadata,
    cp: &ContactParams,
) -> Result<()> {
    let bad = |problem| tactile_core::Error::Hand {
        source_name: urdf.to_owned(),
        problem,
    };
    let tips = tactile_core::hand::tips(model, a.tips).map_err(bad)?;
    if tips.is_empty() {
        bail!("{urdf}: no tip to close (name the links with --tip)");
    }
    let joints = model.independent_joints();
    let start: Vec<f64> = match a.start {
        Some(s) if s.len() == joints.len() => s.to_vec(),
        Some(s) => bail!(
            "--start needs {} values for the independent joints of {urdf}, got {}",
            joints.len(),
            s.len()
        ),
        None => joints
            .iter()
            .map(|&j| {
                let (lo, hi) = model.joints[j].limits.unwrap_or((0.0, 0.0));
                0.0f64.clamp(lo.min(hi), hi.max(lo))
            })
            .collect(),
    };
    let mut check = tactile_core::hand::JointValues::zero();
    for (&j, &v) in joints.iter().zip(&start) {
        check.set(model, &model.joints[j].name, v).map_err(bad)?;
    }
    let (cloud, _) = crate::load(a.cloud, a.scale)?;
    let search = Neighbourhoods::build(cloud.positions(), 32)?;
    let object = Object::geometric(&cloud, &search);
    let pads = contacts::pads_for(model, &tips);
    let recording = tactile_core::hand::joint_grasp::joint_grasp(
        model, &object, metadata, &start, &pads, cp, a.samples, a.duration,
    )
    .map_err(bad)?;
    recording.save(a.out)?;
    let n = joints.len();
    println!(
        "wrote {} samples of {n} joint{} to {}",
        recording.samples.len(),
        if n == 1 { "" } else { "s" },
        a.out.display()
    );
    Ok(())
}

/// `tactile grasp --auto`: chooses the wrist pose, closes the fingers, says how each ended.
fn auto_pose_grasp(
    a: &GraspArgs<'_>,
    model: &RobotModel,
    object: &Object<'_>,
    metadata: Metadata,
    fingers: &[Finger],
    cp: &ContactParams,
) -> Result<()> {
    let target = match a.target {
        None => None,
        Some(&[x, y, z]) if [x, y, z].iter().all(|v| v.is_finite()) => Some([x, y, z]),
        Some(other) => bail!("--target needs 3 finite numbers X,Y,Z, got {other:?}"),
    };
    if !(a.approach_m.is_finite() && (0.0..=1.0).contains(&a.approach_m)) {
        bail!(
            "--approach-m must be between 0 and 1 metre, got {}",
            a.approach_m
        );
    }
    // Contact normals from the cloud's own surface (PCA over a tenth of the object's radius),
    // so that the thumb's opposition is judged on the object's shape.
    let upright =
        tactile_core::hand::auto_pose::find_upright(object.cloud, target).ok_or_else(|| {
            tactile_core::Error::Hand {
                source_name: a.cloud.display().to_string(),
                problem: tactile_core::hand::HandError::NoUprightObject,
            }
        })?;
    let params = FeatureParams {
        radius_m: (0.1 * upright.radius_m).clamp(0.002, 0.02),
        ..FeatureParams::default()
    };
    let features = texture::compute_features(object.cloud, &params, Control::default())?;
    let shaped = Object {
        features: Some(&features),
        ..Object::geometric(object.cloud, object.search)
    };
    let grasp = tactile_core::hand::auto_pose::auto_grasp_pose(
        model,
        &shaped,
        metadata,
        fingers,
        target,
        a.approach_m,
        cp,
    )
    .map_err(|problem| tactile_core::Error::Hand {
        source_name: a.cloud.display().to_string(),
        problem,
    })?;
    let o = &grasp.object;
    println!(
        "object: upright, radius {:.1} mm, axis through ({:.3}, {:.3}, {:.3})",
        o.radius_m * 1e3,
        o.centre[0],
        o.centre[1],
        o.centre[2]
    );
    let w = &grasp.recording.metadata.t_cloud_wrist;
    println!(
        "wrist: {:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4}",
        w.xyz[0],
        w.xyz[1],
        w.xyz[2],
        w.quat_xyzw[0],
        w.quat_xyzw[1],
        w.quat_xyzw[2],
        w.quat_xyzw[3]
    );
    let mut missing = Vec::new();
    for (f, gap) in &grasp.fingers {
        match gap {
            Some(g) => println!("  {}: touches, gap {:.2} mm", f.name(), g * 1e3),
            None => {
                println!("  {}: does not touch", f.name());
                missing.push(f.name());
            }
        }
    }
    if let Some(o) = grasp.opposition {
        println!("thumb against the other fingers: normals' dot product {o:.2} (-1 opposite)");
    }
    let s = &grasp.solid;
    println!(
        "unseen side filled by a cylinder of radius {:.1} mm up to {:.3} m; closed hand: deepest link {:.2} mm into the object",
        s.radius_m * 1e3,
        s.top_y_m,
        grasp.phalanx_overlap_m * 1e3
    );
    grasp.recording.save(a.out)?;
    println!(
        "wrote {} samples to {}",
        grasp.recording.samples.len(),
        a.out.display()
    );
    if !missing.is_empty() {
        bail!(
            "no wrist pose tried lets {} touch the object as well (the ring and little fingers share an actuator; try another --target)",
            missing.join(", ")
        );
    }
    Ok(())
}
