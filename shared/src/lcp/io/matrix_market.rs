//! Matrix Market coordinate matrices, with q in a separate plain-text file.
//!
//! The matrix file starts with the banner `%%MatrixMarket matrix coordinate real general`
//! (`integer` for `real`, and `symmetric` or `skew-symmetric` for `general`, are accepted; a
//! symmetric file stores one triangle and the other is mirrored). Lines starting with `%` are
//! comments. Then `rows cols entries`, then one `row col value` triple per entry with 1-based
//! indices; repeated entries are summed. The q file holds the n values of q, blank lines and
//! `#` or `%` comments ignored. A comment line `% blocks: 6 6 …` in the matrix file gives the
//! problem's block partition (one friction contact a block), which block PGS uses; [`write`]
//! writes it, so a scene's LCP read back is the one its solver saw.

use std::path::Path;

use super::{invalid, read_text, ReadError, Tokens};
use crate::lcp::matrix::{CscMatrix, Matrix};
use crate::lcp::problem::Lcp;
use crate::lcp::Real;

/// Reads an LCP from a Matrix Market file for M and a plain-text file for q.
pub fn read(matrix: &Path, q: &Path) -> Result<Lcp, ReadError> {
    let mtext = read_text(matrix)?;
    let qtext = read_text(q)?;
    parse(&mtext, matrix, &qtext, q)
}

/// Parses the texts of a Matrix Market matrix (`mtext`) and a q vector (`qtext`); the paths
/// are only used to name the files in errors. M is returned as [`Matrix::Sparse`].
pub fn parse(mtext: &str, mfile: &Path, qtext: &str, qfile: &Path) -> Result<Lcp, ReadError> {
    let symmetry = banner(mtext, mfile)?;
    let mut t = Tokens::new(mtext, mfile, &['%']);
    let (n, _) = t.integer("the number of rows of M")?;
    let (cols, line) = t.integer("the number of columns of M")?;
    if cols != n {
        return Err(t.error(line, format!("{n} columns (M must be square)"), cols.to_string()));
    }
    let (nnz, _) = t.integer("the number of stored entries")?;
    let mut triplets = Vec::new();
    for k in 1..=nnz {
        let (i, line) = index(&mut t, n, k, "row")?;
        let (j, _) = index(&mut t, n, k, "column")?;
        let (v, _) = t.real_with(|| format!("the value of entry {k}"))?;
        match symmetry {
            Symmetry::General => triplets.push((i, j, v)),
            Symmetry::Symmetric | Symmetry::SkewSymmetric => {
                let skew = symmetry == Symmetry::SkewSymmetric;
                if i < j || (skew && i == j) {
                    let what = if skew { "strict lower" } else { "lower" };
                    let expected = format!("entry {k} in the {what} triangle (the file is {})", symmetry.name());
                    return Err(t.error(line, expected, format!("({}, {})", i + 1, j + 1)));
                }
                triplets.push((i, j, v));
                if i != j {
                    triplets.push((j, i, if skew { -v } else { v }));
                }
            }
        }
    }
    if let Some((tok, line)) = t.next_token() {
        return Err(t.error(line, format!("the end of the data after {nnz} entries"), tok));
    }
    let q = read_q(qtext, qfile)?;
    if q.len() != n {
        let message = format!("q has {} entries, but M ({}) is {n}×{n}", q.len(), mfile.display());
        return Err(invalid(qfile, message));
    }
    let m = CscMatrix::from_triplets(n, n, &triplets)
        .ok_or_else(|| invalid(mfile, "an entry lies outside M".to_string()))?;
    let lcp = Lcp::new(Matrix::Sparse(m), q).map_err(|e| invalid(mfile, e.to_string()))?;
    match blocks(mtext, mfile)? {
        Some(b) => lcp.with_blocks(b).map_err(|e| invalid(mfile, format!("the `% blocks:` line: {e}"))),
        None => Ok(lcp),
    }
}

/// The comment that carries the block partition.
const BLOCKS: &str = "% blocks:";

/// The block sizes of a `% blocks:` comment line, if the file has one.
fn blocks(text: &str, file: &Path) -> Result<Option<Vec<usize>>, ReadError> {
    let Some((k, line)) = text.lines().enumerate().find(|(_, l)| l.starts_with(BLOCKS)) else {
        return Ok(None);
    };
    let sizes = line[BLOCKS.len()..]
        .split_whitespace()
        .map(|w| w.parse::<usize>().map_err(|_| w.to_string()))
        .collect::<Result<Vec<_>, _>>();
    match sizes {
        Ok(s) => Ok(Some(s)),
        Err(found) => Err(ReadError::Parse {
            file: file.to_path_buf(),
            line: k + 1,
            expected: "a block size (a non-negative integer)".to_string(),
            found,
        }),
    }
}

/// Writes `lcp` as a Matrix Market `general` matrix file (with `comments`, each a line after the
/// banner, and its block partition) and a q file, every value in the shortest form that reads
/// back to the same bits, so [`read`] gives the same problem.
pub fn write(lcp: &Lcp, matrix: &Path, q: &Path, comments: &[String]) -> std::io::Result<()> {
    use std::fmt::Write as _;
    let n = lcp.n();
    let mut entries = String::new();
    let mut nnz = 0usize;
    lcp.m.for_each_col(|j, rows, values| {
        for (k, &v) in values.iter().enumerate() {
            let i = rows.map_or(k, |r| r[k]);
            if v != 0.0 || rows.is_some() {
                nnz += 1;
                let _ = writeln!(entries, "{} {} {v:e}", i + 1, j + 1);
            }
        }
    });
    let mut text = String::from("%%MatrixMarket matrix coordinate real general\n");
    for c in comments {
        let _ = writeln!(text, "% {}", c.replace('\n', " "));
    }
    if let Some(b) = &lcp.blocks {
        let sizes: Vec<String> = b.iter().map(usize::to_string).collect();
        let _ = writeln!(text, "{BLOCKS} {}", sizes.join(" "));
    }
    let _ = writeln!(text, "{n} {n} {nnz}");
    text.push_str(&entries);
    crate::files::write_atomic(matrix, text.as_bytes())?;
    let mut qtext = String::with_capacity(24 * n);
    for v in &lcp.q {
        let _ = writeln!(qtext, "{v:e}");
    }
    crate::files::write_atomic(q, qtext.as_bytes())
}

/// Which triangle(s) the file stores.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Symmetry {
    General,
    Symmetric,
    SkewSymmetric,
}

impl Symmetry {
    fn name(self) -> &'static str {
        match self {
            Symmetry::General => "general",
            Symmetry::Symmetric => "symmetric",
            Symmetry::SkewSymmetric => "skew-symmetric",
        }
    }
}

/// Checks the banner line and returns the symmetry it declares.
fn banner(text: &str, file: &Path) -> Result<Symmetry, ReadError> {
    let err = |expected: &str, found: &str| ReadError::Parse {
        file: file.to_path_buf(),
        line: 1,
        expected: expected.to_string(),
        found: if found.is_empty() { "end of file".to_string() } else { found.to_string() },
    };
    let line = text.lines().next().unwrap_or("");
    let words: Vec<String> = line.split_whitespace().map(str::to_ascii_lowercase).collect();
    let word = |k: usize| words.get(k).map_or("", String::as_str);
    if word(0) != "%%matrixmarket" || word(1) != "matrix" {
        return Err(err("the banner \"%%MatrixMarket matrix coordinate real general\"", line.trim()));
    }
    match word(2) {
        "coordinate" => {}
        "array" => return Err(err("the coordinate format (dense \"array\" files are not supported)", word(2))),
        w => return Err(err("the format \"coordinate\"", w)),
    }
    match word(3) {
        "real" | "integer" => {}
        w @ ("complex" | "pattern") => {
            return Err(err("the field \"real\" or \"integer\" (complex and pattern matrices are not supported)", w))
        }
        w => return Err(err("the field \"real\" or \"integer\"", w)),
    }
    match word(4) {
        "general" => Ok(Symmetry::General),
        "symmetric" => Ok(Symmetry::Symmetric),
        "skew-symmetric" => Ok(Symmetry::SkewSymmetric),
        w => Err(err("the symmetry \"general\", \"symmetric\" or \"skew-symmetric\"", w)),
    }
}

/// A 1-based row or column index of entry `k`, returned 0-based.
fn index(t: &mut Tokens<'_>, n: usize, k: usize, what: &str) -> Result<(usize, usize), ReadError> {
    let (i, line) = t.integer_with(|| format!("the {what} index of entry {k}"))?;
    if i == 0 || i > n {
        return Err(t.error(line, format!("the {what} index of entry {k}, in 1..={n}"), i.to_string()));
    }
    Ok((i - 1, line))
}

/// All the values of the q file.
fn read_q(text: &str, file: &Path) -> Result<Vec<Real>, ReadError> {
    let mut t = Tokens::new(text, file, &['#', '%']);
    let mut q = Vec::new();
    while let Some((tok, line)) = t.next_token() {
        match tok.parse::<Real>() {
            Ok(v) if v.is_finite() => q.push(v),
            _ => return Err(t.error(line, format!("entry {} of q (a finite number)", q.len() + 1), tok)),
        }
    }
    Ok(q)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::lcp::matrix::DenseMatrix;

    const GENERAL: &str = "%%MatrixMarket matrix coordinate real general
% a comment
3 3 5
1 1 4.0
2 1 -1
  3\t3   2.5e0
1 3 1
1 1 1.0
";
    const Q3: &str = "# q\n1.0\n\n-2\n% last\n3e-1\n";

    fn lcp(m: &str, q: &str) -> Result<Lcp, ReadError> {
        parse(m, Path::new("m.mtx"), q, Path::new("q.txt"))
    }

    /// The (file, line, found) of the Parse error the inputs must give.
    fn parse_err(m: &str, q: &str) -> (String, usize, String) {
        match lcp(m, q) {
            Err(ReadError::Parse { file, line, found, .. }) => (file.display().to_string(), line, found),
            other => panic!("expected a Parse error, got {other:?}"),
        }
    }

    #[test]
    fn general_file_with_comments_and_repeated_entries() {
        let p = lcp(GENERAL, Q3).unwrap();
        assert!(matches!(p.m, Matrix::Sparse(_)));
        let want = DenseMatrix::from_rows(&[&[5.0, 0.0, 1.0], &[-1.0, 0.0, 0.0], &[0.0, 0.0, 2.5]]);
        assert_eq!(p.m.to_dense(), want);
        assert_eq!(p.q, vec![1.0, -2.0, 0.3]);
    }

    #[test]
    fn a_written_problem_reads_back_bit_for_bit_with_its_blocks() {
        let dir = tempfile::tempdir().unwrap();
        let (m, q) = (dir.path().join("p.mtx"), dir.path().join("p.q"));
        let dense = DenseMatrix::from_rows(&[&[0.1 + 0.2, 0.0, -1e-300], &[7.0, 1.0 / 3.0, 0.0], &[0.0, 0.0, 2.5e17]]);
        let p = Lcp::new(Matrix::Dense(dense), vec![-0.1, 1e-15, 3.0]).unwrap().with_blocks(vec![1, 2]).unwrap();
        write(&p, &m, &q, &["case 700/8/0/50 step 12".to_string()]).unwrap();
        let back = read(&m, &q).unwrap();
        assert_eq!(back.m.to_dense(), p.m.to_dense());
        assert_eq!(back.q, p.q);
        assert_eq!(back.blocks, Some(vec![1, 2]));
        assert!(std::fs::read_to_string(&m).unwrap().lines().nth(1).unwrap().contains("step 12"));
        // A bad block line names its line; blocks that do not sum to n are refused.
        let bad = GENERAL.replacen("% a comment", "% blocks: 1 x", 1);
        assert_eq!(parse_err(&bad, Q3), ("m.mtx".to_string(), 2, "x".to_string()));
        let bad = GENERAL.replacen("% a comment", "% blocks: 1 1", 1);
        assert!(matches!(lcp(&bad, Q3), Err(ReadError::Invalid { .. })));
    }

    #[test]
    fn symmetric_files_are_mirrored() {
        let m = "%%MatrixMarket matrix coordinate integer symmetric\n2 2 3\n1 1 2\n2 1 -1\n2 2 3\n";
        let p = lcp(m, "0\n0\n").unwrap();
        assert_eq!(p.m.to_dense(), DenseMatrix::from_rows(&[&[2.0, -1.0], &[-1.0, 3.0]]));
        let m = "%%MatrixMarket matrix coordinate real skew-symmetric\n2 2 1\n2 1 4\n";
        let p = lcp(m, "0 0").unwrap();
        assert_eq!(p.m.to_dense(), DenseMatrix::from_rows(&[&[0.0, -4.0], &[4.0, 0.0]]));
        // An upper-triangle entry in a symmetric file is an error, not a silent double.
        let m = "%%MatrixMarket matrix coordinate real symmetric\n2 2 1\n1 2 4\n";
        assert_eq!(parse_err(m, "0\n0").1, 3);
    }

    #[test]
    fn q_length_mismatch_names_the_q_file() {
        for q in ["1\n2\n", "1\n2\n3\n4\n"] {
            match lcp(GENERAL, q) {
                Err(ReadError::Invalid { file, message }) => {
                    assert_eq!(file, Path::new("q.txt"));
                    assert!(message.contains("3×3"), "{message}");
                }
                other => panic!("{other:?}"),
            }
        }
        assert_eq!(parse_err(GENERAL, "1\n\nx\n3\n"), ("q.txt".to_string(), 3, "x".to_string()));
    }

    #[test]
    fn unsupported_banners_are_rejected_on_line_1() {
        for (banner, found) in [
            ("%%MatrixMarket matrix array real general", "array"),
            ("%%MatrixMarket matrix coordinate complex general", "complex"),
            ("%%MatrixMarket matrix coordinate pattern general", "pattern"),
            ("%%MatrixMarket matrix coordinate real hermitian", "hermitian"),
        ] {
            let m = GENERAL.replacen("%%MatrixMarket matrix coordinate real general", banner, 1);
            assert_eq!(parse_err(&m, Q3), ("m.mtx".to_string(), 1, found.to_string()));
        }
        assert_eq!(parse_err("3 3 0\n", Q3).1, 1);
        assert_eq!(parse_err("", Q3).2, "end of file");
    }

    #[test]
    fn malformed_entries_name_their_line() {
        let (_, line, found) = parse_err(&GENERAL.replace("2 1 -1", "2 1 minus"), Q3);
        assert_eq!((line, found.as_str()), (5, "minus"));
        assert_eq!(parse_err(&GENERAL.replace("1 3 1", "1 4 1"), Q3).1, 7); // index out of range
        assert_eq!(parse_err(&GENERAL.replace("1 3 1", "0 3 1"), Q3).1, 7);
        assert_eq!(parse_err(&GENERAL.replace("3 3 5", "3 2 5"), Q3).1, 3); // not square
        assert_eq!(parse_err(&GENERAL.replace("3 3 5", "3 3 6"), Q3).2, "end of file"); // truncated
        assert_eq!(parse_err(&GENERAL.replace("3 3 5", "3 3 4"), Q3).1, 8); // data after the entries
        for cut in 0..GENERAL.len() - 3 {
            assert!(lcp(&GENERAL[..cut], Q3).is_err(), "cut at {cut}");
        }
    }
}
