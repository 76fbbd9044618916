//! Speed of texture extraction against a baseline run on the same machine in the same run:
//! the point-by-point reference (`tactile_core::texture::reference`), every neighbour of
//! every point visited by a kiddo radius query, which is how the peers compute the features.
//! Prints a table of medians and ratios, the classification cost per million points and the
//! peak extra memory, and writes the time-against-radius plot to `docs/benchmarks-radius.svg`.
//!
//!     cargo bench -p tactile-core --bench speed
#![allow(clippy::expect_used, clippy::unwrap_used)] // a benchmark that cannot run should stop loudly

use std::path::Path;
use std::time::Instant;

use tactile_core::cloud::PointCloud;
use tactile_core::texture::reference::reference_features;
use tactile_core::texture::{
    Control, FeatureIndex, FeatureParams, Thresholds, UpAxis, classify, compute_features,
};

mod common;
use common::time;

fn peak_rss_kib() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    s.lines()
        .find(|l| l.starts_with("VmHWM:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()
}

/// (radius, ours s, baseline s).
type Sample = (f64, f64, Option<f64>);

/// Writes the time-against-radius plot of `points` to `path`, titled with the cloud's name and
/// size and the threads used.
fn svg(points: &[Sample], cloud: (&str, usize), path: &Path) {
    let (w, h, m) = (640.0, 400.0, 60.0);
    let (x0, x1) = (0.005f64.log10(), 0.1f64.log10());
    let all: Vec<f64> = points
        .iter()
        .flat_map(|(_, a, b)| [Some(*a), *b])
        .flatten()
        .collect();
    let (y0, y1) = (
        all.iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
            .log10()
            .floor(),
        all.iter().copied().fold(0.0, f64::max).log10().ceil(),
    );
    let px = |r: f64| m + (r.log10() - x0) / (x1 - x0) * (w - 2.0 * m);
    let py = |t: f64| h - m - (t.log10() - y0) / (y1 - y0).max(1e-9) * (h - 2.0 * m);
    let line = |sel: &dyn Fn(&Sample) -> Option<f64>| -> String {
        points
            .iter()
            .filter_map(|p| sel(p).map(|t| format!("{:.1},{:.1}", px(p.0), py(t))))
            .collect::<Vec<_>>()
            .join(" ")
    };
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    );
    s += &format!(
        "<text x=\"{}\" y=\"20\" text-anchor=\"middle\" font-size=\"14\">{} ({} points, {} threads): feature time against radius (log-log)</text>\n",
        w / 2.0,
        cloud.0,
        cloud.1,
        rayon::current_num_threads()
    );
    for r in [0.005, 0.01, 0.02, 0.05, 0.1] {
        s += &format!(
            "<line x1=\"{0:.1}\" y1=\"{1}\" x2=\"{0:.1}\" y2=\"{2}\" stroke=\"#ddd\"/><text x=\"{0:.1}\" y=\"{3}\" text-anchor=\"middle\">{r}</text>\n",
            px(r),
            m,
            h - m,
            h - m + 16.0
        );
    }
    let mut e = y0;
    while e <= y1 {
        let t = 10f64.powf(e);
        s += &format!(
            "<line x1=\"{m}\" y1=\"{0:.1}\" x2=\"{1}\" y2=\"{0:.1}\" stroke=\"#ddd\"/><text x=\"{2}\" y=\"{0:.1}\" text-anchor=\"end\">{t} s</text>\n",
            py(t),
            w - m,
            m - 6.0
        );
        e += 1.0;
    }
    s += &format!(
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">radius (m)</text>\n",
        w / 2.0,
        h - 20.0
    );
    s += &format!(
        "<polyline fill=\"none\" stroke=\"#c33\" stroke-width=\"2\" points=\"{}\"/>\n",
        line(&|p| p.2)
    );
    s += &format!(
        "<polyline fill=\"none\" stroke=\"#36c\" stroke-width=\"2\" points=\"{}\"/>\n",
        line(&|p| Some(p.1))
    );
    s += &format!(
        "<text x=\"{0}\" y=\"{1}\" fill=\"#c33\">baseline: every neighbour visited</text><text x=\"{0}\" y=\"{2}\" fill=\"#36c\">moment tree (this workbench)</text>\n</svg>\n",
        m + 10.0,
        m + 10.0,
        m + 26.0
    );
    std::fs::write(path, s).unwrap();
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let seed = root.join("../shared/data/seed-clouds");
    let load = |f: &str| tactile_core::io::load(&seed.join(f)).ok();
    let (Some(cup), Some(raw)) = (load("cup_1.pcd"), load("cup0226_raw.pcd")) else {
        println!("skipped: {} is not available", seed.display());
        return;
    };
    println!(
        "{} threads; medians of 3 runs (1 for the baseline above r = 0.05)",
        rayon::current_num_threads()
    );
    println!(
        "{:<18} {:>8} {:>7} {:>11} {:>11} {:>9} {:>8}",
        "cloud", "points", "radius", "neighbours", "baseline s", "ours s", "ratio"
    );
    // One untimed run first, so that the first case does not pay for the thread pool's start
    // and the allocator's first growth alone (cup_1 took 8 ms that way against 3-4 ms warm).
    let warm = FeatureParams {
        radius_m: 0.05,
        leaf_size: 32,
        up: UpAxis::Y,
    };
    compute_features(&cup, &warm, Control::default()).unwrap();
    let mut plot = Vec::new();
    let cases: Vec<(&str, &PointCloud, f64)> = std::iter::once(("cup_1.pcd", &cup, 0.05))
        .chain(
            [0.005, 0.01, 0.02, 0.03, 0.05, 0.075, 0.1]
                .into_iter()
                .map(|r| ("cup0226_raw.pcd", &raw, r)),
        )
        .collect();
    for (name, cloud, r) in cases {
        let params = FeatureParams {
            radius_m: r,
            leaf_size: 32,
            up: UpAxis::Y,
        };
        let mut features = None;
        let ours = time(3, || {
            features = Some(compute_features(cloud, &params, Control::default()).unwrap())
        });
        let features = features.unwrap();
        let runs = if r > 0.05 { 1 } else { 3 };
        let mut base = None;
        let baseline_s = time(runs, || {
            base = Some(reference_features(cloud, &params).unwrap())
        });
        let counts: Vec<u32> = base.unwrap().iter().map(|p| p.neighbours).collect();
        assert_eq!(
            counts, features.neighbours,
            "{name} r={r}: the counts agree"
        );
        println!(
            "{name:<18} {:>8} {r:>7} {:>11.0} {baseline_s:>11.3} {ours:>9.3} {:>7.1}x",
            cloud.len(),
            features.mean_neighbors(),
            baseline_s / ours
        );
        if name == "cup0226_raw.pcd" {
            plot.push((r, ours, Some(baseline_s)));
        }
    }
    let plotted = ("cup0226_raw.pcd", raw.len());
    svg(&plot, plotted, &root.join("docs/benchmarks-radius.svg"));

    // A radius change in the app: the index (tree) is kept, only the features are redone.
    let index = FeatureIndex::build(&raw, 32).unwrap();
    println!(
        "cup0226_raw.pcd index build: {:.3} s; a radius change with the index kept (median of 5):",
        time(5, || {
            FeatureIndex::build(&raw, 32).unwrap();
        })
    );
    for r in [0.005, 0.01, 0.02, 0.03, 0.05] {
        let params = FeatureParams {
            radius_m: r,
            leaf_size: 32,
            up: UpAxis::Y,
        };
        let s = time(5, || {
            index.features(&params, Control::default()).unwrap();
        });
        println!("  r = {r}: {:.1} ms", s * 1e3);
    }

    // Classification of a million points.
    let million = tactile_core::demo::wavy_sheet(1000, 0.001);
    let before = peak_rss_kib();
    let params = FeatureParams {
        radius_m: 0.005,
        leaf_size: 32,
        up: UpAxis::Y,
    };
    let t = Instant::now();
    let features = compute_features(&million, &params, Control::default()).unwrap();
    let features_s = t.elapsed().as_secs_f64();
    let after = peak_rss_kib();
    let thresholds = Thresholds::default();
    let classify_s = time(51, || {
        classify(&features, &thresholds).unwrap();
    });
    println!(
        "synthetic 1M sheet r=0.005 ({:.0} neighbours): features {features_s:.3} s; classify {:.3} ms per million points (median of 51)",
        features.mean_neighbors(),
        classify_s * 1e3
    );
    if let (Some(b), Some(a)) = (before, after) {
        println!(
            "peak extra memory during extraction: {:.1} bytes per point (VmHWM growth, outputs included)",
            (a.saturating_sub(b) * 1024) as f64 / million.len() as f64
        );
    }
}
