//! `meshsal smooth MESH [--saliency DIR] [--strength w] [-o out.ply]`: least-squares Laplacian
//! smoothing (Nealen et al. 2006) with the local saliency as positional constraint weights.

use super::{Ctx, saliency_input, segment::stem};
use meshsal::io::load_mesh_with;
use meshsal::io::ply::write_ply;
use meshsal::linalg::par_for_threads;
use meshsal::mesh::clean::clean;
use meshsal::smoothing::{DEFAULT_ALPHA, DEFAULT_STRENGTH, laplacian_smooth, saliency_weights};
use meshsal::{Error, Result};
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Mesh file (.obj, .off, .ply, .stl).
    pub mesh: PathBuf,
    /// Saliency folder from `meshsal saliency` (its local.npy weights the constraints); without it
    /// (and without --plain) the local saliency is computed first.
    #[arg(long, value_name = "DIR", conflicts_with = "plain")]
    pub saliency: Option<PathBuf>,
    /// Plain Laplacian smoothing: every vertex constrained with weight 1.
    #[arg(long)]
    pub plain: bool,
    /// Smoothing strength w (the weight of the Laplacian term; 0 = no change).
    #[arg(long, default_value_t = DEFAULT_STRENGTH)]
    pub strength: f64,
    /// Constraint weight of a non-salient vertex relative to a fully salient one (α > 0).
    #[arg(long, default_value_t = DEFAULT_ALPHA)]
    pub alpha: f64,
    /// Output PLY (default `<mesh stem>.smooth.ply`): the smoothed mesh, with the constraint
    /// weight of every vertex as float property `quality`.
    #[arg(short = 'o', long, value_name = "FILE")]
    pub output: Option<PathBuf>,
}

pub fn run(args: &Args, ctx: &Ctx) -> Result<()> {
    let t0 = Instant::now();
    let raw = load_mesh_with(&args.mesh, &ctx.read)?.mesh;
    let c = clean(&raw);
    ctx.read.check_clean(&args.mesh, c.mesh.n_vertices())?;
    if c.mesh.n_faces() == 0 {
        return Err(Error::input(&args.mesh, "no non-degenerate face to smooth"));
    }
    let n = c.mesh.n_vertices();
    let (weights, source) = if args.plain {
        (vec![1.0; n], "none (plain Laplacian smoothing)".to_string())
    } else if let Some(dir) = &args.saliency {
        let s = saliency_input::read_field(dir, "local", raw.n_vertices())?;
        (
            saliency_weights(&c.to_clean_vertices(&s), args.alpha)?,
            format!("{}/local.npy", dir.display()),
        )
    } else {
        let (local, _) =
            saliency_input::compute(&c.mesh, saliency_input::default_params(ctx.threads), ctx)?;
        (
            saliency_weights(&local, args.alpha)?,
            "local saliency computed by the pipeline".to_string(),
        )
    };
    let v = laplacian_smooth(
        &c.mesh,
        &weights,
        args.strength,
        par_for_threads(ctx.threads),
    )?;
    // back to the input vertices: welded duplicates share their vertex's new position,
    // unreferenced vertices keep theirs
    let mut out_mesh = raw.clone();
    for (i, m) in c.vertex_map.iter().enumerate() {
        if let Some(k) = m {
            out_mesh.vertices[i] = v[*k];
        }
    }
    let w_in = c.to_input_vertices(&weights, 0.0);
    let out = args
        .output
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("{}.smooth.ply", stem(&args.mesh))));
    write_ply(&out, &out_mesh, None, &[("quality", &w_in)])?;
    let moved = meshsal::smoothing::shape_error(&c.mesh, &v);
    println!(
        "mesh        {} ({} vertices, {} faces)",
        args.mesh.display(),
        raw.n_vertices(),
        raw.n_faces()
    );
    println!("saliency    {source}");
    println!(
        "strength    w = {}{}",
        args.strength,
        if args.plain {
            String::new()
        } else {
            format!(", α = {}", args.alpha)
        }
    );
    println!(
        "moved       RMS {:.3} mean edge lengths, face normals turned {:.2}° on average",
        moved.rms_edges, moved.normal_deg
    );
    println!("wrote       {}", out.display());
    println!("time        {:.2} s", t0.elapsed().as_secs_f64());
    Ok(())
}
