//! `meshsal figure ranks|gallery|compare`: the paper's multi-panel figures as one PNG each.
//!
//! - `ranks MESH`: Fig. 3 — local saliency for r = 1…5 over global saliency for five ranks
//!   around the automatic estimate (the features are computed once; only GoDec is repeated).
//! - `gallery MESH…`: Fig. 6 — one column per mesh, local saliency over global saliency, the
//!   ranks under each picture.
//! - `compare MESH`: Fig. 4 — one mesh, every method of `meshsal saliency --method` side by side.
//!
//! Each panel is colored by its own robust range (1st–99th percentile), as in the paper's
//! figures: a panel shows where its field is high, not how it compares in magnitude to another.

use super::Ctx;
use meshsal::baselines::{Lee2005Params, Method, Song2014Params, lee2005_mesh, song2014};
use meshsal::linalg::par_for_threads;
use meshsal::mesh::TriMesh;
use meshsal::mesh::clean::{CleanMesh, clean};
use meshsal::mesh::generate;
use meshsal::render::camera::{Up, View, parse_views};
use meshsal::render::colorbar::Colorbar;
use meshsal::render::colormap::{self, Colormap};
use meshsal::render::html::auto_range;
use meshsal::render::image::WHITE;
use meshsal::render::raster::{Colors, RenderOptions, Renderer};
use meshsal::render::sheet::{Panel, Sheet};
use meshsal::saliency::{MeshSaliency, Params, RankChoice, RankUsed, Subspace, saliency_mesh};
use meshsal::{Error, Progress, Result, io};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    pub figure: Figure,
}

#[derive(clap::Subcommand, Debug)]
pub enum Figure {
    /// Fig. 3: local saliency for r = 1…5 over global saliency for five ranks around the
    /// automatic estimate, one mesh, one view.
    Ranks(RanksArgs),
    /// Fig. 6: a local row over a global row for several meshes, the ranks under each.
    Gallery(GalleryArgs),
    /// Fig. 4: one mesh, each saliency method side by side.
    Compare(CompareArgs),
}

/// Options every figure shares.
#[derive(clap::Args, Debug, Clone)]
pub struct Common {
    /// Size of each panel's render in pixels (square, before trimming to the mesh).
    #[arg(long, default_value_t = 512)]
    pub size: u32,
    /// Colormap of the saliency: inferno, viridis, magma, plasma, cividis, turbo, greys.
    #[arg(long, default_value = "inferno")]
    pub colormap: Colormap,
    /// Eigenpairs m for the low-frequency model and the biharmonic distance (Eq. 1–2).
    #[arg(long, default_value_t = 200)]
    pub eigen: usize,
    /// Seed of GoDec's random projections and the rank estimate's k-means.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Title over the figure (default: one naming the figure and the mesh).
    #[arg(long)]
    pub title: Option<String>,
    /// Output PNG (default: <mesh stem>.ranks.png, gallery.png, <mesh stem>.compare.png).
    #[arg(short = 'o', long)]
    pub output: Option<PathBuf>,
}

#[derive(clap::Args, Debug)]
#[command(after_help = "\
Without MESH it runs on the built-in demo mesh. The local row uses the fixed ranks 1…5 (or
--local-ranks); the global row five consecutive ranks centred on the automatic estimate of the
global subspace (or --global-ranks). Captions name each rank; `auto` marks the estimate. The global ranks stay below the subspace's
numerical rank (at or above it the sparse part is rounding noise).")]
pub struct RanksArgs {
    /// Mesh file (.obj, .off, .ply, .stl); default: the built-in demo mesh.
    pub mesh: Option<PathBuf>,
    /// The view: front, back, left, right, top, bottom or orbit:AZ,EL.
    #[arg(long, default_value = "front")]
    pub view: String,
    /// The model's up axis: y, -y, z, -z, x, -x.
    #[arg(long, default_value = "y", allow_hyphen_values = true)]
    pub up: String,
    /// Ranks of the local row (comma-separated).
    #[arg(long, default_value = "1,2,3,4,5")]
    pub local_ranks: String,
    /// Ranks of the global row (comma-separated; default: five around the estimate).
    #[arg(long)]
    pub global_ranks: Option<String>,
    #[command(flatten)]
    pub common: Common,
}

#[derive(clap::Args, Debug)]
#[command(after_help = "\
--views and --up take one value for every mesh or a comma-separated list with one value per
mesh, e.g. --up y,y,z for a horse.ply modelled with +z up, --views front,orbit:30,20,right.")]
pub struct GalleryArgs {
    /// Mesh files (.obj, .off, .ply, .stl), one column each.
    #[arg(required = true)]
    pub meshes: Vec<PathBuf>,
    /// The view of each mesh: front, back, left, right, top, bottom or orbit:AZ,EL.
    #[arg(long, default_value = "front")]
    pub views: String,
    /// The up axis of each mesh: y, -y, z, -z, x, -x.
    #[arg(long, default_value = "y", allow_hyphen_values = true)]
    pub up: String,
    #[command(flatten)]
    pub common: Common,
}

#[derive(clap::Args, Debug)]
#[command(after_help = "\
Without MESH it runs on the built-in demo mesh. The methods are those of `meshsal saliency
--method`, in that order; the paper's method shows its local saliency (Eq. 7).")]
pub struct CompareArgs {
    /// Mesh file (.obj, .off, .ply, .stl); default: the built-in demo mesh.
    pub mesh: Option<PathBuf>,
    /// The view: front, back, left, right, top, bottom or orbit:AZ,EL.
    #[arg(long, default_value = "front")]
    pub view: String,
    /// The model's up axis: y, -y, z, -z, x, -x.
    #[arg(long, default_value = "y", allow_hyphen_values = true)]
    pub up: String,
    #[command(flatten)]
    pub common: Common,
}

pub fn run(args: &Args, ctx: &Ctx) -> Result<()> {
    match &args.figure {
        Figure::Ranks(a) => ranks(a, ctx),
        Figure::Gallery(a) => gallery(a, ctx),
        Figure::Compare(a) => compare(a, ctx),
    }
}

/// A mesh to draw: its display name, file stem and cleaned geometry.
struct Input {
    stem: String,
    clean: CleanMesh,
}

fn load(path: Option<&Path>, ctx: &Ctx) -> Result<Input> {
    match path {
        Some(p) => {
            let clean = io::read_clean_mesh_with(p, &ctx.read)?;
            if clean.mesh.n_faces() == 0 {
                return Err(Error::input(p, "no usable faces (all degenerate or none)"));
            }
            let stem = p
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "mesh".into());
            Ok(Input { stem, clean })
        }
        None => Ok(Input {
            stem: "demo".into(),
            clean: clean(&generate::demo()),
        }),
    }
}

fn check_common(c: &Common) -> Result<()> {
    if c.size < 16 || c.size > 4096 {
        return Err(Error::usage(format!(
            "--size must be in 16…4096, got {}",
            c.size
        )));
    }
    if c.eigen < 3 {
        return Err(Error::usage("--eigen must be at least 3"));
    }
    Ok(())
}

fn params(c: &Common, ctx: &Ctx) -> Params {
    Params {
        eigen: c.eigen,
        seed: c.seed,
        threads: ctx.threads,
        ..Params::default()
    }
}

fn one_view(s: &str) -> Result<View> {
    let v = parse_views(s)?;
    match v.as_slice() {
        [v] => Ok(*v),
        _ => Err(Error::usage(format!("--view takes one view, got '{s}'"))),
    }
}

fn parse_ranks(s: &str, flag: &str) -> Result<Vec<RankChoice>> {
    let r: Vec<RankChoice> = s
        .split(',')
        .map(|t| t.trim().parse::<RankChoice>())
        .collect::<Result<_>>()
        .map_err(|e| Error::usage(format!("{flag}: {}", e.message)))?;
    if r.is_empty() || r.len() > 12 {
        return Err(Error::usage(format!("{flag} takes 1 to 12 ranks")));
    }
    Ok(r)
}

/// Draws figure panels: one renderer per mesh, any number of fields.
struct Painter<'a> {
    mesh: &'a TriMesh,
    view: View,
    opts: RenderOptions,
    cmap: Colormap,
}

impl Painter<'_> {
    /// The panel of one field (#V of the clean mesh), colored by its own robust range.
    fn panel(&self, values: &[f64]) -> Result<Panel> {
        let range = auto_range(values);
        let colors = colormap::map(values, self.cmap, Some(range));
        let r = Renderer::new(self.mesh, Colors::PerVertex(&colors))?;
        let img = r.render(self.view, &self.opts)?;
        let border = self.opts.width / 64;
        Ok(Panel::new(img).trimmed(WHITE, border))
    }
}

fn render_opts(size: u32, up: Up) -> RenderOptions {
    RenderOptions {
        up,
        ..RenderOptions::square(size)
    }
}

/// The sheet every figure uses: white, text sized to the panels, a per-panel-range colorbar.
fn sheet(size: u32, title: &str, cmap: Colormap) -> Sheet {
    let ts = (size / 22).clamp(12, 32);
    let mut s = Sheet::new().title(title);
    s.text_size = ts;
    s.colorbar(
        Colorbar::new(
            cmap,
            (0.0, 1.0),
            "saliency, each panel from its 1st to 99th percentile",
        )
        .with_length((size * 3 / 2).max(200))
        .with_text_size(ts),
    )
}

fn output(c: &Common, default: String) -> PathBuf {
    c.output.clone().unwrap_or_else(|| PathBuf::from(default))
}

/// Runs the paper's method, keeping the features for the rank sweeps.
/// Composes `sheet`, writes it to `-o` (or `default`) and reports size and time (`note` goes
/// before the time, e.g. "5 meshes, ").
fn write_sheet(
    sheet: Sheet,
    c: &Common,
    default: String,
    note: &str,
    t0: Instant,
    ctx: &Ctx,
) -> Result<()> {
    let img = sheet.compose()?;
    let out = output(c, default);
    img.write_png(&out)?;
    ctx.progress.info(format!(
        "wrote {} ({}×{}, {note}{:.1} s)",
        out.display(),
        img.width,
        img.height,
        t0.elapsed().as_secs_f64()
    ));
    Ok(())
}

fn run_saliency(mesh: &TriMesh, p: &Params, progress: &Progress) -> Result<MeshSaliency> {
    let p = Params {
        keep_features: true,
        ..p.clone()
    };
    saliency_mesh(mesh, &p, progress)
}

fn rank_caption(r: &RankUsed) -> String {
    if r.auto {
        format!("r = {} (auto)", r.rank)
    } else {
        format!("r = {}", r.rank)
    }
}

/// The global ranks of Fig. 3: five consecutive ranks centred on the estimate `est`, shifted
/// to stay below the numerical rank `nr` (where the sparse part is only rounding noise) and at
/// or above 1.
fn ranks_around(est: usize, nr: usize) -> Vec<RankChoice> {
    let hi = (est + 2).min(nr.saturating_sub(1)).max(5);
    let lo = hi.saturating_sub(4).max(1);
    (lo..=hi).map(RankChoice::Fixed).collect()
}

/// The rank of the largest component.
fn main_rank(sal: &MeshSaliency, sub: Subspace) -> Result<&RankUsed> {
    sal.components
        .iter()
        .find_map(|c| c.result.as_ref())
        .map(|r| match sub {
            Subspace::Local => &r.rank_local,
            Subspace::Global => &r.rank_global,
        })
        .ok_or_else(|| Error::invalid("no component has a saliency"))
}

/// One row of a rank sweep: the saliency at each rank, with captions; a rank equal to the
/// automatic estimate is marked, and reuses the automatic run when that is what was asked.
fn sweep_row(
    sal: &MeshSaliency,
    n: usize,
    sub: Subspace,
    ranks: &[RankChoice],
    p: &Params,
    painter: &Painter<'_>,
    progress: &Progress,
) -> Result<Vec<Panel>> {
    let est = main_rank(sal, sub)?.rank;
    let runs = sal.at_ranks(n, sub, ranks, p, progress)?;
    runs.iter()
        .map(|(values, used)| {
            let mut cap = rank_caption(used);
            if !used.auto && used.rank == est {
                cap += " = auto";
            }
            Ok(painter.panel(values)?.caption(cap))
        })
        .collect()
}

fn ranks(a: &RanksArgs, ctx: &Ctx) -> Result<()> {
    let t0 = Instant::now();
    check_common(&a.common)?;
    let view = one_view(&a.view)?;
    let up: Up = a.up.parse()?;
    let local_ranks = parse_ranks(&a.local_ranks, "--local-ranks")?;
    let global_given = a
        .global_ranks
        .as_deref()
        .map(|s| parse_ranks(s, "--global-ranks"))
        .transpose()?;
    let input = load(a.mesh.as_deref(), ctx)?;
    let mesh = &input.clean.mesh;
    let n = mesh.n_vertices();
    let p = params(&a.common, ctx);
    let sal = run_saliency(mesh, &p, &ctx.progress)?;
    let global_ranks = match global_given {
        Some(r) => r,
        None => {
            let g = main_rank(&sal, Subspace::Global)?;
            ranks_around(g.rank, g.numerical_rank)
        }
    };
    let painter = Painter {
        mesh,
        view,
        opts: render_opts(a.common.size, up),
        cmap: a.common.colormap,
    };
    let local = sweep_row(
        &sal,
        n,
        Subspace::Local,
        &local_ranks,
        &p,
        &painter,
        &ctx.progress,
    )?;
    let global = sweep_row(
        &sal,
        n,
        Subspace::Global,
        &global_ranks,
        &p,
        &painter,
        &ctx.progress,
    )?;
    let est_l = main_rank(&sal, Subspace::Local)?.rank;
    let est_g = main_rank(&sal, Subspace::Global)?.rank;
    let title = a.common.title.clone().unwrap_or_else(|| {
        format!(
            "{} — saliency by rank r (estimates: local {est_l}, global {est_g})",
            input.stem
        )
    });
    let s = sheet(a.common.size, &title, a.common.colormap)
        .row("local", local)
        .row("global", global);
    write_sheet(
        s,
        &a.common,
        format!("{}.ranks.png", input.stem),
        "",
        t0,
        ctx,
    )
}

/// A comma-separated per-mesh option: one value for all meshes or one per mesh.
fn per_mesh<T>(s: &str, n: usize, flag: &str, parse: impl Fn(&str) -> Result<T>) -> Result<Vec<T>>
where
    T: Clone,
{
    let items: Vec<&str> = s.split(',').map(str::trim).collect();
    let v: Vec<T> = items.iter().map(|t| parse(t)).collect::<Result<_>>()?;
    match v.len() {
        1 => Ok(vec![v[0].clone(); n]),
        k if k == n => Ok(v),
        k => Err(Error::usage(format!(
            "{flag} has {k} values for {n} meshes (give one, or one per mesh)"
        ))),
    }
}

fn gallery(a: &GalleryArgs, ctx: &Ctx) -> Result<()> {
    let t0 = Instant::now();
    check_common(&a.common)?;
    let k = a.meshes.len();
    let views = match parse_views(&a.views)? {
        v if v.len() == 1 => vec![v[0]; k],
        v if v.len() == k => v,
        v => {
            return Err(Error::usage(format!(
                "--views has {} views for {k} meshes (give one, or one per mesh)",
                v.len()
            )));
        }
    };
    let ups = per_mesh(&a.up, k, "--up", |s| s.parse::<Up>())?;
    let p = params(&a.common, ctx);
    let (mut local, mut global) = (Vec::with_capacity(k), Vec::with_capacity(k));
    for (i, path) in a.meshes.iter().enumerate() {
        let input = load(Some(path), ctx)?;
        let mesh = &input.clean.mesh;
        ctx.progress.info(format!(
            "{}: {} vertices",
            path.display(),
            mesh.n_vertices()
        ));
        let sal = saliency_mesh(mesh, &p, &ctx.progress)?;
        let painter = Painter {
            mesh,
            view: views[i],
            opts: render_opts(a.common.size, ups[i]),
            cmap: a.common.colormap,
        };
        let rl = main_rank(&sal, Subspace::Local)?;
        let rg = main_rank(&sal, Subspace::Global)?;
        local.push(
            painter
                .panel(&sal.local)?
                .title(input.stem.clone())
                .caption(rank_caption(rl)),
        );
        global.push(painter.panel(&sal.global)?.caption(rank_caption(rg)));
    }
    let title = a
        .common
        .title
        .clone()
        .unwrap_or_else(|| "Local (Eq. 7) and global (Eq. 8) saliency".into());
    let s = sheet(a.common.size, &title, a.common.colormap)
        .row("local", local)
        .row("global", global);
    let note = format!("{k} meshes, ");
    write_sheet(s, &a.common, "gallery.png".into(), &note, t0, ctx)
}

/// The saliency of `method` on a clean mesh (#V), with a caption for the panel.
fn method_saliency(
    method: Method,
    mesh: &TriMesh,
    p: &Params,
    progress: &Progress,
) -> Result<(Vec<f64>, String)> {
    match method {
        Method::Lowrank => {
            let sal = saliency_mesh(mesh, p, progress)?;
            let cap = format!("local, {}", rank_caption(main_rank(&sal, Subspace::Local)?));
            Ok((sal.local, cap))
        }
        Method::Lee2005 => {
            let r = lee2005_mesh(mesh, &Lee2005Params::default(), progress)?;
            Ok((r.saliency, "σ = 2, 3, 4, 5, 6 ε".into()))
        }
        Method::Song2014 => {
            let sp = Song2014Params::default();
            let r = song2014(mesh, &sp, par_for_threads(p.threads), progress)?;
            let k = r.components.iter().map(|c| c.eigenpairs).max().unwrap_or(0);
            Ok((r.saliency, format!("t = 1-5 ε², {k} eigenpairs")))
        }
    }
}

fn compare(a: &CompareArgs, ctx: &Ctx) -> Result<()> {
    let t0 = Instant::now();
    check_common(&a.common)?;
    let view = one_view(&a.view)?;
    let up: Up = a.up.parse()?;
    let input = load(a.mesh.as_deref(), ctx)?;
    let mesh = &input.clean.mesh;
    let p = params(&a.common, ctx);
    let painter = Painter {
        mesh,
        view,
        opts: render_opts(a.common.size, up),
        cmap: a.common.colormap,
    };
    let mut panels = Vec::new();
    for method in Method::ALL {
        let t = Instant::now();
        let (values, cap) = method_saliency(method, mesh, &p, &ctx.progress)?;
        let secs = t.elapsed().as_secs_f64();
        panels.push(
            painter
                .panel(&values)?
                .title(method.title())
                .caption(format!("{cap}; {secs:.1} s")),
        );
    }
    let title = a
        .common
        .title
        .clone()
        .unwrap_or_else(|| format!("{} — saliency methods", input.stem));
    let s = sheet(a.common.size, &title, a.common.colormap).row("", panels);
    write_sheet(
        s,
        &a.common,
        format!("{}.compare.png", input.stem),
        "",
        t0,
        ctx,
    )
}
