//! Object File Format (OFF) reader, ASCII.
//!
//! Header keyword `[ST][C][N]OFF` (texture coordinates, colors and normals follow the three
//! coordinates on each vertex line and are ignored), optionally followed on the same line by
//! the counts; a file without keyword that starts with the counts is accepted too.
//! `4OFF`, `nOFF` (not 3-D) and `OFF BINARY` are rejected with a message saying so.
//! `#` starts a comment anywhere. Vertex and face records are one per line; a face line is
//! `n i_1 … i_n [color]` with 0-based indices, fan-triangulated.

use super::text::{Lines, fan, parse_i64, parse_xyz, show, strip_comment, tokens};
use crate::mesh::TriMesh;

/// Shortest possible vertex line ("0 0 0\n") and face line ("3 0 0 0\n"), for the size check.
const MIN_VERTEX_BYTES: u64 = 6;
const MIN_FACE_BYTES: u64 = 8;

/// Whether `tok` is an OFF header keyword we can read (`Ok(true)`), one we reject
/// (`Err(reason)`), or not a keyword (`Ok(false)`).
pub(crate) fn keyword(tok: &[u8]) -> Result<bool, String> {
    let Some(stem) = tok.strip_suffix(b"OFF") else {
        return Ok(false);
    };
    let mut s = stem;
    for prefix in [&b"ST"[..], b"C", b"N"] {
        s = s.strip_prefix(prefix).unwrap_or(s);
    }
    match s {
        b"" => Ok(true),
        b"4" | b"n" | b"4n" => Err(format!(
            "{} (not a 3-D mesh) is not supported",
            String::from_utf8_lossy(tok)
        )),
        _ => Ok(false),
    }
}

/// The vertex count an OFF header declares (`None` if the header cannot be read).
pub(crate) fn declared_vertices(data: &[u8]) -> Option<u64> {
    let mut toks = Lines::new(data)
        .map(|(_, l)| strip_comment(l))
        .flat_map(tokens)
        .take(3);
    let first = toks.next()?;
    let t = if keyword(first).ok()? {
        toks.next()?
    } else {
        first
    };
    u64::try_from(parse_i64(t)?).ok()
}

/// Parses OFF `data`; errors are `"line N: problem"` (the caller adds the file name).
pub(crate) fn parse(data: &[u8]) -> Result<TriMesh, String> {
    // Significant lines: comments removed, blank lines skipped.
    let mut lines = Lines::new(data)
        .map(|(ln, l)| (ln, strip_comment(l)))
        .filter(|(_, l)| tokens(l).next().is_some());
    let Some((ln0, first)) = lines.next() else {
        return Err("no OFF header".into());
    };
    let mut toks = tokens(first).peekable();
    let mut counts: Vec<&[u8]> = Vec::new();
    let head = *toks.peek().unwrap_or(&&b""[..]);
    if keyword(head).map_err(|e| format!("line {ln0}: {e}"))? {
        toks.next();
        if toks
            .peek()
            .is_some_and(|t| t.eq_ignore_ascii_case(b"BINARY"))
        {
            return Err(format!("line {ln0}: binary OFF is not supported"));
        }
        counts.extend(toks);
    } else if parse_i64(head).is_some() {
        counts.extend(toks); // headerless OFF: the first line holds the counts
    } else {
        return Err(format!(
            "line {ln0}: not an OFF file (starts with {}, expected 'OFF')",
            show(head)
        ));
    }
    let mut ln_counts = ln0;
    if counts.is_empty() {
        let Some((ln, l)) = lines.next() else {
            return Err("file ends before the vertex and face counts".into());
        };
        ln_counts = ln;
        counts.extend(tokens(l));
    }
    let count = |k: usize, what: &str| -> Result<u64, String> {
        let t = counts
            .get(k)
            .ok_or_else(|| format!("line {ln_counts}: missing {what} count"))?;
        match parse_i64(t) {
            Some(c) if c >= 0 => Ok(c as u64),
            _ => Err(format!(
                "line {ln_counts}: invalid {what} count {}",
                show(t)
            )),
        }
    };
    let nv = count(0, "vertex")?;
    let nf = count(1, "face")?;
    let need = nv
        .saturating_mul(MIN_VERTEX_BYTES)
        .saturating_add(nf.saturating_mul(MIN_FACE_BYTES));
    if need > data.len() as u64 {
        return Err(format!(
            "line {ln_counts}: header claims {nv} vertices and {nf} faces, more than a \
             {}-byte file can hold",
            data.len()
        ));
    }
    let (nv, nf) = (nv as usize, nf as usize);
    let mut vertices = Vec::with_capacity(nv);
    for i in 0..nv {
        let Some((ln, l)) = lines.next() else {
            return Err(format!("file ends after {i} of {nv} vertices"));
        };
        vertices.push(parse_xyz(tokens(l)).map_err(|e| format!("line {ln}: {e}"))?);
    }
    let mut faces = Vec::with_capacity(nf);
    let mut poly = Vec::with_capacity(16);
    for i in 0..nf {
        let Some((ln, l)) = lines.next() else {
            return Err(format!("file ends after {i} of {nf} faces"));
        };
        let mut toks = tokens(l);
        let t = toks.next().unwrap_or_default();
        let n = match parse_i64(t) {
            Some(n) if n >= 3 => n as usize,
            Some(n) if n >= 0 => {
                return Err(format!(
                    "line {ln}: face with {n} vertices (needs at least 3)"
                ));
            }
            _ => return Err(format!("line {ln}: invalid face size {}", show(t))),
        };
        poly.clear();
        for k in 0..n {
            let Some(t) = toks.next() else {
                return Err(format!(
                    "line {ln}: face lists {k} of its {n} vertex indices"
                ));
            };
            match parse_i64(t) {
                Some(j) if j >= 0 && (j as u64) < nv as u64 => poly.push(j as usize),
                Some(j) => {
                    return Err(format!(
                        "line {ln}: face index {j} out of range ({nv} vertices)"
                    ));
                }
                None => return Err(format!("line {ln}: invalid face index {}", show(t))),
            }
        }
        fan(&poly, &mut faces);
    }
    if nv == 0 {
        return Err("no vertices (header count is 0)".into());
    }
    Ok(TriMesh::new(vertices, faces))
}
