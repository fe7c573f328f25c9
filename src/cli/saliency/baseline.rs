//! `meshsal saliency MESH --method lee2005|song2014`: a baseline of the paper's Fig. 4, with the
//! outputs of the default method named after it (`saliency.csv` with `vertex,<method>`,
//! `<method>.npy`, `<method>.ply`, `<method>.png` with `--render`, `viewer.html` with `--html`,
//! `timings.json`).

use super::{Args, Ctx, Input, render_pictures, write_fields};
use meshsal::baselines::{Lee2005Params, Method, Song2014Params, lee2005_mesh, song2014};
use meshsal::io::atomic;
use meshsal::linalg::par_for_threads;
use meshsal::{Error, Result};
use serde_json::{Value, json};
use std::path::Path;
use std::time::Instant;

/// The saliency of a baseline on the clean mesh (#V clean values) and what to record of it.
fn compute(method: Method, input: &Input, ctx: &Ctx) -> Result<(Vec<f64>, Value)> {
    let mesh = &input.clean.mesh;
    match method {
        Method::Lee2005 => {
            let p = Lee2005Params::default();
            let r = lee2005_mesh(mesh, &p, &ctx.progress)?;
            Ok((r.saliency, json!({ "parameters": format!("{p:?}") })))
        }
        Method::Song2014 => {
            let p = Song2014Params::default();
            let r = song2014(mesh, &p, par_for_threads(ctx.threads), &ctx.progress)?;
            let comps: Vec<Value> = r
                .components
                .iter()
                .map(|c| {
                    json!({
                        "vertices": c.vertices,
                        "solved_vertices": c.solved_vertices,
                        "eigenpairs": c.eigenpairs,
                    })
                })
                .collect();
            Ok((
                r.saliency,
                json!({ "parameters": format!("{p:?}"), "components": comps }),
            ))
        }
        Method::Lowrank => Err(Error::usage(
            "lowrank is the paper's pipeline, not a baseline",
        )),
    }
}

pub(super) fn run(args: &Args, ctx: &Ctx, input: &Input, out: &Path, t0: Instant) -> Result<()> {
    let method = args.method;
    let name = method.name();
    if args.features {
        return Err(Error::usage(format!(
            "--features belongs to --method lowrank (the shape features), not to {name}"
        )));
    }
    let t_sal = Instant::now();
    let (values, record) = compute(method, input, ctx).map_err(|e| e.naming(&input.name))?;
    let secs_saliency = t_sal.elapsed().as_secs_f64();
    let cm = &input.clean;
    let v = cm.to_input_vertices(&values, 0.0);

    atomic::create_dir(out)?;
    write_fields(out, input, &[(name, &v)])?;
    if args.render {
        render_pictures(out, input, &[(name, &v)])?;
    }
    if args.html {
        let l = meshsal::operators::cotan_laplacian(&cm.mesh);
        let m = meshsal::operators::mass_voronoi(&cm.mesh);
        let h = meshsal::operators::mean_curvature(&cm.mesh, &l, &m);
        let label = format!("{name} saliency");
        meshsal::render::html::write_viewer(
            &out.join("viewer.html"),
            &cm.mesh,
            &[(label.as_str(), values.as_slice()), ("mean curvature", &h)],
            &meshsal::render::html::ViewerOptions {
                title: format!("meshsal — {} — {}", input.name, method.title()),
                ..Default::default()
            },
        )?;
    }
    let total = t0.elapsed().as_secs_f64();
    let doc = json!({
        "mesh": input.name,
        "method": name,
        "n": input.raw.n_vertices(),
        "faces": input.raw.n_faces(),
        "n_clean": cm.mesh.n_vertices(),
        "faces_clean": cm.mesh.n_faces(),
        "saliency": secs_saliency,
        "total": total,
        "threads": ctx.threads,
        "details": record,
    });
    let text = serde_json::to_string_pretty(&doc)
        .map_err(|e| Error::other(format!("timings.json: {e}")))?;
    atomic::write_bytes_atomic(&out.join("timings.json"), text.as_bytes())?;
    println!(
        "mesh      {} — {} vertices, {} faces",
        input.name,
        cm.mesh.n_vertices(),
        cm.mesh.n_faces()
    );
    println!("method    {name} ({})", method.describe());
    println!("time      saliency {secs_saliency:.2} s, total {total:.2} s");
    println!("output    {}/", out.display());
    Ok(())
}
