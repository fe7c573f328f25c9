//! Invariance of the saliency (the paper claims rotation-, scale- and sampling-insensitivity;
//! issue 3): rigid motion + uniform scale, vertex permutation, Loop subdivision.
//!
//! The subdivision tests need `../shared` (real meshes) and skip with a notice without it.

use meshsal::io::read_clean_mesh;
use meshsal::mesh::generate::{demo, loop_subdivide, permute_vertices, similarity};
use meshsal::saliency::{Params, Saliency, pearson, saliency, top_overlap};
use meshsal::testdata::{shared_mesh, shared_or_skip};
use meshsal::{Progress, TriMesh};

fn params() -> Params {
    Params {
        threads: 2,
        ..Params::default()
    }
}

fn run(mesh: &TriMesh) -> Saliency {
    saliency(mesh, &params(), &Progress::hidden()).unwrap()
}

#[test]
fn rigid_motion_and_scale_do_not_change_saliency() {
    let mesh = demo();
    let a = run(&mesh);
    let b = run(&similarity(&mesh, 37.5, [4.0, -120.0, 9.5]));
    let (pl, pg) = (pearson(&a.local, &b.local), pearson(&a.global, &b.global));
    eprintln!(
        "demo rotated+scaled: Pearson local {pl:.6} global {pg:.6}; ranks {} {} vs {} {}",
        a.rank_local.rank, a.rank_global.rank, b.rank_local.rank, b.rank_global.rank
    );
    assert_eq!(a.rank_local.rank, b.rank_local.rank);
    assert_eq!(a.rank_global.rank, b.rank_global.rank);
    assert!(pl >= 0.999 && pg >= 0.999, "local {pl} global {pg}");
}

#[test]
fn vertex_permutation_permutes_the_values() {
    let mesh = demo();
    let n = mesh.n_vertices();
    // a fixed pseudo-random permutation: new vertex j is old vertex perm[j]
    let mut perm: Vec<usize> = (0..n).collect();
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    for i in (1..n).rev() {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        perm.swap(i, (state % (i as u64 + 1)) as usize);
    }
    let (mut permuted, inv) = permute_vertices(&mesh, &perm);
    permuted.faces.reverse();
    let a = run(&mesh);
    let b = run(&permuted);
    assert_eq!(a.rank_local.rank, b.rank_local.rank);
    assert_eq!(a.rank_global.rank, b.rank_global.rank);
    for (name, x, y) in [
        ("local", &a.local, &b.local),
        ("global", &a.global, &b.global),
    ] {
        let max = x.iter().cloned().fold(0.0, f64::max);
        let worst = (0..n).map(|o| (x[o] - y[inv[o]]).abs()).fold(0.0, f64::max);
        eprintln!("permuted demo, {name}: max |difference| {worst:.3e} (max value {max:.3e})");
        assert!(worst <= 1e-6 * max, "{name}: {worst} vs max {max}");
    }
}

/// Saliency of a mesh and of its Loop subdivision, compared on the original vertices.
fn subdivision_agreement(name: &str) -> Option<[(f64, f64); 2]> {
    shared_or_skip(name)?;
    let path = shared_mesh(name)?;
    let mesh = read_clean_mesh(&path).unwrap().mesh;
    let fine = loop_subdivide(&mesh);
    let a = run(&mesh);
    let b = run(&fine);
    let n = mesh.n_vertices();
    let out = [(&a.local, &b.local), (&a.global, &b.global)].map(|(x, y)| {
        let y = &y[..n];
        (pearson(x, y), top_overlap(x, y, 0.10))
    });
    eprintln!(
        "{name} vs Loop-subdivided ({} → {} vertices): local Pearson {:.3} top-10% overlap {:.3}; \
         global Pearson {:.3} overlap {:.3}; ranks {}/{} vs {}/{}",
        n,
        fine.n_vertices(),
        out[0].0,
        out[0].1,
        out[1].0,
        out[1].1,
        a.rank_local.rank,
        a.rank_global.rank,
        b.rank_local.rank,
        b.rank_global.rank
    );
    Some(out)
}

#[test]
fn loop_subdivision_keeps_the_saliency_irregular_mesh() {
    let Some(r) = subdivision_agreement("max-planck-decimated.obj") else {
        return;
    };
    for (p, o) in r {
        assert!(p >= 0.8 && o >= 0.7, "Pearson {p} overlap {o}");
    }
}

#[test]
fn loop_subdivision_keeps_the_saliency_smooth_scan() {
    let Some(r) = subdivision_agreement("fertility.off") else {
        return;
    };
    for (p, o) in r {
        assert!(p >= 0.8 && o >= 0.7, "Pearson {p} overlap {o}");
    }
}
