//! Benchmark of the CPU renderer (issue 5: a 500k-triangle mesh at 1024² in ≤ 1 s).
//!
//! `cargo run --release --example render_bench [-- --size 1024 --runs 3 --supersample 3]`
//!
//! Meshes: a rippled torus of exactly 500,000 faces and `icosphere(8)` (1.31M faces) always; with
//! `../shared`, `armadillo.obj` Loop-subdivided once (346k faces) and twice (1.38M faces). Each case: `Renderer::new` (vertex normals) plus
//! one front-view render, median of `--runs` runs; PNG encoding timed separately.

use meshsal::TriMesh;
use meshsal::mesh::generate::{icosphere, loop_subdivide};
use meshsal::render::View;
use meshsal::render::colormap::{self, Colormap};
use meshsal::render::raster::{Colors, RenderOptions, Renderer};
use meshsal::stats::median;
use std::time::Instant;

/// CPU seconds (user + system, all threads) of this process so far, from /proc (Linux).
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0) // USER_HZ is 100 on Linux
}

/// A torus (radii 1 and 0.35) on a 500 × 500 grid of quads — 500,000 triangles — with a ripple
/// of the tube radius, so that shading varies everywhere.
fn rippled_torus(nu: usize, nv: usize) -> TriMesh {
    let tau = std::f64::consts::TAU;
    let mut v = Vec::with_capacity(nu * nv);
    for i in 0..nu {
        let u = tau * i as f64 / nu as f64;
        for j in 0..nv {
            let w = tau * j as f64 / nv as f64;
            let r = 0.35 * (1.0 + 0.08 * (7.0 * u).sin() * (5.0 * w).cos());
            let c = 1.0 + r * w.cos();
            v.push([c * u.cos(), r * w.sin(), c * u.sin()]);
        }
    }
    let id = |i: usize, j: usize| (i % nu) * nv + (j % nv);
    let mut f = Vec::with_capacity(2 * nu * nv);
    for i in 0..nu {
        for j in 0..nv {
            f.push([id(i, j), id(i, j + 1), id(i + 1, j)]);
            f.push([id(i + 1, j), id(i, j + 1), id(i + 1, j + 1)]);
        }
    }
    TriMesh::new(v, f)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let get = |name: &str, default: u32| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .and_then(|s| s.parse().ok())
            .unwrap_or(default)
    };
    let size = get("--size", 1024);
    let runs = get("--runs", 3).max(1) as usize;
    let ss = get("--supersample", 3);
    let mut cases: Vec<(String, TriMesh)> = Vec::new();
    if let Some(p) = meshsal::testdata::shared_mesh("armadillo.obj").filter(|p| p.exists()) {
        let arm = meshsal::io::read_clean_mesh(&p).expect("armadillo").mesh;
        let l1 = loop_subdivide(&arm);
        let l2 = loop_subdivide(&l1);
        cases.push(("armadillo loop×1".into(), l1));
        cases.push(("armadillo loop×2".into(), l2));
    } else {
        eprintln!("../shared not found: benchmarking the icosphere only");
    }
    cases.push(("rippled torus 500×500".into(), rippled_torus(500, 500)));
    cases.push(("icosphere(8)".into(), icosphere(8)));
    let opts = RenderOptions {
        supersample: ss,
        ..RenderOptions::square(size)
    };
    println!(
        "CPU renderer, {size}×{size}, {ss}×{ss} supersampling, {} rayon threads, median of {runs}",
        rayon::current_num_threads()
    );
    println!(
        "| mesh | faces | plain render, wall (s) | plain render, CPU (s) | scalar render, wall (s) | PNG encode (s) |"
    );
    println!("|---|---:|---:|---:|---:|---:|");
    for (name, mesh) in &cases {
        let height: Vec<f64> = mesh.vertices.iter().map(|p| p[1]).collect();
        let colors = colormap::map(&height, Colormap::Viridis, None);
        let mut plain = Vec::new();
        let mut scalar = Vec::new();
        let mut png = Vec::new();
        let mut cpu = Vec::new();
        for _ in 0..runs {
            let c0 = cpu_seconds();
            let t = Instant::now();
            let img = Renderer::new(mesh, Colors::Uniform([206, 200, 190]))
                .and_then(|r| r.render(View::Front, &opts))
                .expect("render");
            plain.push(t.elapsed().as_secs_f64());
            if let (Some(a), Some(b)) = (c0, cpu_seconds()) {
                cpu.push(b - a);
            }
            let t = Instant::now();
            let _ = Renderer::new(mesh, Colors::PerVertex(&colors))
                .and_then(|r| r.render(View::Front, &opts))
                .expect("render");
            scalar.push(t.elapsed().as_secs_f64());
            let t = Instant::now();
            let bytes = img.encode_png().expect("png");
            png.push(t.elapsed().as_secs_f64());
            std::hint::black_box(bytes);
        }
        let cpu = if cpu.is_empty() {
            "n/a".to_string()
        } else {
            format!("{:.2}", median(&mut cpu))
        };
        println!(
            "| {name} | {} | {:.3} | {cpu} | {:.3} | {:.3} |",
            mesh.n_faces(),
            median(&mut plain),
            median(&mut scalar),
            median(&mut png)
        );
    }
}
