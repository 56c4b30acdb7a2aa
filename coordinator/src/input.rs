//! What the user gives the program, checked: the bad-input marker (exit code 2), the ranges of the
//! command line's numbers (parsed by clap with these, so a bad value is refused before anything
//! runs), the configuration file and the tufts it makes, and the output paths, made or checked
//! before anything is written.

use std::path::Path;

use shared::budget::Budget;
use shared::config::overrides::{self, Override};
use shared::config::{CaseConfig, Range};
use shared::tuft::{self, Tuft};

/// Marks an error as the user's input being wrong (exit code 2).
#[derive(Debug, thiserror::Error)]
#[error("bad input")]
pub struct BadInput;

/// A bad-input error with `message` (exit code 2).
pub fn bad(message: String) -> anyhow::Error {
    anyhow::Error::new(BadInput).context(message)
}

/// `tuftsweep run --workers` (and `trends`/`bench --threads`): at most 256 processes or threads
/// (tested: a run's services for 256 workers; more gives no speed on a node that has fewer cores).
pub const WORKERS: Range = Range::int("--workers", 1, 256, "", "the number of cores");
/// `--threads` of `trends` and `bench work-precision`.
pub const THREADS: Range = Range::int("--threads", 1, 256, "", "the number of cores");
/// `tuftsweep run --lease-minutes`: each case's time limit.
pub const LEASE_MINUTES: Range = Range::positive("--lease-minutes", 10_080.0, "min", "30; a week at most");
/// `tuftsweep run --max-retries`.
pub const MAX_RETRIES: Range = Range::int("--max-retries", 0, 100, "", "2");
/// `tuftsweep case --time-limit` and `lcp solve --time-limit`.
pub const TIME_LIMIT_S: Range = Range::positive("--time-limit", 86_400.0, "s", "none; a day at most");
/// `tuftsweep trends --layer-step`.
pub const LAYER_STEP: Range = Range::int("--layer-step", 1, 1000, "", "1");
/// `tuftsweep bench work-precision --cases`.
pub const BENCH_CASES: Range = Range::int("--cases", 1, 100_000, "", "9");
/// `--tol` of `lcp solve` and `lcp check`.
pub const LCP_TOL: Range = Range::real("--tol", 1e-15, 1.0, "", "1e-5 (solve), 1e-8 (check)");
/// `tuftsweep lcp bench --count`.
pub const LCP_COUNT: Range = Range::int("--count", 1, 100_000, "", "200");
/// `tuftsweep lcp bench --min-n` and `--max-n`.
pub const LCP_SIZE: Range = Range::int("--min-n, --max-n", 1, 100_000, "unknowns", "30, 3000");
/// `tuftsweep lcp bench --time-limit`.
pub const LCP_TIME_LIMIT_S: Range = Range::positive("--time-limit (lcp bench)", 3600.0, "s", "10");
/// `tuftsweep slurm --tasks`.
pub const TASKS: Range = Range::int("--tasks", 1, 10_000, "", "none: one array task per shard");
/// `tuftsweep lcp bench --lemke-max-n`.
pub const LEMKE_MAX_N: Range = Range::int("--lemke-max-n", 0, 100_000, "unknowns", "1500");

/// Every flag's range (the README's table).
#[cfg(test)]
pub fn flag_ranges() -> [Range; 13] {
    [
        WORKERS,
        TASKS,
        THREADS,
        LEASE_MINUTES,
        MAX_RETRIES,
        TIME_LIMIT_S,
        LAYER_STEP,
        BENCH_CASES,
        LCP_TOL,
        LCP_COUNT,
        LCP_SIZE,
        LCP_TIME_LIMIT_S,
        LEMKE_MAX_N,
    ]
}

/// A real number of `range` (clap prints the message and exits with 2).
fn real(s: &str, range: &Range) -> Result<f64, String> {
    let v: f64 = s.trim().parse().map_err(|_| format!("expected {}, found {s}", range.expected()))?;
    range.contains(v).then_some(v).ok_or_else(|| format!("expected {}, found {s}", range.expected()))
}

/// An integer of `range`, written as one (no sign, exponent or fraction).
fn integer<T: TryFrom<u64>>(s: &str, range: &Range) -> Result<T, String> {
    let err = || format!("expected {}, found {s}", range.expected());
    let n: u64 = s.trim().parse().map_err(|_| err())?;
    if !range.contains(n as f64) {
        return Err(err());
    }
    T::try_from(n).map_err(|_| err())
}

/// `--workers`.
pub fn workers(s: &str) -> Result<usize, String> {
    integer(s, &WORKERS)
}
/// `--threads`.
pub fn threads(s: &str) -> Result<usize, String> {
    integer(s, &THREADS)
}
/// `--lease-minutes`.
pub fn lease_minutes(s: &str) -> Result<f64, String> {
    real(s, &LEASE_MINUTES)
}
/// `--max-retries`.
pub fn max_retries(s: &str) -> Result<u32, String> {
    integer(s, &MAX_RETRIES)
}
/// `--time-limit` of `case` and `lcp solve`, seconds.
pub fn time_limit_s(s: &str) -> Result<f64, String> {
    real(s, &TIME_LIMIT_S)
}
/// `--layer-step`.
pub fn layer_step(s: &str) -> Result<u32, String> {
    integer(s, &LAYER_STEP)
}
/// `bench work-precision --cases`.
pub fn bench_cases(s: &str) -> Result<usize, String> {
    integer(s, &BENCH_CASES)
}
/// `--tol`.
pub fn lcp_tol(s: &str) -> Result<f64, String> {
    real(s, &LCP_TOL)
}
/// `lcp bench --count`.
pub fn lcp_count(s: &str) -> Result<usize, String> {
    integer(s, &LCP_COUNT)
}
/// `lcp bench --min-n`, `--max-n`.
pub fn lcp_size(s: &str) -> Result<usize, String> {
    integer(s, &LCP_SIZE)
}
/// `lcp bench --time-limit`.
pub fn lcp_time_limit_s(s: &str) -> Result<f64, String> {
    real(s, &LCP_TIME_LIMIT_S)
}
/// `lcp bench --lemke-max-n`.
pub fn lemke_max_n(s: &str) -> Result<usize, String> {
    integer(s, &LEMKE_MAX_N)
}
/// `slurm --tasks`.
pub fn tasks(s: &str) -> Result<u32, String> {
    integer(s, &TASKS)
}

/// `slurm --time`: a time limit in one of sbatch's forms (minutes, MM:SS, HH:MM:SS, D-HH,
/// D-HH:MM, D-HH:MM:SS), digits only, so that it goes into the script as it is.
pub fn slurm_time(s: &str) -> Result<String, String> {
    let err = || format!("expected a time limit as sbatch takes it (e.g. 90, 04:00:00 or 1-12:00:00), found {s:?}");
    let (days, rest) = match s.split_once('-') {
        Some((d, r)) => (Some(d), r),
        None => (None, s),
    };
    let parts: Vec<&str> = rest.split(':').collect();
    let digits = |t: &str| !t.is_empty() && t.len() <= 6 && t.bytes().all(|b| b.is_ascii_digit());
    let ok = days.is_none_or(digits) && parts.len() <= 3 && parts.iter().all(|p| digits(p));
    ok.then(|| s.to_owned()).ok_or_else(err)
}

/// `slurm --partition` and `--account`: a Slurm name (letters, digits, `_`, `-`, `.`), so that it
/// goes into the script as it is.
pub fn slurm_name(s: &str) -> Result<String, String> {
    let ok = !s.is_empty() && s.len() <= 64 && s.bytes().all(|b| b.is_ascii_alphanumeric() || b"_-.".contains(&b));
    ok.then(|| s.to_owned()).ok_or_else(|| format!("expected a name of letters, digits, '_', '-' or '.', found {s:?}"))
}

/// The name of a configuration for messages: its file, or "the default configuration".
pub fn config_name(config: Option<&Path>) -> String {
    config.map_or_else(|| "the default configuration".to_owned(), |p| p.display().to_string())
}

/// The configuration in `config`, or the default one; a file that cannot be used is bad input.
pub fn load_config(config: Option<&Path>) -> anyhow::Result<CaseConfig> {
    load_config_with(config, &[])
}

/// [`load_config`] with `--set KEY=VALUE` overrides applied (`shared::config::overrides`).
pub fn load_config_with(config: Option<&Path>, sets: &[Override]) -> anyhow::Result<CaseConfig> {
    overrides::load(config, sets).map_err(|e| bad(e.to_string()))
}

/// Generates tuft τ of a configuration (`source` names it); a tuft the configuration cannot make
/// (its fibres do not fit their box, compaction cannot join them) is bad input.
pub fn make_tuft(cfg: &CaseConfig, index: u32, source: &str) -> anyhow::Result<Tuft> {
    make_tuft_within(cfg, index, source, Budget::UNLIMITED)
}

/// [`make_tuft`] within a time budget (running out of it is not bad input).
pub fn make_tuft_within(cfg: &CaseConfig, index: u32, source: &str, budget: Budget) -> anyhow::Result<Tuft> {
    tuft::for_case_within(cfg, index, budget).map_err(|e| {
        if e.reason.is_input_fault() {
            bad(format!("{source}: {e}"))
        } else {
            anyhow::Error::new(e)
        }
    })
}

/// Makes `dir` (and its parents) to write results in: any reason it cannot be (a file there or
/// above it, no permission, a name too long) is bad input, found before anything is written.
pub fn output_folder(dir: &Path, flag: &str) -> anyhow::Result<()> {
    let fail = |why: String| bad(format!("{flag} {}: cannot be the output folder: {why}", dir.display()));
    if dir.as_os_str().is_empty() {
        return Err(fail("an empty path".to_owned()));
    }
    if dir.exists() && !dir.is_dir() {
        return Err(fail("it is a file, not a folder".to_owned()));
    }
    std::fs::create_dir_all(dir).map_err(|e| fail(e.to_string()))?;
    // Writable? A file that is made and removed at once says so where permissions alone do not
    // (a read-only file system, an ACL).
    let probe = dir.join(".tuftsweep-write-test");
    std::fs::write(&probe, b"").map_err(|e| fail(format!("cannot write in it: {e}")))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// Checks that a file can be written at `path` before the work that makes it starts: its folder
/// exists and `path` is not a folder; any other failure shows when it is written.
pub fn output_file(path: &Path, flag: &str) -> anyhow::Result<()> {
    let fail = |why: &str| bad(format!("{flag} {}: cannot write the file there: {why}", path.display()));
    if path.as_os_str().is_empty() {
        return Err(fail("an empty path"));
    }
    if path.is_dir() {
        return Err(fail("it is a folder"));
    }
    let parent = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if !parent.is_dir() {
        return Err(fail("its folder does not exist"));
    }
    if path.file_name().is_some_and(|n| n.len() > 255) {
        return Err(fail("its name is longer than 255 bytes"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_are_parsed_within_their_ranges_and_refused_outside_them() {
        assert_eq!(workers("4"), Ok(4));
        assert_eq!(workers("100000"), Err("expected an integer in 1 ..= 256, found 100000".to_owned()));
        assert_eq!(workers("0"), Err("expected an integer in 1 ..= 256, found 0".to_owned()));
        assert_eq!(workers("1e3"), Err("expected an integer in 1 ..= 256, found 1e3".to_owned()));
        assert!(workers("-1").is_err() && workers("").is_err() && workers("2.5").is_err());
        assert_eq!(lease_minutes("0.5"), Ok(0.5));
        for s in ["1e18", "1e300", "0", "-1", "nan", "inf", "x"] {
            let e = lease_minutes(s).unwrap_err();
            assert!(e.starts_with("expected a number in (0, 10080] min, found"), "{s}: {e}");
        }
        assert_eq!(max_retries("0"), Ok(0));
        assert!(max_retries("4294967296").is_err());
        assert_eq!(lcp_tol("1e-8"), Ok(1e-8));
        for t in ["90", "04:00:00", "1-12:00:00", "2-6", "30:00"] {
            assert_eq!(slurm_time(t).as_deref(), Ok(t));
        }
        for t in ["", "4h", "1:2:3:4", "x-1", "04:00:00; rm -rf /", "-1"] {
            assert!(slurm_time(t).is_err(), "{t}");
        }
        assert!(slurm_name("gpu_a100-2.x").is_ok() && slurm_name("a b").is_err() && slurm_name("").is_err());
        assert!(lcp_tol("0").is_err() && lcp_tol("2").is_err());
    }

    /// Every flag's range is one row of the README's table.
    #[test]
    fn every_flag_range_is_in_the_readme() {
        let readme = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../README.md")).unwrap();
        let rows: Vec<String> = flag_ranges().iter().map(Range::doc_row).collect();
        let missing: Vec<&String> = rows.iter().filter(|r| !readme.contains(r.as_str())).collect();
        assert!(missing.is_empty(), "README.md lacks these rows (the table should read):\n{}", rows.join("\n"));
    }

    #[test]
    fn a_bad_output_folder_is_bad_input_and_a_good_one_is_made() {
        let tmp = tempfile::tempdir().unwrap();
        let file = tmp.path().join("file");
        std::fs::write(&file, "x").unwrap();
        let long = tmp.path().join("a".repeat(300));
        for (dir, why) in [
            (file.clone(), "it is a file"),
            (file.join("sub"), "Not a directory"),
            (long.clone(), "File name too long"),
            (Path::new("/proc/tuftsweep-out").to_path_buf(), "No such file"),
        ] {
            let e = output_folder(&dir, "--out").unwrap_err();
            assert!(e.chain().any(|c| c.is::<BadInput>()), "{dir:?}");
            let msg = format!("{e:#}");
            assert!(msg.contains("--out") && msg.contains(why), "{msg}");
        }
        let good = tmp.path().join("a/b");
        output_folder(&good, "--out").unwrap();
        assert!(good.is_dir() && std::fs::read_dir(&good).unwrap().next().is_none(), "made, and left empty");
        assert!(output_file(&good, "--csv").is_err() && output_file(&file.join("x.csv"), "--csv").is_err());
        assert!(output_file(&long, "--csv").is_err());
        assert!(
            output_file(&tmp.path().join("x.csv"), "--csv").is_ok() && output_file(Path::new("x.csv"), "--csv").is_ok()
        );
    }
}
