//! `meshsal saliency [MESH] [-o DIR] [--method lowrank|lee2005|song2014] [--rank-local N|auto]
//! [--rank-global N|auto] [--eigen 200] [--scaling …] [--features] [--render] [--html]`: the
//! paper's method end to end, or one of the baselines it compares with ([`baseline`]).
//!
//! Output contract (other tools rely on it): DIR (default `<mesh stem>.saliency/`) holds
//! `saliency.csv` (`vertex,local,global`, one row per input vertex in file order, raw values),
//! `local.npy`, `global.npy` (f64, #input vertices), `local.ply`, `global.ply` (the input mesh,
//! colormap in the vertex colors, the raw value as float property `quality`), with `--features`
//! `features.npy` (#input vertices by 322: raw f^h then f^l), and `timings.json`.
//! With `--method lee2005|song2014` the same outputs are named after the method:
//! `saliency.csv` (`vertex,<method>`), `<method>.npy`, `<method>.ply`, `<method>.png`.

mod baseline;

use super::Ctx;
use meshsal::baselines::Method;
use meshsal::descriptor::Scaling;
use meshsal::io::{self, atomic, csv, npy, ply};
use meshsal::mesh::clean::{CleanMesh, clean};
use meshsal::mesh::topology::EdgeTopology;
use meshsal::mesh::{TriMesh, generate};
use meshsal::render::colormap::{self, Colormap};
use meshsal::saliency::{MeshSaliency, Params, RankChoice, saliency_mesh};
use meshsal::{Error, Result};
use serde_json::json;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(clap::Args, Debug)]
#[command(after_help = "\
Without MESH it runs on the built-in demo mesh (a sphere with four identical legs, one odd limb
and three small bumps; 10,242 vertices) and writes demo.saliency/.
Outputs (DIR): saliency.csv (vertex,local,global), local.npy, global.npy, local.ply, global.ply
(vertex colors + float property `quality`), timings.json; features.npy with --features;
local.png, global.png with --render; viewer.html with --html.
--method lee2005|song2014 runs a baseline of the paper's Fig. 4 instead: saliency.csv
(vertex,<method>), <method>.npy, <method>.ply, timings.json, <method>.png with --render; the
rank, eigen, scaling, seed and prune options belong to lowrank and are not used.")]
pub struct Args {
    /// Mesh file (.obj, .off, .ply, .stl); default: the built-in demo mesh.
    pub mesh: Option<PathBuf>,
    /// Output folder (default: <mesh stem>.saliency/).
    #[arg(short = 'o', long)]
    pub output: Option<PathBuf>,
    /// Saliency method: lowrank (the paper), lee2005 (Lee, Varshney, Jacobs 2005) or song2014
    /// (Song, Liu, Martin, Rosin 2014).
    #[arg(long, default_value = "lowrank")]
    pub method: Method,
    /// Rank r of the local GoDec (Eq. 5, 7): `auto` (the §5.1 estimate) or an integer.
    #[arg(long, default_value = "auto")]
    pub rank_local: RankChoice,
    /// Rank r of the global GoDec (Eq. 5, 8): `auto` or an integer.
    #[arg(long, default_value = "auto")]
    pub rank_global: RankChoice,
    /// Eigenpairs m for the low-frequency model and the biharmonic distance (Eq. 1–2).
    #[arg(long, default_value_t = 200)]
    pub eigen: usize,
    /// Feature scaling before GoDec: row-std (default; each feature row divided by its standard
    /// deviation over the f^h and over the f^l columns), row-std-joint, none (the literal paper).
    #[arg(long, default_value = "row-std")]
    pub scaling: Scaling,
    /// Seed of GoDec's random projections and the rank estimate's k-means.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// GoDec iterations at most (Eq. 5; `GoDec.m`: 101).
    #[arg(long, default_value_t = 101, value_parser = clap::value_parser!(u64).range(1..=100_000))]
    pub godec_iterations: u64,
    /// GoDec's stall stop: checked every W iterations from 3W on, it stops when the mean error
    /// of the last W fell by less than 1% and S has settled (README "Defaults"); 0 runs to
    /// --godec-iterations, as `GoDec.m` does on real features.
    #[arg(long, default_value_t = 10)]
    pub godec_stall: usize,
    /// Also write features.npy (#V by 322: the raw f^h then f^l of each vertex).
    #[arg(long)]
    pub features: bool,
    /// Also write local.png and global.png (multi-view sheets).
    #[arg(long)]
    pub render: bool,
    /// Also write viewer.html (a self-contained page: rotate, zoom, switch fields).
    #[arg(long)]
    pub html: bool,
    /// Compute every distance (no tile prune; the result is identical, only slower).
    #[arg(long)]
    pub no_prune: bool,
}

/// The mesh to work on: read from a file, or the demo.
struct Input {
    name: String,
    stem: String,
    raw: TriMesh,
    clean: CleanMesh,
}

fn load(args: &Args, ctx: &Ctx) -> Result<Input> {
    match &args.mesh {
        Some(p) => {
            let raw = io::load_mesh_with(p, &ctx.read)?.mesh;
            let clean = clean(&raw);
            if clean.mesh.n_faces() == 0 {
                return Err(Error::input(p, "no usable faces (all degenerate or none)"));
            }
            ctx.read.check_clean(p, clean.mesh.n_vertices())?;
            let stem = p
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "mesh".into());
            Ok(Input {
                name: p.display().to_string(),
                stem,
                raw,
                clean,
            })
        }
        None => {
            let raw = generate::demo();
            let clean = clean(&raw);
            Ok(Input {
                name: "built-in demo mesh".into(),
                stem: "demo".into(),
                raw,
                clean,
            })
        }
    }
}

pub fn run(args: &Args, ctx: &Ctx) -> Result<()> {
    let t0 = Instant::now();
    let input = load(args, ctx)?;
    let out = args
        .output
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("{}.saliency", input.stem)));
    let cm = &input.clean;
    let st = cm.stats;
    if st.welded > 0 {
        ctx.progress.info(format!(
            "{}: welded {} duplicate vertices",
            input.name, st.welded
        ));
    }
    if st.degenerate_faces + st.duplicate_faces > 0 {
        ctx.progress.warn(format!(
            "{}: dropped {} degenerate and {} duplicate faces",
            input.name, st.degenerate_faces, st.duplicate_faces
        ));
    }
    if st.unreferenced_vertices > 0 {
        ctx.progress.warn(format!(
            "{}: {} vertices are used by no face; their saliency is 0",
            input.name, st.unreferenced_vertices
        ));
    }
    let nonmanifold = EdgeTopology::new(&cm.mesh).nonmanifold_edges().len();
    if nonmanifold > 0 {
        ctx.progress.warn(format!(
            "{}: {nonmanifold} non-manifold edges (three or more faces on an edge); processed \
             as they are (the cotan Laplacian sums over every face)",
            input.name
        ));
    }
    if args.method != Method::Lowrank {
        return baseline::run(args, ctx, &input, &out, t0);
    }
    let params = Params {
        eigen: args.eigen,
        rank_local: args.rank_local,
        rank_global: args.rank_global,
        scaling: args.scaling,
        seed: args.seed,
        godec_iter_max: args.godec_iterations as usize - 1,
        godec_stall_window: args.godec_stall,
        threads: ctx.threads,
        prune: !args.no_prune,
        keep_features: args.features,
        ..Params::default()
    };
    let sal = saliency_mesh(&cm.mesh, &params, &ctx.progress).map_err(|e| e.naming(&input.name))?;
    let local = cm.to_input_vertices(&sal.local, 0.0);
    let global = cm.to_input_vertices(&sal.global, 0.0);

    atomic::create_dir(&out)?;
    let n_in = input.raw.n_vertices();
    write_fields(&out, &input, &[("local", &local), ("global", &global)])?;
    if args.features {
        if let Some(f) = sal.features_row_major(cm.mesh.n_vertices()) {
            let w = f.len() / cm.mesh.n_vertices().max(1);
            let mut rows = vec![0.0; n_in * w];
            for (i, m) in cm.vertex_map.iter().enumerate() {
                if let Some(c) = m {
                    rows[i * w..(i + 1) * w].copy_from_slice(&f[c * w..(c + 1) * w]);
                }
            }
            npy::write_npy_2d(&out.join("features.npy"), n_in, w, &rows)?;
        }
    }
    if args.render {
        render_pictures(&out, &input, &[("local", &local), ("global", &global)])?;
    }
    if args.html {
        let fields = viewer_fields(cm, &local, &global);
        let refs: Vec<(&str, &[f64])> = fields.iter().map(|(n, v)| (*n, v.as_slice())).collect();
        meshsal::render::html::write_viewer(
            &out.join("viewer.html"),
            &cm.mesh,
            &refs,
            &meshsal::render::html::ViewerOptions {
                title: format!("meshsal — {}", input.name),
                ..Default::default()
            },
        )?;
    }
    let total = t0.elapsed().as_secs_f64();
    write_timings(&out, &input, &sal, &params, total)?;
    print_summary(&input, &out, &sal, total);
    Ok(())
}

/// `saliency.csv` (`vertex,<name>…`) and per field `<name>.npy` and `<name>.ply` (the input
/// mesh, colormap in the vertex colors, the raw value as float property `quality`).
///
/// - `fields`  (name, #input vertices values)
fn write_fields(out: &Path, input: &Input, fields: &[(&str, &[f64])]) -> Result<()> {
    let n_in = input.raw.n_vertices();
    let index: Vec<f64> = (0..n_in).map(|i| i as f64).collect();
    let header: Vec<&str> = std::iter::once("vertex")
        .chain(fields.iter().map(|f| f.0))
        .collect();
    let columns: Vec<&[f64]> = std::iter::once(index.as_slice())
        .chain(fields.iter().map(|f| f.1))
        .collect();
    csv::write_csv(&out.join("saliency.csv"), &header, &columns)?;
    for &(name, v) in fields {
        npy::write_npy_1d(&out.join(format!("{name}.npy")), v)?;
        let colors = colormap::map(v, Colormap::Inferno, colormap::value_range(v));
        ply::write_ply(
            &out.join(format!("{name}.ply")),
            &input.raw,
            Some(&colors),
            &[("quality", v)],
        )?;
    }
    Ok(())
}

/// Local, global and mean curvature per clean vertex, for the viewer.
fn viewer_fields(cm: &CleanMesh, local: &[f64], global: &[f64]) -> Vec<(&'static str, Vec<f64>)> {
    let l = meshsal::operators::cotan_laplacian(&cm.mesh);
    let m = meshsal::operators::mass_voronoi(&cm.mesh);
    let h = meshsal::operators::mean_curvature(&cm.mesh, &l, &m);
    vec![
        ("local saliency", cm.to_clean_vertices(local)),
        ("global saliency", cm.to_clean_vertices(global)),
        ("mean curvature", h),
    ]
}

/// One `<name>.png` multi-view sheet per field (#input vertices each).
fn render_pictures(out: &Path, input: &Input, fields: &[(&str, &[f64])]) -> Result<()> {
    use meshsal::render::camera::View;
    use meshsal::render::raster::{CLAY, RenderOptions};
    use meshsal::render::views::{ScalarField, render_views};
    let cm = &input.clean;
    let views = [View::Front, View::Back, View::Left, View::Right];
    let opts = RenderOptions::square(512);
    for &(name, v) in fields {
        let vals = cm.to_clean_vertices(v);
        let mut field = ScalarField::new(format!("{name} saliency"), &vals);
        field.cmap = Some(Colormap::Inferno);
        let img = render_views(
            &cm.mesh,
            Some(&field),
            CLAY,
            &views,
            &opts,
            Some(&format!("{} — {name} saliency", input.stem)),
        )?;
        img.write_png(&out.join(format!("{name}.png")))?;
    }
    Ok(())
}

fn write_timings(
    out: &Path,
    input: &Input,
    sal: &MeshSaliency,
    params: &Params,
    total: f64,
) -> Result<()> {
    let comps: Vec<serde_json::Value> = sal
        .components
        .iter()
        .map(|c| match &c.result {
            None => json!({"vertices": c.vertices.len(), "faces": c.faces, "skipped": true}),
            Some(r) => json!({
                "vertices": c.vertices.len(),
                "faces": c.faces,
                "rank_local": r.rank_local,
                "rank_global": r.rank_global,
                "godec_local": r.godec_local,
                "godec_global": r.godec_global,
                "dmax": r.dmax,
                "eigenpairs": r.spectrum.k,
                "spectrum_max_rel_residual": r.spectrum.max_rel_residual,
                "skipped": r.stream.fraction_skipped(),
                "tiles_skipped": r.stream.fraction_tiles_skipped(),
                "seconds": r.times,
            }),
        })
        .collect();
    let main = sal.components.iter().find_map(|c| c.result.as_ref());
    let t = &sal.times;
    let doc = json!({
        "mesh": input.name,
        "n": input.raw.n_vertices(),
        "faces": input.raw.n_faces(),
        "n_clean": input.clean.mesh.n_vertices(),
        "faces_clean": input.clean.mesh.n_faces(),
        "exp": t.exp, "dist": t.dist, "cont": t.cont, "loc": t.loc, "glo": t.glo,
        "total": total,
        "total_pipeline": t.total,
        "rank_local": main.map(|r| r.rank_local.rank),
        "rank_global": main.map(|r| r.rank_global.rank),
        "components": comps,
        "parameters": {
            "eigen": params.eigen,
            "levels": params.shape_context.levels,
            "level_divisor": params.shape_context.level_divisor,
            "bins": params.shape_context.bins,
            "local_contours": params.local_contours,
            "rank_local": params.rank_local.to_string(),
            "rank_global": params.rank_global.to_string(),
            "card_factor": params.card_factor,
            "scaling": params.scaling.name(),
            "godec_power": params.godec_power,
            "godec_iter_max": params.godec_iter_max,
            "godec_error_bound": params.godec_error_bound,
            "godec_stall_window": params.godec_stall_window,
            "godec_stall_tol": params.godec_stall_tol,
            "rank_clusters": params.rank.n_clusters,
            "rank_delta": params.rank.delta,
            "rank_stop_ratio": params.rank.stop_ratio,
            "rank_kmeans_restarts": params.rank.restarts,
            "rank_rtol": params.rank.rank_rtol,
            "seed": params.seed,
            "threads": params.threads,
            "prune": params.prune,
        },
    });
    let text = serde_json::to_string_pretty(&doc)
        .map_err(|e| Error::other(format!("timings.json: {e}")))?;
    atomic::write_bytes_atomic(&out.join("timings.json"), text.as_bytes())
}

fn print_summary(input: &Input, out: &Path, sal: &MeshSaliency, total: f64) {
    let cm = &input.clean;
    println!(
        "mesh      {} — {} vertices, {} faces{}",
        input.name,
        cm.mesh.n_vertices(),
        cm.mesh.n_faces(),
        if sal.components.len() > 1 {
            format!(", {} components", sal.components.len())
        } else {
            String::new()
        }
    );
    for (i, c) in sal.components.iter().enumerate() {
        let Some(r) = &c.result else { continue };
        let rk = |u: &meshsal::saliency::RankUsed| {
            if u.auto {
                format!(
                    "{} (auto: estimate {}{}, numerical rank {})",
                    u.rank,
                    u.raw.unwrap_or(u.rank),
                    if u.guarded { ", guarded" } else { "" },
                    u.numerical_rank
                )
            } else {
                format!("{} (given)", u.rank)
            }
        };
        let pre = if sal.components.len() > 1 {
            format!("[{}] ", i + 1)
        } else {
            String::new()
        };
        println!("{pre}rank      local {}", rk(&r.rank_local));
        println!("{pre}          global {}", rk(&r.rank_global));
    }
    let t = &sal.times;
    println!("stage     Exp     Dist    Cont    Loc     Glo     total (s)");
    println!(
        "          {:<7.2} {:<7.2} {:<7.2} {:<7.2} {:<7.2} {:.2}",
        t.exp, t.dist, t.cont, t.loc, t.glo, total
    );
    println!("output    {}/", out.display());
}
