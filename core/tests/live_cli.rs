#![allow(clippy::unwrap_used, clippy::expect_used)]
//! `tactile live` against `tactile sim-hand`: what is recorded, how fast, and what a kill leaves.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use tactile_core::hand::recording::Recording;

fn tactile() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tactile"))
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A recording in ticks whose rows are all distinct: 3 s at 100 rows a second.
fn ramp(dir: &Path) -> (std::path::PathBuf, Recording) {
    let mut text = String::from(
        "# tactile-recording: 1\n# units: ticks\n# hand: right\n# cloud: ramp\n# fingers: 5\ntime_s,31,32,33,34,35,36,37,38\n",
    );
    for i in 0..300 {
        let row: Vec<String> = (0..8).map(|k| (1000 + i * 8 + k).to_string()).collect();
        text.push_str(&format!("{},{}\n", f64::from(i) * 0.01, row.join(",")));
    }
    let path = dir.join("ramp.csv");
    std::fs::write(&path, text).unwrap();
    let r = Recording::load(&path).unwrap();
    (path, r)
}

/// Starts `tactile sim-hand` with `extra` arguments and waits for its link.
fn sim_hand(dir: &Path, recording: &Path, extra: &[&str]) -> (Child, std::path::PathBuf) {
    let link = dir.join("hand");
    let child = tactile()
        .args([
            "sim-hand",
            "--link",
            s(&link),
            "--recording",
            s(recording),
            "--seconds",
            "20",
        ])
        .args(extra)
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let until = Instant::now() + Duration::from_secs(10);
    while std::fs::read_link(&link).is_err() {
        assert!(Instant::now() < until, "sim-hand made no link");
        std::thread::sleep(Duration::from_millis(20));
    }
    (child, link)
}

/// Runs `tactile live` on `link` for `seconds`, recording to `out`, then stops the simulator.
fn live_for(link: &Path, seconds: &str, out: &Path, sim: &mut Child) -> std::process::Output {
    let done = tactile()
        .args([
            "live",
            "--port",
            s(link),
            "--seconds",
            seconds,
            "--record",
            s(out),
        ])
        .output()
        .unwrap();
    let _ = sim.kill();
    let _ = sim.wait();
    done
}

/// Every value is one its actuator reported.
fn row_served(source: &Recording, values: &[f64; 8]) -> bool {
    (0..8).all(|k| source.samples.iter().any(|s| s.actuators[k] == values[k]))
}

fn sample_rate(r: &Recording) -> f64 {
    let n = r.samples.len();
    (n - 1) as f64 / (r.samples[n - 1].time_s - r.samples[0].time_s)
}

#[test]
fn live_records_every_value_as_the_hand_reported_it_at_50_hz_or_more() {
    let dir = tempfile::tempdir().unwrap();
    let (ramp_path, source) = ramp(dir.path());
    let (mut sim, link) = sim_hand(dir.path(), &ramp_path, &[]);
    let out = dir.path().join("live.csv");
    let done = live_for(&link, "2", &out, &mut sim);
    let stdout = String::from_utf8_lossy(&done.stdout);
    let stderr = String::from_utf8_lossy(&done.stderr);
    assert!(done.status.success(), "{stdout}\n{stderr}");
    assert!(stderr.contains("connected: sync read"), "{stderr}");
    // Values printed as they arrive, bus ID by bus ID.
    assert!(
        stdout
            .lines()
            .any(|l| l.contains(" 31:") && l.contains(" 38:")),
        "{stdout}"
    );
    let r = Recording::load(&out).unwrap();
    assert!(!tactile_core::live::record::partial_path(&out).exists());
    assert_eq!(r.metadata.units, tactile_core::hand::ActuatorUnits::Ticks);
    assert!(
        sample_rate(&r) >= 50.0,
        "{} samples a second",
        sample_rate(&r)
    );
    assert!(r.samples.len() >= 60, "{} samples", r.samples.len());
    for s in &r.samples {
        assert!(
            row_served(&source, &s.actuators),
            "not served: {:?}",
            s.actuators
        );
    }
    assert!(r.samples.windows(2).all(|w| w[1].time_s > w[0].time_s));
}

#[test]
fn a_killed_live_leaves_a_readable_recording_and_a_stopped_one_a_finished_one() {
    let dir = tempfile::tempdir().unwrap();
    let (ramp_path, source) = ramp(dir.path());
    let (mut sim, link) = sim_hand(dir.path(), &ramp_path, &[]);
    let start = |out: &Path| {
        tactile()
            .args(["live", "--port", s(&link), "--record", s(out)])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap()
    };
    // Killed outright (SIGKILL): the partial file is a valid recording of all but the last second.
    let killed = dir.path().join("killed.csv");
    let mut live = start(&killed);
    std::thread::sleep(Duration::from_millis(3000));
    live.kill().unwrap();
    live.wait().unwrap();
    assert!(!killed.exists());
    let r = Recording::load(&tactile_core::live::record::partial_path(&killed)).unwrap();
    assert!(
        r.samples.len() >= 50,
        "{} samples survived",
        r.samples.len()
    );
    assert!(r.samples.iter().all(|s| row_served(&source, &s.actuators)));

    // Stopped (SIGTERM, as Ctrl+C's SIGINT): finished under its own name.
    let stopped = dir.path().join("stopped.csv");
    let mut live = start(&stopped);
    std::thread::sleep(Duration::from_millis(1500));
    let status = Command::new("kill")
        .args(["-TERM", &live.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    assert!(live.wait().unwrap().success());
    let r = Recording::load(&stopped).unwrap();
    assert!(!tactile_core::live::record::partial_path(&stopped).exists());
    assert!(r.samples.len() >= 20);
    let _ = sim.kill();
    let _ = sim.wait();
}

#[test]
fn live_says_when_the_hand_falls_silent_and_when_it_is_back() {
    let dir = tempfile::tempdir().unwrap();
    let (ramp_path, source) = ramp(dir.path());
    let (mut sim, link) = sim_hand(
        dir.path(),
        &ramp_path,
        &[
            "--silent-from",
            "1",
            "--silent-for",
            "1.5",
            "--corrupt-every",
            "40",
        ],
    );
    let out = dir.path().join("gappy.csv");
    let done = live_for(&link, "4", &out, &mut sim);
    let stderr = String::from_utf8_lossy(&done.stderr);
    assert!(done.status.success(), "{stderr}");
    assert!(stderr.contains("link lost (ID 3"), "{stderr}");
    assert_eq!(
        stderr.matches("connected: sync read").count(),
        2,
        "{stderr}"
    );
    let r = Recording::load(&out).unwrap();
    assert!(r.samples.iter().all(|s| row_served(&source, &s.actuators)));
    // A gap of about the silence in the recorded times.
    let gap = r
        .samples
        .windows(2)
        .map(|w| w[1].time_s - w[0].time_s)
        .fold(0.0, f64::max);
    assert!(gap > 1.2, "largest gap {gap} s");
}

#[test]
fn bad_live_arguments_are_refused_in_one_line() {
    let out = tactile()
        .args(["live", "--port", "/dev/null", "--protocol", "3"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--protocol must be 1 or 2, got 3"), "{err}");
    let out = tactile()
        .args(["live", "--port", "/dev/null", "--ids", "31,32"])
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("--ids needs 8 bus IDs, got 2"));
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("taken");
    std::fs::write(&file, "keep me").unwrap();
    let out = tactile()
        .args(["sim-hand", "--link", s(&file), "--seconds", "1"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("is not a symbolic link"));
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep me");
}
