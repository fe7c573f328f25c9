//! The low-frequency model of Eq. 1: `V^m = Φ (Φᵀ M V)`, the projection of the positions on
//! the first m eigenvectors (all of them, the constant mode included: it carries the
//! centroid).

use super::{ComponentSpectrum, Spectrum};
use crate::linalg::{Accum, Mat, Par, matmul_accum as matmul};

/// Spectral coefficients `x̃ = Φᵀ M V` (Eq. 1).
///
/// - `spec`  k pairs, `vectors` #V by k, M-orthonormal
/// - `mass`  #V lumped masses (the M the spectrum was computed with)
/// - `v`     #V by 3 positions
/// - returns k by 3
pub fn spectral_coefficients(spec: &Spectrum, mass: &[f64], v: &[[f64; 3]]) -> Mat<f64> {
    let n = spec.vectors.nrows();
    assert_eq!(
        mass.len(),
        n,
        "spectral_coefficients: mass does not match the spectrum"
    );
    assert_eq!(
        v.len(),
        n,
        "spectral_coefficients: positions do not match the spectrum"
    );
    let mv = Mat::from_fn(n, 3, |i, c| mass[i] * v[i][c]);
    let mut x = Mat::<f64>::zeros(spec.vectors.ncols(), 3);
    matmul(
        x.as_mut(),
        Accum::Replace,
        spec.vectors.transpose(),
        mv.as_ref(),
        1.0,
        Par::Seq,
    );
    x
}

/// The low-frequency model `V^m = Φ (Φᵀ M V)` with all k modes of `spec` (Eq. 1).
///
/// - `spec`  k pairs, `vectors` #V by k, M-orthonormal
/// - `mass`  #V lumped masses
/// - `v`     #V by 3 positions
/// - returns #V by 3 smoothed positions (same faces as the input mesh)
pub fn lowfreq(spec: &Spectrum, mass: &[f64], v: &[[f64; 3]]) -> Vec<[f64; 3]> {
    let x = spectral_coefficients(spec, mass, v);
    let n = v.len();
    let mut out = Mat::<f64>::zeros(n, 3);
    matmul(
        out.as_mut(),
        Accum::Replace,
        spec.vectors.as_ref(),
        x.as_ref(),
        1.0,
        Par::Seq,
    );
    (0..n)
        .map(|i| [out[(i, 0)], out[(i, 1)], out[(i, 2)]])
        .collect()
}

/// The low-frequency model of a whole mesh from its per-component spectra
/// ([`super::eigs_per_component`]): each component projected on its own modes (Eq. 1); the
/// vertices of a component without a spectrum keep their positions.
///
/// - `v`      #V by 3 positions of the mesh
/// - `comps`  its components
/// - returns #V by 3
pub fn lowfreq_components(v: &[[f64; 3]], comps: &[ComponentSpectrum]) -> Vec<[f64; 3]> {
    let mut out = v.to_vec();
    for c in comps {
        if let Some(s) = &c.spectrum {
            let vc: Vec<[f64; 3]> = c.vertices.iter().map(|&i| v[i]).collect();
            for (local, p) in lowfreq(s, &c.mass, &vc).into_iter().enumerate() {
                out[c.vertices[local]] = p;
            }
        }
    }
    out
}
