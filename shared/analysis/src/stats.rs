//! Small statistics helpers.

/// Root mean square of `values`; `None` for an empty iterator.
pub fn rms(values: impl IntoIterator<Item = f64>) -> Option<f64> {
    let (mut sum, mut n) = (0.0, 0usize);
    for v in values {
        sum += v * v;
        n += 1;
    }
    (n > 0).then(|| (sum / n as f64).sqrt())
}

/// Nearest-rank percentile `p` (in `[0, 100]`) of `sorted` (ascending): the smallest value with
/// at least `p` % of the values at or below it. `None` for an empty slice or a `p` outside
/// `[0, 100]` (NaN included).
pub fn percentile_nearest_rank(sorted: &[u64], p: f64) -> Option<u64> {
    if sorted.is_empty() || !(0.0..=100.0).contains(&p) {
        return None;
    }
    let rank = ((p / 100.0) * sorted.len() as f64).ceil() as usize;
    sorted.get(rank.clamp(1, sorted.len()) - 1).copied()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rms_of_known_values() {
        assert_eq!(rms([]), None);
        assert_eq!(rms([3.0, -4.0]), Some((12.5f64).sqrt()));
        assert_eq!(rms([2.0; 10]), Some(2.0));
    }

    #[test]
    fn nearest_rank_percentiles() {
        let v: Vec<u64> = (1..=100).collect();
        assert_eq!(percentile_nearest_rank(&v, 50.0), Some(50));
        assert_eq!(percentile_nearest_rank(&v, 99.0), Some(99));
        assert_eq!(percentile_nearest_rank(&v, 100.0), Some(100));
        assert_eq!(percentile_nearest_rank(&v, 0.0), Some(1));
        assert_eq!(percentile_nearest_rank(&[7], 99.0), Some(7));
        assert_eq!(percentile_nearest_rank(&[1, 2, 3], 50.0), Some(2));
        assert_eq!(percentile_nearest_rank(&[], 50.0), None);
        assert_eq!(percentile_nearest_rank(&v, f64::NAN), None);
        assert_eq!(percentile_nearest_rank(&v, 101.0), None);
    }
}
