//! Reading meshes and writing results.
//!
//! Every output goes through [`atomic`]: written to a temporary file in the destination's
//! folder, then renamed, so an interrupted run never leaves a half-written file.
//!
//! Readers ([`read_mesh`], [`load_mesh`]) return the *raw* mesh in file order: vertex i is the
//! i-th vertex of the file, nothing merged or dropped, polygons fan-triangulated
//! (`(c0, ci, ci+1)`); [`crate::mesh::clean::clean`] then welds and filters, keeping maps back.
//! The parsers are our own (not `tobj`, `ply-rs-bw`, `stl_io`): each checks header counts
//! against the file size before allocating, reports `"<file>: line N: problem"` (or the element
//! number in binary files), treats non-finite coordinates as errors, and never panics on any
//! byte sequence. The reasons per crate are in each reader's module docs.
//!
//! What is an error and what is not:
//! - errors (kind `Input`, exit code 3): empty file, no vertices, a face index out of range,
//!   OBJ index 0, a face with fewer than 3 corners, NaN/inf coordinates, truncated binary data,
//!   header counts larger than the file can hold, wrong magic, unknown format;
//! - not errors: vertices without faces (a point cloud loads with #F = 0; `meshsal info`
//!   reports it and [`read_clean_mesh`] refuses it), degenerate or duplicated faces and
//!   unreferenced vertices (dropped by cleaning and counted), non-UTF-8 bytes in comments or
//!   ignored statements.

pub mod atomic;
pub mod csv;
pub mod npy;
mod obj;
mod off;
pub mod ply;
mod stl;
mod text;

use crate::error::{Error, Result};
use crate::mesh::TriMesh;
use crate::mesh::clean::{CleanMesh, clean};
use std::fmt;
use std::path::Path;

/// Mesh file formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Obj,
    Off,
    Ply,
    Stl,
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Format::Obj => "OBJ",
            Format::Off => "OFF",
            Format::Ply => "PLY",
            Format::Stl => "STL",
        })
    }
}

impl Format {
    /// The format named by `path`'s extension (case-insensitive), if any.
    pub fn from_extension(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        Some(match ext.as_str() {
            "obj" => Format::Obj,
            "off" => Format::Off,
            "ply" => Format::Ply,
            "stl" => Format::Stl,
            _ => return None,
        })
    }

    /// The format recognised from the first bytes of a file, if any.
    pub fn sniff(data: &[u8]) -> Option<Format> {
        if data.starts_with(b"ply\n") || data.starts_with(b"ply\r\n") {
            return Some(Format::Ply);
        }
        if stl::is_exact_binary(data) || stl::looks_ascii(data) {
            return Some(Format::Stl);
        }
        let head = &data[..data.len().min(1 << 16)];
        for (_, line) in text::Lines::new(head) {
            let mut toks = text::tokens(line);
            let Some(t) = toks.next() else { continue };
            if t.starts_with(b"#") {
                continue;
            }
            if off::keyword(t).unwrap_or(true) {
                return Some(Format::Off);
            }
            return match t {
                b"v" | b"vt" | b"vn" | b"f" | b"g" | b"o" | b"s" | b"mtllib" | b"usemtl" => {
                    Some(Format::Obj)
                }
                _ => None,
            };
        }
        None
    }
}

/// A mesh as read from a file, with what the reader learned about the file.
#[derive(Clone, Debug)]
pub struct LoadedMesh {
    /// The raw mesh in file order (#V as stored, polygons fan-triangulated).
    pub mesh: TriMesh,
    pub format: Format,
    /// Bytes read.
    pub file_bytes: u64,
    /// OBJ with texture or normal indices: the number of distinct `(v, vt, vn)` corners that
    /// faces reference — the vertex count of a reader that splits vertices at texture seams
    /// (trimesh reports 3,225 for `spot.obj`, which stores 2,930 positions).
    pub corner_vertices: Option<usize>,
}

/// Files larger than this are refused before reading (a resource error, exit code 5).
pub const MAX_FILE_BYTES: u64 = 4 << 30;

/// Reads a whole file, refusing files above [`MAX_FILE_BYTES`].
pub(crate) fn read_file(path: &Path) -> Result<Vec<u8>> {
    let meta = std::fs::metadata(path).map_err(|e| Error::input(path, format_io(&e)))?;
    if meta.is_dir() {
        return Err(Error::input(path, "is a directory, not a file"));
    }
    if meta.len() > MAX_FILE_BYTES {
        return Err(Error::resource(format!(
            "{}: file is {} bytes, more than the {} bytes meshsal reads",
            path.display(),
            meta.len(),
            MAX_FILE_BYTES
        )));
    }
    std::fs::read(path).map_err(|e| Error::input(path, format_io(&e)))
}

fn format_io(e: &std::io::Error) -> String {
    match e.kind() {
        std::io::ErrorKind::NotFound => "no such file".into(),
        std::io::ErrorKind::PermissionDenied => "permission denied".into(),
        _ => format!("cannot read: {e}"),
    }
}

/// Limits checked while reading, before the mesh is built.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ReadOptions {
    /// Refuse (a `Resource` error, exit code 5) a file with more vertices than this: the count
    /// a PLY or OFF header declares, the `v` lines of an OBJ, half the triangles of an STL
    /// (its vertex count after welding, for a closed mesh). Checked before anything is
    /// allocated for the mesh.
    pub max_vertices: Option<usize>,
}

impl ReadOptions {
    /// Checks the vertex count `n` of the cleaned mesh from `path` against `max_vertices`
    /// (a `Resource` error, exit code 5).
    pub fn check_clean(&self, path: &Path, n: usize) -> Result<()> {
        match self.max_vertices.filter(|&m| n > m) {
            Some(max) => Err(Error::resource(format!(
                "{}: {n} vertices after cleaning, more than the limit of {max} (--max-vertices)",
                path.display()
            ))),
            None => Ok(()),
        }
    }
}

/// Reads a mesh file: the raw mesh in file order (vertex i = i-th vertex of the file, nothing
/// merged), polygons fan-triangulated. The format comes from the extension (.obj .off .ply
/// .stl, case-insensitive), else from the content.
///
/// - returns `V` #V by 3 positions as stored, `F` #F by 3 indices into `V`
/// - errors: kind `Input`, one line naming the file and the problem
pub fn read_mesh(path: &Path) -> Result<TriMesh> {
    load_mesh(path).map(|l| l.mesh)
}

/// [`read_mesh`] with the detected format and per-format details.
pub fn load_mesh(path: &Path) -> Result<LoadedMesh> {
    load_mesh_with(path, &ReadOptions::default())
}

/// [`load_mesh`] with limits.
pub fn load_mesh_with(path: &Path, opts: &ReadOptions) -> Result<LoadedMesh> {
    let data = read_file(path)?;
    parse_mesh_with(path, &data, opts)
}

/// Parses mesh bytes `data`; `path` names the file in errors and gives the extension.
pub fn parse_mesh(path: &Path, data: &[u8]) -> Result<LoadedMesh> {
    parse_mesh_with(path, data, &ReadOptions::default())
}

/// [`parse_mesh`] with limits.
pub fn parse_mesh_with(path: &Path, data: &[u8], opts: &ReadOptions) -> Result<LoadedMesh> {
    if data.iter().all(|b| b.is_ascii_whitespace()) {
        let what = if data.is_empty() {
            "empty file"
        } else {
            "file holds only whitespace"
        };
        return Err(Error::input(path, what));
    }
    let format = match Format::from_extension(path).or_else(|| Format::sniff(data)) {
        Some(f) => f,
        None => {
            return Err(Error::input(
                path,
                "unknown mesh format (extension not .obj/.off/.ply/.stl and content not \
                 recognised)",
            ));
        }
    };
    if let Some(max) = opts.max_vertices {
        let (n, what) = match format {
            Format::Ply => (ply::declared_vertices(data), "vertices"),
            Format::Off => (off::declared_vertices(data), "vertices"),
            Format::Obj => (Some(obj::count_vertices(data)), "vertices"),
            Format::Stl => (
                Some(stl::estimated_vertices(data)),
                "vertices after welding (estimated)",
            ),
        };
        if let Some(n) = n.filter(|&n| n > max as u64) {
            return Err(Error::resource(format!(
                "{}: {n} {what}, more than the limit of {max} (--max-vertices)",
                path.display()
            )));
        }
    }
    // On failure, say so if the content looks like another format (a misnamed file).
    let err = |e: String| match Format::sniff(data) {
        Some(other) if other != format => Error::input(
            path,
            format!("{e} (the content looks like {other}, not {format})"),
        ),
        _ => Error::input(path, e),
    };
    let (mesh, corner_vertices) = match format {
        Format::Obj => {
            let (m, extra) = obj::parse(data).map_err(err)?;
            (m, extra.corner_vertices)
        }
        Format::Off => (off::parse(data).map_err(err)?, None),
        Format::Ply => (ply::parse(data, false).map_err(err)?.mesh, None),
        Format::Stl => (stl::parse(data).map_err(err)?, None),
    };
    Ok(LoadedMesh {
        mesh,
        format,
        file_bytes: data.len() as u64,
        corner_vertices,
    })
}

/// Reads and cleans a mesh for processing: [`read_mesh`] then [`clean`], refusing a result
/// without faces (a point cloud, or every face degenerate) with an `Input` error that says why.
pub fn read_clean_mesh(path: &Path) -> Result<CleanMesh> {
    read_clean_mesh_with(path, &ReadOptions::default())
}

/// [`read_clean_mesh`] with limits (`max_vertices` is checked again on the clean mesh).
pub fn read_clean_mesh_with(path: &Path, opts: &ReadOptions) -> Result<CleanMesh> {
    let raw = load_mesh_with(path, opts)?.mesh;
    let c = clean(&raw);
    if c.mesh.n_faces() == 0 {
        let why = if raw.n_faces() == 0 {
            format!("no faces ({} vertices only)", raw.n_vertices())
        } else {
            format!(
                "no usable faces: all {} faces are degenerate or duplicates",
                raw.n_faces()
            )
        };
        return Err(Error::input(path, why));
    }
    opts.check_clean(path, c.mesh.n_vertices())?;
    Ok(c)
}
