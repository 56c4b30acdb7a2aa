//! `[solver]`: the knobs of the LCP solver a case exposes. The configuration holds the solver's
//! own options ([`SolveOptions`], one type with one set of defaults); this module is only its
//! TOML form (the field names a configuration file writes, unchanged since the first version, so
//! that case keys stay the same) and its ranges.

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::{check_fields, ConfigError, Fields, Range};
use crate::lcp::policy::Warmup;
use crate::lcp::{Method, SolveOptions};

/// `[solver]` as a file writes it.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct SolverToml {
    /// Natural-map error tolerance [1e-5, P].
    tolerance: f64,
    /// Method [auto].
    method: Method,
    /// FB Newton iterations at most per Newton stage [100].
    max_newton_iterations: u32,
    /// PGS warm-up sweeps at most [10 000] (0: Newton first).
    pgs_warmup: u32,
    /// The warm-up hands over to Newton once PGS's error falls by less than this factor a sweep,
    /// averaged over 5 sweeps [1.0: never early, PGS runs to the tolerance].
    pgs_contraction: f64,
    /// Wall-time limit of one solve, seconds [none].
    #[serde(skip_serializing_if = "Option::is_none")]
    time_limit_s: Option<f64>,
}

impl Default for SolverToml {
    fn default() -> Self {
        SolveOptions::default().into()
    }
}

impl From<SolveOptions> for SolverToml {
    fn from(o: SolveOptions) -> Self {
        let (pgs_warmup, pgs_contraction) = match o.warmup {
            Warmup::Off => (0, 1.0),
            Warmup::ToTolerance { max_sweeps } => (max_sweeps, 1.0),
            Warmup::WhileContracting { max_sweeps, factor } => (max_sweeps, factor),
        };
        Self {
            tolerance: o.tol,
            method: o.method,
            max_newton_iterations: u32::try_from(o.newton_iterations).unwrap_or(u32::MAX),
            pgs_warmup: u32::try_from(pgs_warmup).unwrap_or(u32::MAX),
            pgs_contraction,
            time_limit_s: o.time_limit,
        }
    }
}

impl From<SolverToml> for SolveOptions {
    fn from(t: SolverToml) -> Self {
        let max_sweeps = t.pgs_warmup as usize;
        // A factor of 1 means no early hand-over: PGS's error is not monotone, so "while it
        // falls" would stop it at the first uptick.
        let warmup = if max_sweeps == 0 {
            Warmup::Off
        } else if t.pgs_contraction >= 1.0 {
            Warmup::ToTolerance { max_sweeps }
        } else {
            Warmup::WhileContracting { max_sweeps, factor: t.pgs_contraction }
        };
        SolveOptions {
            method: t.method,
            tol: t.tolerance,
            time_limit: t.time_limit_s,
            warmup,
            newton_iterations: t.max_newton_iterations as usize,
            ..SolveOptions::default()
        }
    }
}

/// Serde of `CaseConfig::solver` through its TOML form.
pub(super) fn serialize<S: Serializer>(o: &SolveOptions, s: S) -> Result<S::Ok, S::Error> {
    SolverToml::from(*o).serialize(s)
}

/// See [`serialize`].
pub(super) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<SolveOptions, D::Error> {
    SolverToml::deserialize(d).map(Into::into)
}

/// The warm-up's contraction factor as `[solver]` writes it (1: never early).
fn contraction(o: &SolveOptions) -> f64 {
    match o.warmup {
        Warmup::WhileContracting { factor, .. } => factor,
        _ => 1.0,
    }
}

/// The solver's numeric fields and their ranges.
pub(super) const FIELDS: &Fields<SolveOptions> = &[
    (Range::real("solver.tolerance", 1e-15, 1.0, "", "the paper's 1e-5; the error is relative"), |o| Some(o.tol)),
    (Range::int("solver.max_newton_iterations", 1, 100_000, "", "100"), |o| Some(o.newton_iterations as f64)),
    (Range::int("solver.pgs_warmup", 0, 10_000_000, "", "10 000"), |o| Some(o.warmup.max_sweeps() as f64)),
    (Range::positive("solver.pgs_contraction", 1.0, "", "1 (never early)"), |o| Some(contraction(o))),
    (Range::positive("solver.time_limit_s", 86_400.0, "s", "none: a solve's time limit, at most a day"), |o| {
        o.time_limit
    }),
];

/// Checks every range of `[solver]`.
pub(super) fn validate(o: &SolveOptions) -> Result<(), ConfigError> {
    check_fields(o, FIELDS)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The documented defaults are the real ones, and `[solver]`'s defaults are the solver's.
    #[test]
    fn documented_defaults() {
        let o = SolveOptions::default();
        assert_eq!((o.method, o.tol, o.time_limit, o.newton_iterations), (Method::Auto, 1e-5, None, 100));
        assert_eq!(o.warmup, Warmup::ToTolerance { max_sweeps: 10_000 });
        assert_eq!((o.proximal_steps, o.proximal_iterations, o.pgs_fallback, o.pgs_sweeps), (12, 60, 2000, 10_000));
        assert_eq!(o.sparse_lemke_min_n, 200);
        let t = SolverToml::default();
        assert_eq!((t.tolerance, t.max_newton_iterations, t.pgs_warmup, t.pgs_contraction), (1e-5, 100, 10_000, 1.0));
        assert_eq!(SolveOptions::from(t), o);
    }

    #[test]
    fn the_warm_up_reads_as_an_explicit_choice() {
        let read =
            |w: u32, c: f64| SolveOptions::from(SolverToml { pgs_warmup: w, pgs_contraction: c, ..Default::default() });
        assert_eq!(read(0, 1.0).warmup, Warmup::Off);
        assert_eq!(read(300, 1.0).warmup, Warmup::ToTolerance { max_sweeps: 300 });
        assert_eq!(read(200, 0.95).warmup, Warmup::WhileContracting { max_sweeps: 200, factor: 0.95 });
        for o in [read(0, 1.0), read(300, 1.0), read(200, 0.95)] {
            assert_eq!(SolveOptions::from(SolverToml::from(o)), o, "round trip");
        }
    }
}
