//! The descriptor stages of the pipeline against the independent scipy/libigl reference
//! (`../shared/reference/`, made by `shared/oracle/meshsal_ref.py`; issue 3, "Exactness"):
//!
//! - Dmax (the exact all-pairs max of Eq. 2) within 1e-6 relative;
//! - D(0,·) (Eq. 2), by direct differences and by the stream's GEMM form, within 1e-8·Dmax;
//! - f^h and f^l (Eq. 3, `[H·R, p_1, pd_1(15), …, p_10, pd_10(15)]`, 161 values each) of the
//!   reference's source vertices within 1e-6 per entry. An entry may differ where the field
//!   or the histogram sits exactly at a discontinuity: a vertex on a level t_j (the inside
//!   test `d < t` flips, the contour's topology changes) or a contour point on a histogram
//!   bin edge (its weight moves to the next bin). Such entries are counted, explained by the
//!   margin that puts them there ([`FLIP_MARGIN`]), printed, and bounded ([`MAX_FLIP_SHARE`]
//!   of all entries); any other difference fails.
//!
//! The pipeline is built piece by piece exactly as `meshsal::saliency::saliency` builds it:
//! cotan L and mixed-Voronoi M, 200 eigenpairs, V^m (Eq. 1), H on V and on V^m (own L, M),
//! `Embedding::new`, `Embedding::dmax`, then `descriptor::features_for` on the sources.
//! Cases: max-planck (5,272 vertices) and fertility (4,494), every vertex a source; dinosaur
//! (14,000), the reference's 300 sampled vertices.
//!
//! The max-planck case also measures the discontinuities directly: the features of a randomly
//! rotated copy (positions rotated; everything is invariant up to rounding) against those of
//! the mesh, counting the entries that differ by more than 1e-6 and explaining each.
//!
//! It also forces level crossings: with Dmax chosen so that t_j = D(s,v)·(1 ∓ 1e-13), vertex
//! v is outside level j in one run and inside in the other (every other level moves by
//! 1e-13 relative). Through a regular vertex the marching-triangles contour moves
//! continuously (measured ≤ 1e-11), so most level flips are no discontinuity at all. The
//! descriptor does jump in two cases: a contour point on a histogram bin edge (its weight
//! moves to the next bin), and a local extremum of D(s,·) on a level — a loop of vanishing
//! length appears around it, and its points still count in the histogram's normalising max
//! radius (measured: histogram entries jump by up to 0.16, the perimeter stays continuous).
//!
//! Measured (this machine): Dmax relative error ≤ 3e-14, D(0,·) ≤ 4e-14·Dmax; contour
//! entries (perimeters, histograms) ≤ 7e-12; H·R ≤ 1e-11 on V, ≤ 4e-7 on V^m (max-planck:
//! the cotan curvature of a decimated mesh's V^m is ill-conditioned, see
//! `spectrum_reference.rs`; |H·R| reaches 80 there); no entry beyond 1e-6, so 0 flips on all
//! three cases. The rotated copy: the same bounds (H·R on V^m 6e-7), 0 flips.
//!
//! The reference meshes have no duplicate vertices: compared in file order.

use meshsal::biharmonic::Embedding;
use meshsal::descriptor::{Features, StreamOptions, TwoLevel, features_for};
use meshsal::io::npy::read_npy;
use meshsal::io::read_mesh;
use meshsal::linalg::Par;
use meshsal::operators::{cotan_laplacian, mass_voronoi, mean_curvature};
use meshsal::shape_context::ShapeContextParams;
use meshsal::spectrum::{EigenSolver, lowfreq};
use meshsal::testdata::{reference_dir, shared_mesh, shared_or_skip};
use meshsal::{Progress, TriMesh};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;

/// Per-entry bound on f^h and f^l (issue 3).
const FEATURE_TOL: f64 = 1e-6;
/// A differing contour block is a level / bin flip only when a vertex lies within this much
/// (·Dmax) of the level, or a contour point's normalised distance within this much of a bin
/// edge. The fields and positions of the two sides agree to ~1e-13 (measured), so a genuine
/// flip sits far inside this margin, and a bug would not.
const FLIP_MARGIN: f64 = 1e-8;
/// The flips allowed, as a share of all entries compared.
const MAX_FLIP_SHARE: f64 = 1e-3;

/// The pieces of `saliency()` up to the descriptor, for one connected mesh.
struct Pipeline {
    mesh: TriMesh,
    /// V^m (Eq. 1, all modes), #V by 3
    low: Vec<[f64; 3]>,
    /// H on V and on V^m, #V
    hh: Vec<f64>,
    hl: Vec<f64>,
    emb: Embedding,
    dmax: f64,
    params: ShapeContextParams,
}

/// Operators → spectrum → V^m → curvature on both levels → embedding → Dmax, as
/// `meshsal::saliency::saliency` does it.
fn pipeline(mesh: TriMesh) -> Pipeline {
    let par = Par::Seq;
    let n = mesh.n_vertices();
    let l = cotan_laplacian(&mesh);
    let mass = mass_voronoi(&mesh);
    let spec = EigenSolver::new(par)
        .eigs(&l, &mass, 200.min(n - 1), &Progress::hidden())
        .unwrap();
    let low = lowfreq(&spec, &mass, &mesh.vertices);
    let hh = mean_curvature(&mesh, &l, &mass);
    let low_mesh = TriMesh::new(low, mesh.faces.clone());
    let (ll, ml) = (cotan_laplacian(&low_mesh), mass_voronoi(&low_mesh));
    let hl = mean_curvature(&low_mesh, &ll, &ml);
    let emb = Embedding::new(&spec.values, spec.vectors.as_ref()).unwrap();
    let dmax = emb.dmax(par);
    Pipeline {
        mesh,
        low: low_mesh.vertices,
        hh,
        hl,
        emb,
        dmax,
        params: ShapeContextParams::default(),
    }
}

impl Pipeline {
    /// f^h, f^l of `sources` by the pruned stream (default options, one thread).
    fn features(&self, sources: &[usize]) -> Features {
        self.features_with_dmax(sources, self.dmax)
    }
    /// The same with the levels taken from another `dmax`.
    fn features_with_dmax(&self, sources: &[usize], dmax: f64) -> Features {
        let lv = TwoLevel {
            mesh: &self.mesh,
            low: &self.low,
            curvature_high: &self.hh,
            curvature_low: &self.hl,
        };
        features_for(
            &lv,
            &self.emb,
            dmax,
            sources,
            &self.params,
            &StreamOptions::default(),
            &Progress::hidden(),
        )
        .unwrap()
    }
}

/// How close the contour of level `t` on model `x` is to a discontinuity, for the field `d`:
/// (min over vertices |d − t| / Dmax, min over contour points with weight of the distance of
/// their normalised radius to an interior bin edge). The contour is made the oracle's way
/// (marching triangles, inside iff d < t, length-weighted barycentre, radii over their max).
fn flip_margins(
    faces: &[[usize; 3]],
    d: &[f64],
    x: &[[f64; 3]],
    t: f64,
    dmax: f64,
    bins: usize,
) -> (f64, f64) {
    let level = d
        .iter()
        .map(|&v| (v - t).abs())
        .fold(f64::INFINITY, f64::min)
        / dmax;
    let mut segs: Vec<([f64; 3], [f64; 3], f64)> = Vec::new();
    for f in faces {
        let ins = f.map(|v| d[v] < t);
        if ins[0] == ins[1] && ins[1] == ins[2] {
            continue;
        }
        let mut p = Vec::with_capacity(2);
        for k in 0..3 {
            let (a, b) = (f[k], f[(k + 1) % 3]);
            if ins[k] != ins[(k + 1) % 3] {
                let s = (t - d[a]) / (d[b] - d[a]);
                p.push([0, 1, 2].map(|c| x[a][c] + s * (x[b][c] - x[a][c])));
            }
        }
        let l = (0..3)
            .map(|c| (p[1][c] - p[0][c]).powi(2))
            .sum::<f64>()
            .sqrt();
        segs.push((p[0], p[1], l));
    }
    let tot: f64 = segs.iter().map(|s| s.2).sum();
    let w = |l: f64| if tot > 0.0 { l } else { 1.0 };
    let wsum: f64 = segs.iter().map(|s| w(s.2)).sum();
    let cen = [0, 1, 2].map(|c| {
        segs.iter()
            .map(|s| w(s.2) * 0.5 * (s.0[c] + s.1[c]))
            .sum::<f64>()
            / wsum
    });
    let rad = |p: [f64; 3]| (0..3).map(|c| (p[c] - cen[c]).powi(2)).sum::<f64>().sqrt();
    let rmax = segs
        .iter()
        .flat_map(|s| [rad(s.0), rad(s.1)])
        .fold(0.0, f64::max);
    let mut bin = f64::INFINITY;
    for s in segs.iter().filter(|s| w(s.2) > 0.0) {
        for p in [s.0, s.1] {
            let r = if rmax > 0.0 { rad(p) / rmax } else { rad(p) };
            for k in 1..bins {
                bin = bin.min((r - k as f64 / bins as f64).abs());
            }
        }
    }
    (level, bin)
}

/// The outcome of comparing two feature sets of the same sources.
#[derive(Debug, Default)]
struct Comparison {
    entries: usize,
    /// max |difference| of the H·R entry and of the contour entries, per level (h, l), over
    /// the entries within the tolerance
    max_hr: [f64; 2],
    max_contour: [f64; 2],
    /// entries beyond the tolerance explained by a vertex on a level / a point on a bin edge
    level_flips: usize,
    bin_flips: usize,
    /// the largest of those differences
    max_flip: f64,
    /// (row, level model, column, difference, level margin, bin margin) of the rest
    unexplained: Vec<(usize, usize, usize, f64, f64, f64)>,
    /// descriptions of the flipped blocks, for the report
    flips: Vec<String>,
}

impl Comparison {
    fn flips(&self) -> usize {
        self.level_flips + self.bin_flips
    }
    fn report(&self, what: &str) {
        eprintln!(
            "{what}: {} entries; within {FEATURE_TOL:e}: max |Δ| H·R {:.2e} (h) {:.2e} (l), \
             contours {:.2e} (h) {:.2e} (l); beyond: {} level flips, {} bin flips \
             (largest {:.2e}), {} unexplained",
            self.entries,
            self.max_hr[0],
            self.max_hr[1],
            self.max_contour[0],
            self.max_contour[1],
            self.level_flips,
            self.bin_flips,
            self.max_flip,
            self.unexplained.len()
        );
        for f in &self.flips {
            eprintln!("  {f}");
        }
        for u in self.unexplained.iter().take(20) {
            eprintln!(
                "  UNEXPLAINED row {} model {} column {}: Δ {:.3e} (level margin {:.1e}, bin margin {:.1e})",
                u.0, u.1, u.2, u.3, u.4, u.5
            );
        }
    }
    fn assert_ok(&self, what: &str) {
        assert!(
            self.unexplained.is_empty(),
            "{what}: {} entries differ by more than {FEATURE_TOL:e} without a level or bin flip",
            self.unexplained.len()
        );
        assert!(
            self.flips() as f64 <= MAX_FLIP_SHARE * self.entries as f64,
            "{what}: {} flipped entries of {}",
            self.flips(),
            self.entries
        );
    }
}

/// Compares `ours` (rows = `sources`) with `other` (row-major, #sources by 161 per model),
/// classifying every entry beyond [`FEATURE_TOL`]; margins from the pipeline's own fields.
fn compare(p: &Pipeline, sources: &[usize], ours: &Features, other: [&[f64]; 2]) -> Comparison {
    let dim = p.params.dim();
    let per = p.params.per_level();
    let levels = p.params.level_values(p.dmax);
    let mut c = Comparison {
        entries: 2 * sources.len() * dim,
        ..Default::default()
    };
    for (row, &s) in sources.iter().enumerate() {
        let mut field: Option<Vec<f64>> = None;
        for (m, (mine, x)) in [(&ours.high, &p.mesh.vertices), (&ours.low, &p.low)]
            .into_iter()
            .enumerate()
        {
            let theirs = &other[m][row * dim..(row + 1) * dim];
            let e = (mine[(row, 0)] - theirs[0]).abs();
            if e <= FEATURE_TOL {
                c.max_hr[m] = c.max_hr[m].max(e);
            } else {
                c.unexplained.push((row, m, 0, e, f64::NAN, f64::NAN));
            }
            for (j, &t) in levels.iter().enumerate() {
                let cols = 1 + j * per..1 + (j + 1) * per;
                let diffs: Vec<(usize, f64)> = cols
                    .clone()
                    .map(|q| (q, mine[(row, q)] - theirs[q]))
                    .collect();
                let over: Vec<(usize, f64)> = diffs
                    .iter()
                    .copied()
                    .filter(|d| d.1.abs() > FEATURE_TOL)
                    .collect();
                if over.is_empty() {
                    let e = diffs.iter().map(|d| d.1.abs()).fold(0.0, f64::max);
                    c.max_contour[m] = c.max_contour[m].max(e);
                    continue;
                }
                let d = field.get_or_insert_with(|| p.emb.distance_from(s));
                let (lm, bm) = flip_margins(&p.mesh.faces, d, x, t, p.dmax, p.params.bins);
                let big = over.iter().map(|d| d.1.abs()).fold(0.0, f64::max);
                if lm < FLIP_MARGIN || bm < FLIP_MARGIN {
                    if lm < FLIP_MARGIN {
                        c.level_flips += over.len();
                    } else {
                        c.bin_flips += over.len();
                    }
                    c.max_flip = c.max_flip.max(big);
                    c.flips.push(format!(
                        "vertex {s} {} contour {}: {} entries, largest {big:.3e} (level margin \
                         {lm:.1e}·Dmax, bin margin {bm:.1e})",
                        ["f^h", "f^l"][m],
                        j + 1,
                        over.len()
                    ));
                } else {
                    for (q, e) in over {
                        c.unexplained.push((row, m, q, e, lm, bm));
                    }
                }
            }
        }
    }
    c
}

fn npy(dir: &Path, name: &str) -> (Vec<usize>, Vec<f64>) {
    read_npy(&dir.join(name)).unwrap_or_else(|e| panic!("{}: {e}", dir.join(name).display()))
}

/// Dmax, D(0,·) and the features of `case` against the reference; returns the pipeline and
/// the features of all sources for further checks.
fn check_case(case: &str, file: &str) -> (Pipeline, Vec<usize>, Features) {
    let dir = reference_dir(case).unwrap();
    let t = std::time::Instant::now();
    let p = pipeline(read_mesh(&shared_mesh(file).unwrap()).unwrap());
    let n = p.mesh.n_vertices();
    let t_pipe = t.elapsed().as_secs_f64();

    let (_, dref) = npy(&dir, "dmax.npy");
    let dmax_rel = (p.dmax - dref[0]).abs() / dref[0];
    let (shape, d0) = npy(&dir, "biharmonic_from_0.npy");
    assert_eq!(shape, vec![n]);
    let direct = p.emb.distance_from(0);
    let gemm = p.emb.block_distances(&[0], Par::Seq);
    let e_direct = (0..n)
        .map(|j| (direct[j] - d0[j]).abs())
        .fold(0.0, f64::max)
        / p.dmax;
    let e_gemm = (0..n)
        .map(|j| (gemm[(0, j)] - d0[j]).abs())
        .fold(0.0, f64::max)
        / p.dmax;
    eprintln!(
        "{case}: n {n}, pipeline {t_pipe:.2} s; Dmax {} (reference {}, relative error \
         {dmax_rel:.2e}); D(0,·) max error {e_direct:.2e}·Dmax direct, {e_gemm:.2e}·Dmax GEMM",
        p.dmax, dref[0]
    );
    assert!(
        dmax_rel <= 1e-6,
        "{case}: Dmax relative error {dmax_rel:.2e}"
    );
    assert!(e_direct <= 1e-8, "{case}: D(0,·) error {e_direct:.2e}·Dmax");
    assert!(
        e_gemm <= 1e-8,
        "{case}: D(0,·) (GEMM) error {e_gemm:.2e}·Dmax"
    );

    let (_, sc) = npy(&dir, "sc_vertices.npy");
    let sources: Vec<usize> = sc.iter().map(|&x| x as usize).collect();
    assert!(sources.iter().all(|&s| s < n));
    let t = std::time::Instant::now();
    let f = p.features(&sources);
    let t_feat = t.elapsed().as_secs_f64();
    let (sh, fh) = npy(&dir, "features_h.npy");
    let (sl, fl) = npy(&dir, "features_l.npy");
    assert_eq!(sh, vec![sources.len(), p.params.dim()]);
    assert_eq!(sl, sh);
    // the stream's own radii are the oracle's R (perimeters and H·R use them)
    assert_eq!(f.radius_high, p.mesh.extent_radius());
    let cmp = compare(&p, &sources, &f, [&fh, &fl]);
    cmp.report(&format!(
        "{case}: features of {} sources ({t_feat:.2} s) vs reference",
        sources.len()
    ));
    cmp.assert_ok(case);
    (p, sources, f)
}

/// A uniformly random rotation (unit quaternion from 4 Gaussians).
fn random_rotation(seed: u64) -> [[f64; 3]; 3] {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut q = [0.0f64; 4];
    loop {
        for x in q.iter_mut() {
            *x = rng.random_range(-1.0..1.0);
        }
        let n2: f64 = q.iter().map(|x| x * x).sum();
        if n2 > 1e-3 && n2 <= 1.0 {
            let s = n2.sqrt();
            q.iter_mut().for_each(|x| *x /= s);
            break;
        }
    }
    let [w, x, y, z] = q;
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

#[test]
fn max_planck_descriptor_matches_the_reference_and_a_rotated_copy() {
    if shared_or_skip("max_planck_descriptor_matches_the_reference_and_a_rotated_copy").is_none() {
        return;
    }
    let (p, sources, f) = check_case("max-planck", "max-planck-decimated.obj");
    assert_eq!(sources.len(), p.mesh.n_vertices());

    // The same pipeline on a rotated copy: everything is invariant up to rounding, so every
    // entry beyond 1e-6 is a discontinuity of the descriptor met by a rounding-size change.
    let rot = random_rotation(7);
    let verts: Vec<[f64; 3]> = p
        .mesh
        .vertices
        .iter()
        .map(|v| rot.map(|r| r[0] * v[0] + r[1] * v[1] + r[2] * v[2]))
        .collect();
    let q = pipeline(TriMesh::new(verts, p.mesh.faces.clone()));
    let g = q.features(&sources);
    eprintln!(
        "max-planck rotated: Dmax relative change {:.2e}, R change {:.2e}",
        (q.dmax - p.dmax).abs() / p.dmax,
        (g.radius_high - f.radius_high).abs() / f.radius_high
    );
    let row_major = |m: &meshsal::linalg::Mat<f64>| {
        (0..m.nrows())
            .flat_map(|i| (0..m.ncols()).map(move |j| (i, j)))
            .map(|(i, j)| m[(i, j)])
            .collect::<Vec<f64>>()
    };
    let (gh, gl) = (row_major(&g.high), row_major(&g.low));
    let cmp = compare(&p, &sources, &f, [&gh, &gl]);
    cmp.report("max-planck: features vs a rotated copy");
    cmp.assert_ok("max-planck rotated");

    level_crossings(&p);
}

/// Forces vertex v across level j for source s (t_j = D(s,v)·(1 ∓ 1e-13)) and returns j and
/// the largest change of the features of s in contour j, over both models: (perimeter,
/// histogram).
fn crossing_jump(p: &Pipeline, s: usize, v: usize, d: &[f64]) -> (usize, f64, f64) {
    let j = ((d[v] / p.dmax * p.params.level_divisor).round() as usize).clamp(1, p.params.levels);
    let dm = d[v] * p.params.level_divisor / j as f64;
    let a = p.features_with_dmax(&[s], dm * (1.0 - 1e-13));
    let b = p.features_with_dmax(&[s], dm * (1.0 + 1e-13));
    let c0 = 1 + (j - 1) * p.params.per_level();
    let (mut per, mut hist) = (0.0f64, 0.0f64);
    for (x, y) in [(&a.high, &b.high), (&a.low, &b.low)] {
        per = per.max((x[(0, c0)] - y[(0, c0)]).abs());
        for c in c0 + 1..c0 + p.params.per_level() {
            hist = hist.max((x[(0, c)] - y[(0, c)]).abs());
        }
    }
    (j, per, hist)
}

/// Level crossings forced at random (source, vertex near a level) pairs and at local extrema
/// of D(s,·) other than s below the last level (where a loop of vanishing length appears
/// around the vertex: its length tends to 0, but its points count in the histogram's
/// normalising max radius, DESIGN.md §1).
fn level_crossings(p: &Pipeline) {
    let n = p.mesh.n_vertices();
    let tk = *p.params.level_values(p.dmax).last().unwrap();
    let mut nb = vec![Vec::new(); n];
    for f in &p.mesh.faces {
        for a in 0..3 {
            nb[f[a]].extend([f[(a + 1) % 3], f[(a + 2) % 3]]);
        }
    }
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let (mut regular, mut extrema) = (Vec::new(), Vec::new());
    let mut sources = 0;
    while regular.len() < 24 || (extrema.len() < 6 && sources < 400) {
        sources += 1;
        let s = rng.random_range(0..n);
        let d = p.emb.distance_from(s);
        if regular.len() < 24 {
            let v = loop {
                let v = rng.random_range(0..n);
                if d[v] > 0.0 && d[v] < tk * 1.05 {
                    break v;
                }
            };
            regular.push(crossing_jump(p, s, v, &d));
        }
        let ext = (0..n).find(|&v| {
            v != s
                && d[v] < tk
                && (nb[v].iter().all(|&u| d[u] < d[v]) || nb[v].iter().all(|&u| d[u] > d[v]))
        });
        if let (Some(v), true) = (ext, extrema.len() < 6) {
            extrema.push(crossing_jump(p, s, v, &d));
        }
    }
    let worst = |x: &[(usize, f64, f64)], k: usize| {
        x.iter()
            .map(|x| if k == 0 { x.1 } else { x.2 })
            .fold(0.0, f64::max)
    };
    let jumps = extrema.iter().filter(|x| x.2 > 1e-6).count();
    eprintln!(
        "max-planck: forced level crossings: {} at random vertices, largest change {:.2e} \
         (perimeter) {:.2e} (histogram); {} at local extrema of D(s,·) ({} sources searched), \
         largest change {:.2e} (perimeter) {:.2e} (histogram), {} with a histogram jump > 1e-6",
        regular.len(),
        worst(&regular, 0),
        worst(&regular, 1),
        extrema.len(),
        sources,
        worst(&extrema, 0),
        worst(&extrema, 1),
        jumps
    );
    // through a regular vertex the contour moves continuously; the perimeter is continuous
    // at extrema too (the new loop has length → 0); only the histogram may jump there
    assert!(worst(&regular, 0) <= 1e-9 && worst(&regular, 1) <= 1e-9);
    assert!(worst(&extrema, 0) <= 1e-9);
    assert!(extrema.len() >= 3, "only {} extrema found", extrema.len());
}

#[test]
fn fertility_descriptor_matches_the_reference() {
    if shared_or_skip("fertility_descriptor_matches_the_reference").is_some() {
        check_case("fertility", "fertility.off");
    }
}

#[test]
fn dinosaur_descriptor_matches_the_reference() {
    if shared_or_skip("dinosaur_descriptor_matches_the_reference").is_some() {
        let (_, sources, _) = check_case("dinosaur", "dinosaur.obj");
        assert_eq!(sources.len(), 300);
    }
}
