//! Determinism (issue 6 item 7): two runs of `meshsal saliency` on the same input write
//! byte-identical files (timings.json compared without its seconds), and `--threads 1` and
//! `--threads 2` agree bit for bit on every value file (`--threads` splits only the O(n²)
//! stream, whose threads own whole source blocks; the dense stages run on
//! `Params::dense_threads` = 1).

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
fn runs_are_byte_identical_and_thread_count_independent() {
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
            assert_eq!(timeless(bytes, true), timeless(&fc[name], true));
        } else {
            assert!(bytes == &fb[name], "{name}: two runs differ");
            assert!(bytes == &fc[name], "{name}: --threads 1 and 2 differ");
        }
    }
    let l = read_npy(&a.join("local.npy")).unwrap().1;
    assert!(l.iter().any(|&x| x != l[0]), "a real result, not constant");
    assert_eq!(json(&fc["timings.json"])["parameters"]["threads"], 2);
}

fn json(bytes: &[u8]) -> serde_json::Value {
    serde_json::from_slice(bytes).unwrap()
}
