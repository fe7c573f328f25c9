//! `meshsal saliency --method lee2005|song2014`: the outputs of the default method named after
//! the method, the same values as the library, and clear usage errors.

mod common;
use common::TmpDir;
use meshsal::Progress;
use meshsal::baselines::{Lee2005Params, Song2014Params, lee2005_mesh, song2014};
use meshsal::io::npy::read_npy;
use meshsal::linalg::Par;
use meshsal::mesh::generate::{Bump, bumpy_sphere};
use std::path::{Path, PathBuf};
use std::process::Command;

fn tmp(name: &str) -> TmpDir {
    TmpDir::new(&format!("baselines-cli-{name}"))
}

fn mesh() -> meshsal::TriMesh {
    bumpy_sphere(
        3,
        &[Bump {
            center: [1.0, 0.2, 0.1],
            width: 0.2,
            height: 0.3,
        }],
    )
}

/// The mesh as OBJ plus one unreferenced vertex at the end (input order ≠ clean order count).
fn write_obj(dir: &Path) -> PathBuf {
    let m = mesh();
    let mut s = String::new();
    for v in &m.vertices {
        s += &format!("v {:.17} {:.17} {:.17}\n", v[0], v[1], v[2]);
    }
    s += "v 9 9 9\n";
    for f in &m.faces {
        s += &format!("f {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1);
    }
    let p = dir.join("bumpy.obj");
    std::fs::write(&p, s).unwrap();
    p
}

fn meshsal(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_meshsal"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn check_outputs(method: &str, expected: &[f64]) {
    let dir = tmp(method);
    let obj = write_obj(&dir);
    let out = dir.join("out");
    let (code, stdout, err) = meshsal(&[
        "saliency",
        obj.to_str().unwrap(),
        "--method",
        method,
        "--render",
        "-o",
        out.to_str().unwrap(),
        "-q",
        "--threads",
        "1",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains(method), "{stdout}");
    let n_in = expected.len() + 1;
    // saliency.csv: header vertex,<method>, one row per input vertex
    let csv = std::fs::read_to_string(out.join("saliency.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next().unwrap(), format!("vertex,{method}"));
    let rows: Vec<(usize, f64)> = lines
        .map(|l| {
            let (a, b) = l.split_once(',').unwrap();
            (a.parse().unwrap(), b.parse().unwrap())
        })
        .collect();
    assert_eq!(rows.len(), n_in);
    // <method>.npy: the library's values, 0 at the unreferenced vertex
    let (shape, v) = read_npy(&out.join(format!("{method}.npy"))).unwrap();
    assert_eq!(shape, vec![n_in]);
    for (i, (x, y)) in v.iter().zip(expected).enumerate() {
        assert!(
            (x - y).abs() <= 1e-9 * (1.0 + y.abs()),
            "vertex {i}: {x} vs {y}"
        );
        assert_eq!(rows[i].0, i);
        assert!((rows[i].1 - x).abs() <= 1e-6 * (1.0 + x.abs()));
    }
    assert_eq!(v[n_in - 1], 0.0);
    for f in [
        format!("{method}.ply"),
        format!("{method}.png"),
        "timings.json".into(),
    ] {
        assert!(out.join(&f).is_file(), "missing {f}");
    }
    for f in ["local.npy", "global.npy", "local.ply", "local.png"] {
        assert!(!out.join(f).exists(), "{f} written by {method}");
    }
    let t: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("timings.json")).unwrap()).unwrap();
    assert_eq!(t["method"], method);
    assert_eq!(t["n"], n_in);
}

#[test]
fn lee2005_outputs() {
    let lib = lee2005_mesh(&mesh(), &Lee2005Params::default(), &Progress::hidden()).unwrap();
    check_outputs("lee2005", &lib.saliency);
}

#[test]
fn song2014_outputs() {
    let lib = song2014(
        &mesh(),
        &Song2014Params::default(),
        Par::Seq,
        &Progress::hidden(),
    )
    .unwrap();
    check_outputs("song2014", &lib.saliency);
}

#[test]
fn bad_method_and_lowrank_only_flags_are_usage_errors() {
    let dir = tmp("bad");
    let obj = write_obj(&dir);
    let o = dir.join("o");
    let (code, _, err) = meshsal(&[
        "saliency",
        obj.to_str().unwrap(),
        "--method",
        "itti1998",
        "-o",
        o.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("lee2005"), "{err}");
    let (code, _, err) = meshsal(&[
        "saliency",
        obj.to_str().unwrap(),
        "--method",
        "lee2005",
        "--features",
        "-o",
        o.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--features"), "{err}");
    assert!(!o.exists(), "output written on a usage error");
}
