//! `tuftsweep status DIR`: a sweep's state from its journal, running or stopped; for a sweep split
//! by `tuftsweep slurm`, the whole sweep's and each shard's, and the array tasks to re-submit.

use std::io::Write;
use std::path::Path;

use shared::sweep::{shard_dir, CaseRecord, FolderKind, RunDir};

use super::merge::read_split;
use super::{bad, LOCK_FILE};
use crate::slurm_cmd::{tasks_in_slurm, ARRAY_SCRIPT, SLURM_DIR};

/// True while a coordinator holds the lock of the run folder `dir`.
fn running(dir: &Path) -> bool {
    match std::fs::OpenOptions::new().write(true).open(dir.join(LOCK_FILE)) {
        Ok(f) => matches!(f.try_lock(), Err(std::fs::TryLockError::WouldBlock)),
        Err(_) => false,
    }
}

/// Done, failed, carded and broken counts and the mean seconds of `records`.
fn counts<'a>(records: impl Iterator<Item = &'a CaseRecord>) -> (usize, usize, usize, usize, f64) {
    let (mut done, mut failed, mut carded, mut broken, mut seconds) = (0, 0, 0, 0, 0.0);
    for r in records {
        let s = &r.summary;
        done += 1;
        failed += usize::from(s.is_failed());
        carded += usize::from(s.carded);
        broken += usize::from(s.is_broken());
        seconds += s.seconds;
    }
    (done, failed, carded, broken, if done > 0 { seconds / done as f64 } else { 0.0 })
}

/// Prints done / total, failures, carded cases, cases that broke an invariant, time per case and
/// whether a coordinator holds the folder now.
pub fn status(dir: &Path) -> anyhow::Result<()> {
    if dir.join(crate::study::MANIFEST).is_file() {
        return status_study(dir);
    }
    let run = RunDir::open(dir).map_err(|e| bad(e.to_string()))?;
    if let FolderKind::Split(_) = run.manifest().kind() {
        return status_split(dir);
    }
    let finished = run.finished()?;
    let total = run.manifest().cases as usize;
    let (done, failed, carded, broken, per_case) = counts(finished.values());
    let mut out = std::io::stdout().lock();
    writeln!(out, "folder           {}", dir.display())?;
    writeln!(out, "state            {}", if running(dir) { "running" } else { "not running" })?;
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

/// `status` of a study's folder (`tuftsweep study`): each evaluation's run folder under
/// `evals/`, in name order, and the whole. An evaluation not started yet has no folder: the
/// study's `--dry-run` lists every one.
fn status_study(dir: &Path) -> anyhow::Result<()> {
    let evals = dir.join(crate::study::EVALS_DIR);
    let mut names: Vec<String> = std::fs::read_dir(&evals)
        .map(|rd| {
            rd.flatten().filter(|e| e.path().is_dir()).map(|e| e.file_name().to_string_lossy().into_owned()).collect()
        })
        .unwrap_or_default();
    names.sort();
    let mut out = std::io::stdout().lock();
    writeln!(out, "folder           {} (a study: {})", dir.display(), dir.join(crate::study::MANIFEST).display())?;
    let (mut all_done, mut all_total, mut seconds, mut complete) = (0usize, 0usize, 0.0, 0usize);
    for name in &names {
        let folder = evals.join(name);
        let Ok(run) = RunDir::open(&folder) else {
            writeln!(out, "evaluation       {name:<16} not a run folder yet")?;
            continue;
        };
        let finished = run.finished()?;
        let total = run.manifest().cases as usize;
        let (done, failed, _, _, per_case) = counts(finished.values());
        let state = if done >= total {
            "complete"
        } else if running(&folder) {
            "running"
        } else {
            "stopped"
        };
        writeln!(out, "evaluation       {name:<16} {done} / {total} done, {failed} failed, {state}")?;
        all_done += done;
        all_total += total;
        seconds += per_case * done as f64;
        complete += usize::from(done >= total);
    }
    writeln!(
        out,
        "cases            {all_done} / {all_total} done in the {} evaluations started ({complete} complete)",
        names.len()
    )?;
    if all_done > 0 {
        writeln!(out, "time per case    {:.3} s of one core (mean over the journals)", seconds / all_done as f64)?;
    }
    writeln!(out, "the rest         the study's command with --dry-run lists every evaluation and the time left")?;
    Ok(())
}

/// `status` of a split sweep: the whole, each shard, and what to re-submit.
fn status_split(dir: &Path) -> anyhow::Result<()> {
    let split = read_split(dir)?;
    let total = split.plan.cases.len();
    let (done, failed, carded, broken, per_case) = counts(split.cases.iter());
    let mut out = std::io::stdout().lock();
    writeln!(out, "folder           {}", dir.display())?;
    writeln!(out, "sweep            split into {} shards (tuftsweep slurm)", split.shards.len())?;
    writeln!(
        out,
        "cases            {done} / {total} done ({:.1} %), {failed} failed, {carded} carded, {broken} broke an invariant",
        100.0 * done as f64 / total.max(1) as f64
    )?;
    writeln!(out, "time per case    {per_case:.3} s of one core (mean over the journals)")?;
    let script = dir.join(SLURM_DIR).join(ARRAY_SCRIPT);
    let script = script.canonicalize().unwrap_or(script);
    let in_slurm = tasks_in_slurm(&script);
    let mut resubmit = Vec::new();
    for part in &split.shards {
        let (s, done, failed, missing) = (&part.shard, part.done, part.failed, &part.missing);
        let folder = shard_dir(dir, *s);
        let slurm = in_slurm.as_ref().and_then(|t| t.get(&s.index));
        let state = if missing.is_empty() {
            "complete".to_owned()
        } else if let Some(state) = slurm {
            format!("{state} in Slurm")
        } else if running(&folder) {
            "running".to_owned()
        } else {
            resubmit.push(s.index.to_string());
            if folder.exists() { "stopped" } else { "not started" }.to_owned()
        };
        writeln!(out, "shard {:<10} {done} / {} done, {failed} failed, {state}", s.to_string(), done + missing.len())?;
    }
    if resubmit.is_empty() {
        let why = if done == total {
            "(every shard complete): run `tuftsweep merge` for the whole sweep's results"
        } else {
            "(every unfinished shard is running or in Slurm's queue)"
        };
        writeln!(out, "re-submit        nothing {why}")?;
    } else {
        writeln!(
            out,
            "re-submit        sbatch --array={} {}   ({})",
            resubmit.join(","),
            script.display(),
            if in_slurm.is_some() {
                "the shards neither complete, running, nor in Slurm's queue"
            } else {
                "the shards neither complete nor running; no squeue answered here, so a task still queued shows as not started"
            }
        )?;
    }
    Ok(())
}
