//! `tuftsweep run`: a whole sweep across worker processes, journalled so that nothing is lost,
//! and `tuftsweep status`: where a sweep stands, from its journal.
//!
//! The command validates everything before it touches the output folder (sweep file, shrink,
//! measured file), takes the folder's lock, prepares it (refusing a folder of another sweep),
//! replays the journal, dispatches only the cases it does not hold, appends each finished case
//! (fsync'ed) before its worker gets the next one, and writes the results from the journal. It
//! exits non-zero when a case failed after its retries, the results written all the same.

mod merge;
mod plan;
mod sink;
mod status;

use std::path::Path;
use std::time::Instant;

use anyhow::Context;
use shared::sweep::{CaseKey, CaseRecord, RunDir};

use crate::dispatch::{dispatch, find_worker_exe, lease_for, DispatchEnd, DispatchOptions};
use crate::input::{bad, output_folder};
pub use merge::merge;
pub use plan::{load_sweep, plan, RunArgs, RunPlan};
pub use status::status;

/// The file holding the sweep's base case configuration for the workers.
const WORKER_CONFIG: &str = "case-config.toml";
/// The lock file of a run folder (held while a coordinator runs in it).
pub const LOCK_FILE: &str = "lock";

/// Runs the plan.
pub fn run(plan: &RunPlan) -> anyhow::Result<()> {
    if plan.dry_run {
        return plan::print_dry_run(plan);
    }
    let start = Instant::now();
    let out = &plan.out;
    output_folder(out, "--out")?;
    let _lock = lock(out)?;
    let dir =
        RunDir::prepare_as(out, &plan.sweep, &plan.spec_text, plan.kind.clone()).map_err(|e| bad(e.to_string()))?;
    let worker_config = out.join(WORKER_CONFIG);
    let text = toml::to_string(&plan.sweep.spec.config)?;
    shared::files::write_atomic(&worker_config, text.as_bytes())
        .with_context(|| format!("writing {}", worker_config.display()))?;
    let (mut journal, replay) = dir.open_journal()?;
    if replay.dropped_bytes > 0 {
        tracing::warn!(
            dropped_bytes = replay.dropped_bytes,
            "the journal's last record was torn (a crash while writing it): that case runs again"
        );
    }
    let mut finished: std::collections::BTreeMap<CaseKey, CaseRecord> =
        replay.records.into_iter().map(|r| (r.key(), r)).collect();
    let seeded: Vec<&CaseRecord> = plan.seeded.iter().filter(|r| !finished.contains_key(&r.key())).collect();
    if !seeded.is_empty() {
        journal.append_all(seeded.iter().copied())?;
        tracing::info!(cases = seeded.len(), "journalled cases another copy of the study ran (--outcomes)");
        finished.extend(seeded.into_iter().map(|r| (r.key(), *r)));
    }
    let jobs = plan::jobs(&plan.sweep, &finished);
    tracing::info!(
        cases = plan.sweep.cases.len(),
        already_done = plan.sweep.cases.len() - jobs.len(),
        to_run = jobs.len(),
        workers = plan.workers,
        out = %out.display(),
        "sweep"
    );
    let end = if jobs.is_empty() {
        DispatchEnd::Completed
    } else {
        let mut opts = DispatchOptions::new(run_id(out)?, plan.workers, find_worker_exe()?, worker_config);
        opts.max_retries = plan.max_retries;
        opts.case_limit = Some(plan.case_limit);
        opts.lease = lease_for(plan.case_limit);
        let mut s = sink::JournalSink::new(&plan.sweep, journal, plan.sweep.cases.len() - jobs.len());
        let end = dispatch(jobs, &opts, &mut s)?;
        finished.extend(s.into_records().into_iter().map(|r| (r.key(), r)));
        end
    };
    let results = sink::results(plan, &finished, start.elapsed().as_secs_f64());
    crate::report::write_all(out, &results)?;
    tracing::info!(
        report = %out.join(crate::report::files::REPORT_MD).display(),
        summary = %out.join(crate::report::files::SUMMARY_CSV).display(),
        cases = %out.join(crate::report::files::CASES_CSV).display(),
        took = %sink::duration(start.elapsed()),
        "results written"
    );
    match end {
        DispatchEnd::Completed => {
            let failed = results.cases.iter().filter(|c| c.summary.is_failed()).count();
            tracing::info!(cases = results.cases.len(), failed, out = %out.display(), "sweep complete");
            // The results are written either way; a case that failed after its retries is a
            // failure of the run, so that scripts and Slurm see it.
            anyhow::ensure!(
                failed == 0,
                "{failed} of {} cases failed after their retries: their reasons are in {} and {}; the results of \
                 the others are in {}",
                results.cases.len(),
                out.join("cases.csv").display(),
                out.join("report.md").display(),
                out.display()
            );
            Ok(())
        }
        DispatchEnd::Interrupted { unfinished } => anyhow::bail!(
            "interrupted: {unfinished} cases were not run; the {} finished ones are in {}. Run the same command again to resume.",
            results.cases.len(),
            dir.journal_path().display()
        ),
    }
}

/// The run folder's lock, held for the life of the coordinator: a second coordinator on the same
/// folder is refused (the iceoryx2 server of the run would refuse it too, later).
fn lock(out: &Path) -> anyhow::Result<std::fs::File> {
    let path = out.join(LOCK_FILE);
    let file = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .with_context(|| format!("opening {}", path.display()))?;
    match file.try_lock() {
        Ok(()) => Ok(file),
        Err(std::fs::TryLockError::WouldBlock) => {
            Err(bad(format!("{}: another tuftsweep run is using this folder", out.display())))
        }
        Err(std::fs::TryLockError::Error(e)) => Err(e).with_context(|| format!("locking {}", path.display())),
    }
}

/// The run id: derived from the folder, so that a coordinator restarted after a crash uses the
/// same iceoryx2 prefix (and its start-up cleanup removes what the crashed one left), while two
/// sweeps into different folders never meet.
fn run_id(out: &Path) -> anyhow::Result<String> {
    let canonical = out.canonicalize().with_context(|| format!("resolving {}", out.display()))?;
    // Stable across builds and platforms of one machine.
    Ok(format!("tsw-{:016x}", shared::sweep::fnv1a64(canonical.as_os_str().as_encoded_bytes())))
}
