//! Distance + contour stream benchmark (Table 1's Dist and Cont without the other stages):
//! `cargo run --release --example bench_stream -- MESH [runs] [threads] [cache]`.
//!
//! Builds the stream's inputs as `saliency()` does (cotan L, mixed-Voronoi M, 200 eigenpairs,
//! V^m, H on both levels, embedding, exact Dmax) — or reads them from `cache` when that file
//! exists (written on the first run), so repeated runs time the stream alone — then runs
//! `descriptor::features` `runs` times. Per run: wall seconds, the thread-seconds of the
//! distance part and of the contour part, and an FNV-1a hash of the feature bits (equal
//! hashes = bit-identical features), and the CPU seconds of the run (all threads; less
//! sensitive than wall time to other processes on a shared machine). Env `NOPRUNE=1` turns
//! the tile prune off.
use meshsal::biharmonic::Embedding;
use meshsal::descriptor::{StreamOptions, TwoLevel, features};
use meshsal::linalg::Par;
use meshsal::operators::{cotan_laplacian, mass_voronoi, mean_curvature};
use meshsal::shape_context::ShapeContextParams;
use meshsal::spectrum::{EigenSolver, lowfreq};
use meshsal::{Progress, TriMesh};
use std::io::{Read, Write};
use std::time::Instant;

/// The stream's inputs besides the mesh.
struct Inputs {
    low: Vec<[f64; 3]>,
    hh: Vec<f64>,
    hl: Vec<f64>,
    emb: Embedding,
    dmax: f64,
}

fn build(mesh: &TriMesh) -> Inputs {
    let n = mesh.n_vertices();
    let l = cotan_laplacian(mesh);
    let mass = mass_voronoi(mesh);
    let spec = EigenSolver::new(Par::Seq)
        .eigs(&l, &mass, 200.min(n - 1), &Progress::hidden())
        .expect("spectrum");
    let low = lowfreq(&spec, &mass, &mesh.vertices);
    let hh = mean_curvature(mesh, &l, &mass);
    let low_mesh = TriMesh::new(low, mesh.faces.clone());
    let (ll, ml) = (cotan_laplacian(&low_mesh), mass_voronoi(&low_mesh));
    let hl = mean_curvature(&low_mesh, &ll, &ml);
    let emb = Embedding::new(&spec.values, spec.vectors.as_ref()).expect("embedding");
    let dmax = emb.dmax(Par::Seq);
    Inputs {
        low: low_mesh.vertices,
        hh,
        hl,
        emb,
        dmax,
    }
}

fn save(path: &str, x: &Inputs) {
    let mut v: Vec<f64> = vec![x.emb.n() as f64, x.emb.dim() as f64, x.dmax];
    v.extend(x.low.iter().flatten());
    v.extend(&x.hh);
    v.extend(&x.hl);
    v.extend(x.emb.rows());
    let bytes: Vec<u8> = v.iter().flat_map(|f| f.to_le_bytes()).collect();
    std::fs::File::create(path)
        .and_then(|mut f| f.write_all(&bytes))
        .expect("write cache");
}

fn load(path: &str) -> Option<Inputs> {
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .ok()?
        .read_to_end(&mut bytes)
        .ok()?;
    let v: Vec<f64> = bytes
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect();
    let (n, dim, dmax) = (v[0] as usize, v[1] as usize, v[2]);
    let mut o = 3;
    let low: Vec<[f64; 3]> = v[o..o + 3 * n]
        .chunks_exact(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    o += 3 * n;
    let hh = v[o..o + n].to_vec();
    o += n;
    let hl = v[o..o + n].to_vec();
    o += n;
    let emb = Embedding::from_rows(n, dim, v[o..o + n * dim].to_vec());
    Some(Inputs {
        low,
        hh,
        hl,
        emb,
        dmax,
    })
}

/// User + system CPU seconds of this process so far (all threads; /proc, 10 ms ticks).
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // the fields after the parenthesised command: state is field 3, utime 14, stime 15
    let rest = stat.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|x| x.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(11) + tick(12)) / 100.0
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = &args[1];
    let runs: usize = args.get(2).map_or(3, |s| s.parse().unwrap());
    let threads: usize = args.get(3).map_or(2, |s| s.parse().unwrap());
    let cache = args.get(4);
    let mesh = meshsal::io::read_clean_mesh(std::path::Path::new(path))
        .expect("mesh")
        .mesh;
    let inputs = match cache.and_then(|c| load(c)) {
        Some(x) => x,
        None => {
            let x = build(&mesh);
            if let Some(c) = cache {
                save(c, &x);
            }
            x
        }
    };
    let lv = TwoLevel {
        mesh: &mesh,
        low: &inputs.low,
        curvature_high: &inputs.hh,
        curvature_low: &inputs.hl,
    };
    let opts = StreamOptions {
        threads,
        prune: std::env::var("NOPRUNE").is_err(),
        ..StreamOptions::default()
    };
    for _ in 0..runs {
        let cpu0 = cpu_seconds();
        let t = Instant::now();
        let f = features(
            &lv,
            &inputs.emb,
            inputs.dmax,
            &ShapeContextParams::default(),
            &opts,
            &Progress::hidden(),
        )
        .expect("features");
        let wall = t.elapsed().as_secs_f64();
        let cpu = cpu_seconds() - cpu0;
        let mut h: u64 = 0xcbf29ce484222325;
        for m in [&f.high, &f.low] {
            for r in 0..m.nrows() {
                for c in 0..m.ncols() {
                    for b in m[(r, c)].to_bits().to_le_bytes() {
                        h = (h ^ b as u64).wrapping_mul(0x100000001b3);
                    }
                }
            }
        }
        let s = &f.stats;
        let (ds, cs) = s.stage_shares();
        println!(
            "n {} threads {threads} wall {wall:.3} cpu {cpu:.2} dist {:.3} cont {:.3} (thread-s {:.3} {:.3}) faces {} segments {} skipped {:.3} hash {h:016x}",
            inputs.emb.n(),
            wall * ds,
            wall * cs,
            s.dist_seconds,
            s.contour_seconds,
            s.faces_visited,
            s.segments,
            s.fraction_skipped(),
        );
    }
}
