//! Determinism (issue 6 item 7): two runs of `meshsal saliency` on the same input write
//! byte-identical files (timings.json compared without its seconds), and `--threads 1` and
//! `--threads 2` agree bit for bit on every value file (the O(n²) stream's threads own whole
//! source blocks; the rank estimate, GoDec and the spectrum's products reduce over chunks fixed
//! by the shape; Dmax is an exact maximum). Also: the GoDec stopping flags.

mod common;
use common::TmpDir;
use meshsal::io::npy::read_npy;
use meshsal::mesh::generate::{bumpy_sphere, demo_bumps};
use meshsal::testdata::corpus::obj_text;
use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

fn tmp_dir(test: &str) -> TmpDir {
    TmpDir::new(test)
}

fn saliency(mesh: &Path, out: &Path, threads: &str) {
    saliency_with(mesh, out, &["--features", "--threads", threads]);
}

fn saliency_with(mesh: &Path, out: &Path, args: &[&str]) {
    let o = Command::new(env!("CARGO_BIN_EXE_meshsal"))
        .arg("saliency")
        .arg(mesh)
        .arg("-o")
        .arg(out)
        .arg("--quiet")
        .args(args)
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

/// `--godec-stall 0` is the literal `GoDec.m` loop (101 iterations on real features); the
/// default stall stop ends at a multiple of 10 (or the cap); `--godec-iterations` caps it; bad
/// values are usage errors (exit 2).
#[test]
fn godec_stopping_flags() {
    let d = tmp_dir("saliency-godec-flags");
    let m = bumpy_sphere(3, &demo_bumps());
    let mesh = d.join("bumpy.obj");
    std::fs::write(&mesh, obj_text(&m.vertices, &m.faces)).unwrap();
    let godec = |dir: &Path| {
        let t = json(&std::fs::read(dir.join("timings.json")).unwrap());
        let c = &t["components"][0];
        ["godec_local", "godec_global"].map(|k| {
            (
                c[k]["iterations"].as_u64().unwrap(),
                c[k]["stalled"].as_bool().unwrap(),
            )
        })
    };
    let (lit, def, cap) = (d.join("literal"), d.join("default"), d.join("cap"));
    saliency_with(&mesh, &lit, &["--godec-stall", "0"]);
    saliency_with(&mesh, &def, &[]);
    saliency_with(
        &mesh,
        &cap,
        &["--godec-stall", "0", "--godec-iterations", "7"],
    );
    for (it, stalled) in godec(&lit) {
        assert_eq!((it, stalled), (101, false), "literal loop");
    }
    for (it, stalled) in godec(&def) {
        assert!(
            (stalled && it % 10 == 0 && (30..=100).contains(&it)) || (!stalled && it == 101),
            "default: {it} iterations, stalled {stalled}"
        );
    }
    assert!(
        godec(&def).iter().any(|g| g.1),
        "the stall stop fires on real features"
    );
    for (it, stalled) in godec(&cap) {
        assert_eq!((it, stalled), (7, false), "capped");
    }
    let t = json(&std::fs::read(def.join("timings.json")).unwrap());
    assert_eq!(t["parameters"]["godec_stall_window"], 10);
    for bad in [["--godec-iterations", "0"], ["--godec-stall", "x"]] {
        let o = Command::new(env!("CARGO_BIN_EXE_meshsal"))
            .arg("saliency")
            .arg(&mesh)
            .arg("-o")
            .arg(d.join("bad"))
            .arg("--quiet")
            .args(bad)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{bad:?}");
        assert!(!d.join("bad").exists());
    }
}
