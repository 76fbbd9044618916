//! The app's live mode against the simulated hand: mirroring, contacts and readouts, faults,
//! out-of-range values, and recording that opens for playback.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use tactile_core::hand::recording::Recording;
use tactile_core::hand::{ActuatorMap, ActuatorUnits};
use tactile_core::live::{Faults, LinkState, Motion, ReadMode, SimConfig, SimHand};
use tactile_workbench::Workbench;

mod common;

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path)
}

fn map() -> ActuatorMap {
    let model =
        tactile_core::hand::bundled::rh8d(tactile_core::hand::recording::HandSide::Right).unwrap();
    ActuatorMap::for_model(&model).unwrap()
}

/// The sample 3-finger grasp of the hand-sized cup, as the hand would report it.
fn grasp() -> (Recording, Motion) {
    let r = Recording::load(&repo("assets/recordings/hand_cup_3_fingers.csv")).unwrap();
    let motion = Motion::from_recording(&r, &map(), true).unwrap();
    (r, motion)
}

/// Holds the grasp's last pose.
fn held(motion: &Motion) -> Motion {
    Motion {
        rows: vec![(0.0, motion.rows.last().unwrap().1)],
        looping: false,
    }
}

fn sim(dir: &Path, motion: Motion, faults: Faults) -> SimHand {
    SimHand::start(SimConfig {
        link: dir.join("hand"),
        ids: std::array::from_fn(|k| 31 + k as u8),
        board_id: Some(30),
        protocol: tactile_core::live::Protocol::V1,
        motion,
        faults,
    })
    .unwrap()
}

/// Steps frames until `done` holds (at most 10 s).
fn until(h: &mut Harness<'static, Workbench>, what: &str, done: impl Fn(&Workbench) -> bool) {
    let t = Instant::now();
    while !done(h.state()) {
        assert!(
            t.elapsed() < Duration::from_secs(10),
            "timed out waiting for {what}"
        );
        h.step();
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// The workbench on the hand-sized cup, the hand at the sample grasp's wrist pose, connected
/// through the panel to the simulated hand at `dir/hand`.
fn connected(
    dir: &Path,
    wrist: tactile_core::hand::recording::WristPose,
) -> Harness<'static, Workbench> {
    let (mut h, _) = common::harness(
        |b| b.open_demo_scene(tactile_core::demo::DemoKind::HandCup),
        false,
    );
    h.state_mut().hand.as_mut().unwrap().posing.wrist = wrist;
    h.state_mut().panels.hand.live_port = dir.join("hand").display().to_string();
    h.get_by_label("Connect").click();
    h.step();
    until(&mut h, "a sample", |b| {
        b.hand
            .as_ref()
            .unwrap()
            .live
            .as_ref()
            .is_some_and(|l| l.latest.is_some())
    });
    h
}

/// Steps frames until the live recording holds `n` samples.
fn until_recorded(h: &mut Harness<'static, Workbench>, n: usize) {
    until(h, "samples recorded", |b| {
        b.hand
            .as_ref()
            .and_then(|h| h.live.as_ref())
            .and_then(|l| l.recording.as_ref())
            .is_some_and(|r| r.samples() >= n)
    });
}

fn session(b: &Workbench) -> &tactile_workbench::live::LiveSession {
    b.hand.as_ref().unwrap().live.as_ref().unwrap()
}

fn state(b: &Workbench) -> LinkState {
    session(b).status.state.clone()
}

#[test]
fn the_hand_mirrors_the_simulated_one_with_its_contacts_and_readouts() {
    let dir = tempfile::tempdir().unwrap();
    let (recording, motion) = grasp();
    let held = held(&motion);
    let _hand = sim(dir.path(), held.clone(), Faults::default());
    let mut h = connected(dir.path(), recording.metadata.t_cloud_wrist);
    until(&mut h, "the contacts", |b| {
        b.hand.as_ref().unwrap().contacts.generation > 0 && !b.busy()
    });
    let bench = h.state();
    assert_eq!(state(bench), LinkState::Connected(ReadMode::Sync));
    let hand = bench.hand.as_ref().unwrap();
    // The model's actuators are the reported ticks, converted.
    let map = map();
    let ticks = held.rows[0].1;
    let rad = hand.actuators_rad();
    for k in 0..8 {
        let want = map
            .to_joint(k, f64::from(ticks[k]), ActuatorUnits::Ticks)
            .unwrap();
        assert!(
            (rad[k] - want).abs() < 1e-12,
            "actuator {k}: {} vs {want}",
            rad[k]
        );
    }
    // The contacts are the core's for that pose: the fingers the grasp closed touch.
    let mut pose = recording.clone();
    pose.metadata.units = ActuatorUnits::Ticks;
    pose.samples = vec![tactile_core::hand::recording::Sample {
        time_s: 0.0,
        actuators: ticks.map(f64::from),
        wrist: None,
        ..recording.samples[0].clone()
    }];
    let cloud = tactile_core::demo::DemoKind::HandCup.cloud();
    let search = tactile_core::texture::Neighbourhoods::build(cloud.positions(), 32).unwrap();
    let object = tactile_core::hand::contacts::Object::geometric(&cloud, &search);
    let want = tactile_core::hand::contacts::find_contacts(
        &hand.model.robot,
        &pose,
        &object,
        &Default::default(),
    )
    .unwrap();
    let tips = |v: Vec<String>| {
        let mut v = v;
        v.sort();
        v
    };
    let touching = tips(
        hand.contacts
            .found
            .iter()
            .map(|c| c.contact.tip.clone())
            .collect(),
    );
    assert_eq!(touching, tips(want.iter().map(|c| c.tip.clone()).collect()));
    assert!(touching.contains(&"index".to_owned()) && touching.contains(&"middle".to_owned()));
    h.run_steps(2);
    // The panel says so: state, rate, and each finger's readout.
    h.get_by_label("connected (sync read)");
    h.get_by_label("index: touching");
    h.get_by_label("Disconnect").click_accesskit();
    h.run_steps(2);
    let hand = h.state().hand.as_ref().unwrap();
    assert!(hand.live.is_none());
    // The hand stays where the real one last was.
    assert_eq!(hand.posing.actuators_rad, rad);
}

#[test]
fn a_silent_hand_is_reported_lost_then_mirrored_again_and_corrupt_packets_are_counted() {
    let dir = tempfile::tempdir().unwrap();
    let (recording, motion) = grasp();
    let _hand = sim(
        dir.path(),
        motion.clone(),
        Faults {
            silent_from_s: Some(1.0),
            silent_for_s: Some(1.5),
            corrupt_every: Some(25),
            ..Faults::default()
        },
    );
    let mut h = connected(dir.path(), recording.metadata.t_cloud_wrist);
    until(&mut h, "the link to be lost", |b| {
        state(b) == LinkState::Lost
    });
    h.step();
    h.get_by_label("lost, connecting again");
    let live = h.state().hand.as_ref().unwrap().live.as_ref().unwrap();
    assert!(
        live.status
            .last_error
            .as_deref()
            .unwrap()
            .contains("no answer")
    );
    until(&mut h, "the link to be back", |b| {
        matches!(state(b), LinkState::Connected(_))
            && session(b).latest.is_some_and(|s| s.time_s > 2.5)
    });
    until(&mut h, "a corrupt packet", |b| session(b).status.errors > 0);
    // Every value shown is one the hand sent.
    let live = h.state().hand.as_ref().unwrap().live.as_ref().unwrap();
    for (_, ticks) in &live.history {
        assert!(
            (0..8).all(|k| motion.rows.iter().any(|(_, r)| u32::from(r[k]) == ticks[k])),
            "{ticks:?} was not sent"
        );
    }
}

#[test]
fn values_outside_the_model_are_shown_as_such_and_recorded_as_reported() {
    let dir = tempfile::tempdir().unwrap();
    let (recording, motion) = grasp();
    let mut out_of_range = held(&motion);
    out_of_range.rows[0].1[3] = 4200;
    let _hand = sim(dir.path(), out_of_range, Faults::default());
    let mut h = connected(dir.path(), recording.metadata.t_cloud_wrist);
    h.run_steps(2);
    h.get_by_label("4200 ticks · 0.785 rad · out of range");
    // Drawn at the limit.
    let rad = h.state().hand.as_ref().unwrap().actuators_rad();
    assert!((rad[3] - map().actuators[3].limits.1).abs() < 1e-12);

    // Record, then stop: the file holds the raw values and opens for playback.
    let out = dir.path().join("live.csv");
    h.state_mut().panels.hand.live_record_path = out.display().to_string();
    h.get_by_label("Record").click_accesskit();
    h.run_steps(2);
    assert!(h.state().errors.is_empty(), "{:?}", h.state().errors);
    until_recorded(&mut h, 30);
    assert!(tactile_core::live::record::partial_path(&out).exists());
    h.get_by_label("Stop and play").click_accesskit();
    h.step();
    h.step();
    let bench = h.state();
    let saved = Recording::load(&out).unwrap();
    assert_eq!(saved.metadata.units, ActuatorUnits::Ticks);
    assert_eq!(saved.metadata.cloud, "hand-cup.ply");
    assert_eq!(
        saved.metadata.t_cloud_wrist,
        recording.metadata.t_cloud_wrist
    );
    assert!(saved.samples.iter().all(|s| s.actuators[3] == 4200.0));
    assert!(bench.hand.as_ref().unwrap().live.is_none());
    // Played on the model, the value outside its range is an error naming it, as for any file.
    assert_eq!(bench.errors.len(), 1, "{:?}", bench.errors);
    assert!(
        bench.errors[0]
            .message
            .contains("4200 ticks is outside 0..4095")
    );
}

#[test]
fn a_live_recording_opens_for_playback_when_stopped() {
    let dir = tempfile::tempdir().unwrap();
    let (recording, motion) = grasp();
    let _hand = sim(dir.path(), motion, Faults::default());
    let mut h = connected(dir.path(), recording.metadata.t_cloud_wrist);
    let out = dir.path().join("grasp.csv");
    h.state_mut().panels.hand.live_record_path = out.display().to_string();
    h.get_by_label("Record").click_accesskit();
    h.run_steps(2);
    until_recorded(&mut h, 50);
    h.get_by_label("Stop and play").click_accesskit();
    h.run_steps(2);
    let bench = h.state();
    assert!(bench.errors.is_empty(), "{:?}", bench.errors);
    let saved = Recording::load(&out).unwrap();
    assert!(saved.samples.len() >= 50);
    assert!(saved.samples.windows(2).all(|w| w[1].time_s > w[0].time_s));
    let hand = bench.hand.as_ref().unwrap();
    assert!(hand.live.is_none());
    assert_eq!(
        hand.playback.recording.as_ref().map(|(p, _)| p.clone()),
        Some(out)
    );
}
