//! An append-only journal of serde records, safe against crashes at any moment.
//!
//! The file is an 8-byte magic ([`MAGIC`], the framing's version) followed by records, each
//! `[u32 len LE][u32 crc32 LE of the payload][payload]`, the payload being the record's bincode 2
//! (serde, standard configuration) encoding. [`Journal::append`] writes one record and returns
//! only after `sync_data`, so a record that was appended survives a crash of the process or the
//! machine; a crash during an append leaves at most the last record torn.
//!
//! Opening ([`Journal::open`]) replays every complete record and repairs a torn tail — a short
//! header, a short payload, a checksum mismatch or an undecodable payload in the *last* record —
//! by truncating the file to the end of the last good record, so the next append starts clean;
//! [`Replay`] says what was dropped. A bad record with good-looking data after it is not a torn
//! tail but damage, and is an error that leaves the file untouched ([`JournalError::Corrupt`]);
//! so is a file that does not start with the magic ([`JournalError::NotAJournal`]).
//! [`Journal::read`] replays without repairing, for readers of a journal that is being written.
//!
//! Generic over the record type; depends on nothing else in the crate.

mod crc32;
mod file;
mod scan;

use std::path::PathBuf;

pub use crc32::crc32;
pub use file::Journal;
pub use scan::{Replay, TailProblem};

/// The first 8 bytes of a journal: the name and the framing's version.
pub const MAGIC: [u8; 8] = *b"tsjrnl01";

/// The largest payload a record may have, bytes (1 MiB; a case's record is ~200 bytes). Longer
/// lengths are damage, not a torn write.
pub const MAX_RECORD: u32 = 1 << 20;

/// Header bytes of a record: the length and the checksum.
pub const RECORD_HEADER: usize = 8;

/// A journal that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum JournalError {
    /// The operating system refused.
    #[error("{}: cannot {action}: {source}", file.display())]
    Io {
        /// The journal file.
        file: PathBuf,
        /// What was being done (`open`, `read`, `append to`, …).
        action: &'static str,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The file does not start with the journal's magic.
    #[error(
        "{}: not a tuftsweep journal (it does not start with {:?}); it is left untouched — move it \
         away or choose another folder",
        file.display(),
        String::from_utf8_lossy(&MAGIC)
    )]
    NotAJournal {
        /// The file.
        file: PathBuf,
    },
    /// A bad record followed by data that is not zero: damage rather than a torn last write.
    #[error(
        "{}: the record at byte {offset} is damaged ({problem}) and {following} bytes follow it; \
         this is not the torn tail a crash leaves, so the file is left untouched. Copy it aside; \
         to go on, truncate it to {offset} bytes (the cases recorded after that point run again)",
        file.display()
    )]
    Corrupt {
        /// The file.
        file: PathBuf,
        /// Byte offset of the damaged record.
        offset: u64,
        /// What is wrong with it.
        problem: TailProblem,
        /// Bytes after the damaged record's claimed end (after its header when the length is
        /// beyond the limit).
        following: u64,
    },
    /// A record could not be encoded (or is longer than [`MAX_RECORD`]).
    #[error("{}: cannot encode a record: {message}", file.display())]
    Encode {
        /// The journal file.
        file: PathBuf,
        /// bincode's message, or the length.
        message: String,
    },
}

/// The bincode configuration of payloads: standard (little endian, varints), decoding limited to
/// [`MAX_RECORD`] bytes so that a damaged length cannot make it allocate without bound.
fn bincode_config() -> bincode::config::Configuration<
    bincode::config::LittleEndian,
    bincode::config::Varint,
    bincode::config::Limit<{ MAX_RECORD as usize }>,
> {
    bincode::config::standard().with_limit::<{ MAX_RECORD as usize }>()
}
