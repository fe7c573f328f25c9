//! Determinism (issue 6 item 7): two runs of `meshsal saliency` on the same input write
//! byte-identical files (timings.json compared without its seconds). `--threads 1` and
//! `--threads 2` do not agree bit for bit (the parallel dense kernels of the spectrum sum in
//! another order): they choose the same ranks and GoDec supports, and the values agree to
//! rounding level, within the bounds the README states (features 1e-11, saliency 1e-9, both
//! relative to the largest value; measured: 1.6e-13 and 1.9e-12 on this mesh).

use meshsal::io::npy::read_npy;
use meshsal::mesh::generate::{bumpy_sphere, demo_bumps};
use meshsal::testdata::corpus::obj_text;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn tmp_dir(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("meshsal-{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn saliency(mesh: &Path, out: &Path, threads: &str) {
    let o = Command::new(env!("CARGO_BIN_EXE_meshsal"))
        .arg("saliency")
        .arg(mesh)
        .arg("-o")
        .arg(out)
        .args(["--quiet", "--features", "--threads", threads])
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Every file of `dir` by name.
fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect()
}

/// timings.json without the fields that measure time (and, with `threads`, the thread count).
fn timeless(json: &[u8], drop_threads: bool) -> serde_json::Value {
    fn strip(v: &mut serde_json::Value, drop_threads: bool) {
        const TIME: [&str; 8] = [
            "exp",
            "dist",
            "cont",
            "loc",
            "glo",
            "total",
            "total_pipeline",
            "seconds",
        ];
        match v {
            serde_json::Value::Object(m) => {
                m.retain(|k, _| !(TIME.contains(&k.as_str()) || drop_threads && k == "threads"));
                for x in m.values_mut() {
                    strip(x, drop_threads);
                }
            }
            serde_json::Value::Array(a) => a.iter_mut().for_each(|x| strip(x, drop_threads)),
            _ => {}
        }
    }
    let mut v: serde_json::Value = serde_json::from_slice(json).unwrap();
    strip(&mut v, drop_threads);
    v
}

#[test]
fn runs_are_byte_identical_and_threads_agree_to_rounding() {
    let d = tmp_dir("saliency-determinism");
    let m = bumpy_sphere(4, &demo_bumps());
    let mesh = d.join("bumpy.obj");
    std::fs::write(&mesh, obj_text(&m.vertices, &m.faces)).unwrap();
    let (a, b, c) = (d.join("a"), d.join("b"), d.join("c"));
    saliency(&mesh, &a, "1");
    saliency(&mesh, &b, "1");
    saliency(&mesh, &c, "2");
    let (fa, fb, fc) = (files(&a), files(&b), files(&c));
    assert_eq!(fa.keys().collect::<Vec<_>>(), fb.keys().collect::<Vec<_>>());
    assert_eq!(fa.keys().collect::<Vec<_>>(), fc.keys().collect::<Vec<_>>());
    for expected in [
        "saliency.csv",
        "local.npy",
        "global.npy",
        "local.ply",
        "global.ply",
        "features.npy",
        "timings.json",
    ] {
        assert!(fa.contains_key(expected), "{expected} written");
    }
    for (name, bytes) in &fa {
        if name == "timings.json" {
            assert_eq!(timeless(bytes, false), timeless(&fb[name], false));
        } else {
            assert!(bytes == &fb[name], "{name}: two runs differ");
        }
    }

    // --threads 1 against --threads 2: the same choices, the values to rounding level
    let (ta, tc) = (json(&fa["timings.json"]), json(&fc["timings.json"]));
    for key in ["rank_local", "rank_global", "n_clean", "faces_clean"] {
        assert_eq!(ta[key], tc[key], "{key}");
    }
    for g in ["godec_local", "godec_global"] {
        for key in ["iterations", "sparse_entries", "converged"] {
            assert_eq!(
                ta["components"][0][g][key], tc["components"][0][g][key],
                "{g}.{key}"
            );
        }
    }
    for (name, bound) in [
        ("features.npy", 1e-11),
        ("local.npy", 1e-9),
        ("global.npy", 1e-9),
    ] {
        let x = read_npy(&a.join(name)).unwrap().1;
        let y = read_npy(&c.join(name)).unwrap().1;
        assert_eq!(x.len(), y.len());
        let scale = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let diff = x
            .iter()
            .zip(&y)
            .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
        eprintln!(
            "{name}: --threads 1 vs 2: max |difference| {diff:.3e} = {:.3e} of the largest value",
            diff / scale
        );
        assert!(diff <= bound * scale, "{name}: {diff:e} vs {scale:e}");
    }
}

fn json(bytes: &[u8]) -> serde_json::Value {
    serde_json::from_slice(bytes).unwrap()
}
