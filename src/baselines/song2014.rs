//! Song, Liu, Martin, Rosin 2014, "Mesh saliency via spectral processing" (ACM TOG 33(1)) —
//! the second baseline of the paper's Fig. 4. Every point where the description left a choice
//! is listed, with the choice made, in `docs/song2014.md`.
//!
//! Single scale (Song §3, [`spectral_saliency`]):
//! 1. the graph Laplacian `L = D − W` of the mesh edges, `W_ij = 1/‖v_i − v_j‖²`,
//!    `D = diag(Σ_j W_ij)`, and its smallest eigenpairs `L φ_f = λ_f φ_f` (Euclidean
//!    orthonormal), the constant mode λ₁ = 0 set aside;
//! 2. the log-Laplacian spectrum `𝓛(f) = log λ_f`, its local average `𝒜 = h_n ∗ 𝓛` (an n-tap
//!    box filter, n = 9, replicate padding), the spectral irregularity `R(f) = |𝓛(f) − 𝒜(f)|`;
//! 3. back to the vertices: `S = Φ diag(exp R) Φᵀ ∘ W`, the saliency of vertex i the sum of
//!    row i of S. With the full spectrum `Σ_f φ_f φ_fᵀ = I` and `W_ii = 0`, so replacing
//!    `exp R` by `exp R − 1` changes nothing; we use `exp R − 1`, which is the paper's S with
//!    R = 0 (no irregularity) for the modes beyond the ones computed. Since `W = D − L`, row i
//!    sums to `s_i = Σ_f (e^{R_f} − 1)(d_i − λ_f) φ_f(i)²` exactly — O(#V·k), no edge pass.
//!    `s` is divided by its mean over the component (dimensionless, scale invariant).
//!
//! Multi-scale (Song §4, [`song2014`]): the mesh is Gaussian filtered at scale t (weights
//! `exp(−d²/(2t))` over the Euclidean ball of radius 2.5√t, the vertex included) and at the
//! per-vertex adaptive scale `k_i·t`, `k_i = c̄/ē_i + 1` (ē_i the mean length of the edges at
//! i; Song's Eq. 17), for t = s·ε², s ∈ {1, …, 5}, ε = 0.2 % of the bounding-box diagonal;
//! each level is the centre–surround difference `|S(M_t) − S(M_{kt})|` of the two filtered
//! meshes' single-scale saliency, and the saliency is the sum of the levels.
//!
//! Large meshes: Song simplified to ≈3.5k vertices (QSlim) because of the dense
//! eigendecomposition. Our sparse shift-invert solver works on the mesh itself up to
//! [`Song2014Params::max_vertices`]; a larger component is clustered into connected patches
//! (vertex clustering on a uniform grid, each cell split into its connected pieces), solved on
//! the patch graph and interpolated back (see [`Clustering`]).

use super::spatial::UniformGrid;
use crate::error::{Error, Result};
use crate::linalg::Par;
use crate::linalg::sparse::from_triplets;
use crate::mesh::topology::{Adjacency, components};
use crate::mesh::{TriMesh, norm, sub};
use crate::progress::Progress;
use crate::spectrum::{EigenSolver, EigsOptions};
use rayon::prelude::*;

/// Parameters of Song et al. 2014, with the paper's values as defaults where it gives them.
#[derive(Clone, Debug, PartialEq)]
pub struct Song2014Params {
    /// Number k of non-constant eigenpairs whose irregularity is mapped back (Song used the
    /// spectrum of a ≈3.5k-vertex simplification; see `docs/song2014.md` for this default).
    pub eigenpairs: usize,
    /// Taps n of the box filter h_n (Song: 9). Odd.
    pub taps: usize,
    /// ε as a fraction of the bounding-box diagonal (Song: 0.2 %).
    pub eps_fraction: f64,
    /// Lower bound of ε in mean edge lengths c̄ (ours, not Song's: 0.4, so that the smallest
    /// filter, of radius 2.5·ε, reaches the 1-ring; it only binds on meshes coarser than
    /// ≈ 20k vertices, see `docs/song2014.md`). 0 gives the paper's ε everywhere.
    pub min_eps_edges: f64,
    /// The filter scales t = s·ε², as the multiples s (Song: 1, 2, 3, 4, 5).
    pub scales: Vec<f64>,
    /// Gaussian kernel radius in units of √t (Song: 2.5).
    pub cutoff: f64,
    /// Largest component solved directly; larger ones are clustered to about this many patches.
    pub max_vertices: usize,
    /// Eigenvalues closer than this (relative) count as one multiple eigenvalue: their
    /// irregularities are averaged, so the result does not depend on the basis chosen inside
    /// a degenerate eigenspace.
    pub degenerate_tol: f64,
}

impl Default for Song2014Params {
    fn default() -> Self {
        Song2014Params {
            eigenpairs: 100,
            taps: 9,
            eps_fraction: 0.002,
            min_eps_edges: 0.4,
            scales: vec![1.0, 2.0, 3.0, 4.0, 5.0],
            cutoff: 2.5,
            max_vertices: 50_000,
            degenerate_tol: 1e-6,
        }
    }
}

impl Song2014Params {
    fn validate(&self) -> Result<()> {
        let bad = |what: String| Err(Error::usage(format!("song2014: {what}")));
        if self.eigenpairs == 0 {
            return bad("at least one eigenpair is needed".into());
        }
        if self.taps == 0 || self.taps % 2 == 0 {
            return bad(format!(
                "the box filter needs an odd tap count, got {}",
                self.taps
            ));
        }
        if !(self.eps_fraction.is_finite() && self.eps_fraction > 0.0) {
            return bad(format!(
                "eps fraction must be positive, got {}",
                self.eps_fraction
            ));
        }
        if self.scales.is_empty() || self.scales.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
            return bad(format!("scales must be positive, got {:?}", self.scales));
        }
        if !(self.min_eps_edges.is_finite() && self.min_eps_edges >= 0.0) {
            return bad(format!(
                "min_eps_edges must be ≥ 0, got {}",
                self.min_eps_edges
            ));
        }
        if !(self.cutoff.is_finite() && self.cutoff > 0.0) {
            return bad(format!("cutoff must be positive, got {}", self.cutoff));
        }
        if self.max_vertices < 100 {
            return bad(format!(
                "max_vertices must be ≥ 100, got {}",
                self.max_vertices
            ));
        }
        if !(self.degenerate_tol.is_finite() && self.degenerate_tol >= 0.0) {
            return bad(format!(
                "degenerate_tol must be ≥ 0, got {}",
                self.degenerate_tol
            ));
        }
        Ok(())
    }
}

/// The result of [`song2014`].
///
/// - `saliency`  #V: Σ of the levels
/// - `levels`    one #V vector per scale: |S(M_t) − S(M_{kt})|
/// - `components` what was done per connected component
#[derive(Clone, Debug, PartialEq)]
pub struct Song2014 {
    pub saliency: Vec<f64>,
    pub levels: Vec<Vec<f64>>,
    pub components: Vec<ComponentReport>,
}

/// How one connected component was processed.
#[derive(Clone, Debug, PartialEq)]
pub struct ComponentReport {
    /// Vertices of the component.
    pub vertices: usize,
    /// Vertices of the graph whose spectrum was computed (= `vertices` unless clustered;
    /// 0 when the component was too small and got zero saliency).
    pub solved_vertices: usize,
    /// Non-constant eigenpairs used (≤ the requested number).
    pub eigenpairs: usize,
}

/// The spectral irregularity `R(f) = |𝓛(f) − (h_n ∗ 𝓛)(f)|` of a log-Laplacian spectrum
/// (Song's Eq. 5–6).
///
/// - `values`  the non-zero eigenvalues λ_2 ≤ λ_3 ≤ … (positive), possibly with extra values
///   beyond `keep` that serve only as right-hand context of the filter
/// - `keep`    how many R values to return (≤ `values.len()`)
/// - `taps`    odd filter length n; the window is centred, padded by replicating the first
///   (and, past the given values, the last) log eigenvalue
/// - `degenerate_tol`  relative gap under which neighbouring eigenvalues are one multiple
///   eigenvalue: R is averaged over each such group
/// - returns `keep` values ≥ 0
pub fn spectral_irregularity(
    values: &[f64],
    keep: usize,
    taps: usize,
    degenerate_tol: f64,
) -> Vec<f64> {
    let n = values.len();
    let keep = keep.min(n);
    if n == 0 {
        return Vec::new();
    }
    let logs: Vec<f64> = values.iter().map(|v| v.ln()).collect();
    let half = (taps / 2) as isize;
    let at = |i: isize| logs[i.clamp(0, n as isize - 1) as usize];
    let mut r: Vec<f64> = (0..n as isize)
        .map(|f| {
            let avg = (-half..=half).map(|o| at(f + o)).sum::<f64>() / taps as f64;
            (logs[f as usize] - avg).abs()
        })
        .collect();
    let mut a = 0;
    while a < n {
        let mut b = a + 1;
        while b < n && values[b] - values[b - 1] <= degenerate_tol * values[b].abs() {
            b += 1;
        }
        if b - a > 1 {
            let m = r[a..b].iter().sum::<f64>() / (b - a) as f64;
            r[a..b].iter_mut().for_each(|x| *x = m);
        }
        a = b;
    }
    r.truncate(keep);
    r
}

/// A cut `k` of the sorted `values` that does not split a multiple eigenvalue (neighbours
/// within the relative gap `tol`): the partial sum Σ_{f<k} g_f φ_f φ_fᵀ is basis independent
/// only over whole eigenspaces. A group straddling `k` is taken whole when it ends inside
/// `values`, and left out otherwise.
///
/// - `values` the non-zero eigenvalues, ascending; `k` ≤ `values.len()`
/// - returns the adjusted cut (≥ `k` or the start of the straddling group)
pub fn whole_groups(values: &[f64], k: usize, tol: f64) -> usize {
    let same = |b: usize| values[b] - values[b - 1] <= tol * values[b].abs();
    if k == 0 || k >= values.len() || !same(k) {
        return k;
    }
    let mut end = k;
    while end < values.len() && same(end) {
        end += 1;
    }
    if end < values.len() {
        return end;
    }
    let mut start = k;
    while start > 0 && same(start) {
        start -= 1;
    }
    start
}

/// Eigenpairs of `(l, I)`, with two tolerances of the solver relaxed for this operator.
///
/// - true-residual acceptance 1e-6 instead of 1e-8: the 1/ℓ² graph Laplacian of an irregular
///   mesh is far worse conditioned than the cotan Laplacian (edge weights vary by up to 1e5
///   on the shared meshes; max-planck's reaches 1.4e-8), and log-eigenvalue differences need
///   nothing like 1e-8;
/// - convergence on the exact residual at 2.5e-8 instead of 2.5e-10 (the same 1/40 of the
///   acceptance): `camelhead.off` stalls at 101 of 112 pairs with the default;
/// - Ritz convergence at 1e-10·θ instead of 1e-12·θ: on exactly multiple eigenvalues (an
///   icosphere) the default stalls just short and spends its 60 restarts.
fn eigs_graph(
    l: &crate::linalg::SparseMatrix,
    m: usize,
    par: Par,
    progress: &Progress,
) -> Result<crate::spectrum::Spectrum> {
    let o = EigsOptions {
        residual_tol: 1e-6,
        converge_residual: Some(2.5e-8),
        tol: 1e-10,
        ..EigsOptions::default()
    };
    EigenSolver::with_options(o, par).eigs(l, &vec![1.0; l.nrows()], m, progress)
}

/// The weighted graph of a mesh (or of its clustering) on which the spectrum is taken.
struct Graph {
    adj: Adjacency,
}

impl Graph {
    /// `L = D − W` with `W_ij = 1/‖p_i − p_j‖²` on the edges, and `d = diag(D)`.
    /// Edges shorter than `1e-12·diag` are treated as that long (a smoothed mesh can pinch).
    fn laplacian(
        &self,
        p: &[[f64; 3]],
        floor: f64,
    ) -> Result<(crate::linalg::SparseMatrix, Vec<f64>)> {
        let n = p.len();
        let mut trip = Vec::with_capacity(self.adj.neighbors.len() + n);
        let mut d = vec![0.0; n];
        for (i, di) in d.iter_mut().enumerate() {
            for &j in self.adj.neighbors(i) {
                let l = norm(sub(p[i], p[j])).max(floor);
                let w = 1.0 / (l * l);
                trip.push((i, j, -w));
                *di += w;
            }
            trip.push((i, i, *di));
        }
        Ok((from_triplets(n, n, &trip)?, d))
    }
}

/// The single-scale spectral saliency of one connected graph with positions `p`.
///
/// - returns #V values `s_i = Σ_f (e^{R_f} − 1)(d_i − λ_f) φ_f(i)²` divided by their mean,
///   and the number of non-constant modes used
fn spectral_on_graph(
    graph: &Graph,
    p: &[[f64; 3]],
    floor: f64,
    params: &Song2014Params,
    par: Par,
    progress: &Progress,
) -> Result<(Vec<f64>, usize)> {
    let n = p.len();
    let guard = params.taps / 2;
    let want = 1 + params.eigenpairs + guard;
    let m = want.min(n - 1);
    let (l, d) = graph.laplacian(p, floor)?;
    let spec = eigs_graph(&l, m, par, progress)?;
    let m = spec.values.len();
    if m < 2 {
        return Err(Error::numerical("song2014: no non-constant eigenpair"));
    }
    let nonzero = &spec.values[1..];
    if !(nonzero[0].is_finite() && nonzero[0] > 0.0) {
        return Err(Error::numerical(format!(
            "song2014: the second eigenvalue is {} (graph not connected?)",
            nonzero[0]
        )));
    }
    let k = whole_groups(
        nonzero,
        params.eigenpairs.min(nonzero.len()),
        params.degenerate_tol,
    );
    if k == 0 {
        return Err(Error::numerical(
            "song2014: every computed eigenvalue belongs to one multiple eigenvalue",
        ));
    }
    let r = spectral_irregularity(nonzero, k, params.taps, params.degenerate_tol);
    let g: Vec<f64> = r.iter().map(|x| x.exp_m1()).collect();
    let phi = &spec.vectors;
    let mut s = vec![0.0; n];
    for (f, &gf) in g.iter().enumerate() {
        let col = phi.col(f + 1);
        let lam = nonzero[f];
        for (i, si) in s.iter_mut().enumerate() {
            let x = col[i];
            *si += gf * (d[i] - lam) * x * x;
        }
    }
    let mean = s.iter().sum::<f64>() / n as f64;
    if mean > 0.0 {
        s.iter_mut().for_each(|x| *x /= mean);
    }
    Ok((s, k))
}

/// Mean edge length c̄ over the edges of `adj` and, per vertex, Song's Eq. 17 factor
/// `k_i = c̄/ē_i + 1` (ē_i the mean length of the edges at i; `k_i = 2` at an isolated vertex).
fn adaptive_factors(p: &[[f64; 3]], adj: &Adjacency) -> (f64, Vec<f64>) {
    let n = p.len();
    let mut mean_at = vec![0.0; n];
    let (mut total, mut count) = (0.0, 0usize);
    for (i, m) in mean_at.iter_mut().enumerate() {
        let nb = adj.neighbors(i);
        let s: f64 = nb.iter().map(|&j| norm(sub(p[i], p[j]))).sum();
        total += s;
        count += nb.len();
        *m = if nb.is_empty() {
            0.0
        } else {
            s / nb.len() as f64
        };
    }
    let cbar = if count > 0 { total / count as f64 } else { 0.0 };
    let k = mean_at
        .iter()
        .map(|&e| if e > 0.0 { cbar / e + 1.0 } else { 2.0 })
        .collect();
    (cbar, k)
}

/// Gaussian filtering of positions: `p'_i = Σ_j p_j w_ij / Σ_j w_ij`,
/// `w_ij = exp(−|p_i − p_j|²/(2σ_i²))` over `|p_i − p_j| < cutoff·σ_i` (i itself included).
///
/// - `p`       #V by 3 positions
/// - `sigma2`  #V values σ_i² (> 0)
/// - returns #V by 3 filtered positions
pub fn gaussian_filter(p: &[[f64; 3]], sigma2: &[f64], cutoff: f64) -> Vec<[f64; 3]> {
    let rmax = sigma2.iter().cloned().fold(0.0, f64::max).sqrt() * cutoff;
    if p.is_empty() || !(rmax.is_finite() && rmax > 0.0) {
        return p.to_vec();
    }
    let grid = UniformGrid::new(p, 0.5 * rmax);
    let pts = grid.sorted_points();
    p.par_iter()
        .zip(sigma2)
        .with_min_len(256)
        .map(|(&x, &s2)| {
            let r = cutoff * s2.sqrt();
            let (r2, inv2) = (r * r, 1.0 / (2.0 * s2));
            let mut acc = [0.0; 3];
            let mut den = 0.0;
            grid.for_each_candidate(x, r, |s, d2| {
                if d2 < r2 {
                    let w = (-d2 * inv2).exp();
                    let q = pts[s];
                    acc[0] += w * q[0];
                    acc[1] += w * q[1];
                    acc[2] += w * q[2];
                    den += w;
                }
            });
            if den > 0.0 { acc.map(|a| a / den) } else { x }
        })
        .collect()
}

/// A partition of a connected mesh into connected patches (vertex clustering on a uniform
/// grid of cell `h`, each cell's vertices split into their connected pieces), with the patch
/// graph (patches joined when a mesh edge joins them). Stands in for Song's QSlim
/// simplification on components above [`Song2014Params::max_vertices`].
pub struct Clustering {
    /// #V: the patch of each vertex.
    pub label: Vec<usize>,
    /// Number of patches.
    pub n: usize,
    /// Cell edge of the grid.
    pub cell: f64,
    adj: Adjacency,
}

impl Clustering {
    /// At most `target` patches (the cell grows until the count fits).
    ///
    /// - `p` #V by 3 positions, `adj` the mesh's 1-ring adjacency, `area` the surface area
    pub fn new(p: &[[f64; 3]], adj: &Adjacency, area: f64, target: usize) -> Self {
        let n = p.len();
        let mut lo = [f64::INFINITY; 3];
        for x in p {
            for k in 0..3 {
                lo[k] = lo[k].min(x[k]);
            }
        }
        let mut h = (area / target.max(1) as f64).sqrt().max(f64::MIN_POSITIVE);
        loop {
            let cell_of = |x: &[f64; 3]| -> [i64; 3] {
                [0, 1, 2].map(|k| ((x[k] - lo[k]) / h).floor() as i64)
            };
            let cells: Vec<[i64; 3]> = p.iter().map(cell_of).collect();
            let mut parent: Vec<usize> = (0..n).collect();
            fn find(parent: &mut [usize], mut a: usize) -> usize {
                while parent[a] != a {
                    parent[a] = parent[parent[a]];
                    a = parent[a];
                }
                a
            }
            for i in 0..n {
                for &j in adj.neighbors(i) {
                    if j > i && cells[i] == cells[j] {
                        let (a, b) = (find(&mut parent, i), find(&mut parent, j));
                        if a != b {
                            parent[a.max(b)] = a.min(b);
                        }
                    }
                }
            }
            let mut id = vec![usize::MAX; n];
            let mut label = vec![0; n];
            let mut count = 0;
            for i in 0..n {
                let r = find(&mut parent, i);
                if id[r] == usize::MAX {
                    id[r] = count;
                    count += 1;
                }
                label[i] = id[r];
            }
            if count <= target || count <= 1 {
                let mut edges: Vec<[usize; 2]> = Vec::new();
                for i in 0..n {
                    for &j in adj.neighbors(i) {
                        let (a, b) = (label[i], label[j]);
                        if a < b {
                            edges.push([a, b]);
                        }
                    }
                }
                edges.sort_unstable();
                edges.dedup();
                return Clustering {
                    label,
                    n: count,
                    cell: h,
                    adj: Adjacency::from_edges(count, &edges),
                };
            }
            h *= (count as f64 / target as f64).sqrt().max(1.02);
        }
    }

    /// Patch positions: the mean position of each patch's vertices.
    pub fn positions(&self, p: &[[f64; 3]]) -> Vec<[f64; 3]> {
        let mut acc = vec![[0.0; 3]; self.n];
        let mut cnt = vec![0usize; self.n];
        for (x, &c) in p.iter().zip(&self.label) {
            for k in 0..3 {
                acc[c][k] += x[k];
            }
            cnt[c] += 1;
        }
        acc.iter()
            .zip(&cnt)
            .map(|(a, &c)| a.map(|v| v / c.max(1) as f64))
            .collect()
    }

    /// Values on the patches back to the vertices: a Gaussian-weighted mean (σ = the cell)
    /// over the vertex's own patch and the patches adjacent to it.
    ///
    /// - `p` #V positions, `centres` the patch positions, `values` one per patch
    pub fn to_vertices(&self, p: &[[f64; 3]], centres: &[[f64; 3]], values: &[f64]) -> Vec<f64> {
        let inv2 = 1.0 / (2.0 * self.cell * self.cell);
        p.par_iter()
            .zip(&self.label)
            .map(|(x, &c)| {
                let mut num = 0.0;
                let mut den = 0.0;
                for &q in std::iter::once(&c).chain(self.adj.neighbors(c)) {
                    let d = sub(*x, centres[q]);
                    let w = (-(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) * inv2).exp();
                    num += w * values[q];
                    den += w;
                }
                if den > 0.0 { num / den } else { values[c] }
            })
            .collect()
    }
}

/// The single-scale spectral saliency (Song §3) of every vertex of `mesh`, per connected
/// component, on the mesh itself (no filtering, no clustering).
///
/// - `mesh`  #V by 3 positions, #F by 3 faces (edges give the graph)
/// - returns #V values (0 on components with fewer than `taps + 2` vertices)
pub fn spectral_saliency(
    mesh: &TriMesh,
    params: &Song2014Params,
    par: Par,
    progress: &Progress,
) -> Result<Vec<f64>> {
    params.validate()?;
    validate_mesh(mesh)?;
    let mut out = vec![0.0; mesh.n_vertices()];
    for comp in components(mesh) {
        let nc = comp.vertices.len();
        if nc < params.taps + 2 {
            continue;
        }
        let adj = Adjacency::new(&comp.mesh);
        let floor = 1e-12 * comp.mesh.bbox_diagonal();
        let graph = Graph { adj };
        let (s, _) = spectral_on_graph(&graph, &comp.mesh.vertices, floor, params, par, progress)?;
        for (&v, x) in comp.vertices.iter().zip(s) {
            out[v] = x;
        }
    }
    Ok(out)
}

fn validate_mesh(mesh: &TriMesh) -> Result<()> {
    if mesh.n_vertices() == 0 {
        return Err(Error::invalid("song2014: the mesh has no vertices"));
    }
    if mesh.vertices.iter().flatten().any(|x| !x.is_finite()) {
        return Err(Error::invalid("song2014: non-finite vertex position"));
    }
    if mesh.faces.iter().flatten().any(|&i| i >= mesh.n_vertices()) {
        return Err(Error::invalid("song2014: face index out of range"));
    }
    Ok(())
}

/// Song et al. 2014 multi-scale mesh saliency (Song §3–4; see the module docs).
///
/// - `mesh`  #V by 3 positions, #F by 3 faces; each connected component is processed on its
///   own (its own spectrum and ε); components with fewer than `taps + 2` vertices get 0 and a
///   warning
/// - `par`   parallelism of the eigensolver (the filters use rayon's pool)
/// - returns the saliency, the levels and a per-component report ([`Song2014`])
pub fn song2014(
    mesh: &TriMesh,
    params: &Song2014Params,
    par: Par,
    progress: &Progress,
) -> Result<Song2014> {
    params.validate()?;
    validate_mesh(mesh)?;
    let n = mesh.n_vertices();
    let nl = params.scales.len();
    let mut levels = vec![vec![0.0; n]; nl];
    let mut reports = Vec::new();
    let comps = components(mesh);
    let bar = progress.bar("song2014", (comps.len() * nl) as u64);
    let quiet = Progress::hidden();
    for comp in &comps {
        let nc = comp.vertices.len();
        if nc < params.taps + 2 {
            if !comp.mesh.faces.is_empty() {
                progress.warn(format!(
                    "song2014: a component of {nc} vertices is too small for a spectrum; its saliency is 0"
                ));
            }
            reports.push(ComponentReport {
                vertices: nc,
                solved_vertices: 0,
                eigenpairs: 0,
            });
            bar.inc(nl as u64);
            continue;
        }
        let p = &comp.mesh.vertices;
        let adj = Adjacency::new(&comp.mesh);
        let (cbar, kf) = adaptive_factors(p, &adj);
        let diag = comp.mesh.bbox_diagonal();
        let eps = (params.eps_fraction * diag).max(params.min_eps_edges * cbar);
        let floor = 1e-12 * diag;
        let clustering = (nc > params.max_vertices)
            .then(|| Clustering::new(p, &adj, comp.mesh.area(), params.max_vertices));
        let (graph, centres) = match &clustering {
            Some(c) => (Graph { adj: c.adj.clone() }, Some(c.positions(p))),
            None => (Graph { adj }, None),
        };
        let solved = clustering.as_ref().map_or(nc, |c| c.n);
        let mut used = 0;
        for (l, &s) in params.scales.iter().enumerate() {
            let t = s * eps * eps;
            let centre = gaussian_filter(p, &vec![t; nc], params.cutoff);
            let kt: Vec<f64> = kf.iter().map(|k| k * t).collect();
            let surround = gaussian_filter(p, &kt, params.cutoff);
            let mut sal = Vec::with_capacity(2);
            for q in [centre, surround] {
                let q = match &clustering {
                    Some(c) => c.positions(&q),
                    None => q,
                };
                let (v, k) = spectral_on_graph(&graph, &q, floor, params, par, &quiet)?;
                used = k;
                sal.push(v);
            }
            let diff: Vec<f64> = sal[0]
                .iter()
                .zip(&sal[1])
                .map(|(a, b)| (a - b).abs())
                .collect();
            let diff = match (&clustering, &centres) {
                (Some(c), Some(cen)) => c.to_vertices(p, cen, &diff),
                _ => diff,
            };
            for (&v, x) in comp.vertices.iter().zip(diff) {
                levels[l][v] = x;
            }
            bar.inc(1);
        }
        reports.push(ComponentReport {
            vertices: nc,
            solved_vertices: solved,
            eigenpairs: used,
        });
    }
    bar.finish_and_clear();
    let mut saliency = vec![0.0; n];
    for level in &levels {
        for (s, x) in saliency.iter_mut().zip(level) {
            *s += x;
        }
    }
    Ok(Song2014 {
        saliency,
        levels,
        components: reports,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::generate::{demo, icosphere};

    #[test]
    fn irregularity_of_a_smooth_spectrum_is_zero_inside() {
        // log λ linear in f: a centred box filter reproduces it away from the padded ends.
        let v: Vec<f64> = (0..40).map(|f| (0.1 * f as f64).exp()).collect();
        let r = spectral_irregularity(&v, 40, 9, 0.0);
        for (f, x) in r.iter().enumerate() {
            if (4..36).contains(&f) {
                assert!(x.abs() < 1e-12, "f = {f}: {x}");
            }
        }
        // Replicate padding: the first value sees four copies of itself, R = |4·0.1·(…)|/9 > 0.
        assert!(r[0] > 0.1);
    }

    #[test]
    fn irregularity_peaks_at_a_jump() {
        let mut v = vec![1.0; 30];
        for x in &mut v[15..] {
            *x = std::f64::consts::E; // log jumps by 1 at f = 15
        }
        // distinct values so the degenerate grouping does not apply
        for (f, x) in v.iter_mut().enumerate() {
            *x *= 1.0 + 1e-3 * f as f64;
        }
        let r = spectral_irregularity(&v, 30, 9, 0.0);
        let peak = (0..30).max_by(|&a, &b| r[a].total_cmp(&r[b])).unwrap();
        assert!((14..=15).contains(&peak), "peak at {peak}");
        assert!(r[14] > 0.4 && r[15] > 0.4);
        assert!(r[3] < 1e-2 && r[27] < 1e-2);
    }

    #[test]
    fn cuts_do_not_split_multiple_eigenvalues() {
        let v = [1.0, 2.0, 2.0, 2.0, 3.5, 5.0, 5.0, 7.0];
        assert_eq!(whole_groups(&v, 1, 1e-9), 1);
        assert_eq!(whole_groups(&v, 2, 1e-9), 4);
        assert_eq!(whole_groups(&v, 3, 1e-9), 4);
        assert_eq!(whole_groups(&v, 4, 1e-9), 4);
        assert_eq!(whole_groups(&v, 6, 1e-9), 7);
        // a group running to the end of the computed values is dropped
        let w = [1.0, 2.0, 3.0, 3.0, 3.0];
        assert_eq!(whole_groups(&w, 3, 1e-9), 2);
        assert_eq!(whole_groups(&w, 5, 1e-9), 5);
    }

    #[test]
    fn irregularity_is_constant_on_multiple_eigenvalues() {
        let v = [1.0, 2.0, 2.0, 2.0, 3.5, 5.0, 5.0, 7.0, 8.0, 9.5, 11.0];
        let r = spectral_irregularity(&v, v.len(), 5, 1e-9);
        assert_eq!(r[1], r[2]);
        assert_eq!(r[2], r[3]);
        assert_eq!(r[5], r[6]);
        assert_eq!(spectral_irregularity(&v, 4, 5, 1e-9), r[..4].to_vec());
    }

    /// `s_i = Σ_f g_f (d_i − λ_f) φ_f(i)²` is the row sum of `Φ diag(g) Φᵀ ∘ W`.
    #[test]
    fn row_sum_identity_matches_the_hadamard_product() {
        let m = crate::mesh::generate::bumpy_sphere(
            2,
            &[crate::mesh::generate::Bump {
                center: [1.0, 0.2, 0.0],
                width: 0.3,
                height: 0.3,
            }],
        );
        let n = m.n_vertices();
        let graph = Graph {
            adj: Adjacency::new(&m),
        };
        let (l, d) = graph.laplacian(&m.vertices, 0.0).unwrap();
        let spec = eigs_graph(&l, 40, Par::Seq, &Progress::hidden()).unwrap();
        let g: Vec<f64> = (0..39).map(|f| 0.01 * (f as f64 + 1.0).sqrt()).collect();
        for i in 0..n {
            let phi = |f: usize, v: usize| spec.vectors[(v, f + 1)];
            let fast: f64 = (0..39)
                .map(|f| g[f] * (d[i] - spec.values[f + 1]) * phi(f, i) * phi(f, i))
                .sum();
            let mut slow = 0.0;
            for &j in graph.adj.neighbors(i) {
                let l = norm(sub(m.vertices[i], m.vertices[j]));
                let k: f64 = (0..39).map(|f| g[f] * phi(f, i) * phi(f, j)).sum();
                slow += k / (l * l);
            }
            assert!(
                (fast - slow).abs() <= 1e-6 * (fast.abs() + slow.abs() + 1e-12),
                "vertex {i}: {fast} vs {slow}"
            );
        }
    }

    #[test]
    fn clustering_gives_connected_patches() {
        let m = icosphere(4);
        let adj = Adjacency::new(&m);
        let c = Clustering::new(&m.vertices, &adj, m.area(), 300);
        assert!(c.n <= 300 && c.n > 100, "{} patches", c.n);
        // every patch is connected through edges inside the patch
        let mut seen = vec![false; m.n_vertices()];
        for start in 0..m.n_vertices() {
            if seen[start] {
                continue;
            }
            let lab = c.label[start];
            let mut stack = vec![start];
            seen[start] = true;
            while let Some(v) = stack.pop() {
                for &w in adj.neighbors(v) {
                    if !seen[w] && c.label[w] == lab {
                        seen[w] = true;
                        stack.push(w);
                    }
                }
            }
            let size = c.label.iter().filter(|&&x| x == lab).count();
            let reached = (0..m.n_vertices())
                .filter(|&v| seen[v] && c.label[v] == lab)
                .count();
            assert_eq!(size, reached, "patch {lab} is not connected");
        }
        // values constant on the patches come back unchanged where neighbours agree
        let centres = c.positions(&m.vertices);
        let back = c.to_vertices(&m.vertices, &centres, &vec![2.5; c.n]);
        assert!(back.iter().all(|x| (x - 2.5).abs() < 1e-12));
    }

    /// Solving on ~2k patches instead of the 10k vertices keeps the picture.
    #[test]
    fn clustered_run_agrees_with_the_direct_run() {
        let m = demo();
        let q = Progress::hidden();
        let direct = song2014(&m, &Song2014Params::default(), Par::Seq, &q).unwrap();
        let p = Song2014Params {
            max_vertices: 5000,
            ..Default::default()
        };
        let coarse = song2014(&m, &p, Par::Seq, &q).unwrap();
        assert!(coarse.components[0].solved_vertices <= 5000);
        assert_eq!(direct.components[0].solved_vertices, m.n_vertices());
        let r = crate::saliency::pearson(&direct.saliency, &coarse.saliency);
        eprintln!("direct vs clustered Pearson {r:.3}");
        assert!(r > 0.6, "Pearson {r}");
    }

    #[test]
    fn components_are_processed_apart_and_tiny_ones_get_zero() {
        let a = icosphere(3);
        let mut verts = a.vertices.clone();
        let mut faces = a.faces.clone();
        let off = verts.len();
        verts.extend(a.vertices.iter().map(|v| [v[0] + 5.0, v[1], v[2]]));
        faces.extend(a.faces.iter().map(|f| f.map(|i| i + off)));
        // a lone triangle: too small for a spectrum
        let t = verts.len();
        verts.extend([[20.0, 0.0, 0.0], [21.0, 0.0, 0.0], [20.0, 1.0, 0.0]]);
        faces.push([t, t + 1, t + 2]);
        let m = TriMesh::new(verts, faces);
        let r = song2014(
            &m,
            &Song2014Params::default(),
            Par::Seq,
            &Progress::hidden(),
        )
        .unwrap();
        assert_eq!(r.components.len(), 3);
        assert_eq!(r.components[2].solved_vertices, 0);
        assert!(r.saliency[t..].iter().all(|&x| x == 0.0));
        // the two identical spheres get identical values
        for i in 0..off {
            assert!((r.saliency[i] - r.saliency[i + off]).abs() <= 1e-6 * (1.0 + r.saliency[i]));
        }
    }

    #[test]
    fn bad_parameters_are_usage_errors() {
        let m = icosphere(2);
        let q = Progress::hidden();
        for p in [
            Song2014Params {
                taps: 8,
                ..Default::default()
            },
            Song2014Params {
                eigenpairs: 0,
                ..Default::default()
            },
            Song2014Params {
                scales: vec![],
                ..Default::default()
            },
        ] {
            let e = song2014(&m, &p, Par::Seq, &q).unwrap_err();
            assert_eq!(e.kind, crate::ErrorKind::Usage);
        }
        let bad = TriMesh::new(vec![[f64::NAN; 3]; 3], vec![[0, 1, 2]]);
        assert_eq!(
            song2014(&bad, &Song2014Params::default(), Par::Seq, &q)
                .unwrap_err()
                .kind,
            crate::ErrorKind::Input
        );
    }
}
