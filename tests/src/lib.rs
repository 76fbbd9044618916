//! Shared helpers for the workspace's end-to-end tests (`tests/tests/*.rs`).
//!
//! Test support code: it panics with a clear message on malformed reference files.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::PathBuf;

/// The shared data folder (`../shared/data` beside the repository), or `None` with a printed
/// reason when it is absent (tests then skip).
pub fn shared_data() -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data");
    if p.is_dir() {
        Some(p)
    } else {
        println!(
            "skipping: {} not found (the shared test data is not on this machine)",
            p.display()
        );
        None
    }
}

/// One row of `reference/<cloud>_r<radius>.csv`.
#[derive(Debug, Clone, Copy)]
pub struct RefPoint {
    /// Unit normal (sign arbitrary).
    pub normal: [f64; 3],
    /// |n_y|.
    pub abs_ny: f64,
    /// Population grey variance.
    pub variance: f64,
    /// Neighbour count.
    pub neighbors: u32,
    /// Texture label.
    pub texture: bool,
    /// Normal undefined.
    pub degenerate: bool,
    /// A neighbour lies within 1e-6 m of the radius.
    pub radius_tie: bool,
}

/// One row of `reference/cases.csv`.
#[derive(Debug, Clone)]
pub struct Case {
    /// Cloud file name in `seed-clouds/`.
    pub cloud: String,
    /// Reference file name.
    pub reference: String,
    /// Points.
    pub points: usize,
    /// Texture points.
    pub texture_points: usize,
    /// Radius.
    pub radius_m: f64,
    /// Normal threshold.
    pub normal_threshold: f64,
    /// Variance threshold.
    pub variance_threshold: f64,
    /// Degenerate points.
    pub degenerate_points: usize,
}

fn field<T: std::str::FromStr>(cols: &[&str], k: usize, what: &str) -> T {
    cols.get(k)
        .and_then(|s| s.trim().parse().ok())
        .unwrap_or_else(|| panic!("bad {what} in reference row {cols:?}"))
}

/// Reads `cases.csv`.
pub fn read_cases(data: &std::path::Path) -> Vec<Case> {
    let text = std::fs::read_to_string(data.join("reference/cases.csv")).expect("cases.csv");
    text.lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            Case {
                cloud: c[0].to_string(),
                reference: c[1].to_string(),
                points: field(&c, 2, "points"),
                texture_points: field(&c, 3, "texture_points"),
                radius_m: field(&c, 4, "radius"),
                normal_threshold: field(&c, 5, "normal threshold"),
                variance_threshold: field(&c, 6, "variance threshold"),
                degenerate_points: field(&c, 7, "degenerate points"),
            }
        })
        .collect()
}

/// Reads one per-point reference file.
pub fn read_reference(path: &std::path::Path) -> Vec<RefPoint> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            RefPoint {
                normal: [field(&c, 1, "nx"), field(&c, 2, "ny"), field(&c, 3, "nz")],
                abs_ny: field(&c, 4, "abs_ny"),
                variance: field(&c, 5, "variance"),
                neighbors: field(&c, 6, "neighbors"),
                texture: field::<u8>(&c, 7, "texture") == 1,
                degenerate: field::<u8>(&c, 8, "degenerate") == 1,
                radius_tie: field::<u8>(&c, 9, "radius_tie") == 1,
            }
        })
        .collect()
}
