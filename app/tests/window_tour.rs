//! The main workflow in the real window under Xvfb, driven with xdotool as a person drives it:
//! open a cloud by path, drag a threshold, type a radius, play a recording, annotate and save a
//! dataset, export the labelled cloud. Widgets are found by their text in the window's
//! automation file (egui's AccessKit tree), results checked on disk and in screenshots.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command};
use std::time::{Duration, Instant};

use serde_json::Value;

mod common;
use common::window::{Xvfb, private_runtime_dir, which};

const BIN: &str = env!("CARGO_BIN_EXE_tactile-workbench");
/// The longest any one step may take (a debug build on a software renderer).
const STEP: Duration = Duration::from_secs(90);

struct Window {
    child: Child,
    display: String,
    file: PathBuf,
    shots: PathBuf,
}

impl Drop for Window {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Window {
    /// Starts the workbench on `display` with `args`, its settings, runtime files and
    /// automation file in `dir`.
    fn launch(display: &str, dir: &Path, args: &[&str], shots: PathBuf) -> Window {
        let file = dir.join("automation.json");
        let child = Command::new(BIN)
            .args(["--fresh", "--automation-file", file.to_str().unwrap()])
            .args(args)
            .env("DISPLAY", display)
            .env_remove("WAYLAND_DISPLAY")
            // No desktop portal here: File dialogs are the workbench's own.
            .env_remove("DBUS_SESSION_BUS_ADDRESS")
            .env("XDG_RUNTIME_DIR", private_runtime_dir(dir))
            .env("XDG_DATA_HOME", dir.join("data"))
            .env("HOME", dir)
            .current_dir(dir)
            .spawn()
            .unwrap();
        Window {
            child,
            display: display.to_owned(),
            file,
            shots,
        }
    }

    fn read(&self) -> Option<Value> {
        let text = std::fs::read_to_string(&self.file).ok()?;
        serde_json::from_str(&text).ok()
    }

    /// Waits until the state satisfies `done`; panics naming `what` (and the last state).
    fn wait(&mut self, what: &str, done: impl Fn(&Value) -> bool) -> Value {
        let started = Instant::now();
        let mut last = None;
        while started.elapsed() < STEP {
            if let Some(status) = self.child.try_wait().unwrap() {
                panic!("the window exited ({status}) while waiting for {what}");
            }
            if let Some(v) = self.read() {
                if done(&v["state"]) {
                    return v;
                }
                last = Some(v["state"].clone());
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        panic!("{what}: not within {STEP:?}; last state {last:#?}");
    }

    /// The centre of the first widget whose label or value is `text` (and whose role is
    /// `role`, if given), waiting for it to appear.
    fn find(&mut self, role: Option<&str>, text: &str) -> (f64, f64) {
        let started = Instant::now();
        while started.elapsed() < STEP {
            if let Some(v) = self.read()
                && let Some(w) = v["widgets"].as_array().and_then(|ws| {
                    ws.iter().find(|w| {
                        (w["label"] == text || w["value"] == text)
                            && role.is_none_or(|r| w["role"] == r)
                            && w["enabled"] == true
                    })
                })
            {
                let r: Vec<f64> = w["rect"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect();
                return ((r[0] + r[2]) / 2.0, (r[1] + r[3]) / 2.0);
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        panic!("no enabled widget '{text}' ({role:?}) appeared");
    }

    fn xdotool(&self, args: &[&str]) {
        let status = Command::new("xdotool")
            .args(args)
            .env("DISPLAY", &self.display)
            .status()
            .unwrap();
        assert!(status.success(), "xdotool {args:?}");
        // Give the window a frame or two to see the event.
        std::thread::sleep(Duration::from_millis(150));
    }

    fn click(&self, (x, y): (f64, f64)) {
        let (x, y) = (format!("{}", x.round()), format!("{}", y.round()));
        self.xdotool(&["mousemove", &x, &y]);
        self.xdotool(&["click", "1"]);
    }

    fn drag(&self, path: &[(f64, f64)]) {
        let at = |p: (f64, f64)| [format!("{}", p.0.round()), format!("{}", p.1.round())];
        let [x, y] = at(path[0]);
        self.xdotool(&["mousemove", &x, &y]);
        self.xdotool(&["mousedown", "1"]);
        for p in &path[1..] {
            let [x, y] = at(*p);
            self.xdotool(&["mousemove", &x, &y]);
        }
        self.xdotool(&["mouseup", "1"]);
    }

    /// Clicks the entry, replaces its text by `text` and presses Enter.
    fn type_into(&mut self, at: (f64, f64), text: &str) {
        self.click(at);
        self.xdotool(&["key", "ctrl+a"]);
        self.xdotool(&["type", "--delay", "20", text]);
        self.xdotool(&["key", "Return"]);
    }

    fn open_by_path(&mut self, path: &Path) {
        let field = self.find(Some("TextInput"), "Open:");
        self.type_into(field, path.to_str().unwrap());
    }

    /// Screenshots until `shows` holds (the frame that shows a change comes a little after
    /// the state that causes it), for at most ten seconds; whether it came.
    fn screenshot_until(&self, name: &str, shows: impl Fn(&image::RgbaImage) -> bool) -> bool {
        let started = Instant::now();
        while started.elapsed() < Duration::from_secs(10) {
            if shows(&self.screenshot(name)) {
                return true;
            }
            std::thread::sleep(Duration::from_millis(200));
        }
        false
    }

    fn screenshot(&self, name: &str) -> image::RgbaImage {
        let path = self.shots.join(format!("{name}.png"));
        let status = Command::new("import")
            .args(["-window", "root", path.to_str().unwrap()])
            .env("DISPLAY", &self.display)
            .status()
            .unwrap();
        assert!(status.success(), "import {name}");
        image::open(&path).unwrap().to_rgba8()
    }
}

/// Pixels of `image` inside `rect` (x0, y0, x1, y1) close to `rgb`.
fn count_near(image: &image::RgbaImage, rect: [f64; 4], rgb: [u8; 3]) -> usize {
    let mut n = 0;
    for y in rect[1] as u32..(rect[3] as u32).min(image.height()) {
        for x in rect[0] as u32..(rect[2] as u32).min(image.width()) {
            let p = image.get_pixel(x, y).0;
            if (0..3).all(|k| p[k].abs_diff(rgb[k]) <= 40) {
                n += 1;
            }
        }
    }
    n
}

fn view_rect(v: &Value) -> [f64; 4] {
    let r: Vec<f64> = v["state"]["view_rect"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    [r[0], r[1], r[2], r[3]]
}

/// A dataset of two objects, the demo scene saved under two names.
fn make_dataset(dir: &Path) {
    use tactile_core::dataset::{Manifest, Object, manifest::CloudRef};
    let cloud = tactile_core::demo::demo_cloud();
    let mut m = Manifest::new("tour");
    std::fs::create_dir_all(dir.join("clouds")).unwrap();
    for id in ["cup", "lid"] {
        let path = format!("clouds/{id}.ply");
        tactile_core::io::save(&cloud, &dir.join(&path)).unwrap();
        let mut o = Object::new(id);
        o.clouds.push(CloudRef {
            path: path.into(),
            view: "front".into(),
            preset: None,
            extra: Default::default(),
        });
        m.objects.push(o);
    }
    m.save(dir).unwrap();
}

/// An X server for the window, or `None` (with the reason printed) outside CI when Xvfb,
/// xdotool or ImageMagick is missing; in CI their absence is a failure.
fn x_server() -> Option<Xvfb> {
    let missing: Vec<&str> = ["Xvfb", "xdotool", "import"]
        .into_iter()
        .filter(|p| which(p).is_err())
        .collect();
    if !missing.is_empty() {
        if std::env::var_os("CI").is_some() {
            panic!("{missing:?} missing in CI: .ci/run should have installed them");
        }
        eprintln!("skipped: {missing:?} not installed (CI installs them)");
        return None;
    }
    Some(Xvfb::start(&which("Xvfb").unwrap(), "1400x900x24").unwrap())
}

#[test]
fn a_recording_given_on_the_command_line_plays_in_the_window() {
    let Some(server) = x_server() else { return };
    let display = format!(":{}", server.display);
    let dir = tempfile::tempdir().unwrap();
    let recording = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../assets/recordings/demo_2_fingers.csv")
        .canonicalize()
        .unwrap();
    let mut w = Window::launch(
        &display,
        dir.path(),
        &["--recording", recording.to_str().unwrap(), "--fit-hand"],
        dir.path().to_path_buf(),
    );
    let v = w.wait("the recording playing", |s| s["playing"] == true);
    let t0 = v["state"]["time_s"].as_f64().unwrap();
    w.wait("time passing", |s| {
        s["playing"] == true && s["time_s"].as_f64().unwrap() != t0
    });
    w.find(Some("Button"), "Pause");
    drop(w);
    drop(server);
}

#[test]
fn a_person_tours_the_main_workflow_in_the_real_window() {
    let Some(server) = x_server() else { return };
    let display = format!(":{}", server.display);
    let dir = tempfile::tempdir().unwrap();
    let cloud = dir.path().join("tour.ply");
    tactile_core::io::save(&tactile_core::demo::demo_cloud(), &cloud).unwrap();
    let dataset = dir.path().join("dataset");
    make_dataset(&dataset);
    let recording = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../assets/recordings/demo_5_fingers.csv")
        .canonicalize()
        .unwrap();
    let exported = dir.path().join("exported.ply");
    // TOUR_SHOTS=DIR keeps the screenshots for a person to look at.
    let shots =
        std::env::var_os("TOUR_SHOTS").map_or_else(|| dir.path().join("shots"), PathBuf::from);
    std::fs::create_dir_all(&shots).unwrap();
    let mut w = Window::launch(&display, dir.path(), &[], shots);

    // The demo scene opens labelled.
    w.wait("the demo scene, labelled", |s| {
        s["active"] == "demo scene" && s["labelled"] == true && s["busy"] == false
    });
    w.xdotool(&[
        "search",
        "--name",
        "Pseudo-Tactile Workbench",
        "windowfocus",
    ]);

    // Open a cloud by typing its path.
    w.open_by_path(&cloud);
    let v = w.wait("tour.ply, labelled", |s| {
        s["active"] == "tour.ply" && s["labelled"] == true && s["busy"] == false
    });
    let view = view_rect(&v);
    let green = w.screenshot_until("1-opened", |image| {
        count_near(image, view, [0, 170, 0]) > 5_000
    });
    assert!(green, "the cloud is drawn in the view");

    // Drag the normal threshold in its histogram: a rounded value, applied at once.
    let (cx, cy) = w.find(None, "abs_ny (drag to set the normal threshold)");
    w.drag(&[
        (cx - 60.0, cy + 50.0),
        (cx - 20.0, cy + 50.0),
        (cx + 40.0, cy + 50.0),
    ]);
    let v = w.wait("a new normal threshold", |s| s["normal_threshold"] != 0.15);
    let t = v["state"]["normal_threshold"].as_f64().unwrap();
    assert_eq!(t, format!("{t:.3}").parse::<f64>().unwrap(), "{t}");

    // Type a radius: recomputed in the background.
    let radius = w.find(Some("TextInput"), "Radius (m)");
    w.type_into(radius, "0.03");
    w.wait("r = 0.03, labelled", |s| {
        s["radius_m"] == 0.03 && s["labelled"] == true && s["busy"] == false
    });

    // Play a recording: it plays by itself, and the hand moves in the view.
    w.open_by_path(&recording);
    let v = w.wait("the recording playing", |s| {
        s["playing"] == true
            && s["recording"]
                .as_str()
                .is_some_and(|r| r.ends_with("demo_5_fingers.csv"))
    });
    w.find(Some("Button"), "Pause");
    let t0 = v["state"]["time_s"].as_f64().unwrap();
    let a = w.screenshot("2-playing-a");
    std::thread::sleep(Duration::from_millis(700));
    let v = w.wait("time passing", |s| s["time_s"].as_f64().unwrap() != t0);
    assert_eq!(v["state"]["playing"], true);
    let b = w.screenshot("3-playing-b");
    let view = view_rect(&v);
    let changed = (view[1] as u32..view[3] as u32)
        .flat_map(|y| (view[0] as u32..view[2] as u32).map(move |x| (x, y)))
        .filter(|&(x, y)| a.get_pixel(x, y) != b.get_pixel(x, y))
        .count();
    assert!(
        changed > 200,
        "the hand moved between frames: {changed} pixels changed"
    );

    // Open the dataset, lasso some points as texture, save with Ctrl+S.
    w.open_by_path(&dataset);
    let v = w.wait("the dataset's first object", |s| {
        s["active"] == "cup.ply" && s["labelled"] == true && s["busy"] == false
    });
    let before = v["state"]["texture_points"].as_u64().unwrap();
    let lasso = w.find(Some("Button"), "Lasso");
    w.click(lasso);
    let view = view_rect(&v);
    let (mx, my) = ((view[0] + view[2]) / 2.0, (view[1] + view[3]) / 2.0);
    w.drag(&[
        (mx - 80.0, my - 40.0),
        (mx + 80.0, my - 40.0),
        (mx + 80.0, my + 80.0),
        (mx - 80.0, my + 80.0),
        (mx - 80.0, my - 30.0),
    ]);
    let v = w.wait("overrides counted", |s| {
        s["overridden"].as_u64().unwrap() > 0
    });
    let marked = v["state"]["texture_points"].as_u64().unwrap();
    assert!(marked > before, "{before} → {marked}");
    let [r, g, b] = tactile_workbench::theme::OVERRIDE_TEXTURE;
    assert!(
        w.screenshot_until("4-annotated", |image| count_near(image, view, [r, g, b])
            > 200),
        "the lassoed points are drawn in the override colour"
    );
    w.xdotool(&["key", "ctrl+s"]);
    w.wait("the dataset saved", |s| {
        s["note"]
            .as_str()
            .is_some_and(|n| n.starts_with("saved the dataset"))
    });
    let annotations: Value = serde_json::from_str(
        &std::fs::read_to_string(dataset.join("annotations/cup.json")).unwrap(),
    )
    .unwrap();
    assert!(
        annotations.to_string().contains("texture"),
        "the annotations are on disk: {annotations}"
    );

    // Export the labelled cloud (Ctrl+Shift+E) through the workbench's own file dialog.
    w.xdotool(&["key", "ctrl+shift+e"]);
    let name = w.find(Some("TextInput"), "cup_labelled.ply");
    // After the window's fade-in.
    std::thread::sleep(Duration::from_millis(800));
    w.screenshot("5-export-dialog");
    w.type_into(name, exported.to_str().unwrap());
    w.wait("the export written", |s| {
        s["note"]
            .as_str()
            .is_some_and(|n| n.contains("exported.ply"))
    });
    let labelled = tactile_core::io::load(&exported).unwrap();
    let texture = labelled
        .scalar("texture")
        .unwrap()
        .values
        .iter()
        .filter(|&&t| t == 1.0)
        .count();
    assert_eq!(texture as u64, marked, "the export carries the overrides");
    w.screenshot("6-exported");
    assert!(
        w.read().unwrap()["state"]["errors"]
            .as_array()
            .unwrap()
            .is_empty()
    );
    drop(w);
    drop(server);
}
