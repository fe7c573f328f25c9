//! The bad-input corpus through `meshsal saliency` (issue 6, "Must show"): the built binary on
//! every generated corpus file, and on corrupted versions of small valid meshes, never panics
//! (exit code 101) nor dies by a signal; every exit code is one of 0, 3, 4, 5, and a refused
//! file gets exactly one `error:` line naming it.

mod common;
use common::TmpDir;
use meshsal::saliency::MIN_COMPONENT_VERTICES;
use meshsal::testdata::corpus::{bad_inputs, handled_inputs, obj_text, off_text, sphere};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::path::Path;
use std::process::Command;

fn tmp_dir(test: &str) -> TmpDir {
    TmpDir::new(test)
}

struct Outcome {
    code: i32,
    stderr: String,
}

/// `meshsal saliency FILE -o OUT --quiet --threads 1`; panics if the process died by a signal.
fn saliency(file: &Path, out: &Path) -> Outcome {
    let o = Command::new(env!("CARGO_BIN_EXE_meshsal"))
        .arg("saliency")
        .arg(file)
        .arg("-o")
        .arg(out)
        .args(["--quiet", "--threads", "1"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    let code = match o.status.code() {
        Some(c) => c,
        None => panic!("{}: killed by a signal: {stderr}", file.display()),
    };
    assert!(
        !stderr.contains("panicked"),
        "{}: panic: {stderr}",
        file.display()
    );
    assert!(
        [0, 3, 4, 5].contains(&code),
        "{}: exit code {code}: {stderr}",
        file.display()
    );
    if code != 0 {
        let errors: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error:")).collect();
        assert_eq!(errors.len(), 1, "{}: {stderr}", file.display());
        assert!(
            errors[0].contains(&*file.display().to_string()),
            "names the file: {stderr}"
        );
    }
    Outcome { code, stderr }
}

/// Rows of `out/saliency.csv` after the header.
fn csv_rows(out: &Path) -> usize {
    let text = std::fs::read_to_string(out.join("saliency.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("vertex,local,global"));
    lines.count()
}

#[test]
fn corpus_through_saliency() {
    let d = tmp_dir("cli-corpus");
    let bad = bad_inputs();
    let mut handled = handled_inputs();
    // the corpus's meshes are tiny; two overlapping copies of a real sphere exercise a result
    let sp = sphere(2);
    let n = sp.n_vertices();
    let mut v = sp.vertices.clone();
    v.extend_from_slice(&sp.vertices);
    let mut f = sp.faces.clone();
    f.extend(sp.faces.iter().map(|t| t.map(|i| i + n)));
    handled.push(("twice-sphere.obj".into(), obj_text(&v, &f).into_bytes()));
    let mut computed = 0;
    let results: Vec<()> = bad
        .par_iter()
        .map(|b| {
            let p = d.join(&b.name);
            std::fs::write(&p, &b.bytes).unwrap();
            let r = saliency(&p, &d.join(format!("{}.out", b.name)));
            assert_eq!(r.code, 3, "{}: {}", b.name, r.stderr);
            for piece in &b.expect {
                assert!(r.stderr.contains(piece), "{}: {}", b.name, r.stderr);
            }
        })
        .collect();
    assert_eq!(results.len(), bad.len());
    for (name, bytes) in &handled {
        let p = d.join(name);
        std::fs::write(&p, bytes).unwrap();
        let out = d.join(format!("{name}.out"));
        let r = saliency(&p, &out);
        let raw = meshsal::io::read_mesh(&p).unwrap();
        let clean = meshsal::mesh::clean::clean(&raw).mesh;
        let largest = meshsal::mesh::topology::components(&clean)
            .iter()
            .map(|c| c.vertices.len())
            .max()
            .unwrap_or(0);
        if clean.n_faces() == 0 {
            // a point cloud or only degenerate faces: nothing to compute
            assert_eq!(r.code, 3, "{name}: {}", r.stderr);
            assert!(r.stderr.contains("no usable faces"), "{name}: {}", r.stderr);
        } else if largest < MIN_COMPONENT_VERTICES {
            // too small for a spectrum: refused, after the warning about the tiny components
            assert_eq!(r.code, 3, "{name}: {}", r.stderr);
            assert!(
                r.stderr
                    .contains("no connected component has 20 or more vertices")
                    && r.stderr.contains("got saliency 0"),
                "{name}: {}",
                r.stderr
            );
        } else {
            assert_eq!(r.code, 0, "{name}: {}", r.stderr);
            assert_eq!(
                csv_rows(&out),
                raw.n_vertices(),
                "{name}: one row per vertex"
            );
            computed += 1;
        }
    }
    assert!(computed >= 1, "at least one handled input gets a result");
}

/// Corrupted small meshes (every format) through `meshsal saliency`.
#[test]
fn mutated_meshes_through_saliency() {
    let d = tmp_dir("cli-mutations");
    let s = sphere(1);
    let ply = d.join("seed.ply");
    meshsal::io::ply::write_ply(&ply, &s, None, &[]).unwrap();
    let seeds: Vec<(&str, Vec<u8>)> = vec![
        ("m.obj", obj_text(&s.vertices, &s.faces).into_bytes()),
        ("m.off", off_text(&s).into_bytes()),
        ("m.ply", std::fs::read(&ply).unwrap()),
        ("m.stl", meshsal::testdata::corpus::tri_stl()),
    ];
    let per_seed: usize = std::env::var("MESHSAL_CLI_MUTATIONS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(30);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut files = Vec::new();
    for (name, seed) in &seeds {
        for k in 0..per_seed {
            let mut b = seed.clone();
            for _ in 0..rng.random_range(1..4) {
                let len = b.len().max(1);
                let i = rng.random_range(0..len);
                match rng.random_range(0..4) {
                    0 if i < b.len() => b[i] ^= 1 << rng.random_range(0..8),
                    1 => b.truncate(i),
                    2 if i < b.len() => b[i] = b"-09 \n/e."[rng.random_range(0..8)],
                    _ => {
                        let j = rng.random_range(0..len);
                        if i < b.len() && j < b.len() {
                            b.swap(i, j);
                        }
                    }
                }
            }
            let p = d.join(format!("{k}-{name}"));
            std::fs::write(&p, &b).unwrap();
            files.push(p);
        }
    }
    let codes: Vec<i32> = files
        .par_iter()
        .map(|p| saliency(p, &p.with_extension("out")).code)
        .collect();
    let ok = codes.iter().filter(|&&c| c == 0).count();
    eprintln!(
        "{} mutated files: {ok} processed, {} refused",
        codes.len(),
        codes.len() - ok
    );
    assert!(ok > 0, "some mutations are still valid meshes");
}
