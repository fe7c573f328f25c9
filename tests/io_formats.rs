//! Format coverage: files generated here in every supported variant are read back and
//! compared with the mesh that generated them.

mod common;
mod io_common;

use io_common::{put, sphere, tmp_dir};
use meshsal::TriMesh;
use meshsal::io::{Format, load_mesh, read_mesh};
use meshsal::mesh::clean::clean;

/// The test polygons: the sphere's triangles plus a hexagon and a quad, with the fan
/// triangulation every reader must produce.
fn polygons(m: &TriMesh) -> (Vec<Vec<usize>>, Vec<[usize; 3]>) {
    let mut polys: Vec<Vec<usize>> = m.faces.iter().map(|f| f.to_vec()).collect();
    polys.insert(3, vec![0, 1, 2, 3, 4, 5]);
    polys.push(vec![5, 6, 7, 8]);
    let mut tris = Vec::new();
    for p in &polys {
        for i in 1..p.len() - 1 {
            tris.push([p[0], p[i], p[i + 1]]);
        }
    }
    (polys, tris)
}

#[test]
fn obj_all_face_forms_negative_indices_polygons() {
    let dir = tmp_dir("io-formats-obj");
    let m = sphere(1);
    let n = m.n_vertices();
    let (polys, tris) = polygons(&m);
    let mut s = String::from("# generated\r\nmtllib none.mtl\no sphere\n\n");
    for (i, v) in m.vertices.iter().enumerate() {
        match i % 3 {
            0 => s += &format!("v {} {} {}\n", v[0], v[1], v[2]),
            1 => s += &format!("v {} {} {} 1.0\r\n", v[0], v[1], v[2]), // with w
            _ => s += &format!("v  {}\t{} {} 0.5 0.25 1\n", v[0], v[1], v[2]), // with color
        }
    }
    for i in 0..n {
        s += &format!("vt {} 0.5\nvn 0 0 1\n", i as f64 / n as f64);
    }
    s += "g part\ns off\nusemtl red\nl 1 2\n";
    for (k, p) in polys.iter().enumerate() {
        let corner = |a: usize| -> String {
            let (pos, neg) = ((a + 1) as i64, a as i64 - n as i64); // 1-based and relative
            match k % 6 {
                0 => format!("{pos}"),
                1 => format!("{pos}/{pos}"),
                2 => format!("{pos}//{pos}"),
                3 => format!("{pos}/{pos}/{pos}"),
                4 => format!("{neg}"),
                _ => format!("{neg}/{neg}/{neg}"),
            }
        };
        let cs: Vec<String> = p.iter().map(|&a| corner(a)).collect();
        s += &format!(
            "f {}{}\n",
            cs.join(" "),
            if k % 7 == 0 { " # comment" } else { "" }
        );
    }
    let p = put(&dir, "all-forms.obj", s.as_bytes());
    let l = load_mesh(&p).unwrap();
    assert_eq!(l.format, Format::Obj);
    assert_eq!(l.mesh.vertices, m.vertices);
    assert_eq!(l.mesh.faces, tris);
    // the corner forms differ ((v), (v, vt), (v, vn), ...), so corners outnumber vertices
    assert!(l.corner_vertices.unwrap() > n);

    // negative indices count back from the vertices defined so far
    let s = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\nv 0 0 1\nf -4 -2 -1\nf 1 2 4\n";
    let p = put(&dir, "relative.obj", s.as_bytes());
    let r = read_mesh(&p).unwrap();
    assert_eq!(r.faces, vec![[0, 1, 2], [0, 2, 3], [0, 1, 3]]);
    // forward references with positive indices are accepted
    let p = put(&dir, "forward.obj", b"f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n");
    assert_eq!(read_mesh(&p).unwrap().faces, vec![[0, 1, 2]]);
    // texture seams: the same position with two texture coordinates is one vertex here,
    // two corners for a seam-splitting reader
    let s = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvt 1 1\nvt 0.5 0.5\n\
             f 1/1 2/2 3/3\nf 2/5 4/4 3/3\n";
    let l = load_mesh(&put(&dir, "seam.obj", s.as_bytes())).unwrap();
    assert_eq!(l.mesh.n_vertices(), 4);
    assert_eq!(l.corner_vertices, Some(5));
}

#[test]
fn off_variants() {
    let dir = tmp_dir("io-formats-off");
    let m = sphere(1);
    let (polys, tris) = polygons(&m);
    let (nv, np) = (m.n_vertices(), polys.len());
    let body = |colors: bool| {
        let mut s = String::new();
        for v in &m.vertices {
            s += &format!("{} {} {}", v[0], v[1], v[2]);
            s += if colors {
                " 0.1 0.2 0.3 1.0  # rgba\n"
            } else {
                "\n"
            };
        }
        s += "\n# faces\n";
        for p in &polys {
            let idx: Vec<String> = p.iter().map(|i| i.to_string()).collect();
            s += &format!(
                "{} {}{}\n",
                p.len(),
                idx.join(" "),
                if colors { " 255 0 0" } else { "" }
            );
        }
        s
    };
    let files = [
        ("plain.off", format!("OFF\n{nv} {np} 0\n{}", body(false))),
        (
            "comments.off",
            format!(
                "# header comment\nOFF # kw\n\n# counts next\n{nv} {np} 0\n{}",
                body(false)
            ),
        ),
        ("sameline.off", format!("OFF {nv} {np} 0\n{}", body(false))),
        ("colors.off", format!("COFF\n{nv} {np} 0\n{}", body(true))),
        ("normals.off", format!("NOFF\n{nv} {np} 0\n{}", body(true))),
        (
            "crlf.off",
            format!("OFF\n{nv} {np} 0\n{}", body(false)).replace('\n', "\r\n"),
        ),
        ("headerless.off", format!("{nv} {np} 0\n{}", body(false))),
    ];
    for (name, text) in files {
        let r =
            read_mesh(&put(&dir, name, text.as_bytes())).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(r.vertices, m.vertices, "{name}");
        assert_eq!(r.faces, tris, "{name}");
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Enc {
    Ascii,
    Le,
    Be,
}

fn ty_size(ty: &str) -> usize {
    match ty {
        "char" | "uchar" | "int8" | "uint8" => 1,
        "short" | "ushort" => 2,
        "int" | "uint" | "float" | "float32" => 4,
        _ => 8,
    }
}

fn put_val(buf: &mut Vec<u8>, enc: Enc, ty: &str, x: f64) {
    if enc == Enc::Ascii {
        if !buf.is_empty() && !buf.ends_with(b"\n") {
            buf.push(b' ');
        }
        buf.extend_from_slice(format!("{x}").as_bytes());
        return;
    }
    let mut b: Vec<u8> = match ty {
        "char" | "int8" => (x as i8).to_le_bytes().to_vec(),
        "uchar" | "uint8" => (x as u8).to_le_bytes().to_vec(),
        "short" => (x as i16).to_le_bytes().to_vec(),
        "ushort" => (x as u16).to_le_bytes().to_vec(),
        "int" => (x as i32).to_le_bytes().to_vec(),
        "uint" => (x as u32).to_le_bytes().to_vec(),
        "float" | "float32" => (x as f32).to_le_bytes().to_vec(),
        _ => x.to_le_bytes().to_vec(),
    };
    assert_eq!(b.len(), ty_size(ty));
    if enc == Enc::Be {
        b.reverse();
    }
    buf.extend_from_slice(&b);
}

/// A PLY with extra vertex properties (one a list), an extra scalar-only element between
/// vertices and faces, extra face properties and an extra list element at the end.
fn ply_bytes(
    m: &TriMesh,
    polys: &[Vec<usize>],
    enc: Enc,
    pos: &str,
    count: &str,
    index: &str,
) -> Vec<u8> {
    let encs = match enc {
        Enc::Ascii => "ascii",
        Enc::Le => "binary_little_endian",
        Enc::Be => "binary_big_endian",
    };
    let mut out = format!(
        "ply\nformat {encs} 1.0\ncomment generated by io_formats \u{e9}\nobj_info x\n\
         element vertex {}\nproperty {pos} x\nproperty uchar red\nproperty {pos} y\n\
         property list uchar float texlist\nproperty {pos} z\nproperty double confidence\n\
         element edge 2\nproperty int vertex1\nproperty int vertex2\n\
         element face {}\nproperty uchar flags\nproperty list {count} {index} vertex_indices\n\
         property float area\nelement material 2\nproperty list ushort double values\nend_header\n",
        m.n_vertices(),
        polys.len()
    )
    .into_bytes();
    let nl = |b: &mut Vec<u8>| {
        if enc == Enc::Ascii {
            b.push(b'\n');
        }
    };
    let mut body = Vec::new();
    for (i, v) in m.vertices.iter().enumerate() {
        put_val(&mut body, enc, pos, v[0]);
        put_val(&mut body, enc, "uchar", (i % 256) as f64);
        put_val(&mut body, enc, pos, v[1]);
        let k = i % 3;
        put_val(&mut body, enc, "uchar", k as f64);
        for j in 0..k {
            put_val(&mut body, enc, "float", j as f64 * 0.5);
        }
        put_val(&mut body, enc, pos, v[2]);
        put_val(&mut body, enc, "double", 0.125);
        nl(&mut body);
    }
    for e in 0..2 {
        put_val(&mut body, enc, "int", e as f64);
        put_val(&mut body, enc, "int", e as f64 + 1.0);
        nl(&mut body);
    }
    for p in polys {
        put_val(&mut body, enc, "uchar", 7.0);
        put_val(&mut body, enc, count, p.len() as f64);
        for &i in p {
            put_val(&mut body, enc, index, i as f64);
        }
        put_val(&mut body, enc, "float", 1.5);
        nl(&mut body);
    }
    for k in 0..2 {
        put_val(&mut body, enc, "ushort", (k + 1) as f64);
        for _ in 0..=k {
            put_val(&mut body, enc, "double", -1.0);
        }
        nl(&mut body);
    }
    out.extend_from_slice(&body);
    out
}

#[test]
fn ply_encodings_types_extra_properties_and_elements() {
    let dir = tmp_dir("io-formats-ply");
    let m = sphere(1); // 42 vertices: indices fit every integer type
    let (polys, tris) = polygons(&m);
    let mut int_mesh = m.clone();
    for v in int_mesh.vertices.iter_mut() {
        *v = v.map(|x| (x * 4.0).round() + 40.0); // integral, within 0..127
    }
    let combos = [
        ("float", "uchar", "int"),
        ("double", "ushort", "uint"),
        ("float32", "int", "short"),
        ("float", "uint", "ushort"),
        ("double", "char", "int"),
        ("float", "uchar", "uchar"),
        ("float", "short", "char"),
    ];
    let mut n = 0;
    for enc in [Enc::Ascii, Enc::Le, Enc::Be] {
        for (pos, count, index) in combos {
            let bytes = ply_bytes(&m, &polys, enc, pos, count, index);
            let name = format!("{enc:?}-{pos}-{count}-{index}.ply");
            let r = read_mesh(&put(&dir, &name, &bytes)).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(r.vertices, m.vertices, "{name}");
            assert_eq!(r.faces, tris, "{name}");
            n += 1;
        }
        for pos in ["int", "short", "char", "uint"] {
            let bytes = ply_bytes(&int_mesh, &polys, enc, pos, "uchar", "int");
            let name = format!("{enc:?}-{pos}-positions.ply");
            let r = read_mesh(&put(&dir, &name, &bytes)).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(r.vertices, int_mesh.vertices, "{name}");
            n += 1;
        }
    }
    assert_eq!(n, 33);
    // `vertex_index` (singular) and CRLF header lines
    let bytes = ply_bytes(&m, &polys, Enc::Ascii, "float", "uchar", "int");
    let text = String::from_utf8(bytes)
        .unwrap()
        .replace("vertex_indices", "vertex_index");
    let (head, body) = text.split_once("end_header\n").unwrap();
    let crlf = format!("{}end_header\r\n{body}", head.replace('\n', "\r\n"));
    let r = read_mesh(&put(&dir, "crlf.ply", crlf.as_bytes())).unwrap();
    assert_eq!(r.faces, tris);
}

#[test]
fn ply_tristrips() {
    let dir = tmp_dir("io-formats-strips");
    let head = "ply\nformat ascii 1.0\nelement vertex 6\nproperty float x\nproperty float y\n\
                property float z\nelement tristrips 1\nproperty list int int vertex_indices\nend_header\n";
    let body = "0 0 0\n1 0 0\n0 1 0\n1 1 0\n0 2 0\n1 2 0\n8 0 1 2 3 -1 2 3 4\n";
    let r = read_mesh(&put(&dir, "strip.ply", format!("{head}{body}").as_bytes())).unwrap();
    assert_eq!(r.faces, vec![[0, 1, 2], [2, 1, 3], [2, 3, 4]]);
}

fn stl_ascii(m: &TriMesh) -> String {
    let mut s = String::from("solid test\n");
    for f in &m.faces {
        s += "  facet normal 0 0 1\n    outer loop\n";
        for &i in f {
            let v = m.vertices[i];
            s += &format!("      vertex {:e} {} {}\n", v[0], v[1], v[2]);
        }
        s += "    endloop\n  endfacet\n";
    }
    s + "endsolid test\n"
}

fn stl_binary(m: &TriMesh, header: &[u8]) -> Vec<u8> {
    let mut b = vec![0u8; 80];
    b[..header.len()].copy_from_slice(header);
    b.extend_from_slice(&(m.n_faces() as u32).to_le_bytes());
    for f in &m.faces {
        b.extend_from_slice(&[0u8; 12]);
        for &i in f {
            for x in m.vertices[i] {
                b.extend_from_slice(&(x as f32).to_le_bytes());
            }
        }
        b.extend_from_slice(&[0, 0]);
    }
    b
}

/// The STL raw mesh has 3 vertices per facet; welding must give the original mesh back
/// (vertex order = first appearance in the facets).
fn check_stl(r: &TriMesh, m: &TriMesh, what: &str) {
    assert_eq!(r.n_vertices(), 3 * m.n_faces(), "{what}");
    let c = clean(r);
    assert_eq!(c.mesh.n_vertices(), m.n_vertices(), "{what}: welded count");
    assert_eq!(c.stats.welded, 3 * m.n_faces() - m.n_vertices());
    assert_eq!(c.mesh.n_faces(), m.n_faces());
    for (cf, of) in c.mesh.faces.iter().zip(&m.faces) {
        assert_eq!(
            cf.map(|i| c.mesh.vertices[i]),
            of.map(|i| m.vertices[i]),
            "{what}"
        );
    }
}

#[test]
fn stl_ascii_and_binary() {
    let dir = tmp_dir("io-formats-stl");
    let m = sphere(2);
    let r = read_mesh(&put(&dir, "a.stl", stl_ascii(&m).as_bytes())).unwrap();
    check_stl(&r, &m, "ascii");
    let r = read_mesh(&put(&dir, "b.stl", &stl_binary(&m, b"binary header"))).unwrap();
    check_stl(&r, &m, "binary");
    // a binary file whose header starts with "solid" is still binary (size matches)
    let r = read_mesh(&put(&dir, "c.STL", &stl_binary(&m, b"solid but binary"))).unwrap();
    check_stl(&r, &m, "binary with solid header");
}

#[test]
fn format_from_content_when_extension_unknown() {
    let dir = tmp_dir("io-formats-sniff");
    let m = sphere(1);
    let (polys, _) = polygons(&m);
    let cases: Vec<(&str, Vec<u8>, Format)> = vec![
        (
            "a.mesh",
            ply_bytes(&m, &polys, Enc::Le, "float", "uchar", "int"),
            Format::Ply,
        ),
        (
            "b",
            b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n".to_vec(),
            Format::Off,
        ),
        (
            "c.txt",
            b"# obj\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n".to_vec(),
            Format::Obj,
        ),
        ("d.dat", stl_ascii(&m).into_bytes(), Format::Stl),
        ("e.bin", stl_binary(&m, b"x"), Format::Stl),
    ];
    for (name, bytes, fmt) in cases {
        let l = load_mesh(&put(&dir, name, &bytes)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(l.format, fmt, "{name}");
    }
}
