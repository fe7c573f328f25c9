//! Procedural meshes: icospheres and shapes with known answers, for tests and the demo.

use super::{TriMesh, norm, scale};
use std::collections::HashMap;

/// The unit icosphere: an icosahedron subdivided `level` times (each step splits every
/// triangle in four), vertices projected to the unit sphere, outward orientation.
///
/// - returns a mesh with 10·4^level + 2 vertices and 20·4^level faces
pub fn icosphere(level: u32) -> TriMesh {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut v: Vec<[f64; 3]> = vec![
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ];
    for p in v.iter_mut() {
        *p = scale(*p, 1.0 / norm(*p));
    }
    let mut f: Vec<[usize; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..level {
        let mut mid: HashMap<(usize, usize), usize> = HashMap::new();
        let mut midpoint = |a: usize, b: usize, v: &mut Vec<[f64; 3]>| -> usize {
            let key = (a.min(b), a.max(b));
            *mid.entry(key).or_insert_with(|| {
                let p = [
                    (v[a][0] + v[b][0]) * 0.5,
                    (v[a][1] + v[b][1]) * 0.5,
                    (v[a][2] + v[b][2]) * 0.5,
                ];
                v.push(scale(p, 1.0 / norm(p)));
                v.len() - 1
            })
        };
        let mut nf = Vec::with_capacity(f.len() * 4);
        for &[a, b, c] in &f {
            let ab = midpoint(a, b, &mut v);
            let bc = midpoint(b, c, &mut v);
            let ca = midpoint(c, a, &mut v);
            nf.push([a, ab, ca]);
            nf.push([b, bc, ab]);
            nf.push([c, ca, bc]);
            nf.push([ab, bc, ca]);
        }
        f = nf;
    }
    TriMesh::new(v, f)
}

/// A radial feature on a sphere: `r(u) += height · exp(−θ²/(2·width²))`, θ the angle between
/// the unit direction `u` and `center`.
#[derive(Clone, Copy, Debug)]
pub struct Bump {
    /// Direction of the bump's apex (need not be unit length).
    pub center: [f64; 3],
    /// Angular width (radians) of the Gaussian profile.
    pub width: f64,
    /// Radial height at the apex (negative for a dent), in units of the sphere radius.
    pub height: f64,
}

/// A star-shaped surface: the icosphere of `level` with every vertex `u` moved to
/// `(1 + Σ_k bump_k(u)) · u`.
///
/// - `level`  icosphere subdivision level (10·4^level + 2 vertices)
/// - `bumps`  the radial features
/// - returns the displaced mesh (same connectivity as `icosphere(level)`)
pub fn bumpy_sphere(level: u32, bumps: &[Bump]) -> TriMesh {
    let mut m = icosphere(level);
    let centers: Vec<[f64; 3]> = bumps
        .iter()
        .map(|b| scale(b.center, 1.0 / norm(b.center)))
        .collect();
    for u in m.vertices.iter_mut() {
        let mut r = 1.0;
        for (b, c) in bumps.iter().zip(&centers) {
            let theta = super::dot(*u, *c).clamp(-1.0, 1.0).acos();
            r += b.height * (-theta * theta / (2.0 * b.width * b.width)).exp();
        }
        *u = scale(*u, r);
    }
    m
}

/// The bumps of [`demo`]: four identical legs, one different limb (a longer, thinner tail),
/// and three small bumps of different sizes on the body.
pub fn demo_bumps() -> Vec<Bump> {
    let leg = |x: f64, z: f64| Bump {
        center: [x, -1.0, z],
        width: 0.14,
        height: 0.6,
    };
    let bump = |center: [f64; 3], width: f64, height: f64| Bump {
        center,
        width,
        height,
    };
    vec![
        leg(0.8, 0.8),
        leg(-0.8, 0.8),
        leg(0.8, -0.8),
        leg(-0.8, -0.8),
        // the odd limb: longer and thinner than the legs, pointing backwards
        bump([0.0, 0.3, -1.0], 0.09, 1.0),
        // small bumps of decreasing size on the body
        bump([0.0, 0.6, 1.0], 0.12, 0.15),
        bump([0.85, 0.6, 0.25], 0.09, 0.10),
        bump([-0.85, 0.6, 0.25], 0.06, 0.07),
    ]
}

/// The built-in demo mesh of `meshsal saliency` without arguments: a sphere (icosphere level 5,
/// 10,242 vertices) with four identical legs, one different limb and three small bumps of
/// different sizes — clear local features (the bumps, the limb tips) and a clear global
/// structure (the odd limb among repeated ones).
pub fn demo() -> TriMesh {
    bumpy_sphere(5, &demo_bumps())
}

/// A similarity copy of a mesh: rotated about a fixed generic axis (Euler angles 0.7, −1.3, 2.1
/// rad about x, y, z), uniformly scaled by `s`, translated by `t` — for invariance checks.
///
/// - `mesh`  #V by 3 vertices, #F by 3 faces
/// - returns the same faces with vertices `s·R·v + t`
pub fn similarity(mesh: &TriMesh, s: f64, t: [f64; 3]) -> TriMesh {
    let (a, b, c) = (0.7f64, -1.3f64, 2.1f64);
    let rx = [
        [1.0, 0.0, 0.0],
        [0.0, a.cos(), -a.sin()],
        [0.0, a.sin(), a.cos()],
    ];
    let ry = [
        [b.cos(), 0.0, b.sin()],
        [0.0, 1.0, 0.0],
        [-b.sin(), 0.0, b.cos()],
    ];
    let rz = [
        [c.cos(), -c.sin(), 0.0],
        [c.sin(), c.cos(), 0.0],
        [0.0, 0.0, 1.0],
    ];
    let mul = |m: [[f64; 3]; 3], p: [f64; 3]| {
        [0, 1, 2].map(|r| m[r][0] * p[0] + m[r][1] * p[1] + m[r][2] * p[2])
    };
    let v = mesh
        .vertices
        .iter()
        .map(|&p| {
            let q = mul(rz, mul(ry, mul(rx, p)));
            [s * q[0] + t[0], s * q[1] + t[1], s * q[2] + t[2]]
        })
        .collect();
    TriMesh::new(v, mesh.faces.clone())
}

/// The mesh with its vertices renumbered: new vertex j is old vertex `perm[j]`.
///
/// - `perm`  a permutation of 0..#V
/// - returns the renumbered mesh and `inv` (old vertex o is new vertex `inv[o]`); faces keep
///   their order and orientation
pub fn permute_vertices(mesh: &TriMesh, perm: &[usize]) -> (TriMesh, Vec<usize>) {
    let n = mesh.n_vertices();
    assert_eq!(perm.len(), n, "one entry per vertex");
    let mut inv = vec![usize::MAX; n];
    for (j, &o) in perm.iter().enumerate() {
        inv[o] = j;
    }
    assert!(inv.iter().all(|&j| j < n), "perm must be a permutation");
    let v = perm.iter().map(|&o| mesh.vertices[o]).collect();
    let f = mesh.faces.iter().map(|f| f.map(|i| inv[i])).collect();
    (TriMesh::new(v, f), inv)
}

/// One step of Loop subdivision (Loop 1987), with the usual crease rules on boundary edges.
///
/// - `mesh`  #V by 3 vertices, #F by 3 faces (manifold edges expected; an edge with more than two
///   faces is treated as a crease)
/// - returns a mesh whose first #V vertices are the input vertices moved by the even-vertex rule
///   (so vertex i of the output corresponds to vertex i of the input), followed by one new vertex
///   per edge; 4·#F faces, orientation preserved.
pub fn loop_subdivide(mesh: &TriMesh) -> TriMesh {
    let n = mesh.n_vertices();
    let mut edge_id: HashMap<(usize, usize), usize> = HashMap::with_capacity(3 * mesh.n_faces());
    // per edge: endpoints and the opposite vertices of its faces
    let mut edges: Vec<([usize; 2], Vec<usize>)> = Vec::with_capacity(3 * mesh.n_faces() / 2 + 1);
    let mut face_edges = Vec::with_capacity(mesh.n_faces());
    for f in &mesh.faces {
        let mut fe = [0usize; 3];
        for k in 0..3 {
            let (a, b, o) = (f[k], f[(k + 1) % 3], f[(k + 2) % 3]);
            let key = (a.min(b), a.max(b));
            let id = *edge_id.entry(key).or_insert_with(|| {
                edges.push(([key.0, key.1], Vec::new()));
                edges.len() - 1
            });
            edges[id].1.push(o);
            fe[k] = id;
        }
        face_edges.push(fe);
    }
    let v = &mesh.vertices;
    let mut out: Vec<[f64; 3]> = Vec::with_capacity(n + edges.len());
    // even vertices
    let mut nbrs: Vec<Vec<usize>> = vec![Vec::new(); n];
    let mut crease_nbrs: Vec<Vec<usize>> = vec![Vec::new(); n];
    for ([a, b], opp) in &edges {
        nbrs[*a].push(*b);
        nbrs[*b].push(*a);
        if opp.len() != 2 {
            crease_nbrs[*a].push(*b);
            crease_nbrs[*b].push(*a);
        }
    }
    for i in 0..n {
        let p = v[i];
        let new = if crease_nbrs[i].len() >= 2 {
            if crease_nbrs[i].len() == 2 {
                let (q, r) = (v[crease_nbrs[i][0]], v[crease_nbrs[i][1]]);
                super::add(scale(p, 0.75), scale(super::add(q, r), 0.125))
            } else {
                p // a corner where several creases meet stays put
            }
        } else if nbrs[i].is_empty() {
            p
        } else {
            let k = nbrs[i].len() as f64;
            let c = 3.0 / 8.0 + 0.25 * (2.0 * std::f64::consts::PI / k).cos();
            let beta = (5.0 / 8.0 - c * c) / k;
            let mut s = scale(p, 1.0 - k * beta);
            for &j in &nbrs[i] {
                s = super::add(s, scale(v[j], beta));
            }
            s
        };
        out.push(new);
    }
    // odd vertices
    for ([a, b], opp) in &edges {
        let mid = if opp.len() == 2 {
            let s = scale(super::add(v[*a], v[*b]), 3.0 / 8.0);
            super::add(s, scale(super::add(v[opp[0]], v[opp[1]]), 1.0 / 8.0))
        } else {
            scale(super::add(v[*a], v[*b]), 0.5)
        };
        out.push(mid);
    }
    let mut faces = Vec::with_capacity(4 * mesh.n_faces());
    for (f, fe) in mesh.faces.iter().zip(&face_edges) {
        // fe[k] is the edge (f[k], f[k+1])
        let e = fe.map(|id| n + id);
        faces.push([f[0], e[0], e[2]]);
        faces.push([f[1], e[1], e[0]]);
        faces.push([f[2], e[2], e[1]]);
        faces.push([e[0], e[1], e[2]]);
    }
    TriMesh::new(out, faces)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{cross, dot, sub};

    #[test]
    fn icosphere_counts_and_orientation() {
        for level in 0..4 {
            let m = icosphere(level);
            let k = 4usize.pow(level);
            assert_eq!(m.n_vertices(), 10 * k + 2);
            assert_eq!(m.n_faces(), 20 * k);
            for f in &m.faces {
                let [a, b, c] = f.map(|i| m.vertices[i]);
                let n = cross(sub(b, a), sub(c, a));
                assert!(dot(n, a) > 0.0, "faces point outward");
            }
        }
        let area = icosphere(5).area();
        assert!((area - 4.0 * std::f64::consts::PI).abs() < 0.01);
    }
    #[test]
    fn loop_subdivision_of_a_sphere() {
        let m = icosphere(2);
        let s = loop_subdivide(&m);
        assert_eq!(s.n_faces(), 4 * m.n_faces());
        // V − E + F = 2 stays, E = 3F/2
        assert_eq!(s.n_vertices(), m.n_vertices() + 3 * m.n_faces() / 2);
        // Loop shrinks a convex polyhedron a little but keeps it round and centred
        let r: Vec<f64> = s.vertices.iter().map(|p| norm(*p)).collect();
        let (lo, hi) = r
            .iter()
            .fold((f64::MAX, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
        assert!(lo > 0.9 && hi <= 1.0 + 1e-12, "{lo} {hi}");
        for f in &s.faces {
            let [a, b, c] = f.map(|i| s.vertices[i]);
            assert!(
                dot(cross(sub(b, a), sub(c, a)), a) > 0.0,
                "orientation kept"
            );
        }
    }

    #[test]
    fn demo_mesh_has_its_features() {
        let d = demo();
        assert_eq!(d.n_vertices(), 10242);
        let r: Vec<f64> = d.vertices.iter().map(|p| norm(*p)).collect();
        let max = r.iter().cloned().fold(0.0, f64::max);
        assert!(max > 1.8, "the odd limb reaches out: {max}");
    }
}
