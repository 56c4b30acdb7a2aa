//! `tuftsweep study sensitivity`: which inputs move W (and `study calibrate`, [`calibrate`]: the
//! inputs that fit a user's measured W). One at a time (the base, then each input
//! at the low and the high end of its range), or Morris's screening (`--morris R`); on common
//! random numbers (the same tufts and layers at every evaluation, so differences are paired); at
//! each study point.
//!
//! A study lives in its folder: `study.toml` (the plan, so that the same command resumes it and
//! another study is refused), one sweep and run folder per evaluation under `evals/`, and the
//! results (`sensitivity.csv` or `morris.csv`, `report.md`, `tornado.svg` or `morris.svg`). The
//! cost is estimated from the plan before anything runs; `--eval I` runs one evaluation only (one
//! Slurm array task, `slurm-array.sh`).

mod analysis;
mod calibrate;
mod design;
mod evals;
mod inputs;
mod output;
mod plan;
mod plot;

pub use calibrate::{calibrate, CalibrateArgs};
pub use evals::EVALS_DIR;
pub use inputs::RangeArg;
pub use plan::MANIFEST;
pub use plan::{parse_point, StudyArgs};

use std::time::Instant;

use crate::input::output_folder;

/// Runs `tuftsweep study sensitivity`.
pub fn sensitivity(args: &StudyArgs) -> anyhow::Result<()> {
    let study = plan::plan(args)?;
    let progress = study.progress()?;
    if args.dry_run {
        return study.print(&progress);
    }
    let start = Instant::now();
    output_folder(&study.out, "--out")?;
    study.write_manifest()?;
    study.write_slurm_script()?;
    study.log_estimate(&progress);
    let chosen: Vec<usize> = match args.eval {
        Some(i) => vec![i],
        None => (0..study.evaluations.len()).collect(),
    };
    for i in chosen {
        let (e, spec) = &study.evaluations[i];
        let left = study.left(&study.progress()?);
        tracing::info!(evaluation = %e.name, index = i, of = study.evaluations.len(), study_left = %left, "study");
        evals::run(&study.out, &e.name, spec, study.cases_per_eval(), &study.opts)?;
    }
    if args.eval.is_some() {
        tracing::info!("one evaluation run; the same command without --eval writes the study's results");
        return Ok(());
    }
    let results = study.outcomes()?;
    output::write(&study, &results, start.elapsed().as_secs_f64())
}
