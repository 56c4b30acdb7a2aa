//! `tuftsweep slurm`: a sweep split into shards, as a Slurm job array. The folder gets the whole
//! sweep's `sweep.toml` and a manifest that records the split (as `tuftsweep run` would write
//! them), and `slurm/array.sh`, an sbatch script whose task I runs `tuftsweep run … --shard I/N`
//! into `shards/I-of-N/`, each shard with its own journal, lock and iceoryx2 services. Running a
//! task again (requeued by Slurm, or re-submitted by index) resumes its shard.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::Read as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::Context;
use shared::sweep::{FolderKind, RunDir, Split, SweepPlan, SPEC_FILE};

use crate::input::{bad, output_folder};
use crate::run_cmd::load_sweep;

/// The folder of the array's script and logs, in the sweep's folder.
pub const SLURM_DIR: &str = "slurm";
/// The array's sbatch script.
pub const ARRAY_SCRIPT: &str = "array.sh";

/// `tuftsweep slurm`'s arguments (the ranges checked by clap).
#[derive(Debug)]
pub struct SlurmArgs {
    /// The sweep file, or the embedded default.
    pub sweep: Option<PathBuf>,
    /// The sweep's folder.
    pub out: PathBuf,
    /// Array tasks (shards).
    pub tasks: u32,
    /// Cores (worker processes) per task.
    pub cpus_per_task: usize,
    /// sbatch's `--time`.
    pub time: String,
    /// sbatch's `--partition`.
    pub partition: Option<String>,
    /// sbatch's `--account`.
    pub account: Option<String>,
    /// Submit with sbatch.
    pub submit: bool,
    /// Only tufts 0..N.
    pub tufts: Option<u32>,
    /// Only layers 1..=N.
    pub layers: Option<u32>,
}

/// `path` quoted for bash: in single quotes, a quote inside written `'\''`.
pub(crate) fn quoted(path: &Path) -> String {
    format!("'{}'", path.to_string_lossy().replace('\'', r"'\''"))
}

/// The sbatch script of a split sweep in `dir` (absolute), run by `exe` (absolute).
fn array_script(a: &SlurmArgs, plan: &SweepPlan, dir: &Path, exe: &Path) -> String {
    let n = a.tasks;
    let mut s = String::from("#!/bin/bash\n");
    let _ = writeln!(s, "#SBATCH --job-name=tuftsweep");
    let _ = writeln!(s, "#SBATCH --array=0-{}", n - 1);
    let _ = writeln!(s, "#SBATCH --cpus-per-task={}", a.cpus_per_task);
    let _ = writeln!(s, "#SBATCH --time={}", a.time);
    let _ = writeln!(s, "#SBATCH --requeue");
    let _ = writeln!(s, "#SBATCH --output={}", dir.join(SLURM_DIR).join("%A_%a.log").display());
    if let Some(p) = &a.partition {
        let _ = writeln!(s, "#SBATCH --partition={p}");
    }
    if let Some(acc) = &a.account {
        let _ = writeln!(s, "#SBATCH --account={acc}");
    }
    let _ = writeln!(
        s,
        "#\n# Written by tuftsweep {} for the sweep in this folder (configuration hash {:016x}),\n\
         # split into {n} shards. Task I runs shard I/{n} in shards/I-of-{n}/ with its own journal:\n\
         # running a task again resumes its shard. Re-submit tasks by index with\n\
         #   sbatch --array=3,7 {}\n\
         # (the shard count is written below, not read from the array, so that such a re-submission\n\
         # runs the same shards). `tuftsweep status` shows the shards, `tuftsweep merge` merges them.",
        env!("CARGO_PKG_VERSION"),
        plan.config_hash(),
        dir.join(SLURM_DIR).join(ARRAY_SCRIPT).display()
    );
    let _ = writeln!(s, "set -eu");
    let _ = writeln!(
        s,
        "exec {} run {} --out {} --shard \"$SLURM_ARRAY_TASK_ID/{n}\" --workers \"${{SLURM_CPUS_PER_TASK:-{}}}\" \\\n  --tufts {} --layers {}",
        quoted(exe),
        quoted(&dir.join(SPEC_FILE)),
        quoted(dir),
        a.cpus_per_task,
        plan.tufts,
        plan.layers
    );
    s
}

/// The executable `name` on PATH, if any.
fn on_path(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path).map(|d| d.join(name)).find(|p| p.is_file())
}

/// How long `status` waits for `squeue`.
const SQUEUE_LIMIT: Duration = Duration::from_secs(10);

/// The array tasks of the sweep whose script is `script` (absolute) that Slurm holds now, by
/// index, with their state in lower case (`pending`, `running`, `requeued`, …), from this user's
/// `squeue`; `None` when there is no `squeue` here or it does not answer within 10 s.
pub fn tasks_in_slurm(script: &Path) -> Option<BTreeMap<u32, String>> {
    let mut child = Command::new(on_path("squeue")?)
        .args(["-h", "-r", "--me", "-o", "%K|%T|%o"])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .ok()?;
    let mut stdout = child.stdout.take()?;
    // Read while it runs, so that a long queue cannot fill the pipe and stall it.
    let reader = std::thread::spawn(move || {
        let mut text = String::new();
        stdout.read_to_string(&mut text).map(|_| text)
    });
    let deadline = Instant::now() + SQUEUE_LIMIT;
    let status = loop {
        match child.try_wait() {
            Ok(Some(status)) => break status,
            Ok(None) if Instant::now() < deadline => std::thread::sleep(Duration::from_millis(20)),
            _ => {
                let _ = child.kill();
                let _ = child.wait();
                return None;
            }
        }
    };
    let text = reader.join().ok()?.ok()?;
    status.success().then(|| tasks_of(&text, script))
}

/// The `index|state|command` lines of `squeue` whose command is `script`.
fn tasks_of(squeue: &str, script: &Path) -> BTreeMap<u32, String> {
    squeue
        .lines()
        .filter_map(|line| {
            let mut f = line.splitn(3, '|');
            let index = f.next()?.trim().parse().ok()?;
            let state = f.next()?.trim().to_lowercase();
            let command = Path::new(f.next()?.trim());
            let same = command == script || command.canonicalize().is_ok_and(|c| c == script);
            same.then_some((index, state))
        })
        .collect()
}

/// Runs `tuftsweep slurm`.
pub fn run(a: &SlurmArgs) -> anyhow::Result<()> {
    let (spec, spec_text, title) = load_sweep(a.sweep.as_deref())?;
    let plan = spec.plan(a.tufts, a.layers).map_err(|e| bad(e.to_string()))?;
    if a.tasks as usize > plan.cases.len() {
        let n = plan.cases.len();
        return Err(bad(format!("--tasks {}: the sweep has {n} cases, so at most {n} tasks", a.tasks)));
    }
    output_folder(&a.out, "--out")?;
    let dir = a.out.canonicalize().with_context(|| format!("resolving {}", a.out.display()))?;
    let kind = FolderKind::Split(Split { shards: a.tasks, title });
    RunDir::prepare_as(&dir, &plan, &spec_text, kind).map_err(|e| bad(e.to_string()))?;
    let exe = std::env::current_exe().and_then(|e| e.canonicalize()).context("finding this tuftsweep's path")?;
    let slurm_dir = dir.join(SLURM_DIR);
    std::fs::create_dir_all(&slurm_dir).with_context(|| format!("creating {}", slurm_dir.display()))?;
    let script = slurm_dir.join(ARRAY_SCRIPT);
    shared::files::write_atomic(&script, array_script(a, &plan, &dir, &exe).as_bytes())
        .with_context(|| format!("writing {}", script.display()))?;
    let mut out = std::io::stdout().lock();
    use std::io::Write;
    writeln!(out, "wrote {} ({} shards of {} cases)", script.display(), a.tasks, plan.cases.len())?;
    if !a.submit {
        writeln!(out, "submit it with:\n  sbatch {}", script.display())?;
        return Ok(());
    }
    let Some(sbatch) = on_path("sbatch") else {
        anyhow::bail!(
            "--submit: sbatch is not on PATH (no Slurm client here); the script is written: submit it where Slurm is, \
             with `sbatch {}`",
            script.display()
        );
    };
    let o = Command::new(&sbatch)
        .arg("--parsable")
        .arg(&script)
        .output()
        .with_context(|| format!("running {}", sbatch.display()))?;
    anyhow::ensure!(
        o.status.success(),
        "sbatch {} failed ({}): {}",
        script.display(),
        o.status,
        String::from_utf8_lossy(&o.stderr).trim()
    );
    let job = String::from_utf8_lossy(&o.stdout).trim().split(';').next().unwrap_or("").to_owned();
    writeln!(out, "submitted job {job}: {} array tasks; `tuftsweep status {}` shows them", a.tasks, dir.display())?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn squeue_lines_of_this_script_only() {
        let text = "2|PENDING|/d/slurm/array.sh\n0|RUNNING|/d/slurm/array.sh\nN/A|RUNNING|/d/slurm/array.sh\n\
                    1|RUNNING|/other/slurm/array.sh\n3|REQUEUED|/d/slurm/array.sh\ngarbage\n";
        let tasks = tasks_of(text, Path::new("/d/slurm/array.sh"));
        let want: BTreeMap<u32, String> =
            [(0, "running"), (2, "pending"), (3, "requeued")].map(|(i, s)| (i, s.to_owned())).into();
        assert_eq!(tasks, want);
    }

    #[test]
    fn a_path_is_quoted_for_bash_whatever_it_holds() {
        assert_eq!(quoted(Path::new("/a b/c")), "'/a b/c'");
        assert_eq!(quoted(Path::new("/it's")), r"'/it'\''s'");
    }
}
