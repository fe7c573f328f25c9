//! clap subcommands; each lives in its own file and calls into the library.

mod bench;
mod eval_seg;
mod figure;
mod info;
mod interrupt;
mod render;
mod saliency;
mod saliency_input;
mod segment;
mod smooth;
mod spectrum;

use clap::{Parser, Subcommand};
use meshsal::io::ReadOptions;
use meshsal::{Error, Progress};

const EXIT_CODES: &str = "\
Exit codes:
  0    success
  1    other failure (e.g. an output file cannot be written)
  2    usage error (unknown flag, bad value, missing argument)
  3    unreadable or invalid input (the message names the file and the problem)
  4    numerical failure (e.g. a spectrum that fails its check)
  5    resource limit (--max-vertices, a file above 4 GiB)
  130  interrupted by SIGINT (Ctrl-C), 143 by SIGTERM: no partial output is left
Errors are one line on stderr, \"error: <file>: <problem>\"; warnings start with \"warning:\".";

/// Default of `--max-vertices`.
pub const DEFAULT_MAX_VERTICES: usize = 2_000_000;

#[derive(Parser, Debug)]
#[command(name = "meshsal", version, about, after_help = EXIT_CODES)]
struct Cli {
    /// Worker threads (default 2, by measurement: this machine has 2 cores; dinosaur's
    /// Dist + Cont stream ran 1.86× faster with 2 than with 1). Used by the spectrum, Dmax,
    /// the O(n²) distance + contour stream, the rank estimate and GoDec. Results do not
    /// depend on it (bit for bit).
    #[arg(long, global = true)]
    threads: Option<usize>,
    /// No progress output on stderr (warnings and errors are still printed).
    #[arg(long, short = 'q', global = true)]
    quiet: bool,
    /// Refuse meshes with more vertices than this (exit code 5), checked on the file's header
    /// before anything is allocated and again after cleaning.
    #[arg(long, global = true, value_name = "N", default_value_t = DEFAULT_MAX_VERTICES)]
    max_vertices: usize,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// One screen about a mesh: counts, cleaning, boundary, components, Euler characteristic.
    Info(info::Args),
    /// k-means segmentation over faces, guided by the global saliency: <stem>.seg + segments.ply.
    Segment(segment::Args),
    /// Princeton Segmentation Benchmark metrics of plain and saliency-guided k-means.
    EvalSeg(eval_seg::Args),
    /// Local and global saliency (the paper's method): saliency.csv, .npy, .ply, timings.json.
    Saliency(saliency::Args),
    /// Laplacian smoothing with the local saliency as constraint weights (salient parts held).
    Smooth(smooth::Args),
    /// A PNG of a mesh, plain or colored by a per-vertex scalar, from one or several views.
    Render(render::Args),
    /// The paper's figures as one PNG each: ranks (Fig. 3), gallery (Fig. 6), compare (Fig. 4).
    Figure(figure::Args),
    /// The k smallest eigenpairs of the cotan Laplacian (Eq. 1–2) and the low-frequency model
    /// (Eq. 1): eigenvalues.csv, eigenvectors.npy, lowfreq.ply, timings.json.
    Spectrum(spectrum::Args),
    /// The paper's Table 1 on this machine: seconds per stage, peak RSS and tile-prune share
    /// per mesh (medians of --runs child processes): bench.md, bench.json.
    Bench(bench::Args),
    /// One measured run of `bench` (internal: prints one JSON line).
    #[command(hide = true)]
    BenchRun(bench::RunArgs),
}

/// What every subcommand gets besides its own arguments.
#[allow(dead_code)]
pub struct Ctx {
    pub threads: usize,
    pub progress: Progress,
    /// Limits for every mesh read (`--max-vertices`).
    pub read: ReadOptions,
}

/// Parses the command line, runs the subcommand, returns the process exit code.
pub fn run() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return code;
        }
    };
    let threads = cli.threads.unwrap_or(2).max(1);
    let _ = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build_global();
    let ctx = Ctx {
        threads,
        progress: Progress::new(cli.quiet),
        read: ReadOptions {
            max_vertices: Some(cli.max_vertices),
        },
    };
    interrupt::install();
    let result: Result<(), Error> = dispatch(cli.command, &ctx);
    if let Some(code) = interrupt::finish() {
        return code;
    }
    match result {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: {e}");
            e.exit_code()
        }
    }
}

fn dispatch(command: Command, ctx: &Ctx) -> Result<(), Error> {
    match command {
        Command::Info(a) => info::run(&a, ctx),
        Command::Segment(a) => segment::run(&a, ctx),
        Command::EvalSeg(a) => eval_seg::run(&a, ctx),
        Command::Smooth(a) => smooth::run(&a, ctx),
        Command::Render(a) => render::run(&a, ctx),
        Command::Figure(a) => figure::run(&a, ctx),
        Command::Saliency(a) => saliency::run(&a, ctx),
        Command::Spectrum(a) => spectrum::run(&a, ctx),
        Command::Bench(a) => bench::run(&a, ctx),
        Command::BenchRun(a) => bench::run_child(&a, ctx),
    }
}
