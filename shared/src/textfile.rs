//! Reading a text file from outside the process with a size limit, so that no file (a huge one,
//! `/dev/zero`) makes a reader allocate without bound.

use std::io::Read;
use std::path::Path;

/// Reads `path` as UTF-8 text of at most `limit` bytes. A folder, a longer file or one that is
/// not UTF-8 is an error whose message says which, without reading more than `limit + 1` bytes.
pub fn read(path: &Path, limit: u64) -> std::io::Result<String> {
    let file = std::fs::File::open(path)?;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_within_the_limit_is_read_and_one_past_it_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.toml");
        std::fs::write(&p, "0123456789").unwrap();
        assert_eq!(read(&p, 10).unwrap(), "0123456789");
        let e = read(&p, 9).unwrap_err();
        assert!(e.to_string().contains("larger than 9 bytes"), "{e}");
        std::fs::write(&p, [b'a', 0xff, b'b']).unwrap();
        assert!(read(&p, 10).unwrap_err().to_string().contains("not UTF-8 text (at byte 1)"));
        assert!(read(dir.path(), 10).unwrap_err().to_string().contains("folder"));
        assert_eq!(read(&dir.path().join("none"), 10).unwrap_err().kind(), std::io::ErrorKind::NotFound);
    }

    /// `/dev/zero` never ends: only `limit + 1` bytes are read.
    #[test]
    fn an_endless_file_is_refused_after_the_limit() {
        let e = read(Path::new("/dev/zero"), 1 << 16).unwrap_err();
        assert_eq!(e.kind(), std::io::ErrorKind::FileTooLarge);
    }
}
