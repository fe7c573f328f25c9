//! Biharmonic embedding and distances (Eq. 2), block distances by GEMM, and the exact Dmax.
//!
//! With the m smallest eigenpairs `(λ_k, φ_k)` of `L φ = λ M φ` (k = 1..m, λ₁ ≈ 0 the constant
//! mode), the biharmonic distance of Eq. 2 is
//!
//! `D(i,j)² = Σ_{k=2..m} (φ_k(i) − φ_k(j))² / λ_k²`,
//!
//! the Euclidean distance between rows i and j of the embedding `W = Φ[:,2..m] · diag(1/λ)`
//! (#V by m−1). [`Embedding`] stores W by rows (one row per vertex, contiguous) together with
//! the squared row norms, so a block of distance fields is one GEMM:
//! `D² = ‖w_i‖² + ‖w_j‖² − 2 w_i·w_j`, clamped at 0.
//!
//! Dmax (DESIGN.md §1) is the exact diameter of the rows of W, found without an all-pairs pass:
//! a farthest-point sweep gives a lower bound, then a branch-and-bound over tiles of vertices
//! ([`Tiling`]) evaluates only the tile pairs whose upper bound exceeds the best pair so far.

use crate::linalg::{Mat, MatMut, MatRef, Par};
use crate::{Error, Result};
use std::ops::Range;

/// The biharmonic embedding `W = Φ[:,2..m] · diag(1/λ)` of Eq. 2.
///
/// - rows: #V by `dim` (= m − 1), row i is vertex i, stored row-major (contiguous rows)
/// - squared row norms `‖w_i‖²`, #V
#[derive(Clone, Debug)]
pub struct Embedding {
    n: usize,
    dim: usize,
    rows: Vec<f64>,
    sqn: Vec<f64>,
}

impl Embedding {
    /// Builds W from the spectrum.
    ///
    /// - `values`   m eigenvalues, ascending, `values[0]` ≈ 0 the constant mode (skipped)
    /// - `vectors`  #V by m eigenvectors Φ (M-orthonormal columns)
    ///
    /// `W[i][k−1] = Φ[i][k] / λ_k` for k = 1..m−1 (0-based). Errors (`Numerical`) when the
    /// shapes disagree, m < 2, an eigenvalue beyond the first is not finite and positive, or an
    /// eigenvector entry is not finite.
    pub fn new(values: &[f64], vectors: MatRef<'_, f64>) -> Result<Embedding> {
        let (n, m) = (vectors.nrows(), vectors.ncols());
        if values.len() != m {
            return Err(Error::numerical(format!(
                "biharmonic embedding: {} eigenvalues for {} eigenvectors",
                values.len(),
                m
            )));
        }
        if m < 2 {
            return Err(Error::numerical(
                "biharmonic embedding needs at least 2 eigenpairs (the constant mode and one more)",
            ));
        }
        if let Some((k, &l)) = values
            .iter()
            .enumerate()
            .skip(1)
            .find(|(_, l)| !(l.is_finite() && **l > 0.0))
        {
            return Err(Error::numerical(format!(
                "biharmonic embedding: eigenvalue {} is {l}, expected finite and > 0",
                k + 1
            )));
        }
        let dim = m - 1;
        let mut rows = vec![0.0; n * dim];
        // the transpose in chunks of rows that stay in cache (a column at a time over all n
        // rows touched a new cache line per entry)
        const CHUNK: usize = 128;
        rows.chunks_mut(CHUNK * dim)
            .enumerate()
            .for_each(|(c, out)| {
                let i0 = c * CHUNK;
                let len = out.len() / dim;
                for k in 1..m {
                    let col = vectors.col(k).subrows(i0, len);
                    let lam = values[k];
                    for i in 0..len {
                        out[i * dim + k - 1] = col[i] / lam;
                    }
                }
            });
        if rows.iter().any(|x| !x.is_finite()) {
            return Err(Error::numerical(
                "biharmonic embedding: an eigenvector entry is not finite",
            ));
        }
        Ok(Self::from_rows(n, dim, rows))
    }

    /// W given directly: `rows` #V·dim values, row-major (row i = vertex i).
    ///
    /// Panics if `rows.len() != n * dim` (an invariant of the caller).
    pub fn from_rows(n: usize, dim: usize, rows: Vec<f64>) -> Embedding {
        assert_eq!(rows.len(), n * dim, "Embedding::from_rows: wrong length");
        let sqn = (0..n)
            .map(|i| rows[i * dim..(i + 1) * dim].iter().map(|x| x * x).sum())
            .collect();
        Embedding { n, dim, rows, sqn }
    }

    /// Number of vertices #V.
    pub fn n(&self) -> usize {
        self.n
    }
    /// Embedding dimension m − 1.
    pub fn dim(&self) -> usize {
        self.dim
    }
    /// Row i of W (`dim` values).
    #[inline]
    pub fn row(&self, i: usize) -> &[f64] {
        &self.rows[i * self.dim..(i + 1) * self.dim]
    }
    /// All of W, row-major #V by `dim`.
    pub fn rows(&self) -> &[f64] {
        &self.rows
    }
    /// W as a #V by `dim` matrix view.
    pub fn as_mat(&self) -> MatRef<'_, f64> {
        MatRef::from_row_major_slice(&self.rows, self.n, self.dim)
    }
    /// Squared row norms `‖w_i‖²`, #V.
    pub fn sq_norms(&self) -> &[f64] {
        &self.sqn
    }

    /// The distance field `D(i,·)` of Eq. 2 by direct differences (no cancellation), #V.
    pub fn distance_from(&self, i: usize) -> Vec<f64> {
        let wi = self.row(i);
        (0..self.n)
            .map(|j| {
                self.row(j)
                    .iter()
                    .zip(wi)
                    .map(|(a, b)| (a - b) * (a - b))
                    .sum::<f64>()
                    .sqrt()
            })
            .collect()
    }

    /// Distance D(i,j) of one pair by direct differences.
    pub fn distance(&self, i: usize, j: usize) -> f64 {
        self.row(i)
            .iter()
            .zip(self.row(j))
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            .sqrt()
    }

    /// Distance fields from a block of sources by one GEMM:
    /// `D(s,j) = sqrt(max(0, ‖w_s‖² + ‖w_j‖² − 2 w_s·w_j))`, the source's own entry exactly 0.
    ///
    /// - `sources`  B vertex indices (each < #V)
    /// - returns    B by #V
    pub fn block_distances(&self, sources: &[usize], par: Par) -> Mat<f64> {
        let mut out = Mat::<f64>::zeros(sources.len(), self.n);
        self.block_distances_into(sources, out.as_mut(), par);
        out
    }

    /// [`Embedding::block_distances`] into a caller's B by #V buffer.
    pub fn block_distances_into(&self, sources: &[usize], mut out: MatMut<'_, f64>, par: Par) {
        assert_eq!(out.nrows(), sources.len());
        assert_eq!(out.ncols(), self.n);
        let b = sources.len();
        let mut lhs = vec![0.0; b * self.dim];
        for (r, &s) in sources.iter().enumerate() {
            lhs[r * self.dim..(r + 1) * self.dim].copy_from_slice(self.row(s));
        }
        let lhs = MatRef::from_row_major_slice(&lhs, b, self.dim);
        crate::linalg::matmul(out.as_mut(), lhs, self.as_mat().transpose(), -2.0, par);
        for (r, &s) in sources.iter().enumerate() {
            let qs = self.sqn[s];
            for j in 0..self.n {
                let v = (qs + self.sqn[j]) + out[(r, j)];
                out[(r, j)] = if j == s { 0.0 } else { v.max(0.0).sqrt() };
            }
        }
    }

    /// The exact Dmax = max over all pairs of D(i,j) (see [`Embedding::dmax_report`]).
    pub fn dmax(&self, par: Par) -> f64 {
        self.dmax_report(par).dmax
    }

    /// The exact Dmax with how it was found.
    ///
    /// 1. Lower bound: farthest-point sweep of [`DMAX_SWEEP_SOURCES`] sources, starting at the
    ///    vertex with the largest ‖w_i‖ (first on ties), each next source the vertex farthest
    ///    from all chosen ones; the largest distance seen is the bound.
    /// 2. Branch-and-bound over the pairs of tiles of a [`Tiling`]: an upper bound per tile pair
    ///    from bounding balls in the embedding (and boxes on the leading coordinates); pairs are
    ///    evaluated by GEMM in decreasing order of their bound until every remaining bound is
    ///    below the best pair found. No all-pairs pass.
    ///
    /// The returned value is the direct-difference distance of the farthest pair.
    pub fn dmax_report(&self, par: Par) -> DmaxReport {
        let n = self.n;
        if n < 2 {
            return DmaxReport {
                dmax: 0.0,
                pair: (0, 0),
                sweep_bound: 0.0,
                sweep_sources: Vec::new(),
                tile_pairs: 0,
                tile_pairs_evaluated: 0,
            };
        }
        // 1. farthest-point sweep
        let start = argmax_first(&self.sqn);
        let mut mind = vec![f64::INFINITY; n];
        let mut cur = start;
        let mut best = (0.0f64, (start, start));
        let mut sweep_sources = Vec::new();
        for _ in 0..DMAX_SWEEP_SOURCES.min(n) {
            sweep_sources.push(cur);
            let d = self.distance_from(cur);
            let j = argmax_first(&d);
            if d[j] > best.0 {
                best = (d[j], (cur.min(j), cur.max(j)));
            }
            for (m, x) in mind.iter_mut().zip(&d) {
                *m = m.min(*x);
            }
            cur = argmax_first(&mind);
        }
        let sweep_bound = best.0;

        // 2. branch-and-bound over tile pairs
        let tiling = Tiling::new(self, DEFAULT_TILE, DEFAULT_SPLIT_COORDS);
        let bounds = TileBounds::new(self, &tiling, DEFAULT_PREFIX, None);
        let nt = tiling.n_tiles();
        let mut cands: Vec<(f64, usize, usize)> = Vec::new();
        for a in 0..nt {
            for b in a..nt {
                let ub = bounds.upper_bound(a, b);
                if ub * (1.0 + 1e-9) >= best.0 {
                    cands.push((ub, a, b));
                }
            }
        }
        cands.sort_by(|x, y| y.0.total_cmp(&x.0).then((x.1, x.2).cmp(&(y.1, y.2))));
        let tile_pairs = nt * (nt + 1) / 2;
        let mut evaluated = 0usize;
        let threads = par.degree().max(1);
        let chunk = 4 * threads;
        let wn = tiling.reordered_rows(self);
        let sqn_new: Vec<f64> = tiling.perm().iter().map(|&o| self.sqn[o]).collect();
        let mut pos = 0;
        with_pool(threads, || {
            use rayon::prelude::*;
            while pos < cands.len() {
                // candidates are sorted by bound: once one is below the best, all are
                if cands[pos].0 * (1.0 + 1e-9) < best.0 {
                    break;
                }
                let end = (pos + chunk).min(cands.len());
                let batch: Vec<(f64, usize, usize)> = cands[pos..end]
                    .iter()
                    .filter(|c| c.0 * (1.0 + 1e-9) >= best.0)
                    .copied()
                    .collect();
                evaluated += batch.len();
                let found: Vec<(f64, (usize, usize))> = batch
                    .par_iter()
                    .map(|&(_, a, b)| {
                        tile_pair_max(&wn, &sqn_new, self.dim, tiling.range(a), tiling.range(b))
                    })
                    .collect();
                for (v, (i, j)) in found {
                    let (oi, oj) = (tiling.perm()[i], tiling.perm()[j]);
                    let pair = (oi.min(oj), oi.max(oj));
                    if v > best.0 || (v == best.0 && pair < best.1) {
                        best = (v, pair);
                    }
                }
                pos = end;
            }
        });
        let (i, j) = best.1;
        let dmax = self.distance(i, j).max(sweep_bound);
        DmaxReport {
            dmax,
            pair: (i, j),
            sweep_bound,
            sweep_sources,
            tile_pairs,
            tile_pairs_evaluated: evaluated,
        }
    }
}

/// Number of farthest-point sweep sources for the Dmax lower bound.
pub const DMAX_SWEEP_SOURCES: usize = 16;
/// Default tile size (vertices per tile) of the embedding tiling.
pub const DEFAULT_TILE: usize = 256;
/// Default number of leading embedding coordinates used to split tiles.
pub const DEFAULT_SPLIT_COORDS: usize = 8;
/// Default number of leading embedding coordinates in the tile boxes (the prune's prefix K).
pub const DEFAULT_PREFIX: usize = 8;

/// How [`Embedding::dmax_report`] found Dmax.
#[derive(Clone, Debug, PartialEq)]
pub struct DmaxReport {
    /// Exact max over all pairs of D(i,j).
    pub dmax: f64,
    /// A farthest pair (i < j, vertex indices), D(i,j) = dmax.
    pub pair: (usize, usize),
    /// Lower bound from the farthest-point sweep.
    pub sweep_bound: f64,
    /// Sources of the sweep, in order.
    pub sweep_sources: Vec<usize>,
    /// Tile pairs (unordered, with repetition) of the tiling.
    pub tile_pairs: usize,
    /// Tile pairs evaluated by GEMM (the rest were bounded away).
    pub tile_pairs_evaluated: usize,
}

/// Max of D² over a tile pair by GEMM, with its (reordered) vertex pair.
fn tile_pair_max(
    wn: &[f64],
    sqn: &[f64],
    dim: usize,
    a: Range<usize>,
    b: Range<usize>,
) -> (f64, (usize, usize)) {
    let la = MatRef::from_row_major_slice(&wn[a.start * dim..a.end * dim], a.len(), dim);
    let lb = MatRef::from_row_major_slice(&wn[b.start * dim..b.end * dim], b.len(), dim);
    let mut g = Mat::<f64>::zeros(a.len(), b.len());
    crate::linalg::matmul(g.as_mut(), la, lb.transpose(), -2.0, Par::Seq);
    let mut best = (-1.0f64, (a.start, a.start));
    for (jj, j) in b.clone().enumerate() {
        let col = g.col(jj);
        for (ii, i) in a.clone().enumerate() {
            let v = (sqn[i] + sqn[j]) + col[ii];
            if v > best.0 {
                best = (v, (i, j));
            }
        }
    }
    (best.0.max(0.0).sqrt(), best.1)
}

/// Index of the first maximum (NaN never wins).
fn argmax_first(x: &[f64]) -> usize {
    let mut k = 0;
    for (i, v) in x.iter().enumerate() {
        if *v > x[k] {
            k = i;
        }
    }
    k
}

/// Runs `f` inside a rayon pool of exactly `threads` threads (the current thread for 1).
pub(crate) fn with_pool<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> R {
    if threads <= 1 {
        return f();
    }
    match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
        Ok(pool) => pool.install(f),
        Err(_) => f(),
    }
}

/// A reordering of the vertices into tiles that are compact in the embedding: recursive
/// splits (a k-d tree) on the leading coordinates of W, each split along the coordinate of
/// largest spread at a multiple of the tile size, so every tile has exactly `tile` vertices
/// except the last one.
///
/// New index v′ (tile order) ↔ vertex `perm[v′]`; tile t holds the new indices
/// `t·tile .. min((t+1)·tile, #V)`.
#[derive(Clone, Debug)]
pub struct Tiling {
    perm: Vec<usize>,
    inv: Vec<usize>,
    tile: usize,
}

impl Tiling {
    /// Tiles of `tile` vertices (≥ 1) from splits on the first `split_coords` coordinates.
    /// Deterministic (ties broken by vertex index).
    pub fn new(emb: &Embedding, tile: usize, split_coords: usize) -> Tiling {
        Self::nested(emb, tile, tile, split_coords)
    }

    /// [`Tiling::new`] with the vertices inside every tile ordered by the same splits down to
    /// runs of `group` vertices (≥ 1; a power of two dividing `tile` for aligned groups), so
    /// the groups of [`Tiling::regrouped`]`(group)` are compact in the embedding too. The
    /// tiles hold the same vertices as with [`Tiling::new`]; only the order inside them
    /// differs.
    pub fn nested(emb: &Embedding, tile: usize, group: usize, split_coords: usize) -> Tiling {
        let tile = tile.max(1);
        let group = group.clamp(1, tile);
        let n = emb.n();
        let kmax = split_coords.clamp(1, emb.dim().max(1)).min(emb.dim());
        let mut idx: Vec<usize> = (0..n).collect();
        if kmax > 0 {
            split(emb, &mut idx, tile, kmax);
            if group < tile {
                for t in idx.chunks_mut(tile) {
                    split(emb, t, group, kmax);
                }
            }
        }
        let mut inv = vec![0; n];
        for (new, &old) in idx.iter().enumerate() {
            inv[old] = new;
        }
        Tiling {
            perm: idx,
            inv,
            tile,
        }
    }
    /// new index → vertex, #V.
    pub fn perm(&self) -> &[usize] {
        &self.perm
    }
    /// vertex → new index, #V.
    pub fn inv(&self) -> &[usize] {
        &self.inv
    }
    /// Vertices per tile (the last tile may have fewer).
    pub fn tile_size(&self) -> usize {
        self.tile
    }
    /// Number of tiles.
    pub fn n_tiles(&self) -> usize {
        self.perm.len().div_ceil(self.tile)
    }
    /// New indices of tile t.
    pub fn range(&self, t: usize) -> Range<usize> {
        t * self.tile..((t + 1) * self.tile).min(self.perm.len())
    }
    /// Tile of new index v′.
    #[inline]
    pub fn tile_of(&self, new: usize) -> usize {
        new / self.tile
    }
    /// The same vertex order cut into tiles of `tile` (≥ 1) vertices: with `tile` dividing
    /// [`Tiling::tile_size`], the finer tiles (groups) nest in these.
    pub fn regrouped(&self, tile: usize) -> Tiling {
        Tiling {
            perm: self.perm.clone(),
            inv: self.inv.clone(),
            tile: tile.max(1),
        }
    }
    /// W reordered to tile order: row v′ = row `perm[v′]`, #V by dim row-major.
    pub fn reordered_rows(&self, emb: &Embedding) -> Vec<f64> {
        let mut out = Vec::with_capacity(emb.n() * emb.dim());
        for &o in &self.perm {
            out.extend_from_slice(emb.row(o));
        }
        out
    }
}

fn split(emb: &Embedding, idx: &mut [usize], tile: usize, kmax: usize) {
    let len = idx.len();
    if len <= tile {
        return;
    }
    let c = len.div_ceil(tile);
    let left = (c / 2) * tile;
    let mut best = (f64::NEG_INFINITY, 0);
    for k in 0..kmax {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for &i in idx.iter() {
            let x = emb.row(i)[k];
            lo = lo.min(x);
            hi = hi.max(x);
        }
        if hi - lo > best.0 {
            best = (hi - lo, k);
        }
    }
    let k = best.1;
    idx.select_nth_unstable_by(left, |&a, &b| {
        emb.row(a)[k].total_cmp(&emb.row(b)[k]).then(a.cmp(&b))
    });
    let (l, r) = idx.split_at_mut(left);
    split(emb, l, tile, kmax);
    split(emb, r, tile, kmax);
}

/// Bounds of every tile of a [`Tiling`] in the embedding, for the exact prunes:
///
/// - a box over the first K coordinates of the tile's own vertices (`lo`, `hi`, tiles by K),
///   and optionally an *extended* box over the tile's vertices and their mesh neighbours;
/// - a ball over the remaining coordinates K..dim (centre = mean of the own rows, radius over
///   the own and over the extended vertex set);
/// - a ball over all coordinates (centre, radius) for the Dmax upper bound.
#[derive(Clone, Debug)]
pub struct TileBounds {
    k: usize,
    lo: Vec<f64>,
    hi: Vec<f64>,
    lo_ext: Vec<f64>,
    hi_ext: Vec<f64>,
    tail_c: Vec<f64>,
    tail_r: Vec<f64>,
    tail_r_ext: Vec<f64>,
    full_c: Vec<f64>,
    full_r: Vec<f64>,
    tail_dim: usize,
}

impl TileBounds {
    /// Bounds with a box prefix of `prefix` coordinates. `neighbours`: for the extended sets,
    /// a CSR adjacency in NEW indices (`(offsets #V+1, targets)`); `None` = extended = own.
    pub fn new(
        emb: &Embedding,
        tiling: &Tiling,
        prefix: usize,
        neighbours: Option<(&[usize], &[usize])>,
    ) -> TileBounds {
        let dim = emb.dim();
        let k = prefix.min(dim);
        let td = dim - k;
        let nt = tiling.n_tiles();
        let mut b = TileBounds {
            k,
            lo: vec![f64::INFINITY; nt * k],
            hi: vec![f64::NEG_INFINITY; nt * k],
            lo_ext: vec![f64::INFINITY; nt * k],
            hi_ext: vec![f64::NEG_INFINITY; nt * k],
            tail_c: vec![0.0; nt * td],
            tail_r: vec![0.0; nt],
            tail_r_ext: vec![0.0; nt],
            full_c: vec![0.0; nt * dim],
            full_r: vec![0.0; nt],
            tail_dim: td,
        };
        let perm = tiling.perm();
        for t in 0..nt {
            let r = tiling.range(t);
            let cnt = r.len() as f64;
            let fc = &mut b.full_c[t * dim..(t + 1) * dim];
            for v in r.clone() {
                let w = emb.row(perm[v]);
                for q in 0..dim {
                    fc[q] += w[q];
                }
                for (q, &x) in w.iter().enumerate().take(k) {
                    b.lo[t * k + q] = b.lo[t * k + q].min(x);
                    b.hi[t * k + q] = b.hi[t * k + q].max(x);
                }
            }
            for x in fc.iter_mut() {
                *x /= cnt;
            }
            b.tail_c[t * td..(t + 1) * td].copy_from_slice(&fc[k..]);
            let (mut rf, mut rt) = (0.0f64, 0.0f64);
            for v in r.clone() {
                let w = emb.row(perm[v]);
                rf = rf.max(dist(w, fc));
                rt = rt.max(dist(&w[k..], &fc[k..]));
            }
            b.full_r[t] = rf;
            b.tail_r[t] = rt;
            // extended set: own vertices and their neighbours
            b.lo_ext[t * k..(t + 1) * k].copy_from_slice(&b.lo[t * k..(t + 1) * k]);
            b.hi_ext[t * k..(t + 1) * k].copy_from_slice(&b.hi[t * k..(t + 1) * k]);
            let mut rte = rt;
            if let Some((off, tgt)) = neighbours {
                let tc = &b.tail_c[t * td..(t + 1) * td];
                for v in r.clone() {
                    for &u in &tgt[off[v]..off[v + 1]] {
                        if tiling.tile_of(u) == t {
                            continue;
                        }
                        let w = emb.row(perm[u]);
                        for (q, &x) in w.iter().enumerate().take(k) {
                            b.lo_ext[t * k + q] = b.lo_ext[t * k + q].min(x);
                            b.hi_ext[t * k + q] = b.hi_ext[t * k + q].max(x);
                        }
                        rte = rte.max(dist(&w[k..], tc));
                    }
                }
            }
            b.tail_r_ext[t] = rte;
        }
        b
    }

    /// Upper bound of D over all pairs of tile `a` × tile `b` (own vertices): the smaller of
    /// the full-ball bound `‖c_a − c_b‖ + r_a + r_b` and the box-plus-tail-ball bound.
    pub fn upper_bound(&self, a: usize, b: usize) -> f64 {
        let dim = self.k + self.tail_dim;
        let ball = dist(
            &self.full_c[a * dim..(a + 1) * dim],
            &self.full_c[b * dim..(b + 1) * dim],
        ) + self.full_r[a]
            + self.full_r[b];
        let k = self.k;
        let mut s = 0.0;
        for q in 0..k {
            let g = (self.hi[a * k + q] - self.lo[b * k + q])
                .max(self.hi[b * k + q] - self.lo[a * k + q]);
            s += g * g;
        }
        let t = self.tail_centre_dist(a, b) + self.tail_r[a] + self.tail_r[b];
        ball.min((s + t * t).sqrt())
    }

    /// Lower bound of D² over source tile `s` (own vertices) × the EXTENDED vertex set of
    /// target tile `t`: squared box gaps on the first K coordinates plus the squared gap of
    /// the tail balls.
    pub fn lower_bound_sq(&self, s: usize, t: usize) -> f64 {
        self.lower_bound_sq_to(s, self, t)
    }

    /// [`TileBounds::lower_bound_sq`] with the target from other bounds of the same
    /// embedding and prefix (e.g. of a finer [`Tiling::regrouped`]): lower bound of D² over
    /// source tile `s` of `self` (own vertices) × the EXTENDED vertex set of tile `t` of
    /// `targets`.
    pub fn lower_bound_sq_to(&self, s: usize, targets: &TileBounds, t: usize) -> f64 {
        let k = self.k;
        debug_assert!(targets.k == k && targets.tail_dim == self.tail_dim);
        let mut acc = 0.0;
        for q in 0..k {
            let g = (targets.lo_ext[t * k + q] - self.hi[s * k + q])
                .max(self.lo[s * k + q] - targets.hi_ext[t * k + q])
                .max(0.0);
            acc += g * g;
        }
        let td = self.tail_dim;
        let c = dist(
            &self.tail_c[s * td..(s + 1) * td],
            &targets.tail_c[t * td..(t + 1) * td],
        );
        let tg = (c - self.tail_r[s] - targets.tail_r_ext[t]).max(0.0);
        acc + tg * tg
    }

    fn tail_centre_dist(&self, a: usize, b: usize) -> f64 {
        let td = self.tail_dim;
        dist(
            &self.tail_c[a * td..(a + 1) * td],
            &self.tail_c[b * td..(b + 1) * td],
        )
    }
}

#[inline]
fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}
