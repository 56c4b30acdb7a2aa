//! The allowed values of a numeric input: one [`Range`] per field or flag, declared once and used
//! both to validate and to document (the README's table of ranges is checked against them).
//!
//! Every range is physical (a value outside it describes no carding machine, fibre or tuft) or
//! practical (beyond it one value alone would make a case's work or memory unbounded); `basis`
//! says which.

use super::ConfigError;

/// The allowed values of one numeric input: `min ..= max` (or `min` excluded), integers only
/// when `integer`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    /// The input: a configuration field (`machine.layers`) or a command-line flag (`--workers`).
    pub name: &'static str,
    /// The smallest value.
    pub min: f64,
    /// The largest value.
    pub max: f64,
    /// `min` itself is not allowed.
    pub min_open: bool,
    /// Whole numbers only.
    pub integer: bool,
    /// The unit, for the documentation (empty when none).
    pub unit: &'static str,
    /// Why these bounds, for the documentation.
    pub basis: &'static str,
}

impl Range {
    /// A real number in `min ..= max`.
    pub const fn real(name: &'static str, min: f64, max: f64, unit: &'static str, basis: &'static str) -> Self {
        Self { name, min, max, min_open: false, integer: false, unit, basis }
    }

    /// A real number in `(0, max]`.
    pub const fn positive(name: &'static str, max: f64, unit: &'static str, basis: &'static str) -> Self {
        Self { name, min: 0.0, max, min_open: true, integer: false, unit, basis }
    }

    /// An integer in `min ..= max`.
    pub const fn int(name: &'static str, min: u64, max: u64, unit: &'static str, basis: &'static str) -> Self {
        Self { name, min: min as f64, max: max as f64, min_open: false, integer: true, unit, basis }
    }

    /// True when `v` is allowed (never for NaN or an infinity).
    pub fn contains(&self, v: f64) -> bool {
        let above = if self.min_open { v > self.min } else { v >= self.min };
        v.is_finite() && above && v <= self.max && (!self.integer || v.fract() == 0.0)
    }

    /// The bounds as text: `1 ..= 1000`, `(0, 5000]` or `[1e-15, 1]`.
    pub fn bounds(&self) -> String {
        let (lo, hi) = (number(self.min), number(self.max));
        if self.integer {
            format!("{lo} ..= {hi}")
        } else if self.min_open {
            format!("({lo}, {hi}]")
        } else {
            format!("[{lo}, {hi}]")
        }
    }

    /// What is expected, for a message: "an integer in 1 ..= 1000", "a number in (0, 5000] rpm".
    pub fn expected(&self) -> String {
        let what = if self.integer { "an integer" } else { "a number" };
        let unit = if self.unit.is_empty() { String::new() } else { format!(" {}", self.unit) };
        format!("{what} in {}{unit}", self.bounds())
    }

    /// `Ok` when `v` is allowed, else the error naming the input, the value and the range.
    pub fn check(&self, v: f64) -> Result<(), ConfigError> {
        if self.contains(v) {
            Ok(())
        } else {
            Err(ConfigError::OutOfRange { field: self.name, expected: self.expected(), found: found(v) })
        }
    }

    /// The README's row for this input: `| name | bounds | unit | basis |`.
    pub fn doc_row(&self) -> String {
        format!("| `{}` | {} | {} | {} |", self.name, self.bounds(), self.unit, self.basis)
    }
}

/// A bound as people write it: `0.05`, `5000`, `1e-15`, `1e7`.
fn number(v: f64) -> String {
    if v != 0.0 && (v.abs() < 1e-3 || v.abs() >= 1e7) {
        format!("{v:e}")
    } else {
        v.to_string()
    }
}

/// A value found, as typed where it is a plain number (`4294967295`, `-600`, `0.5`), in exponent
/// form where it is huge or tiny (`1e300`).
pub fn found(v: f64) -> String {
    if v.is_finite() && v != 0.0 && (v.abs() >= 1e16 || v.abs() < 1e-6) {
        format!("{v:e}")
    } else {
        v.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_are_inclusive_except_an_open_minimum_and_integers_are_whole() {
        let r = Range::real("a", 1.0, 2.0, "mm", "");
        assert!(r.contains(1.0) && r.contains(2.0) && !r.contains(0.999) && !r.contains(2.001));
        assert!(!r.contains(f64::NAN) && !r.contains(f64::INFINITY));
        let p = Range::positive("b", 5.0, "", "");
        assert!(!p.contains(0.0) && p.contains(1e-300) && p.contains(5.0) && !p.contains(-0.0));
        let i = Range::int("c", 1, 10, "", "");
        assert!(i.contains(1.0) && i.contains(10.0) && !i.contains(1.5) && !i.contains(11.0) && !i.contains(0.0));
    }

    #[test]
    fn the_error_names_the_input_the_value_and_the_range() {
        let e = Range::positive("machine.taker_in_speed_rpm", 5000.0, "rpm", "").check(1e18).unwrap_err();
        assert_eq!(e.to_string(), "machine.taker_in_speed_rpm: expected a number in (0, 5000] rpm, found 1e18");
        assert_eq!(Range::real("t", 1e-15, 1.0, "", "").bounds(), "[1e-15, 1]");
        assert_eq!(Range::int("w", 0, 10_000_000, "", "").bounds(), "0 ..= 1e7");
        let e = Range::int("machine.layers", 1, 1000, "", "").check(4294967295.0).unwrap_err();
        assert_eq!(e.to_string(), "machine.layers: expected an integer in 1 ..= 1000, found 4294967295");
    }
}
