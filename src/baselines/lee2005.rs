//! Lee, Varshney, Jacobs 2005, "Mesh saliency" (ACM TOG 24(3)) — the first baseline of the
//! paper's Fig. 4, with the conventions of `lee_saliency` in `shared/oracle/meshsal_ref.py`:
//!
//! - G(v, σ) = Σ_{|x−v| < 2σ} H(x)·exp(−|x−v|²/(2σ²)) / Σ_{|x−v| < 2σ} exp(−|x−v|²/(2σ²)),
//!   the Gaussian-weighted mean of the signed mean curvature H over the Euclidean ball of
//!   radius 2σ about v (v included) — Lee's Eq. 1;
//! - S_k(v) = |G(v, σ_k) − G(v, 2σ_k)|, σ_k = k·ε, k ∈ {2, 3, 4, 5, 6}, ε = 0.3 % of the
//!   bounding-box diagonal — Lee's Eq. 2;
//! - each S_k min-max scaled to [0, 1], then multiplied by (M − m̄)² with M = 1 the global
//!   maximum and m̄ the mean of the local maxima: vertices strictly greater than every 1-ring
//!   neighbour, the global-maximum vertex excluded (Lee's nonlinear suppression, after Itti);
//! - saliency = Σ_k S_k.
//!
//! Lee used Taubin's curvature; like the oracle we use the signed cotan mean curvature of
//! [`crate::operators::mean_curvature`]. Neighbourhoods come from a uniform grid of cell
//! 4·σ_max (the largest ball), so the cost is O(n · ball size), never n².

use super::spatial::UniformGrid;
use crate::error::{Error, Result};
use crate::mesh::TriMesh;
use crate::mesh::topology::Adjacency;
use crate::progress::Progress;
use rayon::prelude::*;

/// Parameters of Lee et al. 2005, with the paper's values as defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct Lee2005Params {
    /// ε as a fraction of the bounding-box diagonal (Lee: 0.3 %).
    pub eps_fraction: f64,
    /// The scales σ_k = k·ε, as multiples k of ε (Lee: 2, 3, 4, 5, 6). At most
    /// [`Lee2005Params::MAX_SCALES`].
    pub scales: Vec<f64>,
    /// Weight of the vertex v itself in its own Gaussian means (Lee's formula: 1, v counted
    /// once). The shared oracle's `lee_saliency` counts v twice (scipy ≥ 1.17 keeps the
    /// distance-0 self pairs that its code then adds again), so its reference
    /// `saliency_lee2005.npy` is reproduced with 2.
    pub centre_weight: f64,
}

impl Default for Lee2005Params {
    fn default() -> Self {
        Lee2005Params {
            eps_fraction: 0.003,
            scales: vec![2.0, 3.0, 4.0, 5.0, 6.0],
            centre_weight: 1.0,
        }
    }
}

impl Lee2005Params {
    /// Most scales accepted (each needs two Gaussian means per vertex).
    pub const MAX_SCALES: usize = 8;

    fn validate(&self) -> Result<()> {
        if !(self.eps_fraction.is_finite() && self.eps_fraction > 0.0) {
            return Err(Error::usage(format!(
                "lee2005: eps fraction must be positive, got {}",
                self.eps_fraction
            )));
        }
        if self.scales.is_empty() || self.scales.len() > Self::MAX_SCALES {
            return Err(Error::usage(format!(
                "lee2005: 1 to {} scales expected, got {}",
                Self::MAX_SCALES,
                self.scales.len()
            )));
        }
        if !(self.centre_weight.is_finite() && self.centre_weight > 0.0) {
            return Err(Error::usage(format!(
                "lee2005: centre weight must be positive, got {}",
                self.centre_weight
            )));
        }
        if let Some(s) = self.scales.iter().find(|s| !(s.is_finite() && **s > 0.0)) {
            return Err(Error::usage(format!(
                "lee2005: scales must be positive, got {s}"
            )));
        }
        Ok(())
    }
}

/// The result of [`lee2005`].
///
/// - `saliency`  #V: Σ_k of the suppressed, [0,1]-scaled levels
/// - `levels`    one #V vector per scale: the raw S_k = |G(σ_k) − G(2σ_k)| (before scaling)
#[derive(Clone, Debug, PartialEq)]
pub struct Lee2005 {
    pub saliency: Vec<f64>,
    pub levels: Vec<Vec<f64>>,
}

/// Lee et al. 2005 mesh saliency from a given per-vertex curvature.
///
/// - `mesh`    #V by 3 positions, #F by 3 faces (the faces give the 1-rings of the
///   local-maximum test; the Gaussian neighbourhoods are Euclidean)
/// - `h`       #V signed mean curvature (e.g. [`crate::operators::mean_curvature`])
/// - returns the saliency and the raw levels (see [`Lee2005`])
///
/// Errors: `h` of the wrong length or not finite, non-finite positions, an empty mesh or one
/// whose bounding box has zero diagonal (input errors); bad parameters (usage errors).
pub fn lee2005(
    mesh: &TriMesh,
    h: &[f64],
    params: &Lee2005Params,
    progress: &Progress,
) -> Result<Lee2005> {
    params.validate()?;
    let n = mesh.n_vertices();
    if n == 0 {
        return Err(Error::invalid("lee2005: the mesh has no vertices"));
    }
    if h.len() != n {
        return Err(Error::invalid(format!(
            "lee2005: {} curvature values for {} vertices",
            h.len(),
            n
        )));
    }
    if h.iter().any(|x| !x.is_finite()) {
        return Err(Error::invalid("lee2005: non-finite mean curvature"));
    }
    if mesh.vertices.iter().flatten().any(|x| !x.is_finite()) {
        return Err(Error::invalid("lee2005: non-finite vertex position"));
    }
    let diag = mesh.bbox_diagonal();
    if !(diag.is_finite() && diag > 0.0) {
        return Err(Error::invalid(
            "lee2005: the bounding box has zero diagonal (all vertices coincide)",
        ));
    }
    let eps = params.eps_fraction * diag;
    let bar = progress.spinner("lee2005");

    // Distinct Gaussian widths (centre σ_k and surround 2σ_k), descending; `parent[t]` is the
    // width 2σ_t when present, so exp(−d²/(2σ_t²)) = exp(−d²/(2(2σ_t)²))⁴ by two squarings.
    let mut sig: Vec<f64> = Vec::new();
    for &k in &params.scales {
        for s in [k * eps, 2.0 * k * eps] {
            if !sig.contains(&s) {
                sig.push(s);
            }
        }
    }
    sig.sort_by(|a, b| b.total_cmp(a));
    let ns = sig.len();
    // Fixed-size tables (no bounds checks in the pair loop); `parent[t] = MAXS` for a root.
    const MAXS: usize = 2 * Lee2005Params::MAX_SCALES;
    let ns = ns.min(MAXS);
    let mut parent = [MAXS; MAXS];
    let mut cut = [0.0f64; MAXS];
    let mut inv2 = [0.0f64; MAXS];
    for (t, &s) in sig.iter().enumerate() {
        parent[t] = sig.iter().position(|&p| p == 2.0 * s).unwrap_or(MAXS);
        cut[t] = 2.0 * s;
        inv2[t] = 1.0 / (2.0 * s * s);
    }
    let centre: Vec<usize> = params
        .scales
        .iter()
        .map(|&k| sig.iter().position(|&s| s == k * eps).unwrap_or(0))
        .collect();
    let surround: Vec<usize> = params
        .scales
        .iter()
        .map(|&k| sig.iter().position(|&s| s == 2.0 * k * eps).unwrap_or(0))
        .collect();
    let rmax = cut[0];
    // Candidates are pre-filtered on d² with a relative slack, then tested exactly as the
    // oracle does: dist = √d² < 2σ.
    let r2_pre = rmax * rmax * (1.0 + 1e-9);

    let grid = UniformGrid::new(&mesh.vertices, 0.5 * rmax);
    let pts = grid.sorted_points();
    let hs: Vec<f64> = grid.order().iter().map(|&i| h[i as usize]).collect();
    let nl = params.scales.len();

    // Per vertex (in grid order): the raw levels S_k.
    let raw: Vec<[f64; Lee2005Params::MAX_SCALES]> = pts
        .par_iter()
        .zip(&hs)
        .with_min_len(256)
        .map(|(&p, &hv)| {
            // The vertex itself enters below with weight 1 (distance 0); add the rest of
            // its weight here.
            let extra = params.centre_weight - 1.0;
            let mut num = [extra * hv; MAXS];
            let mut den = [extra; MAXS];
            let mut w = [0.0f64; MAXS];
            grid.for_each_candidate(p, rmax, |s, d2| {
                if d2 >= r2_pre {
                    return;
                }
                let dist = d2.sqrt();
                if dist >= cut[0] {
                    return;
                }
                let dd = dist * dist;
                let hj = hs[s];
                for t in 0..ns {
                    if dist >= cut[t] {
                        break;
                    }
                    let q = parent[t];
                    let wt = if q < MAXS {
                        let x = w[q] * w[q];
                        x * x
                    } else {
                        (-dd * inv2[t]).exp()
                    };
                    w[t] = wt;
                    num[t] += wt * hj;
                    den[t] += wt;
                }
            });
            let mut out = [0.0f64; Lee2005Params::MAX_SCALES];
            for l in 0..nl {
                // den ≥ centre weight: the vertex itself is in every ball.
                let gc = num[centre[l]] / den[centre[l]];
                let gs = num[surround[l]] / den[surround[l]];
                out[l] = (gc - gs).abs();
            }
            out
        })
        .collect();
    let mut levels = vec![vec![0.0; n]; nl];
    for (s, &i) in grid.order().iter().enumerate() {
        for l in 0..nl {
            levels[l][i as usize] = raw[s][l];
        }
    }
    drop(raw);

    let adj = Adjacency::new(mesh);
    let mut saliency = vec![0.0; n];
    for level in &levels {
        let x = minmax01(level);
        let mbar = mean_local_maxima(&x, &adj);
        let f = (1.0 - mbar) * (1.0 - mbar);
        for (s, xi) in saliency.iter_mut().zip(&x) {
            *s += xi * f;
        }
    }
    bar.finish_and_clear();
    Ok(Lee2005 { saliency, levels })
}

/// Lee et al. 2005 with meshsal's own signed cotan mean curvature
/// ([`crate::operators::mean_curvature`] of the cotan Laplacian and mixed-Voronoi mass).
///
/// - `mesh`  #V by 3 positions, #F by 3 faces
/// - returns as [`lee2005`]
pub fn lee2005_mesh(
    mesh: &TriMesh,
    params: &Lee2005Params,
    progress: &Progress,
) -> Result<Lee2005> {
    let l = crate::operators::cotan_laplacian(mesh);
    let mass = crate::operators::mass_voronoi(mesh);
    let h = crate::operators::mean_curvature(mesh, &l, &mass);
    lee2005(mesh, &h, params, progress)
}

/// `(x − min)/(max − min)`, or all zeros when `max == min` (the oracle's `normalize01`).
pub fn minmax01(x: &[f64]) -> Vec<f64> {
    let lo = x.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = x.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    if hi > lo {
        x.iter().map(|v| (v - lo) / (hi - lo)).collect()
    } else {
        vec![0.0; x.len()]
    }
}

/// Mean of the strict 1-ring local maxima of `x` (≥ 0): vertices with `x_i > max(0, x_j)` for
/// every neighbour j, excluding the first vertex holding the global maximum; 0 if none.
fn mean_local_maxima(x: &[f64], adj: &Adjacency) -> f64 {
    let mut gm = 0;
    for (i, v) in x.iter().enumerate() {
        if *v > x[gm] {
            gm = i;
        }
    }
    let (mut sum, mut count) = (0.0, 0usize);
    for (i, &xi) in x.iter().enumerate() {
        if i == gm {
            continue;
        }
        let nbmax = adj
            .neighbors(i)
            .iter()
            .map(|&j| x[j])
            .fold(0.0f64, f64::max);
        if xi > nbmax {
            sum += xi;
            count += 1;
        }
    }
    if count > 0 { sum / count as f64 } else { 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::generate::icosphere;

    /// Brute force G(v, σ) exactly as the oracle writes it.
    fn brute_levels(mesh: &TriMesh, h: &[f64], p: &Lee2005Params) -> Vec<Vec<f64>> {
        let eps = p.eps_fraction * mesh.bbox_diagonal();
        let v = &mesh.vertices;
        let g = |i: usize, s: f64| {
            let (mut a, mut b) = (0.0, 0.0);
            for j in 0..v.len() {
                let d2: f64 = (0..3).map(|k| (v[i][k] - v[j][k]).powi(2)).sum();
                let d = d2.sqrt();
                if d < 2.0 * s {
                    let w = (-(d * d) / (2.0 * s * s)).exp();
                    a += w * h[j];
                    b += w;
                }
            }
            a / b
        };
        p.scales
            .iter()
            .map(|&k| {
                (0..v.len())
                    .map(|i| (g(i, k * eps) - g(i, 2.0 * k * eps)).abs())
                    .collect()
            })
            .collect()
    }

    #[test]
    fn levels_match_brute_force() {
        let mut m = icosphere(3);
        for (i, v) in m.vertices.iter_mut().enumerate() {
            let s = 1.0 + 0.1 * ((i as f64) * 0.37).sin();
            *v = v.map(|x| x * s);
        }
        let h: Vec<f64> = (0..m.n_vertices())
            .map(|i| ((i * 7919) % 101) as f64 / 50.0 - 1.0)
            .collect();
        // Large ε so that the balls hold many vertices.
        let p = Lee2005Params {
            eps_fraction: 0.03,
            ..Default::default()
        };
        let got = lee2005(&m, &h, &p, &Progress::hidden()).unwrap();
        let want = brute_levels(&m, &h, &p);
        for (a, b) in got.levels.iter().zip(&want) {
            for (x, y) in a.iter().zip(b) {
                assert!((x - y).abs() <= 1e-12 * (1.0 + y.abs()), "{x} vs {y}");
            }
        }
        assert!(got.saliency.iter().all(|s| s.is_finite() && *s >= 0.0));
    }

    #[test]
    fn constant_curvature_gives_zero() {
        let m = icosphere(3);
        let h = vec![1.0; m.n_vertices()];
        let r = lee2005(&m, &h, &Lee2005Params::default(), &Progress::hidden()).unwrap();
        assert!(r.saliency.iter().all(|&s| s == 0.0));
    }

    #[test]
    fn bad_input_is_an_error() {
        let m = icosphere(1);
        let p = Lee2005Params::default();
        let q = Progress::hidden();
        assert!(lee2005(&m, &[0.0; 3], &p, &q).is_err());
        let mut h = vec![0.0; m.n_vertices()];
        h[2] = f64::NAN;
        assert!(lee2005(&m, &h, &p, &q).is_err());
        let h = vec![0.0; m.n_vertices()];
        let bad = Lee2005Params {
            scales: vec![],
            ..Default::default()
        };
        assert_eq!(
            lee2005(&m, &h, &bad, &q).unwrap_err().kind,
            crate::ErrorKind::Usage
        );
        let flat = TriMesh::new(vec![[1.0; 3]; 3], vec![[0, 1, 2]]);
        assert!(lee2005(&flat, &[0.0; 3], &p, &q).is_err());
    }
}
