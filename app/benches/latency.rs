//! Latency of the live preview on a real RealSense frame: from a radius change, or a
//! threshold change, to the frame that shows its result, through the workbench's own jobs and
//! frame loop (a kittest harness; frames are not rasterised, so this is the CPU side only).
//!
//!     cargo bench -p tactile-workbench --bench latency
//!
//! Prints the median and the spread of several changes per radius. The first computation of a
//! cloud builds its index; every later radius change reuses it. Then the CPU time of idle
//! frames and of threshold changes on cup0226_raw, the demo scene and a million-point sheet:
//! frames that did O(N) work would grow with the cloud. Last, the live hand: from a sample's
//! read off the (simulated) bus to the frame that draws it, with the contacts of every pose
//! found against cup0226_raw.
#![allow(clippy::expect_used, clippy::unwrap_used)] // a benchmark that cannot run should stop loudly

use std::path::Path;
use std::time::{Duration, Instant};

use egui_kittest::Harness;
use tactile_workbench::Workbench;
use tactile_workbench::settings::Settings;

/// A display's frame period: the app repaints at most this often while a job runs.
const FRAME: Duration = Duration::from_micros(16_667);

/// Steps frames at 60 Hz until the active document shows features at `radius_m`; returns the
/// time from the change to that frame.
fn until_shown(h: &mut Harness<'static, Workbench>, radius_m: f64) -> Duration {
    let started = Instant::now();
    loop {
        let frame = Instant::now();
        h.step();
        // The first call waits for the cloud to load as well.
        let shown = h.state().active_document().is_some_and(|doc| {
            doc.computed
                .as_ref()
                .is_some_and(|c| c.key.radius_m == radius_m)
        });
        if shown {
            return started.elapsed();
        }
        assert!(
            started.elapsed() < Duration::from_secs(120),
            "no result at {radius_m}"
        );
        // Frames are paced like a display's (a frame loop without pause would take a core
        // from the computation on this 2-core machine).
        std::thread::sleep(FRAME.saturating_sub(frame.elapsed()));
    }
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// Median, minimum and maximum (sorts `v`, which must not be empty).
fn spread(v: &mut [f64]) -> (f64, f64, f64) {
    v.sort_by(f64::total_cmp);
    (v[v.len() / 2], v[0], v[v.len() - 1])
}

fn main() {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/seed-clouds/cup0226_raw.pcd");
    if !path.exists() {
        println!("radius changes skipped: {} is absent", path.display());
        scale();
        return;
    }
    let mut bench = Workbench::new(Settings::default(), "latency bench".to_owned());
    bench.settings.radius_m = 0.05;
    bench.open_path(&path);
    let mut h = harness(bench);
    let first = until_shown(&mut h, 0.05);
    println!(
        "cup0226_raw.pcd, {} points; first result at r = 0.05 (load, index, features): {:.0} ms",
        h.state().active_document().unwrap().cloud.len(),
        ms(first)
    );
    println!(
        "| radius m | median ms | min ms | max ms | changes | job ms | of which features ms |"
    );
    println!("|---|---|---|---|---|---|---|");
    for radius_m in [0.005, 0.01, 0.02, 0.03, 0.05] {
        let mut times = Vec::new();
        let mut jobs = Vec::new();
        for _ in 0..5 {
            // Away and back, so that every change is a real recomputation.
            h.state_mut().settings.radius_m = radius_m + 0.001;
            until_shown(&mut h, radius_m + 0.001);
            h.state_mut().settings.radius_m = radius_m;
            times.push(ms(until_shown(&mut h, radius_m)));
            let doc = h.state().active_document().unwrap();
            let c = doc.computed.as_ref().unwrap();
            jobs.push((c.total_s * 1e3, c.features.features_s * 1e3));
        }
        jobs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (job_ms, features_ms) = jobs[jobs.len() / 2];
        let (median, min, max) = spread(&mut times);
        println!(
            "| {radius_m} | {median:.0} | {min:.0} | {max:.0} | {} | {job_ms:.0} | {features_ms:.0} |",
            times.len()
        );
    }
    frame_costs(h, "cup0226_raw.pcd");
    scale();
    live(&path);
}

/// Frames paced at 60 Hz for five seconds while the simulated hand moves through its built-in
/// grasp at 100 samples a second, the hand placed in front of cup0226_raw: how long after its
/// read each frame's newest sample was taken into the frame, against the frame period.
fn live(path: &Path) {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let model = tactile_core::hand::bundled::rh8d(tactile_core::hand::recording::HandSide::Right)
        .expect("the bundled hand");
    let map = tactile_core::hand::ActuatorMap::for_model(&model).expect("an RH8D");
    let _sim = tactile_core::live::SimHand::start(tactile_core::live::SimConfig {
        link: dir.path().join("hand"),
        ids: std::array::from_fn(|k| 31 + k as u8),
        board_id: Some(30),
        protocol: tactile_core::live::Protocol::V1,
        motion: tactile_core::live::Motion::built_in(&map),
        faults: Default::default(),
    })
    .expect("the simulated hand");
    let mut bench = Workbench::new(Settings::default(), "latency bench".to_owned());
    bench.settings.radius_m = 0.01;
    bench.open_path(path);
    let mut h = harness(bench);
    until_shown(&mut h, 0.01);
    let port = dir.path().join("hand").display().to_string();
    let hand = h.state_mut().hand.as_mut().expect("the hand");
    hand.apply(tactile_workbench::command::HandCommand::LiveConnect(port));
    h.state_mut().place_hand_in_front();
    let started = Instant::now();
    let mut frames = 0u32;
    let mut with_contacts = 0u32;
    let mut generation = 0;
    while started.elapsed() < Duration::from_secs(5) {
        let frame = Instant::now();
        h.step();
        frames += 1;
        let contacts = &h.state().hand.as_ref().expect("the hand").contacts;
        if contacts.generation != generation {
            generation = contacts.generation;
            with_contacts += 1;
        }
        std::thread::sleep(FRAME.saturating_sub(frame.elapsed()));
    }
    let period_ms = ms(started.elapsed()) / f64::from(frames);
    let live = h
        .state()
        .hand
        .as_ref()
        .and_then(|h| h.live.as_ref())
        .expect("the live session");
    let l = live.latency;
    println!(
        "live hand on cup0226_raw: {} samples read ({:.0} a second), {frames} frames of {period_ms:.1} ms; \
         read to frame: mean {:.1} ms ({:.2} frame periods), max {:.1} ms, over {} samples taken into frames; \
         {with_contacts} frames brought new contacts",
        live.status.samples,
        live.status.rate_hz,
        l.mean_ms,
        l.mean_ms / period_ms,
        l.max_ms,
        l.frames
    );
}

/// Idle frames and threshold changes on the demo scene and on a million-point sheet: an idle
/// frame that did O(N) work would cost ~30 times more on the sheet.
fn scale() {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let sheet = dir.path().join("sheet.ply");
    tactile_core::io::save(&tactile_core::demo::wavy_sheet(1000, 0.001), &sheet)
        .expect("the sheet saved");
    for (name, path) in [("demo scene", None), ("1000 × 1000 sheet", Some(sheet))] {
        let mut bench = Workbench::new(Settings::default(), "latency bench".to_owned());
        match &path {
            Some(p) => {
                bench.settings.radius_m = 0.0018;
                bench.open_path(p);
            }
            None => bench.open_demo(),
        }
        let radius_m = bench.settings.radius_m;
        let mut h = harness(bench);
        until_shown(&mut h, radius_m);
        frame_costs(h, name);
    }
}

/// The CPU time of idle frames and of the frame that applies a threshold change.
fn frame_costs(mut h: Harness<'static, Workbench>, name: &str) {
    let points = h.state().active_document().unwrap().cloud.len();
    let mut idle = Vec::new();
    for _ in 0..31 {
        let t = Instant::now();
        h.step();
        idle.push(ms(t.elapsed()));
    }
    let (idle_median, idle_min, idle_max) = spread(&mut idle);
    // A threshold change is applied within the frame that makes it.
    let mut frames = Vec::new();
    for k in 0..21 {
        let threshold = 0.1 + 0.01 * f64::from(k);
        h.state_mut().settings.normal_threshold = threshold;
        let t = Instant::now();
        h.step();
        frames.push(ms(t.elapsed()));
        let doc = h.state().active_document().unwrap();
        assert!(
            doc.labels
                .as_ref()
                .is_some_and(|l| l.thresholds.normal == threshold),
            "labels after a threshold change"
        );
    }
    let (median, min, max) = spread(&mut frames);
    println!(
        "{name}, {points} points: idle frame median {idle_median:.2} ms (min {idle_min:.2}, max {idle_max:.2}); \
         threshold change, the frame that applies it: median {median:.1} ms (min {min:.1}, max {max:.1}, {} changes)",
        frames.len()
    );
}

/// The workbench in a harness of the tests' size (frames not rasterised).
fn harness(bench: Workbench) -> Harness<'static, Workbench> {
    Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .with_render_every_step(false)
        .build_ui_state(|ui, bench: &mut Workbench| bench.ui(ui), bench)
}
