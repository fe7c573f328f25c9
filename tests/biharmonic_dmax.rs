//! The biharmonic embedding (Eq. 2): construction from eigenpairs, block distances, and the
//! exact Dmax against brute force on synthetic embeddings of many sizes.

use meshsal::ErrorKind;
use meshsal::biharmonic::{Embedding, Tiling};
use meshsal::linalg::{Mat, Par};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// n points in `dim` dimensions, coordinate k scaled by 1/(k+1) like a biharmonic embedding
/// (1/λ_k decays), plus a few clusters so that the diameter is not trivially at the extremes.
fn synthetic(n: usize, dim: usize, seed: u64) -> Embedding {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut rows = vec![0.0; n * dim];
    for i in 0..n {
        let cluster = (i % 5) as f64;
        for k in 0..dim {
            let x: f64 = rng.random_range(-1.0..1.0);
            rows[i * dim + k] = (x + if k < 3 { cluster * 0.3 } else { 0.0 }) / (k + 1) as f64;
        }
    }
    Embedding::from_rows(n, dim, rows)
}

fn brute_dmax(e: &Embedding) -> f64 {
    let mut best = 0.0f64;
    for i in 0..e.n() {
        for j in i + 1..e.n() {
            best = best.max(e.distance(i, j));
        }
    }
    best
}

#[test]
fn dmax_is_exact_on_many_sizes() {
    for &(n, dim, seed) in &[
        (1usize, 5usize, 1u64),
        (2, 5, 2),
        (3, 1, 3),
        (255, 12, 4),
        (256, 12, 5),
        (257, 12, 6),
        (1000, 40, 7),
        (3001, 60, 8),
    ] {
        let e = synthetic(n, dim, seed);
        let brute = brute_dmax(&e);
        for par in [Par::Seq, Par::rayon(2)] {
            let rep = e.dmax_report(par);
            assert!(
                (rep.dmax - brute).abs() <= 1e-12 * brute.max(1e-300),
                "n={n}: dmax {} brute {brute}",
                rep.dmax
            );
            if n >= 2 {
                let (i, j) = rep.pair;
                assert!(i < j && j < n);
                assert_eq!(e.distance(i, j), rep.dmax);
            }
            assert!(rep.sweep_bound <= rep.dmax);
            assert!(rep.tile_pairs_evaluated <= rep.tile_pairs);
        }
    }
}

#[test]
fn dmax_branch_and_bound_skips_most_tile_pairs() {
    let e = synthetic(6000, 30, 11);
    let rep = e.dmax_report(Par::Seq);
    assert!((rep.dmax - brute_dmax(&e)).abs() <= 1e-12 * rep.dmax);
    assert!(rep.tile_pairs > 200);
    assert!(
        rep.tile_pairs_evaluated * 2 < rep.tile_pairs,
        "evaluated {} of {}",
        rep.tile_pairs_evaluated,
        rep.tile_pairs
    );
}

#[test]
fn block_distances_match_direct_differences() {
    let e = synthetic(700, 25, 3);
    let dmax = brute_dmax(&e);
    let src = [0usize, 5, 699, 350];
    for par in [Par::Seq, Par::rayon(2)] {
        let b = e.block_distances(&src, par);
        assert_eq!((b.nrows(), b.ncols()), (4, 700));
        for (r, &s) in src.iter().enumerate() {
            let d = e.distance_from(s);
            assert_eq!(b[(r, s)], 0.0, "own entry");
            assert_eq!(d[s], 0.0);
            for j in 0..700 {
                assert!((b[(r, j)] - d[j]).abs() <= 1e-12 * dmax, "({s},{j})");
            }
        }
    }
}

#[test]
fn embedding_from_eigenpairs_skips_the_constant_mode() {
    let n = 6;
    let lam = [1e-14, 2.0, 4.0, 8.0];
    let phi = Mat::from_fn(n, 4, |i, k| ((i + 1) * (k + 2)) as f64 * 0.1);
    let e = Embedding::new(&lam, phi.as_ref()).unwrap();
    assert_eq!((e.n(), e.dim()), (6, 3));
    for i in 0..n {
        for k in 1..4 {
            assert_eq!(e.row(i)[k - 1], phi[(i, k)] / lam[k]);
        }
        let q: f64 = e.row(i).iter().map(|x| x * x).sum();
        assert!((e.sq_norms()[i] - q).abs() <= 1e-15 * q);
    }
    // D(i,j)² = Σ_k (φ_k(i) − φ_k(j))² / λ_k², k ≥ 2 (Eq. 2)
    let d2: f64 = (1..4)
        .map(|k| ((phi[(1, k)] - phi[(4, k)]) / lam[k]).powi(2))
        .sum();
    assert!((e.distance(1, 4) - d2.sqrt()).abs() < 1e-15);
}

#[test]
fn embedding_rejects_bad_spectra() {
    let phi = Mat::from_fn(5, 3, |i, k| (i + k) as f64);
    let bad: [&[f64]; 4] = [
        &[0.0, 1.0],           // too few values
        &[0.0, 0.0, 1.0],      // a zero eigenvalue beyond the first
        &[0.0, -1.0, 1.0],     // negative
        &[0.0, f64::NAN, 1.0], // NaN
    ];
    for v in bad {
        let e = Embedding::new(v, phi.as_ref()).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Numerical, "{v:?}: {e}");
    }
    let one = Mat::from_fn(5, 1, |_, _| 1.0);
    assert!(Embedding::new(&[0.0], one.as_ref()).is_err());
    let mut nan = phi.clone();
    nan[(2, 1)] = f64::INFINITY;
    assert!(Embedding::new(&[0.0, 1.0, 2.0], nan.as_ref()).is_err());
}

#[test]
fn tiling_is_a_permutation_into_full_tiles() {
    let e = synthetic(1000, 10, 9);
    let t = Tiling::new(&e, 256, 8);
    assert_eq!(t.n_tiles(), 4);
    let mut seen = vec![false; 1000];
    for (new, &old) in t.perm().iter().enumerate() {
        assert!(!seen[old]);
        seen[old] = true;
        assert_eq!(t.inv()[old], new);
    }
    for k in 0..3 {
        assert_eq!(t.range(k).len(), 256);
    }
    assert_eq!(t.range(3).len(), 1000 - 768);
    // deterministic
    assert_eq!(Tiling::new(&e, 256, 8).perm(), t.perm());
}

/// Sum over the groups of `group` consecutive new indices of the squared diagonal of their box
/// on the first `k` coordinates.
fn group_box_sq_diagonals(e: &Embedding, t: &Tiling, group: usize, k: usize) -> f64 {
    t.perm()
        .chunks(group)
        .map(|g| {
            (0..k)
                .map(|q| {
                    let (lo, hi) = g.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |m, &v| {
                        (m.0.min(e.row(v)[q]), m.1.max(e.row(v)[q]))
                    });
                    (hi - lo) * (hi - lo)
                })
                .sum::<f64>()
        })
        .sum()
}

#[test]
fn nested_tiling_keeps_the_tiles_and_makes_compact_groups() {
    let e = synthetic(1000, 10, 9);
    let flat = Tiling::new(&e, 256, 8);
    let nested = Tiling::nested(&e, 256, 32, 8);
    assert_eq!(nested.n_tiles(), flat.n_tiles());
    for t in 0..flat.n_tiles() {
        let mut a = flat.perm()[flat.range(t)].to_vec();
        let mut b = nested.perm()[nested.range(t)].to_vec();
        a.sort_unstable();
        b.sort_unstable();
        assert_eq!(a, b, "tile {t} holds other vertices");
    }
    for (new, &old) in nested.perm().iter().enumerate() {
        assert_eq!(nested.inv()[old], new);
    }
    // the groups of 32 of the nested order are k-d cells: much smaller boxes than runs of 32
    // of the flat order (which are arbitrary subsets of their tile)
    let (sf, sn) = (
        group_box_sq_diagonals(&e, &flat, 32, 8),
        group_box_sq_diagonals(&e, &nested, 32, 8),
    );
    assert!(sn < 0.7 * sf, "nested {sn} flat {sf}");
    // group = tile is the flat tiling; deterministic
    assert_eq!(Tiling::nested(&e, 256, 256, 8).perm(), flat.perm());
    assert_eq!(Tiling::nested(&e, 256, 32, 8).perm(), nested.perm());
}
