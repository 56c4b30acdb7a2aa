//! Running one case: the task's point set on the base configuration, the tuft generated (and
//! cached by index, a failure too: generation does not depend on speed or gauge, so a tuft that
//! cannot be made fails every case of it with the same reason at no further cost), `run_case` inside
//! `catch_unwind`. A panic, an error, non-finite values or the time limit make a failed summary;
//! solver non-convergence does not (it is in the summary's fields).

use std::collections::HashMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::Duration;

use anyhow::Context;
use shared::budget::Budget;
use shared::config::CaseConfig;
use shared::protocol::CaseTask;
use shared::sim::{run_case_within, CaseSummary};
use shared::tuft::{self, Tuft};

/// The worker's state between cases: the base configuration and the tufts made so far, or why
/// one could not be made.
pub struct Runner {
    base: CaseConfig,
    /// Each case's time limit, tuft generation included (none: unlimited).
    limit: Option<Duration>,
    tufts: HashMap<u32, Result<Tuft, String>>,
    /// Tufts generated (or attempted) so far.
    generated: usize,
}

impl Runner {
    /// A runner over the sweep's base configuration, each case within `limit`.
    pub fn new(base: CaseConfig, limit: Option<Duration>) -> Self {
        Self { base, limit, tufts: HashMap::new(), generated: 0 }
    }

    /// Runs `task`; never panics.
    pub fn run(&mut self, task: &CaseTask) -> CaseSummary {
        let budget = Budget::starting_now(self.limit);
        let result = catch_unwind(AssertUnwindSafe(|| self.try_run(task, budget)));
        match result {
            Ok(Ok(summary)) => summary,
            Ok(Err(e)) => CaseSummary::failed(task.key, &format!("{e:#}")),
            Err(panic) => CaseSummary::failed(task.key, &format!("panicked: {}", panic_message(&panic))),
        }
    }

    fn try_run(&mut self, task: &CaseTask, budget: Budget) -> anyhow::Result<CaseSummary> {
        let cfg = self
            .base
            .at(task.at)
            .with_context(|| format!("the configuration at {} rpm, {} thou", task.at.speed_rpm, task.at.gauge_thou))?;
        let generated = &mut self.generated;
        let tuft = self.tufts.entry(task.tuft).or_insert_with(|| {
            *generated += 1;
            tuft::for_case_within(&cfg, task.tuft, budget).map_err(|e| e.to_string())
        });
        let tuft = tuft.as_ref().map_err(|e| anyhow::anyhow!("{e}"))?;
        let result = run_case_within(&cfg, tuft, task.layer, false, budget)?;
        if result.invariants.non_finite || !result.w_percent.is_finite() {
            anyhow::bail!("the case produced non-finite values (W = {})", result.w_percent);
        }
        Ok(CaseSummary::of(task.key, &result, cfg.machine.tip_radius_mm))
    }
}

fn panic_message(panic: &Box<dyn std::any::Any + Send>) -> String {
    if let Some(s) = panic.downcast_ref::<&str>() {
        (*s).to_owned()
    } else if let Some(s) = panic.downcast_ref::<String>() {
        s.clone()
    } else {
        "a panic without a message".to_owned()
    }
}

#[cfg(test)]
mod tests {
    use shared::config::Point;

    use super::*;

    #[test]
    fn a_case_below_the_gauge_runs_and_an_invalid_point_fails_with_its_reason() {
        let mut cfg = CaseConfig::default();
        cfg.tuft.fibres = cfg.tuft.fibres.min(40);
        let mut r = Runner::new(cfg, None);
        let task = CaseTask { key: 1, point: 0, tuft: 0, layer: 1, attempt: 0, at: Point::new(700.0, 8.0) };
        let o = r.run(&task);
        assert!(!o.is_failed(), "{:?}", o.failure);
        assert_eq!(o.key, 1);
        assert!(o.w_percent.is_finite());
        let bad = CaseTask { key: 2, at: Point::new(-5.0, 8.0), ..task };
        let o = r.run(&bad);
        assert!(o.is_failed());
        assert!(o.failure.as_str().contains("taker_in_speed_rpm"), "{}", o.failure.as_str());
    }

    /// A case past its time limit fails with the limit in its reason; the next case has its own.
    #[test]
    fn a_case_past_its_time_limit_fails_with_the_limit() {
        let mut cfg = CaseConfig::default();
        cfg.tuft.fibres = 40;
        let mut r = Runner::new(cfg, Some(Duration::ZERO));
        let task = CaseTask { key: 1, point: 0, tuft: 0, layer: 50, attempt: 0, at: Point::new(700.0, 8.0) };
        let o = r.run(&task);
        assert!(
            o.is_failed() && o.failure.as_str().contains("exceeded the time limit of 0 s"),
            "{}",
            o.failure.as_str()
        );
    }

    /// A tuft that cannot be made (fibres that do not fit their box) fails each of its cases
    /// with generation's reason, and is attempted once, not once a case.
    #[test]
    fn a_tuft_that_cannot_be_made_fails_its_cases_and_is_attempted_once() {
        let mut cfg = CaseConfig::default();
        cfg.tuft.fibres = 400;
        cfg.tuft.box_mm = [4.3, 0.05, 0.05];
        let mut r = Runner::new(cfg, None);
        let task = CaseTask { key: 1, point: 0, tuft: 0, layer: 50, attempt: 0, at: Point::new(700.0, 8.0) };
        let reasons: Vec<String> = [1, 2, 3]
            .map(|key| r.run(&CaseTask { key, layer: 48 + key as u32, ..task }))
            .iter()
            .map(|o| {
                assert!(o.is_failed());
                o.failure.as_str().to_owned()
            })
            .collect();
        assert!(reasons[0].starts_with("generating tuft 0: tuft seed"), "{}", reasons[0]);
        assert!(reasons.iter().all(|s| *s == reasons[0]), "{reasons:?}");
        assert_eq!(r.generated, 1);
    }
}
