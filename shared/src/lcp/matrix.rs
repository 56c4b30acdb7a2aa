//! The LCP matrix: dense (column-major) or sparse (compressed sparse column).
//!
//! The solvers only need a handful of operations (`M z`, `Mᵀ z`, the diagonal, a column, an
//! entry), so the storage is ours and plain; faer views are made from it where a factorisation
//! needs them.

use crate::lcp::Real;

/// A dense matrix in column-major order: entry (i, j) is `data[i + j * nrows]`.
#[derive(Clone, Debug, PartialEq)]
pub struct DenseMatrix {
    nrows: usize,
    ncols: usize,
    data: Vec<Real>,
}

impl DenseMatrix {
    /// A zero matrix.
    pub fn zeros(nrows: usize, ncols: usize) -> Self {
        Self { nrows, ncols, data: vec![0.0; nrows * ncols] }
    }

    /// Makes this a zero `nrows` × `ncols` matrix, in the storage it has when that is enough.
    pub fn reset(&mut self, nrows: usize, ncols: usize) {
        (self.nrows, self.ncols) = (nrows, ncols);
        self.data.clear();
        self.data.resize(nrows * ncols, 0.0);
    }

    /// Wraps column-major data; `None` when the length does not match.
    pub fn from_col_major(nrows: usize, ncols: usize, data: Vec<Real>) -> Option<Self> {
        (data.len() == nrows * ncols).then_some(Self { nrows, ncols, data })
    }

    /// Builds a matrix from rows (convenient in tests).
    pub fn from_rows(rows: &[&[Real]]) -> Self {
        let nrows = rows.len();
        let ncols = rows.first().map_or(0, |r| r.len());
        let mut m = Self::zeros(nrows, ncols);
        for (i, row) in rows.iter().enumerate() {
            assert_eq!(row.len(), ncols, "ragged rows");
            for (j, &v) in row.iter().enumerate() {
                m.set(i, j, v);
            }
        }
        m
    }

    /// Number of rows.
    pub fn nrows(&self) -> usize {
        self.nrows
    }

    /// Number of columns.
    pub fn ncols(&self) -> usize {
        self.ncols
    }

    /// Entry (i, j).
    #[inline]
    pub fn get(&self, i: usize, j: usize) -> Real {
        self.data[i + j * self.nrows]
    }

    /// Sets entry (i, j).
    #[inline]
    pub fn set(&mut self, i: usize, j: usize, v: Real) {
        self.data[i + j * self.nrows] = v;
    }

    /// Column j as a slice.
    #[inline]
    pub fn col(&self, j: usize) -> &[Real] {
        &self.data[j * self.nrows..(j + 1) * self.nrows]
    }

    /// The column-major data.
    pub fn as_slice(&self) -> &[Real] {
        &self.data
    }
}

/// A sparse matrix in compressed sparse column form, row indices sorted within each column.
#[derive(Clone, Debug, PartialEq)]
pub struct CscMatrix {
    nrows: usize,
    ncols: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    values: Vec<Real>,
}

/// A stable counting sort of `items` by `key` in 0..buckets.
fn counting_sort<T: Copy>(items: &[T], buckets: usize, key: impl Fn(&T) -> usize) -> Vec<T> {
    let mut start = vec![0usize; buckets + 1];
    for t in items {
        start[key(t) + 1] += 1;
    }
    for b in 0..buckets {
        start[b + 1] += start[b];
    }
    let mut out: Vec<Option<T>> = vec![None; items.len()];
    for t in items {
        let k = key(t);
        out[start[k]] = Some(*t);
        start[k] += 1;
    }
    out.into_iter().flatten().collect()
}

impl CscMatrix {
    /// Builds from (row, col, value) triplets; duplicates are summed, explicit zeros kept
    /// (they are part of the pattern). `None` if an index is out of range.
    pub fn from_triplets(nrows: usize, ncols: usize, triplets: &[(usize, usize, Real)]) -> Option<Self> {
        if triplets.iter().any(|&(i, j, _)| i >= nrows || j >= ncols) {
            return None;
        }
        // Two stable counting sorts (by row, then by column): O(nnz + n), and duplicates are summed
        // in their input order, so the result is deterministic.
        let by_row = counting_sort(triplets, nrows, |t| t.0);
        let sorted = counting_sort(&by_row, ncols, |t| t.1);
        let mut col_ptr = vec![0usize; ncols + 1];
        let mut row_idx = Vec::with_capacity(sorted.len());
        let mut values: Vec<Real> = Vec::with_capacity(sorted.len());
        let mut last: Option<(usize, usize)> = None;
        for (i, j, v) in sorted {
            if last == Some((i, j)) {
                if let Some(x) = values.last_mut() {
                    *x += v;
                }
                continue;
            }
            last = Some((i, j));
            row_idx.push(i);
            values.push(v);
            col_ptr[j + 1] += 1;
        }
        for j in 0..ncols {
            col_ptr[j + 1] += col_ptr[j];
        }
        Some(Self { nrows, ncols, col_ptr, row_idx, values })
    }

    /// From compressed-column arrays; `None` unless `col_ptr` has `ncols + 1` non-decreasing
    /// entries ending at `row_idx.len() == values.len()` and each column's rows are strictly
    /// increasing and below `nrows`.
    pub fn from_parts(
        nrows: usize,
        ncols: usize,
        col_ptr: Vec<usize>,
        row_idx: Vec<usize>,
        values: Vec<Real>,
    ) -> Option<Self> {
        let ok = col_ptr.len() == ncols + 1
            && col_ptr.first() == Some(&0)
            && col_ptr.last() == Some(&row_idx.len())
            && row_idx.len() == values.len()
            && col_ptr.windows(2).all(|w| {
                w[0] <= w[1] && {
                    let rows = &row_idx[w[0]..w[1]];
                    rows.windows(2).all(|r| r[0] < r[1]) && rows.last().is_none_or(|&r| r < nrows)
                }
            });
        ok.then_some(Self { nrows, ncols, col_ptr, row_idx, values })
    }

    /// Converts a dense matrix, keeping only the non-zero entries.
    pub fn from_dense(d: &DenseMatrix) -> Self {
        let mut t = Vec::new();
        for j in 0..d.ncols() {
            for (i, &v) in d.col(j).iter().enumerate() {
                if v != 0.0 {
                    t.push((i, j, v));
                }
            }
        }
        // Indices come from the matrix itself, so they are in range.
        Self::from_triplets(d.nrows(), d.ncols(), &t).unwrap_or_else(|| unreachable!())
    }

    /// Number of rows.
    pub fn nrows(&self) -> usize {
        self.nrows
    }

    /// Number of columns.
    pub fn ncols(&self) -> usize {
        self.ncols
    }

    /// Stored entries.
    pub fn nnz(&self) -> usize {
        self.values.len()
    }

    /// Column pointers (length ncols + 1).
    pub fn col_ptr(&self) -> &[usize] {
        &self.col_ptr
    }

    /// Row indices of the stored entries.
    pub fn row_idx(&self) -> &[usize] {
        &self.row_idx
    }

    /// Values of the stored entries.
    pub fn values(&self) -> &[Real] {
        &self.values
    }

    /// Rows and values of column j.
    #[inline]
    pub fn col(&self, j: usize) -> (&[usize], &[Real]) {
        let r = self.col_ptr[j]..self.col_ptr[j + 1];
        (&self.row_idx[r.clone()], &self.values[r])
    }

    /// Entry (i, j) (binary search in the column).
    pub fn get(&self, i: usize, j: usize) -> Real {
        let (rows, vals) = self.col(j);
        rows.binary_search(&i).map_or(0.0, |k| vals[k])
    }

    /// The dense twin.
    pub fn to_dense(&self) -> DenseMatrix {
        let mut d = DenseMatrix::zeros(self.nrows, self.ncols);
        for j in 0..self.ncols {
            let (rows, vals) = self.col(j);
            for (&i, &v) in rows.iter().zip(vals) {
                d.set(i, j, v);
            }
        }
        d
    }
}

/// An LCP matrix in either storage.
#[derive(Clone, Debug, PartialEq)]
pub enum Matrix {
    /// Dense, column-major.
    Dense(DenseMatrix),
    /// Compressed sparse column.
    Sparse(CscMatrix),
}

impl Matrix {
    /// Number of rows.
    pub fn nrows(&self) -> usize {
        match self {
            Matrix::Dense(d) => d.nrows(),
            Matrix::Sparse(s) => s.nrows(),
        }
    }

    /// Number of columns.
    pub fn ncols(&self) -> usize {
        match self {
            Matrix::Dense(d) => d.ncols(),
            Matrix::Sparse(s) => s.ncols(),
        }
    }

    /// Entry (i, j).
    pub fn get(&self, i: usize, j: usize) -> Real {
        match self {
            Matrix::Dense(d) => d.get(i, j),
            Matrix::Sparse(s) => s.get(i, j),
        }
    }

    /// Number of stored entries (n² for dense).
    pub fn nnz(&self) -> usize {
        match self {
            Matrix::Dense(d) => d.nrows() * d.ncols(),
            Matrix::Sparse(s) => s.nnz(),
        }
    }

    /// `out = M x + c` (c may be omitted with zeros).
    pub fn mul_add(&self, x: &[Real], c: &[Real], out: &mut [Real]) {
        out.copy_from_slice(c);
        self.mul_acc(x, out);
    }

    /// `out += M x`.
    pub fn mul_acc(&self, x: &[Real], out: &mut [Real]) {
        self.for_each_col(|j, rows, vals| {
            let xj = x[j];
            if xj != 0.0 {
                match rows {
                    None => {
                        for (o, &v) in out.iter_mut().zip(vals) {
                            *o += v * xj;
                        }
                    }
                    Some(rows) => {
                        for (&i, &v) in rows.iter().zip(vals) {
                            out[i] += v * xj;
                        }
                    }
                }
            }
        });
    }

    /// `out = Mᵀ x`.
    pub fn mul_transpose(&self, x: &[Real], out: &mut [Real]) {
        self.for_each_col(|j, rows, vals| {
            out[j] = match rows {
                None => vals.iter().zip(x).map(|(v, xi)| v * xi).sum(),
                Some(rows) => rows.iter().zip(vals).map(|(&i, v)| v * x[i]).sum(),
            };
        });
    }

    /// Calls `f(j, rows, values)` for each column: `rows` is `None` for a dense column.
    #[inline]
    pub fn for_each_col(&self, mut f: impl FnMut(usize, Option<&[usize]>, &[Real])) {
        match self {
            Matrix::Dense(d) => (0..d.ncols()).for_each(|j| f(j, None, d.col(j))),
            Matrix::Sparse(s) => (0..s.ncols()).for_each(|j| {
                let (rows, vals) = s.col(j);
                f(j, Some(rows), vals)
            }),
        }
    }

    /// Calls `f(i, M[i, j])` for each stored entry of column `j` (every row of a dense column).
    #[inline]
    pub fn for_each_col_of(&self, j: usize, mut f: impl FnMut(usize, Real)) {
        match self {
            Matrix::Dense(d) => d.col(j).iter().enumerate().for_each(|(i, &v)| f(i, v)),
            Matrix::Sparse(s) => {
                let (rows, vals) = s.col(j);
                rows.iter().zip(vals).for_each(|(&i, &v)| f(i, v));
            }
        }
    }

    /// `out += a · M[:, j]`.
    #[inline]
    pub fn axpy_col(&self, j: usize, a: Real, out: &mut [Real]) {
        match self {
            Matrix::Dense(d) => {
                for (o, &v) in out.iter_mut().zip(d.col(j)) {
                    *o += a * v;
                }
            }
            Matrix::Sparse(s) => {
                let (rows, vals) = s.col(j);
                for (&i, &v) in rows.iter().zip(vals) {
                    out[i] += a * v;
                }
            }
        }
    }

    /// The diagonal.
    pub fn diagonal(&self) -> Vec<Real> {
        (0..self.nrows().min(self.ncols())).map(|i| self.get(i, i)).collect()
    }

    /// The dense twin (a copy).
    pub fn to_dense(&self) -> DenseMatrix {
        match self {
            Matrix::Dense(d) => d.clone(),
            Matrix::Sparse(s) => s.to_dense(),
        }
    }

    /// The largest absolute entry (‖M‖_max), used to scale certificate tolerances.
    pub fn max_abs(&self) -> Real {
        match self {
            Matrix::Dense(d) => d.as_slice().iter().fold(0.0, |a: Real, v| a.max(v.abs())),
            Matrix::Sparse(s) => s.values().iter().fold(0.0, |a: Real, v| a.max(v.abs())),
        }
    }

    /// True when any entry is NaN or infinite.
    pub fn has_non_finite(&self) -> bool {
        match self {
            Matrix::Dense(d) => d.as_slice().iter().any(|v| !v.is_finite()),
            Matrix::Sparse(s) => s.values().iter().any(|v| !v.is_finite()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dense_and_sparse_products_agree() {
        let d = DenseMatrix::from_rows(&[&[1.0, 0.0, 2.0], &[0.0, 3.0, 0.0], &[4.0, 0.0, 5.0]]);
        let s = Matrix::Sparse(CscMatrix::from_dense(&d));
        let d = Matrix::Dense(d);
        let x = [1.0, -2.0, 0.5];
        let c = [0.1, 0.2, 0.3];
        let (mut a, mut b) = ([0.0; 3], [0.0; 3]);
        d.mul_add(&x, &c, &mut a);
        s.mul_add(&x, &c, &mut b);
        assert_eq!(a, [1.0 + 1.0 + 0.1, -6.0 + 0.2, 4.0 + 2.5 + 0.3]);
        assert_eq!(a, b);
        d.mul_transpose(&x, &mut a);
        s.mul_transpose(&x, &mut b);
        assert_eq!(a, [1.0 + 2.0, -6.0, 2.0 + 2.5]);
        assert_eq!(a, b);
        assert_eq!(s.to_dense(), d.to_dense());
        assert_eq!(s.nnz(), 5);
    }

    #[test]
    fn triplets_sum_duplicates_and_reject_out_of_range() {
        let s = CscMatrix::from_triplets(2, 2, &[(0, 0, 1.0), (1, 0, 2.0), (0, 0, 3.0)]).unwrap();
        assert_eq!(s.get(0, 0), 4.0);
        assert_eq!(s.get(1, 0), 2.0);
        assert_eq!(s.get(1, 1), 0.0);
        assert!(CscMatrix::from_triplets(2, 2, &[(2, 0, 1.0)]).is_none());
    }
}
