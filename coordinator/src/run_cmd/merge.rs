//! `tuftsweep merge DIR`: the shards of a split sweep read back into the whole sweep's results,
//! written into DIR as one local run of the sweep would write them (the same `cases.csv` but for
//! its time and worker columns, the same `summary.csv` and `summary.json`, the same plots).

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use shared::sweep::{shard_dir, CaseKey, CaseRecord, FolderKind, RunDir, Shard, SweepPlan, SweepSpec, SPEC_FILE};

use super::sink;
use crate::input::bad;
use crate::report::{read_measured, Origin};

/// A split sweep's folder read back: its plan, its split, and per shard the journal's records of
/// its own cases and the keys it still lacks.
pub struct SplitSweep {
    /// The whole sweep (with the shrink it was split for).
    pub plan: SweepPlan,
    /// The sweep's name in its reports.
    pub title: String,
    /// Per shard: the shard, its folder's records of its cases, its cases not in them.
    pub shards: Vec<(Shard, BTreeMap<CaseKey, CaseRecord>, Vec<CaseKey>)>,
}

/// Reads the split sweep in `dir`: refused (bad input) when it is not one, when its `sweep.toml`
/// is not the sweep its manifest was made for, or when a shard's folder is of another sweep or
/// another split.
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
    let of = plan.shard_of_cases(split.shards);
    let mut shards = Vec::with_capacity(split.shards as usize);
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
            run.finished()?
        } else {
            BTreeMap::new()
        };
        let mut mine = BTreeMap::new();
        let mut missing = Vec::new();
        for (c, _) in plan.cases.iter().zip(&of).filter(|(_, &k)| k == index) {
            match records.get(&c.key) {
                Some(r) => {
                    mine.insert(c.key, *r);
                }
                None => missing.push(c.key),
            }
        }
        shards.push((s, mine, missing));
    }
    Ok(SplitSweep { plan, title: split.title, shards })
}

/// Runs `tuftsweep merge`.
pub fn merge(dir: &Path, partial: bool, measured: Option<&Path>) -> anyhow::Result<()> {
    let start = Instant::now();
    let split = read_split(dir)?;
    let lacking: Vec<String> = split
        .shards
        .iter()
        .filter(|(_, _, missing)| !missing.is_empty())
        .map(|(s, _, missing)| format!("shard {s} lacks {}", missing.len()))
        .collect();
    if !lacking.is_empty() && !partial {
        let total: usize = split.shards.iter().map(|(_, _, m)| m.len()).sum();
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
    let records = split.shards.iter().map(|(_, r, _)| r.len()).sum::<usize>();
    let mut finished = BTreeMap::new();
    let mut missing = Vec::new();
    for (s, mine, lacks) in split.shards {
        finished.extend(mine);
        missing.push((s.to_string(), lacks.iter().map(CaseKey::to_string).collect()));
    }
    let origin = Origin::Merge { shards: missing.len() as u32, missing };
    let results = sink::results_of(&split.plan, &split.title, measured, &finished, origin);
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
