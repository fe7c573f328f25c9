//! Known answers of the saliency pipeline (issue 3): bumps on a smooth sphere are the local
//! saliency peaks; among several identical parts one different part stands out globally.

use meshsal::mesh::generate::{Bump, bumpy_sphere, demo, demo_bumps};
use meshsal::mesh::{dot, norm, scale};
use meshsal::saliency::{Params, saliency};
use meshsal::{Progress, TriMesh};

fn params() -> Params {
    Params {
        threads: 2,
        ..Params::default()
    }
}

/// Angle between the direction of `p` and the unit direction `c`.
fn angle(p: [f64; 3], c: [f64; 3]) -> f64 {
    dot(scale(p, 1.0 / norm(p)), c).clamp(-1.0, 1.0).acos()
}

fn unit(c: [f64; 3]) -> [f64; 3] {
    scale(c, 1.0 / norm(c))
}

/// Indices of the `frac` largest values.
fn top(values: &[f64], frac: f64) -> Vec<usize> {
    let k = ((values.len() as f64) * frac).round() as usize;
    let mut idx: Vec<usize> = (0..values.len()).collect();
    idx.sort_by(|&a, &b| values[b].total_cmp(&values[a]).then(a.cmp(&b)));
    idx.truncate(k);
    idx
}

#[test]
fn bumps_are_the_local_saliency_peaks() {
    // six Gaussian bumps of different widths and heights on a smooth sphere
    let bumps = [
        Bump {
            center: [1.0, 0.2, 0.1],
            width: 0.25,
            height: 0.20,
        },
        Bump {
            center: [-0.3, 1.0, 0.2],
            width: 0.18,
            height: 0.15,
        },
        Bump {
            center: [0.1, -0.4, 1.0],
            width: 0.12,
            height: 0.10,
        },
        Bump {
            center: [-1.0, -0.5, -0.3],
            width: 0.30,
            height: 0.25,
        },
        Bump {
            center: [0.2, -1.0, -0.6],
            width: 0.15,
            height: 0.12,
        },
        Bump {
            center: [0.4, 0.5, -1.0],
            width: 0.10,
            height: 0.08,
        },
    ];
    let mesh = bumpy_sphere(5, &bumps);
    let s = saliency(&mesh, &params(), &Progress::hidden()).unwrap();
    let centers: Vec<[f64; 3]> = bumps.iter().map(|b| unit(b.center)).collect();
    let on_bump = |i: usize| {
        bumps
            .iter()
            .zip(&centers)
            .any(|(b, &c)| angle(mesh.vertices[i], c) <= 2.5 * b.width)
    };
    let area_share =
        (0..mesh.n_vertices()).filter(|&i| on_bump(i)).count() as f64 / mesh.n_vertices() as f64;
    let t = top(&s.local, 0.05);
    let precision = t.iter().filter(|&&i| on_bump(i)).count() as f64 / t.len() as f64;
    eprintln!(
        "bump sphere: top-5% local precision {precision:.3} (bumps cover {:.1}% of the vertices), \
         ranks local {} global {}",
        100.0 * area_share,
        s.rank_local.rank,
        s.rank_global.rank
    );
    assert!(precision >= 0.9, "precision {precision}");
    // every bump is found: each holds at least one top-5% vertex
    for (b, &c) in bumps.iter().zip(&centers) {
        assert!(
            t.iter()
                .any(|&i| angle(mesh.vertices[i], c) <= 2.5 * b.width),
            "bump at {:?} has no top-5% vertex",
            b.center
        );
    }
}

/// Mean of `values` over the vertices within `radius` (radians) of the direction `c`.
fn part_mean(mesh: &TriMesh, values: &[f64], c: [f64; 3], radius: f64) -> f64 {
    let c = unit(c);
    let idx: Vec<usize> = (0..mesh.n_vertices())
        .filter(|&i| angle(mesh.vertices[i], c) <= radius)
        .collect();
    assert!(!idx.is_empty());
    idx.iter().map(|&i| values[i]).sum::<f64>() / idx.len() as f64
}

#[test]
fn the_odd_part_stands_out_globally() {
    // the demo mesh: four identical legs (bumps 0..4) and one different limb (bump 4)
    let mesh = demo();
    let bumps = demo_bumps();
    let s = saliency(&mesh, &params(), &Progress::hidden()).unwrap();
    let odd = part_mean(&mesh, &s.global, bumps[4].center, 2.0 * bumps[4].width);
    let legs: Vec<f64> = bumps[..4]
        .iter()
        .map(|b| part_mean(&mesh, &s.global, b.center, 2.0 * b.width))
        .collect();
    eprintln!(
        "demo: mean global saliency odd limb {odd:.4}, legs {legs:.4?} (ranks local {} global {})",
        s.rank_local.rank, s.rank_global.rank
    );
    for (k, &l) in legs.iter().enumerate() {
        assert!(odd > l, "leg {k}: {l} >= odd limb {odd}");
    }
}
