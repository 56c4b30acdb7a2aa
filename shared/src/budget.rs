//! A case's time budget. Tuft generation and a case's steps check it as they go and stop once its
//! deadline has passed, so that no input, however slow it makes a case, keeps a worker or a
//! command busy for ever: the case ends as failed, with the limit in its reason.
//!
//! Checking the budget changes no result: a case either finishes within it, exactly as it would
//! without one, or fails.

use std::time::{Duration, Instant};

/// A wall-clock limit on one case's work, from when it was made.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Budget {
    deadline: Option<(Instant, Duration)>,
}

impl Budget {
    /// No limit.
    pub const UNLIMITED: Budget = Budget { deadline: None };

    /// A limit of `limit` from now (`None`: no limit).
    pub fn starting_now(limit: Option<Duration>) -> Self {
        Self { deadline: limit.map(|l| (Instant::now() + l, l)) }
    }

    /// True once the deadline has passed.
    pub fn exceeded(&self) -> bool {
        self.deadline.is_some_and(|(d, _)| Instant::now() >= d)
    }

    /// `Err` once the deadline has passed.
    pub fn check(&self) -> Result<(), OverBudget> {
        match self.deadline {
            Some((d, limit)) if Instant::now() >= d => Err(OverBudget { limit_s: limit.as_secs_f64() }),
            _ => Ok(()),
        }
    }

    /// Seconds left (zero once exceeded), or `None` without a limit.
    pub fn remaining_s(&self) -> Option<f64> {
        self.deadline.map(|(d, _)| d.saturating_duration_since(Instant::now()).as_secs_f64())
    }
}

/// Work stopped because its budget ran out.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("exceeded its time limit of {limit_s} s")]
pub struct OverBudget {
    /// The limit, seconds.
    pub limit_s: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_budget_runs_out_at_its_deadline_and_unlimited_never() {
        assert!(!Budget::UNLIMITED.exceeded() && Budget::UNLIMITED.check().is_ok());
        assert_eq!(Budget::UNLIMITED.remaining_s(), None);
        let b = Budget::starting_now(Some(Duration::from_millis(30)));
        assert!(!b.exceeded() && b.remaining_s().is_some_and(|s| s > 0.0 && s <= 0.03));
        std::thread::sleep(Duration::from_millis(40));
        assert!(b.exceeded());
        assert_eq!(b.check(), Err(OverBudget { limit_s: 0.03 }));
        assert_eq!(b.remaining_s(), Some(0.0));
        assert_eq!(b.check().unwrap_err().to_string(), "exceeded its time limit of 0.03 s");
    }
}
