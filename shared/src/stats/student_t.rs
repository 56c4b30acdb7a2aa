//! The Student-t distribution with ν degrees of freedom (ν > 0, not necessarily an integer):
//! CDF, the two-sided p-value of a t statistic, and the quantile.
//!
//! The tail is P(T > t) = ½ I_x(ν/2, ½) with x = ν/(ν + t²) for t ≥ 0 (Abramowitz & Stegun
//! 26.7.1; Numerical Recipes 3rd ed. §6.14), computed through the regularised incomplete beta
//! function of [`super::special`]. Working with the tail rather than the CDF keeps the upper
//! quantiles accurate (no cancellation in 1 − CDF).

use super::special::{inc_beta, ln_gamma};

/// Most root-finding iterations; safeguarded Newton converges in ≲ 10, bisection alone in
/// ≲ 1100 (the bracket halves each time from at most 2¹⁰²⁴).
const MAX_ITER: usize = 2000;

/// P(T > t) for t ≥ 0.
fn upper_tail(t: f64, dof: f64) -> Option<f64> {
    if t.is_infinite() {
        return Some(0.0);
    }
    // x = ν/(ν + t²) written to stay finite for huge t.
    let x = 1.0 / (1.0 + (t / dof.sqrt()).powi(2));
    Some(0.5 * inc_beta(0.5 * dof, 0.5, x)?)
}

/// The density f(t) = Γ((ν+1)/2) / (√(νπ) Γ(ν/2)) · (1 + t²/ν)^(−(ν+1)/2).
fn pdf(t: f64, dof: f64) -> Option<f64> {
    let ln_norm = ln_gamma(0.5 * (dof + 1.0))? - ln_gamma(0.5 * dof)? - 0.5 * (dof * std::f64::consts::PI).ln();
    Some((ln_norm - 0.5 * (dof + 1.0) * (t * t / dof).ln_1p()).exp())
}

fn valid_dof(dof: f64) -> bool {
    dof > 0.0 && dof.is_finite()
}

/// P(T ≤ t) for T ~ Student-t with `dof` degrees of freedom. `None` for dof ≤ 0 or non-finite,
/// or NaN t.
pub fn t_cdf(t: f64, dof: f64) -> Option<f64> {
    if !valid_dof(dof) || t.is_nan() {
        return None;
    }
    let tail = upper_tail(t.abs(), dof)?;
    Some(if t >= 0.0 { 1.0 - tail } else { tail })
}

/// The two-sided p-value of a t statistic: P(|T| ≥ |t|) = I_x(ν/2, ½), x = ν/(ν + t²).
/// `None` for dof ≤ 0 or non-finite, or NaN t; 0 for infinite t.
pub fn t_two_sided_p(t: f64, dof: f64) -> Option<f64> {
    if !valid_dof(dof) || t.is_nan() {
        return None;
    }
    Some((2.0 * upper_tail(t.abs(), dof)?).min(1.0))
}

/// The quantile t_p with P(T ≤ t_p) = p, for 0 < p < 1 and dof > 0 (`None` otherwise).
///
/// By symmetry only the upper half is solved: for q = min(p, 1 − p) find t ≥ 0 with
/// P(T > t) = q. The root is bracketed (the upper end doubled from 1 until the tail falls
/// below q), then refined by Newton's method on tail(t) − q with derivative −f(t), falling back
/// to bisection whenever a Newton step leaves the bracket (`rtsafe`, Numerical Recipes §9.4).
/// Stops when the bracket or the step is below 4 ε |t|.
pub fn t_quantile(p: f64, dof: f64) -> Option<f64> {
    if !(valid_dof(dof) && p > 0.0 && p < 1.0) {
        return None;
    }
    if p == 0.5 {
        return Some(0.0);
    }
    let q = if p > 0.5 { 1.0 - p } else { p };
    let f = |t: f64| upper_tail(t, dof).map(|tail| tail - q);
    // Bracket [lo, hi] with f(lo) > 0 ≥ f(hi); f decreases in t.
    let mut lo = 0.0_f64;
    let mut hi = 1.0_f64;
    while f(hi)? > 0.0 {
        lo = hi;
        hi *= 2.0;
        if !hi.is_finite() {
            return None;
        }
    }
    let mut t = 0.5 * (lo + hi);
    for _ in 0..MAX_ITER {
        let ft = f(t)?;
        if ft == 0.0 {
            break;
        }
        if ft > 0.0 {
            lo = t;
        } else {
            hi = t;
        }
        let slope = -pdf(t, dof)?;
        let newton = t - ft / slope;
        let next = if slope != 0.0 && newton > lo && newton < hi { newton } else { 0.5 * (lo + hi) };
        let tol = 4.0 * f64::EPSILON * next.abs().max(f64::MIN_POSITIVE);
        let done = (next - t).abs() <= tol || hi - lo <= tol;
        t = next;
        if done {
            break;
        }
    }
    Some(if p > 0.5 { t } else { -t })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, rel: f64) -> bool {
        (a - b).abs() <= rel * a.abs().max(b.abs())
    }

    /// Table values of t_{0.975, ν} (to the table's 7 significant digits, so compared to 1e-6
    /// relative, the table's own rounding being ≤ 5e-7 relative).
    #[test]
    fn quantile_matches_tables() {
        let table = [(1.0, 12.706205), (2.0, 4.302653), (9.0, 2.262157), (30.0, 2.042272), (1000.0, 1.962339)];
        for (dof, expect) in table {
            let t = t_quantile(0.975, dof).expect("defined");
            assert!(close(t, expect, 1e-6), "t_(0.975, {dof}) = {t}, table {expect}");
            let lower = t_quantile(0.025, dof).expect("defined");
            assert!(close(lower, -expect, 1e-6), "t_(0.025, {dof}) = {lower}");
        }
        // ν = 1 is the Cauchy distribution, ν = 2 has t_p = (2p − 1) √(2 / (4p(1−p))): closed forms.
        for &p in &[0.6, 0.9, 0.99, 0.9999] {
            let cauchy = (std::f64::consts::PI * (p - 0.5)).tan();
            assert!(close(t_quantile(p, 1.0).expect("defined"), cauchy, 1e-12), "p = {p}");
            let two = (2.0 * p - 1.0) * (2.0 / (4.0 * p * (1.0 - p))).sqrt();
            assert!(close(t_quantile(p, 2.0).expect("defined"), two, 1e-12), "p = {p}");
        }
        assert_eq!(t_quantile(0.5, 7.0), Some(0.0));
    }

    #[test]
    fn p_value_inverts_the_quantile() {
        for &dof in &[1.0, 2.0, 3.5, 9.0, 30.0, 1000.0] {
            for &p in &[0.6, 0.9, 0.975, 0.995, 0.99999] {
                let t = t_quantile(p, dof).expect("defined");
                let two_sided = t_two_sided_p(t, dof).expect("defined");
                assert!(close(two_sided, 2.0 * (1.0 - p), 1e-9), "ν = {dof}, p = {p}: {two_sided}");
                assert!(close(t_cdf(t, dof).expect("defined"), p, 1e-12));
                assert!(close(t_cdf(-t, dof).expect("defined"), 1.0 - p, 1e-9));
            }
        }
    }

    #[test]
    fn edge_cases_are_none_not_nan() {
        assert_eq!(t_quantile(0.0, 3.0), None);
        assert_eq!(t_quantile(1.0, 3.0), None);
        assert_eq!(t_quantile(f64::NAN, 3.0), None);
        assert_eq!(t_quantile(0.9, 0.0), None);
        assert_eq!(t_quantile(0.9, f64::INFINITY), None);
        assert_eq!(t_two_sided_p(f64::NAN, 3.0), None);
        assert_eq!(t_two_sided_p(f64::INFINITY, 3.0), Some(0.0));
        assert_eq!(t_two_sided_p(0.0, 3.0), Some(1.0));
        assert_eq!(t_cdf(1.0, -2.0), None);
    }
}
