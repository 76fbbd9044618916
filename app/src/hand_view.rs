//! The hand in the workbench: model, recording playback, manual actuators, the triangles the
//! viewport draws, and contacts computed in the background.

use std::path::PathBuf;
use std::sync::Arc;

use glam::{Mat3, Vec3};
use tactile_core::PointCloud;
use tactile_core::hand::contacts::{self, Contact, ContactParams, Miss, Object, Readout};
use tactile_core::hand::model::{Geometry, Shape};
use tactile_core::hand::recording::{HandSide, Recording, WristPose};
use tactile_core::hand::{
    ActuatorMap, ActuatorUnits, Drive, JointValues, MeshLibrary, Pose, RobotModel, Tip,
    TriangleMesh, forward,
};
use tactile_core::texture::Neighbourhoods;

use crate::command::HandCommand;
use crate::jobs::Job;
use crate::theme;
use crate::viewport::{MeshSet, MeshVertex};

/// A contact found along the recording, with the points around it for the readout.
pub struct FoundContact {
    /// The contact (its readout is geometric only; see [`HandState::readouts`]).
    pub contact: Contact,
    /// Pad centre at first contact, cloud frame.
    pub pad_cloud: [f64; 3],
    /// Cloud indices within reach of the readout.
    pub near: Vec<usize>,
}

/// The contact search's result: contacts with their neighbourhoods, and the fingers that miss.
pub type ContactSearch = (Vec<FoundContact>, Vec<Miss>);

/// A contact's readout as the panel shows it: tip, first-contact time, readout, image texture.
pub type ShownReadout = (String, f64, Readout, egui::TextureHandle);

/// The hand's state in the workbench.
pub struct HandState {
    /// The robot drawn: its description, meshes and actuators.
    pub model: HandModel,
    /// The recording played, and where playback stands.
    pub playback: Playback,
    /// The pose set by hand when no recording plays, and the poses keyed from it.
    pub posing: Posing,
    /// How the hand is drawn.
    pub display: HandDisplay,
    /// The recording's contacts with the active cloud.
    pub contacts: Contacts,
    /// The live link to the hand, when connected: it drives the actuators instead of a
    /// recording or the manual sliders.
    pub live: Option<crate::live::LiveSession>,
}

/// The hand's triangles for the renderer, rebuilt only when [`HandState::mesh_key`] changes:
/// the 3D view's own cache.
#[derive(Default)]
pub struct HandMeshCache {
    made: Option<(u64, MeshSet)>,
    generation: u64,
}

impl HandMeshCache {
    /// The hand's triangles now.
    pub fn get(&mut self, hand: &HandState) -> MeshSet {
        let key = hand.mesh_key();
        if let Some((k, set)) = &self.made
            && *k == key
        {
            return set.clone();
        }
        self.generation += 1;
        let set = MeshSet {
            generation: self.generation,
            vertices: hand.mesh_vertices().into(),
            translucent: hand.display.translucent,
        };
        self.made = Some((key, set.clone()));
        set
    }
}

/// The robot drawn.
pub struct HandModel {
    /// Its description.
    pub robot: RobotModel,
    /// The URDF it came from; `None` for the bundled RH8D (which follows the recording's hand).
    pub path: Option<PathBuf>,
    /// Its mesh files, read.
    pub meshes: MeshLibrary,
    /// Its eight actuators when it is an RH8D; `None` for any other robot, which is posed by
    /// its independent joints.
    pub map: Option<ActuatorMap>,
    /// Why it is not bound to the RH8D's actuators, when it is not.
    pub not_rh8d: Option<String>,
    /// The independent joints (model indices) a robot without actuators is posed by.
    pub joints: Vec<usize>,
    /// Where it touches: found automatically or named by the user.
    pub tips: Vec<Tip>,
    /// Tip links the user named (`--tip`); empty to find them automatically.
    pub tip_names: Vec<String>,
}

impl HandModel {
    /// A model with its actuators (an RH8D) or its independent joints (any other robot), and
    /// its tips; `tip_names` replace the automatic tips when given.
    fn new(
        robot: RobotModel,
        path: Option<PathBuf>,
        meshes: MeshLibrary,
        tip_names: Vec<String>,
    ) -> Result<HandModel, String> {
        let (map, not_rh8d) = match ActuatorMap::for_model(&robot) {
            Ok(map) => (Some(map), None),
            Err(e) => (None, Some(e.to_string())),
        };
        let joints = robot.independent_joints();
        let tips = tactile_core::hand::tips(&robot, &tip_names).map_err(|e| e.to_string())?;
        Ok(HandModel {
            robot,
            path,
            meshes,
            map,
            not_rh8d,
            joints,
            tips,
            tip_names,
        })
    }

    /// The limits a slider of independent joint `joint` spans: the URDF's, else a full turn
    /// for a continuous joint.
    pub fn joint_limits(&self, joint: usize) -> (f64, f64) {
        self.robot.joints[joint]
            .limits
            .map(|(lo, hi)| (lo.min(hi), hi.max(lo)))
            .unwrap_or((-std::f64::consts::PI, std::f64::consts::PI))
    }

    /// The starting pose of each independent joint: 0, or its nearest limit.
    fn rest_joints(&self) -> Vec<f64> {
        self.joints
            .iter()
            .map(|&j| {
                let (lo, hi) = self.joint_limits(j);
                0.0f64.clamp(lo, hi)
            })
            .collect()
    }
}

/// The recording played, and where playback stands.
pub struct Playback {
    /// The recording, and where it came from.
    pub recording: Option<(PathBuf, Recording)>,
    /// Playback time, seconds.
    pub time_s: f64,
    /// Playing or paused.
    pub playing: bool,
    /// Playback speed factor.
    pub speed: f64,
    /// Start again at the end.
    pub looping: bool,
    /// Changes whenever the recording (or the model it plays on) does.
    pub generation: u64,
    /// How the recording moves the model: its actuators, or its joints by name.
    pub drive: Option<Drive>,
}

/// The pose set by hand, when no recording plays.
pub struct Posing {
    /// Actuator values, radians (an RH8D).
    pub actuators_rad: [f64; 8],
    /// Independent joint values, radians or metres, in [`HandModel::joints`]' order (any
    /// other robot).
    pub joints: Vec<f64>,
    /// Wrist pose in the cloud frame.
    pub wrist: WristPose,
    /// Poses keyed from the sliders, for a new recording.
    pub keyed: Vec<tactile_core::hand::recording::Sample>,
    /// Seconds between keyed poses.
    pub key_interval_s: f64,
}

/// How the hand is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandDisplay {
    /// Draw the hand.
    pub visible: bool,
    /// Draw it see-through (the cloud behind stays visible and pickable).
    pub translucent: bool,
    /// Show the wrist gizmo in the view (manual posing only).
    pub gizmo: bool,
}

/// The recording's contacts with the active cloud.
#[derive(Default)]
pub struct Contacts {
    /// The fingers that touch, first contact each.
    pub found: Vec<FoundContact>,
    /// The fingers that never touch, with their closest gap.
    pub misses: Vec<Miss>,
    /// The search in flight and the (recording, cloud) it is for.
    pub job: Option<(Job<ContactSearch>, u64)>,
    /// The (recording, cloud) the contacts were found for.
    computed_for: Option<u64>,
    /// Changes whenever the contacts do.
    pub generation: u64,
}

impl Contacts {
    /// Forgets the contacts (the recording or the model changed).
    fn clear(&mut self) {
        self.found.clear();
        self.misses.clear();
        self.generation += 1;
        self.computed_for = None;
    }
}

impl HandState {
    /// The bundled right hand, open, at the origin.
    pub fn new() -> Result<Self, String> {
        let model =
            tactile_core::hand::bundled::rh8d(HandSide::Right).map_err(|e| e.to_string())?;
        let map = ActuatorMap::for_model(&model).map_err(|e| e.to_string())?;
        let manual = std::array::from_fn(|k| {
            if k < 3 {
                0.0
            } else {
                map.actuators[k].limits.0
            }
        });
        let model = HandModel::new(model, None, MeshLibrary::default(), Vec::new())?;
        let joints = model.rest_joints();
        Ok(HandState {
            model,
            playback: Playback {
                recording: None,
                time_s: 0.0,
                playing: false,
                speed: 1.0,
                looping: true,
                generation: 0,
                drive: None,
            },
            posing: Posing {
                actuators_rad: manual,
                joints,
                wrist: WristPose::default(),
                keyed: Vec::new(),
                key_interval_s: 0.5,
            },
            // Shown once a recording is opened, or by ticking "Hand" for manual posing.
            display: HandDisplay {
                visible: false,
                translucent: false,
                gizmo: true,
            },
            contacts: Contacts::default(),
            live: None,
        })
    }

    /// Replaces the model by one loaded from a URDF (with its meshes): any robot. An RH8D is
    /// posed by its eight actuators, any other robot by its independent joints. A playing
    /// recording is checked against it and dropped if it does not fit (the error says why).
    pub fn set_model(
        &mut self,
        path: PathBuf,
        model: RobotModel,
        meshes: MeshLibrary,
    ) -> Result<(), String> {
        let tip_names = self.model.tip_names.clone();
        let new = HandModel::new(model, Some(path), meshes, tip_names)?;
        let mut dropped = None;
        if let Some((rpath, recording)) = &self.playback.recording {
            let fits = recording
                .clone()
                .check_limits(
                    &new.robot,
                    tactile_core::hand::recording::OutOfRange::Error,
                    &rpath.display().to_string(),
                )
                .map_err(|e| e.to_string())
                .and_then(|_| {
                    Drive::for_recording(&new.robot, recording).map_err(|e| e.to_string())
                });
            match fits {
                Ok(drive) => self.playback.drive = Some(drive),
                Err(e) => dropped = Some(e),
            }
        }
        if let Some(map) = &new.map {
            self.posing.actuators_rad = std::array::from_fn(|k| {
                let (lo, hi) = map.actuators[k].limits;
                self.posing.actuators_rad[k].clamp(lo.min(hi), hi.max(lo))
            });
        }
        self.posing.joints = new.rest_joints();
        if new.map.is_none() || self.model.map.is_none() {
            // Keys of one robot's joints mean nothing to another's.
            self.posing.keyed.clear();
        }
        self.model = new;
        self.display.visible = true;
        self.playback.generation += 1;
        self.contacts.clear();
        if let Some(e) = dropped {
            self.playback.recording = None;
            self.playback.drive = None;
            return Err(format!(
                "the recording no longer fits the model and was closed: {e}"
            ));
        }
        Ok(())
    }

    /// Loads a recording, checks it against the model (out-of-range values are errors) and,
    /// unless a URDF was opened, switches to the bundled hand of the recording's side.
    pub fn open_recording(&mut self, path: PathBuf) -> Result<(), String> {
        let mut recording = Recording::load(&path).map_err(|e| e.to_string())?;
        // A joint recording plays on the model shown; an actuator recording on the URDF opened,
        // else on the bundled hand of its side.
        let model = match &self.model.path {
            Some(_) => self.model.robot.clone(),
            None if recording.is_joint_recording() => self.model.robot.clone(),
            None => tactile_core::hand::bundled::rh8d(recording.metadata.hand)
                .map_err(|e| e.to_string())?,
        };
        if !recording.is_joint_recording() && ActuatorMap::for_model(&model).is_err() {
            return Err(format!(
                "this recording drives the RH8D's eight actuators and '{}' has none; record \
                 it by joint name instead (a column per joint: {})",
                model.name,
                model
                    .independent_joints()
                    .iter()
                    .map(|&j| model.joints[j].name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
        recording
            .check_limits(
                &model,
                tactile_core::hand::recording::OutOfRange::Error,
                &path.display().to_string(),
            )
            .map_err(|e| e.to_string())?;
        let drive = Drive::for_recording(&model, &recording).map_err(|e| e.to_string())?;
        if self.model.path.is_none() && model != self.model.robot {
            let tip_names = self.model.tip_names.clone();
            self.model = HandModel::new(model, None, MeshLibrary::default(), tip_names)?;
        }
        self.playback.drive = Some(drive);
        self.live = None;
        self.playback.recording = Some((path, recording));
        self.playback.time_s = 0.0;
        self.playback.playing = true;
        self.display.visible = true;
        self.playback.generation += 1;
        self.contacts.clear();
        Ok(())
    }

    /// Carries out a command of the hand panel (or the gizmo) that concerns the hand alone.
    pub fn apply(&mut self, command: HandCommand) {
        match command {
            HandCommand::Display(display) => self.display = display,
            HandCommand::Play(playing) => {
                let p = &mut self.playback;
                p.playing = playing && p.recording.is_some();
                if p.playing && p.time_s >= self.duration_s() {
                    self.playback.time_s = 0.0;
                }
            }
            HandCommand::Seek(t) => self.playback.time_s = t.clamp(0.0, self.duration_s()),
            HandCommand::Speed(speed) => self.playback.speed = speed,
            HandCommand::Looping(looping) => self.playback.looping = looping,
            HandCommand::ToManual => {
                self.posing.actuators_rad = self.actuators_rad();
                self.posing.joints = self.joints_now();
                if let Some((_, r)) = &self.playback.recording {
                    self.posing.wrist = r.wrist_at(self.playback.time_s);
                }
                self.playback.recording = None;
                self.playback.drive = None;
                self.playback.playing = false;
                self.contacts.clear();
            }
            HandCommand::Actuators(values) => self.posing.actuators_rad = values,
            HandCommand::Joints(values) => {
                if values.len() == self.model.joints.len() {
                    self.posing.joints = values;
                }
            }
            HandCommand::Wrist(wrist) => self.posing.wrist = wrist,
            HandCommand::LiveConnect(port) => {
                if self.model.map.is_some() {
                    self.apply(HandCommand::ToManual);
                    self.live = Some(crate::live::LiveSession::connect(&port));
                    self.display.visible = true;
                    self.contacts.clear();
                }
            }
            HandCommand::LiveDisconnect => {
                // The pose stays where the hand last was, for manual posing.
                self.posing.actuators_rad = self.actuators_rad();
                self.live = None;
                self.contacts.clear();
            }
            HandCommand::KeyPose => self.key_pose(),
            HandCommand::KeyInterval(s) => self.posing.key_interval_s = s,
            HandCommand::ClearKeys => self.posing.keyed.clear(),
            // The workbench carries out the rest (they need the cloud, the view or files).
            HandCommand::SaveKeyed(_)
            | HandCommand::LiveRecord(_)
            | HandCommand::LiveStopRecord
            | HandCommand::OpenRecording(_)
            | HandCommand::Frame
            | HandCommand::PlaceInFront
            | HandCommand::Export { .. } => {}
        }
    }

    /// Appends the current manual pose as the next key.
    pub fn key_pose(&mut self) {
        let time_s = self
            .posing
            .keyed
            .last()
            .map_or(0.0, |s| s.time_s + self.posing.key_interval_s.max(0.01));
        // An RH8D keys its actuators, any other robot its independent joints.
        let (actuators, joints) = match &self.model.map {
            Some(_) => (self.posing.actuators_rad, Vec::new()),
            None => ([0.0; 8], self.posing.joints.clone()),
        };
        self.posing
            .keyed
            .push(tactile_core::hand::recording::Sample {
                time_s,
                actuators,
                joints,
                measured: Default::default(),
                wrist: Some(self.posing.wrist),
            });
    }

    /// The keyed poses as a recording (radians, this hand): of the actuators for an RH8D, else
    /// of the independent joints by name; the wrist pose of each key where the keys moved it,
    /// else once in the metadata.
    pub fn keyed_recording(&self, cloud: &str) -> Result<Recording, String> {
        if self.posing.keyed.len() < 2 {
            return Err("key at least two poses first".to_owned());
        }
        let mut samples = self.posing.keyed.clone();
        let last_wrist = samples
            .last()
            .and_then(|s| s.wrist)
            .unwrap_or(self.posing.wrist);
        if samples.iter().all(|s| s.wrist == Some(last_wrist)) {
            for s in &mut samples {
                s.wrist = None;
            }
        }
        let hand = if self.model.robot.name.contains("left") {
            HandSide::Left
        } else {
            HandSide::Right
        };
        let recording = Recording {
            metadata: tactile_core::hand::recording::Metadata {
                version: tactile_core::hand::recording::FORMAT_VERSION,
                units: ActuatorUnits::Rad,
                hand,
                cloud: cloud.to_owned(),
                fingers: if self.model.map.is_some() { 5 } else { 0 },
                t_cloud_wrist: last_wrist,
                joints: match &self.model.map {
                    Some(_) => Vec::new(),
                    None => self
                        .model
                        .joints
                        .iter()
                        .map(|&j| self.model.robot.joints[j].name.clone())
                        .collect(),
                },
            },
            samples,
        };
        recording.check("keyed poses").map_err(|e| e.to_string())?;
        Ok(recording)
    }

    /// Length of the recording, seconds (0 without one).
    pub fn duration_s(&self) -> f64 {
        self.playback
            .recording
            .as_ref()
            .and_then(|(_, r)| r.samples.last())
            .map_or(0.0, |s| s.time_s)
    }

    /// Advances playback by `dt_s` of wall time.
    pub fn advance(&mut self, dt_s: f64) {
        if !self.playback.playing || self.playback.recording.is_none() {
            return;
        }
        let end = self.duration_s();
        self.playback.time_s += dt_s * self.playback.speed;
        if self.playback.time_s > end {
            if self.playback.looping && end > 0.0 {
                self.playback.time_s %= end;
            } else {
                self.playback.time_s = end;
                self.playback.playing = false;
            }
        }
    }

    /// Actuator values now, in radians (the manual ones for a model without actuators).
    pub fn actuators_rad(&self) -> [f64; 8] {
        let Some(map) = &self.model.map else {
            return self.posing.actuators_rad;
        };
        if let Some((rad, _)) = self.live.as_ref().and_then(|l| l.actuators_rad(map)) {
            return rad;
        }
        match &self.playback.recording {
            Some((_, r)) if !r.is_joint_recording() => {
                let raw = r.actuators_at(self.playback.time_s);
                std::array::from_fn(|k| {
                    let q = map.clamp(k, raw[k], r.metadata.units);
                    match r.metadata.units {
                        ActuatorUnits::Rad => q,
                        ActuatorUnits::Deg => q.to_radians(),
                        ActuatorUnits::Ticks => {
                            map.to_joint(k, q, ActuatorUnits::Ticks).unwrap_or(0.0)
                        }
                    }
                })
            }
            _ => self.posing.actuators_rad,
        }
    }

    /// The independent joints' values now ([`HandModel::joints`]' order): the manual ones, or
    /// those a joint recording plays (joints it does not name stay as posed).
    pub fn joints_now(&self) -> Vec<f64> {
        let mut out = self.posing.joints.clone();
        if let Some((_, r)) = &self.playback.recording
            && r.is_joint_recording()
        {
            let now = r.channels_at(self.playback.time_s);
            let robot = &self.model.robot;
            for (slot, &j) in out.iter_mut().zip(&self.model.joints) {
                let joint = &robot.joints[j];
                if let Some(c) = r.metadata.joints.iter().position(|n| *n == joint.name) {
                    let q = tactile_core::hand::drive::joint_value(joint, now[c], r.metadata.units);
                    *slot = joint.limits.map_or(q, |(lo, hi)| q.clamp(lo, hi));
                }
            }
        }
        out
    }

    /// The colour a tip is drawn in: the finger colours, in the order of the model's tips.
    pub fn tip_colour(&self, label: &str) -> [u8; 4] {
        let k = self
            .model
            .tips
            .iter()
            .position(|t| t.label(&self.model.robot) == label)
            .unwrap_or(0);
        theme::FINGERS[k % theme::FINGERS.len()]
    }

    /// `T_cloud_wrist` now.
    pub fn wrist(&self) -> Pose {
        let w = self
            .playback
            .recording
            .as_ref()
            .map_or(self.posing.wrist, |(_, r)| r.wrist_at(self.playback.time_s));
        w.pose()
    }

    /// Link poses in the cloud frame now.
    pub fn link_poses(&self) -> Vec<Pose> {
        let wrist = self.wrist();
        let robot = &self.model.robot;
        let joint_recording = self
            .playback
            .recording
            .as_ref()
            .is_some_and(|(_, r)| r.is_joint_recording());
        let values = match &self.model.map {
            Some(map) if !joint_recording => map
                .joint_values(robot, &self.actuators_rad(), ActuatorUnits::Rad)
                .unwrap_or_default(),
            _ => {
                let mut values = JointValues::zero();
                for (&j, &q) in self.model.joints.iter().zip(&self.joints_now()) {
                    // Values are kept within limits; a stale one stays at 0.
                    let _ = values.set(robot, &robot.joints[j].name, q);
                }
                values
            }
        };
        forward(robot, &values)
            .into_iter()
            .map(|p| wrist * p)
            .collect()
    }

    /// Box around the hand's links now, cloud frame, with a margin for their thickness.
    pub fn bounds(&self) -> Option<([f32; 3], [f32; 3])> {
        let poses = self.link_poses();
        if poses.is_empty() {
            return None;
        }
        let mut min = [f32::INFINITY; 3];
        let mut max = [f32::NEG_INFINITY; 3];
        for p in &poses {
            for k in 0..3 {
                min[k] = min[k].min(p.translation[k] as f32 - 0.03);
                max[k] = max[k].max(p.translation[k] as f32 + 0.03);
            }
        }
        Some((min, max))
    }

    /// How far the hand reaches from the wrist now, metres.
    pub fn reach_m(&self) -> f64 {
        let wrist = self.wrist().translation;
        self.link_poses()
            .iter()
            .map(|p| {
                (0..3)
                    .map(|k| (p.translation[k] - wrist[k]).powi(2))
                    .sum::<f64>()
                    .sqrt()
            })
            .fold(0.0, f64::max)
    }

    /// Each tip's label and position in the cloud frame now.
    pub fn tips_cloud(&self) -> Vec<(String, [f64; 3])> {
        let poses = self.link_poses();
        self.model
            .tips
            .iter()
            .map(|t| (t.label(&self.model.robot), poses[t.link].translation))
            .collect()
    }

    /// What the hand's triangles depend on: the pose, the model and the see-through option.
    pub fn mesh_key(&self) -> u64 {
        use std::hash::{Hash, Hasher};
        let wrist = self.wrist();
        let mut h = std::collections::hash_map::DefaultHasher::new();
        for a in self.actuators_rad().iter().chain(&self.joints_now()) {
            a.to_bits().hash(&mut h);
        }
        for r in wrist.rotation.iter().flatten().chain(&wrist.translation) {
            r.to_bits().hash(&mut h);
        }
        self.playback.generation.hash(&mut h);
        self.display.translucent.hash(&mut h);
        h.finish()
    }

    /// The triangles of the hand now, in the cloud frame (a few thousand vertices).
    pub fn mesh_vertices(&self) -> Vec<MeshVertex> {
        let poses = self.link_poses();
        let mut out = Vec::new();
        let alpha = if self.display.translucent {
            theme::HAND_TRANSLUCENT_ALPHA
        } else {
            255
        };
        let drawable = |g: &Geometry| match &g.shape {
            Shape::Mesh { resolved, .. } => resolved
                .as_ref()
                .is_some_and(|p| self.model.meshes.get(p).is_some()),
            _ => true,
        };
        for (index, (link, pose)) in self.model.robot.links.iter().zip(&poses).enumerate() {
            let [r, g, b, _] = if self.model.tips.iter().any(|t| t.link == index) {
                theme::HAND_PAD
            } else if self.display.translucent {
                theme::HAND_GHOST
            } else {
                theme::HAND
            };
            let colour = [r, g, b, alpha];
            // The visuals when any of them can be drawn, else the collisions.
            let geometry: &[Geometry] = if link.visuals.iter().any(drawable) {
                &link.visuals
            } else {
                &link.collisions
            };
            let mut drawn = false;
            for g in geometry {
                drawn |= match &g.shape {
                    Shape::Mesh {
                        resolved: Some(path),
                        scale,
                        ..
                    } => match self.model.meshes.get(path) {
                        Some(mesh) => {
                            triangles(&mut out, *pose * g.origin, mesh, *scale, colour);
                            true
                        }
                        None => false,
                    },
                    shape => tessellate(&mut out, *pose * g.origin, shape, colour),
                };
            }
            // Links whose meshes are missing and that have no primitives: a small placeholder.
            if !drawn
                && link
                    .visuals
                    .iter()
                    .chain(&link.collisions)
                    .any(|g| matches!(g.shape, Shape::Mesh { .. }))
            {
                tessellate(
                    &mut out,
                    *pose,
                    &Shape::Sphere { radius_m: 0.004 },
                    theme::HAND_PLACEHOLDER,
                );
            }
        }
        out
    }

    /// Starts the contact search when the recording or the cloud changed.
    pub fn update_contacts(
        &mut self,
        cloud: &Arc<PointCloud>,
        cloud_id: u64,
        waker: impl FnOnce() + Send + 'static,
    ) {
        let Some((_, recording)) = &self.playback.recording else {
            return;
        };
        let key = cloud_id.wrapping_mul(1_000_003) ^ self.playback.generation;
        if let Some((job, k)) = &self.contacts.job {
            if *k != key {
                job.cancel();
                self.contacts.job = None;
            } else if let Some(outcome) = job.poll() {
                self.contacts.job = None;
                self.contacts.computed_for = Some(key);
                self.contacts.generation += 1;
                (self.contacts.found, self.contacts.misses) = match outcome {
                    crate::jobs::JobOutcome::Done(found) => found,
                    _ => (Vec::new(), Vec::new()),
                };
                return;
            } else {
                return;
            }
        }
        if self.contacts.computed_for == Some(key) {
            return;
        }
        let (cloud, model, recording) =
            (cloud.clone(), self.model.robot.clone(), recording.clone());
        let pads = contacts::pads_for(&model, &self.model.tips);
        let job = Job::spawn(
            "finding contacts",
            move |_| {
                let search =
                    Neighbourhoods::build(cloud.positions(), 32).map_err(|e| e.to_string())?;
                let object = Object::geometric(&cloud, &search);
                contacts_of(&model, &pads, &cloud, &search, &object, &recording)
            },
            waker,
        );
        self.contacts.job = Some((job, key));
    }

    /// Takes what the live link read, mirrors it, and collects the contacts of the newest pose
    /// (found by the session's worker against `cloud`). `Err` when the live recording failed.
    pub fn update_live(
        &mut self,
        cloud: Option<(&Arc<PointCloud>, u64)>,
        waker: impl Fn() + Send + 'static,
    ) -> Result<(), String> {
        let Some(live) = self.live.as_mut() else {
            return Ok(());
        };
        let polled = live.poll();
        if let (Some((cloud, cloud_id)), Some(map)) = (cloud, &self.model.map) {
            let found = live.contacts(
                &self.model.robot,
                map,
                &self.model.tips,
                cloud,
                cloud_id,
                self.posing.wrist,
                waker,
            );
            match found {
                Some(Ok((found, misses))) => {
                    self.contacts.found = found;
                    self.contacts.misses = misses;
                    self.contacts.generation += 1;
                }
                Some(Err(_)) => self.contacts.clear(),
                None => {}
            }
        }
        polled
    }

    /// Readouts of the contacts with the current features and labels (cheap: the patches are small).
    pub fn readouts(
        &self,
        cloud: &PointCloud,
        measured: contacts::Measured<'_>,
    ) -> Vec<(String, f64, Readout)> {
        let params = ContactParams::default();
        self.contacts
            .found
            .iter()
            .map(|c| {
                let r = contacts::readout_mapped(
                    cloud,
                    measured,
                    c.contact.point_index,
                    c.pad_cloud,
                    &params,
                    &c.near,
                );
                (c.contact.tip.clone(), c.contact.time_s, r)
            })
            .collect()
    }
}

/// The contacts of `pads` along `recording` against `object` (the cloud and its KD tree), each
/// with the points within the readout's reach and the pad's centre at first contact.
pub fn contacts_of(
    model: &RobotModel,
    pads: &[contacts::Pad],
    cloud: &PointCloud,
    search: &Neighbourhoods<'_>,
    object: &Object<'_>,
    recording: &Recording,
) -> Result<ContactSearch, String> {
    let params = ContactParams::default();
    let outcome = contacts::search_contacts(model, recording, object, &params, pads)
        .map_err(|e| e.to_string())?;
    let reach = contacts::readout_reach_m(&params);
    let drive = Drive::for_recording(model, recording).map_err(|e| e.to_string())?;
    let found = outcome
        .contacts
        .into_iter()
        .map(|contact| {
            let mut near = Vec::new();
            search.for_each_within(cloud.positions()[contact.point_index], reach, |j, _| {
                near.push(j)
            });
            let values = recording.channels_at(contact.time_s);
            let wrist = recording.wrist_at(contact.time_s).pose();
            let pad_cloud =
                pads.iter()
                    .find(|p| p.label == contact.tip)
                    .and_then(|p| {
                        let v = drive
                            .joint_values_clamped(model, &values, recording.metadata.units)
                            .ok()?;
                        Some(wrist.transform_point(
                            forward(model, &v)[p.link].transform_point(p.centre_link),
                        ))
                    })
                    .unwrap_or(contact.point_cloud);
            FoundContact {
                contact,
                pad_cloud,
                near,
            }
        })
        .collect();
    Ok((found, outcome.misses))
}

/// Segments around a circle.
const SEG: usize = 16;

fn ring(k: usize) -> (f32, f32) {
    let a = k as f32 / SEG as f32 * std::f32::consts::TAU;
    (a.cos(), a.sin())
}

/// Triangles of a sphere, as (position, normal) triples in the shape's frame.
fn sphere(local: &mut Vec<(Vec3, Vec3)>, centre: Vec3, radius: f32) {
    let rows = 8;
    let at = |i: usize, k: usize| {
        let phi = i as f32 / rows as f32 * std::f32::consts::PI;
        let (c, s) = ring(k);
        let n = Vec3::new(phi.sin() * c, phi.cos(), phi.sin() * s);
        (centre + n * radius, n)
    };
    for i in 0..rows {
        for k in 0..SEG {
            local.extend([
                at(i, k),
                at(i + 1, k),
                at(i + 1, k + 1),
                at(i, k),
                at(i + 1, k + 1),
                at(i, k + 1),
            ]);
        }
    }
}

/// Appends a mesh file's triangles, scaled then placed at `pose`, with flat normals.
fn triangles(
    out: &mut Vec<MeshVertex>,
    pose: Pose,
    mesh: &TriangleMesh,
    scale: [f64; 3],
    colour: [u8; 4],
) {
    let (rot, t) = pose_f32(pose);
    let s = Vec3::new(scale[0] as f32, scale[1] as f32, scale[2] as f32);
    out.reserve(mesh.triangles.len() * 3);
    for tri in &mesh.triangles {
        let [a, b, c] = tri.map(|i| rot * (Vec3::from(mesh.positions_m[i as usize]) * s) + t);
        let n = (b - a).cross(c - a).normalize_or_zero();
        for p in [a, b, c] {
            out.push(MeshVertex {
                position: p.to_array(),
                normal: n.to_array(),
                colour,
            });
        }
    }
}

fn pose_f32(pose: Pose) -> (Mat3, Vec3) {
    let r = pose.rotation;
    let rot = Mat3::from_cols(
        Vec3::new(r[0][0] as f32, r[1][0] as f32, r[2][0] as f32),
        Vec3::new(r[0][1] as f32, r[1][1] as f32, r[2][1] as f32),
        Vec3::new(r[0][2] as f32, r[1][2] as f32, r[2][2] as f32),
    );
    let t = Vec3::new(
        pose.translation[0] as f32,
        pose.translation[1] as f32,
        pose.translation[2] as f32,
    );
    (rot, t)
}

/// Appends the triangles of a primitive at `pose`; false for meshes (drawn by [`triangles`]).
fn tessellate(out: &mut Vec<MeshVertex>, pose: Pose, shape: &Shape, colour: [u8; 4]) -> bool {
    let mut local: Vec<(Vec3, Vec3)> = Vec::new();
    match *shape {
        Shape::Sphere { radius_m } => sphere(&mut local, Vec3::ZERO, radius_m as f32),
        Shape::Box { size_m } => {
            let h = Vec3::new(size_m[0] as f32, size_m[1] as f32, size_m[2] as f32) / 2.0;
            for axis in 0..3 {
                for sign in [-1.0f32, 1.0] {
                    let mut n = Vec3::ZERO;
                    n[axis] = sign;
                    let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
                    let corner = |a: f32, b: f32| {
                        let mut p = n * h;
                        p[u] = a * h[u];
                        p[v] = b * h[v];
                        (p, n)
                    };
                    local.extend([
                        corner(-1.0, -1.0),
                        corner(1.0, -1.0),
                        corner(1.0, 1.0),
                        corner(-1.0, -1.0),
                        corner(1.0, 1.0),
                        corner(-1.0, 1.0),
                    ]);
                }
            }
        }
        Shape::Cylinder { radius_m, length_m } | Shape::Capsule { radius_m, length_m } => {
            let (rad, half) = (radius_m as f32, length_m as f32 / 2.0);
            for k in 0..SEG {
                let ((c0, s0), (c1, s1)) = (ring(k), ring(k + 1));
                let (n0, n1) = (Vec3::new(c0, s0, 0.0), Vec3::new(c1, s1, 0.0));
                let p = |n: Vec3, z: f32| (n * rad + Vec3::Z * z, n);
                local.extend([
                    p(n0, -half),
                    p(n1, -half),
                    p(n1, half),
                    p(n0, -half),
                    p(n1, half),
                    p(n0, half),
                ]);
                for (z, nz) in [(half, Vec3::Z), (-half, -Vec3::Z)] {
                    local.extend([
                        (Vec3::Z * z, nz),
                        (n0 * rad + Vec3::Z * z, nz),
                        (n1 * rad + Vec3::Z * z, nz),
                    ]);
                }
            }
            if matches!(shape, Shape::Capsule { .. }) {
                sphere(&mut local, Vec3::Z * half, rad);
                sphere(&mut local, -Vec3::Z * half, rad);
            }
        }
        Shape::Mesh { .. } => return false,
    }
    let (rot, t) = pose_f32(pose);
    out.extend(local.into_iter().map(|(p, n)| MeshVertex {
        position: (rot * p + t).to_array(),
        normal: (rot * n).to_array(),
        colour,
    }));
    true
}
