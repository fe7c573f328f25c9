//! Discrete operators on a triangle mesh (paper §3.1, DESIGN.md §1): PSD cotangent Laplacian,
//! mixed-Voronoi lumped mass, area-weighted vertex normals, signed mean curvature.
//!
//! Conventions (libigl's, so that results match `igl::cotmatrix` / `igl::massmatrix` to
//! rounding):
//! - `L` is **positive** semi-definite: `L = -igl::cotmatrix(V, F)`, `L_ij = -(cot α_ij + cot
//!   β_ij)/2` for an edge `ij` (α, β the angles opposite it), `L_ii = -Σ_{j≠i} L_ij`; rows sum
//!   to 0, so `L·1 = 0`.
//! - `M` is diagonal, returned as its diagonal: the mixed Voronoi area of Meyer et al. 2002
//!   (`igl::massmatrix(MASSMATRIX_TYPE_VORONOI)`).
//! - Cotangents and areas are computed from edge lengths (Kahan's stable Heron formula for the
//!   area), exactly as libigl does.
//!
//! Degenerate faces (zero area) contribute nothing to `L` and `M`; clean the mesh first
//! (`mesh::clean`) so that every vertex has positive mass.

use crate::TriMesh;
use crate::linalg::sparse::{self, SparseMatrix};
use crate::mesh::{cross, dot, norm, sub};

/// Squared edge lengths of face `f`, numbered by the opposite corner (libigl
/// `squared_edge_lengths`): `[|v1−v2|², |v2−v0|², |v0−v1|²]`.
#[inline]
fn squared_edge_lengths(m: &TriMesh, f: &[usize; 3]) -> [f64; 3] {
    let [a, b, c] = f.map(|i| m.vertices[i]);
    let d = |p: [f64; 3], q: [f64; 3]| {
        let e = sub(p, q);
        dot(e, e)
    };
    [d(b, c), d(c, a), d(a, b)]
}

/// Twice the triangle area from its edge lengths, Kahan's stable Heron formula (libigl
/// `doublearea(l)`); 0 for a degenerate (or numerically impossible) triangle.
#[inline]
fn double_area_from_lengths(l: [f64; 3]) -> f64 {
    let mut s = l;
    s.sort_by(|x, y| y.partial_cmp(x).unwrap_or(std::cmp::Ordering::Equal));
    let (a, b, c) = (s[0], s[1], s[2]);
    let arg = (a + (b + c)) * (c - (a - b)) * (c + (a - b)) * (a + (b - c));
    if arg > 0.0 {
        2.0 * 0.25 * arg.sqrt()
    } else {
        0.0
    }
}

/// Half-cotangents of face `f`, `C[k] = cot(angle at corner k)/2`, the weight of the edge
/// opposite corner k (libigl `cotmatrix_entries`). `None` for a degenerate face.
#[inline]
fn half_cotangents(m: &TriMesh, f: &[usize; 3]) -> Option<[f64; 3]> {
    let l2 = squared_edge_lengths(m, f);
    let l = l2.map(f64::sqrt);
    let dbl_a = double_area_from_lengths(l);
    if !(dbl_a > 0.0) || !dbl_a.is_finite() {
        return None;
    }
    Some([
        (l2[1] + l2[2] - l2[0]) / dbl_a / 4.0,
        (l2[2] + l2[0] - l2[1]) / dbl_a / 4.0,
        (l2[0] + l2[1] - l2[2]) / dbl_a / 4.0,
    ])
}

/// The positive semi-definite cotangent Laplacian (paper §3.1).
///
/// - `mesh`  #V vertices, #F faces
/// - returns `L`, #V by #V, symmetric, `L_ij = -(cot α_ij + cot β_ij)/2`, `L_ii = -Σ_j L_ij`
///   (exactly libigl's `-cotmatrix(V, F)`). Boundary edges get the one cotangent they have.
pub fn cotan_laplacian(mesh: &TriMesh) -> SparseMatrix {
    let n = mesh.n_vertices();
    let mut t: Vec<(usize, usize, f64)> = Vec::with_capacity(12 * mesh.n_faces());
    for f in &mesh.faces {
        let Some(c) = half_cotangents(mesh, f) else {
            continue;
        };
        // edge opposite corner k: (f[k+1], f[k+2])
        for k in 0..3 {
            let (i, j) = (f[(k + 1) % 3], f[(k + 2) % 3]);
            let w = c[k];
            t.push((i, j, -w));
            t.push((j, i, -w));
            t.push((i, i, w));
            t.push((j, j, w));
        }
    }
    sparse::from_triplets(n, n, &t).expect("face indices are < #V")
}

/// The lumped mass matrix: mixed Voronoi area per vertex (Meyer et al. 2002, libigl
/// `massmatrix(V, F, MASSMATRIX_TYPE_VORONOI)`).
///
/// For a non-obtuse triangle each corner gets its circumcentric Voronoi area; for an obtuse
/// one, A/2 goes to the obtuse corner and A/4 to the two others.
///
/// - returns the diagonal of `M`, #V values (0 for a vertex in no non-degenerate face)
pub fn mass_voronoi(mesh: &TriMesh) -> Vec<f64> {
    let mut m = vec![0.0; mesh.n_vertices()];
    for f in &mesh.faces {
        let l2 = squared_edge_lengths(mesh, f);
        let l = l2.map(f64::sqrt);
        let dbl_a = double_area_from_lengths(l);
        if !(dbl_a > 0.0) || !dbl_a.is_finite() {
            continue;
        }
        // cosines of the corner angles
        let cos = [
            (l[2] * l[2] + l[1] * l[1] - l[0] * l[0]) / (l[1] * l[2] * 2.0),
            (l[0] * l[0] + l[2] * l[2] - l[1] * l[1]) / (l[2] * l[0] * 2.0),
            (l[1] * l[1] + l[0] * l[0] - l[2] * l[2]) / (l[0] * l[1] * 2.0),
        ];
        let q = if cos[0] < 0.0 {
            [0.25 * dbl_a, 0.125 * dbl_a, 0.125 * dbl_a]
        } else if cos[1] < 0.0 {
            [0.125 * dbl_a, 0.25 * dbl_a, 0.125 * dbl_a]
        } else if cos[2] < 0.0 {
            [0.125 * dbl_a, 0.125 * dbl_a, 0.25 * dbl_a]
        } else {
            // circumcentre barycentric coordinates ∝ cos·l, normalised; partial areas of the
            // three sub-triangles (circumcentre, opposite edge)
            let bc = [cos[0] * l[0], cos[1] * l[1], cos[2] * l[2]];
            let s = bc[0] + bc[1] + bc[2];
            let p = bc.map(|x| x / s * dbl_a * 0.5);
            [
                (p[1] + p[2]) * 0.5,
                (p[2] + p[0]) * 0.5,
                (p[0] + p[1]) * 0.5,
            ]
        };
        for k in 0..3 {
            m[f[k]] += q[k];
        }
    }
    m
}

/// Unit area-weighted vertex normals (libigl `per_vertex_normals`, area weighting): the sum
/// of the unnormalised face normals `(v1−v0)×(v2−v0)` of the incident faces, normalised.
///
/// - returns #V unit vectors, outward for a counter-clockwise (outward) orientation; `[0,0,0]`
///   for a vertex in no non-degenerate face
pub fn vertex_normals(mesh: &TriMesh) -> Vec<[f64; 3]> {
    let mut nrm = vec![[0.0; 3]; mesh.n_vertices()];
    for f in &mesh.faces {
        let [a, b, c] = f.map(|i| mesh.vertices[i]);
        let fnrm = cross(sub(b, a), sub(c, a));
        for &i in f {
            for k in 0..3 {
                nrm[i][k] += fnrm[k];
            }
        }
    }
    for v in nrm.iter_mut() {
        let l = norm(*v);
        if l > 0.0 {
            *v = v.map(|x| x / l);
        }
    }
    nrm
}

/// Signed mean curvature `H = ⟨½ M⁻¹ L V, n⟩` (DESIGN.md §1), with `n` the unit area-weighted
/// vertex normal: `+1/r` on a sphere of radius r with outward orientation, negative in
/// concave (saddle-free, inward-bent) regions.
///
/// - `mesh`  #V vertices, #F faces (its positions V, #V by 3)
/// - `l`     #V by #V PSD cotangent Laplacian of `mesh` ([`cotan_laplacian`])
/// - `mass`  #V mixed-Voronoi areas ([`mass_voronoi`])
/// - returns #V values; 0 at a vertex with zero mass
pub fn mean_curvature(mesh: &TriMesh, l: &SparseMatrix, mass: &[f64]) -> Vec<f64> {
    let n = mesh.n_vertices();
    assert_eq!(l.nrows(), n, "mean_curvature: L does not match the mesh");
    assert_eq!(
        mass.len(),
        n,
        "mean_curvature: mass does not match the mesh"
    );
    let normals = vertex_normals(mesh);
    // (L V) row by row: L is symmetric, so column j of L gives row j.
    let (cp, ri, val) = (l.col_ptr(), l.row_idx(), l.val());
    let mut h = vec![0.0; n];
    for j in 0..n {
        let mut lv = [0.0; 3];
        for p in cp[j]..cp[j + 1] {
            let v = mesh.vertices[ri[p]];
            for k in 0..3 {
                lv[k] += val[p] * v[k];
            }
        }
        if mass[j] > 0.0 {
            h[j] = 0.5 * dot(lv, normals[j]) / mass[j];
        }
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::generate::icosphere;

    #[test]
    fn laplacian_rows_sum_to_zero_and_mass_is_area() {
        let m = icosphere(3);
        let l = cotan_laplacian(&m);
        let ones = vec![1.0; m.n_vertices()];
        let r = sparse::mul_vec(&l, &ones);
        assert!(r.iter().all(|x| x.abs() < 1e-12));
        let mass = mass_voronoi(&m);
        let total: f64 = mass.iter().sum();
        assert!((total - m.area()).abs() < 1e-12 * m.area());
        let h = mean_curvature(&m, &l, &mass);
        assert!(
            h.iter().all(|x| (x - 1.0).abs() < 0.01),
            "H ≈ 1 on the unit sphere"
        );
    }

    #[test]
    fn obtuse_triangle_mass_split() {
        // one obtuse triangle: A/2 to the obtuse corner, A/4 to the others
        let m = TriMesh::new(
            vec![[0.0, 0.0, 0.0], [4.0, 0.0, 0.0], [2.0, 0.5, 0.0]],
            vec![[0, 1, 2]],
        );
        let a = m.area();
        let mass = mass_voronoi(&m);
        assert!((mass[2] - a / 2.0).abs() < 1e-14);
        assert!((mass[0] - a / 4.0).abs() < 1e-14 && (mass[1] - a / 4.0).abs() < 1e-14);
        // equilateral: a third each
        let s = 3f64.sqrt() / 2.0;
        let e = TriMesh::new(
            vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, s, 0.0]],
            vec![[0, 1, 2]],
        );
        let me = mass_voronoi(&e);
        for x in me {
            assert!((x - e.area() / 3.0).abs() < 1e-15);
        }
    }
}
