//! Cloud file formats: one module per format, plus format detection and atomic saving.

pub mod atomic;
pub mod lzf;
pub mod pcd;
pub mod ply;
pub mod rgbd;

use std::path::Path;

use crate::cloud::PointCloud;
use crate::error::{Error, FormatProblem};

/// How the data section of a file is encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Encoding {
    /// Text.
    Ascii,
    /// Little-endian binary.
    BinaryLittleEndian,
    /// Big-endian binary (PLY only).
    BinaryBigEndian,
    /// LZF-compressed, field-major binary (PCD only).
    BinaryCompressed,
}

/// A supported cloud file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CloudFormat {
    /// Point Cloud Library PCD.
    Pcd,
    /// Stanford PLY.
    Ply,
}

impl CloudFormat {
    /// The format named by a path's extension (case-insensitive), if any.
    pub fn from_extension(path: &Path) -> Option<CloudFormat> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "pcd" => Some(CloudFormat::Pcd),
            "ply" => Some(CloudFormat::Ply),
            _ => None,
        }
    }

    /// The format identified by a file's first bytes, if any.
    pub fn sniff(bytes: &[u8]) -> Option<CloudFormat> {
        if bytes.starts_with(b"ply") {
            return Some(CloudFormat::Ply);
        }
        let head = &bytes[..bytes.len().min(256)];
        let text = String::from_utf8_lossy(head);
        let looks_pcd = text.lines().map(str::trim).any(|l| {
            l.starts_with("# .PCD") || l.starts_with("VERSION") || l.starts_with("FIELDS")
        });
        looks_pcd.then_some(CloudFormat::Pcd)
    }
}

/// The length unit of a cloud file's coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Units {
    /// Metres: what the workbench works in.
    M,
    /// Centimetres.
    Cm,
    /// Millimetres (CAD exports, some scanners).
    Mm,
}

impl Units {
    /// Metres per unit.
    pub fn metres(self) -> f64 {
        match self {
            Units::M => 1.0,
            Units::Cm => 0.01,
            Units::Mm => 0.001,
        }
    }

    /// Its name on the command line and in presets.
    pub fn name(self) -> &'static str {
        match self {
            Units::M => "m",
            Units::Cm => "cm",
            Units::Mm => "mm",
        }
    }
}

impl std::str::FromStr for Units {
    type Err = crate::error::ParamError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "m" => Ok(Units::M),
            "cm" => Ok(Units::Cm),
            "mm" => Ok(Units::Mm),
            other => Err(crate::error::ParamError::Invalid(format!(
                "units '{other}': choose m, cm or mm"
            ))),
        }
    }
}

/// The factor that turns a file's coordinates into metres: `scale` if given, else that of
/// `units`, else 1. Giving both is allowed only when they agree; the scale must be a finite
/// number > 0.
pub fn scale_to_metres(
    units: Option<Units>,
    scale: Option<f64>,
) -> Result<f64, crate::error::ParamError> {
    use crate::error::ParamError;
    if let Some(s) = scale
        && !(s.is_finite() && s > 0.0)
    {
        return Err(ParamError::OutOfRange {
            name: "scale",
            range: "a finite number > 0 (metres per file unit)",
            value: s,
        });
    }
    match (units, scale) {
        (Some(u), Some(s)) if (u.metres() - s).abs() > 1e-12 * s => {
            Err(ParamError::Invalid(format!(
                "--units {} means a scale of {}, not {s}: give one of the two",
                u.name(),
                u.metres()
            )))
        }
        (_, Some(s)) => Ok(s),
        (Some(u), None) => Ok(u.metres()),
        (None, None) => Ok(1.0),
    }
}

/// Loads a cloud (see [`load`]) and multiplies its coordinates by `scale` to have them in
/// metres (the source file is not touched).
pub fn load_scaled(path: &Path, scale: f64) -> Result<PointCloud, Error> {
    let cloud = load(path)?;
    if scale == 1.0 {
        return Ok(cloud);
    }
    cloud.scaled(scale).map_err(|message| Error::Cloud {
        cloud: path.display().to_string(),
        message,
    })
}

/// Loads a PCD or PLY cloud. The format comes from the file's first bytes (so a mislabelled file
/// still loads), else from its extension.
pub fn load(path: &Path) -> Result<PointCloud, Error> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    if bytes.is_empty() {
        return Err(Error::format(path, FormatProblem::Empty));
    }
    let format = CloudFormat::sniff(&bytes)
        .or_else(|| CloudFormat::from_extension(path))
        .ok_or_else(|| Error::format(path, FormatProblem::UnknownFormat))?;
    let parsed = match format {
        CloudFormat::Pcd => pcd::parse(&bytes, Some(path)),
        CloudFormat::Ply => ply::parse(&bytes, Some(path)),
    };
    parsed.map_err(|p| Error::format(path, p))
}

/// Saves a cloud atomically, choosing the format from the extension; binary encoding.
pub fn save(cloud: &PointCloud, path: &Path) -> Result<(), Error> {
    let format = CloudFormat::from_extension(path).ok_or_else(|| {
        Error::format(
            path,
            FormatProblem::Unsupported("output extension must be .pcd or .ply".into()),
        )
    })?;
    let bytes = match format {
        CloudFormat::Pcd => pcd::to_bytes(cloud, Encoding::BinaryLittleEndian),
        CloudFormat::Ply => ply::cloud_to_bytes(cloud, Encoding::BinaryLittleEndian),
    }
    .map_err(|p| Error::format(path, p))?;
    atomic::write(path, &bytes)
}

/// Maps intensities to grey 0..1. `unsigned_bits` is the width of an unsigned integer source
/// type (8 or 16 map by their full range). Otherwise values already in 0..1 stay, values up to
/// 255 are divided by 255 and values up to 65535 by 65535. Negative, non-finite or larger values
/// are an error, never a silent clamp.
pub(crate) fn normalise_intensity(
    values: &[f32],
    unsigned_bits: Option<u32>,
) -> Result<Vec<f32>, FormatProblem> {
    if let Some(i) = values.iter().position(|v| !v.is_finite() || *v < 0.0) {
        return Err(FormatProblem::Data {
            line: None,
            message: format!(
                "intensity of point {i} is {} (expected a non-negative number)",
                values[i]
            ),
        });
    }
    let max = values.iter().fold(0.0f32, |m, &v| m.max(v));
    let scale = match unsigned_bits {
        Some(8) => 255.0,
        Some(16) => 65535.0,
        _ if max <= 1.0 => 1.0,
        _ if max <= 255.0 => 255.0,
        _ if max <= 65535.0 => 65535.0,
        _ => {
            return Err(FormatProblem::Data {
                line: None,
                message: format!(
                    "intensity up to {max} has no known range (expected 0..1, 0..255 or 0..65535)"
                ),
            });
        }
    };
    Ok(values.iter().map(|v| (v / scale).min(1.0)).collect())
}

#[cfg(test)]
mod units_tests {
    use super::*;
    use crate::cloud::CloudParts;

    fn grid(n: usize, spacing: f32) -> PointCloud {
        let positions: Vec<[f32; 3]> = (0..n * n)
            .map(|k| [(k % n) as f32 * spacing, 0.0, (k / n) as f32 * spacing])
            .collect();
        PointCloud::from_parts(CloudParts {
            grey: vec![0.5; positions.len()],
            positions,
            ..CloudParts::default()
        })
        .unwrap()
    }

    #[test]
    fn units_and_scales_agree_or_are_refused() {
        assert_eq!(scale_to_metres(None, None), Ok(1.0));
        assert_eq!(scale_to_metres(Some(Units::Mm), None), Ok(0.001));
        assert_eq!(scale_to_metres(Some(Units::Cm), Some(0.01)), Ok(0.01));
        assert_eq!(scale_to_metres(None, Some(0.0254)), Ok(0.0254));
        assert!(scale_to_metres(Some(Units::Mm), Some(0.01)).is_err());
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(scale_to_metres(None, Some(bad)).is_err(), "{bad}");
        }
        assert_eq!("MM".parse::<Units>(), Ok(Units::Mm));
        assert!("inch".parse::<Units>().is_err());
    }

    #[test]
    fn the_millimetre_warning_needs_extent_and_spacing() {
        // 2 mm spacing, 0.4 m across: metres, no warning; the same in millimetres: warned.
        let metres = grid(200, 0.002);
        assert_eq!(metres.units_warning(), None);
        let mm = metres.clone().scaled(1000.0).unwrap();
        let w = mm.units_warning().unwrap();
        assert!(
            w.contains("millimetres") && w.contains("about 2.00 apart"),
            "{w}"
        );
        // A scene 60 m across in metres, points 30 cm apart: no warning.
        let scene = grid(200, 0.3).scaled(1.0).unwrap();
        assert!(scene.bounds().unwrap().size()[0] > 50.0);
        assert_eq!(scene.units_warning(), None);
        // Scaling multiplies every coordinate.
        let back = mm.scaled(0.001).unwrap();
        assert!((back.positions()[201][0] - 0.002).abs() < 1e-9);
    }
}
