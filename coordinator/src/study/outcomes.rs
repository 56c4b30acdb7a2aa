//! `DIR/outcomes.csv`: every journalled case of every evaluation of a study, one row each, with
//! what the study's tables are computed from (W, whether it was carded, its time) and the key
//! that says which configuration, tuft and layer it is. A modeller's table of the model's
//! outputs; and what moves a study to another machine without its run folders.
//!
//! The study writes it at its start, every [`REWRITE_EVERY`] while an evaluation runs and each
//! time one stops (done, failed or interrupted), from the journals, so a stopped study's folder
//! holds it, and a lost machine's copy is at most that old. `--outcomes FILE`
//! starts the evaluations from another copy's file ([`Seed`]): each row whose case an
//! evaluation's journal lacks is journalled as it is, its key checked against the plan's (the
//! same model version, configuration, tuft and layer), and only the rest run. A seeded case keeps
//! only this file's columns: its solver statistics and invariants are zero in the evaluation's
//! own report, and its attempts 0 (it ran elsewhere).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::time::Duration;

use anyhow::Context;
use shared::sim::{CaseSummary, Reason};
use shared::sweep::{CaseKey, CaseRecord, RunDir, SweepPlan, SweepSpec};

use super::evals::EVALS_DIR;
use crate::input::bad;

/// The file's name in a study's folder.
pub const OUTCOMES_CSV: &str = "outcomes.csv";

/// Its columns.
const HEADER: [&str; 12] = [
    "evaluation",
    "speed_rpm",
    "gauge_thou",
    "tuft",
    "layer",
    "key",
    "status",
    "reason",
    "w_percent",
    "carded",
    "seconds",
    "failure",
];

/// A file read for `--outcomes` is at most this big (a 22 500-case study's is about 2 MB).
const MAX_FILE_BYTES: u64 = 256 << 20;

/// A finite float in shortest round-trip form; empty otherwise.
fn num(x: f64) -> String {
    if x.is_finite() {
        x.to_string()
    } else {
        String::new()
    }
}

/// Its 12 fields of case `r` of evaluation `name` at `speed_rpm`/`gauge_thou`.
fn fields(
    name: &str,
    speed_rpm: f64,
    gauge_thou: f64,
    tuft: u32,
    layer: u32,
    key: CaseKey,
    s: &CaseSummary,
) -> [String; 12] {
    [
        name.to_owned(),
        num(speed_rpm),
        num(gauge_thou),
        tuft.to_string(),
        layer.to_string(),
        key.to_string(),
        s.status().name().to_owned(),
        s.reason().map_or("", Reason::name).to_owned(),
        if s.is_done() { num(s.w_percent) } else { String::new() },
        s.carded.to_string(),
        num(s.seconds),
        s.failure().unwrap_or_default().to_owned(),
    ]
}

/// Writes `DIR/outcomes.csv` from the journals of every evaluation under `DIR/evals/` (by name,
/// then point, tuft and layer), and the rows of `seed` (`--outcomes`) no journal holds yet, as the
/// file gave them: a seeded study's file holds every case it was given from its start, not only
/// those of the evaluations it has started, so a copy taken from it never loses any. A folder with
/// no evaluation and no seed writes only the header.
pub fn write(dir: &Path, seed: Option<&Seed>) -> anyhow::Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(HEADER)?;
    let evals = dir.join(EVALS_DIR);
    let mut names: BTreeSet<String> = match std::fs::read_dir(&evals) {
        Ok(entries) => entries
            .filter_map(|e| e.ok())
            .filter_map(|e| e.file_name().to_str().and_then(|n| n.strip_suffix(".toml")).map(str::to_owned))
            .collect(),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => BTreeSet::new(),
        Err(e) => return Err(e).with_context(|| format!("reading {}", evals.display())),
    };
    names.extend(seed.iter().flat_map(|s| s.rows.keys().cloned()));
    for name in names {
        let mut journalled = BTreeSet::new();
        let run = evals.join(&name);
        if let Ok(dir) = RunDir::open(&run) {
            let (spec, _) = SweepSpec::load(&evals.join(format!("{name}.toml"))).map_err(|e| bad(e.to_string()))?;
            let plan = spec.plan(None, None).map_err(|e| bad(format!("evaluation {name}: {e}")))?;
            let mut records: Vec<CaseRecord> = dir.finished()?.into_values().collect();
            records.sort_by_key(|r| (r.point, r.tuft, r.layer));
            for r in records {
                let Some(p) = plan.points.get(r.point as usize) else {
                    anyhow::bail!("{}: a case at point {} that its sweep does not have", run.display(), r.point);
                };
                journalled.insert(r.key());
                w.write_record(fields(&name, p.at.speed_rpm, p.at.gauge_thou, r.tuft, r.layer, r.key(), &r.summary))?;
            }
        }
        for r in seed.and_then(|s| s.rows.get(&name)).into_iter().flatten() {
            if !journalled.contains(&r.key) {
                w.write_record(fields(&name, r.speed_rpm, r.gauge_thou, r.tuft, r.layer, r.key, &r.summary))?;
            }
        }
    }
    let bytes = w.into_inner().map_err(|e| anyhow::anyhow!("{OUTCOMES_CSV}: {}", e.error()))?;
    let path = dir.join(OUTCOMES_CSV);
    shared::files::write_atomic(&path, &bytes).with_context(|| format!("writing {}", path.display()))
}

/// How often a running evaluation rewrites `DIR/outcomes.csv`: a machine lost in the middle of an
/// evaluation (a round-1 evaluation runs for an hour or more) leaves a copy at most this old.
pub const REWRITE_EVERY: Duration = Duration::from_secs(300);

/// Runs `f` (an evaluation's run), rewriting `DIR/outcomes.csv` every `every` while it runs. A
/// rewrite that fails is logged, not fatal: the journals hold every case, and the rewrite at the
/// evaluation's end says what is wrong.
pub fn kept_current<T>(dir: &Path, seed: Option<&Seed>, every: Duration, f: impl FnOnce() -> T) -> T {
    let (done, wait) = mpsc::channel::<()>();
    std::thread::scope(|s| {
        s.spawn(move || {
            while wait.recv_timeout(every) == Err(RecvTimeoutError::Timeout) {
                if let Err(e) = write(dir, seed) {
                    tracing::warn!(error = %format!("{e:#}"), "outcomes.csv not rewritten");
                }
            }
        });
        let out = f();
        drop(done);
        out
    })
}

/// One row of a file read for `--outcomes`.
#[derive(Clone, Debug)]
struct Row {
    line: usize,
    speed_rpm: f64,
    gauge_thou: f64,
    tuft: u32,
    layer: u32,
    key: CaseKey,
    summary: CaseSummary,
}

/// The cases of another copy of a study (`--outcomes FILE`), by evaluation.
#[derive(Debug)]
pub struct Seed {
    file: PathBuf,
    rows: BTreeMap<String, Vec<Row>>,
}

impl Seed {
    /// Reads and checks `file`: its header, every field, no case twice.
    pub fn read(file: &Path) -> anyhow::Result<Self> {
        let text = shared::files::read_text(file, MAX_FILE_BYTES)
            .map_err(|e| bad(format!("--outcomes {}: cannot read it: {e}", file.display())))?;
        let mut reader = csv::ReaderBuilder::new().has_headers(false).flexible(true).from_reader(text.as_bytes());
        let mut records = reader.records();
        let at = |line: usize, msg: String| bad(format!("--outcomes {}: line {line}: {msg}", file.display()));
        match records.next() {
            Some(Ok(h)) if h.iter().eq(HEADER) => {}
            _ => return Err(at(1, format!("expected the header {}", HEADER.join(",")))),
        }
        let mut rows: BTreeMap<String, Vec<Row>> = BTreeMap::new();
        let mut seen = BTreeSet::new();
        for (i, rec) in records.enumerate() {
            let line = i + 2;
            let rec = rec.map_err(|e| at(line, e.to_string()))?;
            if rec.len() != HEADER.len() {
                return Err(at(line, format!("{} fields, expected {}", rec.len(), HEADER.len())));
            }
            let field = |k: usize| &rec[k];
            let parse = |k: usize, expected: &str| -> anyhow::Result<f64> {
                field(k)
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| at(line, format!("{} {:?}: expected {expected}", HEADER[k], field(k))))
            };
            let int = |k: usize, min: u32| -> anyhow::Result<u32> {
                field(k)
                    .parse::<u32>()
                    .ok()
                    .filter(|&v| v >= min)
                    .ok_or_else(|| at(line, format!("{} {:?}: expected an integer ≥ {min}", HEADER[k], field(k))))
            };
            let name = field(0).to_owned();
            if name.is_empty() {
                return Err(at(line, "evaluation: expected its name".to_owned()));
            }
            let (speed_rpm, gauge_thou) = (parse(1, "a speed, rpm")?, parse(2, "a gauge, thou")?);
            let (tuft, layer) = (int(3, 0)?, int(4, 1)?);
            let key = u64::from_str_radix(field(5), 16)
                .ok()
                .filter(|_| field(5).len() == 16)
                .map(CaseKey)
                .ok_or_else(|| at(line, format!("key {:?}: expected 16 hexadecimal digits", field(5))))?;
            let carded = match field(9) {
                "true" => true,
                "false" => false,
                other => return Err(at(line, format!("carded {other:?}: expected true or false"))),
            };
            let seconds = parse(10, "seconds ≥ 0").and_then(|s| {
                if s >= 0.0 {
                    Ok(s)
                } else {
                    Err(at(line, format!("seconds {s}: expected seconds ≥ 0")))
                }
            })?;
            let summary = match field(6) {
                "done" => {
                    let reason = Reason::from_name(field(7)).ok_or_else(|| {
                        at(line, format!("reason {:?}: expected one of {}", field(7), Reason::NAMES.join(", ")))
                    })?;
                    let w = parse(8, "W in 0 ..= 100 %")?;
                    if !(0.0..=100.0).contains(&w) {
                        return Err(at(line, format!("w_percent {w}: expected W in 0 ..= 100 %")));
                    }
                    CaseSummary::kept(key.0, reason, w, carded, seconds)
                }
                "failed" => CaseSummary::failed(key.0, field(11)),
                other => return Err(at(line, format!("status {other:?}: expected done or failed"))),
            };
            if !seen.insert((name.clone(), key)) {
                return Err(at(line, format!("evaluation {name}'s case {key} is given twice")));
            }
            rows.entry(name).or_default().push(Row { line, speed_rpm, gauge_thou, tuft, layer, key, summary });
        }
        Ok(Self { file: file.to_path_buf(), rows })
    }

    /// `N cases of FILE`.
    pub fn describe(&self) -> String {
        format!("{} cases of {}", self.rows.values().map(Vec::len).sum::<usize>(), self.file.display())
    }

    /// Checks every row against a study's evaluations (name, sweep), before anything runs: each
    /// names one of them and is a case of its sweep (any of its tufts), with that case's key.
    pub fn check<'a>(&self, evaluations: impl IntoIterator<Item = (&'a str, &'a SweepSpec)>) -> anyhow::Result<()> {
        let evaluations: BTreeMap<&str, &SweepSpec> = evaluations.into_iter().collect();
        for (name, rows) in &self.rows {
            let Some(spec) = evaluations.get(name.as_str()) else {
                return Err(bad(format!(
                    "--outcomes {}: line {}: evaluation {name:?} is not one of this study's ({})",
                    self.file.display(),
                    rows[0].line,
                    evaluations.keys().copied().collect::<Vec<_>>().join(", ")
                )));
            };
            let plan = spec.plan(None, None).map_err(|e| bad(format!("evaluation {name}: {e}")))?;
            self.records(name, &plan, true)?;
        }
        Ok(())
    }

    /// The journal records of evaluation `name`'s rows that are cases of `plan` (a row of a tuft
    /// the plan does not hold yet waits for a larger one). With `all`, a row the plan does not hold
    /// is an error.
    pub fn records(&self, name: &str, plan: &SweepPlan, all: bool) -> anyhow::Result<Vec<CaseRecord>> {
        let Some(rows) = self.rows.get(name) else { return Ok(Vec::new()) };
        let points: Vec<_> = plan.points.iter().map(|p| p.at).collect();
        let by_case: BTreeMap<(usize, u32, u32), _> =
            plan.cases.iter().map(|c| ((c.point as usize, c.tuft, c.layer), c)).collect();
        let mut out = Vec::new();
        for r in rows {
            let at = |msg: String| bad(format!("--outcomes {}: line {}: {msg}", self.file.display(), r.line));
            let point = points.iter().position(|p| p.speed_rpm == r.speed_rpm && p.gauge_thou == r.gauge_thou);
            let Some(point) = point else {
                return Err(at(format!(
                    "evaluation {name} has no point {}/{} (it has {})",
                    r.speed_rpm,
                    r.gauge_thou,
                    points.iter().map(|p| format!("{}/{}", p.speed_rpm, p.gauge_thou)).collect::<Vec<_>>().join(", ")
                )));
            };
            let Some(case) = by_case.get(&(point, r.tuft, r.layer)) else {
                if all {
                    return Err(at(format!("evaluation {name} has no tuft {} layer {}", r.tuft, r.layer)));
                }
                continue;
            };
            if case.key != r.key {
                return Err(at(format!(
                    "key {}: evaluation {name}'s case at {}/{} tuft {} layer {} has the key {} — the file is of \
                     another study, configuration or model version",
                    r.key, r.speed_rpm, r.gauge_thou, r.tuft, r.layer, case.key
                )));
            }
            out.push(CaseRecord::new(case, r.summary, 0, 0));
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Instant;

    const ROW: &str = "base,900,8,0,3,00000000000000ab,done,all_columns,41.5,true,2.25,";

    fn read(text: &str) -> anyhow::Result<Seed> {
        let file = std::env::temp_dir().join(format!(
            "tuftsweep-outcomes-{}-{:x}.csv",
            std::process::id(),
            shared::sweep::fnv1a64(text.as_bytes())
        ));
        std::fs::write(&file, text).unwrap();
        let seed = Seed::read(&file);
        std::fs::remove_file(&file).unwrap();
        seed
    }

    fn with(row: &str) -> String {
        format!("{}\n{row}\n", HEADER.join(","))
    }

    #[test]
    fn a_row_keeps_what_the_tables_read_and_a_failed_one_its_reason() {
        let seed =
            read(&with(&format!("{ROW}\nmu-low,900,8,1,2,00000000000000cd,failed,,,false,0,lease expired"))).unwrap();
        let base = &seed.rows["base"][0];
        assert_eq!(
            (base.line, base.speed_rpm, base.gauge_thou, base.tuft, base.layer, base.key),
            (2, 900.0, 8.0, 0, 3, CaseKey(0xab))
        );
        assert_eq!(base.summary, CaseSummary::kept(0xab, Reason::AllColumns, 41.5, true, 2.25));
        assert_eq!(seed.rows["mu-low"][0].summary.failure(), Some("lease expired"));
    }

    #[test]
    fn every_damaged_field_is_named_with_its_line() {
        let cases = [
            (ROW.replacen("base", "", 1), "line 2: evaluation: expected its name"),
            (ROW.replacen("900", "fast", 1), "line 2: speed_rpm \"fast\": expected a speed"),
            (ROW.replacen(",3,", ",0,", 1), "line 2: layer \"0\": expected an integer ≥ 1"),
            (ROW.replacen("00000000000000ab", "ab", 1), "line 2: key \"ab\": expected 16 hexadecimal digits"),
            (ROW.replacen("all_columns", "every_column", 1), "line 2: reason \"every_column\": expected one of"),
            (ROW.replacen("41.5", "101", 1), "line 2: w_percent 101: expected W in 0 ..= 100 %"),
            (ROW.replacen("true", "yes", 1), "line 2: carded \"yes\": expected true or false"),
            (ROW.replacen("2.25", "-1", 1), "line 2: seconds -1: expected seconds ≥ 0"),
            (ROW.replacen(",done,", ",ok,", 1), "line 2: status \"ok\": expected done or failed"),
            (format!("{ROW},extra"), "line 2: 13 fields, expected 12"),
            (format!("{ROW}\n{ROW}"), "line 3: evaluation base's case 00000000000000ab is given twice"),
        ];
        for (row, says) in cases {
            let err = format!("{:#}", read(&with(&row)).unwrap_err());
            assert!(err.contains(says) && err.contains("--outcomes "), "{row}: {err}");
        }
        let err = format!("{:#}", read(&format!("{ROW}\n")).unwrap_err());
        assert!(err.contains("line 1: expected the header evaluation,speed_rpm"), "{err}");
    }

    #[test]
    fn a_seeded_folder_writes_the_rows_no_journal_holds_as_it_was_given_them() {
        let text = with(&format!("{ROW}\nmu-low,900,8,1,2,00000000000000cd,failed,,,false,0,lease expired"));
        let dir = std::env::temp_dir().join(format!("tuftsweep-seeded-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        write(&dir, Some(&read(&text).unwrap())).unwrap();
        assert_eq!(std::fs::read_to_string(dir.join(OUTCOMES_CSV)).unwrap(), text);
        write(&dir, None).unwrap();
        assert_eq!(std::fs::read_to_string(dir.join(OUTCOMES_CSV)).unwrap(), format!("{}\n", HEADER.join(",")));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_running_evaluation_rewrites_the_file_and_its_end_stops_the_rewrites_at_once() {
        let dir = std::env::temp_dir().join(format!("tuftsweep-kept-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join(OUTCOMES_CSV);
        let _ = std::fs::remove_file(&file);
        let seen = kept_current(&dir, None, Duration::from_millis(20), || {
            let start = Instant::now();
            while !file.exists() && start.elapsed() < Duration::from_secs(10) {
                std::thread::sleep(Duration::from_millis(5));
            }
            file.exists()
        });
        assert!(seen, "no rewrite while the evaluation ran");
        std::fs::remove_file(&file).unwrap();
        let start = Instant::now();
        assert_eq!(kept_current(&dir, None, Duration::from_secs(3600), || 7), 7);
        assert!(start.elapsed() < Duration::from_secs(5), "the rewrites outlived the run: {:?}", start.elapsed());
        assert!(!file.exists(), "a rewrite before the first period");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
