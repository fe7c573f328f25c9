//! The evidence behind the default feature scaling and rank rule (README, "Defaults"):
//! `cargo run --release --example defaults_evidence -- [MESH…]` (default: the two shared meshes
//! of issue 3, `max-planck-decimated.obj` and `fertility.off`).
//!
//! For each mesh, the features of the mesh and of its Loop subdivision are computed once; then for
//! each scaling (none = the literal paper, row-std per level = the default, row-std joint) and
//! each rank rule (the automatic estimate of §5.1, and fixed ranks) the local and global saliency
//! are compared on the original vertices: Pearson and top-10% overlap. A scaling / rank rule
//! that is a property of the shape, not of its sampling, keeps both high.
use meshsal::Progress;
use meshsal::descriptor::Scaling;
use meshsal::io::read_clean_mesh;
use meshsal::mesh::generate::loop_subdivide;
use meshsal::saliency::{
    Params, RankChoice, Subspace, pearson, saliency, saliency_at_ranks, top_overlap,
};
use meshsal::testdata::shared_mesh;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let names = if args.is_empty() {
        vec![
            "max-planck-decimated.obj".to_string(),
            "fertility.off".to_string(),
        ]
    } else {
        args
    };
    let base = Params {
        threads: 2,
        keep_features: true,
        rank_local: RankChoice::Fixed(1),
        rank_global: RankChoice::Fixed(1),
        ..Params::default()
    };
    let hidden = Progress::hidden();
    println!(
        "| mesh | scaling | ranks | local Pearson | local top-10% | global Pearson | global top-10% | r (orig → subdiv) |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for name in &names {
        let path = shared_mesh(name).unwrap_or_else(|| std::path::PathBuf::from(name));
        let mesh = read_clean_mesh(&path).expect("mesh").mesh;
        let fine = loop_subdivide(&mesh);
        let n = mesh.n_vertices();
        let fa = saliency(&mesh, &base, &hidden).unwrap().features.unwrap();
        let fb = saliency(&fine, &base, &hidden).unwrap().features.unwrap();
        for (sname, scaling) in [
            ("none", Scaling::None),
            ("row-std", Scaling::RowStd),
            ("row-std-joint", Scaling::RowStdJoint),
        ] {
            let p = Params {
                scaling,
                ..base.clone()
            };
            for (rname, rl, rg) in [
                ("auto", RankChoice::Auto, RankChoice::Auto),
                ("3 / 24", RankChoice::Fixed(3), RankChoice::Fixed(24)),
            ] {
                let mut cells = vec![];
                let mut ranks = vec![];
                for (sub, r) in [(Subspace::Local, rl), (Subspace::Global, rg)] {
                    let a = saliency_at_ranks(&fa, sub, &[r], &p, &hidden)
                        .unwrap()
                        .remove(0);
                    let b = saliency_at_ranks(&fb, sub, &[r], &p, &hidden)
                        .unwrap()
                        .remove(0);
                    let y = &b.values[..n];
                    cells.push(format!(
                        "{:.2} | {:.2}",
                        pearson(&a.values, y),
                        top_overlap(&a.values, y, 0.10)
                    ));
                    ranks.push(format!("{}→{}", a.rank.rank, b.rank.rank));
                }
                println!(
                    "| {name} | {sname} | {rname} | {} | {} | {} |",
                    cells[0],
                    cells[1],
                    ranks.join(", ")
                );
            }
        }
    }
}
