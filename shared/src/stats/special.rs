//! Special functions: ln Γ (Lanczos) and the regularised incomplete beta function
//! I_x(a, b) (continued fraction, modified Lentz).
//!
//! Sources: Numerical Recipes, 3rd ed., §6.1 (gamma) and §6.4 (incomplete beta, `betacf`);
//! Lentz's method as modified by Thompson & Barnett (NR §5.2). The Lanczos coefficients are the
//! g = 7, n = 9 set (Godfrey), good to about 1e-15 relative for x > 0.

/// Lanczos g = 7 coefficients (Godfrey's n = 9 set).
const LANCZOS: [f64; 9] = [
    0.999_999_999_999_809_9,
    676.520_368_121_885_1,
    -1_259.139_216_722_402_8,
    771.323_428_777_653_1,
    -176.615_029_162_140_6,
    12.507_343_278_686_905,
    -0.138_571_095_265_720_12,
    9.984_369_578_019_572e-6,
    1.505_632_735_149_311_6e-7,
];

/// ln Γ(x) for x > 0 (Lanczos approximation, g = 7):
/// Γ(x) = √(2π) t^(x − ½) e^(−t) A(x), t = x + g − ½, A(x) = c₀ + Σ cᵢ/(x − 1 + i).
/// `None` for x ≤ 0 or non-finite x.
pub fn ln_gamma(x: f64) -> Option<f64> {
    if !(x > 0.0 && x.is_finite()) {
        return None;
    }
    if x < 0.5 {
        // Reflection: Γ(x) Γ(1 − x) = π / sin(πx).
        let s = (std::f64::consts::PI * x).sin();
        return Some(std::f64::consts::PI.ln() - s.ln() - ln_gamma(1.0 - x)?);
    }
    let z = x - 1.0;
    let mut a = LANCZOS[0];
    for (i, c) in LANCZOS.iter().enumerate().skip(1) {
        a += c / (z + i as f64);
    }
    let t = z + 7.5;
    Some(0.5 * (2.0 * std::f64::consts::PI).ln() + (z + 0.5) * t.ln() - t + a.ln())
}

/// Most continued-fraction terms before giving up; the fraction needs O(√max(a, b)) terms
/// (NR §6.4), so this covers a, b up to ~10⁵.
const MAX_TERMS: usize = 10_000;
/// Relative change of the fraction at which it is taken as converged (a few ε).
const CF_EPS: f64 = 4.0 * f64::EPSILON;
/// Lentz's guard against a zero denominator.
const TINY: f64 = 1e-300;

/// The continued fraction of I_x(a, b) (NR `betacf`), evaluated by modified Lentz:
/// I_x(a,b) = x^a (1−x)^b / (a B(a,b)) · 1/(1+ d₁/(1+ d₂/(1+ …))), with
/// d_{2m+1} = −(a+m)(a+b+m)x / ((a+2m)(a+2m+1)), d_{2m} = m(b−m)x / ((a+2m−1)(a+2m)).
/// Converges fast for x < (a+1)/(a+b+2). `None` if it does not converge.
fn beta_cf(a: f64, b: f64, x: f64) -> Option<f64> {
    let qab = a + b;
    let qap = a + 1.0;
    let qam = a - 1.0;
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < TINY {
        d = TINY;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..=MAX_TERMS {
        let m = m as f64;
        let m2 = 2.0 * m;
        // Even step.
        let aa = m * (b - m) * x / ((qam + m2) * (a + m2));
        d = 1.0 + aa * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        h *= d * c;
        // Odd step.
        let aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
        d = 1.0 + aa * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() <= CF_EPS {
            return Some(h);
        }
    }
    None
}

/// The regularised incomplete beta function I_x(a, b) = B(x; a, b) / B(a, b) for a, b > 0 and
/// 0 ≤ x ≤ 1. Uses the continued fraction directly for x < (a+1)/(a+b+2) and the symmetry
/// I_x(a, b) = 1 − I_{1−x}(b, a) otherwise (NR §6.4). `None` for arguments outside the domain
/// or if the fraction does not converge.
pub fn inc_beta(a: f64, b: f64, x: f64) -> Option<f64> {
    if !(a > 0.0 && b > 0.0 && a.is_finite() && b.is_finite() && (0.0..=1.0).contains(&x)) {
        return None;
    }
    if x == 0.0 || x == 1.0 {
        return Some(x);
    }
    let ln_front = ln_gamma(a + b)? - ln_gamma(a)? - ln_gamma(b)? + a * x.ln() + b * (1.0 - x).ln();
    let front = ln_front.exp();
    if x < (a + 1.0) / (a + b + 2.0) {
        Some(front * beta_cf(a, b, x)? / a)
    } else {
        Some(1.0 - front * beta_cf(b, a, 1.0 - x)? / b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, rel: f64) -> bool {
        (a - b).abs() <= rel * a.abs().max(b.abs())
    }

    #[test]
    fn ln_gamma_matches_factorials_and_half_integers() {
        // Γ(n) = (n−1)!, Γ(½) = √π, Γ(1.5) = √π/2.
        let mut fact = 1.0_f64;
        for n in 1..20 {
            let g = ln_gamma(n as f64).expect("defined");
            assert!(close(g.exp(), fact, 1e-13), "Γ({n}) = {} vs {fact}", g.exp());
            fact *= n as f64;
        }
        let sqrt_pi = std::f64::consts::PI.sqrt();
        assert!(close(ln_gamma(0.5).expect("defined"), sqrt_pi.ln(), 1e-14));
        assert!(close(ln_gamma(1.5).expect("defined").exp(), sqrt_pi / 2.0, 1e-14));
        assert!(close(ln_gamma(0.1).expect("defined").exp(), 9.513_507_698_668_732, 1e-13));
        assert_eq!(ln_gamma(0.0), None);
        assert_eq!(ln_gamma(-1.0), None);
        assert_eq!(ln_gamma(f64::NAN), None);
    }

    #[test]
    fn inc_beta_matches_closed_forms() {
        // I_x(1, 1) = x; I_x(a, 1) = x^a; I_x(1, b) = 1 − (1−x)^b; I_½(a, a) = ½.
        for &x in &[0.01, 0.2, 0.5, 0.77, 0.99] {
            assert!(close(inc_beta(1.0, 1.0, x).expect("defined"), x, 1e-14));
            assert!(close(inc_beta(3.5, 1.0, x).expect("defined"), x.powf(3.5), 1e-13));
            assert!(close(inc_beta(1.0, 4.0, x).expect("defined"), 1.0 - (1.0 - x).powi(4), 1e-13));
        }
        for &a in &[0.5, 2.0, 17.0, 500.0] {
            assert!(close(inc_beta(a, a, 0.5).expect("defined"), 0.5, 1e-12), "a = {a}");
        }
        // I_x(½, ½) = (2/π) asin √x.
        let x: f64 = 0.3;
        let expect = 2.0 / std::f64::consts::PI * x.sqrt().asin();
        assert!(close(inc_beta(0.5, 0.5, x).expect("defined"), expect, 1e-13));
        assert_eq!(inc_beta(1.0, 1.0, 1.5), None);
        assert_eq!(inc_beta(0.0, 1.0, 0.5), None);
    }
}
