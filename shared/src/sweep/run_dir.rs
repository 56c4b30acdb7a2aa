//! The run folder: the resolved sweep, the manifest (configuration hash, versions), the journal.
//!
//! `DIR/sweep.toml` — the resolved sweep, every field written (re-readable as a sweep file), with
//! the sweep as given in a comment; `DIR/manifest.json` — [`Manifest`]; `DIR/journal.bin` — one
//! [`CaseRecord`] per finished case. Both text files are written atomically (a temporary file
//! in DIR, synced, renamed, the folder synced), the manifest last: a folder with a manifest is
//! prepared. A folder of another sweep is refused and nothing in it is changed.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use serde::{Deserialize, Serialize};

use super::key::CaseKey;
use super::plan::SweepPlan;
use super::record::CaseRecord;
use super::shard::Shard;
use super::SweepError;
use crate::journal::{Journal, Replay};
use crate::sim::MODEL_VERSION;

/// The resolved sweep's file name in a run folder.
pub const SPEC_FILE: &str = "sweep.toml";
/// The manifest's file name.
pub const MANIFEST_FILE: &str = "manifest.json";
/// The journal's file name.
pub const JOURNAL_FILE: &str = "journal.bin";

/// The format version of the manifest and of the journal's records ([`CaseRecord`]): 2 since the
/// records carry the grip and card errors and the invariants a case broke; 3 since a record is a
/// `sim::CaseSummary` with its point, tuft, layer, attempts and worker. The journal is bincode,
/// which cannot skip or default a field, so a folder of another format is refused before its
/// journal is read.
const MANIFEST_FORMAT: u32 = 3;

/// What a run folder holds, as `DIR/manifest.json`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// The format version of the manifest and the journal's records (2).
    pub format: u32,
    /// [`SweepPlan::config_hash`], 16 hex digits.
    pub config_hash: String,
    /// The model version the cases were run with.
    pub model_version: u32,
    /// The tuftsweep version that created the folder.
    pub tuftsweep_version: String,
    /// When the folder was created, RFC 3339 UTC.
    pub created: String,
    /// Tufts per point of the latest run into the folder (`--tufts`, else all).
    pub tufts: u32,
    /// Layers per tuft of the latest run (`--layers`, else all).
    pub layers: u32,
    /// Cases of the latest run.
    pub cases: u64,
    /// Set when `tuftsweep slurm` split the sweep into shards: the folder holds the whole
    /// sweep's `sweep.toml`, and each shard runs in `shards/I-of-N/`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub split: Option<Split>,
    /// Set when the folder is one shard's (`DIR/shards/I-of-N`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<Shard>,
}

/// A sweep split into shards.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Split {
    /// How many shards.
    pub shards: u32,
    /// The sweep's name in its reports (its file's name), so that every shard's results and the
    /// merged ones are titled as a local run's are.
    pub title: String,
}

/// What a run folder is for.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum FolderKind {
    /// A sweep run on one machine.
    Local,
    /// A sweep split into shards (no journal of its own).
    Split(Split),
    /// One shard of a split sweep.
    Shard(Shard),
}

impl Manifest {
    /// What the folder is for.
    pub fn kind(&self) -> FolderKind {
        match (&self.split, self.shard) {
            (Some(s), _) => FolderKind::Split(s.clone()),
            (None, Some(s)) => FolderKind::Shard(s),
            (None, None) => FolderKind::Local,
        }
    }
}

/// The folder of shard `s` of a split sweep in `dir`.
pub fn shard_dir(dir: &Path, s: Shard) -> PathBuf {
    dir.join(SHARDS_DIR).join(s.folder_name())
}

/// The folder of a split sweep that holds its shards' run folders.
pub const SHARDS_DIR: &str = "shards";

/// A prepared run folder.
#[derive(Clone, Debug)]
pub struct RunDir {
    dir: PathBuf,
    manifest: Manifest,
}

fn io_error<'a>(file: &'a Path, action: &'static str) -> impl FnOnce(std::io::Error) -> SweepError + 'a {
    move |e| SweepError::RunDirIo { file: file.to_path_buf(), action, message: e.to_string() }
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, synced, renamed over it, the
/// folder synced.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SweepError> {
    crate::files::write_atomic(path, bytes).map_err(io_error(path, "write"))
}

/// `t` as RFC 3339 UTC, to the second (civil-from-days: Hinnant, "chrono-Compatible Low-Level
/// Date Algorithms").
fn rfc3339(t: SystemTime) -> String {
    let secs = t.duration_since(UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
    let (days, rem) = ((secs / 86_400) as i64, secs % 86_400);
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!("{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z", rem / 3600, rem / 60 % 60, rem % 60)
}

const RESOLVED_HEADER: &str = "# The resolved sweep of this run folder";
const GIVEN_HEADER: &str = "# The sweep as given:";

/// The sweep as its user wrote it: `spec_text` itself, or, when `spec_text` is a run folder's
/// `sweep.toml` (a shard's task, or a run started from another folder's file), the sweep given
/// in its header, so that a folder's header never nests another's.
fn as_given(spec_text: &str) -> String {
    if !spec_text.starts_with(RESOLVED_HEADER) {
        return spec_text.to_owned();
    }
    let mut given = String::new();
    for line in spec_text.lines().skip_while(|l| *l != GIVEN_HEADER).skip(1) {
        match line.strip_prefix("#   ") {
            Some(l) => given.push_str(l),
            None if line == "#" => {}
            None => break,
        }
        given.push('\n');
    }
    given
}

/// The text of `DIR/sweep.toml`.
fn spec_file_text(plan: &SweepPlan, spec_text: &str) -> String {
    let mut s = format!(
        "{RESOLVED_HEADER}, every field written (defaults included), by\n\
         # tuftsweep {} (model version {MODEL_VERSION}, configuration hash {:016x}); each point\n\
         # sets config.machine.taker_in_speed_rpm and config.machine.gauge_thou.\n\
         # `tuftsweep run <this folder>/{SPEC_FILE} --out <this folder>` resumes the run.\n\
         #\n{GIVEN_HEADER}\n",
        env!("CARGO_PKG_VERSION"),
        plan.config_hash()
    );
    for line in as_given(spec_text).lines() {
        s.push_str(if line.is_empty() { "#" } else { "#   " });
        s.push_str(line);
        s.push('\n');
    }
    s.push('\n');
    s.push_str(&plan.spec.to_toml());
    s
}

impl RunDir {
    /// Prepares `dir` for running `plan` (whose sweep file's text is `spec_text`): creates it if
    /// needed and writes `sweep.toml` and `manifest.json` when absent. When the folder already
    /// holds a run of the same sweep (same configuration hash) it is resumed: only the manifest's
    /// `tufts`, `layers` and `cases` are updated, to this run's. Refused, with nothing changed:
    /// a manifest of another sweep ([`SweepError::ConfigMismatch`]), a manifest that cannot be
    /// read, a journal without a manifest, or a `sweep.toml` without a manifest that is not the
    /// one this sweep writes ([`SweepError::NotARunDir`]).
    pub fn prepare(dir: &Path, plan: &SweepPlan, spec_text: &str) -> Result<RunDir, SweepError> {
        Self::prepare_as(dir, plan, spec_text, FolderKind::Local)
    }

    /// [`Self::prepare`] for a folder of `kind`: a folder prepared for another kind (a split
    /// sweep's folder for a local run, a shard of another count) is refused, untouched. The
    /// shrink of a split sweep or a shard is fixed when it is made (it decides the shards).
    pub fn prepare_as(dir: &Path, plan: &SweepPlan, spec_text: &str, kind: FolderKind) -> Result<RunDir, SweepError> {
        fs::create_dir_all(dir).map_err(io_error(dir, "create the folder"))?;
        let hash = format!("{:016x}", plan.config_hash());
        let cases = plan.cases.len() as u64;
        let manifest_path = dir.join(MANIFEST_FILE);
        let spec_path = dir.join(SPEC_FILE);
        if manifest_path.exists() {
            let mut manifest = read_manifest(dir)?;
            if manifest.config_hash != hash {
                return Err(SweepError::ConfigMismatch {
                    dir: dir.to_path_buf(),
                    found: manifest.config_hash,
                    found_model: manifest.model_version,
                    expected: hash,
                    expected_model: MODEL_VERSION,
                });
            }
            let found = manifest.kind();
            if found != kind {
                return Err(SweepError::NotARunDir { dir: dir.to_path_buf(), problem: kind_mismatch(&found, &kind) });
            }
            if kind != FolderKind::Local
                && (manifest.tufts, manifest.layers, manifest.cases) != (plan.tufts, plan.layers, cases)
            {
                return Err(SweepError::NotARunDir {
                    dir: dir.to_path_buf(),
                    problem: format!(
                        "it was made for --tufts {} --layers {} ({} cases), and its shards are fixed by that; this run \
                         asks for --tufts {} --layers {} ({cases} cases)",
                        manifest.tufts, manifest.layers, manifest.cases, plan.tufts, plan.layers
                    ),
                });
            }
            if !spec_path.exists() {
                write_atomic(&spec_path, spec_file_text(plan, spec_text).as_bytes())?;
            }
            if (manifest.tufts, manifest.layers, manifest.cases) != (plan.tufts, plan.layers, cases) {
                (manifest.tufts, manifest.layers, manifest.cases) = (plan.tufts, plan.layers, cases);
                write_atomic(&manifest_path, manifest_json(&manifest).as_bytes())?;
            }
            return Ok(RunDir { dir: dir.to_path_buf(), manifest });
        }
        let not_a_run = |problem: &str| SweepError::NotARunDir { dir: dir.to_path_buf(), problem: problem.to_string() };
        if dir.join(JOURNAL_FILE).exists() {
            return Err(not_a_run(&format!("it has a {JOURNAL_FILE} but no {MANIFEST_FILE}")));
        }
        let spec = spec_file_text(plan, spec_text);
        match crate::files::read_text(&spec_path, crate::config::MAX_FILE_BYTES) {
            Ok(text) if text == spec => {}
            Ok(_) => return Err(not_a_run(&format!("it has a {SPEC_FILE} of another sweep, and no {MANIFEST_FILE}"))),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => write_atomic(&spec_path, spec.as_bytes())?,
            Err(e) => return Err(io_error(&spec_path, "read")(e)),
        }
        let manifest = Manifest {
            format: MANIFEST_FORMAT,
            config_hash: hash,
            model_version: MODEL_VERSION,
            tuftsweep_version: env!("CARGO_PKG_VERSION").to_string(),
            created: rfc3339(SystemTime::now()),
            tufts: plan.tufts,
            layers: plan.layers,
            cases,
            split: match &kind {
                FolderKind::Split(s) => Some(s.clone()),
                _ => None,
            },
            shard: match kind {
                FolderKind::Shard(s) => Some(s),
                _ => None,
            },
        };
        write_atomic(&manifest_path, manifest_json(&manifest).as_bytes())?;
        Ok(RunDir { dir: dir.to_path_buf(), manifest })
    }

    /// An existing run folder, read only (for `tuftsweep status`): its manifest must exist.
    pub fn open(dir: &Path) -> Result<RunDir, SweepError> {
        Ok(RunDir { dir: dir.to_path_buf(), manifest: read_manifest(dir)? })
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// Its manifest.
    pub fn manifest(&self) -> &Manifest {
        &self.manifest
    }

    /// `DIR/journal.bin`.
    pub fn journal_path(&self) -> PathBuf {
        self.dir.join(JOURNAL_FILE)
    }

    /// Opens the journal for appending (creating it), repairing a torn tail; see
    /// [`Journal::open`]. One process at a time.
    pub fn open_journal(&self) -> Result<(Journal<CaseRecord>, Replay<CaseRecord>), SweepError> {
        Ok(Journal::open(&self.journal_path())?)
    }

    /// The finished cases of the journal by key, read without changing the file (a torn tail
    /// is ignored); when a key was recorded more than once the last record wins.
    pub fn finished(&self) -> Result<BTreeMap<CaseKey, CaseRecord>, SweepError> {
        Ok(self.records()?.into_iter().map(|r| (r.key(), r)).collect())
    }

    /// The journal's records in the order they were written, read without changing the file (a
    /// torn tail is ignored).
    pub fn records(&self) -> Result<Vec<CaseRecord>, SweepError> {
        Ok(Journal::<CaseRecord>::read(&self.journal_path())?.records)
    }
}

fn manifest_json(m: &Manifest) -> String {
    let mut s = serde_json::to_string_pretty(m).unwrap_or_else(|e| unreachable!("a manifest serialises: {e}"));
    s.push('\n');
    s
}

/// Why a folder of kind `found` cannot be used as one of kind `wanted`.
fn kind_mismatch(found: &FolderKind, wanted: &FolderKind) -> String {
    let name = |k: &FolderKind| match k {
        FolderKind::Local => "a sweep run on one machine".to_owned(),
        FolderKind::Split(s) => format!("a sweep split into {} shards by `tuftsweep slurm`", s.shards),
        FolderKind::Shard(s) => format!("shard {s} of a split sweep"),
    };
    let hint = match (found, wanted) {
        (FolderKind::Split(s), FolderKind::Local) => format!(
            ": run its shards with `tuftsweep run … --shard I/{}` (or `sbatch` its slurm/array.sh), then `tuftsweep merge`",
            s.shards
        ),
        _ => String::new(),
    };
    format!("it holds {}, not {}{hint}", name(found), name(wanted))
}

fn read_manifest(dir: &Path) -> Result<Manifest, SweepError> {
    let path = dir.join(MANIFEST_FILE);
    let text = crate::files::read_text(&path, crate::config::MAX_FILE_BYTES).map_err(io_error(&path, "read"))?;
    let not_a_run = |problem: String| SweepError::NotARunDir { dir: dir.to_path_buf(), problem };
    let manifest: Manifest = serde_json::from_str(&text)
        .map_err(|e| not_a_run(format!("its {MANIFEST_FILE} is not a tuftsweep manifest ({e})")))?;
    if manifest.format != MANIFEST_FORMAT {
        return Err(not_a_run(format!(
            "its {MANIFEST_FILE} has format {}, by tuftsweep {}: expected format {MANIFEST_FORMAT}, whose journal \
             records this tuftsweep reads (an older folder's results stay readable by the tuftsweep that wrote it)",
            manifest.format, manifest.tuftsweep_version
        )));
    }
    Ok(manifest)
}

#[cfg(test)]
mod tests {
    use std::io::Write;

    use super::super::spec::{SweepSpec, DEFAULT_SWEEP_TOML};
    use super::*;

    fn snapshot(dir: &Path) -> BTreeMap<String, Vec<u8>> {
        fs::read_dir(dir)
            .unwrap()
            .map(|e| {
                let e = e.unwrap();
                (e.file_name().to_string_lossy().into_owned(), fs::read(e.path()).unwrap())
            })
            .collect()
    }

    fn small(tufts: u32) -> (SweepPlan, String) {
        let text = format!("[config.tuft]\ntufts = {tufts}\n[grid]\nspeed_rpm = [700]\ngauge_thou = [8]\n");
        let spec = SweepSpec::from_toml_str(&text, Path::new("s.toml")).unwrap();
        (spec.plan(None, Some(3)).unwrap(), text)
    }

    #[test]
    fn prepare_writes_a_rereadable_spec_and_a_manifest() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("run");
        let plan = SweepSpec::default_sweep().plan(Some(2), Some(4)).unwrap();
        let run = RunDir::prepare(&dir, &plan, DEFAULT_SWEEP_TOML).unwrap();
        let m = run.manifest();
        assert_eq!(m.config_hash, format!("{:016x}", plan.config_hash()));
        assert_eq!((m.model_version, m.tufts, m.layers, m.cases), (MODEL_VERSION, 2, 4, 72));
        assert_eq!(m.created.len(), "2026-01-01T00:00:00Z".len());
        let (again, _) = SweepSpec::load(&dir.join(SPEC_FILE)).unwrap();
        assert_eq!(again, plan.spec);
        assert_eq!(again.plan(None, None).unwrap().config_hash(), plan.config_hash());
        assert_eq!(RunDir::open(&dir).unwrap().manifest(), m);
        let names: Vec<String> = snapshot(&dir).into_keys().collect();
        assert_eq!(names, [MANIFEST_FILE, SPEC_FILE], "no temporary file left");
    }

    #[test]
    fn a_resume_keeps_the_files_and_updates_the_shrink() {
        let tmp = tempfile::tempdir().unwrap();
        let (plan, text) = small(4);
        let first = RunDir::prepare(tmp.path(), &plan, &text).unwrap();
        let before = snapshot(tmp.path());
        let again = RunDir::prepare(tmp.path(), &plan, "# reformatted\n").unwrap();
        assert_eq!(snapshot(tmp.path()), before);
        assert_eq!(again.manifest(), first.manifest());
        let spec = SweepSpec::from_toml_str(&text, Path::new("s.toml")).unwrap();
        let bigger = spec.plan(Some(2), None).unwrap();
        let third = RunDir::prepare(tmp.path(), &bigger, &text).unwrap();
        assert_eq!((third.manifest().tufts, third.manifest().layers, third.manifest().cases), (2, 50, 100));
        assert_eq!(third.manifest().created, first.manifest().created);
        assert_eq!(fs::read(tmp.path().join(SPEC_FILE)).unwrap(), before[SPEC_FILE]);
    }

    /// A folder prepared from another folder's `sweep.toml` (what every Slurm task does) writes
    /// the same file as one prepared from the user's sweep: the header is not nested.
    #[test]
    fn a_folder_made_from_a_resolved_sweep_keeps_the_given_sweep() {
        let (plan, _) = small(2);
        let given = "# my sweep\n\n[config.tuft]\ntufts = 2\n[grid]\n  speed_rpm = [700]\ngauge_thou = [8]\n";
        let first = spec_file_text(&plan, given);
        assert_eq!(as_given(&first), given);
        assert_eq!(spec_file_text(&plan, &first), first);
        assert_eq!(as_given(given), given);
    }

    /// A folder of the previous journal format (records of another shape: bincode cannot read
    /// them) is refused by its manifest, before its journal is read, and nothing changes.
    #[test]
    fn a_folder_of_an_earlier_format_is_refused_untouched() {
        let tmp = tempfile::tempdir().unwrap();
        let (plan, text) = small(4);
        RunDir::prepare(tmp.path(), &plan, &text).unwrap();
        let path = tmp.path().join(MANIFEST_FILE);
        let old = fs::read_to_string(&path).unwrap().replace("\"format\": 3", "\"format\": 2");
        fs::write(&path, &old).unwrap();
        fs::write(tmp.path().join(JOURNAL_FILE), b"tsjrnl01 records of format 2").unwrap();
        let before = snapshot(tmp.path());
        for e in [RunDir::prepare(tmp.path(), &plan, &text).unwrap_err(), RunDir::open(tmp.path()).unwrap_err()] {
            let m = e.to_string();
            assert!(matches!(e, SweepError::NotARunDir { .. }), "{m}");
            assert!(m.contains("has format 2") && m.contains("expected format 3"), "{m}");
        }
        assert_eq!(snapshot(tmp.path()), before);
    }

    #[test]
    fn another_sweep_is_refused_and_nothing_changes() {
        let tmp = tempfile::tempdir().unwrap();
        let (plan, text) = small(4);
        let run = RunDir::prepare(tmp.path(), &plan, &text).unwrap();
        let (mut journal, _) = run.open_journal().unwrap();
        journal.append(&CaseRecord::failed(&plan.cases[0], "x", 0, 1)).unwrap();
        let before = snapshot(tmp.path());
        let (other, other_text) = small(5);
        let e = RunDir::prepare(tmp.path(), &other, &other_text).unwrap_err();
        let m = e.to_string();
        assert!(matches!(e, SweepError::ConfigMismatch { .. }), "{m}");
        let (a, b) = (format!("{:016x}", plan.config_hash()), format!("{:016x}", other.config_hash()));
        assert!(m.contains(&tmp.path().display().to_string()) && m.contains(&a) && m.contains(&b), "{m}");
        assert!(m.contains("--out") && m.contains("same sweep file"), "{m}");
        assert_eq!(snapshot(tmp.path()), before);
    }

    #[test]
    fn folders_that_are_not_runs_are_refused_untouched() {
        let tmp = tempfile::tempdir().unwrap();
        let (plan, text) = small(4);
        let manifest = RunDir::prepare(&tmp.path().join("ours"), &plan, &text).unwrap().manifest().clone();
        // An older tuftsweep's folder of this very sweep: its journal's records are of another form.
        let format_1 = manifest_json(&Manifest { format: 1, ..manifest });
        let cases: [(&str, &[u8]); 4] = [
            (SPEC_FILE, b"[grid]\n"),
            (JOURNAL_FILE, b"tsjrnl01"),
            (MANIFEST_FILE, b"{\"not\": \"ours\"}"),
            (MANIFEST_FILE, format_1.as_bytes()),
        ];
        for (i, (name, bytes)) in cases.iter().enumerate() {
            let dir = tmp.path().join(format!("d{i}"));
            fs::create_dir(&dir).unwrap();
            fs::write(dir.join(name), bytes).unwrap();
            fs::write(dir.join("notes.txt"), b"mine").unwrap();
            let before = snapshot(&dir);
            let e = RunDir::prepare(&dir, &plan, &text).unwrap_err();
            assert!(matches!(e, SweepError::NotARunDir { .. }), "{name}: {e}");
            assert!(e.to_string().contains(name), "{e}");
            assert_eq!(i == 3, e.to_string().contains("has format 1, by tuftsweep"), "{e}");
            assert_eq!(snapshot(&dir), before, "{name}");
        }
    }

    #[test]
    fn a_crash_between_the_two_files_is_resumed() {
        let tmp = tempfile::tempdir().unwrap();
        let (plan, text) = small(4);
        RunDir::prepare(tmp.path(), &plan, &text).unwrap();
        fs::remove_file(tmp.path().join(MANIFEST_FILE)).unwrap();
        assert!(RunDir::prepare(tmp.path(), &plan, &text).is_ok());
    }

    #[test]
    fn finished_reads_the_journal_last_record_winning() {
        let tmp = tempfile::tempdir().unwrap();
        let (plan, text) = small(4);
        let run = RunDir::prepare(tmp.path(), &plan, &text).unwrap();
        assert!(run.finished().unwrap().is_empty());
        let (mut journal, replay) = run.open_journal().unwrap();
        assert!(replay.records.is_empty());
        let (c0, c1) = (&plan.cases[0], &plan.cases[1]);
        journal.append(&CaseRecord::failed(c0, "first", 0, 1)).unwrap();
        journal.append(&CaseRecord::failed(c1, "x", 0, 1)).unwrap();
        journal.append(&CaseRecord::failed(c0, "second", 1, 2)).unwrap();
        // A torn tail is ignored by a reader and left in place.
        fs::OpenOptions::new().append(true).open(run.journal_path()).unwrap().write_all(&[5, 0, 0]).unwrap();
        let done = run.finished().unwrap();
        assert_eq!(done.len(), 2);
        assert_eq!(done[&c0.key].summary.failure(), Some("second"));
        assert!(done[&c1.key].summary.is_failed());
        let len = fs::metadata(run.journal_path()).unwrap().len();
        assert_eq!(len, journal.len_bytes() + 3);
    }

    #[test]
    fn rfc3339_of_known_instants() {
        let at = |s: u64| rfc3339(UNIX_EPOCH + std::time::Duration::from_secs(s));
        assert_eq!(at(0), "1970-01-01T00:00:00Z");
        assert_eq!(at(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(at(1_797_204_334), "2026-12-13T23:25:34Z");
    }
}
