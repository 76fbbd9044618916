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

/// Index marking a point outside the crop box (or excluded) in a `kept` map: the core's
/// selection map.
pub const EXCLUDED: u32 = tactile_core::preprocess::NOT_KEPT;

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
/// each: a whole recolour (new features, another mode) of a million points would otherwise
/// hold a frame for tens of milliseconds. A threshold change takes
/// [`recolour_changed_labels`] instead.
pub fn colours(mode: ColourMode, inputs: &ColourInputs<'_>) -> Vec<[u8; 4]> {
    colours_in(mode, inputs, threads_for(inputs.cloud.len()))
}

/// [`colours`] in `threads` contiguous chunks (at least one), the first on this thread.
fn colours_in(mode: ColourMode, inputs: &ColourInputs<'_>, threads: usize) -> Vec<[u8; 4]> {
    let painter = Painter::new(mode, inputs);
    let mut out = vec![[0u8; 4]; inputs.cloud.len()];
    in_chunks(&mut out, threads, |start, to| {
        for (k, c) in to.iter_mut().enumerate() {
            *c = painter.colour(start + k);
        }
        0
    });
    out
}

/// Brings `colours` — made by [`colours`] for `mode` from these inputs but with the labels
/// `before` — up to the labels of `inputs`: only the points whose label changed are coloured
/// again, so that a threshold change costs one pass over the labels instead of a colour for
/// every point (a small step of a threshold slider changes a few labels in a hundred; the
/// frame that applies it is measured by `cargo bench -p tactile-workbench --bench latency`).
/// Returns how many points were coloured again, or `None` (and leaves `colours` as they were)
/// when the colours cannot be updated that way: a mode that shows no labels, no labels or
/// features in `inputs`, or lengths that do not match.
pub fn recolour_changed_labels(
    mode: ColourMode,
    inputs: &ColourInputs<'_>,
    before: &[bool],
    colours: &mut [[u8; 4]],
) -> Option<usize> {
    recolour_in(
        mode,
        inputs,
        before,
        colours,
        threads_for(inputs.cloud.len()),
    )
}

/// [`recolour_changed_labels`] in `threads` contiguous chunks (at least one).
fn recolour_in(
    mode: ColourMode,
    inputs: &ColourInputs<'_>,
    before: &[bool],
    colours: &mut [[u8; 4]],
    threads: usize,
) -> Option<usize> {
    let labels = inputs.labels?;
    let after = &labels.texture[..];
    if !mode.uses_labels()
        || inputs.features.is_none()
        || before.len() != after.len()
        || colours.len() != inputs.cloud.len()
    {
        return None;
    }
    // The crop map (made with the features) holds feature indices, as for [`colours`].
    let shown = inputs.kept.map_or(after.len(), <[u32]>::len);
    if shown != colours.len() {
        return None;
    }
    let painter = Painter::new(mode, inputs);
    let changed = in_chunks(colours, threads, |start, to| {
        let mut changed = 0;
        for (k, c) in to.iter_mut().enumerate() {
            let i = start + k;
            let j = match inputs.kept {
                Some(kept) => kept[i],
                None => i as u32,
            };
            if j != EXCLUDED && before[j as usize] != after[j as usize] {
                *c = painter.colour(i);
                changed += 1;
            }
        }
        changed
    });
    Some(changed)
}

/// How many threads colour a cloud of `points` points.
fn threads_for(points: usize) -> usize {
    if points >= PARALLEL_POINTS {
        std::thread::available_parallelism().map_or(1, usize::from)
    } else {
        1
    }
}

/// Runs `fill(start, chunk)` over `out` in `threads` contiguous chunks (at least one), the
/// first on this thread and each other on a thread of its own (a chunk whose thread cannot
/// start is filled here after the first); returns the sum of what the calls return.
fn in_chunks<T: Send>(
    out: &mut [T],
    threads: usize,
    fill: impl Fn(usize, &mut [T]) -> usize + Sync,
) -> usize {
    let chunk = out.len().div_ceil(threads.max(1)).max(1);
    let fill = &fill;
    let (mut total, left) = std::thread::scope(|s| {
        let mut chunks = out.chunks_mut(chunk).enumerate();
        let first = chunks.next();
        let mut spawned = Vec::new();
        let mut left = Vec::new();
        for (n, to) in chunks {
            let start = n * chunk;
            match std::thread::Builder::new().spawn_scoped(s, move || fill(start, to)) {
                Ok(handle) => spawned.push(handle),
                Err(_) => left.push(n),
            }
        }
        let mut total = first.map_or(0, |(_, to)| fill(0, to));
        for handle in spawned {
            match handle.join() {
                Ok(n) => total += n,
                // As the scope would have: a chunk's panic is the caller's.
                Err(panic) => std::panic::resume_unwind(panic),
            }
        }
        (total, left)
    });
    for n in left {
        let start = n * chunk;
        let end = (start + chunk).min(out.len());
        if let Some(to) = out.get_mut(start..end) {
            total += fill(start, to);
        }
    }
    total
}

/// The colour of each point of a cloud in one mode (see [`colours`]).
struct Painter<'a> {
    mode: ColourMode,
    inputs: &'a ColourInputs<'a>,
    /// The variance colormap's range, in the Variance mode with features only.
    range: Option<(f32, f32)>,
    /// Its lower end and its span, as logarithms.
    log_lo: f32,
    log_span: f32,
    /// The cloud's grey values.
    grey: &'a [f32],
}

impl<'a> Painter<'a> {
    fn new(mode: ColourMode, inputs: &'a ColourInputs<'a>) -> Painter<'a> {
        let range = match (mode, inputs.features) {
            (ColourMode::Variance, Some(_)) => inputs.variance_range,
            _ => None,
        };
        let (log_lo, log_span) = range
            .map(|(lo, hi)| (lo.log10(), (hi.log10() - lo.log10()).max(1e-6)))
            .unwrap_or((0.0, 1.0));
        Painter {
            mode,
            inputs,
            range,
            log_lo,
            log_span,
            grey: inputs.cloud.grey(),
        }
    }

    /// Point `i`'s colour (cloud order).
    #[inline]
    fn colour(&self, i: usize) -> [u8; 4] {
        let inputs = self.inputs;
        let cloud = inputs.cloud;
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
        let rgb = match (self.mode, inputs.features, inputs.labels) {
            (ColourMode::Paper, Some(_), Some(labels)) => {
                if labels.texture[j] {
                    theme::mix(theme::TEXTURE_DARK, theme::TEXTURE_BRIGHT, self.grey[i])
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
                if v > 0.0 && self.range.is_some() {
                    theme::colormap((v.log10() - self.log_lo) / self.log_span)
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
    }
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

    /// The demo scene, its features at r = 0.01, and a crop map that leaves every third point
    /// outside the box (the others keep their own feature).
    fn demo_with_crop() -> (PointCloud, Features, Vec<u32>) {
        let cloud = tactile_core::demo::demo_cloud();
        let params = FeatureParams {
            radius_m: 0.01,
            ..FeatureParams::default()
        };
        let features =
            compute_features(&cloud, &params, Control::default()).expect("demo features");
        let kept = (0..cloud.len() as u32)
            .map(|i| if i % 3 == 0 { EXCLUDED } else { i })
            .collect();
        (cloud, features, kept)
    }

    #[test]
    fn every_mode_colours_the_same_in_any_number_of_chunks() {
        let (cloud, features, kept) = demo_with_crop();
        let labels = classify(&features, &Thresholds::default()).expect("labels");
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

    #[test]
    fn a_threshold_change_colours_again_only_the_changed_labels_as_a_whole_recolour_would() {
        let (cloud, features, kept) = demo_with_crop();
        let range = variance_range(&features);
        // A slider's small steps, larger jumps, and back to where it started.
        let steps = [
            (0.15, 0.002),
            (0.16, 0.002),
            (0.17, 0.002),
            (0.17, 0.0021),
            (0.6, 0.002),
            (0.0, 0.0),
            (0.15, 0.002),
            (0.15, 0.002),
        ];
        let labels: Vec<Classification> = steps
            .iter()
            .map(|&(normal, variance)| {
                classify(&features, &Thresholds { normal, variance }).expect("labels")
            })
            .collect();
        for mode in [ColourMode::Paper, ColourMode::Label] {
            for (kept, show_excluded) in [
                (None, false),
                (Some(&kept[..]), false),
                (Some(&kept[..]), true),
            ] {
                let inputs = |labels| ColourInputs {
                    cloud: &cloud,
                    features: Some(&features),
                    labels: Some(labels),
                    kept,
                    show_excluded,
                    variance_range: range,
                };
                for threads in [1, 2, 7] {
                    let mut shown = colours(mode, &inputs(&labels[0]));
                    let mut small_step = false;
                    for pair in labels.windows(2) {
                        let (before, after) = (&pair[0].texture, &pair[1]);
                        let changed =
                            recolour_in(mode, &inputs(after), before, &mut shown, threads)
                                .expect("updated in place");
                        assert!(
                            shown == colours(mode, &inputs(after)),
                            "{mode:?}, {threads} threads"
                        );
                        // Exactly the shown points whose label changed.
                        let flipped = (0..cloud.len())
                            .filter(|&i| {
                                let j = kept.map_or(i as u32, |k| k[i]);
                                j != EXCLUDED && before[j as usize] != after.texture[j as usize]
                            })
                            .count();
                        assert_eq!(changed, flipped, "{mode:?}, {threads} threads");
                        small_step |= changed > 0 && changed * 20 < cloud.len();
                    }
                    assert!(small_step, "no step changed a few labels only");
                }
            }
        }
        // Modes that show no labels, and inputs that do not match, are left to a whole
        // recolour: the colours stay as they were.
        let whole = |labels| ColourInputs {
            cloud: &cloud,
            features: Some(&features),
            labels,
            kept: None,
            show_excluded: false,
            variance_range: range,
        };
        let before = &labels[0].texture;
        for mode in ColourMode::ALL {
            let mut shown = colours(mode, &whole(Some(&labels[0])));
            let untouched = shown.clone();
            let none = |shown: &mut Vec<[u8; 4]>, inputs: &ColourInputs<'_>, before: &[bool]| {
                recolour_changed_labels(mode, inputs, before, shown).is_none()
            };
            if !mode.uses_labels() {
                assert!(
                    none(&mut shown, &whole(Some(&labels[4])), before),
                    "{mode:?}"
                );
            }
            assert!(none(&mut shown, &whole(None), before), "{mode:?}");
            assert!(none(&mut shown, &whole(Some(&labels[4])), &before[1..]));
            let mut short = shown[1..].to_vec();
            assert!(none(&mut short, &whole(Some(&labels[4])), before));
            assert!(shown == untouched, "{mode:?}");
        }
    }
}
