//! The real `tactile-workbench` binary: headless `--screenshot` and a window under Xvfb.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

mod common;
use common::window::{Xvfb, private_runtime_dir, which};

const BIN: &str = env!("CARGO_BIN_EXE_tactile-workbench");

/// Pixels whose colour is close to `rgb`.
fn count_near(image: &image::RgbaImage, rgb: [u8; 3], tolerance: i32) -> usize {
    image
        .pixels()
        .filter(|p| (0..3).all(|k| (i32::from(p.0[k]) - i32::from(rgb[k])).abs() <= tolerance))
        .count()
}

#[test]
fn headless_screenshot_of_the_demo_shows_the_papers_colours() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo.png");
    let status = Command::new(BIN)
        .args(["--screenshot", out.to_str().unwrap(), "--size", "900x560"])
        .env("XDG_RUNTIME_DIR", private_runtime_dir(dir.path()))
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .status()
        .unwrap();
    assert!(status.success());
    let image = image::open(&out).unwrap().to_rgba8();
    assert_eq!(image.dimensions(), (900, 560));
    // The paper's green for non-texture points, and texture points between blue and cyan.
    let green = count_near(&image, [0, 170, 0], 40);
    let blue_cyan = image
        .pixels()
        .filter(|p| p.0[0] < 40 && p.0[2] > 180)
        .count();
    assert!(green > 5_000, "green pixels: {green}");
    assert!(blue_cyan > 300, "blue–cyan pixels: {blue_cyan}");
}

#[test]
fn headless_screenshot_of_a_corrupt_file_fails_with_its_name() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("half.ply");
    std::fs::write(&bad, b"ply\nformat binary_little_endian 1.0\nelement vertex 100\nproperty float x\nproperty float y\nproperty float z\nend_header\n\0\0").unwrap();
    let out = dir.path().join("never.png");
    let output = Command::new(BIN)
        .args(["--screenshot", out.to_str().unwrap(), bad.to_str().unwrap()])
        .env("XDG_RUNTIME_DIR", private_runtime_dir(dir.path()))
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("half.ply"), "{stderr}");
    assert!(!out.exists());
}

#[test]
fn bad_parameters_are_refused_not_clamped() {
    let output = Command::new(BIN)
        .args(["--screenshot", "x.png", "--normal-threshold", "1.5"])
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("normal threshold"), "{stderr}");
    for view in ["10,95", "10", "a,b"] {
        let output = Command::new(BIN)
            .args([
                "--screenshot",
                "x.png",
                "--fit-hand",
                &format!("--camera={view}"),
            ])
            .output()
            .unwrap();
        assert_eq!(output.status.code(), Some(2), "--camera={view}");
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(stderr.contains(&format!("view '{view}'")), "{stderr}");
    }
}

#[test]
fn the_window_opens_under_xvfb_renders_and_saves_a_screenshot() {
    let Ok(xvfb) = which("Xvfb") else {
        if std::env::var_os("CI").is_some() {
            panic!("Xvfb is missing in CI: .ci/run should have installed it");
        }
        eprintln!("skipped: Xvfb is not installed (CI installs it)");
        return;
    };
    let server = Xvfb::start(&xvfb, "1280x800x24").unwrap();
    let display = server.display;
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("window.png");
    let mut child = Command::new(BIN)
        .args([
            "--fresh",
            "--window-screenshot-and-exit",
            out.to_str().unwrap(),
        ])
        .env("DISPLAY", format!(":{display}"))
        .env_remove("WAYLAND_DISPLAY")
        .env("XDG_RUNTIME_DIR", private_runtime_dir(dir.path()))
        // Keep the test's saved settings away from the user's.
        .env("XDG_DATA_HOME", dir.path().join("data"))
        .env("HOME", dir.path())
        .spawn()
        .unwrap();
    let started = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if started.elapsed() > Duration::from_secs(240) {
            let _ = child.kill();
            panic!("the window did not produce its screenshot within 240 s");
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    drop(server);
    assert!(status.success(), "{status}");
    let image = image::open(&out).unwrap().to_rgba8();
    assert!(
        image.width() >= 800 && image.height() >= 500,
        "{:?}",
        image.dimensions()
    );
    let green = count_near(&image, [0, 170, 0], 40);
    assert!(
        green > 5_000,
        "the window's screenshot shows the cloud: {green} green pixels"
    );
}

#[test]
fn a_replay_records_to_an_animated_gif_and_png_frames() {
    let dir = tempfile::tempdir().unwrap();
    let gif = dir.path().join("replay.gif");
    let frames = dir.path().join("frames");
    let recording =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/recordings/demo_2_fingers.csv");
    let status = Command::new(BIN)
        .args([
            "--record",
            gif.to_str().unwrap(),
            "--recording",
            recording.to_str().unwrap(),
        ])
        .args([
            "--frames-dir",
            frames.to_str().unwrap(),
            "--record-frames",
            "4",
            "--size",
            "320x200",
        ])
        .args(["--view-only", "--fit-hand"])
        .env("XDG_RUNTIME_DIR", private_runtime_dir(dir.path()))
        .env_remove("DISPLAY")
        .status()
        .unwrap();
    assert!(status.success());
    let bytes = std::fs::read(&gif).unwrap();
    assert_eq!(&bytes[..6], b"GIF89a");
    // One graphic control extension per frame.
    assert_eq!(
        bytes
            .windows(3)
            .filter(|w| *w == [0x21, 0xf9, 0x04])
            .count(),
        4
    );
    let first = image::open(frames.join("frame_0000.png"))
        .unwrap()
        .to_rgba8();
    let last = image::open(frames.join("frame_0003.png"))
        .unwrap()
        .to_rgba8();
    assert_eq!(first.dimensions(), (320, 200));
    let changed = first
        .pixels()
        .zip(last.pixels())
        .filter(|(a, b)| a != b)
        .count();
    assert!(
        changed > 50,
        "the fingers move between the first and the last frame ({changed} pixels)"
    );

    // Without a recording there is nothing to replay.
    let output = Command::new(BIN)
        .args(["--record", gif.to_str().unwrap()])
        .env("XDG_RUNTIME_DIR", private_runtime_dir(dir.path()))
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&output.stderr).contains("no recording"));
}

#[test]
fn five_million_points_load_compute_and_render() {
    // A 2237 × 2237 grid (5 004 169 points, 1 mm apart) on a gentle wave, striped grey.
    let n = 2237usize;
    let mut points = Vec::with_capacity(n * n);
    let mut rgb = Vec::with_capacity(n * n);
    for i in 0..n {
        for j in 0..n {
            let (x, z) = (i as f32 * 0.001, j as f32 * 0.001);
            points.push([x, 0.01 * (x * 20.0).sin() * (z * 15.0).cos(), z]);
            let g = if (i / 8) % 2 == 0 { 200 } else { 60 };
            rgb.push([g, g, g]);
        }
    }
    let cloud = tactile_core::PointCloud::from_rgb(points, rgb, Default::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("five_million.ply");
    tactile_core::io::save(&cloud, &file).unwrap();
    drop(cloud);
    let out = dir.path().join("five_million.png");
    let output = Command::new(BIN)
        .args([
            "--screenshot",
            out.to_str().unwrap(),
            "--size",
            "640x400",
            file.to_str().unwrap(),
        ])
        .args(["--radius", "0.0015", "--colour-mode", "label"])
        .env("XDG_RUNTIME_DIR", private_runtime_dir(dir.path()))
        .env_remove("DISPLAY")
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let image = image::open(&out).unwrap().to_rgba8();
    // Label colours: texture (stripe edges) orange, the rest grey; both are on screen.
    let orange = count_near(&image, [255, 120, 40], 60);
    let grey = count_near(&image, [120, 124, 132], 30);
    assert!(
        orange > 200 && grey > 2_000,
        "orange {orange}, grey {grey} pixels"
    );
}
