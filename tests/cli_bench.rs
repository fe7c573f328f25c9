//! `meshsal bench` run as a program on a small generated mesh: the files, their columns, the
//! per-run child records, and the error without meshes and without the shared folder.

mod common;
use common::TmpDir;
use meshsal::io::ply::write_ply;
use meshsal::mesh::generate::icosphere;
use std::process::Command;

fn tmp_dir(test: &str) -> TmpDir {
    TmpDir::new(&format!("bench-{test}"))
}

#[test]
fn bench_writes_table_and_json() {
    let d = tmp_dir("table");
    let mesh = d.join("sphere.ply");
    let s = icosphere(3);
    write_ply(&mesh, &s, None, &[]).unwrap();
    let small = d.join("small.ply");
    write_ply(&small, &icosphere(2), None, &[]).unwrap();
    let out_dir = d.join("out");
    let out = Command::new(env!("CARGO_BIN_EXE_meshsal"))
        .args(["--threads", "1", "--quiet", "bench"])
        .arg(&mesh)
        .arg(&small)
        .args(["--runs", "1", "--eigen", "40", "-o"])
        .arg(&out_dir)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "stderr: {stderr}");

    let md = std::fs::read_to_string(out_dir.join("bench.md")).unwrap();
    let header = md.lines().next().unwrap();
    for col in [
        "mesh",
        "n",
        "Exp",
        "Dist",
        "Cont",
        "Loc",
        "Glo",
        "total",
        "CPU",
        "peak RSS",
        "skipped",
        "tiles skipped",
        "all-pairs GEMM",
    ] {
        assert!(header.contains(col), "column {col} missing from {header}");
    }
    let row = md
        .lines()
        .find(|l| l.starts_with("| sphere.ply"))
        .expect("row of the mesh");
    let cells: Vec<&str> = row.split('|').map(str::trim).collect();
    // leading and trailing empty cells around the 14 columns
    assert_eq!(cells.len(), 16, "{row}");
    assert_eq!(cells[2], s.n_vertices().to_string());
    assert!(md.contains("| Dinosaur | 14k | 2.02 | 3.19 | 4.10 | 2.85 | 4.33 | 16.5 |"));
    assert!(md.contains("| Armadillo | 34k | 5.65 | 11.68 | 12.65 | 5.39 | 7.19 | 42.6 |"));
    assert_eq!(
        md,
        String::from_utf8_lossy(&out.stdout),
        "the table is also printed"
    );

    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("bench.json")).unwrap())
            .unwrap();
    assert_eq!(j["runs"], 1);
    assert_eq!(j["threads"], 1);
    assert!(j["gemm_gflops"].as_f64().unwrap() > 0.0);
    let rows = j["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    assert!(j["scaling_fit"]["exponent"].as_f64().unwrap().is_finite());
    let r = &rows[0];
    assert_eq!(r["n"].as_u64().unwrap() as usize, s.n_vertices());
    let stages: Vec<f64> = ["exp", "dist", "cont", "loc", "glo"]
        .iter()
        .map(|k| r[*k].as_f64().unwrap())
        .collect();
    assert!(stages.iter().all(|&t| t > 0.0), "{stages:?}");
    let total = r["total"].as_f64().unwrap();
    assert!(
        stages.iter().sum::<f64>() <= total * 1.001 + 1e-3,
        "{stages:?} vs {total}"
    );
    // a process that read and decomposed a mesh holds at least a few MiB at its peak
    let rss = r["peak_rss_mib"].as_f64().unwrap();
    assert!(rss > 2.0 && rss < 4096.0, "peak RSS {rss} MiB");
    let skip = r["tiles_skipped"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&skip));
    let skip_fine = r["skipped"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&skip_fine));
    assert!(r["gemm_floor"].as_f64().unwrap() > 0.0);
    let runs = r["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 1);
    assert!(
        runs[0]["tile_pairs"].as_u64().unwrap() >= runs[0]["tile_pairs_computed"].as_u64().unwrap()
    );
    assert!(
        runs[0]["target_pairs"].as_u64().unwrap()
            >= runs[0]["target_pairs_computed"].as_u64().unwrap()
    );
    assert_eq!(j["paper"].as_array().unwrap().len(), 2);
}

#[test]
fn bench_without_meshes_or_shared_folder_is_a_usage_error() {
    let d = tmp_dir("noshared");
    let out = Command::new(env!("CARGO_BIN_EXE_meshsal"))
        .env("MESHSAL_SHARED", d.join("absent"))
        .args(["--threads", "1", "bench", "-o"])
        .arg(d.join("out"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {stderr}");
    assert!(stderr.contains("shared data folder"), "{stderr}");
    assert!(!d.join("out").exists());
}

#[test]
fn bench_reports_a_bad_mesh_with_its_exit_code() {
    let d = tmp_dir("bad");
    let mesh = d.join("broken.off");
    std::fs::write(&mesh, "OFF\n3 1 0\n0 0 0\n1 0 0\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_meshsal"))
        .args(["--threads", "1", "bench"])
        .arg(&mesh)
        .args(["--runs", "1", "-o"])
        .arg(d.join("out"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "stderr: {stderr}");
    assert!(stderr.contains("broken.off"), "{stderr}");
}
