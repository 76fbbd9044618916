//! The point cloud type: structure of arrays with checked invariants.
//!
//! Invariants (checked by [`PointCloud::from_parts`], kept by every method):
//! every per-point array has `len()` entries, every position is finite, every grey value is in
//! `0.0..=1.0`.

use std::path::PathBuf;

use crate::error::DisplayName;

/// Where the grey value of each point came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GreySource {
    /// Colour with r == g == b everywhere (the paper's data): grey = r / 255.
    Grey,
    /// Colour that is not grey: per point, r == g == b gives r / 255, otherwise the luminance
    /// 0.299 R + 0.587 G + 0.114 B (ITU-R BT.601), scaled to 0..1.
    Luminance,
    /// An `intensity` field, normalised to 0..1 (see [`crate::io`]).
    Intensity,
    #[default]
    /// No colour and no intensity: grey is a constant 0.5 so the cloud displays, and texture
    /// extraction needs a variance threshold of 0.
    None,
}

impl GreySource {
    /// True when the grey values carry information (anything but [`GreySource::None`]).
    pub fn is_informative(self) -> bool {
        self != GreySource::None
    }
}

/// Grey value of one RGB colour, in 0..1: r / 255 when r == g == b, else BT.601 luminance.
pub fn grey_of_rgb(rgb: [u8; 3]) -> f64 {
    let [r, g, b] = rgb;
    if r == g && g == b {
        f64::from(r) / 255.0
    } else {
        (0.299 * f64::from(r) + 0.587 * f64::from(g) + 0.114 * f64::from(b)) / 255.0
    }
}

/// Grey values of colours and whether they are all grey ([`GreySource::Grey`]) or not
/// ([`GreySource::Luminance`]).
pub fn grey_of_colours(rgb: &[[u8; 3]]) -> (Vec<f32>, GreySource) {
    let all_grey = rgb.iter().all(|c| c[0] == c[1] && c[1] == c[2]);
    let grey = rgb.iter().map(|&c| grey_of_rgb(c) as f32).collect();
    (
        grey,
        if all_grey {
            GreySource::Grey
        } else {
            GreySource::Luminance
        },
    )
}

/// An extra per-point scalar (a PCD field or PLY vertex property we do not interpret).
#[derive(Debug, Clone, PartialEq)]
pub struct ScalarField {
    /// Field name as in the file.
    pub name: String,
    /// One value per point.
    pub values: Vec<f32>,
}

/// Where a cloud came from.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CloudOrigin {
    /// Source file, `None` for generated clouds.
    pub path: Option<PathBuf>,
    /// Human-readable format, e.g. "PCD binary_compressed" or "demo scene".
    pub format: String,
    /// PCD `VIEWPOINT` (tx ty tz qw qx qy qz), when the file had one.
    pub viewpoint: Option<[f64; 7]>,
    /// Organized cloud dimensions (width, height) when the file had `HEIGHT > 1`.
    pub organized: Option<(u64, u64)>,
    /// Fields present in the file but not loaded (e.g. `COUNT > 1` descriptors), with the reason.
    pub skipped_fields: Vec<String>,
}

/// Axis-aligned bounding box in the cloud's frame, metres.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Aabb {
    /// Minimum corner.
    pub min: [f32; 3],
    /// Maximum corner.
    pub max: [f32; 3],
}

impl Aabb {
    /// Length of the diagonal, in float64.
    pub fn diagonal(&self) -> f64 {
        self.size()
            .iter()
            .map(|&c| f64::from(c).powi(2))
            .sum::<f64>()
            .sqrt()
    }

    /// Extent along each axis.
    pub fn size(&self) -> [f32; 3] {
        [
            self.max[0] - self.min[0],
            self.max[1] - self.min[1],
            self.max[2] - self.min[2],
        ]
    }

    /// Centre point.
    pub fn center(&self) -> [f32; 3] {
        [
            0.5 * (self.min[0] + self.max[0]),
            0.5 * (self.min[1] + self.max[1]),
            0.5 * (self.min[2] + self.max[2]),
        ]
    }

    /// Bounding box of a set of points, `None` when empty.
    pub fn of_points(points: &[[f32; 3]]) -> Option<Aabb> {
        let first = points.first()?;
        let mut b = Aabb {
            min: *first,
            max: *first,
        };
        for p in points {
            for a in 0..3 {
                b.min[a] = b.min[a].min(p[a]);
                b.max[a] = b.max[a].max(p[a]);
            }
        }
        Some(b)
    }
}

/// The parts of a cloud, before their invariants are checked.
#[derive(Debug, Clone, Default)]
pub struct CloudParts {
    /// Positions in metres.
    pub positions: Vec<[f32; 3]>,
    /// Grey value per point in 0..1.
    pub grey: Vec<f32>,
    /// Colour per point, when the source had colour.
    pub rgb: Option<Vec<[u8; 3]>>,
    /// Extra scalar fields.
    pub scalars: Vec<ScalarField>,
    /// Where the grey values came from.
    pub grey_source: GreySource,
    /// Where the cloud came from.
    pub origin: CloudOrigin,
    /// How many points the loader dropped because a coordinate was NaN or infinite.
    pub nonfinite_dropped: usize,
}

/// A point cloud: structure of arrays, positions `f32` in metres, grey `f32` in 0..1.
#[derive(Debug, Clone)]
pub struct PointCloud {
    parts: CloudParts,
    /// Computed once: the viewport asks every frame.
    bounds: Option<Aabb>,
}

/// A violated cloud invariant.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct InvariantError(pub String);

impl PointCloud {
    /// Builds a cloud, checking every invariant.
    pub fn from_parts(parts: CloudParts) -> Result<Self, InvariantError> {
        let n = parts.positions.len();
        if parts.grey.len() != n {
            return Err(InvariantError(format!(
                "{} grey values for {n} points",
                parts.grey.len()
            )));
        }
        if let Some(rgb) = &parts.rgb
            && rgb.len() != n
        {
            return Err(InvariantError(format!(
                "{} colours for {n} points",
                rgb.len()
            )));
        }
        for s in &parts.scalars {
            if s.values.len() != n {
                return Err(InvariantError(format!(
                    "field {} has {} values for {n} points",
                    s.name,
                    s.values.len()
                )));
            }
        }
        if let Some(i) = parts
            .positions
            .iter()
            .position(|p| !p.iter().all(|c| c.is_finite()))
        {
            return Err(InvariantError(format!(
                "point {i} has a non-finite coordinate"
            )));
        }
        if let Some(i) = parts.grey.iter().position(|g| !(0.0..=1.0).contains(g)) {
            return Err(InvariantError(format!(
                "point {i} has grey value {} outside 0..1",
                parts.grey[i]
            )));
        }
        Ok(PointCloud::assemble(parts))
    }

    /// The cloud of checked parts, its bounds computed.
    fn assemble(parts: CloudParts) -> Self {
        let bounds = Aabb::of_points(&parts.positions);
        PointCloud { parts, bounds }
    }

    /// An empty cloud.
    pub fn empty(origin: CloudOrigin) -> Self {
        PointCloud::assemble(CloudParts {
            origin,
            ..CloudParts::default()
        })
    }

    /// A cloud of coloured points; grey values follow from the colours.
    pub fn from_rgb(
        positions: Vec<[f32; 3]>,
        rgb: Vec<[u8; 3]>,
        origin: CloudOrigin,
    ) -> Result<Self, InvariantError> {
        let (grey, grey_source) = grey_of_colours(&rgb);
        Self::from_parts(CloudParts {
            positions,
            grey,
            rgb: Some(rgb),
            grey_source,
            origin,
            ..CloudParts::default()
        })
    }

    /// A cloud of positions only (grey 0.5, no colour).
    pub fn from_positions(
        positions: Vec<[f32; 3]>,
        origin: CloudOrigin,
    ) -> Result<Self, InvariantError> {
        let grey = vec![0.5; positions.len()];
        Self::from_parts(CloudParts {
            positions,
            grey,
            origin,
            ..CloudParts::default()
        })
    }

    /// Gives the parts back (to modify them and rebuild with [`PointCloud::from_parts`]).
    pub fn into_parts(self) -> CloudParts {
        self.parts
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.parts.positions.len()
    }

    /// True when the cloud has no points.
    pub fn is_empty(&self) -> bool {
        self.parts.positions.is_empty()
    }

    /// Positions in metres.
    pub fn positions(&self) -> &[[f32; 3]] {
        &self.parts.positions
    }

    /// Grey values in 0..1.
    pub fn grey(&self) -> &[f32] {
        &self.parts.grey
    }

    /// Grey value of point `i` in f64, computed from the source colour when there is one so that
    /// variances are not limited by f32 rounding of the grey value.
    pub fn grey_f64(&self, i: usize) -> f64 {
        match &self.parts.rgb {
            Some(rgb) => grey_of_rgb(rgb[i]),
            None => f64::from(self.parts.grey[i]),
        }
    }

    /// Colours, when the source had colour.
    pub fn rgb(&self) -> Option<&[[u8; 3]]> {
        self.parts.rgb.as_deref()
    }

    /// Extra scalar fields.
    pub fn scalars(&self) -> &[ScalarField] {
        &self.parts.scalars
    }

    /// The scalar field called `name`, if any.
    pub fn scalar(&self, name: &str) -> Option<&ScalarField> {
        self.parts.scalars.iter().find(|s| s.name == name)
    }

    /// Where the grey values came from.
    pub fn grey_source(&self) -> GreySource {
        self.parts.grey_source
    }

    /// Where the cloud came from.
    pub fn origin(&self) -> &CloudOrigin {
        &self.parts.origin
    }

    /// Points dropped on load because of a non-finite coordinate.
    pub fn nonfinite_dropped(&self) -> usize {
        self.parts.nonfinite_dropped
    }

    /// A name for messages: the file path or "in-memory cloud".
    pub fn display_name(&self) -> String {
        DisplayName(self.parts.origin.path.as_deref()).to_string()
    }

    /// Bounding box, `None` for an empty cloud (computed once, when the cloud was made).
    pub fn bounds(&self) -> Option<Aabb> {
        self.bounds
    }

    /// The cloud with every coordinate multiplied by `scale` (metres per file unit). Errors
    /// when a scaled coordinate does not fit a float32.
    pub fn scaled(self, scale: f64) -> Result<PointCloud, String> {
        let mut parts = self.parts;
        for p in &mut parts.positions {
            for c in p.iter_mut() {
                let v = (f64::from(*c) * scale) as f32;
                if !v.is_finite() {
                    return Err(format!(
                        "a coordinate of {c} times the scale {scale} is too large"
                    ));
                }
                *c = v;
            }
        }
        Ok(PointCloud::assemble(parts))
    }

    /// A warning when the coordinates look like millimetres: the cloud is more than 50 units
    /// across *and* its points lie about half a unit or more apart (a RealSense frame in
    /// millimetres has points 1–5 units apart; in metres, 0.001–0.005, however large the
    /// scene). `None` otherwise.
    pub fn units_warning(&self) -> Option<String> {
        let b = self.bounds()?;
        let extent = b.size().iter().fold(0.0f32, |m, &s| m.max(s));
        if extent <= 50.0 {
            return None;
        }
        let spacing = self.typical_spacing()?;
        (spacing >= 0.5).then(|| {
            format!(
                "{}: the cloud spans {extent:.1} units with points about {spacing:.2} apart: it looks like millimetres, and tactile works in metres (read it with --units mm, or --scale)",
                self.display_name()
            )
        })
    }

    /// The median distance from a point to its nearest neighbour, over up to 1000 points
    /// spread through the cloud; `None` with fewer than two points.
    pub fn typical_spacing(&self) -> Option<f32> {
        let positions = self.positions();
        if positions.len() < 2 {
            return None;
        }
        let index = crate::texture::Neighbourhoods::build(positions, 32).ok()?;
        let step = (positions.len() / 1000).max(1);
        let mut gaps: Vec<f64> = positions
            .iter()
            .step_by(step)
            .filter_map(|&p| {
                // The point itself comes first; duplicates count as no gap.
                index.nearest(p, 2).get(1).map(|&(_, d)| d)
            })
            .collect();
        if gaps.is_empty() {
            return None;
        }
        let mid = gaps.len() / 2;
        gaps.select_nth_unstable_by(mid, f64::total_cmp);
        Some(gaps[mid] as f32)
    }

    /// The sub-cloud of the points whose `keep` flag is true, in their original order.
    /// Panics never; `keep` shorter than the cloud keeps only the covered points.
    pub fn select(&self, keep: &[bool]) -> PointCloud {
        let take = |i: usize| keep.get(i).copied().unwrap_or(false);
        let p = &self.parts;
        let pick = |len: usize| (0..len).filter(|&i| take(i));
        let positions = pick(p.positions.len()).map(|i| p.positions[i]).collect();
        let grey = pick(p.grey.len()).map(|i| p.grey[i]).collect();
        let rgb = p
            .rgb
            .as_ref()
            .map(|c| pick(c.len()).map(|i| c[i]).collect());
        let scalars = p
            .scalars
            .iter()
            .map(|s| ScalarField {
                name: s.name.clone(),
                values: pick(s.values.len()).map(|i| s.values[i]).collect(),
            })
            .collect();
        PointCloud::assemble(CloudParts {
            positions,
            grey,
            rgb,
            scalars,
            grey_source: p.grey_source,
            origin: p.origin.clone(),
            nonfinite_dropped: p.nonfinite_dropped,
        })
    }

    /// The same cloud with every position moved by `offset_m`.
    pub fn translated(&self, offset_m: [f32; 3]) -> PointCloud {
        let mut parts = self.parts.clone();
        for p in &mut parts.positions {
            for a in 0..3 {
                p[a] += offset_m[a];
            }
        }
        PointCloud::assemble(parts)
    }
}

/// A JSON-ready description of a cloud (`tactile info`).
#[derive(Debug, Clone, serde::Serialize)]
pub struct CloudInfo {
    /// Source file, or the format for in-memory clouds.
    pub file: String,
    /// Format and encoding.
    pub format: String,
    /// Points loaded.
    pub points: usize,
    /// Field names available per point.
    pub fields: Vec<String>,
    /// Fields in the file that were not loaded, with the reason.
    pub skipped_fields: Vec<String>,
    /// Bounding box, absent for an empty cloud.
    pub bounds: Option<Aabb>,
    /// Points dropped for a non-finite coordinate.
    pub nonfinite_dropped: usize,
    /// Whether the points have colour.
    pub has_colour: bool,
    /// Where grey values come from.
    pub grey_source: GreySource,
    /// PCD VIEWPOINT.
    pub viewpoint: Option<[f64; 7]>,
    /// Organized dimensions.
    pub organized: Option<(u64, u64)>,
}

impl PointCloud {
    /// Describes the cloud.
    pub fn info(&self) -> CloudInfo {
        let o = self.origin();
        let mut fields = vec!["x".to_string(), "y".into(), "z".into()];
        if self.rgb().is_some() {
            fields.extend(["red".to_string(), "green".into(), "blue".into()]);
        }
        fields.extend(self.scalars().iter().map(|s| s.name.clone()));
        CloudInfo {
            file: o
                .path
                .as_ref()
                .map_or_else(|| o.format.clone(), |p| p.display().to_string()),
            format: o.format.clone(),
            points: self.len(),
            fields,
            skipped_fields: o.skipped_fields.clone(),
            bounds: self.bounds(),
            nonfinite_dropped: self.nonfinite_dropped(),
            has_colour: self.rgb().is_some(),
            grey_source: self.grey_source(),
            viewpoint: o.viewpoint,
            organized: o.organized,
        }
    }
}
