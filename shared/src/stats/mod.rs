//! Statistics for the sweep's results: pure functions over `f64` samples, no allocation beyond
//! what a function returns, no state.
//!
//! - [`summary`] — n, mean, standard deviation, standard error and the Student-t 95 % interval of
//!   a sample, reduced in the order the sample is given (so the same sample in the same order
//!   gives the same bits, whoever produced it).
//! - [`special`] — ln Γ and the regularised incomplete beta function, the building blocks of
//!   [`student_t`].
//! - [`student_t`] — the Student-t distribution: CDF, two-sided p-value, quantile.
//! - [`correlation`] — Pearson r with its p-value, Spearman ρ with average ranks.
//! - [`deviation`] — simulated against measured: mean absolute error (absolute and relative),
//!   RMSE, largest deviation.
//! - [`quantile`] — sample quantiles (median, p95) by linear interpolation.
//! - [`cluster`] — the SE of a mean over clusters that need not be independent within (the
//!   cases of one tuft).
//!
//! Undefined results (too few values, zero variance, non-finite input) are `None`, never NaN.

pub mod cluster;
pub mod correlation;
pub mod deviation;
pub mod quantile;
pub mod special;
pub mod student_t;
pub mod summary;

pub use cluster::{cluster_count, cluster_se};
pub use correlation::{pearson, ranks, spearman, Pearson};
pub use deviation::{deviations, Deviations, LargestDeviation};
pub use quantile::quantile_sorted;
pub use student_t::{t_cdf, t_quantile, t_two_sided_p};
pub use summary::Summary;

/// `Some(x)` when `x` is finite, else `None`: the one gate through which results leave this
/// module, so that no NaN or infinity escapes.
pub(crate) fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}
