//! `meshsal spectrum MESH [-k 200] [-o DIR]`: the k smallest eigenpairs of `L φ = λ M φ`
//! (Eq. 1–2) and the low-frequency model (Eq. 1), written per input vertex.
//!
//! Outputs in DIR (default `<mesh stem>.spectrum/`):
//! - `eigenvalues.csv`: one value per line, ascending (λ₁ ≈ 0 included);
//! - `eigenvectors.npy`: #V_in by k, f64, C order, one row per input vertex in file order
//!   (welded duplicates repeat their vertex's row, unreferenced vertices get 0), M-orthonormal;
//! - `lowfreq.ply`: the input mesh (its vertex order and faces) with the positions V^m;
//! - `timings.json`: seconds per stage, n, k, max residual, the solver's report.
//!
//! A mesh of several connected components gets one spectrum per component; the columns of
//! all components are merged in ascending order of eigenvalue (each column is an eigenvector
//! of the whole mesh, zero outside its component).

use super::Ctx;
use meshsal::io::atomic::{create_dir, write_atomic};
use meshsal::io::{load_mesh_with, npy::write_npy_2d, ply::write_ply};
use meshsal::linalg::par_for_threads;
use meshsal::mesh::clean::clean;
use meshsal::spectrum::{SpectrumReport, eigs_per_component, lowfreq_components};
use meshsal::{Error, Result, TriMesh};
use serde::Serialize;
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Mesh file (.obj, .off, .ply, .stl).
    pub mesh: PathBuf,
    /// Number of eigenpairs, counting the constant mode (clamped to #V − 1 per component).
    #[arg(short = 'k', long = "eigen", default_value_t = 200)]
    pub k: usize,
    /// Output folder (default: `<mesh stem>.spectrum/` next to the current directory).
    #[arg(short = 'o', long = "output", value_name = "DIR")]
    pub output: Option<PathBuf>,
}

#[derive(Serialize)]
struct Timings {
    mesh: String,
    n: usize,
    n_input_vertices: usize,
    faces: usize,
    k: usize,
    components: usize,
    max_residual: f64,
    orth_err: f64,
    seconds: Stages,
    spectra: Vec<SpectrumReport>,
}

#[derive(Serialize, Default)]
struct Stages {
    read: f64,
    clean: f64,
    spectrum: f64,
    lowfreq: f64,
    write: f64,
    total: f64,
}

/// Largest total size of `eigenvectors.npy` we agree to build in memory.
const MAX_EIGENVECTOR_BYTES: usize = 4 << 30;

pub fn run(args: &Args, ctx: &Ctx) -> Result<()> {
    let t_all = Instant::now();
    let mut st = Stages::default();
    if args.k == 0 {
        return Err(Error::usage("-k must be at least 1"));
    }
    let t = Instant::now();
    let raw = load_mesh_with(&args.mesh, &ctx.read)?.mesh;
    st.read = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let c = clean(&raw);
    st.clean = t.elapsed().as_secs_f64();
    if c.mesh.n_faces() == 0 {
        return Err(Error::input(&args.mesh, "no usable faces"));
    }
    ctx.read.check_clean(&args.mesh, c.mesh.n_vertices())?;
    if c.stats.unreferenced_vertices > 0 {
        ctx.progress.warn(format!(
            "{} unreferenced vertices: their eigenvector rows are 0",
            c.stats.unreferenced_vertices
        ));
    }
    let dir = match &args.output {
        Some(d) => d.clone(),
        None => {
            let stem = args
                .mesh
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "mesh".into());
            PathBuf::from(format!("{stem}.spectrum"))
        }
    };

    let t = Instant::now();
    let par = par_for_threads(ctx.threads);
    let comps = eigs_per_component(&c.mesh, args.k, par, &ctx.progress)?;
    st.spectrum = t.elapsed().as_secs_f64();
    if comps.len() > 1 {
        ctx.progress.warn(format!(
            "{} connected components: one spectrum each",
            comps.len()
        ));
    }
    for (i, comp) in comps.iter().enumerate() {
        match &comp.spectrum {
            None => ctx.progress.warn(format!(
                "component {i} ({} vertices) is too small for a spectrum: its rows are 0",
                comp.vertices.len()
            )),
            Some(s) => {
                if let Some(req) = s.report.clamped_from {
                    ctx.progress.warn(format!(
                        "component {i} has {} vertices: k clamped from {req} to {}",
                        comp.vertices.len(),
                        s.report.k
                    ));
                }
            }
        }
    }
    let t = Instant::now();
    let vm = lowfreq_components(&c.mesh.vertices, &comps);
    st.lowfreq = t.elapsed().as_secs_f64();

    // merge the columns of all components by ascending eigenvalue
    let mut cols: Vec<(f64, usize, usize)> = Vec::new(); // (λ, component, column)
    for (ci, comp) in comps.iter().enumerate() {
        if let Some(s) = &comp.spectrum {
            cols.extend(s.values.iter().enumerate().map(|(j, &l)| (l, ci, j)));
        }
    }
    cols.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let n_in = raw.n_vertices();
    let kk = cols.len();
    if n_in.saturating_mul(kk).saturating_mul(8) > MAX_EIGENVECTOR_BYTES {
        return Err(Error::resource(format!(
            "eigenvectors.npy would hold {n_in} × {kk} values (more than {} GiB)",
            MAX_EIGENVECTOR_BYTES >> 30
        )));
    }
    // clean vertex → (component, local index)
    let mut where_clean = vec![(usize::MAX, 0usize); c.mesh.n_vertices()];
    for (ci, comp) in comps.iter().enumerate() {
        for (local, &v) in comp.vertices.iter().enumerate() {
            where_clean[v] = (ci, local);
        }
    }
    let mut data = vec![0.0f64; n_in * kk];
    for (i, m) in c.vertex_map.iter().enumerate() {
        let Some(v) = *m else { continue };
        let (ci, local) = where_clean[v];
        let row = &mut data[i * kk..(i + 1) * kk];
        for (col, &(_, cc, j)) in cols.iter().enumerate() {
            if cc == ci {
                if let Some(s) = &comps[ci].spectrum {
                    row[col] = s.vectors[(local, j)];
                }
            }
        }
    }

    let t = Instant::now();
    create_dir(&dir)?;
    write_atomic(&dir.join("eigenvalues.csv"), |w| {
        for &(l, _, _) in &cols {
            writeln!(w, "{l:e}")?;
        }
        Ok(())
    })?;
    write_npy_2d(&dir.join("eigenvectors.npy"), n_in, kk, &data)?;
    // lowfreq.ply: the input mesh with V^m at every referenced input vertex
    let mut vin = raw.vertices.clone();
    for (i, m) in c.vertex_map.iter().enumerate() {
        if let Some(v) = *m {
            vin[i] = vm[v];
        }
    }
    write_ply(
        &dir.join("lowfreq.ply"),
        &TriMesh::new(vin, raw.faces.clone()),
        None,
        &[],
    )?;
    st.write = t.elapsed().as_secs_f64();
    st.total = t_all.elapsed().as_secs_f64();

    let reports: Vec<SpectrumReport> = comps
        .iter()
        .filter_map(|c| c.spectrum.as_ref().map(|s| s.report.clone()))
        .collect();
    let timings = Timings {
        mesh: args.mesh.display().to_string(),
        n: c.mesh.n_vertices(),
        n_input_vertices: n_in,
        faces: c.mesh.n_faces(),
        k: kk,
        components: comps.len(),
        max_residual: reports
            .iter()
            .map(|r| r.max_rel_residual)
            .fold(0.0, f64::max),
        orth_err: reports.iter().map(|r| r.orth_err).fold(0.0, f64::max),
        seconds: st,
        spectra: reports,
    };
    let json = serde_json::to_string_pretty(&timings)
        .map_err(|e| Error::other(format!("timings.json: {e}")))?;
    write_atomic(&dir.join("timings.json"), |w| w.write_all(json.as_bytes()))?;

    let s = &timings.seconds;
    ctx.progress.info(format!(
        "{}: n {}, k {}, max residual {:.1e}, orthonormality {:.1e}",
        args.mesh.display(),
        timings.n,
        kk,
        timings.max_residual,
        timings.orth_err
    ));
    ctx.progress.info(format!(
        "seconds: read {:.3}, clean {:.3}, spectrum {:.3}, lowfreq {:.3}, write {:.3}, total {:.3} → {}",
        s.read,
        s.clean,
        s.spectrum,
        s.lowfreq,
        s.write,
        s.total,
        dir.display()
    ));
    Ok(())
}
