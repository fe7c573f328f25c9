//! Wavefront OBJ reader (own parser; see `io/mod.rs` for why not `tobj`).
//!
//! Reads `v x y z [w | r g b]` and `f` / `fo` statements; every other statement (`vt`, `vn`,
//! `g`, `o`, `s`, `usemtl`, `mtllib`, `l`, `p`, comments, ...) is ignored, except that `vt` and
//! `vn` are counted so that negative texture/normal indices can be resolved. Face corners may be
//! `v`, `v/vt`, `v//vn` or `v/vt/vn`; indices are 1-based, negative indices count back from
//! the last vertex defined so far. Index 0, a negative index before the first vertex and a
//! positive index beyond the last vertex of the file are errors. Polygons are fan-triangulated.

use super::text::{Lines, fan, parse_i64, parse_xyz, show, tokens};
use crate::mesh::TriMesh;

/// What the OBJ reader saw besides the mesh.
#[derive(Clone, Debug, Default)]
pub(crate) struct ObjExtra {
    /// Number of distinct `(v, vt, vn)` corner triples referenced by faces, when any face
    /// corner carries a texture or normal index (what a reader that splits vertices at
    /// texture seams, such as trimesh, reports as its vertex count).
    pub corner_vertices: Option<usize>,
}

/// The number of `v` statements in OBJ `data`.
pub(crate) fn count_vertices(data: &[u8]) -> u64 {
    Lines::new(data)
        .filter(|(_, l)| tokens(l).next() == Some(b"v"))
        .count() as u64
}

/// Parses OBJ `data`; errors are `"line N: problem"` (the caller adds the file name).
pub(crate) fn parse(data: &[u8]) -> Result<(TriMesh, ObjExtra), String> {
    let mut vertices: Vec<[f64; 3]> = Vec::new();
    let mut faces: Vec<[usize; 3]> = Vec::new();
    let (mut n_vt, mut n_vn) = (0usize, 0usize);
    let mut poly: Vec<usize> = Vec::with_capacity(16);
    // (v, vt, vn) of every corner (vt/vn = -1 when absent); only counted if any carries one.
    let mut corners: Vec<(usize, i64, i64)> = Vec::new();
    let mut any_attr = false;
    // The largest positive index and its line: forward references are accepted, and checked
    // against the total vertex count at the end.
    let mut max_index: Option<(usize, usize)> = None;
    for (ln, line) in Lines::new(data) {
        let mut toks = tokens(line);
        let Some(kw) = toks.next() else { continue };
        match kw {
            b"v" => {
                let p = parse_xyz(toks).map_err(|e| format!("line {ln}: {e}"))?;
                vertices.push(p);
            }
            b"vt" => n_vt += 1,
            b"vn" => n_vn += 1,
            b"f" | b"fo" => {
                poly.clear();
                for tok in toks {
                    if tok[0] == b'#' {
                        break;
                    }
                    let mut parts = tok.split(|&b| b == b'/');
                    let vtok = parts.next().unwrap_or_default();
                    let v = resolve(vtok, vertices.len(), ln, "vertex")?;
                    let vt = match parts.next() {
                        Some(t) if !t.is_empty() => resolve(t, n_vt, ln, "texture")? as i64,
                        _ => -1,
                    };
                    let vn = match parts.next() {
                        Some(t) if !t.is_empty() => resolve(t, n_vn, ln, "normal")? as i64,
                        _ => -1,
                    };
                    if parts.next().is_some() {
                        return Err(format!("line {ln}: malformed face corner {}", show(tok)));
                    }
                    if max_index.is_none_or(|(m, _)| v > m) {
                        max_index = Some((v, ln));
                    }
                    if vt >= 0 || vn >= 0 {
                        any_attr = true;
                    }
                    poly.push(v);
                    corners.push((v, vt, vn));
                }
                if poly.len() < 3 {
                    return Err(format!(
                        "line {ln}: face with {} vertices (needs at least 3)",
                        poly.len()
                    ));
                }
                fan(&poly, &mut faces);
            }
            _ => {}
        }
    }
    if let Some((m, ln)) = max_index {
        if m >= vertices.len() {
            return Err(format!(
                "line {ln}: face index {} out of range ({} vertices)",
                m + 1,
                vertices.len()
            ));
        }
    }
    if vertices.is_empty() {
        return Err("no vertices ('v' lines) found".into());
    }
    let corner_vertices = any_attr.then(|| {
        corners.sort_unstable();
        corners.dedup();
        corners.len()
    });
    Ok((TriMesh::new(vertices, faces), ObjExtra { corner_vertices }))
}

/// Resolves a 1-based or negative OBJ index `tok` against `count` items defined so far.
/// Positive indices are not range-checked here (forward references).
fn resolve(tok: &[u8], count: usize, ln: usize, what: &str) -> Result<usize, String> {
    let k =
        parse_i64(tok).ok_or_else(|| format!("line {ln}: invalid {what} index {}", show(tok)))?;
    if k == 0 {
        return Err(format!(
            "line {ln}: {what} index 0 (OBJ indices start at 1)"
        ));
    }
    if k > 0 {
        return Ok((k - 1) as usize);
    }
    let back = k.unsigned_abs();
    if back > count as u64 {
        return Err(format!(
            "line {ln}: relative {what} index {k} out of range ({count} defined so far)"
        ));
    }
    Ok(count - back as usize)
}
