//! `meshsal info` run as a program: a generated mesh, a bad file, and the shared bunny.

mod common;
mod io_common;

use io_common::{doubled, obj_text, off_text, put, sphere, tmp_dir};
use std::process::Command;

fn info(path: &std::path::Path) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_meshsal"))
        .arg("info")
        .arg(path)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn line<'a>(out: &'a str, key: &str) -> &'a str {
    out.lines()
        .find(|l| l.starts_with(key))
        .unwrap_or_else(|| panic!("no '{key}' line in:\n{out}"))
}

#[test]
fn info_on_generated_mesh() {
    let d = tmp_dir("io-cli-info");
    // a sphere with one face removed, every vertex written twice (second copy unused except
    // by one duplicated face), and a degenerate face
    let s = sphere(1);
    let n = s.n_vertices();
    let mut faces = s.faces[1..].to_vec();
    faces.push(s.faces[5].map(|i| i + n)); // duplicate through the second copy
    faces.push([0, 0, 1]); // degenerate
    let holey = doubled(&s, faces);
    let text = obj_text(&holey.vertices, &holey.faces);
    let p = put(&d, "holey.obj", text.as_bytes());
    let (code, out, err) = info(&p);
    assert_eq!(code, 0, "stderr: {err}");
    assert!(line(&out, "file").contains("holey.obj"));
    assert!(line(&out, "format").contains("OBJ"));
    assert!(line(&out, "vertices").starts_with(&format!(
        "vertices        {n} clean ({} in file; {n} welded duplicates, 0 unreferenced)",
        2 * n
    )));
    let nf = s.n_faces() + 1;
    assert!(line(&out, "faces").contains(&format!(
        "{} clean ({nf} in file; 1 degenerate, 1 duplicate dropped)",
        s.n_faces() - 1
    )));
    assert!(line(&out, "boundary").contains("3 edges in 1 loops"));
    assert!(line(&out, "non-manifold").contains("0 edges, 0 vertices"));
    assert!(line(&out, "components").ends_with(" 1"));
    assert!(line(&out, "euler").contains("1 (genus 0)"));
    assert!(line(&out, "bounding box").contains('['));
    assert!(out.lines().count() <= 24, "one screen");

    // a closed mesh: genus and "closed"
    let p = put(&d, "sphere.off", off_text(&s).as_bytes());
    let (code, out, _) = info(&p);
    assert_eq!(code, 0);
    assert!(line(&out, "boundary").contains("(closed)"));
    assert!(line(&out, "euler").contains("2 (genus 0)"));

    // vertices only: reported, not an error
    let p = put(&d, "points.obj", b"v 0 0 0\nv 1 0 0\n");
    let (code, out, _) = info(&p);
    assert_eq!(code, 0);
    assert!(out.contains("no faces"));
}

#[test]
fn info_on_bad_input_exits_3_with_one_line() {
    let d = tmp_dir("io-cli-info-bad");
    let p = put(&d, "bad.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
    let (code, out, err) = info(&p);
    assert_eq!(code, 3);
    assert!(out.is_empty());
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.starts_with(&format!(
            "error: {}: line 4: face index 9 out of range (3 vertices)",
            p.display()
        )),
        "{err}"
    );
    let (code, _, err) = info(&d.join("absent.ply"));
    assert_eq!(code, 3);
    assert!(err.contains("absent.ply: no such file"), "{err}");
}

#[test]
fn info_on_bunny() {
    let Some(shared) = meshsal::testdata::shared_or_skip("info_on_bunny") else {
        return;
    };
    let (code, out, err) = info(&shared.join("data/meshes/stanford-bunny.obj"));
    assert_eq!(code, 0, "{err}");
    assert!(
        line(&out, "vertices")
            .contains("34834 clean (35947 in file; 0 welded duplicates, 1113 unreferenced)")
    );
    assert!(line(&out, "faces").contains("69451 clean"));
    assert!(line(&out, "boundary").contains("223 edges"));
    assert!(line(&out, "components").ends_with(" 1"));
}
