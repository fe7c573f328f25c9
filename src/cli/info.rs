//! `meshsal info MESH`: one screen about a mesh file (counts, cleaning, topology, extent).

use super::Ctx;
use meshsal::Result;
use meshsal::io::load_mesh_with;
use meshsal::mesh::clean::clean;
use meshsal::mesh::topology::MeshReport;
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Mesh file (.obj, .off, .ply, .stl; other names are recognised by content).
    pub mesh: PathBuf,
}

pub fn run(args: &Args, ctx: &Ctx) -> Result<()> {
    let t0 = Instant::now();
    let loaded = load_mesh_with(&args.mesh, &ctx.read)?;
    let t_read = t0.elapsed().as_secs_f64();
    let c = clean(&loaded.mesh);
    let report = MeshReport::new(&c);
    let t_all = t0.elapsed().as_secs_f64();
    println!("file            {}", args.mesh.display());
    println!(
        "format          {} ({} bytes, read in {:.3} s, total {:.3} s)",
        loaded.format, loaded.file_bytes, t_read, t_all
    );
    if let Some(n) = loaded.corner_vertices {
        println!(
            "corners         {n} distinct (v, vt, vn) corners (vertices split at texture seams)"
        );
    }
    println!("{report}");
    Ok(())
}
