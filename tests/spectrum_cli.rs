//! `meshsal spectrum` run as a program: outputs per input vertex (welded duplicates,
//! unreferenced vertices), several components, the shared bumpy sphere, exit codes.

mod common;
use common::TmpDir;
use meshsal::io::npy::read_npy;
use meshsal::io::read_mesh;
use meshsal::mesh::generate::icosphere;
use meshsal::testdata::{shared_mesh, shared_or_skip};
use std::path::Path;
use std::process::Command;

fn tmp_dir(test: &str) -> TmpDir {
    TmpDir::new(&format!("spectrum-{test}"))
}

fn run(args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_meshsal"))
        .args(["--threads", "1"])
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn eigenvalues(dir: &Path) -> Vec<f64> {
    std::fs::read_to_string(dir.join("eigenvalues.csv"))
        .unwrap()
        .lines()
        .map(|l| l.trim().parse::<f64>().unwrap())
        .collect()
}

fn off(v: &[[f64; 3]], f: &[[usize; 3]]) -> String {
    let mut t = format!("OFF\n{} {} 0\n", v.len(), f.len());
    for p in v {
        t += &format!("{} {} {}\n", p[0], p[1], p[2]);
    }
    for q in f {
        t += &format!("3 {} {} {}\n", q[0], q[1], q[2]);
    }
    t
}

#[test]
fn outputs_are_per_input_vertex() {
    let d = tmp_dir("per-input");
    // an icosphere whose vertices are all listed twice (faces use the first copy, except
    // that one face uses second copies: welded), plus one unreferenced vertex at the end
    let s = icosphere(3);
    let n = s.n_vertices();
    let mut v = s.vertices.clone();
    v.extend_from_slice(&s.vertices);
    v.push([9.0, 9.0, 9.0]);
    let mut f = s.faces.clone();
    f[0] = f[0].map(|i| i + n);
    let mesh_path = d.join("dup.off");
    std::fs::write(&mesh_path, off(&v, &f)).unwrap();
    let out = d.join("out");
    let (code, err) = run(&[
        "spectrum",
        mesh_path.to_str().unwrap(),
        "-k",
        "30",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains("unreferenced"),
        "warns about the unreferenced vertex: {err}"
    );
    let ev = eigenvalues(&out);
    assert_eq!(ev.len(), 30);
    assert!(ev.windows(2).all(|w| w[0] <= w[1]));
    assert!(ev[0].abs() < 1e-10 * ev[29]);
    let (shape, data) = read_npy(&out.join("eigenvectors.npy")).unwrap();
    assert_eq!(shape, vec![2 * n + 1, 30]);
    let row = |i: usize| &data[i * 30..(i + 1) * 30];
    // the welded copies of face 0's vertices repeat their vertex's row; the others are unused
    for &i in &s.faces[0] {
        assert_eq!(row(i), row(i + n));
    }
    assert!(
        row(2 * n).iter().all(|&x| x == 0.0),
        "unreferenced vertex row is 0"
    );
    // the constant mode: 1/√area on every used vertex
    let c = 1.0 / s.area().sqrt();
    assert!((0..n).all(|i| (row(i)[0] - c).abs() < 1e-8 * c));
    // lowfreq.ply: the input mesh (vertex order, faces) with smoothed positions
    let low = read_mesh(&out.join("lowfreq.ply")).unwrap();
    assert_eq!(low.n_vertices(), 2 * n + 1);
    assert_eq!(low.faces, f);
    assert_eq!(low.vertices[2 * n], [9.0, 9.0, 9.0]);
    let r: f64 = (0..n)
        .map(|i| meshsal::mesh::norm(low.vertices[i]))
        .sum::<f64>()
        / n as f64;
    assert!(
        (r - 1.0).abs() < 0.01,
        "V^m of a sphere is a sphere (mean radius {r})"
    );
    let t: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("timings.json")).unwrap()).unwrap();
    assert_eq!(t["n"], n);
    assert_eq!(t["k"], 30);
    assert!(t["max_residual"].as_f64().unwrap() <= 1e-8);
    assert!(t["seconds"]["total"].as_f64().unwrap() > 0.0);
}

#[test]
fn several_components_and_tiny_meshes() {
    let d = tmp_dir("components");
    let a = icosphere(2);
    let na = a.n_vertices();
    let b = icosphere(0); // 12 vertices: k clamped to 11
    let mut v = a.vertices.clone();
    v.extend(b.vertices.iter().map(|p| [p[0] + 4.0, p[1], p[2]]));
    let mut f = a.faces.clone();
    f.extend(b.faces.iter().map(|q| q.map(|i| i + na)));
    let mesh_path = d.join("two.off");
    std::fs::write(&mesh_path, off(&v, &f)).unwrap();
    let out = d.join("out");
    let (code, err) = run(&[
        "spectrum",
        mesh_path.to_str().unwrap(),
        "-k",
        "20",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("2 connected components"), "{err}");
    assert!(err.contains("clamped from 20 to 11"), "{err}");
    let ev = eigenvalues(&out);
    assert_eq!(ev.len(), 31);
    assert!(ev.windows(2).all(|w| w[0] <= w[1]));
    assert!(ev[1].abs() < 1e-10 * ev[30], "two null pairs");
    let (shape, data) = read_npy(&out.join("eigenvectors.npy")).unwrap();
    assert_eq!(shape, vec![na + 12, 31]);
    // each column lives on one component
    for c in 0..31 {
        let on_a = (0..na).any(|i| data[i * 31 + c] != 0.0);
        let on_b = (na..na + 12).any(|i| data[i * 31 + c] != 0.0);
        assert!(on_a != on_b, "column {c} lives on exactly one component");
    }
}

#[test]
fn exit_codes() {
    let d = tmp_dir("codes");
    let (code, _) = run(&["spectrum", d.join("missing.obj").to_str().unwrap()]);
    assert_eq!(code, 3);
    let p = d.join("s.off");
    std::fs::write(&p, off(&icosphere(1).vertices, &icosphere(1).faces)).unwrap();
    let (code, _) = run(&[
        "spectrum",
        p.to_str().unwrap(),
        "-k",
        "0",
        "-o",
        d.join("o").to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    let (code, _) = run(&["spectrum", p.to_str().unwrap(), "-k", "x"]);
    assert_eq!(code, 2);
}

#[test]
fn shared_bumpy_sphere() {
    if shared_or_skip("shared_bumpy_sphere").is_none() {
        return;
    }
    let d = tmp_dir("bumpy");
    let mesh = shared_mesh("bumpy.off").unwrap();
    let (code, err) = run(&[
        "spectrum",
        mesh.to_str().unwrap(),
        "-o",
        d.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let ev = eigenvalues(&d);
    assert_eq!(ev.len(), 200);
    assert!(ev.windows(2).all(|w| w[0] <= w[1]));
    let (shape, _) = read_npy(&d.join("eigenvectors.npy")).unwrap();
    assert_eq!(shape, vec![1250, 200]);
    let low = read_mesh(&d.join("lowfreq.ply")).unwrap();
    assert_eq!((low.n_vertices(), low.n_faces()), (1250, 2496));
}
