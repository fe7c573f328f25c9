//! Low-rank + sparse decomposition (GoDec, Eq. 5), k-means and the automatic rank estimate
//! (Eq. 9, §5.1), and the saliency read off the sparse part (Eq. 7–8).
//!
//! - [`godec`]: `X = L + S + G`, rank(L) ≤ r, card(S) ≤ c, with the semantics of the authors'
//!   `GoDec.m` (DESIGN.md §1), seeded and deterministic.
//! - [`kmeans`]: k-means++ with restarts and GEMM distances, exactly invariant under a
//!   permutation of the points.
//! - [`rank`]: the paper's rank estimate (Eq. 9) with the numerical-rank guard.
//! - [`saliency_from_sparse`]: Eq. 7 / Eq. 8.

pub mod godec;
pub mod kmeans;
pub mod rank;

use crate::linalg::{Mat, MatRef, Par, dense};
use crate::{Error, Result};

/// A sparse matrix (#rows by #cols) in compressed-column form: the entries of column `j` are
/// `row_idx[col_ptr[j]..col_ptr[j+1]]` (strictly increasing) with `values` alongside. Used for
/// GoDec's sparse part S, whose `card` entries are ~3% of the feature matrix.
#[derive(Clone, Debug, PartialEq)]
pub struct SparsePart {
    nrows: usize,
    ncols: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<u32>,
    values: Vec<f64>,
}

impl SparsePart {
    /// An all-zero #nrows by #ncols sparse matrix.
    pub fn zeros(nrows: usize, ncols: usize) -> Self {
        SparsePart {
            nrows,
            ncols,
            col_ptr: vec![0; ncols + 1],
            row_idx: Vec::new(),
            values: Vec::new(),
        }
    }

    /// From `(row, col, value)` triplets in column-major order (by column, then row, no
    /// duplicates). Errors if they are out of range or out of order.
    pub fn from_sorted_triplets(
        nrows: usize,
        ncols: usize,
        triplets: impl IntoIterator<Item = (usize, usize, f64)>,
    ) -> Result<Self> {
        if nrows > u32::MAX as usize {
            return Err(Error::resource("sparse part: more than 2^32 rows"));
        }
        let mut col_ptr = vec![0usize; ncols + 1];
        let mut row_idx = Vec::new();
        let mut values = Vec::new();
        let mut last: Option<(usize, usize)> = None;
        for (i, j, v) in triplets {
            if i >= nrows || j >= ncols {
                return Err(Error::invalid(format!(
                    "sparse entry ({i}, {j}) outside a {nrows}x{ncols} matrix"
                )));
            }
            if let Some(prev) = last
                && (j, i) <= (prev.1, prev.0)
            {
                return Err(Error::invalid("sparse entries not in column-major order"));
            }
            last = Some((i, j));
            col_ptr[j + 1] += 1;
            row_idx.push(i as u32);
            values.push(v);
        }
        for j in 0..ncols {
            col_ptr[j + 1] += col_ptr[j];
        }
        Ok(SparsePart {
            nrows,
            ncols,
            col_ptr,
            row_idx,
            values,
        })
    }

    pub fn nrows(&self) -> usize {
        self.nrows
    }
    pub fn ncols(&self) -> usize {
        self.ncols
    }
    /// Number of stored entries (≤ `card`; exact zeros are never stored).
    pub fn nnz(&self) -> usize {
        self.values.len()
    }
    /// Column pointers (#cols + 1).
    pub fn col_ptr(&self) -> &[usize] {
        &self.col_ptr
    }
    /// Row index of every stored entry, column by column.
    pub fn row_indices(&self) -> &[u32] {
        &self.row_idx
    }
    /// Value of every stored entry, column by column.
    pub fn values(&self) -> &[f64] {
        &self.values
    }
    /// The stored entries of column `j` as `(rows, values)`.
    pub fn col(&self, j: usize) -> (&[u32], &[f64]) {
        let (a, b) = (self.col_ptr[j], self.col_ptr[j + 1]);
        (&self.row_idx[a..b], &self.values[a..b])
    }
    /// Entry `(i, j)` (0 where nothing is stored).
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let (rows, vals) = self.col(j);
        match rows.binary_search(&(i as u32)) {
            Ok(p) => vals[p],
            Err(_) => 0.0,
        }
    }
    /// All stored entries as `(row, col, value)`, column by column.
    pub fn iter(&self) -> impl Iterator<Item = (usize, usize, f64)> + '_ {
        (0..self.ncols).flat_map(move |j| {
            let (rows, vals) = self.col(j);
            rows.iter()
                .zip(vals)
                .map(move |(&i, &v)| (i as usize, j, v))
        })
    }
    /// `Σ_rows |S(row, j)|` for every column j (#cols values): the L1 norm of each column.
    pub fn column_abs_sums(&self) -> Vec<f64> {
        (0..self.ncols)
            .map(|j| self.col(j).1.iter().map(|v| v.abs()).sum())
            .collect()
    }
    /// The Frobenius norm.
    pub fn norm_f(&self) -> f64 {
        self.values.iter().map(|v| v * v).sum::<f64>().sqrt()
    }
    /// The dense #rows by #cols matrix (for tests and small problems).
    pub fn to_dense(&self) -> Mat<f64> {
        let mut m = Mat::zeros(self.nrows, self.ncols);
        for (i, j, v) in self.iter() {
            m[(i, j)] = v;
        }
        m
    }
}

/// A rank-r matrix kept as its factors: `L = left · right`, `left` #rows by r, `right` r by #cols.
/// GoDec's low-rank part at 81 × 1M would be 650 MB dense; its factors are r/81 of that.
#[derive(Clone, Debug)]
pub struct LowRank {
    pub left: Mat<f64>,
    pub right: Mat<f64>,
}

impl LowRank {
    pub fn nrows(&self) -> usize {
        self.left.nrows()
    }
    pub fn ncols(&self) -> usize {
        self.right.ncols()
    }
    /// The number of factor columns r (the rank is at most r).
    pub fn rank(&self) -> usize {
        self.left.ncols()
    }
    /// Entry `(i, j)`.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        (0..self.rank())
            .map(|k| self.left[(i, k)] * self.right[(k, j)])
            .sum()
    }
    /// The dense #rows by #cols matrix.
    pub fn to_dense(&self, par: Par) -> Mat<f64> {
        dense::mul(self.left.as_ref(), self.right.as_ref(), par)
    }
}

/// Eq. 7 / Eq. 8: per-vertex saliency from the sparse part of a subspace,
/// `s_i = Σ_rows |S(row, 2i)| + |S(row, 2i+1)|` (columns 2i = f_i^h, 2i+1 = f_i^l, 0-based).
///
/// `s` #features by 2n → n values. Errors if the column count is odd.
pub fn saliency_from_sparse(s: &SparsePart) -> Result<Vec<f64>> {
    if s.ncols() % 2 != 0 {
        return Err(Error::invalid(format!(
            "saliency needs two columns per vertex, got {} columns",
            s.ncols()
        )));
    }
    let c = s.column_abs_sums();
    Ok(c.chunks_exact(2).map(|p| p[0] + p[1]).collect())
}

/// Eq. 7 for a dense sparse-part matrix `s` (#features by 2n) → n values.
pub fn saliency_from_dense(s: MatRef<'_, f64>) -> Result<Vec<f64>> {
    if s.ncols() % 2 != 0 {
        return Err(Error::invalid(format!(
            "saliency needs two columns per vertex, got {} columns",
            s.ncols()
        )));
    }
    Ok((0..s.ncols() / 2)
        .map(|i| {
            (0..s.nrows())
                .map(|r| s[(r, 2 * i)].abs() + s[(r, 2 * i + 1)].abs())
                .sum()
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sparse_roundtrip_and_saliency() {
        let s = SparsePart::from_sorted_triplets(
            3,
            4,
            vec![(0, 0, 1.0), (2, 0, -2.0), (1, 1, 3.0), (0, 3, -4.0)],
        )
        .unwrap();
        assert_eq!(s.nnz(), 4);
        assert_eq!(s.get(2, 0), -2.0);
        assert_eq!(s.get(1, 0), 0.0);
        assert_eq!(s.column_abs_sums(), vec![3.0, 3.0, 0.0, 4.0]);
        assert_eq!(saliency_from_sparse(&s).unwrap(), vec![6.0, 4.0]);
        let d = s.to_dense();
        assert_eq!(saliency_from_dense(d.as_ref()).unwrap(), vec![6.0, 4.0]);
        let back: Vec<_> = s.iter().collect();
        assert_eq!(back.len(), 4);
        assert!(SparsePart::from_sorted_triplets(3, 4, vec![(1, 1, 1.0), (0, 1, 1.0)]).is_err());
        assert!(SparsePart::from_sorted_triplets(3, 4, vec![(3, 1, 1.0)]).is_err());
        let odd = SparsePart::zeros(2, 3);
        assert!(saliency_from_sparse(&odd).is_err());
    }
}
