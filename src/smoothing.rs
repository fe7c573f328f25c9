//! Saliency-guided Laplacian smoothing (§5.3, Fig. 7): the least-squares Laplacian mesh
//! smoothing of Nealen et al. 2006 with the local feature saliency as positional soft-constraint
//! weights — salient vertices are held, the rest is smoothed.
//!
//! The smoothed positions `V'` (#V by 3) minimize
//!
//! `E(V') = w²·‖L̂ V'‖² + Σ_i c_i²·‖V'_i − V_i‖²`
//!
//! - `L̂ = D⁻¹ L`: the cotangent Laplacian `L` (PSD, `L_ij = −(cot α + cot β)/2`) with each row
//!   divided by its diagonal `D_ii = Σ_j −L_ij`, so `(L̂V)_i = V_i − (cotan-weighted mean of the
//!   neighbours)` (Nealen et al.'s normalized cotangent weights: scale-invariant);
//! - `w`: the smoothing strength (0 = no change);
//! - `c_i`: the positional constraint weights. Plain Laplacian smoothing: `c_i = 1`. Saliency
//!   guided: `c_i ∝ α + ŝ_i` with ŝ the local saliency normalized to [0, 1] (divided by its 95th
//!   percentile, clipped), scaled so that the mean of `c_i²` is 1 — the same total constraint
//!   strength as the plain version, redistributed towards the salient vertices.
//!
//! Setting the gradient to zero gives the normal equations `(w² L̂ᵀL̂ + C²) V' = C² V`
//! (`C = diag(c)`), symmetric positive definite when some `c_i > 0`: one sparse Cholesky
//! factorization, three right-hand sides.

use crate::error::{Error, Result};
use crate::linalg::sparse::{Cholesky, diagonal, from_triplets};
use crate::linalg::{Mat, Par};
use crate::mesh::TriMesh;
use crate::operators::cotan_laplacian;

/// Default strength `w` of `meshsal smooth`: 1 (README "Smoothing": on fandisk and max-planck
/// with σ = 0.2 ē normal noise, w ≤ 1 is where the guided result beats plain smoothing of the
/// same w on both RMS distance and normal error; at w ≥ 2 plain smoothing is ahead on the
/// smooth max-planck bust).
pub const DEFAULT_STRENGTH: f64 = 1.0;
/// Default floor α of the saliency constraint weights.
pub const DEFAULT_ALPHA: f64 = 0.1;

/// Positional constraint weights from per-vertex local saliency (module docs):
/// `c_i = (α + ŝ_i) / sqrt(mean_j (α + ŝ_j)²)`.
///
/// - `local` #V local saliency (raw values; negative values count as 0)
/// - `alpha` > 0: the weight floor of non-salient vertices, relative to a fully salient one
/// - returns #V weights with mean square 1
pub fn saliency_weights(local: &[f64], alpha: f64) -> Result<Vec<f64>> {
    if alpha.is_nan() || alpha <= 0.0 {
        return Err(Error::usage(
            "the saliency weight floor alpha must be positive",
        ));
    }
    if local.iter().any(|s| !s.is_finite()) {
        return Err(Error::invalid("saliency has a non-finite value"));
    }
    let s = crate::segmentation::kmeans::normalize_saliency(local);
    let c: Vec<f64> = s.iter().map(|x| alpha + x).collect();
    let ms = c.iter().map(|x| x * x).sum::<f64>() / c.len().max(1) as f64;
    let k = if ms > 0.0 { 1.0 / ms.sqrt() } else { 1.0 };
    Ok(c.iter().map(|x| x * k).collect())
}

/// Least-squares Laplacian smoothing (module docs).
///
/// - `mesh` #V by 3 positions, #F faces (a cleaned mesh)
/// - `weights` #V positional constraint weights `c_i ≥ 0` (all 1 for plain smoothing, or
///   [`saliency_weights`])
/// - `strength` w ≥ 0
/// - returns the smoothed positions, #V by 3 (the faces are unchanged)
///
/// Errors: wrong weight count, negative or non-finite weights or strength, all weights zero;
/// a numerical error if the factorization fails.
pub fn laplacian_smooth(
    mesh: &TriMesh,
    weights: &[f64],
    strength: f64,
    par: Par,
) -> Result<Vec<[f64; 3]>> {
    let n = mesh.n_vertices();
    if weights.len() != n {
        return Err(Error::invalid(format!(
            "{} constraint weights for {n} vertices",
            weights.len()
        )));
    }
    if weights.iter().any(|w| !w.is_finite() || *w < 0.0) {
        return Err(Error::invalid(
            "constraint weights must be finite and non-negative",
        ));
    }
    if !strength.is_finite() || strength < 0.0 {
        return Err(Error::usage(
            "the smoothing strength must be finite and non-negative",
        ));
    }
    if weights.iter().all(|w| *w == 0.0) {
        return Err(Error::invalid(
            "every constraint weight is zero: the smoothing is undetermined",
        ));
    }
    if strength == 0.0 || n == 0 {
        return Ok(mesh.vertices.clone());
    }
    let l = cotan_laplacian(mesh);
    let d = diagonal(&l);
    let w2 = strength * strength;
    // Normal matrix: w² L̂ᵀ L̂ + C². Row i of L̂ is column i of the symmetric L over D_ii.
    let (cp, ri, val) = (l.col_ptr(), l.row_idx(), l.val());
    let mut t: Vec<(usize, usize, f64)> = Vec::new();
    for i in 0..n {
        if !(d[i] > 0.0) || !d[i].is_finite() {
            continue; // a vertex in no proper triangle: no Laplacian row, only its constraint
        }
        let r = cp[i]..cp[i + 1];
        let s = w2 / (d[i] * d[i]);
        for a in r.clone() {
            for b in r.clone() {
                t.push((ri[a], ri[b], s * val[a] * val[b]));
            }
        }
    }
    for (i, c) in weights.iter().enumerate() {
        t.push((i, i, c * c));
    }
    let a = from_triplets(n, n, &t)?;
    let chol = Cholesky::factor(&a, par)?;
    let rhs = Mat::from_fn(n, 3, |i, k| weights[i] * weights[i] * mesh.vertices[i][k]);
    let x = chol.solve(rhs.as_ref());
    let out: Vec<[f64; 3]> = (0..n).map(|i| [x[(i, 0)], x[(i, 1)], x[(i, 2)]]).collect();
    if out.iter().flatten().any(|v| !v.is_finite()) {
        return Err(Error::numerical(
            "smoothing solve produced non-finite positions",
        ));
    }
    Ok(out)
}

/// Adds Gaussian noise along the vertex normals: `V_i + N(0, σ²)·n_i` with
/// `σ = sigma_edges × mean edge length`, from a ChaCha8 generator seeded with `seed`
/// (the same seed, the same noise).
///
/// - `normals` #V unit vertex normals of `mesh`
/// - returns #V noisy positions
pub fn add_normal_noise(
    mesh: &TriMesh,
    normals: &[[f64; 3]],
    sigma_edges: f64,
    seed: u64,
) -> Vec<[f64; 3]> {
    use rand::RngExt;
    use rand_chacha::rand_core::SeedableRng;
    let sigma = sigma_edges * mesh.mean_edge_length();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let normal = rand_distr::Normal::new(0.0, 1.0).expect("unit normal distribution");
    mesh.vertices
        .iter()
        .zip(normals)
        .map(|(v, n)| {
            let a: f64 = rng.sample(normal) * sigma;
            [v[0] + a * n[0], v[1] + a * n[1], v[2] + a * n[2]]
        })
        .collect()
}

/// How far a deformed copy is from a reference mesh with the same connectivity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShapeError {
    /// Root mean square vertex distance, in units of the reference's mean edge length.
    pub rms_edges: f64,
    /// Mean over faces of the angle between the face normals, in degrees.
    pub normal_deg: f64,
}

/// [`ShapeError`] of positions `v` against `reference` (same #V, same faces).
pub fn shape_error(reference: &TriMesh, v: &[[f64; 3]]) -> ShapeError {
    use crate::mesh::{cross, dot, norm, sub};
    let n = reference.n_vertices().max(1) as f64;
    let ms = reference
        .vertices
        .iter()
        .zip(v)
        .map(|(a, b)| {
            let d = sub(*a, *b);
            dot(d, d)
        })
        .sum::<f64>()
        / n;
    let unit = |p: &[[f64; 3]], f: &[usize; 3]| {
        let c = cross(sub(p[f[1]], p[f[0]]), sub(p[f[2]], p[f[0]]));
        let l = norm(c);
        if l > 0.0 {
            [c[0] / l, c[1] / l, c[2] / l]
        } else {
            [0.0; 3]
        }
    };
    let nf = reference.n_faces().max(1) as f64;
    let ang = reference
        .faces
        .iter()
        .map(|f| {
            let (a, b) = (unit(&reference.vertices, f), unit(v, f));
            dot(a, b).clamp(-1.0, 1.0).acos().to_degrees()
        })
        .sum::<f64>()
        / nf;
    let e = reference.mean_edge_length();
    ShapeError {
        rms_edges: if e > 0.0 { ms.sqrt() / e } else { ms.sqrt() },
        normal_deg: ang,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::generate::icosphere;
    use crate::mesh::{norm, sub};
    use crate::operators::vertex_normals;

    fn noisy_sphere() -> (TriMesh, TriMesh) {
        let clean = icosphere(3);
        let v = add_normal_noise(&clean, &vertex_normals(&clean), 0.2, 1);
        let noisy = TriMesh::new(v, clean.faces.clone());
        (clean, noisy)
    }

    #[test]
    fn zero_strength_is_identity_and_noise_is_seeded() {
        let (clean, noisy) = noisy_sphere();
        let w = vec![1.0; noisy.n_vertices()];
        assert_eq!(
            laplacian_smooth(&noisy, &w, 0.0, Par::Seq).unwrap(),
            noisy.vertices
        );
        let again = add_normal_noise(&clean, &vertex_normals(&clean), 0.2, 1);
        assert_eq!(again, noisy.vertices);
        let e = shape_error(&clean, &noisy.vertices);
        assert!(
            (e.rms_edges - 0.2).abs() < 0.03,
            "noise level {}",
            e.rms_edges
        );
    }

    #[test]
    fn smoothing_removes_noise() {
        let (clean, noisy) = noisy_sphere();
        let w = vec![1.0; noisy.n_vertices()];
        let s = laplacian_smooth(&noisy, &w, 1.0, Par::Seq).unwrap();
        let (e0, e1) = (
            shape_error(&clean, &noisy.vertices),
            shape_error(&clean, &s),
        );
        assert!(e1.rms_edges < 0.7 * e0.rms_edges, "{e0:?} → {e1:?}");
        assert!(e1.normal_deg < 0.6 * e0.normal_deg, "{e0:?} → {e1:?}");
    }

    #[test]
    fn heavily_constrained_vertices_are_held() {
        let (_, noisy) = noisy_sphere();
        let n = noisy.n_vertices();
        let mut c = vec![1.0; n];
        for i in (0..n).step_by(7) {
            c[i] = 100.0;
        }
        let s = laplacian_smooth(&noisy, &c, 2.0, Par::Seq).unwrap();
        let plain = laplacian_smooth(&noisy, &vec![1.0; n], 2.0, Par::Seq).unwrap();
        let moved = |p: &[[f64; 3]], i: usize| norm(sub(p[i], noisy.vertices[i]));
        for i in (0..n).step_by(7) {
            assert!(moved(&s, i) < 0.05 * moved(&plain, i).max(1e-12) + 1e-9);
        }
    }

    #[test]
    fn saliency_weights_have_unit_mean_square_and_order() {
        let c = saliency_weights(&[0.0, 0.5, 1.0, 2.0, 0.0], 0.1).unwrap();
        let ms = c.iter().map(|x| x * x).sum::<f64>() / c.len() as f64;
        assert!((ms - 1.0).abs() < 1e-12);
        assert!(c[0] < c[1] && c[1] < c[2] && c[2] <= c[3]);
        assert!(saliency_weights(&[1.0], 0.0).is_err());
        assert!(saliency_weights(&[f64::NAN], 0.1).is_err());
        let (_, noisy) = noisy_sphere();
        assert!(laplacian_smooth(&noisy, &[1.0], 1.0, Par::Seq).is_err());
        assert!(laplacian_smooth(&noisy, &vec![0.0; noisy.n_vertices()], 1.0, Par::Seq).is_err());
        assert!(laplacian_smooth(&noisy, &vec![1.0; noisy.n_vertices()], -1.0, Par::Seq).is_err());
    }
}
