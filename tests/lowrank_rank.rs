//! The automatic rank estimate (§5.1, Eq. 9) and its numerical-rank guard: the suppression
//! count on known barycentres, the estimate on well-separated clusters (exact, for every seed)
//! and on unions of lines (what it returns and why), the guard, invariance under a column
//! permutation (synthetic feature-like data, and the shared max-planck features when present),
//! and the numerical rank's tolerance.

use meshsal::linalg::{Mat, Par, dense};
use meshsal::lowrank::rank::{RankParams, estimate_rank, numerical_rank, suppression_count};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    StandardNormal.sample(rng)
}

/// `r` clusters of `per` columns in R^d, centres N(0, I), spread `sigma`.
fn clusters(r: usize, per: usize, d: usize, sigma: f64, seed: u64) -> Mat<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let c = Mat::<f64>::from_fn(d, r, |_, _| gauss(&mut rng));
    Mat::<f64>::from_fn(d, r * per, |i, j| c[(i, j % r)] + sigma * gauss(&mut rng))
}

fn permuted(x: &Mat<f64>, seed: u64) -> Mat<f64> {
    let n = x.ncols();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut perm: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        perm.swap(i, (rng.random::<u64>() as usize) % (i + 1));
    }
    Mat::from_fn(x.nrows(), n, |i, j| x[(i, perm[j])])
}

fn three_groups(spacing: f64) -> Mat<f64> {
    // Three groups of four barycentres `spacing` apart; the groups are √2 apart.
    let mut cols = Vec::new();
    for g in 0..3 {
        for m in 0..4 {
            let mut v = vec![0.0; 3];
            v[g] = 1.0;
            v[(g + 1) % 3] = spacing * m as f64;
            cols.push(v);
        }
    }
    Mat::from_fn(3, cols.len(), |i, j| cols[j][i])
}

#[test]
fn suppression_count_on_known_barycentres() {
    let q = vec![1.0 / 12.0; 12];
    // Tight groups: one suppression removes a group.
    let tight = three_groups(1e-4);
    assert_eq!(suppression_count(tight.as_ref(), &q, 0.1, 1e-3), 3);
    // Groups spread over 0.02 (scaled): a Gaussian of equal height leaves residues
    // (1 − e^{−d²/2δ²})·Q of up to 2% of Q — above the 1e-3 stop level — so each group takes
    // two steps. This is Eq. 9 taken literally.
    let loose = three_groups(1e-2);
    assert_eq!(suppression_count(loose.as_ref(), &q, 0.1, 1e-3), 6);
    // δ large: one step suppresses everything.
    assert_eq!(suppression_count(tight.as_ref(), &q, 100.0, 1e-3), 1);
    // δ tiny: every barycentre is its own peak.
    assert_eq!(suppression_count(tight.as_ref(), &q, 1e-7, 1e-3), 12);
    // One barycentre.
    let one = Mat::<f64>::zeros(3, 1);
    assert_eq!(suppression_count(one.as_ref(), &[1.0], 0.1, 1e-3), 1);
}

/// r well-separated clusters (spread 1% of the centre scale): K = 50 k-means splits each into
/// ~50/r barycentres that lie far within δ of each other after scaling, so one suppression
/// removes a whole cluster and the estimate is exactly r — for every seed.
#[test]
fn well_separated_clusters_give_their_number_for_every_seed() {
    for r in [2usize, 3, 5, 8] {
        let x = clusters(r, 400, 20, 0.01, r as u64);
        for seed in 0..3u64 {
            let p = RankParams {
                seed,
                ..RankParams::default()
            };
            let rep = estimate_rank(x.as_ref(), &p, Par::Seq).unwrap();
            assert_eq!(rep.raw, r, "r = {r}, seed {seed}");
            assert_eq!(rep.rank, r);
            assert!(!rep.guarded);
            assert_eq!(rep.numerical_rank, 20);
            let qs: f64 = rep.populations.iter().sum();
            assert!((qs - 1.0).abs() < 1e-12);
        }
    }
}

/// A union of r lines through the origin: k-means spreads its barycentres along each line, and
/// after scaling δ = 0.1 covers only a stretch of it, so Eq. 9 counts several peaks per line
/// (raw ≈ 4–8 per line here) — more than the subspace dimension r. The guard then caps the
/// estimate at r − 1 (the numerical rank is r), which is what GoDec can use.
#[test]
fn union_of_lines_is_overcounted_and_capped_by_the_guard() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for r in [2usize, 3, 5] {
        let u = Mat::<f64>::from_fn(20, r, |_, _| gauss(&mut rng));
        let per = 600;
        let x = Mat::<f64>::from_fn(20, r * per, |i, j| {
            let a = (j / r) as f64 / per as f64 * 2.0 - 1.0;
            u[(i, j % r)] * a
        });
        let rep = estimate_rank(x.as_ref(), &RankParams::default(), Par::Seq).unwrap();
        eprintln!(
            "lines r={r}: raw {} rank {} numerical {}",
            rep.raw, rep.rank, rep.numerical_rank
        );
        assert_eq!(rep.numerical_rank, r);
        assert!(rep.raw > r);
        assert_eq!(rep.rank, (r - 1).max(1));
        assert!(rep.guarded);
    }
}

/// Six well-separated clusters inside a 3-dimensional subspace of R^10: Eq. 9 counts 6, the
/// numerical rank is 3, so the guard returns 2.
#[test]
fn guard_caps_below_the_numerical_rank() {
    let base = clusters(6, 300, 3, 0.01, 21);
    let mut rng = ChaCha8Rng::seed_from_u64(22);
    let embed = dense::thin_q(Mat::<f64>::from_fn(10, 3, |_, _| gauss(&mut rng)).as_ref());
    let x = dense::mul(embed.as_ref(), base.as_ref(), Par::Seq);
    let rep = estimate_rank(x.as_ref(), &RankParams::default(), Par::Seq).unwrap();
    assert_eq!(rep.raw, 6);
    assert_eq!(rep.numerical_rank, 3);
    assert_eq!(rep.rank, 2);
    assert!(rep.guarded);
    assert_eq!(rep.singular_values.len(), 10);
}

/// Feature-like data (overlapping clusters of varied size and spread, a few zero rows): the
/// estimate — raw count, populations, inertia — is bit-identical after permuting the columns.
#[test]
fn invariant_under_a_column_permutation() {
    let mut rng = ChaCha8Rng::seed_from_u64(31);
    let (d, n) = (30, 4000);
    let centres = Mat::<f64>::from_fn(d, 12, |_, _| gauss(&mut rng));
    let x = Mat::<f64>::from_fn(d, n, |i, j| {
        if i % 7 == 3 {
            return 0.0;
        }
        let g = (j * 7919) % 12;
        let spread = 0.05 + 0.05 * (g % 4) as f64;
        centres[(i, g)] + spread * gauss(&mut rng)
    });
    let xp = permuted(&x, 32);
    let p = RankParams::default();
    let a = estimate_rank(x.as_ref(), &p, Par::Seq).unwrap();
    let b = estimate_rank(xp.as_ref(), &p, Par::rayon(2)).unwrap();
    eprintln!(
        "feature-like: raw {} rank {} numerical {}",
        a.raw, a.rank, a.numerical_rank
    );
    assert_eq!(a.raw, b.raw);
    assert_eq!(a.rank, b.rank);
    assert_eq!(a.inertia.to_bits(), b.inertia.to_bits());
    assert_eq!(a.populations, b.populations);
}

fn read_npy(path: &std::path::Path) -> (Vec<usize>, Vec<f64>) {
    meshsal::io::npy::read_npy(path).unwrap()
}

/// The real features of max-planck (the oracle's reference, all 5,272 vertices): the local and
/// global subspaces permuted give the same estimate; the local estimate is the oracle's 2; the
/// global raw estimate sits just below the numerical rank (the oracle got 38 with one k-means
/// start) and the guarded rank is below it.
#[test]
fn real_features_permutation_invariant() {
    let Some(_) = meshsal::testdata::shared_or_skip("real_features_permutation_invariant") else {
        return;
    };
    let dir = meshsal::testdata::reference_dir("max-planck").unwrap();
    let (sh, h) = read_npy(&dir.join("features_h.npy"));
    let (_, l) = read_npy(&dir.join("features_l.npy"));
    let (n, f) = (sh[0], sh[1]);
    let x = Mat::from_fn(f, 2 * n, |r, c| {
        let i = c / 2;
        if c % 2 == 0 {
            h[i * f + r]
        } else {
            l[i * f + r]
        }
    });
    let local = Mat::from_fn(81, 2 * n, |r, c| x[(r, c)]);
    let global = Mat::from_fn(80, 2 * n, |r, c| x[(81 + r, c)]);
    let p = RankParams::default();
    for (name, m) in [("local", &local), ("global", &global)] {
        let a = estimate_rank(m.as_ref(), &p, Par::Seq).unwrap();
        let b = estimate_rank(permuted(m, 5).as_ref(), &p, Par::Seq).unwrap();
        eprintln!(
            "max-planck {name}: raw {} rank {} numerical {} inertia {:.4}",
            a.raw, a.rank, a.numerical_rank, a.inertia
        );
        assert_eq!(a.raw, b.raw);
        assert_eq!(a.inertia.to_bits(), b.inertia.to_bits());
        assert!(a.rank < a.numerical_rank);
        if name == "local" {
            assert_eq!(a.raw, 2);
        } else {
            assert!(
                a.raw >= 30 && a.raw <= a.numerical_rank,
                "global raw {}",
                a.raw
            );
        }
    }
}

#[test]
fn numerical_rank_tolerance() {
    // Singular values 1, 1e-3, 1e-8, 1e-12 (and exact zeros): counted above rtol · σ1.
    let mut rng = ChaCha8Rng::seed_from_u64(41);
    let u = dense::thin_q(Mat::<f64>::from_fn(8, 4, |_, _| gauss(&mut rng)).as_ref());
    let v = dense::thin_q(Mat::<f64>::from_fn(500, 4, |_, _| gauss(&mut rng)).as_ref());
    let s = [1.0, 1e-3, 1e-8, 1e-12];
    let x = Mat::from_fn(8, 500, |i, j| {
        (0..4).map(|k| u[(i, k)] * s[k] * v[(j, k)]).sum::<f64>()
    });
    let (r10, sv) = numerical_rank(x.as_ref(), 1e-10, Par::Seq).unwrap();
    assert_eq!(r10, 3);
    assert!(
        (sv[2] / 1e-8 - 1.0).abs() < 1e-5,
        "TSQR resolves σ = 1e-8 (Gram would not)"
    );
    assert_eq!(numerical_rank(x.as_ref(), 1e-5, Par::Seq).unwrap().0, 2);
    assert_eq!(numerical_rank(x.as_ref(), 1e-14, Par::Seq).unwrap().0, 4);
    let z = Mat::<f64>::zeros(5, 7);
    assert_eq!(numerical_rank(z.as_ref(), 1e-10, Par::Seq).unwrap().0, 0);
    let mut bad = x.clone();
    bad[(0, 0)] = f64::NAN;
    assert!(numerical_rank(bad.as_ref(), 1e-10, Par::Seq).is_err());
    assert!(
        estimate_rank(
            Mat::<f64>::zeros(3, 0).as_ref(),
            &RankParams::default(),
            Par::Seq
        )
        .is_err()
    );
}
