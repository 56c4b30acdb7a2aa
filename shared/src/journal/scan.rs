//! Reading a journal's bytes back into records: the framing, the checksums, and where a torn
//! tail starts.

use std::path::Path;

use serde::de::DeserializeOwned;

use super::{bincode_config, crc32, JournalError, MAGIC, MAX_RECORD, RECORD_HEADER};

/// What is wrong with a record that could not be read.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum TailProblem {
    /// The file is shorter than the magic (a crash while it was being created).
    #[error("torn magic: {available} of {} bytes", MAGIC.len())]
    TornMagic {
        /// Bytes present.
        available: u64,
    },
    /// Fewer than the 8 header bytes after the last record.
    #[error("short header: {available} of {RECORD_HEADER} bytes")]
    ShortHeader {
        /// Bytes present.
        available: u64,
    },
    /// The header promises more payload than the file holds.
    #[error("short payload: {available} of {len} bytes")]
    ShortPayload {
        /// The length in the header.
        len: u32,
        /// Payload bytes present.
        available: u64,
    },
    /// The length in the header is beyond [`MAX_RECORD`].
    #[error("length {len} is beyond the limit of {MAX_RECORD} bytes")]
    TooLong {
        /// The length in the header.
        len: u32,
    },
    /// The payload's CRC-32 is not the one in the header.
    #[error("checksum mismatch: stored {stored:08x}, computed {computed:08x}")]
    Checksum {
        /// The header's checksum.
        stored: u32,
        /// The payload's.
        computed: u32,
    },
    /// The checksum holds but the payload is not a record of the expected type.
    #[error("undecodable payload: {message}")]
    Undecodable {
        /// bincode's message.
        message: String,
    },
}

/// What a journal held.
#[derive(Clone, Debug, PartialEq)]
pub struct Replay<T> {
    /// Every complete record, in the order they were appended.
    pub records: Vec<T>,
    /// Bytes of the file up to the end of the last good record (the magic included).
    pub good_bytes: u64,
    /// Bytes after that: the torn tail (0 when the file was clean). [`super::Journal::open`]
    /// truncated them; [`super::Journal::read`] left them.
    pub dropped_bytes: u64,
    /// What was wrong with the tail, when something was.
    pub tail: Option<TailProblem>,
}

/// The record starting at `pos`: the record and its end, or the problem and the end the header
/// claims (the file's end when there is no full header).
fn record_at<T: DeserializeOwned>(bytes: &[u8], pos: usize) -> Result<(T, usize), (TailProblem, usize)> {
    let n = bytes.len();
    let rest = &bytes[pos..];
    let (Some(len), Some(stored)) = (rest.get(0..4), rest.get(4..8)) else {
        return Err((TailProblem::ShortHeader { available: rest.len() as u64 }, n));
    };
    let word = |b: &[u8]| u32::from_le_bytes([b[0], b[1], b[2], b[3]]);
    let (len, stored) = (word(len), word(stored));
    let claimed_end = pos.saturating_add(RECORD_HEADER).saturating_add(len as usize);
    if len > MAX_RECORD {
        return Err((TailProblem::TooLong { len }, claimed_end));
    }
    let Some(payload) = rest.get(RECORD_HEADER..RECORD_HEADER + len as usize) else {
        let available = (rest.len() - RECORD_HEADER) as u64;
        return Err((TailProblem::ShortPayload { len, available }, claimed_end));
    };
    let computed = crc32(payload);
    if computed != stored {
        return Err((TailProblem::Checksum { stored, computed }, claimed_end));
    }
    match bincode::serde::decode_from_slice::<T, _>(payload, bincode_config()) {
        Ok((record, used)) if used == payload.len() => Ok((record, claimed_end)),
        Ok((_, used)) => {
            let message = format!("{} of {} bytes used", used, payload.len());
            Err((TailProblem::Undecodable { message }, claimed_end))
        }
        Err(e) => Err((TailProblem::Undecodable { message: e.to_string() }, claimed_end)),
    }
}

/// Reads a journal's bytes. A bad record is a torn tail when it reaches the end of the file or
/// only zero bytes follow its claimed end (a file system can extend a file before its data is
/// written); otherwise, or when its length is beyond [`MAX_RECORD`], it is
/// [`JournalError::Corrupt`].
pub(super) fn scan<T: DeserializeOwned>(bytes: &[u8], file: &Path) -> Result<Replay<T>, JournalError> {
    let n = bytes.len();
    if n < MAGIC.len() {
        if bytes != &MAGIC[..n] {
            return Err(JournalError::NotAJournal { file: file.to_path_buf() });
        }
        let tail = (n > 0).then_some(TailProblem::TornMagic { available: n as u64 });
        return Ok(Replay { records: Vec::new(), good_bytes: 0, dropped_bytes: n as u64, tail });
    }
    if bytes[..MAGIC.len()] != MAGIC {
        return Err(JournalError::NotAJournal { file: file.to_path_buf() });
    }
    let mut records = Vec::new();
    let mut pos = MAGIC.len();
    let mut tail = None;
    while pos < n {
        match record_at::<T>(bytes, pos) {
            Ok((record, end)) => {
                records.push(record);
                pos = end;
            }
            Err((problem, claimed_end)) => {
                // We never write a length beyond the limit, and a torn write leaves the right
                // length or zeros: such a length is damage wherever it is.
                let too_long = matches!(problem, TailProblem::TooLong { .. });
                let end = if too_long { pos + RECORD_HEADER } else { claimed_end };
                if too_long || (end < n && bytes[end..].iter().any(|&b| b != 0)) {
                    let following = n.saturating_sub(end) as u64;
                    return Err(JournalError::Corrupt {
                        file: file.to_path_buf(),
                        offset: pos as u64,
                        problem,
                        following,
                    });
                }
                tail = Some(problem);
                break;
            }
        }
    }
    Ok(Replay { records, good_bytes: pos as u64, dropped_bytes: (n - pos) as u64, tail })
}
