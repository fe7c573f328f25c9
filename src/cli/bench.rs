//! `meshsal bench [MESH…] [--runs N] [-o DIR]`: the paper's Table 1 reproduced on this machine.
//!
//! Every (mesh, run) is measured in a fresh child process (this binary re-executed with the
//! hidden `bench-run` subcommand), because the peak resident set (VmHWM) is process-wide: the
//! child loads the mesh, runs [`meshsal::saliency::saliency_mesh`], and prints one JSON line with
//! the stage times (Exp, Dist, Cont, Loc, Glo of Table 1), the tile prune's counters and its own
//! VmHWM. The parent measures the machine's dense GEMM rate once (faer, the stream's embedding
//! width), takes medians over the runs, prints the table and writes `DIR/bench.md` (markdown,
//! beside the paper's Table 1) and `DIR/bench.json`, both atomically.

use super::Ctx;
use meshsal::io::{self, atomic};
use meshsal::linalg::{Mat, matmul, par_for_threads};
use meshsal::mesh::clean::clean;
use meshsal::render::plot::{Point, loglog};
use meshsal::saliency::{Params, StageTimes, saliency_mesh};
use meshsal::stats::median;
use meshsal::{Error, ErrorKind, Result};
use serde::{Deserialize, Serialize};
use serde_json::json;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// Default rows (Table 1's meshes and two more of similar size) from `../shared/data/meshes/`.
pub const DEFAULT_MESHES: [&str; 4] = [
    "lion.obj",
    "dinosaur.obj",
    "stanford-bunny.obj",
    "armadillo.obj",
];

#[derive(clap::Args, Debug)]
#[command(after_help = "\
Without MESH it measures lion.obj, dinosaur.obj, stanford-bunny.obj and armadillo.obj from the
shared data folder (../shared/data/meshes or $MESHSAL_SHARED/data/meshes).
Each run is a child process (peak RSS is per process). Columns: seconds of Exp (operators,
spectrum, low-frequency model, curvature, and the embedding beside them), Dist (exact Dmax,
the prune, distance GEMMs), Cont (contours, perimeters, histograms), Loc and Glo (rank
estimate + GoDec per subspace; each its own wall time: with 2 or more threads they run side
by side and overlap), total,
peak RSS, share of the source-by-target distances the exact prune skipped ('skipped': whole
tiles and 32-vertex target groups) and of source-by-target tiles it skipped whole ('tiles
skipped'), and the time the plain all-pairs distance GEMM (2·n²·dims flops) would take at the
measured GEMM rate.
Outputs (DIR): bench.md, bench.json; with two or more meshes also scaling.png (total time
against n, log-log, with the fitted exponent).")]
pub struct Args {
    /// Mesh files (default: the four shared meshes above).
    pub meshes: Vec<PathBuf>,
    /// Runs per mesh; the table shows medians.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..))]
    pub runs: u32,
    /// Output folder for bench.md and bench.json.
    #[arg(short = 'o', long, default_value = "bench")]
    pub output: PathBuf,
    /// Eigenpairs m (Eq. 1–2).
    #[arg(long, default_value_t = 200)]
    pub eigen: usize,
    /// Compute every distance (no tile prune).
    #[arg(long)]
    pub no_prune: bool,
}

/// The hidden child of `meshsal bench`: one measured run, one JSON line on stdout.
#[derive(clap::Args, Debug)]
pub struct RunArgs {
    pub mesh: PathBuf,
    #[arg(long, default_value_t = 200)]
    pub eigen: usize,
    #[arg(long)]
    pub no_prune: bool,
}

/// One measured run (the child's JSON line).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunRecord {
    /// Clean vertices and faces.
    pub n: usize,
    pub faces: usize,
    /// Seconds to read and clean the file (not part of Table 1).
    pub load: f64,
    /// Exp … Glo, and as `total` the pipeline's wall time (the stages and the glue between
    /// them).
    #[serde(flatten)]
    pub times: StageTimes,
    /// Source-block × target-tile pairs, and those whose distances were computed.
    pub tile_pairs: u64,
    pub tile_pairs_computed: u64,
    /// Source × target-vertex distances, and those computed (tiles and groups pruned).
    pub target_pairs: u64,
    pub target_pairs_computed: u64,
    /// Flops of the distance GEMMs done, and of the plain all-pairs GEMM (Σ 2·n_c²·dims).
    pub gemm_flop: f64,
    pub all_pairs_flop: f64,
    /// Peak resident set of the child process (VmHWM), bytes.
    pub peak_rss: u64,
    /// CPU seconds (user + system, all threads) of the child process, load included.
    pub cpu: f64,
}

/// The process's peak resident set (VmHWM of /proc/self/status) in bytes, if readable.
pub fn peak_rss_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// User + system CPU seconds of this process so far (/proc/self/stat, 100 ticks/s), if readable.
pub fn cpu_seconds() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/stat").ok()?;
    // fields after the parenthesised command name; utime and stime are fields 14 and 15
    let rest = &s[s.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

/// `meshsal bench-run`: measures one run and prints its [`RunRecord`] as one JSON line.
pub fn run_child(args: &RunArgs, ctx: &Ctx) -> Result<()> {
    let t = Instant::now();
    let raw = io::load_mesh_with(&args.mesh, &ctx.read)?.mesh;
    let cm = clean(&raw);
    drop(raw);
    if cm.mesh.n_faces() == 0 {
        return Err(Error::input(
            &args.mesh,
            "no usable faces (all degenerate or none)",
        ));
    }
    let load = t.elapsed().as_secs_f64();
    let params = Params {
        eigen: args.eigen,
        threads: ctx.threads,
        prune: !args.no_prune,
        ..Params::default()
    };
    let t = Instant::now();
    let sal = saliency_mesh(&cm.mesh, &params, &ctx.progress)?;
    let total = t.elapsed().as_secs_f64();
    let mut rec = RunRecord {
        n: cm.mesh.n_vertices(),
        faces: cm.mesh.n_faces(),
        load,
        times: StageTimes { total, ..sal.times },
        tile_pairs: 0,
        tile_pairs_computed: 0,
        target_pairs: 0,
        target_pairs_computed: 0,
        gemm_flop: 0.0,
        all_pairs_flop: 0.0,
        peak_rss: 0,
        cpu: 0.0,
    };
    for c in &sal.components {
        if let Some(r) = &c.result {
            rec.tile_pairs += r.stream.tile_pairs;
            rec.tile_pairs_computed += r.stream.tile_pairs_computed;
            rec.target_pairs += r.stream.target_pairs;
            rec.target_pairs_computed += r.stream.target_pairs_computed;
            rec.gemm_flop += r.stream.gemm_flop;
            let (nc, dims) = (
                c.vertices.len() as f64,
                r.spectrum.k.saturating_sub(1) as f64,
            );
            rec.all_pairs_flop += 2.0 * nc * nc * dims;
        }
    }
    rec.peak_rss = peak_rss_bytes().unwrap_or(0);
    rec.cpu = cpu_seconds().unwrap_or(f64::NAN);
    let line = serde_json::to_string(&rec).map_err(|e| Error::other(e.to_string()))?;
    let mut out = std::io::stdout().lock();
    writeln!(out, "{line}").map_err(|e| Error::other(format!("stdout: {e}")))?;
    Ok(())
}

/// Dense f64 GEMM rate (flop/s) of this machine with `threads` threads, on the shape of the
/// stream's distance products (`b` by dims times dims by `b`); the best of 7 timings (the
/// machine is shared: the best is the closest to its unloaded rate, so the floor it gives is
/// the lowest, i.e. the hardest to beat).
pub fn gemm_rate(dims: usize, threads: usize) -> f64 {
    let b = 2048;
    let mut a = Mat::<f64>::zeros(b, dims);
    let mut c = Mat::<f64>::zeros(b, dims);
    for i in 0..b {
        for j in 0..dims {
            a[(i, j)] = ((i * 7 + j * 3) % 11) as f64 * 0.1 - 0.5;
            c[(i, j)] = ((i * 5 + j * 13) % 17) as f64 * 0.05 - 0.4;
        }
    }
    let mut d = Mat::<f64>::zeros(b, b);
    let par = par_for_threads(threads);
    let flop = 2.0 * (b * b * dims) as f64;
    let mut secs = Vec::new();
    matmul(d.as_mut(), a.as_ref(), c.as_ref().transpose(), -2.0, par);
    for _ in 0..7 {
        let t = Instant::now();
        matmul(d.as_mut(), a.as_ref(), c.as_ref().transpose(), -2.0, par);
        secs.push(t.elapsed().as_secs_f64());
    }
    flop / secs.iter().copied().fold(f64::INFINITY, f64::min)
}

/// One table row: medians over the runs.
#[derive(Clone, Debug, Serialize)]
struct Row {
    mesh: String,
    n: usize,
    faces: usize,
    #[serde(flatten)]
    times: StageTimes,
    peak_rss_mib: f64,
    cpu: f64,
    skipped: f64,
    tiles_skipped: f64,
    gemm_floor: f64,
    runs: Vec<RunRecord>,
}

/// The paper's Table 1 (3.5 GHz i7): (mesh, n, Exp, Dist, Cont, Loc, Glo, total).
const PAPER: [(&str, &str, [f64; 6]); 2] = [
    ("Dinosaur", "14k", [2.02, 3.19, 4.10, 2.85, 4.33, 16.5]),
    ("Armadillo", "34k", [5.65, 11.68, 12.65, 5.39, 7.19, 42.6]),
];

fn resolve_meshes(args: &Args) -> Result<Vec<PathBuf>> {
    if !args.meshes.is_empty() {
        return Ok(args.meshes.clone());
    }
    if meshsal::testdata::shared_dir().is_none() {
        return Err(Error::usage(
            "no MESH given and the shared data folder (../shared beside the project, or \
             $MESHSAL_SHARED) was not found; pass mesh files: meshsal bench MESH…",
        ));
    }
    let mut out = Vec::new();
    for name in DEFAULT_MESHES {
        let p = meshsal::testdata::shared_mesh(name).expect("shared folder checked above");
        if !p.is_file() {
            return Err(Error::input(&p, "default benchmark mesh not found"));
        }
        out.push(p);
    }
    Ok(out)
}

fn kind_of_exit(code: Option<i32>) -> ErrorKind {
    match code {
        Some(2) => ErrorKind::Usage,
        Some(3) => ErrorKind::Input,
        Some(4) => ErrorKind::Numerical,
        Some(5) => ErrorKind::Resource,
        _ => ErrorKind::Other,
    }
}

/// Runs the child once on `mesh`.
fn measure(exe: &Path, mesh: &Path, args: &Args, ctx: &Ctx) -> Result<RunRecord> {
    let mut cmd = Command::new(exe);
    cmd.arg("--quiet")
        .arg("--threads")
        .arg(ctx.threads.to_string())
        .arg("--max-vertices")
        .arg(ctx.read.max_vertices.unwrap_or(usize::MAX).to_string())
        .arg("bench-run")
        .arg(mesh)
        .arg("--eigen")
        .arg(args.eigen.to_string());
    if args.no_prune {
        cmd.arg("--no-prune");
    }
    let out = cmd
        .output()
        .map_err(|e| Error::other(format!("cannot start {}: {e}", exe.display())))?;
    meshsal::cancel::check()?;
    let stderr = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() {
        let msg = stderr
            .lines()
            .rev()
            .find(|l| l.starts_with("error:"))
            .map(|l| l.trim_start_matches("error:").trim().to_string())
            .unwrap_or_else(|| format!("benchmark child failed ({})", out.status));
        return Err(Error::new(kind_of_exit(out.status.code()), msg));
    }
    for w in stderr.lines().filter(|l| l.starts_with("warning:")) {
        ctx.progress.warn(format!(
            "{}: {}",
            mesh.display(),
            w.trim_start_matches("warning:").trim()
        ));
    }
    let stdout = String::from_utf8_lossy(&out.stdout);
    let line = stdout
        .lines()
        .rev()
        .find(|l| l.starts_with('{'))
        .ok_or_else(|| {
            Error::other(format!(
                "{}: the benchmark child printed no result",
                mesh.display()
            ))
        })?;
    serde_json::from_str(line)
        .map_err(|e| Error::other(format!("{}: unreadable child result: {e}", mesh.display())))
}

fn summarize(mesh: &Path, runs: Vec<RunRecord>, rate: f64) -> Row {
    let med = |f: &dyn Fn(&RunRecord) -> f64| {
        let mut v: Vec<f64> = runs.iter().map(f).collect();
        median(&mut v)
    };
    let r0 = &runs[0];
    Row {
        mesh: mesh
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| mesh.display().to_string()),
        n: r0.n,
        faces: r0.faces,
        times: StageTimes {
            exp: med(&|r| r.times.exp),
            dist: med(&|r| r.times.dist),
            cont: med(&|r| r.times.cont),
            loc: med(&|r| r.times.loc),
            glo: med(&|r| r.times.glo),
            total: med(&|r| r.times.total),
        },
        peak_rss_mib: med(&|r| r.peak_rss as f64) / (1024.0 * 1024.0),
        cpu: med(&|r| r.cpu),
        skipped: if r0.target_pairs == 0 {
            0.0
        } else {
            1.0 - r0.target_pairs_computed as f64 / r0.target_pairs as f64
        },
        tiles_skipped: if r0.tile_pairs == 0 {
            0.0
        } else {
            1.0 - r0.tile_pairs_computed as f64 / r0.tile_pairs as f64
        },
        gemm_floor: r0.all_pairs_flop / rate,
        runs,
    }
}

fn markdown(rows: &[Row], args: &Args, ctx: &Ctx, rate: f64, load: Option<[f64; 3]>) -> String {
    let mut s = String::new();
    s += "| mesh | n | Exp | Dist | Cont | Loc | Glo | total (s) | CPU (s) | peak RSS (MiB) | skipped | tiles skipped | all-pairs GEMM (s) | Dist+Cont / GEMM |\n";
    s += "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
    for r in rows {
        s += &format!(
            "| {} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | **{:.2}** | {:.2} | {:.0} | {:.1}% | {:.1}% | {:.2} | {:.2} |\n",
            r.mesh,
            r.n,
            r.times.exp,
            r.times.dist,
            r.times.cont,
            r.times.loc,
            r.times.glo,
            r.times.total,
            r.cpu,
            r.peak_rss_mib,
            100.0 * r.skipped,
            100.0 * r.tiles_skipped,
            r.gemm_floor,
            (r.times.dist + r.times.cont) / r.gemm_floor,
        );
    }
    s += "\nThe paper's Table 1 (3.5 GHz Intel i7, seconds):\n\n";
    s += "| mesh | n | Exp | Dist | Cont | Loc | Glo | total (s) |\n";
    s += "|---|---:|---:|---:|---:|---:|---:|---:|\n";
    for (name, n, t) in PAPER {
        s += &format!(
            "| {name} | {n} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.1} |\n",
            t[0], t[1], t[2], t[3], t[4], t[5]
        );
    }
    s += &format!(
        "\nMedians of {} run(s) per mesh, each in its own process; --threads {}, m = {}, prune {}. \
         Loc and Glo: each subspace's own wall time; with 2 or more threads the two run side by \
         side, so they overlap (the total counts that time once). \
         CPU: user + system seconds of the child (all threads). All-pairs GEMM: 2·n²·(m−1) \
         flops at the measured f64 GEMM rate {:.1} GFLOP/s (best of 7, 2048×{}×2048).",
        args.runs,
        ctx.threads,
        args.eigen,
        if args.no_prune { "off" } else { "on" },
        rate * 1e-9,
        args.eigen.saturating_sub(1).max(1)
    );
    if let Some(l) = load {
        s += &format!(
            " Load average at the start: {:.2} {:.2} {:.2}.",
            l[0], l[1], l[2]
        );
    }
    s += "\n";
    s
}

fn load_average() -> Option<[f64; 3]> {
    let s = std::fs::read_to_string("/proc/loadavg").ok()?;
    let mut it = s.split_whitespace().map(|x| x.parse::<f64>().ok());
    Some([it.next()??, it.next()??, it.next()??])
}

pub fn run(args: &Args, ctx: &Ctx) -> Result<()> {
    let meshes = resolve_meshes(args)?;
    let exe = std::env::current_exe()
        .map_err(|e| Error::other(format!("cannot locate the meshsal binary: {e}")))?;
    let load = load_average();
    let dims = args.eigen.saturating_sub(1).max(1);
    let rate = gemm_rate(dims, ctx.threads);
    ctx.progress.info(format!(
        "GEMM rate {:.1} GFLOP/s (f64, {} thread(s))",
        rate * 1e-9,
        ctx.threads
    ));
    let mut rows = Vec::new();
    for mesh in &meshes {
        let mut runs = Vec::new();
        for k in 0..args.runs {
            let r = measure(&exe, mesh, args, ctx)?;
            ctx.progress.info(format!(
                "{} run {}/{}: n {}, total {:.2} s, peak RSS {:.0} MiB",
                mesh.display(),
                k + 1,
                args.runs,
                r.n,
                r.times.total,
                r.peak_rss as f64 / (1024.0 * 1024.0)
            ));
            runs.push(r);
        }
        rows.push(summarize(mesh, runs, rate));
    }
    let mut md = markdown(&rows, args, ctx, rate, load);
    let scaling = if rows.len() >= 2 {
        let pts: Vec<Point> = rows
            .iter()
            .map(|r| Point {
                x: r.n as f64,
                y: r.times.total,
                label: r
                    .mesh
                    .rsplit_once('.')
                    .map_or(r.mesh.as_str(), |x| x.0)
                    .to_string(),
            })
            .collect();
        let (img, fit) = loglog(
            &pts,
            "meshsal saliency: total time against n",
            "vertices n",
            "seconds",
            (720, 520),
        )?;
        atomic::create_dir(&args.output)?;
        img.write_png(&args.output.join("scaling.png"))?;
        md += &format!(
            "\nFitted total ≈ {:.3e} · n^{:.2} s over these {} meshes (least squares in log-log; scaling.png).\n",
            fit.coefficient,
            fit.exponent,
            rows.len()
        );
        Some(json!({"exponent": fit.exponent, "coefficient": fit.coefficient}))
    } else {
        None
    };
    let doc = json!({
        "runs": args.runs,
        "threads": ctx.threads,
        "eigen": args.eigen,
        "prune": !args.no_prune,
        "gemm_gflops": rate * 1e-9,
        "load_average": load,
        "scaling_fit": scaling,
        "rows": rows,
        "paper": PAPER.iter().map(|(m, n, t)| json!({
            "mesh": m, "n": n, "exp": t[0], "dist": t[1], "cont": t[2], "loc": t[3],
            "glo": t[4], "total": t[5]})).collect::<Vec<_>>(),
    });
    let text = serde_json::to_string_pretty(&doc).map_err(|e| Error::other(e.to_string()))?;
    atomic::create_dir(&args.output)?;
    atomic::write_bytes_atomic(&args.output.join("bench.md"), md.as_bytes())?;
    atomic::write_bytes_atomic(&args.output.join("bench.json"), (text + "\n").as_bytes())?;
    print!("{md}");
    Ok(())
}
