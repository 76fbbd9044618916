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
                    let k = ((x - min_x) / bin_width)
                        .floor()
                        .clamp(0.0, (BINS - 1) as f64);
                    counts[k as usize] += 1;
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
        let logs = || {
            features
                .variance
                .iter()
                .filter(|v| **v > 0.0)
                .map(|v| f64::from(*v).log10())
        };
        let lo = logs().fold(f64::INFINITY, f64::min);
        let hi = logs().fold(f64::NEG_INFINITY, f64::max);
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
