//! The command line: clap's raw values, then the commands.

use std::path::PathBuf;

use clap::{Parser, Subcommand, ValueEnum};
use shared::lcp::Method;

use crate::input;

/// Distributed parameter sweeps of the taker-in tuft-carding simulation.
#[derive(Parser, Debug)]
#[command(name = "tuftsweep", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Log lines on stderr as text or as JSON (one object a line, for machines).
    #[arg(long, global = true, value_enum, default_value_t = LogFormat::Text)]
    pub log_format: LogFormat,
}

/// The `--log-format` values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum LogFormat {
    /// Human-readable lines.
    Text,
    /// One JSON object a line.
    Json,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run a sweep (the embedded default without a file: the paper's speed and gauge series)
    /// across worker processes, journalled in --out; the same command again resumes it.
    Run {
        /// The sweep file (TOML, see sweeps/paper.toml); the embedded default otherwise.
        sweep: Option<PathBuf>,
        /// The output folder (journal, results, report).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker processes [default: the number of cores].
        #[arg(long, value_parser = input::workers)]
        workers: Option<usize>,
        /// Only tufts 0..N (a quick look).
        #[arg(long)]
        tufts: Option<u32>,
        /// Only layers 1..=N (a quick look).
        #[arg(long)]
        layers: Option<u32>,
        /// List the cases and their keys; run nothing, write nothing.
        #[arg(long)]
        dry_run: bool,
        /// Measured W (CSV: speed_rpm, gauge_thou, w_percent) to compare with.
        #[arg(long)]
        measured: Option<PathBuf>,
        /// Retries of a failed case before it is recorded as failed.
        #[arg(long, default_value_t = 2, value_parser = input::max_retries)]
        max_retries: u32,
        /// Each case's time limit, minutes: a case still running then is stopped by its worker and
        /// recorded as failed (and retried); a worker silent for longer is killed.
        #[arg(long, default_value_t = 30.0, value_parser = input::lease_minutes)]
        lease_minutes: f64,
        /// Run only shard I of N (0-based) of a sweep that `tuftsweep slurm` split into --out, in
        /// its own folder --out/shards/I-of-N (what each Slurm array task runs).
        #[arg(long, value_parser = clap::value_parser!(shared::sweep::Shard))]
        shard: Option<shared::sweep::Shard>,
    },
    /// Split a sweep into N shards to run as a Slurm job array: writes --out/sweep.toml, its
    /// manifest and --out/slurm/array.sh; with --submit, submits it with sbatch.
    Slurm {
        /// The sweep file (TOML); the embedded default otherwise.
        sweep: Option<PathBuf>,
        /// The sweep's folder (every shard runs in a folder of its own below it).
        #[arg(long)]
        out: PathBuf,
        /// Array tasks, one shard each.
        #[arg(long, value_parser = input::tasks)]
        tasks: u32,
        /// Cores per task: each task runs this many worker processes.
        #[arg(long, default_value_t = 1, value_parser = input::workers)]
        cpus_per_task: usize,
        /// Each task's time limit, as sbatch takes it (MM, HH:MM:SS, D-HH:MM:SS, …).
        #[arg(long, default_value = "04:00:00", value_parser = input::slurm_time)]
        time: String,
        /// The partition to run in.
        #[arg(long, value_parser = input::slurm_name)]
        partition: Option<String>,
        /// The account to charge.
        #[arg(long, value_parser = input::slurm_name)]
        account: Option<String>,
        /// Submit the array with sbatch and print its job id (otherwise print the command).
        #[arg(long)]
        submit: bool,
        /// Only tufts 0..N.
        #[arg(long)]
        tufts: Option<u32>,
        /// Only layers 1..=N.
        #[arg(long)]
        layers: Option<u32>,
    },
    /// Merge the shards of a split sweep into the whole sweep's results in DIR (cases.csv,
    /// summary.csv/.json, report.md, plots), as one local run would write them.
    Merge {
        /// The sweep's folder (`tuftsweep slurm --out`).
        dir: PathBuf,
        /// Write what the shards hold so far, and list what is missing, instead of refusing.
        #[arg(long)]
        partial: bool,
        /// Measured W (CSV: speed_rpm, gauge_thou, w_percent) to compare with.
        #[arg(long)]
        measured: Option<PathBuf>,
    },
    /// Where a sweep stands, from its journal (running or stopped).
    Status {
        /// The sweep's output folder.
        dir: PathBuf,
    },
    /// Linear complementarity problems: solve one, check a collection, benchmark the methods.
    Lcp {
        #[command(subcommand)]
        command: LcpCommand,
    },
    /// Check docs/model.md §9's trends (W falls with speed, rises with gauge) over all layers of a few
    /// tufts; exits 1 when a trend does not hold.
    Trends {
        /// Tufts (0..N).
        #[arg(long, default_value_t = 2)]
        tufts: u32,
        /// Layers (1..=N).
        #[arg(long, default_value_t = 50)]
        layers: u32,
        /// Every K-th of those layers only: K, 2K, … (CI takes every second, to fit its time).
        #[arg(long, default_value_t = 1, value_parser = input::layer_step)]
        layer_step: u32,
        /// Threads.
        #[arg(long, default_value_t = default_threads(), value_parser = input::threads)]
        threads: usize,
        /// A configuration file (TOML); the defaults otherwise.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Set one field of the configuration, KEY=VALUE with a dotted key (e.g. --set
        /// tuft.kappa=6); repeatable, checked as the file's fields are.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<shared::config::overrides::Override>,
        /// Print one JSON object on stdout.
        #[arg(long)]
        json: bool,
        /// Also write every case's result here, one JSON line each (point, tuft, layer, result).
        #[arg(long)]
        cases: Option<PathBuf>,
    },
    /// Studies of the model: which inputs move W (sensitivity), and fitting them to measured W
    /// (calibrate).
    Study {
        #[command(subcommand)]
        command: StudyCommand,
    },
    /// Benchmarks of the simulation.
    Bench {
        #[command(subcommand)]
        command: BenchCommand,
    },
    /// Pair two sets of finished cases case by case (speed, gauge, tuft, layer) and print the
    /// paired ΔW per point, pooled, the test of one common shift, times and invariants (Markdown).
    Compare {
        /// Side A: `cases.csv` files or run folders (their `cases.csv`).
        #[arg(required = true, num_args = 1..)]
        a: Vec<PathBuf>,
        /// Side B, the side A is measured against.
        #[arg(long, required = true, num_args = 1..)]
        against: Vec<PathBuf>,
        /// The accuracy bound, pp: the pooled 95 % interval inside ±this, no point off by more
        /// than this + 2 SE.
        #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
        within: f64,
    },
    /// Run one case (parameter point, tuft, layer) in-process and print its result.
    Case {
        /// Taker-in speed, rpm (overrides the configuration's machine.taker_in_speed_rpm).
        #[arg(long, allow_negative_numbers = true)]
        speed: Option<f64>,
        /// Gauge, thou (overrides machine.gauge_thou).
        #[arg(long, allow_negative_numbers = true)]
        gauge: Option<f64>,
        /// Tuft index τ (0-based, below tuft.tufts).
        #[arg(long, default_value_t = 0)]
        tuft: u32,
        /// Layer k (1 = next to the feed plate, machine.layers = the surface, carded at every gauge).
        #[arg(long, default_value_t = 50)]
        layer: u32,
        /// A configuration file (TOML); the defaults otherwise.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Set one field of the configuration, KEY=VALUE with a dotted key (e.g. --set
        /// material.friction=0.35); repeatable, checked as the file's fields are.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<shared::config::overrides::Override>,
        /// Print one JSON object on stdout.
        #[arg(long)]
        json: bool,
        /// Write the tuft at each tooth step to this SVG file.
        #[arg(long)]
        snapshot: Option<PathBuf>,
        /// Stop the case (and fail, exit 1) once it has run this long, seconds, tuft generation
        /// included.
        #[arg(long, value_parser = input::time_limit_s)]
        time_limit: Option<f64>,
        /// Write the case's LCPs that fell back from PGS into this folder, each as Matrix Market
        /// (NAME.mtx) and q (NAME.q), with a line of metadata in index.jsonl; solve one again with
        /// `tuftsweep lcp solve NAME.mtx --q NAME.q`.
        #[arg(long)]
        dump_lcp: Option<PathBuf>,
        /// With --dump-lcp: also write every LCP of at least this many unknowns.
        #[arg(long, requires = "dump_lcp")]
        dump_min_n: Option<usize>,
        /// With --dump-lcp: write at most this many LCPs.
        #[arg(long, requires = "dump_lcp", default_value_t = 1000)]
        dump_limit: usize,
    },
}

#[derive(Subcommand, Debug)]
enum BenchCommand {
    /// Work against precision: a seeded sample of carded cases at the reference fidelity and at
    /// each rung of a ladder of cheaper ones; time and error of W per rung, in --out.
    WorkPrecision {
        /// Carded cases in the sample (spread evenly over the paper's 9 points).
        #[arg(long, default_value_t = 9, value_parser = input::bench_cases)]
        cases: usize,
        /// The output folder (work_precision.csv, cases.csv, report.md, work_precision.svg).
        #[arg(long, default_value = "work-precision")]
        out: PathBuf,
        /// Threads.
        #[arg(long, default_value_t = default_threads(), value_parser = input::threads)]
        threads: usize,
        /// A base configuration (TOML); the defaults otherwise.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Only these rungs, comma-separated (the reference, the default and the control always run).
        #[arg(long, value_delimiter = ',')]
        rungs: Option<Vec<String>>,
        /// The sample's seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
}

#[derive(Subcommand, Debug)]
enum LcpCommand {
    /// Solve one LCP from a file (Siconos `.dat`, or Matrix Market `.mtx` with `--q`).
    Solve {
        /// The problem file.
        problem: PathBuf,
        /// The q vector (one value per line), for Matrix Market problems.
        #[arg(long)]
        q: Option<PathBuf>,
        /// The method.
        #[arg(long, value_enum, default_value_t = MethodArg::Auto)]
        method: MethodArg,
        /// Natural-map error tolerance.
        #[arg(long, default_value_t = 1e-5, value_parser = input::lcp_tol)]
        tol: f64,
        /// Print one JSON object on stdout.
        #[arg(long)]
        json: bool,
        /// Give up after this many seconds (the solve is then reported not converged).
        #[arg(long, value_parser = input::time_limit_s)]
        time_limit: Option<f64>,
    },
    /// Solve every `.dat` problem of a folder and compare with its `reference_solutions.json`.
    /// Exits 1 if a feasible problem is not solved to the tolerance or an infeasible one is not
    /// reported infeasible.
    Check {
        /// The folder (e.g. a copy of the Siconos collection).
        dir: PathBuf,
        /// Natural-map error tolerance.
        #[arg(long, default_value_t = 1e-8, value_parser = input::lcp_tol)]
        tol: f64,
        /// The method.
        #[arg(long, value_enum, default_value_t = MethodArg::Auto)]
        method: MethodArg,
    },
    /// Benchmark auto, FB Newton, PGS and Lemke on seeded synthetic friction LCPs, or with
    /// --scenes on LCPs recorded from cases (`tuftsweep case --dump-lcp`).
    Bench {
        /// Number of problems.
        #[arg(long, default_value_t = 200, value_parser = input::lcp_count)]
        count: usize,
        /// Smallest size, unknowns.
        #[arg(long, default_value_t = 30, value_parser = input::lcp_size)]
        min_n: usize,
        /// Largest size, unknowns.
        #[arg(long, default_value_t = 3000, value_parser = input::lcp_size)]
        max_n: usize,
        /// Seed of the set.
        #[arg(long, default_value_t = 2026)]
        seed: u64,
        /// Per method and problem, give up after this many seconds.
        #[arg(long, default_value_t = 10.0, value_parser = input::lcp_time_limit_s)]
        time_limit: f64,
        /// Lemke is skipped above this size (its pivots cost O(n²) each); not with --scenes.
        #[arg(long, default_value_t = 1500, value_parser = input::lemke_max_n)]
        lemke_max_n: usize,
        /// Write per-problem rows to this CSV file.
        #[arg(long)]
        csv: Option<PathBuf>,
        /// The largest friction coefficient of the synthetic set (μ uniform in [0.1, this]).
        #[arg(long, default_value_t = 1.0)]
        mu_max: f64,
        /// Write the performance profile (cold solves to 1e-8, or the scenes' at --tol) to this
        /// SVG file, its table beside it (NAME.profile.csv).
        #[arg(long)]
        profile: Option<PathBuf>,
        /// Benchmark the recorded problems of this folder (NAME.mtx with NAME.q, as `case
        /// --dump-lcp` writes them; also those of its sub-folders) instead of the synthetic set.
        #[arg(long)]
        scenes: Option<PathBuf>,
        /// With --scenes: the tolerance.
        #[arg(long, default_value_t = 1e-8, requires = "scenes")]
        tol: f64,
        /// Also write each synthetic problem to this folder (NAME.mtx with NAME.q, as `case
        /// --dump-lcp` does), to solve again with `lcp solve` or `lcp bench --scenes`; a problem
        /// already there is not overwritten.
        #[arg(long, conflicts_with = "scenes")]
        write_problems: Option<PathBuf>,
    },
}

/// `tuftsweep study`'s commands.
#[derive(Subcommand, Debug)]
enum StudyCommand {
    /// W's response to each input at a low and a high value around the base (one at a time), or
    /// Morris's screening (--morris R), on the same tufts and layers at every value; each
    /// evaluation a sweep journalled under --out/evals, so the same command resumes.
    Sensitivity(crate::study::StudyArgs),
    /// The inputs that bring the simulated point means closest to measured W: Nelder–Mead within
    /// a budget of evaluations, each a sweep at the measured points on the same tufts and layers
    /// (journalled under --out/evals, so the same command resumes), and the fit's interval.
    Calibrate(crate::study::CalibrateArgs),
}

/// The `--method` values.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum MethodArg {
    /// The policy: PGS warm-up, FB Newton, proximal Newton, PGS + polish, Lemke + polish.
    Auto,
    /// Fischer–Burmeister Newton alone.
    FbNewton,
    /// Lemke alone.
    Lemke,
    /// Projected Gauss–Seidel alone.
    Pgs,
    /// Lemke on a sparse LU of the basis alone.
    SparseLemke,
}

impl From<MethodArg> for Method {
    fn from(m: MethodArg) -> Self {
        match m {
            MethodArg::Auto => Method::Auto,
            MethodArg::FbNewton => Method::FbNewton,
            MethodArg::Lemke => Method::Lemke,
            MethodArg::Pgs => Method::Pgs,
            MethodArg::SparseLemke => Method::SparseLemke,
        }
    }
}

/// The number of cores, the default of `--threads`.
fn default_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get()).min(input::THREADS.max as usize)
}

/// Runs the command.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Run { sweep, out, workers, tufts, layers, dry_run, measured, max_retries, lease_minutes, shard } => {
            let args = crate::run_cmd::RunArgs {
                sweep,
                out,
                workers,
                tufts,
                layers,
                dry_run,
                measured,
                max_retries,
                lease_minutes,
                shard,
            };
            crate::run_cmd::run(&crate::run_cmd::plan(&args)?)
        }
        Command::Slurm { sweep, out, tasks, cpus_per_task, time, partition, account, submit, tufts, layers } => {
            crate::slurm_cmd::run(&crate::slurm_cmd::SlurmArgs {
                sweep,
                out,
                tasks,
                cpus_per_task,
                time,
                partition,
                account,
                submit,
                tufts,
                layers,
            })
        }
        Command::Merge { dir, partial, measured } => crate::run_cmd::merge(&dir, partial, measured.as_deref()),
        Command::Status { dir } => crate::run_cmd::status(&dir),
        Command::Trends { tufts, layers, layer_step, threads, config, sets, json, cases } => {
            crate::trends_cmd::run(&crate::trends_cmd::Plan {
                config: config.as_deref(),
                sets: &sets,
                tufts,
                layers,
                layer_step,
                threads,
                json,
                cases: cases.as_deref(),
            })
        }
        Command::Study { command: StudyCommand::Sensitivity(args) } => crate::study::sensitivity(&args),
        Command::Study { command: StudyCommand::Calibrate(args) } => crate::study::calibrate(&args),
        Command::Compare { a, against, within } => {
            crate::compare_cmd::run(&crate::compare_cmd::Plan { a, b: against, within })
        }
        Command::Case {
            speed,
            gauge,
            tuft,
            layer,
            config,
            sets,
            json,
            snapshot,
            time_limit,
            dump_lcp,
            dump_min_n,
            dump_limit,
        } => {
            let dump = dump_lcp.map(|dir| crate::case_cmd::DumpArgs { dir, min_n: dump_min_n, limit: dump_limit });
            let args =
                crate::case_cmd::CaseArgs { config, sets, speed, gauge, tuft, layer, json, snapshot, time_limit, dump };
            let plan = crate::case_cmd::plan(args)?;
            crate::case_cmd::run(&plan)
        }
        Command::Bench { command: BenchCommand::WorkPrecision { cases, out, threads, config, rungs, seed } } => {
            crate::bench_cmd::run(&crate::bench_cmd::Plan { cases, out, threads, config, rungs, seed })
        }
        Command::Lcp { command } => match command {
            LcpCommand::Solve { problem, q, method, tol, json, time_limit } => {
                crate::lcp_cmd::solve(&problem, q.as_deref(), method.into(), tol, json, time_limit)
            }
            LcpCommand::Check { dir, tol, method } => crate::lcp_cmd::check(&dir, tol, method.into()),
            LcpCommand::Bench {
                count,
                min_n,
                max_n,
                seed,
                time_limit,
                lemke_max_n,
                csv,
                mu_max,
                profile,
                scenes,
                tol,
                write_problems,
            } => {
                if let Some(dir) = scenes {
                    let plan = crate::lcp_cmd::scenes::Plan { dir, tol, time_limit, csv, profile };
                    return crate::lcp_cmd::scenes::run(&plan);
                }
                let plan = crate::lcp_cmd::bench::Plan {
                    count,
                    min_n,
                    max_n,
                    seed,
                    time_limit,
                    lemke_max_n,
                    csv,
                    mu_max,
                    profile,
                    write_problems,
                };
                crate::lcp_cmd::bench::run(&plan)
            }
        },
    }
}
