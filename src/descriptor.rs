//! The two-level, multi-scale shape descriptor (§3.3) and the feature matrix.
//!
//! For every vertex i: `f_i = [H_i·R, p_1, pd_1(15), …, p_10, pd_10(15)]` (161 values, Eq. 3)
//! on the original model V (f^h, R = R_h) and on the low-frequency model V^m of Eq. 1 (f^l,
//! R = R_l, H recomputed on V^m), both from the same biharmonic distance field D(i,·) of Eq. 2.
//! The feature matrix X (161 by 2n) has column 2i = f^h_i and 2i+1 = f^l_i; its local subspace
//! is H + contours 1..5 (81 rows), its global subspace contours 6..10 (80 rows).
//!
//! # The stream (DESIGN.md §3)
//!
//! [`features`] never holds an n×n matrix. The vertices are reordered into tiles of ~256 that
//! are compact in the embedding, and inside every tile into groups of 32 that are compact too
//! ([`Tiling::nested`]: the same k-d splits continued inside the tiles); every tile is one
//! block of sources. Per block:
//!
//! 1. for each target tile, a lower bound of D² over (source tile × target tile) from boxes on
//!    the first K embedding coordinates and balls on the rest; a tile beyond the largest level
//!    `t_10 = Dmax/4` is skipped — its vertices are outside every contour. Inside a tile that
//!    passes, the same bound per (source tile × target group of 32 vertices) skips groups.
//!    The target box of a tile or group covers its vertices AND their mesh neighbours, so
//!    every face that touches a vertex inside t_10 has all three vertices in computed groups
//!    (the border bookkeeping);
//! 2. −2 w_s·w_j of the block against each run of consecutive surviving groups of a tile by
//!    one GEMM, into compact columns (a tile whose runs are too small for faer's blocked
//!    kernel — one column, or a tiny block — is computed whole: only that kernel's entries
//!    do not depend on the columns computed:
//!    [`crate::linalg::matmul_entries_shape_independent`]);
//! 3. per source: the epilogue on its row while the row is in cache — D² =
//!    `‖w_s‖² + ‖w_j‖² − 2 w_s·w_j` clamped at 0, and each vertex's level index
//!    ℓ = #{j : t_j ≤ d} — then the faces owned by the computed groups, each visited once for
//!    all levels, skipping faces whose three vertices share a level (and whole tiles or
//!    groups whose neighbourhood does); contours of both models at once ([`Contours`]).
//!
//! The prune is exact: a skipped face cannot cross any level, and every computed distance is
//! the same entry of the same faer kernel with or without the prune
//! (`tests/linalg_gemm_bits.rs`), so the output is bit-identical with [`StreamOptions::prune`]
//! off. Each block is computed by one thread, so the output is also bit-identical for any
//! thread count.

use crate::biharmonic::{
    DEFAULT_PREFIX, DEFAULT_SPLIT_COORDS, DEFAULT_TILE, Embedding, TileBounds, Tiling, with_pool,
};
use crate::linalg::{Mat, MatMut, MatRef, Par, col_slice, col_slice_mut};
use crate::mesh::TriMesh;
use crate::progress::Progress;
use crate::shape_context::{Contours, ShapeContextParams, edge_ids, level_indices};
use crate::{Error, Result};
use std::ops::Range;
use std::str::FromStr;

/// The inputs of the descriptor besides the embedding: the two level models.
///
/// - `mesh`            the original model: V #V by 3, F #F by 3
/// - `low`             the low-frequency positions V^m of Eq. 1, #V by 3 (same F)
/// - `curvature_high`  signed mean curvature H on V, #V
/// - `curvature_low`   signed mean curvature H on V^m, #V
#[derive(Clone, Copy, Debug)]
pub struct TwoLevel<'a> {
    pub mesh: &'a TriMesh,
    pub low: &'a [[f64; 3]],
    pub curvature_high: &'a [f64],
    pub curvature_low: &'a [f64],
}

/// How the O(n²) stream runs. The defaults are the measured ones (DESIGN.md §3).
#[derive(Clone, Debug, PartialEq)]
pub struct StreamOptions {
    /// Vertices per tile = sources per block (256; rounded up to a power of two).
    pub tile: usize,
    /// Leading embedding coordinates in the prune's boxes, K (8).
    pub prefix: usize,
    /// Leading embedding coordinates the tiles are split on (8).
    pub split_coords: usize,
    /// Skip tiles and target groups beyond the largest level (exact; `false` computes all
    /// pairs).
    pub prune: bool,
    /// Worker threads; each owns whole source blocks (1 = the calling thread).
    pub threads: usize,
}

impl Default for StreamOptions {
    fn default() -> Self {
        StreamOptions {
            tile: DEFAULT_TILE,
            prefix: DEFAULT_PREFIX,
            split_coords: DEFAULT_SPLIT_COORDS,
            prune: true,
            threads: 1,
        }
    }
}

/// Counters of one stream.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StreamStats {
    /// Number of tiles.
    pub tiles: usize,
    /// (source block × target tile) pairs in all.
    pub tile_pairs: u64,
    /// Pairs that passed the tile bound (the rest were pruned whole).
    pub tile_pairs_computed: u64,
    /// (source × target vertex) distances in all: Σ over source blocks of block size · #V.
    pub target_pairs: u64,
    /// Distances computed: inside tiles that passed, only the target groups of 32 vertices
    /// whose own bound passed too.
    pub target_pairs_computed: u64,
    /// Floating-point operations of the distance GEMMs done.
    pub gemm_flop: f64,
    /// Faces visited by the contour kernel (over all sources).
    pub faces_visited: u64,
    /// Contour segments produced (over all sources and levels).
    pub segments: u64,
    /// Thread-seconds spent on distances (prune test, GEMMs, epilogue) — Table 1's Dist.
    pub dist_seconds: f64,
    /// Thread-seconds spent on the contour kernel — Table 1's Cont.
    pub contour_seconds: f64,
    /// Wall seconds of the preparation before the first block (tiles, bounds, faces by group;
    /// with the exact Dmax beside them for [`features_exact_dmax`]).
    pub prepare_seconds: f64,
}

impl StreamStats {
    /// Share of the (source × target) distances the prune skipped, in [0, 1]: the work
    /// (GEMM flops, epilogue, memory) not done, relative to all pairs.
    pub fn fraction_skipped(&self) -> f64 {
        if self.target_pairs == 0 {
            0.0
        } else {
            1.0 - self.target_pairs_computed as f64 / self.target_pairs as f64
        }
    }
    /// Share of (source block × target tile) pairs skipped whole by the tile bound, in [0, 1]
    /// (the coarse first stage of the prune).
    pub fn fraction_tiles_skipped(&self) -> f64 {
        if self.tile_pairs == 0 {
            0.0
        } else {
            1.0 - self.tile_pairs_computed as f64 / self.tile_pairs as f64
        }
    }
    /// The shares (Dist, Cont) of the stream's time, from the thread-seconds of each part
    /// (both 0.5 when nothing was timed).
    pub fn stage_shares(&self) -> (f64, f64) {
        let t = self.dist_seconds + self.contour_seconds;
        if t > 0.0 {
            (self.dist_seconds / t, self.contour_seconds / t)
        } else {
            (0.5, 0.5)
        }
    }
    fn add(&mut self, o: &StreamStats) {
        self.dist_seconds += o.dist_seconds;
        self.contour_seconds += o.contour_seconds;
        self.prepare_seconds += o.prepare_seconds;
        self.tile_pairs += o.tile_pairs;
        self.tile_pairs_computed += o.tile_pairs_computed;
        self.target_pairs += o.target_pairs;
        self.target_pairs_computed += o.target_pairs_computed;
        self.gemm_flop += o.gemm_flop;
        self.faces_visited += o.faces_visited;
        self.segments += o.segments;
    }
}

/// The per-vertex descriptors of both levels.
#[derive(Clone, Debug)]
pub struct Features {
    /// The source vertices, one per row (all vertices 0..n for [`features`]).
    pub vertices: Vec<usize>,
    /// f^h: #vertices by 161, `[H·R_h, p_1, pd_1(15), …, p_10, pd_10(15)]` on V.
    pub high: Mat<f64>,
    /// f^l: #vertices by 161, the same on V^m.
    pub low: Mat<f64>,
    /// R of V and of V^m ([`TriMesh::extent_radius`]).
    pub radius_high: f64,
    pub radius_low: f64,
    /// The Dmax the levels were taken from.
    pub dmax: f64,
    pub stats: StreamStats,
}

/// f^h and f^l of every vertex (rows in vertex order), by the pruned stream.
///
/// - `levels`  the two models and their curvatures ([`TwoLevel`])
/// - `emb`     the biharmonic embedding W of the ORIGINAL mesh (Eq. 2), #V rows
/// - `dmax`    the exact Dmax ([`Embedding::dmax`])
/// - returns   [`Features`] with `high`, `low` #V by 161
pub fn features(
    levels: &TwoLevel<'_>,
    emb: &Embedding,
    dmax: f64,
    params: &ShapeContextParams,
    opts: &StreamOptions,
    progress: &Progress,
) -> Result<Features> {
    let all: Vec<usize> = (0..emb.n()).collect();
    stream(levels, emb, Some(dmax), &all, params, opts, progress)
}

/// [`features`] with the exact Dmax ([`Embedding::dmax`]) computed by the stream itself,
/// beside the part of its preparation that does not depend on Dmax (tiles, bounds, faces by
/// group — a tenth of a second at 14k vertices, half a second at 43k, otherwise spent after
/// Dmax). The result is bit for bit that of `features(levels, emb, emb.dmax(par), …)`, with
/// `Features::dmax` holding the Dmax; `opts.threads` also runs Dmax.
pub fn features_exact_dmax(
    levels: &TwoLevel<'_>,
    emb: &Embedding,
    params: &ShapeContextParams,
    opts: &StreamOptions,
    progress: &Progress,
) -> Result<Features> {
    let all: Vec<usize> = (0..emb.n()).collect();
    stream(levels, emb, None, &all, params, opts, progress)
}

/// f^h and f^l of the given source vertices only (rows in the order given), by the same
/// stream as [`features`] (the numbers are identical to those rows of [`features`]).
pub fn features_for(
    levels: &TwoLevel<'_>,
    emb: &Embedding,
    dmax: f64,
    sources: &[usize],
    params: &ShapeContextParams,
    opts: &StreamOptions,
    progress: &Progress,
) -> Result<Features> {
    if let Some(&s) = sources.iter().find(|&&s| s >= emb.n()) {
        return Err(Error::invalid(format!(
            "source vertex {s} out of range (#V = {})",
            emb.n()
        )));
    }
    stream(levels, emb, Some(dmax), sources, params, opts, progress)
}

/// The static, per-mesh part of the stream (reordered data, tiles, faces by tile, bounds).
struct Prepared {
    n: usize,
    dim: usize,
    nt: usize,
    tiling: Tiling,
    wn: Vec<f64>,
    sqn: Vec<f64>,
    xh: Vec<[f64; 3]>,
    xl: Vec<[f64; 3]>,
    /// faces (new indices, corner order kept) sorted by owner group (that of the smallest
    /// vertex), with their edge ids
    faces: Vec<FaceRec>,
    n_edges: usize,
    /// groups: runs of `1 << gshift` consecutive new indices (a tile holds a whole number)
    gshift: u32,
    ng: usize,
    /// faces owned by group g: `group_off[g]..group_off[g+1]`
    group_off: Vec<usize>,
    /// other groups touched by the faces of group g (CSR)
    group_nb_off: Vec<usize>,
    group_nb: Vec<u32>,
    /// other tiles touched by the faces of tile t
    tile_nb: Vec<Vec<u32>>,
    bounds: TileBounds,
    /// the same bounds per group of vertices (the targets of the fine prune)
    gbounds: TileBounds,
    levels: Vec<f64>,
    cut: f64,
}

fn check_dmax(dmax: f64) -> Result<()> {
    if !(dmax.is_finite() && dmax >= 0.0) {
        return Err(Error::numerical(format!("descriptor: Dmax = {dmax}")));
    }
    Ok(())
}

fn check_inputs(lv: &TwoLevel<'_>, emb: &Embedding) -> Result<()> {
    let n = emb.n();
    let m = lv.mesh;
    if m.n_vertices() != n
        || lv.low.len() != n
        || lv.curvature_high.len() != n
        || lv.curvature_low.len() != n
    {
        return Err(Error::invalid(format!(
            "descriptor: sizes disagree: embedding {n} rows, mesh {} vertices, low model {}, \
             curvature {} / {}",
            m.n_vertices(),
            lv.low.len(),
            lv.curvature_high.len(),
            lv.curvature_low.len()
        )));
    }
    if n > u32::MAX as usize {
        return Err(Error::resource(format!(
            "descriptor: {n} vertices is too many"
        )));
    }
    if let Some(f) = m.faces.iter().find(|f| f.iter().any(|&v| v >= n)) {
        return Err(Error::invalid(format!(
            "descriptor: face {f:?} has a vertex index ≥ {n}"
        )));
    }
    let finite3 = |x: &[[f64; 3]]| x.iter().flatten().all(|v| v.is_finite());
    if !finite3(&m.vertices) || !finite3(lv.low) {
        return Err(Error::invalid(
            "descriptor: a vertex position is not finite",
        ));
    }
    if !lv
        .curvature_high
        .iter()
        .chain(lv.curvature_low)
        .all(|v| v.is_finite())
    {
        return Err(Error::numerical(
            "descriptor: a mean curvature value is not finite",
        ));
    }
    Ok(())
}

/// The part of [`Prepared`] that does not depend on Dmax: everything but `levels` and `cut`
/// (left empty and 0 for [`Prepared::set_levels`]).
fn prepare(lv: &TwoLevel<'_>, emb: &Embedding, opts: &StreamOptions, par: Par) -> Prepared {
    let n = emb.n();
    let dim = emb.dim();
    // tiles compact in the embedding, and the target groups compact inside them
    let tiling = Tiling::nested(emb, opts.tile, GROUP, opts.split_coords);
    let nt = tiling.n_tiles();
    let (perm, inv) = (tiling.perm(), tiling.inv());
    let wn = tiling.reordered_rows(emb);
    let sqn: Vec<f64> = perm.iter().map(|&o| emb.sq_norms()[o]).collect();
    let xh: Vec<[f64; 3]> = perm.iter().map(|&o| lv.mesh.vertices[o]).collect();
    let xl: Vec<[f64; 3]> = perm.iter().map(|&o| lv.low[o]).collect();

    // groups of vertices inside the tiles, for the per-source skip of level-constant patches
    let ts = tiling.tile_size();
    let gshift = GROUP.min(ts).trailing_zeros();
    let ng = n.div_ceil(1 << gshift);
    // faces in new indices, corner order kept, owned by the group of their smallest vertex
    let mut fnew: Vec<(u32, [u32; 3])> = lv
        .mesh
        .faces
        .iter()
        .map(|f| {
            let g = f.map(|v| inv[v] as u32);
            (g.iter().min().unwrap() >> gshift, g)
        })
        .collect();
    fnew.sort_by_key(|x| x.0); // stable: file order within a group
    let mut group_off = vec![0usize; ng + 1];
    for &(o, _) in &fnew {
        group_off[o as usize + 1] += 1;
    }
    for g in 0..ng {
        group_off[g + 1] += group_off[g];
    }
    let mut gnb: Vec<Vec<u32>> = vec![Vec::new(); ng];
    let mut tile_nb: Vec<Vec<u32>> = vec![Vec::new(); nt];
    for &(o, f) in &fnew {
        let ot = tiling.tile_of((o as usize) << gshift) as u32;
        for v in f {
            let g = v >> gshift;
            if g != o {
                gnb[o as usize].push(g);
            }
            let t = tiling.tile_of(v as usize) as u32;
            if t != ot {
                tile_nb[ot as usize].push(t);
            }
        }
    }
    let mut group_nb_off = vec![0usize];
    let mut group_nb = Vec::new();
    for l in &mut gnb {
        l.sort_unstable();
        l.dedup();
        group_nb.extend_from_slice(l);
        group_nb_off.push(group_nb.len());
    }
    for l in &mut tile_nb {
        l.sort_unstable();
        l.dedup();
    }
    let fv: Vec<[u32; 3]> = fnew.into_iter().map(|x| x.1).collect();
    let (face_edges, n_edges) = edge_ids(&fv);
    let faces: Vec<FaceRec> = fv
        .iter()
        .zip(&face_edges)
        .map(|(&v, &e)| FaceRec { v, e })
        .collect();

    // vertex neighbours (new indices, CSR) for the extended target boxes
    let mut deg = vec![0usize; n + 1];
    for f in &fv {
        for &v in f {
            deg[v as usize + 1] += 2;
        }
    }
    for i in 0..n {
        deg[i + 1] += deg[i];
    }
    let mut fill = deg.clone();
    let mut adj = vec![0usize; deg[n]];
    for f in &fv {
        for k in 0..3 {
            let (a, b, c) = (
                f[k] as usize,
                f[(k + 1) % 3] as usize,
                f[(k + 2) % 3] as usize,
            );
            adj[fill[a]] = b;
            adj[fill[a] + 1] = c;
            fill[a] += 2;
        }
    }
    let groups = tiling.regrouped(1 << gshift);
    let (bounds, gbounds) = crate::linalg::join(
        par,
        || TileBounds::new(emb, &tiling, opts.prefix, Some((&deg, &adj))),
        || TileBounds::new(emb, &groups, opts.prefix, Some((&deg, &adj))),
    );
    Prepared {
        n,
        dim,
        nt,
        tiling,
        wn,
        sqn,
        xh,
        xl,
        faces,
        n_edges,
        gshift,
        ng,
        group_off,
        group_nb_off,
        group_nb,
        tile_nb,
        bounds,
        gbounds,
        levels: Vec::new(),
        cut: 0.0,
    }
}

impl Prepared {
    /// The levels t_j = j·Dmax/40 (Eq. 3) and the prune's cut on D² from them.
    fn set_levels(&mut self, params: &ShapeContextParams, dmax: f64) {
        self.levels = params.level_values(dmax);
        let tk = *self.levels.last().unwrap();
        let maxsqn = self.sqn.iter().fold(0.0f64, |m, &x| m.max(x));
        // a pair is skipped only if its lower bound exceeds t_k² by more than any rounding of
        // the GEMM formula (≲ dim·ε·(‖w_s‖² + ‖w_j‖²)) could move a computed D² below t_k²
        self.cut = tk * tk * (1.0 + 1e-6) + 1e-10 * maxsqn;
    }
}

/// Vertices per group (the per-source skip granularity inside a tile).
const GROUP: usize = 32;

/// A face in the stream's vertex order with the ids of its edges (v0,v1), (v1,v2), (v2,v0).
#[derive(Clone, Copy, Debug)]
struct FaceRec {
    v: [u32; 3],
    e: [u32; 3],
}

/// A run of consecutive computed target groups inside one tile: vertices `v` (new indices),
/// their distances at columns `col..col + v.len()` of the block's rows.
#[derive(Clone, Debug)]
struct Segment {
    tile: usize,
    v: Range<usize>,
    col: usize,
}

/// One source block: sources (new indices) of one tile and their output rows.
struct Block {
    tile: usize,
    sources: Vec<usize>,
    rows: Vec<usize>,
}

/// `dmax`: the Dmax to use, or `None` to compute the exact one beside the preparation.
fn stream(
    lv: &TwoLevel<'_>,
    emb: &Embedding,
    dmax: Option<f64>,
    sources: &[usize],
    params: &ShapeContextParams,
    opts: &StreamOptions,
    progress: &Progress,
) -> Result<Features> {
    params.validate()?;
    check_inputs(lv, emb)?;
    if let Some(d) = dmax {
        check_dmax(d)?;
    }
    let rh = lv.mesh.extent_radius();
    let rl = TriMesh::new(lv.low.to_vec(), lv.mesh.faces.clone()).extent_radius();
    let dimf = params.dim();
    let k = sources.len();
    let mut high = Mat::<f64>::zeros(k, dimf);
    let mut low = Mat::<f64>::zeros(k, dimf);
    let mut stats = StreamStats::default();
    let par = crate::linalg::par_for_threads(opts.threads);
    if k == 0 || emb.n() == 0 {
        let dmax = match dmax {
            Some(d) => d,
            None => emb.dmax(par),
        };
        return Ok(Features {
            vertices: sources.to_vec(),
            high,
            low,
            radius_high: rh,
            radius_low: rl,
            dmax,
            stats,
        });
    }
    let opts = StreamOptions {
        tile: opts.tile.max(1).next_power_of_two(),
        threads: opts.threads.max(1),
        ..opts.clone()
    };
    let clock = std::time::Instant::now();
    let (mut p, dmax) = match dmax {
        Some(d) => (prepare(lv, emb, &opts, par), d),
        None => {
            let (p, d) =
                crate::linalg::join(par, || prepare(lv, emb, &opts, par), || emb.dmax(par));
            check_dmax(d)?;
            (p, d)
        }
    };
    p.set_levels(params, dmax);
    stats.prepare_seconds = clock.elapsed().as_secs_f64();
    stats.tiles = p.nt;

    // blocks: the requested sources grouped by tile, in tile order
    let mut by_tile: Vec<Vec<(usize, usize)>> = vec![Vec::new(); p.nt];
    for (row, &s) in sources.iter().enumerate() {
        let v = p.tiling.inv()[s];
        by_tile[p.tiling.tile_of(v)].push((v, row));
    }
    let blocks: Vec<Block> = by_tile
        .into_iter()
        .enumerate()
        .filter(|(_, l)| !l.is_empty())
        .map(|(t, l)| Block {
            tile: t,
            sources: l.iter().map(|x| x.0).collect(),
            rows: l.iter().map(|x| x.1).collect(),
        })
        .collect();

    // output buffers in block order, one contiguous chunk per block
    let per = dimf - 1;
    let mut buf_h = vec![0.0; k * per];
    let mut buf_l = vec![0.0; k * per];
    let pb = progress.bar("contours", blocks.len() as u64);
    {
        let mut jobs: Vec<(&Block, &mut [f64], &mut [f64])> = Vec::with_capacity(blocks.len());
        let (mut rest_h, mut rest_l) = (&mut buf_h[..], &mut buf_l[..]);
        for b in &blocks {
            let (h, th) = std::mem::take(&mut rest_h).split_at_mut(b.sources.len() * per);
            let (l, tl) = std::mem::take(&mut rest_l).split_at_mut(b.sources.len() * per);
            rest_h = th;
            rest_l = tl;
            jobs.push((b, h, l));
        }
        let st = if opts.threads <= 1 {
            // the same per-block code on the calling thread
            let mut scr = Scratch::new(&p, params);
            let mut acc = StreamStats::default();
            for (b, oh, ol) in jobs {
                crate::cancel::check()?;
                let s = pulp::Arch::new().dispatch(BlockJob {
                    p: &p,
                    opts: &opts,
                    params,
                    blk: b,
                    scr: &mut scr,
                    rh,
                    rl,
                    out_h: oh,
                    out_l: ol,
                });
                pb.inc(1);
                acc.add(&s);
            }
            acc
        } else {
            with_pool(opts.threads, || {
                use rayon::prelude::*;
                jobs.into_par_iter()
                    .map_init(
                        || Scratch::new(&p, params),
                        |scr, (b, oh, ol)| {
                            if crate::cancel::is_requested() {
                                return StreamStats::default();
                            }
                            let st = pulp::Arch::new().dispatch(BlockJob {
                                p: &p,
                                opts: &opts,
                                params,
                                blk: b,
                                scr,
                                rh,
                                rl,
                                out_h: oh,
                                out_l: ol,
                            });
                            pb.inc(1);
                            st
                        },
                    )
                    .reduce(StreamStats::default, |mut a, b| {
                        a.add(&b);
                        a
                    })
            })
        };
        stats.add(&st);
    }
    pb.finish_and_clear();
    crate::cancel::check()?;

    // rows back to request order, H·R in column 0: `at[row]` is the row's place in the
    // buffers (block order); filled in blocks of rows, so that the written part of each
    // column and the buffers' rows read stay in cache
    let mut at = vec![0usize; k];
    for (q, &row) in blocks.iter().flat_map(|b| &b.rows).enumerate() {
        at[row] = q;
    }
    const B: usize = 32;
    for i0 in (0..k).step_by(B) {
        let rows = i0..(i0 + B).min(k);
        for row in rows.clone() {
            let src = sources[row];
            high[(row, 0)] = lv.curvature_high[src] * rh;
            low[(row, 0)] = lv.curvature_low[src] * rl;
        }
        for c in 0..per {
            for row in rows.clone() {
                high[(row, c + 1)] = buf_h[at[row] * per + c];
                low[(row, c + 1)] = buf_l[at[row] * per + c];
            }
        }
    }
    Ok(Features {
        vertices: sources.to_vec(),
        high,
        low,
        radius_high: rh,
        radius_low: rl,
        dmax,
        stats,
    })
}

/// Per-thread buffers, reused across blocks.
struct Scratch {
    /// level index per vertex of the current source: #V
    lv: Vec<u8>,
    /// distances of the computed groups, compacted: B by (Σ computed group sizes)
    d: Vec<f64>,
    /// column in `d` of the first vertex of each computed group
    gcol: Vec<u32>,
    /// groups computed in this block: #groups
    gcomp: Vec<bool>,
    /// the block's runs of consecutive computed groups inside each tile, in vertex order
    segs: Vec<Segment>,
    /// active tiles with some group not computed (their level range includes k)
    partial: Vec<bool>,
    /// min / max level index per tile of the current source: #tiles
    lmin: Vec<u8>,
    lmax: Vec<u8>,
    /// min / max level index per group of the current source: #groups
    gmin: Vec<u8>,
    gmax: Vec<u8>,
    /// gathered source rows of W: B by dim
    lhs: Vec<f64>,
    /// groups whose entries of `lv` hold the fill value k
    filled: Vec<bool>,
    /// the crossing faces of one group (indices into its faces; as long as the largest group)
    crossing: Vec<u32>,
    contours: Contours,
}

impl Scratch {
    fn new(p: &Prepared, params: &ShapeContextParams) -> Scratch {
        let b = p.tiling.tile_size().min(p.n);
        Scratch {
            lv: vec![params.levels as u8; p.n],
            d: Vec::new(),
            gcol: vec![0; p.ng],
            gcomp: vec![false; p.ng],
            segs: Vec::new(),
            partial: vec![false; p.nt],
            lmin: vec![0; p.nt],
            lmax: vec![0; p.nt],
            gmin: vec![0; p.ng],
            gmax: vec![0; p.ng],
            lhs: vec![0.0; b * p.dim],
            filled: vec![true; p.ng],
            crossing: vec![
                0;
                p.group_off
                    .windows(2)
                    .map(|w| w[1] - w[0])
                    .max()
                    .unwrap_or(0)
            ],
            contours: Contours::new(&p.levels, params.bins, p.n_edges),
        }
    }
}

/// Everything one source block needs.
struct BlockJob<'a> {
    p: &'a Prepared,
    opts: &'a StreamOptions,
    params: &'a ShapeContextParams,
    blk: &'a Block,
    scr: &'a mut Scratch,
    rh: f64,
    rl: f64,
    out_h: &'a mut [f64],
    out_l: &'a mut [f64],
}

/// [`process_block`] compiled for the best instruction set of this CPU (AVX2+FMA or
/// AVX-512 when present, chosen at run time); the arithmetic is the same on every path (no
/// fused or reassociated operations), so the output does not depend on the CPU.
impl pulp::WithSimd for BlockJob<'_> {
    type Output = StreamStats;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> StreamStats {
        process_block(self)
    }
}

#[inline(always)]
fn process_block(job: BlockJob<'_>) -> StreamStats {
    let BlockJob {
        p,
        opts,
        params,
        blk,
        scr,
        rh,
        rl,
        out_h,
        out_l,
    } = job;
    let nt = p.nt;
    let dim = p.dim;
    let ts = p.tiling.tile_size();
    debug_assert!(ts.is_power_of_two());
    let kl = params.levels as u8;
    let b = blk.sources.len();
    let mut st = StreamStats {
        tile_pairs: nt as u64,
        ..Default::default()
    };
    let clock = std::time::Instant::now();

    // 1. which target tiles, then which groups of them, can hold a vertex inside the largest
    //    level; a tile whose surviving runs are too small for faer's blocked kernel (whose
    //    entries do not depend on the columns computed: linalg::matmul_entries_shape_independent)
    //    is computed whole
    let gs = p.gshift;
    scr.gcomp.fill(false);
    scr.segs.clear();
    let mut col = 0usize;
    for t in 0..nt {
        if opts.prune && p.bounds.lower_bound_sq(blk.tile, t) > p.cut {
            continue;
        }
        st.tile_pairs_computed += 1;
        let tr = p.tiling.range(t);
        let (g0, g1) = (tr.start >> gs, ((tr.end - 1) >> gs) + 1);
        let s0 = scr.segs.len();
        let keep =
            |g: usize| !opts.prune || p.bounds.lower_bound_sq_to(blk.tile, &p.gbounds, g) <= p.cut;
        let mut run: Option<usize> = None;
        for g in g0..=g1 {
            let k = g < g1 && keep(g);
            match (run, k) {
                (None, true) => run = Some(g),
                (Some(a), false) => {
                    let v = (a << gs)..(g << gs).min(tr.end);
                    scr.segs.push(Segment { tile: t, v, col: 0 });
                    run = None;
                }
                _ => {}
            }
        }
        if scr.segs[s0..]
            .iter()
            .any(|sg| !crate::linalg::matmul_entries_shape_independent(b, sg.v.len(), dim))
        {
            scr.segs.truncate(s0);
            scr.segs.push(Segment {
                tile: t,
                v: tr.clone(),
                col: 0,
            });
        }
        if scr.segs.len() == s0 {
            continue;
        }
        let mut covered = 0;
        for sg in &mut scr.segs[s0..] {
            sg.col = col;
            for g in sg.v.start >> gs..((sg.v.end - 1) >> gs) + 1 {
                scr.gcomp[g] = true;
                scr.gcol[g] = (col + (g << gs) - sg.v.start) as u32;
            }
            col += sg.v.len();
            covered += sg.v.len();
        }
        scr.partial[t] = covered < tr.len();
    }
    st.target_pairs = (b * p.n) as u64;
    st.target_pairs_computed = (b * col) as u64;
    let stride = col;
    if scr.d.len() < b * stride {
        // grown in steps of whole tiles, exactly (few, large reallocations: finer steps left
        // the allocator holding more freed blocks, +13 MiB peak RSS on lion)
        let want = b * stride.next_multiple_of(ts);
        scr.d.reserve_exact(want - scr.d.len());
        scr.d.resize(want, 0.0);
    }
    for (r, &s) in blk.sources.iter().enumerate() {
        scr.lhs[r * dim..(r + 1) * dim].copy_from_slice(&p.wn[s * dim..(s + 1) * dim]);
    }
    let lhs = MatRef::from_row_major_slice(&scr.lhs[..b * dim], b, dim);

    // 2. the distance GEMMs of the computed runs (−2 w_s·w_j; the epilogue is per source)
    for sg in &scr.segs {
        let len = sg.v.len();
        let rhs = MatRef::from_row_major_slice(&p.wn[sg.v.start * dim..sg.v.end * dim], len, dim);
        let dst = crate::linalg::row_major_mut(
            &mut scr.d[sg.col..(b - 1) * stride + sg.col + len],
            b,
            len,
            stride,
        );
        crate::linalg::matmul(dst, lhs, rhs.transpose(), -2.0, Par::Seq);
        st.gemm_flop += 2.0 * (b * len * dim) as f64;
    }
    // groups not computed: every vertex is outside all levels (the same for every source)
    scr.lmin[..nt].fill(kl);
    scr.lmax[..nt].fill(kl);
    for g in 0..p.ng {
        if scr.gcomp[g] {
            scr.filled[g] = false;
        } else {
            scr.gmin[g] = kl;
            scr.gmax[g] = kl;
        }
    }
    // level indices of groups not computed that faces of computed groups touch
    for g in 0..p.ng {
        if !scr.gcomp[g] {
            continue;
        }
        for &u in &p.group_nb[p.group_nb_off[g]..p.group_nb_off[g + 1]] {
            let u = u as usize;
            if !scr.gcomp[u] && !scr.filled[u] {
                let r = (u << gs)..((u + 1) << gs).min(p.n);
                scr.lv[r].fill(kl);
                scr.filled[u] = true;
            }
        }
    }
    st.dist_seconds = clock.elapsed().as_secs_f64();

    // 3. per source: the epilogue of its distance row (while the row is in cache), then its
    //    contours
    let per = params.per_level() * params.levels;
    for (r, &s) in blk.sources.iter().enumerate() {
        let clock = std::time::Instant::now();
        let drow = &mut scr.d[r * stride..(r + 1) * stride];
        let mut prev = usize::MAX;
        for sg in &scr.segs {
            let t = sg.tile;
            if t != prev {
                // a tile with groups not computed has vertices at level k
                let part = scr.partial[t];
                scr.lmin[t] = if part { kl } else { u8::MAX };
                scr.lmax[t] = if part { kl } else { 0 };
                prev = t;
            }
            let v = sg.v.clone();
            let (g0, g1) = (v.start >> p.gshift, ((v.end - 1) >> p.gshift) + 1);
            let (lo, hi) = epilogue(
                &mut drow[sg.col..sg.col + v.len()],
                &mut scr.lv[v.clone()],
                p.sqn[s],
                &p.sqn[v.clone()],
                &p.levels,
                if v.contains(&s) {
                    Some(s - v.start)
                } else {
                    None
                },
                1 << p.gshift,
                &mut scr.gmin[g0..g1],
                &mut scr.gmax[g0..g1],
            );
            scr.lmin[t] = scr.lmin[t].min(lo);
            scr.lmax[t] = scr.lmax[t].max(hi);
        }
        let clock2 = std::time::Instant::now();
        st.dist_seconds += (clock2 - clock).as_secs_f64();

        let c = &mut scr.contours;
        c.begin();
        let lrow = &scr.lv[..];
        let drow = &scr.d[r * stride..(r + 1) * stride];
        let (lmin, lmax, gmin, gmax) = (&scr.lmin, &scr.lmax, &scr.gmin, &scr.gmax);
        let gcol = &scr.gcol;
        let gmask = (1usize << p.gshift) - 1;
        let dv = |v: usize| drow[gcol[v >> p.gshift] as usize + (v & gmask)];
        let crossing = &mut scr.crossing;
        // only computed groups own crossing faces: a face with a vertex inside t_k has all three
        // vertices in computed groups (the extended target sets)
        let mut skip_tile = usize::MAX;
        for sg in &scr.segs {
            let t = sg.tile;
            if t == skip_tile {
                continue;
            }
            let (mut lo, mut hi) = (lmin[t], lmax[t]);
            for &u in &p.tile_nb[t] {
                lo = lo.min(lmin[u as usize]);
                hi = hi.max(lmax[u as usize]);
            }
            if lo == hi {
                skip_tile = t;
                continue;
            }
            for g in sg.v.start >> p.gshift..((sg.v.end - 1) >> p.gshift) + 1 {
                let (mut lo, mut hi) = (gmin[g], gmax[g]);
                for &u in &p.group_nb[p.group_nb_off[g]..p.group_nb_off[g + 1]] {
                    lo = lo.min(gmin[u as usize]);
                    hi = hi.max(gmax[u as usize]);
                }
                if lo == hi {
                    continue;
                }
                let fr: Range<usize> = p.group_off[g]..p.group_off[g + 1];
                st.faces_visited += fr.len() as u64;
                // the group's crossing faces first (branch-free), then their contours
                let faces = &p.faces[fr];
                let mut nc = 0;
                for (i, f) in faces.iter().enumerate() {
                    let [a, bb, cc] = f.v.map(|x| x as usize);
                    let (la, lb, lc) = (lrow[a], lrow[bb], lrow[cc]);
                    crossing[nc] = i as u32;
                    nc += ((la != lb) | (lb != lc)) as usize;
                }
                for &i in &crossing[..nc] {
                    let f = &faces[i as usize];
                    let [a, bb, cc] = f.v.map(|x| x as usize);
                    let l3 = [lrow[a], lrow[bb], lrow[cc]];
                    c.add_face([a, bb, cc], f.e, l3, &dv, &p.xh, &p.xl);
                }
            }
        }
        st.segments += c.n_segments() as u64;
        c.finish(
            rh,
            rl,
            &mut out_h[r * per..(r + 1) * per],
            &mut out_l[r * per..(r + 1) * per],
        );
        st.contour_seconds += clock2.elapsed().as_secs_f64();
    }
    st
}

/// `d = sqrt(max(0, (‖w_s‖² + ‖w_j‖²) + g))` in place (g = −2 w_s·w_j from the GEMM), the
/// source's own entry 0; level indices into `lrow`; returns their (min, max).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn epilogue(
    drow: &mut [f64],
    lrow: &mut [u8],
    qs: f64,
    sqn: &[f64],
    levels: &[f64],
    own: Option<usize>,
    group: usize,
    gmin: &mut [u8],
    gmax: &mut [u8],
) -> (u8, u8) {
    for (x, &q) in drow.iter_mut().zip(sqn) {
        *x = ((qs + q) + *x).max(0.0).sqrt();
    }
    if let Some(i) = own {
        drow[i] = 0.0;
    }
    // ℓ = #{j : t_j ≤ d}
    level_indices(drow, levels, lrow);
    // per group and per tile (min, max)
    let (mut lo, mut hi) = (u8::MAX, 0u8);
    for ((lc, a), b) in lrow.chunks(group).zip(gmin.iter_mut()).zip(gmax.iter_mut()) {
        *a = lc.iter().fold(u8::MAX, |m, &x| m.min(x));
        *b = lc.iter().fold(0u8, |m, &x| m.max(x));
        lo = lo.min(*a);
        hi = hi.max(*b);
    }
    (lo, hi)
}

/// The feature matrix X of §3.3: 161 by 2n, column 2i = f^h_i, column 2i+1 = f^l_i (0-based).
pub fn feature_matrix(f: &Features) -> Mat<f64> {
    feature_rows(f, 0..f.high.ncols())
}

/// Rows `rows` of the feature matrix X ([`feature_matrix`]) without X itself: #rows by 2n,
/// column 2i = f^h_i[rows], column 2i+1 = f^l_i[rows] (e.g. a subspace, [`local_rows`] /
/// [`global_rows`]). Panics if `rows` is not inside 0..161 (the features' width).
pub fn feature_rows(f: &Features, rows: Range<usize>) -> Mat<f64> {
    let n = f.high.nrows();
    assert!(rows.end <= f.high.ncols() && f.low.nrows() == n && f.low.ncols() == f.high.ncols());
    let mut x = Mat::<f64>::zeros(rows.len(), 2 * n);
    // column by column of X, reading each feature's entry from its column of f^h / f^l: the
    // lines read for one vertex are those of the next ones (entry by entry in X's order, each
    // read touched a new cache line)
    let hc: Vec<&[f64]> = rows
        .clone()
        .map(|r| col_slice(f.high.as_ref(), r))
        .collect();
    let lc: Vec<&[f64]> = rows.clone().map(|r| col_slice(f.low.as_ref(), r)).collect();
    for c in 0..2 * n {
        let src = if c % 2 == 0 { &hc } else { &lc };
        let out = col_slice_mut(x.as_mut(), c);
        for (o, s) in out.iter_mut().zip(src) {
            *o = s[c / 2];
        }
    }
    x
}

/// Rows of the local subspace: H and contours 1..n_local (default 5: rows 0..81).
pub fn local_rows(params: &ShapeContextParams, n_local: usize) -> Range<usize> {
    0..1 + n_local.min(params.levels) * params.per_level()
}

/// Rows of the global subspace: contours n_local+1..k (default: rows 81..161).
pub fn global_rows(params: &ShapeContextParams, n_local: usize) -> Range<usize> {
    1 + n_local.min(params.levels) * params.per_level()..params.dim()
}

/// Number of contours in the local subspace (paper: the first five).
pub const N_LOCAL: usize = 5;

/// The local (H + contours 1..5, 81 rows) and global (contours 6..10, 80 rows) subspaces of a
/// feature matrix `x` (161 by 2n), as copies.
pub fn subspaces(x: MatRef<'_, f64>, params: &ShapeContextParams) -> (Mat<f64>, Mat<f64>) {
    let l = local_rows(params, N_LOCAL);
    let g = global_rows(params, N_LOCAL);
    (
        x.subrows(l.start, l.len()).to_owned(),
        x.subrows(g.start, g.len()).to_owned(),
    )
}

/// Feature scaling before the decomposition (the paper says nothing; DESIGN.md §1).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Scaling {
    /// No scaling: the literal paper.
    None,
    /// Each row divided by its standard deviation, computed separately over the f^h columns
    /// (even) and over the f^l columns (odd); rows with zero deviation are left as they are.
    /// The one that survives Loop subdivision in the oracle's evidence.
    #[default]
    RowStd,
    /// Each row divided by its standard deviation over all 2n columns (both levels together).
    RowStdJoint,
}

impl Scaling {
    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Scaling::None => "none",
            Scaling::RowStd => "row-std",
            Scaling::RowStdJoint => "row-std-joint",
        }
    }
    /// All variants.
    pub const ALL: [Scaling; 3] = [Scaling::None, Scaling::RowStd, Scaling::RowStdJoint];

    /// Scales the rows of a feature matrix (d by 2n, columns interleaved h, l) in place.
    /// Standard deviations are population ones (divide by the column count).
    ///
    /// The matrix is column-major, so it is walked column by column with one accumulator per
    /// (group, row): every row's sums still add its entries in ascending column order, so the
    /// result is bit for bit that of the row-by-row definition (checked in
    /// `tests/descriptor_stream.rs`), at one pass over memory per step instead of one per row.
    pub fn apply(self, mut x: MatMut<'_, f64>) {
        let groups = match self {
            Scaling::None => return,
            Scaling::RowStd => 2,
            Scaling::RowStdJoint => 1,
        };
        let (d, c) = (x.nrows(), x.ncols());
        // Column j belongs to group j % groups, which holds ⌈(c − g) / groups⌉ columns.
        let count = |g: usize| c.saturating_sub(g).div_ceil(groups).max(1) as f64;
        let rows = |j: usize| (j % groups) * d..(j % groups + 1) * d;
        let mut mean = vec![0.0f64; groups * d];
        for j in 0..c {
            let r = rows(j);
            for (i, a) in mean[r].iter_mut().enumerate() {
                *a += x[(i, j)];
            }
        }
        for (k, m) in mean.iter_mut().enumerate() {
            *m /= count(k / d);
        }
        let mut std = vec![0.0f64; groups * d];
        for j in 0..c {
            let r = rows(j);
            for (i, (a, m)) in std[r.clone()].iter_mut().zip(&mean[r]).enumerate() {
                let v = x[(i, j)] - m;
                *a += v * v;
            }
        }
        for (k, s) in std.iter_mut().enumerate() {
            *s = (*s / count(k / d)).sqrt();
        }
        for j in 0..c {
            for (i, &s) in std[rows(j)].iter().enumerate() {
                if s > 0.0 {
                    x[(i, j)] /= s;
                }
            }
        }
    }
}

impl FromStr for Scaling {
    type Err = Error;
    fn from_str(s: &str) -> Result<Scaling> {
        Scaling::ALL
            .into_iter()
            .find(|v| v.name() == s)
            .ok_or_else(|| {
                Error::usage(format!(
                    "unknown scaling '{s}' (expected one of: none, row-std, row-std-joint)"
                ))
            })
    }
}

impl std::fmt::Display for Scaling {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}
