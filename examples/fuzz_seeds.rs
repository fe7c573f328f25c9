//! Writes the seed corpora of the fuzz targets (`fuzz/`): `DIR/<target>/…` for the targets obj,
//! off, ply, stl, npy, csv and seg. The mesh seeds are the generated bad-input corpus
//! (`meshsal::testdata::corpus`) sorted by extension, plus small valid meshes in every variant
//! of every format; the npy / csv / seg seeds are files as meshsal writes them plus hand-made
//! variants (other dtypes, byte orders, Fortran order, quoted CSV fields, a BOM).
//!
//! `cargo run --release --example fuzz_seeds -- fuzz/corpus` (the default folder).

use meshsal::io::csv::write_csv;
use meshsal::io::npy::{write_npy_1d, write_npy_2d};
use meshsal::io::ply::write_ply;
use meshsal::testdata::corpus::{
    bad_inputs, handled_inputs, npy_found_by_fuzzing, obj_text, off_text, sphere,
};
use std::fs;
use std::path::{Path, PathBuf};

fn put(dir: &Path, name: &str, bytes: &[u8]) {
    fs::write(dir.join(name), bytes).expect("write seed");
}

/// A `.npy` file with header dict `dict` and payload `data` (format version 1).
fn npy(dict: &str, data: &[u8]) -> Vec<u8> {
    let mut header = dict.to_string();
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut b = b"\x93NUMPY\x01\x00".to_vec();
    b.extend_from_slice(&(header.len() as u16).to_le_bytes());
    b.extend_from_slice(header.as_bytes());
    b.extend_from_slice(data);
    b
}

fn main() {
    let root = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "fuzz/corpus".into()),
    );
    let dirs: Vec<PathBuf> = ["obj", "off", "ply", "stl", "npy", "csv", "seg"]
        .iter()
        .map(|t| root.join(t))
        .collect();
    for d in &dirs {
        fs::create_dir_all(d).expect("create seed folder");
    }
    let dir = |t: &str| root.join(t);
    let mut count = 0usize;

    // the generated corpus, by extension (other extensions go to every mesh target)
    let files = bad_inputs()
        .into_iter()
        .map(|b| (b.name, b.bytes))
        .chain(handled_inputs());
    for (name, bytes) in files {
        let ext = Path::new(&name)
            .extension()
            .map(|e| e.to_string_lossy().into_owned())
            .unwrap_or_default();
        let targets: Vec<&str> = match ext.as_str() {
            "obj" | "off" | "ply" | "stl" => vec![ext.as_str()],
            _ => vec!["obj", "off", "ply", "stl"],
        };
        for t in targets {
            put(&dir(t), &name, &bytes);
            count += 1;
        }
    }

    // valid meshes in every variant
    let s = sphere(1);
    put(
        &dir("obj"),
        "sphere.obj",
        obj_text(&s.vertices, &s.faces).as_bytes(),
    );
    let mut obj = String::from("# corners with texture and normal indices, negative indices\n");
    for v in &s.vertices {
        obj += &format!("v {} {} {}\n", v[0], v[1], v[2]);
    }
    obj += "vt 0 0\nvt 1 0\nvn 0 0 1\n";
    for f in &s.faces {
        obj += &format!(
            "f {}/1/1 -{}/2 {}//1\n",
            f[0] + 1,
            s.n_vertices() - f[1],
            f[2] + 1
        );
    }
    obj += "f 1 2 3 4 5\n";
    put(&dir("obj"), "sphere-corners.obj", obj.as_bytes());
    put(&dir("off"), "sphere.off", off_text(&s).as_bytes());
    put(
        &dir("off"),
        "quad.off",
        b"OFF\n# comment\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3 255 0 0\n",
    );
    put(
        &dir("off"),
        "coff.off",
        b"COFF 3 1 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 255 255\n3 0 1 2\n",
    );
    let tmp = std::env::temp_dir().join(format!("meshsal-seeds-{}", std::process::id()));
    fs::create_dir_all(&tmp).expect("temp folder");
    let q: Vec<f64> = (0..s.n_vertices()).map(|i| i as f64 * 0.25).collect();
    let colors: Vec<[u8; 3]> = (0..s.n_vertices()).map(|i| [i as u8, 7, 200]).collect();
    let p = tmp.join("s.ply");
    write_ply(&p, &s, Some(&colors), &[("quality", &q)]).expect("ply");
    put(&dir("ply"), "sphere-bin.ply", &fs::read(&p).expect("read"));
    let mut ascii = format!(
        "ply\nformat ascii 1.0\ncomment seed\nelement vertex {}\nproperty double x\nproperty double y\nproperty double z\nproperty uchar red\nelement face {}\nproperty list uint8 uint32 vertex_indices\nproperty int flags\nend_header\n",
        s.n_vertices(),
        s.n_faces()
    );
    for v in &s.vertices {
        ascii += &format!("{} {} {} 9\n", v[0], v[1], v[2]);
    }
    for f in &s.faces {
        ascii += &format!("3 {} {} {} 0\n", f[0], f[1], f[2]);
    }
    put(&dir("ply"), "sphere-ascii.ply", ascii.as_bytes());
    let mut be = b"ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar short vertex_indices\nend_header\n".to_vec();
    for v in [[0f32, 0., 0.], [1., 0., 0.], [0., 1., 0.]] {
        for x in v {
            be.extend_from_slice(&x.to_be_bytes());
        }
    }
    be.push(3);
    for i in [0i16, 1, 2] {
        be.extend_from_slice(&i.to_be_bytes());
    }
    put(&dir("ply"), "tri-be.ply", &be);
    let mut stl = vec![0u8; 80];
    stl.extend_from_slice(&(s.n_faces() as u32).to_le_bytes());
    let mut stl_ascii = String::from("solid sphere\n");
    for f in &s.faces {
        stl.extend_from_slice(&[0; 12]);
        stl_ascii += " facet normal 0 0 0\n  outer loop\n";
        for &i in f {
            for x in s.vertices[i] {
                stl.extend_from_slice(&(x as f32).to_le_bytes());
            }
            let v = s.vertices[i];
            stl_ascii += &format!("   vertex {} {} {}\n", v[0], v[1], v[2]);
        }
        stl.extend_from_slice(&[0, 0]);
        stl_ascii += "  endloop\n endfacet\n";
    }
    stl_ascii += "endsolid sphere\n";
    put(&dir("stl"), "sphere-bin.stl", &stl);
    put(&dir("stl"), "sphere-ascii.stl", stl_ascii.as_bytes());

    // npy: as meshsal writes them, and other dtypes / orders / versions
    let p = tmp.join("a.npy");
    write_npy_1d(&p, &q).expect("npy");
    put(&dir("npy"), "vector-f8.npy", &fs::read(&p).expect("read"));
    write_npy_2d(&p, 3, 2, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]).expect("npy");
    put(&dir("npy"), "matrix-f8.npy", &fs::read(&p).expect("read"));
    for (i, (bytes, _)) in npy_found_by_fuzzing().into_iter().enumerate() {
        put(&dir("npy"), &format!("found-{i}.npy"), &bytes);
    }
    let f4: Vec<u8> = [1.5f32, -2.0, 3.25]
        .iter()
        .flat_map(|x| x.to_le_bytes())
        .collect();
    put(
        &dir("npy"),
        "f4.npy",
        &npy(
            "{'descr': '<f4', 'fortran_order': False, 'shape': (3,), }",
            &f4,
        ),
    );
    let be8: Vec<u8> = [1.0f64, 2.0].iter().flat_map(|x| x.to_be_bytes()).collect();
    put(
        &dir("npy"),
        "f8-be-fortran.npy",
        &npy(
            "{'descr': '>f8', 'fortran_order': True, 'shape': (2, 1), }",
            &be8,
        ),
    );
    let i2: Vec<u8> = [7i16, -3, 0, 9]
        .iter()
        .flat_map(|x| x.to_le_bytes())
        .collect();
    put(
        &dir("npy"),
        "i2.npy",
        &npy(
            "{'descr': '<i2', 'fortran_order': False, 'shape': (2, 2), }",
            &i2,
        ),
    );
    put(
        &dir("npy"),
        "bool.npy",
        &npy(
            "{'descr': '|b1', 'fortran_order': False, 'shape': (3,), }",
            &[1, 0, 1],
        ),
    );
    put(
        &dir("npy"),
        "u1-scalar.npy",
        &npy(
            "{'descr': '|u1', 'fortran_order': False, 'shape': (), }",
            &[5],
        ),
    );

    // csv: as meshsal writes them, and variants
    let p = tmp.join("a.csv");
    let idx: Vec<f64> = (0..q.len()).map(|i| i as f64).collect();
    write_csv(&p, &["vertex", "local", "global"], &[&idx, &q, &q]).expect("csv");
    let mut written = vec![1u8]; // column selector byte: "global"
    written.extend_from_slice(&fs::read(&p).expect("read"));
    put(&dir("csv"), "saliency.csv", &written);
    put(
        &dir("csv"),
        "quoted.csv",
        b"\x00\xef\xbb\xbf\"local\",\"global\"\r\n\"1.5\",2\r\n-3e-7, 4\r\n\r\n",
    );
    put(
        &dir("csv"),
        "short-row.csv",
        b"\x01vertex,local,global\n0,1,2\n1,2\n",
    );
    put(&dir("csv"), "nan.csv", b"\x00local\nnan\ninf\n-0\n1e308\n");

    // seg: one label per face
    put(&dir("seg"), "tetra.seg", b"0\n0\n1\n2\n");
    put(&dir("seg"), "spaces.seg", b"3 3 3 18446744073709551615");
    put(&dir("seg"), "bad.seg", b"0\n-1\nx\n");
    let _ = fs::remove_dir_all(&tmp);
    let total: usize = dirs
        .iter()
        .map(|d| fs::read_dir(d).map(|r| r.count()).unwrap_or(0))
        .sum();
    println!(
        "wrote {total} seed files ({count} from the generated corpus) under {}",
        root.display()
    );
}
