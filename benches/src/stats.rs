//! Latency histograms (hdrhistogram, ns) and their percentile summaries.

use hdrhistogram::Histogram;
use serde::{Deserialize, Serialize};

/// Largest latency a histogram holds, ns (10 s); larger values are clamped to it.
pub const MAX_TRACKABLE_NS: u64 = 10_000_000_000;

/// A latency histogram in ns, 1 ns … [`MAX_TRACKABLE_NS`], 3 significant digits. Preallocated:
/// recording never allocates.
pub fn latency_histogram() -> Histogram<u64> {
    // The bounds are constants within hdrhistogram's limits (low >= 1, high >= 2 * low,
    // sigfig <= 5), so this cannot fail.
    match Histogram::new_with_bounds(1, MAX_TRACKABLE_NS, 3) {
        Ok(h) => h,
        Err(e) => unreachable!("constant histogram bounds rejected: {e:?}"),
    }
}

/// Records `ns` (clamped to 1 … [`MAX_TRACKABLE_NS`]).
pub fn record(h: &mut Histogram<u64>, ns: u64) {
    h.saturating_record(ns.max(1));
}

/// Percentiles of one histogram, ns. All zero when `count == 0`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct LatencySummary {
    /// Number of values recorded.
    pub count: u64,
    /// Smallest value, ns.
    pub min_ns: u64,
    /// Median, ns.
    pub p50_ns: u64,
    /// 90th percentile, ns.
    pub p90_ns: u64,
    /// 99th percentile, ns.
    pub p99_ns: u64,
    /// 99.9th percentile, ns.
    pub p999_ns: u64,
    /// Largest value, ns.
    pub max_ns: u64,
    /// Mean, ns.
    pub mean_ns: f64,
}

impl LatencySummary {
    /// Summary of `h`.
    pub fn of(h: &Histogram<u64>) -> Self {
        if h.is_empty() {
            return Self::default();
        }
        Self {
            count: h.len(),
            min_ns: h.min(),
            p50_ns: h.value_at_quantile(0.50),
            p90_ns: h.value_at_quantile(0.90),
            p99_ns: h.value_at_quantile(0.99),
            p999_ns: h.value_at_quantile(0.999),
            max_ns: h.max(),
            mean_ns: h.mean(),
        }
    }
}

/// `ns` as µs with one decimal, for tables.
pub fn us(ns: u64) -> String {
    format!("{:.1}", ns as f64 / 1e3)
}

/// Points `(latency_us, fraction_of_samples)` of `h` on logarithmic buckets (ten per decade,
/// the first one from 0 to 1.26 µs), up to the maximum: the shape of the distribution for a
/// figure. Each point sits at the bucket's geometric centre.
pub fn log_buckets(h: &Histogram<u64>) -> Vec<(f64, f64)> {
    if h.is_empty() {
        return Vec::new();
    }
    let bucket = |ns: u64| -> usize {
        let us = ns as f64 / 1e3;
        if us < 1.0 {
            0
        } else {
            (10.0 * us.log10()).floor() as usize
        }
    };
    let mut counts = vec![0u64; bucket(h.max()) + 1];
    for v in h.iter_recorded() {
        let i = bucket(v.value_iterated_to()).min(counts.len() - 1);
        counts[i] += v.count_at_value();
    }
    let total = h.len() as f64;
    counts
        .iter()
        .enumerate()
        .map(|(i, &n)| (10f64.powf((i as f64 + 0.5) / 10.0), n as f64 / total))
        .collect()
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn summary_of_known_values() {
        let mut h = latency_histogram();
        for v in 1..=1000u64 {
            record(&mut h, v * 1000);
        }
        let s = LatencySummary::of(&h);
        assert_eq!(s.count, 1000);
        assert!((s.p50_ns as f64 - 500_000.0).abs() < 1_000.0, "{s:?}");
        assert!((s.p99_ns as f64 - 990_000.0).abs() < 1_000.0, "{s:?}");
        assert!(s.max_ns >= 999_000 && s.max_ns <= 1_001_000);
        assert_eq!(
            LatencySummary::of(&latency_histogram()),
            LatencySummary::default()
        );
    }

    #[test]
    fn clamps_out_of_range() {
        let mut h = latency_histogram();
        record(&mut h, 0);
        record(&mut h, u64::MAX);
        assert_eq!(h.len(), 2);
    }

    #[test]
    fn buckets_sum_to_one() {
        let mut h = latency_histogram();
        for v in [500u64, 2_000, 2_100, 50_000, 1_000_000] {
            record(&mut h, v);
        }
        let b = log_buckets(&h);
        let sum: f64 = b.iter().map(|p| p.1).sum();
        assert!((sum - 1.0).abs() < 1e-9, "{sum} {b:?}");
        assert!(b.last().unwrap().0 >= 1000.0 / 1.2);
    }
}
