//! k-means segmentation over faces in the manner of Shlafman, Tal and Katz (2002), with the face
//! distance of Katz and Tal (2003), plain or guided by the global structure saliency (§5.3).
//!
//! **Dual graph.** Nodes are faces; two faces sharing an edge are joined by
//!
//! `w(f,g) = δ·Geod(f,g)/avg(Geod) + (1−δ)·[Ang(f,g)/avg(Ang) + μ·Sal(f,g)/avg(Sal)]`
//!
//! - `Geod(f,g)`: centroid of f → midpoint of the shared edge → centroid of g;
//! - `Ang(f,g) = η·(1 − cos α)`, α the angle between the face normals, η = 1 for a concave edge and
//!   `eta_convex` (small) for a convex one, so cuts prefer concave creases (the minima rule);
//! - `Sal(f,g) = |ŝ_f − ŝ_g|`, the jump of the normalized face saliency across the edge (guided
//!   mode only, μ = `guidance.weight` ≥ 0 relative to the angular term; μ = 0 is plain k-means):
//!   crossing the border of a salient region costs, so segment borders settle on it. (The
//!   saliency term is added, not taken from the angular term's share: a share would also shift
//!   the balance towards the geodesic term, i.e. act like a larger δ.)
//!
//! The face distance d(f,g) is the shortest path in this graph (Dijkstra).
//!
//! **Seeds.** The first seed is the face farthest from the face nearest the area centroid; each
//! next one maximizes `min_k d(seed_k, f) · (b + ŝ_f)` (b = `guidance.seed_bias`; plain: the
//! iterative farthest face; with `guidance.plain_seeds` the seeds are those of plain k-means, on
//! the graph without the saliency term). **Iteration.** Assign every face to its nearest seed (one
//! multi-source Dijkstra: the clusters are connected), re-center every cluster on the face that
//! minimizes the sum of distances to the cluster's faces (paths inside the cluster), repeat until
//! no center moves or `max_iter`. The medoid search evaluates a handful of candidates exactly — the
//! current center and those with the smallest sum of distances to a fixed sample of the cluster's
//! faces — and moves only to a strictly better one, so the objective never increases.

use super::graph::Graph;
use crate::error::{Error, Result};
use crate::mesh::{TriMesh, add, cross, dot, norm, scale, sub};
use crate::progress::Progress;
use rand::seq::index::sample;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use std::collections::HashMap;

/// How the global saliency guides the segmentation (all zero = plain k-means).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Guidance {
    /// μ ≥ 0: the weight of the saliency jump across a dual edge relative to the angular term.
    pub weight: f64,
    /// b: seeds maximize `distance · (b + ŝ)`; infinite b = farthest-face seeds.
    pub seed_bias: f64,
    /// Seeds chosen on the plain graph (no saliency term), as plain k-means does; the saliency
    /// then acts on the assignment and the re-centering only.
    pub plain_seeds: bool,
}

impl Guidance {
    /// No guidance: plain k-means.
    pub const NONE: Guidance = Guidance {
        weight: 0.0,
        seed_bias: f64::INFINITY,
        plain_seeds: true,
    };
}

impl Default for Guidance {
    /// μ = 1, farthest-face seeds (b = ∞) on the plain graph: chosen on the Princeton subset
    /// (README, "Segmentation": μ ∈ {0.1 … 2} × plain/guided seeds × b ∈ {∞, 1, 0.25}; every
    /// μ ≥ 0.5 with plain seeds improves both 1 − RI and GCE but one, μ = 1 is mid-plateau).
    fn default() -> Self {
        Guidance {
            weight: 1.0,
            seed_bias: f64::INFINITY,
            plain_seeds: true,
        }
    }
}

/// Parameters of [`kmeans_segment`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KMeansParams {
    /// Number of segments K.
    pub k: usize,
    /// δ: weight of the geodesic term against the angular (and saliency) term.
    pub delta: f64,
    /// η for convex edges (concave edges have η = 1).
    pub eta_convex: f64,
    /// Iteration cap.
    pub max_iter: usize,
    /// Faces sampled per cluster to rank medoid candidates.
    pub medoid_samples: usize,
    /// Candidates per cluster whose sum of distances is computed exactly.
    pub medoid_candidates: usize,
    /// Choose the seeds by geodesic distance alone (the extremities of the shape) instead of the
    /// full face distance (which also favours faces inside small concave pits).
    pub seed_geodesic: bool,
    /// A converged cluster with fewer than this share of #F/K faces is re-seeded at the face of
    /// the largest cluster farthest from that cluster's center, and the iteration goes on
    /// (at most K such repairs). 0 disables.
    pub min_cluster_share: f64,
}

impl KMeansParams {
    /// Defaults for K segments.
    pub fn new(k: usize) -> Self {
        KMeansParams {
            k,
            // chosen on the Princeton subset (README): δ in {0.05 … 0.8} × η in {0 … 0.2}
            delta: 0.2,
            eta_convex: 0.02,
            max_iter: 20,
            medoid_samples: 24,
            medoid_candidates: 6,
            // both tried on the Princeton subset and left off (README)
            seed_geodesic: false,
            min_cluster_share: 0.0,
        }
    }
}

/// The result of [`kmeans_segment`].
#[derive(Clone, Debug)]
pub struct KMeansResult {
    /// #F labels 0..K−1.
    pub labels: Vec<usize>,
    /// K center faces.
    pub centers: Vec<usize>,
    /// Iterations run (assignment + re-centering).
    pub iterations: usize,
    /// Whether the centers stopped moving before the cap.
    pub converged: bool,
    /// Σ over faces of the distance to their center (the k-means objective).
    pub cost: f64,
}

/// The dual graph of a mesh with the Katz–Tal face distance (see the module docs).
#[derive(Clone, Debug)]
pub struct DualGraph {
    pub graph: Graph,
    /// The same graph weighted by the geodesic term alone (centroid–edge midpoint–centroid).
    pub geodesic: Graph,
    /// Face centroids, #F by 3.
    pub centroids: Vec<[f64; 3]>,
    /// Face areas, #F.
    pub areas: Vec<f64>,
}

/// Per-face saliency from per-vertex saliency: the mean over the face's vertices.
///
/// - `vertex_saliency` #V
/// - returns #F
pub fn face_saliency(mesh: &TriMesh, vertex_saliency: &[f64]) -> Result<Vec<f64>> {
    if vertex_saliency.len() != mesh.n_vertices() {
        return Err(Error::invalid(format!(
            "saliency has {} values for {} vertices",
            vertex_saliency.len(),
            mesh.n_vertices()
        )));
    }
    if vertex_saliency.iter().any(|s| !s.is_finite()) {
        return Err(Error::invalid("saliency has a non-finite value"));
    }
    Ok(mesh
        .faces
        .iter()
        .map(|f| f.iter().map(|&v| vertex_saliency[v]).sum::<f64>() / 3.0)
        .collect())
}

/// Normalizes face saliency to [0, 1] robustly: divided by its 95th percentile (the maximum if
/// that is 0) and clipped at 1. Negative values are clipped to 0.
pub fn normalize_saliency(s: &[f64]) -> Vec<f64> {
    if s.is_empty() {
        return Vec::new();
    }
    let mut sorted: Vec<f64> = s.iter().map(|x| x.max(0.0)).collect();
    sorted.sort_by(f64::total_cmp);
    let q = sorted[((sorted.len() - 1) as f64 * 0.95).round() as usize];
    let top = if q > 0.0 { q } else { sorted[sorted.len() - 1] };
    if top <= 0.0 {
        return vec![0.0; s.len()];
    }
    s.iter().map(|x| (x.max(0.0) / top).min(1.0)).collect()
}

impl DualGraph {
    /// Builds the dual graph of `mesh` with the weights of the module docs.
    ///
    /// - `saliency`: normalized face saliency ŝ (#F, in [0, 1]) for the guided term, with its
    ///   weight μ = `guidance_weight`; `None` or μ = 0 for plain k-means.
    pub fn new(
        mesh: &TriMesh,
        delta: f64,
        eta_convex: f64,
        saliency: Option<&[f64]>,
        guidance_weight: f64,
    ) -> Result<Self> {
        let nf = mesh.n_faces();
        let nv = mesh.n_vertices();
        if let Some(f) = mesh.faces.iter().position(|f| f.iter().any(|&i| i >= nv)) {
            return Err(Error::invalid(format!(
                "face {f} refers to a vertex beyond the {nv} vertices"
            )));
        }
        if !(0.0..=1.0).contains(&delta) {
            return Err(Error::usage("delta must lie in [0, 1]"));
        }
        if !guidance_weight.is_finite() || guidance_weight < 0.0 {
            return Err(Error::usage(
                "the saliency guidance weight must be finite and non-negative",
            ));
        }
        if eta_convex.is_nan() || eta_convex < 0.0 {
            return Err(Error::usage("eta_convex must be non-negative"));
        }
        let p = &mesh.vertices;
        let centroids: Vec<[f64; 3]> = mesh
            .faces
            .iter()
            .map(|f| scale(add(add(p[f[0]], p[f[1]]), p[f[2]]), 1.0 / 3.0))
            .collect();
        let normals: Vec<[f64; 3]> = mesh
            .faces
            .iter()
            .map(|f| {
                let n = cross(sub(p[f[1]], p[f[0]]), sub(p[f[2]], p[f[0]]));
                let l = norm(n);
                if l > 0.0 { scale(n, 1.0 / l) } else { [0.0; 3] }
            })
            .collect();
        let areas: Vec<f64> = (0..nf).map(|f| mesh.face_area(f)).collect();
        // Faces around each undirected edge.
        let mut around: HashMap<(usize, usize), Vec<(usize, usize)>> = HashMap::new();
        for (fi, f) in mesh.faces.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (f[k], f[(k + 1) % 3]);
                if a == b {
                    continue;
                }
                // remember the vertex opposite the edge
                around
                    .entry((a.min(b), a.max(b)))
                    .or_default()
                    .push((fi, f[(k + 2) % 3]));
            }
        }
        let mut keys: Vec<&(usize, usize)> = around.keys().collect();
        keys.sort_unstable();
        struct Raw {
            f: u32,
            g: u32,
            geod: f64,
            ang: f64,
            sal: f64,
        }
        let mut raw = Vec::with_capacity(3 * nf / 2);
        for key in keys {
            let fs = &around[key];
            let mid = scale(add(p[key.0], p[key.1]), 0.5);
            for x in 0..fs.len() {
                for y in x + 1..fs.len() {
                    let ((f, _), (g, opp_g)) = (fs[x], fs[y]);
                    if f == g {
                        continue;
                    }
                    let geod = norm(sub(centroids[f], mid)) + norm(sub(mid, centroids[g]));
                    let (nf_, ng) = (normals[f], normals[g]);
                    let cos = dot(nf_, ng).clamp(-1.0, 1.0);
                    // g's far vertex below f's plane: the edge is convex.
                    let convex = dot(nf_, sub(p[opp_g], p[key.0])) < 0.0;
                    let eta = if convex { eta_convex } else { 1.0 };
                    let ang = if norm(nf_) > 0.0 && norm(ng) > 0.0 {
                        eta * (1.0 - cos)
                    } else {
                        0.0
                    };
                    let sal = saliency.map_or(0.0, |s| (s[f] - s[g]).abs());
                    raw.push(Raw {
                        f: f as u32,
                        g: g as u32,
                        geod,
                        ang,
                        sal,
                    });
                }
            }
        }
        let avg = |x: fn(&Raw) -> f64| {
            if raw.is_empty() {
                0.0
            } else {
                raw.iter().map(x).sum::<f64>() / raw.len() as f64
            }
        };
        let (ag, aa, asal) = (avg(|r| r.geod), avg(|r| r.ang), avg(|r| r.sal));
        let mu = if saliency.is_some() && asal > 0.0 {
            guidance_weight
        } else {
            0.0
        };
        let term = |x: f64, a: f64| if a > 0.0 { x / a } else { 0.0 };
        let edges: Vec<(u32, u32, f64)> = raw
            .iter()
            .map(|r| {
                let w = delta * term(r.geod, ag)
                    + (1.0 - delta) * (term(r.ang, aa) + mu * term(r.sal, asal));
                (r.f, r.g, w)
            })
            .collect();
        let geo: Vec<(u32, u32, f64)> = raw.iter().map(|r| (r.f, r.g, r.geod)).collect();
        Ok(DualGraph {
            graph: Graph::from_edges(nf, &edges),
            geodesic: Graph::from_edges(nf, &geo),
            centroids,
            areas,
        })
    }
}

/// k-means segmentation of the faces of `mesh` into `params.k` segments (module docs).
///
/// - `mesh`: a cleaned mesh (no degenerate or duplicate faces), #V by 3, #F by 3
/// - `saliency`: per-face global saliency (#F, raw values; normalized inside) for the guided mode
///   with `guidance`; `None` (or [`Guidance::NONE`]) for plain k-means
/// - returns #F labels in 0..K−1 and the K center faces
///
/// Errors: K = 0 or K > #F (usage), a face index out of range, a saliency of the wrong length.
pub fn kmeans_segment(
    mesh: &TriMesh,
    params: &KMeansParams,
    saliency: Option<&[f64]>,
    guidance: Guidance,
    progress: &Progress,
) -> Result<KMeansResult> {
    let nf = mesh.n_faces();
    let k = params.k;
    if k == 0 || k > nf {
        return Err(Error::usage(format!(
            "cannot make {k} segments of a mesh of {nf} faces"
        )));
    }
    if let Some(s) = saliency
        && s.len() != nf
    {
        return Err(Error::invalid(format!(
            "face saliency has {} values for {nf} faces",
            s.len()
        )));
    }
    let shat = saliency.map(normalize_saliency);
    let dual = DualGraph::new(
        mesh,
        params.delta,
        params.eta_convex,
        shat.as_deref(),
        guidance.weight,
    )?;
    let g = &dual.graph;
    let bar = progress.bar("k-means", params.max_iter as u64);

    // --- seeds: iterative farthest face (weighted by saliency in the guided mode)
    let weight_of = |f: usize| -> f64 {
        match &shat {
            Some(s) if guidance.seed_bias.is_finite() => guidance.seed_bias.max(1e-9) + s[f],
            _ => 1.0,
        }
    };
    let total_area: f64 = dual.areas.iter().sum();
    let mut c = [0.0; 3];
    for (ct, a) in dual.centroids.iter().zip(&dual.areas) {
        c = add(c, scale(*ct, *a));
    }
    if total_area > 0.0 {
        c = scale(c, 1.0 / total_area);
    }
    let central = (0..nf)
        .min_by(|&a, &b| {
            norm(sub(dual.centroids[a], c)).total_cmp(&norm(sub(dual.centroids[b], c)))
        })
        .unwrap_or(0);
    let plain_dual = if guidance.plain_seeds && shat.is_some() && !params.seed_geodesic {
        Some(DualGraph::new(
            mesh,
            params.delta,
            params.eta_convex,
            None,
            0.0,
        )?)
    } else {
        None
    };
    let sg = if params.seed_geodesic {
        &dual.geodesic
    } else if let Some(p) = &plain_dual {
        &p.graph
    } else {
        g
    };
    let mut dmin = vec![0.0; nf];
    let mut tmp = vec![0.0; nf];
    sg.dijkstra(&[central], f64::INFINITY, &mut dmin, None);
    let mut is_seed = vec![false; nf];
    let mut seeds = Vec::with_capacity(k);
    let pick = |dmin: &[f64], is_seed: &[bool]| -> usize {
        let mut best = (f64::NEG_INFINITY, usize::MAX);
        for f in 0..nf {
            if is_seed[f] {
                continue;
            }
            let score = if dmin[f].is_infinite() {
                f64::INFINITY
            } else {
                dmin[f] * weight_of(f)
            };
            if score > best.0 {
                best = (score, f);
            }
        }
        best.1
    };
    for _ in 0..k {
        let s = pick(&dmin, &is_seed);
        seeds.push(s);
        is_seed[s] = true;
        if seeds.len() == 1 {
            sg.dijkstra(&[s], f64::INFINITY, &mut dmin, None);
        } else {
            sg.dijkstra(&[s], f64::INFINITY, &mut tmp, None);
            for (d, t) in dmin.iter_mut().zip(&tmp) {
                *d = d.min(*t);
            }
        }
    }

    // --- Lloyd iterations on the dual graph
    let mut owner = vec![0usize; nf];
    let mut dist = vec![0.0; nf];
    let mut labels = vec![0usize; nf];
    let mut centers = seeds;
    let mut iterations = 0;
    let mut repairs = 0;
    let mut converged = false;
    let mut buf = vec![f64::INFINITY; nf];
    let mut touched = Vec::new();
    let mut rng = ChaCha8Rng::seed_from_u64(0x6b6d_6561_6e73);
    loop {
        assign(&dual, &centers, &mut dist, &mut owner, &mut labels);
        if iterations >= params.max_iter {
            break;
        }
        iterations += 1;
        bar.inc(1);
        let mut members: Vec<Vec<usize>> = vec![Vec::new(); k];
        for f in 0..nf {
            members[labels[f]].push(f);
        }
        let mut moved = false;
        for (ci, faces) in members.iter().enumerate() {
            if faces.len() <= 1 {
                continue;
            }
            let within = |v: usize| labels[v] == ci;
            let exact = |cand: usize, buf: &mut [f64], touched: &mut Vec<usize>| -> f64 {
                let mut s = 0.0;
                g.dijkstra_within(cand, within, buf, touched, |_, d| s += d);
                s
            };
            let candidates: Vec<usize> =
                if faces.len() <= params.medoid_samples + params.medoid_candidates {
                    faces.clone()
                } else {
                    // Rank by the summed distance to a sample of the cluster's faces.
                    let mut approx: HashMap<usize, f64> = HashMap::with_capacity(faces.len());
                    for idx in sample(&mut rng, faces.len(), params.medoid_samples) {
                        g.dijkstra_within(faces[idx], within, &mut buf, &mut touched, |v, d| {
                            *approx.entry(v).or_insert(0.0) += d
                        });
                    }
                    let mut ranked: Vec<(f64, usize)> =
                        approx.into_iter().map(|(f, s)| (s, f)).collect();
                    ranked.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                    ranked
                        .into_iter()
                        .take(params.medoid_candidates)
                        .map(|(_, f)| f)
                        .collect()
                };
            let current = centers[ci];
            let mut best = (exact(current, &mut buf, &mut touched), current);
            for cand in candidates {
                if cand == current {
                    continue;
                }
                let s = exact(cand, &mut buf, &mut touched);
                // strictly better (relative margin against round-off), ties to the smaller index
                if s < best.0 * (1.0 - 1e-12) || (s <= best.0 && best.1 != current && cand < best.1)
                {
                    best = (s, cand);
                }
            }
            if best.1 != current {
                centers[ci] = best.1;
                moved = true;
            }
        }
        if !moved && repairs < k && params.min_cluster_share > 0.0 {
            // Re-seed clusters that stayed tiny inside the largest cluster.
            let min_size = (params.min_cluster_share * nf as f64 / k as f64).max(1.0);
            let mut sizes: Vec<usize> = members.iter().map(Vec::len).collect();
            for ci in 0..k {
                if (sizes[ci] as f64) >= min_size || repairs >= k {
                    continue;
                }
                let big = (0..k)
                    .max_by_key(|&c| (sizes[c], usize::MAX - c))
                    .unwrap_or(0);
                if big == ci || sizes[big] < 2 {
                    continue;
                }
                let mut far = (f64::NEG_INFINITY, centers[big]);
                g.dijkstra_within(
                    centers[big],
                    |v| labels[v] == big,
                    &mut buf,
                    &mut touched,
                    |v, d| {
                        if d > far.0 {
                            far = (d, v);
                        }
                    },
                );
                if far.1 == centers[big] {
                    continue;
                }
                centers[ci] = far.1;
                // the split halves the big cluster, roughly
                sizes[ci] = sizes[big] / 2;
                sizes[big] -= sizes[ci];
                repairs += 1;
                moved = true;
            }
        }
        if !moved {
            converged = true;
            break;
        }
    }
    bar.finish_and_clear();
    let cost = dist.iter().filter(|d| d.is_finite()).sum();
    Ok(KMeansResult {
        labels,
        centers,
        iterations,
        converged,
        cost,
    })
}

/// Assigns every face to its nearest center (multi-source Dijkstra); faces no center reaches
/// (components without a center) go to the center with the nearest centroid.
fn assign(
    dual: &DualGraph,
    centers: &[usize],
    dist: &mut [f64],
    owner: &mut [usize],
    labels: &mut [usize],
) {
    dual.graph
        .dijkstra(centers, f64::INFINITY, dist, Some(owner));
    for f in 0..labels.len() {
        labels[f] = if owner[f] != usize::MAX {
            owner[f]
        } else {
            let cf = dual.centroids[f];
            (0..centers.len())
                .min_by(|&a, &b| {
                    norm(sub(dual.centroids[centers[a]], cf))
                        .total_cmp(&norm(sub(dual.centroids[centers[b]], cf)))
                })
                .unwrap_or(0)
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::generate;

    /// A closed surface of revolution about x: rings at the profile's `(x, r)` points (r > 0),
    /// `n_phi` vertices each, closed by a pole vertex at both ends; outward orientation.
    fn revolution(profile: &[(f64, f64)], x0: f64, x1: f64, n_phi: usize) -> TriMesh {
        let mut v = vec![[x0, 0.0, 0.0]];
        for &(x, r) in profile {
            for j in 0..n_phi {
                let phi = 2.0 * std::f64::consts::PI * j as f64 / n_phi as f64;
                v.push([x, r * phi.cos(), r * phi.sin()]);
            }
        }
        v.push([x1, 0.0, 0.0]);
        let ring = |i: usize, j: usize| 1 + i * n_phi + j % n_phi;
        let last = v.len() - 1;
        let mut f = Vec::new();
        for j in 0..n_phi {
            f.push([0, ring(0, j + 1), ring(0, j)]);
            let nr = profile.len() - 1;
            f.push([last, ring(nr, j), ring(nr, j + 1)]);
            for i in 0..nr {
                f.push([ring(i, j), ring(i, j + 1), ring(i + 1, j + 1)]);
                f.push([ring(i, j), ring(i + 1, j + 1), ring(i + 1, j)]);
            }
        }
        let mut m = TriMesh::new(v, f);
        // orient outward: positive signed volume
        let vol: f64 = m
            .faces
            .iter()
            .map(|f| dot(m.vertices[f[0]], cross(m.vertices[f[1]], m.vertices[f[2]])))
            .sum();
        if vol < 0.0 {
            for f in &mut m.faces {
                f.swap(1, 2);
            }
        }
        m
    }

    /// A peanut: the union of two unit spheres centred at x = ±0.8 (a concave crease at x = 0),
    /// sampled evenly in the polar angle of each sphere.
    fn peanut() -> TriMesh {
        let theta_c = (-0.8f64).acos();
        let steps = 24;
        let mut profile = Vec::new();
        for i in 1..=steps {
            let t = theta_c * i as f64 / steps as f64; // from the −x tip towards the crease
            profile.push((-0.8 - t.cos(), t.sin()));
        }
        for i in (1..steps).rev() {
            let t = theta_c * i as f64 / steps as f64;
            profile.push((0.8 + t.cos(), t.sin()));
        }
        revolution(&profile, -1.8, 1.8, 48)
    }

    #[test]
    fn peanut_splits_at_the_waist() {
        let m = peanut();
        let r = kmeans_segment(
            &m,
            &KMeansParams::new(2),
            None,
            Guidance::NONE,
            &Progress::hidden(),
        )
        .unwrap();
        assert!(r.converged, "{} iterations", r.iterations);
        let dual = DualGraph::new(&m, 0.5, 0.1, None, 0.0).unwrap();
        // the label of the +x half, by majority
        let side = |f: usize| usize::from(dual.centroids[f][0] > 0.0);
        let agree = (0..m.n_faces()).filter(|&f| r.labels[f] == side(f)).count();
        let frac = agree.max(m.n_faces() - agree) as f64 / m.n_faces() as f64;
        assert!(
            frac > 0.97,
            "only {frac} of the faces on the side of their half"
        );
        // deterministic
        let again = kmeans_segment(
            &m,
            &KMeansParams::new(2),
            None,
            Guidance::NONE,
            &Progress::hidden(),
        )
        .unwrap();
        assert_eq!(r.labels, again.labels);
    }

    #[test]
    fn clusters_are_connected_and_nonempty() {
        let m = peanut();
        for (k, geo, share) in [
            (1, false, 0.0),
            (3, false, 0.0),
            (7, false, 0.0),
            (7, true, 0.5),
        ] {
            let mut p = KMeansParams::new(k);
            p.seed_geodesic = geo;
            p.min_cluster_share = share;
            let r = kmeans_segment(&m, &p, None, Guidance::NONE, &Progress::hidden()).unwrap();
            let dual = DualGraph::new(&m, 0.5, 0.1, None, 0.0).unwrap();
            for c in 0..k {
                let faces: Vec<usize> = (0..m.n_faces()).filter(|&f| r.labels[f] == c).collect();
                assert!(!faces.is_empty());
                // flood fill inside the cluster from its center reaches all its faces
                let mut buf = vec![f64::INFINITY; m.n_faces()];
                let mut t = Vec::new();
                let mut n = 0;
                dual.graph.dijkstra_within(
                    r.centers[c],
                    |v| r.labels[v] == c,
                    &mut buf,
                    &mut t,
                    |_, _| n += 1,
                );
                assert_eq!(n, faces.len(), "cluster {c} of {k} is not connected");
            }
        }
        assert!(
            kmeans_segment(
                &m,
                &KMeansParams::new(0),
                None,
                Guidance::NONE,
                &Progress::hidden()
            )
            .is_err()
        );
    }

    #[test]
    fn saliency_jump_moves_the_border() {
        // On a plain sphere, k = 2 with a saliency cap on one end: the border follows the cap.
        let m = generate::icosphere(4);
        let dual = DualGraph::new(&m, 0.5, 0.1, None, 0.0).unwrap();
        let cap: Vec<f64> = dual
            .centroids
            .iter()
            .map(|c| if c[2] > 0.5 { 1.0 } else { 0.0 })
            .collect();
        let g = Guidance {
            weight: 1.0,
            seed_bias: 1.0,
            plain_seeds: false,
        };
        let r = kmeans_segment(
            &m,
            &KMeansParams::new(2),
            Some(&cap),
            g,
            &Progress::hidden(),
        )
        .unwrap();
        let in_cap = |f: usize| usize::from(cap[f] > 0.5);
        let agree = (0..m.n_faces())
            .filter(|&f| r.labels[f] == in_cap(f))
            .count();
        let frac = agree.max(m.n_faces() - agree) as f64 / m.n_faces() as f64;
        assert!(
            frac > 0.97,
            "border does not follow the salient cap: {frac}"
        );
        // ... and it is the guidance that does it: plain k-means splits the sphere in halves.
        let plain = kmeans_segment(
            &m,
            &KMeansParams::new(2),
            None,
            Guidance::NONE,
            &Progress::hidden(),
        )
        .unwrap();
        let agree = (0..m.n_faces())
            .filter(|&f| plain.labels[f] == in_cap(f))
            .count();
        let frac = agree.max(m.n_faces() - agree) as f64 / m.n_faces() as f64;
        assert!(frac < 0.9, "plain k-means found the cap too: {frac}");
    }

    #[test]
    fn normalization_is_robust() {
        let s = normalize_saliency(&[0.0, 1.0, 2.0, 100.0]);
        assert!(s.iter().all(|x| (0.0..=1.0).contains(x)));
        assert_eq!(normalize_saliency(&[0.0, 0.0]), vec![0.0, 0.0]);
    }
}
