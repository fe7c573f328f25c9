//! GoDec (Eq. 5): recovery bounds on the synthetic rank-5 + 5%-sparse matrix of the issue,
//! determinism (seed, thread count), agreement with a literal dense port of `GoDec.m` using
//! the same random draws, agreement with the Python oracle's exact-SVD GoDec on a fixture,
//! orientation and zero-row handling, and bad input.

use meshsal::linalg::{Mat, MatRef, Par, dense};
use meshsal::lowrank::godec::{GodecParams, GodecResult, LowRankStep, godec};
use meshsal::lowrank::{SparsePart, saliency_from_dense, saliency_from_sparse};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use std::path::Path;

/// The oracle's `synthetic_lowrank_sparse`: L0 = N(0,1) m×r · N(0,1) r×n, `frac` of the entries
/// U(−10, 10) at distinct random positions, Gaussian noise of sd `noise`.
fn synthetic(
    m: usize,
    n: usize,
    r: usize,
    frac: f64,
    noise: f64,
    seed: u64,
) -> (Mat<f64>, Mat<f64>, Mat<f64>, usize) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let a = Mat::<f64>::from_fn(m, r, |_, _| StandardNormal.sample(&mut rng));
    let b = Mat::<f64>::from_fn(r, n, |_, _| StandardNormal.sample(&mut rng));
    let l0 = dense::mul(a.as_ref(), b.as_ref(), Par::Seq);
    let k = (frac * (m * n) as f64) as usize;
    let mut pos: Vec<usize> = (0..m * n).collect();
    for i in 0..k {
        let j = i + (rng.random::<u64>() as usize) % (m * n - i);
        pos.swap(i, j);
    }
    let mut s0 = Mat::<f64>::zeros(m, n);
    for &p in &pos[..k] {
        s0[(p % m, p / m)] = rng.random::<f64>() * 20.0 - 10.0;
    }
    let mut x = &l0 + &s0;
    if noise > 0.0 {
        for j in 0..n {
            for i in 0..m {
                let g: f64 = StandardNormal.sample(&mut rng);
                x[(i, j)] += noise * g;
            }
        }
    }
    (x, l0, s0, k)
}

fn rel_err(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> f64 {
    let mut num = 0.0;
    let mut den = 0.0;
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            num += (a[(i, j)] - b[(i, j)]).powi(2);
            den += b[(i, j)].powi(2);
        }
    }
    (num / den).sqrt()
}

fn recall(s: &SparsePart, s0: &Mat<f64>, k: usize) -> f64 {
    let hits = s.iter().filter(|&(i, j, _)| s0[(i, j)] != 0.0).count();
    hits as f64 / k as f64
}

fn same_result(a: &GodecResult, b: &GodecResult) -> bool {
    a.sparse == b.sparse
        && a.low_rank.left == b.low_rank.left
        && a.low_rank.right == b.low_rank.right
        && a.rmse == b.rmse
        && a.iterations == b.iterations
}

/// The instance used below (data seed 5 of `synthetic`). GoDec with `GoDec.m`'s default BRP
/// (power 0) converges at a rate that varies a lot with the instance and the seed: over data
/// seeds 1–5 × BRP seeds 0–7, 14 of 40 runs need more than the 101 iterations and 5 of 40 stall
/// at a spurious fixed point (rmse ≈ 4.3, relerr(L) ≈ 4e-2) even after 301 iterations. The
/// oracle's numpy port does the same (its seed 0 stalls on our data seed 1; seeds 1 and 2
/// converge in 16 and 42). One power step (power = 1) fixes it: 40 of 40 meet the bounds in
/// 8–13 iterations (`power_one_meets_bounds_for_every_seed`).
const DATA_SEED: u64 = 5;

#[test]
fn synthetic_noiseless_recovery_brp_and_svd() {
    let (x, l0, s0, k) = synthetic(500, 400, 5, 0.05, 0.0, DATA_SEED);
    for (step, power) in [
        (LowRankStep::Brp, 0),
        (LowRankStep::Brp, 1),
        (LowRankStep::Svd, 0),
    ] {
        let mut p = GodecParams::new(5, k);
        p.lowrank = step;
        p.power = power;
        let res = godec(x.as_ref(), &p, Par::Seq).unwrap();
        let l = res.low_rank.to_dense(Par::Seq);
        let e = rel_err(l.as_ref(), l0.as_ref());
        let rc = recall(&res.sparse, &s0, k);
        eprintln!(
            "{step:?} power {power}: relerr(L) {e:.3e}, recall {rc:.5}, iterations {}, final rmse {:.3e}",
            res.iterations,
            res.rmse.last().unwrap()
        );
        assert!(e <= 1e-5, "{step:?}: relative error of L {e}");
        assert!(rc >= 0.999, "{step:?}: support recall {rc}");
        assert!(res.sparse.nnz() <= k);
        assert_eq!(res.low_rank.nrows(), 500);
        assert_eq!(res.low_rank.ncols(), 400);
        assert!(res.converged, "{step:?} should reach the 1e-3 bound");
        // rmse is ‖X − L − S‖_F.
        let resid = &(&x - &l) - res.sparse.to_dense();
        let fro = resid.norm_l2();
        assert!((fro - res.rmse.last().unwrap()).abs() <= 1e-9 * res.x_norm);
    }
}

#[test]
fn synthetic_same_seed_identical_other_seeds_meet_bounds() {
    let (x, l0, s0, k) = synthetic(500, 400, 5, 0.05, 0.0, DATA_SEED);
    let p = GodecParams::new(5, k);
    let a = godec(x.as_ref(), &p, Par::Seq).unwrap();
    let b = godec(x.as_ref(), &p, Par::Seq).unwrap();
    assert!(same_result(&a, &b), "same seed, same output");
    let c = godec(x.as_ref(), &p, Par::rayon(2)).unwrap();
    assert!(same_result(&a, &c), "bit-identical across thread counts");
    for seed in [1u64, 2, 3] {
        let mut q = p.clone();
        q.seed = seed;
        let r = godec(x.as_ref(), &q, Par::Seq).unwrap();
        let l = r.low_rank.to_dense(Par::Seq);
        let e = rel_err(l.as_ref(), l0.as_ref());
        let rc = recall(&r.sparse, &s0, k);
        eprintln!(
            "seed {seed}: relerr {e:.3e} recall {rc:.5} iterations {}",
            r.iterations
        );
        assert!(e <= 1e-5 && rc >= 0.999, "seed {seed}: {e} {rc}");
        assert!(!same_result(&a, &r), "another seed, other draws");
    }
}

/// With one power step the bounds hold for every instance and seed tried (5 × 8).
#[test]
fn power_one_meets_bounds_for_every_seed() {
    let mut iters = Vec::new();
    for ds in 1..=5u64 {
        let (x, l0, s0, k) = synthetic(500, 400, 5, 0.05, 0.0, ds);
        for seed in 0..8u64 {
            let mut p = GodecParams::new(5, k);
            p.seed = seed;
            p.power = 1;
            let r = godec(x.as_ref(), &p, Par::Seq).unwrap();
            let e = rel_err(r.low_rank.to_dense(Par::Seq).as_ref(), l0.as_ref());
            let rc = recall(&r.sparse, &s0, k);
            assert!(e <= 1e-5 && rc >= 0.999, "data {ds} seed {seed}: {e} {rc}");
            iters.push(r.iterations);
        }
    }
    eprintln!("power 1 iterations: {iters:?}");
}

/// Noise σ = 1e-3: G cannot be recovered, so the error of L is the noise's projection. The
/// oracle reports relerr 6.9e-5 and recall 0.9998 (its own draws); we require relerr ≤ 2e-4 and
/// recall ≥ 0.999, and that the run hits the iteration cap (‖G‖_F ≈ 0.45 > 1e-3).
#[test]
fn synthetic_noisy_meets_documented_bound() {
    let (x, l0, s0, k) = synthetic(500, 400, 5, 0.05, 1e-3, DATA_SEED);
    for (step, power) in [
        (LowRankStep::Brp, 0),
        (LowRankStep::Brp, 1),
        (LowRankStep::Svd, 0),
    ] {
        let mut p = GodecParams::new(5, k);
        p.lowrank = step;
        p.power = power;
        let res = godec(x.as_ref(), &p, Par::Seq).unwrap();
        let l = res.low_rank.to_dense(Par::Seq);
        let e = rel_err(l.as_ref(), l0.as_ref());
        let rc = recall(&res.sparse, &s0, k);
        eprintln!(
            "noisy {step:?} power {power}: relerr {e:.3e} recall {rc:.5} iterations {}",
            res.iterations
        );
        assert!(e <= 2e-4, "{step:?}: {e}");
        assert!(rc >= 0.999, "{step:?}: {rc}");
        assert_eq!(res.iterations, 101);
        assert!(!res.converged);
    }
}

/// The stall stop never ends a run whose error keeps falling (the noiseless instance converges
/// to the 1e-3 bound exactly as without it), ends a run that only fluctuates (noise σ = 1e-3:
/// the cap is reached without it) at a multiple of the window, with its error stalled, and the
/// stopped run still meets the bounds of the full one.
#[test]
fn stall_stop_only_ends_fluctuating_runs() {
    let (x, _, _, k) = synthetic(500, 400, 5, 0.05, 0.0, DATA_SEED);
    let p = GodecParams::new(5, k);
    let mut q = p.clone();
    q.stall_window = 10;
    let a = godec(x.as_ref(), &p, Par::Seq).unwrap();
    let b = godec(x.as_ref(), &q, Par::Seq).unwrap();
    assert!(a.converged && b.converged && !b.stalled);
    assert!(same_result(&a, &b), "a converging run is not touched");

    let (x, l0, s0, k) = synthetic(500, 400, 5, 0.05, 1e-3, DATA_SEED);
    let mut p = GodecParams::new(5, k);
    p.power = 1;
    let mut q = p.clone();
    q.stall_window = 10;
    let full = godec(x.as_ref(), &p, Par::Seq).unwrap();
    let short = godec(x.as_ref(), &q, Par::Seq).unwrap();
    assert_eq!(full.iterations, 101);
    assert!(!full.stalled);
    assert!(short.stalled && !short.converged);
    let it = short.iterations;
    eprintln!("noisy, power 1: stall stop after {it} iterations");
    assert!((30..101).contains(&it) && it % 10 == 0, "{it}");
    // At the stop the error has stalled (the mean of the last window is not 1% below the one
    // before), and the iterations up to it are those of the full run.
    let mean = |s: &[f64]| s.iter().sum::<f64>() / s.len() as f64;
    assert!(mean(&short.rmse[it - 10..it]) > 0.99 * mean(&short.rmse[it - 20..it - 10]));
    assert_eq!(short.rmse[..], full.rmse[..it]);
    let e = rel_err(short.low_rank.to_dense(Par::Seq).as_ref(), l0.as_ref());
    let rc = recall(&short.sparse, &s0, k);
    assert!(
        e <= 2e-4 && rc >= 0.999,
        "stopped run: relerr {e}, recall {rc}"
    );
}

/// A literal dense port of `GoDec.m` (tall orientation, L accumulated, S rebuilt, same Gaussian
/// draws as the library: Y0 = randn(short, r) column by column from ChaCha8(seed)).
fn literal_godec(x: &Mat<f64>, p: &GodecParams) -> (Mat<f64>, Mat<f64>, Vec<f64>) {
    let tall = if x.nrows() >= x.ncols() {
        x.clone()
    } else {
        x.transpose().to_owned()
    };
    let (m, n) = tall.shape();
    let r = p.rank;
    let mut rng = ChaCha8Rng::seed_from_u64(p.seed);
    let mut l = tall.clone();
    let mut s = Mat::<f64>::zeros(m, n);
    let mut rmse = Vec::new();
    let mut it = 1;
    loop {
        let q = match p.lowrank {
            LowRankStep::Brp => {
                let mut y2 = Mat::<f64>::from_fn(n, r, |_, _| StandardNormal.sample(&mut rng));
                for _ in 0..=p.power {
                    let y1 = dense::mul(l.as_ref(), y2.as_ref(), Par::Seq);
                    y2 = dense::mul(l.transpose(), y1.as_ref(), Par::Seq);
                }
                dense::thin_q(y2.as_ref())
            }
            LowRankStep::Svd => {
                let g = dense::mul(l.transpose(), l.as_ref(), Par::Seq);
                let (_, v) = dense::sym_eigen_desc(g.as_ref()).unwrap();
                v.as_ref().subcols(0, r).to_owned()
            }
        };
        let lq = dense::mul(l.as_ref(), q.as_ref(), Par::Seq);
        let l_new = dense::mul(lq.as_ref(), q.transpose(), Par::Seq);
        let mut t = &(&l - &l_new) + &s;
        l = l_new;
        // top-card |T|, ties by the library's rule (index in the wide orientation).
        let mut ent: Vec<(f64, usize, usize)> = Vec::new();
        for j in 0..n {
            for i in 0..m {
                if t[(i, j)] != 0.0 {
                    ent.push((t[(i, j)].abs(), i * n + j, i));
                }
            }
        }
        ent.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        s = Mat::zeros(m, n);
        for &(_, w, _) in ent.iter().take(p.card) {
            let (i, j) = (w / n, w % n);
            s[(i, j)] = t[(i, j)];
            t[(i, j)] = 0.0;
        }
        let e = t.norm_l2();
        rmse.push(e);
        if e < p.error_bound || it > p.iter_max {
            break;
        }
        l = &l + &t;
        it += 1;
    }
    if x.nrows() >= x.ncols() {
        (l, s, rmse)
    } else {
        (l.transpose().to_owned(), s.transpose().to_owned(), rmse)
    }
}

fn compare_with_literal(x: &Mat<f64>, p: &GodecParams, tol: f64) {
    let res = godec(x.as_ref(), p, Par::Seq).unwrap();
    let (l, s, rmse) = literal_godec(x, p);
    assert_eq!(res.rmse.len(), rmse.len(), "iteration count");
    for (a, b) in res.rmse.iter().zip(&rmse) {
        assert!((a - b).abs() <= tol * res.x_norm, "rmse {a} vs {b}");
    }
    let ld = res.low_rank.to_dense(Par::Seq);
    let sd = res.sparse.to_dense();
    let dl = (&ld - &l).norm_max();
    let ds = (&sd - &s).norm_max();
    let xmax = x.norm_max();
    eprintln!("vs literal: max|ΔL| {dl:.2e} max|ΔS| {ds:.2e} (max|X| {xmax:.2e})");
    assert!(dl <= tol * xmax && ds <= tol * xmax);
    let support_a: Vec<_> = res.sparse.iter().map(|(i, j, _)| (i, j)).collect();
    let mut support_b: Vec<_> = Vec::new();
    for j in 0..s.ncols() {
        for i in 0..s.nrows() {
            if s[(i, j)] != 0.0 {
                support_b.push((i, j));
            }
        }
    }
    assert_eq!(support_a, support_b, "same support");
}

#[test]
fn matches_literal_port_with_same_draws() {
    // Tall, wide, power scheme, SVD step; a wide matrix with zero rows (like feature data).
    let (x, _, _, k) = synthetic(120, 90, 4, 0.05, 1e-2, 7);
    let mut p = GodecParams::new(4, k);
    p.iter_max = 15;
    compare_with_literal(&x, &p, 1e-9);
    let xt = x.transpose().to_owned();
    compare_with_literal(&xt, &p, 1e-9);
    p.power = 2;
    compare_with_literal(&x, &p, 1e-9);
    p.power = 0;
    p.lowrank = LowRankStep::Svd;
    compare_with_literal(&x, &p, 1e-9);
    // Rank above the fused kernel's limit (blocked GEMM path).
    let (x12, _, _, k12) = synthetic(150, 60, 12, 0.05, 1e-2, 9);
    let mut p = GodecParams::new(12, k12);
    p.iter_max = 10;
    compare_with_literal(&x12, &p, 1e-9);
    // Wide, no zero row, #rows not a multiple of 4, rank above the fused kernel's limit: the
    // blocked GEMM path on X's own (unpadded) columns.
    let (x81, _, _, k81) = synthetic(81, 700, 12, 0.05, 1e-2, 10);
    let mut p = GodecParams::new(12, k81);
    p.iter_max = 10;
    compare_with_literal(&x81, &p, 1e-9);

    let (w, _, _, _) = synthetic(30, 400, 3, 0.03, 1e-2, 8);
    let mut wz = w.clone();
    for i in [0usize, 7, 8, 29] {
        for j in 0..wz.ncols() {
            wz[(i, j)] = 0.0;
        }
    }
    let mut p = GodecParams::new(3, 300);
    p.iter_max = 20;
    compare_with_literal(&wz, &p, 1e-9);
}

#[test]
fn orientation_and_zero_rows() {
    let (x, _, _, k) = synthetic(60, 300, 3, 0.05, 1e-3, 3);
    let p = GodecParams::new(3, k);
    let a = godec(x.as_ref(), &p, Par::Seq).unwrap();
    let xt = x.transpose().to_owned();
    let b = godec(xt.as_ref(), &p, Par::Seq).unwrap();
    // The same working matrix: results are exact transposes.
    assert_eq!(a.rmse, b.rmse);
    let at: Vec<_> = a.sparse.iter().map(|(i, j, v)| (j, i, v)).collect();
    let mut bt: Vec<_> = b.sparse.iter().collect();
    bt.sort_by_key(|e| (e.0, e.1));
    let mut at2 = at.clone();
    at2.sort_by_key(|e| (e.0, e.1));
    assert_eq!(at2, bt);
    let la = a.low_rank.to_dense(Par::Seq);
    let lb = b.low_rank.to_dense(Par::Seq);
    assert_eq!(la.transpose().to_owned(), lb);

    // Zero rows stay zero in L and S.
    let mut xz = x.clone();
    for j in 0..xz.ncols() {
        xz[(5, j)] = 0.0;
        xz[(40, j)] = 0.0;
    }
    let z = godec(xz.as_ref(), &p, Par::Seq).unwrap();
    let lz = z.low_rank.to_dense(Par::Seq);
    for j in 0..xz.ncols() {
        assert_eq!(lz[(5, j)], 0.0);
        assert_eq!(lz[(40, j)], 0.0);
    }
    assert!(z.sparse.iter().all(|(i, _, _)| i != 5 && i != 40));
}

#[test]
fn edge_cases_and_bad_input() {
    let (x, _, _, _) = synthetic(20, 50, 2, 0.05, 0.0, 4);
    // card 0: pure repeated BRP; card ≥ all entries: S = everything nonzero of the residual.
    let r0 = godec(x.as_ref(), &GodecParams::new(2, 0), Par::Seq).unwrap();
    assert_eq!(r0.sparse.nnz(), 0);
    let rall = godec(x.as_ref(), &GodecParams::new(2, 20 * 50 + 7), Par::Seq).unwrap();
    assert!(rall.rmse.last().unwrap() < &1e-3);
    // rank = min(rows, cols): L = X.
    let rfull = godec(x.as_ref(), &GodecParams::new(20, 10), Par::Seq).unwrap();
    let lf = rfull.low_rank.to_dense(Par::Seq);
    assert!((&lf - &x).norm_max() < 1e-10 * x.norm_max());
    // X = 0.
    let z = Mat::<f64>::zeros(10, 30);
    let rz = godec(z.as_ref(), &GodecParams::new(2, 5), Par::Seq).unwrap();
    assert_eq!(rz.sparse.nnz(), 0);
    assert_eq!(rz.low_rank.to_dense(Par::Seq), z);
    // Errors, never panics.
    assert!(godec(x.as_ref(), &GodecParams::new(0, 5), Par::Seq).is_err());
    assert!(godec(x.as_ref(), &GodecParams::new(21, 5), Par::Seq).is_err());
    let mut bad = x.clone();
    bad[(3, 4)] = f64::NAN;
    let e = godec(bad.as_ref(), &GodecParams::new(2, 5), Par::Seq).unwrap_err();
    assert_eq!(e.exit_code(), 3);
    bad[(3, 4)] = f64::INFINITY;
    assert!(godec(bad.as_ref(), &GodecParams::new(2, 5), Par::Seq).is_err());
    let empty = Mat::<f64>::zeros(0, 5);
    assert!(godec(empty.as_ref(), &GodecParams::new(1, 5), Par::Seq).is_err());
    let mut p = GodecParams::new(2, 5);
    p.error_bound = f64::NAN;
    assert!(godec(x.as_ref(), &p, Par::Seq).is_err());
    for tol in [f64::NAN, -0.1, 1.0] {
        let mut p = GodecParams::new(2, 5);
        p.stall_window = 10;
        p.stall_tol = tol;
        assert_eq!(godec(x.as_ref(), &p, Par::Seq).unwrap_err().exit_code(), 2);
    }
    // Ties: a matrix of many equal entries is handled and deterministic.
    let tie = Mat::<f64>::from_fn(8, 40, |i, j| ((i + j) % 3) as f64);
    let t1 = godec(tie.as_ref(), &GodecParams::new(1, 17), Par::Seq).unwrap();
    let t2 = godec(tie.as_ref(), &GodecParams::new(1, 17), Par::rayon(2)).unwrap();
    assert!(same_result(&t1, &t2));
    assert!(t1.sparse.nnz() <= 17);
}

/// Saliency (Eq. 7) from the sparse part agrees with the dense formula.
#[test]
fn saliency_of_sparse_part() {
    let (x, _, _, _) = synthetic(30, 200, 3, 0.05, 1e-3, 5);
    let res = godec(x.as_ref(), &GodecParams::new(3, 500), Par::Seq).unwrap();
    let a = saliency_from_sparse(&res.sparse).unwrap();
    let b = saliency_from_dense(res.sparse.to_dense().as_ref()).unwrap();
    assert_eq!(a.len(), 100);
    for (u, v) in a.iter().zip(&b) {
        assert!((u - v).abs() <= 1e-12 * v.abs().max(1.0));
    }
}

fn read_npy_f64(path: &Path) -> (Vec<usize>, Vec<f64>) {
    meshsal::io::npy::read_npy(path).unwrap()
}

/// The oracle's exact-SVD GoDec (`lowrank='svd'`, rank 3, card 250) on a real-feature-like
/// 49 × 100 matrix generated by `tests/fixtures/godec_oracle/make.py`: same rmse trajectory and
/// the same S.
#[test]
fn matches_oracle_svd_fixture() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/godec_oracle");
    let (shape, xv) = read_npy_f64(&dir.join("x.npy"));
    let (m, n) = (shape[0], shape[1]);
    let x = Mat::from_fn(m, n, |i, j| xv[i * n + j]);
    let (_, idx) = read_npy_f64(&dir.join("s_idx.npy"));
    let (_, sval) = read_npy_f64(&dir.join("s_val.npy"));
    let (_, rmse) = read_npy_f64(&dir.join("rmse.npy"));
    let mut p = GodecParams::new(3, 250);
    p.lowrank = LowRankStep::Svd;
    let res = godec(x.as_ref(), &p, Par::Seq).unwrap();
    assert_eq!(res.iterations, rmse.len());
    let mut worst = 0.0f64;
    for (a, b) in res.rmse.iter().zip(&rmse) {
        worst = worst.max((a - b).abs() / b);
    }
    eprintln!("oracle fixture: max relative rmse difference {worst:.2e}");
    assert!(worst <= 1e-8);
    let sd = res.sparse.to_dense();
    let mut so = Mat::<f64>::zeros(m, n);
    for (&i, &v) in idx.iter().zip(&sval) {
        let i = i as usize;
        so[(i / n, i % n)] = v;
    }
    let supp_a: Vec<_> = res.sparse.iter().map(|(i, j, _)| (i, j)).collect();
    let mut supp_b = Vec::new();
    for j in 0..n {
        for i in 0..m {
            if so[(i, j)] != 0.0 {
                supp_b.push((i, j));
            }
        }
    }
    assert_eq!(supp_a, supp_b);
    assert!((&sd - &so).norm_max() <= 1e-8 * x.norm_max());
}
