//! `tuftsweep merge DIR`: the shards of a split sweep read back into the whole sweep's results,
//! written into DIR as one local run of the sweep would write them (the same `cases.csv` but for
//! its time and worker columns, the same `summary.csv` and `summary.json`, the same plots).

use std::collections::HashMap;
use std::path::Path;
use std::time::Instant;

use shared::sweep::{shard_dir, CaseKey, CaseRecord, FolderKind, RunDir, Shard, SweepPlan, SweepSpec, SPEC_FILE};

use super::sink;
use crate::input::bad;
use crate::report::{read_measured, Origin};

/// A split sweep's folder read back: its plan, the records of the cases its shards finished,
/// and what each shard has done and still lacks.
pub struct SplitSweep {
    /// The whole sweep (with the shrink it was split for).
    pub plan: SweepPlan,
    /// The sweep's name in its reports.
    pub title: String,
    /// The records of the plan's cases that the shards' journals hold, in the plan's order.
    pub cases: Vec<CaseRecord>,
    /// Per shard, in index order.
    pub shards: Vec<ShardPart>,
}

/// One shard of a split sweep as its journal stands.
pub struct ShardPart {
    /// Which shard.
    pub shard: Shard,
    /// Its cases in the journal.
    pub done: usize,
    /// Of those, failed after their retries.
    pub failed: usize,
    /// Its cases not in the journal, in the plan's order.
    pub missing: Vec<CaseKey>,
}

/// Reads the split sweep in `dir`: refused (bad input) when it is not one, when its `sweep.toml`
/// is not the sweep its manifest was made for, or when a shard's folder is of another sweep or
/// another split. Each journal is read, never opened for writing (a task may be appending).
pub fn read_split(dir: &Path) -> anyhow::Result<SplitSweep> {
    let parent = RunDir::open(dir).map_err(|e| bad(e.to_string()))?;
    let m = parent.manifest();
    let FolderKind::Split(split) = m.kind() else {
        return Err(bad(format!(
            "{}: not a sweep split by `tuftsweep slurm` (its results are already whole: `tuftsweep status` reads it)",
            dir.display()
        )));
    };
    let (spec, _) = SweepSpec::load(&dir.join(SPEC_FILE)).map_err(|e| bad(e.to_string()))?;
    let plan = spec.plan(Some(m.tufts), Some(m.layers)).map_err(|e| bad(e.to_string()))?;
    let hash = format!("{:016x}", plan.config_hash());
    if hash != m.config_hash {
        return Err(bad(format!(
            "{}: its {SPEC_FILE} (hash {hash}) is not the sweep its manifest was made for ({})",
            dir.display(),
            m.config_hash
        )));
    }
    // Each journal's records with an index by key (the last record of a key wins, as in a resume).
    let mut journals = Vec::with_capacity(split.shards as usize);
    let mut parts = Vec::with_capacity(split.shards as usize);
    for index in 0..split.shards {
        let s = Shard { index, count: split.shards };
        let folder = shard_dir(dir, s);
        let records = if folder.join(shared::sweep::MANIFEST_FILE).exists() {
            let run = RunDir::open(&folder).map_err(|e| bad(e.to_string()))?;
            let rm = run.manifest();
            if rm.kind() != FolderKind::Shard(s) || rm.config_hash != hash {
                return Err(bad(format!(
                    "{}: not shard {s} of this sweep (its manifest: {:?}, hash {})",
                    folder.display(),
                    rm.kind(),
                    rm.config_hash
                )));
            }
            run.records()?
        } else {
            Vec::new()
        };
        let by_key: HashMap<CaseKey, usize> = records.iter().enumerate().map(|(i, r)| (r.key(), i)).collect();
        journals.push((records, by_key));
        parts.push(ShardPart { shard: s, done: 0, failed: 0, missing: Vec::new() });
    }
    let mut cases = Vec::with_capacity(plan.cases.len());
    for (c, &k) in plan.cases.iter().zip(&plan.shard_of_cases(split.shards)) {
        let (records, by_key) = &journals[k as usize];
        let part = &mut parts[k as usize];
        match by_key.get(&c.key) {
            Some(&i) => {
                part.done += 1;
                part.failed += usize::from(records[i].summary.is_failed());
                cases.push(records[i]);
            }
            None => part.missing.push(c.key),
        }
    }
    Ok(SplitSweep { plan, title: split.title, cases, shards: parts })
}

/// Runs `tuftsweep merge`.
pub fn merge(dir: &Path, partial: bool, measured: Option<&Path>) -> anyhow::Result<()> {
    let start = Instant::now();
    let split = read_split(dir)?;
    let lacking: Vec<String> = split
        .shards
        .iter()
        .filter(|p| !p.missing.is_empty())
        .map(|p| format!("shard {} lacks {}", p.shard, p.missing.len()))
        .collect();
    if !lacking.is_empty() && !partial {
        let total: usize = split.shards.iter().map(|p| p.missing.len()).sum();
        return Err(bad(format!(
            "{}: {total} of {} cases are not in the shards' journals yet ({}); run those shards (`tuftsweep status {}` \
             names the array tasks to re-submit), or merge what there is with --partial",
            dir.display(),
            split.plan.cases.len(),
            lacking.join(", "),
            dir.display()
        )));
    }
    let measured = match measured {
        Some(p) => Some(read_measured(p).map_err(|e| bad(e.to_string()))?),
        None => None,
    };
    let records = split.cases.len();
    let missing = split
        .shards
        .iter()
        .map(|p| (p.shard.to_string(), p.missing.iter().map(CaseKey::to_string).collect()))
        .collect();
    let origin = Origin::Merge { shards: split.shards.len() as u32, missing };
    let results = sink::results_of(&split.plan, &split.title, measured, split.cases, origin);
    crate::report::write_all(dir, &results)?;
    tracing::info!(
        records,
        cases = split.plan.cases.len(),
        missing = split.plan.cases.len() - records,
        seconds = format!("{:.3}", start.elapsed().as_secs_f64()),
        "merged"
    );
    tracing::info!(
        report = %dir.join(crate::report::files::REPORT_MD).display(),
        summary = %dir.join(crate::report::files::SUMMARY_CSV).display(),
        cases = %dir.join(crate::report::files::CASES_CSV).display(),
        "results written"
    );
    Ok(())
}
