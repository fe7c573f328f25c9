//! Writers round-trip: PLY (mesh, colors, properties, face colors), .npy, .csv.

mod common;
use common::TmpDir;
use meshsal::io::csv::{read_csv_column, write_csv};
use meshsal::io::npy::{read_npy, read_npy_matrix, write_npy_1d, write_npy_2d};
use meshsal::io::ply::{
    PlyOptions, read_ply_contents, write_ply, write_ply_face_colors, write_ply_with,
};
use meshsal::io::read_mesh;
use meshsal::mesh::generate::icosphere;
use std::path::PathBuf;

/// The path `name` in a fresh directory of its own (removed when the guard drops).
fn tmp(name: &str) -> (TmpDir, PathBuf) {
    let d = TmpDir::new(&format!("io-writers-{name}"));
    let p = d.join(name);
    (d, p)
}

#[test]
fn ply_roundtrip() {
    // positions exactly representable in f32, so the float PLY gives them back bit for bit
    let mut m = icosphere(2);
    for v in m.vertices.iter_mut() {
        *v = v.map(|x| x as f32 as f64);
    }
    let n = m.n_vertices();
    let colors: Vec<[u8; 3]> = (0..n)
        .map(|i| [i as u8, (i * 7) as u8, 255 - i as u8])
        .collect();
    let q: Vec<f64> = (0..n).map(|i| i as f64 * 0.25).collect();
    let r: Vec<f64> = (0..n).map(|i| -(i as f64)).collect();
    let (_p_dir, p) = tmp("sphere.ply");
    write_ply(&p, &m, Some(&colors), &[("quality", &q), ("other", &r)]).unwrap();
    assert_eq!(read_mesh(&p).unwrap(), m);
    let c = read_ply_contents(&p).unwrap();
    let names: Vec<&str> = c.vertex_props.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["red", "green", "blue", "quality", "other"]);
    assert_eq!(c.vertex_props[3].1, q);
    assert_eq!(c.vertex_props[4].1, r);
    for (i, col) in colors.iter().enumerate() {
        for (k, &ck) in col.iter().enumerate() {
            assert_eq!(c.vertex_props[k].1[i], ck as f64);
        }
    }
    // double positions: exact for any f64
    let m2 = icosphere(1);
    let (_p2_dir, p2) = tmp("double.ply");
    write_ply_with(
        &p2,
        &m2,
        &PlyOptions {
            double_positions: true,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(read_mesh(&p2).unwrap(), m2);
    // face colors
    let fc: Vec<[u8; 3]> = (0..m2.n_faces()).map(|f| [f as u8, 0, 1]).collect();
    let (_p3_dir, p3) = tmp("faces.ply");
    write_ply_face_colors(&p3, &m2, &fc).unwrap();
    let c3 = read_ply_contents(&p3).unwrap();
    assert_eq!(c3.face_props[0].0, "red");
    assert_eq!(c3.face_props[0].1[5], 5.0);
    assert_eq!(c3.face_props[2].1, vec![1.0; m2.n_faces()]);
    // wrong lengths are refused and nothing is written
    let (_p4_dir, p4) = tmp("bad.ply");
    assert!(write_ply(&p4, &m2, Some(&colors), &[]).is_err());
    assert!(!p4.exists());
}

#[test]
fn npy_roundtrip() {
    let v: Vec<f64> = (0..1000)
        .map(|i| (i as f64).sin() * 1e-3 + 1.0 / 3.0)
        .collect();
    let (_p_dir, p) = tmp("v.npy");
    write_npy_1d(&p, &v).unwrap();
    let (shape, back) = read_npy(&p).unwrap();
    assert_eq!(shape, vec![1000]);
    assert_eq!(back, v);
    let (_p_dir, p) = tmp("m.npy");
    write_npy_2d(&p, 250, 4, &v).unwrap();
    let (shape, back) = read_npy(&p).unwrap();
    assert_eq!(shape, vec![250, 4]);
    assert_eq!(back, v);
    assert!(write_npy_2d(&p, 3, 4, &v).is_err());
    // As a matrix: entry (i, j) is the C-order value i·cols + j; a 1-D file is an error naming it.
    let m = read_npy_matrix(&p).unwrap();
    assert_eq!((m.nrows(), m.ncols()), (250, 4));
    assert!((0..250).all(|i| (0..4).all(|j| m[(i, j)] == v[i * 4 + j])));
    let (_one_dir, one) = tmp("v1.npy");
    write_npy_1d(&one, &v).unwrap();
    let e = read_npy_matrix(&one).unwrap_err().to_string();
    assert!(e.contains("v1.npy") && e.contains("2-D"), "{e}");
}

#[test]
fn csv_roundtrip() {
    let a: Vec<f64> = (0..500).map(|i| i as f64).collect();
    let b: Vec<f64> = (0..500)
        .map(|i| ((i as f64) * 0.37).exp() * 1e-9 - 0.1)
        .collect();
    let (_p_dir, p) = tmp("s.csv");
    write_csv(&p, &["vertex", "local"], &[&a, &b]).unwrap();
    assert_eq!(read_csv_column(&p, "local").unwrap(), b);
    assert_eq!(read_csv_column(&p, "vertex").unwrap(), a);
    let text = std::fs::read_to_string(&p).unwrap();
    assert!(text.starts_with("vertex,local\n0,"));
    assert!(
        read_csv_column(&p, "global")
            .unwrap_err()
            .to_string()
            .contains("no column 'global'")
    );
}

/// The tests' temporary directories go away with their guard, files and all, so repeated
/// `cargo test` runs leave nothing under the system temp dir.
#[test]
fn tmp_dir_is_removed_when_dropped() {
    let (d, p) = tmp("guard.txt");
    std::fs::write(&p, b"x").unwrap();
    std::fs::create_dir_all(d.join("sub")).unwrap();
    std::fs::write(d.join("sub/y"), b"y").unwrap();
    let path = d.to_path_buf();
    assert!(path.is_dir());
    drop(d);
    assert!(!path.exists(), "{} left behind", path.display());
}
