//! Local and global saliency (Eq. 7–8), the pipeline that produces them, and its [`Params`].
//!
//! [`saliency`] runs the paper end to end on one connected, clean mesh:
//!
//! | stage (Table 1) | what | where |
//! |---|---|---|
//! | Exp  | cotan L, mixed-Voronoi M, m eigenpairs of `Lφ = λMφ`, `V^m = ΦΦᵀMV` (Eq. 1), H on V and V^m | [`crate::operators`], [`crate::spectrum`] |
//! | Dist | biharmonic embedding (Eq. 2), exact Dmax, the distance GEMMs of the stream | [`crate::biharmonic`], [`crate::descriptor`] |
//! | Cont | iso-contours, perimeters, histograms (Eq. 3) of both levels | [`crate::shape_context`], [`crate::descriptor`] |
//! | Loc  | scaling, rank estimate (Eq. 9), GoDec (Eq. 5) of the local subspace, Eq. 7 | [`crate::lowrank`] |
//! | Glo  | the same on the global subspace, Eq. 8 | [`crate::lowrank`] |
//!
//! Loc and Glo are independent and run side by side when there are two or more threads; each
//! column is then that subspace's own wall time, and the two overlap (see [`StageTimes`]).
//!
//! [`saliency_mesh`] handles a mesh with several connected components: each is processed on
//! its own (own spectrum, own Dmax, own ranks); components too small for a spectrum get 0.

use crate::biharmonic::Embedding;
use crate::descriptor::{self, Features, Scaling, StreamOptions, StreamStats, TwoLevel};
use crate::linalg::{Mat, MatRef, Par, par_for_threads};
use crate::lowrank::godec::{GodecParams, godec};
use crate::lowrank::rank::{RankParams, estimate_rank, numerical_rank};
use crate::lowrank::saliency_from_sparse;
use crate::mesh::TriMesh;
use crate::mesh::topology::components;
use crate::shape_context::ShapeContextParams;
use crate::spectrum::{EigenSolver, SpectrumReport, lowfreq};
pub use crate::stats::{pearson, top_overlap};
use crate::{Error, Progress, Result, operators};
use indicatif::ProgressBar;
use serde::{Deserialize, Serialize};
use std::str::FromStr;
use std::time::Instant;

/// A rank constraint r of Eq. 5: estimated (§5.1, Eq. 9) or given.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum RankChoice {
    /// The automatic estimate of §5.1 (the paper's default), guarded below the numerical rank.
    Auto,
    /// A user rank.
    Fixed(usize),
}

impl FromStr for RankChoice {
    type Err = Error;
    fn from_str(s: &str) -> Result<RankChoice> {
        if s == "auto" {
            return Ok(RankChoice::Auto);
        }
        match s.parse::<usize>() {
            Ok(r) if r >= 1 => Ok(RankChoice::Fixed(r)),
            _ => Err(Error::usage(format!(
                "invalid rank '{s}' (expected 'auto' or an integer ≥ 1)"
            ))),
        }
    }
}

impl std::fmt::Display for RankChoice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RankChoice::Auto => f.write_str("auto"),
            RankChoice::Fixed(r) => write!(f, "{r}"),
        }
    }
}

/// Every tunable of the method, with the paper's value (or DESIGN.md's decision) as default.
#[derive(Clone, Debug)]
pub struct Params {
    /// m: eigenpairs for V^m (Eq. 1) and the biharmonic distance (Eq. 2), counting the
    /// constant mode (200; clamped to #V − 1 per component).
    pub eigen: usize,
    /// k = 10 contours at j·Dmax/40, 15 histogram bins (Eq. 3, §5.1).
    pub shape_context: ShapeContextParams,
    /// Contours in the local subspace (§3.3: the first five; the rest are global).
    pub local_contours: usize,
    /// r of the local GoDec (Eq. 5, Eq. 7).
    pub rank_local: RankChoice,
    /// r of the global GoDec (Eq. 5, Eq. 8).
    pub rank_global: RankChoice,
    /// c = card_factor · n per subspace (§5.1: 5n).
    pub card_factor: usize,
    /// Feature scaling before GoDec and the rank estimate (the paper says nothing; DESIGN.md
    /// §1 and the README give the evidence for the default).
    pub scaling: Scaling,
    /// GoDec power-scheme steps, iteration cap and stopping bound (`GoDec.m` defaults 0, 100,
    /// 1e-3 absolute).
    pub godec_power: usize,
    pub godec_iter_max: usize,
    pub godec_error_bound: f64,
    /// GoDec's stall stop (our addition, [`crate::lowrank::godec`]): window w (default 10; 0 =
    /// off, the literal `GoDec.m`) and the error's relative tolerance (default 0.01). README
    /// "Defaults" gives the evidence: the saliency at the stop agrees with a 101-iteration run
    /// about as closely as two 101-iteration runs with different seeds agree with each other.
    pub godec_stall_window: usize,
    pub godec_stall_tol: f64,
    /// The rank estimate (K = 50, δ = 0.1, stop at 1e-3 of the initial max Q).
    pub rank: RankParams,
    /// Seed of every random choice (BRP test matrices, k-means): same input, same output.
    pub seed: u64,
    /// Worker threads of every threaded stage, none of whose results depend on this number
    /// (bit for bit): the spectrum (products over row chunks fixed by n, partials added in
    /// order), Dmax (exact maximum over tile pairs), the O(n²) stream
    /// (each thread owns whole source blocks), the rank estimate and GoDec (column chunks fixed
    /// by the shape).
    pub threads: usize,
    /// Skip the O(n²) stream's far tiles (exact; off only for checking).
    pub prune: bool,
    /// Keep the raw features f^h, f^l in the result (for `--features`).
    pub keep_features: bool,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            eigen: 200,
            shape_context: ShapeContextParams::default(),
            local_contours: descriptor::N_LOCAL,
            rank_local: RankChoice::Auto,
            rank_global: RankChoice::Auto,
            card_factor: 5,
            scaling: Scaling::default(),
            godec_power: 0,
            godec_iter_max: 100,
            godec_error_bound: 1e-3,
            godec_stall_window: 10,
            godec_stall_tol: 0.01,
            rank: RankParams::default(),
            seed: 0,
            threads: 1,
            prune: true,
            keep_features: false,
        }
    }
}

impl Params {
    /// The GoDec parameters of these settings for rank `rank` and sparse budget `card` (the
    /// number of entries S may hold, clamped to the matrix size by the caller).
    pub fn godec_params(&self, rank: usize, card: usize) -> GodecParams {
        GodecParams {
            power: self.godec_power,
            iter_max: self.godec_iter_max,
            error_bound: self.godec_error_bound,
            stall_window: self.godec_stall_window,
            stall_tol: self.godec_stall_tol,
            seed: self.seed,
            ..GodecParams::new(rank, card)
        }
    }
}

/// Smallest component the method runs on; smaller ones get saliency 0 and a warning.
pub const MIN_COMPONENT_VERTICES: usize = 20;

/// Components with more vertices than this start with an estimate of their time and memory
/// ([`estimate_cost`]) on the progress output, before the spectrum and the O(n²) stream.
pub const ESTIMATE_ABOVE_VERTICES: usize = 50_000;

/// What [`saliency`] is expected to cost on one component (see [`estimate_cost`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CostEstimate {
    /// CPU seconds, all threads together, on an otherwise idle core of the reference machine.
    pub cpu_seconds: f64,
    /// Wall seconds with the given threads on otherwise idle cores.
    pub wall_seconds: f64,
    /// Peak resident memory in bytes.
    pub peak_bytes: f64,
}

impl CostEstimate {
    /// One line for stderr: `"about 9 min (16 CPU-min) and 2.1 GB of memory"`.
    pub fn describe(&self) -> String {
        fn dur(s: f64) -> String {
            if s < 120.0 {
                format!("{s:.0} s")
            } else if s < 7200.0 {
                format!("{:.0} min", s / 60.0)
            } else {
                format!("{:.1} h", s / 3600.0)
            }
        }
        format!(
            "about {} ({} CPU) and {:.1} GB of memory",
            dur(self.wall_seconds),
            dur(self.cpu_seconds),
            self.peak_bytes / 1e9
        )
    }
}

/// The cost model behind [`estimate_cost`], fitted exactly through two measurements of
/// `meshsal --threads 2 bench` (m = 200, release build; the child's CPU seconds, user + system,
/// and its peak RSS) on the 2-vCPU Zen 3 machine, quiet, main 91fe349 (README, "Large
/// meshes"): armadillo (43,243 vertices) 29.47 CPU-s, 615 MiB; armadillo-loop1-173k (172,966)
/// 226.16 CPU-s, 2098 MiB. CPU seconds = `CPU_N2`·n²·(½ + ½·m/200) + `CPU_N`·n (the O(n²)
/// stream's distance GEMM scales with m, its contour kernel does not); peak bytes =
/// `MEM_BASE` + n·(`MEM_N` + 16·m) (Φ and the biharmonic embedding hold n·m values each; the
/// rest is the 322 features per vertex, the feature matrix, its subspace copies, k-means'
/// ordered copies and GoDec's iterates, with the two subspaces side by side).
const CPU_N2: f64 = 4.826e-9;
const CPU_N: f64 = 4.728e-4;
const MEM_BASE: f64 = 126.5e6;
const MEM_N: f64 = 8_787.4;
/// Speed-up of each thread after the first: measured CPU / wall of the runs above and of
/// igea-134k 1.81–1.89 on two threads (the stream's threads own whole source blocks, and Loc
/// and Glo run side by side); 0.8 keeps the wall estimate on the safe side.
const THREAD_GAIN: f64 = 0.8;

/// Estimated time and memory of [`saliency`] on one component of `n` vertices with `m`
/// eigenpairs and `threads` threads (a simple model fitted through two meshes; on the smooth
/// igea-134k scan, whose prune skips 91% of the distances, it overestimates the CPU time 1.7×
/// and underestimates the memory by 4%; meshes with much fine detail take longer).
pub fn estimate_cost(n: usize, m: usize, threads: usize) -> CostEstimate {
    let (nf, mf) = (n as f64, m as f64);
    let cpu = CPU_N2 * nf * nf * (0.5 + 0.5 * mf / 200.0) + CPU_N * nf;
    let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
    let t = threads.clamp(1, cores.max(1)) as f64;
    CostEstimate {
        cpu_seconds: cpu,
        wall_seconds: cpu / (1.0 + THREAD_GAIN * (t - 1.0)),
        peak_bytes: MEM_BASE + nf * (MEM_N + 16.0 * mf),
    }
}

/// Seconds per stage, as the columns of the paper's Table 1 (plus the total).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct StageTimes {
    /// Exp: operators, spectrum, the low model V^m and both curvatures, with the biharmonic
    /// embedding W built beside the low model (wall seconds).
    pub exp: f64,
    /// Dist: the stream's preparation with the exact Dmax beside it, plus the Dist share of
    /// the source blocks (the prune, the distance GEMMs and epilogue), split from the blocks'
    /// wall time by thread-seconds.
    pub dist: f64,
    /// Cont: the contour kernel's share of the source blocks' wall time.
    pub cont: f64,
    /// Loc and Glo: each subspace's own wall time (copy of its rows, scaling, rank estimate,
    /// GoDec, Eq. 7/8). With two or more threads the two run side by side, so `loc + glo`
    /// exceeds the wall time they take together; `total` counts that wall time once.
    pub loc: f64,
    pub glo: f64,
    /// Wall time of the whole run.
    pub total: f64,
}

impl StageTimes {
    fn add(&mut self, o: &StageTimes) {
        self.exp += o.exp;
        self.dist += o.dist;
        self.cont += o.cont;
        self.loc += o.loc;
        self.glo += o.glo;
        self.total += o.total;
    }
}

/// How the rank of one subspace was chosen.
#[derive(Clone, Debug, Serialize)]
pub struct RankUsed {
    /// The r given to GoDec.
    pub rank: usize,
    /// `true` when estimated (§5.1), `false` for a user rank.
    pub auto: bool,
    /// The paper's raw estimate (Eq. 9 suppression count), when estimated.
    pub raw: Option<usize>,
    /// #{σ_i > 1e-10·σ_1} of the (scaled) subspace matrix.
    pub numerical_rank: usize,
    /// Whether the guard lowered the estimate (or a user rank reached the numerical rank).
    pub guarded: bool,
}

/// What GoDec did on one subspace.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct GodecSummary {
    pub iterations: usize,
    /// ‖X − L − S‖_F / ‖X‖_F at the end.
    pub relative_error: f64,
    pub converged: bool,
    /// Whether the stall stop ended it.
    pub stalled: bool,
    /// Stored entries of S (≤ c).
    pub sparse_entries: usize,
}

/// The saliency of one connected mesh and how it was computed.
#[derive(Clone, Debug)]
pub struct Saliency {
    /// Eq. 7, #V.
    pub local: Vec<f64>,
    /// Eq. 8, #V.
    pub global: Vec<f64>,
    pub rank_local: RankUsed,
    pub rank_global: RankUsed,
    pub godec_local: GodecSummary,
    pub godec_global: GodecSummary,
    pub times: StageTimes,
    /// The exact Dmax of the biharmonic distance.
    pub dmax: f64,
    /// Eigenpairs used (after clamping) and the solver's check.
    pub spectrum: SpectrumReport,
    /// Counters of the O(n²) stream (tiles skipped by the prune, …).
    pub stream: StreamStats,
    /// f^h, f^l (#V by 161 each), raw (before scaling), when `keep_features`.
    pub features: Option<Features>,
}

/// Runs the method on one connected, clean mesh (see the module docs for the stages).
///
/// - `mesh`  #V by 3 positions, #F by 3 faces; one connected component, no degenerate faces
///   (use [`crate::mesh::clean::clean`] and [`saliency_mesh`] for arbitrary input)
/// - returns [`Saliency`] with `local`, `global` of length #V
pub fn saliency(mesh: &TriMesh, params: &Params, progress: &Progress) -> Result<Saliency> {
    let n = mesh.n_vertices();
    if n < MIN_COMPONENT_VERTICES {
        return Err(Error::invalid(format!(
            "saliency needs at least {MIN_COMPONENT_VERTICES} vertices, the mesh has {n}"
        )));
    }
    if params.eigen < 3 {
        return Err(Error::usage("--eigen must be at least 3"));
    }
    let k = params.eigen.min(n - 1);
    if k < params.eigen {
        progress.warn(format!(
            "a component with {n} vertices: eigenpairs m clamped from {} to {k} (at most #V − 1)",
            params.eigen
        ));
    }
    if n > ESTIMATE_ABOVE_VERTICES {
        progress.info(format!(
            "{n} vertices: expect {} for this component (the distance and contour stream is \
             O(n²))",
            estimate_cost(n, k, params.threads).describe()
        ));
    }
    let par = par_for_threads(params.threads);
    let t_all = Instant::now();
    let mut times = StageTimes::default();

    // Exp: operators, spectrum, low-frequency model (Eq. 1), curvature on both levels.
    let t = Instant::now();
    let sp = progress.spinner("spectrum");
    let (l, mass) = crate::linalg::join(
        par,
        || operators::cotan_laplacian(mesh),
        || operators::mass_voronoi(mesh),
    );
    if let Some(i) = mass.iter().position(|&a| !(a > 0.0 && a.is_finite())) {
        return Err(Error::invalid(format!(
            "vertex {i} has no area (mass {}); the mesh has degenerate geometry",
            mass[i]
        )));
    }
    let spec = EigenSolver::new(par).eigs(&l, &mass, k, progress)?;
    // the low model and the curvatures, and beside them the biharmonic embedding W (Eq. 2,
    // the first step of Dist; counted here, in the wall time they share)
    let ((low_mesh, h_high, h_low), emb) = crate::linalg::join(
        par,
        || {
            let low = lowfreq(&spec, &mass, &mesh.vertices);
            let h_high = operators::mean_curvature(mesh, &l, &mass);
            let low_mesh = TriMesh::new(low, mesh.faces.clone());
            let l_low = operators::cotan_laplacian(&low_mesh);
            let mass_low = operators::mass_voronoi(&low_mesh);
            let h_low = operators::mean_curvature(&low_mesh, &l_low, &mass_low);
            (low_mesh, h_high, h_low)
        },
        || Embedding::new(&spec.values, spec.vectors.as_ref()),
    );
    let emb = emb?;
    sp.finish_and_clear();
    times.exp = t.elapsed().as_secs_f64();

    // Dist + Cont of the stream (Eq. 2–3; the exact Dmax beside the stream's preparation)
    crate::cancel::check()?;
    let t = Instant::now();
    let levels = TwoLevel {
        mesh,
        low: &low_mesh.vertices,
        curvature_high: &h_high,
        curvature_low: &h_low,
    };
    let opts = StreamOptions {
        prune: params.prune,
        threads: params.threads.max(1),
        ..StreamOptions::default()
    };
    let feats =
        descriptor::features_exact_dmax(&levels, &emb, &params.shape_context, &opts, progress)?;
    let dmax = feats.dmax;
    // the preparation (with Dmax) counts to Dist, the blocks by their thread-seconds
    let t_prep = feats.stats.prepare_seconds;
    let t_blocks = (t.elapsed().as_secs_f64() - t_prep).max(0.0);
    let (dist_share, cont_share) = feats.stats.stage_shares();
    times.dist = t_prep + t_blocks * dist_share;
    times.cont = t_blocks * cont_share;
    drop(emb);

    // The feature matrix (§3.3): its two subspaces, each built straight from the features
    // inside its own stage, then scaled.
    let rows_l = descriptor::local_rows(&params.shape_context, params.local_contours);
    let rows_g = descriptor::global_rows(&params.shape_context, params.local_contours);
    let card = params.card_factor * n;

    // Loc and Glo are independent: their decompositions run side by side under `par` (each
    // rank estimate and GoDec reduces over fixed chunks, so neither result depends on the
    // threads or on the other running beside it). Each stage's time is its own wall time
    // (the copy of its rows, scaling, rank estimate, GoDec, Eq. 7/8), so with two or more
    // threads Loc + Glo exceeds the wall time they take together (which `total` counts once).
    crate::cancel::check()?;
    // One spinner for both (two indicatif spinners on one terminal would overdraw each other).
    let sp = progress.spinner("low-rank");
    let sub = |rows: std::ops::Range<usize>, choice: RankChoice, name: &str| {
        let t = Instant::now();
        let mut xs = descriptor::feature_rows(&feats, rows);
        params.scaling.apply(xs.as_mut());
        let out = decompose(xs.as_ref(), choice, card, params, par, progress, &sp, name);
        (out, t.elapsed().as_secs_f64())
    };
    let ((local_out, t_loc), (global_out, t_glo)) = crate::linalg::join(
        par,
        || sub(rows_l.clone(), params.rank_local, "local"),
        || sub(rows_g.clone(), params.rank_global, "global"),
    );
    sp.finish_and_clear();
    let (rank_local, godec_local, local) = local_out?;
    let (rank_global, godec_global, global) = global_out?;
    times.loc = t_loc;
    times.glo = t_glo;
    times.total = t_all.elapsed().as_secs_f64();

    let stream = feats.stats.clone();
    Ok(Saliency {
        local,
        global,
        rank_local,
        rank_global,
        godec_local,
        godec_global,
        times,
        dmax,
        spectrum: spec.report,
        stream,
        features: params.keep_features.then_some(feats),
    })
}

/// Rank choice, GoDec (Eq. 5) and Eq. 7/8 on one (scaled) subspace matrix `x` (d by 2n),
/// its steps reported on the spinner `sp` as `"{name}: …"`.
#[allow(clippy::too_many_arguments)]
fn decompose(
    x: MatRef<'_, f64>,
    choice: RankChoice,
    card: usize,
    params: &Params,
    par: Par,
    progress: &Progress,
    sp: &ProgressBar,
    name: &str,
) -> Result<(RankUsed, GodecSummary, Vec<f64>)> {
    let max_rank = x.nrows().min(x.ncols());
    let used = match choice {
        RankChoice::Auto => {
            sp.set_message(format!("{name}: rank estimate"));
            let rp = RankParams {
                seed: params.seed,
                ..params.rank.clone()
            };
            let rep = estimate_rank(x, &rp, par)?;
            RankUsed {
                rank: rep.rank,
                auto: true,
                raw: Some(rep.raw),
                numerical_rank: rep.numerical_rank,
                guarded: rep.guarded,
            }
        }
        RankChoice::Fixed(r) => {
            if r > max_rank {
                return Err(Error::usage(format!(
                    "--rank-{name} {r} exceeds the {name} subspace's size {}x{}",
                    x.nrows(),
                    x.ncols()
                )));
            }
            let (nr, _) = numerical_rank(x, params.rank.rank_rtol, par)?;
            if r >= nr {
                progress.warn(format!(
                    "--rank-{name} {r} is at or above the {name} subspace's numerical rank {nr}: \
                     the sparse part is rounding noise"
                ));
            }
            RankUsed {
                rank: r,
                auto: false,
                raw: None,
                numerical_rank: nr,
                guarded: r >= nr,
            }
        }
    };
    sp.set_message(format!("{name}: GoDec r = {}", used.rank));
    let gp = params.godec_params(used.rank, card.min(x.nrows() * x.ncols()));
    let res = godec(x, &gp, par)?;
    let s = saliency_from_sparse(&res.sparse)?;
    let summary = GodecSummary {
        iterations: res.iterations,
        relative_error: res.relative_error(),
        converged: res.converged,
        stalled: res.stalled,
        sparse_entries: res.sparse.nnz(),
    };
    Ok((used, summary, s))
}

/// A subspace of the feature matrix (§3.3): local (H and contours 1–5, Eq. 7) or global
/// (contours 6–10, Eq. 8).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Subspace {
    Local,
    Global,
}

impl Subspace {
    /// `local` or `global`.
    pub fn name(self) -> &'static str {
        match self {
            Subspace::Local => "local",
            Subspace::Global => "global",
        }
    }
}

/// The saliency of one subspace at one rank ([`saliency_at_ranks`]).
#[derive(Clone, Debug)]
pub struct RankedSaliency {
    /// How the rank was chosen (as for [`Saliency::rank_local`]).
    pub rank: RankUsed,
    pub godec: GodecSummary,
    /// Eq. 7 or Eq. 8, one value per row of the features (#V of the component).
    pub values: Vec<f64>,
}

/// The scaled matrix of one subspace (§3.3): rows `subspace` of the feature matrix of
/// `features` (f^h, f^l of one component, #V by d each, raw), scaled by `params.scaling` — the
/// matrix the rank estimate and GoDec (Eq. 5) see, #rows of the subspace by 2·#V.
pub fn subspace_matrix(
    features: &Features,
    subspace: Subspace,
    params: &Params,
) -> Result<Mat<f64>> {
    let rows = match subspace {
        Subspace::Local => descriptor::local_rows(&params.shape_context, params.local_contours),
        Subspace::Global => descriptor::global_rows(&params.shape_context, params.local_contours),
    };
    if rows.end > features.high.ncols() || rows.is_empty() {
        return Err(Error::invalid(format!(
            "the {} subspace (rows {rows:?}) does not fit features of width {}",
            subspace.name(),
            features.high.ncols()
        )));
    }
    let mut xs = descriptor::feature_rows(features, rows);
    params.scaling.apply(xs.as_mut());
    Ok(xs)
}

/// GoDec (Eq. 5) and Eq. 7 / Eq. 8 on precomputed features, once per rank: the features, the
/// feature matrix and its scaling are computed once, only the decomposition is repeated (the
/// rank sweeps of the paper's Fig. 3).
///
/// - `features`  f^h, f^l of one component (#V by 161 each, raw), e.g. [`Saliency::features`]
///   of a run with `keep_features`
/// - `subspace`  which rows of the feature matrix
/// - `ranks`     the r of each run (`Auto`: the §5.1 estimate)
/// - `params`    scaling, GoDec and rank-estimate settings (the `rank_*` fields are ignored)
/// - returns one [`RankedSaliency`] per entry of `ranks`, in order
pub fn saliency_at_ranks(
    features: &Features,
    subspace: Subspace,
    ranks: &[RankChoice],
    params: &Params,
    progress: &Progress,
) -> Result<Vec<RankedSaliency>> {
    let n = features.high.nrows();
    if n == 0 || features.low.nrows() != n || features.low.ncols() != features.high.ncols() {
        return Err(Error::invalid(format!(
            "features of {}x{} and {}x{}: expected two #V by d blocks of the same shape",
            features.high.nrows(),
            features.high.ncols(),
            features.low.nrows(),
            features.low.ncols()
        )));
    }
    // The rank estimate and GoDec reduce over fixed chunks: identical for every thread count.
    let par = par_for_threads(params.threads);
    let xs = subspace_matrix(features, subspace, params)?;
    let card = params.card_factor * n;
    ranks
        .iter()
        .map(|&choice| {
            let sp = progress.spinner(subspace.name());
            let out = decompose(
                xs.as_ref(),
                choice,
                card,
                params,
                par,
                progress,
                &sp,
                subspace.name(),
            );
            sp.finish_and_clear();
            let (rank, godec, values) = out?;
            Ok(RankedSaliency {
                rank,
                godec,
                values,
            })
        })
        .collect()
}

/// The saliency of a mesh with any number of connected components.
#[derive(Clone, Debug)]
pub struct MeshSaliency {
    /// Eq. 7 per vertex of the mesh (#V; 0 on skipped components).
    pub local: Vec<f64>,
    /// Eq. 8 per vertex of the mesh (#V; 0 on skipped components).
    pub global: Vec<f64>,
    /// One entry per component, largest first.
    pub components: Vec<ComponentSaliency>,
    /// Stage times summed over components.
    pub times: StageTimes,
}

/// One component of a [`MeshSaliency`].
#[derive(Clone, Debug)]
pub struct ComponentSaliency {
    /// Its vertices in the mesh.
    pub vertices: Vec<usize>,
    /// Its number of faces.
    pub faces: usize,
    /// `None` when the component was too small and got 0.
    pub result: Option<Saliency>,
}

impl MeshSaliency {
    /// f^h then f^l of every vertex (#V by 322, row-major), zeros on skipped components, when
    /// the features were kept.
    pub fn features_row_major(&self, n: usize) -> Option<Vec<f64>> {
        let mut width = None;
        for c in &self.components {
            if let Some(r) = &c.result {
                let f = r.features.as_ref()?;
                width = Some(f.high.ncols() + f.low.ncols());
            }
        }
        let w = width?;
        let mut out = vec![0.0; n * w];
        for c in &self.components {
            let Some(f) = c.result.as_ref().and_then(|r| r.features.as_ref()) else {
                continue;
            };
            let dh = f.high.ncols();
            for (row, &v) in c.vertices.iter().enumerate() {
                let o = &mut out[v * w..(v + 1) * w];
                for j in 0..dh {
                    o[j] = f.high[(row, j)];
                }
                for j in 0..f.low.ncols() {
                    o[dh + j] = f.low[(row, j)];
                }
            }
        }
        Some(out)
    }
}

impl MeshSaliency {
    /// [`saliency_at_ranks`] on every component of a run with `keep_features`, scattered back
    /// to the mesh: one #V vector per entry of `ranks` (0 on skipped components), with the
    /// rank used on the largest component.
    ///
    /// - `n`  #V of the mesh given to [`saliency_mesh`]
    pub fn at_ranks(
        &self,
        n: usize,
        subspace: Subspace,
        ranks: &[RankChoice],
        params: &Params,
        progress: &Progress,
    ) -> Result<Vec<(Vec<f64>, RankUsed)>> {
        let mut out: Vec<(Vec<f64>, Option<RankUsed>)> =
            ranks.iter().map(|_| (vec![0.0; n], None)).collect();
        for c in &self.components {
            let Some(r) = &c.result else { continue };
            let f = r.features.as_ref().ok_or_else(|| {
                Error::invalid("at_ranks needs a saliency run with keep_features")
            })?;
            if c.vertices.iter().any(|&v| v >= n) {
                return Err(Error::invalid(format!(
                    "a component vertex is outside a mesh of {n} vertices"
                )));
            }
            let runs = saliency_at_ranks(f, subspace, ranks, params, progress)?;
            for (slot, run) in out.iter_mut().zip(runs) {
                for (row, &v) in c.vertices.iter().enumerate() {
                    slot.0[v] = run.values[row];
                }
                // Components are largest first: the first one sets the reported rank.
                slot.1.get_or_insert(run.rank);
            }
        }
        out.into_iter()
            .map(|(v, r)| {
                r.map(|r| (v, r))
                    .ok_or_else(|| Error::invalid("no component has a saliency"))
            })
            .collect()
    }
}

/// Runs [`saliency`] on every connected component of a clean mesh.
///
/// - `mesh`  a clean mesh (no degenerate or duplicate faces, no unreferenced vertices)
/// - returns [`MeshSaliency`] with `local`, `global` of length #V; components with fewer than
///   [`MIN_COMPONENT_VERTICES`] vertices get 0 and a warning through `progress`
pub fn saliency_mesh(mesh: &TriMesh, params: &Params, progress: &Progress) -> Result<MeshSaliency> {
    let n = mesh.n_vertices();
    if n == 0 || mesh.n_faces() == 0 {
        return Err(Error::invalid("the mesh has no faces"));
    }
    let mut comps = components(mesh);
    comps.sort_by_key(|c| std::cmp::Reverse(c.vertices.len()));
    let mut local = vec![0.0; n];
    let mut global = vec![0.0; n];
    let mut times = StageTimes::default();
    let mut out = Vec::with_capacity(comps.len());
    let ncomp = comps.len();
    let mut skipped = 0usize;
    for (ci, c) in comps.into_iter().enumerate() {
        let nv = c.vertices.len();
        if nv < MIN_COMPONENT_VERTICES {
            skipped += 1;
            out.push(ComponentSaliency {
                vertices: c.vertices,
                faces: c.faces.len(),
                result: None,
            });
            continue;
        }
        if ncomp > 1 {
            progress.info(format!(
                "component {}/{ncomp}: {nv} vertices, {} faces",
                ci + 1,
                c.faces.len()
            ));
        }
        let r = saliency(&c.mesh, params, progress)?;
        for (row, &v) in c.vertices.iter().enumerate() {
            local[v] = r.local[row];
            global[v] = r.global[row];
        }
        times.add(&r.times);
        out.push(ComponentSaliency {
            vertices: c.vertices,
            faces: c.faces.len(),
            result: Some(r),
        });
    }
    if skipped > 0 {
        progress.warn(format!(
            "{skipped} component(s) with fewer than {MIN_COMPONENT_VERTICES} vertices got saliency 0"
        ));
    }
    if out.iter().all(|c| c.result.is_none()) {
        return Err(Error::invalid(format!(
            "no connected component has {MIN_COMPONENT_VERTICES} or more vertices"
        )));
    }
    Ok(MeshSaliency {
        local,
        global,
        components: out,
        times,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The model goes through its two measurements (armadillo, armadillo-loop1-173k: CPU
    /// seconds and peak RSS with m = 200) and grows quadratically in time, linearly in memory.
    #[test]
    fn cost_model_reproduces_its_measurements() {
        for (n, cpu, mib) in [(43_243, 29.47, 615.0), (172_966, 226.16, 2098.0)] {
            let e = estimate_cost(n, 200, 1);
            assert!((e.cpu_seconds / cpu - 1.0).abs() < 0.01, "{n}: {e:?}");
            assert!(
                (e.peak_bytes / (mib * 1048576.0) - 1.0).abs() < 0.01,
                "{n}: {e:?}"
            );
            assert_eq!(e.wall_seconds, e.cpu_seconds, "one thread");
        }
        let (a, b) = (
            estimate_cost(100_000, 200, 1),
            estimate_cost(200_000, 200, 1),
        );
        let ratio = b.cpu_seconds / a.cpu_seconds;
        assert!(ratio > 2.5 && ratio < 4.0, "{ratio}");
        assert!(estimate_cost(100_000, 50, 1).peak_bytes < a.peak_bytes);
        assert!(estimate_cost(100_000, 200, 2).wall_seconds <= a.wall_seconds);
        let big = estimate_cost(2_000_000, 200, 1);
        assert!(
            big.cpu_seconds > 3600.0 * 5.0 && big.peak_bytes > 20e9,
            "{big:?}"
        );
        assert!(big.describe().contains(" h (") && big.describe().contains("GB"));
    }
}
