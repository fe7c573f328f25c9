//! The generated bad-input corpus (issue 6 item 5): mesh files that must be refused with a
//! one-line `Input` error naming the file and the problem ([`bad_inputs`]), and odd but legal
//! files that must be read ([`handled_inputs`]). Generated here, never hand-copied, so the
//! reader tests (`tests/io_bad_inputs.rs`), the command-line test over `meshsal saliency`
//! (`tests/cli_corpus.rs`) and the fuzz seeds (`examples/fuzz_seeds.rs`) share one list.

use crate::mesh::TriMesh;
use crate::mesh::generate::icosphere;
use std::path::{Path, PathBuf};

/// A file the readers must refuse: kind `Input`, one line starting with the file's path and
/// containing every piece of `expect`.
#[derive(Clone, Debug)]
pub struct BadInput {
    /// File name; its extension picks the reader.
    pub name: String,
    pub bytes: Vec<u8>,
    pub expect: Vec<&'static str>,
}

/// One triangle as OBJ text.
pub const TRI_OBJ: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";

/// A PLY header with float `x y z` vertices and `uchar int` face lists.
pub fn ply_header(fmt: &str, nv: u64, nf: u64) -> String {
    format!(
        "ply\nformat {fmt} 1.0\nelement vertex {nv}\nproperty float x\nproperty float y\n\
         property float z\nelement face {nf}\nproperty list uchar int vertex_indices\nend_header\n"
    )
}

/// A valid binary little-endian PLY of one triangle.
pub fn tri_ply() -> Vec<u8> {
    let mut b = ply_header("binary_little_endian", 3, 1).into_bytes();
    for v in [[0f32, 0., 0.], [1., 0., 0.], [0., 1., 0.]] {
        for x in v {
            b.extend_from_slice(&x.to_le_bytes());
        }
    }
    b.push(3);
    for i in [0i32, 1, 2] {
        b.extend_from_slice(&i.to_le_bytes());
    }
    b
}

/// A valid binary STL of one triangle.
pub fn tri_stl() -> Vec<u8> {
    let mut b = vec![0u8; 80];
    b.extend_from_slice(&1u32.to_le_bytes());
    b.extend_from_slice(&[0; 12]);
    for v in [[0f32, 0., 0.], [1., 0., 0.], [0., 1., 0.]] {
        for x in v {
            b.extend_from_slice(&x.to_le_bytes());
        }
    }
    b.extend_from_slice(&[0, 0]);
    b
}

/// An icosphere whose coordinates are exactly representable as f32 (so every format, float or
/// text, can hold them exactly), scaled and shifted off the origin.
pub fn sphere(level: u32) -> TriMesh {
    let mut m = icosphere(level);
    for v in m.vertices.iter_mut() {
        *v = [v[0] * 2.0 + 1.0, v[1] * 3.0 - 0.5, v[2] + 10.0].map(|x| x as f32 as f64);
    }
    m
}

/// OBJ text of `vertices` and `faces` (0-based in, 1-based out).
pub fn obj_text(vertices: &[[f64; 3]], faces: &[[usize; 3]]) -> String {
    let mut t = String::new();
    for v in vertices {
        t += &format!("v {} {} {}\n", v[0], v[1], v[2]);
    }
    for f in faces {
        t += &format!("f {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1);
    }
    t
}

/// OFF text of `m`.
pub fn off_text(m: &TriMesh) -> String {
    let mut t = format!("OFF\n{} {} 0\n", m.n_vertices(), m.n_faces());
    for v in &m.vertices {
        t += &format!("{} {} {}\n", v[0], v[1], v[2]);
    }
    for f in &m.faces {
        t += &format!("3 {} {} {}\n", f[0], f[1], f[2]);
    }
    t
}

fn bad(name: &str, bytes: impl Into<Vec<u8>>, expect: &[&'static str]) -> BadInput {
    BadInput {
        name: name.to_string(),
        bytes: bytes.into(),
        expect: expect.to_vec(),
    }
}

/// Every file the readers must refuse with an `Input` error (exit code 3), with the pieces its
/// message must contain.
pub fn bad_inputs() -> Vec<BadInput> {
    let mut v = Vec::new();
    // empty and whitespace-only files, every format
    for ext in ["obj", "off", "ply", "stl", "xyz"] {
        v.push(bad(&format!("empty.{ext}"), b"".to_vec(), &["empty file"]));
    }
    v.push(bad("blank.obj", b"\n  \n".to_vec(), &["only whitespace"]));
    // no vertices
    v.push(bad(
        "novertex.obj",
        b"# nothing\ng x\n".to_vec(),
        &["no vertices"],
    ));
    v.push(bad(
        "novertex.ply",
        ply_header("ascii", 0, 0),
        &["no vertices"],
    ));
    // face index out of range
    v.push(bad(
        "range.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 5\n".to_vec(),
        &["line 4", "face index 5 out of range (3 vertices)"],
    ));
    v.push(bad(
        "range.off",
        b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n".to_vec(),
        &["line 6", "face index 3 out of range (3 vertices)"],
    ));
    v.push(bad(
        "negidx.off",
        b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n".to_vec(),
        &["face index -1 out of range"],
    ));
    let mut ascii_ply = ply_header("ascii", 3, 1).into_bytes();
    ascii_ply.extend_from_slice(b"0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n");
    v.push(bad(
        "range-ascii.ply",
        ascii_ply,
        &[
            "line 13",
            "face 0 of 1",
            "vertex index 7 out of range (3 vertices)",
        ],
    ));
    let mut bin = tri_ply();
    let n = bin.len();
    bin[n - 4..].copy_from_slice(&9i32.to_le_bytes());
    v.push(bad(
        "range-bin.ply",
        bin,
        &["face 0 of 1", "vertex index 9 out of range (3 vertices)"],
    ));
    // OBJ index 0 and out-of-range negative indices
    v.push(bad(
        "zero.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n".to_vec(),
        &["line 4", "vertex index 0 (OBJ indices start at 1)"],
    ));
    v.push(bad(
        "neg.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n".to_vec(),
        &[
            "line 4",
            "relative vertex index -4 out of range (3 defined so far)",
        ],
    ));
    v.push(bad(
        "negvt.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/-2 2/1 3/1\n".to_vec(),
        &["relative texture index -2"],
    ));
    v.push(bad(
        "hugeidx.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999999\n".to_vec(),
        &["invalid vertex index"],
    ));
    v.push(bad(
        "corner.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1/1/1 2 3\n".to_vec(),
        &["malformed face corner"],
    ));
    v.push(bad(
        "twocorners.obj",
        b"v 0 0 0\nv 1 0 0\nf 1 2\n".to_vec(),
        &["line 3", "face with 2 vertices"],
    ));
    v.push(bad(
        "twocorners.off",
        b"OFF\n2 1 0\n0 0 0\n1 0 0\n2 0 1\n".to_vec(),
        &["face with 2 vertices"],
    ));
    // NaN and inf coordinates
    v.push(bad(
        "nan.obj",
        b"v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n".to_vec(),
        &["line 2", "non-finite coordinate 'nan'"],
    ));
    v.push(bad(
        "inf.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 -inf 0\nf 1 2 3\n".to_vec(),
        &["line 3", "non-finite coordinate '-inf'"],
    ));
    v.push(bad(
        "inf.off",
        b"OFF\n3 1 0\n0 0 0\n1 0 infinity\n0 1 0\n3 0 1 2\n".to_vec(),
        &["line 4", "non-finite"],
    ));
    let mut nan_ply = tri_ply();
    let at = nan_ply.len() - 13 - 12 + 4; // vertex 2, y
    nan_ply[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    v.push(bad(
        "nan.ply",
        nan_ply,
        &["vertex 2: non-finite coordinate (0, NaN, 0)"],
    ));
    let mut inf_stl = tri_stl();
    inf_stl[84 + 12 + 4..84 + 12 + 8].copy_from_slice(&f32::INFINITY.to_le_bytes());
    v.push(bad(
        "inf.stl",
        inf_stl,
        &["triangle 0: non-finite coordinate (0, inf, 0)"],
    ));
    v.push(bad(
        "nan-ascii.stl",
        b"solid x\nfacet normal 0 0 0\nouter loop\nvertex 0 0 0\nvertex NaN 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid\n".to_vec(),
        &["line 5", "non-finite"],
    ));
    // truncated binary PLY and STL
    let full = tri_ply();
    v.push(bad(
        "trunc.ply",
        &full[..full.len() - 3],
        &["face 0 of 1", "unexpected end of file (truncated?)"],
    ));
    v.push(bad(
        "trunc-vertices.ply",
        &full[..full.len() - 20],
        &[
            "header claims 3 'vertex', 1 'face' elements (at least 37 bytes) but only 29 bytes follow the header",
        ],
    ));
    let stl = tri_stl();
    v.push(bad(
        "trunc.stl",
        &stl[..stl.len() - 10],
        &["header claims 1 triangles (134 bytes) but the file has 124 bytes"],
    ));
    v.push(bad(
        "short.stl",
        vec![0u8; 50],
        &["too short for a binary STL header"],
    ));
    v.push(bad("zero.stl", vec![0u8; 84], &["0 triangles"]));
    v.push(bad(
        "openfacet.stl",
        b"solid x\nfacet normal 0 0 0\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n".to_vec(),
        &["file ends inside the facet started on line 4"],
    ));
    // PLY header claiming more elements than the file holds; 2^31 faces must fail fast
    let mut more = ply_header("binary_little_endian", 1000, 1).into_bytes();
    more.extend_from_slice(&full[full.len() - 49..]);
    v.push(bad(
        "more.ply",
        more,
        &[
            "header claims 1000 'vertex', 1 'face' elements (at least 12001 bytes) but only 49 bytes follow",
        ],
    ));
    let mut huge = ply_header("binary_little_endian", 3, 1 << 31).into_bytes();
    huge.extend_from_slice(&full[full.len() - 49..]);
    v.push(bad(
        "huge.ply",
        huge,
        &["header claims 3 'vertex', 2147483648 'face' elements"],
    ));
    v.push(bad(
        "huge-ascii.ply",
        format!(
            "{}0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
            ply_header("ascii", 3, 1 << 31)
        ),
        &["header claims 3 'vertex', 2147483648 'face' elements"],
    ));
    v.push(bad(
        "huge.off",
        b"OFF\n3 2147483648 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n".to_vec(),
        &["header claims 3 vertices and 2147483648 faces"],
    ));
    v.push(bad(
        "short.off",
        b"OFF\n4 0 0\n0 0 0\n1 0 0\n0 1 0\n".to_vec(),
        &["file ends after 3 of 4 vertices"],
    ));
    // malformed PLY headers
    v.push(bad(
        "noend.ply",
        b"ply\nformat ascii 1.0\nelement vertex 3\n".to_vec(),
        &["no 'end_header'"],
    ));
    v.push(bad(
        "noformat.ply",
        b"ply\nelement vertex 0\nend_header\n".to_vec(),
        &["no 'format'"],
    ));
    v.push(bad(
        "badtype.ply",
        b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\nend_header\n".to_vec(),
        &["header line 4", "unknown property type 'float128'"],
    ));
    v.push(bad(
        "floatidx.ply",
        ply_header("ascii", 3, 1).replace("uchar int", "uchar float"),
        &["not of an integer type"],
    ));
    v.push(bad(
        "floatcount.ply",
        ply_header("ascii", 3, 1).replace("uchar int", "float int"),
        &["list count type must be an integer"],
    ));
    v.push(bad(
        "noy.ply",
        ply_header("ascii", 3, 0).replace("property float y\n", ""),
        &["no 'y' property"],
    ));
    v.push(bad(
        "negcount.ply",
        format!(
            "{}0 0 0\n1 0 0\n0 1 0\n-3 0 1 2\n",
            ply_header("ascii", 3, 1).replace("uchar int", "char int")
        ),
        &["negative list length -3"],
    ));
    v.push(bad(
        "badnum.ply",
        format!(
            "{}0 0 0\n1 x 0\n0 1 0\n3 0 1 2\n",
            ply_header("ascii", 3, 1)
        ),
        &["line 11", "invalid number 'x'"],
    ));
    // wrong magic
    v.push(bad(
        "magic.ply",
        b"plx\nformat ascii 1.0\nend_header\n".to_vec(),
        &["not a PLY file"],
    ));
    v.push(bad(
        "magic.off",
        b"OFX\n3 1 0\n".to_vec(),
        &["line 1", "not an OFF file (starts with 'OFX'"],
    ));
    v.push(bad(
        "4d.off",
        b"4OFF\n3 1 0\n".to_vec(),
        &["4OFF (not a 3-D mesh) is not supported"],
    ));
    v.push(bad(
        "binary.off",
        b"OFF BINARY\n".to_vec(),
        &["binary OFF is not supported"],
    ));
    v.push(bad(
        "ply-as.stl",
        tri_ply(),
        &["the content looks like PLY, not STL"],
    ));
    v.push(bad(
        "garbage.xyz",
        b"\x00\x01hello".to_vec(),
        &["unknown mesh format"],
    ));
    // non-UTF-8 bytes where numbers are expected
    v.push(bad(
        "latin1.obj",
        b"v 0 0 0\nv 1 \xe9 0\nv 0 1 0\nf 1 2 3\n".to_vec(),
        &["line 2", "invalid coordinate"],
    ));
    v.push(bad(
        "latin1.off",
        b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 \xff\n3 0 1 2\n".to_vec(),
        &["line 5", "invalid coordinate"],
    ));
    v.push(bad(
        "latin1face.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 \xff\n".to_vec(),
        &["line 4", "invalid vertex index"],
    ));
    v.extend(found_by_fuzzing());
    v
}

/// Inputs the fuzzers found (each once made a reader misbehave; see `fuzz/README.md`).
fn found_by_fuzzing() -> Vec<BadInput> {
    Vec::new()
}

/// `.npy` inputs the `npy` fuzz target found (each once made the reader panic), with a piece
/// of the error it must give now.
pub fn npy_found_by_fuzzing() -> Vec<(Vec<u8>, &'static str)> {
    // 2026-12-14, 154k runs: a two-byte character first in 'descr' ('ʖ4') was split inside it
    let descr = b"\x93NUMPY\x01\x80v\x00{A'descr': '\xca\x964', 'fortran_order': False, ' '<i4'\x00\x00\x00\x00\x00\x00\x04hapv_\x11rder': Filse, 'shape': (2, 2), }                  }       \"      \x00".to_vec();
    // the same character as the type code after a valid byte order
    let mut code = b"\x93NUMPY\x01\x00\x46\x00{'descr': '<".to_vec();
    code.extend_from_slice("ʖ".as_bytes());
    code.extend_from_slice(b"', 'fortran_order': False, 'shape': (1,), }");
    while code.len() < 10 + 0x46 {
        code.push(b' ');
    }
    code.extend_from_slice(&[0; 8]);
    vec![
        (descr, "unsupported npy descr"),
        (code, "unsupported npy dtype"),
    ]
}

/// Odd but legal files the readers must accept, by name. What a program may do with them
/// differs (a point cloud has nothing to process; all-degenerate faces clean to nothing), and
/// each test says it; none may panic.
pub fn handled_inputs() -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = Vec::new();
    let mut add = |name: &str, bytes: Vec<u8>| v.push((name.to_string(), bytes));
    // non-UTF-8 bytes in comments, names and ignored statements
    add(
        "latin1-comment.obj",
        b"# caf\xe9\no \xff\xfe\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl \xe9\nf 1 2 3\n".to_vec(),
    );
    let mut ply = ply_header("ascii", 3, 1)
        .replace("ply\n", "ply\ncomment \u{e9}t\u{e9} \u{1F600}\n")
        .into_bytes();
    ply.extend_from_slice(b"0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
    ply.splice(4..4, *b"comment \xff\n");
    add("latin1-comment.ply", ply);
    add(
        "latin1-name.stl",
        b"solid caf\xe9\nfacet normal 0 0 0\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid\n".to_vec(),
    );
    // an element without properties takes no bytes, whatever its count
    add(
        "empty-element.ply",
        format!(
            "{}0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
            ply_header("ascii", 3, 1)
                .replace("end_header", "element junk 9223372036854775807\nend_header")
        )
        .into_bytes(),
    );
    // vertices only (a point cloud)
    add("vertices-only.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\n".to_vec());
    add(
        "vertices-only.ply",
        format!("{}0 0 0\n", ply_header("ascii", 1, 0)).into_bytes(),
    );
    // polygons with repeated indices
    add(
        "repeat.obj",
        b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 2 3 4\n".to_vec(),
    );
    // all faces degenerate
    add(
        "degenerate.obj",
        b"v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 0 0\nf 1 2 3\nf 1 4 2\n".to_vec(),
    );
    // a 3-vertex mesh
    add("tri.obj", TRI_OBJ.as_bytes().to_vec());
    // two identical overlapping copies (second copy listed after the first)
    let s = sphere(1);
    let n = s.n_vertices();
    let mut vertices = s.vertices.clone();
    vertices.extend_from_slice(&s.vertices);
    let mut faces = s.faces.clone();
    faces.extend(s.faces.iter().map(|f| f.map(|i| i + n)));
    add("twice.obj", obj_text(&vertices, &faces).into_bytes());
    // an isolated unreferenced vertex and a duplicate face with flipped orientation
    add(
        "extra.obj",
        b"v 0 0 0\nv 5 5 5\nv 1 0 0\nv 0 1 0\nf 1 3 4\nf 1 4 3\n".to_vec(),
    );
    v
}

/// The bytes of the handled input `name` (panics on an unknown name: for tests).
pub fn handled(name: &str) -> Vec<u8> {
    handled_inputs()
        .into_iter()
        .find(|(n, _)| n == name)
        .map(|(_, b)| b)
        .unwrap_or_else(|| panic!("no handled corpus file {name}"))
}

/// Writes every corpus file (bad and handled) into `dir` and returns their paths.
pub fn write_all(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let mut out = Vec::new();
    let files = bad_inputs()
        .into_iter()
        .map(|b| (b.name, b.bytes))
        .chain(handled_inputs());
    for (name, bytes) in files {
        let p = dir.join(&name);
        std::fs::write(&p, bytes)?;
        out.push(p);
    }
    Ok(out)
}
