//! The hostile-input corpus in `tests/hostile/` (written by its `generate.py`): every file under
//! `bad/` is refused with an error that names the file, without a panic, within a bounded time
//! and without allocating far beyond its size (the reader runs in a child process whose peak
//! memory is measured); every file under `edge/` loads and processes.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/hostile")
}

fn files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(files(&p));
        } else {
            out.push(p);
        }
    }
    out.sort();
    out
}

/// The `tactile` command that reads `path` with the right reader.
fn reader_args(path: &Path) -> Vec<String> {
    let s = path.display().to_string();
    let kind = path
        .parent()
        .unwrap()
        .file_name()
        .unwrap()
        .to_string_lossy()
        .into_owned();
    let parent_kind = path
        .parent()
        .and_then(Path::parent)
        .and_then(Path::file_name)
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    if parent_kind == "manifest" {
        let dir = path.parent().unwrap().display().to_string();
        return vec![
            "batch".into(),
            dir.clone(),
            "--out".into(),
            format!("{dir}/../../../../target/hostile-out"),
        ];
    }
    match kind.as_str() {
        "urdf" => vec!["fk".into(), "--urdf".into(), s],
        "recording" => vec!["localization".into(), "--recording".into(), s],
        // A variance threshold of 0, so that colourless files fail for what is wrong with them.
        _ => vec![
            "extract".into(),
            s,
            "--variance-threshold".into(),
            "0".into(),
            "--json".into(),
        ],
    }
}

/// Runs `tactile args` and returns (exit code, stderr, peak RSS in KiB, wall time).
fn run(args: &[String]) -> (Option<i32>, String, u64, Duration) {
    let started = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_tactile"))
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let status_path = format!("/proc/{}/status", child.id());
    let mut peak = 0u64;
    loop {
        if let Ok(s) = std::fs::read_to_string(&status_path)
            && let Some(kib) = s
                .lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|v| v.parse::<u64>().ok())
        {
            peak = peak.max(kib);
        }
        if child.try_wait().unwrap().is_some() {
            break;
        }
        // A hang guard, not a speed assertion: every case takes milliseconds.
        if started.elapsed() > Duration::from_secs(120) {
            child.kill().ok();
            panic!("tactile {args:?} did not finish within 120 s");
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let out = child.wait_with_output().unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
        peak,
        started.elapsed(),
    )
}

#[test]
fn every_bad_file_is_refused_clearly_without_a_panic_or_an_allocation_bomb() {
    let bad = files(&corpus().join("bad"));
    assert!(bad.len() >= 50, "{} bad files", bad.len());
    // The baseline: the binary reading a tiny valid file.
    let (_, _, base_kib, _) = run(&[
        "info".into(),
        corpus().join("edge/one_point.pcd").display().to_string(),
    ]);
    let mut failures = Vec::new();
    for path in &bad {
        // Meshes have no command of their own: read in process.
        if path.parent().unwrap().ends_with("mesh") {
            let e = tactile_core::hand::TriangleMesh::load(path)
                .unwrap_err()
                .to_string();
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            if !e.contains(&name) {
                failures.push(format!("{}: {e}", path.display()));
            }
            continue;
        }
        let args = reader_args(path);
        let (code, stderr, peak_kib, _) = run(&args);
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let named = if path.file_name().unwrap() == "dataset.toml" {
            stderr.contains(
                &path
                    .parent()
                    .unwrap()
                    .file_name()
                    .unwrap()
                    .to_string_lossy()
                    .into_owned(),
            )
        } else {
            stderr.contains(&name)
        };
        let size_kib = std::fs::metadata(path).unwrap().len() / 1024;
        let ok = code == Some(2)
            && named
            && !stderr.contains("panicked")
            && stderr.trim_end().lines().count() >= 1
            // A small multiple of the file's size beyond the process's own footprint.
            && peak_kib <= base_kib + 16 * 1024 + 8 * size_kib;
        if !ok {
            failures.push(format!(
                "{}: exit {code:?}, peak {peak_kib} KiB (base {base_kib}), stderr: {}",
                path.strip_prefix(corpus()).unwrap().display(),
                stderr.trim()
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases:\n{}",
        failures.len(),
        bad.len(),
        failures.join("\n")
    );
}

#[test]
fn odd_but_valid_files_load_and_process() {
    for path in files(&corpus().join("edge")) {
        // Colourless clouds: classified by normals alone (a positive variance threshold is refused).
        let (code, stderr, _, _) = run(&[
            "extract".into(),
            path.display().to_string(),
            "--variance-threshold".into(),
            "0".into(),
            "--json".into(),
        ]);
        assert!(!stderr.contains("panicked"), "{}: {stderr}", path.display());
        // One point and identical points have no defined normal: processed, all degenerate.
        assert_eq!(code, Some(0), "{}: {stderr}", path.display());
    }
}
