//! `meshsal render`: a plain and a scalar render are written with the expected size and colors;
//! bad scalar files and bad options give clear errors with the documented exit codes.

mod common;
use common::TmpDir;
use meshsal::io::csv::write_csv;
use meshsal::io::npy::{write_npy_1d, write_npy_2d};
use meshsal::mesh::generate::icosphere;
use meshsal::render::image::Image;
use std::path::{Path, PathBuf};
use std::process::Command;

fn tmp(name: &str) -> TmpDir {
    TmpDir::new(&format!("render-cli-{name}"))
}

/// An OBJ icosphere with one duplicated vertex (so input and clean vertex counts differ).
fn write_mesh(dir: &Path) -> (PathBuf, usize) {
    let m = icosphere(3);
    let mut s = String::new();
    for v in &m.vertices {
        s += &format!("v {} {} {}\n", v[0], v[1], v[2]);
    }
    // An extra copy of vertex 0 that the first face uses: welded by cleaning.
    s += &format!(
        "v {} {} {}\n",
        m.vertices[0][0], m.vertices[0][1], m.vertices[0][2]
    );
    let extra = m.vertices.len() + 1;
    for (k, f) in m.faces.iter().enumerate() {
        let a = if k == 0 && f[0] == 0 { extra } else { f[0] + 1 };
        s += &format!("f {} {} {}\n", a, f[1] + 1, f[2] + 1);
    }
    let p = dir.join("sphere.obj");
    std::fs::write(&p, s).unwrap();
    (p, m.vertices.len() + 1)
}

fn meshsal(args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_meshsal"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn renders_plain_and_scalar_pictures() {
    let dir = tmp("ok");
    let (mesh, n) = write_mesh(&dir);
    let out = dir.join("plain.png");
    let (code, err) = meshsal(&["render", s(&mesh), "--size", "96", "-o", s(&out), "-q"]);
    assert_eq!(code, 0, "{err}");
    let img = Image::decode_png(&std::fs::read(&out).unwrap()).unwrap();
    assert_eq!((img.width, img.height), (96, 96));
    // Plain: neutral grey-beige, no saturated colors.
    assert!(
        img.pixels
            .iter()
            .all(|p| p[0].max(p[1]).max(p[2]) - p[0].min(p[1]).min(p[2]) < 40)
    );

    // Scalar = height, from .npy (1-D and n×1) and from a CSV column: blue-to-red or viridis.
    let height: Vec<f64> = (0..n)
        .map(|i| {
            if i + 1 == n {
                icosphere(3).vertices[0][1]
            } else {
                icosphere(3).vertices[i][1]
            }
        })
        .collect();
    let npy = dir.join("h.npy");
    write_npy_1d(&npy, &height).unwrap();
    std::fs::create_dir_all(dir.join("col")).unwrap();
    let npy2 = dir.join("col").join("h.npy");
    write_npy_2d(&npy2, n, 1, &height).unwrap();
    let csv = dir.join("s.csv");
    let idx: Vec<f64> = (0..n).map(|i| i as f64).collect();
    write_csv(&csv, &["vertex", "h"], &[&idx, &height]).unwrap();
    let spec = format!("{}:h", s(&csv));
    let mut images = Vec::new();
    for sc in [s(&npy), s(&npy2), spec.as_str()] {
        let out = dir.join("scalar.png");
        let (code, err) = meshsal(&[
            "render",
            s(&mesh),
            "--scalar",
            sc,
            "--colormap",
            "viridis",
            "--size",
            "128",
            "--views",
            "front,top",
            "-o",
            s(&out),
        ]);
        assert_eq!(code, 0, "{sc}: {err}");
        let img = Image::decode_png(&std::fs::read(&out).unwrap()).unwrap();
        // Two views side by side plus a colorbar: wider than tall.
        assert!(img.width > img.height, "{}×{}", img.width, img.height);
        // Viridis ends: the yellow top (high) and the purple bottom (low) both appear.
        let yellowish = img
            .pixels
            .iter()
            .filter(|p| p[0] > 150 && p[1] > 150 && p[2] < 90)
            .count();
        let purplish = img
            .pixels
            .iter()
            .filter(|p| p[2] > p[1] + 30 && p[0] > 40 && p[1] < 60)
            .count();
        assert!(
            yellowish > 50 && purplish > 50,
            "{sc}: {yellowish} {purplish}"
        );
        images.push(img);
    }
    // The same values from three sources (the colorbar title is "h" for each): the same picture.
    assert!(images[0] == images[1], "1-D and n×1 .npy differ");
    assert!(images[0] == images[2], ".npy and .csv column differ");
}

#[test]
fn bad_scalars_and_options_are_clear_errors() {
    let dir = tmp("bad");
    let (mesh, n) = write_mesh(&dir);
    let m = s(&mesh);
    let out = dir.join("x.png");
    let o = s(&out);
    // Wrong length: input error (3) naming both counts.
    let short = dir.join("short.npy");
    write_npy_1d(&short, &vec![1.0; n - 1]).unwrap();
    let (code, err) = meshsal(&["render", m, "--scalar", s(&short), "-o", o]);
    assert_eq!(code, 3, "{err}");
    assert!(
        err.contains(&format!("{} values", n - 1)) && err.contains(&format!("{n} vertices")),
        "{err}"
    );
    // A 2-D array that is not a column.
    let wide = dir.join("wide.npy");
    write_npy_2d(&wide, n, 2, &vec![0.0; 2 * n]).unwrap();
    let (code, err) = meshsal(&["render", m, "--scalar", s(&wide), "-o", o]);
    assert_eq!(code, 3, "{err}");
    assert!(err.contains("shape"), "{err}");
    // Missing file, not an npy file.
    let (code, err) = meshsal(&["render", m, "--scalar", s(&dir.join("nope.npy")), "-o", o]);
    assert_eq!(code, 3, "{err}");
    let junk = dir.join("junk.npy");
    std::fs::write(&junk, b"hello").unwrap();
    let (code, err) = meshsal(&["render", m, "--scalar", s(&junk), "-o", o]);
    assert_eq!(code, 3, "{err}");
    // CSV: missing column (3, lists the columns); no column given (2).
    let csv = dir.join("s.csv");
    let v = vec![0.5; n];
    write_csv(&csv, &["vertex", "local"], &[&v, &v]).unwrap();
    let (code, err) = meshsal(&[
        "render",
        m,
        "--scalar",
        &format!("{}:global", s(&csv)),
        "-o",
        o,
    ]);
    assert_eq!(code, 3, "{err}");
    assert!(err.contains("local"), "{err}");
    let (code, err) = meshsal(&["render", m, "--scalar", s(&csv), "-o", o]);
    assert_eq!(code, 2, "{err}");
    // Bad options: usage errors (2).
    for bad in [
        vec!["--views", "sideways"],
        vec!["--colormap", "jet"],
        vec!["--range", "5,1"],
        vec!["--up", "w"],
        vec!["--size", "0"],
        vec!["--perspective", "180"],
    ] {
        let mut a = vec!["render", m, "-o", o];
        a.extend(bad.iter());
        let (code, err) = meshsal(&a);
        assert_eq!(code, 2, "{bad:?}: {err}");
    }
    assert!(!out.exists(), "no output on error");
}
