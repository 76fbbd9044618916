//! Colour modes: from a cloud, its features and labels to per-point colours for the viewport.

use tactile_core::PointCloud;
use tactile_core::texture::{Classification, Features};

use crate::theme;

/// How points are coloured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum ColourMode {
    /// The paper's: texture points blue→cyan by grey, the rest green.
    Paper,
    /// The cloud's own RGB, or its grey.
    Original,
    /// abs_ny through the colormap, 0..1.
    AbsNy,
    /// Variance through the colormap on a log scale.
    Variance,
    /// Texture or not, nothing else.
    Label,
    /// Degenerate points highlighted over a dimmed grey.
    Degenerate,
}

impl ColourMode {
    /// Every mode, in menu order.
    pub const ALL: [ColourMode; 6] = [
        ColourMode::Paper,
        ColourMode::Original,
        ColourMode::AbsNy,
        ColourMode::Variance,
        ColourMode::Label,
        ColourMode::Degenerate,
    ];

    /// Label for menus.
    pub fn label(self) -> &'static str {
        match self {
            ColourMode::Paper => "Paper (texture blue–cyan, rest green)",
            ColourMode::Original => "Original colour",
            ColourMode::AbsNy => "abs_ny",
            ColourMode::Variance => "Variance (log)",
            ColourMode::Label => "Label only",
            ColourMode::Degenerate => "Degenerate highlighted",
        }
    }

    /// Whether this mode shows the labels (and so changes with the thresholds).
    pub fn uses_labels(self) -> bool {
        matches!(self, ColourMode::Paper | ColourMode::Label)
    }
}

/// The variance range the colormap spans: the 1st to 99th percentile of positive variances.
pub fn variance_range(features: &Features) -> Option<(f32, f32)> {
    let mut positive: Vec<f32> = features
        .variance
        .iter()
        .copied()
        .filter(|v| *v > 0.0)
        .collect();
    if positive.is_empty() {
        return None;
    }
    let n = positive.len();
    let lo_at = n / 100;
    let hi_at = (n * 99 / 100).min(n - 1);
    let (_, lo, _) = positive.select_nth_unstable_by(lo_at, f32::total_cmp);
    let lo = *lo;
    let (_, hi, _) = positive.select_nth_unstable_by(hi_at, f32::total_cmp);
    Some((lo, hi.max(lo * 1.0001)))
}

/// What the colours are computed from. `kept` maps cloud indices to feature indices (`None` =
/// outside the crop box) when a crop is active.
pub struct ColourInputs<'a> {
    /// The full cloud, as displayed.
    pub cloud: &'a PointCloud,
    /// Features of the kept points, if computed.
    pub features: Option<&'a Features>,
    /// Labels of the kept points, if classified.
    pub labels: Option<&'a Classification>,
    /// Cloud index → feature index, when a crop is active.
    pub kept: Option<&'a [u32]>,
    /// Show points outside the crop box (dimmed) instead of hiding them.
    pub show_excluded: bool,
    /// The variance colormap's range, computed once per result.
    pub variance_range: Option<(f32, f32)>,
}

/// Index marking a point outside the crop box in a `kept` map.
pub const EXCLUDED: u32 = u32::MAX;

fn original(cloud: &PointCloud, i: usize) -> [u8; 3] {
    match cloud.rgb() {
        Some(rgb) => rgb[i],
        None => {
            let g = theme::round_u8(cloud.grey()[i].clamp(0.0, 1.0) * 255.0);
            [g, g, g]
        }
    }
}

/// Clouds of at least this many points are coloured on every core (below it a thread's start
/// costs more than it saves).
const PARALLEL_POINTS: usize = 1 << 16;

/// Per-point RGBA for `mode`; alpha 0 hides a point. Falls back to the original colours while
/// features or labels are not available yet.
///
/// Large clouds are coloured in as many contiguous chunks as there are cores, one thread
/// each: this runs in the frame that applies a threshold change. On a 1M-point sheet, on the
/// Skylake of session 25, that frame took 30-43 ms with one thread and libm's rounding (the
/// colours alone ~19 ms), 22 ms with both changes (the colours alone 9-15 ms on two cores
/// that a neighbour shares, 15 on one); 8-11 ms before either on the Zen 5 of session 22.
pub fn colours(mode: ColourMode, inputs: &ColourInputs<'_>) -> Vec<[u8; 4]> {
    let threads = std::thread::available_parallelism().map_or(1, usize::from);
    let threads = if inputs.cloud.len() >= PARALLEL_POINTS {
        threads
    } else {
        1
    };
    colours_in(mode, inputs, threads)
}

/// [`colours`] in `threads` contiguous chunks (at least one), the first on this thread.
fn colours_in(mode: ColourMode, inputs: &ColourInputs<'_>, threads: usize) -> Vec<[u8; 4]> {
    let cloud = inputs.cloud;
    let range = match (mode, inputs.features) {
        (ColourMode::Variance, Some(_)) => inputs.variance_range,
        _ => None,
    };
    let (log_lo, log_span) = range
        .map(|(lo, hi)| (lo.log10(), (hi.log10() - lo.log10()).max(1e-6)))
        .unwrap_or((0.0, 1.0));
    let grey = cloud.grey();
    let colour = |i: usize| {
        let j = match inputs.kept {
            Some(kept) => kept[i],
            None => i as u32,
        };
        if j == EXCLUDED {
            return if inputs.show_excluded {
                let [r, g, b] = theme::EXCLUDED;
                [r, g, b, 255]
            } else {
                [0, 0, 0, 0]
            };
        }
        let j = j as usize;
        let rgb = match (mode, inputs.features, inputs.labels) {
            (ColourMode::Paper, Some(_), Some(labels)) => {
                if labels.texture[j] {
                    theme::mix(theme::TEXTURE_DARK, theme::TEXTURE_BRIGHT, grey[i])
                } else {
                    theme::NOT_TEXTURE
                }
            }
            (ColourMode::Label, Some(_), Some(labels)) => {
                if labels.texture[j] {
                    theme::LABEL_TEXTURE
                } else {
                    theme::LABEL_OTHER
                }
            }
            (ColourMode::AbsNy, Some(f), _) => {
                if f.degenerate[j] {
                    theme::LABEL_OTHER
                } else {
                    theme::colormap(f.abs_ny[j])
                }
            }
            (ColourMode::Variance, Some(f), _) => {
                let v = f.variance[j];
                if v > 0.0 && range.is_some() {
                    theme::colormap((v.log10() - log_lo) / log_span)
                } else {
                    theme::colormap(0.0)
                }
            }
            (ColourMode::Degenerate, Some(f), _) => {
                if f.degenerate[j] {
                    theme::DEGENERATE
                } else {
                    theme::mix([0, 0, 0], original(cloud, i), 0.45)
                }
            }
            _ => original(cloud, i),
        };
        [rgb[0], rgb[1], rgb[2], 255]
    };
    let mut out = vec![[0u8; 4]; cloud.len()];
    let chunk = cloud.len().div_ceil(threads.max(1)).max(1);
    let fill = |start: usize, to: &mut [[u8; 4]]| {
        for (k, c) in to.iter_mut().enumerate() {
            *c = colour(start + k);
        }
    };
    std::thread::scope(|s| {
        let mut chunks = out.chunks_mut(chunk).enumerate();
        let first = chunks.next();
        let mut here = Vec::new();
        for (n, to) in chunks {
            // A thread that cannot start leaves its chunk to this one.
            let start = n * chunk;
            let spawned = std::thread::Builder::new().spawn_scoped(s, move || fill(start, to));
            if spawned.is_err() {
                here.push(n);
            }
        }
        if let Some((_, to)) = first {
            fill(0, to);
        }
        here
    })
    .into_iter()
    .for_each(|n| {
        let start = n * chunk;
        let end = (start + chunk).min(out.len());
        if let Some(to) = out.get_mut(start..end) {
            fill(start, to);
        }
    });
    out
}

/// A legend entry: a swatch (or a gradient between two colours) and its meaning.
pub struct LegendEntry {
    /// Colours: one for a swatch, several for a gradient.
    pub colours: Vec<[u8; 3]>,
    /// What it means.
    pub text: String,
}

/// The legend of `mode`.
pub fn legend(mode: ColourMode, variance_range: Option<(f32, f32)>) -> Vec<LegendEntry> {
    let ramp: Vec<[u8; 3]> = (0..=8).map(|k| theme::colormap(k as f32 / 8.0)).collect();
    let entry = |colours: Vec<[u8; 3]>, text: &str| LegendEntry {
        colours,
        text: text.to_owned(),
    };
    match mode {
        ColourMode::Paper => vec![
            entry(
                vec![theme::TEXTURE_DARK, theme::TEXTURE_BRIGHT],
                "texture point, dark to bright grey",
            ),
            entry(vec![theme::NOT_TEXTURE], "not a texture point"),
        ],
        ColourMode::Original => vec![entry(
            vec![[0, 0, 0], [255, 255, 255]],
            "the cloud's own colour or grey",
        )],
        ColourMode::AbsNy => vec![
            entry(ramp, "abs_ny 0 to 1"),
            entry(vec![theme::LABEL_OTHER], "degenerate (no normal)"),
        ],
        ColourMode::Variance => {
            let text = match variance_range {
                Some((lo, hi)) => {
                    format!("variance {lo:.2e} to {hi:.2e} (log, 1st–99th percentile)")
                }
                None => "variance (log scale)".to_owned(),
            };
            vec![entry(ramp, &text)]
        }
        ColourMode::Label => vec![
            entry(vec![theme::LABEL_TEXTURE], "texture point"),
            entry(vec![theme::LABEL_OTHER], "not a texture point"),
        ],
        ColourMode::Degenerate => vec![
            entry(vec![theme::DEGENERATE], "degenerate: normal undefined"),
            entry(vec![[60, 60, 60], [115, 115, 115]], "other points, dimmed"),
        ],
    }
}

/// Paints manual overrides over computed colours, distinctly (see the theme's `OVERRIDE_*`).
pub fn overlay_overrides(
    colours: &mut [[u8; 4]],
    overrides: &tactile_core::dataset::ViewOverrides,
) {
    for (set, [r, g, b]) in [
        (&overrides.texture, theme::OVERRIDE_TEXTURE),
        (&overrides.not_texture, theme::OVERRIDE_NOT_TEXTURE),
        (&overrides.excluded, theme::OVERRIDE_EXCLUDED),
    ] {
        for &i in set {
            if let Some(c) = colours.get_mut(i as usize) {
                *c = [r, g, b, 255];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tactile_core::texture::{Control, FeatureParams, Thresholds, classify, compute_features};

    #[test]
    fn every_mode_colours_the_same_in_any_number_of_chunks() {
        let cloud = tactile_core::demo::demo_cloud();
        let params = FeatureParams {
            radius_m: 0.01,
            ..FeatureParams::default()
        };
        let features =
            compute_features(&cloud, &params, Control::default()).expect("demo features");
        let labels = classify(&features, &Thresholds::default()).expect("labels");
        // Every third point outside the crop box; the others keep their own feature.
        let kept: Vec<u32> = (0..cloud.len() as u32)
            .map(|i| if i % 3 == 0 { EXCLUDED } else { i })
            .collect();
        let range = variance_range(&features);
        assert!(range.is_some());
        for mode in ColourMode::ALL {
            for (kept, show_excluded) in [
                (None, false),
                (Some(&kept[..]), false),
                (Some(&kept[..]), true),
            ] {
                for (features, labels) in [(None, None), (Some(&features), Some(&labels))] {
                    let inputs = ColourInputs {
                        cloud: &cloud,
                        features,
                        labels,
                        kept,
                        show_excluded,
                        variance_range: range,
                    };
                    let one = colours_in(mode, &inputs, 1);
                    assert_eq!(one.len(), cloud.len());
                    for threads in [2, 3, 7, 64] {
                        assert!(
                            colours_in(mode, &inputs, threads) == one,
                            "{mode:?} in {threads} chunks"
                        );
                    }
                    assert!(colours(mode, &inputs) == one, "{mode:?}");
                    if kept.is_some() {
                        let hidden = one[0][3] == 0;
                        assert_eq!(hidden, !show_excluded, "{mode:?}");
                    }
                }
            }
        }
        // A cloud of one point, and of none.
        for n in [1, 0] {
            let small = cloud.select(&(0..cloud.len()).map(|i| i < n).collect::<Vec<_>>());
            let inputs = ColourInputs {
                cloud: &small,
                features: None,
                labels: None,
                kept: None,
                show_excluded: false,
                variance_range: None,
            };
            assert_eq!(colours_in(ColourMode::Original, &inputs, 2).len(), n);
        }
    }
}
