//! Degenerate but legal meshes through `meshsal saliency` (issue 6 item 4): handled, not
//! rejected, where a result still means something, each with what it prints and the values it
//! gives compared with the plain mesh's run.

mod common;
use common::TmpDir;
use meshsal::TriMesh;
use meshsal::io::npy::read_npy;
use meshsal::mesh::generate::{Bump, bumpy_sphere, demo_bumps};
use meshsal::testdata::corpus::obj_text;
use std::path::Path;
use std::process::Command;

fn tmp_dir(test: &str) -> TmpDir {
    TmpDir::new(test)
}

/// Local and global saliency per input vertex, and stderr, of `meshsal saliency` on `mesh`
/// written as `dir/name.obj`; asserts exit code 0.
struct Run {
    local: Vec<f64>,
    global: Vec<f64>,
    stderr: String,
}

fn run(dir: &Path, name: &str, mesh: &TriMesh, extra: &[&str]) -> Run {
    let p = dir.join(format!("{name}.obj"));
    std::fs::write(&p, obj_text(&mesh.vertices, &mesh.faces)).unwrap();
    run_file(&p, extra)
}

fn run_file(p: &Path, extra: &[&str]) -> Run {
    let out = p.with_extension("saliency");
    let o = Command::new(env!("CARGO_BIN_EXE_meshsal"))
        .arg("saliency")
        .arg(p)
        .arg("-o")
        .arg(&out)
        .args(["--quiet", "--threads", "1"])
        .args(extra)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(0), "{}: {stderr}", p.display());
    let local = read_npy(&out.join("local.npy")).unwrap().1;
    let global = read_npy(&out.join("global.npy")).unwrap().1;
    for v in local.iter().chain(&global) {
        assert!(v.is_finite(), "{}: finite values", p.display());
    }
    Run {
        local,
        global,
        stderr,
    }
}

/// A sphere with a few bumps (the demo's features) at icosphere `level`.
fn bumpy(level: u32) -> TriMesh {
    bumpy_sphere(level, &demo_bumps())
}

/// `m` shifted by `d` with its indices offset by `base`.
fn shifted(m: &TriMesh, d: [f64; 3], scale: f64, base: usize) -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
    (
        m.vertices
            .iter()
            .map(|v| {
                [
                    v[0] * scale + d[0],
                    v[1] * scale + d[1],
                    v[2] * scale + d[2],
                ]
            })
            .collect(),
        m.faces.iter().map(|f| f.map(|i| i + base)).collect(),
    )
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn not_constant(v: &[f64]) -> bool {
    v.iter().any(|&x| x != v[0])
}

fn warnings(stderr: &str) -> Vec<&str> {
    stderr
        .lines()
        .filter(|l| l.starts_with("warning:"))
        .collect()
}

#[test]
fn degenerate_meshes_are_processed() {
    let d = tmp_dir("saliency-degenerate");
    let a = bumpy(3);
    let na = a.n_vertices();
    let base = run(&d, "plain", &a, &[]);
    assert!(not_constant(&base.local) && not_constant(&base.global));
    assert!(warnings(&base.stderr).is_empty(), "{}", base.stderr);

    // several components: each on its own; a tiny one gets 0 with a warning
    let b = bumpy_sphere(
        2,
        &[Bump {
            center: [0.0, 1.0, 0.0],
            width: 0.3,
            height: 0.4,
        }],
    );
    let (vb, fb) = shifted(&b, [5.0, 0.0, 0.0], 0.5, na);
    let mut v = a.vertices.clone();
    let mut f = a.faces.clone();
    v.extend(vb);
    f.extend(fb);
    let nt = v.len();
    v.extend([[-5.0, 0.0, 0.0], [-5.0, 1.0, 0.0], [-5.0, 0.0, 1.0]]);
    f.push([nt, nt + 1, nt + 2]);
    let multi = run(&d, "components", &TriMesh::new(v, f), &[]);
    let w = warnings(&multi.stderr);
    assert!(
        w.iter()
            .any(|l| l.contains("1 component(s) with fewer than 20 vertices got saliency 0")),
        "{}",
        multi.stderr
    );
    assert_eq!(multi.local[nt..], [0.0; 3]);
    assert_eq!(multi.global[nt..], [0.0; 3]);
    assert!(
        max_abs_diff(&multi.local[..na], &base.local) == 0.0
            && max_abs_diff(&multi.global[..na], &base.global) == 0.0,
        "the first component alone gives the plain mesh's values"
    );
    let (vb0, fb0) = shifted(&b, [5.0, 0.0, 0.0], 0.5, 0);
    let alone = run(&d, "second-alone", &TriMesh::new(vb0, fb0), &[]);
    assert_eq!(multi.local[na..nt], alone.local[..]);
    assert_eq!(multi.global[na..nt], alone.global[..]);

    // isolated vertices: 0 with a warning, the rest unchanged
    let mut v = a.vertices.clone();
    v.insert(0, [9.0, 9.0, 9.0]);
    v.push([-9.0, 0.0, 0.0]);
    let f: Vec<[usize; 3]> = a.faces.iter().map(|f| f.map(|i| i + 1)).collect();
    let iso = run(&d, "isolated", &TriMesh::new(v, f), &[]);
    assert!(
        warnings(&iso.stderr)
            .iter()
            .any(|l| l.contains("2 vertices are used by no face; their saliency is 0")),
        "{}",
        iso.stderr
    );
    assert_eq!((iso.local[0], iso.local[na + 1]), (0.0, 0.0));
    assert_eq!(iso.local[1..=na], base.local[..]);
    assert_eq!(iso.global[1..=na], base.global[..]);

    // duplicated faces (same and flipped orientation): dropped, the result unchanged
    let mut f = a.faces.clone();
    f.extend(a.faces.iter().step_by(7).copied());
    f.extend(a.faces.iter().step_by(11).map(|t| [t[0], t[2], t[1]]));
    let dup = run(&d, "dupfaces", &TriMesh::new(a.vertices.clone(), f), &[]);
    assert!(
        warnings(&dup.stderr)
            .iter()
            .any(|l| l.contains("duplicate faces")),
        "{}",
        dup.stderr
    );
    assert_eq!(dup.local, base.local);
    assert_eq!(dup.global, base.global);

    // two identical overlapping copies: one copy after cleaning, both copies get its values
    let mut v = a.vertices.clone();
    v.extend_from_slice(&a.vertices);
    let mut f = a.faces.clone();
    f.extend(a.faces.iter().map(|t| t.map(|i| i + na)));
    let twice = run(&d, "twice", &TriMesh::new(v, f), &[]);
    assert_eq!(twice.local[..na], base.local[..]);
    assert_eq!(twice.local[na..], base.local[..]);
    assert_eq!(twice.global[na..], base.global[..]);

    // zero-area faces: a sliver of three collinear new vertices (dropped, its vertices get 0)
    // and a face with a repeated corner
    let mut v = a.vertices.clone();
    v.extend([[3.0, 0.0, 0.0], [4.0, 0.0, 0.0], [5.0, 0.0, 0.0]]);
    let mut f = a.faces.clone();
    f.push([na, na + 1, na + 2]);
    f.push([0, 0, 1]);
    let zero = run(&d, "zero-area", &TriMesh::new(v, f), &[]);
    assert!(
        warnings(&zero.stderr)
            .iter()
            .any(|l| l.contains("dropped 2 degenerate")),
        "{}",
        zero.stderr
    );
    assert_eq!(zero.local[..na], base.local[..]);
    assert_eq!(zero.local[na..], [0.0; 3]);

    // boundaries: an open cap (the faces above a plane removed) is processed
    let faces: Vec<[usize; 3]> = a
        .faces
        .iter()
        .copied()
        .filter(|t| t.iter().all(|&i| a.vertices[i][1] < 0.6))
        .collect();
    let open = run(&d, "open", &TriMesh::new(a.vertices.clone(), faces), &[]);
    let nb = open.local.len();
    assert_eq!(nb, na);
    assert!(not_constant(&open.local) && not_constant(&open.global));

    // non-manifold edges: a fin of two triangles on an edge of the sphere (three faces meet
    // there): processed, with a warning
    let [i, j, _] = a.faces[0];
    let mut v = a.vertices.clone();
    let mid = [0, 1, 2].map(|k| 0.5 * (a.vertices[i][k] + a.vertices[j][k]));
    v.push([mid[0] * 1.6, mid[1] * 1.6, mid[2] * 1.6]);
    v.push([mid[0] * 1.3 + 0.1, mid[1] * 1.3, mid[2] * 1.3]);
    let mut f = a.faces.clone();
    f.push([i, j, na]);
    f.push([j, i, na + 1]);
    let fin = run(&d, "nonmanifold", &TriMesh::new(v, f), &[]);
    assert!(
        warnings(&fin.stderr)
            .iter()
            .any(|l| l.contains("non-manifold")),
        "{}",
        fin.stderr
    );
    assert!(not_constant(&fin.local));

    // fewer vertices than m + 1: m clamped, and said so
    let small = bumpy(1);
    let few = run(&d, "few", &small, &["--eigen", "200"]);
    assert!(
        warnings(&few.stderr)
            .iter()
            .any(|l| l.contains("42 vertices") && l.contains("eigenpairs")),
        "{}",
        few.stderr
    );
    assert_eq!(few.local.len(), 42);
}
