//! `meshsal segment` and `meshsal eval-seg` end to end on a small benchmark model.

mod common;
use common::TmpDir;
use meshsal::testdata::shared_or_skip;
use std::path::PathBuf;
use std::process::Command;

fn meshsal() -> Command {
    Command::new(env!("CARGO_BIN_EXE_meshsal"))
}

fn tmp(name: &str) -> TmpDir {
    TmpDir::new(&format!("cliseg-{name}"))
}

#[test]
fn segment_then_score_one_model() {
    let Some(shared) = shared_or_skip("segment_then_score_one_model") else {
        return;
    };
    let bench = shared.join("data/psb-seg-subset");
    let mesh = bench.join("off/341.off");
    let out = tmp("341");
    let st = meshsal()
        .args(["segment", "-q", "-k", "5", "--no-saliency", "-o"])
        .arg(&out)
        .arg(&mesh)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let seg = out.join("341.seg");
    let labels: Vec<usize> = std::fs::read_to_string(&seg)
        .unwrap()
        .lines()
        .map(|l| l.parse().unwrap())
        .collect();
    assert_eq!(labels.len(), 3322, "one label per input face");
    assert!(labels.iter().all(|&l| l < 5));
    assert_eq!(meshsal::segmentation::psb::segment_count(&labels), 5);
    assert!(std::fs::metadata(out.join("segments.ply")).unwrap().len() > 3322 * 3);

    let json = out.join("m.json");
    let st = meshsal()
        .arg("eval-seg")
        .arg(&bench)
        .arg("--seg")
        .arg(&seg)
        .args(["--model", "341", "--json"])
        .arg(&json)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let m = v["seg"].as_object().unwrap();
    let mut keys: Vec<&str> = m.keys().map(String::as_str).collect();
    keys.sort();
    assert_eq!(
        keys,
        [
            "cut_discrepancy",
            "gce",
            "hamming",
            "hamming_rf",
            "hamming_rm",
            "lce",
            "rand_index"
        ]
    );
    for (_, x) in m {
        let x = x.as_f64().unwrap();
        assert!((0.0..=1.0).contains(&x), "{x}");
    }
}

#[test]
fn bad_input_exit_codes() {
    let Some(shared) = shared_or_skip("bad_input_exit_codes") else {
        return;
    };
    let mesh = shared.join("data/psb-seg-subset/off/341.off");
    let code = |args: &[&str]| meshsal().args(args).output().unwrap().status.code();
    let m = mesh.to_str().unwrap();
    assert_eq!(
        code(&["segment", "-q", "-k", "0", "--no-saliency", m]),
        Some(2)
    );
    assert_eq!(
        code(&[
            "segment",
            "-q",
            "-k",
            "4",
            "--no-saliency",
            "/nonexistent.off"
        ]),
        Some(3)
    );
    let bench = shared.join("data/psb-seg-subset");
    let b = bench.to_str().unwrap();
    assert_eq!(
        code(&["eval-seg", b, "--models", "9999", "--no-saliency"]),
        Some(2)
    );
    let bad = tmp("bad");
    let f = bad.join("x.seg");
    std::fs::write(&f, "0\n1\n").unwrap();
    assert_eq!(
        code(&[
            "eval-seg",
            b,
            "--seg",
            f.to_str().unwrap(),
            "--model",
            "341"
        ]),
        Some(3),
        "label count mismatch"
    );
}

#[test]
fn guided_segment_reads_the_saliency_contract() {
    let Some(shared) = shared_or_skip("guided_segment_reads_the_saliency_contract") else {
        return;
    };
    let mesh_path = shared.join("data/psb-seg-subset/off/341.off");
    let mesh = meshsal::io::read_mesh(&mesh_path).unwrap();
    let dir = tmp("sal");
    std::fs::create_dir_all(&dir).unwrap();
    // a saliency field: high on one side of the model
    let g: Vec<f64> = mesh.vertices.iter().map(|v| v[0].max(0.0)).collect();
    meshsal::io::npy::write_npy_1d(&dir.join("global.npy"), &g).unwrap();
    let out = dir.join("out");
    let st = meshsal()
        .args(["segment", "-q", "-k", "5", "--saliency"])
        .arg(&dir)
        .arg("-o")
        .arg(&out)
        .arg(&mesh_path)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let text = std::fs::read_to_string(out.join("341.seg")).unwrap();
    assert_eq!(text.lines().count(), mesh.n_faces());
    assert!(String::from_utf8_lossy(&st.stdout).contains("global.npy"));
    // the wrong length is an input error
    meshsal::io::npy::write_npy_1d(&dir.join("global.npy"), &g[..10]).unwrap();
    let st = meshsal()
        .args(["segment", "-q", "-k", "5", "--saliency"])
        .arg(&dir)
        .arg(&mesh_path)
        .output()
        .unwrap();
    assert_eq!(st.status.code(), Some(3));
}

/// Without `--saliency DIR`, `segment`, `smooth` and `eval-seg` compute the saliency with the
/// pipeline: the same result as from a `meshsal saliency` folder of the same mesh; eval-seg's
/// cache is written on the first run and reused on the second.
#[test]
fn computed_saliency_equals_the_saliency_folder() {
    let Some(shared) = shared_or_skip("computed_saliency_equals_the_saliency_folder") else {
        return;
    };
    let bench = shared.join("data/psb-seg-subset");
    let mesh = bench.join("off/341.off");
    let dir = tmp("computed");
    let run = |args: &[&std::ffi::OsStr]| {
        let st = meshsal().args(args).output().unwrap();
        assert!(
            st.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&st.stderr)
        );
        String::from_utf8_lossy(&st.stdout).into_owned()
    };
    let os = |s: &str| std::ffi::OsString::from(s);
    let sal = dir.join("sal");
    run(&[
        &os("saliency"),
        &os("-q"),
        mesh.as_os_str(),
        &os("-o"),
        sal.as_os_str(),
    ]);
    let (a, b) = (dir.join("a"), dir.join("b"));
    run(&[
        &os("segment"),
        &os("-q"),
        &os("-k"),
        &os("4"),
        &os("--saliency"),
        sal.as_os_str(),
        &os("-o"),
        a.as_os_str(),
        mesh.as_os_str(),
    ]);
    let out = run(&[
        &os("segment"),
        &os("-q"),
        &os("-k"),
        &os("4"),
        &os("-o"),
        b.as_os_str(),
        mesh.as_os_str(),
    ]);
    assert!(out.contains("computed by the pipeline"), "{out}");
    let read = |p: PathBuf| std::fs::read(p).unwrap();
    assert_eq!(read(a.join("341.seg")), read(b.join("341.seg")));
    let (pa, pb) = (dir.join("a.ply"), dir.join("b.ply"));
    run(&[
        &os("smooth"),
        &os("-q"),
        &os("--saliency"),
        sal.as_os_str(),
        &os("-o"),
        pa.as_os_str(),
        mesh.as_os_str(),
    ]);
    run(&[
        &os("smooth"),
        &os("-q"),
        &os("-o"),
        pb.as_os_str(),
        mesh.as_os_str(),
    ]);
    assert_eq!(read(pa), read(pb));
    let cache = dir.join("cache");
    let args = [
        &os("eval-seg"),
        &os("-q"),
        bench.as_os_str(),
        &os("--models"),
        &os("341"),
        &os("--saliency-cache"),
        cache.as_os_str(),
    ];
    let first = run(&args);
    assert!(cache.join("341/global.npy").is_file());
    let second = run(&args);
    let table = |s: &str| {
        s.lines()
            .filter(|l| l.starts_with("| "))
            .map(String::from)
            .collect::<Vec<_>>()
    };
    assert_eq!(table(&first), table(&second));
    assert!(first.contains("| saliency-kmeans |"), "{first}");
}
