//! STL reader, ASCII and binary (own parser: `stl_io` indexes vertices itself, which would
//! hide the file order, and reads a binary file's triangle count without checking it against
//! the file size).
//!
//! STL stores three vertices per facet; the raw mesh keeps them all (3 vertices per
//! triangle, vertex i = i-th vertex of the file) and [`crate::mesh::clean::clean`] welds them.
//! Binary: 80-byte header, `u32` triangle count, 50 bytes per triangle (normal, 3 vertices as
//! f32, attribute u16). A file that starts with `solid` is ASCII unless its size is exactly
//! that of a binary file with the count at byte 80 (binary exporters often write "solid" too).

use super::text::{Lines, fan, parse_xyz, show, tokens};
use crate::mesh::TriMesh;

/// Whether `data` has exactly the size of a binary STL with the count it declares.
pub(crate) fn is_exact_binary(data: &[u8]) -> bool {
    binary_count(data).is_some_and(|n| data.len() as u64 == 84 + 50 * n)
}

fn binary_count(data: &[u8]) -> Option<u64> {
    let b: [u8; 4] = data.get(80..84)?.try_into().ok()?;
    Some(u32::from_le_bytes(b) as u64)
}

/// Whether `data` looks like ASCII STL.
pub(crate) fn looks_ascii(data: &[u8]) -> bool {
    let start = data
        .iter()
        .position(|b| !b.is_ascii_whitespace())
        .unwrap_or(0);
    data[start..].starts_with(b"solid") && !is_exact_binary(data)
}

/// The number of vertices the mesh will have after welding, estimated from the triangle count
/// (a closed mesh has about half as many vertices as triangles).
pub(crate) fn estimated_vertices(data: &[u8]) -> u64 {
    let triangles = if looks_ascii(data) {
        let vertex_lines = Lines::new(data)
            .filter(|(_, l)| tokens(l).next() == Some(b"vertex"))
            .count() as u64;
        vertex_lines / 3
    } else {
        // no more triangles than the file holds: a header count beyond the size is a broken
        // (or misnamed) file for the parser to report, not a resource limit
        let room = (data.len() as u64).saturating_sub(84) / 50;
        binary_count(data).map_or(0, |n| n.min(room))
    };
    triangles / 2
}

/// Parses STL `data` (ASCII or binary, decided as described in the module docs).
pub(crate) fn parse(data: &[u8]) -> Result<TriMesh, String> {
    if looks_ascii(data) {
        parse_ascii(data)
    } else {
        parse_binary(data)
    }
}

fn parse_binary(data: &[u8]) -> Result<TriMesh, String> {
    let Some(n) = binary_count(data) else {
        return Err(format!(
            "not an STL file ({} bytes: too short for a binary STL header, no 'solid')",
            data.len()
        ));
    };
    let need = 84 + 50 * n;
    if (data.len() as u64) < need {
        return Err(format!(
            "binary STL header claims {n} triangles ({need} bytes) but the file has {} bytes \
             (truncated?)",
            data.len()
        ));
    }
    if n == 0 {
        return Err("binary STL with 0 triangles".into());
    }
    let n = n as usize;
    let mut vertices = Vec::with_capacity(3 * n);
    let mut faces = Vec::with_capacity(n);
    for t in 0..n {
        let rec = &data[84 + 50 * t..84 + 50 * t + 50];
        for k in 0..3 {
            let mut p = [0.0; 3];
            for (c, x) in p.iter_mut().enumerate() {
                let o = 12 + 12 * k + 4 * c;
                let b = [rec[o], rec[o + 1], rec[o + 2], rec[o + 3]];
                *x = f32::from_le_bytes(b) as f64;
            }
            if !p.iter().all(|x| x.is_finite()) {
                return Err(format!(
                    "triangle {t}: non-finite coordinate ({}, {}, {})",
                    p[0], p[1], p[2]
                ));
            }
            vertices.push(p);
        }
        faces.push([3 * t, 3 * t + 1, 3 * t + 2]);
    }
    Ok(TriMesh::new(vertices, faces))
}

fn parse_ascii(data: &[u8]) -> Result<TriMesh, String> {
    let mut vertices: Vec<[f64; 3]> = Vec::new();
    let mut faces = Vec::new();
    let mut pending: Vec<usize> = Vec::new();
    let mut open_line = 0;
    for (ln, line) in Lines::new(data) {
        let mut toks = tokens(line);
        let Some(kw) = toks.next() else { continue };
        match kw {
            b"vertex" => {
                let p = parse_xyz(toks).map_err(|e| format!("line {ln}: {e}"))?;
                if pending.is_empty() {
                    open_line = ln;
                }
                pending.push(vertices.len());
                vertices.push(p);
            }
            b"endloop" | b"endfacet" => {
                if !pending.is_empty() {
                    if pending.len() < 3 {
                        return Err(format!(
                            "line {ln}: facet with {} vertices (needs 3)",
                            pending.len()
                        ));
                    }
                    fan(&pending, &mut faces);
                    pending.clear();
                }
            }
            b"solid" | b"endsolid" | b"facet" | b"outer" => {}
            other => {
                return Err(format!(
                    "line {ln}: unexpected {} in ASCII STL",
                    show(other)
                ));
            }
        }
    }
    if !pending.is_empty() {
        return Err(format!(
            "file ends inside the facet started on line {open_line}"
        ));
    }
    if vertices.is_empty() {
        return Err("ASCII STL without any vertex".into());
    }
    Ok(TriMesh::new(vertices, faces))
}
