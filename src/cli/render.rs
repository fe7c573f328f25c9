//! `meshsal render MESH [--scalar FILE] [--views …] [--colormap …] [--size N] [-o out.png]`:
//! a picture of a mesh, plain or colored by a per-vertex scalar, from one or several views.

use super::Ctx;
use meshsal::io::read_clean_mesh_with;
use meshsal::render::camera::{Projection, Up, parse_views};
use meshsal::render::colormap::{Colormap, RangeRule};
use meshsal::render::raster::{Background, CLAY, RenderOptions, Shading};
use meshsal::render::scalar::{ScalarSource, read_scalar};
use meshsal::render::views::{ScalarField, render_views};
use meshsal::{Error, Result};
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args, Debug)]
#[command(after_help = "\
Views: front, back, left, right, top, bottom, or orbit:AZ,EL (degrees). With the default +y up the
front view looks from +z with +x to the right; with --up z it looks from -y.
Scalars: FILE.npy (one value per vertex of MESH, in file order) or FILE.csv:COLUMN (a CSV with a
header line, e.g. saliency.csv:local).")]
pub struct Args {
    /// Mesh file (.obj, .off, .ply, .stl).
    pub mesh: PathBuf,
    /// Per-vertex scalar to color by: FILE.npy or FILE.csv:COLUMN.
    #[arg(long, value_name = "FILE")]
    pub scalar: Option<String>,
    /// Comma-separated views; several give one sheet with a panel per view.
    #[arg(long, default_value = "front")]
    pub views: String,
    /// Colormap: auto (coolwarm for signed values, else viridis), viridis, inferno, magma,
    /// plasma, cividis, turbo, greys, coolwarm, rdbu.
    #[arg(long, default_value = "auto")]
    pub colormap: String,
    /// Value range of the colormap: auto (1st–99th percentile, symmetric about 0 for signed
    /// values), minmax, pLO,HI (percentiles, e.g. p5,95) or LO,HI (values).
    #[arg(long, default_value = "auto", allow_hyphen_values = true)]
    pub range: String,
    /// Size of each view in pixels (square).
    #[arg(long, default_value_t = 1024)]
    pub size: u32,
    /// The model's up axis: y, -y, z, -z, x, -x.
    #[arg(long, default_value = "y", allow_hyphen_values = true)]
    pub up: String,
    /// Perspective projection with this vertical field of view in degrees (default:
    /// orthographic).
    #[arg(long, value_name = "DEG")]
    pub perspective: Option<f64>,
    /// Samples per pixel along each axis for anti-aliasing (1–8).
    #[arg(long, default_value_t = 3)]
    pub supersample: u32,
    /// Transparent background instead of white.
    #[arg(long)]
    pub transparent: bool,
    /// Face normals instead of smooth shading.
    #[arg(long)]
    pub flat: bool,
    /// Title over the picture.
    #[arg(long)]
    pub title: Option<String>,
    /// Output PNG (default: <mesh stem>.png, or <mesh stem>.<scalar>.png with --scalar).
    #[arg(short = 'o', long)]
    pub output: Option<PathBuf>,
}

fn parse_range(s: &str) -> Result<Option<RangeRule>> {
    let bad = || {
        Error::usage(format!(
            "bad --range '{s}' (expected auto, minmax, pLO,HI or LO,HI)"
        ))
    };
    match s.trim() {
        "auto" => return Ok(None),
        "minmax" => return Ok(Some(RangeRule::MinMax)),
        _ => {}
    }
    let (pct, body) = match s.trim().strip_prefix('p') {
        Some(b) => (true, b),
        None => (false, s.trim()),
    };
    let (a, b) = body.split_once(',').ok_or_else(bad)?;
    let lo: f64 = a.trim().parse().map_err(|_| bad())?;
    let hi: f64 = b.trim().parse().map_err(|_| bad())?;
    if !lo.is_finite() || !hi.is_finite() || lo >= hi {
        return Err(bad());
    }
    if pct {
        if !(0.0..=100.0).contains(&lo) || !(0.0..=100.0).contains(&hi) {
            return Err(bad());
        }
        Ok(Some(RangeRule::Percentile(lo, hi)))
    } else {
        Ok(Some(RangeRule::Fixed(lo, hi)))
    }
}

pub fn run(args: &Args, ctx: &Ctx) -> Result<()> {
    let t0 = Instant::now();
    // Check every option before reading anything.
    let views = parse_views(&args.views)?;
    let cmap: Option<Colormap> = match args.colormap.as_str() {
        "auto" => None,
        name => Some(name.parse()?),
    };
    let range = parse_range(&args.range)?;
    let up: Up = args.up.parse()?;
    if args.size == 0 || args.size > 8192 {
        return Err(Error::usage(format!(
            "--size must be in 1…8192, got {}",
            args.size
        )));
    }
    if !(1..=8).contains(&args.supersample) {
        return Err(Error::usage("--supersample must be in 1…8"));
    }
    let projection = match args.perspective {
        None => Projection::Orthographic,
        Some(fov) if fov > 0.0 && fov < 170.0 => Projection::Perspective { fov_deg: fov },
        Some(fov) => {
            return Err(Error::usage(format!(
                "--perspective field of view must be in (0, 170) degrees, got {fov}"
            )));
        }
    };
    let source = args
        .scalar
        .as_deref()
        .map(ScalarSource::parse)
        .transpose()?;

    let cm = read_clean_mesh_with(&args.mesh, &ctx.read)?;
    let values = match &args.scalar {
        Some(spec) => {
            let v = read_scalar(spec, cm.n_input_vertices())?;
            Some(cm.to_clean_vertices(&v))
        }
        None => None,
    };
    let field = match (&values, &source) {
        (Some(v), Some(src)) => Some(ScalarField {
            name: src.name(),
            values: v,
            cmap,
            range,
        }),
        _ => None,
    };
    let opts = RenderOptions {
        width: args.size,
        height: args.size,
        supersample: args.supersample,
        projection,
        up,
        background: if args.transparent {
            Background::Transparent
        } else {
            Background::White
        },
        shading: if args.flat {
            Shading::Flat
        } else {
            Shading::Smooth
        },
        ..RenderOptions::default()
    };
    let img = render_views(
        &cm.mesh,
        field.as_ref(),
        CLAY,
        &views,
        &opts,
        args.title.as_deref(),
    )?;
    let out = match &args.output {
        Some(p) => p.clone(),
        None => {
            let stem = args
                .mesh
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "mesh".into());
            match &source {
                Some(s) => PathBuf::from(format!("{stem}.{}.png", s.name())),
                None => PathBuf::from(format!("{stem}.png")),
            }
        }
    };
    img.write_png(&out)?;
    ctx.progress.info(format!(
        "wrote {} ({}×{}, {} view{}, {} faces, {:.2} s)",
        out.display(),
        img.width,
        img.height,
        views.len(),
        if views.len() == 1 { "" } else { "s" },
        cm.mesh.n_faces(),
        t0.elapsed().as_secs_f64()
    ));
    Ok(())
}
