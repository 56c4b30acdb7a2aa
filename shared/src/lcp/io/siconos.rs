//! The LCP `.dat` format of the Siconos numerics library.
//!
//! Whitespace-separated tokens: `n`, the storage type (0 dense, 1 sparse block), then the rows
//! and columns of M (both must be `n`).
//!
//! - Dense (0): rows and columns again, then the n² entries of M in **column-major** order (each
//!   printed line is a column).
//! - Sparse block (1): the number of stored blocks `nb`; the numbers of block rows `br` and block
//!   columns `bc`; `br` cumulative row offsets (the end row of each block row, the last is n);
//!   `bc` cumulative column offsets; the two fill counts `br + 1` and `nb`; the block-row pointer
//!   array (`br + 1` entries from 0 to `nb`: the blocks of block row r are numbers
//!   `ptr[r]..ptr[r+1]`); the block-column index of each of the `nb` blocks; then each stored
//!   block as its number followed by its entries in column-major order.
//!
//! Then the n entries of q. Anything after q is a comment.

use std::path::Path;

use super::{invalid, read_text, ReadError, Tokens};
use crate::lcp::matrix::{CscMatrix, DenseMatrix, Matrix};
use crate::lcp::problem::Lcp;
use crate::lcp::Real;

/// Reads a Siconos `.dat` LCP file.
pub fn read(path: &Path) -> Result<Lcp, ReadError> {
    parse(&read_text(path)?, path)
}

/// Parses the text of a Siconos `.dat` LCP file; `file` is only used to name it in errors.
///
/// Dense storage gives [`Matrix::Dense`]; sparse-block storage gives [`Matrix::Sparse`] (the
/// stored blocks' entries, explicit zeros included) and, when the block rows and block columns
/// coincide, the block partition of the unknowns ([`Lcp::blocks`]).
pub fn parse(text: &str, file: &Path) -> Result<Lcp, ReadError> {
    let mut t = Tokens::new(text, file, &[]);
    let (n, line) = t.integer("the problem size n")?;
    if n == 0 {
        return Err(t.error(line, "a positive problem size n", "0"));
    }
    let (storage, line) = t.integer("the storage type (0 dense, 1 sparse block)")?;
    if storage > 1 {
        return Err(t.error(line, "the storage type (0 dense, 1 sparse block)", storage.to_string()));
    }
    exact(&mut t, n, ROWS)?;
    exact(&mut t, n, COLUMNS)?;
    let stored = if storage == 0 { dense(&mut t, n)? } else { sparse_block(&mut t, n)? };
    let mut q = Vec::new();
    for i in 0..n {
        q.push(t.real_with(|| format!("entry {} of q (n = {n})", i + 1))?.0);
    }
    let (m, blocks) = match stored {
        Stored::Dense(data) => {
            let d = DenseMatrix::from_col_major(n, n, data)
                .ok_or_else(|| invalid(file, format!("M does not have {n}×{n} entries")))?;
            (Matrix::Dense(d), None)
        }
        Stored::Blocks { triplets, blocks } => {
            let s = CscMatrix::from_triplets(n, n, &triplets)
                .ok_or_else(|| invalid(file, "a block entry lies outside M".to_string()))?;
            (Matrix::Sparse(s), blocks)
        }
    };
    let lcp = Lcp::new(m, q).map_err(|e| invalid(file, e.to_string()))?;
    match blocks {
        Some(b) => lcp.with_blocks(b).map_err(|e| invalid(file, e.to_string())),
        None => Ok(lcp),
    }
}

const ROWS: &str = "the number of rows of M (n)";
const COLUMNS: &str = "the number of columns of M (M must be square)";

/// M as read, before q.
enum Stored {
    Dense(Vec<Real>),
    Blocks { triplets: Vec<(usize, usize, Real)>, blocks: Option<Vec<usize>> },
}

/// An integer that must equal `want`.
fn exact(t: &mut Tokens<'_>, want: usize, what: &str) -> Result<(), ReadError> {
    let (v, line) = t.integer(what)?;
    if v != want {
        return Err(t.error(line, format!("{what}: {want}"), v.to_string()));
    }
    Ok(())
}

/// The dense part: the dimensions again, then n² entries column by column.
fn dense(t: &mut Tokens<'_>, n: usize) -> Result<Stored, ReadError> {
    exact(t, n, ROWS)?;
    exact(t, n, COLUMNS)?;
    let count = n.checked_mul(n).ok_or_else(|| invalid(t.file(), format!("n = {n} is too large")))?;
    let mut data = Vec::new();
    for k in 0..count {
        let (v, _) = t.real_with(|| format!("entry ({}, {}) of M (column-major)", k % n + 1, k / n + 1))?;
        data.push(v);
    }
    Ok(Stored::Dense(data))
}

/// A count between 1 and `n`.
fn block_count(t: &mut Tokens<'_>, n: usize, what: &str) -> Result<usize, ReadError> {
    let (v, line) = t.integer(what)?;
    if v == 0 || v > n {
        return Err(t.error(line, format!("{what}, between 1 and n = {n}"), v.to_string()));
    }
    Ok(v)
}

/// `count` strictly increasing cumulative offsets, the last equal to `n`.
fn offsets(t: &mut Tokens<'_>, count: usize, n: usize, what: &str) -> Result<Vec<usize>, ReadError> {
    let mut v = Vec::new();
    let mut prev = 0;
    for b in 0..count {
        let (o, line) = t.integer_with(|| format!("cumulative block-{what} offset {}", b + 1))?;
        let last = b + 1 == count;
        if o <= prev || o > n || last != (o == n) {
            let expected = if last {
                format!("the last cumulative block-{what} offset, n = {n}")
            } else {
                format!("a cumulative block-{what} offset in {}..{n}", prev + 1)
            };
            return Err(t.error(line, expected, o.to_string()));
        }
        v.push(o);
        prev = o;
    }
    Ok(v)
}

/// Rows (or columns) `start..end` of block row (or column) `b`.
fn span(offsets: &[usize], b: usize) -> Option<(usize, usize)> {
    let start = if b == 0 { 0 } else { *offsets.get(b - 1)? };
    Some((start, *offsets.get(b)?))
}

/// The sparse-block part (everything between the dimensions and q).
fn sparse_block(t: &mut Tokens<'_>, n: usize) -> Result<Stored, ReadError> {
    let (nb, _) = t.integer("the number of stored blocks")?;
    let br = block_count(t, n, "the number of block rows")?;
    let bc = block_count(t, n, "the number of block columns")?;
    let row_end = offsets(t, br, n, "row")?;
    let col_end = offsets(t, bc, n, "column")?;
    exact(t, br + 1, "the first fill count (block rows + 1)")?;
    exact(t, nb, "the second fill count (stored blocks)")?;
    // Block-row pointers: 0 = ptr[0] ≤ ptr[1] ≤ … ≤ ptr[br] = nb.
    let mut row_ptr: Vec<usize> = Vec::new();
    for r in 0..=br {
        let (p, line) = t.integer_with(|| format!("block-row pointer {}", r + 1))?;
        let lo = if r == br { nb } else { row_ptr.last().copied().unwrap_or(0) };
        let hi = if r == 0 { 0 } else { nb };
        if !(lo..=hi).contains(&p) {
            let expected = format!("block-row pointer {} in {lo}..={hi} (rising from 0 to the {nb} blocks)", r + 1);
            return Err(t.error(line, expected, p.to_string()));
        }
        row_ptr.push(p);
    }
    // Block-column indices, no column twice in a block row.
    let mut block_row = Vec::new();
    let mut block_col = Vec::new();
    let mut used_by_row = vec![usize::MAX; bc];
    for (r, w) in row_ptr.windows(2).enumerate() {
        for k in w[0]..w[1] {
            let (c, line) = t.integer_with(|| format!("the block-column index of block {k}"))?;
            match used_by_row.get_mut(c) {
                None => return Err(t.error(line, format!("a block-column index below {bc}"), c.to_string())),
                Some(u) if *u == r => {
                    let expected = format!("a block-column index not used before in block row {r}");
                    return Err(t.error(line, expected, c.to_string()));
                }
                Some(u) => *u = r,
            }
            block_row.push(r);
            block_col.push(c);
        }
    }
    // The blocks, each as its number then its entries column by column.
    let mut seen = vec![false; nb];
    let mut triplets = Vec::new();
    for _ in 0..nb {
        let (k, line) = t.integer("a block number")?;
        match seen.get_mut(k) {
            None => return Err(t.error(line, format!("a block number below {nb}"), k.to_string())),
            Some(true) => return Err(t.error(line, "a block number not given before", k.to_string())),
            Some(s) => *s = true,
        }
        let rows = block_row.get(k).and_then(|&r| span(&row_end, r));
        let cols = block_col.get(k).and_then(|&c| span(&col_end, c));
        let (Some((r0, r1)), Some((c0, c1))) = (rows, cols) else {
            return Err(invalid(t.file(), format!("block {k} has no place in the block structure")));
        };
        for j in c0..c1 {
            for i in r0..r1 {
                let (v, _) = t.real_with(|| format!("entry ({}, {}) of block {k}", i - r0 + 1, j - c0 + 1))?;
                triplets.push((i, j, v));
            }
        }
    }
    let blocks =
        (row_end == col_end).then(|| row_end.iter().scan(0, |prev, &e| Some(e - std::mem::replace(prev, e))).collect());
    Ok(Stored::Blocks { triplets, blocks })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    // Verbatim copies of Siconos test files (Apache-2.0), tabs and trailing blanks included.
    const MURTY: &str = r#"6
0
6
6
6	6
1 0 0 0 0 0
2 1 0 0 0 0
2 2 1 0 0 0
2 2 2 1 0 0
2 2 2 2 1 0
2 2 2 2 2 1
-1 -1 -1 -1 -1 -1

# from Murty (1988) chapter 6
"#;
    const DEUDEU: &str = r#"2
0
2
2
2	2
  2.000000000000000000000000e+00   1.000000000000000000000000e+00 
  1.000000000000000000000000e+00   2.000000000000000000000000e+00 
 -5.000000000000000000000000e+00  -6.000000000000000000000000e+00 "#;
    const DEUDEU_BLOCK: &str = r#"2
1
2
2
1
1
1
2	
2	
2
1
0	1	
0	
0
                    2.000000e+00
                    1.000000e+00
                    1.000000e+00
                    2.000000e+00
 -5.000000000000000000000000e+00  -6.000000000000000000000000e+00 "#;
    const ORTIZ: &str = r#"4
0
4
4
4	4
  3.000000000000000000000000e+00  -1.000000000000000000000000e+00   0.000000000000000000000000e+00   0.000000000000000000000000e+00 
  1.000000000000000000000000e+00   2.000000000000000000000000e+00   1.000000000000000000000000e+00   0.000000000000000000000000e+00 
  0.000000000000000000000000e+00   1.000000000000000000000000e+00   3.000000000000000000000000e+00   1.000000000000000000000000e+00 
 -1.000000000000000000000000e+00   1.000000000000000000000000e+00  -1.000000000000000000000000e+00   2.000000000000000000000000e+00 
 -2.000000000000000000000000e+00   1.000000000000000000000000e+00  -1.000000000000000000000000e+00   1.000000000000000000000000e+00 "#;
    const ORTIZ_BLOCK: &str = r#"4
1
4
4
4
2
2
2	4	
2	4	
3
4
0	2	4	
0	1	0	1	
0
                    3.000000e+00
                   -1.000000e+00
                    1.000000e+00
                    2.000000e+00
1
                    0.000000e+00
                    1.000000e+00
                   -1.000000e+00
                    1.000000e+00
2
                    0.000000e+00
                    0.000000e+00
                    1.000000e+00
                    0.000000e+00
3
                    3.000000e+00
                    1.000000e+00
                   -1.000000e+00
                    2.000000e+00
 -2.000000000000000000000000e+00   1.000000000000000000000000e+00  -1.000000000000000000000000e+00   1.000000000000000000000000e+00 "#;
    /// lcp_trivial_block.dat, byte for byte (9 1×1 blocks), built rather than spelled out.
    fn trivial_block() -> String {
        let ones = "1\t2\t3\t4\t5\t6\t7\t8\t9\t\n";
        let mut s = format!("9\n1\n9\n9\n9\n9\n9\n{ones}{ones}10\n9\n0\t{ones}0\t1\t2\t3\t4\t5\t6\t7\t8\t\n");
        for k in 0..9 {
            s += &format!("{k}\n{:>32}\n", format!("{}.000000e+00", k + 1));
        }
        s + &" -1.000000000000000000000000e+00 ".repeat(9)
    }

    fn ok(text: &str) -> Lcp {
        parse(text, Path::new("t.dat")).unwrap()
    }

    /// The (line, expected, found) of the Parse error `text` must give.
    fn parse_err(text: &str) -> (usize, String, String) {
        match parse(text, Path::new("t.dat")) {
            Err(ReadError::Parse { line, expected, found, .. }) => (line, expected, found),
            other => panic!("expected a Parse error, got {other:?}"),
        }
    }

    /// `text` with its 1-based line `k` replaced.
    fn with_line(text: &str, k: usize, new: &str) -> String {
        text.lines().enumerate().map(|(i, l)| if i + 1 == k { new } else { l }).collect::<Vec<_>>().join("\n")
    }

    #[test]
    fn murty_is_upper_triangular() {
        let lcp = ok(MURTY);
        assert!(matches!(lcp.m, Matrix::Dense(_)));
        for i in 0..6 {
            for j in 0..6 {
                let want = if i == j {
                    1.0
                } else if i < j {
                    2.0
                } else {
                    0.0
                };
                assert_eq!(lcp.m.get(i, j), want, "M[{i}][{j}]");
            }
        }
        assert_eq!(lcp.q, vec![-1.0; 6]);
        assert!(lcp.blocks.is_none());
    }

    #[test]
    fn block_files_equal_their_dense_twins() {
        for (block, dense, sizes) in [(DEUDEU_BLOCK, DEUDEU, vec![2]), (ORTIZ_BLOCK, ORTIZ, vec![2, 2])] {
            let (b, d) = (ok(block), ok(dense));
            assert!(matches!(b.m, Matrix::Sparse(_)));
            assert_eq!(b.m.to_dense(), d.m.to_dense());
            assert_eq!(b.q, d.q);
            assert_eq!(b.blocks, Some(sizes));
        }
        let trivial = ok(&trivial_block());
        let mut diag = DenseMatrix::zeros(9, 9);
        (0..9).for_each(|i| diag.set(i, i, (i + 1) as Real));
        assert_eq!(trivial.m.to_dense(), diag);
        assert_eq!(trivial.q, vec![-1.0; 9]);
        assert_eq!(trivial.blocks, Some(vec![1; 9]));
    }

    #[test]
    fn malformed_dense_input_names_the_line() {
        let truncated: String = MURTY.lines().take(8).collect::<Vec<_>>().join("\n");
        assert_eq!(parse_err(&truncated).0, 8);
        assert_eq!(parse_err(&truncated).2, "end of file");
        let (line, expected, found) = parse_err(&with_line(MURTY, 8, "2 x 1 0 0 0"));
        assert_eq!((line, found.as_str()), (8, "x"));
        assert!(expected.contains("entry (2, 3) of M"), "{expected}");
        assert_eq!(parse_err(&with_line(MURTY, 12, "-1 -1 NaN -1 -1 -1")).0, 12);
        assert_eq!(parse_err(&with_line(MURTY, 4, "5")).0, 4); // not square
        assert_eq!(parse_err(&with_line(MURTY, 2, "2")).0, 2); // no storage type 2
        assert_eq!(parse_err(&with_line(MURTY, 1, "six")).0, 1);
        assert_eq!(parse_err("").2, "end of file");
    }

    #[test]
    fn malformed_block_input_names_the_line() {
        assert_eq!(parse_err(&with_line(ORTIZ_BLOCK, 8, "2\t3")).0, 8); // last row offset != n
        assert_eq!(parse_err(&with_line(ORTIZ_BLOCK, 9, "3\t2")).0, 9); // decreasing offsets
        assert_eq!(parse_err(&with_line(ORTIZ_BLOCK, 10, "2")).0, 10); // fill count
        assert_eq!(parse_err(&with_line(ORTIZ_BLOCK, 12, "0\t5\t4")).0, 12); // pointer > blocks
        assert_eq!(parse_err(&with_line(ORTIZ_BLOCK, 13, "0\t1\t0\t2")).0, 13); // column out of range
        assert_eq!(parse_err(&with_line(ORTIZ_BLOCK, 13, "0\t0\t0\t1")).0, 13); // column twice
        assert_eq!(parse_err(&with_line(ORTIZ_BLOCK, 19, "7")).0, 19); // block number out of range
        assert_eq!(parse_err(&with_line(ORTIZ_BLOCK, 19, "0")).0, 19); // block given twice
    }

    #[test]
    fn every_truncation_is_an_error_and_never_a_panic() {
        for text in [DEUDEU, ORTIZ_BLOCK, &trivial_block()] {
            // The last q entry starts after the final run of blanks before its text.
            let q_last = text.trim_end().rfind(char::is_whitespace).unwrap();
            for cut in 0..=q_last {
                assert!(parse(&text[..cut], Path::new("t.dat")).is_err(), "cut at {cut}");
            }
        }
    }
}
