//! Reading LCPs from files: the Siconos `.dat` format ([`siconos`]) and Matrix Market `.mtx`
//! matrices with a separate q vector ([`matrix_market`]).
//!
//! Both readers work on whitespace-separated tokens, so numbers may be split across lines and
//! separated by any mix of spaces and tabs. They never panic on bad input: every problem is a
//! [`ReadError`] that names the file, the 1-based line and what was expected there.

pub mod matrix_market;
pub mod siconos;

use std::path::{Path, PathBuf};

use crate::lcp::problem::Lcp;
use crate::lcp::Real;

/// Why a problem file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file could not be read at all.
    #[error("{file}: cannot read: {source}")]
    Io {
        /// The file.
        file: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A token was missing or not what the format requires at that point.
    #[error("{file}:{line}: expected {expected}, found {found}")]
    Parse {
        /// The file.
        file: PathBuf,
        /// The 1-based line of the offending token (the last line when the file ended early).
        line: usize,
        /// What the format requires there.
        expected: String,
        /// The offending token, or "end of file".
        found: String,
    },
    /// The file parsed but does not describe a valid problem.
    #[error("{file}: {message}")]
    Invalid {
        /// The file.
        file: PathBuf,
        /// What is wrong.
        message: String,
    },
}

/// Reads a problem, choosing the format from the extension: `.dat` is Siconos (M and q in one
/// file, `q_path` must be `None`); `.mtx` is Matrix Market and needs `q_path`.
pub fn read_problem(path: &Path, q_path: Option<&Path>) -> Result<Lcp, ReadError> {
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    match (ext.as_deref(), q_path) {
        (Some("dat"), None) => siconos::read(path),
        (Some("dat"), Some(q)) => Err(invalid(
            path,
            format!("a Siconos .dat file holds its own q vector: do not pass a q file ({})", q.display()),
        )),
        (Some("mtx"), Some(q)) => matrix_market::read(path, q),
        (Some("mtx"), None) => {
            Err(invalid(path, "a Matrix Market problem needs its q vector: pass --q FILE".to_string()))
        }
        _ => Err(invalid(
            path,
            "unknown problem file extension: supported are .dat (Siconos) and .mtx (Matrix Market, with --q FILE)"
                .to_string(),
        )),
    }
}

/// The largest problem (or q) file read, bytes: a dense problem of about 4 000 unknowns, or a sparse
/// one of millions of entries.
pub const MAX_FILE_BYTES: u64 = 256 << 20;

/// Reads a whole file (at most [`MAX_FILE_BYTES`]) as text.
pub(crate) fn read_text(path: &Path) -> Result<String, ReadError> {
    crate::files::read_text(path, MAX_FILE_BYTES).map_err(|source| ReadError::Io { file: path.to_path_buf(), source })
}

/// An [`ReadError::Invalid`] for `file`.
pub(crate) fn invalid(file: &Path, message: String) -> ReadError {
    ReadError::Invalid { file: file.to_path_buf(), message }
}

/// Splits text into whitespace-separated tokens, each with its 1-based line number. Anything
/// from a comment character to the end of its line is skipped.
pub(crate) struct Tokens<'a> {
    file: &'a Path,
    lines: std::iter::Enumerate<std::str::Lines<'a>>,
    words: Option<(usize, std::str::SplitWhitespace<'a>)>,
    comment: &'a [char],
    eof_line: usize,
}

impl<'a> Tokens<'a> {
    /// Tokens of `text` (read from `file`, named in errors); `comment` lists the characters
    /// that start a comment (may be empty).
    pub(crate) fn new(text: &'a str, file: &'a Path, comment: &'a [char]) -> Self {
        let eof_line = text.lines().count().max(1);
        Self { file, lines: text.lines().enumerate(), words: None, comment, eof_line }
    }

    /// The file named in errors.
    pub(crate) fn file(&self) -> &'a Path {
        self.file
    }

    /// The next token and its line, or `None` at the end of the text.
    pub(crate) fn next_token(&mut self) -> Option<(&'a str, usize)> {
        loop {
            if let Some((line, words)) = &mut self.words {
                if let Some(w) = words.next() {
                    return Some((w, *line));
                }
            }
            let (index, text) = self.lines.next()?;
            let text = text.find(self.comment).and_then(|k| text.get(..k)).unwrap_or(text);
            self.words = Some((index + 1, text.split_whitespace()));
        }
    }

    /// A [`ReadError::Parse`] at `line` of this file.
    pub(crate) fn error(&self, line: usize, expected: impl Into<String>, found: impl Into<String>) -> ReadError {
        ReadError::Parse { file: self.file.to_path_buf(), line, expected: expected.into(), found: found.into() }
    }

    /// The next token, or a "found end of file" error naming `expected`.
    pub(crate) fn token(&mut self, expected: impl FnOnce() -> String) -> Result<(&'a str, usize), ReadError> {
        match self.next_token() {
            Some(t) => Ok(t),
            None => Err(self.error(self.eof_line, expected(), "end of file")),
        }
    }

    /// The next token as a non-negative integer, with its line.
    pub(crate) fn integer(&mut self, expected: &str) -> Result<(usize, usize), ReadError> {
        self.integer_with(|| expected.to_string())
    }

    /// As [`Tokens::integer`], building the description only when it is needed.
    pub(crate) fn integer_with(&mut self, expected: impl Fn() -> String) -> Result<(usize, usize), ReadError> {
        let (tok, line) = self.token(&expected)?;
        match tok.parse::<usize>() {
            Ok(v) => Ok((v, line)),
            Err(_) => Err(self.error(line, format!("{} (a non-negative integer)", expected()), tok)),
        }
    }

    /// The next token as a finite real number, with its line; `expected` describes it in errors.
    pub(crate) fn real_with(&mut self, expected: impl Fn() -> String) -> Result<(Real, usize), ReadError> {
        let (tok, line) = self.token(&expected)?;
        match tok.parse::<Real>() {
            Ok(v) if v.is_finite() => Ok((v, line)),
            _ => Err(self.error(line, format!("{} (a finite number)", expected()), tok)),
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn tokens_carry_their_lines_and_skip_comments() {
        let file = Path::new("t.txt");
        let mut t = Tokens::new("1\t2\r\n\n  3 % four\n% 5\n6", file, &['%']);
        let got: Vec<_> = std::iter::from_fn(|| t.next_token()).collect();
        assert_eq!(got, vec![("1", 1), ("2", 1), ("3", 3), ("6", 5)]);
        let mut t = Tokens::new("7 x", file, &[]);
        assert_eq!(t.integer("a count").unwrap(), (7, 1));
        match t.real_with(|| "a value".into()) {
            Err(ReadError::Parse { line: 1, found, .. }) => assert_eq!(found, "x"),
            other => panic!("{other:?}"),
        }
        match t.real_with(|| "a value".into()) {
            Err(ReadError::Parse { line: 1, found, .. }) => assert_eq!(found, "end of file"),
            other => panic!("{other:?}"),
        }
        let mut t = Tokens::new("NaN inf -1", file, &[]);
        assert!(t.real_with(String::new).is_err());
        assert!(t.real_with(String::new).is_err());
        assert!(t.integer("n").is_err());
    }

    #[test]
    fn dispatch_on_extension() {
        let e = read_problem(Path::new("a.mtx"), None).unwrap_err();
        assert!(e.to_string().contains("pass --q FILE"), "{e}");
        let e = read_problem(Path::new("a.txt"), None).unwrap_err();
        assert!(matches!(e, ReadError::Invalid { .. }));
        assert!(e.to_string().contains(".dat") && e.to_string().contains(".mtx"), "{e}");
        let e = read_problem(Path::new("a.dat"), Some(Path::new("q.txt"))).unwrap_err();
        assert!(matches!(e, ReadError::Invalid { .. }));
        let e = read_problem(Path::new("/nonexistent/tuftsweep/a.DAT"), None).unwrap_err();
        assert!(matches!(e, ReadError::Io { .. }), "{e}");
    }
}
