//! Sample quantiles by linear interpolation between order statistics (Hyndman & Fan type 7,
//! the default of R and NumPy): for sorted x₀ ≤ … ≤ x_{n−1} and 0 ≤ q ≤ 1, h = (n − 1) q,
//! Q(q) = x_⌊h⌋ + (h − ⌊h⌋)(x_⌊h⌋₊₁ − x_⌊h⌋).

/// The q-quantile of an ascending `sorted` sample. `None` for an empty sample, q outside
/// [0, 1], or a non-finite result. The caller sorts (e.g. with `f64::total_cmp`).
pub fn quantile_sorted(sorted: &[f64], q: f64) -> Option<f64> {
    if sorted.is_empty() || !(0.0..=1.0).contains(&q) {
        return None;
    }
    let h = (sorted.len() - 1) as f64 * q;
    let i = h.floor() as usize;
    let frac = h - i as f64;
    let x = match sorted.get(i + 1) {
        Some(&next) if frac > 0.0 => sorted[i] + frac * (next - sorted[i]),
        _ => sorted[i],
    };
    super::finite(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_between_order_statistics() {
        let x = [1.0, 2.0, 4.0, 8.0, 16.0];
        assert_eq!(quantile_sorted(&x, 0.0), Some(1.0));
        assert_eq!(quantile_sorted(&x, 0.5), Some(4.0));
        assert_eq!(quantile_sorted(&x, 1.0), Some(16.0));
        // h = 4 · 0.95 = 3.8: 8 + 0.8 · 8 = 14.4.
        assert!((quantile_sorted(&x, 0.95).expect("defined") - 14.4).abs() < 1e-12);
        // Even n: the median is the midpoint.
        assert_eq!(quantile_sorted(&[1.0, 3.0], 0.5), Some(2.0));
        assert_eq!(quantile_sorted(&[7.0], 0.95), Some(7.0));
        assert_eq!(quantile_sorted(&[], 0.5), None);
        assert_eq!(quantile_sorted(&x, 1.5), None);
    }
}
