//! `tuftsweep study sensitivity`: which inputs move W (and `study calibrate`, [`calibrate`]: the
//! inputs that fit a user's measured W). One at a time (the base, then each input
//! at the low and the high end of its range), or Morris's screening (`--morris R`); on common
//! random numbers (the same tufts and layers at every evaluation, so differences are paired); at
//! each study point.
//!
//! A study lives in its folder: `study.toml` (the plan, so that the same command resumes it and
//! another study is refused), one sweep and run folder per evaluation under `evals/`, every
//! journalled case (`outcomes.csv`, which `--outcomes` starts another copy from), and the results
//! (`sensitivity.csv` or `morris.csv`, `report.md`, `tornado.svg` or `morris.svg`). The cost is
//! estimated from the plan before anything runs; `--eval I` runs one evaluation only (one
//! Slurm array task, `slurm-array.sh`).

mod analysis;
mod calibrate;
mod design;
mod evals;
mod inputs;
mod outcomes;
mod output;
mod plan;
mod plot;
mod sequential;

pub use calibrate::{calibrate, CalibrateArgs};
pub use evals::EVALS_DIR;
pub use plan::{StudyArgs, MANIFEST};

use std::time::Instant;

use crate::input::output_folder;
use evals::RunOpts;

/// Runs `tuftsweep study sensitivity`.
pub fn sensitivity(args: &StudyArgs) -> anyhow::Result<()> {
    let study = plan::plan(args)?;
    let progress = study.progress()?;
    if args.run.dry_run {
        return study.print(&progress);
    }
    let start = Instant::now();
    output_folder(&study.out, "--out")?;
    study.write_manifest()?;
    study.write_slurm_script()?;
    outcomes::write(&study.out, study.opts.seed.as_deref())?;
    study.log_estimate(&progress);
    let chosen: Vec<usize> = match args.eval {
        Some(i) => vec![i],
        None => (0..study.evaluations.len()).collect(),
    };
    // One round without --target-se; with it, rounds until no evaluation wants more cases.
    let tufts = loop {
        let round = study.round()?;
        if study.sequential.is_some() {
            let (cases, secs) = study.round_left(&round.tufts)?;
            tracing::info!(
                round = round.index,
                last = round.last,
                tufts = ?round.tufts,
                round_cases_left = cases,
                round_left = %plan::hours(secs),
                "sequential study"
            );
        }
        for &i in &chosen {
            let (e, spec) = &study.evaluations[i];
            if study.sequential.is_some() && study.complete(i, round.tufts[i])? {
                continue;
            }
            let left = study.left(&study.progress()?);
            tracing::info!(evaluation = %e.name, index = i, of = study.evaluations.len(), study_left = %left, "study");
            let opts = RunOpts { tufts: round.tufts[i], ..study.opts.clone() };
            evals::run(&study.out, &e.name, spec, study.eval_cases(round.tufts[i]), &opts)?;
        }
        if args.eval.is_some() {
            tracing::info!(
                "one evaluation run; the same command without --eval writes the study's results (a sequential \
                 study's next round first, if it has one)"
            );
            return Ok(());
        }
        if round.last {
            break round.tufts;
        }
    };
    let results = study.outcomes(&tufts)?;
    output::write(&study, &results, &tufts, start.elapsed().as_secs_f64())
}
