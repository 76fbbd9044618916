//! Histograms of abs_ny (linear) and variance (log10), computed once per feature result.

use tactile_core::texture::Features;

/// Bins of a histogram over `[min_x, max_x]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Histogram {
    /// Left edge of the first bin (log10 units for variance).
    pub min_x: f64,
    /// Width of a bin.
    pub bin_width: f64,
    /// Count per bin.
    pub counts: Vec<u32>,
    /// Values that could not be placed (zero variance on the log axis, degenerate normals).
    pub left_out: usize,
}

const BINS: usize = 64;

impl Histogram {
    fn build(values: impl Iterator<Item = Option<f64>>, min_x: f64, max_x: f64) -> Histogram {
        let bin_width = ((max_x - min_x) / BINS as f64).max(1e-12);
        let mut counts = vec![0u32; BINS];
        let mut left_out = 0;
        for v in values {
            match v {
                Some(x) if x.is_finite() => {
                    // Below the range the cast gives 0, above it `min` the last bin, as a
                    // clamp would; within it, truncation is the floor. (`f64::floor` is a
                    // call into libm on baseline x86-64, which has no rounding instruction,
                    // and would be the pass's main cost.)
                    let k = (((x - min_x) / bin_width) as usize).min(BINS - 1);
                    counts[k] += 1;
                }
                _ => left_out += 1,
            }
        }
        Histogram {
            min_x,
            bin_width,
            counts,
            left_out,
        }
    }

    /// abs_ny of the non-degenerate points over 0..1.
    pub fn abs_ny(features: &Features) -> Histogram {
        let values = features
            .abs_ny
            .iter()
            .zip(&features.degenerate)
            .map(|(&a, &d)| (!d).then_some(f64::from(a)));
        Histogram::build(values, 0.0, 1.0)
    }

    /// log10 of the positive variances, over their range (zeros are left out).
    pub fn log_variance(features: &Features) -> Histogram {
        // The range from the extreme variances (log10 is monotone), so that the logarithm is
        // taken once a point, in the binning pass, not three times: on a live radius change
        // this histogram is on the path to the frame that shows the result.
        let positive = features.variance.iter().filter(|v| **v > 0.0);
        let (min_v, max_v) = positive.fold((f32::INFINITY, 0.0f32), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
        let (lo, hi) = (f64::from(min_v).log10(), f64::from(max_v).log10());
        let (lo, hi) = if lo.is_finite() {
            (lo.floor().min(-6.0), hi.ceil().max(lo + 1.0))
        } else {
            (-6.0, 0.0)
        };
        let values = features
            .variance
            .iter()
            .map(|&v| (v > 0.0).then(|| f64::from(v).log10()));
        Histogram::build(values, lo, hi)
    }

    /// Right edge of the last bin.
    pub fn max_x(&self) -> f64 {
        self.min_x + self.bin_width * self.counts.len() as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tactile_core::texture::{Control, FeatureParams, compute_features};

    /// The range and bins as first written: the logarithm of every positive variance, its
    /// lowest and highest for the range.
    fn three_pass(features: &Features) -> Histogram {
        let logs: Vec<Option<f64>> = features
            .variance
            .iter()
            .map(|&v| (v > 0.0).then(|| f64::from(v).log10()))
            .collect();
        let positive = || logs.iter().flatten().copied();
        let (lo, hi) = match (positive().reduce(f64::min), positive().reduce(f64::max)) {
            (Some(lo), Some(hi)) => (lo.floor().min(-6.0), hi.ceil().max(lo + 1.0)),
            _ => (-6.0, 0.0),
        };
        Histogram::build(logs.into_iter(), lo, hi)
    }

    #[test]
    fn values_below_above_and_at_the_edges_go_to_the_bins_a_floor_and_clamp_gives() {
        let values = [
            -5.0,
            -1e-300,
            0.0,
            1e-300,
            0.5 / 64.0,
            1.0 / 64.0,
            0.5,
            63.0 / 64.0 - 1e-12,
            63.0 / 64.0,
            1.0,
            1.0 + 1e-9,
            1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        let h = Histogram::build(values.iter().map(|&v| Some(v)), 0.0, 1.0);
        let mut expected = vec![0u32; BINS];
        for v in values.into_iter().filter(|v| v.is_finite()) {
            expected[(v * 64.0).floor().clamp(0.0, 63.0) as usize] += 1;
        }
        assert_eq!(h.counts, expected);
        assert_eq!(h.left_out, 3);
        assert_eq!(
            (h.counts[0], h.counts[1], h.counts[62], h.counts[63]),
            (5, 1, 1, 4)
        );
        let none = Histogram::build([None, Some(0.25)].into_iter(), 0.0, 1.0);
        assert_eq!((none.left_out, none.counts[16]), (1, 1));
    }

    #[test]
    fn log_variance_bins_as_three_passes_did() {
        let cloud = tactile_core::demo::demo_cloud();
        let params = FeatureParams {
            radius_m: 0.01,
            ..FeatureParams::default()
        };
        let mut features =
            compute_features(&cloud, &params, Control::default()).expect("demo features");
        let same = |f: &Features| {
            let (a, b) = (Histogram::log_variance(f), three_pass(f));
            assert_eq!(
                (a.min_x, a.bin_width, a.left_out),
                (b.min_x, b.bin_width, b.left_out)
            );
            assert_eq!(a.counts, b.counts);
            a
        };
        let h = same(&features);
        assert!(
            h.counts.iter().filter(|&&c| c > 0).count() > 5,
            "{:?}",
            h.counts
        );
        // Zeros are left out; a single positive value; none at all.
        features.variance[..100].fill(0.0);
        same(&features);
        features.variance.fill(0.0);
        features.variance[7] = 0.25;
        same(&features);
        features.variance.fill(0.0);
        assert_eq!(same(&features).left_out, features.variance.len());
    }
}
