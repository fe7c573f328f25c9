//! Spectrum stage benchmark: `cargo run --release --example bench_spectrum -- MESH [runs] [threads] [block]`.
//! Env knobs for experiments: BENCH_K (pairs, 200), LAG (the lagged step; NOLAG the unlagged
//! one, the default), RTOL (or `none`), CTOL, GUARDS.
//! `scripts/bench_spectrum_vs_scipy.py` runs it beside scipy `eigsh`.
use meshsal::Progress;
use meshsal::linalg::par_for_threads;
use meshsal::operators::{cotan_laplacian, mass_voronoi};
use meshsal::spectrum::{EigenSolver, EigsOptions};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = &args[1];
    let runs: usize = args.get(2).map_or(3, |s| s.parse().unwrap());
    let threads: usize = args.get(3).map_or(1, |s| s.parse().unwrap());
    let block: usize = args.get(4).map_or(4, |s| s.parse().unwrap());
    let k: usize = std::env::var("BENCH_K").map_or(200, |s| s.parse().unwrap());
    let mesh = meshsal::io::read_clean_mesh(std::path::Path::new(path))
        .unwrap()
        .mesh;
    let par = par_for_threads(threads);
    let mut opts = EigsOptions {
        block,
        lagged: std::env::var("LAG").is_ok() && std::env::var("NOLAG").is_err(),
        ..EigsOptions::default()
    };
    if let Ok(t) = std::env::var("RTOL") {
        opts.converge_residual = if t == "none" {
            None
        } else {
            Some(t.parse().unwrap())
        };
    }
    if let Ok(t) = std::env::var("CTOL") {
        opts.tol = t.parse().unwrap();
    }
    if let Ok(t) = std::env::var("GUARDS") {
        opts.converge_guards = t.parse().unwrap();
    }
    if let Some(f) = args.get(5) {
        opts.basis_factor = f.parse().unwrap();
    }
    if let Some(f) = args.get(6) {
        opts.keep_factor = f.parse().unwrap();
    }
    let solver = EigenSolver::with_options(opts, par);
    for _ in 0..runs {
        let t = Instant::now();
        let l = cotan_laplacian(&mesh);
        let mass = mass_voronoi(&mesh);
        let t_op = t.elapsed().as_secs_f64();
        let s = solver.eigs(&l, &mass, k, &Progress::hidden()).unwrap();
        let t_all = t.elapsed().as_secs_f64();
        let r = &s.report;
        println!(
            "n {} total {:.3} ops {:.3} eigs {:.3} | factor {:.3} solve {:.3} orth {:.3} rr {:.3} restart {:.3} extract {:.3} check {:.3} | matvec {} blocks {} rr-steps {} restarts {} 2nd {} fb {} res {:.1e} orth {:.1e} inertia {:?}",
            r.n,
            t_all,
            t_op,
            r.seconds.total,
            r.seconds.factor,
            r.seconds.solve,
            r.seconds.orthogonalize,
            r.seconds.rayleigh_ritz,
            r.seconds.restart,
            r.seconds.extract,
            r.seconds.check,
            r.n_matvec,
            r.n_blocks,
            r.n_rayleigh_ritz,
            r.restarts,
            r.n_second_pass,
            r.n_qr_fallback,
            r.max_rel_residual,
            r.orth_err,
            r.inertia_count
        );
    }
}
