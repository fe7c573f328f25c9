//! The bad-input corpus (issue 6 item 5), generated here: each file has either an expected
//! error (kind Input, one line that names the file and the problem — checked on the text) or
//! an expected handled result. Plus a mutation run: thousands of corrupted versions of valid
//! files in every format, none of which may panic.

mod common;
mod io_common;

use io_common::{off_text, put, sphere, tmp_dir};
use meshsal::ErrorKind;
use meshsal::io::{parse_mesh, read_clean_mesh, read_mesh};
use meshsal::mesh::clean::clean;
use meshsal::mesh::topology::MeshReport;
use meshsal::testdata::corpus::{
    TRI_OBJ, bad_inputs, handled, handled_inputs, ply_header, tri_ply, tri_stl,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;
use std::time::Instant;

/// Asserts that reading `name` with content `bytes` fails with an Input error whose message
/// starts with the file name and contains every piece of `expect`.
fn fails(dir: &Path, name: &str, bytes: &[u8], expect: &[&str]) {
    let p = put(dir, name, bytes);
    let e = match read_mesh(&p) {
        Ok(m) => panic!(
            "{name}: expected an error, read {} vertices",
            m.n_vertices()
        ),
        Err(e) => e,
    };
    let msg = e.to_string();
    assert_eq!(e.kind, ErrorKind::Input, "{name}: {msg}");
    assert_eq!(e.exit_code(), 3);
    assert!(
        msg.starts_with(&p.display().to_string()),
        "{name}: names the file: {msg}"
    );
    assert!(!msg.contains('\n'), "{name}: one line");
    for piece in expect {
        assert!(
            msg.contains(piece),
            "{name}: '{msg}' should contain '{piece}'"
        );
    }
}

#[test]
fn errors_name_file_and_problem() {
    let d = tmp_dir("io-bad-errors");
    let cases = bad_inputs();
    assert!(cases.len() >= 54, "{} cases", cases.len());
    for c in &cases {
        // header counts are checked against the file size first: 2^31 faces fail fast
        let t = Instant::now();
        fails(&d, &c.name, &c.bytes, &c.expect);
        assert!(t.elapsed().as_secs_f64() < 0.5, "{}: fails fast", c.name);
    }
    // an element without properties takes no bytes: a huge count must not loop
    let t = Instant::now();
    assert_eq!(
        read_mesh(&put(&d, "empty-element.ply", &handled("empty-element.ply")))
            .unwrap()
            .n_faces(),
        1
    );
    assert!(
        t.elapsed().as_secs_f64() < 0.5,
        "no loop over empty records"
    );
    // not a file
    let e = read_mesh(&d.join("missing.obj")).unwrap_err();
    assert!(e.to_string().ends_with("missing.obj: no such file"), "{e}");
    assert_eq!(e.exit_code(), 3);
    let e = read_mesh(&d).unwrap_err();
    assert!(e.to_string().contains("is a directory"), "{e}");
}

#[test]
fn handled_results() {
    let d = tmp_dir("io-bad-handled");
    for (name, bytes) in handled_inputs() {
        assert!(read_mesh(&put(&d, &name, &bytes)).is_ok(), "{name} reads");
    }
    // non-UTF-8 bytes in comments, names and ignored statements are fine
    let m = read_mesh(&put(
        &d,
        "latin1-comment.obj",
        &handled("latin1-comment.obj"),
    ))
    .unwrap();
    assert_eq!(m.n_faces(), 1);
    assert_eq!(
        read_mesh(&put(
            &d,
            "latin1-comment.ply",
            &handled("latin1-comment.ply")
        ))
        .unwrap()
        .n_faces(),
        1
    );
    assert_eq!(
        read_mesh(&put(&d, "latin1-name.stl", &handled("latin1-name.stl")))
            .unwrap()
            .n_faces(),
        1
    );

    // vertices only: loads with no faces; info reports it; processing refuses it
    let p = put(&d, "vertices-only.obj", &handled("vertices-only.obj"));
    let m = read_mesh(&p).unwrap();
    assert_eq!((m.n_vertices(), m.n_faces()), (3, 0));
    let r = MeshReport::new(&clean(&m));
    assert_eq!(
        (r.vertices, r.faces, r.clean.unreferenced_vertices),
        (0, 0, 3)
    );
    assert!(r.to_string().contains("no faces"));
    let e = read_clean_mesh(&p).unwrap_err();
    assert!(
        e.to_string()
            .contains("vertices-only.obj: no faces (3 vertices only)"),
        "{e}"
    );
    let p = put(&d, "vertices-only.ply", &handled("vertices-only.ply"));
    assert_eq!(read_mesh(&p).unwrap().n_faces(), 0);

    // polygons with repeated indices: the fan has a degenerate triangle, dropped by clean
    let p = put(&d, "repeat.obj", &handled("repeat.obj"));
    let m = read_mesh(&p).unwrap();
    assert_eq!(m.faces, vec![[0, 1, 1], [0, 1, 2], [0, 2, 3]]);
    let c = clean(&m);
    assert_eq!(c.stats.degenerate_faces, 1);
    assert_eq!(c.face_map, vec![None, Some(0), Some(1)]);
    assert_eq!(
        c.face_source[0],
        Some(0),
        "takes the label of the face sharing its edge"
    );
    assert_eq!(c.to_input_faces(&[4, 9]), vec![4, 4, 9]);

    // all faces degenerate: loads, cleans to nothing, processing refuses it
    let p = put(&d, "degenerate.obj", &handled("degenerate.obj"));
    let c = clean(&read_mesh(&p).unwrap());
    assert_eq!(
        (c.mesh.n_faces(), c.stats.degenerate_faces, c.stats.welded),
        (0, 2, 1)
    );
    assert_eq!(c.face_source, vec![None, None]);
    assert_eq!(c.to_input_faces(&[]), vec![0, 0]);
    assert_eq!(c.to_input_vertices(&[], -1.0), vec![-1.0; 4]);
    let e = read_clean_mesh(&p).unwrap_err();
    assert!(
        e.to_string()
            .contains("no usable faces: all 2 faces are degenerate or duplicates"),
        "{e}"
    );

    // a 3-vertex mesh: one triangle, an open disc
    let c = clean(&read_mesh(&put(&d, "tri.obj", &handled("tri.obj"))).unwrap());
    let r = MeshReport::new(&c);
    assert_eq!(
        (
            r.vertices,
            r.faces,
            r.edges,
            r.boundary_edges,
            r.boundary_loops
        ),
        (3, 1, 3, 3, 1)
    );
    assert_eq!((r.euler, r.genus, r.components), (1, Some(0), 1));

    // two identical overlapping copies (second copy listed after the first) collapse to one
    let s = sphere(1);
    let n = s.n_vertices();
    let c = clean(&read_mesh(&put(&d, "twice.obj", &handled("twice.obj"))).unwrap());
    assert_eq!(c.mesh, s);
    assert_eq!((c.stats.welded, c.stats.duplicate_faces), (n, s.n_faces()));
    let vals: Vec<f64> = (0..n).map(|i| i as f64).collect();
    let per_input = c.to_input_vertices(&vals, f64::NAN);
    assert_eq!(per_input[..n], vals[..]);
    assert_eq!(per_input[n..], vals[..]);
    let r = MeshReport::new(&c);
    assert!(r.is_closed() && r.nonmanifold_edges == 0);

    // an isolated unreferenced vertex and a duplicate face with flipped orientation
    let c = clean(&read_mesh(&put(&d, "extra.obj", &handled("extra.obj"))).unwrap());
    assert_eq!(c.vertex_map, vec![Some(0), None, Some(1), Some(2)]);
    assert_eq!(
        (c.stats.unreferenced_vertices, c.stats.duplicate_faces),
        (1, 1)
    );
    assert_eq!(
        c.to_input_vertices(&[1.0, 2.0, 3.0], 0.0),
        vec![1.0, 0.0, 2.0, 3.0]
    );
    assert_eq!(c.to_clean_vertices(&[10, 11, 12, 13]), vec![10, 12, 13]);
}

/// Degenerate faces far from any kept face take the label of the nearest connected one.
#[test]
fn dropped_face_labels_propagate() {
    // kept triangle 0-1-2; degenerate chain 2-3-3, 3-4-4 (repeated index), isolated 5-6-6
    let m = meshsal::TriMesh::new(
        vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [2.0, 2.0, 0.0],
            [3.0, 3.0, 0.0],
            [9.0, 9.0, 9.0],
            [8.0, 8.0, 8.0],
        ],
        vec![[3, 4, 4], [0, 1, 2], [2, 3, 3], [5, 6, 6]],
    );
    let c = clean(&m);
    assert_eq!(c.face_source, vec![Some(0), Some(0), Some(0), None]);
    assert_eq!(c.to_input_faces_with(&[7u8], 255), vec![7, 7, 7, 255]);
}

/// Mutations of valid files in every format never panic (errors are fine).
#[test]
fn corrupted_files_never_panic() {
    let s = sphere(1);
    let mut obj = String::new();
    for v in &s.vertices {
        obj += &format!("v {} {} {}\n", v[0], v[1], v[2]);
    }
    for f in &s.faces {
        obj += &format!(
            "f {}/1 -{} {}//2\n",
            f[0] + 1,
            s.n_vertices() - f[1],
            f[2] + 1
        );
    }
    let off = off_text(&s);
    let dir = tmp_dir("io-bad-mutations");
    let ply_path = dir.join("s.ply");
    meshsal::io::ply::write_ply(
        &ply_path,
        &s,
        None,
        &[("quality", &vec![0.5; s.n_vertices()])],
    )
    .unwrap();
    let ply = std::fs::read(&ply_path).unwrap();
    let seeds: Vec<(&str, Vec<u8>)> = vec![
        ("m.obj", obj.into_bytes()),
        ("m.off", off.into_bytes()),
        ("m.ply", ply),
        ("m.stl", tri_stl()),
        (
            "m.ply",
            format!(
                "{}0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
                ply_header("ascii", 3, 1)
            )
            .into_bytes(),
        ),
    ];
    // MESHSAL_MUTATIONS=N for a longer run (default 600 per seed file)
    let rounds: usize = std::env::var("MESHSAL_MUTATIONS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(600);
    let mut rng = ChaCha8Rng::seed_from_u64(
        std::env::var("MESHSAL_MUTATION_SEED")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(7),
    );
    let (mut ok, mut err) = (0, 0);
    for (name, seed) in &seeds {
        for _ in 0..rounds {
            let mut b = seed.clone();
            for _ in 0..rng.random_range(1..6) {
                let len = b.len().max(1);
                match rng.random_range(0..5) {
                    0 => {
                        let i = rng.random_range(0..len);
                        if i < b.len() {
                            b[i] ^= 1 << rng.random_range(0..8);
                        }
                    }
                    1 => b.truncate(rng.random_range(0..len)),
                    2 => {
                        let i = rng.random_range(0..=b.len());
                        let byte = *[b'-', b'0', b'9', b' ', b'\n', b'/', 0xff, b'e']
                            .get(rng.random_range(0..8))
                            .unwrap();
                        b.insert(i, byte);
                    }
                    3 => {
                        let i = rng.random_range(0..len);
                        if i < b.len() {
                            b[i] = rng.random();
                        }
                    }
                    _ => {
                        // overwrite 4 bytes with an extreme integer (counts, indices)
                        let i = rng.random_range(0..len);
                        let v = [u32::MAX, 1 << 31, 0, 255]
                            .get(rng.random_range(0..4))
                            .copied()
                            .unwrap();
                        for (k, x) in v.to_le_bytes().iter().enumerate() {
                            if i + k < b.len() {
                                b[i + k] = *x;
                            }
                        }
                    }
                }
            }
            match parse_mesh(Path::new(name), &b) {
                Ok(l) => {
                    ok += 1;
                    let c = clean(&l.mesh);
                    let _ = MeshReport::new(&c);
                }
                Err(e) => {
                    err += 1;
                    assert!(e.to_string().starts_with(name) && !e.to_string().contains('\n'));
                }
            }
        }
    }
    eprintln!("mutations: {ok} read, {err} rejected");
    assert!(ok > 0 && err > 0);
}

/// `ReadOptions::max_vertices` refuses big meshes with a resource error before reading them.
#[test]
fn vertex_limit_is_a_resource_error() {
    use meshsal::io::{ReadOptions, load_mesh_with, read_clean_mesh_with};
    let d = tmp_dir("io-bad-limit");
    let opts = ReadOptions {
        max_vertices: Some(2),
    };
    let stl = {
        let mut b = vec![0u8; 80];
        b.extend_from_slice(&6u32.to_le_bytes());
        b.extend_from_slice(&[0u8; 300]);
        b
    };
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        (
            "a.obj",
            TRI_OBJ.as_bytes().to_vec(),
            "3 vertices, more than the limit of 2",
        ),
        (
            "a.off",
            b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n".to_vec(),
            "3 vertices",
        ),
        (
            "a.ply",
            tri_ply(),
            "3 vertices, more than the limit of 2 (--max-vertices)",
        ),
        (
            "huge.ply",
            ply_header("binary_little_endian", 1 << 40, 0).into_bytes(),
            "1099511627776 vertices",
        ),
        ("a.stl", stl, "3 vertices after welding (estimated)"),
    ];
    for (name, bytes, expect) in cases {
        let p = put(&d, name, &bytes);
        let e = load_mesh_with(&p, &opts).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Resource, "{name}: {e}");
        assert_eq!(e.exit_code(), 5);
        let msg = e.to_string();
        assert!(
            msg.starts_with(&p.display().to_string()) && msg.contains(expect),
            "{name}: {msg}"
        );
    }
    // within the limit: read; the clean count is checked too
    let p = put(&d, "ok.obj", TRI_OBJ.as_bytes());
    let three = ReadOptions {
        max_vertices: Some(3),
    };
    assert_eq!(
        read_clean_mesh_with(&p, &three).unwrap().mesh.n_vertices(),
        3
    );
}
