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
