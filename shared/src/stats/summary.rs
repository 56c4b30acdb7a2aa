//! The summary of one sample: n, mean, standard deviation, standard error and the Student-t
//! 95 % confidence interval of the mean.
//!
//! The reduction is a fixed-order corrected two-pass algorithm (Chan, Golub & LeVeque, "Algorithms
//! for computing the sample variance", Am. Stat. 37, 1983, eq. 1.7):
//!
//! - pass 1: m = (Σ xᵢ) / n, summed left to right;
//! - pass 2: s² = (Σ (xᵢ − m)² − (Σ (xᵢ − m))² / n) / (n − 1), summed left to right;
//!   the second term corrects the rounding error of m, and the sum of squared deviations is
//!   accurate where the one-pass Σx² − n m² would cancel;
//! - se = s / √n; the interval m ± t_{0.975, n−1} · se.
//!
//! Each sum runs over the slice in the order given, with no reordering or parallel split, so the
//! same values in the same order give the same bits. (Welford's one-pass update would do as well
//! for determinism; two passes are simpler to reason about for accuracy.)

use serde::Serialize;

use super::{finite, student_t::t_quantile};

/// The summary of a sample; the undefined parts (everything for n = 0, the spread and the
/// interval for n = 1, anything that would not be finite) are `None`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// Number of values.
    pub n: usize,
    /// Arithmetic mean; `None` for n = 0.
    pub mean: Option<f64>,
    /// Sample standard deviation (divisor n − 1); `None` for n < 2.
    pub sd: Option<f64>,
    /// Standard error of the mean, sd / √n; `None` for n < 2.
    pub se: Option<f64>,
    /// Lower end of the two-sided 95 % Student-t interval of the mean; `None` for n < 2.
    pub ci95_low: Option<f64>,
    /// Upper end of the two-sided 95 % Student-t interval of the mean; `None` for n < 2.
    pub ci95_high: Option<f64>,
}

impl Summary {
    /// Summarises `sample`, reduced in the order given (see the module documentation).
    pub fn of(sample: &[f64]) -> Summary {
        let n = sample.len();
        let mut s = Summary { n, mean: None, sd: None, se: None, ci95_low: None, ci95_high: None };
        if n == 0 {
            return s;
        }
        let nf = n as f64;
        let mut sum = 0.0;
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for &x in sample {
            sum += x;
            lo = lo.min(x);
            hi = hi.max(x);
        }
        // The true mean lies in [min, max]; rounding can put m an ulp outside, so clamp.
        let Some(mean) = finite(sum / nf).map(|m| m.clamp(lo, hi)) else {
            return s;
        };
        s.mean = Some(mean);
        if n < 2 {
            return s;
        }
        let (mut dev, mut dev2) = (0.0, 0.0);
        for &x in sample {
            let d = x - mean;
            dev += d;
            dev2 += d * d;
        }
        let var = ((dev2 - dev * dev / nf) / (nf - 1.0)).max(0.0);
        let (Some(sd), Some(t)) = (finite(var.sqrt()), t_quantile(0.975, nf - 1.0)) else {
            return s;
        };
        let se = sd / nf.sqrt();
        s.sd = Some(sd);
        s.se = Some(se);
        s.ci95_low = finite(mean - t * se);
        s.ci95_high = finite(mean + t * se);
        s
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;
    use proptest::test_runner::RngSeed;

    use super::*;

    fn close(a: f64, b: f64, rel: f64) -> bool {
        (a - b).abs() <= rel * a.abs().max(b.abs())
    }

    /// 2, 4, 4, 4, 5, 5, 7, 9: mean 5, Σ(x − 5)² = 32, s² = 32/7, s = 2.138089935…,
    /// se = s/√8 = 0.755928946…, t_{0.975,7} = 2.364624252, interval 5 ∓ 1.787485…
    #[test]
    fn hand_computed_sample() {
        let s = Summary::of(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]);
        assert_eq!(s.n, 8);
        assert_eq!(s.mean, Some(5.0));
        let sd = s.sd.expect("n ≥ 2");
        assert!(close(sd, (32.0_f64 / 7.0).sqrt(), 1e-15));
        assert!(close(sd, 2.138_089_935_299_395, 1e-14));
        let se = s.se.expect("n ≥ 2");
        assert!(close(se, 0.755_928_946_018_454_5, 1e-14));
        let half = 2.364_624_251_592_785 * 0.755_928_946_018_454_5;
        assert!(close(s.ci95_low.expect("n ≥ 2"), 5.0 - half, 1e-9));
        assert!(close(s.ci95_high.expect("n ≥ 2"), 5.0 + half, 1e-9));
    }

    /// Two values 1 and 3: mean 2, s = √2, se = 1, interval 2 ∓ 12.706205.
    #[test]
    fn two_values_use_one_degree_of_freedom() {
        let s = Summary::of(&[1.0, 3.0]);
        assert_eq!(s.mean, Some(2.0));
        assert!(close(s.sd.expect("n = 2"), std::f64::consts::SQRT_2, 1e-15));
        assert!(close(s.se.expect("n = 2"), 1.0, 1e-15));
        assert!(close(s.ci95_high.expect("n = 2"), 2.0 + 12.706_204_736, 1e-9));
    }

    #[test]
    fn small_and_degenerate_samples() {
        let empty = Summary::of(&[]);
        assert_eq!((empty.n, empty.mean, empty.sd), (0, None, None));
        let one = Summary::of(&[3.5]);
        assert_eq!((one.n, one.mean, one.sd, one.ci95_low), (1, Some(3.5), None, None));
        let same = Summary::of(&[0.1; 5]);
        assert_eq!(same.mean, Some(0.1));
        assert_eq!(same.sd, Some(0.0));
        assert_eq!(same.ci95_low, Some(0.1));
        assert_eq!(Summary::of(&[1.0, f64::NAN]).mean, None);
        assert_eq!(Summary::of(&[f64::MAX, f64::MAX]).mean, None);
    }

    /// The corrected two-pass stays accurate where Σx² − n·m² would lose every digit.
    #[test]
    fn large_offset_does_not_cancel() {
        let s = Summary::of(&[1e9 + 4.0, 1e9 + 7.0, 1e9 + 13.0, 1e9 + 16.0]);
        assert!(close(s.sd.expect("n ≥ 2"), 30.0_f64.sqrt(), 1e-12), "{:?}", s.sd);
    }

    #[test]
    fn the_same_order_gives_the_same_bits() {
        let v: Vec<f64> = (0..1000).map(|i| ((i * 7919) % 1009) as f64 * 0.013 + 0.1).collect();
        let a = Summary::of(&v);
        let b = Summary::of(&v.clone());
        assert_eq!(a.mean.map(f64::to_bits), b.mean.map(f64::to_bits));
        assert_eq!(a.sd.map(f64::to_bits), b.sd.map(f64::to_bits));
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 256, rng_seed: RngSeed::Fixed(0x57a7), ..ProptestConfig::default() })]

        #[test]
        fn mean_lies_between_min_and_max(v in prop::collection::vec(-1e6..1e6_f64, 1..60)) {
            let s = Summary::of(&v);
            let mean = s.mean.expect("n ≥ 1, finite");
            let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            prop_assert!(lo <= mean && mean <= hi, "{lo} ≤ {mean} ≤ {hi}");
            if let (Some(l), Some(h)) = (s.ci95_low, s.ci95_high) {
                prop_assert!(l <= mean && mean <= h);
            }
        }
    }
}
