//! Translation to the origin, pass-through crop and non-finite removal.

use super::Report;
use crate::cloud::{CloudParts, InvariantError, PointCloud};
use crate::error::ParamError;

/// Moves the cloud so its minimum corner is the origin (the paper's first step). Returns the
/// offset that was added to every point.
pub fn translate_to_origin(cloud: &PointCloud) -> (PointCloud, Report, [f32; 3]) {
    let offset = cloud
        .bounds()
        .map_or([0.0; 3], |b| [-b.min[0], -b.min[1], -b.min[2]]);
    let out = cloud.translated(offset);
    let report = Report {
        step: "translate to origin".into(),
        before: cloud.len(),
        removed: 0,
        detail: format!("offset ({}, {}, {}) m", offset[0], offset[1], offset[2]),
    };
    (out, report, offset)
}

/// An axis-aligned pass-through box; bounds are inclusive, infinite bounds leave an axis open.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CropBox {
    /// Minimum corner, metres.
    pub min: [f32; 3],
    /// Maximum corner, metres.
    pub max: [f32; 3],
}

impl Default for CropBox {
    fn default() -> Self {
        CropBox {
            min: [f32::NEG_INFINITY; 3],
            max: [f32::INFINITY; 3],
        }
    }
}

impl CropBox {
    /// Checks that no bound is NaN and that min <= max on every axis.
    pub fn validate(&self) -> Result<(), ParamError> {
        for a in 0..3 {
            let (lo, hi) = (self.min[a], self.max[a]);
            if lo.is_nan() || hi.is_nan() || lo > hi {
                return Err(ParamError::Invalid(format!(
                    "crop bounds on {} are [{lo}, {hi}]: need min <= max",
                    ["x", "y", "z"][a]
                )));
            }
        }
        Ok(())
    }

    /// True when `p` lies inside (bounds included).
    pub fn contains(&self, p: [f32; 3]) -> bool {
        (0..3).all(|a| p[a] >= self.min[a] && p[a] <= self.max[a])
    }
}

/// Keeps the points inside `bounds` (inclusive on every axis).
pub fn crop(cloud: &PointCloud, bounds: &CropBox) -> Result<(PointCloud, Report), ParamError> {
    bounds.validate()?;
    let keep: Vec<bool> = cloud
        .positions()
        .iter()
        .map(|&p| bounds.contains(p))
        .collect();
    let out = cloud.select(&keep);
    let report = Report {
        step: "pass-through crop".into(),
        before: cloud.len(),
        removed: cloud.len() - out.len(),
        detail: format!("min {:?} max {:?}", bounds.min, bounds.max),
    };
    Ok((out, report))
}

/// Builds a cloud from raw parts, dropping every point with a NaN or infinite coordinate (and its
/// colour, grey and scalars) and counting it in `nonfinite_dropped`.
pub fn remove_nonfinite(mut parts: CloudParts) -> Result<(PointCloud, Report), InvariantError> {
    let before = parts.positions.len();
    let keep: Vec<bool> = parts
        .positions
        .iter()
        .map(|p| p.iter().all(|c| c.is_finite()))
        .collect();
    let removed = keep.iter().filter(|&&k| !k).count();
    if removed > 0 {
        fn filter<T: Copy>(v: &[T], keep: &[bool]) -> Vec<T> {
            v.iter()
                .zip(keep)
                .filter(|(_, k)| **k)
                .map(|(x, _)| *x)
                .collect()
        }
        if parts.grey.len() != before {
            return Err(InvariantError(format!(
                "{} grey values for {before} points",
                parts.grey.len()
            )));
        }
        parts.positions = filter(&parts.positions, &keep);
        parts.grey = filter(&parts.grey, &keep);
        if let Some(rgb) = &parts.rgb {
            if rgb.len() != before {
                return Err(InvariantError(format!(
                    "{} colours for {before} points",
                    rgb.len()
                )));
            }
            parts.rgb = Some(filter(rgb, &keep));
        }
        for s in &mut parts.scalars {
            if s.values.len() != before {
                return Err(InvariantError(format!(
                    "field {} has {} values for {before} points",
                    s.name,
                    s.values.len()
                )));
            }
            s.values = filter(&s.values, &keep);
        }
        parts.nonfinite_dropped += removed;
    }
    let cloud = PointCloud::from_parts(parts)?;
    Ok((
        cloud,
        Report {
            step: "non-finite removal".into(),
            before,
            removed,
            detail: String::new(),
        },
    ))
}
