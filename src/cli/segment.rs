//! `meshsal segment MESH -k K [--saliency DIR | --no-saliency] [-o DIR]`: k-means segmentation
//! over faces (Shlafman et al. 2002), guided by the global saliency unless `--no-saliency`.

use super::{Ctx, saliency_input};
use meshsal::io::{load_mesh_with, ply::write_ply_face_colors};
use meshsal::mesh::clean::clean;
use meshsal::segmentation::kmeans::{Guidance, KMeansParams, face_saliency, kmeans_segment};
use meshsal::segmentation::{label_colors, psb::segment_count, write_seg};
use meshsal::{Error, Result};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Mesh file (.obj, .off, .ply, .stl).
    pub mesh: PathBuf,
    /// Number of segments.
    #[arg(short = 'k', long = "segments")]
    pub k: usize,
    /// Saliency folder from `meshsal saliency` (its global.npy guides the segmentation); without
    /// it (and without --no-saliency) the global saliency is computed first.
    #[arg(long, value_name = "DIR", conflicts_with = "no_saliency")]
    pub saliency: Option<PathBuf>,
    /// Plain k-means: no saliency.
    #[arg(long)]
    pub no_saliency: bool,
    /// Output folder (default: `<mesh stem>.segment/`): `<stem>.seg` and `segments.ply`.
    #[arg(short = 'o', long, value_name = "DIR")]
    pub output: Option<PathBuf>,
    /// δ: weight of the geodesic against the angular term of the face distance (0..1).
    #[arg(long, default_value_t = KMeansParams::new(1).delta)]
    pub delta: f64,
    /// η for convex edges in the angular distance (concave edges have 1).
    #[arg(long, default_value_t = KMeansParams::new(1).eta_convex)]
    pub eta_convex: f64,
    /// Iteration cap.
    #[arg(long, default_value_t = KMeansParams::new(1).max_iter)]
    pub max_iter: usize,
    /// μ ≥ 0: weight of the saliency jump relative to the angular term of the face distance.
    #[arg(long, default_value_t = Guidance::default().weight)]
    pub saliency_weight: f64,
    /// b: seeds maximize distance × (b + normalized saliency).
    #[arg(long, default_value_t = Guidance::default().seed_bias)]
    pub seed_bias: f64,
    /// Choose the seeds on the saliency-guided distance (default: the plain k-means seeds, the
    /// saliency acting on assignment and re-centering only).
    #[arg(long)]
    pub saliency_seeds: bool,
}

/// The stem of a mesh path (`dir/dino.obj` → `dino`).
pub fn stem(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "mesh".into())
}

pub fn run(args: &Args, ctx: &Ctx) -> Result<()> {
    let t0 = Instant::now();
    let raw = load_mesh_with(&args.mesh, &ctx.read)?.mesh;
    let c = clean(&raw);
    ctx.read.check_clean(&args.mesh, c.mesh.n_vertices())?;
    if c.mesh.n_faces() == 0 {
        return Err(Error::input(
            &args.mesh,
            "no non-degenerate face to segment",
        ));
    }
    let mut params = KMeansParams::new(args.k);
    params.delta = args.delta;
    params.eta_convex = args.eta_convex;
    params.max_iter = args.max_iter;
    if args.seed_bias.is_nan() || args.seed_bias < 0.0 {
        return Err(Error::usage("--seed-bias must be non-negative"));
    }
    let guidance = Guidance {
        weight: args.saliency_weight,
        seed_bias: args.seed_bias,
        plain_seeds: !args.saliency_seeds,
    };
    let (saliency, guidance, source) = if args.no_saliency {
        (None, Guidance::NONE, "none (plain k-means)".to_string())
    } else if let Some(dir) = &args.saliency {
        let s = saliency_input::read_field(dir, "global", raw.n_vertices())?;
        let s = c.to_clean_vertices(&s);
        (
            Some(face_saliency(&c.mesh, &s)?),
            guidance,
            format!("{}/global.npy", dir.display()),
        )
    } else {
        let (_, global) =
            saliency_input::compute(&c.mesh, saliency_input::default_params(ctx.threads), ctx)?;
        (
            Some(face_saliency(&c.mesh, &global)?),
            guidance,
            "global saliency computed by the pipeline".to_string(),
        )
    };
    let r = kmeans_segment(
        &c.mesh,
        &params,
        saliency.as_deref(),
        guidance,
        &ctx.progress,
    )?;
    let labels = c.to_input_faces(&r.labels);
    let out = args
        .output
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("{}.segment", stem(&args.mesh))));
    meshsal::io::atomic::create_dir(&out)?;
    let seg_path = out.join(format!("{}.seg", stem(&args.mesh)));
    write_seg(&seg_path, &labels)?;
    let ply_path = out.join("segments.ply");
    write_ply_face_colors(&ply_path, &raw, &label_colors(&labels))?;
    let mut sizes = vec![0usize; args.k];
    for &l in &labels {
        sizes[l] += 1;
    }
    println!(
        "mesh        {} ({} vertices, {} faces)",
        args.mesh.display(),
        raw.n_vertices(),
        raw.n_faces()
    );
    println!("saliency    {source}");
    println!(
        "segments    {} of K = {} after {} iterations{}",
        segment_count(&labels),
        args.k,
        r.iterations,
        if r.converged {
            " (converged)"
        } else {
            " (iteration cap)"
        }
    );
    println!("faces       {sizes:?}");
    println!(
        "wrote       {} and {}",
        seg_path.display(),
        ply_path.display()
    );
    println!("time        {:.2} s", t0.elapsed().as_secs_f64());
    Ok(())
}
