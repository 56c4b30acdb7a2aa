//! Files in and out: reading a file from outside the process with a size limit, so that no file
//! (a huge one, `/dev/zero`) makes a reader allocate without bound; and writing one atomically,
//! so that a reader or a crash sees the old file or the new one, never half of one.

use std::fs::File;
use std::io::{Read, Write};
use std::path::Path;

/// Reads `path` as UTF-8 text of at most `limit` bytes. A folder, a longer file or one that is
/// not UTF-8 is an error whose message says which, without reading more than `limit + 1` bytes.
pub fn read_text(path: &Path, limit: u64) -> std::io::Result<String> {
    let file = File::open(path)?;
    if file.metadata()?.is_dir() {
        return Err(std::io::Error::new(std::io::ErrorKind::IsADirectory, "it is a folder, not a file"));
    }
    let mut bytes = Vec::new();
    file.take(limit.saturating_add(1)).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(std::io::Error::new(
            std::io::ErrorKind::FileTooLarge,
            format!("larger than {limit} bytes, the most this file may hold"),
        ));
    }
    String::from_utf8(bytes).map_err(|e| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("not UTF-8 text (at byte {})", e.utf8_error().valid_up_to()),
        )
    })
}

/// Writes `bytes` to `path` atomically and durably: to a temporary file beside it, synced, renamed
/// over `path` (atomic on POSIX within one file system), then the folder synced so that the rename
/// itself survives a crash. On failure the temporary file is removed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let name = path.file_name().ok_or_else(|| {
        std::io::Error::new(std::io::ErrorKind::InvalidInput, format!("{}: not a file path", path.display()))
    })?;
    let tmp = path.with_file_name(format!(".{}.tmp.{}", name.to_string_lossy(), std::process::id()));
    let result = (|| {
        let mut f = File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)?;
        sync_parent(path)
    })();
    if result.is_err() {
        // Best effort: the temporary file is ours and useless now.
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Makes a new directory entry durable: syncs the folder holding `path` (best effort on
/// platforms where a folder cannot be opened).
pub fn sync_parent(path: &Path) -> std::io::Result<()> {
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    match File::open(parent) {
        Ok(dir) => dir.sync_all(),
        Err(_) if cfg!(not(unix)) => Ok(()),
        Err(e) => Err(e),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_within_the_limit_is_read_and_one_past_it_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.toml");
        std::fs::write(&p, "0123456789").unwrap();
        assert_eq!(read_text(&p, 10).unwrap(), "0123456789");
        let e = read_text(&p, 9).unwrap_err();
        assert!(e.to_string().contains("larger than 9 bytes"), "{e}");
        std::fs::write(&p, [b'a', 0xff, b'b']).unwrap();
        assert!(read_text(&p, 10).unwrap_err().to_string().contains("not UTF-8 text (at byte 1)"));
        assert!(read_text(dir.path(), 10).unwrap_err().to_string().contains("folder"));
        assert_eq!(read_text(&dir.path().join("none"), 10).unwrap_err().kind(), std::io::ErrorKind::NotFound);
    }

    #[test]
    fn an_atomic_write_replaces_the_file_whole_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.csv");
        write_atomic(&p, b"old").unwrap();
        write_atomic(&p, b"new").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"new");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "no temporary file left");
        assert!(write_atomic(&dir.path().join("no/such/folder/x"), b"x").is_err());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    /// `/dev/zero` never ends: only `limit + 1` bytes are read.
    #[test]
    fn an_endless_file_is_refused_after_the_limit() {
        let e = read_text(Path::new("/dev/zero"), 1 << 16).unwrap_err();
        assert_eq!(e.kind(), std::io::ErrorKind::FileTooLarge);
    }
}
