//! Correlation of two paired samples: Pearson's r with its two-sided p-value, and Spearman's ρ.
//!
//! - Pearson: r = Sxy / √(Sxx Syy) with the sums of products of deviations from the means (two
//!   passes, fixed order). Under H₀ (no correlation, bivariate normal) t = r √((n − 2)/(1 − r²))
//!   has a Student-t distribution with n − 2 degrees of freedom; p = P(|T| ≥ |t|).
//! - Spearman: ρ = Pearson's r of the ranks, ties given the average of the ranks they span
//!   (the "fractional ranking" of e.g. Press et al., Numerical Recipes §14.6).
//!
//! Both need n ≥ 3 pairs and non-zero variance in each sample; otherwise `None`.

use serde::Serialize;

use super::{finite, student_t::t_two_sided_p};

/// Fewest pairs for which a correlation (and its p-value, with n − 2 ≥ 1 dof) is computed.
pub const MIN_PAIRS: usize = 3;

/// Pearson's correlation coefficient and its significance.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Pearson {
    /// Number of pairs.
    pub n: usize,
    /// r, in [−1, 1].
    pub r: f64,
    /// Two-sided p-value of H₀: ρ = 0 (Student t, n − 2 dof); 0 when |r| = 1.
    pub p: f64,
}

/// The means' deviations sums (Sxx, Syy, Sxy) for equally long, finite samples.
fn deviation_sums(x: &[f64], y: &[f64]) -> (f64, f64, f64) {
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for (&a, &b) in x.iter().zip(y) {
        let (dx, dy) = (a - mx, b - my);
        sxx += dx * dx;
        syy += dy * dy;
        sxy += dx * dy;
    }
    (sxx, syy, sxy)
}

fn usable(x: &[f64], y: &[f64]) -> bool {
    x.len() == y.len() && x.len() >= MIN_PAIRS && x.iter().chain(y).all(|v| v.is_finite())
}

/// Pearson's r of the pairs (x[i], y[i]) and its two-sided p-value. `None` when the lengths
/// differ, n < 3, a value is not finite, or either sample has zero variance.
pub fn pearson(x: &[f64], y: &[f64]) -> Option<Pearson> {
    if !usable(x, y) {
        return None;
    }
    let (sxx, syy, sxy) = deviation_sums(x, y);
    if !(sxx > 0.0 && syy > 0.0) {
        return None;
    }
    // √(Sxx Syy) in one root (exact when the product is a square, so identical samples give
    // r = 1 exactly); the product of roots only if the product would overflow.
    let prod = sxx * syy;
    let denom = if prod.is_finite() { prod.sqrt() } else { sxx.sqrt() * syy.sqrt() };
    let r = finite(sxy / denom)?.clamp(-1.0, 1.0);
    let n = x.len();
    let p = if r.abs() == 1.0 {
        0.0
    } else {
        let dof = (n - 2) as f64;
        t_two_sided_p(r * (dof / (1.0 - r * r)).sqrt(), dof)?
    };
    Some(Pearson { n, r, p })
}

/// Ranks 1..=n of `x` (ascending, by `f64::total_cmp`), tied values sharing the mean of the
/// ranks they span: ranks([10, 20, 20, 5]) = [2, 3.5, 3.5, 1].
pub fn ranks(x: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..x.len()).collect();
    order.sort_by(|&a, &b| x[a].total_cmp(&x[b]));
    let mut out = vec![0.0; x.len()];
    let mut start = 0;
    while start < order.len() {
        let mut end = start + 1;
        while end < order.len() && x[order[end]] == x[order[start]] {
            end += 1;
        }
        // Positions start..end (0-based) hold ranks start+1..=end; their mean is (start+1+end)/2.
        let rank = (start + 1 + end) as f64 / 2.0;
        for &i in &order[start..end] {
            out[i] = rank;
        }
        start = end;
    }
    out
}

/// Spearman's ρ of the pairs (x[i], y[i]): Pearson's r of their average ranks. `None` under
/// the same conditions as [`pearson`] (zero variance meaning all values tied).
pub fn spearman(x: &[f64], y: &[f64]) -> Option<f64> {
    if !usable(x, y) {
        return None;
    }
    pearson(&ranks(x), &ranks(y)).map(|p| p.r)
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;
    use proptest::test_runner::RngSeed;

    use super::*;

    fn close(a: f64, b: f64, rel: f64) -> bool {
        (a - b).abs() <= rel * a.abs().max(b.abs())
    }

    /// x = 1..5, y = 2, 4, 5, 4, 5: means 3 and 4, Sxx = 10, Syy = 6, Sxy = 6,
    /// r = 6/√60 = 0.774596669…, t = r √(3/(1 − 0.6)) = √4.5 = 2.121320…, p(3 dof) = 0.124…
    #[test]
    fn pearson_hand_computed() {
        let c = pearson(&[1.0, 2.0, 3.0, 4.0, 5.0], &[2.0, 4.0, 5.0, 4.0, 5.0]).expect("defined");
        assert_eq!(c.n, 5);
        assert!(close(c.r, 6.0 / 60.0_f64.sqrt(), 1e-14));
        // Two-sided p of t = √4.5 with 3 dof, which equals 1 − I_{3/7.5}… = 0.12402706…
        let p = t_two_sided_p(4.5_f64.sqrt(), 3.0).expect("defined");
        assert!(close(c.p, p, 1e-12));
        assert!(close(c.p, 0.124_027_06, 1e-6), "p = {}", c.p);
    }

    #[test]
    fn perfect_and_undefined_correlations() {
        let x = [1.0, 2.0, 3.0, 4.0];
        let c = pearson(&x, &[-2.0, -4.0, -6.0, -8.0]).expect("defined");
        assert_eq!((c.r, c.p), (-1.0, 0.0), "Sxx Syy = 5 · 20 is a square: exact");
        // Not exactly representable: r within a few ε of 1, p within a few ε of 0.
        let c = pearson(&[0.1, 0.2, 0.3, 0.7], &[0.3, 0.6, 0.9, 2.1]).expect("defined");
        assert!(1.0 - c.r <= 4.0 * f64::EPSILON && c.p <= 1e-7, "{c:?}");
        assert_eq!(pearson(&x, &[5.0; 4]), None, "zero variance");
        assert_eq!(pearson(&x[..2], &[1.0, 2.0]), None, "n < 3");
        assert_eq!(pearson(&x, &[1.0, 2.0, 3.0]), None, "lengths differ");
        assert_eq!(pearson(&x, &[1.0, f64::NAN, 3.0, 4.0]), None, "NaN");
        assert_eq!(spearman(&x, &[5.0; 4]), None);
    }

    #[test]
    fn ranks_average_ties() {
        assert_eq!(ranks(&[10.0, 20.0, 20.0, 5.0]), vec![2.0, 3.5, 3.5, 1.0]);
        assert_eq!(ranks(&[3.0, 3.0, 3.0]), vec![2.0, 2.0, 2.0]);
        assert_eq!(ranks(&[]), Vec::<f64>::new());
    }

    /// x = 1..5, y = 1, 3, 2, 5, 4: rank differences 0, 1, 1, 1, 1, Σd² = 4,
    /// ρ = 1 − 6·4/(5·24) = 0.8 (no ties, so the d² formula holds exactly).
    /// With ties, y = 1, 2, 2, 4, 5 → ranks 1, 2.5, 2.5, 4, 5, Pearson of (1..5, those) =
    /// 9.5/√(10·9.5) = 0.974679434…
    #[test]
    fn spearman_hand_computed() {
        let x = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert!(close(spearman(&x, &[1.0, 3.0, 2.0, 5.0, 4.0]).expect("defined"), 0.8, 1e-14));
        let tied = spearman(&x, &[1.0, 2.0, 2.0, 4.0, 5.0]).expect("defined");
        assert!(close(tied, 9.5 / 95.0_f64.sqrt(), 1e-14), "ρ = {tied}");
        // Monotone but non-linear: ρ = 1, r < 1.
        let y: Vec<f64> = x.iter().map(|v: &f64| v.powi(4)).collect();
        assert_eq!(spearman(&x, &y), Some(1.0));
        assert!(pearson(&x, &y).expect("defined").r < 0.99);
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 256, rng_seed: RngSeed::Fixed(0xc0e), ..ProptestConfig::default() })]

        #[test]
        fn pearson_r_is_in_range(pairs in prop::collection::vec((-1e3..1e3_f64, -1e3..1e3_f64), 3..40)) {
            let (x, y): (Vec<f64>, Vec<f64>) = pairs.into_iter().unzip();
            if let Some(c) = pearson(&x, &y) {
                prop_assert!((-1.0..=1.0).contains(&c.r), "r = {}", c.r);
                prop_assert!((0.0..=1.0).contains(&c.p), "p = {}", c.p);
            }
        }

        /// Integer-valued y (ties allowed) under exp(y/4), strictly increasing and exact enough
        /// that distinct integers stay distinct: the ranks, and so ρ, are unchanged.
        #[test]
        fn spearman_is_invariant_under_increasing_transforms(
            pairs in prop::collection::vec((-50..50_i32, -20..20_i32), 3..40)
        ) {
            let x: Vec<f64> = pairs.iter().map(|p| f64::from(p.0)).collect();
            let y: Vec<f64> = pairs.iter().map(|p| f64::from(p.1)).collect();
            let fy: Vec<f64> = y.iter().map(|v| (v / 4.0).exp()).collect();
            prop_assert_eq!(spearman(&x, &y), spearman(&x, &fy));
        }
    }
}
