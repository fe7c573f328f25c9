//! `meshsal figure ranks|gallery|compare` on a small generated mesh: each writes one PNG with
//! the expected grid of panels (found in the picture itself), the panels differ (the methods
//! from each other; the ends of a rank sweep), and bad options are usage errors.

mod common;
use common::TmpDir;
use meshsal::baselines::Method;
use meshsal::mesh::generate::{bumpy_sphere, demo_bumps, icosphere};
use meshsal::render::image::Image;
use std::path::{Path, PathBuf};
use std::process::Command;

fn tmp(name: &str) -> TmpDir {
    TmpDir::new(&format!("figure-cli-{name}"))
}

fn write_obj(path: &Path, m: &meshsal::TriMesh) {
    let mut s = String::new();
    for v in &m.vertices {
        s += &format!("v {} {} {}\n", v[0], v[1], v[2]);
    }
    for f in &m.faces {
        s += &format!("f {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1);
    }
    std::fs::write(path, s).unwrap();
}

/// The demo's legs, limb and bumps on a 642-vertex sphere.
fn small_mesh(dir: &Path) -> PathBuf {
    let p = dir.join("critter.obj");
    write_obj(&p, &bumpy_sphere(3, &demo_bumps()));
    p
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

fn read(p: &Path) -> Image {
    Image::decode_png(&std::fs::read(p).unwrap()).unwrap()
}

fn ink(c: [u8; 4]) -> bool {
    c[3] > 0 && (c[0] < 240 || c[1] < 240 || c[2] < 240)
}

/// Maximal runs `[a, b)` of indices where `f` holds.
fn runs(n: u32, f: impl Fn(u32) -> bool) -> Vec<(u32, u32)> {
    let mut out = Vec::new();
    let mut start = None;
    for i in 0..=n {
        let on = i < n && f(i);
        match (on, start) {
            (true, None) => start = Some(i),
            (false, Some(a)) => {
                out.push((a, i));
                start = None;
            }
            _ => {}
        }
    }
    out
}

/// The rendered pictures of a sheet, row by row, as (x, y, w, h): row bands are the tall runs
/// of inked lines (text lines are at most `text` pixels), panels the runs of columns that are
/// inked over at least a third of the band (a row label covers much less).
fn panels(img: &Image, text: u32) -> Vec<Vec<(u32, u32, u32, u32)>> {
    let line_ink = |y: u32| (0..img.width).any(|x| ink(img.get(x, y)));
    runs(img.height, line_ink)
        .into_iter()
        .filter(|(a, b)| b - a > 2 * text)
        .map(|(y0, y1)| {
            let h = y1 - y0;
            let col = |x: u32| (y0..y1).filter(|&y| ink(img.get(x, y))).count() as u32 * 3 >= h;
            runs(img.width, col)
                .into_iter()
                .filter(|(a, b)| b - a > text)
                .map(|(x0, x1)| (x0, y0, x1 - x0, h))
                .collect()
        })
        .collect()
}

/// Share of pixels that differ (by more than 24 in a channel) between the centred common
/// crops of two panels.
fn difference(img: &Image, a: (u32, u32, u32, u32), b: (u32, u32, u32, u32)) -> f64 {
    let (w, h) = (a.2.min(b.2), a.3.min(b.3));
    let (ax, ay) = (a.0 + (a.2 - w) / 2, a.1 + (a.3 - h) / 2);
    let (bx, by) = (b.0 + (b.2 - w) / 2, b.1 + (b.3 - h) / 2);
    let mut differ = 0usize;
    for y in 0..h {
        for x in 0..w {
            let (p, q) = (img.get(ax + x, ay + y), img.get(bx + x, by + y));
            if (0..3).any(|c| p[c].abs_diff(q[c]) > 24) {
                differ += 1;
            }
        }
    }
    differ as f64 / (w * h) as f64
}

/// Every two panels of the figure differ in at least 2% of their pixels.
fn assert_panels_differ(img: &Image, grid: &[Vec<(u32, u32, u32, u32)>]) {
    let all: Vec<_> = grid.iter().flatten().copied().collect();
    for i in 0..all.len() {
        for j in i + 1..all.len() {
            let d = difference(img, all[i], all[j]);
            assert!(
                d > 0.02,
                "panels {i} and {j} differ in only {d:.4} of their pixels"
            );
        }
    }
}

const SIZE: &str = "96";
/// The text size of a 96-pixel figure (size / 22, at least 12).
const TEXT: u32 = 12;

#[test]
fn ranks_figure_has_two_rows_of_five_different_panels() {
    let dir = tmp("ranks");
    let mesh = small_mesh(&dir);
    let out = dir.join("ranks.png");
    let (code, err) = meshsal(&[
        "figure",
        "ranks",
        s(&mesh),
        "--size",
        SIZE,
        "--eigen",
        "40",
        "-o",
        s(&out),
        "-q",
    ]);
    assert_eq!(code, 0, "{err}");
    let img = read(&out);
    let grid = panels(&img, TEXT);
    let counts: Vec<usize> = grid.iter().map(Vec::len).collect();
    assert_eq!(
        counts,
        vec![5, 5],
        "panels per row in a {}×{} figure",
        img.width,
        img.height
    );
    // Five panels of at most 96 px and the row label side by side (the title may be wider);
    // two rows plus text.
    assert!(
        img.width > 5 * 48 && img.width < 1200,
        "width {}",
        img.width
    );
    assert!(
        img.height > 2 * 48 && img.height < 2 * 96 + 300,
        "height {}",
        img.height
    );
    assert!(img.height < img.width);
    // Neighbouring ranks may agree (the sparse part settles), but the ends of each row differ,
    // and so do the two rows.
    for row in &grid {
        let d = difference(&img, row[0], row[4]);
        assert!(
            d > 0.02,
            "r = first and last differ in only {d:.4} of their pixels"
        );
    }
    assert!((0..5).any(|c| difference(&img, grid[0][c], grid[1][c]) > 0.02));
}

#[test]
fn gallery_has_a_column_per_mesh_and_checks_its_per_mesh_options() {
    let dir = tmp("gallery");
    let a = small_mesh(&dir);
    let b = dir.join("ball.obj");
    write_obj(&b, &icosphere(3));
    let out = dir.join("gallery.png");
    let (code, err) = meshsal(&[
        "figure",
        "gallery",
        s(&a),
        s(&b),
        "--up",
        "y,z",
        "--size",
        SIZE,
        "--eigen",
        "40",
        "-o",
        s(&out),
        "-q",
    ]);
    assert_eq!(code, 0, "{err}");
    let img = read(&out);
    let grid = panels(&img, TEXT);
    let counts: Vec<usize> = grid.iter().map(Vec::len).collect();
    assert_eq!(
        counts,
        vec![2, 2],
        "panels per row in a {}×{} figure",
        img.width,
        img.height
    );
    assert!(
        img.width > 2 * 48 && img.width < 2 * 96 + 500,
        "width {}",
        img.width
    );
    // Local over global of the critter differ; the two meshes differ.
    assert!(difference(&img, grid[0][0], grid[1][0]) > 0.02);
    assert!(difference(&img, grid[0][0], grid[0][1]) > 0.02);

    // Three --up values for two meshes, an unknown view: usage errors, nothing written.
    let bad = dir.join("bad.png");
    for extra in [["--up", "y,z,x"], ["--views", "sideways"]] {
        let (code, err) = meshsal(&[
            "figure",
            "gallery",
            s(&a),
            s(&b),
            extra[0],
            extra[1],
            "-o",
            s(&bad),
            "-q",
        ]);
        assert_eq!(code, 2, "{extra:?}: {err}");
        assert!(err.starts_with("error:"), "{err}");
    }
    assert!(!bad.exists());
}

#[test]
fn compare_figure_shows_each_method() {
    let dir = tmp("compare");
    let mesh = small_mesh(&dir);
    let out = dir.join("compare.png");
    let (code, err) = meshsal(&[
        "figure",
        "compare",
        s(&mesh),
        "--size",
        SIZE,
        "--eigen",
        "40",
        "-o",
        s(&out),
        "-q",
    ]);
    assert_eq!(code, 0, "{err}");
    let img = read(&out);
    let grid = panels(&img, TEXT);
    assert_eq!(grid.len(), 1, "one row");
    // Every method of the enum is drawn, in its own panel.
    assert_eq!(grid[0].len(), Method::ALL.len(), "{err}");
    assert_panels_differ(&img, &grid);
}

#[test]
fn bad_figure_options_are_usage_errors() {
    let dir = tmp("bad");
    let mesh = small_mesh(&dir);
    let out = dir.join("x.png");
    for args in [
        vec!["figure", "ranks", s(&mesh), "--local-ranks", "0,1"],
        vec!["figure", "ranks", s(&mesh), "--view", "front,back"],
        vec!["figure", "compare", s(&mesh), "--size", "4"],
        vec!["figure", "gallery"],
    ] {
        let mut a = args.clone();
        a.extend(["-o", s(&out), "-q"]);
        let (code, err) = meshsal(&a);
        assert_eq!(code, 2, "{args:?}: {err}");
    }
    assert!(!out.exists());
}
