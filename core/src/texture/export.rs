//! Writing extraction results: the labelled PLY and the JSON-ready summary.

use super::{Classification, Features, Thresholds};
use crate::cloud::{PointCloud, ScalarField};
use crate::error::FormatProblem;
use crate::io::Encoding;
use crate::io::ply::{Column, ColumnData, columns_to_bytes};

/// The labelled cloud as binary little-endian PLY, vertices in input order, with properties
/// `float x y z; uchar red green blue; float nx ny nz; float abs_ny; float variance;
/// uint neighbors; uchar degenerate; uchar texture`. Clouds without colour write their grey.
pub fn labelled_ply(
    cloud: &PointCloud,
    features: &Features,
    labels: &Classification,
) -> Result<Vec<u8>, FormatProblem> {
    check_lengths(cloud, features, labels)?;
    let pos = cloud.positions();
    let grey = cloud.grey();
    let rgb = cloud.rgb();
    let colour = |i: usize, c: usize| match rgb {
        Some(rgb) => rgb[i][c],
        None => (grey[i] * 255.0).round() as u8,
    };
    let (x, y, z) = (
        |i: usize| pos[i][0],
        |i: usize| pos[i][1],
        |i: usize| pos[i][2],
    );
    let (r, g, b) = (
        |i: usize| colour(i, 0),
        |i: usize| colour(i, 1),
        |i: usize| colour(i, 2),
    );
    let nrm = &features.normals;
    let (nx, ny, nz) = (
        |i: usize| nrm[i][0],
        |i: usize| nrm[i][1],
        |i: usize| nrm[i][2],
    );
    let abs_ny = |i: usize| features.abs_ny[i];
    let variance = |i: usize| features.variance[i];
    let neighbours = |i: usize| features.neighbours[i];
    let degenerate = |i: usize| u8::from(features.degenerate[i]);
    let texture = |i: usize| u8::from(labels.texture[i]);
    let columns = [
        Column {
            name: "x",
            data: ColumnData::F32(&x),
        },
        Column {
            name: "y",
            data: ColumnData::F32(&y),
        },
        Column {
            name: "z",
            data: ColumnData::F32(&z),
        },
        Column {
            name: "red",
            data: ColumnData::U8(&r),
        },
        Column {
            name: "green",
            data: ColumnData::U8(&g),
        },
        Column {
            name: "blue",
            data: ColumnData::U8(&b),
        },
        Column {
            name: "nx",
            data: ColumnData::F32(&nx),
        },
        Column {
            name: "ny",
            data: ColumnData::F32(&ny),
        },
        Column {
            name: "nz",
            data: ColumnData::F32(&nz),
        },
        Column {
            name: "abs_ny",
            data: ColumnData::F32(&abs_ny),
        },
        Column {
            name: "variance",
            data: ColumnData::F32(&variance),
        },
        Column {
            name: "neighbors",
            data: ColumnData::U32(&neighbours),
        },
        Column {
            name: "degenerate",
            data: ColumnData::U8(&degenerate),
        },
        Column {
            name: "texture",
            data: ColumnData::U8(&texture),
        },
    ];
    let p = &features.params;
    let t: &Thresholds = &labels.thresholds;
    let comments = vec![
        "tactile-core texture extraction".to_string(),
        format!(
            "radius_m {} leaf_size {} up {} normal_threshold {} variance_threshold {}",
            p.radius_m,
            p.leaf_size,
            p.up.name(),
            t.normal,
            t.variance
        ),
    ];
    columns_to_bytes(
        cloud.len(),
        &columns,
        Encoding::BinaryLittleEndian,
        &comments,
    )
}

/// Counts and parameters of one extraction, as `tactile extract --json` prints them.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Summary {
    /// Source file, or "demo scene".
    pub file: String,
    /// Points processed (after non-finite removal).
    pub points: usize,
    /// Texture points.
    pub texture_points: usize,
    /// texture_points / points.
    pub texture_fraction: f64,
    /// Points whose normal is undefined.
    pub degenerate_points: usize,
    /// Points dropped on load for non-finite coordinates.
    pub nonfinite_dropped: usize,
    /// Neighbourhood radius, metres.
    pub radius_m: f64,
    /// abs_ny threshold.
    pub normal_threshold: f64,
    /// Variance threshold.
    pub variance_threshold: f64,
    /// KD-tree leaf size.
    pub leaf_size: usize,
    /// Up axis.
    pub up: &'static str,
    /// Mean neighbour count.
    pub mean_neighbors: f64,
    /// Timings.
    pub seconds: Seconds,
    /// Extractions timed; `seconds.tree` and `seconds.features` are the fastest one's.
    pub runs: usize,
    /// Mean seconds of an extraction (tree and features) over all `runs`: what a benchmark
    /// compares with a peer's run of the same length of time (see `bench/compare.py`).
    pub extraction_mean_s: f64,
    /// Median seconds of an extraction (tree and features) over all `runs`.
    pub extraction_median_s: f64,
}

/// Wall-clock seconds of each stage.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct Seconds {
    /// Reading the file.
    pub load: f64,
    /// Building the KD tree.
    pub tree: f64,
    /// Computing features.
    pub features: f64,
    /// Classifying.
    pub classify: f64,
}

impl Summary {
    /// Summarises one extraction.
    pub fn new(
        cloud: &PointCloud,
        features: &Features,
        labels: &Classification,
        load_s: f64,
        classify_s: f64,
    ) -> Self {
        let mean_neighbors = features.mean_neighbors();
        Summary {
            file: cloud.origin().path.as_ref().map_or_else(
                || cloud.origin().format.clone(),
                |p| p.display().to_string(),
            ),
            points: cloud.len(),
            texture_points: labels.texture_count,
            texture_fraction: labels.texture_fraction(),
            degenerate_points: labels.degenerate_count,
            nonfinite_dropped: cloud.nonfinite_dropped(),
            radius_m: features.params.radius_m,
            normal_threshold: labels.thresholds.normal,
            variance_threshold: labels.thresholds.variance,
            leaf_size: features.params.leaf_size,
            up: features.params.up.name(),
            mean_neighbors,
            seconds: Seconds {
                load: load_s,
                tree: features.tree_s,
                features: features.features_s,
                classify: classify_s,
            },
            runs: 1,
            extraction_mean_s: features.tree_s + features.features_s,
            extraction_median_s: features.tree_s + features.features_s,
        }
    }

    /// Records that the extraction ran `extraction_s.len()` times (at least once), taking
    /// these seconds each: sets `runs` and the mean and median. The fastest run's stages stay
    /// those given to [`Summary::new`].
    pub fn set_runs(&mut self, extraction_s: &[f64]) {
        if extraction_s.is_empty() {
            return;
        }
        let mut sorted = extraction_s.to_vec();
        sorted.sort_by(f64::total_cmp);
        let n = sorted.len();
        self.runs = n;
        self.extraction_mean_s = sorted.iter().sum::<f64>() / n as f64;
        self.extraction_median_s = if n % 2 == 1 {
            sorted[n / 2]
        } else {
            0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
        };
    }
}

/// The labelled cloud as binary PCD, with the fields of [`labelled_ply`]: `x y z rgb nx ny nz
/// abs_ny variance neighbors degenerate texture`, every field F4 (PCD viewers read one type per
/// cloud best), colour packed as `rgb`.
pub fn labelled_pcd(
    cloud: &PointCloud,
    features: &Features,
    labels: &Classification,
) -> Result<Vec<u8>, FormatProblem> {
    check_lengths(cloud, features, labels)?;
    let mut parts = cloud.clone().into_parts();
    if parts.rgb.is_none() {
        parts.rgb = Some(
            parts
                .grey
                .iter()
                .map(|g| [(g * 255.0).round() as u8; 3])
                .collect(),
        );
    }
    let column = |name: &str, values: Vec<f32>| ScalarField {
        name: name.to_owned(),
        values,
    };
    let f = features;
    parts.scalars = vec![
        column("nx", f.normals.iter().map(|n| n[0]).collect()),
        column("ny", f.normals.iter().map(|n| n[1]).collect()),
        column("nz", f.normals.iter().map(|n| n[2]).collect()),
        column("abs_ny", f.abs_ny.clone()),
        column("variance", f.variance.clone()),
        // Neighbour counts are below 2^24, so F4 holds them exactly.
        column(
            "neighbors",
            f.neighbours.iter().map(|&c| c as f32).collect(),
        ),
        column(
            "degenerate",
            f.degenerate
                .iter()
                .map(|&d| f32::from(u8::from(d)))
                .collect(),
        ),
        column(
            "texture",
            labels
                .texture
                .iter()
                .map(|&t| f32::from(u8::from(t)))
                .collect(),
        ),
    ];
    let labelled = PointCloud::from_parts(parts).map_err(|e| FormatProblem::Data {
        line: None,
        message: e.to_string(),
    })?;
    crate::io::pcd::to_bytes(&labelled, Encoding::BinaryLittleEndian)
}

/// The labelled cloud in the format its file name asks for (`.ply` or `.pcd`).
pub fn labelled_bytes(
    path: &std::path::Path,
    cloud: &PointCloud,
    features: &Features,
    labels: &Classification,
) -> Result<Vec<u8>, crate::Error> {
    use crate::io::CloudFormat;
    let bytes = match CloudFormat::from_extension(path) {
        Some(CloudFormat::Ply) => labelled_ply(cloud, features, labels),
        Some(CloudFormat::Pcd) => labelled_pcd(cloud, features, labels),
        None => Err(FormatProblem::Unsupported(
            "the labelled cloud is written as .ply or .pcd; give one of those names".into(),
        )),
    };
    bytes.map_err(|p| crate::Error::format(path, p))
}

/// The points `keep` selects, with their features and labels (the texture points alone, for
/// instance), in the same order.
pub fn select_labelled(
    cloud: &PointCloud,
    features: &Features,
    labels: &Classification,
    keep: &[bool],
) -> Result<(PointCloud, Features, Classification), FormatProblem> {
    check_lengths(cloud, features, labels)?;
    if keep.len() != cloud.len() {
        return Err(FormatProblem::Data {
            line: None,
            message: format!("{} flags for {} points", keep.len(), cloud.len()),
        });
    }
    fn pick<T: Clone>(values: &[T], keep: &[bool]) -> Vec<T> {
        values
            .iter()
            .zip(keep)
            .filter(|(_, k)| **k)
            .map(|(v, _)| v.clone())
            .collect()
    }
    let f = Features {
        normals: pick(&features.normals, keep),
        abs_ny: pick(&features.abs_ny, keep),
        variance: pick(&features.variance, keep),
        neighbours: pick(&features.neighbours, keep),
        degenerate: pick(&features.degenerate, keep),
        params: features.params,
        grey_informative: features.grey_informative,
        cloud_name: features.cloud_name.clone(),
        tree_s: features.tree_s,
        features_s: features.features_s,
    };
    let texture = pick(&labels.texture, keep);
    let l = Classification {
        texture_count: texture.iter().filter(|&&t| t).count(),
        degenerate_count: f.degenerate.iter().filter(|&&d| d).count(),
        texture,
        thresholds: labels.thresholds,
    };
    Ok((cloud.select(keep), f, l))
}

fn check_lengths(
    cloud: &PointCloud,
    features: &Features,
    labels: &Classification,
) -> Result<(), FormatProblem> {
    if features.len() != cloud.len() || labels.texture.len() != cloud.len() {
        return Err(FormatProblem::Data {
            line: None,
            message: format!(
                "{} features and {} labels for {} points",
                features.len(),
                labels.texture.len(),
                cloud.len()
            ),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn summary() -> Summary {
        Summary {
            file: "demo scene".into(),
            points: 3,
            texture_points: 1,
            texture_fraction: 1.0 / 3.0,
            degenerate_points: 0,
            nonfinite_dropped: 0,
            radius_m: 0.02,
            normal_threshold: 0.15,
            variance_threshold: 0.002,
            leaf_size: 32,
            up: "y",
            mean_neighbors: 2.0,
            seconds: Seconds {
                load: 0.5,
                tree: 0.25,
                features: 0.75,
                classify: 0.0,
            },
            runs: 1,
            extraction_mean_s: 1.0,
            extraction_median_s: 1.0,
        }
    }

    #[test]
    fn set_runs_takes_the_mean_and_median_of_every_run_and_leaves_the_fastest_stages() {
        let mut s = summary();
        s.set_runs(&[4.0, 1.0, 2.5]);
        assert_eq!(s.runs, 3);
        assert_eq!(s.extraction_mean_s, 2.5);
        assert_eq!(s.extraction_median_s, 2.5);
        // An even count: the middle two's mean.
        s.set_runs(&[1.0, 9.0, 2.0, 4.0]);
        assert_eq!(s.runs, 4);
        assert_eq!(s.extraction_mean_s, 4.0);
        assert_eq!(s.extraction_median_s, 3.0);
        assert_eq!((s.seconds.tree, s.seconds.features), (0.25, 0.75));
        // No runs: nothing to record, the summary stays as it was.
        s.set_runs(&[]);
        assert_eq!((s.runs, s.extraction_mean_s), (4, 4.0));
    }
}
