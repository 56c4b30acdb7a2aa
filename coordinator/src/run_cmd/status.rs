//! `tuftsweep status DIR`: a sweep's state from its journal, running or stopped.

use std::io::Write;
use std::path::Path;

use shared::sweep::RunDir;

use super::{bad, LOCK_FILE};

/// Prints done / total, failures, carded cases, cases that broke an invariant, time per case and whether a coordinator holds
/// the folder now.
pub fn status(dir: &Path) -> anyhow::Result<()> {
    let run = RunDir::open(dir).map_err(|e| bad(e.to_string()))?;
    let finished = run.finished()?;
    let total = run.manifest().cases as usize;
    let done = finished.len();
    let summaries = || finished.values().map(|r| &r.summary);
    let failed = summaries().filter(|s| s.is_failed()).count();
    let carded = summaries().filter(|s| s.carded).count();
    let broken = summaries().filter(|s| s.is_broken()).count();
    let seconds: f64 = summaries().map(|s| s.seconds).sum();
    let per_case = if done > 0 { seconds / done as f64 } else { 0.0 };
    let running = match std::fs::OpenOptions::new().write(true).open(dir.join(LOCK_FILE)) {
        Ok(f) => match f.try_lock() {
            Ok(()) => false,
            Err(std::fs::TryLockError::WouldBlock) => true,
            Err(std::fs::TryLockError::Error(_)) => false,
        },
        Err(_) => false,
    };
    let mut out = std::io::stdout().lock();
    writeln!(out, "folder           {}", dir.display())?;
    writeln!(out, "state            {}", if running { "running" } else { "not running" })?;
    writeln!(
        out,
        "cases            {done} / {total} done ({:.1} %), {failed} failed, {carded} carded, {broken} broke an invariant",
        100.0 * done as f64 / total.max(1) as f64
    )?;
    writeln!(out, "time per case    {per_case:.3} s of one core (mean over the journal)")?;
    let left = total.saturating_sub(done);
    writeln!(out, "left             {left} cases, about {:.0} core-seconds at that mean", left as f64 * per_case)?;
    Ok(())
}
