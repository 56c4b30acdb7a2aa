//! The journal file: opening (replay and repair), appending with `sync_data`.

use std::fs::{File, OpenOptions};
use std::io::{Read, Write};
use std::marker::PhantomData;
use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use serde::Serialize;

use super::scan::{scan, Replay};
use super::{bincode_config, crc32, JournalError, MAGIC, MAX_RECORD, RECORD_HEADER};

/// An open journal of records of type `T`, positioned for appending.
#[derive(Debug)]
pub struct Journal<T> {
    file: File,
    path: PathBuf,
    /// The file's length: the end of the last good record.
    len: u64,
    _records: PhantomData<fn(&T)>,
}

fn io_error<'a>(path: &'a Path, action: &'static str) -> impl FnOnce(std::io::Error) -> JournalError + 'a {
    move |source| JournalError::Io { file: path.to_path_buf(), action, source }
}

impl<T: Serialize + DeserializeOwned> Journal<T> {
    /// Opens the journal at `path`, creating it (and only the file, not its folder) when absent.
    /// Returns it positioned after the last good record, with the replay of every complete
    /// record. A torn tail is truncated away (and synced) so the next append starts clean;
    /// damage before the tail, or a file that is not a journal, is an error and the file is left
    /// as it was.
    pub fn open(path: &Path) -> Result<(Self, Replay<T>), JournalError> {
        let existed = path.exists();
        let mut file =
            OpenOptions::new().read(true).append(true).create(true).open(path).map_err(io_error(path, "open"))?;
        let mut bytes = Vec::new();
        file.read_to_end(&mut bytes).map_err(io_error(path, "read"))?;
        let replay = scan::<T>(&bytes, path)?;
        if replay.good_bytes < MAGIC.len() as u64 {
            // New, empty, or torn while it was being created.
            file.set_len(0).map_err(io_error(path, "truncate"))?;
            file.write_all(&MAGIC).map_err(io_error(path, "write to"))?;
            file.sync_data().map_err(io_error(path, "sync"))?;
        } else if replay.dropped_bytes > 0 {
            file.set_len(replay.good_bytes).map_err(io_error(path, "truncate"))?;
            file.sync_data().map_err(io_error(path, "sync"))?;
        }
        if !existed {
            crate::files::sync_parent(path).map_err(io_error(path, "sync the folder of"))?;
        }
        let len = replay.good_bytes.max(MAGIC.len() as u64);
        Ok((Self { file, path: path.to_path_buf(), len, _records: PhantomData }, replay))
    }

    /// Reads the journal at `path` without changing it (for readers of a journal another process
    /// may be appending to): a torn tail is reported in the replay, not removed. A missing file
    /// reads as an empty journal.
    pub fn read(path: &Path) -> Result<Replay<T>, JournalError> {
        match std::fs::read(path) {
            Ok(bytes) => scan::<T>(&bytes, path),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                Ok(Replay { records: Vec::new(), good_bytes: 0, dropped_bytes: 0, tail: None })
            }
            Err(e) => Err(io_error(path, "read")(e)),
        }
    }

    /// Appends one record; returns after the data is flushed and synced (`sync_data`).
    pub fn append(&mut self, record: &T) -> Result<(), JournalError> {
        self.append_all(std::iter::once(record))
    }

    /// Appends records with one write and one `sync_data` for all of them (a group commit:
    /// acknowledge them after this returns). When the write fails the file is cut back to its
    /// previous end, so a failed append leaves no partial record behind.
    pub fn append_all<'a>(&mut self, records: impl IntoIterator<Item = &'a T>) -> Result<(), JournalError>
    where
        T: 'a,
    {
        let mut buf = Vec::new();
        for record in records {
            let payload = bincode::serde::encode_to_vec(record, bincode_config())
                .map_err(|e| JournalError::Encode { file: self.path.clone(), message: e.to_string() })?;
            let len =
                u32::try_from(payload.len()).ok().filter(|&l| l <= MAX_RECORD).ok_or_else(|| JournalError::Encode {
                    file: self.path.clone(),
                    message: format!("{} bytes, beyond the limit of {MAX_RECORD}", payload.len()),
                })?;
            buf.reserve(RECORD_HEADER + payload.len());
            buf.extend_from_slice(&len.to_le_bytes());
            buf.extend_from_slice(&crc32(&payload).to_le_bytes());
            buf.extend_from_slice(&payload);
        }
        if buf.is_empty() {
            return Ok(());
        }
        let written = self.file.write_all(&buf).and_then(|()| self.file.flush()).and_then(|()| self.file.sync_data());
        if let Err(e) = written {
            // Best effort: leave no partial record for the next append to follow.
            let _ = self.file.set_len(self.len);
            return Err(io_error(&self.path, "append to")(e));
        }
        self.len += buf.len() as u64;
        Ok(())
    }

    /// The journal's file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The file's length in bytes: the end of the last record.
    pub fn len_bytes(&self) -> u64 {
        self.len
    }
}

#[cfg(test)]
mod tests {
    use serde::Deserialize;

    use super::super::TailProblem;
    use super::*;

    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
    struct Rec {
        i: u32,
        name: String,
        x: f64,
    }

    fn rec(i: u32) -> Rec {
        Rec { i, name: format!("case {i}"), x: f64::from(i) * 0.1 }
    }

    fn write(path: &Path, recs: &[Rec]) -> Vec<u64> {
        let (mut j, replay) = Journal::<Rec>::open(path).unwrap();
        assert!(replay.records.is_empty());
        let mut ends = vec![j.len_bytes()];
        for r in recs {
            j.append(r).unwrap();
            ends.push(j.len_bytes());
        }
        ends
    }

    #[test]
    fn records_round_trip_in_order() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("journal.bin");
        let recs: Vec<Rec> = (0..5).map(rec).collect();
        let ends = write(&path, &recs);
        assert_eq!(std::fs::metadata(&path).unwrap().len(), *ends.last().unwrap());
        let (mut j, replay) = Journal::<Rec>::open(&path).unwrap();
        assert_eq!(replay.records, recs);
        assert_eq!((replay.dropped_bytes, replay.tail), (0, None));
        j.append_all(&[rec(5), rec(6)]).unwrap();
        let replay = Journal::<Rec>::read(&path).unwrap();
        assert_eq!(replay.records, (0..7).map(rec).collect::<Vec<_>>());
    }

    #[test]
    fn a_torn_last_record_at_every_cut_keeps_the_earlier_ones_and_appends_cleanly() {
        let dir = tempfile::tempdir().unwrap();
        let full = dir.path().join("full.bin");
        let recs: Vec<Rec> = (0..3).map(rec).collect();
        let ends = write(&full, &recs);
        let bytes = std::fs::read(&full).unwrap();
        let (last_start, last_end) = (ends[2] as usize, ends[3] as usize);
        assert_eq!(bytes.len(), last_end);
        for cut in last_start..last_end {
            let path = dir.path().join(format!("cut{cut}.bin"));
            std::fs::write(&path, &bytes[..cut]).unwrap();
            // A reader sees the tail and leaves it.
            let seen = Journal::<Rec>::read(&path).unwrap();
            assert_eq!(seen.records, recs[..2]);
            assert_eq!(std::fs::metadata(&path).unwrap().len(), cut as u64);
            let (mut j, replay) = Journal::<Rec>::open(&path).unwrap();
            assert_eq!(replay.records, recs[..2], "cut at {cut}");
            assert_eq!(replay.dropped_bytes, (cut - last_start) as u64, "cut at {cut}");
            assert_eq!(replay.tail.is_some(), cut > last_start, "cut at {cut}");
            assert_eq!(std::fs::metadata(&path).unwrap().len(), last_start as u64);
            j.append(&rec(9)).unwrap();
            drop(j);
            let (_, replay) = Journal::<Rec>::open(&path).unwrap();
            assert_eq!(replay.records, [rec(0), rec(1), rec(9)], "cut at {cut}");
            assert_eq!(replay.dropped_bytes, 0);
        }
    }

    #[test]
    fn a_torn_magic_is_a_fresh_journal() {
        let dir = tempfile::tempdir().unwrap();
        for cut in 0..MAGIC.len() {
            let path = dir.path().join(format!("m{cut}.bin"));
            std::fs::write(&path, &MAGIC[..cut]).unwrap();
            let (mut j, replay) = Journal::<Rec>::open(&path).unwrap();
            assert!(replay.records.is_empty());
            assert_eq!(replay.dropped_bytes, cut as u64);
            j.append(&rec(1)).unwrap();
            assert_eq!(Journal::<Rec>::read(&path).unwrap().records, [rec(1)]);
        }
    }

    #[test]
    fn a_flipped_byte_in_the_last_payload_is_detected_and_dropped() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("j.bin");
        let ends = write(&path, &[rec(0), rec(1)]);
        let mut bytes = std::fs::read(&path).unwrap();
        let at = ends[1] as usize + RECORD_HEADER + 3;
        bytes[at] ^= 0x20;
        std::fs::write(&path, &bytes).unwrap();
        let (_, replay) = Journal::<Rec>::open(&path).unwrap();
        assert_eq!(replay.records, [rec(0)]);
        assert!(matches!(replay.tail, Some(TailProblem::Checksum { .. })), "{:?}", replay.tail);
        assert_eq!(replay.dropped_bytes, ends[2] - ends[1]);
    }

    #[test]
    fn damage_before_the_tail_is_an_error_and_the_file_is_untouched() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("j.bin");
        let ends = write(&path, &[rec(0), rec(1), rec(2)]);
        let mut bytes = std::fs::read(&path).unwrap();
        bytes[ends[1] as usize + RECORD_HEADER] ^= 0x01;
        std::fs::write(&path, &bytes).unwrap();
        let e = Journal::<Rec>::open(&path).unwrap_err();
        assert!(matches!(e, JournalError::Corrupt { offset, .. } if offset == ends[1]), "{e}");
        assert!(e.to_string().contains("j.bin"), "{e}");
        assert_eq!(std::fs::read(&path).unwrap(), bytes);
    }

    #[test]
    fn a_zero_filled_tail_is_torn_not_damage() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("j.bin");
        let ends = write(&path, &[rec(0)]);
        let mut bytes = std::fs::read(&path).unwrap();
        bytes.extend_from_slice(&[0u8; 40]);
        std::fs::write(&path, &bytes).unwrap();
        let (_, replay) = Journal::<Rec>::open(&path).unwrap();
        assert_eq!(replay.records, [rec(0)]);
        assert_eq!(replay.dropped_bytes, 40);
        assert_eq!(std::fs::metadata(&path).unwrap().len(), ends[1]);
    }

    #[test]
    fn garbage_is_not_a_journal_and_is_left_alone() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("garbage.bin");
        let garbage: Vec<u8> = (0..200u32).map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8).collect();
        std::fs::write(&path, &garbage).unwrap();
        let e = Journal::<Rec>::open(&path).unwrap_err();
        assert!(matches!(e, JournalError::NotAJournal { .. }), "{e}");
        assert!(Journal::<Rec>::read(&path).is_err());
        assert_eq!(std::fs::read(&path).unwrap(), garbage);
        // Garbage after a good magic: the first record is damaged with data after it.
        let mut bytes = MAGIC.to_vec();
        bytes.extend_from_slice(&garbage);
        std::fs::write(&path, &bytes).unwrap();
        assert!(Journal::<Rec>::open(&path).is_err());
        assert_eq!(std::fs::read(&path).unwrap(), bytes);
    }

    #[test]
    fn a_record_of_another_type_is_undecodable() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("j.bin");
        let (mut j, _) = Journal::<u8>::open(&path).unwrap();
        j.append(&7).unwrap();
        let replay = Journal::<Rec>::read(&path).unwrap();
        assert!(replay.records.is_empty());
        assert!(matches!(replay.tail, Some(TailProblem::Undecodable { .. })), "{:?}", replay.tail);
    }
}
