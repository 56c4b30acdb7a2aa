//! Writing a case's LCPs to files (`tuftsweep case … --dump-lcp DIR`), so that real scene problems
//! can be solved again (`tuftsweep lcp solve`) and collected into a benchmark set
//! (`tuftsweep lcp bench --scenes DIR`).
//!
//! Each problem is a Matrix Market matrix (`NAME.mtx`, with its block partition and a metadata
//! comment) and its q (`NAME.q`); `index.jsonl` holds one line of metadata a problem. What is
//! written: every solve that fell back from PGS (the default), and with a size given, every solve
//! of at least that many unknowns. Writing changes no result: the LCP written is the one the
//! solver assembled, or, when PGS finished without one, assembled again from the same rows.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use serde::Serialize;

use crate::lcp::io::matrix_market;
use crate::lcp::{Lcp, SolveReport};

/// What a case writes, and what it has written; clones share one record, so the caller keeps a
/// clone to read it after the case.
#[derive(Clone, Debug)]
pub struct LcpDump {
    dir: PathBuf,
    case: String,
    /// Every solve of at least this many unknowns, not only the fall-backs.
    min_n: Option<usize>,
    /// Problems at most.
    limit: usize,
    state: Arc<Mutex<DumpState>>,
}

/// What a dump has done so far.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DumpState {
    /// Problems written.
    pub written: usize,
    /// Problems that qualified but were not written (past the limit, or after an error).
    pub skipped: usize,
    /// The first write error; nothing more is written after it.
    pub error: Option<String>,
}

/// The metadata line of one problem.
#[derive(Clone, Debug, Serialize)]
pub struct DumpMeta<'a> {
    /// The problem's file stem.
    pub name: &'a str,
    /// The case, `speed/gauge/tuft/layer`.
    pub case: &'a str,
    /// The step of the case (1-based, retried steps counted).
    pub step: u32,
    /// The contact-set round of the step (0-based).
    pub round: usize,
    /// The island's place among the round's islands.
    pub island: usize,
    /// Unknowns.
    pub n: usize,
    /// Contacts.
    pub contacts: usize,
    /// Fibres with a contact in the island.
    pub fibres: usize,
    /// Fibre–fibre friction coefficient.
    pub mu: f64,
    /// The step's length, ms.
    pub h: f64,
    /// The solver's tolerance.
    pub tol: f64,
    /// How the case's solver did: status, final method, error reached, seconds.
    pub status: &'a str,
    /// The method whose answer the case took.
    pub method: &'a str,
    /// The error reached.
    pub error: f64,
    /// Seconds the solve took.
    pub seconds: f64,
    /// The methods the solve ran, in order.
    pub stages: Vec<&'a str>,
}

/// A serde name as a plain string (`"lemke-polished"`).
fn name_of<T: Serialize>(v: &T) -> String {
    serde_json::to_value(v).ok().and_then(|v| v.as_str().map(str::to_owned)).unwrap_or_default()
}

impl LcpDump {
    /// A dump into `dir` (created if missing) for `case`; `min_n`: also every solve of that many
    /// unknowns or more; at most `limit` problems.
    pub fn new(dir: &Path, case: &str, min_n: Option<usize>, limit: usize) -> std::io::Result<Self> {
        std::fs::create_dir_all(dir)?;
        Ok(Self {
            dir: dir.to_path_buf(),
            case: case.to_owned(),
            min_n,
            limit,
            state: Arc::new(Mutex::new(DumpState::default())),
        })
    }

    /// The file-name prefix of `case`'s problems (`700-8-0-50-s`, then the step …).
    fn prefix(case: &str) -> String {
        format!("{}-s", case.replace('/', "-"))
    }

    /// Whether `dir` already holds problems of `case` (a new dump there would overwrite them).
    pub fn holds(dir: &Path, case: &str) -> bool {
        let prefix = Self::prefix(case);
        std::fs::read_dir(dir)
            .is_ok_and(|entries| entries.flatten().any(|e| e.file_name().to_string_lossy().starts_with(&prefix)))
    }

    /// The folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// What the dump has done so far.
    pub fn state(&self) -> DumpState {
        self.state.lock().map(|s| s.clone()).unwrap_or_default()
    }

    /// Whether a solve of `n` unknowns that did (`fell_back`) or did not leave PGS is written.
    pub fn wants(&self, n: usize, fell_back: bool) -> bool {
        fell_back || self.min_n.is_some_and(|m| n >= m)
    }

    /// Writes one problem with its report; `at` is (step, round, island, contacts, fibres), `mu`
    /// and `h` the scene's.
    pub fn write(&self, lcp: &Lcp, r: &SolveReport, at: (u32, usize, usize, usize, usize), mu: f64, h: f64) {
        let Ok(mut state) = self.state.lock() else { return };
        if state.error.is_some() || state.written >= self.limit {
            state.skipped += 1;
            return;
        }
        let (step, round, island, contacts, fibres) = at;
        let stem = format!("{}{step:06}-r{round}-i{island}", Self::prefix(&self.case));
        let (status, method) = (name_of(&r.status), name_of(&r.method));
        let stage_names: Vec<String> = r.stages.iter().map(|s| name_of(&s.method)).collect();
        let meta = DumpMeta {
            name: &stem,
            case: &self.case,
            step,
            round,
            island,
            n: r.n,
            contacts,
            fibres,
            mu,
            h,
            tol: r.tol,
            status: &status,
            method: &method,
            error: r.error,
            seconds: r.seconds,
            stages: stage_names.iter().map(String::as_str).collect(),
        };
        let line = serde_json::to_string(&meta).unwrap_or_default();
        let (m, q) = (self.dir.join(format!("{stem}.mtx")), self.dir.join(format!("{stem}.q")));
        let written = matrix_market::write(lcp, &m, &q, &[format!("tuftsweep {line}")]).and_then(|()| {
            let mut index = std::fs::OpenOptions::new().create(true).append(true).open(self.dir.join("index.jsonl"))?;
            writeln!(index, "{line}")
        });
        match written {
            Ok(()) => state.written += 1,
            Err(e) => state.error = Some(format!("{}: {e}", m.display())),
        }
    }
}
