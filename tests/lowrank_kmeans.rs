//! k-means (for the rank estimate of §5.1): recovery of well-separated blobs, determinism
//! (seed and thread count), exact invariance under a permutation of the points, duplicate and
//! identical points, the subsample-then-refine mode, bad input, and that the bounded Lloyd
//! iterations give exactly the result of the exhaustive (plain Lloyd) reference.

use meshsal::linalg::{Mat, Par};
use meshsal::lowrank::kmeans::{KMeansParams, KMeansResult, kmeans};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// `k` Gaussian blobs of `per` points in `d` dimensions, sd `sigma`, centres N(0, 25·I).
fn blobs(
    k: usize,
    per: usize,
    d: usize,
    sigma: f64,
    seed: u64,
) -> (Mat<f64>, Vec<usize>, Mat<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let centres = Mat::<f64>::from_fn(d, k, |_, _| {
        let g: f64 = StandardNormal.sample(&mut rng);
        5.0 * g
    });
    let n = k * per;
    let truth: Vec<usize> = (0..n).map(|j| j % k).collect();
    let x = Mat::<f64>::from_fn(d, n, |i, j| {
        let g: f64 = StandardNormal.sample(&mut rng);
        centres[(i, truth[j])] + sigma * g
    });
    (x, truth, centres)
}

fn identical(a: &KMeansResult, b: &KMeansResult) -> bool {
    a.centers == b.centers && a.labels == b.labels && a.inertia.to_bits() == b.inertia.to_bits()
}

#[test]
fn recovers_well_separated_blobs() {
    let (x, truth, centres) = blobs(4, 500, 10, 0.1, 1);
    let res = kmeans(x.as_ref(), &KMeansParams::new(4), Par::Seq).unwrap();
    assert_eq!(res.centers.ncols(), 4);
    assert_eq!(res.counts, vec![500; 4]);
    // Every found cluster is one true blob, and its centre is that blob's mean.
    for c in 0..4 {
        let members: Vec<usize> = (0..x.ncols()).filter(|&j| res.labels[j] == c).collect();
        let g = truth[members[0]];
        assert!(
            members.iter().all(|&j| truth[j] == g),
            "cluster {c} is pure"
        );
        let err: f64 = (0..10)
            .map(|i| (res.centers[(i, c)] - centres[(i, g)]).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(err < 0.05, "centre error {err}");
    }
    // Inertia ≈ n·d·σ².
    let expect = 2000.0 * 10.0 * 0.01;
    assert!(
        (res.inertia / expect - 1.0).abs() < 0.1,
        "inertia {}",
        res.inertia
    );
}

#[test]
fn deterministic_for_seed_and_threads() {
    let (x, _, _) = blobs(6, 300, 8, 0.5, 2);
    let mut p = KMeansParams::new(10);
    p.restarts = 4;
    let a = kmeans(x.as_ref(), &p, Par::Seq).unwrap();
    let b = kmeans(x.as_ref(), &p, Par::Seq).unwrap();
    let c = kmeans(x.as_ref(), &p, Par::rayon(2)).unwrap();
    assert!(identical(&a, &b));
    assert!(identical(&a, &c), "thread count must not matter");
    p.seed = 9;
    let d = kmeans(x.as_ref(), &p, Par::Seq).unwrap();
    assert!(d.inertia.is_finite());
}

#[test]
fn exactly_invariant_under_a_permutation_of_the_points() {
    let (x, _, _) = blobs(5, 400, 12, 1.5, 3);
    let n = x.ncols();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let mut perm: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        let j = (rng.random::<u64>() as usize) % (i + 1);
        perm.swap(i, j);
    }
    let xp = Mat::from_fn(x.nrows(), n, |i, j| x[(i, perm[j])]);
    let mut p = KMeansParams::new(20);
    p.restarts = 3;
    for sample in [None, Some(700)] {
        p.sample = sample;
        let a = kmeans(x.as_ref(), &p, Par::Seq).unwrap();
        let b = kmeans(xp.as_ref(), &p, Par::Seq).unwrap();
        assert_eq!(
            a.inertia.to_bits(),
            b.inertia.to_bits(),
            "sample {sample:?}"
        );
        assert_eq!(a.centers, b.centers);
        for (j, &pj) in perm.iter().enumerate() {
            assert_eq!(b.labels[j], a.labels[pj]);
        }
    }
}

#[test]
fn duplicates_identical_points_and_k_above_distinct() {
    // 5 distinct points, 20 copies each, k = 8 → 5 clusters, inertia 0.
    let base = Mat::<f64>::from_fn(3, 5, |i, j| (i * 7 + j * 3) as f64);
    let x = Mat::from_fn(3, 100, |i, j| base[(i, j % 5)]);
    let res = kmeans(x.as_ref(), &KMeansParams::new(8), Par::Seq).unwrap();
    assert_eq!(res.centers.ncols(), 5);
    assert_eq!(res.counts, vec![20; 5]);
    assert_eq!(res.inertia, 0.0);
    // All points identical.
    let same = Mat::<f64>::from_fn(4, 50, |i, _| i as f64 - 1.5);
    let res = kmeans(same.as_ref(), &KMeansParams::new(3), Par::Seq).unwrap();
    assert_eq!(res.centers.ncols(), 1);
    assert_eq!(res.counts, vec![50]);
    assert_eq!(res.inertia, 0.0);
    // k = number of points.
    let few = Mat::<f64>::from_fn(2, 4, |i, j| (i + 3 * j) as f64);
    let res = kmeans(few.as_ref(), &KMeansParams::new(4), Par::Seq).unwrap();
    assert_eq!(res.counts, vec![1; 4]);
    assert_eq!(res.inertia, 0.0);
}

#[test]
fn subsample_then_refine_matches_full_on_blobs() {
    let (x, _, _) = blobs(3, 2000, 6, 0.2, 5);
    let mut p = KMeansParams::new(3);
    let full = kmeans(x.as_ref(), &p, Par::Seq).unwrap();
    p.sample = Some(500);
    let sampled = kmeans(x.as_ref(), &p, Par::Seq).unwrap();
    assert!((sampled.inertia / full.inertia - 1.0).abs() < 1e-9);
    assert_eq!(sampled.counts.iter().sum::<usize>(), 6000);
}

/// Bounded and exhaustive runs: identical centres, labels, counts, inertia (bits), iterations
/// and winning restart, with one and two threads.
fn assert_bounds_exact(x: &Mat<f64>, p: &KMeansParams, what: &str) {
    let mut pe = p.clone();
    pe.exhaustive = true;
    let reference = kmeans(x.as_ref(), &pe, Par::Seq).unwrap();
    for par in [Par::Seq, Par::rayon(2)] {
        let b = kmeans(x.as_ref(), p, par).unwrap();
        assert!(
            identical(&b, &reference),
            "{what} {par:?}: bounded != exhaustive"
        );
        assert_eq!(b.counts, reference.counts, "{what}");
        assert_eq!(b.iterations, reference.iterations, "{what}");
        assert_eq!(b.best_restart, reference.best_restart, "{what}");
    }
}

#[test]
fn bounded_lloyd_is_exactly_the_exhaustive_reference() {
    // Random: overlapping blobs (many iterations, many near-boundary points); k above 64
    // (several words of candidate masks); 13 dimensions (odd tails); more points than one
    // chunk of the parallel pass; with and without the subsample.
    let (x, _, _) = blobs(12, 450, 13, 3.0, 11);
    for (k, sample) in [(20, None), (70, None), (50, Some(1500))] {
        let mut p = KMeansParams::new(k);
        p.restarts = 3;
        p.tol = 0.0;
        p.sample = sample;
        assert_bounds_exact(&x, &p, &format!("random k {k} sample {sample:?}"));
    }
    // Tie-heavy: points on a small integer grid, each repeated, so that many points are
    // exactly equidistant from two centres and clusters empty out and get re-seeded.
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let grid = Mat::<f64>::from_fn(4, 3000, |_, _| (rng.random::<u64>() % 3) as f64);
    for k in [7, 30, 81] {
        let mut p = KMeansParams::new(k);
        p.restarts = 2;
        p.tol = 0.0;
        assert_bounds_exact(&grid, &p, &format!("grid k {k}"));
    }
    // Symmetric: the 16 vertices of a 4-cube, 40 copies each, and its centre.
    let cube = Mat::<f64>::from_fn(4, 641, |i, j| {
        if j == 640 {
            0.0
        } else if (j % 16) >> i & 1 == 1 {
            1.0
        } else {
            -1.0
        }
    });
    for k in [2, 5, 9] {
        let mut p = KMeansParams::new(k);
        p.restarts = 4;
        p.tol = 0.0;
        assert_bounds_exact(&cube, &p, &format!("cube k {k}"));
    }
}

#[test]
fn bad_input_is_an_error() {
    let x = Mat::<f64>::zeros(3, 10);
    assert!(kmeans(x.as_ref(), &KMeansParams::new(0), Par::Seq).is_err());
    let e = Mat::<f64>::zeros(3, 0);
    assert!(kmeans(e.as_ref(), &KMeansParams::new(2), Par::Seq).is_err());
    let mut nan = Mat::<f64>::zeros(3, 10);
    nan[(1, 4)] = f64::NAN;
    assert_eq!(
        kmeans(nan.as_ref(), &KMeansParams::new(2), Par::Seq)
            .unwrap_err()
            .exit_code(),
        3
    );
    let mut p = KMeansParams::new(2);
    p.restarts = 0;
    assert!(kmeans(x.as_ref(), &p, Par::Seq).is_err());
}
