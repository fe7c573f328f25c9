//! Song et al. 2014 spectral saliency: properties a correct implementation must have.

use meshsal::Progress;
use meshsal::baselines::song2014::{Song2014Params, song2014, spectral_saliency};
use meshsal::linalg::Par;
use meshsal::mesh::generate::{Bump, bumpy_sphere, icosphere};
use meshsal::mesh::{TriMesh, dot, norm, scale};
use meshsal::saliency::pearson;

fn bumps() -> Vec<Bump> {
    vec![
        Bump {
            center: [1.0, 0.3, 0.2],
            width: 0.12,
            height: 0.25,
        },
        Bump {
            center: [-0.5, 0.8, 0.1],
            width: 0.08,
            height: 0.15,
        },
        Bump {
            center: [0.1, -0.6, 0.9],
            width: 0.18,
            height: 0.3,
        },
    ]
}

/// True for vertices within `reach` bump widths (angularly) of a bump apex.
fn on_bumps(m: &TriMesh, bumps: &[Bump], reach: f64) -> Vec<bool> {
    m.vertices
        .iter()
        .map(|v| {
            let u = scale(*v, 1.0 / norm(*v));
            bumps.iter().any(|b| {
                let c = scale(b.center, 1.0 / norm(b.center));
                dot(u, c).clamp(-1.0, 1.0).acos() < reach * b.width
            })
        })
        .collect()
}

fn top_fraction(x: &[f64], frac: f64) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..x.len()).collect();
    idx.sort_by(|&a, &b| x[b].total_cmp(&x[a]));
    idx.truncate(((x.len() as f64) * frac).ceil() as usize);
    idx
}

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

fn run(m: &TriMesh) -> Vec<f64> {
    song2014(m, &Song2014Params::default(), Par::Seq, &Progress::hidden())
        .unwrap()
        .saliency
}

/// The bumps are the salient regions: the maximum and most of the top 1 % lie on them.
#[test]
fn bumps_score_high() {
    let b = bumps();
    let m = bumpy_sphere(4, &b);
    let s = run(&m);
    let on = on_bumps(&m, &b, 2.5);
    let top = top_fraction(&s, 0.01);
    let precision = top.iter().filter(|&&i| on[i]).count() as f64 / top.len() as f64;
    let share = on.iter().filter(|&&x| x).count() as f64 / on.len() as f64;
    let (mut s_on, mut s_off) = (Vec::new(), Vec::new());
    for (x, o) in s.iter().zip(&on) {
        if *o { s_on.push(*x) } else { s_off.push(*x) }
    }
    let ratio = mean(&s_on) / mean(&s_off);
    eprintln!(
        "top-1% on bumps: {precision:.3} (bumps cover {share:.3} of the vertices); mean on/off {ratio:.2}"
    );
    assert!(on[top[0]], "the maximum is not on a bump");
    assert!(precision >= 0.6, "precision {precision}");
    assert!(ratio >= 1.5, "mean on/off {ratio}");
}

/// A plain sphere has nothing salient: its saliency peaks far lower than that of the same
/// sphere carrying bumps (same connectivity, same parameters), and its single-scale
/// spectral saliency is flat (a perfect sphere gives exactly a constant: the squared
/// eigenfunctions of each degree sum to a constant; what is left is the icosphere's
/// sampling pattern, seen by the 1/ℓ² weights).
#[test]
fn plain_sphere_is_flat() {
    let sphere = run(&icosphere(4));
    let bumpy = run(&bumpy_sphere(4, &bumps()));
    let max_s = sphere.iter().cloned().fold(0.0, f64::max);
    let max_b = bumpy.iter().cloned().fold(0.0, f64::max);
    eprintln!("sphere max {max_s:.3e}, bumpy max {max_b:.3e}");
    assert!(
        max_s < 0.4 * max_b,
        "sphere max {max_s} vs bumpy max {max_b}"
    );
    let single = spectral_saliency(
        &icosphere(4),
        &Song2014Params::default(),
        Par::Seq,
        &Progress::hidden(),
    )
    .unwrap();
    let m = mean(&single);
    let sd = (single.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / single.len() as f64).sqrt();
    eprintln!("sphere single-scale: sd/mean {:.4}", sd / m);
    assert!(
        sd < 0.15 * m,
        "single-scale saliency on a sphere: sd/mean = {}",
        sd / m
    );
}

/// Rigid motion and uniform scale change nothing; the same input gives the same bits.
#[test]
fn invariant_and_deterministic() {
    let m = bumpy_sphere(4, &bumps());
    let a = run(&m);
    let (c, s) = (0.6f64.cos(), 0.6f64.sin());
    let moved = TriMesh::new(
        m.vertices
            .iter()
            .map(|v| {
                let r = [c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]];
                [37.0 * r[0] + 5.0, 37.0 * r[1] - 2.0, 37.0 * r[2] + 11.0]
            })
            .collect(),
        m.faces.clone(),
    );
    let b = run(&moved);
    let p = pearson(&a, &b);
    eprintln!("rotated + scaled + translated: Pearson {p:.6}");
    assert!(p >= 0.999, "Pearson {p}");
    let again = run(&m);
    assert_eq!(a, again, "not deterministic");
}
